// Near pairs (ContactList::NearPairs, kernels/contact/pair_forces.hpp): the host pair kernel
// walks only the listed pairs that were within R_i + R_j + near_skin when last found, until
// a grain has moved near_skin / 2. Checked here: runs with near pairs (several skins, so
// that they are found again often or seldom) give the states of runs that walk every listed
// pair, bit for bit, in a sheared cell with a vibrating wall, in the frictionless variant
// and in a monodisperse cell; after every step no pair outside the near pairs touches or holds
// an active flag (brute force over the list); outside writes of history and rebuilds make
// them stale; a NaN position makes the kernel walk every pair again, as without them; the
// SIMD maxima of the displacement checks match scalar loops.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "kernels/step.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::contact_params;
using testing::host_rows;
using testing::make_simulation;
constexpr bool host_backend = host_tuned_kernels_available;

struct CellOptions {
  bool friction = true;
  double radius_spread = 0.04;  // 0: monodisperse grains
  double near_skin = default_near_skin;
};

// A dense packing of 5 layers between rough walls, L = 10, under pressure and gravity,
// sheared (the top wall moves 1e-4 per step) and vibrated (A = 0.005, a period of 400
// steps), still settling: with the default near skin the near pairs are found again every
// few steps, and walked alone in between.
Simulation vibrated_cell(std::uint64_t seed, const CellOptions& o) {
  Random rng(seed);
  const std::vector<HostGrain> g = testing::wall_packing_grains(rng, 10, 5, o.radius_spread);
  auto params = contact_params(Damping::restitution, 0.5, o.friction ? 0.5 : 0.0, 0.02, 10.0);
  params.pressure = 1e-2;
  params.gravity[2] = -0.01;
  params.wall_speed = 0.005;
  params.amplitude = 0.005;
  params.omega_vib = 2 * pi / (400 * params.dt);
  return make_simulation(g, params, Damping::restitution, o.friction, 0.3, o.near_skin);
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

struct Snapshot {
  std::vector<Vec3> x, v, w, f, t, h;
};
Snapshot snapshot(Simulation& sim) {
  const Grains& g = sim.state().grains;
  return {host_rows(g.position), host_rows(g.velocity), host_rows(g.omega),
          host_rows(g.force),    host_rows(g.torque),   host_rows(sim.neighbors().contacts().shear)};
}

void expect_same_runs(const CellOptions& with, std::uint64_t seed) {
  CellOptions without = with;
  without.near_skin = 0;
  Simulation a = vibrated_cell(seed, without);
  Simulation b = vibrated_cell(seed, with);
  ASSERT_EQ(a.neighbors().near_skin(), 0.0);
  ASSERT_EQ(b.neighbors().near_skin(), with.near_skin);
  for (int round = 0; round < 6; ++round) {
    a.advance(250);
    b.advance(250);
    const Snapshot sa = snapshot(a), sb = snapshot(b);
    ASSERT_EQ(a.neighbors().contacts().pairs, b.neighbors().contacts().pairs) << "round " << round;
    EXPECT_TRUE(same_bits(sa.x, sb.x)) << "positions, round " << round;
    EXPECT_TRUE(same_bits(sa.v, sb.v)) << "velocities, round " << round;
    EXPECT_TRUE(same_bits(sa.w, sb.w)) << "angular velocities, round " << round;
    EXPECT_TRUE(same_bits(sa.f, sb.f)) << "forces, round " << round;
    EXPECT_TRUE(same_bits(sa.t, sb.t)) << "torques, round " << round;
    EXPECT_TRUE(same_bits(sa.h, sb.h)) << "histories, round " << round;
  }
  if (!host_backend) return;  // a device walks every pair
  // Both kinds of launch happened: the comparison covered finding them and walking them.
  const ContactList::NearPairs& near = b.neighbors().contacts().near;
  EXPECT_GT(near.builds, 5) << "near pairs were found again only " << near.builds << " times";
  EXPECT_GT(near.walks, 100) << near.walks << " walks for " << near.builds << " builds";
  EXPECT_EQ(a.neighbors().contacts().near.builds + a.neighbors().contacts().near.walks, 0);
  std::printf("near skin %g: %lld builds, %lld walks of the near pairs alone\n", with.near_skin,
              static_cast<long long>(near.builds), static_cast<long long>(near.walks));
}

TEST(NearPairs, RunsMatchTheFullWalkBitForBit) {
  expect_same_runs({true, 0.04, default_near_skin}, 21);
  expect_same_runs({true, 0.04, 0.005}, 22);  // found again every other step
  expect_same_runs({true, 0.04, 0.05}, 23);
}

TEST(NearPairs, VariantsMatchTheFullWalkBitForBit) {
  expect_same_runs({false, 0.04, default_near_skin}, 24);  // frictionless: no angular work
  expect_same_runs({true, 0.0, default_near_skin}, 25);    // monodisperse
}

// After each step: a listed pair outside the near pairs does not touch and is not active, and
// its history is what the full walk leaves (checked bit for bit above); the near pairs are
// listed pairs, each once, ascending within a row.
TEST(NearPairs, EveryTouchingPairIsANearPair) {
  if (!host_backend) GTEST_SKIP() << "near pairs are a host walk";
  Simulation sim = vibrated_cell(31, {});
  std::int64_t checked_walks = 0;
  for (int step = 0; step < 400; ++step) {
    sim.advance(1);
    const ContactList& list = sim.neighbors().contacts();
    const ContactList::NearPairs& near = list.near;
    ASSERT_TRUE(near.valid);
    const int n = list.rows;
    std::vector<char> is_near(static_cast<std::size_t>(list.pairs), 0);
    auto pairs = Kokkos::create_mirror_view_and_copy(HostSpace(), near.pairs);
    for (std::size_t m = 0; m < near.item_begin.size(); ++m) {
      for (int k = near.item_begin[m]; k < near.item_end[m]; ++k) {
        const int p = pairs(k);
        ASSERT_TRUE(p >= 0 && p < list.pairs) << "item " << m;
        ASSERT_FALSE(is_near[static_cast<std::size_t>(p)]) << "pair " << p << " twice";
        is_near[static_cast<std::size_t>(p)] = 1;
        if (k > near.item_begin[m]) {
          ASSERT_LT(pairs(k - 1), p) << "item " << m << " out of order";
        }
      }
    }
    const std::vector<Vec3> x = host_rows(sim.state().grains.position);
    auto rad = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.radius);
    auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
    auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
    auto active = Kokkos::create_mirror_view_and_copy(HostSpace(), list.active);
    const double L = sim.state().params_host(0).L;
    int outside = 0;
    for (int p = 0; p < list.pairs; ++p) {
      if (is_near[static_cast<std::size_t>(p)]) continue;
      ++outside;
      const int i = first(p), j = second(p);
      ASSERT_TRUE(i >= 0 && i < n && j >= 0 && j < n);
      const Vec3 d{minimum_image(x[i].x - x[j].x, L), minimum_image(x[i].y - x[j].y, L), x[i].z - x[j].z};
      const double rs = rad(i) + rad(j);
      EXPECT_GE(norm2(d), rs * rs) << "pair " << p << " touches outside the near pairs, step " << step;
      EXPECT_EQ(active(p), 0) << "pair " << p << " outside the near pairs is active, step " << step;
    }
    EXPECT_GT(outside, list.pairs / 8);  // the near pairs do leave pairs out
    checked_walks = near.walks;
  }
  EXPECT_GT(checked_walks, 200);
}

