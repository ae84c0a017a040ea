// Walls (physics.md section 3) through the full step: the prescribed bottom-wall motion, the
// top wall as a rigid body integrated by velocity Verlet under contact force - p L^2, wall
// grains that neither rotate nor interact with each other, and the force balance of all
// grains (Newton's third law).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <tuple>
#include <type_traits>
#include <vector>

#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::contact_params;
using testing::grain;
using testing::host_kernels;
using testing::host_rows;
using testing::make_simulation;
using testing::norm;
using testing::pair_records;

constexpr double eps = std::numeric_limits<double>::epsilon();
constexpr bool host_backend = std::is_same_v<ExecSpace::memory_space, HostSpace>;

double mass_of(double r) { return 4.0 / 3.0 * pi * r * r * r; }

// A wall of side x side grains of diameter 1 on a square lattice of spacing 1 at height z.
void add_wall(std::vector<HostGrain>& g, int side, double z, int type) {
  for (int iy = 0; iy < side; ++iy)
    for (int ix = 0; ix < side; ++ix) g.push_back(grain(ix + 0.5, iy + 0.5, z, 0.5, type));
}

// Free grains on a jittered lattice between the walls, slightly overlapping, random velocities.
void add_free_layers(std::vector<HostGrain>& g, int side, int layers, double z0, std::uint64_t seed) {
  Random rng(seed);
  for (int iz = 0; iz < layers; ++iz)
    for (int iy = 0; iy < side; ++iy)
      for (int ix = 0; ix < side; ++ix) {
        HostGrain h = grain(ix + 0.5 + rng.uniform(-0.1, 0.1), iy + 0.5 + rng.uniform(-0.1, 0.1),
                            z0 + iz * 0.97 + rng.uniform(-0.02, 0.02), 0.5 * rng.uniform(0.9, 1.05));
        for (int c = 0; c < 3; ++c) {
          h.velocity[c] = rng.uniform(-0.02, 0.02);
          h.omega[c] = rng.uniform(-0.02, 0.02);
        }
        g.push_back(h);
      }
}

TEST(BottomWall, FollowsThePrescribedSineExactly) {
  const int side = 4;
  std::vector<HostGrain> g;
  add_wall(g, side, -0.5, bottom_wall_grain);
  add_free_layers(g, side, 2, 0.45, 3);  // grains pressed onto the wall: contact forces on it
  const double dt = 0.02, A = 0.05, omega = 2 * pi * 0.37;
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, dt, side);
  params.gravity[2] = -0.5;  // > A omega^2 = 0.27: the grains stay on the wall
  params.amplitude = A;
  params.omega_vib = omega;
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  const int nb = side * side;
  const auto x0 = host_rows(sim.state().grains.position);
  const double zbm = sim.walls().z_bottom_mean;
  ASSERT_EQ(zbm, -0.5);
  double t = 0;  // the wall clock accumulates time += dt every step: do the same
  int pushed = 0;
  for (int k = 1; k <= 3000; ++k) {
    sim.advance(1);
    t += dt;
    const double z = zbm + A * std::sin(omega * t);
    const double vz = A * omega * std::cos(omega * t);
    const WallState w = sim.walls();
    const auto x = host_rows(sim.state().grains.position);
    const auto v = host_rows(sim.state().grains.velocity);
    // Exact on a host backend (the same expression, std::sin); 1e-15 absolute (a few ulps of
    // z ~ 0.5) allows a device sin that differs in the last bit.
    const double tol = host_backend ? 0.0 : 1e-15;
    ASSERT_EQ(w.time, t) << "step " << k;
    ASSERT_NEAR(w.z_bottom, z, tol) << "step " << k;
    ASSERT_NEAR(w.vz_bottom, vz, tol) << "step " << k;
    for (int i = 0; i < nb; ++i) {
      ASSERT_NEAR(x[i].z, z, tol) << "grain " << i << " step " << k;
      ASSERT_NEAR(v[i].z, vz, tol) << "grain " << i << " step " << k;
      ASSERT_EQ(x[i].x, x0[i].x);  // fixed in x and y
      ASSERT_EQ(x[i].y, x0[i].y);
      ASSERT_EQ(v[i].x, 0.0);
      ASSERT_EQ(v[i].y, 0.0);
    }
    pushed += w.force_bottom[2] != 0.0;
  }
  EXPECT_GT(pushed, 1000);  // the free grains kept pushing on the wall: it ignored them
}

