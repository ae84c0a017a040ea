// packing.h5: a frictional, sheared and vibrated cell between two walls is written and read
// back bit for bit; a simulation restored from the file takes the same steps as the one
// that was saved, bit for bit; damaged or foreign files are refused with the path named.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/contacts.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/packing_files.hpp"
#include "tests/support/small_systems.hpp"
#include "tests/support/temp_dir.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using namespace h5;

using tremor::testing::edit_file;
using tremor::testing::small_packing;
using tremor::testing::TempDir;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

::testing::AssertionResult same3(const double* a, const double* b) {
  for (int c = 0; c < 3; ++c)
    if (!same_bits(a[c], b[c]))
      return ::testing::AssertionFailure()
             << "component " << c << ": " << a[c] << " vs " << b[c] << " (difference " << a[c] - b[c] << ")";
  return ::testing::AssertionSuccess();
}

constexpr double kL = 6.0;
constexpr int kSide = 6;    // wall grains per side and free grains per layer side
constexpr int kLayers = 4;  // layers of free grains

SystemParams cell_params() {
  SystemParams p = testing::contact_params(Damping::restitution, 0.7, 0.5, 0.02, kL);
  p.pressure = 0.02;
  p.wall_speed = 0.05;
  p.amplitude = 0.05;
  p.omega_vib = 2.0 * pi * 0.02;
  p.top_mass = 20.0;
  return p;
}

Simulation cell_simulation(const HostScene& scene) {
  return Simulation(to_state(scene), Damping::restitution, true, 0.2, KernelChoice::specialised, default_near_skin,
                    testing::kernels());
}

// Two jittered walls and a lattice of slightly overlapping free grains with random
// velocities and spins, under load, sheared and vibrated for a few hundred steps: many
// contacts (grain-grain and grain-wall) carry tangential history and the top wall moves.
Simulation sheared_cell() {
  Random rng(5);
  const double a = kL / kSide;
  std::vector<HostGrain> g;
  const double top = (kLayers + 1) * a;
  for (int type : {bottom_wall_grain, top_wall_grain})
    for (int iy = 0; iy < kSide; ++iy)
      for (int ix = 0; ix < kSide; ++ix)
        g.push_back(testing::grain((ix + 0.5) * a + rng.uniform(-0.1, 0.1), (iy + 0.5) * a + rng.uniform(-0.1, 0.1),
                                   type == bottom_wall_grain ? 0.0 : top, 0.5, type));
  for (int iz = 0; iz < kLayers; ++iz)
    for (int iy = 0; iy < kSide; ++iy)
      for (int ix = 0; ix < kSide; ++ix) {
        HostGrain h = testing::grain((ix + 0.5) * a, (iy + 0.5) * a, (iz + 1) * a, 0.5 * a * rng.uniform(1.0, 1.06));
        for (int c = 0; c < 3; ++c) {
          h.velocity[c] = rng.uniform(-0.02, 0.02);
          h.omega[c] = rng.uniform(-0.05, 0.05);
        }
        g.push_back(h);
      }
  HostScene scene;
  scene.grains = g;
  scene.params = cell_params();
  scene.walls.z_bottom_mean = scene.walls.z_bottom = 0.0;
  scene.walls.z_top = top;
  scene.walls.vx_top = scene.params.wall_speed;
  Simulation sim = cell_simulation(scene);
  sim.initialize();
  sim.advance(300);
  return sim;
}

// The state a restored simulation starts from (what a run does for prepare.mode = "file").
Simulation restore(const PackingData& packing, const SystemParams& params, bool with_history = true) {
  Simulation sim = cell_simulation(packing_scene(packing, params));
  sim.initialize();
  if (with_history) {
    EXPECT_EQ(sim.set_contact_history(scene_contact_history(packing)), 0u);
  }
  restore_packing_forces(sim.state(), packing);
  return sim;
}

