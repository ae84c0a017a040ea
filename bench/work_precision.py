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
          packing (sheared at I = 0.03 and 0.1, and at 0.03 with Gamma = 30 vibration) and on
          the paper packing; final states compared between skins.
  bench   bench_work_precision: binary-impact restitution and the energy drift of a closed
          elastic granular gas at every dt.
  plot    the PNG (2 x 2 panels) from whatever results the JSON holds.
  table   the Markdown tables of docs/work_precision.md, on stdout.
The JSON is always written, from the parts run now and those of an earlier call that day.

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
sys.path.insert(0, str(REPO / "python"))
import tremor_io  # noqa: E402  Tremor's files, read with the package of this source tree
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
    run = tremor_io.load_run(out / "run.h5")
    step = np.asarray(run.thermo["step"])
    rebuilds = np.asarray(run.thermo["rebuilds"])
    shear = run.shear
    if shear.any():
        # The last preparation row (the packing as read, for prepare.mode = "file") is the
        # start of the shear phase.
        first = int(np.argmax(shear))
        shear_steps = int(step[-1] - step[first - 1])
        shear_rebuilds = int(rebuilds[-1] - rebuilds[first - 1])
    else:
        shear_steps = shear_rebuilds = 0
    threads_used = int(run.attrs["threads"])
    backend = str(run.attrs["backend"])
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
    if "theta_z4" in res:
        return res
    proc = subprocess.run([str(args.tremor), "analyze", str(out), "--from-strain", str(from_strain), "--blocks",
                           str(blocks), "--json"], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"work_precision.py: {name}: tremor analyze failed: {proc.stderr.strip()}")
    a = json.loads(proc.stdout)
    res.update({"mu_wall": a["mu_wall"]["value"], "mu_wall_error": a["mu_wall"]["error"],
                "window_strain": [a["window"]["strain_first"], a["window"]["strain_last"]],
                "window_samples": a["window"]["samples"], "blocks": a["window"]["blocks"],
                "correlation_strain": a["window"]["correlation_time"]["strain"],
                "gap": a["gap"]["value"], "gap_error": a["gap"]["error"]})
    # The granular temperature of the paper's middle layer (z = 4 d), which depends on the
    # dissipation per collision more directly than mu does.
    layer = [q for q in a["paper_layers"] if q["target"] == 4]
    res["theta_z4"] = layer[0]["Theta"] if layer else None
    res["theta_z4_error"] = layer[0]["Theta_error"] if layer else None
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
    packing = tremor_io.load_packing(path)
    order = np.argsort(np.asarray(packing.grains["id"]))
    return (np.asarray(packing.grains["position"])[order], np.asarray(packing.grains["velocity"])[order], packing.L)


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
        # The same run `repeats` times (the last into the directory compared below): the
        # shared machine makes single timings noisy, the smallest is the least disturbed.
        timings = [tremor_run(args, f"{scene_name}/skin{skin}_n{steps}" + (f"_rep{k}" if k else ""), scene,
                              sets + [f"time.steps={steps}"], args.threads) for k in range(args.repeats)]
        timing = timings[0]
        row = dict(timing, skin=skin, steps=steps, scene=scene_name, repeats=args.repeats)
        row["wall_s"] = min(t["wall_s"] for t in timings)
        row["cpu_s"] = min(t["cpu_s"] for t in timings)
        row["cpu_s_all"] = [t["cpu_s"] for t in timings]
        row["wall_s_all"] = [t["wall_s"] for t in timings]
        row["wall_per_step_s"] = row["wall_s"] / steps
        row["cpu_per_step_s"] = row["cpu_s"] / steps
        row["steps_per_rebuild"] = steps / max(timing["shear_rebuilds"], 1)
        short = [tremor_run(args, f"{scene_name}/skin{skin}_n{n}", scene, sets + [f"time.steps={n}"], args.threads)
                 for n in check_steps]
        # The cost of a step without the start-up and output of a run: the difference to the
        # longest of the short runs.
        longest = max(range(len(check_steps)), key=lambda k: check_steps[k])
        extra = steps - check_steps[longest]
        row["cpu_per_step_marginal_s"] = (row["cpu_s"] - short[longest]["cpu_s"]) / extra
        row["wall_per_step_marginal_s"] = (row["wall_s"] - short[longest]["wall_s"]) / extra
        rows.append(row)
    for n in check_steps + [steps]:
        ref = final_state(Path(args.work) / f"{scene_name}/skin{DEFAULT_SKIN}_n{n}/final.h5")
        for k, skin in enumerate(SKINS):
            got = final_state(Path(args.work) / f"{scene_name}/skin{skin}_n{n}/final.h5")
            dx, dv = state_difference(got, ref)
            rows[k].setdefault("agreement", []).append({"steps": n, "max_dx": dx, "max_dv_rel": dv})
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
            "theta_z4_mean": float(np.mean([by[(s, ratio)]["theta_z4"] for s in seeds])),
            "theta_z4_error_of_mean": float(np.sqrt(sum(by[(s, ratio)]["theta_z4_error"] ** 2 for s in seeds)) / n),
            "theta_z4_rel_diff_to_finest": float(np.mean([by[(s, ratio)]["theta_z4"] / by[(s, finest)]["theta_z4"] - 1
                                                         for s in seeds])),
            "gap_mean": float(np.mean([by[(s, ratio)]["gap"] for s in seeds])),
            "wall_s_per_strain": float((wall / strain).mean()),
            "cpu_s_per_strain": float((cpu / strain).mean()),
            "steps_per_strain": float(np.mean([by[(s, ratio)]["shear_steps"] / by[(s, ratio)]["strain"]
                                               for s in seeds])),
        })
    # Straight-line fits of mu against (dt/t_c)^q over every run, weighted by the block
    # errors: q = 2 is the order of velocity Verlet's smooth error, q = 1 that of the kinks of
    # the Hookean force at contact onset and release (part b). The slope gives the bias at
    # each dt. If the runs scatter more than their block errors say (chi2/dof > 1:
    # correlations longer than a block), the errors are scaled up by sqrt(chi2/dof).
    y = np.array([r["mu_wall"] for r in rows])
    w = 1.0 / np.array([r["mu_wall_error"] for r in rows]) ** 2
    fit = {"scatter_of_all_runs": float(np.std(y, ddof=1))}
    mean_w = float((w * y).sum() / w.sum())
    fit["constant_model"] = {"mean": mean_w, "chi2": float((w * (y - mean_w) ** 2).sum()), "dof": len(rows) - 1}
    for q in (2, 1):
        x = np.array([r["dt_over_tc"] ** q for r in rows])
        A = np.vstack([np.ones_like(x), x]).T
        cov = np.linalg.inv(A.T @ (A * w[:, None]))
        coef = cov @ (A.T @ (w * y))
        chi2 = float((w * (y - A @ coef) ** 2).sum())
        dof = len(rows) - 2
        scale = float(np.sqrt(max(1.0, chi2 / dof))) if dof > 0 else 1.0
        slope_error = float(np.sqrt(cov[1, 1])) * scale
        fit[f"power{q}"] = {
            "intercept": float(coef[0]), "intercept_error": float(np.sqrt(cov[0, 0])) * scale,
            "slope": float(coef[1]), "slope_error": slope_error, "chi2": chi2, "dof": dof, "error_scale": scale,
            "bias_at": {str(r): {"value": float(coef[1] * r ** q), "error": slope_error * r ** q} for r in DT_RATIOS}}
    fit["bias_at"] = fit["power2"]["bias_at"]
    return out, fit


