#!/usr/bin/env python3
"""Prints the numbers docs/performance.md quotes from the files of bench/reference_numbers.sh.

    bench/reference_summary.py [DIR] [--date YYYY-MM-DD]

DIR (default bench/results) holds DATE-reference-<what>.json and .txt; without --date the
newest date there is used. Every line names the file its number comes from.
"""
import argparse
import glob
import json
import os
import re
import sys


class Missing(Exception):
    pass


class Results:
    def __init__(self, directory, date):
        self.directory = directory
        self.date = date

    def path(self, what):
        return os.path.join(self.directory, f"{self.date}-reference-{what}")

    def json(self, what):
        path = self.path(what) + ".json"
        if not os.path.exists(path):
            raise Missing(path)
        with open(path) as f:
            try:
                return json.load(f), os.path.basename(path)
            except json.JSONDecodeError as e:
                sys.exit(f"reference_summary.py: {path}: not JSON: {e}")

    def text(self, what):
        path = self.path(what) + ".txt"
        if not os.path.exists(path):
            raise Missing(path)
        with open(path) as f:
            return f.read(), os.path.basename(path)

    def bench(self, what, name):
        """The entry of benchmark NAME (its name up to the first '/iterations') in WHAT.json."""
        data, file = self.json(what)
        for b in data.get("benchmarks", []):
            if b.get("run_type", "iteration") != "iteration":
                continue
            if b["name"].split("/iterations:")[0] == name:
                if b.get("error_occurred"):
                    sys.exit(f"reference_summary.py: {file}: {name}: {b.get('error_message')}")
                return b, file
        raise Missing(f"{file}: no benchmark {name}")

    def bench_all(self, what, name):
        """Every repetition of benchmark NAME in WHAT.json."""
        data, file = self.json(what)
        runs = [b for b in data.get("benchmarks", [])
                if b.get("run_type", "iteration") == "iteration" and b["name"].split("/iterations:")[0] == name]
        if not runs:
            raise Missing(f"{file}: no benchmark {name}")
        return runs, file


def milliseconds(b):
    scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
    return b["real_time"] * scale


def median(values):
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def section(title):
    print(f"\n## {title}")


def split_numbers(r, large_tiles):
    section("Time per step (split/, 1 thread, CPU 0)")
    rows = [("split-t1", "split/paper_novib_sorted"), ("split-t1", "split/paper_gamma10_sorted"),
            ("split-tiles3-t1", "split/tiled_3x3_sorted"), ("split-t1", "split/tiled_10x10_sorted"),
            (f"split-tiles{large_tiles}-t1", f"split/tiled_{large_tiles}x{large_tiles}_sorted")]
    for what, name in rows:
        try:
            b, file = r.bench(what, name)
        except Missing as e:
            print(f"{name}: missing ({e})")
            continue
        us = 1e3 * milliseconds(b) / b["steps"]
        print(f"{name}: N = {b['N']:.0f}, {us:.4g} us per step (forces {b['%forces'] * us / 100:.3g}, integration "
              f"{b['%integ'] * us / 100:.3g}, neighbour {b['%neigh'] * us / 100:.3g}, walls "
              f"{b['%walls'] * us / 100:.3g}, output {b['%output'] * us / 100:.3g} us), {b['p_steps/s']:.3g} p-steps/s, "
              f"{b['pairs']:.0f} listed pairs ({b['pairs'] / b['N']:.2f} per grain), near {b['near']:.0f}: "
              f"{1e3 * us / b['pairs']:.3g} ns per listed pair  [{file}]")
    section("Neighbour rebuild (rebuild/, 1 thread)")
    for name in ("rebuild/paper_novib_sorted", "rebuild/tiled_10x10_sorted"):
        try:
            b, file = r.bench("split-t1", name)
            print(f"{name}: {b['rebuild_ms']:.3g} ms ({b['ns_per_grain']:.3g} ns per grain)  [{file}]")
        except Missing as e:
            print(f"{name}: missing ({e})")


def launch_numbers(r):
    section("Launch overhead (launch/)")
    for threads in (1, 2):
        for name in ("launch/exec_space", "launch/serial", "launch/step_for"):
            try:
                b, file = r.bench(f"launch-t{threads}", name)
                print(f"{name}, {threads} thread(s): {1e3 * milliseconds(b):.3g} us per launch  [{file}]")
            except Missing as e:
                print(f"{name}, {threads} thread(s): missing ({e})")


