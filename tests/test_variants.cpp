// Kernel variants (kernels/contact/variant.hpp) change no physics: each scene runs once with
// the variant the Simulation picks and once with the general kernels forced
// (KernelChoice::general), and the final states are compared. The variants skip loads,
// stores and arithmetic whose results are known (zero torques, unchanged history) and
// compute what is left with the same expressions in the same order,
// so the tolerance is exact equality, every component of every grain: positions,
// velocities, angular velocities, forces, torques, the tangential history and the walls.
// (A torque of the general path is -0.0 where the frictionless variant keeps +0.0; == treats
// them as equal, and omega + (-0.0) is omega bit for bit, so nothing downstream differs.)
#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/kernel_sets.hpp"

namespace tremor {
namespace {

// A small sheared, vibrated cell with gravity (as tests/backend_trajectory_fixture.cpp):
// 300 free grains, L = 5, random initial velocities and spins.
Config small_cell(double friction, SizeDistribution distribution, Damping damping = Damping::restitution) {
  Config c;
  c.grains.count = 300;
  c.grains.distribution = distribution;
  c.cell.L = 5;
  c.contact.friction = friction;
  c.contact.damping = damping;
  if (damping == Damping::lammps) {
    c.contact.gamma_n = 0.1;
  }
  c.drive.pressure = 1e-3;
  c.drive.wall_speed = 0.05;
  c.drive.gamma = 3;
  c.drive.amplitude = 0.1;
  c.drive.gravity = {0, 0, -0.05};
  c.time.steps = 1500;
  c.seed = 7;
  resolve(c);
  return c;
}

HostScene moving_scene(const Config& c) {
  HostScene scene = build_scene(c);
  Random rng(11);
  for (HostGrain& g : scene.grains)
    if (g.type == free_grain)
      for (int a = 0; a < 3; ++a) {
        g.velocity[a] = rng.uniform(-0.05, 0.05);
        g.omega[a] = rng.uniform(-0.05, 0.05);
      }
  scene.walls.vx_top = c.derived.wall_speed;
  return scene;
}

Simulation simulation(const Config& c, const HostScene& scene, KernelChoice kernels) {
  Simulation sim(to_state(scene), c.contact.damping, c.contact.friction > 0, c.neighbor.skin, kernels,
                 c.neighbor.near_skin, testing::kernels());
  sim.initialize();
  return sim;
}

std::vector<double> rows(const DeviceView<double* [3]>& v) {
  auto h = Kokkos::create_mirror_view_and_copy(HostSpace(), v);
  return std::vector<double>(h.data(), h.data() + h.size());
}

struct Final {
  std::vector<double> x, v, w, f, t;
  std::vector<ContactHistoryEntry> history;
  WallState walls;
  ThermoRecord thermo;
};

Final final_state(Simulation& sim) {
  Final s;
  const Grains& g = sim.state().grains;
  s.x = rows(g.position);
  s.v = rows(g.velocity);
  s.w = rows(g.omega);
  s.f = rows(g.force);
  s.t = rows(g.torque);
  s.history = sim.contact_history();
  s.walls = sim.walls();
  s.thermo = sim.thermo();
  return s;
}

// Index of the first component where a and b differ, or -1.
long first_difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!(a[k] == b[k])) return static_cast<long>(k);
  return -1;
}

void expect_identical(const Final& a, const Final& b) {
  EXPECT_EQ(first_difference(a.x, b.x), -1) << "positions";
  EXPECT_EQ(first_difference(a.v, b.v), -1) << "velocities";
  EXPECT_EQ(first_difference(a.w, b.w), -1) << "angular velocities";
  EXPECT_EQ(first_difference(a.f, b.f), -1) << "forces";
  EXPECT_EQ(first_difference(a.t, b.t), -1) << "torques";
  ASSERT_EQ(a.history.size(), b.history.size()) << "pairs with a tangential history";
  for (std::size_t k = 0; k < a.history.size(); ++k) {
    EXPECT_EQ(a.history[k].id_a, b.history[k].id_a);
    EXPECT_EQ(a.history[k].id_b, b.history[k].id_b);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(a.history[k].shear[c], b.history[k].shear[c]) << "pair " << k;
  }
  EXPECT_EQ(a.walls.z_top, b.walls.z_top);
  EXPECT_EQ(a.walls.vz_top, b.walls.vz_top);
  EXPECT_EQ(a.walls.strain, b.walls.strain);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(a.walls.force_top[c], b.walls.force_top[c]);
    EXPECT_EQ(a.walls.force_bottom[c], b.walls.force_bottom[c]);
  }
  EXPECT_EQ(a.thermo.contacts, b.thermo.contacts);
  EXPECT_EQ(a.thermo.rebuilds, b.thermo.rebuilds);
}

// Runs the scene with the chosen variant and with the general kernels; checks that the
// variant is the expected one, that the run did something (contacts, rebuilds, forces), and
// that the two final states are identical.
Final compare_with_general(const Config& c, const std::string& expected_variant) {
  const HostScene scene = moving_scene(c);
  Simulation variant = simulation(c, scene, KernelChoice::specialised);
  Simulation general = simulation(c, scene, KernelChoice::general);
  EXPECT_EQ(variant.kernel_variant(), expected_variant);
  EXPECT_EQ(general.kernel_variant(), "general");
  variant.advance(c.derived.shear_steps);
  general.advance(c.derived.shear_steps);
  const Final a = final_state(variant), b = final_state(general);
  EXPECT_GT(a.thermo.contacts, 100);
  EXPECT_GT(a.thermo.rebuilds, 1);
  expect_identical(a, b);
  return a;
}

TEST(KernelVariants, FrictionlessSkipsTheAngularWorkWithTheSameTrajectory) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const Config c = small_cell(0.0, SizeDistribution::uniform);
  const Final a = compare_with_general(c, "frictionless");
  // No torque ever acts: every torque is zero and every grain keeps its initial spin.
  for (double t : a.t) EXPECT_EQ(t, 0.0);
  Simulation fresh = simulation(c, moving_scene(c), KernelChoice::specialised);
  EXPECT_EQ(first_difference(a.w, rows(fresh.state().grains.omega)), -1);
  EXPECT_TRUE(a.history.empty());
}

TEST(KernelVariants, FrictionlessMonodisperseCellSkipsTheAngularWorkAlone) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  compare_with_general(small_cell(0.0, SizeDistribution::monodisperse), "frictionless");
}

TEST(KernelVariants, FrictionalScenesRunTheGeneralKernels) {
  for (const SizeDistribution d : {SizeDistribution::uniform, SizeDistribution::monodisperse}) {
    const Config c = small_cell(0.5, d);
    Simulation sim = simulation(c, moving_scene(c), KernelChoice::specialised);
    EXPECT_EQ(sim.kernel_variant(), "general");
  }
}

}  // namespace
}  // namespace tremor