def plot(result, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.4))
    axes = axes.ravel()
    label = lambda r: f"t_c/{round(1 / r)}"

    def annotate(ax, xs, ys, ratios):
        for x, y, r in zip(xs, ys, ratios):
            ax.annotate(label(r), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)

    # The cost axis of (a) and (b): CPU seconds per unit strain of the quick scene at that dt.
    mu = result.get("mu_wall_quick_summary") or []
    cost = {m["dt_over_tc"]: m["cpu_s_per_strain"] for m in mu}

    ax = axes[0]
    if mu:
        coarse = [m for m in mu if m["dt_over_tc"] != min(DT_RATIOS)]
        xs = [m["cpu_s_per_strain"] for m in coarse]
        ys = [abs(m["mu_diff_to_finest"]) for m in coarse]
        ax.errorbar(xs, ys, yerr=[m["mu_diff_to_finest_error"] for m in coarse], fmt="o-", capsize=3,
                    label="|mu(dt) - mu(t_c/200)|, mean of the seeds")
        annotate(ax, xs, ys, [m["dt_over_tc"] for m in coarse])
        fit = result["mu_wall_quick_fit"]
        xs = [m["cpu_s_per_strain"] for m in mu]
        ax.plot(xs, [abs(fit["bias_at"][str(m["dt_over_tc"])]["value"]) for m in mu], "s--",
                label="|bias| of the fit mu0 + a (dt/t_c)^2")
        ax.plot(xs, [fit["bias_at"][str(m["dt_over_tc"])]["error"] for m in mu], ":", color="C1",
                label="1 sigma of that bias")
        if "power1" in fit:
            ax.plot(xs, [fit["power1"]["bias_at"][str(m["dt_over_tc"])]["error"] for m in mu], ":", color="C2",
                    label="1 sigma of the bias of a fit mu0 + a dt/t_c")
        stat = float(np.mean([m["typical_run_error"] for m in mu]))
        ax.axhline(stat, color="grey", ls="-.", label=f"block error of one run ({stat:.4f})")
        ax.axhline(fit["scatter_of_all_runs"], color="k", ls="--", lw=0.8,
                   label=f"scatter of all {len(result['mu_wall_quick'])} runs ({fit['scatter_of_all_runs']:.4f})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per unit strain (quick scene, 1 thread)")
        ax.set_ylabel("error in mu_wall")
        ax.set_title(f"(a) mu_wall, quick scene, I = 0.03, {mu[0]['seeds']} packings")
        ax.legend(fontsize=7)

    bench = result.get("bench")
    if bench:
        ax = axes[1]
        for impact in bench["impacts"]:
            pts = [q for q in impact["points"] if q["dt_over_tc"] in cost]
            xs = [cost[q["dt_over_tc"]] for q in pts]
            ax.plot(xs, [max(q["rms_error"], 1e-17) for q in pts], "o-", label=impact["label"] + ", rms")
            ax.plot(xs, [max(abs(q["restitution"] - impact["restitution_target"]), 1e-17) for q in pts], "x:",
                    color=ax.lines[-1].get_color(), label="  |mean over onsets - e_n|")
        first = [q for q in bench["impacts"][0]["points"] if q["dt_over_tc"] in cost]
        annotate(ax, [cost[q["dt_over_tc"]] for q in first], [q["rms_error"] for q in first],
                 [q["dt_over_tc"] for q in first])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per unit strain of the quick scene at that dt")
        ax.set_ylabel("error in the restitution e_n")
        ax.set_title("(b) binary head-on impacts")
        ax.legend(fontsize=6)

        ax = axes[2]
        for gas in bench["energy"]:
            pts = gas["points"]
            xs = [q["cpu_s_per_tc"] for q in pts]
            ys = [q["rms_deviation"] for q in pts]
            ax.plot(xs, ys, "o-", label=f"{gas['label']}: rms (E - E0)/E0")
            ax.plot(xs, [max(abs(q["drift_per_tc"]) * gas["duration_tc"], 1e-17) for q in pts], "x:",
                    color=ax.lines[-1].get_color(), label="  |linear trend| over the run")
            annotate(ax, xs, ys, [q["dt_over_tc"] for q in pts])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU s per t_c of simulated time (steps only, 1 thread)")
        ax.set_ylabel("relative energy error")
        ax.set_title(f"(c) frictionless elastic gas, e_n = 1, {bench['energy'][0]['duration_tc']:.0f} t_c")
        ax.legend(fontsize=7)

    ax = axes[3]
    for key, name in (("skin_quick", "quick, I = 0.03"), ("skin_quick_fast", "quick, I = 0.1"),
                      ("skin_quick_vib", "quick, I = 0.03, Gamma = 30, A = 0.1"),
                      ("skin_paper", "paper_novib, I = 1e-3")):
        rows = result.get(key)
        if not rows:
            continue
        xs = [r["skin"] for r in rows]
        ref = [r for r in rows if r["skin"] == DEFAULT_SKIN][0]["cpu_per_step_marginal_s"]
        ax.plot(xs, [r["cpu_per_step_marginal_s"] / ref for r in rows], "o-",
                label=f"{name} ({1e6 * ref:.0f} us at {DEFAULT_SKIN})")
        for r in rows:
            ax.annotate(f"{1000 * r['shear_rebuilds'] / r['steps']:.2g}", (r["skin"], r["cpu_per_step_marginal_s"] / ref),
                        textcoords="offset points", xytext=(3, 4 if key in ("skin_quick_vib", "skin_quick_fast") else -10),
                        fontsize=7)
    ax.set_xlabel("neighbor.skin [d] (labels: rebuilds per 1000 steps)")
    ax.set_ylabel("CPU time per step / that at skin 0.3 (1 thread)")
    ax.set_title("(d) skin at dt = t_c/50")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=72)


