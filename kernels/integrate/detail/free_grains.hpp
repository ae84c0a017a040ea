#pragma once
// The host-tuned forms (kernels/kernel_set.hpp) of the step's per-grain passes: each as one
// SIMD loop over a contiguous range of grains (a system's free grains are one block of the
// State, and so is each wall's grains): the first half of the step (kick_drift_predict) and
// the body forces with the second half-kick (finish). The arithmetic is that of the portable
// kernels (kernels/integrate/verlet_terms.hpp), in the same order, so the results are the
// same bits. Measurements: docs/performance.md, "Vectorised pair batches".
#include <algorithm>
#include <cstdint>
#include <type_traits>

#include "kernels/contact/detail/pair_batch.hpp"  // TREMOR_HOST_SIMD, TREMOR_SIMD_LOOP, row3
#include "kernels/integrate/predicted_velocities.hpp"
#include "kernels/integrate/verlet_terms.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/launch.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"
#include "kernels/types.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {
namespace detail {

// Grains per work item of the host launches here.
inline constexpr int free_kick_chunk = 256;

// Raw host arrays ([n][3] views are LayoutRight: component c of grain i at 3 i + c).
struct FreeGrainArrays {
  double* x = nullptr;
  double* v = nullptr;
  double* w = nullptr;
  double* f = nullptr;
  double* t = nullptr;
  double* pv = nullptr;
  double* prw = nullptr;
  const double* mass = nullptr;
  const double* inv_m = nullptr;
  const double* inv_i = nullptr;
  const double* rad = nullptr;
  const double* x_build = nullptr;  // null: no neighbour build yet
  const float* near_ref = nullptr;  // the near pairs' reference positions (null: not wanted)
};

// The largest squared displacements of a kick's grains from their positions at the last
// neighbour build and from the near pairs' reference (NearDisplacement).
struct LargestDisplacements {
  double build_sq = 0, near_sq = 0;
};

KOKKOS_FORCEINLINE_FUNCTION void put_row3(double* a, std::int64_t i, const Vec3& v) {
  a[3 * i] = v.x;
  a[3 * i + 1] = v.y;
  a[3 * i + 2] = v.z;
}

// The largest squared distance of grains [begin, end) from x0, their positions at the last
// neighbour build: one SIMD loop (ordered_bits).
KOKKOS_FORCEINLINE_FUNCTION double largest_build_displacement_sq(const double* x_in, const double* x0_in,
                                                                 std::int64_t begin, std::int64_t end) {
  const double* __restrict x = x_in;
  const double* __restrict x0 = x0_in;
  std::int64_t largest = 0;  // a NaN is passed over (the health check reports it)
  TREMOR_SIMD_LOOP
  for (std::int64_t i = begin; i < end; ++i) {
    const double dx = x[3 * i] - x0[3 * i], dy = x[3 * i + 1] - x0[3 * i + 1], dz = x[3 * i + 2] - x0[3 * i + 2];
    keep_largest_sq(largest, dx, dy, dz, 0);
  }
  return from_ordered_bits(largest);
}

// kick_drift_free_grains with the build positions x_build (Built) or without, and the near
// pairs' reference (Near) or without; Finish: each grain first gets the end of the step
// before, finish_free_grains<true, Angular>'s expressions in its order, in registers
// (finish_kick_drift_predict).
template <bool Angular, bool Built, bool Near, bool Finish>
TREMOR_HOST_SIMD LargestDisplacements kick_drift_free_grains_as(const FreeGrainArrays& a, std::int64_t begin,
                                                                std::int64_t end, const SystemParams& sp) {
  double* __restrict x = a.x;
  double* __restrict v = a.v;
  double* __restrict w = a.w;
  double* __restrict f = a.f;
  double* __restrict t = a.t;
  double* __restrict pv = a.pv;
  double* __restrict prw = a.prw;
  const double* __restrict mass = a.mass;
  const double* __restrict inv_m = a.inv_m;
  const double* __restrict inv_i = a.inv_i;
  const double* __restrict rad = a.rad;
  const double* __restrict x0 = a.x_build;
  const float* __restrict near_ref = a.near_ref;
  const Vec3 gravity{sp.gravity[0], sp.gravity[1], sp.gravity[2]};
  const double drag = sp.drag, dt = sp.dt;
  std::int64_t largest = 0;       // ordered_bits of the largest displacement; a NaN is passed over
  std::int64_t largest_near = 0;  // ... from near_ref; a NaN counts as infinity
  TREMOR_SIMD_LOOP
  for (std::int64_t i = begin; i < end; ++i) {
    const double im = inv_m[i];
    Vec3 fi = row3(f, i);
    Vec3 v_start = row3(v, i);
    if constexpr (Finish) {
      fi = with_body_forces(fi, v_start, gravity, mass[i], drag);
      v_start = half_kick(v_start, fi, dt, im);
    }
    const Vec3 vi = half_kick(v_start, fi, dt, im);
    const Vec3 xi = drift(row3(x, i), vi, dt);
    put_row3(x, i, xi);
    put_row3(v, i, vi);
    put_row3(pv, i, half_kick(vi, fi, dt, im));  // Predictor's expression
    put_row3(f, i, Vec3{});
    if constexpr (Angular) {
      const double ii = inv_i[i];
      const Vec3 ti = row3(t, i);
      Vec3 w_start = row3(w, i);
      if constexpr (Finish) w_start = half_kick(w_start, ti, dt, ii);
      const Vec3 wi = half_kick(w_start, ti, dt, ii);
      put_row3(w, i, wi);
      put_row3(prw, i, half_kick(wi, ti, dt, ii) * rad[i]);
      put_row3(t, i, Vec3{});
    }
    if constexpr (Built) {  // largest_build_displacement_sq's expression, on the new x in registers
      const double dx = xi.x - x0[3 * i], dy = xi.y - x0[3 * i + 1], dz = xi.z - x0[3 * i + 2];
      keep_largest_sq(largest, dx, dy, dz, 0);
    }
    if constexpr (Near) {  // largest_near_displacement_sq's expression
      const std::int64_t c = 3 * i;
      const double dx = xi.x - static_cast<double>(near_ref[c]), dy = xi.y - static_cast<double>(near_ref[c + 1]),
                   dz = xi.z - static_cast<double>(near_ref[c + 2]);
      keep_largest_sq(largest_near, dx, dy, dz, infinity_bits);
    }
  }
  return {from_ordered_bits(largest), from_ordered_bits(largest_near)};
}

// Half-kick, drift and predicted velocities of free grains [begin, end) of a system; their
// forces (and torques) are zeroed. Returns the largest squared displacements from x_build
// (0 without a build) and from near_ref (0 without).
template <bool Angular, bool Finish>
LargestDisplacements kick_drift_free_grains(const FreeGrainArrays& a, std::int64_t begin, std::int64_t end,
                                            const SystemParams& sp) {
  if (a.near_ref)
    return a.x_build ? kick_drift_free_grains_as<Angular, true, true, Finish>(a, begin, end, sp)
                     : kick_drift_free_grains_as<Angular, false, true, Finish>(a, begin, end, sp);
  return a.x_build ? kick_drift_free_grains_as<Angular, true, false, Finish>(a, begin, end, sp)
                   : kick_drift_free_grains_as<Angular, false, false, Finish>(a, begin, end, sp);
}

// Wall grains [begin, end) of one wall, moved with it as
// move_wall_grain moves one (kernels/walls/walls.hpp; Top: the top wall's, which advance
// by dx in x): height z, velocity v; then, as for the free grains, their predicted
// velocities and zeroed force (and torque). Returns the largest squared displacements from
// x_build (0 without a build) and from near_ref (0 without).
template <bool Angular, bool Top>
TREMOR_HOST_SIMD LargestDisplacements move_wall_grains(const FreeGrainArrays& a, std::int64_t begin, std::int64_t end,
                                                       double dt, double dx, double z, const Vec3& v) {
  double* __restrict x = a.x;
  double* __restrict vel = a.v;
  const double* __restrict w = a.w;
  double* __restrict f = a.f;
  double* __restrict t = a.t;
  double* __restrict pv = a.pv;
  double* __restrict prw = a.prw;
  const double* __restrict inv_m = a.inv_m;
  const double* __restrict inv_i = a.inv_i;
  const double* __restrict rad = a.rad;
  const Vec3 vw = v;
  const std::int64_t n = end - begin;
  TREMOR_SIMD_LOOP
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t i = begin + k;
    if constexpr (Top) x[3 * i] += dx;
    x[3 * i + 2] = z;
    put_row3(vel, i, vw);
    put_row3(pv, i, half_kick(vw, row3(f, i), dt, inv_m[i]));  // Predictor's expression
    put_row3(f, i, Vec3{});
    if constexpr (Angular) {
      put_row3(prw, i, half_kick(row3(w, i), row3(t, i), dt, inv_i[i]) * rad[i]);
      put_row3(t, i, Vec3{});
    }
  }
  return {
      a.x_build ? largest_build_displacement_sq(x, a.x_build, begin, end) : 0.0,
      a.near_ref ? largest_near_displacement_sq(x, a.near_ref, static_cast<int>(begin), static_cast<int>(end)) : 0.0};
}

