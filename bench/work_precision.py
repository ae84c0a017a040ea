#!/usr/bin/python3
"""Work-precision study of the time step and the neighbour skin (docs/work_precision.md).

Drives `tremor run` / `tremor analyze` and bench/bench_work_precision, and writes
bench/results/work_precision-<date>.json and a work-precision diagram (PNG).

Parts (all by default; --parts picks some):
  mu      mu_wall of the quick scene without vibration at I_wall = 0.03, every dt from the
          same packing (one packing per seed), fixed strain; mean over the window with its
          block error (`tremor analyze --json`).
  paper   the paper's scene (inputs/paper_novib.toml): one packing, then a short fixed
          physical shear time at every dt (statistics, not dt, dominate there).
  skin    wall/CPU time per step against neighbor.skin at the default dt, on the quick
          packing and on the paper packing; final states compared between skins.
  bench   bench_work_precision: binary-impact restitution and the energy drift of a closed
          elastic granular gas at every dt.
  plot    the JSON and the PNG from whatever results are in the work directory.

Every run keeps its result in WORK/<run>/result.json and is not repeated when that file
exists, so the script can be re-run to add parts or redraw the figure.
Timings: wall seconds and CPU seconds (user + sys of the child, from wait4) per run.
"""
import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DT_RATIOS = [0.1, 0.05, 0.02, 0.01, 0.005]          # dt / t_c,min: t_c/10 .. t_c/200
DEFAULT_RATIO = 0.02                                 # the code's default, t_c/50
SKINS = [0.1, 0.2, 0.3, 0.5]
DEFAULT_SKIN = 0.3
QUICK_SETS = ["drive.gamma=0", "drive.amplitude=0", "drive.inertial_number=0.03"]


def run_timed(cmd, log_path, nice=5):
    """Runs cmd, its output to log_path; returns (rc, wall s, cpu s, stdout text)."""
    env = dict(os.environ, OMP_PROC_BIND="false")
    start = time.monotonic()
    with open(log_path, "w") as log:
        log.write("$ " + " ".join(str(c) for c in cmd) + "\n")
        log.flush()
        proc = subprocess.Popen([str(c) for c in cmd], stdout=log, stderr=subprocess.STDOUT, env=env,
                                preexec_fn=lambda: os.nice(nice))
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    rc = os.waitstatus_to_exitcode(status)
    return rc, wall, usage.ru_utime + usage.ru_stime, Path(log_path).read_text()


def cached(directory):
    path = Path(directory) / "result.json"
    return json.loads(path.read_text()) if path.exists() else None


def store(directory, result):
    (Path(directory) / "result.json").write_text(json.dumps(result, indent=1))
    return result


def tremor_run(args, name, scene, sets, threads):
    """One `tremor run` into WORK/name; returns its timing and run.h5 summary."""
    out = Path(args.work) / name
    got = cached(out)
    if got is not None:
        return got
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    cmd = [args.tremor, "run", scene, "--out", out, "--threads", threads, "--set", "output.checkpoint_every=0",
           "--set", "output.progress_interval=30"]
    for s in sets:
        cmd += ["--set", s]
    rc, wall, cpu, text = run_timed(cmd, out / "log.txt")
    if rc != 0:
        sys.exit(f"work_precision.py: {name}: tremor run exited with {rc}; see {out / 'log.txt'}")
    import h5py
    with h5py.File(out / "run.h5", "r") as f:
        phase = f["thermo/phase"][()]
        step = f["thermo/step"][()]
        rebuilds = f["thermo/rebuilds"][()]
        shear = phase == 1
        first = int(np.argmax(shear)) if shear.any() else len(step) - 1
        shear_steps = int(step[-1] - step[first - 1]) if first > 0 else int(step[-1])
        shear_rebuilds = int(rebuilds[-1] - rebuilds[first - 1]) if first > 0 else int(rebuilds[-1])
        threads_used = int(f.attrs["threads"])
        backend = str(f.attrs["backend"])
    done = [line for line in text.splitlines() if line.startswith("done:")]
    match = re.search(r"([0-9.e+]+) grains, ([0-9.e+]+) p-steps/s in the shear phase", done[-1]) if done else None
    grains = int(match.group(1)) if match else None
    psteps = float(match.group(2)) if match else None
    shear_wall = shear_steps * grains / psteps if match and psteps > 0 else None
    return store(out, {"name": name, "wall_s": wall, "cpu_s": cpu, "shear_steps": shear_steps,
                       "shear_rebuilds": shear_rebuilds, "grains_with_walls": grains,
                       "shear_wall_s": shear_wall, "threads": threads_used, "backend": backend,
                       "sets": sets})


