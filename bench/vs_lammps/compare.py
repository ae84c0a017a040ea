#!/usr/bin/python3
"""Tremor against LAMMPS pair gran/hooke/history on the same scene, timed in one run.

    bench/vs_lammps/compare.py [--scene inputs/paper_novib.toml] [--set KEY=VALUE ...]
                            [--steps 100000] [--repeats 3] [--out results/DATE.json]

1. Resolves the scene with contact.damping = "lammps" (gamma_n from the scene's e_n for two
   grains of diameter 1 unless --set contact.gamma_n=G) and pins dt, the wall speed and the
   vibration frequency to explicit numbers, so both codes get the same decimals.
2. Prepares the packing once with `tremor run` (preparation only), or takes --packing, and
   drops its tangential history (a LAMMPS data file cannot carry it), so both codes start
   from the same state.
3. Writes the LAMMPS input (tremor_to_lammps.py) and times, interleaved and repeated,
   Tremor's shear phase (`tremor run`, prepare.mode = "file", --threads 1 and 2) and LAMMPS
   for the same steps (1 MPI rank, and 2 ranks: the Debian package has no OPENMP package).
4. Reports particle-steps/s (free + wall grains on both sides), the medians, the ratio
   Tremor/LAMMPS per core, and the top-wall friction and kinetic energy of the same runs.

Results: JSON (--out, default bench/vs_lammps/results/<date>.json) and a table on stdout.
Method and numbers: docs/performance.md, "Tremor vs LAMMPS".
"""
import argparse
import datetime
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tremor_to_lammps  # noqa: E402
import tremor_io  # noqa: E402  (python/ of this source tree, put on the path by tremor_to_lammps)

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent.parent


def fail(message):
    print(f"compare: error: {message}", file=sys.stderr)
    sys.exit(2)


