// Faults of accepted input that used to crash or hang `tremor run` (docs/robustness.md, "Fault
// classes"): thread counts above the backend's pool, huge drive values, k_t = 0, signals and
// preparation limits that waited for an output event, --set values blamed on the scene file,
// bad `tremor analyze` arguments. Each case runs the real executable.
#include <gtest/gtest.h>

#include <hdf5.h>
#include <sys/resource.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "src/io/checkpoint.hpp"
#include "tests/support/raw_datasets.hpp"
#include "tests/support/temp_dir.hpp"

extern char** environ;

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const std::string kScene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
// A 60-grain cell that settles in about a second.
const std::vector<std::string> kSmall = {
    "--set", "grains.count=60",           "--set", "cell.L=5.0",
    "--set", "prepare.ke_tolerance=1e-5", "--set", "prepare.wall_speed_tolerance=1e-3"};

struct Child {
  pid_t pid = -1;
  std::string log;  // stdout and stderr
};

// Starts tremor with `args`; `env` entries (NAME=VALUE) replace or add to the environment.
Child start(const std::vector<std::string>& args, const std::string& log, const std::vector<std::string>& env = {}) {
  std::vector<std::string> argv_text = {TREMOR_EXECUTABLE};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_text;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    bool replaced = false;
    for (const std::string& n : env) replaced |= entry.rfind(n.substr(0, n.find('=') + 1), 0) == 0;
    if (!replaced) env_text.push_back(entry);
  }
  env_text.insert(env_text.end(), env.begin(), env.end());
  std::vector<char*> envp;
  for (std::string& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  Child c;
  c.log = log;
  if (posix_spawn(&c.pid, argv[0], &actions, nullptr, argv.data(), envp.data()) != 0) c.pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return c;
}

// The exit status (1000 + signal if killed by one).
int wait_for(const Child& c) {
  int status = 0;
  waitpid(c.pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}

std::string text_of(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs tremor to the end: exit status and output.
std::pair<int, std::string> tremor(const std::vector<std::string>& args, const TempDir& dir,
                                   const std::vector<std::string>& env = {}) {
  const std::string log = dir.file("log.txt");
  const int status = wait_for(start(args, log, env));
  return {status, text_of(log)};
}

std::vector<std::string> run_args(const std::string& out, std::vector<std::string> extra) {
  std::vector<std::string> a = {"run", kScene, "--out", out, "--quiet"};
  a.insert(a.end(), kSmall.begin(), kSmall.end());
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST(ThreadCounts, AboveTheBackendsPoolAreRefusedWithTheLimitNamed) {
  TempDir dir("tremor_test_threads_limit");
  auto [status, log] = tremor(run_args(dir.file("a"), {"--set", "time.steps=100", "--threads", "600"}), dir);
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("--threads = 600: must be in [1, 512]"), std::string::npos) << log;
  std::tie(status, log) = tremor(run_args(dir.file("b"), {"--set", "time.steps=100"}), dir, {"OMP_NUM_THREADS=600"});
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("OMP_NUM_THREADS = 600"), std::string::npos) << log;
  std::tie(status, log) =
      tremor(run_args(dir.file("c"), {"--set", "time.steps=100"}), dir, {"KOKKOS_NUM_THREADS=4096"});
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("KOKKOS_NUM_THREADS = 4096"), std::string::npos) << log;
  std::tie(status, log) = tremor({"sweep", std::string(TREMOR_SOURCE_DIR) + "/inputs/campaigns/quick.toml", "--out",
                                  dir.file("s"), "--threads", "1000"},
                                 dir);
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("--threads = 1000"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(dir.file("s")));  // refused before anything was created
}

