#pragma once
// Numerical constants of the kernels and of the host code that computes with them (no
// Kokkos: host-only code includes this too).

namespace tremor {

inline constexpr double pi = 3.14159265358979323846;

}  // namespace tremor