// Top wall: M dvz/dt = F_contact,z - p L^2, integrated by velocity Verlet with the contact
// force of the same step.
TEST(TopWall, VelocityVerletUnderContactForceAndLoad) {
  const int side = 4;
  std::vector<HostGrain> g;
  add_wall(g, side, 0.0, bottom_wall_grain);
  add_wall(g, side, 3.3, top_wall_grain);  // a small gap above the grains: it falls, then rests
  add_free_layers(g, side, 2, 1.0, 5);
  const double dt = 0.02, p = 1e-3, L = side;
  const double M = side * side * mass_of(0.5);
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, dt, L);
  params.pressure = p;
  params.top_mass = M;
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  WallState w0 = sim.walls();
  w0.vx_top = 0.01;  // shear: the top wall grains move in x at the imposed speed
  sim.set_walls(w0);
  const int nb = side * side, nt = side * side;
  auto net = [&](const WallState& w) { return w.force_top[2] - p * L * L; };
  WallState prev = sim.walls();
  int touching_steps = 0;
  double max_rel = 0;
  for (int k = 1; k <= 4000; ++k) {
    auto x_before = host_rows(sim.state().grains.position);
    sim.advance(1);
    const WallState w = sim.walls();
    // Velocity Verlet: vz(t+dt) = vz(t) + dt/2 (F(t) + F(t+dt)) / M.
    const double half_old = 0.5 * dt * net(prev) / M, half_new = 0.5 * dt * net(w) / M;
    const double dv = w.vz_top - prev.vz_top;
    // 1e-12 relative to the increment, plus the rounding of the two additions to vz (a few
    // ulps of |vz|): the update itself is exact to ~1e-16.
    const double tol = 1e-12 * (std::fabs(half_old) + std::fabs(half_new)) + 4 * eps * std::fabs(w.vz_top);
    ASSERT_NEAR(dv, half_old + half_new, tol) << "step " << k;
    max_rel = std::max(max_rel, std::fabs(dv - (half_old + half_new)) / (std::fabs(half_old) + std::fabs(half_new)));
    // z(t+dt) = z(t) + dt (vz(t) + dt/2 F(t)/M).
    ASSERT_NEAR(w.z_top, prev.z_top + dt * (prev.vz_top + half_old), 4 * eps * std::fabs(w.z_top)) << "step " << k;
    // The wall's contact force is the sum of its grains' forces (team reduction vs a
    // sequential sum: rounding only, 1e-12 of the sum of magnitudes).
    const auto f = host_rows(sim.state().grains.force);
    const auto x = host_rows(sim.state().grains.position);
    const auto v = host_rows(sim.state().grains.velocity);
    Vec3 sum, mag;
    for (int i = nb; i < nb + nt; ++i) {
      sum += f[i];
      mag += Vec3{std::fabs(f[i].x), std::fabs(f[i].y), std::fabs(f[i].z)};
      // Top-wall grains carry the wall's motion (their z velocity: see the next test).
      ASSERT_EQ(x[i].z, w.z_top);
      ASSERT_EQ(v[i].x, w.vx_top);
      ASSERT_EQ(v[i].y, 0.0);
      double dx = x[i].x - (x_before[i].x + dt * w.vx_top);
      dx -= L * std::round(dx / L);  // positions are wrapped into [0, L) at rebuilds
      ASSERT_NEAR(dx, 0.0, 4 * eps * L);
    }
    ASSERT_NEAR(w.force_top[0], sum.x, 1e-12 * mag.x);
    ASSERT_NEAR(w.force_top[1], sum.y, 1e-12 * mag.y);
    ASSERT_NEAR(w.force_top[2], sum.z, 1e-12 * mag.z);
    touching_steps += w.force_top[2] != 0.0;
    prev = w;
  }
  // The wall fell onto the grains and was held by them for most of the run.
  EXPECT_GT(touching_steps, 1000);
  EXPECT_LT(prev.z_top, 3.3);
  std::printf("[ info ] top wall: max relative Verlet mismatch %.2e over %d steps with contact\n", max_rel,
              touching_steps);
}

// After a step every free grain holds v(t+dt) and the bottom-wall grains hold vz_b(t+dt);
// the top-wall grains should likewise hold the wall's vz_top(t+dt) (WallState), so that the
// grain state is at one time level (output, restarts, and the pair kernel's relative
// velocities, where free grains use the velocity predicted at t+dt).
TEST(TopWall, GrainsCarryTheWallVelocityAtTheEndOfTheStep) {
  const int side = 4;
  std::vector<HostGrain> g;
  add_wall(g, side, 0.0, bottom_wall_grain);
  add_wall(g, side, 3.3, top_wall_grain);
  add_free_layers(g, side, 2, 1.0, 5);
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, side);
  params.pressure = 1e-3;
  params.top_mass = side * side * mass_of(0.5);
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  for (int k = 1; k <= 2000; ++k) {
    sim.advance(1);
    const WallState w = sim.walls();
    const auto v = host_rows(sim.state().grains.velocity);
    for (int i = side * side; i < 2 * side * side; ++i)
      ASSERT_EQ(v[i].z, w.vz_top) << "top-wall grain " << i << " after step " << k;
  }
}

