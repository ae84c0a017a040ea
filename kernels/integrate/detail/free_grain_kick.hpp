#pragma once
// The free grains' part of kick_drift_predict (kernels/integrate/verlet.hpp) on host
// backends, as one SIMD loop over a contiguous range of them: a system's free grains are
// one block of the State. Wall grains (a tenth of the paper cell) keep the per-grain
// kernel. The expressions are kick_drift_predict's, in its order, so the results are the
// same bits. Measurements: docs/performance.md, "Vectorised pair batches".
#include <cstdint>

#include "kernels/contact/detail/pair_batch.hpp"  // TREMOR_HOST_SIMD, TREMOR_SIMD_LOOP, row3
#include "kernels/types.hpp"

namespace tremor {
namespace detail {

// Grains per call: the squared displacements wait in a stack array of this size.
inline constexpr int free_kick_chunk = 256;

// Raw host arrays ([n][3] views are LayoutRight: component c of grain i at 3 i + c).
struct FreeKickArrays {
  double* x = nullptr;
  double* v = nullptr;
  double* w = nullptr;
  double* f = nullptr;
  double* t = nullptr;
  double* pv = nullptr;
  double* prw = nullptr;
  const double* inv_m = nullptr;
  const double* inv_i = nullptr;
  const double* rad = nullptr;
  const double* x_build = nullptr;  // null: no neighbour build yet
};

KOKKOS_FORCEINLINE_FUNCTION void put_row3(double* a, std::int64_t i, const Vec3& v) {
  a[3 * i] = v.x;
  a[3 * i + 1] = v.y;
  a[3 * i + 2] = v.z;
}

// Half-kick, drift and predicted velocities of free grains [begin, end) (at most
// free_kick_chunk of them) of a system with time step dt; their forces (and torques) are
// zeroed. Returns the largest squared displacement from x_build (0 without a build).
template <bool Angular>
TREMOR_HOST_SIMD double kick_drift_free_grains(const FreeKickArrays& a, std::int64_t begin, std::int64_t end,
                                               double dt) {
  double* __restrict x = a.x;
  double* __restrict v = a.v;
  double* __restrict w = a.w;
  double* __restrict f = a.f;
  double* __restrict t = a.t;
  double* __restrict pv = a.pv;
  double* __restrict prw = a.prw;
  const double* __restrict inv_m = a.inv_m;
  const double* __restrict inv_i = a.inv_i;
  const double* __restrict rad = a.rad;
  const double* __restrict x0 = a.x_build;
  const bool built = x0 != nullptr;
  double d2[free_kick_chunk];
  const std::int64_t n = end - begin;
  TREMOR_SIMD_LOOP
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t i = begin + k;
    const double im = inv_m[i];
    const Vec3 fi = row3(f, i);
    Vec3 xi = row3(x, i), vi = row3(v, i);
    const double hm = 0.5 * dt * im;
    vi += fi * hm;
    xi += vi * dt;
    put_row3(x, i, xi);
    put_row3(v, i, vi);
    const double hdt = 0.5 * dt;
    put_row3(pv, i, vi + fi * (hdt * im));  // Predictor's expression
    put_row3(f, i, Vec3{});
    if constexpr (Angular) {
      const double ii = inv_i[i];
      const Vec3 ti = row3(t, i);
      Vec3 wi = row3(w, i);
      wi += ti * (0.5 * dt * ii);
      put_row3(w, i, wi);
      put_row3(prw, i, (wi + ti * (hdt * ii)) * rad[i]);
      put_row3(t, i, Vec3{});
    }
  }
  if (!built) return 0;
  TREMOR_SIMD_LOOP
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t i = begin + k;
    const double dx = x[3 * i] - x0[3 * i], dy = x[3 * i + 1] - x0[3 * i + 1], dz = x[3 * i + 2] - x0[3 * i + 2];
    d2[k] = dx * dx + dy * dy + dz * dz;
  }
  double largest = 0;
  for (std::int64_t k = 0; k < n; ++k)
    if (d2[k] > largest) largest = d2[k];
  return largest;
}

}  // namespace detail
}  // namespace tremor
