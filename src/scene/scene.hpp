#pragma once
// Scene builders: host-side descriptions of grains and walls (plain data; to_state of
// src/engine/state_transfer.hpp turns one into a device State).
// Grain order within a system: bottom-wall grains, top-wall grains, free grains; the id of
// a grain is its index at construction and never changes.
#include <cstdint>
#include <vector>

#include "kernels/state/grain_type.hpp"
#include "kernels/state/system_params.hpp"
#include "src/config/config.hpp"

namespace tremor {

struct HostGrain {
  double position[3] = {0, 0, 0};
  double velocity[3] = {0, 0, 0};
  double omega[3] = {0, 0, 0};
  double radius = 0.5;
  double mass = 0;  // 0: computed from the density as rho pi D^3 / 6
  int type = free_grain;
};

struct HostScene {
  std::vector<HostGrain> grains;  // in the order above
  SystemParams params;            // ranges are filled by to_state()
  WallState walls;
  double density = 1.0;
};

// Walls and a random non-overlapping insertion at prepare.initial_fraction (physics.md 3).
HostScene build_scene(const Config& config);

// System parameters from the config for the shear phase (drive on, no drag).
SystemParams shear_params(const Config& config);

// The mass of a grain of radius R and density rho: rho (4/3) pi R^3.
double sphere_mass(double radius, double density);

// Deterministic random numbers that do not depend on the standard library's distributions.
class Random {
 public:
  explicit Random(std::uint64_t seed);
  double uniform();                      // [0, 1)
  double uniform(double lo, double hi);  // [lo, hi)
  std::uint64_t next();

 private:
  std::uint64_t s_[4];
};

}  // namespace tremor
