// Checkpoints and `tremor run --resume`: a run interrupted after a checkpoint (with rows
// written past it) and then resumed gives the same run.h5 datasets and final.h5, bit for
// bit, as a run that was never interrupted; no sample is lost or duplicated; a finished run
// is left alone; truncated checkpoint.h5 and run.h5 files are refused with the file named.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/run_faults.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/raw_datasets.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::as;
using testing::RawDataset;
using testing::read_group;

// The quick scene, smaller, settled less strictly: only the arithmetic matters here.
const std::vector<std::string> kSmall = {"grains.count=150", "cell.L=5.0", "prepare.ke_tolerance=1e-5",
                                         "prepare.wall_speed_tolerance=1e-3"};
constexpr std::int64_t kThermoEvery = 500, kSampleEvery = 300, kSnapshotEvery = 2000, kCheckpointEvery = 1500;
constexpr std::int64_t kSortEvery = 700;

Config load(std::vector<std::string> overrides) {
  std::vector<std::string> all = kSmall;
  all.insert(all.end(), overrides.begin(), overrides.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", all);
}

std::vector<unsigned char> file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

bool same_bits(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

void expect_same_packing(const PackingData& a, const PackingData& b) {
  ASSERT_EQ(a.grains.size(), b.grains.size());
  EXPECT_EQ(a.ids, b.ids);
  for (std::size_t k = 0; k < a.grains.size(); ++k) {
    const HostGrain &x = a.grains[k], &y = b.grains[k];
    EXPECT_TRUE(same_bits(x.position, y.position, sizeof x.position)) << "grain " << k << " position";
    EXPECT_TRUE(same_bits(x.velocity, y.velocity, sizeof x.velocity)) << "grain " << k << " velocity";
    EXPECT_TRUE(same_bits(x.omega, y.omega, sizeof x.omega)) << "grain " << k << " omega";
    EXPECT_TRUE(same_bits(&x.radius, &y.radius, sizeof x.radius)) << "grain " << k;
    EXPECT_TRUE(same_bits(&x.mass, &y.mass, sizeof x.mass)) << "grain " << k;
    EXPECT_EQ(x.type, y.type);
    EXPECT_TRUE(same_bits(a.force[k].data(), b.force[k].data(), 3 * sizeof(double))) << "grain " << k << " force";
    EXPECT_TRUE(same_bits(a.torque[k].data(), b.torque[k].data(), 3 * sizeof(double))) << "grain " << k << " torque";
  }
  EXPECT_TRUE(same_bits(&a.walls, &b.walls, sizeof a.walls)) << "walls";
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t c = 0; c < a.contacts.size(); ++c) {
    EXPECT_EQ(a.contacts[c].id_a, b.contacts[c].id_a);
    EXPECT_EQ(a.contacts[c].id_b, b.contacts[c].id_b);
    EXPECT_TRUE(same_bits(a.contacts[c].shear, b.contacts[c].shear, sizeof a.contacts[c].shear)) << "contact " << c;
  }
}

// The message of the std::runtime_error that `f` throws, or "" (with a failure).
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error";
  return {};
}

// The scene of the runs: sheared from the packing in `root`/prep, every output on. (A free
// function: built inline in SetUpTestSuite, this made nvcc 13's device front end abort.)
Config resumed_scene(const fs::path& root) {
  return load({"prepare.mode=\"file\"", "prepare.packing=\"" + (root / "prep/packing.h5").string() + "\"",
               "time.strain=0.05", "output.thermo_every=" + std::to_string(kThermoEvery),
               "sample.every=" + std::to_string(kSampleEvery),
               "output.snapshot_every=" + std::to_string(kSnapshotEvery),
               "output.contacts_every=" + std::to_string(kSnapshotEvery),
               "output.checkpoint_every=" + std::to_string(kCheckpointEvery),
               // spatial sorts between checkpoints too (checkpoints sort anyway)
               "neighbor.sort_every=" + std::to_string(kSortEvery)});
}