def threads_numbers(r):
    section("2 threads (CPUs 0,1) over 1 thread (CPU 0), shear/*_sorted")
    rows = [("threads-t{}", "shear/paper_novib_sorted")]
    rows += [(f"threads-tiles{t}-t{{}}", f"shear/tiled_{t}x{t}_sorted") for t in (2, 3, 5)]
    rows += [("threads-t{}", "shear/tiled_10x10_sorted")]
    for what, name in rows:
        try:
            one, f1 = r.bench(what.format(1), name)
            two, f2 = r.bench(what.format(2), name)
        except Missing as e:
            print(f"{name}: missing ({e})")
            continue
        print(f"{name}: N = {one['N']:.0f}: {one['p_steps/s']:.3g} on 1 thread, {two['p_steps/s']:.3g} on 2: "
              f"{two['p_steps/s'] / one['p_steps/s']:.3g}x  [{f1}, {f2}]")


def batch_numbers(r):
    section("Host batch and one-State ensemble, K = 16 paper systems, 4000 steps")
    for scene in ("novib", "gamma10"):
        try:
            batch2, f2 = r.bench("batch-t2", f"batch/{scene}/16")
            ens2, _ = r.bench("batch-t2", f"ensemble/{scene}/16")
            cpu0, fc0 = r.bench("batch-cpu0", f"batch/{scene}/16")
            cpu1, fc1 = r.bench("batch-cpu1", f"batch/{scene}/16")
            lone, f1 = r.bench_all("batch-t1", f"batch/{scene}/1")
            batch1, _ = r.bench("batch-t1", f"batch/{scene}/16")
            ens1, _ = r.bench("batch-t1", f"ensemble/{scene}/16")
        except Missing as e:
            print(f"{scene}: missing ({e})")
            continue
        two_processes = cpu0["p_steps/s"] + cpu1["p_steps/s"]
        lone_rate = median([b["p_steps/s"] for b in lone])
        print(f"{scene}: batch on 2 threads {batch2['p_steps/s']:.3g} p-steps/s against two 1-thread processes at "
              f"once {cpu0['p_steps/s']:.3g} + {cpu1['p_steps/s']:.3g}: {batch2['p_steps/s'] / two_processes:.3g}x "
              f"per core; ensemble on 2 threads {ens2['p_steps/s']:.3g}: {ens2['p_steps/s'] / two_processes:.3g}x  "
              f"[{f2}, {fc0}, {fc1}]")
        print(f"{scene}: 1 thread: lone system (batch/{scene}/1, median of {len(lone)}) {lone_rate:.3g}, batch of 16 "
              f"{batch1['p_steps/s']:.3g} ({batch1['p_steps/s'] / lone_rate:.3g}x), ensemble of 16 "
              f"{ens1['p_steps/s']:.3g} ({ens1['p_steps/s'] / lone_rate:.3g}x)  [{f1}]")


def variant_numbers(r):
    section("Frictionless variant against the general kernels (contact.friction = 0, 1 thread)")
    for scene in ("paper_novib", "paper_gamma10"):
        try:
            fast, file = r.bench("frictionless-t1", f"shear/{scene}")
            general, _ = r.bench("frictionless-t1", f"shear/{scene}_general")
        except Missing as e:
            print(f"{scene}: missing ({e})")
            continue
        print(f"shear/{scene} ({fast.get('label', '')}): {fast['p_steps/s']:.3g} against {general['p_steps/s']:.3g} "
              f"p-steps/s general: {fast['p_steps/s'] / general['p_steps/s']:.3g}x  [{file}]")


