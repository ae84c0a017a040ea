// Stress tests (ctest label `stress`; docs/robustness.md): a time-step sweep from t_c/200
// to past the stability limit, and extreme but legal scenes. Each run either finishes with
// sane invariants or is stopped by the health check (BlowUpError) or refused (ConfigError)
// with a message; nothing crashes, hangs or writes a non-finite row. The outcomes are
// printed as a table (the numbers in docs/robustness.md come from it).
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/impacts.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/temp_dir.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

std::vector<double> column(const std::string& file, const char* name) {
  std::vector<double> out;
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return out;
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  if (d >= 0) {
    const hid_t s = H5Dget_space(d);
    out.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
    if (!out.empty()) H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Sclose(s);
    H5Dclose(d);
  }
  H5Fclose(f);
  return out;
}

enum class Outcome { finished, stopped, refused };
const char* outcome_name(Outcome o) {
  return o == Outcome::finished ? "finished" : o == Outcome::stopped ? "stopped by the check" : "refused";
}

struct Result {
  Outcome outcome = Outcome::finished;
  std::string message;  // first line of the error
  double gap = 0;       // z_top - z_bottom - wall diameter at the end of the preparation
  double mu_wall = 0;   // mean of /thermo/mu_wall over the shear rows
  int grains_between = 0, grains = 0;
};

// Runs the small base scene with `sets` in a fresh directory; every outcome is checked for
// the invariants that hold whatever happened.
Result run(const std::vector<std::string>& sets, const std::string& dir) {
  std::vector<std::string> all = {"grains.count=120",          "cell.L=5.0",
                                  "time.steps=4000",           "output.thermo_every=200",
                                  "sample.every=400",          "output.checkpoint_every=0",
                                  "prepare.ke_tolerance=1e-5", "prepare.wall_speed_tolerance=1e-3"};
  all.insert(all.end(), sets.begin(), sets.end());
  Result r;
  Config config;
  try {
    config = load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", all);
  } catch (const ConfigError& e) {
    r.outcome = Outcome::refused;
    r.message = e.what();
    EXPECT_FALSE(r.message.empty());
    EXPECT_EQ(r.message.find('\n'), std::string::npos) << r.message;
    return r;
  }
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir;
  options.quiet = true;
  try {
    EXPECT_EQ(run_scene(config, options), 0);
  } catch (const BlowUpError& e) {
    r.outcome = Outcome::stopped;
    r.message = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
    EXPECT_TRUE(fs::exists(dir + "/blowup.h5")) << r.message;
  } catch (const std::runtime_error& e) {
    r.outcome = Outcome::refused;  // e.g. a preparation that does not settle
    r.message = e.what();
  }
  // Whatever the outcome: run.h5 is readable and every row in it is finite.
  const std::string run_h5 = dir + "/run.h5";
  if (fs::exists(run_h5)) {
    for (const char* name : {"/thermo/ke_translational", "/thermo/z_top", "/thermo/mu_wall", "/thermo/max_overlap"})
      for (double v : column(run_h5, name)) EXPECT_TRUE(std::isfinite(v)) << name << " in " << run_h5;
  }
  if (r.outcome == Outcome::finished) {
    const PackingData start = read_packing(dir + "/packing.h5");
    r.gap = start.walls.z_top - start.walls.z_bottom - config.walls.diameter;
    const PackingData end = read_packing(dir + "/final.h5");
    for (const HostGrain& g : end.grains)
      if (g.type == free_grain) {
        ++r.grains;
        if (g.position[2] > end.walls.z_bottom && g.position[2] < end.walls.z_top) ++r.grains_between;
      }
    EXPECT_EQ(r.grains_between, r.grains) << "grains lost";
    const std::vector<double> mu = column(run_h5, "/thermo/mu_wall"), phase = column(run_h5, "/thermo/phase");
    double sum = 0;
    int n = 0;
    for (std::size_t k = 0; k < mu.size(); ++k)
      if (phase[k] == 1) {
        sum += mu[k];
        ++n;
      }
    r.mu_wall = n > 0 ? sum / n : 0;
  }
  return r;
}

