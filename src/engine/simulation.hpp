#pragma once
// A State plus its neighbour list, advanced by the step kernels of the contact law chosen
// once at construction. The engine's run phases, the tests and the benchmarks drive this.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/contact/variant.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/neighbor/neighbor_list.hpp"
#include "kernels/sample/contact_frame.hpp"
#include "kernels/sample/layer_sampler.hpp"
#include "kernels/sample/thermo.hpp"
#include "kernels/state/state.hpp"
#include "kernels/state/system_slice.hpp"
#include "src/io/packing_file.hpp"
#include "src/observables/records.hpp"

namespace tremor {

// Which step kernels a Simulation runs: the variant the scene allows (kernels/contact/
// variant.hpp: frictionless without angular work), or the general kernels, which every
// scene can run (tests, benchmarks).
enum class KernelChoice { specialised, general };

// The tangential history of a system's pairs (slice: a whole one-system state, or one
// system of an ensemble), by the ids its grains have alone (id_a < id_b), for the pairs
// whose history is not zero (every bit of every component), in list order. Copies the list
// to the host.
std::vector<ContactHistoryEntry> contact_history(const State& state, const ContactList& list, const SystemSlice& slice);
// Replaces the history of every pair of the slice by that of the entry with the same two ids
// (ids alone; either order: (b, a) gets the opposite shear), or by zero if there is none.
// Entries whose pair is not listed are ignored; returns how many were. Throws
// std::invalid_argument for two entries of one pair. kernels: the set that runs the state
// (the active flags are written by one of its launches).
std::size_t set_contact_history(const State& state, ContactList& list, const SystemSlice& slice,
                                const std::vector<ContactHistoryEntry>& entries, KernelSetName kernels);

class Simulation {
 public:
  // friction = false selects the frictionless law (no tangential force, no torques).
  // The kernel variant is chosen here, once, from the scene: `variant` = general forces the
  // general kernels. near_skin: of the host-tuned pair kernel's near pairs
  // (ContactList::NearPairs; 0 = walk every listed pair; the results are the same bit for
  // bit). kernels: the kernel set (kernels/kernel_set.hpp), also chosen here, once; throws
  // std::invalid_argument for a set the build cannot run.
  Simulation(State state, Damping damping, bool friction, double skin, KernelChoice variant = KernelChoice::specialised,
             double near_skin = default_near_skin, KernelSetName kernels = default_kernel_set());

  // Builds the neighbour list and evaluates forces, so the first step starts from them.
  void initialize();
  // Rebuilds the neighbour list now (wraps, bins, carries the history), with this run's
  // kernel set.
  void rebuild_neighbors();
  void advance(std::int64_t steps);
  // Re-orders the grains (new index i holds the grain at old_index[i]) and carries the
  // contact history along; types must stay in their blocks. Rebuilds the neighbour list.
  void reorder(const std::vector<int>& old_index);
  // Re-orders the grains of each block (bottom wall, top wall, free) by position: by cell
  // of side cutoff, x slowest, then y, then z, ties by id, so the order is a function of
  // the positions and ids alone, whatever the order before. Keeps the pair kernel's slabs
  // (kernels/neighbor/row_schedule.hpp) contiguous in memory and a row's partners close by.
  // Returns false (and changes nothing) if the order is already that one. Downloads the
  // positions; meant for every few thousand steps (neighbor.sort_every), not every step.
  bool sort_spatially();

  // Tangential contact history of the current neighbour list, by permanent ids (id_a <
  // id_b), for the pairs whose history is not zero (every bit of every component), in
  // list order. Copies the list to the host.
  std::vector<ContactHistoryEntry> contact_history() const;
  // After initialize(): replaces the history of every pair of the current list by that of
  // the entry with the same two ids (either order; (b, a) gets the opposite shear), or by
  // zero if there is none. Entries whose pair is not in the list are ignored; returns how
  // many were. Throws std::invalid_argument for two entries of one pair.
  std::size_t set_contact_history(const std::vector<ContactHistoryEntry>& entries);

  // Diagnostics of the current state (reductions; copies a few numbers to the host).
  ThermoRecord thermo();

  // The layer sums of the current state (after a step or initialize()), with each pair's
  // force rebuilt for this run's contact law (StoredPairForce, kernels/contact/pair_forces.hpp).
  LayerSums sample_layers(LayerSampler& sampler) const;
  // Every listed pair's force on `first` from `second` at the last evaluation (zero for
  // pairs apart), in a new device view of contacts().pairs rows (StoredPairForce): for the
  // health check and tests; the step itself stores no per-pair force.
  DeviceView<double* [3]> pair_forces() const;
  // The touching pairs with their forces (this run's law), branch vectors and overlaps,
  // gathered by the run's kernel set and copied to the host (kernels/sample/contacts.hpp).
  ContactFrame contacts() const;

  State& state() { return state_; }
  const State& state() const { return state_; }
  NeighborList& neighbors() { return neighbors_; }
  std::int64_t step() const { return step_; }
  int free_grains() const;

  // Replace the parameters / wall state of system 0 (host -> device, outside the loop);
  // set_params keeps the grain ranges of the current layout.
  void set_params(const SystemParams& params);
  void set_walls(const WallState& walls);
  SystemParams params() const { return state_.params_host(0); }
  WallState walls();  // downloads

  // The kernel set in use, and the execution space its kernels launch on.
  KernelSetName kernels() const { return kernels_; }
  std::string kernel_space() const { return kernel_set_space(kernels_); }

  // The kernel variant in use: "general" or "frictionless".
  const std::string& kernel_variant() const { return variant_name_; }
  // The flags the variant was chosen from (with_kernel_variant(damping, friction, flags)).
  const VariantFlags& kernel_flags() const { return flags_; }

 private:
  using AdvanceFn = void (*)(State&, NeighborList&, PredictedVelocities&, double, std::int64_t);
  using ForcesFn = void (*)(State&, NeighborList&, PredictedVelocities&);
  State state_;
  VariantFlags flags_;
  std::string variant_name_;
  Damping damping_;
  bool friction_;
  KernelSetName kernels_;
  NeighborList neighbors_;
  PredictedVelocities predicted_;  // scratch of the step kernels
  AdvanceFn advance_ = nullptr;
  ForcesFn forces_ = nullptr;
  std::int64_t step_ = 0;
};

}  // namespace tremor