TEST(WallGrains, DoNotRotate) {
  const int side = 4;
  std::vector<HostGrain> g;
  add_wall(g, side, 0.0, bottom_wall_grain);
  add_wall(g, side, 2.9, top_wall_grain);
  add_free_layers(g, side, 2, 0.95, 7);  // sheared, frictional contacts with both walls
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, side);
  params.pressure = 1e-3;
  params.top_mass = side * side * mass_of(0.5);
  params.amplitude = 0.02;
  params.omega_vib = 0.5;
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  WallState w = sim.walls();
  w.vx_top = 0.05;
  sim.set_walls(w);
  const int nwall = 2 * side * side;
  double max_wall_torque = 0;
  for (int k = 0; k < 50; ++k) {
    sim.advance(40);
    const auto omega = host_rows(sim.state().grains.omega);
    const auto torque = host_rows(sim.state().grains.torque);
    for (int i = 0; i < nwall; ++i) {
      ASSERT_EQ(omega[i].x, 0.0) << "wall grain " << i;
      ASSERT_EQ(omega[i].y, 0.0) << "wall grain " << i;
      ASSERT_EQ(omega[i].z, 0.0) << "wall grain " << i;
      max_wall_torque = std::max(max_wall_torque, norm(torque[i]));
    }
  }
  EXPECT_GT(max_wall_torque, 0.0);  // friction did try to spin them
}

TEST(WallGrains, DoNotInteractWithEachOther) {
  std::vector<HostGrain> g;
  // Two bottom-wall grains overlapping by half a diameter, a top-wall grain overlapping both,
  // a second top-wall grain overlapping the first, and one free grain far from all of them.
  g.push_back(grain(2.0, 2.0, 0.0, 0.5, bottom_wall_grain));
  g.push_back(grain(2.5, 2.0, 0.0, 0.5, bottom_wall_grain));
  g.push_back(grain(2.25, 2.0, 0.6, 0.5, top_wall_grain));
  g.push_back(grain(2.75, 2.2, 0.6, 0.5, top_wall_grain));
  g.push_back(grain(7.0, 7.0, 3.0, 0.5));
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, 10.0);
  params.top_mass = 1.0;  // pressure 0: only contact forces could move it
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  for (int k = 0; k < 10; ++k) {
    for (const auto& p : pair_records(sim)) {
      const bool wall_pair = g[static_cast<std::size_t>(p.id_first)].type != free_grain &&
                             g[static_cast<std::size_t>(p.id_second)].type != free_grain;
      EXPECT_FALSE(wall_pair) << "wall-wall pair " << p.id_first << "," << p.id_second << " in the list";
    }
    const auto f = host_rows(sim.state().grains.force);
    const auto t = host_rows(sim.state().grains.torque);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(norm2(f[i]), 0.0) << "wall grain " << i;
      EXPECT_EQ(norm2(t[i]), 0.0) << "wall grain " << i;
    }
    const WallState w = sim.walls();
    EXPECT_EQ(w.force_top[2], 0.0);
    EXPECT_EQ(w.force_bottom[2], 0.0);
    EXPECT_EQ(w.vz_top, 0.0);
    EXPECT_EQ(w.z_top, 0.6);
    sim.advance(10);
  }
}

