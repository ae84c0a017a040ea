#pragma once
// Velocity Verlet for free grains, translation and rotation (spheres: no orientation).
// Forces are evaluated with the half-step velocity, as LAMMPS fix nve/sphere does.
#include <algorithm>
#include <type_traits>

#include "kernels/integrate/detail/free_grains.hpp"
#include "kernels/integrate/predicted_velocities.hpp"
#include "kernels/state/state.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {

inline void integrate_first_half(const State& state) {
  const Grains& g = state.grains;
  auto x = g.position, v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  detail::step_for(
      "tremor::verlet_first_half", 0, g.count, KOKKOS_LAMBDA(int i) {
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

namespace detail {
// v + (dt/2 / m) F and R (w + (dt/2 / I) T) of one grain, into the PredictedVelocities.
// Angular = false (frictionless kernel variant, kernels/contact/variant.hpp): only v, since
// no kernel of that variant reads R w.
template <bool Angular>
struct Predictor {
  DeviceView<double* [3]> pv, prw;

  KOKKOS_FORCEINLINE_FUNCTION void operator()(int i, double hdt, double inv_m, double inv_i, double r, const Vec3& v,
                                              const Vec3& w, const Vec3& f, const Vec3& t) const {
    const Vec3 p = v + f * (hdt * inv_m);
    pv(i, 0) = p.x;
    pv(i, 1) = p.y;
    pv(i, 2) = p.z;
    if constexpr (Angular) {
      const Vec3 q = (w + t * (hdt * inv_i)) * r;
      prw(i, 0) = q.x;
      prw(i, 1) = q.y;
      prw(i, 2) = q.z;
    }
  }
};
}  // namespace detail

// The predicted velocities of the current state (before the first force evaluation).
// Angular = false: v only (see detail::Predictor).
template <bool Angular = true>
void predict_velocities(const State& state, PredictedVelocities& pred) {
  const Grains& g = state.grains;
  pred.resize(g.count);
  const detail::Predictor<Angular> predict{pred.v, pred.rw};
  auto v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto rad = g.radius, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto sys = g.system;
  auto params = state.params;
  // Plain `if (Angular)` in the lambdas here (the constant branch folds away): CUDA's
  // extended lambdas cannot first-capture a variable inside `if constexpr`.
  detail::step_for(
      "tremor::predict_velocities", 0, g.count, KOKKOS_LAMBDA(int i) {
        if (Angular) {
          predict(i, 0.5 * params(sys(i)).dt, inv_m(i), inv_i(i), rad(i), load3(v, i), load3(w, i), load3(f, i),
                  load3(t, i));
        } else {
          predict(i, 0.5 * params(sys(i)).dt, inv_m(i), 0.0, 0.0, load3(v, i), Vec3{}, load3(f, i), Vec3{});
        }
      });
}

namespace detail {
// kick_drift_predict for one grain: a free grain gets the half-kick and the drift, a wall
// grain moves with its wall (after advance_wall_states_first_half); then its predicted
// velocities, zeroed force (and torque), and its squared displacement from x_build
// (0 without a build).
template <bool Angular>
struct KickDriftPredict {
  DeviceView<double* [3]> x, v, w, f, t, x0;
  DeviceView<double*> rad, inv_m, inv_i;
  DeviceView<int*> type, sys;
  DeviceView<SystemParams*> params;
  DeviceView<WallState*> walls;
  Predictor<Angular> predict;
  bool built = false;

  KickDriftPredict(const State& state, PredictedVelocities& pred, const DeviceView<double* [3]>& x_build)
      : x(state.grains.position), v(state.grains.velocity), w(state.grains.omega), f(state.grains.force),
        t(state.grains.torque), x0(x_build), rad(state.grains.radius), inv_m(state.grains.inv_mass),
        inv_i(state.grains.inv_inertia), type(state.grains.type), sys(state.grains.system), params(state.params),
        walls(state.walls), predict{pred.v, pred.rw},
        built(x_build.is_allocated() && static_cast<int>(x_build.extent(0)) == state.grains.count) {}

  KOKKOS_FORCEINLINE_FUNCTION double operator()(int i) const {
    const int ty = type(i);
    // Every input is loaded before the first store, so that the compiler need not
    // reload them (the views may alias as far as it knows).
    const SystemParams& sp = params(sys(i));
    const double dt = sp.dt;
    const double im = inv_m(i);
    const Vec3 fi = load3(f, i);
    Vec3 xi = load3(x, i), vi = load3(v, i);
    double ii = 0, rad_i = 0;
    Vec3 ti, wi;
    if constexpr (Angular) {
      ii = inv_i(i);
      rad_i = rad(i);
      ti = load3(t, i);
      wi = load3(w, i);
    }
    if (ty == free_grain) {
      const double hm = 0.5 * dt * im;
      vi += fi * hm;
      xi += vi * dt;
      if constexpr (Angular) {
        wi += ti * (0.5 * dt * ii);
        store3(w, i, wi);
      }
    } else {
      move_wall_grain(ty, sp, walls(sys(i)), xi, vi);
    }
    store3(x, i, xi);
    store3(v, i, vi);
    predict(i, 0.5 * dt, im, ii, rad_i, vi, wi, fi, ti);
    // The pair kernel adds this step's contact forces to zero.
    store3(f, i, Vec3{});
    if constexpr (Angular) store3(t, i, Vec3{});
    if (!built) return 0;
    const double dx = xi.x - x0(i, 0), dy = xi.y - x0(i, 1), dz = xi.z - x0(i, 2);
    return dx * dx + dy * dy + dz * dz;
  }
};
}  // namespace detail

// The grain part of the first half of a step in one pass: free grains get the half-kick and
// the drift, wall grains move with their wall (after advance_wall_states_first_half), every
// grain gets its predicted velocities, and the largest squared displacement from x_build
// (the positions of the last neighbour build) is returned for the rebuild test. Without a
// build (x_build not allocated) it returns 1e300. Forces (and with Angular, torques) are
// read, then set to zero for the pair kernel (compute_pair_forces) to add to.
// Angular = false (frictionless kernel variant): no rotational kick, no predicted R w; the
// torques and angular velocities are neither read nor written.
template <bool Angular = true>
double kick_drift_predict(const State& state, PredictedVelocities& pred, const DeviceView<double* [3]>& x_build) {
  const Grains& g = state.grains;
  pred.resize(g.count);
  const detail::KickDriftPredict<Angular> grain(state, pred, x_build);
  double largest = 0;
  if constexpr (detail::host_backend) {
    // One launch: the free grains in SIMD chunks (detail::kick_drift_free_grains, the same
    // expressions), and more items per system for its wall grains (bottom block, then top
    // block, in chunks of as many; detail::move_wall_grains, move_wall_grain's expressions).
    const detail::FreeGrainArrays a = detail::free_grain_arrays(state, &pred, x_build);
    const int wall_chunks = detail::chunks_per_system(state, detail::wall_grain_count);
    const WallState* walls = state.walls.data();
    largest = detail::max_over_free_chunks(
        state, "tremor::kick_drift_predict",
        [=](const SystemParams& sp, int b, int e) { return detail::kick_drift_free_grains<Angular>(a, b, e, sp.dt); },
        wall_chunks, [=](const SystemParams& sp, int s, int k) {
          // Wall grains [lo, hi) of the bottom-then-top order (detail::wall_grain).
          const int lo = k * detail::free_kick_chunk;
          const int hi = std::min(lo + detail::free_kick_chunk, detail::wall_grain_count(sp));
          const int bottom = sp.bottom_end - sp.bottom_begin;
          double r = 0;
          if (lo < bottom) {
            const WallGrainMotion m = wall_grain_motion(bottom_wall_grain, sp, walls[s]);
            r = detail::move_wall_grains<Angular, false>(a, sp.bottom_begin + lo, sp.bottom_begin + std::min(hi, bottom),
                                                         sp.dt, m.dx, m.z, m.v);
          }
          if (hi > bottom) {
            const WallGrainMotion m = wall_grain_motion(top_wall_grain, sp, walls[s]);
            r = std::max(r, detail::move_wall_grains<Angular, true>(a, sp.top_begin + std::max(lo - bottom, 0),
                                                                    sp.top_begin + (hi - bottom), sp.dt, m.dx, m.z,
                                                                    m.v));
          }
          return r;
        });
  } else {
    Kokkos::parallel_reduce(
        "tremor::kick_drift_predict", Kokkos::RangePolicy<ExecSpace>(0, g.count),
        KOKKOS_LAMBDA(int i, double& r) {
          const double d2 = grain(i);
          if (d2 > r) r = d2;
        },
        Kokkos::Max<double>(largest));
  }
  return grain.built ? largest : 1e300;
}

inline void integrate_second_half(const State& state) {
  const Grains& g = state.grains;
  auto v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  detail::step_for(
      "tremor::verlet_second_half", 0, g.count, KOKKOS_LAMBDA(int i) {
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
