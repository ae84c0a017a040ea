// `tremor analyze` (src/analysis): statistics, the physics of the profiles and fits, the
// reader's refusals, and the reports. Synthetic run.h5 files with known profiles are
// written by tests/support/synthetic_run.hpp, which follows src/observables/layout.hpp.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "src/analysis/profiles.hpp"
#include "src/analysis/report.hpp"
#include "src/analysis/run_data.hpp"
#include "src/analysis/statistics.hpp"
#include "src/config/config.hpp"
#include "tests/support/synthetic_run.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using namespace tremor::analysis;
using tremor::testing::SyntheticRun;
using tremor::testing::SyntheticThermoRow;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Removes the test directories when the program ends.
struct TestDirs {
  std::vector<fs::path> paths;
  ~TestDirs() {
    std::error_code ec;
    for (const fs::path& p : paths) fs::remove_all(p, ec);
  }
};
TestDirs test_dirs;

// A fresh directory per test.
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() / (std::string("tremor_test_analysis_") + std::to_string(::getpid()) +
                                                    "_" + info->test_suite_name() + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  test_dirs.paths.push_back(dir);
  return dir;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

// ---- synthetic runs with known profiles --------------------------------------------------

struct Truth {
  double p_tilde = 1e-4;  // p = p~ (kn = d = 1)
  double rho = 2.0;
  double L = 8.0;
  double gamma = 10.0, amplitude = 0.1;
  double wall_d = 1.0;
  double z0 = 0.25;  // absolute height of the layer origin
  double H = 10.0;   // gap between the wall surfaces
  double mu_w = 0.3;
  double u_a = 2e-3, u_b = 0.0;  // u_x(z) = u_a z + u_b z^2
  double theta0 = 0.05, decay = 2.5, theta_inf = 0.0;
  double noise_theta = 0.0;   // relative per-sample noise on T_yy
  double noise_stress = 0.0;  // relative per-sample noise on sigma_xz and sigma_zz
  double wobble = 0.0;        // sigma_zz(t) = p (1 + wobble sin(2 pi s / 37))
  std::size_t samples = 400;
  double strain_per_sample = 0.01;
  double time_per_sample = 10.0;
  std::size_t K = 14;
  unsigned seed = 7;

  double p() const { return p_tilde; }
  double theta(double z) const { return theta0 * std::exp(-z / decay) + theta_inf; }
  double alpha(double z) const { return -(0.2 + 0.01 * z); }  // fabric xz scale
};

Config make_config(const Truth& t) {
  Config c;
  c.drive.pressure = t.p_tilde;
  c.grains.density = t.rho;
  c.cell.L = t.L;
  c.walls.diameter = t.wall_d;
  c.drive.inertial_number = 1e-3;
  c.drive.gamma = t.gamma;
  c.drive.amplitude = t.amplitude;
  resolve(c);
  return c;
}

SyntheticRun build(const Truth& t) {
  SyntheticRun r;
  r.config = make_config(t);
  r.layer_thickness = 1.0;
  r.k_min = -2;
  r.z0 = t.z0;
  r.area = t.L * t.L;
  r.allocate(t.samples, t.K);
  const double p = t.p(), f = r.config.derived.frequency, A = r.config.derived.amplitude;
  std::mt19937_64 rng(t.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (std::size_t s = 0; s < t.samples; ++s) {
    const double time = 5.0 + static_cast<double>(s) * t.time_per_sample;
    r.time[s] = time;
    r.step[s] = static_cast<double>(100 * s);
    r.strain[s] = static_cast<double>(s) * t.strain_per_sample;
    r.z_bottom[s] = t.z0 - 0.5 * t.wall_d + A * std::sin(2 * kPi * f * time);
    r.z_top[s] = t.z0 + t.H + 0.5 * t.wall_d;
    const double gap = r.z_top[s] - r.z_bottom[s] - t.wall_d;
    r.force_top[3 * s + 0] = -t.mu_w * p * r.area;
    r.force_top[3 * s + 2] = p * r.area;
    r.force_bottom[3 * s + 0] = t.mu_w * p * r.area;
    r.force_bottom[3 * s + 2] = -p * r.area;
    const double szz_t = p * (1.0 + t.wobble * std::sin(2 * kPi * static_cast<double>(s) / 37.0));
    std::vector<double> contact_sum(9, 0.0);
    for (std::size_t k = 0; k < t.K; ++k) {
      const double z = r.z[k];
      const double szz = szz_t * (1.0 + t.noise_stress * normal(rng));
      const double sxz = t.mu_w * p * (1.0 + t.noise_stress * normal(rng));
      r.layer("count", s, k) = 40;
      r.layer("packing_fraction", s, k) = 0.6;
      r.layer("coordination", s, k) = 4.5;
      r.layer("contacts", s, k) = 50;
      r.layer("velocity", s, k, 0) = t.u_a * z + t.u_b * z * z;
      const double tyy = t.theta(z) * p / t.rho * (1.0 + t.noise_theta * normal(rng));
      for (std::size_t c = 0; c < 3; ++c) r.layer("temperature", s, k, c) = tyy;
      // Stresses, compressive positive; the shear stress carried across z-planes is -zx.
      r.layer("stress_kinetic", s, k, 0) = r.layer("stress_kinetic", s, k, 1) = 0.05 * szz;
      r.layer("stress_kinetic", s, k, 2) = 0.05 * szz;
      r.layer("stress_kinetic", s, k, 4) = -0.05 * sxz;
      double* sc = &r.layer("stress_contact", s, k, 0);
      sc[0] = sc[4] = sc[8] = 0.95 * szz;
      sc[2] = sc[6] = -0.95 * sxz;
      for (std::size_t c = 0; c < 9; ++c) contact_sum[c] += sc[c];
      // Fabric with known anisotropies: a^c_xz = alpha, a^c_xx = -a^c_yy = beta, ...
      const double alpha = t.alpha(z), beta = 0.05, f0 = 3.0, trT = 0.9;
      double* phi = &r.layer("fabric_contact", s, k, 0);
      double* N = &r.layer("fabric_normal", s, k, 0);
      double* T = &r.layer("fabric_tangential_lammps", s, k, 0);
      double* Tv = &r.layer("fabric_tangential_vector", s, k, 0);
      const double ac[6] = {beta, -beta, 0, 0, alpha, 0};
      const double an[6] = {beta, 0, -beta, 0, 1.5 * alpha, 0};
      const double at[6] = {0, 0, 0, 0, 0.5 * alpha, 0};
      const double atv[6] = {0, 0, 0, 0, 0.6 * alpha, 0.1 * alpha};
      for (std::size_t c = 0; c < 6; ++c) {
        const double iso = c < 3 ? 1.0 : 0.0;
        phi[c] = iso / 3.0 + 2.0 / 15.0 * ac[c];
        N[c] = iso * f0 / 3.0 + 2.0 * f0 / 15.0 * an[c];
        T[c] = iso * trT / 3.0 + f0 / 5.0 * at[c];
        Tv[c] = f0 / 5.0 * atv[c];
      }
    }
    for (std::size_t c = 0; c < 9; ++c) r.bulk_value("stress_contact", s, c) = contact_sum[c] * r.layer_thickness / gap;
    r.bulk_value("stress_kinetic", s, 2) = 0.05 * szz_t;
    r.bulk_value("stress_kinetic", s, 4) = -0.05 * t.mu_w * p;
  }
  for (int i = 0; i < 20; ++i) {  // preparation rows: must be ignored
    SyntheticThermoRow row;
    row.phase = 0;
    row.force_top[0] = 5;
    row.force_top[2] = 1;
    r.thermo.push_back(row);
  }
  for (std::size_t s = 0; s < t.samples; ++s) {
    SyntheticThermoRow row;
    row.phase = 1;
    row.time = r.time[s];
    row.strain = r.strain[s];
    row.z_top = r.z_top[s];
    row.z_bottom = r.z_bottom[s];
    for (int c = 0; c < 3; ++c) {
      row.force_top[c] = r.force_top[3 * s + static_cast<std::size_t>(c)];
      row.force_bottom[c] = r.force_bottom[3 * s + static_cast<std::size_t>(c)];
    }
    row.mu_wall = t.mu_w;
    r.thermo.push_back(row);
  }
  return r;
}

Analysis analyze_synthetic(const SyntheticRun& r, const fs::path& dir, AnalysisOptions options = {}) {
  const fs::path path = dir / "run.h5";
  tremor::testing::write_synthetic_run(path.string(), r);
  return analyze(read_run(path.string()), options);
}

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

// ---- statistics ---------------------------------------------------------------------------

TEST(AnalysisStatistics, BlocksPartitionTheSamples) {
  const Blocks b(103, 10);
  ASSERT_EQ(b.count(), 10u);
  EXPECT_EQ(b.begin(0), 0u);
  EXPECT_EQ(b.end(9), 103u);
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_GE(b.end(i) - b.begin(i), 10u);
    EXPECT_LE(b.end(i) - b.begin(i), 11u);
    if (i > 0) {
      EXPECT_EQ(b.begin(i), b.end(i - 1));
    }
  }
  EXPECT_EQ(b.min_size(), 10u);
  EXPECT_EQ(Blocks(3, 10).count(), 3u);  // clamped to the samples
  EXPECT_TRUE(std::isnan(block_error({1.0})));
  // std of {1, 3} = 1, / sqrt(1) = 1.
  EXPECT_DOUBLE_EQ(block_error({1.0, 3.0}), 1.0);
}

TEST(AnalysisStatistics, BlockErrorShrinksAsInverseSqrtSamples) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 2.0);
  const std::size_t n = 1000, reps = 200;
  double sum_small = 0, sum_large = 0;
  for (std::size_t r = 0; r < reps; ++r) {
    std::vector<double> a(n), b(4 * n);
    for (double& x : a) x = 5.0 + normal(rng);
    for (double& x : b) x = 5.0 + normal(rng);
    sum_small += block_average(a, Blocks(n, 10)).error;
    sum_large += block_average(b, Blocks(4 * n, 10)).error;
  }
  const double ratio = sum_small / sum_large;
  EXPECT_NEAR(ratio, 2.0, 0.3);
  EXPECT_NEAR(ratio, 2.0, 0.1);  // with 200 repetitions the ratio is much closer
  // And the error itself is sigma / sqrt(n) (mean over repetitions; the block error of
  // 10 blocks is unbiased for the variance, nearly so for the standard deviation).
  EXPECT_NEAR(sum_small / static_cast<double>(reps), 2.0 / std::sqrt(static_cast<double>(n)),
              0.1 * 2.0 / std::sqrt(static_cast<double>(n)));
}

