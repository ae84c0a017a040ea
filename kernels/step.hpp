#pragma once
// One time step, velocity Verlet, for every system in the state:
//   wall states -> first half-kick + drift + wall-grain move + predicted velocities +
//   displacement check + zeroed forces (one kernel) -> neighbour update -> pair forces,
//   added to both grains -> wall forces -> second half of the top wall -> body forces +
//   second half-kick of the free grains (one kernel, shared with the next step's first
//   half-kick where advance() goes on: finish_kick_drift_predict).
// Template arguments: Set, a kernel set (kernels/kernel_set.hpp: Portable<Space> or
// HostTuned), chosen once per run by with_kernel_set(); V, a KernelVariant
// (kernels/contact/variant.hpp: the contact law and the work the scene lets the kernels
// skip), chosen once per run by with_kernel_variant(), or a bare contact law (the general
// kernels), chosen by with_contact_law().
#include <type_traits>

#include "kernels/contact/hooke_history.hpp"
#include "kernels/contact/pair_forces.hpp"
#include "kernels/contact/variant.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/neighbor/neighbor_list.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {

namespace detail {
// Without angular work nothing writes the torques: they are set to zero here, before any
// kernel of the variant runs, so that they read as zero whatever the state was loaded with
// (the general path writes them from its first pair kernel on).
template <class Variant, class Set>
void zero_torques_without_angular_work(State& state) {
  if constexpr (!Variant::angular) fill_view<Set>(state.grains.torque, 0.0);
}
}  // namespace detail

// Forces of the current state from scratch (before the first step): predicted velocities
// (from the forces the state holds), pair forces, body forces, wall forces.
template <class Set, class V>
void compute_forces(State& state, NeighborList& neighbors, PredictedVelocities& pred) {
  using Variant = variant_of_t<V>;
  const Set set;
  detail::zero_torques_without_angular_work<Variant, Set>(state);
  predict_velocities<Variant::angular>(set, state, pred);
  zero_forces<Variant::angular>(set, state);
  compute_pair_forces<Variant>(set, state, neighbors.contacts(), neighbors.schedule(), pred);
  finish_forces<Variant::angular>(set, state);
  reduce_wall_forces(set, state);
}

// L: periodic side used for binning (every system of a state shares the grid).
// pred: the predicted velocities (sized here; StoredPairForce reads them after the step).
template <class Set, class V>
void advance(State& state, NeighborList& neighbors, PredictedVelocities& pred, double L, std::int64_t steps) {
  using Variant = variant_of_t<V>;
  const Set set;
  detail::zero_torques_without_angular_work<Variant, Set>(state);
  if (steps <= 0) return;
  // The kick also does the near pairs' displacement test (a rebuild in between makes the
  // near pairs stale, and the pair launch then finds them again).
  NearDisplacement near;
  advance_wall_states_first_half(set, state);
  double d2 =
      kick_drift_predict<Variant::angular>(set, state, pred, neighbors.build_positions(), &neighbors.contacts(), &near);
  for (std::int64_t s = 0; s < steps; ++s) {
    neighbors.update_after_check<Set>(state.grains, L, d2);
    compute_pair_forces<Variant>(set, state, neighbors.contacts(), neighbors.schedule(), pred, near);
    // The walls' work reads and writes no free grain, so it comes before the free grains'
    // second half-kick, which then shares one pass with the next step's first half.
    reduce_wall_forces(set, state);
    advance_wall_states_second_half(set, state);
    if (s + 1 < steps) {
      advance_wall_states_first_half(set, state);
      d2 = finish_kick_drift_predict<Variant::angular>(set, state, pred, neighbors.build_positions(),
                                                       &neighbors.contacts(), &near);
    } else {
      finish_forces_and_kick<Variant::angular>(set, state);
    }
  }
  // Inside the loop the next first half overwrote the top-wall grains' velocity before
  // anything read it; the state handed back carries the wall's velocity at t+dt.
  set_top_wall_grain_velocity(set, state);
}

}  // namespace tremor