def tremor_analyze(args, name, from_strain, blocks=10):
    out = Path(args.work) / name
    res = cached(out)
    if "mu_wall" in res:
        return res
    proc = subprocess.run([str(args.tremor), "analyze", str(out), "--from-strain", str(from_strain), "--blocks",
                           str(blocks), "--json"], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"work_precision.py: {name}: tremor analyze failed: {proc.stderr.strip()}")
    a = json.loads(proc.stdout)
    res.update({"mu_wall": a["mu_wall"]["value"], "mu_wall_error": a["mu_wall"]["error"],
                "window_strain": [a["window"]["strain_first"], a["window"]["strain_last"]],
                "window_samples": a["window"]["samples"], "blocks": a["window"]["blocks"],
                "correlation_strain": a["window"]["correlation_time"]["strain"]})
    return store(out, res)


def sampling_sets(ratio, thermo_every, sample_every):
    """Thermo rows and samples at the same physical times whatever dt is."""
    scale = DEFAULT_RATIO / ratio
    return [f"output.thermo_every={max(1, round(thermo_every * scale))}",
            f"sample.every={max(1, round(sample_every * scale))}"]


def part_mu(args):
    rows = []
    for seed in range(1, args.seeds + 1):
        pack = tremor_run(args, f"quick/pack_s{seed}", REPO / "inputs/quick.toml",
                          QUICK_SETS + [f"seed={seed}", "time.strain=0"], args.threads)
        packing = Path(args.work) / f"quick/pack_s{seed}/packing.h5"
        for ratio in DT_RATIOS:
            name = f"quick/mu_s{seed}_dt{ratio}"
            sets = QUICK_SETS + [f"seed={seed}", f"time.strain={args.strain}", f"time.dt_over_tc={ratio}",
                                 "prepare.mode=file", f"prepare.packing={packing}"]
            sets += sampling_sets(ratio, 500, 1000)
            tremor_run(args, name, REPO / "inputs/quick.toml", sets, args.threads)
            r = tremor_analyze(args, name, args.from_strain)
            r.update({"seed": seed, "dt_over_tc": ratio, "strain": args.strain, "packing_cpu_s": pack["cpu_s"]})
            rows.append(r)
    return rows


def part_paper(args):
    pack = tremor_run(args, "paper/pack", REPO / "inputs/paper_novib.toml", ["time.strain=0"], args.threads)
    packing = Path(args.work) / "paper/pack/packing.h5"
    rows = []
    for ratio in DT_RATIOS:
        name = f"paper/mu_dt{ratio}"
        sets = [f"time.strain={args.paper_strain}", f"time.dt_over_tc={ratio}", "prepare.mode=file",
                f"prepare.packing={packing}"] + sampling_sets(ratio, 1000, 1000)
        tremor_run(args, name, REPO / "inputs/paper_novib.toml", sets, args.threads)
        r = tremor_analyze(args, name, 0.0, blocks=5)
        r.update({"dt_over_tc": ratio, "strain": args.paper_strain, "packing_cpu_s": pack["cpu_s"]})
        rows.append(r)
    return rows


def final_state(path):
    import h5py
    with h5py.File(path, "r") as f:
        order = np.argsort(f["grains/id"][()])
        return (f["grains/position"][()][order], f["grains/velocity"][()][order], float(f.attrs["L"]))


def state_difference(a, b):
    """Largest position difference (minimum image in x, y; in d) and velocity difference
    relative to the largest speed, by grain id."""
    (xa, va, L), (xb, vb, _) = a, b
    dx = xa - xb
    dx[:, :2] -= L * np.round(dx[:, :2] / L)
    vmax = max(np.abs(va).max(), 1e-300)
    return float(np.abs(dx).max()), float(np.abs(va - vb).max() / vmax)


def part_skin(args, scene_name, scene, base_sets, packing, steps, check_steps):
    rows = []
    for skin in SKINS:
        sets = base_sets + ["prepare.mode=file", f"prepare.packing={packing}", f"neighbor.skin={skin}"]
        timing = tremor_run(args, f"{scene_name}/skin{skin}_n{steps}", scene, sets + [f"time.steps={steps}"],
                            args.threads)
        row = dict(timing, skin=skin, steps=steps, scene=scene_name)
        row["wall_per_step_s"] = timing["wall_s"] / steps
        row["cpu_per_step_s"] = timing["cpu_s"] / steps
        row["steps_per_rebuild"] = steps / max(timing["shear_rebuilds"], 1)
        for n in check_steps:
            tremor_run(args, f"{scene_name}/skin{skin}_n{n}", scene, sets + [f"time.steps={n}"], args.threads)
        rows.append(row)
    ref_index = SKINS.index(DEFAULT_SKIN)
    for n in check_steps + [steps]:
        ref = final_state(Path(args.work) / f"{scene_name}/skin{DEFAULT_SKIN}_n{n}/final.h5")
        for k, skin in enumerate(SKINS):
            got = final_state(Path(args.work) / f"{scene_name}/skin{skin}_n{n}/final.h5")
            dx, dv = state_difference(got, ref)
            rows[k].setdefault("agreement", []).append({"steps": n, "max_dx": dx, "max_dv_rel": dv})
    del ref_index
    return rows


