// Batches (run_batch, `tremor batch`): points run together in one Ensemble, every system
// advanced by the same kernel launches, write the files `tremor run` writes for each point
// alone, bit for bit: run.h5 (thermo rows, layer samples, particle snapshots), packing.h5,
// final.h5 and checkpoint.h5. The points differ in seed, vibration, friction, e_n, grain
// count, wall speed (so they finish at different steps) and preparation (compressed, or
// read from a packing file), so each has its own preparation length and event schedule. A
// point that blows up or cannot start fails alone; bad batches are refused up front. Both
// layouts are tested: the one-State Ensemble (device backends) and the host SimulationBatch.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/engine/run_faults.hpp"
#include "src/io/checkpoint.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/raw_datasets.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;

// The quick scene, smaller and settled less strictly (as tests/test_resume.cpp), with the
// batch's neighbor.sort_every = 0, events of every kind and checkpoints.
const std::vector<std::string> kSmall = {"grains.count=150",
                                         "cell.L=5.0",
                                         "prepare.ke_tolerance=1e-5",
                                         "prepare.wall_speed_tolerance=1e-3",
                                         "neighbor.sort_every=0",
                                         "time.strain=0.04",
                                         "output.thermo_every=500",
                                         "sample.every=300",
                                         "output.snapshot_every=2000",
                                         "output.contacts_every=2000",
                                         "output.checkpoint_every=1500"};