// Body forces (gravity, drag) on free grains [begin, end) of a system; with Kick, then
// their second half-kick (the portable detail::finish's expressions).
template <bool Kick, bool Angular>
TREMOR_HOST_SIMD void finish_free_grains(const FreeGrainArrays& a, std::int64_t begin, std::int64_t end,
                                         const SystemParams& sp) {
  double* __restrict v = a.v;
  double* __restrict w = a.w;
  double* __restrict f = a.f;
  const double* __restrict t = a.t;
  const double* __restrict mass = a.mass;
  const double* __restrict inv_m = a.inv_m;
  const double* __restrict inv_i = a.inv_i;
  const Vec3 gravity{sp.gravity[0], sp.gravity[1], sp.gravity[2]};
  const double drag = sp.drag, dt = sp.dt;
  const std::int64_t n = end - begin;
  TREMOR_SIMD_LOOP
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int64_t i = begin + k;
    const Vec3 vi = row3(v, i);
    const Vec3 fi = with_body_forces(row3(f, i), vi, gravity, mass[i], drag);
    put_row3(f, i, fi);
    if constexpr (Kick) {
      put_row3(v, i, half_kick(vi, fi, dt, inv_m[i]));
      if constexpr (Angular) put_row3(w, i, half_kick(row3(w, i), row3(t, i), dt, inv_i[i]));
    }
  }
}

