#!/usr/bin/python3
"""Tests of tremor_to_lammps.py: the data file and input it writes, its input errors, and, when
LAMMPS is installed (scripts/setup_lammps.sh), that LAMMPS runs them with Tremor's wall physics:
wall contacts with m_eff = m_grain at both walls, and the top wall as one body of mass M_top
under the load p L^2.

    /usr/bin/python3 bench/vs_lammps/test_tremor_to_lammps.py -v
"""
import math
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tremor_to_lammps as t2l  # noqa: E402

SCENE = """\
seed = 1
name = "test"
[grains]
count = {count}
density = 1.0
[contact]
kn = 1.0
kt_over_kn = 0.2857142857142857
damping = "{damping}"
restitution = 0.5
gamma_n = {gamma_n}
gammat_over_gamman = 0.5
friction = 0.5
[cell]
L = {L}
[walls]
diameter = 1.0
spacing = 1.0
jitter = 0.0
top_mass = {top_mass}
[drive]
pressure = {pressure}
wall_speed = {wall_speed}
inertial_number = 0.0
gamma = 0.0
amplitude = {amplitude}
frequency = {frequency}
gravity = [0.0, 0.0, {gravity}]
[time]
dt = {dt}
dt_over_tc = 0.02
[neighbor]
skin = 0.3

# Derived numbers (simulation units: d = rho = kn/d = 1):
# dt                     = 0.047712       time.dt_over_tc t_c,min
# v                      = 0.00123        top-wall x speed
"""

DEFAULTS = dict(count=1, damping="lammps", gamma_n=0.842169994365136, L=4.0, top_mass=0.0, pressure=1e-4,
                wall_speed=0.001, amplitude=0.0, frequency=0.0, gravity=0.0, dt=0.04)


def write_scene(path, **changes):
    values = dict(DEFAULTS, **changes)
    Path(path).write_text(SCENE.format(**values))


def write_packing(path, free, L=4, z_bottom=-0.5, z_top=5.0):
    """A packing file as `tremor run` writes it: (L)^2 grains per wall on a unit lattice,
    then the free grains, each a (position, velocity, diameter) tuple."""
    lattice = [(i + 0.5, j + 0.5) for i in range(L) for j in range(L)]
    rows = []  # type, radius, position, velocity
    rows += [(0, 0.5, (x, y, z_bottom), (0, 0, 0)) for x, y in lattice]
    rows += [(1, 0.5, (x, y, z_top), (0, 0, 0)) for x, y in lattice]
    rows += [(2, d / 2, pos, vel) for pos, vel, d in free]
    n = len(rows)
    radius = np.array([r[1] for r in rows])
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "tremor-packing"
        f.attrs["format_version"] = 1
        f.attrs["L"] = float(L)
        f.attrs["density"] = 1.0
        f.attrs["top_mass"] = 0.0
        g = f.create_group("grains")
        g["id"] = np.arange(n, dtype=np.int32)
        g["type"] = np.array([r[0] for r in rows], dtype=np.int32)
        g["radius"] = radius
        g["mass"] = math.pi / 6 * (2 * radius) ** 3
        g["position"] = np.array([r[2] for r in rows], dtype=float)
        g["velocity"] = np.array([r[3] for r in rows], dtype=float)
        for name in ("omega", "force", "torque"):
            g[name] = np.zeros((n, 3))
        w = f.create_group("walls")
        for k, v in dict(time=3.0, z_bottom_mean=z_bottom, z_bottom=z_bottom, vz_bottom=0.0, z_top=z_top,
                         vz_top=0.0, vx_top=0.0, strain=0.0).items():
            w.attrs[k] = v
        w.attrs["force_top"] = np.zeros(3)
        w.attrs["force_bottom"] = np.zeros(3)
        c = f.create_group("contacts")
        c.create_dataset("pair", shape=(0, 2), maxshape=(None, 2), dtype=np.int32, chunks=(64, 2))
        c.create_dataset("shear", shape=(0, 3), maxshape=(None, 3), dtype=float, chunks=(64, 3))


def read_atoms(data_file):
    """id -> (type, diameter, density, x, y, z) and id -> velocity row of a data file."""
    lines = Path(data_file).read_text().splitlines()
    atoms, vel = {}, {}
    section = None
    for line in lines:
        if line.startswith("Atoms"):
            section = atoms
            continue
        if line.startswith("Velocities"):
            section = vel
            continue
        w = line.split()
        if section is not None and w:
            section[int(w[0])] = [float(x) for x in w[1:]]
    return atoms, vel