class Resume : public ::testing::Test {
 protected:
  // Once for the suite: a packing (compression of the small scene), run A to the end, and
  // run C stopped after its first checkpoint, a template that tests copy.
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("tremor_test_resume_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    fs::create_directories(*root_);
    RunOptions prep;
    prep.kernels = testing::kernels();
    prep.out_dir = (*root_ / "prep").string();
    prep.quiet = true;
    ASSERT_EQ(run_scene(load({"time.steps=1", "output.checkpoint_every=0"}), prep), 0);
    config_ = new Config(resumed_scene(*root_));
    ASSERT_EQ(run_scene(*config_, options(dir_a())), 0);
    RunFaults stop;
    stop.stop_after_checkpoints = 1;
    ASSERT_EQ(run_scene(*config_, options(dir_c()), stop), 0);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (root_ != nullptr) fs::remove_all(*root_, ec);
    delete root_;
    delete config_;
    root_ = nullptr;
    config_ = nullptr;
  }

  static RunOptions options(const fs::path& dir) {
    RunOptions o;
    o.kernels = testing::kernels();
    o.out_dir = dir.string();
    o.quiet = true;
    return o;
  }
  static fs::path dir_a() { return *root_ / "a"; }
  static fs::path dir_c() { return *root_ / "c"; }
  // A fresh copy of run C's directory.
  static fs::path copy_of_c(const std::string& name) {
    const fs::path to = *root_ / name;
    fs::copy(dir_c(), to, fs::copy_options::recursive);
    return to;
  }

  // run.h5 and final.h5 of `dir` against those of run A, bit for bit.
  static void expect_same_as_a(const fs::path& dir) {
    for (const char* group : {"/thermo", "/samples", "/particles", "/connectivity", "/contacts"})
      testing::expect_same_datasets((dir_a() / "run.h5").string(), (dir / "run.h5").string(), group);
    expect_same_packing(read_packing((dir_a() / "final.h5").string()), read_packing((dir / "final.h5").string()));
    EXPECT_EQ(file_bytes(dir_a() / "run.xdmf"), file_bytes(dir / "run.xdmf"));
  }

  static fs::path* root_;
  static Config* config_;
};
fs::path* Resume::root_ = nullptr;
Config* Resume::config_ = nullptr;

TEST_F(Resume, UninterruptedRunHasEverySampleOnce) {
  const std::int64_t total = config_->derived.shear_steps;
  ASSERT_GT(total, 4 * kCheckpointEvery);
  const auto thermo = read_group((dir_a() / "run.h5").string(), "/thermo");
  const auto step = as<std::int64_t>(thermo.at("/thermo/step"));
  const auto phase = as<std::int32_t>(thermo.at("/thermo/phase"));
  std::vector<std::int64_t> expected{0};  // the packing as read
  for (std::int64_t s = kThermoEvery; s < total; s += kThermoEvery) expected.push_back(s);
  expected.push_back(total);
  EXPECT_EQ(step, expected);
  EXPECT_EQ(phase.front(), 0);
  const auto observables = read_group((dir_a() / "run.h5").string(), "/samples");
  std::vector<std::int64_t> samples;
  for (std::int64_t s = kSampleEvery; s <= total; s += kSampleEvery) samples.push_back(s);
  EXPECT_EQ(as<std::int64_t>(observables.at("/samples/step")), samples);
  const auto particles = read_group((dir_a() / "run.h5").string(), "/particles");
  std::vector<std::int64_t> snapshots;
  for (std::int64_t s = 0; s <= total; s += kSnapshotEvery) snapshots.push_back(s);
  EXPECT_EQ(as<std::int64_t>(particles.at("/particles/all/position/step")), snapshots);
  // The last checkpoint marks the run finished.
  const CheckpointData c = read_checkpoint((dir_a() / "checkpoint.h5").string());
  EXPECT_EQ(c.shear_steps_done, total);
  EXPECT_EQ(c.shear_steps_total, total);
  EXPECT_EQ(c.thermo_rows, static_cast<std::int64_t>(step.size()));
  EXPECT_EQ(c.observable_samples, static_cast<std::int64_t>(samples.size()));
  EXPECT_EQ(c.snapshot_steps, snapshots);
  EXPECT_EQ(c.contact_frames, static_cast<std::int64_t>(snapshots.size()));  // output.contacts_every = snapshot_every
  EXPECT_FALSE(fs::exists(dir_a() / "checkpoint.h5.tmp"));
}

