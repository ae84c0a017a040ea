#pragma once
// Velocity Verlet for free grains, translation and rotation (spheres: no orientation).
// Forces are evaluated with the half-step velocity, as LAMMPS fix nve/sphere does.
// The portable kernels are here; the host-tuned forms of the two per-grain passes of a step
// (kick_drift_predict, finish) are overloads on HostTuned in detail/free_grains.hpp. Both
// compute with verlet_terms.hpp.
#include <algorithm>
#include <type_traits>

#include "kernels/integrate/detail/free_grains.hpp"
#include "kernels/integrate/predicted_velocities.hpp"
#include "kernels/integrate/verlet_terms.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/launch.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {

namespace detail {
// v + (dt/2 / m) F and R (w + (dt/2 / I) T) of one grain, into the PredictedVelocities.
// Angular = false (frictionless kernel variant, kernels/contact/variant.hpp): only v, since
// no kernel of that variant reads R w.
template <bool Angular>
struct Predictor {
  DeviceView<double*[3]> pv, prw;

  KOKKOS_FORCEINLINE_FUNCTION void operator()(int i, double dt, double inv_m, double inv_i, double r, const Vec3& v,
                                              const Vec3& w, const Vec3& f, const Vec3& t) const {
    store3(pv, i, half_kick(v, f, dt, inv_m));
    if constexpr (Angular) store3(prw, i, half_kick(w, t, dt, inv_i) * r);
  }
};
}  // namespace detail

// The predicted velocities of the current state (before the first force evaluation).
// Angular = false: v only (see detail::Predictor). Either kernel set.
template <bool Angular, class Set>
void predict_velocities(Set, const State& state, PredictedVelocities& pred) {
  const Grains& g = state.grains;
  pred.resize(g.count);
  const detail::Predictor<Angular> predict{pred.v, pred.rw};
  auto v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto rad = g.radius, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto sys = g.system;
  auto params = state.params;
  // Plain `if (Angular)` in the lambdas here (the constant branch folds away): CUDA's
  // extended lambdas cannot first-capture a variable inside `if constexpr`.
  detail::step_for<Set>(
      "tremor::predict_velocities", 0, g.count, KOKKOS_LAMBDA(int i) {
        if (Angular) {
          predict(i, params(sys(i)).dt, inv_m(i), inv_i(i), rad(i), load3(v, i), load3(w, i), load3(f, i), load3(t, i));
        } else {
          predict(i, params(sys(i)).dt, inv_m(i), 0.0, 0.0, load3(v, i), Vec3{}, load3(f, i), Vec3{});
        }
      });
}

namespace detail {
// kick_drift_predict for one grain: a free grain gets the half-kick and the drift, a wall
// grain moves with its wall (after advance_wall_states_first_half); then its predicted
// velocities, zeroed force (and torque), and its squared displacement from x_build
// (0 without a build). Finish: a free grain first gets the end of the step before, as
// detail::finish<true, Angular> gives it (body forces, second half-kick), the numbers
// kept in registers instead of being stored and loaded again.
template <bool Angular, bool Finish = false>
struct KickDriftPredict {
  DeviceView<double*[3]> x, v, w, f, t, x0;
  DeviceView<double*> rad, mass, inv_m, inv_i;
  DeviceView<int*> type, sys;
  DeviceView<SystemParams*> params;
  DeviceView<WallState*> walls;
  Predictor<Angular> predict;
  bool built = false;

  KickDriftPredict(const State& state, PredictedVelocities& pred, const DeviceView<double* [3]>& x_build)
      : x(state.grains.position),
        v(state.grains.velocity),
        w(state.grains.omega),
        f(state.grains.force),
        t(state.grains.torque),
        x0(x_build),
        rad(state.grains.radius),
        mass(state.grains.mass),
        inv_m(state.grains.inv_mass),
        inv_i(state.grains.inv_inertia),
        type(state.grains.type),
        sys(state.grains.system),
        params(state.params),
        walls(state.walls),
        predict{pred.v, pred.rw},
        built(x_build.is_allocated() && static_cast<int>(x_build.extent(0)) == state.grains.count) {}

