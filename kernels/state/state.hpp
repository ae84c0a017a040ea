#pragma once
// The whole device state of one or more independent systems: grains, per-system parameters
// and wall state. Scene builders fill it; the step kernels advance it.
#include "kernels/state/grains.hpp"
#include "kernels/state/system_params.hpp"

namespace tremor {

struct State {
  Grains grains;
  int systems = 1;
  DeviceView<SystemParams*> params;
  DeviceView<WallState*> walls;
  // Host copies, refreshed explicitly (never inside the step loop).
  Kokkos::View<SystemParams*, HostSpace> params_host;
  Kokkos::View<WallState*, HostSpace> walls_host;

  void allocate_systems(int n) {
    systems = n;
    params = DeviceView<SystemParams*>("params", n);
    walls = DeviceView<WallState*>("walls", n);
    params_host = Kokkos::View<SystemParams*, HostSpace>("params_host", n);
    walls_host = Kokkos::View<WallState*, HostSpace>("walls_host", n);
  }
  void upload_params() { Kokkos::deep_copy(params, params_host); }
  void upload_walls() { Kokkos::deep_copy(walls, walls_host); }
  void download_walls() { Kokkos::deep_copy(walls_host, walls); }
};

}  // namespace tremor
