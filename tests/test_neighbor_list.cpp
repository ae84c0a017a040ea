// The Verlet list against an O(N^2) brute-force list, and the contact history across
// forced rebuilds and re-orderings.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

#include "tests/support/brute_force_pairs.hpp"
#include "tests/support/contacts.hpp"
#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::PairKey;

// Random polydisperse grains (overlaps allowed), a few of them wall grains.
std::vector<HostGrain> random_grains(int n, double L, double height, int walls_each, std::uint64_t seed) {
  Random rng(seed);
  std::vector<HostGrain> g;
  for (int type : {bottom_wall_grain, top_wall_grain}) {
    for (int k = 0; k < walls_each; ++k)
      g.push_back(
          testing::grain(rng.uniform(0, L), rng.uniform(0, L), type == bottom_wall_grain ? 0.0 : height, 0.5, type));
  }
  for (int k = 0; k < n; ++k)
    g.push_back(testing::grain(rng.uniform(0, L), rng.uniform(0, L), rng.uniform(0, height), rng.uniform(0.4, 0.6)));
  return g;
}

class NeighborVsBruteForce : public ::testing::TestWithParam<std::tuple<int, double, double>> {};

TEST_P(NeighborVsBruteForce, SamePairs) {
  const auto [n, L, skin] = GetParam();
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const auto grains = random_grains(n, L, 6.0, 10, seed);
    auto params = testing::contact_params(Damping::restitution, 0.5, 0.5, 0.01, L);
    Simulation sim = testing::make_simulation(grains, params, Damping::restitution, true, skin);
    const auto hist = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
    std::set<PairKey> got;
    for (const auto& kv : hist) got.insert(kv.first);
    const auto expected = testing::brute_force_pairs(grains, L, skin);
    EXPECT_EQ(got.size(), static_cast<std::size_t>(sim.neighbors().contacts().pairs));  // no duplicates
    EXPECT_EQ(got, expected) << "n = " << n << " L = " << L << " seed = " << seed;
    EXPECT_FALSE(expected.empty());
  }
}

// L = 4.0 gives fewer than 3 cells per side (single-cell minimum-image path); grains
// outside [0, L) exercise the wrapping.
INSTANTIATE_TEST_SUITE_P(Packings, NeighborVsBruteForce,
                         ::testing::Values(std::make_tuple(300, 8.0, 0.3), std::make_tuple(600, 10.0, 0.1),
                                           std::make_tuple(120, 4.0, 0.3), std::make_tuple(200, 5.0, 0.8),
                                           std::make_tuple(400, 7.3, 0.25)));

TEST(NeighborList, WrapsGrainsOutsideTheCell) {
  auto grains = random_grains(200, 6.0, 5.0, 0, 7);
  for (std::size_t k = 0; k < grains.size(); k += 3) grains[k].position[0] += (k % 2 ? 6.0 : -6.0);
  auto params = testing::contact_params(Damping::restitution, 0.5, 0.5, 0.01, 6.0);
  Simulation sim = testing::make_simulation(grains, params, Damping::restitution, true, 0.3);
  const auto hist = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  std::set<PairKey> got;
  for (const auto& kv : hist) got.insert(kv.first);
  EXPECT_EQ(got, testing::brute_force_pairs(grains, 6.0, 0.3));
  for (const HostGrain& g : download_grains(sim.state())) {
    EXPECT_GE(g.position[0], 0.0);
    EXPECT_LT(g.position[0], 6.0);
  }
}