def run_checked(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        fail(f"{' '.join(map(str, cmd))} failed (status {r.returncode}):\n{r.stderr.strip()[-2000:]}")
    return r


# ---------------------------------------------------------------- scene


def tremor_check(tremor, scene, sets):
    cmd = [tremor, "check", str(scene)]
    for s in sets:
        cmd += ["--set", s]
    text = run_checked(cmd).stdout
    return text, tomllib.loads(text), derived_numbers(text)


def derived_numbers(text):
    out = {}
    for line in text.splitlines():
        m = re.match(r"^#\s+(\S[^=]*?)\s+=\s+(\S+)", line)
        if m:
            try:
                out[m.group(1)] = float(m.group(2))
            except ValueError:
                pass
    return out


def lammps_gamma_n(restitution, kn, density):
    """Global gamma_n giving e_n = restitution for two grains of diameter d = 1."""
    m_eff = density * math.pi / 6 / 2
    w0 = math.sqrt(kn / m_eff)
    log_e = math.log(restitution)
    return 2 * w0 * (-log_e) / math.sqrt(math.pi**2 + log_e**2)


def resolve_scene(tremor, scene, user_sets, work):
    """The resolved scene file both codes run, and the overrides that made it."""
    _, base, _ = tremor_check(tremor, scene, user_sets)
    c = base["contact"]
    sets = ["contact.damping=lammps"]
    if not any(s.startswith("contact.gamma_n=") for s in user_sets):
        sets.append(f"contact.gamma_n={lammps_gamma_n(c['restitution'], c['kn'], base['grains']['density'])!r}")
    sets += user_sets
    _, mid, derived = tremor_check(tremor, scene, sets)
    # Explicit numbers instead of derived ones: `tremor check` prints those to 6 digits, and
    # both codes must step with the same dt and drive the walls at the same speeds.
    if mid["time"]["dt"] == 0:
        sets.append(f"time.dt={derived['dt']!r}")
    if mid["drive"]["wall_speed"] == 0 and mid["drive"]["inertial_number"] > 0:
        sets += ["drive.inertial_number=0", f"drive.wall_speed={derived['v']!r}"]
    if mid["drive"]["amplitude"] > 0 and mid["drive"]["frequency"] == 0:
        sets += ["drive.gamma=0", f"drive.frequency={derived['f']!r}"]
    text, resolved, derived = tremor_check(tremor, scene, sets)
    path = work / "scene.toml"
    path.write_text(text)
    return path, resolved, derived, sets


# ---------------------------------------------------------------- packing


def prepare_packing(tremor, scene_path, work):
    out = work / "prepare"
    cmd = [tremor, "run", str(scene_path), "--out", str(out), "--threads", "1", "--quiet",
           "--set", "time.strain=0", "--set", "time.steps=0", "--set", "output.checkpoint_every=0"]
    t0 = time.perf_counter()
    run_checked(cmd, env=dict(os.environ, OMP_PROC_BIND="false"))
    print(f"compare: prepared the packing in {time.perf_counter() - t0:.1f} s: {out / 'packing.h5'}", file=sys.stderr)
    return out / "packing.h5"


def start_packing(packing, work, keep_history):
    """The packing both codes start from: a copy without tangential history unless asked."""
    path = work / "start.h5"
    shutil.copyfile(packing, path)
    with h5py.File(path, "r+") as f:
        pairs = int(f["contacts/pair"].shape[0])
        if not keep_history:
            for name in ("pair", "shear"):
                f["contacts"][name].resize(0, axis=0)
    return path, pairs


# ---------------------------------------------------------------- timed runs


class LoadSampler:
    """Samples the number of runnable tasks (/proc/loadavg, 4th field) while a run goes on.
    The count includes the sampler's own read and the measured program's threads."""

    def __init__(self, period=0.5):
        self.period, self.samples, self._stop = period, [], threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self):
        while not self._stop.is_set():
            try:
                self.samples.append(int(Path("/proc/loadavg").read_text().split()[3].split("/")[0]))
            except (OSError, ValueError, IndexError):
                pass
            self._stop.wait(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def timed(cmd, env, cwd=None):
    """Runs cmd; wall seconds, CPU seconds of the child processes, output, runnable tasks."""
    load1 = float(Path("/proc/loadavg").read_text().split()[0])
    with LoadSampler() as sampler:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)
        out, err = proc.communicate()
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        fail(f"{' '.join(map(str, cmd))} failed (status {proc.returncode}):\n{(out + err).strip()[-2000:]}")
    # RUSAGE_CHILDREN accumulates over every child waited for; the caller takes differences.
    return {"wall_s": wall, "stdout": out, "stderr": err, "load1_at_start": load1,
            "runnable_max": max(sampler.samples, default=None),
            "runnable_mean": statistics.fmean(sampler.samples) if sampler.samples else None}


def wait_for_idle(limit_s, quiet_s=3.0):
    """Waits (at most limit_s) until no other task has been runnable for quiet_s; returns the
    seconds waited. The runnable count of /proc/loadavg includes this process's read."""
    t0 = time.perf_counter()
    quiet_since = None
    while time.perf_counter() - t0 < limit_s:
        running = int(Path("/proc/loadavg").read_text().split()[3].split("/")[0])
        now = time.perf_counter()
        if running <= 1:
            quiet_since = quiet_since or now
            if now - quiet_since >= quiet_s:
                break
        else:
            quiet_since = None
        time.sleep(0.25)
    return time.perf_counter() - t0