// Grains, forces and torques indexed by permanent id.
struct ById {
  std::vector<HostGrain> grains;
  std::vector<std::array<double, 3>> force, torque;
};
ById by_id(const Simulation& sim) {
  const Grains& g = sim.state().grains;
  const std::vector<HostGrain> grains = download_grains(sim.state());
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), g.id);
  auto f = Kokkos::create_mirror_view_and_copy(HostSpace(), g.force);
  auto t = Kokkos::create_mirror_view_and_copy(HostSpace(), g.torque);
  ById out;
  out.grains.resize(grains.size());
  out.force.resize(grains.size());
  out.torque.resize(grains.size());
  for (int i = 0; i < g.count; ++i) {
    const auto k = static_cast<std::size_t>(id(i));
    out.grains.at(k) = grains[static_cast<std::size_t>(i)];
    out.force[k] = {f(i, 0), f(i, 1), f(i, 2)};
    out.torque[k] = {t(i, 0), t(i, 1), t(i, 2)};
  }
  return out;
}

std::map<testing::PairKey, std::array<double, 3>> history_map(const std::vector<ContactHistoryEntry>& entries) {
  std::map<testing::PairKey, std::array<double, 3>> out;
  for (const ContactHistoryEntry& e : entries) out[{e.id_a, e.id_b}] = {e.shear[0], e.shear[1], e.shear[2]};
  return out;
}

void expect_same_walls(const WallState& a, const WallState& b) {
  const double sa[] = {a.time, a.z_bottom_mean, a.z_bottom, a.vz_bottom, a.z_top, a.vz_top, a.vx_top, a.strain};
  const double sb[] = {b.time, b.z_bottom_mean, b.z_bottom, b.vz_bottom, b.z_top, b.vz_top, b.vx_top, b.strain};
  for (std::size_t k = 0; k < std::size(sa); ++k) EXPECT_TRUE(same_bits(sa[k], sb[k])) << "wall field " << k;
  EXPECT_TRUE(same3(a.force_top, b.force_top));
  EXPECT_TRUE(same3(a.force_bottom, b.force_bottom));
}

// Every grain (by id), every wall field and every non-zero history identical, bit for bit.
void expect_same_state(Simulation& a, Simulation& b) {
  const ById ga = by_id(a), gb = by_id(b);
  ASSERT_EQ(ga.grains.size(), gb.grains.size());
  for (std::size_t k = 0; k < ga.grains.size(); ++k) {
    SCOPED_TRACE("grain id " + std::to_string(k));
    EXPECT_TRUE(same3(ga.grains[k].position, gb.grains[k].position));
    EXPECT_TRUE(same3(ga.grains[k].velocity, gb.grains[k].velocity));
    EXPECT_TRUE(same3(ga.grains[k].omega, gb.grains[k].omega));
    EXPECT_TRUE(same3(ga.force[k].data(), gb.force[k].data()));
    EXPECT_TRUE(same3(ga.torque[k].data(), gb.torque[k].data()));
  }
  expect_same_walls(a.walls(), b.walls());
  EXPECT_EQ(history_map(a.contact_history()), history_map(b.contact_history()));  // == on doubles
  for (const auto& [key, h] : history_map(a.contact_history())) {
    const auto hb = history_map(b.contact_history()).at(key);
    EXPECT_TRUE(same3(h.data(), hb.data())) << "pair " << key.first << "," << key.second;
  }
}

int nonzero_histories(const std::vector<ContactHistoryEntry>& entries) {
  int n = 0;
  for (const ContactHistoryEntry& e : entries) n += e.shear[0] != 0 || e.shear[1] != 0 || e.shear[2] != 0;
  return n;
}

