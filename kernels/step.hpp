#pragma once
// One time step, velocity Verlet, for every system in the state:
//   wall states -> first half-kick + drift + wall-grain move + predicted velocities +
//   displacement check (one kernel) -> neighbour update -> pair forces -> gather + second
//   half-kick of the free grains (one kernel) -> wall forces -> second half of the top wall.
// The contact law is a template parameter, chosen once per run by with_contact_law().
#include <type_traits>

#include "kernels/contact/hooke_history.hpp"
#include "kernels/contact/pair_forces.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/neighbor/neighbor_list.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {

// Forces of the current state from scratch (before the first step): predicted velocities,
// pair forces, gather, wall forces.
template <class Law>
void compute_forces(State& state, NeighborList& neighbors, PredictedVelocities& pred) {
  predict_velocities(state, pred);
  compute_pair_forces<Law>(state, neighbors.contacts(), pred);
  gather_forces(state, neighbors.contacts());
  reduce_wall_forces(state);
}

// L: periodic side used for binning (every system of a state shares the grid).
// pred: scratch for the predicted velocities (sized here).
template <class Law>
void advance(State& state, NeighborList& neighbors, PredictedVelocities& pred, double L, std::int64_t steps) {
  for (std::int64_t s = 0; s < steps; ++s) {
    advance_wall_states_first_half(state);
    const double d2 = kick_drift_predict(state, pred, neighbors.build_positions());
    neighbors.update_after_check(state.grains, L, d2);
    compute_pair_forces<Law>(state, neighbors.contacts(), pred);
    gather_forces_and_kick(state, neighbors.contacts());
    reduce_wall_forces(state);
    advance_wall_states_second_half(state);
  }
  // Inside the loop the next first half overwrote the top-wall grains' velocity before
  // anything read it; the state handed back carries the wall's velocity at t+dt.
  if (steps > 0) set_top_wall_grain_velocity(state);
}

template <class T>
struct TypeTag {
  using type = T;
};

// Calls f(TypeTag<Law>{}) with the law for this damping mode and friction setting.
template <class F>
decltype(auto) with_contact_law(Damping mode, bool friction, F&& f) {
  if (mode == Damping::restitution) {
    if (friction) return f(TypeTag<HookeHistory<Damping::restitution, true>>{});
    return f(TypeTag<HookeHistory<Damping::restitution, false>>{});
  }
  if (friction) return f(TypeTag<HookeHistory<Damping::lammps, true>>{});
  return f(TypeTag<HookeHistory<Damping::lammps, false>>{});
}

}  // namespace tremor
