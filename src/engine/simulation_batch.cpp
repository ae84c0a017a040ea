#include "src/engine/simulation_batch.hpp"
#include "src/engine/state_transfer.hpp"

#include <fmt/format.h>

#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

#include "kernels/launch.hpp"
#include "src/observables/records.hpp"

namespace tremor {

SimulationBatch::SimulationBatch(const std::vector<HostScene>& scenes, Damping damping, double skin,
                                 KernelChoice variant, double near_skin, KernelSetName kernels) {
  if (scenes.empty()) throw std::invalid_argument("SimulationBatch: no systems");
  systems_.reserve(scenes.size());
  for (const HostScene& scene : scenes)
    systems_.push_back(std::make_unique<Simulation>(to_state(scene), damping, scene.params.contact.friction > 0, skin,
                                                    variant, near_skin, kernels));
  active_.assign(systems_.size(), 1);
}

SimulationBatch::SimulationBatch(std::vector<Simulation> systems) {
  if (systems.empty()) throw std::invalid_argument("SimulationBatch: no systems");
  systems_.reserve(systems.size());
  for (Simulation& sim : systems) systems_.push_back(std::make_unique<Simulation>(std::move(sim)));
  active_.assign(systems_.size(), 1);
}

template <class Work>
void SimulationBatch::for_each_system(const char* what, const Work& work) {
  const int k = systems();
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(k));
  // An exception must not leave a work item (it would end the process inside the parallel
  // region): each is kept and the first rethrown after the launch.
  const auto item = [&](int s) {
    if (!active_[static_cast<std::size_t>(s)]) return;
    try {
      work(*systems_[static_cast<std::size_t>(s)]);
    } catch (...) {
      errors[static_cast<std::size_t>(s)] = std::current_exception();
    }
  };
  bool host_tuned = host_tuned_kernels_available;
  for (const auto& sim : systems_) host_tuned = host_tuned && sim->kernels() == KernelSetName::host;
  if (host_tuned) {
    // One work item per system, handed out one at a time (systems may differ in size and
    // in how often they rebuild); every kernel of a system runs inline in its thread.
    using Policy = Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace, Kokkos::Schedule<Kokkos::Dynamic>>;
    Kokkos::parallel_for("tremor::batch_systems", Policy(0, k, Kokkos::ChunkSize(1)), [&](int s) {
      const detail::InlineLaunches inline_launches;
      item(s);
    });
    Kokkos::fence();
  } else {
    for (int s = 0; s < k; ++s) item(s);
  }
  for (int s = 0; s < k; ++s) {
    if (!errors[static_cast<std::size_t>(s)]) continue;
    try {
      std::rethrow_exception(errors[static_cast<std::size_t>(s)]);
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("SimulationBatch::{}: system {}: {}", what, s, e.what()));
    } catch (...) {
      throw std::runtime_error(fmt::format("SimulationBatch::{}: system {}: unknown error", what, s));
    }
  }
}

void SimulationBatch::initialize() {
  for_each_system("initialize", [](Simulation& sim) { sim.initialize(); });
}

void SimulationBatch::advance(std::int64_t steps) {
  for_each_system("advance", [steps](Simulation& sim) { sim.advance(steps); });
  step_ += steps;
}

int SimulationBatch::total_grains() const {
  int n = 0;
  for (const auto& sim : systems_) n += sim->state().grains.count;
  return n;
}

std::vector<HostGrain> SimulationBatch::grains(int s) const { return download_grains(system(s).state()); }

double SimulationBatch::mu_wall(int s) { return wall_friction(walls(s)); }

}  // namespace tremor
