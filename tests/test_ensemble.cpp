// Batched ensembles (src/engine/ensemble.hpp): K systems in one State, advanced by the same
// kernel launches, against the same systems advanced alone by Simulation; and the
// neighbour list of an ensemble against brute force (no pair between systems, ever).
// The host batch (src/engine/simulation_batch.hpp): K Simulations stepped in the work items
// of one launch with inline launches, against the same systems alone; ctest runs these
// also with 2 threads (tests/CMakeLists.txt), so that two systems really step at once.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <set>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "kernels/launch.hpp"
#include "src/engine/ensemble.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/simulation_batch.hpp"
#include "tests/support/brute_force_pairs.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

// Bitwise equality (so that a NaN equals itself and -0.0 differs from 0.0 only where
// `zero_sign_matters`).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_value(double a, double b) { return same_bits(a, b) || a == b; }

// A dense random packing between two walls (L = 6, 7 layers of 36 grains, 72 wall grains)
// with random velocities and spins (testing::wall_packing_grains); `seed` sets
// the jitter, radii and velocities.
HostScene wall_scene(std::uint64_t seed, const SystemParams& params) {
  Random rng(seed);
  HostScene scene;
  scene.params = params;
  scene.grains = testing::wall_packing_grains(rng);
  scene.walls.z_bottom_mean = scene.walls.z_bottom = -0.5;
  scene.walls.z_top = 7.3;
  scene.walls.vx_top = params.wall_speed;
  return scene;
}

SystemParams base_params(double e, double mu, double dt) {
  SystemParams p = testing::contact_params(Damping::restitution, e, mu, dt, 6.0);
  p.pressure = 1e-2;
  p.gravity[2] = -0.02;
  return p;
}

// Three systems that differ in everything the brief lists: a vibrated one (A, omega_vib),
// one with another wall speed, one frictionless with another e_n and dt; all other seeds.
std::vector<HostScene> three_scenes() {
  SystemParams vibrated = base_params(0.5, 0.5, 0.02);
  vibrated.wall_speed = 0.01;
  vibrated.amplitude = 0.08;
  vibrated.omega_vib = 0.6;
  SystemParams fast = base_params(0.5, 0.5, 0.02);
  fast.wall_speed = 0.05;
  SystemParams frictionless = base_params(0.8, 0.0, 0.015);
  frictionless.wall_speed = 0.02;
  frictionless.top_mass = 2.0;
  return {wall_scene(3, vibrated), wall_scene(4, fast), wall_scene(5, frictionless)};
}

Simulation alone(const HostScene& scene, double skin) {
  Simulation sim(to_state(scene), Damping::restitution, scene.params.contact.friction > 0, skin,
                 KernelChoice::specialised, default_near_skin, testing::kernels());
  sim.initialize();
  return sim;
}

void expect_same_grains(const std::vector<HostGrain>& batched, const std::vector<HostGrain>& single, int system,
                        std::int64_t step) {
  ASSERT_EQ(batched.size(), single.size());
  int mismatches = 0;
  for (std::size_t i = 0; i < single.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      const bool same = same_value(batched[i].position[a], single[i].position[a]) &&
                        same_value(batched[i].velocity[a], single[i].velocity[a]) &&
                        same_value(batched[i].omega[a], single[i].omega[a]);
      if (!same && ++mismatches <= 3)
        ADD_FAILURE() << "system " << system << " step " << step << " grain " << i << " axis " << a << ": x "
                      << batched[i].position[a] << " vs " << single[i].position[a] << ", v " << batched[i].velocity[a]
                      << " vs " << single[i].velocity[a];
    }
  EXPECT_EQ(mismatches, 0) << "system " << system << " step " << step;
}