TEST(AnalysisStatistics, IntegratedAutocorrelationTime) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  const std::size_t n = 200000;
  std::vector<double> white(n), ar(n);
  for (double& x : white) x = normal(rng);
  const double phi = 0.8;  // AR(1): tau_int = (1 + phi) / (2 (1 - phi)) = 4.5
  ar[0] = 0;
  for (std::size_t i = 1; i < n; ++i) ar[i] = phi * ar[i - 1] + normal(rng);
  const AutocorrelationTime tw = integrated_autocorrelation_time(white);
  EXPECT_TRUE(tw.reliable) << tw.message;
  EXPECT_NEAR(tw.tau, 0.5, 0.05);
  const AutocorrelationTime ta = integrated_autocorrelation_time(ar);
  EXPECT_TRUE(ta.reliable) << ta.message;
  EXPECT_NEAR(ta.tau, 4.5, 0.45);
  const AutocorrelationTime tc = integrated_autocorrelation_time(std::vector<double>(100, 3.0));
  EXPECT_FALSE(tc.reliable);
  EXPECT_TRUE(std::isnan(tc.tau));
  EXPECT_NE(tc.message.find("constant"), std::string::npos);
}

TEST(AnalysisStatistics, LinearFitAndLocalSlopeExactOnLines) {
  const std::vector<double> x{-1.5, -0.5, 0.5, 1.5, 2.5, 3.5};
  std::vector<double> y, q;
  for (double v : x) {
    y.push_back(0.7 - 0.3 * v);
    q.push_back(0.2 + 0.4 * v - 0.05 * v * v);
  }
  const FitResult fit = weighted_linear_fit(x, y);
  ASSERT_TRUE(fit.ok) << fit.message;
  EXPECT_NEAR(fit.value(0), 0.7, 1e-12);
  EXPECT_NEAR(fit.value(1), -0.3, 1e-12);
  EXPECT_LT(fit.error(1), 1e-12);
  for (std::size_t k = 0; k < x.size(); ++k) EXPECT_NEAR(local_slope(x, y, k), -0.3, 1e-12) << k;
  // Symmetric three-point windows are exact for the derivative of a parabola.
  for (std::size_t k = 1; k + 1 < x.size(); ++k) EXPECT_NEAR(local_slope(x, q, k), 0.4 - 0.1 * x[k], 1e-12) << k;
  EXPECT_FALSE(weighted_linear_fit({1.0, 1.0}, {2.0, 3.0}).ok);
}

