// `tremor sweep` (docs/sweep.md): campaign parsing and expansion (grid x list, overrides,
// duplicates, bad keys naming the point), run-directory names, index.csv round trip,
// sharding, and a tiny campaign run for real: nothing is redone on a second sweep, an
// interrupted point (finished run without analysis, or a run stopped after a checkpoint) is
// the only one resumed, a started point without checkpoint is restarted from scratch, failed
// points are reported and rerun only with --retry-failed, and shards share one directory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <sys/wait.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/run_faults.hpp"
#include "src/io/checkpoint.hpp"
#include "src/sweep/campaign.hpp"
#include "src/sweep/index.hpp"
#include "src/sweep/sweep.hpp"
#include "tests/support/raw_datasets.hpp"
#include "tests/support/temp_dir.hpp"

namespace tremor::sweep {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const std::string kQuickScene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

Campaign parse(const std::string& body) {
  return parse_campaign("scene = \"" + kQuickScene + "\"\n" + body, "test.toml", "/tmp");
}

// The ConfigError message of parsing `body` ("" if it parses).
std::string parse_error(const std::string& body) {
  try {
    parse(body);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::vector<std::string> own_texts(const CampaignPoint& p) {
  std::vector<std::string> out;
  for (const Setting& s : p.own) out.push_back(s.text());
  return out;
}

// ---- parsing and expansion ----------------------------------------------------------------

TEST(CampaignParse, GroupIsListTimesGridWithCommonOverridesFirst) {
  const Campaign c = parse(R"(
name = "demo"
[set]
"time.strain" = 3
contact.restitution = 0.2

[[group]]
name = "vib"
set = { "drive.inertial_number" = 0.003 }
grid."drive.gamma" = [3, 10, 30]
grid."drive.amplitude" = [0.01, 0.1]
[[group.points]]
"contact.friction" = 0.5
[[group.points]]
"contact.friction" = 0.1
"seed" = 7
)");
  EXPECT_EQ(c.name, "demo");
  EXPECT_EQ(c.scene, kQuickScene);
  EXPECT_EQ(c.output, "/tmp/demo");
  ASSERT_EQ(c.points.size(), 12u);  // 2 list entries x 3 x 2 grid points
  // List entry outer, first grid axis slowest, last fastest.
  EXPECT_EQ(own_texts(c.points[0]), (std::vector<std::string>{"drive.inertial_number=0.003", "drive.gamma=3",
                                                              "drive.amplitude=0.01", "contact.friction=0.5"}));
  EXPECT_EQ(own_texts(c.points[1]).at(2), "drive.amplitude=0.1");
  EXPECT_EQ(own_texts(c.points[2]).at(1), "drive.gamma=10");
  EXPECT_EQ(own_texts(c.points[6]),
            (std::vector<std::string>{"drive.inertial_number=0.003", "drive.gamma=3", "drive.amplitude=0.01",
                                      "contact.friction=0.1", "seed=7"}));
  // Every run gets the campaign's [set] first, then its own settings.
  EXPECT_EQ(c.points[11].sets,
            (std::vector<std::string>{"time.strain=3", "contact.restitution=0.2", "drive.inertial_number=0.003",
                                      "drive.gamma=30", "drive.amplitude=0.1", "contact.friction=0.1", "seed=7"}));
  for (const CampaignPoint& p : c.points) {
    EXPECT_EQ(p.group, "vib");
    EXPECT_DOUBLE_EQ(p.config.time.strain, 3.0);
    EXPECT_DOUBLE_EQ(p.config.contact.restitution, 0.2);
    EXPECT_DOUBLE_EQ(p.config.drive.inertial_number, 0.003);
  }
  EXPECT_DOUBLE_EQ(c.points[11].config.drive.gamma, 30.0);
  EXPECT_DOUBLE_EQ(c.points[11].config.drive.amplitude, 0.1);
  EXPECT_EQ(c.points[11].config.seed, 7u);
  EXPECT_EQ(c.points[0].config.seed, 1u);  // the base scene's
  EXPECT_EQ(c.keys, (std::vector<std::string>{"drive.inertial_number", "drive.gamma", "drive.amplitude",
                                              "contact.friction", "seed"}));
}

TEST(CampaignParse, TopLevelGridAndGroupsConcatenateAndPointOverridesWin) {
  const Campaign c = parse(R"(
[set]
drive.gamma = 0.0
drive.amplitude = 0.0
[grid]
"drive.inertial_number" = [0.001, 0.01]
[[points]]
"contact.friction" = 0.5
[[points]]
"contact.friction" = 0.0
[[group]]
set = { "drive.gamma" = 10.0, "drive.amplitude" = 0.05 }
)");
  ASSERT_EQ(c.points.size(), 5u);
  EXPECT_EQ(own_texts(c.points[3]), (std::vector<std::string>{"drive.inertial_number=0.01", "contact.friction=0.0"}));
  EXPECT_EQ(own_texts(c.points[0]), (std::vector<std::string>{"drive.inertial_number=0.001", "contact.friction=0.5"}));
  EXPECT_DOUBLE_EQ(c.points[3].config.contact.friction, 0.0);
  EXPECT_DOUBLE_EQ(c.points[3].config.drive.inertial_number, 0.01);
  EXPECT_DOUBLE_EQ(c.points[0].config.drive.gamma, 0.0);
  // The group's own setting overrides the campaign's [set].
  EXPECT_EQ(c.points[4].index, 4u);
  EXPECT_DOUBLE_EQ(c.points[4].config.drive.gamma, 10.0);
  EXPECT_DOUBLE_EQ(c.points[4].config.drive.amplitude, 0.05);
}

TEST(CampaignParse, NestedAndQuotedKeysAreTheSame) {
  const Campaign a = parse("[grid]\n\"drive.gamma\" = [3.0, 10.0]\n[set]\n\"drive.amplitude\" = 0.1\n");
  const Campaign b = parse("[grid.drive]\ngamma = [3.0, 10.0]\n[set]\ndrive.amplitude = 0.1\n");
  ASSERT_EQ(a.points.size(), 2u);
  ASSERT_EQ(b.points.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(a.points[k].sets, b.points[k].sets);
    EXPECT_EQ(a.points[k].dir, b.points[k].dir);
  }
}

TEST(CampaignParse, DuplicatePointsAreAnError) {
  // The same resolved scene twice: by the list and the grid, and as 3 versus 3.0.
  std::string e = parse_error("[grid]\n\"drive.gamma\" = [3.0, 10.0]\n[[group]]\nset = { \"drive.gamma\" = 10.0 }\n");
  EXPECT_NE(e.find("points 1 (drive.gamma=10.0) and 2 (drive.gamma=10.0) are the same scene"), std::string::npos) << e;
  e = parse_error("[[points]]\n\"drive.gamma\" = 3\n[[points]]\n\"drive.gamma\" = 3.0\n");
  EXPECT_NE(e.find("points 0 (drive.gamma=3) and 1 (drive.gamma=3.0) are the same scene"), std::string::npos) << e;
  e = parse_error("[grid]\n\"drive.gamma\" = [3.0, 3.0]\n");
  EXPECT_NE(e.find("lists 3.0 twice"), std::string::npos) << e;
}

TEST(CampaignParse, BadPointNamesThePointAndTheKey) {
  std::string e = parse_error("[grid]\n\"drive.gamma\" = [3.0, 10.0]\n\"drive.amplitude\" = [0.1, -0.5]\n");
  EXPECT_NE(e.find("point 1 "), std::string::npos) << e;
  EXPECT_NE(e.find("drive.amplitude=-0.5"), std::string::npos) << e;
  EXPECT_NE(e.find("drive.amplitude = -0.5"), std::string::npos) << e;  // tremor's own message about the key
  e = parse_error("[[points]]\n\"drive.gamma\" = 3.0\n[[points]]\n\"drive.gama\" = 3.0\n");
  EXPECT_NE(e.find("point 1 "), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key drive.gama"), std::string::npos) << e;
  e = parse_error("[set]\n\"contact.friction\" = \"high\"\n[grid]\n\"seed\" = [1, 2]\n");
  EXPECT_NE(e.find("point 0 "), std::string::npos) << e;
  EXPECT_NE(e.find("contact.friction"), std::string::npos) << e;
}

TEST(CampaignParse, MalformedCampaignsNameTheKey) {
  EXPECT_NE(parse_error("[grid]\n\"drive.gamma\" = 3.0\n").find("grid.\"drive.gamma\" must be a non-empty array"),
            std::string::npos);
  EXPECT_NE(parse_error("[grid]\n\"drive.gamma\" = []\n").find("non-empty array"), std::string::npos);
  EXPECT_NE(parse_error("[[group]]\nset = { \"seed\" = 2 }\ngrid = { \"seed\" = [3, 4] }\n")
                .find("key seed is given in set and in grid"),
            std::string::npos);
  EXPECT_NE(parse_error("[[group]]\ngrid = { \"seed\" = [3, 4] }\n[[group.points]]\nseed = 5\n")
                .find("key seed is given in grid and in points[0]"),
            std::string::npos);
  EXPECT_NE(parse_error("[grid]\nseed = [1]\n[sett]\nx = 1\n").find("unknown key sett"), std::string::npos);
  EXPECT_NE(parse_error("[grid]\nseed = [1]\n[analysis]\nfrom_strain = -1\n").find("analysis.from_strain"),
            std::string::npos);
  EXPECT_NE(parse_error("").find("no points"), std::string::npos);
  EXPECT_NE(parse_error("name = \"a/b\"\n[grid]\nseed = [1]\n").find("name = \"a/b\""), std::string::npos);
  try {
    parse_campaign("[grid]\nseed = [1]\n", "x.toml", "/tmp");
    ADD_FAILURE() << "no scene accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing key scene"), std::string::npos) << e.what();
  }
}

// ---- directory names ----------------------------------------------------------------------

TEST(CampaignNames, DeterministicReadableDirectoryNames) {
  const std::string body = R"(
[grid]
"drive.gamma" = [10, 3.0]
"drive.amplitude" = [0.05, 1e-5]
"contact.damping" = ["restitution"]
)";
  const Campaign a = parse(body), b = parse(body);
  ASSERT_EQ(a.points.size(), 4u);
  EXPECT_EQ(a.points[0].dir, "p0000_gamma10_amp0.05_dampingrestitution");
  EXPECT_EQ(a.points[1].dir, "p0001_gamma10_amp1e-05_dampingrestitution");
  EXPECT_EQ(a.points[3].dir, "p0003_gamma3_amp1e-05_dampingrestitution");
  for (std::size_t k = 0; k < a.points.size(); ++k) EXPECT_EQ(a.points[k].dir, b.points[k].dir);
  EXPECT_EQ(point_dir_name(42, 10001, {{"seed", "3"}}), "p00042_seed3");
  EXPECT_EQ(point_dir_name(7, 8, {{"drive.inertial_number", "0.001"}, {"cell.L", "10.0"}}), "p0007_I0.001_L10");
  EXPECT_EQ(point_dir_name(7, 8, {{"drive.gravity", "[0.0, 0.0, -1.0]"}}), "p0007_gravity0x0x-1");
  EXPECT_EQ(point_dir_name(7, 8, {{"name", "\"a b/c\""}}), "p0007_nameabc");
  const std::vector<Setting> many(20, Setting{"contact.restitution", "0.123456"});
  EXPECT_EQ(point_dir_name(7, 8, many), "p0007");  // too long: the parameters are in index.csv
}

// ---- index.csv ----------------------------------------------------------------------------

TEST(Index, CsvRoundTripWithQuoting) {
  Index index;
  index.keys = {"drive.gamma", "drive.gravity", "name"};
  index.rows = {{0, "p0000_a", PointStatus::pending, {"3.0", "[0.0, 0.0, -1.0]", "\"x,\"\"y\""}},
                {1, "p0001_b", PointStatus::running, {"10.0", "[0.0, 0.0, 0.0]", "\"\""}},
                {2, "p0002_c", PointStatus::done, {"30.0", "[1.0]", "\"line\""}},
                {3, "p0003_d", PointStatus::failed, {"100.0", "[]", "\"\""}}};
  const std::string text = format_index_csv(index);
  EXPECT_EQ(text.substr(0, text.find('\n')), "point,dir,status,drive.gamma,drive.gravity,name");
  EXPECT_NE(text.find("0,p0000_a,pending,3.0,\"[0.0, 0.0, -1.0]\",\"\"\"x,\"\"\"\"y\"\"\"\n"), std::string::npos)
      << text;
  EXPECT_EQ(parse_index_csv(text, "index.csv"), index);

  TempDir tmp("tremor_sweep_index");
  const std::string path = tmp.file("index.csv");
  write_index_file(path, path + ".mine", index);
  EXPECT_EQ(read_index_file(path), index);
  EXPECT_FALSE(fs::exists(path + ".mine"));

  EXPECT_THROW(parse_index_csv("point,status,dir\n", "x.csv"), std::runtime_error);
  try {
    parse_index_csv("point,dir,status\n0,p0,done\n1,p1,finished\n", "x.csv");
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.csv:3: unknown status 'finished'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_index_csv("point,dir,status,seed\n0,p0,done\n", "x.csv"), std::runtime_error);
}

// ---- sharding -----------------------------------------------------------------------------

TEST(Sharding, EveryPointInExactlyOneShard) {
  for (std::size_t n = 1; n <= 5; ++n) {
    for (std::size_t points : {1u, 4u, 13u}) {
      std::vector<int> owners(points, 0);
      for (std::size_t i = 0; i < n; ++i) {
        const Shard shard = parse_shard(std::to_string(i) + "/" + std::to_string(n));
        EXPECT_EQ(shard.index, i);
        EXPECT_EQ(shard.count, n);
        for (std::size_t p = 0; p < points; ++p) owners[p] += in_shard(p, shard) ? 1 : 0;
      }
      for (std::size_t p = 0; p < points; ++p) EXPECT_EQ(owners[p], 1) << "point " << p << " of " << n << " shards";
    }
  }
  EXPECT_THROW(parse_shard("3/3"), ConfigError);
  EXPECT_THROW(parse_shard("1/0"), ConfigError);
  EXPECT_THROW(parse_shard("a/2"), ConfigError);
  EXPECT_THROW(parse_shard("1"), ConfigError);
}

// ---- a tiny campaign, run for real --------------------------------------------------------

// 40 grains in a 5 d cell, 400 shear steps with a checkpoint every 100: about 0.3 s a point.
const char* kTinySettings = R"(
[set]
"grains.count" = 40
"cell.L" = 5.0
"time.steps" = 400
"sample.every" = 20
"output.thermo_every" = 50
"output.checkpoint_every" = 100
"prepare.ke_tolerance" = 1e-5
"prepare.wall_speed_tolerance" = 1e-3

[analysis]
from_strain = 0.0
blocks = 4
)";