def near_skin_numbers(r):
    section("neighbor.near_skin (shear/, 1 thread), relative to 0.01")
    skins = ("0.005", "0.01", "0.02", "0.03")
    for name in ("shear/paper_novib_sorted", "shear/paper_gamma10_sorted", "shear/tiled_10x10_sorted"):
        rates, files = {}, []
        for near in skins:
            try:
                b, file = r.bench(f"near-skin-{near}-t1", name)
                rates[near] = b
                files.append(file)
            except Missing as e:
                print(f"{name}, near_skin {near}: missing ({e})")
        if "0.01" not in rates:
            continue
        base = rates["0.01"]["p_steps/s"]
        parts = [f"{near}: {b['p_steps/s']:.3g} ({b['p_steps/s'] / base:.3g}x, near {b['near']:.0f} of "
                 f"{b['pairs']:.0f}, near_builds/1k {b['near_builds/1k']:.3g})" for near, b in rates.items()]
        print(f"{name}: " + "; ".join(parts) + f"  [{', '.join(files)}]")


def peak_rss_kib(text, file):
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", text)
    if not m:
        sys.exit(f"reference_summary.py: {file}: no 'Maximum resident set size' line")
    return int(m.group(1))


def memory_numbers(r, large_tiles):
    section("Memory per grain (/usr/bin/time -v, 1 thread, 20 steps)")
    try:
        large_txt, lf = r.text(f"memory-tiles{large_tiles}")
        small_txt, sf = r.text("memory-paper")
        large, ljf = r.bench(f"memory-tiles{large_tiles}", f"shear/tiled_{large_tiles}x{large_tiles}")
        small, _ = r.bench("memory-paper", "shear/paper_novib")
    except Missing as e:
        print(f"missing ({e})")
        return
    big, little = peak_rss_kib(large_txt, lf), peak_rss_kib(small_txt, sf)
    per_grain_kib = (big - little) / (large["N"] - small["N"])
    print(f"peak RSS {big} KiB at N = {large['N']:.0f} ({large['N_wall']:.0f} wall grains) against {little} KiB at "
          f"N = {small['N']:.0f}: {per_grain_kib * 1.024:.3f} kB ({per_grain_kib:.3f} KiB) per added grain; "
          f"{large['pairs']:.4g} listed pairs ({large['pairs'] / large['N']:.3g} per grain), {large['near']:.4g} near  "
          f"[{lf}, {sf}, {ljf}]")


def profile_numbers(r):
    section("Where the time goes (perf cpu-clock samples, shear/paper_novib_sorted, 1 thread)")
    try:
        text, file = r.text("profile")
    except Missing as e:
        print(f"missing ({e})")
        return
    shown = 0
    for line in text.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+\[(.)\]\s+(.*?)(\s+-\s+-)?\s*$", line)
        if m and shown < 12:
            where = "kernel" if m.group(2) == "k" else "user"
            print(f"{float(m.group(1)):5.1f}%  {where}  {m.group(3)[:140]}")
            shown += 1
    print(f"[{file}]")


def batch_run_numbers(r):
    section("Batches of whole runs (tremor batch, 8 paper points, 2 threads in all)")
    try:
        data, file = r.json("batch-runs")
    except Missing as e:
        print(f"missing ({e})")
        return
    seconds = data["wall_seconds"]
    psteps = data["points"] * data["grains_per_point"] * data["shear_steps_per_point"]
    lone = next(v for k, v in seconds.items() if k.startswith("tremor run, two"))
    for how, s in seconds.items():
        print(f"{how}: {s:.1f} s, {psteps / s:.3g} p-steps/s, {lone / s:.3g}x the lone runs  [{file}]")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir", nargs="?", default="bench/results")
    p.add_argument("--date", help="the files' date (default: the newest in DIR)")
    p.add_argument("--large-tiles", type=int, default=28, help="tiles of the 1e6 cell (REFERENCE_LARGE_TILES)")
    a = p.parse_args()
    if a.date is None:
        dates = sorted({os.path.basename(f)[:10] for f in glob.glob(os.path.join(a.dir, "*-reference-*"))})
        if not dates:
            sys.exit(f"reference_summary.py: no *-reference-* files in {a.dir}")
        a.date = dates[-1]
    r = Results(a.dir, a.date)
    print(f"# reference numbers of {a.date} in {a.dir}")
    split_numbers(r, a.large_tiles)
    launch_numbers(r)
    threads_numbers(r)
    batch_numbers(r)
    variant_numbers(r)
    near_skin_numbers(r)
    memory_numbers(r, a.large_tiles)
    profile_numbers(r)
    batch_run_numbers(r)


if __name__ == "__main__":
    main()