TEST(AnalysisStatistics, WeightedLinearFitCoversTheTruth) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> x, y, s;
  for (int i = 0; i < 30; ++i) {
    x.push_back(0.5 * i);
    s.push_back(0.1 + 0.01 * i);
    y.push_back(1.0 + 2.0 * x.back() + s.back() * normal(rng));
  }
  const FitResult fit = weighted_linear_fit(x, y, s);
  ASSERT_TRUE(fit.ok);
  EXPECT_TRUE(fit.weighted);
  EXPECT_LT(std::abs(fit.value(0) - 1.0), 3 * fit.error(0));
  EXPECT_LT(std::abs(fit.value(1) - 2.0), 3 * fit.error(1));
  EXPECT_NEAR(fit.chi2 / fit.dof, 1.0, 0.6);
}

TEST(AnalysisStatistics, ExponentialFitsNoiseFree) {
  std::vector<double> z, y, yp;
  for (int i = 1; i <= 8; ++i) {
    z.push_back(i + 0.5);
    y.push_back(0.05 * std::exp(-z.back() / 2.5));
    yp.push_back(0.05 * std::exp(-z.back() / 2.5) + 0.002);
  }
  const FitResult e = fit_exponential(z, y);
  ASSERT_TRUE(e.ok) << e.message;
  EXPECT_LT(rel(e.value(0), 0.05), 1e-10);
  EXPECT_LT(rel(e.value(1), 2.5), 1e-10);
  const FitResult p = fit_exponential_plateau(z, yp);
  ASSERT_TRUE(p.ok) << p.message;
  EXPECT_LT(rel(p.value(0), 0.05), 1e-10);
  EXPECT_LT(rel(p.value(1), 2.5), 1e-10);
  EXPECT_LT(rel(p.value(2), 0.002), 1e-10);
  EXPECT_EQ(p.names, (std::vector<std::string>{"Theta0", "z0", "Theta_inf"}));
  // Refusals.
  EXPECT_FALSE(fit_exponential({1.0, 2.0}, {1.0, 0.5}).ok);
  const FitResult neg = fit_exponential({1.0, 2.0, 3.0}, {1.0, -0.5, 0.2});
  EXPECT_FALSE(neg.ok);
  EXPECT_NE(neg.message.find("not positive"), std::string::npos);
  EXPECT_FALSE(fit_exponential_plateau({1.0, 2.0, 3.0}, {1.0, 0.5, 0.3}).ok);
}

TEST(AnalysisStatistics, FabricAnisotropyFormulas) {
  // Principal axes at 45 degrees in the xz plane: the scalar equals |xz|.
  const Sym6 a{0, 0, 0, 0, -0.3, 0};
  EXPECT_NEAR(anisotropy_magnitude(a), 0.3, 1e-15);
  const Sym6 phi{1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0, 0.02, 0};
  const Sym6 ac = contact_anisotropy(phi);
  EXPECT_NEAR(ac[0], 0.0, 1e-15);
  EXPECT_NEAR(ac[4], 0.15, 1e-15);
  const Sym6 N{1.0, 1.0, 1.0, 0, 0.4, 0};  // f0 = 3
  EXPECT_NEAR(normal_anisotropy(N)[4], 15.0 / 6.0 * 0.4, 1e-15);
  EXPECT_NEAR(normal_anisotropy(N)[0], 0.0, 1e-15);
  const Sym6 T{0.5, 0.2, 0.2, 0, 0.1, 0};  // tr 0.9
  EXPECT_NEAR(tangential_anisotropy_lammps(T, 3.0)[0], 5.0 / 3.0 * 0.2, 1e-15);
  EXPECT_NEAR(tangential_anisotropy_vector(T, 3.0)[4], 5.0 / 3.0 * 0.1, 1e-15);
}

