// Per-contact output (output.contacts_every; src/io/contact_snapshots.hpp, kernels/sample/
// contacts.hpp): at every frame that has a sample, the sum over the contacts of branch (x)
// force over L^2 (z_top - z_bottom) is the bulk contact stress of /samples; each contact's
// geometry and force split are consistent; the count is /thermo's; frames are on the run's
// step and clock; and `tremor export --contacts` writes them as a dump local text file that
// reads back to the same numbers; a resumed writer drops the width of the frames it drops.
// Registered for both kernel sets (PORTABLE).
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/io/contact_snapshots.hpp"
#include "src/io/export.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/raw_datasets.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::as;
using testing::read_group;

class Contacts : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("tremor_test_contacts_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    RunOptions o;
    o.kernels = testing::kernels();
    o.quiet = true;
    o.out_dir = dir_->string();
    // A vibrated cell of 150 grains; every output at every 200 steps, so each contact frame
    // after the first has its sample and its thermo row.
    const Config config =
        load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml",
                    {"grains.count=150", "cell.L=5.0", "prepare.ke_tolerance=1e-5", "prepare.wall_speed_tolerance=1e-3",
                     "time.steps=1000", "output.thermo_every=200", "sample.every=200", "output.snapshot_every=200",
                     "output.contacts_every=200", "output.checkpoint_every=0"});
    ASSERT_EQ(run_scene(config, o), 0);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (dir_ != nullptr) fs::remove_all(*dir_, ec);
    delete dir_;
    dir_ = nullptr;
  }
  static std::string run_h5() { return (*dir_ / "run.h5").string(); }
  static fs::path* dir_;
};
fs::path* Contacts::dir_ = nullptr;