def children_cpu():
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_tremor(tremor, scene_path, start, steps, thermo_every, threads, out_dir, kernels):
    cmd = [tremor, "run", str(scene_path), "--out", str(out_dir), "--threads", str(threads), "--kernels", kernels]
    for s in ("prepare.mode=file", f"prepare.packing={start}", f"time.steps={steps}",
              f"output.thermo_every={thermo_every}", f"sample.every={steps}", "output.checkpoint_every=0",
              "output.snapshot_every=0", "output.progress_interval=1e9"):
        cmd += ["--set", s]
    env = dict(os.environ, OMP_PROC_BIND="false", OMP_NUM_THREADS=str(threads))
    cpu0 = children_cpu()
    r = timed(cmd, env)
    r["cpu_s"] = children_cpu() - cpu0
    m = re.search(r"done: .* \+ (\d+) shear steps, (\d+) grains, (\S+) p-steps/s in the shear phase, (\d+) neighbour "
                  r"rebuilds", r["stderr"])
    if not m:
        fail(f"no 'done:' line in the output of {' '.join(cmd)}:\n{r['stderr'][-1000:]}")
    r["steps"], r["grains"], rate = int(m.group(1)), int(m.group(2)), float(m.group(3))
    r["rebuilds_reported"] = int(m.group(4))
    r["loop_s"] = r["grains"] * r["steps"] / rate  # the rate is printed to 3 digits
    r["physics"] = tremor_physics(out_dir / "run.h5")
    return r


