#pragma once
// The rows of a run's time series: a thermo row (/thermo of run.h5, every
// output.thermo_every steps) and a sample (/samples, every sample.every shear steps),
// and how they are made from one system's wall state (time, strain, wall heights and
// forces, mu_wall), its grain sums (kernels/sample/sample_data.hpp) and its layer profile
// (src/observables/layer_profile.hpp). Simulation::thermo and Ensemble::thermo make thermo
// rows; the run file writers (src/io) write both.
#include <cstdint>
#include <utility>

#include "kernels/sample/sample_data.hpp"
#include "kernels/state/system_params.hpp"
#include "src/observables/layer_profile.hpp"

namespace tremor {

// One thermo sample (every output.thermo_every steps). Forces are the total contact forces
// exerted by grains on each wall (the top-wall external load -p L^2 is not included).
struct ThermoRecord {
  std::int64_t step = 0;  // the run's step index (ShearStart, src/io/run_file.hpp)
  double time = 0;        // the run's time (ShearStart)
  double strain = 0;
  double z_top = 0;     // top-wall grain-centre height
  double z_bottom = 0;  // bottom-wall grain-centre height
  double force_top[3] = {0, 0, 0};
  double force_bottom[3] = {0, 0, 0};
  double mu_wall = 0;           // -F_x / F_z on the top wall, instantaneous
  double ke_translational = 0;  // free grains only
  double ke_rotational = 0;
  std::int64_t contacts = 0;  // touching pairs (overlap > 0), wall contacts included
  double max_overlap = 0;     // max overlap / mean diameter of the pair
  std::int64_t rebuilds = 0;  // neighbour-list rebuilds so far
  int phase = 0;              // 0 = preparation, 1 = shear
};

// One sample: the run's step and time (ShearStart, src/io/run_file.hpp), the walls and the
// layer profile.
struct SampleRecord {
  std::int64_t step = 0;  // time-step index from the start of the run
  double time = 0;        // time since the start of the run
  double strain = 0;
  double z_top = 0;                    // top-wall grain-centre height
  double z_bottom = 0;                 // bottom-wall grain-centre height
  double force_top[3] = {0, 0, 0};     // contact force of the grains on the top wall
  double force_bottom[3] = {0, 0, 0};  // and on the bottom wall
  LayerProfile profile;                // derive(): the writer's K layers plus the bulk
};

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

inline ThermoRecord thermo_record(std::int64_t step, const WallState& w, const ThermoSums& sums,
                                  std::int64_t rebuilds) {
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

// The record of a sample at `step` with wall state `walls` (time, strain, heights, forces);
// its time is the drive clock's, to which the run adds the shear start's time.
inline SampleRecord sample_record(std::int64_t step, const WallState& walls, LayerProfile profile) {
  SampleRecord r;
  set_wall_columns(r, step, walls);
  r.profile = std::move(profile);
  return r;
}

}  // namespace tremor