// ---- profiles -----------------------------------------------------------------------------

TEST(AnalysisProfiles, RecoversKnownProfilesNoiseFree) {
  const Truth t;
  const Analysis a = analyze_synthetic(build(t), test_dir());
  const double p = t.p();
  // Window: strain >= 1 of 0 .. 3.99 in steps of 0.01.
  EXPECT_EQ(a.window.samples.size(), 300u);
  EXPECT_NEAR(a.window.strain_first, 1.0, 1e-12);
  EXPECT_NEAR(a.window.strain_last, 3.99, 1e-12);
  EXPECT_NEAR(a.window.duration, 299 * t.time_per_sample, 1e-9);
  const Config c = make_config(t);
  EXPECT_GT(c.derived.frequency, 0);
  EXPECT_NEAR(a.window.vibration_periods, c.derived.frequency * a.window.duration, 1e-9);
  EXPECT_EQ(a.window.blocks, 10u);
  EXPECT_EQ(a.window.block_samples, 30u);
  EXPECT_DOUBLE_EQ(a.pressure, p);
  EXPECT_DOUBLE_EQ(a.density, t.rho);
  // Global numbers.
  EXPECT_NEAR(a.mu_wall.value, t.mu_w, 1e-12);
  EXPECT_NEAR(a.mu_wall_thermo.value, t.mu_w, 1e-12);
  EXPECT_EQ(a.thermo_rows, 300u);
  EXPECT_NEAR(a.gap.value, t.H, 1e-12);
  // Bulk layers: z = 1.5 .. 8.5 (fully inside [0, 10], not next to a wall).
  ASSERT_EQ(a.bulk_layers.size(), 8u);
  EXPECT_NEAR(a.z[a.bulk_layers.front()], 1.5, 1e-12);
  EXPECT_NEAR(a.z[a.bulk_layers.back()], 8.5, 1e-12);
  ASSERT_EQ(a.paper_layers.size(), 3u);
  EXPECT_NEAR(a.paper_layers[0].z, 1.5, 1e-12);  // ties go to the lower layer
  EXPECT_NEAR(a.paper_layers[1].z, 3.5, 1e-12);
  EXPECT_NEAR(a.paper_layers[2].z, 5.5, 1e-12);
  // Per-layer values in every bulk layer.
  const Profile &mu = a.profile("mu"), &mua = a.profile("mu_ratio_of_averages"), &I = a.profile("I"),
                &th = a.profile("Theta"), &gd = a.profile("gammadot"), &szz = a.profile("sigma_zz_over_p"),
                &sxz = a.profile("sigma_xz_over_mu_wall_p"), &ac = a.profile("a_c"), &an = a.profile("a_n"),
                &at = a.profile("a_t"), &atv = a.profile("a_t_vector"), &acxz = a.profile("a_c_xz"),
                &anxz = a.profile("a_n_xz"), &atxz = a.profile("a_t_xz"), &muf = a.profile("mu_fabric"),
                &mufxz = a.profile("mu_fabric_xz");
  for (std::size_t k : a.bulk_layers) {
    const double z = a.z[k];
    EXPECT_NEAR(mu.value[k], t.mu_w, 1e-10) << z;
    EXPECT_NEAR(mua.value[k], t.mu_w, 1e-10) << z;
    EXPECT_NEAR(mu.error[k], 0.0, 1e-10) << z;
    EXPECT_NEAR(gd.value[k], t.u_a, 1e-12) << z;
    EXPECT_LT(rel(I.value[k], t.u_a * std::sqrt(t.rho / p)), 1e-10) << z;
    EXPECT_LT(rel(th.value[k], t.theta(z)), 1e-10) << z;
    EXPECT_NEAR(szz.value[k], 1.0, 1e-10) << z;
    EXPECT_NEAR(sxz.value[k], 1.0, 1e-10) << z;
    const double alpha = t.alpha(z), beta = 0.05;
    EXPECT_NEAR(ac.value[k], std::sqrt(alpha * alpha + beta * beta), 1e-10) << z;
    EXPECT_NEAR(an.value[k], std::sqrt(2.25 * alpha * alpha + beta * beta), 1e-10) << z;
    EXPECT_NEAR(at.value[k], 0.5 * std::abs(alpha), 1e-10) << z;
    EXPECT_NEAR(atv.value[k], std::abs(alpha) * std::sqrt(0.36 + 0.01), 1e-10) << z;
    EXPECT_NEAR(acxz.value[k], -alpha, 1e-10) << z;  // in the sign of sigma_xz
    EXPECT_NEAR(anxz.value[k], -1.5 * alpha, 1e-10) << z;
    EXPECT_NEAR(atxz.value[k], -0.5 * alpha, 1e-10) << z;
    EXPECT_NEAR(muf.value[k], 0.4 * (ac.value[k] + an.value[k] + 1.5 * at.value[k]), 1e-14) << z;
    EXPECT_NEAR(mufxz.value[k], 0.4 * (-alpha) * (1 + 1.5 + 0.75), 1e-10) << z;
  }
  // Theta fit.
  ASSERT_TRUE(a.exponential.ok) << a.exponential.message;
  EXPECT_LT(rel(a.exponential.value(0), t.theta0), 1e-10);
  EXPECT_LT(rel(a.exponential.value(1), t.decay), 1e-10);
  EXPECT_FALSE(a.exponential.weighted);  // zero block errors: equal weights
  EXPECT_LT(rel(a.T0.value, t.theta0 * p / t.rho), 1e-10);
  const double omega = 2 * kPi * c.derived.frequency;
  EXPECT_LT(rel(a.T0_reference, t.amplitude * t.amplitude * omega * omega), 1e-12);
  ASSERT_TRUE(a.plateau.ok) << a.plateau.message;
  EXPECT_LT(rel(a.plateau.value(0), t.theta0), 1e-8);
  EXPECT_LT(rel(a.plateau.value(1), t.decay), 1e-8);
  EXPECT_NEAR(a.plateau.value(2), 0.0, 1e-10 * t.theta0);
  // Virial: layer sum == bulk.
  EXPECT_LT(a.virial.max_difference, 1e-12);
  EXPECT_GT(a.virial.scale, 0);
}

