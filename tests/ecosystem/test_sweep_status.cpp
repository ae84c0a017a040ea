// `tremor sweep --status` (src/sweep/progress): the shards' progress files written and read
// back, malformed ones refused, and the report on a campaign directory laid out by hand: done
// and failed markers, a checkpoint part of the way, a live shard, a finished one, one whose
// process is gone, and the files of an earlier split. The real thing on Slurm is
// test_slurm_sweep.py.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <stdexcept>
#include <string>

#include "src/sweep/campaign.hpp"
#include "src/sweep/progress.hpp"
#include "src/sweep/sweep.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace tremor::sweep;
using tremor::testing::TempDir;

namespace {

const std::string kQuickScene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

std::string host_name() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return host;
}

// A checkpoint.h5 that holds only what the status reads: the shear steps done and total.
void write_checkpoint_steps(const fs::path& path, long long done, long long total) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t space = H5Screate(H5S_SCALAR);
  for (const auto& [name, value] : {std::pair{"shear_steps_done", done}, std::pair{"shear_steps_total", total}}) {
    const hid_t attr = H5Acreate2(file, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(attr, H5T_NATIVE_LLONG, &value);
    H5Aclose(attr);
  }
  H5Sclose(space);
  H5Fclose(file);
}

ShardProgress progress(std::size_t i, std::size_t n, const std::string& state, double rate, long long pid) {
  ShardProgress p;
  p.shard = {i, n};
  p.host = host_name();
  p.pid = pid;
  p.started = unix_now() - 100;
  p.updated = unix_now() - 5;
  p.jobs = 2;
  p.threads = 1;
  p.rate = rate;
  p.state = state;
  return p;
}

// The report's row of shard `label` ("1/2"), split into its columns.
std::string row_of(const std::string& report, const std::string& label) {
  std::smatch m;
  if (!std::regex_search(report, m, std::regex("\n\\s+" + label + "\\s+[^\n]*"))) return "";
  return m.str();
}

}  // namespace