def markdown_tables(result):
    """The tables of docs/work_precision.md, from the result JSON."""
    lines = []
    mu = result.get("mu_wall_quick_summary")
    if mu:
        lines += ["| dt | steps / strain | CPU s / strain | wall s / strain | mu_wall (mean of seeds) | seed spread | "
                  "mu - mu(t_c/200) | Theta(z=4) / Theta(t_c/200) - 1 |", "|---|---|---|---|---|---|---|---|"]
        for m in mu:
            lines.append(f"| t_c/{round(1 / m['dt_over_tc'])} | {m['steps_per_strain']:.0f} | {m['cpu_s_per_strain']:.2f} | "
                         f"{m['wall_s_per_strain']:.2f} | {m['mu_wall_mean']:.4f} +- {m['mu_wall_error_of_mean']:.4f} | "
                         f"{m['mu_wall_seed_spread']:.4f} | {m['mu_diff_to_finest']:+.4f} +- "
                         f"{m['mu_diff_to_finest_error']:.4f} | {m['theta_z4_rel_diff_to_finest']:+.3f} |")
        lines.append("")
    paper = result.get("mu_wall_paper")
    if paper:
        lines += ["| dt | shear steps | CPU s | wall s | mu_wall over the window | block error |", "|---|---|---|---|---|---|"]
        for r in paper:
            lines.append(f"| t_c/{round(1 / r['dt_over_tc'])} | {r['shear_steps']} | {r['cpu_s']:.1f} | {r['wall_s']:.1f} | "
                         f"{r['mu_wall']:.4f} | {r['mu_wall_error']:.4f} |")
        lines.append("")
    bench = result.get("bench")
    if bench:
        ratios = [q["dt_over_tc"] for q in bench["impacts"][0]["points"]]
        lines += ["| impact | " + " | ".join(f"t_c/{round(1 / r)}" for r in ratios) + " |",
                  "|---|" + "---|" * len(ratios)]
        for impact in bench["impacts"]:
            target = impact["restitution_target"]
            lines.append(f"| {impact['label']}: mean e - e_n | " +
                         " | ".join(f"{q['restitution'] - target:+.1e}" for q in impact["points"]) + " |")
            lines.append(f"| rms (max) over {impact['points'][0]['phases']} onsets | " +
                         " | ".join(f"{q['rms_error']:.1e} ({q['max_error']:.1e})" for q in impact["points"]) + " |")
        lines.append("")
        lines += ["| gas | " + " | ".join(f"t_c/{round(1 / r)}" for r in ratios) + " |", "|---|" + "---|" * len(ratios)]
        for gas in bench["energy"]:
            pts = gas["points"]
            lines.append(f"| {gas['label']}: rms (E-E0)/E0 | " + " | ".join(f"{q['rms_deviation']:.1e}" for q in pts) + " |")
            lines.append("| linear trend per t_c | " + " | ".join(f"{q['drift_per_tc']:+.1e}" for q in pts) + " |")
            lines.append("| (E(T)-E0)/E0 | " + " | ".join(f"{q['final_deviation']:+.1e}" for q in pts) + " |")
            lines.append("| CPU s per t_c (rebuilds per t_c) | " +
                         " | ".join(f"{q['cpu_s_per_tc']:.4f} ({q['rebuilds'] / gas['duration_tc']:.1f})" for q in pts) + " |")
        lines.append("")
    for key in ("skin_quick", "skin_quick_fast", "skin_quick_vib", "skin_paper"):
        rows = result.get(key)
        if not rows:
            continue
        lines += [f"{key}:", "", "| skin | steps | rebuilds | steps / rebuild | CPU us / step | wall us / step | "
                  + "CPU us / step, marginal | "
                  + " | ".join(f"max dx after {a['steps']} steps" for a in rows[0]["agreement"]) + " |",
                  "|---|---|---|---|---|---|---|" + "---|" * len(rows[0]["agreement"])]
        for r in rows:
            lines.append(f"| {r['skin']} | {r['steps']} | {r['shear_rebuilds']} | {r['steps_per_rebuild']:.0f} | "
                         f"{1e6 * r['cpu_per_step_s']:.1f} | {1e6 * r['wall_per_step_s']:.1f} | "
                         f"{1e6 * r['cpu_per_step_marginal_s']:.1f} | " +
                         " | ".join(f"{a['max_dx']:.1e}" for a in r["agreement"]) + " |")
        lines.append("")
    return "\n".join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", default="mu,paper,skin,bench,plot,table",
                   help="comma-separated: mu, paper, skin, bench, plot, table (Markdown tables on stdout)")
    built = REPO / "build/openmp/tremor"
    p.add_argument("--tremor", default=str(built) if built.exists() else "tremor",
                   help="tremor binary (default: build/openmp/tremor, else tremor on PATH)")
    p.add_argument("--bench", default=str(REPO / "build/openmp/bench/bench_work_precision"))
    p.add_argument("--work", default="/tmp/tremor_work_precision", help="run directories")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seeds", type=int, default=6, help="quick-scene packings (mu part)")
    p.add_argument("--strain", type=float, default=8.0, help="shear strain of each mu run")
    p.add_argument("--from-strain", type=float, default=1.0, help="start of the mu_wall window")
    p.add_argument("--paper-strain", type=float, default=0.02, help="shear strain of each paper-scene run")
    p.add_argument("--skin-steps", type=int, default=40000)
    p.add_argument("--repeats", type=int, default=2, help="timing runs per skin (the smallest time is kept)")
    p.add_argument("--energy-tc", type=float, default=1000.0, help="simulated time of the energy runs, in t_c")
    p.add_argument("--date", default=datetime.date.today().isoformat())
    p.add_argument("--figure", default=str(REPO / "docs/figures/work_precision.png"))
    args = p.parse_args()
    parts = set(args.parts.split(","))
    unknown = parts - {"mu", "paper", "skin", "bench", "plot", "table"}
    if unknown:
        sys.exit(f"work_precision.py: --parts: unknown part(s) {', '.join(sorted(unknown))}")
    if parts & {"mu", "paper", "skin"} and shutil.which(args.tremor) is None:
        sys.exit(f"work_precision.py: --tremor: {args.tremor} is not an executable")
    if "bench" in parts and shutil.which(args.bench) is None:
        sys.exit(f"work_precision.py: --bench: {args.bench} is not an executable "
                 "(cmake --build build/openmp --target bench_work_precision)")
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
        # The same packing vibrated hard (Gamma = 30, A~ = 0.1, the campaign's strongest):
        # grains move faster, rebuilds come more often, and a small skin pays for them.
        result["skin_quick_vib"] = part_skin(args, "quick_vib", REPO / "inputs/quick.toml",
                                             QUICK_SETS + ["seed=1", "drive.gamma=30", "drive.amplitude=0.1"],
                                             quick_pack, args.skin_steps, [100, 1000])
        # Faster shear (I = 0.1, the campaign's largest I_wall): more rebuilds without vibration.
        result["skin_quick_fast"] = part_skin(args, "quick_fast", REPO / "inputs/quick.toml",
                                              QUICK_SETS + ["seed=1", "drive.inertial_number=0.1"],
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
    if "table" in parts:
        print(markdown_tables(result))


if __name__ == "__main__":
    main()