TEST(AnalysisProfiles, PlateauFitNoiseFree) {
  Truth t;
  t.theta_inf = 0.004;
  const Analysis a = analyze_synthetic(build(t), test_dir());
  ASSERT_TRUE(a.plateau.ok) << a.plateau.message;
  EXPECT_LT(rel(a.plateau.value(0), t.theta0), 1e-10);
  EXPECT_LT(rel(a.plateau.value(1), t.decay), 1e-10);
  EXPECT_LT(rel(a.plateau.value(2), t.theta_inf), 1e-10);
  EXPECT_LT(rel(a.T0_plateau.value, t.theta0 * t.p() / t.rho), 1e-10);
  // The pure exponential is then a worse description but still reported.
  ASSERT_TRUE(a.exponential.ok);
  EXPECT_GT(a.exponential.value(1), t.decay);
}

TEST(AnalysisProfiles, NoisyFitsWithinThreeSigma) {
  Truth t;
  t.noise_theta = 0.2;
  t.noise_stress = 0.1;
  t.samples = 1100;  // 1000 in the window
  const Analysis a = analyze_synthetic(build(t), test_dir());
  ASSERT_TRUE(a.exponential.ok) << a.exponential.message;
  EXPECT_TRUE(a.exponential.weighted);
  for (std::size_t i = 0; i < 2; ++i) {
    const double truth = i == 0 ? t.theta0 : t.decay;
    EXPECT_GT(a.exponential.error(i), 0);
    EXPECT_LT(std::abs(a.exponential.value(i) - truth), 3 * a.exponential.error(i))
        << a.exponential.names[i] << " = " << a.exponential.value(i) << " +- " << a.exponential.error(i);
  }
  ASSERT_TRUE(a.plateau.ok) << a.plateau.message;
  const double plateau_truth[3] = {t.theta0, t.decay, 0.0};
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_LT(std::abs(a.plateau.value(i) - plateau_truth[i]), 3 * a.plateau.error(i))
        << a.plateau.names[i] << " = " << a.plateau.value(i) << " +- " << a.plateau.error(i);
  // Per-layer Theta and mu within 3 sigma of the truth. The mean of the per-sample ratio
  // is biased by O(noise^2) = 1 % for mu; the ratio of averages is not.
  const Profile &th = a.profile("Theta"), &mua = a.profile("mu_ratio_of_averages");
  for (std::size_t k : a.bulk_layers) {
    EXPECT_LT(std::abs(th.value[k] - t.theta(a.z[k])), 3 * th.error[k]) << a.z[k];
    EXPECT_LT(std::abs(mua.value[k] - t.mu_w), 3 * mua.error[k]) << a.z[k];
  }
}

TEST(AnalysisProfiles, MuAsMeanOfRatiosAndRatioOfAverages) {
  Truth t;
  t.wobble = 0.5;
  const SyntheticRun r = build(t);
  const Analysis a = analyze_synthetic(r, test_dir());
  // Direct computation over the window for one bulk layer.
  const std::size_t k = a.bulk_layers[2];
  double ratio = 0, sxz = 0, szz = 0;
  for (std::size_t s : a.window.samples) {
    const double zz =
        r.layers.at("stress_kinetic")[(s * r.K + k) * 6 + 2] + r.layers.at("stress_contact")[(s * r.K + k) * 9 + 8];
    const double xz =
        -(r.layers.at("stress_kinetic")[(s * r.K + k) * 6 + 4] + r.layers.at("stress_contact")[(s * r.K + k) * 9 + 6]);
    ratio += xz / zz;
    sxz += xz;
    szz += zz;
  }
  const auto n = static_cast<double>(a.window.samples.size());
  EXPECT_NEAR(a.profile("mu").value[k], ratio / n, 1e-12);
  EXPECT_NEAR(a.profile("mu_ratio_of_averages").value[k], sxz / szz, 1e-12);
  EXPECT_GT(std::abs(ratio / n - sxz / szz), 1e-3);  // the wobble makes them differ
  EXPECT_NEAR(a.profile("sigma_zz").value[k], szz / n, 1e-16);
  EXPECT_NEAR(a.profile("Theta").value[k], t.rho * a.profile("T_yy").value[k] / (szz / n), 1e-12);
}

TEST(AnalysisProfiles, GammadotExactOnLinearProfileEverywhere) {
  Truth t;
  t.u_a = -3.5e-3;
  const Analysis a = analyze_synthetic(build(t), test_dir());
  const Profile& gd = a.profile("gammadot");
  for (std::size_t k = 0; k < a.layers(); ++k) EXPECT_NEAR(gd.value[k], t.u_a, 1e-13) << k;  // ends too
  Truth q;
  q.u_b = 1e-4;
  const Analysis b = analyze_synthetic(build(q), test_dir());
  for (std::size_t k = 1; k + 1 < b.layers(); ++k)
    EXPECT_NEAR(b.profile("gammadot").value[k], q.u_a + 2 * q.u_b * b.z[k], 1e-13) << k;
}

