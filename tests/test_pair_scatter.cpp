// The pair kernel adds each pair's force to both grains (kernels/contact/pair_forces.hpp)
// in the order of a RowSchedule (kernels/neighbor/row_schedule.hpp). Checked here: the
// schedule is a partition whose phases never let two slabs write the same grain; the grain
// forces equal the pair forces (StoredPairForce) summed per grain (the brute-force
// reference of the scatter), plus the body forces; the atomic scatter of device backends gives the same
// forces within round-off and the same history bit for bit; and the host's vectorised pair
// batches give the scalar row loop's forces, torques and histories bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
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

// A dense random packing of `layers` layers between two walls (testing::wall_packing_grains)
// in a cell of side L = 12 (6 x slabs for the cutoff 1.08 + 0.3), sheared, with gravity,
// some steps in.
Simulation packed_cell(std::uint64_t seed, double L = 12.0, int layers = 5, double radius_spread = 0.04) {
  Random rng(seed);
  const std::vector<HostGrain> g = testing::wall_packing_grains(rng, static_cast<int>(L), layers, radius_spread);
  auto params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, L);
  params.pressure = 1e-2;
  params.gravity[2] = -0.01;
  Simulation sim = make_simulation(g, params, Damping::restitution, true, 0.3);
  sim.advance(300);
  return sim;
}

TEST(RowSchedule, SlabCounts) {
  EXPECT_EQ(RowSchedule::slab_count(10.0, 1.5), 6);
  EXPECT_EQ(RowSchedule::slab_count(9.0, 1.5), 6);
  EXPECT_EQ(RowSchedule::slab_count(8.9, 1.5), 3);
  EXPECT_EQ(RowSchedule::slab_count(4.5, 1.5), 3);
  EXPECT_EQ(RowSchedule::slab_count(4.4, 1.5), 1);
  // A multiple of RowSchedule::slab_multiple wide slabs (wide_slab_cutoffs cutoffs or more)
  // where that many fit, else the narrow count up to slab_multiple.
  EXPECT_EQ(RowSchedule::slab_count(100.0, 1.5), 24);
  EXPECT_EQ(RowSchedule::slab_count(100.0, 1.2), 24);
  EXPECT_EQ(RowSchedule::slab_count(280.0, 1.2), 24);
  EXPECT_EQ(RowSchedule::slab_count(200.0, 1.2), 24);
  EXPECT_EQ(RowSchedule::slab_count(400.0, 1.2), 48);
  EXPECT_EQ(RowSchedule::slab_count(44.0, 1.2), 24);
  EXPECT_EQ(RowSchedule::slab_count(30.0, 1.2), 24);
  EXPECT_EQ(RowSchedule::slab_count(20.0, 1.2), 15);
  EXPECT_EQ(RowSchedule::narrow_slab_count(100.0, 1.5), 66);
  EXPECT_EQ(RowSchedule::narrow_slab_count(10.0, 1.5), 6);
}

