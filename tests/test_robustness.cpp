// The run-time health check and what `tremor run` does when a run goes wrong
// (docs/robustness.md): the check counts exactly the faults put into a state; a run whose
// grain is kicked stops at the next check with the grain named, blowup.h5, a last-good
// checkpoint that resumes, and no bad row in run.h5; loaded packings with overlaps are
// refused; an earlier run's directory needs --overwrite; SIGTERM checkpoints and exits 143
// with run.h5 matching the checkpoint.
#include <gtest/gtest.h>

#include <hdf5.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kernels/check/health.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/engine/run_faults.hpp"
#include "src/engine/simulation.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/temp_dir.hpp"

extern char** environ;

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// Sets component `a` of grain `i`'s position (or velocity) on the device.
void set_component(DeviceView<double* [3]> view, int i, int a, double value) {
  auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  host(i, a) = value;
  Kokkos::deep_copy(view, host);
}

int first_free(const Simulation& sim, int skip = 0) {
  auto type = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.type);
  for (int i = 0; i < static_cast<int>(type.extent(0)); ++i)
    if (type(i) == free_grain && skip-- == 0) return i;
  return -1;
}

int id_of(const Simulation& sim, int i) {
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.id);
  return id(i);
}

TEST(HealthCheck, HealthyPackingPasses) {
  Simulation sim = testing::random_packing(5);
  const HealthCounts c = check_health(sim.state(), sim.neighbors().contacts(), HealthLimits{});
  EXPECT_TRUE(c.ok());
  EXPECT_GT(c.max_overlap, 0.0);  // there are contacts (p = 1e-2: up to a few percent deep)
  EXPECT_LT(c.max_overlap, HealthLimits{}.max_overlap);
}

TEST(HealthCheck, CountsExactlyTheInjectedFaults) {
  Simulation sim = testing::random_packing(6);
  const int a = first_free(sim, 0), b = first_free(sim, 10), c = first_free(sim, 20);
  // a: NaN velocity; b: below the bottom wall; c: infinite force.
  set_component(sim.state().grains.velocity, a, 1, std::nan(""));
  set_component(sim.state().grains.position, b, 2, sim.walls().z_bottom - 3.0);
  set_component(sim.state().grains.force, c, 0, INFINITY);
  HealthCounts h = check_health(sim.state(), sim.neighbors().contacts(), HealthLimits{});
  EXPECT_EQ(h.non_finite, 2.0);
  EXPECT_EQ(h.outside, 1.0);
  EXPECT_FALSE(h.ok());

  // An overlap of 30% of the mean diameter between two neighbours (placed along x).
  Simulation sim2 = testing::random_packing(7);
  const ContactList& list = sim2.neighbors().contacts();
  auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  auto type = Kokkos::create_mirror_view_and_copy(HostSpace(), sim2.state().grains.type);
  auto x = Kokkos::create_mirror_view_and_copy(HostSpace(), sim2.state().grains.position);
  auto radius = Kokkos::create_mirror_view_and_copy(HostSpace(), sim2.state().grains.radius);
  int p = 0;
  while (type(first(p)) != free_grain || type(second(p)) != free_grain) ++p;
  const int i = first(p), j = second(p);
  const double rs = radius(i) + radius(j);
  x(i, 0) = x(j, 0) + 0.7 * rs;
  x(i, 1) = x(j, 1);
  x(i, 2) = x(j, 2);
  Kokkos::deep_copy(sim2.state().grains.position, x);
  h = check_health(sim2.state(), list, HealthLimits{0.1});
  EXPECT_GE(h.overlapping, 1.0);
  EXPECT_NEAR(h.max_overlap, 0.3, 1e-9);
  EXPECT_EQ(check_health(sim2.state(), list, HealthLimits{0.31}).overlapping, 0.0);

  // The monitor names both grains of the pair.
  Config config;
  config.drive.inertial_number = 1e-3;
  resolve(config);
  HealthMonitor monitor(config);
  monitor.start_phase("shear", sim2.walls().z_top - sim2.walls().z_bottom, true);
  const auto blowup = monitor.check(sim2, 100, nullptr);
  ASSERT_TRUE(blowup.has_value());
  EXPECT_NE(blowup->condition.find("check.max_overlap"), std::string::npos) << blowup->condition;
  std::vector<int> ids;
  for (const OffendingGrain& g : blowup->grains) ids.push_back(g.id);
  EXPECT_NE(std::find(ids.begin(), ids.end(), id_of(sim2, i)), ids.end());
  EXPECT_NE(std::find(ids.begin(), ids.end(), id_of(sim2, j)), ids.end());
  EXPECT_FALSE(blowup->contacts.empty());
}