// A run from another run's packing.h5 (prepare.mode = "file") takes the shear steps that
// run took, bit for bit: both sort the grains by position before the shear starts, so they
// start in the same memory order (a file run that started in the file's id order would
// agree only to rounding, then diverge).
TEST_F(Resume, RunFromAPackingFileFollowsTheRunThatWroteIt) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const std::vector<std::string> shear = {"time.steps=900", "output.thermo_every=300", "sample.every=300",
                                          "output.checkpoint_every=0",
                                          "neighbor.sort_every=" + std::to_string(kSortEvery)};
  const fs::path writer = *root_ / "packing_writer", reader = *root_ / "packing_reader";
  ASSERT_EQ(run_scene(load(shear), options(writer)), 0);
  std::vector<std::string> from_file = shear;
  from_file.push_back("prepare.mode=\"file\"");
  from_file.push_back("prepare.packing=\"" + (writer / "packing.h5").string() + "\"");
  ASSERT_EQ(run_scene(load(from_file), options(reader)), 0);
  for (const char* group : {"/grains", "/contacts"}) {
    const auto a = read_group((writer / "final.h5").string(), group);
    ASSERT_FALSE(a.empty()) << group;
    EXPECT_TRUE(a == read_group((reader / "final.h5").string(), group)) << "final.h5 " << group;
  }
  // The samples' values are the same; their steps and times differ by the writer's
  // preparation, which the reader's clock does not count (it starts with the shear).
  auto a = read_group((writer / "run.h5").string(), "/samples");
  auto b = read_group((reader / "run.h5").string(), "/samples");
  ASSERT_FALSE(a.empty());
  const auto writer_steps = as<std::int64_t>(a.at("/samples/step"));
  const auto reader_steps = as<std::int64_t>(b.at("/samples/step"));
  ASSERT_EQ(writer_steps.size(), reader_steps.size());
  ASSERT_FALSE(writer_steps.empty());
  const std::int64_t preparation = writer_steps.front() - reader_steps.front();
  EXPECT_GT(preparation, 0);
  for (std::size_t k = 0; k < writer_steps.size(); ++k) EXPECT_EQ(writer_steps[k] - reader_steps[k], preparation);
  for (const char* clock : {"/samples/step", "/samples/time", "/samples/walls/step", "/samples/walls/time"}) {
    EXPECT_EQ(a.erase(clock), 1u) << clock;
    b.erase(clock);
  }
  EXPECT_TRUE(a == b) << "run.h5 /observables";
}

TEST_F(Resume, InterruptedAfterTheSecondCheckpointAndResumedIsBitIdentical) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const fs::path dir = *root_ / "b";
  RunFaults stop;
  stop.stop_after_checkpoints = 2;
  ASSERT_EQ(run_scene(*config_, options(dir), stop), 0);
  EXPECT_FALSE(fs::exists(dir / "final.h5"));
  EXPECT_FALSE(fs::exists(dir / "run.xdmf"));
  const CheckpointData c = read_checkpoint((dir / "checkpoint.h5").string());
  EXPECT_EQ(c.shear_steps_done, 2 * kCheckpointEvery);
  // run.h5 holds rows past the checkpoint, which the resume must drop.
  const auto thermo = read_group((dir / "run.h5").string(), "/thermo");
  const auto observables = read_group((dir / "run.h5").string(), "/samples");
  const auto particles = read_group((dir / "run.h5").string(), "/particles");
  EXPECT_EQ(static_cast<std::int64_t>(as<std::int64_t>(thermo.at("/thermo/step")).size()), c.thermo_rows + 2);
  EXPECT_EQ(static_cast<std::int64_t>(as<std::int64_t>(observables.at("/samples/step")).size()),
            c.observable_samples + 3);
  EXPECT_EQ(static_cast<std::int64_t>(as<std::int64_t>(particles.at("/particles/all/position/step")).size()),
            c.snapshots + 1);

  ASSERT_EQ(resume_run(options(dir)), 0);
  expect_same_as_a(dir);
  const CheckpointData end = read_checkpoint((dir / "checkpoint.h5").string());
  const CheckpointData end_a = read_checkpoint((dir_a() / "checkpoint.h5").string());
  EXPECT_EQ(end.shear_steps_done, end_a.shear_steps_done);
  EXPECT_EQ(end.simulation_step, end_a.simulation_step);
  EXPECT_EQ(end.neighbor_rebuilds, end_a.neighbor_rebuilds);
  expect_same_packing(end.packing, end_a.packing);
}