void expect_same_walls(const WallState& a, const WallState& b, int system) {
  EXPECT_TRUE(same_value(a.time, b.time)) << system;
  EXPECT_TRUE(same_value(a.z_bottom, b.z_bottom)) << system;
  EXPECT_TRUE(same_value(a.vz_bottom, b.vz_bottom)) << system;
  EXPECT_TRUE(same_value(a.z_top, b.z_top)) << system;
  EXPECT_TRUE(same_value(a.vz_top, b.vz_top)) << system;
  EXPECT_TRUE(same_value(a.vx_top, b.vx_top)) << system;
  EXPECT_TRUE(same_value(a.strain, b.strain)) << system;
  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(same_value(a.force_top[c], b.force_top[c])) << system << " F_top " << c;
    EXPECT_TRUE(same_value(a.force_bottom[c], b.force_bottom[c])) << system << " F_bottom " << c;
  }
}

TEST(Ensemble, ThreeSystemsMatchTheirLoneRunsBitForBit) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const double skin = 0.3;
  const std::vector<HostScene> scenes = three_scenes();
  Ensemble ens(scenes, Damping::restitution, skin, default_near_skin, testing::kernels());
  ens.initialize();
  EXPECT_TRUE(ens.frictional());  // one frictionless system among frictional ones
  std::vector<Simulation> singles;
  for (const HostScene& s : scenes) singles.push_back(alone(s, skin));
  const std::int64_t block = 1000, blocks = 4;
  for (std::int64_t b = 1; b <= blocks; ++b) {
    ens.advance(block);
    for (int s = 0; s < 3; ++s) {
      Simulation& single = singles[static_cast<std::size_t>(s)];
      single.advance(block);
      expect_same_grains(ens.grains(s), download_grains(single.state()), s, b * block);
      expect_same_walls(ens.walls(s), single.walls(), s);
      EXPECT_EQ(ens.neighbors().rebuilds_of(s), single.neighbors().rebuilds()) << "system " << s;
      EXPECT_TRUE(same_value(ens.mu_wall(s), single.thermo().mu_wall)) << "system " << s;
    }
  }
  // The comparison means something only if every system rebuilt several times, and not all
  // at the same steps (the ensemble rebuilt more often than any one system).
  std::int64_t most = 0;
  for (int s = 0; s < 3; ++s) {
    EXPECT_GE(ens.neighbors().rebuilds_of(s), 5) << "system " << s;
    most = std::max(most, ens.neighbors().rebuilds_of(s));
  }
  EXPECT_GT(ens.neighbors().rebuilds(), most);
  // The drive acted: the vibrated bottom wall moved, the top walls slid at their speeds.
  EXPECT_NE(ens.walls(0).z_bottom, -0.5);
  for (int s = 0; s < 3; ++s)
    EXPECT_DOUBLE_EQ(ens.walls(s).vx_top, scenes[static_cast<std::size_t>(s)].params.wall_speed);
  // Per-system diagnostics agree with the lone Simulation's (contacts exactly).
  for (int s = 0; s < 3; ++s) {
    const ThermoRecord a = ens.thermo(s), b = singles[static_cast<std::size_t>(s)].thermo();
    EXPECT_EQ(a.contacts, b.contacts) << s;
    EXPECT_GT(a.contacts, 0) << s;
    EXPECT_DOUBLE_EQ(a.max_overlap, b.max_overlap) << s;
    EXPECT_NEAR(a.ke_translational, b.ke_translational, 1e-12 * b.ke_translational) << s;
    EXPECT_EQ(a.rebuilds, b.rebuilds) << s;
  }
}