TEST(AnalysisProfiles, WindowSelectionByStrain) {
  Truth t;
  SyntheticRun r = build(t);
  // Samples before strain 2.5 carry a different velocity and shear stress.
  for (std::size_t s = 0; s < r.S; ++s) {
    if (r.strain[s] >= 2.5 - 1e-9) continue;
    for (std::size_t k = 0; k < r.K; ++k) {
      r.layer("velocity", s, k, 0) = 1000.0;
      r.layer("stress_contact", s, k, 6) *= 3.0;
    }
    r.force_top[3 * s] *= 10.0;
  }
  AnalysisOptions options;
  options.from_strain = 2.5;
  options.blocks = 5;
  const Analysis a = analyze_synthetic(r, test_dir(), options);
  EXPECT_EQ(a.window.samples.size(), 150u);
  EXPECT_EQ(a.window.samples.front(), 250u);
  EXPECT_NEAR(a.window.strain_first, 2.5, 1e-12);
  EXPECT_EQ(a.window.blocks, 5u);
  EXPECT_NEAR(a.mu_wall.value, t.mu_w, 1e-12);
  for (std::size_t k : a.bulk_layers) {
    EXPECT_NEAR(a.profile("u_x").value[k], t.u_a * a.z[k], 1e-12);
    EXPECT_NEAR(a.profile("mu").value[k], t.mu_w, 1e-12);
  }
  // The whole run as the window.
  options.from_strain = 0;
  const Analysis all = analyze_synthetic(r, test_dir(), options);
  EXPECT_EQ(all.window.samples.size(), r.S);
  EXPECT_GT(all.profile("u_x").value[all.bulk_layers[0]], 100.0);
}

TEST(AnalysisProfiles, BlockErrorsShrinkWithSamples) {
  Truth t;
  t.noise_stress = 0.1;
  t.noise_theta = 0.1;
  t.samples = 300;  // 200 in the window
  Truth t4 = t;
  t4.samples = 900;  // 800 in the window
  t4.seed = 99;
  AnalysisOptions options;
  options.blocks = 40;
  const Analysis a = analyze_synthetic(build(t), test_dir(), options);
  const Analysis b = analyze_synthetic(build(t4), test_dir(), options);
  ASSERT_EQ(a.window.samples.size() * 4, b.window.samples.size());
  for (const char* name : {"mu_ratio_of_averages", "Theta"}) {
    double ea = 0, eb = 0;
    for (std::size_t k : a.bulk_layers) {
      ea += a.profile(name).error[k];
      eb += b.profile(name).error[k];
    }
    EXPECT_NEAR(ea / eb, 2.0, 0.3) << name;
  }
  // And the size of the error: sigma / sqrt(n) for sigma_zz / p with 10 % noise.
  double e = 0;
  for (std::size_t k : b.bulk_layers) e += b.profile("sigma_zz_over_p").error[k];
  e /= static_cast<double>(b.bulk_layers.size());
  EXPECT_NEAR(e, 0.1 / std::sqrt(800.0), 0.02 / std::sqrt(800.0));
  // Uncorrelated noise: a reliable, short correlation time.
  EXPECT_TRUE(b.correlation.tau.reliable) << b.correlation.tau.message;
  EXPECT_NEAR(b.correlation.tau.tau, 0.5, 0.2);
  EXPECT_NEAR(b.correlation.time, b.correlation.tau.tau * t.time_per_sample, 1e-9);
}

TEST(AnalysisProfiles, FitSkippedWithFewBulkLayersOrNonPositiveTheta) {
  Truth t;
  t.H = 3.0;  // layers inside: z = 0.5, 1.5, 2.5 -> one bulk layer
  const Analysis a = analyze_synthetic(build(t), test_dir());
  EXPECT_EQ(a.bulk_layers.size(), 1u);
  EXPECT_FALSE(a.exponential.ok);
  EXPECT_NE(a.exponential.message.find("skipped: 1 bulk layers"), std::string::npos) << a.exponential.message;
  EXPECT_FALSE(a.plateau.ok);
  EXPECT_TRUE(std::isnan(a.T0.value));

  Truth z;
  z.theta0 = 0.0;  // Theta = 0 everywhere
  const Analysis b = analyze_synthetic(build(z), test_dir());
  EXPECT_FALSE(b.exponential.ok);
  EXPECT_NE(b.exponential.message.find("Theta <= 0"), std::string::npos) << b.exponential.message;
}

TEST(AnalysisProfiles, MissingGeometryAttributesFallBack) {
  Truth t;
  SyntheticRun r = build(t);
  r.omit = {"/samples@area", "/samples@z0", "/samples@layer_thickness"};
  const Analysis a = analyze_synthetic(r, test_dir());
  EXPECT_NEAR(a.area, t.L * t.L, 1e-12);
  EXPECT_NEAR(a.layer_thickness, 1.0, 1e-12);
  // z0 from mean(z_bottom) + d_wall/2: the sampled sine averages to nearly zero.
  EXPECT_NEAR(a.z_origin, t.z0, 2e-3);
  EXPECT_GE(a.notes.size(), 3u);
}

// ---- reader refusals ----------------------------------------------------------------------

