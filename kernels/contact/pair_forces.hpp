#pragma once
// The one pair driver: evaluates a contact law on every candidate pair, stores the pair's
// force, then gathers per-grain forces and torques through the forward and reverse pair
// indices (no atomics, deterministic summation order). Equations: docs/physics.md.
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

// Law is a contact-law evaluator type constructible from HookeHistoryParams (e.g.
// HookeHistory<Damping::restitution>); it is built per pair from the system's parameters.
template <class Law>
void compute_pair_forces(const State& state, ContactList& list) {
  const Grains& g = state.grains;
  auto x = g.position, v = g.velocity, w = g.omega, f = g.force, t = g.torque;
  auto rad = g.radius, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto sys = g.system;
  auto params = state.params;
  auto first = list.first, second = list.second;
  auto shear = list.shear, pf = list.force, pt = list.torque_term;
  Kokkos::parallel_for(
      "tremor::pair_forces", Kokkos::RangePolicy<ExecSpace>(0, list.pairs), KOKKOS_LAMBDA(int p) {
        const int i = first(p), j = second(p);
        const SystemParams& sp = params(sys(i));
        const Vec3 delta{minimum_image(x(i, 0) - x(j, 0), sp.L), minimum_image(x(i, 1) - x(j, 1), sp.L),
                         x(i, 2) - x(j, 2)};
        const double rsq = norm2(delta);
        const double radsum = rad(i) + rad(j);
        if (rsq >= radsum * radsum) {
          store3(shear, p, Vec3{});
          store3(pf, p, Vec3{});
          store3(pt, p, Vec3{});
          return;
        }
        const double meff = 1.0 / (inv_m(i) + inv_m(j));
        // Damping and sliding use the velocities predicted at the force's time level,
        // v(t+dt) ~ v(t+dt/2) + dt/2 F(t)/m (F still holds the previous step's forces):
        // the half-step velocity alone errs in e_n by O(dt/t_c), ~1.5% at dt = t_c/50.
        const double hdt = 0.5 * sp.dt;
        const Vec3 vi = load3(v, i) + load3(f, i) * (hdt * inv_m(i));
        const Vec3 vj = load3(v, j) + load3(f, j) * (hdt * inv_m(j));
        const Vec3 wi = load3(w, i) + load3(t, i) * (hdt * inv_i(i));
        const Vec3 wj = load3(w, j) + load3(t, j) * (hdt * inv_i(j));
        const Vec3 vrel = vi - vj;
        const Vec3 wsum = wi * rad(i) + wj * rad(j);
        Vec3 h = load3(shear, p);
        const Law law{sp.contact};
        const ContactForce c = law.evaluate(delta, rsq, radsum, vrel, wsum, meff, sp.dt, h);
        store3(shear, p, h);
        store3(pf, p, c.force);
        store3(pt, p, c.torque_term);
      });
}

// Per-grain sum of pair forces plus body forces (gravity, preparation drag) on free grains.
inline void gather_forces(const State& state, const ContactList& list) {
  const Grains& g = state.grains;
  auto f = g.force, t = g.torque, v = g.velocity;
  auto rad = g.radius, mass = g.mass;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  auto off = list.row_offset, roff = list.rev_offset, rev = list.rev_pair;
  auto pf = list.force, pt = list.torque_term;
  Kokkos::parallel_for(
      "tremor::gather_forces", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        Vec3 fi, tt;
        for (int p = off(i); p < off(i + 1); ++p) {
          fi += load3(pf, p);
          tt += load3(pt, p);
        }
        for (int k = roff(i); k < roff(i + 1); ++k) {
          const int p = rev(k);
          fi -= load3(pf, p);
          tt += load3(pt, p);
        }
        if (type(i) == free_grain) {
          const SystemParams& sp = params(sys(i));
          const double m = mass(i);
          fi += Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]} * m - load3(v, i) * (sp.drag * m);
        }
        store3(f, i, fi);
        store3(t, i, tt * (-rad(i)));
      });
}

}  // namespace tremor