class ConverterTest(unittest.TestCase):
    def setUp(self):
        self.dir = Path(tempfile.mkdtemp(prefix="t2l-"))
        self.packing = self.dir / "packing.h5"
        self.scene = self.dir / "scene.toml"
        self.warnings = []

    def tearDown(self):
        shutil.rmtree(self.dir)

    def convert(self, steps=100, thermo=100):
        return t2l.convert(str(self.packing), str(self.scene), str(self.dir / "lmp"), steps, thermo,
                           warn=self.warnings.append)

    def test_data_file_grains(self):
        # A free grain outside [0, L) in x is wrapped; a negative y too.
        write_packing(self.packing, [((4.25, -0.5, 2.0), (0.1, 0.2, 0.3), 1.1)])
        write_scene(self.scene, wall_speed=0.00125)
        r = self.convert()
        self.assertEqual(r["counts"], dict(r["counts"], atoms=33, free=1, bottom=16, top=16))
        atoms, vel = read_atoms(self.dir / "lmp/data.tremor")
        self.assertEqual(sorted(atoms), list(range(1, 34)))  # Tremor ids + 1
        self.assertEqual([atoms[i][0] for i in (1, 16, 17, 32, 33)], [1, 1, 2, 2, 3])
        free = atoms[33]
        self.assertAlmostEqual(free[1], 1.1)
        self.assertAlmostEqual(free[2], 1.0)  # mass / (pi/6 D^3) = the grain density
        self.assertAlmostEqual(free[3], 0.25)
        self.assertAlmostEqual(free[4], 3.5)
        self.assertEqual(vel[33][:3], [0.1, 0.2, 0.3])
        self.assertEqual(atoms[1][2], t2l.BOTTOM_WALL_DENSITY)
        # Top wall: per-grain mass M_top / N_top (here the default, the sum of grain masses),
        # the wall speed in x, no rotation.
        self.assertAlmostEqual(atoms[17][2] * math.pi / 6, (16 * math.pi / 6) / 16)
        self.assertEqual(vel[17], [0.00125, 0.0, 0.0, 0.0, 0.0, 0.0])
        self.assertEqual(vel[1], [0.0] * 6)
        self.assertEqual(self.warnings, [])

    def test_top_mass_sets_the_top_grain_density(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        write_scene(self.scene, top_mass=80.0)
        self.convert()
        atoms, _ = read_atoms(self.dir / "lmp/data.tremor")
        self.assertAlmostEqual(atoms[20][2] * math.pi / 6, 80.0 / 16)

    def test_input_script(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        write_scene(self.scene)
        self.convert(steps=500, thermo=50)
        text = (self.dir / "lmp/in.tremor").read_text()
        self.assertIn("pair_style gran/hooke/history 1.0 0.2857142857142857 0.842169994365136 0.421084997182568 0.5 1",
                      text)
        self.assertIn("timestep 0.04\n", text)
        self.assertIn("neighbor 0.3 bin\n", text)
        self.assertIn("neigh_modify delay 0 every 1 check yes exclude type 1 1 exclude type 2 2 exclude type 1 2", text)
        self.assertIn("variable top_fz equal (f_top_contact[3]-0.0001*4.0^2)/16\n", text)
        self.assertIn("variable steps index 500\n", text)
        self.assertIn("variable thermo index 50\n", text)
        self.assertNotIn("move", text)  # no vibration: the bottom wall is not integrated at all
        # freeze before addforce (fixes run in definition order), and no nve/sphere on walls.
        self.assertLess(text.index("fix top_contact top freeze"), text.index("fix top_load top addforce"))
        self.assertEqual(text.count("nve/sphere"), 1)
        self.assertIn("fix free_grains free nve/sphere", text)

    def test_vibration(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        write_scene(self.scene, amplitude=0.1, frequency=0.0159)
        self.convert()
        text = (self.dir / "lmp/in.tremor").read_text()
        self.assertIn(f"fix bottom_wall bottom move wiggle 0.0 0.0 0.1 {1 / 0.0159!r}\n", text)

    def test_derived_numbers_when_not_explicit(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        write_scene(self.scene, dt=0.0)
        r = self.convert()
        self.assertEqual(r["params"]["dt"], 0.047712)
        self.assertEqual(len(self.warnings), 1)
        self.assertIn("time.dt = 0", self.warnings[0])

    def test_history_warning(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        with h5py.File(self.packing, "r+") as f:
            f["contacts/pair"].resize(1, axis=0)
            f["contacts/pair"][0] = [0, 32]
        write_scene(self.scene)
        self.convert()
        self.assertTrue(any("tangential history" in w for w in self.warnings))

    def test_errors(self):
        write_packing(self.packing, [((2.0, 2.0, 2.0), (0, 0, 0), 1.0)])
        cases = [(dict(damping="restitution", gamma_n=0.0), "contact.damping"),
                 (dict(gravity=-1e-4), "drive.gravity"),
                 (dict(L=5.0), "L = 4.0"),
                 (dict(amplitude=0.1, frequency=0.0), "drive.frequency")]
        for changes, needle in cases:
            write_scene(self.scene, **changes)
            with self.assertRaises(t2l.InputError) as e:
                self.convert()
            self.assertIn(needle, str(e.exception))
        with h5py.File(self.packing, "r+") as f:  # one top-wall grain smaller than the others
            f["grains/radius"][20] = 0.45
        write_scene(self.scene)
        with self.assertRaisesRegex(t2l.InputError, "top-wall grains differ in size"):
            self.convert()
        self.scene.write_text("[grains]\ncount = 1\n")
        with self.assertRaisesRegex(t2l.InputError, "no \\[contact\\] section"):
            self.convert()


def lammps_thermo(log):
    rows, header = [], None
    for line in Path(log).read_text().splitlines():
        w = line.split()
        if w[:2] == ["Step", "Time"]:
            header = w
        elif header and line.startswith("Loop time"):
            break
        elif header and len(w) == len(header):
            rows.append(dict(zip(header, map(float, w))))
    return rows


@unittest.skipUnless(shutil.which("lmp"), "LAMMPS (lmp) not installed: scripts/setup_lammps.sh")
class LammpsRunTest(unittest.TestCase):
    """Runs the generated input in LAMMPS (about a second in all)."""

    def setUp(self):
        self.dir = Path(tempfile.mkdtemp(prefix="t2l-lmp-"))

    def tearDown(self):
        shutil.rmtree(self.dir)

    def run_lammps(self, free, steps, thermo, **scene):
        write_packing(self.dir / "packing.h5", free)
        write_scene(self.dir / "scene.toml", **scene)
        t2l.convert(str(self.dir / "packing.h5"), str(self.dir / "scene.toml"), str(self.dir / "lmp"), steps, thermo,
                    warn=lambda m: None)
        subprocess.run(["lmp", "-in", "in.tremor", "-log", "log.lammps", "-screen", "none"], cwd=self.dir / "lmp",
                       check=True, capture_output=True)
        return lammps_thermo(self.dir / "lmp/log.lammps")

    def expected_restitution(self, m_eff, gamma_n=DEFAULTS["gamma_n"]):
        w = math.sqrt(1.0 / m_eff - gamma_n**2 / 4)
        return math.exp(-gamma_n / 2 * math.pi / w)

    def wall_restitution(self, z, vz, **scene):
        # One free grain of diameter 1 straight above (or below) a wall grain, head on.
        dt = 0.04
        rows = self.run_lammps([((1.5, 1.5, z), (0, 0, vz), 1.0)], 600, 600, dt=dt, **scene)
        ke0 = 0.5 * (math.pi / 6) * vz**2
        return math.sqrt(rows[-1]["c_ke_free"] / ke0)

    def test_bottom_wall_contact_has_the_grain_mass(self):
        e = self.wall_restitution(0.6, -0.01)
        m = math.pi / 6
        # m_eff = m (Tremor's wall rule) gives 0.366; the wall grain's own mass, m/2, 0.5.
        # LAMMPS's half-step damping velocity costs 0.2% here (dt = t_c/60).
        self.assertAlmostEqual(e / self.expected_restitution(m), 1.0, delta=0.01)
        self.assertGreater(abs(e - self.expected_restitution(m / 2)), 0.1)

    def test_top_wall_contact_has_the_grain_mass(self):
        # A very heavy top wall under almost no load, so that the wall itself barely moves.
        e = self.wall_restitution(3.9, 0.01, top_mass=1e9, pressure=1e-12, wall_speed=0.0)
        self.assertAlmostEqual(e / self.expected_restitution(math.pi / 6), 1.0, delta=0.01)

    def test_top_wall_falls_as_one_body_of_mass_m_top(self):
        # No contacts: the wall accelerates at -p L^2 / M_top; velocity Verlet is exact for a
        # constant force. The load is spread over 16 grains (per-grain addforce).
        dt, steps, p, m_top = 0.04, 500, 1e-4, 30.0
        rows = self.run_lammps([((2.0, 2.0, 2.0), (0, 0, 0), 1.0)], steps, steps, dt=dt, pressure=p,
                               top_mass=m_top)
        t = steps * dt
        expected = 5.0 - 0.5 * (p * 16 / m_top) * t**2
        self.assertAlmostEqual(rows[-1]["c_z_top"], expected, delta=1e-9)
        self.assertEqual(rows[-1]["c_z_bottom"], -0.5)
        self.assertEqual(rows[-1]["f_top_contact[3]"], 0.0)


if __name__ == "__main__":
    unittest.main()
