#pragma once
// One time step, velocity Verlet, for every system in the state:
//   first half-kick + drift (grains, walls) -> neighbour update -> pair forces -> gather
//   -> wall forces -> second half-kick.
// The contact law is a template parameter, chosen once per run by with_contact_law().
#include <type_traits>

#include "kernels/contact/hooke_history.hpp"
#include "kernels/contact/pair_forces.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/neighbor/neighbor_list.hpp"
#include "kernels/walls/walls.hpp"

namespace tremor {

template <class Law>
void compute_forces(State& state, NeighborList& neighbors) {
  compute_pair_forces<Law>(state, neighbors.contacts());
  gather_forces(state, neighbors.contacts());
  reduce_wall_forces(state);
}

// L: periodic side used for binning (every system of a state shares the grid).
template <class Law>
void advance(State& state, NeighborList& neighbors, double L, std::int64_t steps) {
  for (std::int64_t s = 0; s < steps; ++s) {
    integrate_first_half(state);
    advance_walls_first_half(state);
    neighbors.update(state.grains, L);
    compute_forces<Law>(state, neighbors);
    integrate_second_half(state);
    advance_walls_second_half(state);
  }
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