TEST(HealthCheck, KineticEnergyJumpAndWallRange) {
  Simulation sim = testing::random_packing(8);
  Config config;
  config.drive.inertial_number = 1e-3;
  config.grains.count = sim.free_grains();
  resolve(config);
  const double floor = sim.free_grains() * config.derived.pressure;  // N p d^3
  const double gap = sim.walls().z_top - sim.walls().z_bottom;
  HealthMonitor monitor(config);
  monitor.start_phase("shear", gap, true);
  double ke = 0.5 * floor;
  EXPECT_FALSE(monitor.check(sim, 1, &ke).has_value());
  ke = 90 * floor;  // within ke_jump = 100 of max(previous, N p d^3)
  EXPECT_FALSE(monitor.check(sim, 2, &ke).has_value());
  ke = 90 * 101 * floor;  // more than 100 x the previous row
  const auto jump = monitor.check(sim, 3, &ke);
  ASSERT_TRUE(jump.has_value());
  EXPECT_NE(jump->condition.find("kinetic energy jumped"), std::string::npos) << jump->condition;
  EXPECT_EQ(jump->grains.size(), 5u);  // the fastest grains

  // The same gap judged against a reference twice as large (below gap_min = 0.5 of it only
  // just fails) and one a third as large (above gap_max = 2).
  HealthMonitor walls(config);
  walls.start_phase("shear", gap / 0.49, true);
  const auto low = walls.check(sim, 1, nullptr);
  ASSERT_TRUE(low.has_value());
  EXPECT_NE(low->condition.find("wall gap"), std::string::npos) << low->condition;
  walls.start_phase("preparation", gap / 0.49, false);  // no lower bound while compressing
  EXPECT_FALSE(walls.check(sim, 1, nullptr).has_value());
  walls.start_phase("shear", gap / 2.1, true);
  EXPECT_TRUE(walls.check(sim, 1, nullptr).has_value());

  // check.enabled = false checks nothing.
  config.check.enabled = false;
  HealthMonitor off(config);
  set_component(sim.state().grains.velocity, first_free(sim), 0, std::nan(""));
  EXPECT_FALSE(off.check(sim, 1, nullptr).has_value());
}

// ---- through the engine --------------------------------------------------------------

// A 60-grain scene: about a second per run.
Config small_scene(std::vector<std::string> extra = {}) {
  std::vector<std::string> sets = {"grains.count=60",           "cell.L=5.0",
                                   "time.steps=3000",           "output.thermo_every=100",
                                   "sample.every=100",          "output.checkpoint_every=1000",
                                   "prepare.ke_tolerance=1e-5", "prepare.wall_speed_tolerance=1e-3"};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", sets);
}

std::vector<double> read_doubles(const std::string& file, const std::string& name) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  const hid_t d = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
  EXPECT_GE(d, 0) << name;
  const hid_t s = H5Dget_space(d);
  const hssize_t n = H5Sget_simple_extent_npoints(s);
  std::vector<double> out(static_cast<std::size_t>(n));
  if (n > 0) H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Sclose(s);
  H5Dclose(d);
  H5Fclose(f);
  return out;
}

