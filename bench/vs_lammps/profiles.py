#!/usr/bin/python3
"""Layer profiles and wall friction of Tremor and LAMMPS, sheared from the same packing.

    bench/vs_lammps/profiles.py [--scenes novib,gamma10] [--strain 20] [--from-strain 1]
        [--inertial-number 0.1] [--sample-every 500] [--blocks 10]
        [--tremor EXE] [--lmp EXE] [--work DIR] [--out JSON] [--figure PNG]
    bench/vs_lammps/profiles.py --report JSON [--figure PNG]

For each scene (inputs/quick.toml with the scene's overrides, contact.damping = "lammps"):

1. Resolves the scene as compare.py does (gamma_n for the scene's e_n, dt, wall speed and
   frequency pinned to explicit decimals), prepares the packing with `tremor run`
   (time.strain = 0) and drops its tangential history, so both codes start from one state.
2. Tremor: `tremor run` from that packing (prepare.mode = "file") for S steps, one layer
   sample and one particle snapshot every E steps (sample.every = output.snapshot_every = E);
   then `tremor analyze --from-strain F --blocks N`.
3. LAMMPS: the converter's input (tremor_to_lammps.py) for the same S steps, with a thermo
   row (the top wall's contact force) and a dump of every free grain (id, z, velocity, mass)
   every E steps: the same steps as Tremor's samples.
4. Bins the LAMMPS dumps into Tremor's layers (z0, h, offset, k_min, K from run.h5's
   /observables attributes; grains by centre), per sample: mass-weighted mean velocity u and
   number-averaged T_yy = <(v_y - u_y)^2>, Tremor's definitions (docs/output.md). The same
   binning of Tremor's own snapshots must reproduce its in-situ layers (checked each run).
5. Time averages over the same window (samples with Tremor's strain >= F, the same steps on
   both sides) with Tremor's block errors (N contiguous blocks, err = std(Q_b)/sqrt(N - 1);
   docs/analysis.md): u_x, T_yy, Theta = rho <T_yy> / p, the grain count per layer, and
   mu_wall = -<F_x>/<F_z> of the top wall. Tremor's side comes from its analysis.h5; the
   same Python statistics on Tremor's /observables must reproduce it (checked).
6. Per layer: the difference Tremor - LAMMPS in units of the combined error bar.

Writes the results JSON (default bench/vs_lammps/results/profiles-<date>.json) and the figure
(Theta(z) on a log scale and u_x(z), both codes; default: the JSON's name with .png). Tremor:
--tremor, else $TREMOR, else build/openmp/tremor; LAMMPS: --lmp, else $LMP, else lmp.
Method and results: bench/vs_lammps/README.md, docs/validation.md ("Tremor against LAMMPS").
"""
import argparse
import datetime
import json
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent.parent
sys.path.insert(0, str(HERE))
import compare  # noqa: E402
import tremor_to_lammps  # noqa: E402
import tremor_io  # noqa: E402  (python/ of this source tree, put on the path by tremor_to_lammps)

# The scenes: overrides of inputs/quick.toml (on top of --inertial-number and --set).
SCENES = {
    "novib": {"description": "no vibration", "sets": ["drive.gamma=0", "drive.amplitude=0"]},
    "gamma10": {"description": "vibrated bottom wall, Gamma = 10, A = 0.1 d",
                "sets": ["drive.gamma=10", "drive.amplitude=0.1"]},
    "gamma3": {"description": "vibrated bottom wall, Gamma = 3, A = 0.05 d (quick.toml's own drive)",
               "sets": ["drive.gamma=3", "drive.amplitude=0.05"]},
}
# Layers compared: a mean of at least this many grain centres per sample in both codes.
MIN_COUNT = 1.0


class ProfileError(Exception):
    """A run that cannot be compared: the message names the file or step."""


# ---------------------------------------------------------------- layers and statistics


class Layers:
    """Tremor's lab-frame layers (kernels/sample/layers.hpp): layer k (0 <= k < K) covers
    [z0 + offset + (k_min + k) h, z0 + offset + (k_min + k + 1) h); its centre relative to z0
    is offset + (k_min + k + 1/2) h."""

    def __init__(self, z0, h, offset, k_min, count):
        if not h > 0:
            raise ValueError(f"layer thickness {h} must be > 0")
        self.z0, self.h, self.offset, self.k_min, self.count = float(z0), float(h), float(offset), int(k_min), int(count)

    @classmethod
    def from_run(cls, run_h5):
        a = tremor_io.load_run(run_h5).observables.attrs
        return cls(a["z0"], a["layer_thickness"], a["layer_offset"], a["k_min"], a["layers"])

    def centres(self):
        return self.offset + (self.k_min + np.arange(self.count) + 0.5) * self.h

    def index(self, z):
        """The layer of each height z (absolute), -1 outside the layers."""
        k = np.floor((np.asarray(z, dtype=float) - self.z0 - self.offset) / self.h).astype(np.int64) - self.k_min
        return np.where((k >= 0) & (k < self.count), k, -1)

    def as_dict(self):
        return {"z0": self.z0, "h": self.h, "offset": self.offset, "k_min": self.k_min, "layers": self.count}