TEST(PackingFile, RoundTripBitForBit) {
  Simulation sim = sheared_cell();
  const std::vector<ContactHistoryEntry> history = sim.contact_history();
  ASSERT_GT(nonzero_histories(history), 100);
  const PackingData written = packing_from_state(sim.state(), history, 1.0);
  TempDir dir("tremor_test_packing_file");
  const std::string path = dir.file("packing.h5");
  write_packing(path, written);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const PackingData read = read_packing(path);

  EXPECT_TRUE(same_bits(read.L, kL));
  EXPECT_TRUE(same_bits(read.density, 1.0));
  EXPECT_TRUE(same_bits(read.top_mass, cell_params().top_mass));
  EXPECT_FALSE(read.tremor_version.empty());
  ASSERT_EQ(read.grains.size(), static_cast<std::size_t>(2 * kSide * kSide + kLayers * kSide * kSide));
  ASSERT_EQ(read.ids, written.ids);
  for (std::size_t k = 0; k < read.ids.size(); ++k) EXPECT_EQ(read.ids[k], static_cast<int>(k));  // sorted by id
  const ById live = by_id(sim);
  for (std::size_t k = 0; k < read.grains.size(); ++k) {
    SCOPED_TRACE("grain " + std::to_string(k));
    const HostGrain &r = read.grains[k], &g = live.grains[k];
    EXPECT_EQ(r.type, g.type);
    EXPECT_TRUE(same_bits(r.radius, g.radius));
    EXPECT_TRUE(same_bits(r.mass, g.mass));
    EXPECT_TRUE(same3(r.position, g.position));
    EXPECT_TRUE(same3(r.velocity, g.velocity));
    EXPECT_TRUE(same3(r.omega, g.omega));
    EXPECT_TRUE(same3(read.force[k].data(), live.force[k].data()));
    EXPECT_TRUE(same3(read.torque[k].data(), live.torque[k].data()));
  }
  const WallState walls = sim.walls();
  EXPECT_NE(walls.vz_top, 0.0);
  EXPECT_NE(walls.force_top[0], 0.0);
  expect_same_walls(read.walls, walls);

  // The history: every non-zero pair of the live list, by id, lower id first, sorted.
  const auto live_history = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  std::size_t live_nonzero = 0;
  for (const auto& kv : live_history) live_nonzero += kv.second != std::array<double, 3>{0, 0, 0};
  EXPECT_EQ(read.contacts.size(), live_nonzero);
  bool wall_pair = false;
  for (std::size_t c = 0; c < read.contacts.size(); ++c) {
    const ContactHistoryEntry& e = read.contacts[c];
    ASSERT_LT(e.id_a, e.id_b);
    if (c > 0) {
      EXPECT_LT(std::make_pair(read.contacts[c - 1].id_a, read.contacts[c - 1].id_b), std::make_pair(e.id_a, e.id_b));
    }
    EXPECT_TRUE(same3(e.shear, live_history.at({e.id_a, e.id_b}).data()));
    wall_pair = wall_pair || read.grains[static_cast<std::size_t>(e.id_a)].type != free_grain;
  }
  EXPECT_TRUE(wall_pair);  // grain-wall history is saved too

  // Writing again replaces the file.
  write_packing(path, read);
  EXPECT_EQ(read_packing(path).contacts.size(), read.contacts.size());
}

TEST(PackingFile, RestoredSimulationTakesTheSameStepsBitForBit) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  Simulation original = sheared_cell();
  // As the engine does before writing: the restored simulation builds its list from the
  // saved positions, so the original's list is rebuilt there too (same pairs, same order).
  original.rebuild_neighbors();
  TempDir dir("tremor_test_packing_file");
  const std::string path = dir.file("packing.h5");
  write_packing(path, packing_from_state(original.state(), original.contact_history(), 1.0));
  const PackingData packing = read_packing(path);

  Simulation restored = restore(packing, original.params());
  {
    SCOPED_TRACE("right after restoring");
    expect_same_state(original, restored);
  }
  Simulation no_history = restore(packing, original.params(), false);

  const auto rebuilds = original.neighbors().rebuilds();
  constexpr std::int64_t steps = 400;
  original.advance(steps);
  restored.advance(steps);
  no_history.advance(steps);
  EXPECT_GT(original.neighbors().rebuilds(), rebuilds);  // the lists were rebuilt on the way
  {
    SCOPED_TRACE("after the same steps");
    expect_same_state(original, restored);
  }
  EXPECT_GT(nonzero_histories(restored.contact_history()), 100);

  // Control: without the history the trajectory is not the same, so the test can see it.
  const ById a = by_id(original), c = by_id(no_history);
  int differ = 0;
  for (std::size_t k = 0; k < a.grains.size(); ++k) differ += !same3(a.grains[k].velocity, c.grains[k].velocity);
  EXPECT_GT(differ, 0);
}