// Huge but finite drive values blow the cell up: stopped by the health check (exit 3), not a
// crash in the neighbour build.
TEST(HugeDrive, GravityAndVibrationBlowUpsStopWithExitThree) {
  TempDir dir("tremor_test_huge_drive");
  int run = 0;
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{"--set", "drive.gravity=[1e300, 0, 0]"},
        std::vector<std::string>{"--set", "drive.gravity=[0, -1e300, 1e300]"},
        std::vector<std::string>{"--set", "drive.gamma=1e300", "--set", "drive.amplitude=10"}}) {
    std::vector<std::string> extra = {"--set", "time.steps=300", "--threads", "1"};
    extra.insert(extra.end(), sets.begin(), sets.end());
    const auto [status, log] = tremor(run_args(dir.file("run" + std::to_string(run++)), extra), dir);
    EXPECT_EQ(status, 3) << sets[1] << "\n" << log;
    EXPECT_NE(log.find("run stopped by the health check"), std::string::npos) << log;
  }
}

TEST(SceneValues, ZeroTangentialStiffnessIsRefusedWithTheReason) {
  TempDir dir("tremor_test_kt_zero");
  const auto [status, log] = tremor({"check", kScene, "--set", "contact.kt_over_kn=0"}, dir);
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("contact.kt_over_kn = 0: must be in [1e-06, 1]"), std::string::npos) << log;
}

// A range error of a value given by --set names that --set, not the scene file.
TEST(SceneValues, RangeErrorsOfSetValuesNameTheSet) {
  TempDir dir("tremor_test_set_blame");
  const auto [status, log] = tremor({"check", kScene, "--set", "drive.pressure=5"}, dir);
  EXPECT_EQ(status, 2) << log;
  EXPECT_EQ(log.rfind("tremor: error: --set drive.pressure=5: drive.pressure = 5: must be in", 0), 0u) << log;
}

// With output.thermo_every far beyond the run, SIGTERM still stops the shear (with a
// checkpoint at that step), and the health check still runs (check.every).
TEST(OwnCadence, SigtermIsActedOnWhateverTheOutputInterval) {
  TempDir dir("tremor_test_cadence_signal");
  const std::string out = dir.file("run");
  const Child c = start(run_args(out, {"--set", "time.steps=1000000000", "--set", "output.thermo_every=1000000000",
                                       "--set", "sample.every=1000000000", "--threads", "1"}),
                        dir.file("log.txt"));
  ASSERT_GT(c.pid, 0);
  // The shear has started once packing.h5 is there (the preparation's events are thermo rows
  // too, but it ends at max_steps or when settled, which it checks at prepare.max_steps).
  for (int k = 0; k < 3000 && !fs::exists(out + "/packing.h5"); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(out + "/packing.h5")) << text_of(c.log);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(c.pid, SIGTERM);
  // No output event falls in the run (thermo, samples and checkpoints 1e9 steps apart): the
  // run can only stop here if the shear loop looks at the signal on its own cadence.
  const int status = wait_for(c);
  EXPECT_EQ(status, 128 + SIGTERM) << text_of(c.log);
  EXPECT_TRUE(fs::exists(out + "/checkpoint.h5"));
  EXPECT_NE(text_of(c.log).find("interrupted by SIGTERM at shear step"), std::string::npos) << text_of(c.log);
}

// prepare.max_steps ends a preparation whose thermo rows are further apart than the limit.
TEST(OwnCadence, PreparationLimitIsExactWhateverTheOutputInterval) {
  TempDir dir("tremor_test_cadence_prepare");
  const auto [status, log] =
      tremor(run_args(dir.file("run"), {"--set", "prepare.max_steps=700", "--set", "output.thermo_every=1000000000",
                                        "--set", "prepare.ke_tolerance=1e-30", "--threads", "1"}),
             dir);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("preparation did not settle within prepare.max_steps = 700"), std::string::npos) << log;
}

// ---- owned run directories -------------------------------------------------------------