// Writes from outside the pair kernel (set_contact_history marks its pairs active) and list
// rebuilds make the near pairs stale, so that the next launch walks every listed pair.
TEST(NearPairs, OutsideWritesAndRebuildsMakeThemStale) {
  if (!host_backend) GTEST_SKIP() << "near pairs are a host walk";
  Simulation sim = vibrated_cell(41, {});
  sim.advance(20);
  ContactList& list = sim.neighbors().contacts();
  ASSERT_TRUE(list.near.valid);
  const std::vector<ContactHistoryEntry> history = contact_history(sim.state(), list, whole_slice(sim.state(), list));
  ASSERT_FALSE(history.empty());
  set_contact_history(sim.state(), list, whole_slice(sim.state(), list), history, KernelSetName::host);
  EXPECT_FALSE(list.near.valid);
  const std::int64_t builds = list.near.builds;
  sim.advance(1);
  EXPECT_TRUE(list.near.valid);
  EXPECT_EQ(list.near.builds, builds + 1);
  sim.rebuild_neighbors();
  EXPECT_FALSE(sim.neighbors().contacts().near.valid);
  sim.advance(1);
  sim.neighbors().contacts().mark_active<HostTuned>(0, 1);
  EXPECT_FALSE(sim.neighbors().contacts().near.valid);
}