TEST(PackingFile, ReorderedGrainsAreWrittenById) {
  Simulation sim = sheared_cell();
  const auto before = history_map(sim.contact_history());
  const int n = sim.state().grains.count;
  const SystemParams p = sim.params();
  // Shuffle within each type block (types must stay in their blocks).
  std::vector<int> old_index(static_cast<std::size_t>(n));
  std::iota(old_index.begin(), old_index.end(), 0);
  Random rng(9);
  auto shuffle = [&](int b, int e) {
    for (int k = e - 1; k > b; --k)
      std::swap(old_index[static_cast<std::size_t>(k)],
                old_index[static_cast<std::size_t>(
                    b + static_cast<int>(rng.next() % static_cast<std::uint64_t>(k - b + 1)))]);
  };
  shuffle(p.bottom_begin, p.bottom_end);
  shuffle(p.top_begin, p.top_end);
  shuffle(p.free_begin, p.free_end);
  sim.reorder(old_index);
  const PackingData packing = packing_from_state(sim.state(), sim.contact_history(), 1.0);
  const ById live = by_id(sim);
  for (int k = 0; k < n; ++k) {
    ASSERT_EQ(packing.ids[static_cast<std::size_t>(k)], k);
    EXPECT_TRUE(
        same3(packing.grains[static_cast<std::size_t>(k)].position, live.grains[static_cast<std::size_t>(k)].position));
  }
  TempDir dir("tremor_test_packing_file");
  write_packing(dir.file("p.h5"), packing);
  Simulation restored = restore(read_packing(dir.file("p.h5")), p);
  EXPECT_EQ(history_map(restored.contact_history()), before);
}

TEST(PackingFile, SetContactHistoryReportsPairsNotInTheList) {
  Simulation sim = sheared_cell();
  std::vector<ContactHistoryEntry> entries = sim.contact_history();
  ASSERT_FALSE(entries.empty());
  ContactHistoryEntry far;  // two bottom-wall grains: never a pair of the list
  far.id_a = 0;
  far.id_b = 1;
  far.shear[0] = 1e-3;
  entries.push_back(far);
  // Reversed order (b, a) stands for the opposite history.
  ContactHistoryEntry& first = entries.front();
  std::swap(first.id_a, first.id_b);
  for (double& h : first.shear) h = -h;
  const auto expected = history_map(sim.contact_history());
  EXPECT_EQ(sim.set_contact_history(entries), 1u);
  EXPECT_EQ(history_map(sim.contact_history()), expected);
  EXPECT_EQ(sim.set_contact_history({}), 0u);
  EXPECT_TRUE(sim.contact_history().empty());
  entries.push_back(entries[1]);
  EXPECT_THROW(sim.set_contact_history(entries), std::invalid_argument);
}

// ---- refusals ---------------------------------------------------------------------------

// Reads dataset `name`, lets `change` edit the values, writes them back (same shape).
template <class T>
void change_dataset(const std::string& path, const char* name, const std::function<void(std::vector<T>&)>& change) {
  edit_file(path, [&](hid_t file) {
    auto dataset = h5_take<H5Dataset>(H5Dopen2(file, name, H5P_DEFAULT), "H5Dopen2", name);
    auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", name);
    std::vector<T> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())));
    h5_check(H5Dread(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dread",
             name);
    change(values);
    h5_check(H5Dwrite(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite",
             name);
  });
}

void replace_attribute(hid_t owner, const char* name, const std::function<void()>& write) {
  h5_check(H5Adelete(owner, name), "H5Adelete", name);
  write();
}

class PackingFileRefusal : public ::testing::Test {
 protected:
  void SetUp() override { write_packing(path_, small_packing()); }
  void expect_refused(const std::string& problem) const { expect_refused(path_, problem); }
  static void expect_refused(const std::string& path, const std::string& problem) {
    try {
      read_packing(path);
      ADD_FAILURE() << "read_packing accepted " << path << " (expected: " << problem << ")";
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << message;
      EXPECT_NE(message.find(problem), std::string::npos) << "expected \"" << problem << "\" in: " << message;
    }
  }
  TempDir dir_;
  std::string path_ = dir_.file("packing.h5");
};