// A tall system (14 layers) is cut along z by the pair kernel's row schedule, alone and in
// an ensemble beside a squat one (cut along x): each keeps its lone summation order, so
// both still match their lone runs bit for bit.
TEST(Ensemble, TallSystemKeepsItsLoneRowScheduleBitForBit) {
  const double skin = 0.3;
  SystemParams p = base_params(0.5, 0.5, 0.02);
  p.wall_speed = 0.02;
  Random rng(8);
  HostScene tall;
  tall.params = p;
  tall.grains = testing::wall_packing_grains(rng, 6, 14);
  tall.walls.z_bottom_mean = tall.walls.z_bottom = -0.5;
  tall.walls.z_top = 7.3 + 7 * 0.97;
  tall.walls.vx_top = p.wall_speed;
  const std::vector<HostScene> scenes = {wall_scene(6, p), tall};
  Ensemble ens(scenes, Damping::restitution, skin, default_near_skin, testing::kernels());
  ens.initialize();
  std::vector<Simulation> singles;
  for (const HostScene& s : scenes) singles.push_back(alone(s, skin));
  // Alone, the squat system has 3 x slabs and the tall one more z slabs than that.
  EXPECT_EQ(singles[0].neighbors().schedule().slabs_of_system, std::vector<int>{3});
  ASSERT_EQ(singles[1].neighbors().schedule().slabs_of_system.size(), 1u);
  EXPECT_GE(singles[1].neighbors().schedule().slabs_of_system[0], 6);
  EXPECT_EQ(ens.neighbors().schedule().slabs_of_system,
            (std::vector<int>{singles[0].neighbors().schedule().slabs_of_system[0],
                              singles[1].neighbors().schedule().slabs_of_system[0]}));
  for (int b = 1; b <= 3; ++b) {
    ens.advance(500);
    for (int s = 0; s < 2; ++s) {
      Simulation& single = singles[static_cast<std::size_t>(s)];
      single.advance(500);
      expect_same_grains(ens.grains(s), download_grains(single.state()), s, b * 500);
    }
  }
}

// Random polydisperse grains (overlaps allowed) in one box, a few of them wall grains, so
// that systems of an ensemble occupy the same space.
HostScene random_scene(int n, double L, double height, int walls_each, std::uint64_t seed) {
  Random rng(seed);
  HostScene scene;
  scene.params = testing::contact_params(Damping::restitution, 0.5, 0.5, 0.01, L);
  for (int type : {bottom_wall_grain, top_wall_grain})
    for (int k = 0; k < walls_each; ++k)
      scene.grains.push_back(
          testing::grain(rng.uniform(0, L), rng.uniform(0, L), type == bottom_wall_grain ? 0.0 : height, 0.5, type));
  for (int k = 0; k < n; ++k) {
    HostGrain g = testing::grain(rng.uniform(0, L), rng.uniform(0, L), rng.uniform(0, height), rng.uniform(0.4, 0.6));
    for (int c = 0; c < 3; ++c) g.velocity[c] = rng.uniform(-0.3, 0.3);
    scene.grains.push_back(g);
  }
  scene.walls.z_top = height;
  return scene;
}

using Pair = std::pair<int, int>;

// Pairs of a list as (first, second) State indices, in list order.
std::vector<Pair> listed_pairs(const ContactList& list) {
  auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  std::vector<Pair> out;
  for (int p = 0; p < list.pairs; ++p) out.push_back({first(p), second(p)});
  return out;
}

class EnsembleNeighbors : public ::testing::TestWithParam<std::tuple<double, double>> {};

