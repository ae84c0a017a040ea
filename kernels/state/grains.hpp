#pragma once
// Device state of all grains, free and wall, as a structure of arrays. Wall grains are
// rigid: they carry the wall's motion, do not rotate and never interact with each other.
#include "kernels/state/grain_type.hpp"
#include "kernels/types.hpp"

namespace tremor {

struct Grains {
  int count = 0;
  DeviceView<double* [3]> position;  // wrapped into [0, L) in x and y at each rebuild
  DeviceView<double* [3]> velocity;
  DeviceView<double* [3]> omega;  // angular velocity
  DeviceView<double* [3]> force;
  DeviceView<double* [3]> torque;
  DeviceView<double*> radius;
  DeviceView<double*> mass;
  DeviceView<double*> inv_mass;     // 0 for wall grains: m_eff = m_grain against walls
  DeviceView<double*> inv_inertia;  // 1 / ((2/5) m R^2); 0 for wall grains
  DeviceView<int*> id;              // permanent identity, survives any reordering
  DeviceView<int*> type;            // GrainType
  DeviceView<int*> system;          // index into the per-system arrays

  void allocate(int n) {
    count = n;
    position = decltype(position)("position", n);
    velocity = decltype(velocity)("velocity", n);
    omega = decltype(omega)("omega", n);
    force = decltype(force)("force", n);
    torque = decltype(torque)("torque", n);
    radius = decltype(radius)("radius", n);
    mass = decltype(mass)("mass", n);
    inv_mass = decltype(inv_mass)("inv_mass", n);
    inv_inertia = decltype(inv_inertia)("inv_inertia", n);
    id = decltype(id)("id", n);
    type = decltype(type)("type", n);
    system = decltype(system)("system", n);
  }
};

}  // namespace tremor