def part_bench(args):
    out = Path(args.work) / "bench"
    got = cached(out)
    if got is not None:
        return got
    out.mkdir(parents=True, exist_ok=True)
    cmd = [args.bench, "--json", out / "bench.json", "--energy-tc", args.energy_tc]
    env_threads = ["env", f"OMP_NUM_THREADS={args.threads}"]
    rc, wall, cpu, _ = run_timed(env_threads + cmd, out / "log.txt")
    if rc != 0:
        sys.exit(f"work_precision.py: bench_work_precision exited with {rc}; see {out / 'log.txt'}")
    res = json.loads((out / "bench.json").read_text())
    res.update({"process_wall_s": wall, "process_cpu_s": cpu})
    return store(out, res)


def summarize_mu(rows):
    """Mean over seeds per dt, with the error of the mean, and the difference to the finest
    dt per seed (same packing) averaged over seeds."""
    out = []
    finest = min(DT_RATIOS)
    by = {(r["seed"], r["dt_over_tc"]): r for r in rows}
    seeds = sorted({r["seed"] for r in rows})
    for ratio in DT_RATIOS:
        mus = np.array([by[(s, ratio)]["mu_wall"] for s in seeds])
        errs = np.array([by[(s, ratio)]["mu_wall_error"] for s in seeds])
        diffs = np.array([by[(s, ratio)]["mu_wall"] - by[(s, finest)]["mu_wall"] for s in seeds])
        diff_errs = np.array([np.hypot(by[(s, ratio)]["mu_wall_error"], by[(s, finest)]["mu_wall_error"])
                              for s in seeds])
        n = len(seeds)
        wall = np.array([by[(s, ratio)]["wall_s"] for s in seeds])
        cpu = np.array([by[(s, ratio)]["cpu_s"] for s in seeds])
        strain = np.array([by[(s, ratio)]["strain"] for s in seeds])
        out.append({
            "dt_over_tc": ratio, "seeds": n,
            "mu_wall_mean": float(mus.mean()),
            "mu_wall_error_of_mean": float(np.sqrt((errs ** 2).sum()) / n),
            "mu_wall_seed_spread": float(mus.std(ddof=1)) if n > 1 else None,
            "mu_diff_to_finest": float(diffs.mean()) if ratio != finest else 0.0,
            "mu_diff_to_finest_error": float(np.sqrt((diff_errs ** 2).sum()) / n) if ratio != finest else 0.0,
            "typical_run_error": float(errs.mean()),
            "wall_s_per_strain": float((wall / strain).mean()),
            "cpu_s_per_strain": float((cpu / strain).mean()),
            "steps_per_strain": float(np.mean([by[(s, ratio)]["shear_steps"] / by[(s, ratio)]["strain"]
                                               for s in seeds])),
        })
    # A straight-line fit of mu against (dt/t_c)^2 (the order of velocity Verlet's bias) over
    # every run, weighted by the block errors: the slope gives the bias at the default dt.
    x = np.array([r["dt_over_tc"] ** 2 for r in rows])
    y = np.array([r["mu_wall"] for r in rows])
    w = 1.0 / np.array([r["mu_wall_error"] for r in rows]) ** 2
    A = np.vstack([np.ones_like(x), x]).T
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    coef = cov @ (A.T @ (w * y))
    fit = {"intercept": float(coef[0]), "slope_per_ratio_sq": float(coef[1]),
           "slope_error": float(np.sqrt(cov[1, 1])),
           "bias_at": {str(r): {"value": float(coef[1] * r * r), "error": float(np.sqrt(cov[1, 1]) * r * r)}
                       for r in DT_RATIOS}}
    return out, fit