// Every grain in exactly one item, ascending within it; both grains of every listed pair
// in the same or neighbouring slabs; and within a phase no grain written by two items.
TEST(RowSchedule, PhasesNeverShareAGrain) {
  Simulation sim = packed_cell(3);
  const RowSchedule& sc = sim.neighbors().schedule();
  const ContactList& list = sim.neighbors().contacts();
  const int n = sim.state().grains.count;
  ASSERT_EQ(sc.items, 6);
  auto rows = Kokkos::create_mirror_view_and_copy(HostSpace(), sc.rows);
  auto offset = Kokkos::create_mirror_view_and_copy(HostSpace(), sc.item_offset);
  auto phase_items = Kokkos::create_mirror_view_and_copy(HostSpace(), sc.phase_items);
  auto row_offset = Kokkos::create_mirror_view_and_copy(HostSpace(), list.row_offset);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  std::vector<int> item_of(static_cast<std::size_t>(n), -1);
  for (int m = 0; m < sc.items; ++m) {
    for (int r = offset(m); r < offset(m + 1); ++r) {
      const int i = rows(r);
      ASSERT_GE(i, 0);
      ASSERT_LT(i, n);
      EXPECT_EQ(item_of[static_cast<std::size_t>(i)], -1) << "grain " << i << " in two items";
      item_of[static_cast<std::size_t>(i)] = m;
      if (r > offset(m)) {
        EXPECT_LT(rows(r - 1), i) << "item " << m << " not ascending";
      }
    }
    EXPECT_GT(offset(m + 1) - offset(m), 0) << "empty slab " << m;
  }
  EXPECT_EQ(offset(sc.items), n);
  for (int i = 0; i < n; ++i) ASSERT_NE(item_of[static_cast<std::size_t>(i)], -1) << "grain " << i << " in no item";
  int cross = 0;
  for (int i = 0; i < n; ++i)
    for (int p = row_offset(i); p < row_offset(i + 1); ++p) {
      const int a = item_of[static_cast<std::size_t>(i)], b = item_of[static_cast<std::size_t>(second(p))];
      const int d = (a - b + sc.items) % sc.items;
      EXPECT_TRUE(d == 0 || d == 1 || d == sc.items - 1) << "pair " << p << " spans slabs " << a << " and " << b;
      cross += d != 0;
    }
  EXPECT_GT(cross, 100);  // the slabs really are neighbours
  for (int q = 0; q < 3; ++q) {
    std::vector<int> writer(static_cast<std::size_t>(n), -1);
    EXPECT_EQ(sc.phase_offset[static_cast<std::size_t>(q) + 1] - sc.phase_offset[static_cast<std::size_t>(q)], 2);
    for (int k = sc.phase_offset[static_cast<std::size_t>(q)]; k < sc.phase_offset[static_cast<std::size_t>(q) + 1];
         ++k) {
      const int m = phase_items(k);
      EXPECT_EQ(m % 3, q);
      for (int r = offset(m); r < offset(m + 1); ++r) {
        const int i = rows(r);
        std::vector<int> written{i};
        for (int p = row_offset(i); p < row_offset(i + 1); ++p) written.push_back(second(p));
        for (int w : written) {
          int& owner = writer[static_cast<std::size_t>(w)];
          EXPECT_TRUE(owner == -1 || owner == m)
              << "phase " << q << ": grain " << w << " written by items " << owner << " and " << m;
          owner = m;
        }
      }
    }
  }
}

// A narrow tall cell (L = 6: only 3 x slabs, one per phase) is cut along z instead, into
// slabs of at least one cutoff, so that two slabs run at once; z slabs never wrap.
TEST(RowSchedule, TallNarrowCellIsCutAlongZ) {
  Simulation sim = packed_cell(9, 6.0, 14);
  const RowSchedule& sc = sim.neighbors().schedule();
  const ContactList& list = sim.neighbors().contacts();
  ASSERT_GE(sc.items, 6);
  EXPECT_GE(sc.phase_offset[1] - sc.phase_offset[0], 2);
  auto rows = Kokkos::create_mirror_view_and_copy(HostSpace(), sc.rows);
  auto offset = Kokkos::create_mirror_view_and_copy(HostSpace(), sc.item_offset);
  auto row_offset = Kokkos::create_mirror_view_and_copy(HostSpace(), list.row_offset);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  const auto x = host_rows(sim.neighbors().build_positions());
  std::vector<int> item_of(static_cast<std::size_t>(sim.state().grains.count), -1);
  double previous_top = -1e300;
  for (int m = 0; m < sc.items; ++m) {
    double lo = 1e300, hi = -1e300;
    for (int r = offset(m); r < offset(m + 1); ++r) {
      item_of[static_cast<std::size_t>(rows(r))] = m;
      lo = std::min(lo, x[static_cast<std::size_t>(rows(r))].z);
      hi = std::max(hi, x[static_cast<std::size_t>(rows(r))].z);
    }
    if (offset(m + 1) > offset(m)) {
      EXPECT_GE(lo, previous_top) << "slab " << m << " is not above the one before";
      previous_top = hi;
    }
  }
  for (int i = 0; i < sim.state().grains.count; ++i)
    for (int p = row_offset(i); p < row_offset(i + 1); ++p)
      EXPECT_LE(std::abs(item_of[static_cast<std::size_t>(i)] - item_of[static_cast<std::size_t>(second(p))]), 1)
          << "pair " << p << " spans non-neighbouring z slabs";
}

