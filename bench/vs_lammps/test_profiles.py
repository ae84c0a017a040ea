#!/usr/bin/python3
"""Tests of profiles.py: Tremor's layers, the per-sample binning, the batch-mean errors and
the comparison, on synthetic data with known answers; the LAMMPS dump reader on a dump that
LAMMPS writes from the converter's input (skipped where LAMMPS is not installed).

    /usr/bin/python3 bench/vs_lammps/test_profiles.py -v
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
import profiles  # noqa: E402
import test_tremor_to_lammps as converter_test  # noqa: E402
import tremor_to_lammps  # noqa: E402


class LayersTest(unittest.TestCase):
    def test_edges_centres_and_outside(self):
        # h = 1, s = 0.5, z0 = 2, k_min = -3, K = 6: edges at 2 + 0.5 + (k - 3).
        layers = profiles.Layers(z0=2.0, h=1.0, offset=0.5, k_min=-3, count=6)
        np.testing.assert_allclose(layers.centres(), [-2, -1, 0, 1, 2, 3])
        z = np.array([-0.5, -0.4999, 1.4999, 1.5, 2.0, 2.49, 2.5, 5.49, 5.5, 100.0, -3.0])
        np.testing.assert_array_equal(layers.index(z), [0, 0, 1, 2, 2, 2, 3, 5, -1, -1, -1])
        # A grain exactly at a layer's centre (relative to z0) belongs to that layer.
        np.testing.assert_array_equal(layers.index(layers.z0 + layers.centres()), np.arange(6))

    def test_bad_thickness(self):
        with self.assertRaises(ValueError):
            profiles.Layers(0.0, 0.0, 0.0, -1, 3)


class BinSampleTest(unittest.TestCase):
    def test_mass_weighted_velocity_and_number_averaged_temperature(self):
        layers = profiles.Layers(z0=0.0, h=1.0, offset=0.0, k_min=0, count=3)
        z = np.array([0.2, 0.7, 0.5, 2.5, 9.0])   # two grains in layer 0 + one, one in layer 2, one outside
        v = np.array([[1.0, 2.0, 0.0], [4.0, -1.0, 0.0], [1.0, 2.0, 3.0], [0.5, 0.25, -1.0], [50.0, 50.0, 50.0]])
        m = np.array([1.0, 2.0, 1.0, 3.0, 7.0])
        b = profiles.bin_sample(layers, z, v, m)
        np.testing.assert_array_equal(b["count"], [3, 0, 1])
        u0 = (1 * v[0] + 2 * v[1] + 1 * v[2]) / 4
        np.testing.assert_allclose(b["velocity"][0], u0)
        np.testing.assert_array_equal(b["velocity"][1], [0, 0, 0])   # empty layer: 0, not NaN
        np.testing.assert_allclose(b["velocity"][2], v[3])
        dv = v[:3] - u0
        expected = [np.mean(dv[:, a] * dv[:, c]) for a, c in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]]
        np.testing.assert_allclose(b["temperature"][0], expected)
        np.testing.assert_array_equal(b["temperature"][1], np.zeros(6))
        np.testing.assert_allclose(b["temperature"][2], np.zeros(6), atol=1e-30)  # one grain: no spread

    def test_known_profile_recovered_within_errors(self):
        # A linear u_x(z) = a z and T_yy(z) = T0 exp(-z / lam), sampled like a run: grains at
        # random heights with Gaussian v_y of that variance, S samples.
        rng = np.random.default_rng(7)
        layers = profiles.Layers(z0=0.0, h=1.0, offset=0.5, k_min=-1, count=8)
        H, a, T0, lam, n, S = 6.0, 0.01, 1e-4, 2.0, 3000, 200
        samples = []
        for s in range(S):
            z = rng.uniform(0.0, H, n)
            v = np.zeros((n, 3))
            v[:, 0] = a * z + rng.normal(0, 1e-3, n)
            v[:, 1] = rng.normal(0, 1, n) * np.sqrt(T0 * np.exp(-z / lam))
            samples.append((s, z, v, np.full(n, 1.0)))
        binned = profiles.bin_samples(layers, samples)
        self.assertEqual(binned["velocity"].shape, (S, 8, 3))
        stats = profiles.profile_statistics(binned, blocks=10, density=1.0, pressure=1e-3)
        # Layer k covers [k - 1/2, k + 1/2); those fully inside [0, H) are k = 1 .. 5.
        inner = [1, 2, 3, 4, 5]
        np.testing.assert_array_equal(layers.centres()[inner], [1, 2, 3, 4, 5])
        zc = layers.centres()[inner]
        lo, hi = zc - 0.5, zc + 0.5
        expected_T = T0 * lam * (np.exp(-lo / lam) - np.exp(-hi / lam))  # the layer average of T(z)
        n_layer = n / H
        expected_T *= 1 - 1 / n_layer  # v_y - u_y of the same sample: (n - 1)/n of the variance
        for q, want in (("u_x", a * zc), ("T_yy", expected_T), ("Theta", expected_T / 1e-3)):
            got, err = stats[q][inner], stats[q + "_error"][inner]
            self.assertTrue(np.all(err > 0), q)
            self.assertLess(np.max(np.abs(got - want) / err), 4.0, q)
        # The errors are of the size of an independent-sample standard error:
        # var(T_yy) per sample ~ 2 T^2 / n_layer, over S samples.
        naive = np.sqrt(2 / n_layer / S) * expected_T
        ratio = stats["T_yy_error"][inner] / naive
        self.assertTrue(np.all((ratio > 0.3) & (ratio < 2.5)), ratio)
        np.testing.assert_allclose(stats["count"][inner], n_layer, rtol=0.02)


class BatchMeansTest(unittest.TestCase):
    def test_block_bounds_as_tremor(self):
        self.assertEqual(profiles.block_bounds(10, 3), [(0, 3), (3, 6), (6, 10)])
        self.assertEqual(profiles.block_bounds(4, 10), [(0, 1), (1, 2), (2, 3), (3, 4)])  # N reduced to n
        self.assertEqual(profiles.block_bounds(20, 10)[-1], (18, 20))

    def test_block_error_formula(self):
        # Population std over the blocks / sqrt(N - 1), the same as the sample std / sqrt(N).
        self.assertAlmostEqual(float(profiles.block_error([1.0, 2.0, 3.0, 4.0])), math.sqrt(1.25 / 3))
        np.testing.assert_allclose(profiles.block_error([[1.0, 0.0], [3.0, 0.0]]), [1.0, 0.0])
        self.assertTrue(np.isnan(profiles.block_error([5.0])))

    def test_derived_quantity_from_block_means(self):
        # mu = -<F_x>/<F_z> per block, not the mean of the per-sample ratios: here every
        # block has -<F_x>/<F_z> = 1 (error 0), while the per-sample ratios are 1, 1, 2, 2/3.
        fx = -np.array([1.0, 3.0, 2.0, 2.0])
        fz = np.array([1.0, 3.0, 1.0, 3.0])
        value, error = profiles.mu_wall_statistics(fx, fz, blocks=2)
        self.assertAlmostEqual(value, 1.0)
        self.assertAlmostEqual(error, 0.0)
        value, error = profiles.mu_wall_statistics(-np.array([1.0, 1.0, 3.0, 3.0]), np.array([1.0, 1.0, 2.0, 2.0]), 2)
        self.assertAlmostEqual(value, 8.0 / 6.0)
        self.assertAlmostEqual(error, float(np.std([1.0, 1.5]) / 1.0))

    def test_correlated_series_error_matches_the_spread_of_means(self):
        # AR(1) with correlation time ~ 20 samples: the block error must track the true
        # standard deviation of the mean (which a naive sigma/sqrt(n) underestimates ~6x).
        rng = np.random.default_rng(3)
        phi, n, runs = 0.95, 4000, 300
        noise = rng.normal(size=(runs, n))
        x = np.zeros((runs, n))
        for t in range(1, n):
            x[:, t] = phi * x[:, t - 1] + noise[:, t]
        true_std_of_mean = np.std(x.mean(axis=1))
        estimates = [profiles.block_estimate({"x": row}, lambda m: m["x"], 10)[1] for row in x]
        ratio = float(np.mean(estimates)) / true_std_of_mean
        self.assertGreater(ratio, 0.8)
        self.assertLess(ratio, 1.15)
        naive = float(np.mean(np.std(x, axis=1) / math.sqrt(n)))
        self.assertLess(naive / true_std_of_mean, 0.3)

    def test_pooled_runs(self):
        # Two runs of the same physics: the value from both runs' means, the error from the
        # 2 x blocks block values together.
        runs = [{"x": np.full(6, 1.0)}, {"x": np.full(4, 3.0)}]
        value, error = profiles.block_estimate(runs, lambda m: m["x"], 2)
        self.assertEqual(float(value), 2.0)  # each run counts once, whatever its length
        self.assertAlmostEqual(float(error), math.sqrt(1.0 / 3))  # block values 1, 1, 3, 3
        value, error = profiles.mu_wall_statistics([-np.ones(4), -np.full(4, 3.0)], [np.ones(4), np.full(4, 2.0)], 2)
        self.assertAlmostEqual(value, 4.0 / 3.0)
        self.assertAlmostEqual(error, float(np.std([1, 1, 1.5, 1.5])) / math.sqrt(3))

    def test_empty_window(self):
        with self.assertRaises(profiles.ProfileError):
            profiles.block_estimate({"x": np.zeros(0)}, lambda m: m["x"], 10)


class ReplicaPackingTest(unittest.TestCase):
    def test_only_free_grain_velocities_change_and_only_slightly(self):
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            converter_test.write_packing(d / "start.h5", [((1.0, 1.0, 1.0), (0.1, -0.2, 0.3), 1.0)])
            with h5py.File(d / "start.h5", "r+") as f:  # moving walls must stay as they are
                v = f["grains/velocity"][()]
                v[:32] = 0.05
                f["grains/velocity"][...] = v
            profiles.replica_packing(d / "start.h5", d / "replica.h5")
            with h5py.File(d / "start.h5", "r") as a, h5py.File(d / "replica.h5", "r") as b:
                va, vb = a["grains/velocity"][()], b["grains/velocity"][()]
                np.testing.assert_array_equal(va[:32], vb[:32])
                self.assertTrue(np.all(va[32] != vb[32]))
                np.testing.assert_allclose(vb[32], va[32], rtol=2e-12)
                np.testing.assert_array_equal(a["grains/position"][()], b["grains/position"][()])


class CompareTest(unittest.TestCase):
    def side(self, u, u_err, count):
        K = len(u)
        p = {"count": np.array(count, float), "count_error": np.full(K, 0.1), "u_x": np.array(u, float),
             "u_x_error": np.array(u_err, float), "T_yy": np.ones(K), "T_yy_error": np.full(K, 0.1),
             "Theta": np.ones(K), "Theta_error": np.full(K, 0.1)}
        return {"profiles": p, "mu_wall": (0.3, 0.01), "gap": (9.0, 0.02)}

    def test_differences_in_error_bars_and_layer_selection(self):
        a = self.side([1.0, 2.0, 3.0, 9.0], [0.3, 0.3, 0.3, 0.3], [10, 10, 10, 0.5])
        b = self.side([1.0, 2.5, 2.2, 0.0], [0.4, 0.4, 0.0, 0.3], [10, 10, 10, 10])
        b["mu_wall"] = (0.33, 0.04)
        c = profiles.compare_sides(a, b, z=np.array([0.0, 1.0, 2.0, 3.0]))
        self.assertEqual([r["layer"] for r in c["profiles"]], [0, 1, 2])  # layer 3: < 1 grain in a
        np.testing.assert_allclose([r["u_x"]["difference_in_errors"] for r in c["profiles"]], [0.0, -1.0, 0.8 / 0.3],
                                   rtol=1e-14)
        self.assertAlmostEqual(c["mu_wall"]["difference_in_errors"], -0.03 / math.hypot(0.01, 0.04))
        ag = c["agreement"]["u_x"]
        self.assertEqual((ag["layers"], ag["within_1"], ag["within_2"]), (3, 2, 2))
        self.assertAlmostEqual(ag["chi2"], 1.0 + (0.8 / 0.3) ** 2)
        self.assertTrue(math.isnan(profiles.difference_in_errors(1.0, 0.0, 2.0, 0.0)))


DUMP = """ITEM: TIMESTEP
{step}
ITEM: NUMBER OF ATOMS
2
ITEM: BOX BOUNDS pp pp ff
0 4
0 4
-3 9
ITEM: ATOMS id z vx vy vz mass
7 1.25 0.5 -0.25 0 0.5235987755982988
9 2.75 1e-3 2e-3 3e-3 0.5
"""


class DumpReaderTest(unittest.TestCase):
    def test_two_snapshots(self):
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "free.dump"
            path.write_text(DUMP.format(step=0) + DUMP.format(step=500))
            snaps = profiles.read_lammps_dump(path)
            self.assertEqual([s[0] for s in snaps], [0, 500])
            step, z, v, m = snaps[1]
            np.testing.assert_array_equal(z, [1.25, 2.75])
            np.testing.assert_array_equal(v, [[0.5, -0.25, 0.0], [1e-3, 2e-3, 3e-3]])
            np.testing.assert_array_equal(m, [0.5235987755982988, 0.5])
            path.write_text(DUMP.format(step=0).replace("ITEM: ATOMS id z vx vy vz mass", "ITEM: ATOMS id z vx vy"))
            with self.assertRaisesRegex(profiles.ProfileError, "needs"):
                profiles.read_lammps_dump(path)

    def test_converter_writes_the_dump_only_when_asked(self):
        p = {"L": 4.0, "kn": 1.0, "kt": 0.3, "gamma_n": 0.8, "gamma_t": 0.4, "friction": 0.5, "dt": 0.04,
             "skin": 0.3, "pressure": 1e-4, "n_top": 16, "amplitude": 0.0}
        self.assertNotIn("dump", tremor_to_lammps.input_script(p, "data.tremor", 10, 10, "x"))
        text = tremor_to_lammps.input_script(p, "data.tremor", 10, 10, "x", dump_every=250)
        self.assertIn("dump free_grains free custom 250 free.dump id z vx vy vz mass\n", text)
        self.assertLess(text.index("dump free_grains"), text.index("run ${steps}"))


@unittest.skipUnless(shutil.which("lmp"), "LAMMPS (lmp) not installed: scripts/setup_lammps.sh")
class LammpsDumpTest(unittest.TestCase):
    def test_free_grains_binned_from_a_lammps_dump(self):
        # Three free grains far apart (no contacts, no gravity) in three layers: every dump has
        # them at their heights with their start velocities, to the last digit.
        free = [((1.0, 1.0, 1.0), (0.001, -0.002, 0.0), 1.0), ((3.0, 3.0, 2.2), (0.003, 0.0005, 0.0), 0.9),
                ((1.0, 3.0, 3.4), (-0.00125, 0.001, 0.0), 1.1)]
        with tempfile.TemporaryDirectory() as d:
            d = Path(d)
            converter_test.write_packing(d / "packing.h5", free)
            converter_test.write_scene(d / "scene.toml", wall_speed=0.0)
            tremor_to_lammps.convert(str(d / "packing.h5"), str(d / "scene.toml"), str(d / "lmp"), 100, 50,
                                     warn=lambda m: None, dump_every=50)
            subprocess.run(["lmp", "-in", "in.tremor", "-log", "log.lammps", "-screen", "none"], cwd=d / "lmp",
                           check=True, capture_output=True)
            snaps = profiles.read_lammps_dump(d / "lmp/free.dump")
        self.assertEqual([s[0] for s in snaps], [0, 50, 100])
        layers = profiles.Layers(z0=0.0, h=1.0, offset=0.5, k_min=-1, count=5)
        binned = profiles.bin_samples(layers, snaps)
        np.testing.assert_array_equal(binned["count"][-1], [0, 1, 1, 1, 0])
        for k, (_, v, diameter) in zip((1, 2, 3), free):
            np.testing.assert_array_equal(binned["velocity"][-1, k], v)
        mass = np.sort(snaps[-1][3])
        np.testing.assert_allclose(mass, np.sort([math.pi / 6 * f[2] ** 3 for f in free]), rtol=1e-15)
        np.testing.assert_array_equal(binned["temperature"], 0.0)


if __name__ == "__main__":
    unittest.main()