def plot(result, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    labels = {r: f"t_c/{round(1 / r)}" for r in DT_RATIOS}

    ax = axes[0]
    mu = result.get("mu_wall_quick_summary")
    if mu:
        cpu = np.array([m["cpu_s_per_strain"] for m in mu])
        err = np.array([abs(m["mu_diff_to_finest"]) for m in mu])
        e_err = np.array([m["mu_diff_to_finest_error"] for m in mu])
        stat = mu[0]["typical_run_error"]
        ax.errorbar(cpu[:-1], err[:-1], yerr=e_err[:-1], fmt="o-", label="|mu(dt) - mu(t_c/200)|, seed mean")
        bias = result["mu_wall_quick_fit"]["bias_at"]
        ax.plot(cpu, [max(abs(bias[str(r)]["value"]), 1e-6) for r in DT_RATIOS], "s--",
                label="fit a (dt/t_c)^2, |bias|")
        ax.axhline(stat, color="grey", ls=":", label=f"block error of one run ({stat:.3f})")
        for c, e, r in zip(cpu, np.maximum(err, 1e-6), DT_RATIOS):
            ax.annotate(labels[r], (c, e), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per unit strain (quick scene, 1 thread)")
        ax.set_ylabel("error in mu_wall")
        ax.set_title("(a) mu_wall, quick scene, I = 0.03")
        ax.legend(fontsize=7)

    bench = result.get("bench")
    if bench:
        ax = axes[1]
        for impact in bench["impacts"]:
            cpu = [p["cpu_s"] for p in impact["points"]]
            err = [max(abs(p["restitution"] - impact["restitution_target"]), 1e-17) for p in impact["points"]]
            ax.plot(cpu, err, "o-", label=impact["label"])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per impact")
        ax.set_ylabel("|e_measured - e_n|")
        ax.set_title("(b) binary impact restitution")
        ax.legend(fontsize=7)
        ax = axes[2]
        for gas in bench["energy"]:
            pts = gas["points"]
            cpu = [p["cpu_s_per_tc"] for p in pts]
            drift = [max(abs(p["drift_per_tc"]), 1e-17) for p in pts]
            ax.plot(cpu, drift, "o-", label=f"{gas['label']}: |linear drift| per t_c")
            ax.plot(cpu, [p["rms_deviation"] for p in pts], "x--", label=f"{gas['label']}: rms |E - E0|/E0")
            for c, d, p in zip(cpu, drift, pts):
                ax.annotate(f"t_c/{round(1 / p['dt_over_tc'])}", (c, d), textcoords="offset points", xytext=(4, 4),
                            fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per t_c of simulated time")
        ax.set_ylabel("relative energy error")
        ax.set_title("(c) energy, elastic gas (e_n = 1)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", default="mu,paper,skin,bench,plot")
    p.add_argument("--tremor", default="/work/bin/tremor-main", help="tremor binary")
    p.add_argument("--bench", default=str(REPO / "build/openmp/bench/bench_work_precision"))
    p.add_argument("--work", default="/tmp/tremor_work_precision", help="run directories")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seeds", type=int, default=3, help="quick-scene packings (mu part)")
    p.add_argument("--strain", type=float, default=8.0, help="shear strain of each mu run")
    p.add_argument("--from-strain", type=float, default=1.0, help="start of the mu_wall window")
    p.add_argument("--paper-strain", type=float, default=0.02, help="shear strain of each paper-scene run")
    p.add_argument("--skin-steps", type=int, default=40000)
    p.add_argument("--energy-tc", type=float, default=1000.0, help="simulated time of the energy runs, in t_c")
    p.add_argument("--date", default=datetime.date.today().isoformat())
    p.add_argument("--figure", default=str(REPO / "docs/figures/work_precision.png"))
    args = p.parse_args()
    parts = set(args.parts.split(","))
    Path(args.work).mkdir(parents=True, exist_ok=True)
    result_path = REPO / f"bench/results/work_precision-{args.date}.json"
    result = json.loads(result_path.read_text()) if result_path.exists() else {}
    result["machine"] = {"note": "2 shared cores (other jobs running); timings are noisy, CPU time is user+sys",
                         "threads": args.threads, "tremor": str(args.tremor), "date": args.date}
    if "mu" in parts:
        result["mu_wall_quick"] = part_mu(args)
        result["mu_wall_quick_summary"], result["mu_wall_quick_fit"] = summarize_mu(result["mu_wall_quick"])
    if "paper" in parts:
        result["mu_wall_paper"] = part_paper(args)
    if "skin" in parts:
        quick_pack = Path(args.work) / "quick/pack_s1/packing.h5"
        if not quick_pack.exists():
            tremor_run(args, "quick/pack_s1", REPO / "inputs/quick.toml", QUICK_SETS + ["seed=1", "time.strain=0"],
                       args.threads)
        result["skin_quick"] = part_skin(args, "quick", REPO / "inputs/quick.toml", QUICK_SETS + ["seed=1"],
                                         quick_pack, args.skin_steps, [100, 1000])
        paper_pack = Path(args.work) / "paper/pack/packing.h5"
        if paper_pack.exists():
            result["skin_paper"] = part_skin(args, "paper", REPO / "inputs/paper_novib.toml", [], paper_pack,
                                             args.skin_steps, [100, 1000])
    if "bench" in parts:
        result["bench"] = part_bench(args)
    result_path.parent.mkdir(parents=True, exist_ok=True)
    result_path.write_text(json.dumps(result, indent=1))
    print(f"wrote {result_path}")
    if "plot" in parts:
        Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
        plot(result, args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