TEST(BlowUp, KickedGrainStopsTheRunWithDumpAndLastGoodCheckpoint) {
  TempDir dir("tremor_test_blowup");
  const Config config = small_scene();
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.path().string();
  options.quiet = true;
  RunFaults kick;
  kick.kick_step = 1500;                                       // a thermo and sample step
  kick.kick_id = 2 * config.derived.wall_grains_per_wall + 7;  // a free grain (walls come first)
  kick.kick_velocity[2] = -50.0;                               // through the bottom wall within a few steps
  std::string message;
  try {
    run_scene(config, options, kick);
  } catch (const BlowUpError& e) {
    message = e.what();
  }
  ASSERT_FALSE(message.empty()) << "the run did not stop";
  EXPECT_NE(message.find("shear phase at step"), std::string::npos) << message;
  EXPECT_NE(message.find(fmt::format("grain id {}", kick.kick_id)), std::string::npos) << message;

  // blowup.h5 names the grain, at the first check after the kick.
  const std::string dump = dir.file("blowup.h5");
  ASSERT_TRUE(fs::exists(dump));
  const std::vector<double> ids = read_doubles(dump, "/grains/id");
  EXPECT_NE(std::find(ids.begin(), ids.end(), static_cast<double>(kick.kick_id)), ids.end());
  // The last good state is that of step 1500, before the kick.
  const CheckpointData last_good = read_checkpoint(dir.file("checkpoint.h5"));
  EXPECT_EQ(last_good.shear_steps_done, 1500);
  // run.h5 has every row up to step 1500 and nothing after, all finite.
  const std::vector<double> strain = read_doubles(dir.file("run.h5"), "/samples/strain");
  EXPECT_EQ(strain.size(), 15u);
  for (const char* column : {"/thermo/ke_translational", "/thermo/z_top", "/thermo/mu_wall"})
    for (double v : read_doubles(dir.file("run.h5"), column)) ASSERT_TRUE(std::isfinite(v)) << column;
  for (double v : read_doubles(dir.file("run.h5"), "/samples/layers/stress_contact")) ASSERT_TRUE(std::isfinite(v));
  // Resuming from the last good state (no kick this time) finishes the run.
  RunOptions resume;
  resume.kernels = testing::kernels();
  resume.out_dir = options.out_dir;
  resume.quiet = true;
  EXPECT_EQ(resume_run(resume), 0);
  EXPECT_EQ(read_doubles(dir.file("run.h5"), "/samples/strain").size(), 30u);
}

