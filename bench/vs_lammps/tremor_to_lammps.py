#!/usr/bin/python3
"""Writes the LAMMPS input equivalent to a Tremor shear run.

    tremor check SCENE --set contact.damping=lammps --set contact.gamma_n=G ... > scene.toml
    bench/vs_lammps/tremor_to_lammps.py PACKING.h5 scene.toml --out DIR [--steps S] [--dump-every E]
    lmp -in DIR/in.tremor -log DIR/log.lammps        (from DIR, or with -var data PATH)

PACKING.h5 is a packing file of `tremor run` (docs/output.md, "Packing"); scene.toml is the
resolved scene that `tremor check` prints (every key, then the derived numbers as comments).
DIR/data.tremor holds the grains and DIR/in.tremor the run: pair gran/hooke/history with
Tremor's `lammps` damping parameters, the bottom wall prescribed, the top wall as a rigid
layer free in z under the load p L^2 and moving at the wall speed in x. Every equivalence and
every remaining difference is listed in docs/performance.md ("Tremor vs LAMMPS").

Wall grains in LAMMPS (types: 1 bottom wall, 2 top wall, 3 free):
- Bottom wall: never integrated; moved by `fix move wiggle` when A > 0, else left in place.
  Its grains get a huge density, so that pair gran's m_eff = m_i m_j/(m_i + m_j) rounds to
  the free grain's mass, Tremor's rule for wall contacts (physics.md section 3). fix move
  ignores masses.
- Top wall: `fix freeze` (the only one: pair gran takes m_eff = m_grain against its group)
  zeroes the wall grains' forces and torques and reports their total, the wall's contact
  force. `fix addforce` then gives every wall grain the same z force
  (F_z,contact - p L^2) / N_top, and `fix nve` (translation only) integrates them with the
  per-grain mass M_top / N_top: the layer moves as one body of mass M_top, in z only, with the
  x velocity it starts with (the wall speed), exactly as Tremor's velocity-Verlet wall.
"""
import argparse
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

# Tremor's files are read with tremor_io (python/ of this source tree).
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
import tremor_io  # noqa: E402

# Type numbers in the LAMMPS data file for Tremor's grain types 0, 1, 2.
LAMMPS_TYPE = {0: 1, 1: 2, 2: 3}
TYPE_NAMES = {1: "bottom", 2: "top", 3: "free"}
# Density of the bottom-wall grains: m_i m_wall / (m_i + m_wall) == m_i in double precision.
BOTTOM_WALL_DENSITY = 1e20


class InputError(Exception):
    """Bad user input: the message names the file or key."""


def read_resolved_scene(path):
    """The resolved scene of `tremor check` as (toml dict, derived dict of floats)."""
    text = Path(path).read_text()
    try:
        scene = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not a TOML scene ({e})") from None
    derived = {}
    # `# name    = value    comment`: the derived numbers that `tremor check` prints.
    for line in text.splitlines():
        m = re.match(r"^#\s+(\S[^=]*?)\s+=\s+(\S+)", line)
        if m:
            try:
                derived[m.group(1)] = float(m.group(2))
            except ValueError:
                pass
    for section in ("grains", "contact", "cell", "walls", "drive", "time", "neighbor"):
        if section not in scene:
            raise InputError(f"{path}: no [{section}] section; give the output of `tremor check SCENE`")
    return scene, derived


def read_packing(path):
    """Grains and wall state of a Tremor packing file (docs/output.md)."""
    try:
        p = tremor_io.load_packing(path)
    except (OSError, tremor_io.TremorFileError) as e:
        raise InputError(f"{path}: cannot read the packing file ({e})") from None
    g = {name: np.asarray(p.grains[name]) for name in ("id", "type", "radius", "mass", "position", "velocity", "omega")}
    walls = {k: np.asarray(v) for k, v in p.walls.items()}
    return {"L": p.L, "density": float(p.attrs["density"]), "grains": g, "walls": walls,
            "history_pairs": int(np.shape(p.contacts["pair"])[0])}