def bin_sample(layers, z, velocity, mass):
    """One sample's layer values, Tremor's definitions (docs/output.md): count (grain centres
    in the layer), velocity u = sum m v / sum m, temperature T_ab = sum (v_a - u_a)(v_b - u_b)
    / count in the order xx yy zz xy xz yz. An empty layer gives 0."""
    k = layers.index(z)
    inside = k >= 0
    k, v, m = k[inside], np.asarray(velocity, dtype=float)[inside], np.asarray(mass, dtype=float)[inside]
    K = layers.count
    count = np.bincount(k, minlength=K).astype(float)
    mass_sum = np.bincount(k, weights=m, minlength=K)
    momentum = np.stack([np.bincount(k, weights=m * v[:, a], minlength=K) for a in range(3)], axis=1)
    u = np.divide(momentum, mass_sum[:, None], out=np.zeros((K, 3)), where=mass_sum[:, None] > 0)
    dv = v - u[k]
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
    sums = np.stack([np.bincount(k, weights=dv[:, a] * dv[:, b], minlength=K) for a, b in pairs], axis=1)
    temperature = np.divide(sums, count[:, None], out=np.zeros((K, 6)), where=count[:, None] > 0)
    return {"count": count, "velocity": u, "temperature": temperature}


def bin_samples(layers, samples):
    """bin_sample over a list of (step, z, velocity, mass): arrays [S][K] and [S][K][c]."""
    binned = [bin_sample(layers, z, v, m) for _, z, v, m in samples]
    return {"step": np.array([s[0] for s in samples], dtype=np.int64),
            **{name: np.array([b[name] for b in binned]) for name in ("count", "velocity", "temperature")}}