// The raw arrays of the state's grains (and of pred, when given).
inline FreeGrainArrays free_grain_arrays(const State& state, const PredictedVelocities* pred,
                                         const DeviceView<double* [3]>& x_build) {
  static_assert(!std::is_same<MemSpace, HostSpace>::value ||  // a device build has LayoutLeft
                    std::is_same<typename DeviceView<double* [3]>::array_layout, Kokkos::LayoutRight>::value,
                "FreeGrainArrays indexes [n][3] views as 3 i + c");
  const Grains& g = state.grains;
  FreeGrainArrays a;
  a.x = g.position.data();
  a.v = g.velocity.data();
  a.w = g.omega.data();
  a.f = g.force.data();
  a.t = g.torque.data();
  if (pred) {
    a.pv = pred->v.data();
    a.prw = pred->rw.data();
  }
  a.mass = g.mass.data();
  a.inv_m = g.inv_mass.data();
  a.inv_i = g.inv_inertia.data();
  a.rad = g.radius.data();
  const bool built = x_build.is_allocated() && static_cast<int>(x_build.extent(0)) == g.count;
  a.x_build = built ? x_build.data() : nullptr;
  return a;
}

// Calls item(sp, s, k) (host backends) for items k = 0 .. per_system - 1 of every system s,
// the work items of one launch (on Kokkos::Serial with a pool of one thread,
// kernels/launch.hpp); returns the largest value a call returned (0 for none).
template <class Item>
double max_over_system_items(const State& state, const char* label, int per_system, const Item& item) {
  const SystemParams* params = state.params.data();
  double largest = 0;
  step_reduce<HostTuned>(
      label, 0, state.systems * per_system,
      [=](int k, double& r) {
        const int s = k / per_system;
        const double value = item(params[s], s, k % per_system);
        if (value > r) r = value;
      },
      Kokkos::Max<double>(largest));
  return largest;
}