struct TinyCampaign {
  TempDir tmp{"tremor_sweep_run"};
  std::string file;
  Campaign campaign;
  SweepOptions options;

  explicit TinyCampaign(const std::string& points) {
    file = tmp.file("tiny.toml");
    write_text(file, "name = \"tiny\"\nscene = \"" + kQuickScene + "\"\n" + kTinySettings + points);
    campaign = load_campaign(file);
    options.campaign_file = file;
    options.executable = TREMOR_EXECUTABLE;
    options.jobs = 2;
    options.quiet = true;
  }
  fs::path dir() const { return campaign_directory(campaign, options); }
  fs::path point(std::size_t k) const { return dir() / campaign.points.at(k).dir; }
  Index index() const { return read_index_file((dir() / "index.csv").string()); }
};

std::vector<PointStatus> statuses(const Index& index) {
  std::vector<PointStatus> out;
  for (const IndexRow& row : index.rows) out.push_back(row.status);
  return out;
}

// What a sweep must leave alone: the files of a point, by name, with size and mtime.
std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>> snapshot(const fs::path& dir) {
  std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>> out;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    out[e.path().filename().string()] = {e.file_size(), e.last_write_time()};
  return out;
}

const char* kThreePoints = R"(
[[group]]
name = "novib"
set = { "drive.gamma" = 0.0, "drive.amplitude" = 0.0 }
grid = { "drive.inertial_number" = [0.01, 0.03] }
[[group]]
name = "vib"
set = { "drive.gamma" = 10.0, "drive.amplitude" = 0.05 }
)";