// Below the limit the impact restitution converges to e_n (error ~ dt^2); the
// scene runs up to t_c/5 without force_dt; past it, with force_dt, a run either finishes or
// is stopped by the check; past dt = t_c the scene is refused.
TEST(StressDt, ConvergesBelowTheLimitAndIsCaughtAbove) {
  TempDir tmp("tremor_stress_dt");
  std::printf("dt/t_c    e (target 0.5)   scene outcome          note\n");
  double previous_error = 0;
  int stopped = 0;
  for (double r : {0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0}) {
    const double e = r <= 1.0 ? testing::head_on(Damping::restitution, 0.5, 0.5, 0.5, false, r).restitution : NAN;
    std::vector<std::string> sets = {fmt::format("time.dt_over_tc={}", r)};
    if (r > 0.2) sets.emplace_back("time.force_dt=true");
    // The same physical shear time at every dt: steps scale as 1/dt.
    sets.push_back(fmt::format("time.steps={}", static_cast<long long>(std::lround(4000 * 0.02 / r))));
    const Result res = run(sets, tmp.file(fmt::format("dt{}", r)));
    std::printf("%-9g %-16.6g %-22s %s\n", r, e, outcome_name(res.outcome), res.message.substr(0, 90).c_str());
    // The restitution error grows as dt^2 (velocity Verlet) and is 1% at t_c/20.
    if (r <= 0.05) {
      const double error = std::fabs(e - 0.5);
      if (r == 0.01) {
        EXPECT_GT(error / previous_error, 3.5);
        EXPECT_LT(error / previous_error, 4.5);
      }
      EXPECT_LT(error, 0.011 * 0.5) << r;
      previous_error = error;
    }
    if (r <= 0.2) {
      EXPECT_EQ(res.outcome, Outcome::finished) << r << ": " << res.message;
    } else if (r <= 1.0) {
      EXPECT_NE(res.outcome, Outcome::refused) << r << ": " << res.message;
    } else {
      EXPECT_EQ(res.outcome, Outcome::refused) << r;
    }
    if (res.outcome == Outcome::stopped) ++stopped;
  }
  // The stability limit lies between t_c/5 and t_c: some forced run past it is stopped.
  EXPECT_GE(stopped, 1);
}

TEST(StressScenes, ExtremeButLegalScenesRunOrAreRefused) {
  TempDir tmp("tremor_stress_scenes");
  const std::vector<std::pair<std::string, std::vector<std::string>>> scenes = {
      {"Gamma = 1000", {"drive.gamma=1000", "drive.amplitude=0.05"}},
      {"A~ = 0.5", {"drive.gamma=10", "drive.amplitude=0.5"}},
      {"p~ = 1e-2", {"drive.pressure=1e-2"}},  // overlaps near 10%: the check stops it
      {"p~ = 1e-2, max_overlap 0.3", {"drive.pressure=1e-2", "check.max_overlap=0.3"}},
      {"p~ = 1e-6", {"drive.pressure=1e-6", "time.steps=400"}},
      {"e_n = 0.05", {"contact.restitution=0.05"}},
      {"e_n = 0.99", {"contact.restitution=0.99"}},
      {"mu_g = 0", {"contact.friction=0"}},
      {"mu_g = 1", {"contact.friction=1"}},
      {"diameters 0.5..1.5", {"grains.diameter_min=0.5", "grains.diameter_max=1.5", "cell.L=6.0"}},
      {"L = 4 d_max", {"grains.distribution=\"monodisperse\"", "cell.L=4.0"}},
      {"N = 1", {"grains.count=1"}},
  };
  std::printf("%-22s %-21s %-9s %s\n", "scene", "outcome", "mu_wall", "message");
  int index = 0;
  for (const auto& [name, sets] : scenes) {
    SCOPED_TRACE(name);
    const Result r = run(sets, tmp.file("s" + std::to_string(index++)));
    std::printf("%-22s %-21s %-9.4g %s\n", name.c_str(), outcome_name(r.outcome), r.mu_wall,
                r.message.substr(0, 100).c_str());
    if (r.outcome == Outcome::finished) {
      EXPECT_TRUE(std::isfinite(r.mu_wall));
    } else {
      EXPECT_FALSE(r.message.empty());
    }
  }
}

}  // namespace
}  // namespace tremor

namespace tremor {
namespace {

// N = 1e6 free grains (L = 100 d): the scene is built, 200 preparation steps run, and the run
// stops with the preparation's own message (it cannot settle in 200 steps). About 90 s of
// one core, so only with TREMOR_STRESS_HUGE=1 (docs/robustness.md has the measured numbers).
TEST(StressScenes, MillionGrainsRunAndStopWithAMessage) {
  if (std::getenv("TREMOR_STRESS_HUGE") == nullptr)
    GTEST_SKIP() << "set TREMOR_STRESS_HUGE=1 to run the 1e6-grain case (about 90 s of one core)";
  TempDir tmp("tremor_stress_huge");
  const Config config =
      load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml",
                  {"grains.count=1000000", "cell.L=100", "prepare.max_steps=200", "output.thermo_every=100"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = tmp.file("run");
  options.quiet = true;
  try {
    run_scene(config, options);
    FAIL() << "200 steps cannot settle a million grains";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("preparation did not settle within prepare.max_steps = 200"),
              std::string::npos)
        << e.what();
  }
  for (double v : column(tmp.file("run/run.h5"), "/thermo/ke_translational")) EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(column(tmp.file("run/run.h5"), "/thermo/step").size(), 2u);
}

}  // namespace
}  // namespace tremor
