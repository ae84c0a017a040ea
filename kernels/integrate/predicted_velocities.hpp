#pragma once
#include "kernels/launch.hpp"
#include "kernels/types.hpp"

namespace tremor {

// Velocities the pair kernel uses for damping and sliding, predicted at the force's time
// level from the previous step's forces: v + dt/2 F/m, and R (w + dt/2 T/I) (the rotational
// part enters a contact only as R w). Computed once per grain and step instead of once per
// pair end (docs/performance.md, "Per-core optimisation"). Wall grains: 1/m = 1/I = 0.
struct PredictedVelocities {
  DeviceView<double* [3]> v;   // v + (dt/2 / m) F
  DeviceView<double* [3]> rw;  // R (w + (dt/2 / I) T)

  void resize(int n) {
    if (static_cast<int>(v.extent(0)) == n && v.is_allocated()) return;
    v = detail::make_view<DeviceView<double* [3]>>("predicted_velocity", n);
    rw = detail::make_view<DeviceView<double* [3]>>("predicted_surface_spin", n);
  }
};

}  // namespace tremor