TEST(SweepRun, ResumeSkipsDonePointsAndContinuesOnlyInterruptedOnes) {
  TinyCampaign t(kThreePoints);
  ASSERT_EQ(t.campaign.points.size(), 3u);

  // First sweep: every point runs and is done.
  SweepResult r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.started, (std::vector<std::size_t>{0, 1, 2}));
  EXPECT_TRUE(r.resumed.empty());
  const Index index = t.index();
  EXPECT_EQ(statuses(index), std::vector<PointStatus>(3, PointStatus::done));
  EXPECT_EQ(index.keys, (std::vector<std::string>{"drive.gamma", "drive.amplitude", "drive.inertial_number"}));
  EXPECT_EQ(index.rows[2].values, (std::vector<std::string>{"10.0", "0.05", "0.01"}));
  EXPECT_EQ(index.rows[1].dir, "p0001_gamma0_amp0_I0.03");
  EXPECT_EQ(read_text(t.dir() / "campaign.toml"), read_text(t.file));
  for (std::size_t k = 0; k < 3; ++k) {
    for (const char* f : {"run.h5", "analysis.h5", "done", "log.txt", "scene.toml", "checkpoint.h5"})
      EXPECT_TRUE(fs::exists(t.point(k) / f)) << t.point(k) << " " << f;
    EXPECT_EQ(read_text(t.point(k) / point_files::scene), to_toml(t.campaign.points[k].config));
    EXPECT_EQ(disk_state(t.point(k).string()), DiskState::done);
  }

  // Second sweep: nothing is redone.
  std::vector<std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>>> before;
  for (std::size_t k = 0; k < 3; ++k) before.push_back(snapshot(t.point(k)));
  r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.skipped_done, (std::vector<std::size_t>{0, 1, 2}));
  EXPECT_TRUE(r.started.empty());
  EXPECT_TRUE(r.resumed.empty());
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(snapshot(t.point(k)), before[k]) << "point " << k;

  // Point 1 interrupted after its run finished, before the analysis: only it is resumed
  // (`tremor run --resume` finds the run finished) and analysed.
  fs::remove(t.point(1) / point_files::done);
  fs::remove(t.point(1) / point_files::analysis);
  EXPECT_EQ(disk_state(t.point(1).string()), DiskState::resumable);
  const auto run_h5 = snapshot(t.point(1)).at("run.h5");
  r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.resumed, (std::vector<std::size_t>{1}));
  EXPECT_EQ(r.skipped_done, (std::vector<std::size_t>{0, 2}));
  EXPECT_TRUE(r.started.empty());
  EXPECT_EQ(snapshot(t.point(1)).at("run.h5"), run_h5);
  EXPECT_TRUE(fs::exists(t.point(1) / point_files::analysis));
  EXPECT_NE(read_text(t.point(1) / point_files::log).find("run --resume " + t.point(1).string()), std::string::npos);
  EXPECT_EQ(snapshot(t.point(0)), before[0]);
  EXPECT_EQ(snapshot(t.point(2)), before[2]);

  // Point 2 stopped in the middle of its shear phase (after its first checkpoint, with rows
  // written past it): the sweep continues it from the checkpoint to the end.
  const fs::path p2 = t.point(2);
  for (const char* f : {"run.h5", "analysis.h5", "done", "final.h5", "checkpoint.h5", "packing.h5", "run.log"})
    fs::remove(p2 / f);
  RunOptions stopped;
  stopped.out_dir = p2.string();
  stopped.quiet = true;
  RunFaults stop;
  stop.stop_after_checkpoints = 1;
  ASSERT_EQ(run_scene(t.campaign.points[2].config, stopped, stop), 0);
  const CheckpointData mid = read_checkpoint((p2 / point_files::checkpoint).string());
  ASSERT_LT(mid.shear_steps_done, mid.shear_steps_total);
  r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.resumed, (std::vector<std::size_t>{2}));
  EXPECT_TRUE(r.started.empty());
  const CheckpointData end = read_checkpoint((p2 / point_files::checkpoint).string());
  EXPECT_EQ(end.shear_steps_done, end.shear_steps_total);
  EXPECT_EQ(end.shear_steps_total, 400);
  EXPECT_TRUE(fs::exists(p2 / point_files::analysis));
  EXPECT_TRUE(fs::exists(p2 / "final.h5"));
  EXPECT_EQ(snapshot(t.point(0)), before[0]);

  // Point 0 started but left neither a checkpoint nor a done marker: restarted from an
  // emptied directory.
  fs::remove(t.point(0) / point_files::checkpoint);
  fs::remove(t.point(0) / point_files::done);
  write_text(t.point(0) / "stale.txt", "from an earlier attempt");
  EXPECT_EQ(disk_state(t.point(0).string()), DiskState::started);
  r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.started, (std::vector<std::size_t>{0}));
  EXPECT_TRUE(r.resumed.empty());
  EXPECT_FALSE(fs::exists(t.point(0) / "stale.txt"));
  EXPECT_EQ(disk_state(t.point(0).string()), DiskState::done);
  EXPECT_EQ(statuses(t.index()), std::vector<PointStatus>(3, PointStatus::done));

  // A changed campaign (other scene in an existing point directory) is refused up front.
  Campaign changed = t.campaign;
  changed.points[1].config.time.steps = 800;
  EXPECT_THROW(run_sweep(changed, t.options), ConfigError);
}