// After the first build and after steps with per-system rebuilds (grains move fast and
// overlap strongly, so the systems rebuild at different steps): every listed pair lies
// within one system, each system's pairs are exactly its brute-force pairs, and they come
// in the order of the same system's lone list.
TEST_P(EnsembleNeighbors, NoPairBetweenSystemsAndEachSystemListedAsAlone) {
  const auto [L, skin] = GetParam();
  std::vector<HostScene> scenes = {random_scene(300, L, 6.0, 10, 1), random_scene(200, L, 5.0, 8, 2),
                                   random_scene(250, L, 7.0, 0, 3)};
  scenes[1].params.dt = 0.02;
  Ensemble ens(scenes, Damping::restitution, skin, default_near_skin, testing::kernels());
  ens.initialize();
  std::vector<Simulation> singles;
  for (const HostScene& s : scenes) singles.push_back(alone(s, skin));
  for (int round = 0; round < 4; ++round) {
    if (round > 0) {
      ens.advance(40);
      for (Simulation& s : singles) s.advance(40);
    }
    const std::vector<Pair> pairs = listed_pairs(ens.neighbors().contacts());
    std::vector<std::vector<Pair>> per_system(3);
    for (const Pair& p : pairs) {
      int sf = 0, ss = 0;
      while (p.first >= ens.offset(sf + 1)) ++sf;
      while (p.second >= ens.offset(ss + 1)) ++ss;
      ASSERT_EQ(sf, ss) << "round " << round << ": pair (" << p.first << ", " << p.second << ") spans systems";
      per_system[static_cast<std::size_t>(sf)].push_back({p.first - ens.offset(sf), p.second - ens.offset(sf)});
    }
    for (int s = 0; s < 3; ++s) {
      const std::vector<Pair>& got = per_system[static_cast<std::size_t>(s)];
      Simulation& single = singles[static_cast<std::size_t>(s)];
      EXPECT_EQ(got, listed_pairs(single.neighbors().contacts())) << "round " << round << " system " << s;
      // The lone list may be older than this step; brute force at the last build is what
      // the list holds, so compare with the grains as they were when it was built: right
      // after a build of this system (round 0) the current positions.
      if (round == 0) {
        std::set<Pair> ordered;
        for (const Pair& p : got) ordered.insert({std::min(p.first, p.second), std::max(p.first, p.second)});
        EXPECT_EQ(ordered.size(), got.size()) << "duplicates in system " << s;
        EXPECT_EQ(ordered, testing::brute_force_pairs(ens.grains(s), L, skin)) << "system " << s;
      }
    }
  }
  for (int s = 0; s < 3; ++s) {
    EXPECT_GE(ens.neighbors().rebuilds_of(s), 3) << s;
    EXPECT_EQ(ens.neighbors().rebuilds_of(s), singles[static_cast<std::size_t>(s)].neighbors().rebuilds()) << s;
  }
}

// L = 4: fewer than 3 cells per side (the single-cell minimum-image path).
INSTANTIATE_TEST_SUITE_P(Cells, EnsembleNeighbors,
                         ::testing::Values(std::make_tuple(8.0, 0.3), std::make_tuple(4.0, 0.3),
                                           std::make_tuple(7.3, 0.6)));

// Six systems (the three above and three more seeds of the vibrated one) in a host batch:
// each is bit for bit its lone run, through many rebuilds, with its own kernel variant
// (the frictionless one runs the frictionless kernels, as alone).
TEST(SimulationBatch, SystemsMatchTheirLoneRunsBitForBit) {
  const double skin = 0.3;
  std::vector<HostScene> scenes = three_scenes();
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    HostScene extra = scenes[0];
    extra.grains = wall_scene(seed, extra.params).grains;
    scenes.push_back(extra);
  }
  const int k = static_cast<int>(scenes.size());
  SimulationBatch batch(scenes, Damping::restitution, skin, KernelChoice::specialised, default_near_skin,
                        testing::kernels());
  batch.initialize();
  EXPECT_EQ(batch.systems(), k);
  EXPECT_EQ(batch.system(2).kernel_variant(), "frictionless");
  EXPECT_EQ(batch.system(0).kernel_variant(), "general");
  std::vector<Simulation> singles;
  int total = 0;
  for (const HostScene& s : scenes) {
    singles.push_back(alone(s, skin));
    total += static_cast<int>(s.grains.size());
  }
  EXPECT_EQ(batch.total_grains(), total);
  const std::int64_t block = 1000, blocks = 4;
  for (std::int64_t b = 1; b <= blocks; ++b) {
    batch.advance(block);
    EXPECT_EQ(batch.step(), b * block);
    for (int s = 0; s < k; ++s) {
      Simulation& single = singles[static_cast<std::size_t>(s)];
      single.advance(block);
      expect_same_grains(batch.grains(s), download_grains(single.state()), s, b * block);
      expect_same_walls(batch.system(s).walls(), single.walls(), s);
      EXPECT_EQ(batch.system(s).neighbors().rebuilds(), single.neighbors().rebuilds()) << "system " << s;
      EXPECT_TRUE(same_value(batch.mu_wall(s), single.thermo().mu_wall)) << "system " << s;
    }
  }
  for (int s = 0; s < k; ++s) {
    EXPECT_GE(batch.system(s).neighbors().rebuilds(), 5) << "system " << s;
    const ThermoRecord a = batch.system(s).thermo(), b = singles[static_cast<std::size_t>(s)].thermo();
    EXPECT_EQ(a.contacts, b.contacts) << s;
    EXPECT_GT(a.contacts, 0) << s;
    EXPECT_TRUE(same_value(a.ke_translational, b.ke_translational)) << s;
    EXPECT_TRUE(same_value(a.max_overlap, b.max_overlap)) << s;
  }
  EXPECT_NE(batch.system(0).walls().z_bottom, -0.5);  // the vibrated wall moved
}

