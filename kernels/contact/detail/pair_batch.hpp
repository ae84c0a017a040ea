#pragma once
// The host pair kernel's contact law, vectorised over pairs. A half-list row holds about
// five partners, of which about a third touch: too few to fill a vector. So the kernel
// (HostPairForceKernel, kernels/contact/detail/host_pair_forces.hpp) tests each listed
// pair for contact as it walks the rows, queues the touching ones of consecutive rows of
// one schedule item into a PairBatch, and evaluate_pair_batch runs the law on a whole batch
// in one SIMD loop (gathers of the velocities and histories, the law without branches).
// The kernel then adds the batch's forces to the grains in the order the row loop used,
// which keeps every grain's sum bit for bit what it was. Measurements: docs/performance.md,
// "Vectorised pair batches".
#include <cstdint>
#include <cstring>

#include "kernels/contact/variant.hpp"
#include "kernels/types.hpp"

// TREMOR_HOST_SIMD marks a host function that GCC compiles three times, for AVX-512, AVX2
// and baseline x86-64, the loader picking the best one this processor has (function
// multiversioning: a portable binary that still uses wide vectors). The targets that
// compile the kernels get tremor_fp_model's flags (CMakeLists.txt): -ffp-contract=off, so
// that all three give the same bits (vector add, multiply, divide and square root round
// as the scalar ones do), and -fno-math-errno -fno-trapping-math, without which GCC does
// not vectorise the loops. Other compilers get a plain function.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__CUDACC__)
#define TREMOR_HOST_SIMD __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define TREMOR_HOST_SIMD
#endif

// A host function kept out of line, and one always inlined (GCC, Clang; plain functions
// elsewhere). For the host-tuned kernels' own code, which must not be marked for the device
// (it calls host lambdas).
#if defined(__GNUC__) && !defined(__CUDACC__)
#define TREMOR_NOINLINE __attribute__((noinline))
#define TREMOR_HOST_FORCEINLINE inline __attribute__((always_inline))
#else
#define TREMOR_NOINLINE
#define TREMOR_HOST_FORCEINLINE inline
#endif

// A hint to fetch the cache line of an address that a later load (read) or store (write)
// needs; nothing where the compiler has no such builtin.
#if defined(__GNUC__) && !defined(__CUDACC__)
#define TREMOR_PREFETCH_READ(address) __builtin_prefetch((address), 0)
#define TREMOR_PREFETCH_WRITE(address) __builtin_prefetch((address), 1)
#else
#define TREMOR_PREFETCH_READ(address) ((void)(address))
#define TREMOR_PREFETCH_WRITE(address) ((void)(address))
#endif

// No loop-carried dependence in the batch loop (its stores go to distinct pairs and
// batch slots). Not `omp simd`: that privatises the law's by-reference Vec3 locals into
// per-lane arrays before inlining, which stops the vectoriser.
#if defined(__GNUC__) && !defined(__clang__) && !defined(__CUDACC__)
#define TREMOR_SIMD_LOOP _Pragma("GCC ivdep")
#define TREMOR_UNROLL_2 _Pragma("GCC unroll 2")
#else
#define TREMOR_SIMD_LOOP
#define TREMOR_UNROLL_2
#endif

