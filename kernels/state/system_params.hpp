#pragma once
// Per-system parameters and wall state, held in device arrays indexed by system id so
// that many independent systems can later share one kernel launch (ensembles). Plain structs
// (no Kokkos): host code reads and writes them too (scenes, packing files).
#include "kernels/contact/hooke_params.hpp"

namespace tremor {

struct SystemParams {
  double L = 10;             // periodic side in x and y
  double pressure = 0;       // p: external load on the top wall is -p L^2
  double wall_speed = 0;     // imposed top-wall x velocity
  double amplitude = 0;      // bottom wall z_b(t) = z_b0 + A sin(omega_vib t)
  double omega_vib = 0;      // 2 pi f
  double top_mass = 1;       // M_top
  double wall_diameter = 1;  // wall-grain diameter: gap H = z_top - z_bottom_mean - wall_diameter
  double gravity[3] = {0, 0, 0};
  double drag = 0;  // viscous drag rate on free grains (preparation only)
  double dt = 0;
  HookeHistoryParams contact;
  int grain_begin = 0, grain_end = 0;    // every grain of the system
  int bottom_begin = 0, bottom_end = 0;  // bottom-wall grains
  int top_begin = 0, top_end = 0;        // top-wall grains
  int free_begin = 0, free_end = 0;      // free grains
};

// `physics` with the grain ranges of `layout`: the ranges belong to the state's layout,
// not to the physics, so replacing a system's parameters keeps them.
inline SystemParams with_grain_ranges_of(const SystemParams& layout, SystemParams physics) {
  physics.grain_begin = layout.grain_begin;
  physics.grain_end = layout.grain_end;
  physics.bottom_begin = layout.bottom_begin;
  physics.bottom_end = layout.bottom_end;
  physics.top_begin = layout.top_begin;
  physics.top_end = layout.top_end;
  physics.free_begin = layout.free_begin;
  physics.free_end = layout.free_end;
  return physics;
}

struct WallState {
  double time = 0;           // time since the drive started (phase clock)
  double z_bottom_mean = 0;  // bottom-wall grain-centre height about which it vibrates
  double z_bottom = 0, vz_bottom = 0;
  double z_top = 0, vz_top = 0, vx_top = 0;
  double force_top[3] = {0, 0, 0};     // contact force of the grains on the top wall
  double force_bottom[3] = {0, 0, 0};  // and on the bottom wall
  double strain = 0;                   // accumulated integral of vx_top / gap dt
};

}  // namespace tremor
