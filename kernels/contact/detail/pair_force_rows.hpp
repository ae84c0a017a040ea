#pragma once
// The portable pair kernel (kernels/kernel_set.hpp): one row of the half list per work
// item, grain i and its partners, the contact law on each touching pair, and the pair's
// force and torque added to both grains ("newton on"): atomically where several threads run
// rows at once, plainly where one thread runs them all in row order (Kokkos::Serial, and the
// host-tuned kernel's scalar rows, detail/host_pair_forces.hpp, which derive from this).
// Equations: docs/physics.md.
#include <cstdint>
#include <type_traits>

#include "kernels/contact/variant.hpp"
#include "kernels/integrate/predicted_velocities.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"

namespace tremor {
namespace detail {

template <bool Atomic>
KOKKOS_FORCEINLINE_FUNCTION void add3(const DeviceView<double* [3]>& v, int i, const Vec3& a) {
  if constexpr (Atomic) {
    Kokkos::atomic_add(&v(i, 0), a.x);
    Kokkos::atomic_add(&v(i, 1), a.y);
    Kokkos::atomic_add(&v(i, 2), a.z);
  } else {
    v(i, 0) += a.x;
    v(i, 1) += a.y;
    v(i, 2) += a.z;
  }
}

// One row of the half list per call: grain i and its partners. OneSystem: every grain
// belongs to system 0, whose parameters are captured by value (one_L, one_dt, one_law:
// from state.params_host(0)) instead of being read through params(sys(i)) for every row.
// Variant: a KernelVariant (kernels/contact/variant.hpp). Atomic: the partner's share (and
// the row's own) is added atomically.
template <class Variant, bool OneSystem, bool Atomic>
struct PairForceRows {
  using Law = typename Variant::law;
  static constexpr bool angular = Variant::angular;

  DeviceView<double*[3]> x, pv, prw;  // positions, predicted v and R w (PredictedVelocities)
  DeviceView<double*[3]> f, t;        // grain forces and torques, zero before the launch
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> sys;
  DeviceView<SystemParams*> params;
  DeviceView<int*> row_offset, first, second;
  DeviceView<double* [3]> shear;
  DeviceView<std::uint8_t*> active;
  double one_L = 0, one_dt = 0;
  Law one_law{};

  KOKKOS_FORCEINLINE_FUNCTION void operator()(int i) const {
    const int begin = row_offset(i), end = row_offset(i + 1);
    if (begin == end) return;
    if constexpr (OneSystem) {
      row(i, begin, end, one_L, one_dt, one_law);
    } else {
      const SystemParams& sp = params(sys(i));
      row(i, begin, end, sp.L, sp.dt, Law{sp.contact});
    }
  }

  KOKKOS_FORCEINLINE_FUNCTION void row(int i, int begin, int end, double L, double dt, const Law& law) const {
    // Grain i is loaded once for its whole row.
    const Vec3 xi = load3(x, i), vi = load3(pv, i);
    Vec3 rwi;
    if constexpr (angular) rwi = load3(prw, i);
    const double ri = rad(i), imi = inv_m(i);
    Vec3 fi, tti;  // sums over the row: force on i, and of n x F_t
    for (int p = begin; p < end; ++p) {
      const int j = second(p);
      const Vec3 delta = pair_separation(xi, load3(x, j), L);
      const double rsq = norm2(delta);
      const double rj = rad(j);
      const double radsum = ri + rj;
      if (rsq >= radsum * radsum) {
        // Apart: the history is forgotten and the pair contributes nothing. Its history is
        // already zero unless it touched (or was written) since the last evaluation.
        // (Without angular work the history is still cleared, rarely, so that it and a
        // checkpoint read as in the general path.)
        if (active(p)) {
          store3(shear, p, Vec3{});
          active(p) = 0;
        }
        continue;
      }
      // Damping and sliding use the velocities predicted at the force's time level,
      // v(t+dt) ~ v(t+dt/2) + dt/2 F(t)/m (F still holds the previous step's forces):
      // the half-step velocity alone errs in e_n by O(dt/t_c), ~1.5% at dt = t_c/50.
      // They are computed once per grain (kernels/integrate/verlet.hpp, PredictedVelocities).
      const Vec3 vrel = vi - load3(pv, j);
      // Without angular work the law is frictionless and reads neither R w nor the history.
      Vec3 wsum, h;
      if constexpr (angular) {
        wsum = rwi + load3(prw, j);
        h = load3(shear, p);
      }
      const ContactForce c = law.evaluate(delta, rsq, radsum, vrel, wsum, 1.0 / (imi + inv_m(j)), dt, h);
      fi += c.force;
      add3<Atomic>(f, j, -c.force);
      if constexpr (angular) {
        store3(shear, p, h);
        tti += c.torque_term;
        add3<Atomic>(t, j, c.torque_term * (-rj));  // -R_j (n x F_t)
      }
      active(p) = 1;
    }
    add3<Atomic>(f, i, fi);
    if constexpr (angular) add3<Atomic>(t, i, tti * (-ri));  // -R_i (n x F_t)
  }
};

// The row kernel for this state and list (the per-launch constants filled in).
template <class Variant, bool OneSystem, bool Atomic>
PairForceRows<Variant, OneSystem, Atomic> pair_force_rows(const State& state, const ContactList& list,
                                                          const PredictedVelocities& pred) {
  using Law = typename Variant::law;
  const Grains& g = state.grains;
  PairForceRows<Variant, OneSystem, Atomic> k;
  k.x = g.position;
  k.pv = pred.v;
  k.prw = pred.rw;
  k.f = g.force;
  k.t = g.torque;
  k.rad = g.radius;
  k.inv_m = g.inv_mass;
  k.sys = g.system;
  k.params = state.params;
  k.row_offset = list.row_offset;
  k.first = list.first;
  k.second = list.second;
  k.shear = list.shear;
  k.active = list.active;
  if constexpr (OneSystem) {
    const SystemParams& sp = state.params_host(0);
    k.one_L = sp.L;
    k.one_dt = sp.dt;
    k.one_law = Law{sp.contact};
  }
  return k;
}

// Calls f(std::integral_constant<bool, OneSystem>) with OneSystem = one system in the state.
template <class F>
void with_system_count(const State& state, const F& f) {
  if (state.systems == 1) {
    f(std::true_type{});
  } else {
    f(std::false_type{});
  }
}

}  // namespace detail
}  // namespace tremor
