// One step counter and one clock in run.h5 (format 2, src/io/run_file.hpp ShearStart):
// /thermo, the samples and the snapshots count their steps from the run's first step and
// their time on one monotonic clock, and the shear start is recorded. A file of format 1,
// written before (tests/fixtures/run_format1), is still read by `tremor analyze` and
// `tremor export`, and refused, with the reason, by a resume.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include "src/analysis/run_data.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/io/export.hpp"
#include "src/io/run_file.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/raw_datasets.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::as;
using testing::read_group;

const fs::path kFixture = fs::path(TREMOR_SOURCE_DIR) / "tests/fixtures/run_format1";

// A tiny vibrated cell: 40 grains, 600 shear steps, every output on.
Config tiny(std::vector<std::string> more = {}) {
  std::vector<std::string> sets = {"grains.count=40",
                                   "cell.L=5.0",
                                   "time.steps=600",
                                   "output.thermo_every=100",
                                   "sample.every=100",
                                   "output.snapshot_every=200",
                                   "output.checkpoint_every=0",
                                   "prepare.ke_tolerance=1e-5",
                                   "prepare.wall_speed_tolerance=1e-3",
                                   "drive.gamma=10",
                                   "drive.amplitude=0.05"};
  sets.insert(sets.end(), more.begin(), more.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", sets);
}

template <class T>
T root_attribute(const fs::path& file, const char* name, hid_t memory_type) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << file;
  T value{};
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  EXPECT_GE(a, 0) << name << " of " << file;
  if (a >= 0) {
    EXPECT_GE(H5Aread(a, memory_type, &value), 0);
    H5Aclose(a);
  }
  H5Fclose(f);
  return value;
}

class RunClock : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("tremor_test_run_clock_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    RunOptions o;
    o.kernels = testing::kernels();
    o.quiet = true;
    o.out_dir = (*root_ / "compressed").string();
    ASSERT_EQ(run_scene(tiny(), o), 0);
    o.out_dir = (*root_ / "from_packing").string();
    ASSERT_EQ(run_scene(tiny({"prepare.mode=\"file\"",
                              "prepare.packing=\"" + (*root_ / "compressed/packing.h5").string() + "\""}),
                        o),
              0);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (root_ != nullptr) fs::remove_all(*root_, ec);
    delete root_;
    root_ = nullptr;
  }

  // Every series of a run's run.h5, the run's shear start, and its checks.
  static void expect_one_clock(const fs::path& dir, std::int64_t expected_start_step, bool clock_starts_with_shear) {
    const fs::path file = dir / "run.h5";
    EXPECT_EQ(root_attribute<std::int64_t>(file, "format_version", H5T_NATIVE_INT64), run_file_format_version);
    const auto start_step = root_attribute<std::int64_t>(file, "shear_start_step", H5T_NATIVE_INT64);
    const auto start_time = root_attribute<double>(file, "shear_start_time", H5T_NATIVE_DOUBLE);
    if (expected_start_step >= 0) {
      EXPECT_EQ(start_step, expected_start_step);
    }

    const auto thermo = read_group(file.string(), "/thermo");
    const auto step = as<std::int64_t>(thermo.at("/thermo/step"));
    const auto time = as<double>(thermo.at("/thermo/time"));
    const auto phase = as<std::int32_t>(thermo.at("/thermo/phase"));
    ASSERT_GT(step.size(), 3u);
    // One clock: every row's time is its step's, dt each (to the rounding of their sum).
    const double dt = tiny().derived.dt;
    for (std::size_t k = 0; k < step.size(); ++k)
      EXPECT_NEAR(time[k], static_cast<double>(step[k]) * dt, 1e-9 * (1.0 + time[k])) << "row " << k;
    if (clock_starts_with_shear) {
      EXPECT_EQ(step.front(), 0);  // the packing as read, at the start of the run
      EXPECT_EQ(time.front(), 0.0);
    }
    for (std::size_t k = 1; k < step.size(); ++k) {
      EXPECT_GT(step[k], step[k - 1]) << "row " << k;
      EXPECT_GT(time[k], time[k - 1]) << "row " << k << ": the time must increase through the shear start";
      EXPECT_GE(phase[k], phase[k - 1]);
    }
    // The shear starts at the last preparation row, on the thermo rows' step and clock.
    const auto last_prep = static_cast<std::size_t>(std::count(phase.begin(), phase.end(), 0)) - 1;
    EXPECT_EQ(step[last_prep], start_step);
    EXPECT_EQ(time[last_prep], start_time);
    if (clock_starts_with_shear) {
      EXPECT_EQ(start_time, 0.0);
    } else {
      EXPECT_GT(start_time, 0.0);
    }
    const std::int64_t shear_steps = 600;
    EXPECT_EQ(step.back(), start_step + shear_steps);

    // The samples and the snapshots are on the thermo rows' steps and clock, bit for bit.
    std::map<std::int64_t, double> thermo_time;
    for (std::size_t k = 0; k < step.size(); ++k) thermo_time[step[k]] = time[k];
    const auto samples = read_group(file.string(), "/samples");
    const auto sample_step = as<std::int64_t>(samples.at("/samples/step"));
    const auto sample_time = as<double>(samples.at("/samples/time"));
    ASSERT_EQ(sample_step.size(), 6u);
    for (std::size_t k = 0; k < sample_step.size(); ++k) {
      EXPECT_EQ(sample_step[k], start_step + 100 * static_cast<std::int64_t>(k + 1));
      ASSERT_EQ(thermo_time.count(sample_step[k]), 1u) << "sample " << k;
      EXPECT_EQ(sample_time[k], thermo_time[sample_step[k]]) << "sample " << k;
    }
    const auto particles = read_group(file.string(), "/particles");
    const auto snapshot_step = as<std::int64_t>(particles.at("/particles/all/position/step"));
    const auto snapshot_time = as<double>(particles.at("/particles/all/position/time"));
    ASSERT_EQ(snapshot_step.size(), 4u);
    for (std::size_t k = 0; k < snapshot_step.size(); ++k) {
      EXPECT_EQ(snapshot_step[k], start_step + 200 * static_cast<std::int64_t>(k));
      ASSERT_EQ(thermo_time.count(snapshot_step[k]), 1u) << "snapshot " << k;
      EXPECT_EQ(snapshot_time[k], thermo_time[snapshot_step[k]]) << "snapshot " << k;
    }

    // The final state, exported, is on the same step and clock as the last row.
    const io::ExportFrame last = io::read_export_frame(io::find_export_source((dir / "final.h5").string()), 0);
    EXPECT_EQ(last.step, step.back());
    EXPECT_EQ(last.time, time.back());
  }

  static fs::path* root_;
};
fs::path* RunClock::root_ = nullptr;