TEST(SweepRun, FailedPointIsReportedAndRerunOnlyWithRetryFailed) {
  // Point 1 cannot settle within 100 preparation steps: its run fails, point 0 still runs.
  TinyCampaign t("[[points]]\n\"seed\" = 1\n[[points]]\n\"seed\" = 2\n\"prepare.max_steps\" = 100\n");
  SweepResult r = run_sweep(t.campaign, t.options);
  EXPECT_EQ(r.exit_status(), 1);
  EXPECT_EQ(r.failed, (std::vector<std::size_t>{1}));
  EXPECT_EQ(statuses(t.index()), (std::vector<PointStatus>{PointStatus::done, PointStatus::failed}));
  const std::string marker = read_text(t.point(1) / point_files::failed);
  EXPECT_NE(marker.find("stage = \"run\""), std::string::npos) << marker;
  EXPECT_NE(marker.find("exited with status 1"), std::string::npos) << marker;
  EXPECT_NE(read_text(t.point(1) / point_files::log).find("prepare.max_steps"), std::string::npos);

  const auto log_size = fs::file_size(t.point(1) / point_files::log);
  r = run_sweep(t.campaign, t.options);  // reported again, not rerun
  EXPECT_EQ(r.exit_status(), 1);
  EXPECT_EQ(r.failed, (std::vector<std::size_t>{1}));
  EXPECT_TRUE(r.started.empty());
  EXPECT_EQ(fs::file_size(t.point(1) / point_files::log), log_size);

  SweepOptions retry = t.options;
  retry.retry_failed = true;
  r = run_sweep(t.campaign, retry);
  EXPECT_EQ(r.started, (std::vector<std::size_t>{1}));
  EXPECT_EQ(r.failed, (std::vector<std::size_t>{1}));
  EXPECT_EQ(r.skipped_done, (std::vector<std::size_t>{0}));
}