TEST_F(PackingFileRefusal, TheValidFileIsRead) {
  const PackingData p = read_packing(path_);
  EXPECT_EQ(p.ids, small_packing().ids);
  EXPECT_EQ(p.contacts.size(), 2u);
}

TEST_F(PackingFileRefusal, TruncatedFile) {
  const auto size = fs::file_size(path_);
  fs::resize_file(path_, size / 2);
  expect_refused("truncated");
  fs::resize_file(path_, 100);
  expect_refused("truncated");
  fs::resize_file(path_, 0);
  expect_refused("not an HDF5 file");
}

TEST_F(PackingFileRefusal, TextFile) {
  std::ofstream(path_, std::ios::trunc) << "L = 4.0\nthis is not a packing\n";
  expect_refused("not an HDF5 file");
}

TEST_F(PackingFileRefusal, MissingFile) { expect_refused(dir_.file("nothing.h5"), "no such file"); }

TEST_F(PackingFileRefusal, MissingDataset) {
  edit_file(path_, [](hid_t f) { h5_check(H5Ldelete(f, "/grains/velocity", H5P_DEFAULT), "H5Ldelete", "velocity"); });
  expect_refused("missing dataset /grains/velocity");
}

TEST_F(PackingFileRefusal, MissingGroup) {
  edit_file(path_, [](hid_t f) { h5_check(H5Ldelete(f, "/contacts", H5P_DEFAULT), "H5Ldelete", "contacts"); });
  expect_refused("missing group /contacts");
}

TEST_F(PackingFileRefusal, MissingWallAttribute) {
  edit_file(path_, [](hid_t f) {
    auto walls = h5_take<H5Group>(H5Gopen2(f, "/walls", H5P_DEFAULT), "H5Gopen2", "/walls");
    h5_check(H5Adelete(walls.get(), "vz_top"), "H5Adelete", "vz_top");
  });
  expect_refused("missing attribute 'vz_top' of /walls");
}

TEST_F(PackingFileRefusal, WrongFormatAttribute) {
  edit_file(path_, [](hid_t f) {
    replace_attribute(f, "format", [f] { write_string_attribute(f, "format", "tremor-run", "/"); });
  });
  expect_refused("format attribute is \"tremor-run\"");
}

TEST_F(PackingFileRefusal, MissingFormatAttribute) {
  edit_file(path_, [](hid_t f) { h5_check(H5Adelete(f, "format"), "H5Adelete", "format"); });
  expect_refused("missing attribute 'format'");
}

TEST_F(PackingFileRefusal, WrongFormatVersion) {
  edit_file(path_, [](hid_t f) {
    replace_attribute(f, "format_version", [f] { write_int_attribute(f, "format_version", 3, "/"); });
  });
  expect_refused("format_version 3 is not supported");
}

