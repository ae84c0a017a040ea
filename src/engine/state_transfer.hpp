#pragma once
// Between the host's descriptions of grains (HostScene of src/scene, PackingData of
// src/io/packing_file.hpp: plain data, no Kokkos) and the device State the kernels advance.
#include <vector>

#include "kernels/state/state.hpp"
#include "kernels/state/system_slice.hpp"
#include "src/io/packing_file.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

// Uploads one scene as a one-system State (ranges, inverse masses and inertia filled in).
State to_state(const HostScene& scene);

// Reads grains back (for tests, checkpoints and output).
std::vector<HostGrain> download_grains(const State& state);
// The grains [begin, end) of the state (one system of several), in state order.
std::vector<HostGrain> download_grains(const State& state, int begin, int end);

// The packing of a one-system state: grains sorted by permanent id (downloaded with their
// forces and torques), walls, L and top_mass from the parameters, and `contacts` (e.g.
// Simulation::contact_history()), sorted by (id_a, id_b).
PackingData packing_from_state(const State& state, std::vector<ContactHistoryEntry> contacts, double density);
// The same for one system of a state of several (src/engine/ensemble.hpp): its grains, by
// their ids alone (id - slice.id_offset), and its walls and parameters.
PackingData packing_from_state(const State& state, std::vector<ContactHistoryEntry> contacts, double density,
                               const SystemSlice& slice);

// For a state built by to_state(packing_scene(packing, ...)) after Simulation::initialize():
// replaces the grain forces and torques that initialize() computed, and the wall state
// (whose contact forces it also recomputed), by the saved ones.
void restore_packing_forces(State& state, const PackingData& packing);
// The same for one system of a state of several, its grains in the packing's order.
void restore_packing_forces(State& state, const PackingData& packing, const SystemSlice& slice);

}  // namespace tremor