def block_bounds(samples, blocks):
    """Tremor's blocks (analysis::Blocks): N = min(blocks, samples) contiguous blocks
    [b n / N, (b + 1) n / N)."""
    n = max(1, min(blocks, samples))
    return [(b * samples // n, (b + 1) * samples // n) for b in range(n)]


def block_error(block_values):
    """Standard error from per-block values (analysis::block_error): std over the blocks
    (1/N) / sqrt(N - 1), elementwise over the remaining axes; NaN with fewer than 2 blocks."""
    q = np.asarray(block_values, dtype=float)
    if q.shape[0] < 2:
        return np.full(q.shape[1:], np.nan)
    return np.std(q, axis=0) / math.sqrt(q.shape[0] - 1)


def block_estimate(series, function, blocks):
    """function of the window means (the value) and its block error: function evaluated on
    each block's means (Tremor's rule for derived quantities). series: a dict of arrays whose
    first axis is the sample, or a list of such dicts, one per independent run of the same
    physics: then the value is function of the runs' mean window means, and the error comes
    from the blocks of all runs together (`blocks` per run)."""
    runs = series if isinstance(series, list) else [series]
    per_run, per_block = [], []
    for run in runs:
        n = len(next(iter(run.values())))
        if n == 0:
            raise ProfileError("no samples in the window")
        means = lambda lo, hi: {k: np.mean(v[lo:hi], axis=0) for k, v in run.items()}  # noqa: E731
        per_run.append(means(0, n))
        per_block += [function(means(lo, hi)) for lo, hi in block_bounds(n, blocks)]
    value = function({k: np.mean([m[k] for m in per_run], axis=0) for k in per_run[0]})
    return np.asarray(value, dtype=float), block_error(per_block)


def profile_statistics(binned, blocks, density, pressure):
    """Time-averaged layer profiles with block errors: count, u_x, T_yy and
    Theta = rho <T_yy> / p. binned: bin_samples' arrays, or a list of them (runs pooled)."""
    runs = binned if isinstance(binned, list) else [binned]
    series = [{"count": b["count"], "u_x": b["velocity"][:, :, 0], "T_yy": b["temperature"][:, :, 1]} for b in runs]
    out = {}
    for name in ("count", "u_x", "T_yy"):
        out[name], out[f"{name}_error"] = block_estimate(series, lambda m, n=name: m[n], blocks)
    out["Theta"], out["Theta_error"] = block_estimate(series, lambda m: density * m["T_yy"] / pressure, blocks)
    return out


def mu_wall_statistics(force_x, force_z, blocks):
    """mu_wall = -<F_x>/<F_z> of the top wall over the window, with its block error; lists of
    arrays pool runs as in block_estimate."""
    if isinstance(force_x, list):
        series = [{"fx": np.asarray(x), "fz": np.asarray(z)} for x, z in zip(force_x, force_z)]
    else:
        series = {"fx": np.asarray(force_x), "fz": np.asarray(force_z)}
    value, error = block_estimate(series, lambda m: -m["fx"] / m["fz"], blocks)
    return float(value), float(error)


def difference_in_errors(a, a_error, b, b_error):
    """(a - b) / sqrt(a_error^2 + b_error^2), elementwise; NaN where the combined error is 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    combined = np.hypot(a_error, b_error)
    return np.divide(a - b, combined, out=np.full(np.shape(a), np.nan), where=combined > 0)


# ---------------------------------------------------------------- reading the runs


def read_lammps_dump(path):
    """The snapshots of a `dump custom ... id z vx vy vz mass` text file:
    a list of (step, z [n], velocity [n][3], mass [n])."""
    lines = Path(path).read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        if lines[i] != "ITEM: TIMESTEP":
            raise ProfileError(f"{path}: line {i + 1}: expected 'ITEM: TIMESTEP', found {lines[i][:40]!r}")
        step = int(lines[i + 1])
        n = int(lines[i + 3])
        header = lines[i + 8].split()
        if header[:2] != ["ITEM:", "ATOMS"]:
            raise ProfileError(f"{path}: line {i + 9}: expected 'ITEM: ATOMS', found {lines[i + 8][:40]!r}")
        columns = header[2:]
        want = ["z", "vx", "vy", "vz", "mass"]
        if any(c not in columns for c in want):
            raise ProfileError(f"{path}: the dump has columns {columns}, needs {want}")
        rows = np.array(" ".join(lines[i + 9:i + 9 + n]).split(), dtype=float).reshape(n, len(columns))
        col = {c: rows[:, columns.index(c)] for c in columns}
        out.append((step, col["z"], np.stack([col["vx"], col["vy"], col["vz"]], axis=1), col["mass"]))
        i += 9 + n
    return out


def read_tremor_snapshots(run_h5, packing_h5):
    """Tremor's particle snapshots (free grains only, species 2) with the packing's masses:
    a list of (step, z, velocity, mass)."""
    grains = tremor_io.load_packing(packing_h5).grains
    mass_of = dict(zip(np.asarray(grains["id"]).tolist(), np.asarray(grains["mass"]).tolist()))
    snapshots = tremor_io.load_run(run_h5).snapshots
    if snapshots is None:
        raise ProfileError(f"{run_h5}: no /particles/all (output.snapshot_every = 0?)")
    out = []
    for s in range(len(snapshots)):
        frame = snapshots.frame(s)
        free = frame["species"] == 2
        ids = frame["id"][free]
        out.append((frame["step"], frame["position"][free, 2], frame["velocity"][free],
                    np.array([mass_of[int(i)] for i in ids])))
    return out


def read_tremor_observables(run_h5):
    o = tremor_io.load_run(run_h5).observables
    return {name: np.asarray(o[path]) for name, path in (
        ("step", "step"), ("strain", "strain"), ("force_top", "walls/force_top"), ("z_top", "walls/z_top"),
        ("count", "layers/count"), ("velocity", "layers/velocity"), ("temperature", "layers/temperature"))}


def read_tremor_analysis(analysis_h5):
    a = tremor_io.load_analysis(analysis_h5)
    prof = {k: np.asarray(a.profiles[k]) for k in ("z", "count", "count_error", "u_x", "u_x_error", "T_yy",
                                                     "T_yy_error", "Theta", "Theta_error")}
    return prof, dict(a.global_), dict(a.window), np.asarray(a.groups["window/sample_index"])


# ---------------------------------------------------------------- runs


def niced(cmd):
    return ["nice", "-n", "5", *map(str, cmd)] if shutil.which("nice") else list(map(str, cmd))


def run_timed(cmd, cwd=None, env=None):
    """Runs cmd (niced); returns wall and CPU seconds (user + sys of the children)."""
    cpu0, t0 = compare.children_cpu(), time.perf_counter()
    r = subprocess.run(niced(cmd), capture_output=True, text=True, cwd=cwd, env=env)
    wall, cpu = time.perf_counter() - t0, compare.children_cpu() - cpu0
    if r.returncode != 0:
        raise ProfileError(f"{' '.join(map(str, cmd))} failed (status {r.returncode}):\n"
                           f"{(r.stdout + r.stderr).strip()[-2000:]}")
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "stdout": r.stdout, "stderr": r.stderr}


# Relative change of the free grains' start velocities for Tremor's replica: far above
# round-off, far below anything physical; the chaotic dynamics makes it a second trajectory.
REPLICA_VELOCITY_CHANGE = 1e-12


def replica_packing(start, path):
    """A copy of the start packing with every free grain's velocity times (1 + 1e-12)."""
    shutil.copyfile(start, path)
    with h5py.File(path, "r+") as f:
        free = f["grains/type"][()] == 2
        v = f["grains/velocity"][()]
        v[free] *= 1 + REPLICA_VELOCITY_CHANGE
        f["grains/velocity"][...] = v
    return path


def run_scene(name, a, tremor, lmp, work):
    scene = SCENES[name]
    work.mkdir(parents=True, exist_ok=True)
    sets = [f"drive.inertial_number={a.inertial_number!r}", *scene["sets"], f"time.strain={a.strain!r}", *a.set]
    t0 = time.perf_counter()
    state_file = work / "runs.json"
    previous = json.loads(state_file.read_text()) if state_file.exists() else None
    state_file.unlink(missing_ok=True)  # written again once every run is complete
    scene_path, resolved, derived, overrides = compare.resolve_scene(tremor, a.scene, sets, work)
    E = a.sample_every
    steps = int(math.ceil(derived["shear steps"] / E)) * E
    state = {"scene": scene_path.read_text(), "steps": steps, "sample_every": E, "replica": a.replica,
             "tremor": str(Path(tremor).resolve()), "lmp": str(Path(lmp).resolve())}
    reuse = a.reuse and previous is not None and {k: previous.get(k) for k in state} == state
    # CPU seconds of every run, those of reused runs as measured when they ran.
    cpu = dict(previous.get("cpu_s", {})) if reuse else {}
    packing = work / "prepare" / "packing.h5"
    if not (reuse and packing.exists()):
        if packing.parent.exists():
            shutil.rmtree(packing.parent)  # an earlier preparation in this work directory
        cpu0 = compare.children_cpu()
        packing = compare.prepare_packing(tremor, scene_path, work)
        cpu["prepare"] = round(compare.children_cpu() - cpu0, 2)
    start, history_pairs = compare.start_packing(packing, work, keep_history=False)
    log(f"{name}: {steps} shear steps (strain about {a.strain}), a sample every {E} steps, work directory {work}"
        + (" (reusing the finished runs there)" if reuse else ""))

    tremor_runs = [("tremor", start)]
    if a.replica:
        tremor_runs.append(("tremor-replica", replica_packing(start, work / "start-replica.h5")))
    tremor_dirs = []
    for tag, packing_file in tremor_runs:
        out = work / tag
        tremor_dirs.append(out)
        if not (reuse and (out / "final.h5").exists()):
            cmd = [tremor, "run", scene_path, "--out", out, "--threads", "1", "--quiet", "--overwrite"]
            for setting in ("prepare.mode=file", f"prepare.packing={packing_file}", f"time.steps={steps}",
                            f"sample.every={E}", f"output.snapshot_every={E}", f"output.thermo_every={E}",
                            "output.checkpoint_every=0"):
                cmd += ["--set", setting]
            r = run_timed(cmd, env=dict(os.environ, OMP_PROC_BIND="false", OMP_NUM_THREADS="1"))
            cpu[tag] = r["cpu_s"]
            log(f"{name}: {tag}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU")
        r = run_timed([tremor, "analyze", out, "--from-strain", repr(a.from_strain), "--blocks", str(a.blocks)])
        cpu[f"{tag} analyze"] = r["cpu_s"]

    lammps_dir = work / "lammps"
    notes = []
    try:
        conv = tremor_to_lammps.convert(str(start), str(scene_path), str(lammps_dir), steps, E, warn=notes.append,
                                        dump_every=E)
    except tremor_to_lammps.InputError as e:
        raise ProfileError(str(e)) from None
    lammps_runs = [("lammps", lammps_dir, ())]
    if a.replica:
        # The same LAMMPS input without its spatial sort: only the order of the force sums
        # changes, which the chaotic dynamics turns into a second trajectory of the same physics.
        replica_dir = work / "lammps-replica"
        replica_dir.mkdir(exist_ok=True)
        for f in ("data.tremor", "in.tremor"):
            shutil.copyfile(lammps_dir / f, replica_dir / f)
        lammps_runs.append(("lammps-replica", replica_dir, ("-var", "sort_every", "0")))
    for tag, directory, extra in lammps_runs:
        log_file = directory / "log.lammps"
        if reuse and log_file.exists() and "Loop time" in log_file.read_text():
            continue
        r = run_timed([lmp, "-in", "in.tremor", "-log", "log.lammps", "-screen", "none", *extra], cwd=directory,
                      env=dict(os.environ, OMP_NUM_THREADS="1"))
        cpu[tag] = r["cpu_s"]
        log(f"{name}: {tag}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU")
    state_file.write_text(json.dumps(dict(state, cpu_s=cpu)) + "\n")

    result = measure(name, scene, a, resolved, conv["params"], tremor_dirs, [start] + [p for _, p in tremor_runs[1:]],
                     [d for _, d, _ in lammps_runs])
    version = re.search(r"^LAMMPS \((.*)\)", (lammps_dir / "log.lammps").read_text(), re.M)
    result.update(lammps_version=version.group(1) if version else None, overrides=overrides, steps=steps,
                  sample_every=E, history_pairs_dropped=history_pairs, grains=conv["counts"],
                  dt=conv["params"]["dt"], gamma_n=conv["params"]["gamma_n"],
                  wall_speed=conv["params"]["wall_speed"], frequency=conv["params"]["frequency"],
                  amplitude=conv["params"]["amplitude"], converter_notes=notes, cpu_s=cpu,
                  wall_s_scene=round(time.perf_counter() - t0, 1))
    return result


def tremor_raw(run_h5, sample_index):
    """One Tremor run's samples in the window: layers, top-wall force and height."""
    obs = read_tremor_observables(run_h5)
    return {"step": obs["step"][sample_index],
            "binned": {q: obs[q][sample_index] for q in ("count", "velocity", "temperature")},
            "fx": obs["force_top"][sample_index, 0], "fz": obs["force_top"][sample_index, 2],
            "z_top": obs["z_top"][sample_index]}


def lammps_raw(lammps_dir, steps_window, layers):
    """One LAMMPS run's samples at the window's steps: its dump binned into the layers, and
    the top-wall force and height of its thermo rows."""
    dump = {s[0]: s for s in read_lammps_dump(lammps_dir / "free.dump")}
    missing = [int(s) for s in steps_window if int(s) not in dump]
    if missing:
        raise ProfileError(f"{lammps_dir / 'free.dump'}: no dump at steps {missing[:5]} of the window")
    thermo = compare.lammps_physics((lammps_dir / "log.lammps").read_text())
    row = {int(s): k for k, s in enumerate(thermo["step"])}
    missing = [int(s) for s in steps_window if int(s) not in row]
    if missing:
        raise ProfileError(f"{lammps_dir / 'log.lammps'}: no thermo row at steps {missing[:5]} of the window")
    idx = np.array([row[int(s)] for s in steps_window])
    return {"step": np.asarray(steps_window), "binned": bin_samples(layers, [dump[int(s)] for s in steps_window]),
            "fx": thermo["fx"][idx], "fz": thermo["fz"][idx], "z_top": thermo["z_top"][idx]}


def side_statistics(raws, blocks, density, pressure, gap_offset):
    """Profiles, mu_wall and gap H = <z_top> - gap_offset of one run or several pooled."""
    gap = block_estimate([{"z": r["z_top"]} for r in raws], lambda m: m["z"] - gap_offset, blocks)
    return {"profiles": profile_statistics([r["binned"] for r in raws], blocks, density, pressure),
            "mu_wall": mu_wall_statistics([r["fx"] for r in raws], [r["fz"] for r in raws], blocks),
            "gap": (float(gap[0]), float(gap[1]))}


def compare_sides(a, b, z, names=("tremor", "lammps")):
    """Per-layer records of a against b (layers where both have >= MIN_COUNT grains), their
    differences in combined error bars, and a summary per quantity."""
    pa, pb = a["profiles"], b["profiles"]
    compared = (pa["count"] >= MIN_COUNT) & (pb["count"] >= MIN_COUNT)
    rows = []
    for k in np.flatnonzero(compared):
        rec = {"layer": int(k), "z": float(z[k])}
        for q in ("count", "u_x", "T_yy", "Theta"):
            va, ea, vb, eb = (float(pa[q][k]), float(pa[q + "_error"][k]), float(pb[q][k]), float(pb[q + "_error"][k]))
            rec[q] = {names[0]: va, f"{names[0]}_error": ea, names[1]: vb, f"{names[1]}_error": eb,
                      "difference_in_errors": float(difference_in_errors(va, ea, vb, eb)),
                      "relative_difference": va / vb - 1 if vb != 0 else None}
        rows.append(rec)

    def agreement(q):
        zs = np.array([r[q]["difference_in_errors"] for r in rows])
        zs = zs[np.isfinite(zs)]
        rel = np.array([r[q]["relative_difference"] for r in rows if r[q]["relative_difference"] is not None])
        return {"layers": int(len(zs)), "chi2": float(np.sum(zs**2)), "max_abs": float(np.max(np.abs(zs))),
                "within_1": int(np.sum(np.abs(zs) <= 1)), "within_2": int(np.sum(np.abs(zs) <= 2)),
                "mean": float(np.mean(zs)), "mean_relative_difference": float(np.mean(rel)),
                "max_abs_relative_difference": float(np.max(np.abs(rel)))}

    (ma, mea), (mb, meb) = a["mu_wall"], b["mu_wall"]
    (ga, gea), (gb, geb) = a["gap"], b["gap"]
    return {
        "mu_wall": {names[0]: ma, f"{names[0]}_error": mea, names[1]: mb, f"{names[1]}_error": meb,
                    "difference_in_errors": float(difference_in_errors(ma, mea, mb, meb))},
        "gap": {names[0]: ga, f"{names[0]}_error": gea, names[1]: gb, f"{names[1]}_error": geb,
                "difference_in_errors": float(difference_in_errors(ga, gea, gb, geb))},
        "profiles": rows, "agreement": {q: agreement(q) for q in ("u_x", "Theta", "count")}}


def measure(name, scene, a, resolved, params, tremor_dirs, tremor_packings, lammps_dirs):
    """Tremor against LAMMPS over the same window (all runs of each code pooled), the first
    runs alone, each code against its own replica, and the self-checks of the measurement."""
    run_h5, analysis_h5 = tremor_dirs[0] / "run.h5", tremor_dirs[0] / "analysis.h5"
    layers = Layers.from_run(run_h5)
    density = float(resolved["grains"]["density"])
    pressure = params["pressure"]
    gap_offset = 0.5 * float(resolved["walls"]["diameter"]) + layers.z0
    prof, glob, window, sample_index = read_tremor_analysis(analysis_h5)
    tremor = [tremor_raw(d / "run.h5", sample_index) for d in tremor_dirs]
    steps_window = tremor[0]["step"]
    for d, r in zip(tremor_dirs[1:], tremor[1:]):
        if not np.array_equal(r["step"], steps_window):
            raise ProfileError(f"{d / 'run.h5'}: other sample steps than {run_h5}")
    lammps = [lammps_raw(d, steps_window, layers) for d in lammps_dirs]

    # Check 1: the Python binning of Tremor's own snapshots gives its in-situ layers.
    binning_check = {"samples": 0, "count": 0.0, "velocity": 0.0, "temperature": 0.0}
    for d, packing in zip(tremor_dirs, tremor_packings):
        obs = read_tremor_observables(d / "run.h5")
        sample_steps = set(obs["step"].tolist())
        binned = bin_samples(layers, [s for s in read_tremor_snapshots(d / "run.h5", packing) if s[0] in sample_steps])
        rows = np.searchsorted(obs["step"], binned["step"])
        binning_check["samples"] += int(len(rows))
        for q in ("count", "velocity", "temperature"):
            ref = obs[q][rows]
            scale = max(float(np.max(np.abs(ref))), 1e-300)
            binning_check[q] = max(binning_check[q], float(np.max(np.abs(binned[q] - ref)) / scale))

    # Check 2: the Python statistics on Tremor's /observables give its analysis.h5.
    mine = side_statistics(tremor[:1], a.blocks, density, pressure, gap_offset)
    stats_check = {}
    for q in ("u_x", "T_yy", "count"):
        for suffix in ("", "_error"):
            ref, got = prof[q + suffix], mine["profiles"][q + suffix]
            finite = np.isfinite(ref)
            scale = max(float(np.max(np.abs(ref[finite]))), 1e-300)
            stats_check[q + suffix] = float(np.max(np.abs(got[finite] - ref[finite])) / scale)
    for k, key in enumerate(("mu_wall", "mu_wall_error")):
        stats_check[key] = abs(mine["mu_wall"][k] - float(glob[key])) / abs(float(glob["mu_wall"]))
    for k, key in enumerate(("gap", "gap_error")):
        stats_check[key] = abs(mine["gap"][k] - float(glob[key])) / abs(float(glob["gap"]))

    # Tremor's first run from its own analysis.h5, Theta with the imposed p as for LAMMPS.
    tremor_profiles = {k: prof[k] for k in ("count", "count_error", "u_x", "u_x_error", "T_yy", "T_yy_error")}
    tremor_profiles["Theta"] = density * prof["T_yy"] / pressure
    tremor_profiles["Theta_error"] = density * prof["T_yy_error"] / pressure
    tremor_first = {"profiles": tremor_profiles, "mu_wall": (float(glob["mu_wall"]), float(glob["mu_wall_error"])),
                    "gap": (float(glob["gap"]), float(glob["gap_error"]))}
    stats = lambda raws: side_statistics(raws, a.blocks, density, pressure, gap_offset)  # noqa: E731
    lammps_first = stats(lammps[:1])
    result = {
        "scene": name, "description": scene["description"], "base_scene": str(a.scene),
        "pressure": pressure, "density": density, "layers": layers.as_dict(),
        "runs_per_code": len(tremor),
        "window": {"from_strain": a.from_strain, "samples": int(len(sample_index)), "blocks": a.blocks,
                   "blocks_pooled": a.blocks * len(tremor),
                   "strain_first": float(window["strain_first"]), "strain_last": float(window["strain_last"]),
                   "step_first": int(steps_window[0]), "step_last": int(steps_window[-1]),
                   "vibration_periods": float(window["vibration_periods"])},
    }
    if len(tremor) > 1:
        # The headline: both runs of each code pooled (2 x blocks block values per code).
        result.update(compare_sides(stats(tremor), stats(lammps), prof["z"]))
        result["first_runs"] = compare_sides(tremor_first, lammps_first, prof["z"])
        result["same_code"] = {
            "tremor": compare_sides(tremor_first, stats(tremor[1:]), prof["z"], names=("run1", "run2")),
            "lammps": compare_sides(lammps_first, stats(lammps[1:]), prof["z"], names=("run1", "run2"))}
    else:
        result.update(compare_sides(tremor_first, lammps_first, prof["z"]))
    for rec in result["profiles"]:
        k = rec["layer"]
        rec["Theta_sigma_zz_tremor_run1"] = {"value": float(prof["Theta"][k]), "error": float(prof["Theta_error"][k])}
    # How far the errors are from converged: err with 4 blocks / err with --blocks, median over
    # the compared layers (about 1 when the blocks are longer than the correlation time).
    compared = [rec["layer"] for rec in result["profiles"]]
    result["error_growth_4_blocks"] = {}
    for code, raws in (("tremor", tremor), ("lammps", lammps)):
        coarse = profile_statistics(raws[0]["binned"], 4, density, pressure)
        fine = profile_statistics(raws[0]["binned"], a.blocks, density, pressure)
        result["error_growth_4_blocks"][code] = {
            q: float(np.median(coarse[q + "_error"][compared] / fine[q + "_error"][compared]))
            for q in ("count", "u_x", "Theta")}
    result["checks"] = {"binning_of_tremor_snapshots_max_relative": binning_check,
                        "statistics_vs_analysis_h5_max_relative": stats_check}
    return result


# ---------------------------------------------------------------- report and figure


def print_agreement(agreement, indent="  "):
    for q, ag in agreement.items():
        print(f"{indent}{q}: chi2 {ag['chi2']:.1f} over {ag['layers']} layers, |diff| <= 1 error in {ag['within_1']}, "
              f"<= 2 in {ag['within_2']}, max {ag['max_abs']:.2f}, mean {ag['mean']:+.2f}; relative: mean "
              f"{100 * ag['mean_relative_difference']:+.1f}%, max |.| {100 * ag['max_abs_relative_difference']:.1f}%")


def print_report(res):
    print(f"Tremor {res['tremor_version']} vs LAMMPS {res['lammps_version']}; 1 thread / 1 rank each, shared machine")
    for s in res["scenes"]:
        w, m, g = s["window"], s["mu_wall"], s["gap"]
        print(f"\n{s['scene']}: {s['description']}; {s['grains']['free']} free grains, dt {s['dt']}, "
              f"{s['steps']} steps, window strain {w['strain_first']:.3g}..{w['strain_last']:.3g} "
              f"({w['samples']} samples, {w['blocks']} blocks)")
        print(f"  mu_wall: Tremor {m['tremor']:.4f} +- {m['tremor_error']:.4f}, LAMMPS {m['lammps']:.4f} +- "
              f"{m['lammps_error']:.4f} ({m['difference_in_errors']:+.2f} errors)")
        print(f"  gap H:   Tremor {g['tremor']:.4f} +- {g['tremor_error']:.4f}, LAMMPS {g['lammps']:.4f} +- "
              f"{g['lammps_error']:.4f} ({g['difference_in_errors']:+.2f} errors)")
        print(f"  {'z':>5} {'count T':>8} {'count L':>8} {'u_x Tremor':>20} {'u_x LAMMPS':>20} {'diff':>6} "
              f"{'Theta Tremor':>20} {'Theta LAMMPS':>20} {'diff':>6}")
        for r in s["profiles"]:
            u, t = r["u_x"], r["Theta"]
            print(f"  {r['z']:5.1f} {r['count']['tremor']:8.2f} {r['count']['lammps']:8.2f} "
                  f"{u['tremor']:10.3e}+-{u['tremor_error']:8.1e} {u['lammps']:10.3e}+-{u['lammps_error']:8.1e} "
                  f"{u['difference_in_errors']:+6.2f} {t['tremor']:10.3e}+-{t['tremor_error']:8.1e} "
                  f"{t['lammps']:10.3e}+-{t['lammps_error']:8.1e} {t['difference_in_errors']:+6.2f}")
        pooled = f", {s['runs_per_code']} runs of each code pooled" if s["runs_per_code"] > 1 else ""
        print(f"  Tremor vs LAMMPS{pooled} (differences in combined error bars, per layer):")
        print_agreement(s["agreement"], "    ")
        if "first_runs" in s:
            f = s["first_runs"]
            print(f"  first runs only: mu_wall {f['mu_wall']['difference_in_errors']:+.2f} errors, "
                  f"gap {f['gap']['difference_in_errors']:+.2f}")
            print_agreement(f["agreement"], "    ")
        for code, r in s.get("same_code", {}).items():
            print(f"  {code} run 1 vs run 2 (same physics): mu_wall {r['mu_wall']['difference_in_errors']:+.2f} "
                  f"errors, gap {r['gap']['difference_in_errors']:+.2f}")
            print_agreement(r["agreement"], "    ")
        growth = "; ".join(f"{code} " + ", ".join(f"{q} {v:.2f}" for q, v in g.items())
                           for code, g in s["error_growth_4_blocks"].items())
        print(f"  error with 4 blocks / with {w['blocks']} (median over the layers): {growth}")
        c = s["checks"]
        binning = max(v for k, v in c["binning_of_tremor_snapshots_max_relative"].items() if k != "samples")
        stats = max(c["statistics_vs_analysis_h5_max_relative"].values())
        print(f"  checks: Python binning of Tremor's snapshots vs its in-situ layers, max rel. {binning:.1e}; "
              f"Python statistics vs analysis.h5, max rel. {stats:.1e}")
        print(f"  CPU s: {s['cpu_s']}")


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = res["scenes"]
    fig, axes = plt.subplots(len(scenes), 2, figsize=(9, 3.6 * len(scenes)), squeeze=False)
    for row, s in zip(axes, scenes):
        z = np.array([r["z"] for r in s["profiles"]])
        for code, style in (("tremor", dict(marker="o", color="C0")), ("lammps", dict(marker="s", color="C3",
                                                                                        mfc="none"))):
            label = "Tremor" if code == "tremor" else "LAMMPS"
            for ax, q in zip(row, ("Theta", "u_x")):
                y = np.array([r[q][code] for r in s["profiles"]])
                e = np.array([r[q][code + "_error"] for r in s["profiles"]])
                ax.errorbar(z + (0.06 if code == "lammps" else 0), y, yerr=e, ls="-", lw=1, ms=4, capsize=2,
                            label=label, **style)
        m = s["mu_wall"]
        row[0].set_yscale("log")
        row[0].set_ylabel(r"$\Theta = \rho\, T_{yy} / p$")
        row[0].set_title(textwrap.fill(f"{s['scene']}: {s['description']}", 55), fontsize=9)
        row[1].set_ylabel(r"$u_x$ [d/$\tau$]")
        row[1].set_title(f"$\\mu_{{wall}}$: Tremor {m['tremor']:.3f}$\\pm${m['tremor_error']:.3f}, "
                         f"LAMMPS {m['lammps']:.3f}$\\pm${m['lammps_error']:.3f}", fontsize=9)
        for ax in row:
            ax.set_xlabel("z [d] (from the mean bottom-wall surface)")
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
    runs = max(s.get("runs_per_code", 1) for s in scenes)
    fig.suptitle(f"Tremor vs LAMMPS from the same packing, {runs} run{'s' if runs > 1 else ''} per code"
                 f"{' pooled' if runs > 1 else ''}; block errors", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


# ---------------------------------------------------------------- main


def log(message):
    print(f"profiles: {message}", file=sys.stderr, flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--scene", default=str(SOURCE / "inputs/quick.toml"), help="base scene (default %(default)s)")
    ap.add_argument("--scenes", default="novib,gamma10",
                    help=f"comma-separated scenes out of {', '.join(SCENES)} (default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="further override for every scene (repeatable)")
    ap.add_argument("--inertial-number", type=float, default=0.1, help="I_wall of every scene (default %(default)s)")
    ap.add_argument("--strain", type=float, default=20.0, help="shear strain of the runs (default %(default)s)")
    ap.add_argument("--from-strain", type=float, default=1.0, help="start of the window (default %(default)s)")
    ap.add_argument("--sample-every", type=int, default=500, help="steps between samples (default %(default)s)")
    ap.add_argument("--blocks", type=int, default=10, help="blocks for the errors (default %(default)s)")
    ap.add_argument("--tremor", default=os.environ.get("TREMOR", str(SOURCE / "build/openmp/tremor")),
                    help="tremor executable (default $TREMOR, else build/openmp/tremor)")
    ap.add_argument("--lmp", default=os.environ.get("LMP", "lmp"), help="LAMMPS executable (default $LMP, else lmp)")
    ap.add_argument("--no-replica", dest="replica", action="store_false",
                    help="one run per code instead of two (the second: Tremor from the packing with the free "
                         "grains' velocities times 1 + 1e-12, LAMMPS without spatial sort)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep the finished runs of an earlier call with the same --work, resolved scenes, "
                         "steps, sample interval and executables; only measure again")
    ap.add_argument("--work", help="directory for the runs (default: a fresh one under /tmp)")
    ap.add_argument("--out", help="results JSON (default bench/vs_lammps/results/profiles-<date>.json)")
    ap.add_argument("--figure", help="PNG of Theta(z) and u_x(z) (default: the JSON's path with .png)")
    ap.add_argument("--report", metavar="JSON", help="print (and with --figure draw) an earlier result only")
    a = ap.parse_args()
    if a.report:
        res = json.loads(Path(a.report).read_text())
        print_report(res)
        if a.figure:
            plot(res, a.figure)
        return 0

    names = [n for n in a.scenes.split(",") if n]
    unknown = [n for n in names if n not in SCENES]
    if unknown or not names:
        return usage_error(f"--scenes {a.scenes}: unknown scene(s) {unknown}; choose from {', '.join(SCENES)}")
    if a.sample_every <= 0 or a.blocks < 2 or not a.strain > a.from_strain:
        return usage_error("need --sample-every > 0, --blocks >= 2 and --strain > --from-strain")
    tremor = shutil.which(a.tremor)
    if not tremor:
        return usage_error(f"--tremor {a.tremor}: not found (cmake --build build/openmp --target tremor)")
    lmp = shutil.which(a.lmp)
    if not lmp:
        return usage_error(f"--lmp {a.lmp}: not found (scripts/setup_lammps.sh installs it)")
    work = Path(a.work) if a.work else Path(f"/tmp/tremor-profiles-{os.getpid()}")
    date = datetime.datetime.now().astimezone()
    out_json = Path(a.out) if a.out else HERE / "results" / f"profiles-{date:%Y-%m-%d}.json"
    figure = Path(a.figure) if a.figure else out_json.with_suffix(".png")

    try:
        scenes = [run_scene(n, a, tremor, lmp, work / n) for n in names]
    except (ProfileError, tremor_to_lammps.InputError) as e:
        print(f"profiles: error: {e}", file=sys.stderr)
        return 1
    lammps_version = next((s["lammps_version"] for s in scenes if s["lammps_version"]), None)
    res = {"format": "tremor-lammps-profiles", "format_version": 1, "date": date.isoformat(timespec="seconds"),
           "machine": {"nproc": os.cpu_count(), "cpu": compare.cpu_model(), "shared": True},
           "tremor": tremor, "tremor_version": subprocess.run([tremor, "--version"], capture_output=True,
                                                              text=True).stdout.strip(),
           "lammps_version": lammps_version,
           "settings": {"inertial_number": a.inertial_number, "strain": a.strain, "from_strain": a.from_strain,
                        "sample_every": a.sample_every, "blocks": a.blocks, "min_count": MIN_COUNT,
                        "threads": 1, "extra_sets": a.set, "replica": a.replica},
           "scenes": scenes}
    out_json.parent.mkdir(parents=True, exist_ok=True)
    out_json.write_text(json.dumps(res, indent=1) + "\n")
    plot(res, figure)
    print_report(res)
    print(f"\nwrote {out_json} and {figure}")
    return 0


def usage_error(message):
    print(f"profiles: error: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
