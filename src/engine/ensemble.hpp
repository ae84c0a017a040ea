#pragma once
// Batched ensembles: K independent systems (different seeds, packings or parameters:
// Gamma, A~, v, mu_g, e_n, ...) held in one State and advanced together by the same kernel
// launches of advance<Law> (kernels/step.hpp). The neighbour list keeps the systems apart
// and rebuilds each exactly when it would be rebuilt alone, so every system's trajectory is
// bit-identical to the same system run alone by Simulation on the same backend
// (tests/test_ensemble.cpp). docs/ensemble.md describes the API and its limits.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/integrate/verlet.hpp"
#include "kernels/neighbor/neighbor_list.hpp"
#include "kernels/sample/contact_frame.hpp"
#include "kernels/sample/layer_sampler.hpp"
#include "kernels/sample/thermo.hpp"
#include "kernels/state/state.hpp"
#include "kernels/state/system_slice.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/io/packing_file.hpp"
#include "src/observables/records.hpp"

namespace tremor {

class Ensemble {
 public:
  // One system per scene, in this order; each keeps its own SystemParams (ranges are filled
  // in) and WallState. Every scene must have the same periodic side L (the neighbour update
  // takes one L) and at least one grain. The contact law is one template for all: damping
  // mode `damping`, frictional if any system has mu_g > 0 (a frictionless system then runs
  // the frictional law with mu_g = 0, which gives the same forces). skin: of the shared
  // neighbour list; each system's cutoff is its own largest diameter + skin, as alone.
  // near_skin: of the pair kernel's near pairs, as for Simulation. kernels: the kernel set,
  // as for Simulation.
  // Throws std::invalid_argument for an empty list, an empty scene or different L.
  Ensemble(const std::vector<HostScene>& scenes, Damping damping, double skin, double near_skin = default_near_skin,
           KernelSetName kernels = default_kernel_set());

  // Builds the neighbour list and evaluates forces, so the first step starts from them.
  void initialize();
  void advance(std::int64_t steps);

  int systems() const { return state_.systems; }
  KernelSetName kernels() const { return kernels_; }
  bool frictional() const { return friction_; }
  std::int64_t step() const { return step_; }
  State& state() { return state_; }
  const State& state() const { return state_; }
  NeighborList& neighbors() { return neighbors_; }
  const NeighborList& neighbors() const { return neighbors_; }
  // First grain of system s in the State (its grain k is state grain offset(s) + k, with id
  // offset(s) + k: a scene's grain k has id k alone).
  int offset(int s) const { return offsets_.at(static_cast<std::size_t>(s)); }
  int grains_of(int s) const { return offset(s + 1) - offset(s); }
  int total_grains() const { return offsets_.back(); }

  // Per-system parameters (ranges in State indices) and wall state. set_params keeps the
  // grain ranges; both upload at once (outside the step loop).
  SystemParams params(int s) const;
  void set_params(int s, const SystemParams& params);
  WallState walls(int s);  // downloads all wall states
  void set_walls(int s, const WallState& walls);

  // Grains of system s, in its scene order (downloads its rows).
  std::vector<HostGrain> grains(int s) const;
  // Wall friction -F_top,x / F_top,z of system s (0 while F_top,z = 0), as
  // Simulation::thermo defines it.
  double mu_wall(int s);
  // The diagnostics of Simulation::thermo for system s: the same reductions over its grains
  // and pairs (on a backend whose reductions depend on the range's length alone, such as
  // Serial, bit for bit those of the lone system).
  ThermoRecord thermo(int s);

  // ---- Per-system access for a run of each system (src/engine/run_system.hpp) ----
  // System s's grains and pairs (reads the two row offsets that bound its rows).
  SystemSlice slice(int s) const;
  int free_grains(int s) const;
  // Rebuilds system s's neighbour list now, as a lone system's build() (the others keep
  // their rows): before its state is saved, as a lone run rebuilds then.
  void rebuild(int s);
  // Whether system s has friction (mu_g > 0). A frictionless one steps through the
  // frictional law if another has friction (same forces), but is measured and saved with
  // the frictionless law, as alone: sample_layers, pair_forces and contact_history below.
  bool frictional(int s) const;
  // Layer sums of system s (Simulation::sample_layers).
  LayerSums sample_layers(int s, LayerSampler& sampler) const;
  // Every listed pair's force at the last evaluation (Simulation::pair_forces) with system
  // s's law (its rows hold its pairs).
  DeviceView<double* [3]> pair_forces(int s) const;
  // The touching pairs of system s with its law, by its ids alone (Simulation::contacts).
  ContactFrame contacts(int s) const;
  // Tangential history of system s by its ids alone (none for a frictionless system), and
  // its replacement (the functions of src/engine/simulation.hpp on its slice).
  std::vector<ContactHistoryEntry> contact_history(int s) const;
  std::size_t set_contact_history(int s, const std::vector<ContactHistoryEntry>& entries);
  // The packing of system s (packing_from_state), and the forces, torques and walls of a
  // packing put back after initialize() (restore_packing_forces).
  PackingData packing(int s, double density) const;
  void restore_packing_forces(int s, const PackingData& packing);

 private:
  using AdvanceFn = void (*)(State&, NeighborList&, PredictedVelocities&, double, std::int64_t);
  using ForcesFn = void (*)(State&, NeighborList&, PredictedVelocities&);
  State state_;
  std::vector<int> offsets_;  // K + 1
  NeighborList neighbors_;
  PredictedVelocities predicted_;
  AdvanceFn advance_ = nullptr;
  ForcesFn forces_ = nullptr;
  bool friction_ = false;
  Damping damping_ = Damping::restitution;
  KernelSetName kernels_ = default_kernel_set();
  double L_ = 0;
  std::int64_t step_ = 0;
};

}  // namespace tremor
