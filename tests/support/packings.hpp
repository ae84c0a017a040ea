#pragma once
// Packings between two walls for the measurement tests: a dense random packing a few
// hundred steps in, and a scene compressed under its pressure
// until static (the preparation of src/engine/preparation.cpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/kernel_sets.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor::testing {

// The grains of a dense random packing between two walls in a cell of side `side` (6 by
// default): 2 x side^2 wall grains (radius 0.5, jittered, at z = -0.5 and, for 7 layers,
// 7.3), then `layers` layers of side^2 free grains (radius 0.46 to 0.54) with random
// velocities (a small shear in x) and spins.
// radius_spread: the free grains' radii are uniform in 0.5 +- radius_spread (0: all 0.5,
// with the same random sequence).
inline std::vector<HostGrain> wall_packing_grains(Random& rng, int side = 6, int layers = 7,
                                                  double radius_spread = 0.04) {
  std::vector<HostGrain> g;
  const double top = 7.3 + (layers - 7) * 0.97;  // 7.3 exactly for 7 layers
  for (int type : {bottom_wall_grain, top_wall_grain})
    for (int iy = 0; iy < side; ++iy)
      for (int ix = 0; ix < side; ++ix)
        g.push_back(grain(ix + 0.5 + rng.uniform(-0.2, 0.2), iy + 0.5 + rng.uniform(-0.2, 0.2),
                          type == bottom_wall_grain ? -0.5 : top, 0.5, type));
  for (int iz = 0; iz < layers; ++iz)
    for (int iy = 0; iy < side; ++iy)
      for (int ix = 0; ix < side; ++ix) {
        HostGrain h =
            grain(ix + 0.5, iy + 0.5, 0.45 + iz * 0.97, rng.uniform(0.5 - radius_spread, 0.5 + radius_spread));
        for (int c = 0; c < 3; ++c) {
          h.velocity[c] = rng.uniform(-0.05, 0.05) + (c == 0 ? 0.01 * iz : 0.0);
          h.omega[c] = rng.uniform(-0.05, 0.05);
        }
        g.push_back(h);
      }
  return g;
}

// That packing (L = 6), a few hundred steps in so that contacts carry normal and
// tangential forces.
inline Simulation random_packing(std::uint64_t seed) {
  Random rng(seed);
  const double L = 6.0;
  const std::vector<HostGrain> g = wall_packing_grains(rng);
  auto params = contact_params(Damping::restitution, 0.5, 0.5, 0.02, L);
  params.pressure = 1e-2;
  Simulation sim = make_simulation(g, params, Damping::restitution, true, 0.3);
  sim.advance(200);
  return sim;
}

// The scene of `config` (tremor::build_scene) compressed under drive.pressure with the
// preparation drag, no shear and no vibration, as `tremor run` prepares it: advanced in
// blocks of `every` steps until KE / (N p d^3) < prepare.ke_tolerance and
// |vz_top| t_p < prepare.wall_speed_tolerance. Throws std::runtime_error after
// prepare.max_steps. `steps` receives the steps taken.
inline Simulation compressed_packing(const Config& config, std::int64_t every, std::int64_t* steps = nullptr) {
  const bool friction = config.contact.friction > 0;
  Simulation sim(to_state(build_scene(config)), config.contact.damping, friction, config.neighbor.skin,
                 KernelChoice::specialised, config.neighbor.near_skin, kernels());
  const DerivedConfig& d = config.derived;
  SystemParams prep = shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / d.inertial_time;
  sim.set_params(prep);
  sim.initialize();
  const double ke_scale = std::max(sim.free_grains(), 1) * d.pressure;
  std::int64_t done = 0;
  for (;;) {
    sim.advance(every);
    done += every;
    const ThermoRecord r = sim.thermo();
    if (r.ke_translational / ke_scale < config.prepare.ke_tolerance &&
        std::fabs(sim.walls().vz_top) * d.inertial_time < config.prepare.wall_speed_tolerance)
      break;
    if (done >= config.prepare.max_steps)
      throw std::runtime_error("compressed_packing: not settled after " + std::to_string(done) + " steps");
  }
  if (steps != nullptr) *steps = done;
  return sim;
}

}  // namespace tremor::testing
