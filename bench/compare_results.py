#!/usr/bin/python3
"""Compares two benchmark results files (Google Benchmark JSON, as bench/run_suite.sh keeps
them): for every benchmark present in both, the p_steps/s (or, for health/*, the check and
copy times, for rebuild/* the time per build) of NEW over OLD, with the context of each run.

    bench/compare_results.py OLD.json NEW.json

A ratio above 1 means NEW is faster (for times: NEW takes longer). Exit status 2 for a bad
command line or file.
"""
import json
import sys

COUNTERS = ("p_steps/s", "check_ms", "last_good_ms", "step_ms", "rebuild_ms")


def load(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as error:
        print(f"compare_results.py: {path}: {error}", file=sys.stderr)
        sys.exit(2)
    rows = {}
    for b in data.get("benchmarks", []):
        rows[b["name"]] = b
    return data.get("context", {}), rows


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    (old_ctx, old), (new_ctx, new) = load(argv[1]), load(argv[2])
    for label, ctx in (("old", old_ctx), ("new", new_ctx)):
        print(f"{label}: {ctx.get('date', '?')}  host {ctx.get('host_name', '?')}  "
              f"backend {ctx.get('tremor_backend', '?')}  threads {ctx.get('tremor_threads', '?')}")
    print(f"{'benchmark':44} {'counter':12} {'old':>12} {'new':>12} {'new/old':>8}")
    shared = [name for name in old if name in new]
    for name in shared:
        for counter in COUNTERS:
            if counter in old[name] and counter in new[name] and old[name][counter]:
                a, b = old[name][counter], new[name][counter]
                print(f"{name:44} {counter:12} {a:12.4g} {b:12.4g} {b / a:8.3f}")
    missing = sorted(set(old) ^ set(new))
    if missing:
        print("only in one file: " + ", ".join(missing))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
