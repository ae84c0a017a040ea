#pragma once
// The one pair driver: evaluates a contact law on every listed pair, row by row, and adds
// the pair's force and torque to both grains at once (half list, "newton on"). The portable
// form (detail/pair_force_rows.hpp) runs each row as a work item on its execution space and
// adds the partner's share atomically (plainly on Serial); the host-tuned form
// (detail/host_pair_forces.hpp) follows a RowSchedule without atomics, in SIMD batches.
// No per-pair force is stored: StoredPairForce rebuilds it from the history the step left,
// for the layer sampler, the health check and tests. Equations: docs/physics.md. Design
// and measurements: docs/performance.md, "Pair forces without a gather".
//
// Variants chosen once per launch, not per pair: with one system in the state, its
// parameters and the contact law are captured by value instead of being read through
// params(sys(i)) for every row. The kernel variant of kernels/contact/variant.hpp
// (frictionless without angular work) is a template parameter too.
#include "kernels/contact/detail/host_pair_forces.hpp"
#include "kernels/contact/detail/pair_force_rows.hpp"
#include "kernels/contact/variant.hpp"
#include "kernels/integrate/predicted_velocities.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/neighbor/row_schedule.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

// Adds every listed pair's contact force and torque to the grains' force and torque, which
// must be zero before (kick_drift_predict and compute_forces zero them).
// V is a KernelVariant (kernels/contact/variant.hpp) or a bare contact-law evaluator type
// constructible from HookeHistoryParams (e.g. HookeHistory<Damping::restitution>: the
// general kernels); the law is built from the system's parameters.
// pred: the predicted velocities of the current state (kick_drift_predict or
// predict_velocities).
// The portable form: one work item per row, on Space; the schedule and the near pairs'
// displacement test are the host-tuned form's (its overloads on HostTuned are in
// detail/host_pair_forces.hpp) and are not read.
template <class V, class Space>
void compute_pair_forces(Portable<Space>, const State& state, ContactList& list, const RowSchedule&,
                         const PredictedVelocities& pred, NearDisplacement = {}) {
  using Variant = variant_of_t<V>;
  detail::with_system_count(state, [&](auto one_system) {
    const auto rows = detail::pair_force_rows<Variant, decltype(one_system)::value, Portable<Space>::atomic_scatter>(
        state, list, pred);
    Kokkos::parallel_for("tremor::pair_forces", Kokkos::RangePolicy<Space>(0, list.rows), rows);
  });
}

// The force on `first` from `second` of pair p at the last evaluation (zero for a pair
// apart), rebuilt from the positions, the predicted velocities of that evaluation and the
// history it left (HookeHistory::force_from_history: bit for bit the step's force for a
// sticking contact, to rounding for a sliding one). Valid after a step or compute_forces
// until the state changes (Simulation::reorder permutes the predicted velocities along).
// Law: a contact law (HookeHistory<Mode, Friction>); parameters per system.
template <class Law>
struct StoredPairForce {
  DeviceView<double*[3]> x, pv, prw, shear;
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> first, second, sys;
  DeviceView<SystemParams*> params;

  StoredPairForce(const State& state, const ContactList& list, const PredictedVelocities& pred)
      : x(state.grains.position),
        pv(pred.v),
        prw(pred.rw),
        shear(list.shear),
        rad(state.grains.radius),
        inv_m(state.grains.inv_mass),
        first(list.first),
        second(list.second),
        sys(state.grains.system),
        params(state.params) {}

  KOKKOS_INLINE_FUNCTION Vec3 operator()(int p) const {
    const int i = first(p), j = second(p);
    const SystemParams& sp = params(sys(i));
    const double L = sp.L;
    const Vec3 delta = pair_separation(load3(x, i), load3(x, j), L);
    const double rsq = norm2(delta);
    const double radsum = rad(i) + rad(j);
    if (rsq >= radsum * radsum) return Vec3{};
    const Law law{sp.contact};
    Vec3 wsum;  // the frictionless variant predicts no R w
    if constexpr (Law::friction) wsum = load3(prw, i) + load3(prw, j);
    return law.force_from_history(delta, rsq, radsum, load3(pv, i) - load3(pv, j), wsum,
                                  law.normal_damping(1.0 / (inv_m(i) + inv_m(j))), load3(shear, p));
  }
};

// Every pair's StoredPairForce, in a new view of list.pairs rows.
template <class Law, class Space = ExecSpace>
DeviceView<double* [3]> stored_pair_forces(const State& state, const ContactList& list,
                                           const PredictedVelocities& pred) {
  DeviceView<double* [3]> out("stored_pair_forces", list.pairs);
  const StoredPairForce<Law> force(state, list, pred);
  Kokkos::parallel_for(
      "tremor::stored_pair_forces", Kokkos::RangePolicy<Space>(0, list.pairs),
      KOKKOS_LAMBDA(int p) { store3(out, p, force(p)); });
  return out;
}

}  // namespace tremor
