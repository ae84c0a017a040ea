"""`tremor export` read back by the readers users have: ASE for extended XYZ, and LAMMPS itself
(`read_dump` in an input run by `lmp`) for the LAMMPS dump. Every value of every exported
snapshot is compared, exactly, with the run's H5MD snapshots read by h5py.

Environment: TREMOR_EXECUTABLE (the tremor binary), TREMOR_TINY_CAMPAIGN (a campaign
directory whose points stored snapshots: tests/ecosystem/tiny_campaign.toml), LMP (the
LAMMPS binary; default `lmp` on PATH). A missing ASE or LAMMPS skips its test with a reason.
"""
import os
import re
import shutil
import subprocess

import h5py
import numpy as np
import pytest

TREMOR = os.environ.get("TREMOR_EXECUTABLE", "tremor")
CAMPAIGN = os.environ.get("TREMOR_TINY_CAMPAIGN", "")


def run_dirs():
    if not os.path.isdir(CAMPAIGN):
        pytest.fail(f"TREMOR_TINY_CAMPAIGN={CAMPAIGN!r} is not a directory (the eco_tiny_campaign fixture makes it)")
    dirs = sorted(os.path.join(CAMPAIGN, d) for d in os.listdir(CAMPAIGN)
                  if os.path.isfile(os.path.join(CAMPAIGN, d, "run.h5")))
    assert len(dirs) == 2, dirs
    return dirs


def snapshots(run_dir):
    """Every snapshot of run.h5 as read by h5py: a list of dicts."""
    with h5py.File(os.path.join(run_dir, "run.h5"), "r") as f:
        p = f["particles/all"]
        out = []
        for k in range(p["position/value"].shape[0]):
            s = {name: p[name + "/value"][k] for name in ("position", "velocity", "omega", "radius", "id", "species")}
            s["step"] = int(p["position/step"][k])
            s["time"] = float(p["position/time"][k])
            s["edges"] = p["box/edges/value"][k]
            out.append(s)
        assert tuple(p["box"].attrs["boundary"]) == (b"periodic", b"periodic", b"none")
    assert len(out) == 5  # steps 0, 100, ..., 400
    return out


def z_extent(s):
    """The documented z range of the exported box: lowest to highest sphere surface."""
    z, r = s["position"][:, 2], s["radius"]
    return np.min(z - r), np.max(z + r)