TEST_F(PackingFileRefusal, PositionRowsDifferFromIdRows) {
  edit_file(path_, [](hid_t f) {
    h5_check(H5Ldelete(f, "/grains/position", H5P_DEFAULT), "H5Ldelete", "position");
    const hsize_t dims[2] = {6, 3};
    auto space = h5_take<H5Dataspace>(H5Screate_simple(2, dims, nullptr), "H5Screate_simple", "position");
    auto d = h5_take<H5Dataset>(
        H5Dcreate2(f, "/grains/position", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        "H5Dcreate2", "position");
  });
  expect_refused("inconsistent shapes: /grains/position has 6 rows, /grains/id has 7");
}

TEST_F(PackingFileRefusal, PositionWithTwoColumns) {
  edit_file(path_, [](hid_t f) {
    h5_check(H5Ldelete(f, "/grains/position", H5P_DEFAULT), "H5Ldelete", "position");
    const hsize_t dims[2] = {7, 2};
    auto space = h5_take<H5Dataspace>(H5Screate_simple(2, dims, nullptr), "H5Screate_simple", "position");
    auto d = h5_take<H5Dataset>(
        H5Dcreate2(f, "/grains/position", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        "H5Dcreate2", "position");
  });
  expect_refused("/grains/position has shape [7][2], expected [n][3]");
}

TEST_F(PackingFileRefusal, ShearRowsDifferFromPairRows) {
  edit_file(path_, [](hid_t f) {
    h5_check(H5Ldelete(f, "/contacts/shear", H5P_DEFAULT), "H5Ldelete", "shear");
    const hsize_t dims[2] = {3, 3};
    auto space = h5_take<H5Dataspace>(H5Screate_simple(2, dims, nullptr), "H5Screate_simple", "shear");
    auto d = h5_take<H5Dataset>(
        H5Dcreate2(f, "/contacts/shear", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        "H5Dcreate2", "shear");
  });
  expect_refused("inconsistent shapes: /contacts/shear has 3 rows, /contacts/pair has 2");
}

TEST_F(PackingFileRefusal, NonFiniteValue) {
  change_dataset<double>(path_, "/grains/velocity", [](std::vector<double>& v) { v[3 * 5 + 1] = std::nan(""); });
  expect_refused("grain 5 (id 15): non-finite velocity");
}

TEST_F(PackingFileRefusal, NegativeRadius) {
  change_dataset<double>(path_, "/grains/radius", [](std::vector<double>& v) { v[4] = -0.5; });
  expect_refused("grain 4 (id 14): radius -0.5 is not positive");
}

TEST_F(PackingFileRefusal, GrainTypesOutOfOrder) {
  change_dataset<std::int32_t>(path_, "/grains/type", [](std::vector<std::int32_t>& t) { std::swap(t[1], t[2]); });
  expect_refused("grain types must be ordered bottom wall (0), top wall (1), free (2)");
}

TEST_F(PackingFileRefusal, DuplicateIds) {
  change_dataset<std::int32_t>(path_, "/grains/id", [](std::vector<std::int32_t>& id) { id[6] = id[3]; });
  expect_refused("duplicate grain id 13");
}

TEST_F(PackingFileRefusal, ContactNamesUnknownGrain) {
  change_dataset<std::int32_t>(path_, "/contacts/pair", [](std::vector<std::int32_t>& p) { p[3] = 99; });
  expect_refused("contact 1: pair (14, 99) names grain id 99, which is not in /grains/id");
}

TEST_F(PackingFileRefusal, ContactWithTheHigherIdFirst) {
  change_dataset<std::int32_t>(path_, "/contacts/pair", [](std::vector<std::int32_t>& p) { std::swap(p[0], p[1]); });
  expect_refused("contact 0: pair (14, 10) must have the lower id first");
}

TEST_F(PackingFileRefusal, FloatIds) {
  edit_file(path_, [](hid_t f) {
    h5_check(H5Ldelete(f, "/grains/id", H5P_DEFAULT), "H5Ldelete", "id");
    const hsize_t dims[1] = {7};
    auto space = h5_take<H5Dataspace>(H5Screate_simple(1, dims, nullptr), "H5Screate_simple", "id");
    auto d = h5_take<H5Dataset>(
        H5Dcreate2(f, "/grains/id", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Dcreate2",
        "id");
  });
  expect_refused("/grains/id is not an integer dataset");
}

TEST(PackingFileWrite, RefusesInconsistentDataAndLeavesNoFile) {
  TempDir dir("tremor_test_packing_file");
  const std::string path = dir.file("bad.h5");
  PackingData p = small_packing();
  p.grains[2].radius = 0;
  try {
    write_packing(path, p);
    ADD_FAILURE() << "write_packing accepted a zero radius";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write packing file '" + path + "'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  p = small_packing();
  p.ids.pop_back();
  EXPECT_THROW(write_packing(path, p), std::runtime_error);
  EXPECT_THROW(write_packing(dir.file("no/such/dir/p.h5"), small_packing()), std::runtime_error);
}

}  // namespace
}  // namespace tremor
