#pragma once
// The one pair driver: evaluates a contact law on every candidate pair, stores the pair's
// force, then gathers per-grain forces and torques through the forward and reverse pair
// indices (no atomics, deterministic summation order). Equations: docs/physics.md.
//
// Variants chosen once per launch, not per pair (docs/performance.md, "Per-core
// optimisation"): with one system in the state, its parameters and the contact law are
// captured by value instead of being read through params(sys(i)) for every pair. The
// kernel variants of kernels/contact/variant.hpp (frictionless without angular work,
// monodisperse with launch-constant R_i + R_j and m_eff) are template parameters too.
#include <stdexcept>

#include "kernels/contact/variant.hpp"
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
// parameters are `one` (a copy of state.params_host(0)). Variant: a KernelVariant
// (kernels/contact/variant.hpp); the monodisperse one needs OneSystem.
template <class Variant, bool OneSystem>
struct PairForceKernel {
  using Law = typename Variant::law;
  static constexpr bool angular = Variant::angular;
  static constexpr bool monodisperse = Variant::monodisperse;
  static_assert(OneSystem || !monodisperse, "the monodisperse variant is for one system");

  DeviceView<double* [3]> x, pv, prw;  // positions, predicted v and R w (PredictedVelocities)
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> sys;
  DeviceView<SystemParams*> params;
  DeviceView<int*> first, second;
  DeviceView<double* [3]> shear, pf, pt;
  DeviceView<std::uint8_t*> active;
  double one_L = 0, one_dt = 0;
  Law one_law{};
  // Monodisperse: grains below wall_end are wall grains; R_i + R_j and eta_n of the
  // free-free and the free-wall pairs (wall-wall pairs are never listed).
  int wall_end = 0;
  double radsum_free = 0, radsum_wall = 0, eta_free = 0, eta_wall = 0;

  // Monodisperse: a free-wall pair (no branch: both comparisons are cheap).
  KOKKOS_FORCEINLINE_FUNCTION bool is_wall_pair(int i, int j) const { return (i < wall_end) | (j < wall_end); }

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
    double radsum;
    if constexpr (monodisperse) {
      radsum = is_wall_pair(i, j) ? radsum_wall : radsum_free;
    } else {
      radsum = rad(i) + rad(j);
    }
    if (rsq >= radsum * radsum) {
      // Apart: the history is forgotten and the pair contributes nothing. Its stored values
      // are already zero unless it touched (or was written) since the last evaluation.
      // (Without angular work the history is still cleared, rarely, so that it and a
      // checkpoint read as in the general path; the torque term is never read then.)
      if (active(p)) {
        put3(shear, p, Vec3{});
        put3(pf, p, Vec3{});
        if constexpr (angular) put3(pt, p, Vec3{});
        active(p) = 0;
      }
      return;
    }
    // Damping and sliding use the velocities predicted at the force's time level,
    // v(t+dt) ~ v(t+dt/2) + dt/2 F(t)/m (F still holds the previous step's forces):
    // the half-step velocity alone errs in e_n by O(dt/t_c), ~1.5% at dt = t_c/50.
    // They are computed once per grain (kernels/integrate/verlet.hpp, PredictedVelocities).
    const Vec3 vrel = get3(pv, i) - get3(pv, j);
    // Without angular work the law is frictionless and reads neither R w nor the history.
    Vec3 wsum, h;
    if constexpr (angular) {
      wsum = get3(prw, i) + get3(prw, j);
      h = get3(shear, p);
    }
    ContactForce c;
    if constexpr (monodisperse) {
      c = one_law.evaluate_damped(delta, rsq, radsum, vrel, wsum, is_wall_pair(i, j) ? eta_wall : eta_free, dt, h);
    } else {
      const double meff = 1.0 / (inv_m(i) + inv_m(j));
      if constexpr (OneSystem) {
        c = one_law.evaluate(delta, rsq, radsum, vrel, wsum, meff, dt, h);
      } else {
        const Law law{params(sys(i)).contact};
        c = law.evaluate(delta, rsq, radsum, vrel, wsum, meff, dt, h);
      }
    }
    if constexpr (angular) {
      put3(shear, p, h);
      put3(pt, p, c.torque_term);
    }
    put3(pf, p, c.force);
    active(p) = 1;
  }
};