// Systems of different periodic sides (which one Ensemble cannot hold) and overlapping,
// fast grains, so that each rebuilds at its own steps: each is still its lone run.
TEST(SimulationBatch, SystemsOfDifferentSidesMatchTheirLoneRuns) {
  const double skin = 0.3;
  std::vector<HostScene> scenes = {random_scene(300, 8.0, 6.0, 10, 1), random_scene(120, 4.0, 5.0, 8, 2),
                                   random_scene(250, 7.3, 7.0, 0, 3)};
  scenes[1].params.dt = 0.02;
  SimulationBatch batch(scenes, Damping::restitution, skin, KernelChoice::specialised, default_near_skin,
                        testing::kernels());
  batch.initialize();
  std::vector<Simulation> singles;
  for (const HostScene& s : scenes) singles.push_back(alone(s, skin));
  for (int round = 1; round <= 4; ++round) {
    batch.advance(40);
    for (int s = 0; s < 3; ++s) {
      Simulation& single = singles[static_cast<std::size_t>(s)];
      single.advance(40);
      expect_same_grains(batch.grains(s), download_grains(single.state()), s, 40 * round);
      EXPECT_EQ(listed_pairs(batch.system(s).neighbors().contacts()), listed_pairs(single.neighbors().contacts()))
          << "round " << round << " system " << s;
    }
  }
  for (int s = 0; s < 3; ++s) {
    EXPECT_GE(batch.system(s).neighbors().rebuilds(), 3) << s;
    EXPECT_DOUBLE_EQ(batch.system(s).params().L, scenes[static_cast<std::size_t>(s)].params.L) << s;
  }
}

TEST(SimulationBatch, RejectsAnEmptyListAndBadScenes) {
  EXPECT_THROW(SimulationBatch({}, Damping::restitution, 0.3), std::invalid_argument);
  std::vector<HostScene> scenes = {random_scene(50, 6.0, 4.0, 0, 1)};
  scenes[0].grains[3].radius = -1.0;
  EXPECT_THROW(SimulationBatch(scenes, Damping::restitution, 0.3), std::runtime_error);  // to_state names the grain
}

// Counts 0 .. 12 and values in [-0.3, 0.7), in no order (device lambdas cannot live in a
// TEST body under CUDA).
void fill_test_values(const DeviceView<int*>& counts, const DeviceView<double*>& values) {
  Kokkos::parallel_for(
      "fill", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(values.extent(0))), KOKKOS_LAMBDA(int i) {
        counts(i) = (i * 7919) % 13;
        values(i) = 0.001 * ((i * 104729) % 997) - 0.3;
      });
  Kokkos::fence();
}

double largest_value(const DeviceView<double*>& values) {
  double m = 0;
  detail::step_reduce<HostTuned>(
      "max", 0, static_cast<int>(values.extent(0)),
      KOKKOS_LAMBDA(int i, double& r) { r = values(i) > r ? values(i) : r; }, Kokkos::Max<double>(m));
  return m;
}