TEST(AnalysisRunData, ReadsWhatWasWritten) {
  Truth t;
  const SyntheticRun r = build(t);
  const fs::path path = test_dir() / "run.h5";
  tremor::testing::write_synthetic_run(path.string(), r);
  const RunData d = read_run(path.string());
  EXPECT_EQ(d.observables.samples(), r.S);
  EXPECT_EQ(d.observables.layer_count(), r.K);
  EXPECT_EQ(d.observables.layer("stress_contact").components, 9u);
  EXPECT_EQ(d.observables.layer("count")(3, 4), 40.0);  // int64 dataset read as numbers
  EXPECT_EQ(d.thermo.total_rows, r.thermo.size());
  EXPECT_EQ(d.thermo.rows(), r.S);  // preparation rows dropped
  EXPECT_DOUBLE_EQ(d.config.derived.pressure, t.p());
  EXPECT_DOUBLE_EQ(d.config.grains.density, t.rho);
  EXPECT_DOUBLE_EQ(d.config.cell.L, t.L);
  EXPECT_TRUE(d.observables.has_area && d.observables.has_z0 && d.observables.has_k_min);
  EXPECT_EQ(d.observables.k_min, -2.0);
}

// A run file of format 1 (the samples in /observables) is read as well, to the same numbers.
TEST(AnalysisRunData, ReadsFormat1) {
  Truth t;
  SyntheticRun r = build(t);
  const fs::path now = test_dir() / "run.h5", old = test_dir() / "run_format1.h5";
  tremor::testing::write_synthetic_run(now.string(), r);
  r.format_version = 1;
  tremor::testing::write_synthetic_run(old.string(), r);
  const RunData a = read_run(now.string()), b = read_run(old.string());
  EXPECT_EQ(b.format_version, 1);
  EXPECT_EQ(a.format_version, tremor::run_file_format_version);
  EXPECT_EQ(b.observables.time, a.observables.time);
  EXPECT_EQ(b.observables.layer("stress_contact").data, a.observables.layer("stress_contact").data);
  EXPECT_EQ(b.observables.bulk_series("stress_kinetic").data, a.observables.bulk_series("stress_kinetic").data);
}

TEST(AnalysisRunData, MissingDatasetsAreNamed) {
  const Truth t;
  const fs::path dir = test_dir();
  for (const char* name : {"/samples/layers/temperature", "/samples/walls/force_top", "/samples/bulk/stress_contact",
                           "/thermo/force_top", "/parameters/toml", "/samples", "/samples/layers/z"}) {
    const std::string missing = name;
    SyntheticRun r = build(t);
    r.omit = {missing};
    const fs::path path = dir / "run.h5";
    tremor::testing::write_synthetic_run(path.string(), r);
    const std::string message = error_of([&] { static_cast<void>(read_run(path.string())); });
    EXPECT_NE(message.find("missing"), std::string::npos) << message;
    EXPECT_NE(message.find(missing), std::string::npos) << message;
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  }
}

TEST(AnalysisRunData, WrongShapesAreNamed) {
  const Truth t;
  const fs::path path = test_dir() / "run.h5";
  SyntheticRun r = build(t);
  r.omit = {"/samples/layers/velocity"};
  tremor::testing::write_synthetic_run(path.string(), r);
  {  // velocity with 2 instead of 3 components
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const std::vector<double> v(r.S * r.K * 2, 0.0);
    tremor::testing::synthetic_detail::write_doubles(f, "/samples/layers/velocity", v,
                                                     {static_cast<hsize_t>(r.S), static_cast<hsize_t>(r.K), 2});
    H5Fclose(f);
  }
  const std::string message = error_of([&] { static_cast<void>(read_run(path.string())); });
  EXPECT_NE(message.find("/samples/layers/velocity has shape [400][14][2]"), std::string::npos) << message;
  EXPECT_NE(message.find("[S][K][3]"), std::string::npos) << message;
}

TEST(AnalysisRunData, EmptyWindowSaysHowMuchStrainTheRunHas) {
  const Truth t;
  const fs::path path = test_dir() / "run.h5";
  tremor::testing::write_synthetic_run(path.string(), build(t));
  const RunData d = read_run(path.string());
  AnalysisOptions options;
  options.from_strain = 10;
  const std::string message = error_of([&] { static_cast<void>(analyze(d, options)); });
  EXPECT_NE(message.find("strain >= 10"), std::string::npos) << message;
  EXPECT_NE(message.find("reaching strain 3.99"), std::string::npos) << message;
  EXPECT_NE(message.find("/samples/strain"), std::string::npos) << message;
}