// Every pair force enters its two grains with opposite signs: with no gravity and no drag the
// forces of all grains, free and wall, sum to zero up to rounding.
TEST(ForceBalance, AllGrainForcesSumToZero) {
  const int side = 5;
  std::vector<HostGrain> g;
  add_wall(g, side, 0.0, bottom_wall_grain);
  add_wall(g, side, 3.85, top_wall_grain);
  add_free_layers(g, side, 3, 0.95, 11);
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, side);
  params.pressure = 1e-2;  // keeps the packing confined (1e-3 lets the wall drift off)
  params.top_mass = side * side * mass_of(0.5);
  params.amplitude = 0.02;
  params.omega_vib = 0.5;
  Simulation sim = make_simulation(g, params, Damping::restitution, true);
  WallState w = sim.walls();
  w.vx_top = 0.05;
  sim.set_walls(w);
  double worst = 0;
  for (int k = 0; k < 40; ++k) {
    sim.advance(25);
    const auto f = host_rows(sim.state().grains.force);
    double pair_sum = 0;
    int touching = 0;
    for (const auto& p : pair_records(sim)) {
      pair_sum += norm(p.force);
      touching += p.touching();
    }
    ASSERT_GT(touching, 50);
    Vec3 total;
    for (const Vec3& fi : f) total += fi;
    // Each pair force is added once and subtracted once; only the per-grain summation order
    // rounds: |sum| <= ~(pairs) eps max|F| << 1e-12 of the sum of pair-force magnitudes.
    EXPECT_LT(norm(total), 1e-12 * pair_sum) << "sample " << k;
    worst = std::max(worst, norm(total) / pair_sum);
    // And the wall forces are consistent with it: sum over free grains = -(walls).
    const WallState ws = sim.walls();
    Vec3 free_sum;
    for (std::size_t i = 2 * side * side; i < f.size(); ++i) free_sum += f[i];
    EXPECT_NEAR(free_sum.z, -(ws.force_top[2] + ws.force_bottom[2]), 1e-12 * pair_sum);
    EXPECT_NEAR(free_sum.x, -(ws.force_top[0] + ws.force_bottom[0]), 1e-12 * pair_sum);
  }
  std::printf("[ info ] force balance: max |sum F| / sum |F_pair| = %.2e\n", worst);
}

// advance(n) shares one pass over the grains between each step's second half-kick and the
// next step's first (finish_kick_drift_predict) and has the kick do the near pairs' test;
// advance(1) does neither. The same steps in one call or one at a time give the same bits,
// through near-pair walks and builds, a neighbour rebuild, gravity, drag, a vibrated bottom
// wall and a top wall under load.
TEST(StepLoop, OneCallOfManyStepsIsManyCallsOfOne) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const int side = 5;
  std::vector<HostGrain> g;
  add_wall(g, side, 0.0, bottom_wall_grain);
  add_wall(g, side, 3.85, top_wall_grain);
  add_free_layers(g, side, 3, 0.95, 13);
  for (std::size_t i = 2 * side * side; i < g.size(); ++i)
    for (int c = 0; c < 3; ++c) g[i].velocity[c] *= 3.0;  // a neighbour rebuild within the run
  SystemParams params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, side);
  params.pressure = 1e-2;
  params.top_mass = side * side * mass_of(0.5);
  params.amplitude = 0.02;
  params.omega_vib = 0.5;
  params.gravity[2] = -0.01;
  params.drag = 0.01;
  const auto start = [&] {
    Simulation sim = make_simulation(g, params, Damping::restitution, true);
    WallState w = sim.walls();
    w.vx_top = 0.05;
    sim.set_walls(w);
    return sim;
  };
  Simulation one_call = start(), each_step = start();
  const int steps = 400;
  one_call.advance(7);
  one_call.advance(1);
  one_call.advance(steps - 8);
  for (int k = 0; k < steps; ++k) each_step.advance(1);
  EXPECT_GT(one_call.neighbors().rebuilds(), 1);
  if (host_kernels()) {
    EXPECT_GT(one_call.neighbors().contacts().near.builds, 2);
    EXPECT_GT(one_call.neighbors().contacts().near.walks, 100);
  }
  const Grains& a = one_call.state().grains;
  const Grains& b = each_step.state().grains;
  for (const auto& [name, va, vb] :
       {std::make_tuple("position", a.position, b.position), std::make_tuple("velocity", a.velocity, b.velocity),
        std::make_tuple("omega", a.omega, b.omega), std::make_tuple("force", a.force, b.force),
        std::make_tuple("torque", a.torque, b.torque)}) {
    const auto ra = host_rows(va), rb = host_rows(vb);
    ASSERT_EQ(ra.size(), rb.size());
    for (std::size_t i = 0; i < ra.size(); ++i) {
      ASSERT_EQ(ra[i].x, rb[i].x) << name << " of grain " << i;
      ASSERT_EQ(ra[i].y, rb[i].y) << name << " of grain " << i;
      ASSERT_EQ(ra[i].z, rb[i].z) << name << " of grain " << i;
    }
  }
  const WallState wa = one_call.walls(), wb = each_step.walls();
  EXPECT_EQ(wa.z_top, wb.z_top);
  EXPECT_EQ(wa.vz_top, wb.vz_top);
  EXPECT_EQ(wa.force_top[2], wb.force_top[2]);
  EXPECT_EQ(wa.force_bottom[2], wb.force_bottom[2]);
}

}  // namespace
}  // namespace tremor