// A lattice of slightly overlapping grains with random velocities and spins: after a few
// hundred steps many contacts carry tangential history.
Simulation sheared_lattice(int side, double L) {
  Random rng(11);
  std::vector<HostGrain> g;
  const double a = L / side;
  for (int iz = 0; iz < side; ++iz)
    for (int iy = 0; iy < side; ++iy)
      for (int ix = 0; ix < side; ++ix) {
        HostGrain h = testing::grain((ix + 0.5) * a, (iy + 0.5) * a, (iz + 0.5) * a, 0.5 * a * rng.uniform(1.0, 1.06));
        for (int c = 0; c < 3; ++c) {
          h.velocity[c] = rng.uniform(-0.02, 0.02);
          h.omega[c] = rng.uniform(-0.05, 0.05);
        }
        g.push_back(h);
      }
  auto params = testing::contact_params(Damping::restitution, 0.7, 0.5, 0.02, L);
  Simulation sim = testing::make_simulation(g, params, Damping::restitution, true, 0.2);
  sim.advance(300);
  return sim;
}

TEST(ContactHistory, SurvivesForcedRebuildBitForBit) {
  Simulation sim = sheared_lattice(6, 6.0);
  const auto before = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  int nonzero = 0;
  for (const auto& kv : before) nonzero += kv.second[0] != 0 || kv.second[1] != 0 || kv.second[2] != 0;
  ASSERT_GT(nonzero, 50);
  const auto rebuilds = sim.neighbors().rebuilds();
  sim.rebuild_neighbors();
  EXPECT_EQ(sim.neighbors().rebuilds(), rebuilds + 1);
  const auto after = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  for (const auto& kv : before) {
    if (kv.second[0] == 0 && kv.second[1] == 0 && kv.second[2] == 0) continue;
    auto it = after.find(kv.first);
    ASSERT_NE(it, after.end()) << "pair " << kv.first.first << "," << kv.first.second << " lost";
    EXPECT_EQ(it->second, kv.second);  // bit for bit
  }
}

TEST(ContactHistory, SurvivesReorderingBitForBit) {
  Simulation sim = sheared_lattice(6, 6.0);
  const auto before = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  std::vector<int> old_index(static_cast<std::size_t>(sim.state().grains.count));
  std::iota(old_index.begin(), old_index.end(), 0);
  Random rng(3);
  for (std::size_t k = old_index.size() - 1; k > 0; --k)
    std::swap(old_index[k], old_index[static_cast<std::size_t>(rng.next() % (k + 1))]);
  sim.reorder(old_index);
  const auto after = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  int checked = 0;
  for (const auto& kv : before) {
    if (kv.second[0] == 0 && kv.second[1] == 0 && kv.second[2] == 0) continue;
    auto it = after.find(kv.first);
    ASSERT_NE(it, after.end());
    EXPECT_EQ(it->second, kv.second);
    ++checked;
  }
  EXPECT_GT(checked, 50);
  // The grain with id k now sits where the permutation put it.
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.id);
  for (int i = 0; i < sim.state().grains.count; ++i) EXPECT_EQ(id(i), old_index[static_cast<std::size_t>(i)]);
}

// Grain state by permanent id (position, velocity, omega, force, torque: 15 doubles).
std::map<int, std::array<double, 15>> state_by_id(Simulation& sim) {
  const Grains& g = sim.state().grains;
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), g.id);
  const auto x = testing::host_rows(g.position), v = testing::host_rows(g.velocity), w = testing::host_rows(g.omega),
             f = testing::host_rows(g.force), t = testing::host_rows(g.torque);
  std::map<int, std::array<double, 15>> out;
  for (int i = 0; i < g.count; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    out[id(i)] = {x[k].x, x[k].y, x[k].z, v[k].x, v[k].y, v[k].z, w[k].x, w[k].y,
                  w[k].z, f[k].x, f[k].y, f[k].z, t[k].x, t[k].y, t[k].z};
  }
  return out;
}