// Chunks of free_kick_chunk grains that the largest block of a system needs, block(sp)
// giving a system's block size (systems are of similar size: each gets as many items; an
// item past its block's end does nothing).
template <class Block>
int chunks_per_system(const State& state, const Block& block) {
  int largest_block = 0;
  for (int s = 0; s < state.systems; ++s) largest_block = std::max(largest_block, block(state.params_host(s)));
  return (largest_block + free_kick_chunk - 1) / free_kick_chunk;
}

// A system's wall grains: the bottom block, then the top block.
KOKKOS_INLINE_FUNCTION int wall_grain_count(const SystemParams& sp) {
  return sp.bottom_end - sp.bottom_begin + sp.top_end - sp.top_begin;
}
KOKKOS_INLINE_FUNCTION int wall_grain(const SystemParams& sp, int w) {
  const int bottom = sp.bottom_end - sp.bottom_begin;
  return w < bottom ? sp.bottom_begin + w : sp.top_begin + (w - bottom);
}

// Calls chunk(sp, begin, end) (host backends) for the free grains of every system, in
// chunks of free_kick_chunk grains (chunks_per_system), the work items of one launch;
// extra items k >= those chunks go to extra(sp, s, k - chunks). Returns the largest value
// a call returned (0 for none).
template <class Chunk, class Extra>
double max_over_free_chunks(const State& state, const char* label, const Chunk& chunk, int extra_per_system,
                            const Extra& extra) {
  const int chunks = chunks_per_system(state, [](const SystemParams& sp) { return sp.free_end - sp.free_begin; });
  return max_over_system_items(state, label, chunks + extra_per_system, [=](const SystemParams& sp, int s, int k) {
    if (k >= chunks) return extra(sp, s, k - chunks);
    const int begin = sp.free_begin + k * free_kick_chunk;
    const int end = std::min(begin + free_kick_chunk, sp.free_end);
    return begin < end ? chunk(sp, begin, end) : 0.0;
  });
}

template <class Chunk>
double max_over_free_chunks(const State& state, const char* label, const Chunk& chunk) {
  return max_over_free_chunks(state, label, chunk, 0, [](const SystemParams&, int, int) { return 0.0; });
}

// detail::finish (kernels/integrate/verlet.hpp) on the host: the free grains as SIMD loops
// over their blocks, the same expressions.
template <bool Kick, bool Angular>
void finish(HostTuned, const State& state) {
  const FreeGrainArrays a = free_grain_arrays(state, nullptr, DeviceView<double* [3]>());
  max_over_free_chunks(state, "tremor::finish_free_grains", [=](const SystemParams& sp, int b, int e) {
    finish_free_grains<Kick, Angular>(a, b, e, sp);
    return 0.0;
  });
}

}  // namespace detail

