#pragma once
// The shear phase of a new or a resumed run: the loop of its events (thermo rows, samples,
// snapshots, contact frames, health checks, checkpoints) to the end, and its final files
// (run.xdmf, final.h5, the last checkpoint).
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "kernels/sample/layer_sampler.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/engine/run_directory.hpp"
#include "src/engine/run_faults.hpp"
#include "src/engine/run_messages.hpp"
#include "src/engine/run_progress.hpp"
#include "src/engine/run_system.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/contact_snapshots.hpp"
#include "src/io/observables_file.hpp"
#include "src/io/particle_snapshots.hpp"
#include "src/io/run_file.hpp"

namespace tremor {

// The neighbour-list rebuild before a state is saved (packing.h5, checkpoint.h5, final.h5):
// a simulation restored from the file builds its list from these positions, so the two then
// agree bit for bit. The run that saves goes on from the rebuilt list too.
void write_packing_of(RunSystem& sys, double density, const std::string& path, const std::string& run_id = {},
                      const std::string& scene_hash = {});

// Appends an H5MD snapshot of every grain, by permanent id, at the run's step and time
// (the shear start's plus the drive clock's).
void append_snapshot(ParticleSnapshotWriter& writer, RunSystem& sim, std::int64_t step, const ShearStart& start);

// Shear and vibration: the drive clock and the strain start at zero.
void start_shear(RunSystem& sim, const Config& config);

// The shear phase of a new or a resumed run: the simulation, the open run.h5 with its
// writers, and the counters a checkpoint saves.
struct ShearRun {
  ShearRun(const Config& config_, const RunOptions& options_, const RunFaults& faults_, std::filesystem::path dir_,
           RunSystem& sim_, RunFile& file_, ObservablesWriter& observables_, const LayerGeometry& geometry_)
      : config(config_),
        options(options_),
        faults(faults_),
        dir(std::move(dir_)),
        sim(sim_),
        file(file_),
        observables(observables_),
        geometry(geometry_) {}

  const Config& config;
  const RunOptions& options;
  const RunFaults& faults;
  std::filesystem::path dir;
  RunSystem& sim;
  RunFile& file;
  ObservablesWriter& observables;
  LayerGeometry geometry;
  std::unique_ptr<ParticleSnapshotWriter> snapshots;  // output.snapshot_every > 0
  std::vector<std::int64_t> snapshot_steps;           // of every snapshot in run.h5
  std::unique_ptr<ContactSnapshotWriter> contacts;    // output.contacts_every > 0
  double density = 1;                                 // of the grains (packing files)
  std::int64_t preparation_steps = 0;
  // A resumed simulation counts its steps and rebuilds from zero: these make /thermo/step
  // and /thermo/rebuilds continue those of the run that wrote the checkpoint.
  std::int64_t step_offset = 0;
  std::int64_t rebuild_offset = 0;
  ShearStart shear_start;  // the run's step and time when the shear started (run_file.hpp)
  std::int64_t done = 0;   // shear steps taken
  HealthMonitor* health = nullptr;
  std::optional<CheckpointData> last_good;  // the state at the last passed check (check.keep_last_good)
  double shear_start_gap = 0;               // z_top - z_bottom when the shear started
  OverwrittenRun* overwritten = nullptr;    // --overwrite: the earlier run, until the first checkpoint
  std::string run_id;                       // the run's identity ("" for a run resumed from a version-2 checkpoint)
  RunMessages* messages = nullptr;          // the run's stderr lines, run.log and /warnings
};

// The contact frame of shear step `done` (output.contacts_every), on the run's step and clock:
// gathered where the state lives, copied to the host here, at the output event only.
void append_contacts(ShearRun& run, std::int64_t done);

// The shear loop from run.done to the end, then run.xdmf, final.h5 and the last checkpoint.
// Every schedule (thermo, samples, snapshots, contacts, checkpoints) is on absolute shear
// steps, so a resumed run takes the same steps as one that was never interrupted. The caller
// advances the system by steps_to_event() between the calls of after_advance().
class ShearLoop {
 public:
  ShearLoop(ShearRun& run, Progress& progress);

  // True (with the final files written) if there is nothing left to do.
  bool start();
  std::int64_t steps_to_event() const { return next_ - run_.done; }

  // Between events, `left` steps before the next (run_between_events): a signal stops the
  // run here with a checkpoint of this step, a progress line is printed when due.
  void poll(std::int64_t left);

  // The events of the step reached; true when the run is over (finished, or stopped by
  // RunFaults::stop_after_checkpoints). Throws BlowUpError or InterruptedError.
  bool after_advance();

 private:
  // The next event (thermo, sample, snapshot, contacts, checkpoint, check, sort) or the end;
  // nothing else runs between.
  void plan_next();
  // A signal arrived: a checkpoint of this step (unless one was just written), then the error.
  [[noreturn]] void interrupted(bool checkpoint_written);
  bool finish();

  ShearRun& run_;
  Progress& progress_;
  LayerSampler sampler_;
  std::int64_t first_;
  std::chrono::steady_clock::time_point t0_;
  std::int64_t next_ = 0;
  std::int64_t checkpoints_ = 0;
  // RunFaults::stop_after_checkpoints: rows appended since the last checkpoint.
  bool stopping_ = false;
  std::int64_t extra_thermo_ = 0, extra_samples_ = 0;
  ThermoRecord last_;
};

}  // namespace tremor