// Waits (polling, at most ~60 s) for `path` to exist.
bool wait_for_file(const std::string& path) {
  for (int k = 0; k < 3000 && !fs::exists(path); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return fs::exists(path);
}

// A second `tremor run`, `run --overwrite`, `run --resume` or `batch` into a directory that a
// live run writes is refused at once, naming the live run's pid; the live run is unharmed.
TEST(TwoWriters, SecondWriterIsRefusedAtOnceWithTheOwnersPid) {
  TempDir dir("tremor_test_two_writers");
  const std::string out = dir.file("run");
  const Child first = start(run_args(out, {"--set", "time.steps=100000000", "--threads", "1"}), dir.file("first.txt"));
  ASSERT_GT(first.pid, 0);
  ASSERT_TRUE(wait_for_file(out + "/run.h5")) << text_of(first.log);
  const std::string owner = "pid " + std::to_string(first.pid);
  for (const std::vector<std::string>& args :
       {run_args(out, {"--set", "time.steps=100"}), run_args(out, {"--set", "time.steps=100", "--overwrite"}),
        std::vector<std::string>{"run", "--resume", out, "--quiet"},
        std::vector<std::string>{"batch", "--resume", out, "--quiet"}}) {
    const auto [status, log] = tremor(args, dir);
    EXPECT_EQ(status, 2) << args[1] << " " << args[2] << ": " << log;
    EXPECT_NE(log.find("is in use by another tremor process (" + owner), std::string::npos) << log;
    // Refused while the owner still runs (its 1e8 steps are far from done): not after waiting for it.
    EXPECT_EQ(kill(first.pid, 0), 0) << "the first run ended before the second was refused";
  }
  ASSERT_TRUE(wait_for_file(out + "/packing.h5")) << text_of(first.log);
  kill(first.pid, SIGTERM);
  EXPECT_EQ(wait_for(first), 128 + SIGTERM) << text_of(first.log);
  EXPECT_TRUE(fs::exists(out + "/run.h5"));
  EXPECT_TRUE(fs::exists(out + "/checkpoint.h5"));
  // Once the owner is gone the directory is free: a resume continues it (stopped again here).
  const Child resumed = start({"run", "--resume", out, "--quiet", "--threads", "1"}, dir.file("resumed.txt"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(resumed.pid, SIGTERM);
  const int resumed_status = wait_for(resumed);
  EXPECT_TRUE(resumed_status == 128 + SIGTERM || resumed_status == 1000 + SIGTERM) << text_of(resumed.log);
  EXPECT_EQ(text_of(resumed.log).find("in use"), std::string::npos) << text_of(resumed.log);
}

// Two sweeps of one shard of a campaign: the second is refused at once.
TEST(TwoWriters, SecondSweepOfAShardIsRefused) {
  TempDir dir("tremor_test_two_sweeps");
  const std::string campaign = dir.file("c.toml");
  {
    std::ofstream f(campaign);
    f << "name = \"c\"\nscene = \"" << kScene << "\"\n[set]\n\"grains.count\" = 60\n\"cell.L\" = 5.0\n"
      << "\"time.steps\" = 100000000\n\"prepare.ke_tolerance\" = 1e-5\n\"prepare.wall_speed_tolerance\" = 1e-3\n"
      << "[grid]\n\"contact.friction\" = [0.3, 0.5]\n";
  }
  const std::string out = dir.file("campaign");
  const Child first = start({"sweep", campaign, "--out", out, "--jobs", "1", "--quiet"}, dir.file("first.txt"));
  ASSERT_GT(first.pid, 0);
  ASSERT_TRUE(wait_for_file(out + "/index.csv")) << text_of(first.log);
  const auto [status, log] = tremor({"sweep", campaign, "--out", out, "--jobs", "1", "--quiet"}, dir);
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("is in use by another tremor process (pid " + std::to_string(first.pid)), std::string::npos)
      << log;
  kill(first.pid, SIGTERM);
  const int first_status = wait_for(first);
  EXPECT_EQ(first_status, 128 + SIGTERM) << text_of(first.log);
  // No point was marked failed by the refused sweep.
  for (const auto& entry : fs::recursive_directory_iterator(out)) EXPECT_NE(entry.path().filename(), "failed");
}

// --overwrite checks everything first: a packing inside the earlier run's directory is read
// before that run is set aside; a new run that fails before its first checkpoint leaves the
// earlier run's files intact in DIR/.tremor-overwritten.
TEST(Overwrite, EarlierRunSurvivesUntilTheNewRunsFirstCheckpoint) {
  TempDir dir("tremor_test_overwrite_safe");
  const std::string out = dir.file("run");
  auto [status, log] = tremor(run_args(out, {"--set", "time.steps=200", "--threads", "1"}), dir);
  ASSERT_EQ(status, 0) << log;
  const std::string earlier_run_h5 = text_of(out + "/run.h5");
  // The new run's packing is the earlier run's packing.h5.
  std::tie(status, log) =
      tremor(run_args(out, {"--set", "time.steps=200", "--threads", "1", "--overwrite", "--set",
                            "prepare.mode=\"file\"", "--set", "prepare.packing=\"" + out + "/packing.h5\""}),
             dir);
  EXPECT_EQ(status, 0) << log;
  EXPECT_FALSE(fs::exists(out + "/.tremor-overwritten"));  // discarded after the new run's checkpoint
  // A new run that blows up in its preparation: the earlier run stays, byte for byte.
  const std::string before = text_of(out + "/run.h5");
  std::tie(status, log) =
      tremor({"run", kScene, "--out", out, "--overwrite", "--threads", "1", "--set", "grains.count=60", "--set",
              "cell.L=5.0", "--set", "time.dt_over_tc=0.9", "--set", "time.force_dt=true"},
             dir);
  EXPECT_EQ(status, 3) << log;
  EXPECT_NE(log.find(".tremor-overwritten"), std::string::npos) << log;
  EXPECT_EQ(text_of(out + "/.tremor-overwritten/run.h5"), before);
  EXPECT_TRUE(fs::exists(out + "/.tremor-overwritten/checkpoint.h5"));
  // Without --overwrite the directory is still refused (it holds the set-aside run).
  std::tie(status, log) = tremor(run_args(out, {"--set", "time.steps=200"}), dir);
  EXPECT_EQ(status, 2) << log;
  static_cast<void>(earlier_run_h5);
}

// ---- a failing disk ------------------------------------------------------------------------

// Runs tremor with the file-size limit `limit_bytes` (setrlimit RLIMIT_FSIZE, as `ulimit -f`)
// and SIGXFSZ ignored: a write beyond the limit then fails with EFBIG, as on a full disk.
int run_with_file_size_limit(const std::vector<std::string>& args, const std::string& log, rlim_t limit_bytes) {
  std::vector<std::string> argv_text = {TREMOR_EXECUTABLE};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{limit_bytes, limit_bytes};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}

// Every dataset of /thermo and /observables of a run file can be read (no damaged chunk),
// holds finite numbers, and /thermo's columns have one length; "" or what is wrong.
std::string unreadable_rows(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return path + " cannot be opened";
  std::string why;
  std::vector<hsize_t> thermo_rows;
  for (const char* group : {"/thermo", "/samples", "/samples/walls", "/samples/layers", "/samples/bulk"}) {
    if (H5Lexists(file, group, H5P_DEFAULT) <= 0) continue;
    const hid_t g = H5Gopen2(file, group, H5P_DEFAULT);
    H5G_info_t info{};
    H5Gget_info(g, &info);
    for (hsize_t k = 0; k < info.nlinks && why.empty(); ++k) {
      char name[256] = "";
      H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, name, sizeof name, H5P_DEFAULT);
      const hid_t object = H5Oopen(g, name, H5P_DEFAULT);
      if (object < 0) {
        why = std::string(group) + "/" + name + " cannot be opened";
        break;
      }
      if (H5Iget_type(object) == H5I_DATASET) {
        const hid_t space = H5Dget_space(object);
        hsize_t dims[4] = {0, 0, 0, 0};
        H5Sget_simple_extent_dims(space, dims, nullptr);
        const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
        std::vector<double> values(n);
        if (n > 0 && H5Dread(object, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
          why = std::string(group) + "/" + name + " cannot be read";
        const bool layer_quantity = std::string(group) == "/samples/layers" || std::string(group) == "/samples/bulk";
        for (const double v : values)
          if (!layer_quantity && !std::isfinite(v))
            why = std::string(group) + "/" + name + " holds " + std::to_string(v);
        if (std::string(group) == "/thermo") thermo_rows.push_back(dims[0]);
        H5Sclose(space);
      }
      H5Oclose(object);
    }
    H5Gclose(g);
  }
  for (const hsize_t rows : thermo_rows)
    if (rows != thermo_rows.front()) why = "the /thermo columns differ in length";
  if (H5Fclose(file) < 0 && why.empty()) why = path + " cannot be closed";
  return why;
}

// A file-size limit hit at random moments of a run (>= 20 trials): every time the run ends
// with exit 1 naming the file and errno (or finishes, if the limit was not reached), run.h5
// stays readable with finite rows, checkpoint.h5 stays valid, and `tremor run --resume`
// without the limit finishes the run bit for bit as an uninterrupted one, its snapshots and
// contact frames included.
TEST(FullDisk, FileSizeLimitAtRandomMomentsLosesNothing) {
  TempDir dir("tremor_test_full_disk");
  // A packing made once, so that each trial is only a short shear.
  auto [status, log] = tremor(
      run_args(dir.file("prep"), {"--set", "time.steps=1", "--set", "output.checkpoint_every=0", "--threads", "1"}),
      dir);
  ASSERT_EQ(status, 0) << log;
  const std::vector<std::string> shear = {"--set",     "prepare.mode=\"file\"",
                                          "--set",     "prepare.packing=\"" + dir.file("prep/packing.h5") + "\"",
                                          "--set",     "time.steps=3000",
                                          "--set",     "output.thermo_every=50",
                                          "--set",     "sample.every=100",
                                          "--set",     "output.checkpoint_every=500",
                                          "--set",     "output.snapshot_every=1000",
                                          "--set",     "output.contacts_every=1000",
                                          "--threads", "1"};
  const std::string reference = dir.file("reference");
  std::tie(status, log) = tremor(run_args(reference, shear), dir);
  ASSERT_EQ(status, 0) << log;
  const auto run_h5_size = static_cast<rlim_t>(fs::file_size(reference + "/run.h5"));
  std::random_device entropy;
  const unsigned seed = entropy();
  std::printf("seed %u; reference run.h5 of %llu bytes\n", seed, static_cast<unsigned long long>(run_h5_size));
  std::mt19937 rng(seed);
  int hit = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const std::string out = dir.file("trial" + std::to_string(trial));
    const rlim_t limit = std::uniform_int_distribution<rlim_t>(4096, run_h5_size + 16384)(rng);
    const int limited = run_with_file_size_limit(run_args(out, shear), dir.file("limited.txt"), limit);
    const std::string limited_log = text_of(dir.file("limited.txt"));
    SCOPED_TRACE("trial " + std::to_string(trial) + ", limit " + std::to_string(limit) + " bytes: " + limited_log);
    ASSERT_TRUE(limited == 0 || limited == 1) << limited;
    if (limited == 1) {
      ++hit;
      EXPECT_NE(limited_log.find("errno 27"), std::string::npos);
      EXPECT_NE(limited_log.find(out), std::string::npos);  // the file is named
    }
    if (fs::exists(out + "/run.h5")) {
      EXPECT_EQ(unreadable_rows(out + "/run.h5"), "");
    }
    if (!fs::exists(out + "/checkpoint.h5")) continue;  // failed before the first checkpoint
    EXPECT_NO_THROW(read_checkpoint(out + "/checkpoint.h5"));
    std::tie(status, log) = tremor({"run", "--resume", out, "--quiet", "--threads", "1"}, dir);
    ASSERT_EQ(status, 0) << log;
    for (const char* group : {"/thermo", "/samples", "/particles", "/connectivity", "/contacts"})
      testing::expect_same_datasets(reference + "/run.h5", out + "/run.h5", group);
  }
  std::printf("%d of 20 trials hit the limit\n", hit);
  EXPECT_GE(hit, 10);
}

// ---- damaged and foreign state -------------------------------------------------------------

bool same_bytes(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

// Every field of two checkpoints, bit for bit: a resume from either takes the same steps.
bool same_checkpoint(const CheckpointData& a, const CheckpointData& b) {
  const PackingData &p = a.packing, &q = b.packing;
  bool same =
      a.config_toml == b.config_toml && a.shear_steps_done == b.shear_steps_done &&
      a.shear_steps_total == b.shear_steps_total && a.preparation_steps == b.preparation_steps &&
      same_bytes(&a.shear_start_gap, &b.shear_start_gap, sizeof(double)) && a.simulation_step == b.simulation_step &&
      a.neighbor_rebuilds == b.neighbor_rebuilds && a.backend == b.backend && a.threads == b.threads &&
      a.thermo_rows == b.thermo_rows && a.observable_samples == b.observable_samples && a.snapshots == b.snapshots &&
      a.snapshot_steps == b.snapshot_steps && a.snapshot_times.size() == b.snapshot_times.size() &&
      same_bytes(a.snapshot_times.data(), b.snapshot_times.data(), a.snapshot_times.size() * sizeof(double)) &&
      same_bytes(&a.geometry, &b.geometry, sizeof a.geometry) && a.run_id == b.run_id && a.scene_hash == b.scene_hash &&
      p.ids == q.ids && p.grains.size() == q.grains.size() && p.contacts.size() == q.contacts.size() &&
      same_bytes(&p.walls, &q.walls, sizeof p.walls) && same_bytes(&p.L, &q.L, sizeof p.L) &&
      same_bytes(&p.density, &q.density, sizeof p.density) && same_bytes(&p.top_mass, &q.top_mass, sizeof p.top_mass);
  for (std::size_t k = 0; same && k < p.grains.size(); ++k) {
    const HostGrain &x = p.grains[k], &y = q.grains[k];
    same = x.type == y.type && same_bytes(x.position, y.position, sizeof x.position) &&
           same_bytes(x.velocity, y.velocity, sizeof x.velocity) && same_bytes(x.omega, y.omega, sizeof x.omega) &&
           same_bytes(&x.radius, &y.radius, sizeof x.radius) && same_bytes(&x.mass, &y.mass, sizeof x.mass) &&
           same_bytes(p.force[k].data(), q.force[k].data(), 24) &&
           same_bytes(p.torque[k].data(), q.torque[k].data(), 24);
  }
  for (std::size_t c = 0; same && c < p.contacts.size(); ++c)
    same = p.contacts[c].id_a == q.contacts[c].id_a && p.contacts[c].id_b == q.contacts[c].id_b &&
           same_bytes(p.contacts[c].shear, q.contacts[c].shear, sizeof p.contacts[c].shear);
  return same;
}

// A shear of 1000 steps from a packing made once; checkpoints every 500 steps.
std::vector<std::string> short_shear(const TempDir& dir) {
  if (!fs::exists(dir.file("prep/packing.h5"))) {
    const auto [status, log] = tremor(
        run_args(dir.file("prep"), {"--set", "time.steps=1", "--set", "output.checkpoint_every=0", "--threads", "1"}),
        dir);
    EXPECT_EQ(status, 0) << log;
  }
  return {"--set",     "prepare.mode=\"file\"",
          "--set",     "prepare.packing=\"" + dir.file("prep/packing.h5") + "\"",
          "--set",     "time.steps=1000",
          "--set",     "output.thermo_every=50",
          "--set",     "sample.every=100",
          "--set",     "output.checkpoint_every=500",
          "--threads", "1"};
}

// 16 bytes inverted at >= 100 random places of checkpoint.h5: each damaged file is refused
// with the file named, or (the bytes were unused) read back bit for bit as it was written, so
// that a resume from it is the resume from the undamaged file. Each read runs in a child
// process, so that a crash or hang inside libhdf5 is caught too.
TEST(DamagedState, ByteFlipsInACheckpointAreRefusedOrHarmless) {
  TempDir dir("tremor_test_checkpoint_flips");
  const std::string out = dir.file("run");
  auto [status, log] = tremor(run_args(out, short_shear(dir)), dir);
  ASSERT_EQ(status, 0) << log;
  const std::string path = out + "/checkpoint.h5";
  const CheckpointData original = read_checkpoint(path);
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(bytes.size(), 1000u);
  std::random_device entropy;
  const unsigned seed = entropy();
  std::printf("seed %u; checkpoint.h5 of %zu bytes\n", seed, bytes.size());
  std::mt19937 rng(seed);
  const std::string damaged = dir.file("damaged.h5");
  int refused = 0, harmless = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const std::size_t at = std::uniform_int_distribution<std::size_t>(0, bytes.size() - 16)(rng);
    std::vector<char> copy = bytes;
    for (std::size_t k = at; k < at + 16; ++k) copy[k] = static_cast<char>(~copy[k]);
    {
      std::ofstream f(damaged, std::ios::binary | std::ios::trunc);
      f.write(copy.data(), static_cast<std::streamsize>(copy.size()));
    }
    const pid_t pid = fork();
    if (pid == 0) {
      alarm(20);
      try {
        const CheckpointData read = read_checkpoint(damaged);
        _exit(same_checkpoint(read, original) ? 1 : 2);
      } catch (const std::runtime_error& e) {
        const std::string m = e.what();
        _exit(m.find(damaged) != std::string::npos && m.find('\n') == std::string::npos ? 0 : 3);
      }
    }
    int wait_status = 0;
    waitpid(pid, &wait_status, 0);
    const int result = WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 1000 + WTERMSIG(wait_status);
    EXPECT_TRUE(result == 0 || result == 1) << "bytes " << at << ".." << at + 15 << ": "
                                            << (result == 2   ? "accepted with different contents"
                                                : result == 3 ? "refused without naming the file on one line"
                                                              : "crashed or hung (" + std::to_string(result) + ")");
    (result == 0 ? refused : harmless) += result <= 1 ? 1 : 0;
  }
  std::printf("%d refused, %d harmless (unused bytes)\n", refused, harmless);
  EXPECT_GT(refused, 60);
}

// A checkpoint (finished or not) or a run.h5 of another run in a run directory is refused,
// naming both runs, never resumed or taken as "already finished".
TEST(DamagedState, ForeignCheckpointOrRunFileIsRefused) {
  TempDir dir("tremor_test_foreign");
  const std::vector<std::string> shear = short_shear(dir);
  auto [status, log] = tremor(run_args(dir.file("finished"), shear), dir);
  ASSERT_EQ(status, 0) << log;
  // An interrupted run: its first checkpoint, then SIGTERM.
  const std::string interrupted = dir.file("interrupted");
  std::vector<std::string> long_shear = shear;
  long_shear.insert(long_shear.end(), {"--set", "time.steps=100000000"});
  const Child c = start(run_args(interrupted, long_shear), dir.file("interrupted.txt"));
  ASSERT_TRUE(wait_for_file(interrupted + "/checkpoint.h5")) << text_of(c.log);
  kill(c.pid, SIGTERM);
  ASSERT_EQ(wait_for(c), 128 + SIGTERM) << text_of(c.log);
  fs::copy_file(interrupted + "/checkpoint.h5", dir.file("own_checkpoint.h5"));
  // The finished run's checkpoint copied in.
  fs::copy_file(dir.file("finished/checkpoint.h5"), interrupted + "/checkpoint.h5",
                fs::copy_options::overwrite_existing);
  std::tie(status, log) = tremor({"run", "--resume", interrupted, "--threads", "1"}, dir);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("belongs to run"), std::string::npos) << log;
  EXPECT_EQ(log.find("already finished"), std::string::npos) << log;
  // Its own checkpoint back, but the finished run's run.h5.
  fs::copy_file(dir.file("own_checkpoint.h5"), interrupted + "/checkpoint.h5", fs::copy_options::overwrite_existing);
  fs::copy_file(dir.file("finished/run.h5"), interrupted + "/run.h5", fs::copy_options::overwrite_existing);
  std::tie(status, log) = tremor({"run", "--resume", interrupted, "--threads", "1"}, dir);
  EXPECT_EQ(status, 1) << log;
  EXPECT_NE(log.find("belongs to run"), std::string::npos) << log;
}

// A packing whose grains contradict the scene (density, diameters) is refused before the run.
TEST(DamagedState, PackingThatContradictsTheSceneIsRefused) {
  TempDir dir("tremor_test_packing_scene");
  std::vector<std::string> shear = short_shear(dir);
  for (const auto& [set, expected] :
       {std::pair<std::string, std::string>{"grains.density=2", "grains.density = 2"},
        {"grains.diameter_max=1.1", "in [grains.diameter_min, grains.diameter_max] = [0.8, 1.1]"},
        {"walls.diameter=0.9", "walls.diameter = 0.9"}}) {
    std::vector<std::string> args = shear;
    args.insert(args.end(), {"--set", set});
    const auto [status, log] = tremor(run_args(dir.file("run_" + set.substr(0, set.find('='))), args), dir);
    EXPECT_EQ(status, 1) << set << ": " << log;
    EXPECT_NE(log.find(expected), std::string::npos) << set << ": " << log;
  }
}

// ---- the run fuzzer's cases ------------------------------------------------------------------

// Every tests/fuzz_cases/run_*.toml (cases of `fuzz_config --runs`) is refused (exit 2), or
// runs to exit 0, 1 or 3 with a message and finite rows in run.h5.
TEST(RunFuzzCases, EachRunsToAnExitStatusWithAMessage) {
  TempDir dir("tremor_test_run_fuzz_cases");
  int cases = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(TREMOR_SOURCE_DIR) / "tests" / "fuzz_cases")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("run_", 0) != 0 || entry.path().extension() != ".toml") continue;
    ++cases;
    const std::string out = dir.file(entry.path().stem().string());
    const auto [status, log] = tremor({"run", entry.path().string(), "--out", out, "--quiet", "--threads", "1"}, dir);
    SCOPED_TRACE(name + ": " + log);
    EXPECT_TRUE(status == 0 || status == 1 || status == 2 || status == 3) << status;
    if (status != 0) {
      EXPECT_EQ(log.rfind("tremor: error: ", 0), 0u);
    }
    EXPECT_EQ(log.find("Sanitizer"), std::string::npos);
    if (fs::exists(out + "/run.h5")) {
      EXPECT_EQ(unreadable_rows(out + "/run.h5"), "");
    }
  }
  EXPECT_GE(cases, 4);
}