// Grain force = the pair forces rebuilt from the history (Simulation::pair_forces) summed per grain (+ for first, - for
// second) plus gravity on free grains; the wall grains get contact forces only.
TEST(PairScatter, GrainForcesAreThePairForcesSummedPerGrain) {
  Simulation sim = packed_cell(5);
  sim.advance(7);
  const auto pairs = testing::pair_records(sim);
  const auto force = host_rows(sim.state().grains.force);
  const double gz = sim.params().gravity[2];
  std::vector<Vec3> sum(force.size()), scale(force.size());
  int touching = 0;
  for (const auto& p : pairs) {
    touching += p.touching();
    sum[static_cast<std::size_t>(p.first)] += p.force;
    sum[static_cast<std::size_t>(p.second)] -= p.force;
    const Vec3 a{std::fabs(p.force.x), std::fabs(p.force.y), std::fabs(p.force.z)};
    scale[static_cast<std::size_t>(p.first)] += a;
    scale[static_cast<std::size_t>(p.second)] += a;
  }
  ASSERT_GT(touching, 500);
  auto mass = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.mass);
  auto type = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.type);
  for (std::size_t i = 0; i < force.size(); ++i) {
    Vec3 expect = sum[i];
    if (type(static_cast<int>(i)) == free_grain) expect.z += gz * mass(static_cast<int>(i));
    const double tol = 1e-14 * (scale[i].x + scale[i].y + scale[i].z) + 1e-300;
    EXPECT_NEAR(force[i].x, expect.x, tol) << "grain " << i;
    EXPECT_NEAR(force[i].y, expect.y, tol) << "grain " << i;
    EXPECT_NEAR(force[i].z, expect.z, tol + 1e-15 * std::fabs(expect.z)) << "grain " << i;
  }
}

// The portable pair kernel (one row per work item: plain adds on Serial, atomic ones on
// OpenMP) against the host-tuned scheduled one: the same forces and torques within
// round-off (the sums are in another order), the same history bit for bit.
template <class Space>
void expect_portable_rows_agree_with_scheduled_ones() {
  Simulation sim = packed_cell(7);
  State& state = sim.state();
  NeighborList& nl = sim.neighbors();
  using Law = HookeHistory<Damping::restitution, true>;
  PredictedVelocities pred;
  predict_velocities<true>(HostTuned{}, state, pred);
  const auto shear0 = host_rows(nl.contacts().shear);
  auto active0 = Kokkos::create_mirror_view_and_copy(HostSpace(), nl.contacts().active);
  std::vector<std::uint8_t> flags0(active0.data(), active0.data() + nl.contacts().pairs);

  zero_forces<true>(HostTuned{}, state);
  compute_pair_forces<Law>(HostTuned{}, state, nl.contacts(), nl.schedule(), pred);
  const auto f_sched = host_rows(state.grains.force), t_sched = host_rows(state.grains.torque);
  const auto h_sched = host_rows(nl.contacts().shear);

  // Back to the history before, then the portable rows.
  testing::upload_rows(nl.contacts().shear, shear0);
  {
    auto a = Kokkos::create_mirror_view(nl.contacts().active);
    for (int p = 0; p < nl.contacts().pairs; ++p) a(p) = flags0[static_cast<std::size_t>(p)];
    Kokkos::deep_copy(nl.contacts().active, a);
  }
  zero_forces<true>(Portable<Space>{}, state);
  compute_pair_forces<Law>(Portable<Space>{}, state, nl.contacts(), nl.schedule(), pred);
  const auto f_rows = host_rows(state.grains.force), t_rows = host_rows(state.grains.torque);
  const auto h_rows = host_rows(nl.contacts().shear);

  double fmax = 0, tmax = 0;
  for (std::size_t i = 0; i < f_sched.size(); ++i) {
    fmax = std::max(fmax, std::sqrt(norm2(f_sched[i])));
    tmax = std::max(tmax, std::sqrt(norm2(t_sched[i])));
  }
  ASSERT_GT(fmax, 0.0);
  ASSERT_GT(tmax, 0.0);
  for (std::size_t i = 0; i < f_sched.size(); ++i) {
    EXPECT_LE(std::sqrt(norm2(f_sched[i] - f_rows[i])), 1e-13 * fmax) << "grain " << i;
    EXPECT_LE(std::sqrt(norm2(t_sched[i] - t_rows[i])), 1e-13 * tmax) << "grain " << i;
  }
  for (std::size_t p = 0; p < h_sched.size(); ++p) {
    EXPECT_EQ(h_sched[p].x, h_rows[p].x) << "pair " << p;
    EXPECT_EQ(h_sched[p].y, h_rows[p].y) << "pair " << p;
    EXPECT_EQ(h_sched[p].z, h_rows[p].z) << "pair " << p;
  }
}

TEST(PairScatter, PortableRowsOnSerialAgreeWithTheScheduledOnes) {
  expect_portable_rows_agree_with_scheduled_ones<Kokkos::Serial>();
}
#if defined(KOKKOS_ENABLE_OPENMP)
TEST(PairScatter, PortableAtomicRowsOnOpenMPAgreeWithTheScheduledOnes) {
  expect_portable_rows_agree_with_scheduled_ones<Kokkos::OpenMP>();
}
#endif