Config load(const std::vector<std::string>& overrides) {
  std::vector<std::string> all = kSmall;
  all.insert(all.end(), overrides.begin(), overrides.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", all);
}

BatchOptions quiet(BatchLayout layout) {
  BatchOptions o;
  o.kernels = testing::kernels();
  o.layout = layout;
  o.quiet = true;
  return o;
}

RunOptions options(const fs::path& dir) {
  RunOptions o;
  o.kernels = testing::kernels();
  o.out_dir = dir.string();
  o.quiet = true;
  return o;
}

// A batch point that resumes the run in `dir` (its configuration comes from the checkpoint).
BatchPoint resume_point(const fs::path& dir) {
  BatchPoint p;
  p.options = options(dir);
  p.resume = true;
  return p;
}

// Every dataset of `file` in directories a and b, bit for bit.
void expect_same_file(const fs::path& a, const fs::path& b, const std::string& file, const std::string& group = "/") {
  testing::expect_same_datasets((a / file).string(), (b / file).string(), group);
}

void expect_same_run(const fs::path& lone, const fs::path& batched) {
  SCOPED_TRACE(batched.string());
  for (const char* group : {"/thermo", "/samples", "/particles", "/connectivity", "/contacts"})
    expect_same_file(lone, batched, "run.h5", group);
  expect_same_file(lone, batched, "packing.h5");
  expect_same_file(lone, batched, "final.h5");
  expect_same_file(lone, batched, "checkpoint.h5");
  const CheckpointData a = read_checkpoint((lone / "checkpoint.h5").string());
  const CheckpointData b = read_checkpoint((batched / "checkpoint.h5").string());
  EXPECT_EQ(a.shear_steps_done, b.shear_steps_done);
  EXPECT_EQ(a.preparation_steps, b.preparation_steps);
  EXPECT_EQ(a.simulation_step, b.simulation_step);
  EXPECT_EQ(a.neighbor_rebuilds, b.neighbor_rebuilds);
  EXPECT_EQ(a.thermo_rows, b.thermo_rows);
  EXPECT_EQ(a.observable_samples, b.observable_samples);
  EXPECT_EQ(a.config_toml, b.config_toml);
}

class BatchRun : public ::testing::TestWithParam<BatchLayout> {
 protected:
  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    root_ = fs::temp_directory_path() / ("tremor_test_batch_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override {
    if (std::getenv("TREMOR_KEEP")) return;
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  fs::path root_;
};

TEST_P(BatchRun, EveryPointWritesTheFilesOfItsLoneRunBitForBit) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  // A packing for the point prepared from a file.
  ASSERT_EQ(run_scene(load({"time.steps=1", "output.checkpoint_every=0"}), options(root_ / "prep")), 0);
  const std::string packing = (root_ / "prep" / "packing.h5").string();
  std::vector<Config> configs = {
      load({}),
      load({"seed=2", "drive.gamma=10.0", "drive.amplitude=0.1", "contact.friction=0.0", "contact.restitution=0.8"}),
      load({"prepare.mode=\"file\"", "prepare.packing=\"" + packing + "\"", "drive.inertial_number=0.03"}),
      load({"seed=3", "grains.count=120", "drive.gamma=0.0", "drive.amplitude=0.0", "drive.inertial_number=0.005"}),
  };
  std::vector<BatchPoint> batch;
  for (std::size_t k = 0; k < configs.size(); ++k) {
    const fs::path lone = root_ / ("lone" + std::to_string(k));
    ASSERT_EQ(run_scene(configs[k], options(lone)), 0) << "point " << k;
    batch.push_back({configs[k], options(root_ / ("batch" + std::to_string(k)))});
  }
  // The points' schedules differ: the batch must interleave their events.
  EXPECT_NE(configs[0].derived.shear_steps, configs[2].derived.shear_steps);
  EXPECT_NE(configs[0].derived.shear_steps, configs[3].derived.shear_steps);

  const std::vector<BatchOutcome> outcomes = run_batch(batch, quiet(GetParam()));
  ASSERT_EQ(outcomes.size(), configs.size());
  for (std::size_t k = 0; k < configs.size(); ++k) {
    EXPECT_EQ(outcomes[k].status, 0) << "point " << k << ": " << outcomes[k].message;
    expect_same_run(root_ / ("lone" + std::to_string(k)), root_ / ("batch" + std::to_string(k)));
  }
  // The runs did something: preparations of different lengths, rebuilds, contacts.
  const CheckpointData a = read_checkpoint((root_ / "batch0" / "checkpoint.h5").string());
  const CheckpointData d = read_checkpoint((root_ / "batch3" / "checkpoint.h5").string());
  EXPECT_GT(a.preparation_steps, 0);
  EXPECT_NE(a.preparation_steps, d.preparation_steps);
  EXPECT_GT(a.neighbor_rebuilds, 5);
}

TEST_P(BatchRun, APointThatFailsStopsAloneAndTheOthersMatchTheirLoneRuns) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const Config good = load({"seed=4"});
  ASSERT_EQ(run_scene(good, options(root_ / "lone")), 0);
  // Point 0 blows up: a grain is kicked out of the cell during the shear.
  BatchPoint kicked{load({}), options(root_ / "kicked")};
  RunFaults kick;
  kick.kick_step = 1500;                                              // a thermo and sample step
  kick.kick_id = 2 * kicked.config.derived.wall_grains_per_wall + 7;  // a free grain (walls come first)
  kick.kick_velocity[2] = -50.0;                                      // through the bottom wall within a few steps
  // Point 1 cannot start: its directory holds a run.
  fs::create_directories(root_ / "occupied");
  {
    std::FILE* f = std::fopen((root_ / "occupied" / "run.h5").c_str(), "w");
    std::fclose(f);
  }
  BatchPoint occupied{load({"seed=5"}), options(root_ / "occupied")};
  const std::vector<BatchOutcome> outcomes =
      run_batch({kicked, occupied, {good, options(root_ / "batch")}}, quiet(GetParam()), {kick, {}, {}});
  ASSERT_EQ(outcomes.size(), 3u);
  EXPECT_EQ(outcomes[0].status, kExitBlowUp) << outcomes[0].message;
  EXPECT_NE(outcomes[0].message.find("health check"), std::string::npos) << outcomes[0].message;
  EXPECT_TRUE(fs::exists(root_ / "kicked" / "blowup.h5"));
  EXPECT_FALSE(fs::exists(root_ / "kicked" / "final.h5"));
  EXPECT_EQ(outcomes[1].status, 2) << outcomes[1].message;
  EXPECT_NE(outcomes[1].message.find("already holds a run"), std::string::npos) << outcomes[1].message;
  EXPECT_EQ(outcomes[2].status, 0) << outcomes[2].message;
  expect_same_run(root_ / "lone", root_ / "batch");
}

TEST_P(BatchRun, ResumedPointsContinueAsTheyDoAloneBesideNewOnes) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const Config config = load({"seed=6"});
  // Two copies of a run stopped after its first checkpoint (rows written past it).
  RunFaults stop;
  stop.stop_after_checkpoints = 1;
  ASSERT_EQ(run_scene(config, options(root_ / "stopped"), stop), 0);
  ASSERT_FALSE(fs::exists(root_ / "stopped" / "final.h5"));
  fs::copy(root_ / "stopped", root_ / "batch_resumed", fs::copy_options::recursive);
  ASSERT_EQ(resume_run(options(root_ / "stopped")), 0);
  const Config fresh = load({"seed=7", "drive.gamma=10.0"});
  ASSERT_EQ(run_scene(fresh, options(root_ / "lone_fresh")), 0);
  const BatchPoint resumed = resume_point(root_ / "batch_resumed");
  // A finished run is done at once, as `tremor run --resume` leaves it.
  const BatchPoint finished = resume_point(root_ / "lone_fresh");
  const auto before = testing::read_group((root_ / "lone_fresh" / "run.h5").string(), "/thermo");
  const std::vector<BatchOutcome> outcomes =
      run_batch({resumed, {fresh, options(root_ / "batch_fresh")}, finished}, quiet(GetParam()));
  ASSERT_EQ(outcomes.size(), 3u);
  for (const BatchOutcome& o : outcomes) EXPECT_EQ(o.status, 0) << o.message;
  expect_same_run(root_ / "stopped", root_ / "batch_resumed");
  expect_same_run(root_ / "lone_fresh", root_ / "batch_fresh");
  EXPECT_TRUE(before == testing::read_group((root_ / "lone_fresh" / "run.h5").string(), "/thermo"));
  // A resume without a checkpoint fails alone.
  fs::create_directories(root_ / "empty");
  const std::vector<BatchOutcome> missing =
      run_batch({resume_point(root_ / "empty"), {fresh, options(root_ / "batch_fresh2")}}, quiet(GetParam()));
  EXPECT_EQ(missing[0].status, 1);
  EXPECT_NE(missing[0].message.find("there is no"), std::string::npos) << missing[0].message;
  EXPECT_EQ(missing[1].status, 0) << missing[1].message;
  // ... and the other point, alone in its batch (an ensemble of one system), runs as alone.
  expect_same_run(root_ / "lone_fresh", root_ / "batch_fresh2");
}