// With every output, check and preparation interval at INT64_MAX the preparation still tests
// settling (every 1000 steps) and ends.
TEST(OwnCadence, PreparationSettlesWhateverTheIntervals) {
  TempDir dir("tremor_test_cadence_settle");
  const std::string huge = "9223372036854775807";
  const auto [status, log] =
      tremor(run_args(dir.file("run"),
                      {"--set", "time.steps=100", "--set", "output.thermo_every=" + huge, "--set",
                       "check.every=" + huge, "--set", "prepare.max_steps=" + huge, "--set",
                       "prepare.ke_tolerance=1e30", "--set", "prepare.wall_speed_tolerance=1e30", "--threads", "1"}),
             dir);
  EXPECT_EQ(status, 0) << log;
  EXPECT_TRUE(fs::exists(dir.file("run/final.h5")));
}

TEST(AnalyzeArguments, NonFiniteFromStrainIsAUsageError) {
  TempDir dir("tremor_test_analyze_args");
  fs::create_directories(dir.file("run"));
  for (const char* value : {"nan", "inf", "-1"}) {
    const auto [status, log] = tremor({"analyze", dir.file("run"), "--from-strain", value}, dir);
    EXPECT_EQ(status, 2) << value << ": " << log;
  }
}

}  // namespace
}  // namespace tremor
