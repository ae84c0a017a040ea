#!/usr/bin/python3
"""Cache misses per listed pair and step, by stage, from valgrind's cache simulator.

Runs one shear/ case of bench_throughput twice under callgrind with --cache-sim=yes (counting
only inside Simulation::advance), for --steps A and B steps, and prints the difference per
listed pair and step: instructions (Ir), first-level data misses (D1) and last-level misses
(LL), by stage (pair walk, law, scatter, kick, ...). The difference leaves out the first
steps' cold misses and the first walk that finds the near pairs. Counts do not depend on
the machine's load, so they compare builds on a busy machine (docs/performance.md,
"Throughput against N"). The simulator has no prefetcher: a streamed array counts a miss per
line that the hardware would mostly hide.

    bench/cache_profile.py --bench build/openmp/bench/bench_throughput \\
        --case shear/tiled_10x10_sorted --tiles 10 --steps 3,11 --out RESULT.json

The caches default to this project's machine (AMD Zen 5: 48 KiB 12-way L1d, 1 MiB 16-way
L2 as the last level). A 1e6-grain cell (--tiles 28) takes about 10 minutes and 2 GB.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

EVENTS = ["Ir", "Dr", "Dw", "I1mr", "D1mr", "D1mw", "ILmr", "DLmr", "DLmw"]


def stage(symbol):
    """The stage of the step a function belongs to."""
    rules = [
        ("evaluate_pair_batch", "pair law (batch)"),
        ("flush_batch", "pair scatter"),
        ("near_rows", "pair walk (near pairs)"),
        ("batched_rows", "pair walk (all listed)"),
        ("PairForceRows", "pair rows (scalar, portable)"),
        ("near_displacement", "near-pair test"),
        ("kick_drift", "kick"),
        ("KickDrift", "kick"),
        ("move_wall_grains", "kick"),
        ("finish", "finish"),
    ]
    for key, name in rules:
        if key in symbol:
            return name
    return "other"


def parse_annotate(text):
    """{stage: {event: count}} from callgrind_annotate's function table."""
    events = None
    out = {}
    for line in text.splitlines():
        if line.startswith("Events shown:"):
            events = line.split(":", 1)[1].split()
            continue
        if events is None:
            continue
        values = []
        for token in re.findall(r"[\d,]+ \(\s*[\d.]+%\)|\S+", line):
            if len(values) == len(events):
                break
            t = token.split(" ")[0]
            if t == ".":
                values.append(0)
            elif re.fullmatch(r"[\d,]+", t):
                values.append(int(t.replace(",", "")))
            else:
                break
        if len(values) < len(events):
            continue
        name = "total" if "PROGRAM TOTALS" in line else stage(line)
        acc = out.setdefault(name, dict.fromkeys(events, 0))
        for e, v in zip(events, values):
            acc[e] += v
    if events is None:
        raise RuntimeError("callgrind_annotate printed no event table")
    return out


def run(args, steps, work):
    out_file = os.path.join(work, f"callgrind.{steps}.out")
    cmd = ["valgrind", "--tool=callgrind", "--cache-sim=yes", f"--I1={args.I1}", f"--D1={args.D1}",
           f"--LL={args.LL}", "--toggle-collect=tremor::Simulation::advance*", f"--callgrind-out-file={out_file}",
           args.bench, f"--benchmark_filter=^{re.escape(args.case)}/", f"--steps={steps}", "--warmup=0"]
    if args.tiles:
        cmd.append(f"--tiles={args.tiles}")
    if args.kernels:
        cmd.append(f"--kernels={args.kernels}")
    if args.packing_cache:
        cmd.append(f"--packing-cache={args.packing_cache}")
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_PROC_BIND="false")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.stderr.write(p.stdout[-3000:] + p.stderr[-3000:])
        raise RuntimeError(f"{' '.join(cmd)} exited with {p.returncode}")
    row = [ln for ln in p.stdout.splitlines() if ln.startswith(args.case + "/")]
    if not row:
        raise RuntimeError(f"no benchmark row for {args.case} (is the case name right?)")

    def counter(name):
        m = re.search(rf" {re.escape(name)}=([\d.]+)([kM]?)", row[0])
        if not m:
            raise RuntimeError(f"no counter {name} in: {row[0]}")
        return float(m.group(1)) * {"": 1, "k": 1e3, "M": 1e6}[m.group(2)]

    annotate = subprocess.run(["callgrind_annotate", "--threshold=100", out_file], capture_output=True, text=True,
                              check=True).stdout
    final = [ln for ln in p.stderr.splitlines() if "final state" in ln]
    return {"pairs": counter("pairs"), "N": counter("N"), "near": counter("near"), "stages": parse_annotate(annotate),
            "final_state": final[0] if final else "", "command": " ".join(cmd)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", required=True, help="bench_throughput executable")
    ap.add_argument("--case", default="shear/paper_novib_sorted", help="one shear/ case (default %(default)s)")
    ap.add_argument("--tiles", type=int, help="bench_throughput --tiles (the tiled cases)")
    ap.add_argument("--kernels", choices=["host", "portable"], help="bench_throughput --kernels")
    ap.add_argument("--steps", default="3,11", help="the two step counts A,B; per step means over B - A (%(default)s)")
    ap.add_argument("--packing-cache", help="bench_throughput --packing-cache FILE")
    ap.add_argument("--I1", default="32768,8,64", help="size,associativity,line (%(default)s)")
    ap.add_argument("--D1", default="49152,12,64", help="%(default)s")
    ap.add_argument("--LL", default="1048576,16,64", help="%(default)s: the L2")
    ap.add_argument("--out", help="write the result as JSON here")
    args = ap.parse_args()
    a, b = (int(s) for s in args.steps.split(","))
    if not 0 < a < b:
        ap.error("--steps needs 0 < A < B")
    with tempfile.TemporaryDirectory() as work:
        ra, rb = run(args, a, work), run(args, b, work)
    scale = rb["pairs"] * (b - a)
    per_pair = {}
    for name, counts in rb["stages"].items():
        before = ra["stages"].get(name, dict.fromkeys(counts, 0))
        per_pair[name] = {e: (counts[e] - before.get(e, 0)) / scale for e in counts}
    print(f"{args.case}{' --kernels=' + args.kernels if args.kernels else ''}: N = {rb['N']:.0f}, "
          f"{rb['pairs']:.0f} listed pairs, steps {a} to {b}; per listed pair and step:")
    print(f"  {'stage':24s} {'Ir':>8s} {'D1 miss':>8s} {'LL miss':>8s}")
    for name, c in sorted(per_pair.items(), key=lambda kv: (kv[0] != "total", -kv[1]["Ir"])):
        if name != "total" and abs(c["Ir"]) < 0.005:
            continue
        print(f"  {name:24s} {c['Ir']:8.2f} {c['D1mr'] + c['D1mw']:8.3f} {c['DLmr'] + c['DLmw']:8.3f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"case": args.case, "kernels": args.kernels or "default", "tiles": args.tiles, "steps": [a, b],
                       "N": rb["N"], "pairs": rb["pairs"], "near_pairs": rb["near"],
                       "caches": {"I1": args.I1, "D1": args.D1, "LL": args.LL},
                       "per_listed_pair_and_step": per_pair, "final_state": rb["final_state"],
                       "commands": [ra["command"], rb["command"]]}, f, indent=1)


if __name__ == "__main__":
    main()