// The host batches (kernels/contact/detail/pair_batch.hpp) against the scalar row loop in
// the same schedule: forces, torques, histories and active flags bit for bit, for the
// general frictional law (both damping modes) and the frictionless variant, in cells of
// grains of a spread of radii (radius_spread) and of one radius (0), on one thread and on
// all (the 2-thread run has 2 slabs per phase).
template <class V>
void expect_batches_match_scalar_rows(std::uint64_t seed, double radius_spread = 0.04) {
  Simulation sim = packed_cell(seed, 12.0, 5, radius_spread);
  State& state = sim.state();
  NeighborList& nl = sim.neighbors();
  ContactList& list = nl.contacts();
  // Move the grains a little (within the skin, so the list stays valid), so that some
  // contacts of the last step come apart (their histories must be cleared) and new ones form.
  {
    Random rng(seed + 1000);
    std::vector<Vec3> x = host_rows(state.grains.position);
    for (Vec3& xi : x) xi += Vec3{rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03)};
    testing::upload_rows(state.grains.position, x);
  }
  PredictedVelocities pred;
  predict_velocities<variant_of_t<V>::angular>(HostTuned{}, state, pred);
  const auto shear0 = host_rows(list.shear);
  auto active0 = Kokkos::create_mirror_view_and_copy(HostSpace(), list.active);
  const std::vector<std::uint8_t> flags0(active0.data(), active0.data() + list.pairs);
  auto restore = [&] {
    testing::upload_rows(list.shear, shear0);
    auto a = Kokkos::create_mirror_view(list.active);
    for (int p = 0; p < list.pairs; ++p) a(p) = flags0[static_cast<std::size_t>(p)];
    Kokkos::deep_copy(list.active, a);
    zero_forces<true>(HostTuned{}, state);
  };
  struct Result {
    std::vector<Vec3> f, t, h;
    std::vector<std::uint8_t> active;
  };
  auto run = [&](bool batched) {
    restore();
    compute_pair_forces<V>(HostTuned{}, state, list, nl.schedule(), pred, batched);
    Result r{host_rows(state.grains.force), host_rows(state.grains.torque), host_rows(list.shear), {}};
    auto a = Kokkos::create_mirror_view_and_copy(HostSpace(), list.active);
    r.active.assign(a.data(), a.data() + list.pairs);
    return r;
  };
  const Result scalar = run(false);
  int touching = 0, parted = 0, formed = 0;
  for (std::size_t p = 0; p < scalar.active.size(); ++p) {
    touching += scalar.active[p];
    parted += flags0[p] && !scalar.active[p];
    formed += !flags0[p] && scalar.active[p];
  }
  ASSERT_GT(touching, 500);
  ASSERT_GT(parted, 10);
  ASSERT_GT(formed, 10);
  auto same = [](const Vec3& a, const Vec3& b) {
    return std::memcmp(&a.x, &b.x, sizeof(double)) == 0 && std::memcmp(&a.y, &b.y, sizeof(double)) == 0 &&
           std::memcmp(&a.z, &b.z, sizeof(double)) == 0;
  };
  const Result batches = run(true);
  EXPECT_EQ(batches.active, scalar.active);
  double fmax = 0;
  for (std::size_t i = 0; i < scalar.f.size(); ++i) {
    fmax = std::max(fmax, std::sqrt(norm2(scalar.f[i])));
    EXPECT_TRUE(same(batches.f[i], scalar.f[i])) << "force of grain " << i;
    EXPECT_TRUE(same(batches.t[i], scalar.t[i])) << "torque of grain " << i;
  }
  ASSERT_GT(fmax, 0.0);
  for (std::size_t p = 0; p < scalar.h.size(); ++p) EXPECT_TRUE(same(batches.h[p], scalar.h[p])) << "pair " << p;
}

TEST(PairBatches, MatchTheScalarRowsBitForBit) {
  expect_batches_match_scalar_rows<HookeHistory<Damping::restitution, true>>(11);
  expect_batches_match_scalar_rows<HookeHistory<Damping::lammps, true>>(12);
  expect_batches_match_scalar_rows<KernelVariant<HookeHistory<Damping::restitution, false>, false>>(13);
  expect_batches_match_scalar_rows<HookeHistory<Damping::restitution, true>>(14, 0.0);
  expect_batches_match_scalar_rows<KernelVariant<HookeHistory<Damping::lammps, false>, false>>(15, 0.0);
}

}  // namespace
}  // namespace tremor