TEST(SweepRun, ShardsShareOneDirectory) {
  TinyCampaign t("[grid]\n\"seed\" = [1, 2, 3]\n");
  SweepOptions shard = t.options;
  shard.shard = parse_shard("1/2");
  SweepResult r = run_sweep(t.campaign, shard);
  EXPECT_EQ(r.exit_status(), 0);
  EXPECT_EQ(r.started, (std::vector<std::size_t>{1}));
  EXPECT_FALSE(fs::exists(t.point(0)));
  EXPECT_EQ(statuses(t.index()),
            (std::vector<PointStatus>{PointStatus::pending, PointStatus::done, PointStatus::pending}));
  EXPECT_EQ(read_index_file((t.dir() / "index.shard-1-of-2.csv").string()).rows.size(), 1u);

  shard.shard = parse_shard("0/2");
  r = run_sweep(t.campaign, shard);
  EXPECT_EQ(r.started, (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(statuses(t.index()), std::vector<PointStatus>(3, PointStatus::done));
  EXPECT_EQ(statuses(merged_index(t.campaign, t.dir().string())), std::vector<PointStatus>(3, PointStatus::done));
  for (const fs::directory_entry& e : fs::directory_iterator(t.dir()))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

// --batch: new points run K at a time in `tremor batch` children, in either layout; their
// run files are those of the points run alone, bit for bit; a point whose run fails in a
// batch fails alone; the ensemble layout refuses points that sort.
TEST(SweepRun, BatchesRunPointsTogetherWithTheFilesOfLoneRuns) {
  // kThreePoints and an unsettled point, all without spatial sorts (the ensemble layout).
  TinyCampaign t(R"(
[[group]]
name = "novib"
set = { "drive.gamma" = 0.0, "drive.amplitude" = 0.0, "neighbor.sort_every" = 0 }
grid = { "drive.inertial_number" = [0.01, 0.03] }
[[group]]
name = "vib"
set = { "drive.gamma" = 10.0, "drive.amplitude" = 0.05, "neighbor.sort_every" = 0 }
[[group]]
name = "unsettled"
set = { "prepare.max_steps" = 100, "neighbor.sort_every" = 0 }
)");
  ASSERT_EQ(t.campaign.points.size(), 4u);
  const fs::path lone = t.tmp.file("lone"), host = t.tmp.file("host"), ensemble = t.tmp.file("ensemble");
  SweepOptions alone = t.options;
  alone.out_dir = lone.string();
  EXPECT_EQ(run_sweep(t.campaign, alone).failed, (std::vector<std::size_t>{3}));
  for (const auto& [dir, layout] : {std::pair{host, "host"}, std::pair{ensemble, "ensemble"}}) {
    SweepOptions batched = t.options;
    batched.out_dir = dir.string();
    batched.batch = 4;
    batched.jobs = 1;
    batched.layout = layout;
    const SweepResult r = run_sweep(t.campaign, batched);
    EXPECT_EQ(r.started, (std::vector<std::size_t>{0, 1, 2, 3})) << layout;
    EXPECT_EQ(r.failed, (std::vector<std::size_t>{3})) << layout;
    const Campaign& c = t.campaign;
    EXPECT_TRUE(fs::exists(dir / "batches" / "batch-0.log")) << layout;  // one batch of the four
    for (std::size_t k = 0; k < 3; ++k) {
      const fs::path a = lone / c.points[k].dir, b = dir / c.points[k].dir;
      EXPECT_EQ(disk_state(b.string()), DiskState::done) << layout << " point " << k;
      EXPECT_NE(read_text(b / point_files::log).find("run in a batch of 4 points"), std::string::npos);
      for (const char* group : {"/thermo", "/samples"})
        testing::expect_same_datasets((a / "run.h5").string(), (b / "run.h5").string(), group);
      testing::expect_same_datasets((a / "analysis.h5").string(), (b / "analysis.h5").string(), "/");
    }
    const std::string marker = read_text(dir / c.points[3].dir / point_files::failed);
    EXPECT_NE(marker.find("stage = \"batch\""), std::string::npos) << marker;
    EXPECT_NE(marker.find("did not finish"), std::string::npos) << marker;
    EXPECT_NE(read_text(dir / "batches" / "batch-0.log").find("prepare.max_steps"), std::string::npos);

    // Point 1 stopped in its shear phase (after its first checkpoint): a later sweep resumes
    // it in a batch (`tremor batch --resume`) to the lone run's files.
    const fs::path p1 = dir / c.points[1].dir;
    for (const char* f : {"run.h5", "analysis.h5", "done", "final.h5", "checkpoint.h5", "packing.h5", "run.log"})
      fs::remove(p1 / f);
    RunOptions stopped;
    stopped.out_dir = p1.string();
    stopped.quiet = true;
    RunFaults stop;
    stop.stop_after_checkpoints = 1;
    ASSERT_EQ(run_scene(c.points[1].config, stopped, stop), 0);
    ASSERT_EQ(disk_state(p1.string()), DiskState::resumable);
    const SweepResult again = run_sweep(t.campaign, batched);
    EXPECT_EQ(again.resumed, (std::vector<std::size_t>{1})) << layout;
    EXPECT_TRUE(again.started.empty()) << layout;
    EXPECT_EQ(disk_state(p1.string()), DiskState::done) << layout;
    EXPECT_NE(read_text(p1 / point_files::log).find("resumed in a batch"), std::string::npos);
    for (const char* group : {"/thermo", "/samples"})
      testing::expect_same_datasets((lone / c.points[1].dir / "run.h5").string(), (p1 / "run.h5").string(), group);
  }
  TinyCampaign sorted(kThreePoints);
  sorted.options.batch = 2;
  sorted.options.layout = "ensemble";
  EXPECT_THROW(run_sweep(sorted.campaign, sorted.options), ConfigError);
  sorted.options.layout = "host";
  EXPECT_EQ(run_sweep(sorted.campaign, sorted.options).exit_status(), 0);
}

// The command line: --dry-run prints the points and their cost; a bad point exits 2 naming it.
TEST(SweepCli, DryRunAndBadCampaign) {
  TinyCampaign t(kThreePoints);
  const std::string command = std::string(TREMOR_EXECUTABLE) + " sweep " + t.file + " --dry-run --jobs 2 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  EXPECT_EQ(WEXITSTATUS(pclose(pipe)), 0) << out;
  // 40 free + 2 x 25 wall grains, 400 steps each.
  EXPECT_NE(out.find("p0001_gamma0_amp0_I0.03"), std::string::npos) << out;
  EXPECT_NE(out.find("total: 3 points, 1.08e+05 particle-steps"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(t.dir()));  // nothing ran
  const PointCost cost = point_cost(t.campaign.points[0].config);
  EXPECT_EQ(cost.grains, 90);
  EXPECT_EQ(cost.shear_steps, 400);

  write_text(t.file, read_text(t.file) + "[[points]]\n\"drive.pressure\" = -1.0\n");
  const std::string bad = std::string(TREMOR_EXECUTABLE) + " sweep " + t.file + " --dry-run > /dev/null 2>&1";
  const int status = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

// `tremor batch` on the command line: --out DIR/NAME, one error line per failed point and
// the failed points' exit status, usage errors with 2 before anything runs.
TEST(BatchCli, RunsScenesIntoDirectoriesAndReportsFailedPoints) {
  TempDir tmp{"tremor_batch_cli"};
  const std::string tiny =
      "--set grains.count=40 --set cell.L=5.0 --set time.steps=400 --set prepare.ke_tolerance=1e-5 "
      "--set prepare.wall_speed_tolerance=1e-3";
  // Two scene files: the quick scene, and one that cannot settle in 100 preparation steps.
  write_text(tmp.file("a.toml"), read_text(kQuickScene));
  write_text(tmp.file("b.toml"), read_text(kQuickScene) + "\n[prepare]\nmax_steps = 100\n");
  auto run = [&](const std::string& args, std::string* out) {
    const std::string command = std::string(TREMOR_EXECUTABLE) + " batch " + args + " --threads 1 2>&1";
    std::FILE* pipe = popen(command.c_str(), "r");
    EXPECT_NE(pipe, nullptr);
    char buffer[4096];
    while (pipe != nullptr && std::fgets(buffer, sizeof buffer, pipe) != nullptr) *out += buffer;
    return pipe != nullptr ? WEXITSTATUS(pclose(pipe)) : -1;
  };
  std::string out;
  EXPECT_EQ(run(tmp.file("a.toml") + " " + tiny, &out), 2) << out;  // neither --out nor --in-place
  EXPECT_NE(out.find("give exactly one of --out DIR"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(
      run(tmp.file("a.toml") + " " + tmp.file("b.toml") + " --out " + tmp.file("runs") + " --quiet " + tiny, &out), 1)
      << out;
  EXPECT_TRUE(fs::exists(fs::path(tmp.file("runs")) / "a" / "final.h5")) << out;
  EXPECT_FALSE(fs::exists(fs::path(tmp.file("runs")) / "b" / "final.h5")) << out;
  EXPECT_NE(out.find("batch point 1 (" + (fs::path(tmp.file("runs")) / "b").string() +
                     "): error: preparation did not "
                     "settle within prepare.max_steps = 100"),
            std::string::npos)
      << out;
  // Both directories now hold runs: refused per point (status 2 each) without --overwrite.
  out.clear();
  EXPECT_EQ(
      run(tmp.file("a.toml") + " " + tmp.file("b.toml") + " --out " + tmp.file("runs") + " --quiet " + tiny, &out), 2)
      << out;
  EXPECT_NE(out.find("already holds a run"), std::string::npos) << out;
}

}  // namespace
}  // namespace tremor::sweep