TEST_F(Contacts, BranchTimesForceSumsToTheSampledContactStress) {
  const std::int64_t frames = contact_frame_count(run_h5());
  ASSERT_EQ(frames, 6);  // steps 0, 200, ..., 1000 of the shear
  const auto samples = read_group(run_h5(), "/samples");
  const auto sample_step = as<std::int64_t>(samples.at("/samples/step"));
  const auto stress = as<double>(samples.at("/samples/bulk/stress_contact"));
  const auto z_top = as<double>(samples.at("/samples/walls/z_top"));
  const auto z_bottom = as<double>(samples.at("/samples/walls/z_bottom"));
  const auto thermo = read_group(run_h5(), "/thermo");
  const auto thermo_step = as<std::int64_t>(thermo.at("/thermo/step"));
  const auto thermo_contacts = as<std::int64_t>(thermo.at("/thermo/contacts"));
  const double L = 5.0;
  int compared = 0;
  for (std::int64_t f = 0; f < frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const ContactFrameRead frame = read_contact_frame(run_h5(), f);
    const ContactFrame& c = frame.contacts;
    ASSERT_GT(c.size(), 20u);
    double sum[9] = {};
    for (std::size_t k = 0; k < c.size(); ++k) {
      EXPECT_LT(c.id_first[k], c.id_second[k]);
      if (k > 0) {
        EXPECT_TRUE(c.id_first[k - 1] < c.id_first[k] ||
                    (c.id_first[k - 1] == c.id_first[k] && c.id_second[k - 1] < c.id_second[k]))
            << "contacts sorted by ids";
      }
      const double* b = &c.branch[3 * k];
      const double* fn = &c.force_normal[3 * k];
      const double* ft = &c.force_tangential[3 * k];
      const double length = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
      EXPECT_GT(c.overlap[k], 0.0);
      EXPECT_LT(c.overlap[k], 0.1 * length);
      // The normal part lies along the branch (repulsive: the same direction), the
      // tangential part across it.
      const double fn_along = (fn[0] * b[0] + fn[1] * b[1] + fn[2] * b[2]) / length;
      const double fn_size = std::sqrt(fn[0] * fn[0] + fn[1] * fn[1] + fn[2] * fn[2]);
      EXPECT_NEAR(std::fabs(fn_along), fn_size, 1e-12 * (1.0 + fn_size));
      EXPECT_NEAR((ft[0] * b[0] + ft[1] * b[1] + ft[2] * b[2]) / length, 0.0, 1e-12 * (1.0 + fn_size));
      for (int a = 0; a < 3; ++a)
        for (int d = 0; d < 3; ++d) sum[3 * a + d] += b[a] * (fn[d] + ft[d]);
    }
    // The thermo row of this step counts the same touching pairs.
    for (std::size_t r = 0; r < thermo_step.size(); ++r)
      if (thermo_step[r] == frame.step) {
        EXPECT_EQ(thermo_contacts[r], static_cast<std::int64_t>(c.size()));
      }
    for (std::size_t s = 0; s < sample_step.size(); ++s) {
      if (sample_step[s] != frame.step) continue;
      const double volume = L * L * (z_top[s] - z_bottom[s]);
      double scale = 0;
      for (int k = 0; k < 9; ++k) scale = std::max(scale, std::fabs(stress[9 * s + static_cast<std::size_t>(k)]));
      ASSERT_GT(scale, 0.0);
      for (int k = 0; k < 9; ++k)
        EXPECT_NEAR(sum[k] / volume, stress[9 * s + static_cast<std::size_t>(k)], 1e-11 * scale) << "component " << k;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 5);  // every frame but the first (the shear start has no sample)
}

TEST_F(Contacts, FramesAreOnTheSnapshotsStepsAndClock) {
  const auto particles = read_group(run_h5(), "/particles");
  const auto step = as<std::int64_t>(particles.at("/particles/all/position/step"));
  const auto time = as<double>(particles.at("/particles/all/position/time"));
  ASSERT_EQ(step.size(), 6u);
  for (std::int64_t f = 0; f < 6; ++f) {
    const ContactFrameRead frame = read_contact_frame(run_h5(), f);
    EXPECT_EQ(frame.step, step[static_cast<std::size_t>(f)]);
    EXPECT_EQ(frame.time, time[static_cast<std::size_t>(f)]);
  }
}

TEST_F(Contacts, ExportWritesThemAsADumpLocalFile) {
  io::ExportCommand c;
  c.run_dir = dir_->string();
  c.contacts = true;
  c.frames = "-2:";
  const io::ExportSummary s = io::export_run(c);
  EXPECT_EQ(s.out, (*dir_ / "contacts.dump").string());
  EXPECT_EQ(s.frames, 2u);
  std::ifstream in(s.out);
  std::stringstream text;
  text << in.rdbuf();
  // Frame 4 as written by append_dump_local_frame: its entries read back to the stored values.
  const ContactFrameRead frame = read_contact_frame(run_h5(), 4);
  std::istringstream lines(text.str());
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "ITEM: TIME");
  std::getline(lines, line);
  EXPECT_EQ(std::stod(line), frame.time);
  std::getline(lines, line);
  EXPECT_EQ(line, "ITEM: TIMESTEP");
  std::getline(lines, line);
  EXPECT_EQ(std::stoll(line), frame.step);
  std::getline(lines, line);
  EXPECT_EQ(line, "ITEM: NUMBER OF ENTRIES");
  std::getline(lines, line);
  ASSERT_EQ(std::stoull(line), frame.contacts.size());
  for (int k = 0; k < 4; ++k) std::getline(lines, line);  // box
  std::getline(lines, line);
  EXPECT_EQ(line, "ITEM: ENTRIES index id1 id2 fnx fny fnz ftx fty ftz bx by bz overlap");
  for (std::size_t k = 0; k < frame.contacts.size(); ++k) {
    std::getline(lines, line);
    std::istringstream fields(line);
    long long index = 0, id1 = 0, id2 = 0;
    double v[10];
    fields >> index >> id1 >> id2;
    for (double& x : v) fields >> x;
    ASSERT_FALSE(fields.fail()) << line;
    EXPECT_EQ(index, static_cast<long long>(k) + 1);
    EXPECT_EQ(id1, frame.contacts.id_first[k] + 1);
    EXPECT_EQ(id2, frame.contacts.id_second[k] + 1);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(v[a], frame.contacts.force_normal[3 * k + static_cast<std::size_t>(a)]);
      EXPECT_EQ(v[3 + a], frame.contacts.force_tangential[3 * k + static_cast<std::size_t>(a)]);
      EXPECT_EQ(v[6 + a], frame.contacts.branch[3 * k + static_cast<std::size_t>(a)]);
    }
    EXPECT_EQ(v[9], frame.contacts.overlap[k]);
  }
  io::ExportCommand bad = c;
  bad.format = "extxyz";
  EXPECT_THROW(io::export_run(bad), ConfigError);
}