namespace detail {
// kick_drift_predict (kernels/integrate/verlet.hpp) on the host, in one launch: the free
// grains in SIMD chunks (detail::kick_drift_free_grains), and more items per system for its
// wall grains (bottom block, then top block, in chunks of as many;
// detail::move_wall_grains, with the motion of wall_grain_motion). Finish: the free grains
// get finish_free_grains<true, Angular> first (finish_kick_drift_predict). near: where
// given and the list's near pairs are valid, their displacement test (NearDisplacement).
template <bool Angular, bool Finish>
double kick_drift_predict_grains(HostTuned, const State& state, PredictedVelocities& pred,
                                 const DeviceView<double* [3]>& x_build, const ContactList* list,
                                 NearDisplacement* near) {
  pred.resize(state.grains.count);
  detail::FreeGrainArrays a = detail::free_grain_arrays(state, &pred, x_build);
  const int n = state.grains.count;
  if (near) *near = NearDisplacement{};
  if (near && list && list->near.valid && static_cast<int>(list->near.x_ref.extent(0)) == n)
    a.near_ref = list->near.x_ref.data();
  const int wall_chunks = detail::chunks_per_system(state, detail::wall_grain_count);
  const int free_chunks =
      detail::chunks_per_system(state, [](const SystemParams& sp) { return sp.free_end - sp.free_begin; });
  const int per_system = free_chunks + wall_chunks;
  const WallState* walls = state.walls.data();
  const SystemParams* params = state.params.data();
  // Both maxima in one reduction: the build's as the maximum, the near pairs' negated as
  // the minimum.
  Kokkos::MinMaxScalar<double> largest;
  step_reduce<HostTuned>(
      Finish ? "tremor::finish_kick_drift_predict" : "tremor::kick_drift_predict", 0, state.systems * per_system,
      [=](int item, Kokkos::MinMaxScalar<double>& r) {
        const int s = item / per_system, k = item % per_system;
        const SystemParams& sp = params[s];
        LargestDisplacements d;
        if (k < free_chunks) {
          const int begin = sp.free_begin + k * free_kick_chunk;
          const int end = std::min(begin + free_kick_chunk, sp.free_end);
          if (begin < end) d = detail::kick_drift_free_grains<Angular, Finish>(a, begin, end, sp);
        } else {
          // Wall grains [lo, hi) of the bottom-then-top order (detail::wall_grain).
          const int lo = (k - free_chunks) * detail::free_kick_chunk;
          const int hi = std::min(lo + detail::free_kick_chunk, detail::wall_grain_count(sp));
          const int bottom = sp.bottom_end - sp.bottom_begin;
          if (lo < bottom) {
            const WallGrainMotion m = wall_grain_motion(bottom_wall_grain, sp, walls[s]);
            d = detail::move_wall_grains<Angular, false>(a, sp.bottom_begin + lo,
                                                         sp.bottom_begin + std::min(hi, bottom), sp.dt, m.dx, m.z, m.v);
          }
          if (hi > bottom) {
            const WallGrainMotion m = wall_grain_motion(top_wall_grain, sp, walls[s]);
            const LargestDisplacements top = detail::move_wall_grains<Angular, true>(
                a, sp.top_begin + std::max(lo - bottom, 0), sp.top_begin + (hi - bottom), sp.dt, m.dx, m.z, m.v);
            d.build_sq = std::max(d.build_sq, top.build_sq);
            d.near_sq = std::max(d.near_sq, top.near_sq);
          }
        }
        if (d.build_sq > r.max_val) r.max_val = d.build_sq;
        if (-d.near_sq < r.min_val) r.min_val = -d.near_sq;
      },
      Kokkos::MinMax<double>(largest));
  if (a.near_ref) near->largest_sq = std::max(0.0, -largest.min_val);
  return a.x_build ? largest.max_val : 1e300;
}
}  // namespace detail

// near: where given, also the near pairs' displacement test of `list` (NearDisplacement).
template <bool Angular>
double kick_drift_predict(HostTuned set, const State& state, PredictedVelocities& pred,
                          const DeviceView<double* [3]>& x_build, const ContactList* list = nullptr,
                          NearDisplacement* near = nullptr) {
  return detail::kick_drift_predict_grains<Angular, false>(set, state, pred, x_build, list, near);
}

// finish_kick_drift_predict (kernels/integrate/verlet.hpp) on the host.
template <bool Angular>
double finish_kick_drift_predict(HostTuned set, const State& state, PredictedVelocities& pred,
                                 const DeviceView<double* [3]>& x_build, const ContactList* list = nullptr,
                                 NearDisplacement* near = nullptr) {
  return detail::kick_drift_predict_grains<Angular, true>(set, state, pred, x_build, list, near);
}

}  // namespace tremor