TEST(SweepProgress, WrittenAndReadBack) {
  TempDir tmp("tremor_status");
  ShardProgress p = progress(1, 3, "running", 1.25e7, 4242);
  write_progress(tmp.path().string(), p);
  const fs::path path = tmp.path() / "progress.shard-1-of-3.toml";
  ASSERT_TRUE(fs::exists(path));
  const std::optional<ShardProgress> q = read_progress(path.string());
  ASSERT_TRUE(q);
  EXPECT_EQ(q->shard.index, 1u);
  EXPECT_EQ(q->shard.count, 3u);
  EXPECT_EQ(q->host, p.host);
  EXPECT_EQ(q->pid, 4242);
  EXPECT_NEAR(q->started, p.started, 1e-3);
  EXPECT_NEAR(q->updated, p.updated, 1e-3);
  EXPECT_EQ(q->jobs, 2);
  EXPECT_EQ(q->rate, 1.25e7);
  EXPECT_EQ(q->state, "running");
  EXPECT_FALSE(read_progress((tmp.path() / "none.toml").string()));
  // No temporary is left behind.
  for (const fs::directory_entry& e : fs::directory_iterator(tmp.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(SweepProgress, MalformedFilesAreRefusedNamingFileAndKey) {
  TempDir tmp("tremor_status");
  const fs::path path = tmp.path() / "progress.shard-0-of-2.toml";
  write_text(path,
             "shard = 0\nshards = 2\nhost = \"a\"\npid = 1\nstarted = 1\nupdated = 2\njobs = 1\nthreads = 1\n"
             "state = \"running\"\n");
  try {
    read_progress(path.string());
    ADD_FAILURE() << "accepted a progress file without rate";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": rate is missing"), std::string::npos) << e.what();
  }
  write_text(path, "shard = [\n");
  EXPECT_THROW(read_progress(path.string()), std::runtime_error);
  write_text(path,
             "shard = 2\nshards = 2\nhost = \"a\"\npid = 1\nstarted = 1\nupdated = 2\njobs = 1\nthreads = 1\n"
             "rate = 0.0\nstate = \"running\"\n");
  EXPECT_THROW(read_progress(path.string()), std::runtime_error);
}

TEST(SweepStatus, RemainingCostAndEtaPerShard) {
  TempDir tmp("tremor_status");
  const std::string text = "name = \"st\"\nscene = \"" + kQuickScene +
                           "\"\n[set]\n\"grains.count\" = 40\n\"cell.L\" = 5.0\n\"time.steps\" = 400\n"
                           "[grid]\nseed = [1, 2, 3, 4, 5]\n";
  const Campaign c = parse_campaign(text, "st.toml", tmp.path().string());
  const std::string dir = (tmp.path() / "campaign").string();
  fs::create_directories(dir);
  const double cost = point_cost(c.points[0].config).particle_steps;  // every point costs the same
  ASSERT_EQ(cost, 90.0 * 400);
  // Shard 0 of 2 holds points 0, 2, 4; shard 1 holds 1, 3.
  const auto point = [&](std::size_t k) { return fs::path(dir) / c.points[k].dir; };
  for (std::size_t k = 0; k < 5; ++k) fs::create_directories(point(k));
  write_text(point(0) / "scene.toml", "");
  write_text(point(0) / "done", "point = 0\n");
  write_text(point(0) / "analysis.h5", "");
  write_text(point(2) / "failed", "stage = \"run\"\n");
  write_checkpoint_steps(point(1) / "checkpoint.h5", 100, 400);  // a quarter done
  // An earlier split into 3 shards, older than the current files.
  write_progress(dir, progress(0, 3, "finished", 1e6, 1));
  const fs::path earlier = fs::path(dir) / "progress.shard-0-of-3.toml";
  fs::last_write_time(earlier, fs::last_write_time(earlier) - std::chrono::hours(1));
  write_progress(dir, progress(0, 2, "finished", 1e7, 1));
  write_progress(dir, progress(1, 2, "running", 0, static_cast<long long>(getpid())));  // alive: this process

  const std::string report = status_report(c, dir, merged_index(c, dir));
  EXPECT_NE(report.find("5 points: 1 done, 0 running, 1 failed, 3 pending"), std::string::npos) << report;
  // Shard 0: point 4 left (2 is failed, not counted), at its measured 1e7 with min(2 jobs, 1
  // open point) = 1: 36000 / 1e7 s. Shard 1: 3/4 of point 1 and all of point 3 at the
  // assumed 2e7 per core with 2 jobs.
  const double remaining0 = cost, remaining1 = 0.75 * cost + cost;
  const std::string row0 = row_of(report, "0/2"), row1 = row_of(report, "1/2");
  EXPECT_NE(row0.find(fmt::format(" {:.3g} ", remaining0)), std::string::npos) << report;
  EXPECT_NE(row0.find("1e+07 measured"), std::string::npos) << row0;
  EXPECT_NE(row0.find("0:00:00"), std::string::npos) << row0;  // 3.6 ms
  EXPECT_NE(row0.find("finished"), std::string::npos) << row0;
  EXPECT_NE(row1.find(fmt::format(" {:.3g} ", remaining1)), std::string::npos) << report;
  EXPECT_NE(row1.find("2e+07 assumed"), std::string::npos) << row1;
  EXPECT_NE(row1.find("running on " + host_name() + ", pid " + std::to_string(getpid())), std::string::npos) << row1;
  EXPECT_NE(report.find(fmt::format("remaining: {:.3g} particle-steps", remaining0 + remaining1)), std::string::npos)
      << report;
  EXPECT_NE(report.find("files of an earlier split into 3 shards are ignored"), std::string::npos) << report;
  EXPECT_NE(report.find("failed: point 2: " + (point(2) / "log.txt").string()), std::string::npos) << report;
  EXPECT_EQ(row_of(report, "0/3"), "");

  // A shard whose file says running but whose process is gone from this host.
  pid_t gone = fork();
  if (gone == 0) _exit(0);
  ASSERT_GT(gone, 0);
  int status = 0;
  waitpid(gone, &status, 0);
  write_progress(dir, progress(1, 2, "running", 0, gone));
  EXPECT_NE(row_of(status_report(c, dir, merged_index(c, dir)), "1/2").find("ended without a last word"),
            std::string::npos);

  // A stopped shard: its ETA is for its next start, at its measured rate (10 p-steps/s per
  // job here) and 2 jobs.
  write_progress(dir, progress(1, 2, "stopped", 10.0, 1));
  const std::string stopped = row_of(status_report(c, dir, merged_index(c, dir)), "1/2");
  EXPECT_TRUE(std::regex_search(stopped, std::regex("stopped 0:00:(0[5-9]|[1-5][0-9]) ago on " + host_name())))
      << stopped;
  const long long eta = std::llround(remaining1 / (10.0 * 2));
  EXPECT_NE(stopped.find(fmt::format("{}:{:02}:{:02}", eta / 3600, eta / 60 % 60, eta % 60)), std::string::npos)
      << stopped;
}