def scalar(scene, key, path):
    section, name = key.split(".")
    try:
        return scene[section][name]
    except KeyError:
        raise InputError(f"{path}: {key} missing; give the output of `tremor check SCENE`") from None


def lammps_parameters(scene, derived, packing, scene_path, packing_path, warn):
    """Every number of the LAMMPS run, from the resolved scene and the packing."""
    get = lambda key: scalar(scene, key, scene_path)  # noqa: E731
    if get("contact.damping") != "lammps":
        raise InputError(f"{scene_path}: contact.damping = \"{get('contact.damping')}\": pair gran/hooke/history has "
                         "one global gamma_n; run Tremor with contact.damping = \"lammps\" and contact.gamma_n")
    if any(float(g) != 0 for g in get("drive.gravity")):
        raise InputError(f"{scene_path}: drive.gravity = {get('drive.gravity')}: the converter supports no gravity")
    L = float(get("cell.L"))
    if abs(packing["L"] - L) > 1e-12 * L:
        raise InputError(f"{packing_path}: the packing has L = {packing['L']}, {scene_path} has cell.L = {L}")

    def exact_or_derived(key, derived_name, what):
        value = float(get(key))
        if value > 0:
            return value
        if derived_name not in derived:
            raise InputError(f"{scene_path}: {key} = 0 and no derived '{derived_name}' line: give {key}")
        warn(f"{key} = 0: using the derived {what} {derived[derived_name]!r} (6 digits) of {scene_path}; "
             f"set {key} on both sides for the same number")
        return derived[derived_name]

    kn = float(get("contact.kn"))
    gamma_n = float(get("contact.gamma_n"))
    amplitude = float(get("drive.amplitude"))
    p = {
        "L": L,
        "kn": kn,
        "kt": float(get("contact.kt_over_kn")) * kn,
        "gamma_n": gamma_n,
        "gamma_t": float(get("contact.gammat_over_gamman")) * gamma_n,
        "friction": float(get("contact.friction")),
        "dt": exact_or_derived("time.dt", "dt", "time step"),
        "skin": float(get("neighbor.skin")),
        "pressure": float(get("drive.pressure")) * kn,  # p = p~ E, E = kn / d, d = 1
        "wall_speed": 0.0,
        "amplitude": amplitude,
        "frequency": 0.0,
        "wall_diameter": float(get("walls.diameter")),
    }
    if float(get("drive.wall_speed")) > 0 or float(get("drive.inertial_number")) > 0:
        p["wall_speed"] = exact_or_derived("drive.wall_speed", "v", "wall speed")
    if amplitude > 0:
        p["frequency"] = exact_or_derived("drive.frequency", "f", "frequency")

    types = packing["grains"]["type"]
    n_top = int(np.count_nonzero(types == 1))
    if n_top == 0:
        raise InputError(f"{packing_path}: no top-wall grains")
    top_mass = float(get("walls.top_mass"))
    if top_mass <= 0:  # Tremor's default: the sum of the wall-grain masses
        top_mass = n_top * float(get("grains.density")) * math.pi / 6 * p["wall_diameter"] ** 3
    p["top_mass"] = top_mass
    p["n_top"] = n_top
    top_radii = packing["grains"]["radius"][types == 1]
    if np.ptp(top_radii) != 0:
        raise InputError(f"{packing_path}: the top-wall grains differ in size; the LAMMPS wall needs equal grains")
    return p