// The host-tuned launch helpers of kernels/launch.hpp give inside an InlineLaunches scope
// what they give as Kokkos launches: a reduction, a scan, fills and copies, and a whole neighbour
// build (cell grid, counting sorts, prefix sums, row schedule) pair for pair.
TEST(InlineLaunches, GiveWhatKokkosLaunchesGive) {
  if (!host_tuned_kernels_available) GTEST_SKIP() << "inline launches are the host-tuned kernels' (a device build)";
  const int n = 1000;
  DeviceView<int*> counts("counts", n + 1), a("a", n + 1), b("b", n + 1);
  DeviceView<double*> values("values", n), copied("copied", n);
  fill_test_values(counts, values);
  const auto reduce_max = [&] { return largest_value(values); };
  const double kokkos_max = reduce_max();
  const int kokkos_total = detail::exclusive_prefix_sum<HostTuned>("scan", counts, a, n);
  double inline_max = 0;
  int inline_total = 0;
  {
    const detail::InlineLaunches inline_launches;
    EXPECT_TRUE(detail::launch_inline());
    inline_max = reduce_max();
    inline_total = detail::exclusive_prefix_sum<HostTuned>("scan", counts, b, n);
    detail::copy_view<HostTuned>(copied, values);
    detail::fill_view<HostTuned>(Kokkos::subview(values, std::make_pair(0, 10)), 2.5);
  }
  EXPECT_FALSE(detail::launch_inline());
  EXPECT_EQ(inline_max, kokkos_max);
  EXPECT_EQ(inline_total, kokkos_total);
  const auto ha = Kokkos::create_mirror_view_and_copy(HostSpace(), a);
  const auto hb = Kokkos::create_mirror_view_and_copy(HostSpace(), b);
  const auto hv = Kokkos::create_mirror_view_and_copy(HostSpace(), values);
  const auto hc = Kokkos::create_mirror_view_and_copy(HostSpace(), copied);
  for (int i = 0; i <= n; ++i) ASSERT_EQ(ha(i), hb(i)) << i;
  for (int i = 0; i < n; ++i) ASSERT_EQ(hv(i), i < 10 ? 2.5 : hc(i)) << i;

  // A neighbour build inside the scope lists the same pairs in the same order.
  const HostScene scene = wall_scene(7, base_params(0.5, 0.5, 0.02));
  State outside = to_state(scene), inside = to_state(scene);
  NeighborList list_outside(0.3, 2.0 * 0.6), list_inside(0.3, 2.0 * 0.6);
  list_outside.build<HostTuned>(outside.grains, scene.params.L);
  {
    const detail::InlineLaunches inline_launches;
    list_inside.build<HostTuned>(inside.grains, scene.params.L);
  }
  const std::vector<Pair> expected = listed_pairs(list_outside.contacts());
  EXPECT_GT(expected.size(), 100u);
  EXPECT_EQ(listed_pairs(list_inside.contacts()), expected);
  EXPECT_EQ(list_inside.schedule().slabs_of_system, list_outside.schedule().slabs_of_system);
  const auto rows_out = Kokkos::create_mirror_view_and_copy(HostSpace(), list_outside.schedule().rows);
  const auto rows_in = Kokkos::create_mirror_view_and_copy(HostSpace(), list_inside.schedule().rows);
  ASSERT_EQ(rows_out.extent(0), rows_in.extent(0));
  for (std::size_t r = 0; r < rows_out.extent(0); ++r) ASSERT_EQ(rows_in(r), rows_out(r)) << r;
}

TEST(Ensemble, RejectsDifferentPeriodicSidesAndEmptySystems) {
  std::vector<HostScene> scenes = {random_scene(50, 6.0, 4.0, 0, 1), random_scene(50, 7.0, 4.0, 0, 2)};
  EXPECT_THROW(Ensemble(scenes, Damping::restitution, 0.3), std::invalid_argument);
  scenes[1] = HostScene{};
  scenes[1].params.L = 6.0;
  EXPECT_THROW(Ensemble(scenes, Damping::restitution, 0.3), std::invalid_argument);
  EXPECT_THROW(Ensemble({}, Damping::restitution, 0.3), std::invalid_argument);
}

}  // namespace
}  // namespace tremor