def run_lammps(lmp, mpirun, input_dir, steps, ranks, log, extra=()):
    cmd = [lmp, "-in", "in.tremor", "-log", str(log), "-screen", "none", "-var", "steps", str(steps), *extra]
    if ranks > 1:
        launcher = [mpirun, "-np", str(ranks), "--bind-to", "none"]
        if os.geteuid() == 0:
            launcher.append("--allow-run-as-root")
        cmd = launcher + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cpu0 = children_cpu()
    r = timed(cmd, env, cwd=input_dir)
    r["cpu_s"] = children_cpu() - cpu0
    text = Path(log).read_text()
    m = re.search(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if not m:
        fail(f"no 'Loop time' line in {log}")
    r["loop_s"], r["steps"], r["grains"] = float(m.group(1)), int(m.group(3)), int(m.group(4))
    r["timing_breakdown_s"] = {sec: float(t) for sec, t in
                               re.findall(r"^(Pair|Neigh|Comm|Output|Modify|Other)\s*\|[^|]*\|\s*(\S+)", text, re.M)}
    builds = re.search(r"Neighbor list builds = (\d+)", text)
    r["rebuilds_reported"] = int(builds.group(1)) if builds else None
    neighbors = re.search(r"Total # of neighbors = (\d+)", text)
    r["neighbor_pairs_at_end"] = int(neighbors.group(1)) if neighbors else None
    dangerous = re.search(r"Dangerous builds = (\d+)", text)
    r["dangerous_builds"] = int(dangerous.group(1)) if dangerous else None
    version = re.search(r"^LAMMPS \((.*)\)", text, re.M)
    r["lammps_version"] = version.group(1) if version else None
    r["physics"] = lammps_physics(text)
    return r


# ---------------------------------------------------------------- physics


def tremor_physics(run_h5):
    run = tremor_io.load_run(run_h5)
    t, shear = run.thermo, run.shear
    step = np.asarray(t["step"])
    return {"step": step[shear] - step[~shear][-1],
            "fx": t["force_top"].component("x")[shear], "fz": t["force_top"].component("z")[shear],
            "ke": t["ke_translational"][shear], "ke_rot": t["ke_rotational"][shear], "z_top": t["z_top"][shear]}


def lammps_physics(log_text):
    rows, header = [], None
    for line in log_text.splitlines():
        words = line.split()
        if words[:2] == ["Step", "Time"]:
            header = words
            continue
        if header and line.startswith("Loop time"):
            break
        if header and len(words) == len(header):
            try:
                rows.append([float(w) for w in words])
            except ValueError:
                pass
    a = np.array(rows)
    col = {name: k for k, name in enumerate(header)}
    keep = a[:, 0] > 0  # the shear rows, as Tremor's phase 1
    return {"step": a[keep, col["Step"]].astype(np.int64), "fx": a[keep, col["f_top_contact[1]"]],
            "fz": a[keep, col["f_top_contact[3]"]], "ke": a[keep, col["c_ke_free"]],
            "ke_rot": a[keep, col["c_rot_free"]], "z_top": a[keep, col["c_z_top"]]}


def block_error(x, blocks=10):
    """Standard error of the mean from `blocks` consecutive block means (rows are correlated)."""
    n = len(x) // blocks
    if n == 0:
        return float("nan")
    means = [np.mean(x[k * n:(k + 1) * n]) for k in range(blocks)]
    return float(np.std(means, ddof=1) / math.sqrt(blocks))


def summarize_physics(p):
    mu = -p["fx"] / p["fz"]
    return {"rows": int(len(p["step"])), "mu_wall_ratio_of_means": float(-np.mean(p["fx"]) / np.mean(p["fz"])),
            "mu_wall_mean": float(np.mean(mu)), "mu_wall_mean_error": block_error(mu),
            "fz_mean": float(np.mean(p["fz"])), "ke_mean": float(np.mean(p["ke"])),
            "ke_mean_error": block_error(p["ke"]), "ke_rot_mean": float(np.mean(p["ke_rot"])),
            "z_top_mean": float(np.mean(p["z_top"])),
            "first_row": {"step": int(p["step"][0]), "fx": float(p["fx"][0]), "fz": float(p["fz"][0]),
                          "ke": float(p["ke"][0])}}


def compare_physics(a, b):
    """Differences of the run means (a - b), in units of their combined block error, and the
    relative difference of the first thermo row (where the trajectories are still close)."""
    def diff(key, err):
        d = a[key] - b[key]
        s = math.hypot(a[err], b[err])
        return {"difference": d, "relative": d / b[key], "in_errors": d / s if s > 0 else float("nan")}
    first = {q: (a["first_row"][q] - b["first_row"][q]) / abs(b["first_row"][q]) for q in ("fx", "fz", "ke")}
    return {"mu_wall": diff("mu_wall_mean", "mu_wall_mean_error"), "ke": diff("ke_mean", "ke_mean_error"),
            "mu_wall_ratio_of_means_difference": a["mu_wall_ratio_of_means"] - b["mu_wall_ratio_of_means"],
            "first_row_relative": first}


# ---------------------------------------------------------------- main


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--scene", default=str(SOURCE / "inputs/paper_novib.toml"), help="scene file (default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (repeatable)")
    ap.add_argument("--tremor", default=str(SOURCE / "build/openmp/tremor"), help="tremor executable (%(default)s)")
    ap.add_argument("--kernels", choices=("host", "portable"), default="host",
                    help="Tremor's kernel set for the timed runs (docs/gpu.md; default %(default)s)")
    ap.add_argument("--lmp", default="lmp", help="LAMMPS executable (default lmp, scripts/setup_lammps.sh)")
    ap.add_argument("--mpirun", default="mpirun", help="MPI launcher for the multi-rank LAMMPS runs")
    ap.add_argument("--steps", type=int, default=100000, help="shear steps of every timed run (default %(default)s)")
    ap.add_argument("--thermo-every", type=int, default=1000, help="steps between thermo rows on both sides")
    ap.add_argument("--repeats", type=int, default=3, help="repetitions of each configuration (default 3)")
    ap.add_argument("--threads", default="1,2", help="Tremor threads and LAMMPS MPI ranks to time (default 1,2)")
    ap.add_argument("--packing", help="start from this packing.h5 instead of preparing one")
    ap.add_argument("--keep-history", action="store_true",
                    help="keep the packing's tangential history on the Tremor side (LAMMPS starts without it)")
    ap.add_argument("--no-replica", dest="replica", action="store_false",
                    help="skip the untimed LAMMPS replica without spatial sort (the yardstick of the physics check)")
    ap.add_argument("--wait-idle", type=float, default=0, metavar="SECONDS",
                    help="before each timed run, wait up to SECONDS for 3 s without other runnable tasks (default 0)")
    ap.add_argument("--cpus", metavar="LIST",
                    help="run every timed run on these CPUs only (e.g. 0, or 0,1; default: wherever the kernel "
                         "puts them). The virtual CPUs of a shared machine can differ in speed by 1.5x, so "
                         "1-core comparisons should pin both codes to the same one")
    ap.add_argument("--work", help="directory for the runs (default: a fresh one under /tmp)")
    ap.add_argument("--out", help="results JSON (default bench/vs_lammps/results/<date>.json)")
    ap.add_argument("--report", metavar="JSON", help="only print the table of an earlier results file")
    a = ap.parse_args()
    if a.report:
        return report(a.report)

    cpus = None
    if a.cpus:
        try:
            cpus = sorted({int(c) for c in a.cpus.split(",")})
            os.sched_setaffinity(0, cpus)  # inherited by every run started from here
        except (ValueError, OSError) as e:
            fail(f"--cpus {a.cpus}: {e}")
        if any(c > len(cpus) for c in [int(t) for t in a.threads.split(",") if t.strip().isdigit()]):
            print(f"compare: note: --threads {a.threads} on --cpus {a.cpus}: more threads than CPUs", file=sys.stderr)
    tremor = shutil.which(a.tremor) or fail(f"--tremor {a.tremor}: not found (cmake --build build/openmp --target tremor)")
    lmp = shutil.which(a.lmp) or fail(f"--lmp {a.lmp}: not found (scripts/setup_lammps.sh installs it)")
    cores = [int(c) for c in a.threads.split(",")]
    mpirun = shutil.which(a.mpirun) if max(cores) > 1 else None
    if 1 not in cores:
        a.replica = False  # the replica is compared with the 1-rank runs
    if max(cores) > 1 and not mpirun:
        fail(f"--mpirun {a.mpirun}: not found (needed for LAMMPS with more than one rank)")
    if a.steps % a.thermo_every != 0:
        fail(f"--steps {a.steps} must be a multiple of --thermo-every {a.thermo_every}")
    work = Path(a.work) if a.work else Path(f"/tmp/tremor-lammps-{os.getpid()}")
    work.mkdir(parents=True, exist_ok=True)
    date = datetime.datetime.now().astimezone()
    out_json = Path(a.out) if a.out else HERE / "results" / f"{date:%Y-%m-%d}.json"

    scene_path, resolved, derived, sets = resolve_scene(tremor, a.scene, a.set, work)
    packing = Path(a.packing) if a.packing else prepare_packing(tremor, scene_path, work)
    start, history_pairs = start_packing(packing, work, a.keep_history)
    lammps_dir = work / "lammps"
    notes = []
    try:  # the data file holds no history either way
        conv = tremor_to_lammps.convert(str(start), str(scene_path), str(lammps_dir), a.steps, a.thermo_every,
                                        warn=notes.append)
    except tremor_to_lammps.InputError as e:
        fail(str(e))
    params, counts = conv["params"], conv["counts"]
    print(f"compare: {counts['atoms']} grains ({counts['free']} free + {counts['bottom']} + {counts['top']} wall), "
          f"dt {params['dt']!r}, {a.steps} steps per run, work directory {work}", file=sys.stderr)

    configs = []
    for c in cores:
        configs.append(("tremor", c))
        configs.append(("lammps", c))
    runs = []
    for rep in range(a.repeats):
        # Interleaved, and the order rotated each repetition, so slow spells of the shared
        # machine hit both codes alike.
        order = configs[rep % len(configs):] + configs[:rep % len(configs)]
        for code, c in order:
            tag = f"{code}-{c}-r{rep + 1}"
            waited = wait_for_idle(a.wait_idle) if a.wait_idle > 0 else 0.0
            if code == "tremor":
                r = run_tremor(tremor, scene_path, start, a.steps, a.thermo_every, c, work / tag, a.kernels)
            else:
                r = run_lammps(lmp, mpirun, lammps_dir, a.steps, c, work / f"{tag}.log")
            r.update(code=code, cores=c, repeat=rep + 1, waited_for_idle_s=waited,
                     psteps_per_s=r["grains"] * r["steps"] / r["loop_s"])
            r["psteps_per_s_per_core"] = r["psteps_per_s"] / c
            print(f"compare: {tag:12} {r['loop_s']:7.2f} s loop, {r['wall_s']:7.2f} s wall, {r['cpu_s']:7.2f} s CPU, "
                  f"{r['psteps_per_s']:.3g} p-steps/s, runnable tasks max {r['runnable_max']}", file=sys.stderr)
            runs.append(r)

    replica = None
    if a.replica:
        # The same LAMMPS run without its spatial sort: the force sums change in the last bits,
        # and the chaotic dynamics turns that into the spread that any two runs of the same
        # physics have. It measures how well two runs can agree at all.
        replica = run_lammps(lmp, mpirun, lammps_dir, a.steps, 1, work / "lammps-1-unsorted.log",
                             extra=("-var", "sort_every", "0"))
        print(f"compare: replica: LAMMPS, 1 rank, no spatial sort (untimed), {replica['loop_s']:.2f} s", file=sys.stderr)

    summary = rate_summary(runs, configs)
    for code, c in configs:
        first = next(r for r in runs if r["code"] == code and r["cores"] == c)
        summary[f"{code}-{c}"]["physics"] = summarize_physics(first["physics"])
    ratios = per_core_ratios(summary, cores)

    comparison = {}
    pairs = [(f"tremor-{c}", f"lammps-{c}") for c in cores]
    if len(cores) > 1:  # the same code at another core count: the spread of a chaotic trajectory
        pairs += [(f"tremor-{cores[0]}", f"tremor-{cores[1]}"), (f"lammps-{cores[0]}", f"lammps-{cores[1]}")]
    for x, y in pairs:
        comparison[f"{x} vs {y}"] = compare_physics(summary[x]["physics"], summary[y]["physics"])
    if replica:
        replica_physics = summarize_physics(replica["physics"])
        comparison["lammps-1 vs lammps-1-unsorted"] = compare_physics(summary["lammps-1"]["physics"],
                                                                     replica_physics)
        comparison["tremor-1 vs lammps-1-unsorted"] = compare_physics(summary["tremor-1"]["physics"],
                                                                     replica_physics)
    lammps_version = next((r["lammps_version"] for r in runs if r["code"] == "lammps"), None)
    result = {
        "format": "tremor-lammps-comparison", "format_version": 1, "date": date.isoformat(timespec="seconds"),
        "machine": {"nproc": os.cpu_count(), "cpu": cpu_model(), "cpus_pinned": cpus},
        "tremor_version": run_checked([tremor, "--version"]).stdout.strip(), "tremor_kernels": a.kernels,
        "lammps_version": lammps_version,
        "scene": str(a.scene), "overrides": sets, "packing": str(packing), "history_pairs_dropped":
            0 if a.keep_history else history_pairs,
        "grains": counts, "grains_counted": "free + wall grains on both sides",
        "dt": params["dt"], "gamma_n": params["gamma_n"], "wall_speed": params["wall_speed"],
        "pressure": params["pressure"], "top_mass": params["top_mass"], "skin": params["skin"],
        "steps": a.steps, "wait_idle_s": a.wait_idle, "thermo_every": a.thermo_every, "repeats": a.repeats, "converter_notes": notes,
        "summary": summary, "physics_comparison": comparison, "ratio_tremor_over_lammps_per_core": ratios,
        "runs": [{k: v for k, v in r.items() if k not in ("stdout", "stderr", "physics")} for r in runs],
    }
    out_json.parent.mkdir(parents=True, exist_ok=True)
    out_json.write_text(json.dumps(result, indent=2) + "\n")
    print_table(result, cores)
    print(f"\nwrote {out_json}")
    return 0


def rate_summary(runs, configs):
    """Medians over the repetitions: p-steps/s of the timed loop, and p-steps per CPU second
    of the whole process (startup and file output included), which a busy machine disturbs less
    for one core but which counts spinning threads or MPI polling for two."""
    summary = {}
    for code, c in configs:
        rs = [r for r in runs if r["code"] == code and r["cores"] == c]
        rates = [r["grains"] * r["steps"] / r["loop_s"] for r in rs]
        cpu_rates = [r["grains"] * r["steps"] / r["cpu_s"] for r in rs]
        summary[f"{code}-{c}"] = {"median_psteps_per_s": statistics.median(rates), "min": min(rates), "max": max(rates),
                                  "median_per_core": statistics.median(rates) / c,
                                  "median_psteps_per_cpu_s": statistics.median(cpu_rates)}
    return summary


def per_core_ratios(summary, cores):
    ratios = {f"{c}_core": summary[f"tremor-{c}"]["median_per_core"] / summary[f"lammps-{c}"]["median_per_core"]
              for c in cores}
    # Per core at the best setting of each code.
    best = lambda code: max(summary[f"{code}-{c}"]["median_per_core"] for c in cores)  # noqa: E731
    ratios["best_per_core"] = best("tremor") / best("lammps")
    ratios["per_cpu_second_1_core"] = (summary["tremor-1"]["median_psteps_per_cpu_s"] /
                                       summary["lammps-1"]["median_psteps_per_cpu_s"]) if 1 in cores else None
    return ratios


def report(path):
    """Prints the table of an earlier results file (rates recomputed from its runs)."""
    res = json.loads(Path(path).read_text())
    cores = sorted({r["cores"] for r in res["runs"]})
    configs = [(code, c) for c in cores for code in ("tremor", "lammps")]
    rates = rate_summary(res["runs"], configs)
    for key, s in rates.items():
        res["summary"][key].update(s)
    res["ratio_tremor_over_lammps_per_core"] = per_core_ratios(res["summary"], cores)
    print_table(res, cores)
    return 0


def cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def print_table(res, cores):
    g = res["grains"]
    print(f"Tremor {res['tremor_version']} vs LAMMPS {res['lammps_version']}: {g['atoms']} grains "
          f"({g['free']} free + {g['bottom'] + g['top']} wall, all counted), dt {res['dt']}, {res['steps']} steps, "
          f"{res['repeats']} repeats")
    print(f"{'run':7} {'cores':>5} {'p-steps/s median':>17} {'(min .. max)':>21} {'per core':>10} "
          f"{'per CPU s':>10} {'mean mu_wall':>16} {'mean KE_free':>20}")
    for key, s in res["summary"].items():
        code, c = key.split("-")
        ph = s["physics"]
        print(f"{code:7} {c:>5} {s['median_psteps_per_s']:17.3e} ({s['min']:.3e} .. {s['max']:.3e}) "
              f"{s['median_per_core']:10.3e} {s['median_psteps_per_cpu_s']:10.3e} "
              f"{ph['mu_wall_mean']:8.4f}+-{ph['mu_wall_mean_error']:.4f} "
              f"{ph['ke_mean']:11.4e}+-{ph['ke_mean_error']:.1e}")
    for key, c in res["physics_comparison"].items():
        f = c["first_row_relative"]
        print(f"{key}: mu_wall {c['mu_wall']['difference']:+.4f} ({c['mu_wall']['in_errors']:+.1f} errors), "
              f"KE {100 * c['ke']['relative']:+.1f}% ({c['ke']['in_errors']:+.1f} errors); first row: "
              f"F_x {100 * f['fx']:+.2f}%, F_z {100 * f['fz']:+.3f}%, KE {100 * f['ke']:+.2f}%")
    r = res["ratio_tremor_over_lammps_per_core"]
    print("Tremor/LAMMPS per core: " + ", ".join(f"{k.replace('_', ' ')} {v:.2f}" for k, v in r.items()
                                                 if v is not None))


if __name__ == "__main__":
    sys.exit(main())