def write_data_file(path, packing, params, source):
    """The LAMMPS data file (atom_style sphere): ids + 1, types 1..3, diameters, densities."""
    g = packing["grains"]
    walls = packing["walls"]
    L = params["L"]
    types = np.array([LAMMPS_TYPE[int(t)] for t in g["type"]])
    diameter = 2.0 * g["radius"]
    volume = math.pi / 6 * diameter**3
    density = g["mass"] / volume  # the free grains' masses as Tremor has them
    density[types == 1] = BOTTOM_WALL_DENSITY
    density[types == 2] = params["top_mass"] / params["n_top"] / volume[types == 2]
    x = g["position"].copy()
    x[:, 0] = np.mod(x[:, 0], L)
    x[:, 1] = np.mod(x[:, 1], L)
    x[:, 0][x[:, 0] >= L] = 0.0  # mod of a tiny negative number can round to L
    x[:, 1][x[:, 1] >= L] = 0.0
    v = g["velocity"].copy()
    omega = g["omega"].copy()
    # The walls as the shear phase starts them (start_shear, src/engine/shear_loop.cpp): the top
    # wall moves at the wall speed in x and keeps its vertical velocity; no wall grain rotates.
    top, bottom = types == 2, types == 1
    v[top] = [params["wall_speed"], 0.0, float(walls["vz_top"])]
    x[top, 2] = float(walls["z_top"])
    v[bottom] = [0.0, 0.0, float(walls["vz_bottom"])]
    omega[top | bottom] = 0.0
    z_top, z_bottom = float(walls["z_top"]), float(walls["z_bottom"])
    zlo = z_bottom - params["amplitude"] - 2.0 * params["wall_diameter"]
    zhi = z_top + 0.5 * (z_top - z_bottom) + 2.0 * params["wall_diameter"]  # room for the wall to rise
    n = len(types)
    with open(path, "w") as f:
        f.write(f"LAMMPS data file from Tremor packing {source}\n\n")
        f.write(f"{n} atoms\n3 atom types\n\n")
        f.write(f"0.0 {L!r} xlo xhi\n0.0 {L!r} ylo yhi\n{zlo!r} {zhi!r} zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        for k in range(n):
            f.write(f"{int(g['id'][k]) + 1} {types[k]} {diameter[k]!r} {density[k]!r} "
                    f"{x[k, 0]!r} {x[k, 1]!r} {x[k, 2]!r}\n")
        f.write("\nVelocities\n\n")
        for k in range(n):
            f.write(f"{int(g['id'][k]) + 1} {v[k, 0]!r} {v[k, 1]!r} {v[k, 2]!r} "
                    f"{omega[k, 0]!r} {omega[k, 1]!r} {omega[k, 2]!r}\n")
    return {"atoms": n, "free": int(np.count_nonzero(types == 3)), "bottom": int(np.count_nonzero(bottom)),
            "top": int(np.count_nonzero(top)), "zlo": zlo, "zhi": zhi}


def input_script(params, data_name, steps, thermo_every, source, dump_every=0):
    """The LAMMPS input script; `-var steps N`, `-var thermo N`, `-var data FILE`,
    `-var sort_every N` override. With dump_every > 0 it also writes every free grain's
    id, z, velocity and mass every dump_every steps to `free.dump` (17 digits, sorted by id):
    the per-grain data that profiles.py bins into Tremor's layers."""
    p = params
    lines = [
        f"# LAMMPS input equivalent to a Tremor shear run; written by bench/vs_lammps/tremor_to_lammps.py",
        f"# from {source}. Equivalences and differences: docs/performance.md, \"Tremor vs LAMMPS\".",
        f"variable steps index {steps}",
        f"variable thermo index {thermo_every}",
        f"variable data index {data_name}",
        "variable sort_every index 1000      # LAMMPS's default spatial sort; 0 turns it off",
        "units lj",
        "atom_style sphere",
        "dimension 3",
        "boundary p p f",
        # Several MPI ranks split the cell in x and y only: the box reaches well above the top
        # wall (room for it to rise), so a split in z would leave one rank almost empty.
        "processors * * 1",
        "comm_modify vel yes                 # pair gran needs the ghost grains' velocities",
        "read_data ${data}",
        "atom_modify sort ${sort_every} 0.0",
        "group bottom type 1",
        "group top type 2",
        "group free type 3",
        # Tremor's rebuild rule: a list of pairs closer than R_i + R_j + skin, rebuilt as soon
        # as some grain has moved more than skin/2; wall-wall pairs are never listed.
        f"neighbor {p['skin']!r} bin",
        "neigh_modify delay 0 every 1 check yes exclude type 1 1 exclude type 2 2 exclude type 1 2",
        # kn kt gamma_n gamma_t mu_g dampflag: Tremor's `lammps` damping mode.
        f"pair_style gran/hooke/history {p['kn']!r} {p['kt']!r} {p['gamma_n']!r} {p['gamma_t']!r} "
        f"{p['friction']!r} 1",
        "pair_coeff * *",
        f"timestep {p['dt']!r}",
        "fix free_grains free nve/sphere",
        # fix freeze first: fixes run in the order they are defined, so addforce reads the
        # contact force that freeze has just summed over the top wall.
        "fix top_contact top freeze",
        f"variable top_fz equal (f_top_contact[3]-{p['pressure']!r}*{p['L']!r}^2)/{p['n_top']}",
        "fix top_load top addforce 0.0 0.0 v_top_fz",
        "fix top_wall top nve",
    ]
    if p["amplitude"] > 0:
        lines.append(f"fix bottom_wall bottom move wiggle 0.0 0.0 {p['amplitude']!r} {1.0 / p['frequency']!r}")
    lines += [
        "compute ke_free free ke",
        "compute rot_free free erotate/sphere",
        "compute z_top top reduce ave z",
        "compute z_bottom bottom reduce ave z",
        "thermo_style custom step time c_ke_free c_rot_free f_top_contact[1] f_top_contact[2] f_top_contact[3] "
        "c_z_top c_z_bottom",
        "thermo_modify norm no format float %.15g",
        "thermo ${thermo}",
    ]
    if dump_every > 0:
        lines += [f"dump free_grains free custom {dump_every} free.dump id z vx vy vz mass",
                  "dump_modify free_grains sort id format float %.17g"]
    lines.append("run ${steps}")
    return "\n".join(lines) + "\n"


def convert(packing_path, scene_path, out_dir, steps, thermo_every, warn=lambda m: print(f"warning: {m}",
                                                                                          file=sys.stderr),
            dump_every=0):
    """Writes out_dir/data.tremor and out_dir/in.tremor (with a dump of the free grains every
    dump_every steps if > 0); returns the parameters and counts."""
    scene, derived = read_resolved_scene(scene_path)
    packing = read_packing(packing_path)
    params = lammps_parameters(scene, derived, packing, scene_path, packing_path, warn)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    counts = write_data_file(out / "data.tremor", packing, params, packing_path)
    (out / "in.tremor").write_text(input_script(params, "data.tremor", steps, thermo_every, packing_path,
                                                          dump_every))
    if packing["history_pairs"] > 0:
        warn(f"{packing_path}: {packing['history_pairs']} pairs carry tangential history, which a LAMMPS data file "
             "cannot hold: LAMMPS starts them from zero (compare.py strips it on the Tremor side too)")
    return {"params": params, "counts": counts}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("packing", help="packing.h5 of `tremor run`")
    ap.add_argument("scene", help="resolved scene: the output of `tremor check SCENE ...`")
    ap.add_argument("--out", required=True, help="directory for data.tremor and in.tremor")
    ap.add_argument("--steps", type=int, default=1000, help="steps of the run (default 1000; -var steps N)")
    ap.add_argument("--thermo-every", type=int, default=1000, help="steps between thermo rows (default 1000)")
    ap.add_argument("--dump-every", type=int, default=0,
                    help="steps between dumps of the free grains' id, z, velocity, mass to free.dump (default 0: none)")
    a = ap.parse_args()
    try:
        r = convert(a.packing, a.scene, a.out, a.steps, a.thermo_every, dump_every=a.dump_every)
    except InputError as e:
        print(f"tremor_to_lammps: error: {e}", file=sys.stderr)
        return 2
    c, p = r["counts"], r["params"]
    print(f"wrote {a.out}/data.tremor ({c['atoms']} grains: {c['free']} free, {c['bottom']} + {c['top']} wall) and "
          f"{a.out}/in.tremor (dt {p['dt']!r}, v {p['wall_speed']!r}, gamma_n {p['gamma_n']!r}, M_top "
          f"{p['top_mass']!r})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