namespace tremor {
namespace detail {

inline constexpr int pair_batch_size = 128;

// The touching pairs of one batch, what the contact test found for them, and what the law
// leaves for the scatter. Every array the SIMD loop reads or writes has 8-byte elements,
// like its doubles: GCC picks the vector length from the narrowest type in the loop, and an
// int or a byte there would make it replicate the double work 2 or 8 times (and spill).
struct PairBatch {
  using Index = std::int64_t;
  int n = 0;
  Index i[pair_batch_size], j[pair_batch_size], p[pair_batch_size];  // grains and pair index
  // x_i - x_j, minimum image. |d|^2, R_i + R_j and R_j are recomputed from d, i and j in
  // the loop: fewer stores for each listed pair, most of which do not touch.
  double d[3][pair_batch_size];
  double f[3][pair_batch_size];   // force on i (j gets -f)
  double tt[3][pair_batch_size];  // n x F_t: i's torque is -R_i times its row sum
  double tj[3][pair_batch_size];  // torque on j, -R_j (n x F_t)
  double h[3][pair_batch_size];   // new history
};

// Raw host arrays of the kernel's views. [n][3] views are LayoutRight: component c of
// grain i is at 3 i + c.
struct PairArrays {
  const double* pv = nullptr;   // predicted velocities
  const double* prw = nullptr;  // predicted R w
  const double* inv_m = nullptr;
  const double* rad = nullptr;
  const double* shear = nullptr;  // pair histories, [pairs][3]
};

KOKKOS_FORCEINLINE_FUNCTION Vec3 row3(const double* a, std::int64_t i) {
  return {a[3 * i], a[3 * i + 1], a[3 * i + 2]};
}
KOKKOS_FORCEINLINE_FUNCTION void add_row3(double* a, std::int64_t i, const Vec3& v) {
  a[3 * i] += v.x;
  a[3 * i + 1] += v.y;
  a[3 * i + 2] += v.z;
}

// The contact law on every pair of b: fills b.f and, with angular work, b.tt, b.tj and
// b.h (the scatter stores the history: a store per pair here would be a scatter, which GCC
// does not vectorise). The same expressions as PairForceRows::row (pair_force_rows.hpp), so the same numbers.
// dt: the time step of the batch's system.
template <class Variant>
TREMOR_HOST_SIMD void evaluate_pair_batch(const PairArrays& a, const typename Variant::law& law, double dt,
                                          PairBatch& b) {
  using Law = typename Variant::law;
  // Locals, so that the loop sees no store that could change them.
  const double* __restrict pv = a.pv;
  const double* __restrict prw = a.prw;
  const double* __restrict inv_m = a.inv_m;
  const double* __restrict rad = a.rad;
  const double* __restrict shear = a.shear;
  const Law law_k = law;
  const int n = b.n;
  // Two vectors per iteration: two independent chains of the law's latency (square roots,
  // divides) for the core to overlap (docs/performance.md, "Where the time goes").
  TREMOR_SIMD_LOOP
  TREMOR_UNROLL_2
  for (int k = 0; k < n; ++k) {
    const PairBatch::Index i = b.i[k], j = b.j[k];
    const Vec3 delta{b.d[0][k], b.d[1][k], b.d[2][k]};
    const double rsq = norm2(delta);  // the expression the contact test used, so the same bits
    const double rj = rad[j];
    const double radsum = rad[i] + rj;
    const double eta_n = law_k.normal_damping(1.0 / (inv_m[i] + inv_m[j]));
    const Vec3 vrel = row3(pv, i) - row3(pv, j);
    Vec3 wsum, h;
    if constexpr (Variant::angular) {
      wsum = row3(prw, i) + row3(prw, j);
      h = row3(shear, b.p[k]);
    }
    const ContactForce cf = law_k.evaluate_damped(delta, rsq, radsum, vrel, wsum, eta_n, dt, h);
    b.f[0][k] = cf.force.x;
    b.f[1][k] = cf.force.y;
    b.f[2][k] = cf.force.z;
    if constexpr (Variant::angular) {
      const Vec3 tj = cf.torque_term * (-rj);
      b.tt[0][k] = cf.torque_term.x;
      b.tt[1][k] = cf.torque_term.y;
      b.tt[2][k] = cf.torque_term.z;
      b.tj[0][k] = tj.x;
      b.tj[1][k] = tj.y;
      b.tj[2][k] = tj.z;
      b.h[0][k] = h.x;
      b.h[1][k] = h.y;
      b.h[2][k] = h.z;
    }
  }
}

// A squared distance (>= 0, or NaN) as an integer that orders as the distances do: for
// non-negative doubles the order of the bit patterns is the order of the values, so a SIMD
// loop can take the largest with an integer max, which vectorises (a floating-point
// `a > b ? a : b` reduction does not, under IEEE rules). A NaN counts as the bits nan_as.
KOKKOS_FORCEINLINE_FUNCTION std::int64_t ordered_bits(double d2, std::int64_t nan_as) {
  std::int64_t b;
  std::memcpy(&b, &d2, sizeof b);
  return d2 != d2 ? nan_as : b;
}
KOKKOS_FORCEINLINE_FUNCTION double from_ordered_bits(std::int64_t b) {
  double d;
  std::memcpy(&d, &b, sizeof d);
  return d;
}
inline constexpr std::int64_t infinity_bits = 0x7ff0000000000000;  // +infinity

// largest = the larger of itself and ordered_bits(dx^2 + dy^2 + dz^2, nan_as): the step of
// every displacement maximum in a SIMD loop (start from 0; from_ordered_bits at the end).
KOKKOS_FORCEINLINE_FUNCTION void keep_largest_sq(std::int64_t& largest, double dx, double dy, double dz,
                                                 std::int64_t nan_as) {
  const std::int64_t d2 = ordered_bits(dx * dx + dy * dy + dz * dz, nan_as);
  largest = d2 > largest ? d2 : largest;
}

// Near pairs (ContactList::NearPairs) work in chunks of this many grains, one work item each.
inline constexpr int near_chunk = 256;

// The largest squared distance of grains [b, e) from their float
// reference positions x0, infinity if any is NaN: one SIMD loop (ordered_bits).
TREMOR_HOST_SIMD inline double largest_near_displacement_sq(const double* x_in, const float* x0_in, int b, int e) {
  const double* __restrict x = x_in;
  const float* __restrict x0 = x0_in;
  const std::int64_t end = e;
  std::int64_t largest = 0;
  TREMOR_SIMD_LOOP
  for (std::int64_t i = b; i < end; ++i) {
    const std::int64_t c = 3 * i;
    const double dx = x[c] - static_cast<double>(x0[c]), dy = x[c + 1] - static_cast<double>(x0[c + 1]),
                 dz = x[c + 2] - static_cast<double>(x0[c + 2]);
    keep_largest_sq(largest, dx, dy, dz, infinity_bits);
  }
  return from_ordered_bits(largest);
}

// Stores grains [b, e) as float reference positions x0; returns their largest |coordinate|.
TREMOR_HOST_SIMD inline double store_near_reference(const double* x_in, float* x0_in, int b, int e) {
  const double* __restrict x = x_in;
  float* __restrict x0 = x0_in;
  double largest = 0;
  TREMOR_SIMD_LOOP
  for (std::int64_t c = 3 * static_cast<std::int64_t>(b); c < 3 * static_cast<std::int64_t>(e); ++c) {
    x0[c] = static_cast<float>(x[c]);
    const double a = x[c] < 0 ? -x[c] : x[c];
    largest = a > largest ? a : largest;
  }
  return largest;
}

}  // namespace detail
}  // namespace tremor
