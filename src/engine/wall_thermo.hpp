#pragma once
// The wall part of a thermo row (time, strain, wall heights and forces, mu_wall) from one
// system's wall state; Simulation::thermo and Ensemble::thermo add the grain sums.
#include <cstdint>

#include "kernels/state/system_params.hpp"
#include "src/io/run_file.hpp"

namespace tremor {

// mu_wall = -F_x / F_z of the grains on the top wall: they push it up (F_z > 0) and,
// sheared in +x, drag it back (F_x < 0). 0 while nothing touches it.
inline double wall_friction(const WallState& w) { return w.force_top[2] != 0 ? -w.force_top[0] / w.force_top[2] : 0.0; }

inline ThermoRecord wall_thermo(const WallState& w, std::int64_t step) {
  ThermoRecord r;
  r.step = step;
  r.time = w.time;
  r.strain = w.strain;
  r.z_top = w.z_top;
  r.z_bottom = w.z_bottom;
  for (int a = 0; a < 3; ++a) {
    r.force_top[a] = w.force_top[a];
    r.force_bottom[a] = w.force_bottom[a];
  }
  r.mu_wall = wall_friction(w);
  return r;
}

}  // namespace tremor