def export(run_dir, fmt, out, frames="all"):
    result = subprocess.run([TREMOR, "export", run_dir, "--format", fmt, "--frames", frames, "--out", out],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "tremor export: wrote " + out in result.stderr
    return result


@pytest.mark.parametrize("frames,indices", [("all", [0, 1, 2, 3, 4]), ("::2", [0, 2, 4]), ("last", [4]), ("1:3", [1, 2])])
def test_ase_reads_extxyz(tmp_path, frames, indices):
    ase_io = pytest.importorskip("ase.io", reason="ASE is not installed (Debian python3-ase)")
    for run_dir in run_dirs():
        expected = [snapshots(run_dir)[k] for k in indices]
        out = str(tmp_path / (os.path.basename(run_dir) + ".xyz"))
        export(run_dir, "extxyz", out, frames)
        frames_read = ase_io.read(out, index=":", format="extxyz")
        assert len(frames_read) == len(expected)
        for atoms, s in zip(frames_read, expected):
            assert atoms.info["Step"] == s["step"]
            assert atoms.info["Time"] == s["time"]
            np.testing.assert_array_equal(atoms.get_positions(), s["position"])
            np.testing.assert_array_equal(atoms.arrays["radius"], s["radius"])
            np.testing.assert_array_equal(atoms.arrays["id"], s["id"])
            np.testing.assert_array_equal(atoms.arrays["type"], s["species"])
            np.testing.assert_array_equal(atoms.arrays["velo"], s["velocity"])
            np.testing.assert_array_equal(atoms.arrays["omega"], s["omega"])
            assert list(atoms.get_pbc()) == [True, True, False]
            z_low, z_high = z_extent(s)
            L = s["edges"][0]
            np.testing.assert_array_equal(atoms.cell.array, np.diag([L, L, z_high - z_low]))
            np.testing.assert_array_equal(atoms.info["Origin"], [0.0, 0.0, z_low])
            # Every grain lies inside the cell.
            scaled = (atoms.get_positions() - atoms.info["Origin"]) / [L, L, z_high - z_low]
            assert np.all((scaled >= 0) & (scaled <= 1))


def lammps_binary():
    lmp = shutil.which(os.environ.get("LMP", "lmp"))
    if lmp is None:
        pytest.skip("LAMMPS (lmp) is not installed (Debian lammps)")
    return lmp


def read_lammps_dump(path):
    """A one-frame text dump that LAMMPS wrote: (timestep, bounds [3][2], boundary, columns)."""
    lines = open(path).read().splitlines()
    assert lines[0] == "ITEM: TIMESTEP"
    step = int(lines[1])
    n = int(lines[3])
    boundary = lines[4].split()[3:]
    bounds = np.array([[float(v) for v in lines[5 + a].split()] for a in range(3)])
    names = lines[8].split()[2:]
    data = np.array([[float(v) for v in line.split()] for line in lines[9:9 + n]])
    return step, bounds, boundary, {name: data[:, k] for k, name in enumerate(names)}


def test_lammps_read_dump(tmp_path):
    lmp = lammps_binary()
    for run_dir in run_dirs():
        expected = snapshots(run_dir)
        name = os.path.basename(run_dir)
        dump = str(tmp_path / (name + ".lammpstrj"))
        export(run_dir, "lammps-dump", dump)
        # read_dump has no radius or omega fields: its `label` keyword reads the radius column
        # as the charge q (atom_style charge), and in a second pass omegax..z as vx..vz. LAMMPS
        # then writes what it read with full precision.
        commands = []
        for k, s in enumerate(expected):
            commands += [
                "clear", "units lj", "atom_style charge", "boundary p p f",
                "region box block 0 1 0 1 0 1", "create_box 3 box",
                f"read_dump {dump} {s['step']} x y z vx vy vz q box yes add yes label q radius",
                f"write_dump all custom {tmp_path}/a{k}.dump id type x y z vx vy vz q modify sort id format float %.17g",
                f"read_dump {dump} {s['step']} vx vy vz box no label vx omegax label vy omegay label vz omegaz",
                f"write_dump all custom {tmp_path}/b{k}.dump id vx vy vz modify sort id format float %.17g",
            ]
        (tmp_path / "in.read").write_text("\n".join(commands) + "\n")
        result = subprocess.run([lmp, "-in", "in.read", "-log", "log.lammps", "-screen", "none"], cwd=tmp_path,
                                capture_output=True, text=True)
        log = (tmp_path / "log.lammps").read_text() if (tmp_path / "log.lammps").exists() else ""
        assert result.returncode == 0, result.stdout + result.stderr + log
        warnings = [w for w in re.findall(r"WARNING: .*", log) if "before a full system init" not in w]
        assert not warnings, warnings
        n = len(expected[0]["id"])
        assert log.count(f"{n} atoms in snapshot") == 2 * len(expected), log
        assert log.count(f"{n} atoms added") == len(expected), log
        assert log.count(f"{n} atoms replaced") == len(expected), log
        for k, s in enumerate(expected):
            step, bounds, boundary, a = read_lammps_dump(tmp_path / f"a{k}.dump")
            _, _, _, b = read_lammps_dump(tmp_path / f"b{k}.dump")
            assert step == s["step"]
            assert boundary == ["pp", "pp", "ff"]
            L = s["edges"][0]
            np.testing.assert_array_equal(bounds, [[0, L], [0, L], list(z_extent(s))])
            np.testing.assert_array_equal(a["id"], s["id"] + 1)  # LAMMPS ids start at 1
            np.testing.assert_array_equal(a["type"], s["species"] + 1)  # 1 bottom wall, 2 top wall, 3 free
            for axis, c in enumerate("xyz"):
                np.testing.assert_array_equal(a[c], s["position"][:, axis])
                np.testing.assert_array_equal(a["v" + c], s["velocity"][:, axis])
                np.testing.assert_array_equal(b["v" + c], s["omega"][:, axis])
            np.testing.assert_array_equal(a["q"], s["radius"])
            np.testing.assert_array_equal(b["id"], a["id"])


def test_final_state_when_a_run_has_no_snapshots(tmp_path):
    """A run without snapshots exports its final.h5, one frame, which LAMMPS reads too."""
    run_dir = run_dirs()[0]
    copy = tmp_path / "run"
    copy.mkdir()
    shutil.copy(os.path.join(run_dir, "final.h5"), copy / "final.h5")
    with h5py.File(os.path.join(run_dir, "run.h5"), "r") as src, h5py.File(copy / "run.h5", "w") as dst:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        src.copy("parameters", dst)  # the scene: the final step comes from it
    result = export(str(copy), "lammps-dump", str(tmp_path / "final.lammpstrj"))
    assert "no particle snapshots" in result.stderr and "final.h5" in result.stderr
    with h5py.File(copy / "final.h5", "r") as f:
        g = {k: f["grains"][k][()] for k in ("id", "type", "radius", "position", "velocity", "omega")}
    text = (tmp_path / "final.lammpstrj").read_text().splitlines()
    assert text[3] == str(snapshots(run_dir)[-1]["step"])  # the run's last shear step
    data = np.array([[float(v) for v in line.split()] for line in text[11:]])
    np.testing.assert_array_equal(data[:, 0], g["id"] + 1)
    np.testing.assert_array_equal(data[:, 1], g["type"] + 1)
    np.testing.assert_array_equal(data[:, 2], g["radius"])
    np.testing.assert_array_equal(data[:, 3:6], g["position"])
    np.testing.assert_array_equal(data[:, 6:9], g["velocity"])
    np.testing.assert_array_equal(data[:, 9:12], g["omega"])


def test_contacts_dump_local_reads_back(tmp_path):
    # LAMMPS reads no dump local file back (read_dump takes atom dumps only): tremor_io's reader
    # of the documented format reads it, and every value equals run.h5's, read by h5py.
    from tremor_io import read_dump_local
    for run_dir in run_dirs():
        out = str(tmp_path / (os.path.basename(run_dir) + ".dump"))
        result = subprocess.run([TREMOR, "export", run_dir, "--contacts", "--out", out], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
        frames = read_dump_local(out)
        with h5py.File(os.path.join(run_dir, "run.h5"), "r") as f:
            pairs = f["connectivity/contacts"]
            c = f["contacts"]
            assert pairs.attrs["particles_group"] is not None
            assert f[pairs.attrs["particles_group"]].name == "/particles/all"
            steps = pairs["step"][()]
            assert len(frames) == len(steps) == 3  # shear steps 0, 200, 400
            particle_steps = list(f["particles/all/position/step"][()])
            for k, frame in enumerate(frames):
                n = int(c["count/value"][k])
                assert frame.step == steps[k] and frame.time == pairs["time"][k]
                assert len(frame) == n and n > 0
                assert frame.boundary == ["pp", "pp", "ff"]
                edges = f["particles/all/box/edges/value"][particle_steps.index(frame.step)]
                assert frame.bounds[0].tolist() == [0.0, edges[0]] and frame.bounds[1].tolist() == [0.0, edges[1]]
                np.testing.assert_array_equal(frame["index"], np.arange(1, n + 1))
                ids = pairs["value"][k, :n]
                np.testing.assert_array_equal(frame["id1"], ids[:, 0] + 1)
                np.testing.assert_array_equal(frame["id2"], ids[:, 1] + 1)
                for name, columns in (("force_normal", ("fnx", "fny", "fnz")), ("force_tangential", ("ftx", "fty", "ftz")),
                                      ("branch", ("bx", "by", "bz"))):
                    stored = c[name + "/value"][k, :n]
                    assert c[name + "/value"].attrs["components"].tolist() == [b"x", b"y", b"z"]
                    for a, column in enumerate(columns):
                        np.testing.assert_array_equal(frame[column], stored[:, a])
                np.testing.assert_array_equal(frame["overlap"], c["overlap/value"][k, :n])
                # Past the frame's count: the fill values.
                assert np.all(pairs["value"][k, n:] == -1) and np.all(np.isnan(c["overlap/value"][k, n:]))
