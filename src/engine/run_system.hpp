#pragma once
// The system a run's phases (src/engine/point_run.hpp) act on between two advances: a lone
// Simulation (`tremor run`) or one system of an Ensemble (`tremor run --batch`, every
// system advanced by the same kernel launches). The caller advances it; at each event the
// run reads its diagnostics, samples its layers, checks its health and saves it through this
// interface, so both kinds write the same files in the same way.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "kernels/sample/contact_frame.hpp"
#include "kernels/sample/layer_sampler.hpp"
#include "src/engine/ensemble.hpp"
#include "src/engine/health.hpp"
#include "src/engine/simulation.hpp"
#include "src/io/packing_file.hpp"

namespace tremor {

class RunSystem {
 public:
  virtual ~RunSystem() = default;

  virtual int grain_count() const = 0;  // free and wall grains
  virtual int free_grains() const = 0;
  virtual std::int64_t step() const = 0;
  virtual std::int64_t rebuilds() const = 0;
  virtual KernelSetName kernels() const = 0;
  virtual SystemParams params() const = 0;
  virtual void set_params(const SystemParams& params) = 0;  // keeps the grain ranges
  virtual WallState walls() = 0;
  virtual void set_walls(const WallState& walls) = 0;

  virtual ThermoRecord thermo() = 0;
  virtual LayerSums sample_layers(LayerSampler& sampler) = 0;
  // HealthMonitor::check of this system; its skin overruns are reset.
  virtual std::optional<BlowUp> check_health(HealthMonitor& monitor, std::int64_t phase_step,
                                             const double* kinetic_energy) = 0;

  // Memory order by position (Simulation::sort_spatially); false if unchanged.
  virtual bool sort_spatially() = 0;
  // The neighbour-list rebuild before the state is saved (a run restored from the file
  // builds its list from these positions); the run goes on from the rebuilt list.
  virtual void rebuild_neighbors() = 0;
  // The packing of the current state, with its contact history (packing_from_state).
  virtual PackingData packing(double density) = 0;
  // After the first force evaluation: the history and forces of a packing read from a file.
  virtual std::size_t set_contact_history(const std::vector<ContactHistoryEntry>& entries) = 0;
  virtual void restore_packing_forces(const PackingData& packing) = 0;

  // The touching pairs at the last evaluation, gathered where the state lives and copied to
  // the host (output.contacts_every; kernels/sample/contacts.hpp).
  virtual ContactFrame contacts() const = 0;
  // The grains in the state's order, and their ids alone (snapshots).
  virtual std::vector<HostGrain> grains() = 0;
  virtual std::vector<int> ids() = 0;
  // Tests: the velocity of the free grain with this id alone.
  virtual void set_velocity(int id, const double velocity[3]) = 0;
};

// A lone Simulation.
class LoneSystem final : public RunSystem {
 public:
  explicit LoneSystem(Simulation& sim) : sim_(sim) {}

  int grain_count() const override { return sim_.state().grains.count; }
  int free_grains() const override { return sim_.free_grains(); }
  std::int64_t step() const override { return sim_.step(); }
  std::int64_t rebuilds() const override { return sim_.neighbors().rebuilds(); }
  KernelSetName kernels() const override { return sim_.kernels(); }
  SystemParams params() const override { return sim_.params(); }
  void set_params(const SystemParams& params) override { sim_.set_params(params); }
  WallState walls() override { return sim_.walls(); }
  void set_walls(const WallState& walls) override { sim_.set_walls(walls); }
  ThermoRecord thermo() override { return sim_.thermo(); }
  LayerSums sample_layers(LayerSampler& sampler) override { return sim_.sample_layers(sampler); }
  std::optional<BlowUp> check_health(HealthMonitor& monitor, std::int64_t phase_step,
                                     const double* kinetic_energy) override {
    return monitor.check(sim_, phase_step, kinetic_energy);
  }
  bool sort_spatially() override { return sim_.sort_spatially(); }
  void rebuild_neighbors() override { sim_.rebuild_neighbors(); }
  PackingData packing(double density) override {
    return packing_from_state(sim_.state(), sim_.contact_history(), density);
  }
  std::size_t set_contact_history(const std::vector<ContactHistoryEntry>& entries) override {
    return sim_.set_contact_history(entries);
  }
  void restore_packing_forces(const PackingData& packing) override {
    tremor::restore_packing_forces(sim_.state(), packing);
  }
  ContactFrame contacts() const override { return sim_.contacts(); }
  std::vector<HostGrain> grains() override { return download_grains(sim_.state()); }
  std::vector<int> ids() override;
  void set_velocity(int id, const double velocity[3]) override;

 private:
  Simulation& sim_;
};

// System s of an Ensemble. It cannot be re-ordered (sort_spatially throws std::logic_error:
// a batch refuses neighbor.sort_every > 0 before it starts).
class EnsembleMember final : public RunSystem {
 public:
  EnsembleMember(Ensemble& ensemble, int system) : ens_(ensemble), s_(system) {}

  int grain_count() const override { return ens_.grains_of(s_); }
  int free_grains() const override { return ens_.free_grains(s_); }
  std::int64_t step() const override { return ens_.step(); }
  std::int64_t rebuilds() const override { return ens_.neighbors().rebuilds_of(s_); }
  KernelSetName kernels() const override { return ens_.kernels(); }
  SystemParams params() const override { return ens_.params(s_); }
  void set_params(const SystemParams& params) override { ens_.set_params(s_, params); }
  WallState walls() override { return ens_.walls(s_); }
  void set_walls(const WallState& walls) override { ens_.set_walls(s_, walls); }
  ThermoRecord thermo() override { return ens_.thermo(s_); }
  LayerSums sample_layers(LayerSampler& sampler) override { return ens_.sample_layers(s_, sampler); }
  std::optional<BlowUp> check_health(HealthMonitor& monitor, std::int64_t phase_step,
                                     const double* kinetic_energy) override;
  bool sort_spatially() override;
  void rebuild_neighbors() override { ens_.rebuild(s_); }
  PackingData packing(double density) override { return ens_.packing(s_, density); }
  std::size_t set_contact_history(const std::vector<ContactHistoryEntry>& entries) override {
    return ens_.set_contact_history(s_, entries);
  }
  void restore_packing_forces(const PackingData& packing) override { ens_.restore_packing_forces(s_, packing); }
  ContactFrame contacts() const override { return ens_.contacts(s_); }
  std::vector<HostGrain> grains() override { return ens_.grains(s_); }
  std::vector<int> ids() override;
  void set_velocity(int id, const double velocity[3]) override;

 private:
  Ensemble& ens_;
  int s_;
};

}  // namespace tremor
