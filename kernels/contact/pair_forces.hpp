#pragma once
// The one pair driver: evaluates a contact law on every candidate pair, stores the pair's
// force, then gathers per-grain forces and torques through the forward and reverse pair
// indices (no atomics, deterministic summation order). Equations: docs/physics.md.
//
// Variants chosen once per launch, not per pair (docs/performance.md, "Per-core
// optimisation"): with one system in the state, its parameters and the contact law are
// captured by value instead of being read through params(sys(i)) for every pair.
#include "kernels/integrate/verlet.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

namespace detail {

template <class View>
KOKKOS_FORCEINLINE_FUNCTION void put3(const View& v, int i, const Vec3& a) {
  v(i, 0) = a.x;
  v(i, 1) = a.y;
  v(i, 2) = a.z;
}
template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 get3(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}

// One work item per listed pair. OneSystem: every grain belongs to system 0, whose
// parameters are `one` (a copy of state.params_host(0)).
template <class Law, bool OneSystem>
struct PairForceKernel {
  DeviceView<double* [3]> x, pv, prw;  // positions, predicted v and R w (PredictedVelocities)
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> sys;
  DeviceView<SystemParams*> params;
  DeviceView<int*> first, second;
  DeviceView<double* [3]> shear, pf, pt;
  DeviceView<std::uint8_t*> active;
  double one_L = 0, one_dt = 0;
  Law one_law{};

  KOKKOS_FORCEINLINE_FUNCTION void operator()(int p) const {
    const int i = first(p), j = second(p);
    double L, dt;
    if constexpr (OneSystem) {
      L = one_L;
      dt = one_dt;
    } else {
      const SystemParams& sp = params(sys(i));
      L = sp.L;
      dt = sp.dt;
    }
    const Vec3 delta{minimum_image(x(i, 0) - x(j, 0), L), minimum_image(x(i, 1) - x(j, 1), L), x(i, 2) - x(j, 2)};
    const double rsq = norm2(delta);
    const double radsum = rad(i) + rad(j);
    if (rsq >= radsum * radsum) {
      // Apart: the history is forgotten and the pair contributes nothing. Its stored values
      // are already zero unless it touched (or was written) since the last evaluation.
      if (active(p)) {
        put3(shear, p, Vec3{});
        put3(pf, p, Vec3{});
        put3(pt, p, Vec3{});
        active(p) = 0;
      }
      return;
    }
    const double meff = 1.0 / (inv_m(i) + inv_m(j));
    // Damping and sliding use the velocities predicted at the force's time level,
    // v(t+dt) ~ v(t+dt/2) + dt/2 F(t)/m (F still holds the previous step's forces):
    // the half-step velocity alone errs in e_n by O(dt/t_c), ~1.5% at dt = t_c/50.
    // They are computed once per grain (kernels/integrate/verlet.hpp, PredictedVelocities).
    const Vec3 vrel = get3(pv, i) - get3(pv, j);
    const Vec3 wsum = get3(prw, i) + get3(prw, j);
    Vec3 h = get3(shear, p);
    ContactForce c;
    if constexpr (OneSystem) {
      c = one_law.evaluate(delta, rsq, radsum, vrel, wsum, meff, dt, h);
    } else {
      const Law law{params(sys(i)).contact};
      c = law.evaluate(delta, rsq, radsum, vrel, wsum, meff, dt, h);
    }
    put3(shear, p, h);
    put3(pf, p, c.force);
    put3(pt, p, c.torque_term);
    active(p) = 1;
  }
};

template <class Law, bool OneSystem>
void launch_pair_forces(const State& state, ContactList& list, const PredictedVelocities& pred) {
  const Grains& g = state.grains;
  PairForceKernel<Law, OneSystem> k;
  k.x = g.position;
  k.pv = pred.v;
  k.prw = pred.rw;
  k.rad = g.radius;
  k.inv_m = g.inv_mass;
  k.sys = g.system;
  k.params = state.params;
  k.first = list.first;
  k.second = list.second;
  k.shear = list.shear;
  k.pf = list.force;
  k.pt = list.torque_term;
  k.active = list.active;
  if constexpr (OneSystem) {
    const SystemParams& sp = state.params_host(0);
    k.one_L = sp.L;
    k.one_dt = sp.dt;
    k.one_law = Law{sp.contact};
  }
  Kokkos::parallel_for("tremor::pair_forces", Kokkos::RangePolicy<ExecSpace>(0, list.pairs), k);
}

}  // namespace detail

// Law is a contact-law evaluator type constructible from HookeHistoryParams (e.g.
// HookeHistory<Damping::restitution>); it is built from the system's parameters.
// pred: the predicted velocities of the current state (kick_drift_predict or
// predict_velocities).
template <class Law>
void compute_pair_forces(const State& state, ContactList& list, const PredictedVelocities& pred) {
  if (state.systems == 1)
    detail::launch_pair_forces<Law, true>(state, list, pred);
  else
    detail::launch_pair_forces<Law, false>(state, list, pred);
}

namespace detail {
// Per-grain sum of pair forces plus body forces (gravity, preparation drag) on free grains;
// with Kick, the free grains then get the second half-kick with the new force and torque
// (what integrate_second_half does, fused into the same pass).
template <bool Kick>
void gather(const State& state, const ContactList& list) {
  const Grains& g = state.grains;
  auto f = g.force, t = g.torque, v = g.velocity, w = g.omega;
  auto rad = g.radius, mass = g.mass, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  auto off = list.row_offset, roff = list.rev_offset, rev = list.rev_pair;
  auto pf = list.force, pt = list.torque_term;
  Kokkos::parallel_for(
      "tremor::gather_forces", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        Vec3 fi, tt;
        const int row_end = off(i + 1), rev_end = roff(i + 1);
        for (int p = off(i); p < row_end; ++p) {
          fi += get3(pf, p);
          tt += get3(pt, p);
        }
        for (int k = roff(i); k < rev_end; ++k) {
          const int p = rev(k);
          fi -= get3(pf, p);
          tt += get3(pt, p);
        }
        const Vec3 ti = tt * (-rad(i));
        if (type(i) == free_grain) {
          const SystemParams& sp = params(sys(i));
          const double m = mass(i);
          const Vec3 vi = get3(v, i);
          fi += Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]} * m - vi * (sp.drag * m);
          if constexpr (Kick) {
            const double hm = 0.5 * sp.dt * inv_m(i), hi = 0.5 * sp.dt * inv_i(i);
            put3(v, i, vi + fi * hm);
            put3(w, i, get3(w, i) + ti * hi);
          }
        }
        put3(f, i, fi);
        put3(t, i, ti);
      });
}
}  // namespace detail

// Per-grain sum of pair forces plus body forces (gravity, preparation drag) on free grains.
inline void gather_forces(const State& state, const ContactList& list) { detail::gather<false>(state, list); }

// gather_forces, then the second half-kick of the free grains (integrate_second_half).
inline void gather_forces_and_kick(const State& state, const ContactList& list) { detail::gather<true>(state, list); }

}  // namespace tremor