TEST_F(RunClock, CompressedRunHasOneStepAndOneClock) { expect_one_clock(*root_ / "compressed", -1, false); }

TEST_F(RunClock, RunFromAPackingStartsItsClockWithTheShear) { expect_one_clock(*root_ / "from_packing", 0, true); }

TEST(RunFileFormat1, IsStillReadByAnalyzeAndExport) {
  ASSERT_TRUE(fs::is_regular_file(kFixture / "run.h5")) << kFixture;
  const analysis::RunData run = analysis::read_run((kFixture / "run.h5").string());
  EXPECT_EQ(run.format_version, 1);
  ASSERT_GT(run.observables.samples(), 2u);
  // Format 1 counted the samples from the shear start.
  EXPECT_EQ(run.observables.step.front(), static_cast<double>(run.config.sample.every));
  const io::ExportSource source = io::find_export_source(kFixture.string());
  ASSERT_TRUE(source.snapshots);
  EXPECT_EQ(io::read_export_frame(source, 0).step, 0);
  const io::ExportFrame final_state =
      io::read_export_frame(io::find_export_source((kFixture / "final.h5").string()), 0);
  EXPECT_EQ(final_state.step, run.config.derived.shear_steps);
}

TEST(RunFileFormat1, IsNotResumedWithTheOtherClock) {
  const fs::path copy = fs::temp_directory_path() / ("tremor_test_run_clock_v1_" + std::to_string(::getpid()) + ".h5");
  fs::copy_file(kFixture / "run.h5", copy, fs::copy_options::overwrite_existing);
  try {
    RunFile file(copy.string(), RunFileResume{});
    ADD_FAILURE() << "a format-1 run file was reopened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("format_version 1 was written by an earlier Tremor"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find(copy.string()), std::string::npos) << e.what();
  }
  fs::remove(copy);
}

}  // namespace
}  // namespace tremor