// check.every adds checks between the output events: a run kicked at step 1000 with thermo
// rows every 1000 steps stops at step 1050 with check.every = 50.
TEST(BlowUp, CheckEveryStopsBetweenOutputEvents) {
  TempDir dir("tremor_test_check_every");
  const Config config = small_scene({"output.thermo_every=1000", "sample.every=1000", "check.every=50"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.path().string();
  options.quiet = true;
  RunFaults kick;
  kick.kick_step = 1000;
  kick.kick_id = 2 * config.derived.wall_grains_per_wall + 3;
  kick.kick_velocity[2] = -50.0;
  try {
    run_scene(config, options, kick);
    FAIL() << "the run did not stop";
  } catch (const BlowUpError& e) {
    EXPECT_NE(std::string(e.what()).find("(1050 steps of the phase"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_checkpoint(dir.file("checkpoint.h5")).shear_steps_done, 1000);
}

TEST(BlowUp, UnstableTimeStepIsCaughtNotCrashed) {
  // dt = t_c/2 (allowed only with time.force_dt): the preparation blows up, and is stopped.
  TempDir dir("tremor_test_unstable");
  const Config config = small_scene({"time.dt_over_tc=0.5", "time.force_dt=true"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.path().string();
  options.quiet = true;
  EXPECT_THROW(run_scene(config, options), BlowUpError);
  EXPECT_TRUE(fs::exists(dir.file("blowup.h5")));
  EXPECT_FALSE(fs::exists(dir.file("checkpoint.h5")));  // the shear never started
  for (double v : read_doubles(dir.file("run.h5"), "/thermo/ke_translational")) ASSERT_TRUE(std::isfinite(v));
  // Without force_dt the scene is refused up front.
  EXPECT_THROW(small_scene({"time.dt_over_tc=0.5"}), ConfigError);
}

TEST(OutputDirectory, EarlierRunNeedsOverwrite) {
  TempDir dir("tremor_test_overwrite");
  const Config config = small_scene({"time.steps=200"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.path().string();
  options.quiet = true;
  ASSERT_EQ(run_scene(config, options), 0);
  try {
    run_scene(config, options);
    FAIL() << "a second run into the same directory was not refused";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("run.h5"), std::string::npos) << e.what();
  }
  options.overwrite = true;
  EXPECT_EQ(run_scene(config, options), 0);
  // A path through a regular file cannot be a directory.
  RunOptions bad = options;
  bad.out_dir = dir.file("run.h5") + "/sub";
  EXPECT_THROW(run_scene(config, bad), std::runtime_error);
}

TEST(LoadedPacking, OverlappingGrainsAreRefused) {
  TempDir dir("tremor_test_overlap");
  Config config = small_scene({"time.steps=100"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.file("first");
  options.quiet = true;
  ASSERT_EQ(run_scene(config, options), 0);
  PackingData packing = read_packing(dir.file("first/packing.h5"));
  // Two free grains on one spot.
  std::vector<int> free;
  for (std::size_t k = 0; k < packing.grains.size(); ++k)
    if (packing.grains[k].type == free_grain) free.push_back(static_cast<int>(k));
  for (int a = 0; a < 3; ++a)
    packing.grains[static_cast<std::size_t>(free[5])].position[a] =
        packing.grains[static_cast<std::size_t>(free[9])].position[a];
  const std::string bad = dir.file("duplicate.h5");
  write_packing(bad, packing);
  Config from_file = small_scene({"time.steps=100", "prepare.mode=\"file\"", "prepare.packing=\"" + bad + "\""});
  options.out_dir = dir.file("second");
  try {
    run_scene(from_file, options);
    FAIL() << "a packing with two grains on one spot was run";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("prepare.packing"), std::string::npos) << m;
    EXPECT_NE(m.find("not fit to run"), std::string::npos) << m;
    EXPECT_NE(m.find("grain id"), std::string::npos) << m;
  }
}

// ---- signals, with the real executable -----------------------------------------------

// without_thread_count: the child's environment lacks OMP_NUM_THREADS and
// KOKKOS_NUM_THREADS, so that `tremor run` picks its default thread count.
int spawn_tremor(const std::vector<std::string>& args, bool without_thread_count = false) {
  std::vector<char*> argv;
  std::string exe = TREMOR_EXECUTABLE;
  argv.push_back(exe.data());
  std::vector<std::string> copy = args;
  if (!copy.empty() && copy[0] == "run")  // the kernel set under test (a resume keeps the checkpoint's)
    for (const std::string& flag : testing::kernels_flags()) copy.push_back(flag);
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<char*> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    if (without_thread_count && (entry.rfind("OMP_NUM_THREADS=", 0) == 0 || entry.rfind("KOKKOS_NUM_THREADS=", 0) == 0))
      continue;
    env.push_back(*e);
  }
  env.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), env.data()) != 0) return -1;
  return pid;
}

int wait_status(int pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}

TEST(Signals, SigtermWritesACheckpointAndExits143) {
  TempDir dir("tremor_test_sigterm");
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const std::string out = dir.file("run");
  const int pid =
      spawn_tremor({"run", scene, "--set", "grains.count=60", "--set", "cell.L=5.0", "--set", "time.steps=100000000",
                    "--set", "output.thermo_every=200", "--set", "prepare.ke_tolerance=1e-5", "--set",
                    "prepare.wall_speed_tolerance=1e-3", "--out", out, "--threads", "1", "--quiet"});
  ASSERT_GT(pid, 0);
  // packing.h5 appears when the shear starts.
  // Polls without reading a clock (nothing about speed is asserted); the ctest timeout
  // bounds a run that never gets there.
  for (int k = 0; k < 30000 && !fs::exists(out + "/packing.h5"); ++k) ::usleep(20000);
  ASSERT_TRUE(fs::exists(out + "/packing.h5"));
  ::usleep(300000);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_status(pid), 128 + SIGTERM);
  const CheckpointData c = read_checkpoint(out + "/checkpoint.h5");
  EXPECT_GT(c.shear_steps_done, 0);
  EXPECT_EQ(c.shear_steps_done % 200, 0);  // at an output event
  EXPECT_EQ(static_cast<std::int64_t>(read_doubles(out + "/run.h5", "/thermo/step").size()), c.thermo_rows);
}

// Without --threads and without a thread count in the environment, a cell below
// one_thread_below_grains runs on one thread; --resume takes the checkpoint's count (2 here,
// from a run interrupted by SIGTERM). (On a 2-core machine "all cores" is 2 as well, so there
// the second part cannot tell the checkpoint's count from Kokkos' default.)
TEST(DefaultThreads, SmallCellRunsOnOneThreadAndResumeKeepsTheCheckpointsCount) {
  TempDir dir("tremor_test_default_threads");
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  auto run_args = [&](const std::string& steps, const std::string& out) {
    std::vector<std::string> a = {"run",    scene,
                                  "--set",  "grains.count=60",
                                  "--set",  "cell.L=5.0",
                                  "--set",  "time.steps=" + steps,
                                  "--set",  "output.thermo_every=200",
                                  "--set",  "prepare.ke_tolerance=1e-5",
                                  "--set",  "prepare.wall_speed_tolerance=1e-3",
                                  "--out",  out,
                                  "--quiet"};
    return a;
  };
  const std::string first = dir.file("first");
  ASSERT_EQ(wait_status(spawn_tremor(run_args("200", first), true)), 0);
  EXPECT_EQ(read_checkpoint(first + "/checkpoint.h5").threads, 1);

  const std::string second = dir.file("second");
  std::vector<std::string> args = run_args("60000", second);
  args.insert(args.end(), {"--threads", "2"});
  const int pid = spawn_tremor(args, true);
  ASSERT_GT(pid, 0);
  for (int k = 0; k < 30000 && !fs::exists(second + "/packing.h5"); ++k) ::usleep(20000);
  ASSERT_TRUE(fs::exists(second + "/packing.h5"));
  kill(pid, SIGTERM);
  const int status = wait_status(pid);
  ASSERT_TRUE(status == 128 + SIGTERM || status == 0) << status;  // 0: it finished first
  EXPECT_EQ(read_checkpoint(second + "/checkpoint.h5").threads, 2);
  ASSERT_EQ(wait_status(spawn_tremor({"run", "--resume", second, "--quiet"}, true)), 0);
  const CheckpointData done = read_checkpoint(second + "/checkpoint.h5");
  EXPECT_EQ(done.shear_steps_done, done.shear_steps_total);
  EXPECT_EQ(done.threads, 2);
}

// SIGKILL at a random moment of the shear (after the first checkpoint), then --resume: the
// final run.h5 equals that of an uninterrupted run bit for bit, every row exactly once.
TEST(Signals, SigkillAtARandomStepThenResumeMatchesAnUninterruptedRun) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  TempDir dir("tremor_test_sigkill");
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const std::vector<std::string> sets = {
      "--set", "grains.count=60",           "--set", "cell.L=5.0",
      "--set", "time.steps=100000",         "--set", "output.thermo_every=100",
      "--set", "sample.every=200",          "--set", "output.checkpoint_every=5000",
      "--set", "prepare.ke_tolerance=1e-5", "--set", "prepare.wall_speed_tolerance=1e-3"};
  auto run_args = [&](const std::string& out) {
    std::vector<std::string> a = {"run", scene};
    a.insert(a.end(), sets.begin(), sets.end());
    for (const char* s : {"--out", out.c_str(), "--threads", "1", "--quiet"}) a.emplace_back(s);
    return a;
  };
  const std::string reference = dir.file("reference"), killed = dir.file("killed");
  ASSERT_EQ(wait_status(spawn_tremor(run_args(reference))), 0);

  std::random_device entropy;
  std::mt19937 rng(entropy());
  const int delay_ms = std::uniform_int_distribution<int>(0, 1500)(rng);
  std::printf("SIGKILL %d ms after the first checkpoint\n", delay_ms);
  const int pid = spawn_tremor(run_args(killed));
  ASSERT_GT(pid, 0);
  for (int k = 0; k < 120000 && !fs::exists(killed + "/checkpoint.h5"); ++k) ::usleep(5000);
  ::usleep(static_cast<useconds_t>(delay_ms) * 1000);
  kill(pid, SIGKILL);
  const int status = wait_status(pid);
  ASSERT_TRUE(status == 1000 + SIGKILL || status == 0) << status;  // 0: it finished first
  if (status != 0) {
    const CheckpointData c = read_checkpoint(killed + "/checkpoint.h5");
    std::printf("killed; the checkpoint is at shear step %lld\n", static_cast<long long>(c.shear_steps_done));
  }
  ASSERT_EQ(wait_status(spawn_tremor({"run", "--resume", killed, "--threads", "1", "--quiet"})), 0);
  for (const char* name : {"/thermo/step", "/thermo/time", "/thermo/strain", "/thermo/z_top", "/thermo/mu_wall",
                           "/thermo/ke_translational", "/thermo/rebuilds", "/samples/step", "/samples/time",
                           "/samples/walls/force_top", "/samples/layers/velocity", "/samples/layers/stress_contact",
                           "/samples/layers/fabric_normal", "/samples/bulk/stress_contact"}) {
    const std::vector<double> a = read_doubles(reference + "/run.h5", name), b = read_doubles(killed + "/run.h5", name);
    ASSERT_EQ(a.size(), b.size()) << name;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0) << name << " differs";
  }
  EXPECT_EQ(read_doubles(killed + "/run.h5", "/samples/step").size(), 500u);
}

}  // namespace
}  // namespace tremor
