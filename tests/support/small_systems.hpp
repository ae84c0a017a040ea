#pragma once
// Small hand-built systems for the physics tests: a few grains in a big periodic cell,
// optionally with wall grains, no external load.
#include <vector>

#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/kernel_sets.hpp"

namespace tremor::testing {

inline SystemParams contact_params(Damping mode, double e_or_gamma, double mu, double dt, double L = 20.0) {
  SystemParams p;
  p.L = L;
  p.pressure = 0;
  p.top_mass = 1;
  p.wall_diameter = 1;
  p.dt = dt;
  p.contact.kn = 1.0;
  p.contact.kt = 2.0 / 7.0;
  p.contact.damping = mode == Damping::restitution ? restitution_damping(e_or_gamma) : e_or_gamma;
  p.contact.gammat_over_gamman = 0.5;
  p.contact.friction = mu;
  return p;
}

inline HostGrain grain(double x, double y, double z, double radius, int type = free_grain) {
  HostGrain g;
  g.position[0] = x;
  g.position[1] = y;
  g.position[2] = z;
  g.radius = radius;
  g.type = type;
  return g;
}

// grains must be ordered bottom-wall, top-wall, free.
// near_skin: of the pair kernel's near pairs (ContactList::NearPairs; 0 = every listed pair).
inline Simulation make_simulation(const std::vector<HostGrain>& grains, const SystemParams& params, Damping mode,
                                  bool friction, double skin = 0.3, double near_skin = default_near_skin) {
  HostScene scene;
  scene.grains = grains;
  scene.params = params;
  scene.walls.z_bottom_mean = 0;
  scene.walls.z_top = 1e3;
  for (const HostGrain& g : grains) {
    if (g.type == bottom_wall_grain) scene.walls.z_bottom_mean = scene.walls.z_bottom = g.position[2];
    if (g.type == top_wall_grain) scene.walls.z_top = g.position[2];
  }
  Simulation sim(to_state(scene), mode, friction, skin, KernelChoice::specialised, near_skin, kernels());
  sim.initialize();
  return sim;
}

}  // namespace tremor::testing
