#pragma once
// The arithmetic of velocity Verlet for one grain (docs/physics.md, "Integration"), the one
// expression per quantity that both kernel sets call: the portable per-grain kernels
// (kernels/integrate/verlet.hpp) and the host-tuned SIMD loops
// (kernels/integrate/detail/free_grains.hpp). The operation order inside each is part of the
// results' bits.
#include "kernels/types.hpp"

namespace tremor {

// v + (dt/2) F / m: the half-kick of velocity Verlet. With the forces of the step before it
// is also the velocity predicted at the force's time level (PredictedVelocities), and with
// (w, T, 1/I) the rotational half-kick.
KOKKOS_FORCEINLINE_FUNCTION Vec3 half_kick(const Vec3& v, const Vec3& f, double dt, double inv_m) {
  return v + f * (0.5 * dt * inv_m);
}

// x + dt v: the drift.
KOKKOS_FORCEINLINE_FUNCTION Vec3 drift(const Vec3& x, const Vec3& v, double dt) { return x + v * dt; }

// The contact force F of a free grain of mass m and velocity v plus its body forces:
// gravity m g and the preparation's drag -drag m v.
KOKKOS_FORCEINLINE_FUNCTION Vec3 with_body_forces(const Vec3& f, const Vec3& v, const Vec3& gravity, double m,
                                                  double drag) {
  return f + (gravity * m - v * (drag * m));
}

}  // namespace tremor