TEST(AnalysisRunData, TruncatedFileIsRefused) {
  const Truth t;
  const fs::path path = test_dir() / "run.h5";
  tremor::testing::write_synthetic_run(path.string(), build(t));
  fs::resize_file(path, fs::file_size(path) / 2);
  const std::string message = error_of([&] { static_cast<void>(read_run(path.string())); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
}

TEST(AnalysisRunData, NonHdf5AndMissingFilesAreRefused) {
  const fs::path dir = test_dir();
  std::ofstream(dir / "run.h5") << "not hdf5\n";
  EXPECT_NE(error_of([&] { static_cast<void>(read_run((dir / "run.h5").string())); }).find("not an HDF5 file"),
            std::string::npos);
  EXPECT_NE(error_of([&] { static_cast<void>(read_run((dir / "nothing.h5").string())); }).find("no such file"),
            std::string::npos);
}

// ---- reports ------------------------------------------------------------------------------

TEST(AnalysisReport, JsonHelpers) {
  EXPECT_EQ(json_string("a\"b\\c\n\t\x01"), "\"a\\\"b\\\\c\\n\\t\\u0001\"");
  EXPECT_EQ(json_number(std::nan("")), "null");
  EXPECT_EQ(json_number(INFINITY), "null");
  EXPECT_EQ(json_number(0.25), "0.25");
  EXPECT_EQ(json_number(1e-4), "0.0001");
}

TEST(AnalysisReport, JsonIsOneValidObject) {
  const Truth t;
  const fs::path dir = test_dir();
  SyntheticRun r = build(t);
  for (std::size_t s = 0; s < r.S; ++s) r.layer("contacts", s, 0) = 0;  // no fabric in layer 0
  const Analysis a = analyze_synthetic(r, dir);
  const std::string json = format_json(a);
  EXPECT_EQ(json.front(), '{');
  EXPECT_NE(json.find("\"mu_wall\": {\"value\": 0.3"), std::string::npos);
  EXPECT_NE(json.find("\"layers\": [{\"index\": 0"), std::string::npos);
  EXPECT_NE(json.find("\"a_c\": null, \"a_c_error\": null"), std::string::npos);  // NaN -> null
  EXPECT_EQ(json.find("nan"), std::string::npos);
  const fs::path file = dir / "out.json";
  std::ofstream(file) << json;
  if (!fs::exists("/usr/bin/python3")) GTEST_SKIP() << "no /usr/bin/python3 to validate the JSON";
  const std::string cmd =
      "/usr/bin/python3 -c \"import json, sys; d = json.load(open(sys.argv[1])); "
      "assert abs(d['fits']['exponential']['z0']['value'] - 2.5) < 1e-9; "
      "assert len(d['layers']) == 14; assert d['layers'][0]['a_c'] is None\" " +
      file.string();
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(AnalysisReport, AnalysisFileHoldsProfilesFitsAndWindow) {
  const Truth t;
  const fs::path dir = test_dir();
  const Analysis a = analyze_synthetic(build(t), dir);
  const fs::path out = dir / "analysis.h5";
  write_analysis_file(a, out.string());
  EXPECT_FALSE(fs::exists(dir / "analysis.h5.tmp"));
  const hid_t f = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  auto read = [&](const char* path) {
    std::vector<double> v(a.layers());
    const hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    EXPECT_GE(d, 0) << path;
    if (d >= 0) {
      H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
      H5Dclose(d);
    }
    return v;
  };
  auto attr = [&](const char* object, const char* name) {
    double v = std::nan("");
    const hid_t at = H5Aopen_by_name(f, object, name, H5P_DEFAULT, H5P_DEFAULT);
    EXPECT_GE(at, 0) << object << "@" << name;
    if (at >= 0) {
      H5Aread(at, H5T_NATIVE_DOUBLE, &v);
      H5Aclose(at);
    }
    return v;
  };
  EXPECT_EQ(read("/profiles/Theta"), a.profile("Theta").value);
  EXPECT_EQ(read("/profiles/mu_error"), a.profile("mu").error);
  EXPECT_EQ(read("/diagnostics/sigma_zz_over_p"), a.profile("sigma_zz_over_p").value);
  EXPECT_EQ(read("/profiles/z"), a.z);
  EXPECT_DOUBLE_EQ(attr("/fits/exponential", "z0"), a.exponential.value(1));
  EXPECT_DOUBLE_EQ(attr("/fits/exponential", "Theta0"), a.exponential.value(0));
  EXPECT_DOUBLE_EQ(attr("/fits/exponential_plateau", "Theta_inf"), a.plateau.value(2));
  EXPECT_DOUBLE_EQ(attr("/window", "strain_first"), 1.0);
  EXPECT_DOUBLE_EQ(attr("/window", "samples"), 300.0);
  EXPECT_DOUBLE_EQ(attr("/window", "vibration_periods"), a.window.vibration_periods);
  EXPECT_DOUBLE_EQ(attr("/global", "mu_wall"), a.mu_wall.value);
  EXPECT_DOUBLE_EQ(attr("/diagnostics", "virial_max_difference"), a.virial.max_difference);
  H5Fclose(f);
}

TEST(AnalysisReport, CommandWritesAnalysisTableAndPlot) {
  const Truth t;
  const fs::path dir = test_dir();
  tremor::testing::write_synthetic_run((dir / "run.h5").string(), build(t));
  AnalyzeCommand command;
  command.run_dir = dir.string();
  EXPECT_EQ(analyze_command(command), 0);
  EXPECT_TRUE(fs::exists(dir / "analysis.h5"));
  const std::string table = format_table(analyze(read_run((dir / "run.h5").string()), {}));
  EXPECT_NE(table.find("mu_wall = -<F_x>/<F_z>"), std::string::npos);
  EXPECT_NE(table.find("Theta(z) = Theta0 exp(-z/z0)"), std::string::npos);
  // A missing run directory.
  command.run_dir = (dir / "nope").string();
  EXPECT_NE(error_of([&] { static_cast<void>(analyze_command(command)); }).find("no such run directory"),
            std::string::npos);
  // The plot, where Python with numpy, h5py and matplotlib is available.
  if (!fs::exists("/usr/bin/python3") ||
      std::system("/usr/bin/python3 -c 'import numpy, h5py, matplotlib' 2>/dev/null") != 0)
    GTEST_SKIP() << "no /usr/bin/python3 with numpy, h5py and matplotlib";
  ASSERT_FALSE(find_plot_script().empty());
  command.run_dir = (dir / "run.h5").string();  // the file itself works too
  command.plot = true;
  EXPECT_EQ(analyze_command(command), 0);
  EXPECT_TRUE(fs::exists(dir / "profiles.png"));
  EXPECT_GT(fs::file_size(dir / "profiles.png"), 10000u);
}

}  // namespace
