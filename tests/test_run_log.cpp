// DIR/run.log (src/io/run_log.hpp; docs/output.md, "run.log") and /warnings of run.h5: the
// header with the command line, version, scene hash and run id; every warning, progress line
// and the end; appended to by a resume; and a log that cannot be written (a full disk:
// /dev/full) loses nothing of the run.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/run_faults.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/run_log.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/temp_dir.hpp"
#include "tremor/version.hpp"

extern char** environ;

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

std::string text_of(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The tiny scene from a packing made once: 600 shear steps, a checkpoint every 200.
Config shear_scene(const fs::path& packing, std::vector<std::string> more = {}) {
  std::vector<std::string> sets = {"grains.count=40",
                                   "cell.L=5.0",
                                   "prepare.mode=\"file\"",
                                   "prepare.packing=\"" + packing.string() + "\"",
                                   "time.steps=600",
                                   "output.thermo_every=100",
                                   "sample.every=100",
                                   "output.checkpoint_every=200",
                                   "output.progress_interval=0"};
  sets.insert(sets.end(), more.begin(), more.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", sets);
}

class RunLogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("tremor_test_run_log");
    RunOptions o;
    o.kernels = testing::kernels();
    o.quiet = true;
    o.out_dir = dir_->file("prep");
    ASSERT_EQ(run_scene(load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml",
                                    {"grains.count=40", "cell.L=5.0", "time.steps=1", "output.checkpoint_every=0",
                                     "prepare.ke_tolerance=1e-5", "prepare.wall_speed_tolerance=1e-3"}),
                        o),
              0);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path packing() { return fs::path(dir_->file("prep")) / "packing.h5"; }
  static RunOptions options(const std::string& name) {
    RunOptions o;
    o.kernels = testing::kernels();
    o.quiet = true;
    o.out_dir = dir_->file(name);
    return o;
  }
  static TempDir* dir_;
};
TempDir* RunLogTest::dir_ = nullptr;

// The warnings of a run.h5: (step, message) rows of /warnings.
std::vector<std::pair<std::int64_t, std::string>> warnings_of(const fs::path& run_h5) {
  std::vector<std::pair<std::int64_t, std::string>> out;
  const hid_t file = H5Fopen(run_h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(file, 0) << run_h5;
  const hid_t steps = H5Dopen2(file, "/warnings/step", H5P_DEFAULT);
  const hid_t messages = H5Dopen2(file, "/warnings/message", H5P_DEFAULT);
  EXPECT_GE(steps, 0);
  EXPECT_GE(messages, 0);
  const hid_t space = H5Dget_space(steps);
  const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  std::vector<std::int64_t> step(n);
  std::vector<char*> text(n, nullptr);
  if (n > 0) {
    H5Dread(steps, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, step.data());
    const hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    H5Tset_cset(type, H5T_CSET_UTF8);
    H5Dread(messages, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.data());
    for (std::size_t k = 0; k < n; ++k) {
      out.emplace_back(step[k], text[k] != nullptr ? text[k] : "");
      H5free_memory(text[k]);
    }
    H5Tclose(type);
  }
  H5Sclose(space);
  H5Dclose(messages);
  H5Dclose(steps);
  H5Fclose(file);
  return out;
}

TEST_F(RunLogTest, HoldsTheHeaderTheProgressAndTheEndAndAResumeAppends) {
  RunOptions first = options("interrupted");
  RunFaults stop;
  stop.stop_after_checkpoints = 1;
  ASSERT_EQ(run_scene(shear_scene(packing()), first, stop), 0);
  const fs::path log = fs::path(first.out_dir) / "run.log";
  const std::string before = text_of(log);
  // Every line starts with its UTC time.
  std::istringstream lines(before);
  std::string line;
  const std::regex stamped(R"(^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}Z .*)");
  while (std::getline(lines, line)) EXPECT_TRUE(std::regex_match(line, stamped)) << line;
  EXPECT_TRUE(has(before, "tremor run: a new run in " + first.out_dir)) << before;
  EXPECT_TRUE(has(before, "command: (the engine called as a library)")) << before;
  EXPECT_TRUE(has(before, "tremor " + std::string(version_string)));
  const CheckpointData c = read_checkpoint((fs::path(first.out_dir) / "checkpoint.h5").string());
  EXPECT_TRUE(has(before, "scene_hash " + c.scene_hash + ", run_id " + c.run_id)) << before;
  EXPECT_TRUE(has(before, "shear    step")) << "no progress line (a quiet run logs them too):\n" << before;
  EXPECT_TRUE(has(before, "stopped at shear step")) << before;

  // A resume with the other kernel set: a warning, in the log and in run.h5, at the
  // checkpoint's step.
  RunOptions again = options("interrupted");
  if (host_tuned_kernels_available)
    again.kernels = testing::kernels() == KernelSetName::host ? KernelSetName::portable : KernelSetName::host;
  ASSERT_EQ(resume_run(again), 0);
  const std::string after = text_of(log);
  ASSERT_EQ(after.compare(0, before.size(), before), 0) << "the resume rewrote the log instead of appending";
  const std::string appended = after.substr(before.size());
  EXPECT_TRUE(has(appended, "tremor run --resume: the run in " + first.out_dir + " resumed at shear step 200 of 600"))
      << appended;
  EXPECT_TRUE(has(appended, "done: ")) << appended;
  if (again.kernels) {
    EXPECT_TRUE(has(appended, "warning: the run was checkpointed with --kernels")) << appended;
    const auto stored = warnings_of(fs::path(first.out_dir) / "run.h5");
    ASSERT_EQ(stored.size(), 1u);
    EXPECT_EQ(stored[0].first, c.simulation_step);
    EXPECT_TRUE(has(stored[0].second, "checkpointed with --kernels")) << stored[0].second;
  }
}

TEST_F(RunLogTest, AFullDiskForTheLogLosesNothingOfTheRun) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  RunOptions first = options("full_disk");
  RunFaults stop;
  stop.stop_after_checkpoints = 1;
  ASSERT_EQ(run_scene(shear_scene(packing()), first, stop), 0);
  // Every write to the log now fails with ENOSPC, as on a full disk.
  const fs::path log = fs::path(first.out_dir) / "run.log";
  fs::remove(log);
  fs::create_symlink("/dev/full", log);
  ::testing::internal::CaptureStderr();
  ASSERT_EQ(resume_run(options("full_disk")), 0);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(has(err, "cannot write " + log.string() + ": No space left on device; the run goes on without it"))
      << err;
  EXPECT_EQ(err.find("cannot write " + log.string()), err.rfind("cannot write " + log.string())) << "said once:\n"
                                                                                                 << err;
  // The run finished with all its files.
  const CheckpointData c = read_checkpoint((fs::path(first.out_dir) / "checkpoint.h5").string());
  EXPECT_EQ(c.shear_steps_done, c.shear_steps_total);
  EXPECT_TRUE(fs::exists(fs::path(first.out_dir) / "final.h5"));
}

