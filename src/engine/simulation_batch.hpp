#pragma once
// A batch of independent systems for the host-tuned kernels: K Simulations (each with its
// own State, neighbour list and kernel variant, exactly as alone) advanced by one launch
// over the systems, in which each work item steps one whole system in its thread with
// inline launches (kernels/launch.hpp, InlineLaunches). No thread waits for another within the
// launch, and no two threads share a system's cache lines: per core this is what one
// process per system does, in one process. Each system's trajectory is bit-identical to
// the same system run alone by Simulation on the same backend (tests/test_ensemble.cpp).
// The one-State Ensemble (src/engine/ensemble.hpp) is the layout for device backends,
// where one launch over all grains feeds thousands of threads; with the portable kernels
// (on any backend) this class advances the systems one after the other. docs/ensemble.md compares the two.
#include <cstdint>
#include <memory>
#include <vector>

#include "src/engine/simulation.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

class SimulationBatch {
 public:
  // One Simulation per scene, in this order, each as a lone run builds it:
  // Simulation(to_state(scene), damping, mu_g > 0, skin, variant, near_skin, kernels). Unlike the Ensemble, the
  // scenes may differ in L and each system runs its own kernel variant. Throws
  // std::invalid_argument for an empty list, and to_state's std::runtime_error (naming the
  // grain) for a bad scene.
  SimulationBatch(const std::vector<HostScene>& scenes, Damping damping, double skin,
                  KernelChoice variant = KernelChoice::specialised, double near_skin = default_near_skin,
                  KernelSetName kernels = default_kernel_set());

  // Simulations built by the caller, each with its own damping mode, friction and skin
  // (run_batch builds each as `tremor run` does). Throws std::invalid_argument if empty.
  explicit SimulationBatch(std::vector<Simulation> systems);

  // Every system's initialize() (neighbour list and first forces), in one launch.
  void initialize();
  // Every system `steps` steps, in one launch over the systems. An exception thrown while a
  // system steps is rethrown here, after the launch, as std::runtime_error naming the
  // system (the first one, if several threw).
  void advance(std::int64_t steps);
  // An inactive system takes no steps in advance() (a finished run of a batch); all are
  // active at first.
  void set_active(int s, bool active) { active_.at(static_cast<std::size_t>(s)) = active ? 1 : 0; }

  int systems() const { return static_cast<int>(systems_.size()); }
  std::int64_t step() const { return step_; }
  // System s itself: its state, neighbour list, thermo(), contact history, parameters.
  Simulation& system(int s) { return *systems_.at(static_cast<std::size_t>(s)); }
  const Simulation& system(int s) const { return *systems_.at(static_cast<std::size_t>(s)); }
  // The per-system accessors of Ensemble, under the same names, so code written for one
  // layout reads the other.
  int total_grains() const;
  int grains_of(int s) const { return system(s).state().grains.count; }
  SystemParams params(int s) const { return system(s).params(); }
  WallState walls(int s) { return system(s).walls(); }
  // Grains of system s in its State's order (downloads its state).
  std::vector<HostGrain> grains(int s) const;
  // Wall friction -F_top,x / F_top,z of system s, as Simulation::thermo defines it.
  double mu_wall(int s);
  ThermoRecord thermo(int s) { return system(s).thermo(); }

 private:
  template <class Work>
  void for_each_system(const char* what, const Work& work);

  std::vector<std::unique_ptr<Simulation>> systems_;
  std::vector<char> active_;
  std::int64_t step_ = 0;
};

}  // namespace tremor