TEST_F(Resume, ResumedFromTheFirstCheckpointIsBitIdentical) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const fs::path dir = copy_of_c("c1");
  EXPECT_EQ(read_checkpoint((dir / "checkpoint.h5").string()).shear_steps_done, kCheckpointEvery);
  ASSERT_EQ(resume_run(options(dir)), 0);
  expect_same_as_a(dir);
}

TEST_F(Resume, FinishedRunIsLeftAsItIs) {
  const std::vector<std::string> names = {"run.h5", "final.h5", "checkpoint.h5", "run.xdmf", "packing.h5"};
  std::vector<std::vector<unsigned char>> before;
  for (const std::string& n : names) before.push_back(file_bytes(dir_a() / n));
  ASSERT_EQ(resume_run(options(dir_a())), 0);
  for (std::size_t k = 0; k < names.size(); ++k) EXPECT_EQ(file_bytes(dir_a() / names[k]), before[k]) << names[k];
}

TEST_F(Resume, TruncatedCheckpointIsRefused) {
  const fs::path dir = copy_of_c("truncated_checkpoint");
  const fs::path path = dir / "checkpoint.h5";
  fs::resize_file(path, fs::file_size(path) / 2);
  const auto run_before = file_bytes(dir / "run.h5");
  const std::string message = error_of([&] { resume_run(options(dir)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
  EXPECT_EQ(file_bytes(dir / "run.h5"), run_before) << "run.h5 was changed";
}

TEST_F(Resume, TruncatedRunFileIsRefused) {
  const fs::path dir = copy_of_c("truncated_run");
  const fs::path path = dir / "run.h5";
  fs::resize_file(path, fs::file_size(path) / 2);
  const std::string message = error_of([&] { resume_run(options(dir)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(dir / "final.h5"));
}

TEST_F(Resume, DamagedCheckpointIsRefused) {
  const fs::path dir = copy_of_c("damaged_checkpoint");
  const fs::path path = dir / "checkpoint.h5";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << "not a checkpoint\n";
  }
  const std::string message = error_of([&] { resume_run(options(dir)); });
  EXPECT_NE(message.find(path.string()), std::string::npos) << message;
  EXPECT_NE(message.find("not an HDF5 file"), std::string::npos) << message;
}

TEST_F(Resume, RunFileOfAnotherRunIsRefused) {
  // The run.h5 of the compression run: another configuration.
  const fs::path dir = copy_of_c("other_run");
  fs::copy_file(*root_ / "prep/run.h5", dir / "run.h5", fs::copy_options::overwrite_existing);
  const std::string message = error_of([&] { resume_run(options(dir)); });
  EXPECT_NE(message.find((dir / "run.h5").string()), std::string::npos) << message;
  EXPECT_NE(message.find("another run"), std::string::npos) << message;
}

TEST_F(Resume, NoCheckpointIsRefused) {
  const fs::path dir = *root_ / "prep";  // written with output.checkpoint_every = 0
  EXPECT_FALSE(fs::exists(dir / "checkpoint.h5"));
  const std::string message = error_of([&] { resume_run(options(dir)); });
  EXPECT_NE(message.find("checkpoint.h5"), std::string::npos) << message;
}

}  // namespace
}  // namespace tremor