  KOKKOS_FORCEINLINE_FUNCTION double operator()(int i) const {
    const int ty = type(i);
    // Every input is loaded before the first store, so that the compiler need not
    // reload them (the views may alias as far as it knows).
    const SystemParams& sp = params(sys(i));
    const double dt = sp.dt;
    const double im = inv_m(i);
    Vec3 fi = load3(f, i);
    Vec3 xi = load3(x, i), vi = load3(v, i);
    double ii = 0, rad_i = 0, mi = 0;
    if constexpr (Finish) mi = mass(i);
    Vec3 ti, wi;
    if constexpr (Angular) {
      ii = inv_i(i);
      rad_i = rad(i);
      ti = load3(t, i);
      wi = load3(w, i);
    }
    if (ty == free_grain) {
      if constexpr (Finish) {  // detail::finish<true, Angular>'s expressions, in its order
        fi = with_body_forces(fi, vi, Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]}, mi, sp.drag);
        vi = half_kick(vi, fi, dt, im);
        if constexpr (Angular) wi = half_kick(wi, ti, dt, ii);
      }
      vi = half_kick(vi, fi, dt, im);
      xi = drift(xi, vi, dt);
      if constexpr (Angular) {
        wi = half_kick(wi, ti, dt, ii);
        store3(w, i, wi);
      }
    } else {
      move_wall_grain(ty, sp, walls(sys(i)), xi, vi);
    }
    store3(x, i, xi);
    store3(v, i, vi);
    predict(i, dt, im, ii, rad_i, vi, wi, fi, ti);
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
// The portable form: one work item per grain (HostTuned: detail/free_grains.hpp).
namespace detail {
template <bool Angular, bool Finish, class Space>
double kick_drift_predict_grains(Portable<Space>, const State& state, PredictedVelocities& pred,
                                 const DeviceView<double* [3]>& x_build) {
  pred.resize(state.grains.count);
  const KickDriftPredict<Angular, Finish> grain(state, pred, x_build);
  double largest = 0;
  Kokkos::parallel_reduce(
      Finish ? "tremor::finish_kick_drift_predict" : "tremor::kick_drift_predict",
      Kokkos::RangePolicy<Space>(0, state.grains.count),
      KOKKOS_LAMBDA(int i, double& r) {
        const double d2 = grain(i);
        if (d2 > r) r = d2;
      },
      Kokkos::Max<double>(largest));
  return grain.built ? largest : 1e300;
}
}  // namespace detail

// list, near: the host-tuned form also does the near pairs' displacement test there
// (NearDisplacement); the portable kernels walk no near pairs and leave near unknown.
template <bool Angular, class Space>
double kick_drift_predict(Portable<Space> set, const State& state, PredictedVelocities& pred,
                          const DeviceView<double* [3]>& x_build, const ContactList* = nullptr,
                          NearDisplacement* near = nullptr) {
  if (near) *near = NearDisplacement{};
  return detail::kick_drift_predict_grains<Angular, false>(set, state, pred, x_build);
}

// finish_forces_and_kick (the end of a step) and kick_drift_predict (the start of the next,
// after its advance_wall_states_first_half) in one pass over the grains, with the same
// numbers: the free grains' velocities, forces and torques are read and written once
// instead of twice (the step's memory traffic in a cell larger than the cache;
// docs/performance.md, "Throughput against N"). The walls' work between the two
// (reduce_wall_forces, the wall states) reads and writes no free grain, so it may come
// before. The finished forces are not stored: the kick zeroes them.
template <bool Angular, class Space>
double finish_kick_drift_predict(Portable<Space> set, const State& state, PredictedVelocities& pred,
                                 const DeviceView<double* [3]>& x_build, const ContactList* = nullptr,
                                 NearDisplacement* near = nullptr) {
  if (near) *near = NearDisplacement{};
  return detail::kick_drift_predict_grains<Angular, true>(set, state, pred, x_build);
}

namespace detail {
// Body forces (gravity, preparation drag) added to the free grains' contact forces; with
// Kick, the free grains then get the second half-kick with the new force and torque (fused
// into the same pass). Wall grains keep their contact force (reduce_wall_forces sums it).
// Angular = false (frictionless variant): no torque is read and omega gets no kick.
// The portable form: one work item per grain (HostTuned: detail/free_grains.hpp).
template <bool Kick, bool Angular, class Space>
void finish(Portable<Space>, const State& state) {
  const Grains& g = state.grains;
  auto f = g.force, t = g.torque, v = g.velocity, w = g.omega;
  auto mass = g.mass, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  // Plain `if` on the template flags inside the lambda (the constant branch folds away):
  // CUDA's extended lambdas cannot first-capture a variable inside `if constexpr`.
  Kokkos::parallel_for(
      "tremor::finish_forces", Kokkos::RangePolicy<Space>(0, g.count), KOKKOS_LAMBDA(int i) {
        if (type(i) != free_grain) return;
        const SystemParams& sp = params(sys(i));
        const Vec3 vi = load3(v, i);
        const Vec3 fi =
            with_body_forces(load3(f, i), vi, Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]}, mass(i), sp.drag);
        store3(f, i, fi);
        if (Kick) {
          store3(v, i, half_kick(vi, fi, sp.dt, inv_m(i)));
          if (Angular) store3(w, i, half_kick(load3(w, i), load3(t, i), sp.dt, inv_i(i)));
        }
      });
}
}  // namespace detail

// Body forces (gravity, preparation drag) on the free grains, added to their contact forces.
template <bool Angular, class Set>
void finish_forces(Set set, const State& state) {
  detail::finish<false, Angular>(set, state);
}

// finish_forces, then the second half-kick of the free grains.
template <bool Angular, class Set>
void finish_forces_and_kick(Set set, const State& state) {
  detail::finish<true, Angular>(set, state);
}

// Zero force (and with Angular, torque) of every grain, before the pair kernel adds to them.
template <bool Angular, class Set>
void zero_forces(Set, const State& state) {
  detail::fill_view<Set>(state.grains.force, 0.0);
  if constexpr (Angular) detail::fill_view<Set>(state.grains.torque, 0.0);
}

}  // namespace tremor
