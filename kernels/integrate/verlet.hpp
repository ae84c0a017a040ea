#pragma once
// Velocity Verlet for free grains, translation and rotation (spheres: no orientation).
// Forces are evaluated with the half-step velocity, as LAMMPS fix nve/sphere does.
#include "kernels/state/state.hpp"

namespace tremor {

inline void integrate_first_half(const State& state) {
  const Grains& g = state.grains;
  auto x = g.position, v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  Kokkos::parallel_for(
      "tremor::verlet_first_half", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        if (type(i) != free_grain) return;
        const double dt = params(sys(i)).dt;
        const double hm = 0.5 * dt * inv_m(i), hi = 0.5 * dt * inv_i(i);
        for (int a = 0; a < 3; ++a) {
          v(i, a) += hm * f(i, a);
          x(i, a) += dt * v(i, a);
          w(i, a) += hi * t(i, a);
        }
      });
}

inline void integrate_second_half(const State& state) {
  const Grains& g = state.grains;
  auto v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  Kokkos::parallel_for(
      "tremor::verlet_second_half", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        if (type(i) != free_grain) return;
        const double dt = params(sys(i)).dt;
        const double hm = 0.5 * dt * inv_m(i), hi = 0.5 * dt * inv_i(i);
        for (int a = 0; a < 3; ++a) {
          v(i, a) += hm * f(i, a);
          w(i, a) += hi * t(i, a);
        }
      });
}

}  // namespace tremor