// A frame of n contacts (ids k, k + 1; every number k + 1) for the writer's own tests.
ContactFrame synthetic_frame(int n) {
  ContactFrame f;
  for (int k = 0; k < n; ++k) {
    f.id_first.push_back(k);
    f.id_second.push_back(k + 1);
    for (int a = 0; a < 3; ++a) {
      f.force_normal.push_back(k + 1.0);
      f.force_tangential.push_back(k + 1.0);
      f.branch.push_back(k + 1.0);
    }
    f.overlap.push_back(k + 1.0);
  }
  return f;
}

// Frames of `counts` contacts in a new file `path`; the writer continues after `keep` of
// them (a resume from a checkpoint of `keep` frames) when `keep` >= 0, with the frames of
// `after` counts.
void write_frames(const std::string& path, const std::vector<int>& counts, int keep, const std::vector<int>& after) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5Gclose(H5Gcreate2(file, "/particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  H5Gclose(H5Gcreate2(file, "/particles/all", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  std::int64_t step = 0;
  {
    ContactSnapshotWriter w(file);
    for (const int n : counts) {
      step += 10;
      w.append(step, static_cast<double>(step), synthetic_frame(n));
    }
    w.close();
  }
  if (keep >= 0) {
    ContactSnapshotWriter w(file, keep);
    step = 10 * keep;
    for (const int n : after) {
      step += 10;
      w.append(step, static_cast<double>(step), synthetic_frame(n));
    }
    w.close();
  }
  H5Fclose(file);
}

// The frames dropped by a resume may have been the widest: the resumed file still ends with
// the extents and bytes of the uninterrupted one, and the rows past each count hold the fill.
TEST(ContactSnapshotWriter, AResumeDropsTheWidthOfTheFramesItDrops) {
  const fs::path dir = fs::temp_directory_path() / ("tremor_test_contact_writer_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string resumed = (dir / "resumed.h5").string(), straight = (dir / "straight.h5").string();
  write_frames(resumed, {3, 7, 9}, 1, {2, 4});
  write_frames(straight, {3, 2, 4}, -1, {});
  for (const char* group : {"/connectivity", "/contacts"}) testing::expect_same_datasets(straight, resumed, group);
  const auto pairs = read_group(resumed, "/connectivity").at("/connectivity/contacts/value");
  EXPECT_EQ(pairs.dims, (std::vector<hsize_t>{3, 4, 2}));
  const auto ids = as<std::int32_t>(pairs);
  // Frame 1 (2 contacts) past its count: the fill, not the 7 contacts written before the resume.
  for (std::size_t c = 2; c < 4; ++c) EXPECT_EQ(ids[(1 * 4 + c) * 2], -1) << "contact " << c;
  const ContactFrameRead frame = read_contact_frame(resumed, 1);
  EXPECT_EQ(frame.step, 20);
  EXPECT_EQ(frame.contacts.size(), 2u);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(ContactsConfig, MustComeWithTheSnapshots) {
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  try {
    load_config(scene, {"output.contacts_every=300", "output.snapshot_every=200"});
    ADD_FAILURE() << "contacts_every not a multiple of snapshot_every was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("output.contacts_every = 300: must be a multiple of output.snapshot_every = 200"),
        std::string::npos)
        << e.what();
  }
  EXPECT_THROW(load_config(scene, {"output.contacts_every=100"}), ConfigError);  // no snapshots
  EXPECT_NO_THROW(load_config(scene, {"output.contacts_every=400", "output.snapshot_every=200"}));
}

}  // namespace
}  // namespace tremor