template <class Variant, bool OneSystem>
void launch_pair_forces(const State& state, ContactList& list, const PredictedVelocities& pred,
                        const UniformGrains& uniform) {
  using Law = typename Variant::law;
  const Grains& g = state.grains;
  PairForceKernel<Variant, OneSystem> k;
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
  if constexpr (Variant::monodisperse) {
    // The same expressions as the general path's, so the constants are bit for bit the
    // values it computes per pair (the wall grains' inverse mass is 0).
    const double r = uniform.free_radius, im = uniform.free_inv_mass;
    k.wall_end = uniform.wall_end;
    k.radsum_free = r + r;
    k.radsum_wall = uniform.wall_radius + r;
    k.eta_free = k.one_law.normal_damping(1.0 / (im + im));
    k.eta_wall = k.one_law.normal_damping(1.0 / (0.0 + im));
  }
  Kokkos::parallel_for("tremor::pair_forces", Kokkos::RangePolicy<ExecSpace>(0, list.pairs), k);
}

}  // namespace detail

// V is a KernelVariant (kernels/contact/variant.hpp) or a bare contact-law evaluator type
// constructible from HookeHistoryParams (e.g. HookeHistory<Damping::restitution>: the
// general kernels); the law is built from the system's parameters.
// pred: the predicted velocities of the current state (kick_drift_predict or
// predict_velocities). uniform: the monodisperse variant's constants (ignored otherwise).
template <class V>
void compute_pair_forces(const State& state, ContactList& list, const PredictedVelocities& pred,
                         const UniformGrains& uniform = {}) {
  using Variant = variant_of_t<V>;
  if constexpr (Variant::monodisperse) {
    if (state.systems != 1 || !uniform.uniform)
      throw std::runtime_error("compute_pair_forces: the monodisperse variant needs one system of uniform grains");
    detail::launch_pair_forces<Variant, true>(state, list, pred, uniform);
  } else if (state.systems == 1) {
    detail::launch_pair_forces<Variant, true>(state, list, pred, uniform);
  } else {
    detail::launch_pair_forces<Variant, false>(state, list, pred, uniform);
  }
}

namespace detail {
// Per-grain sum of pair forces plus body forces (gravity, preparation drag) on free grains;
// with Kick, the free grains then get the second half-kick with the new force and torque
// (what integrate_second_half does, fused into the same pass). Angular = false
// (frictionless variant): no torque terms are read, no torque is written (the torques stay
// as they are, zero: see advance() in kernels/step.hpp) and omega gets no kick.
template <bool Kick, bool Angular>
void gather(const State& state, const ContactList& list) {
  const Grains& g = state.grains;
  auto f = g.force, t = g.torque, v = g.velocity, w = g.omega;
  auto rad = g.radius, mass = g.mass, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  auto off = list.row_offset, roff = list.rev_offset, rev = list.rev_pair;
  auto pf = list.force, pt = list.torque_term;
  // Plain `if` on the template flags inside the lambda (the constant branch folds away):
  // CUDA's extended lambdas cannot first-capture a variable inside `if constexpr`.
  Kokkos::parallel_for(
      "tremor::gather_forces", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        Vec3 fi, tt;
        const int row_end = off(i + 1), rev_end = roff(i + 1);
        for (int p = off(i); p < row_end; ++p) {
          fi += get3(pf, p);
          if (Angular) tt += get3(pt, p);
        }
        for (int k = roff(i); k < rev_end; ++k) {
          const int p = rev(k);
          fi -= get3(pf, p);
          if (Angular) tt += get3(pt, p);
        }
        Vec3 ti;
        if (Angular) ti = tt * (-rad(i));
        if (type(i) == free_grain) {
          const SystemParams& sp = params(sys(i));
          const double m = mass(i);
          const Vec3 vi = get3(v, i);
          fi += Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]} * m - vi * (sp.drag * m);
          if (Kick) {
            const double hm = 0.5 * sp.dt * inv_m(i);
            put3(v, i, vi + fi * hm);
            if (Angular) {
              const double hi = 0.5 * sp.dt * inv_i(i);
              put3(w, i, get3(w, i) + ti * hi);
            }
          }
        }
        put3(f, i, fi);
        if (Angular) put3(t, i, ti);
      });
}
}  // namespace detail

// Per-grain sum of pair forces plus body forces (gravity, preparation drag) on free grains.
template <bool Angular = true>
void gather_forces(const State& state, const ContactList& list) {
  detail::gather<false, Angular>(state, list);
}

// gather_forces, then the second half-kick of the free grains (integrate_second_half).
template <bool Angular = true>
void gather_forces_and_kick(const State& state, const ContactList& list) {
  detail::gather<true, Angular>(state, list);
}

}  // namespace tremor