// A grain whose position turned NaN reaches the pair forces as in the full walk: the
// displacement check sees the NaN and the kernel walks every listed pair.
TEST(NearPairs, NanPositionIsSeenAsWithoutThem) {
  CellOptions off;
  off.near_skin = 0;
  Simulation a = vibrated_cell(51, off);
  Simulation b = vibrated_cell(51, {});
  a.advance(30);
  b.advance(30);
  const int victim = a.state().params_host(0).free_begin + 7;
  for (Simulation* s : {&a, &b}) {
    std::vector<Vec3> x = host_rows(s->state().grains.position);
    x[static_cast<std::size_t>(victim)].z = std::nan("");
    testing::upload_rows(s->state().grains.position, x);
  }
  const std::int64_t builds = b.neighbors().contacts().near.builds;
  a.advance(1);
  b.advance(1);
  if (host_backend) {
    EXPECT_EQ(b.neighbors().contacts().near.builds, builds + 1);
  }
  const std::vector<Vec3> fa = host_rows(a.state().grains.force), fb = host_rows(b.state().grains.force);
  int nan_a = 0, nan_b = 0;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    nan_a += std::isnan(fa[i].x) || std::isnan(fa[i].y) || std::isnan(fa[i].z);
    nan_b += std::isnan(fb[i].x) || std::isnan(fb[i].y) || std::isnan(fb[i].z);
  }
  EXPECT_GT(nan_a, 0);
  EXPECT_EQ(nan_a, nan_b);
  EXPECT_TRUE(same_bits(fa, fb));
}

// The largest displacements the kick (from the build positions) and the near check (from
// the float reference) take in one SIMD loop each, as integer maxima of the bit patterns
// (detail::ordered_bits), against plain scalar loops: zeros, tiny and huge values, an
// infinity and NaNs (skipped by the build check, infinity for the near check), at ranges
// that start and end anywhere.
TEST(NearPairs, DisplacementMaximaMatchScalarLoops) {
  const int n = 700;
  std::vector<double> x(3 * n), x0(3 * n);
  std::vector<float> xf(3 * n);
  std::uint64_t state = 12345;
  const auto uniform = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  for (int c = 0; c < 3 * n; ++c) {
    x0[static_cast<std::size_t>(c)] = 100 * uniform();
    xf[static_cast<std::size_t>(c)] = static_cast<float>(x0[static_cast<std::size_t>(c)]);
    const double scale = std::ldexp(1.0, -static_cast<int>(40 * uniform()));
    x[static_cast<std::size_t>(c)] = x0[static_cast<std::size_t>(c)] + scale * (uniform() - 0.5);
  }
  for (int i = 0; i < 40; ++i) x[static_cast<std::size_t>(3 * (5 * i))] = x0[static_cast<std::size_t>(3 * (5 * i))];
  const auto check = [&](const char* what) {
    for (const auto& r :
         std::vector<std::pair<int, int>>{{0, 256}, {3, 259}, {0, 1}, {699, 700}, {17, 200}, {444, 700}}) {
      double build = 0, near = 0;
      for (int i = r.first; i < r.second; ++i) {
        double b2 = 0, n2 = 0;
        for (int a = 0; a < 3; ++a) {
          const std::size_t c = static_cast<std::size_t>(3 * i + a);
          b2 += (x[c] - x0[c]) * (x[c] - x0[c]);
          n2 += (x[c] - static_cast<double>(xf[c])) * (x[c] - static_cast<double>(xf[c]));
        }
        if (b2 > build) build = b2;
        if (!(n2 <= near)) near = std::isnan(n2) ? HUGE_VAL : n2;
      }
      const double got_build = detail::largest_build_displacement_sq(x.data(), x0.data(), r.first, r.second);
      const double got_near = detail::largest_near_displacement_sq(x.data(), xf.data(), r.first, r.second);
      EXPECT_TRUE(std::memcmp(&got_build, &build, sizeof build) == 0)
          << what << " [" << r.first << ", " << r.second << "): " << got_build << " against " << build;
      EXPECT_TRUE(std::memcmp(&got_near, &near, sizeof near) == 0)
          << what << " [" << r.first << ", " << r.second << "): " << got_near << " against " << near;
    }
  };
  check("finite");
  x[3 * 600 + 1] = std::nan("");
  x[3 * 20 + 2] = std::nan("");
  check("two NaN");
  x[3 * 100] = HUGE_VAL;
  check("NaN and infinity");
}

}  // namespace
}  // namespace tremor