// sort_spatially permutes memory only: every grain keeps its state and every pair its
// history bit for bit; the order is x-slab major and a function of positions and ids, so a
// second sort changes nothing; and the run goes on as the unsorted one up to rounding.
TEST(SpatialSort, PermutesMemoryOnlyAndIsIdempotent) {
  Simulation sim = sheared_lattice(8, 8.0);
  Simulation ref = sheared_lattice(8, 8.0);
  const auto before = state_by_id(sim);
  const auto hist_before = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  ASSERT_TRUE(sim.sort_spatially());
  EXPECT_EQ(state_by_id(sim), before);  // bit for bit
  const auto hist_after = testing::history_by_id(sim.state().grains, sim.neighbors().contacts());
  int carried = 0;
  for (const auto& kv : hist_before) {
    if (kv.second[0] == 0 && kv.second[1] == 0 && kv.second[2] == 0) continue;
    const auto it = hist_after.find(kv.first);
    ASSERT_NE(it, hist_after.end());
    EXPECT_EQ(it->second, kv.second);
    ++carried;
  }
  EXPECT_GT(carried, 50);
  // x slabs of one cutoff, then y: the x cell never decreases along memory.
  const double h = sim.neighbors().cutoff();
  const int nxy = static_cast<int>(8.0 / h);
  const auto x = testing::host_rows(sim.state().grains.position);
  int previous = 0, changes = 0;
  for (const Vec3& p : x) {
    const int cx = std::min(nxy - 1, static_cast<int>((p.x - 8.0 * std::floor(p.x / 8.0)) * nxy / 8.0));
    EXPECT_GE(cx, previous);
    changes += cx != previous;
    previous = cx;
  }
  EXPECT_EQ(changes, nxy - 1);
  EXPECT_FALSE(sim.sort_spatially());
  // The same physics in another memory order: equal up to rounding after 200 steps.
  sim.advance(200);
  ref.advance(200);
  const auto a = state_by_id(sim), b = state_by_id(ref);
  for (const auto& [id, row] : a)
    for (int c = 0; c < 6; ++c)
      EXPECT_NEAR(row[static_cast<std::size_t>(c)], b.at(id)[static_cast<std::size_t>(c)], 1e-9) << "grain " << id;
}

// The pair kernel stores nothing for a pair that does not touch and did not touch at the
// previous evaluation (ContactList::active); every non-touching pair must still read as
// exact zeros, and an active flag must mean "touching at the last evaluation".
TEST(ContactHistory, NonTouchingPairsHoldZerosAndActiveFlagsMatchContacts) {
  Simulation sim = sheared_lattice(6, 6.0);
  int separated_seen = 0;
  for (int round = 0; round < 6; ++round) {
    const auto pairs = testing::pair_records(sim);
    const ContactList& list = sim.neighbors().contacts();
    auto active = Kokkos::create_mirror_view_and_copy(HostSpace(), list.active);
    int touching = 0;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const auto& r = pairs[p];
      EXPECT_EQ(active(static_cast<int>(p)) != 0, r.touching()) << "pair " << p << " round " << round;
      if (r.touching()) {
        ++touching;
        continue;
      }
      ++separated_seen;
      EXPECT_EQ(norm2(r.force), 0.0);
      EXPECT_EQ(norm2(r.shear), 0.0);
    }
    ASSERT_GT(touching, 20);
    sim.advance(40);
  }
  EXPECT_GT(separated_seen, 100);
  // A history written from outside onto a pair that does not touch is cleared by the next
  // evaluation, as the kernel without the flag did.
  const auto pairs = testing::pair_records(sim);
  auto apart = std::find_if(pairs.begin(), pairs.end(), [](const testing::PairRecord& r) { return !r.touching(); });
  ASSERT_NE(apart, pairs.end());
  ContactHistoryEntry e;
  e.id_a = apart->id_first;
  e.id_b = apart->id_second;
  e.shear[0] = 0.25;
  e.shear[1] = -0.5;
  e.shear[2] = 0.125;
  std::vector<ContactHistoryEntry> entries = sim.contact_history();
  entries.push_back(e);
  EXPECT_EQ(sim.set_contact_history(entries), 0u);
  sim.advance(1);
  for (const auto& r : testing::pair_records(sim))
    if (!r.touching()) {
      EXPECT_EQ(norm2(r.shear), 0.0) << r.id_first << "," << r.id_second;
    }
}

}  // namespace
}  // namespace tremor
