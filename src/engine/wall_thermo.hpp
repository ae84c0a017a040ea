#pragma once
// A thermo row from one system's wall state (time, strain, wall heights and forces,
// mu_wall) and its grain sums (kernels/sample/thermo.hpp), for Simulation::thermo and
// Ensemble::thermo; the wall columns are also those of a sample row.
#include <cstdint>

#include "kernels/sample/thermo.hpp"
#include "kernels/state/system_params.hpp"
#include "src/io/run_file.hpp"

namespace tremor {

// mu_wall = -F_x / F_z of the grains on the top wall: they push it up (F_z > 0) and,
// sheared in +x, drag it back (F_x < 0). 0 while nothing touches it.
inline double wall_friction(const WallState& w) { return w.force_top[2] != 0 ? -w.force_top[0] / w.force_top[2] : 0.0; }

// The columns every time-series row shares: step, time, strain, wall heights and forces.
template <class Row>
void set_wall_columns(Row& r, std::int64_t step, const WallState& w) {
  r.step = step;
  r.time = w.time;
  r.strain = w.strain;
  r.z_top = w.z_top;
  r.z_bottom = w.z_bottom;
  for (int a = 0; a < 3; ++a) {
    r.force_top[a] = w.force_top[a];
    r.force_bottom[a] = w.force_bottom[a];
  }
}

inline ThermoRecord thermo_record(std::int64_t step, const WallState& w, const ThermoSums& sums, std::int64_t rebuilds) {
  ThermoRecord r;
  set_wall_columns(r, step, w);
  r.mu_wall = wall_friction(w);
  r.ke_translational = sums.ke_translational;
  r.ke_rotational = sums.ke_rotational;
  r.contacts = sums.contacts;
  r.max_overlap = sums.max_overlap;
  r.rebuilds = rebuilds;
  return r;
}

}  // namespace tremor