// The message of the ConfigError that run_batch throws, or "" (with a failure).
std::string refusal(const std::vector<BatchPoint>& points, BatchLayout layout) {
  try {
    run_batch(points, quiet(layout));
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError";
  return {};
}

TEST_P(BatchRun, RefusesBatchesItCannotRunBeforeAnythingRuns) {
  const BatchPoint a{load({}), options(root_ / "a")};
  EXPECT_NE(refusal({}, GetParam()).find("no points"), std::string::npos);
  const std::string same_dir = refusal({a, {load({"seed=2"}), options(root_ / "a")}}, GetParam());
  EXPECT_NE(same_dir.find("same output directory"), std::string::npos) << same_dir;
  if (GetParam() == BatchLayout::ensemble) {
    const std::string sorted = refusal({a, {load({"neighbor.sort_every=1000"}), options(root_ / "b")}}, GetParam());
    EXPECT_NE(sorted.find("batch point 1"), std::string::npos) << sorted;
    EXPECT_NE(sorted.find("neighbor.sort_every = 1000"), std::string::npos) << sorted;
    const std::string other_l = refusal({a, {load({"cell.L=6.0"}), options(root_ / "b")}}, GetParam());
    EXPECT_NE(other_l.find("cell.L = 6"), std::string::npos) << other_l;
    const std::string damping = refusal({a, {load({"contact.damping=\"lammps\""}), options(root_ / "b")}}, GetParam());
    EXPECT_NE(damping.find("contact.damping"), std::string::npos) << damping;
    const std::string skin = refusal({a, {load({"neighbor.skin=0.3"}), options(root_ / "b")}}, GetParam());
    EXPECT_NE(skin.find("neighbor.skin"), std::string::npos) << skin;
  }
  EXPECT_FALSE(fs::exists(root_ / "a")) << "nothing may run before the batch is accepted";
}

// The host layout holds any points: its systems are lone Simulations, sorted in space,
// each with its own L, damping mode and skin.
TEST(BatchRunHost, TakesPointsTheEnsembleCannotHoldAndMatchesTheirLoneRuns) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const fs::path root = fs::temp_directory_path() / ("tremor_test_batch_host_" + std::to_string(::getpid()));
  fs::remove_all(root);
  const std::vector<Config> configs = {
      load({"neighbor.sort_every=700"}),
      load({"cell.L=6.0", "grains.count=200", "contact.damping=\"lammps\"", "neighbor.skin=0.3"}),
  };
  std::vector<BatchPoint> batch;
  for (std::size_t k = 0; k < configs.size(); ++k) {
    ASSERT_EQ(run_scene(configs[k], options(root / ("lone" + std::to_string(k)))), 0);
    batch.push_back({configs[k], options(root / ("batch" + std::to_string(k)))});
  }
  const std::vector<BatchOutcome> outcomes = run_batch(batch, quiet(BatchLayout::host));
  for (std::size_t k = 0; k < configs.size(); ++k) {
    EXPECT_EQ(outcomes[k].status, 0) << outcomes[k].message;
    expect_same_run(root / ("lone" + std::to_string(k)), root / ("batch" + std::to_string(k)));
  }
  std::error_code ec;
  if (!std::getenv("TREMOR_KEEP")) fs::remove_all(root, ec);
}

INSTANTIATE_TEST_SUITE_P(Layouts, BatchRun, ::testing::Values(BatchLayout::ensemble, BatchLayout::host),
                         [](const ::testing::TestParamInfo<BatchLayout>& param) {
                           return std::string(param.param == BatchLayout::ensemble ? "Ensemble" : "Host");
                         });

}  // namespace
}  // namespace tremor