TEST(RunLogFile, ANewFileAppendsStampedLinesAndAFailureIsSaidOnce) {
  TempDir dir("tremor_test_run_log_file");
  {
    RunLog log(dir.file("a.log"));
    log.line("one");
    log.line("two\nthree");
    EXPECT_FALSE(log.failed());
  }
  {
    RunLog log(dir.file("a.log"));
    log.line("four");
  }
  const std::string text = text_of(dir.file("a.log"));
  std::vector<std::string> tails;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) tails.push_back(line.substr(line.find(' ') + 1));
  EXPECT_EQ(tails, (std::vector<std::string>{"one", "two", "three", "four"}));
  ::testing::internal::CaptureStderr();
  RunLog missing(dir.file("no/such/dir/run.log"));
  missing.line("lost");
  missing.line("lost again");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(missing.failed());
  EXPECT_TRUE(has(err, "cannot write " + dir.file("no/such/dir/run.log") + ": No such file or directory")) << err;
  EXPECT_EQ(err.find("cannot write"), err.rfind("cannot write")) << err;
}

TEST(RunLogFile, TheCommandLineIsQuotedForAShell) {
  const char* argv[] = {"tremor", "run", "scene.toml", "--set", "output.author=\"Ada Lovelace\"", "--set", "a=it's"};
  EXPECT_EQ(shell_quoted(7, argv), "tremor run scene.toml --set 'output.author=\"Ada Lovelace\"' --set 'a=it'\\''s'");
}

// The executable records its own command line.
TEST_F(RunLogTest, TheExecutableRecordsItsCommandLine) {
  const std::string out = dir_->file("command_line");
  std::vector<std::string> args = {TREMOR_EXECUTABLE,
                                   "run",
                                   std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml",
                                   "--out",
                                   out,
                                   "--quiet",
                                   "--threads",
                                   "1",
                                   "--set",
                                   "grains.count=40",
                                   "--set",
                                   "cell.L=5.0",
                                   "--set",
                                   "prepare.mode=\"file\"",
                                   "--set",
                                   "prepare.packing=\"" + packing().string() + "\"",
                                   "--set",
                                   "time.steps=100",
                                   "--set",
                                   "output.author=\"Ada Lovelace\""};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  std::vector<const char*> words;
  for (const std::string& a : args) words.push_back(a.c_str());
  const std::string text = text_of(fs::path(out) / "run.log");
  EXPECT_TRUE(has(text, "command: " + shell_quoted(static_cast<int>(words.size()), words.data()))) << text;
  EXPECT_TRUE(has(text, "done: ")) << text;
}

}  // namespace
}  // namespace tremor
