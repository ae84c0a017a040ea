#include "src/engine/shear_loop.hpp"

#include <algorithm>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "src/engine/run_signals.hpp"
#include "src/observables/layer_profile.hpp"
#include "src/observables/records.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

namespace {

using Clock = std::chrono::steady_clock;

ThermoRecord shear_thermo(ShearRun& run) {
  ThermoRecord r = run.sim.thermo();
  r.step += run.step_offset;
  r.time += run.shear_start.time;  // the drive clock restarted at zero with the shear
  r.rebuilds += run.rebuild_offset;
  r.phase = 1;
  return r;
}

// The checkpoint of the current state; the caller has flushed run.h5 and rebuilt the
// neighbour list.
CheckpointData checkpoint_data(ShearRun& run) {
  CheckpointData c;
  c.config_toml = to_toml(run.config);
  c.shear_steps_done = run.done;
  c.shear_steps_total = run.config.derived.shear_steps;
  c.preparation_steps = run.preparation_steps;
  c.shear_start_gap = run.shear_start_gap;
  c.simulation_step = run.step_offset + run.sim.step();
  c.neighbor_rebuilds = run.rebuild_offset + run.sim.rebuilds();
  c.backend = ExecSpace::name();
  c.threads = ExecSpace().concurrency();
  c.kernels = kernel_set_label(run.sim.kernels());
  c.thermo_rows = run.file.thermo_count();
  c.observable_samples = run.observables.samples();
  if (run.snapshots) {
    c.snapshots = run.snapshots->snapshots();
    c.snapshot_steps = run.snapshot_steps;
    c.snapshot_times = run.snapshots->times();
  }
  if (run.contacts) c.contact_frames = run.contacts->frames();
  c.geometry = run.geometry;
  c.packing = run.sim.packing(run.density);
  c.run_id = c.packing.run_id = run.run_id;
  c.scene_hash = c.packing.scene_hash = scene_hash_of(c.config_toml);
  return c;
}

void write_checkpoint_file(ShearRun& run) {
  write_checkpoint(checkpoint_path(run.dir).string(), checkpoint_data(run));
  if (run.overwritten != nullptr) run.overwritten->discard();
}

// The health check of a shear event failed: run.h5 gets every row written so far (all of
// them from passed checks), DIR/blowup.h5 the offending grains, DIR/checkpoint.h5 the state
// of the last passed check; then BlowUpError.
[[noreturn]] void stop_blown_up(ShearRun& run, BlowUp blowup) {
  blowup.step += run.step_offset;  // a resumed simulation counts from 0: the run's step, as /thermo/step
  run.file.flush();
  const std::string dump = (run.dir / "blowup.h5").string();
  write_blowup_dump(dump, blowup);
  std::string saved;
  if (run.last_good) {
    write_checkpoint(checkpoint_path(run.dir).string(), *run.last_good);
    saved = fmt::format(
        "{} holds the state at shear step {}, the last passed check (`tremor run --resume {}` "
        "continues from it; not bit-identical to an uninterrupted run)",
        checkpoint_path(run.dir).string(), run.last_good->shear_steps_done, run.dir.string());
  } else {
    saved =
        "no last-good state was kept (check.keep_last_good = false, or the first check failed); "
        "checkpoint.h5, if any, is the last regular one";
  }
  throw BlowUpError(
      fmt::format("{}\nwrote {} (the grains above and their contacts); {}. run.h5 holds every row "
                  "before shear step {}.",
                  blowup.summary(), dump, saved, run.done));
}

// A checkpoint in the shear loop: run.h5 on disk up to this step, then the same rebuild as
// for a packing (the run goes on from the rebuilt list, as a resumed one does), then the file.
// With neighbor.sort_every the grains are sorted first: a run resumed from the file sorts
// right after loading it (resume_run), and the sort depends on positions and ids only, so
// both go on with the same memory order.
void checkpoint(ShearRun& run) {
  run.file.flush();
  if (run.config.neighbor.sort_every > 0) run.sim.sort_spatially();
  run.sim.rebuild_neighbors();
  write_checkpoint_file(run);
}

std::string preparation_text(const ShearRun& run) {
  return run.config.prepare.mode == PrepareMode::file ? "packing " + run.config.prepare.packing
                                                      : fmt::format("{} preparation", run.preparation_steps);
}

}  // namespace

void write_packing_of(RunSystem& sys, double density, const std::string& path, const std::string& run_id,
                      const std::string& scene_hash) {
  sys.rebuild_neighbors();
  PackingData packing = sys.packing(density);
  packing.run_id = run_id;
  packing.scene_hash = scene_hash;
  write_packing(path, packing);
}

void append_snapshot(ParticleSnapshotWriter& writer, RunSystem& sim, std::int64_t step, const ShearStart& start) {
  const WallState w = sim.walls();
  writer.append(step, start.time + w.time, sim.params().L, w.z_bottom, w.z_top, sim.grains(), sim.ids());
}

void append_contacts(ShearRun& run, std::int64_t done) {
  run.contacts->append(run.shear_start.step + done, run.shear_start.time + run.sim.walls().time, run.sim.contacts());
}

void start_shear(RunSystem& sim, const Config& config) {
  WallState w = sim.walls();
  w.time = 0;
  w.strain = 0;
  w.vx_top = config.derived.wall_speed;
  w.z_bottom_mean = w.z_bottom;
  sim.set_walls(w);
  sim.set_params(shear_params(config));
}

ShearLoop::ShearLoop(ShearRun& run, Progress& progress)
    : run_(run), progress_(progress), sampler_(run.geometry), first_(run.done), t0_(Clock::now()) {}

bool ShearLoop::start() {
  if (run_.done >= run_.config.derived.shear_steps) return finish();
  plan_next();
  return false;
}

void ShearLoop::poll(std::int64_t left) {
  if (pending_signal() == 0 && !progress_.due()) return;
  run_.done = next_ - left;
  if (pending_signal() != 0) interrupted(false);
  progress_.report("shear", run_.done, run_.config.derived.shear_steps, shear_thermo(run_));
}

bool ShearLoop::after_advance() {
  ShearRun& run = run_;
  const Config& config = run.config;
  RunSystem& sim = run.sim;
  const std::int64_t every = config.output.thermo_every;
  const std::int64_t sample_every = config.sample.every;
  const std::int64_t snapshot_every = config.output.snapshot_every;
  const std::int64_t checkpoint_every = config.output.checkpoint_every;
  const std::int64_t total = config.derived.shear_steps;
  run.done = next_;
  const std::int64_t done = run.done;
  // The health check comes before any output of this step: no row of a bad state is written.
  const bool thermo_step = done % every == 0 || done == total;
  if (thermo_step) last_ = shear_thermo(run);
  if (run.health != nullptr)
    if (const auto blowup = sim.check_health(*run.health, done, thermo_step ? &last_.ke_translational : nullptr))
      stop_blown_up(run, *blowup);
  if (done % sample_every == 0) {
    const WallState w = sim.walls();
    const LayerSums sums = sim.sample_layers(sampler_);
    SampleRecord sample =
        sample_record(run.shear_start.step + done, w, derive(sums, run.geometry, bulk_volumes(config, w)));
    sample.time += run.shear_start.time;  // the run's clock (the drive clock restarted with the shear)
    run.observables.append(sample);
    ++extra_samples_;
  }
  if (run.snapshots && done % snapshot_every == 0) {
    append_snapshot(*run.snapshots, sim, run.shear_start.step + done, run.shear_start);
    run.snapshot_steps.push_back(run.shear_start.step + done);
  }
  if (run.contacts && done % config.output.contacts_every == 0) append_contacts(run, done);
  if (thermo_step) {
    run.file.append_thermo(last_);
    ++extra_thermo_;
    progress_.report("shear", done, total, last_, done == total);
  }
  const bool checkpoint_step = checkpoint_every > 0 && done % checkpoint_every == 0 && done < total;
  if (stopping_) {
    // As if killed here: the rows since the checkpoint reach the file, nothing else does.
    if ((extra_thermo_ >= 2 && extra_samples_ >= 2) || checkpoint_step || done == total) {
      run.file.flush();
      run.messages->say(fmt::format("stopped at shear step {} (RunFaults::stop_after_checkpoints = {})", done,
                                    run.faults.stop_after_checkpoints));
      return true;
    }
    plan_next();
    return false;
  }
  if (checkpoint_step) {
    checkpoint(run);
    ++checkpoints_;
    if (run.faults.stop_after_checkpoints > 0 && checkpoints_ == run.faults.stop_after_checkpoints) {
      stopping_ = true;
      extra_thermo_ = extra_samples_ = 0;
    }
  }
  if (pending_signal() != 0) interrupted(checkpoint_step);
  if (run.health != nullptr && config.check.keep_last_good && done < total) run.last_good = checkpoint_data(run);
  // Memory order by position (after this step's outputs; a checkpoint step sorted already).
  if (config.neighbor.sort_every > 0 && done % config.neighbor.sort_every == 0 && done < total && !checkpoint_step)
    sim.sort_spatially();
  if (done == run.faults.kick_step) sim.set_velocity(run.faults.kick_id, run.faults.kick_velocity);
  if (done >= total) return finish();
  plan_next();
  return false;
}

void ShearLoop::plan_next() {
  const Config& config = run_.config;
  const std::int64_t never = std::numeric_limits<std::int64_t>::max();
  auto next_multiple = [&](std::int64_t period) {  // saturating: periods go up to INT64_MAX
    if (period <= 0) return never;
    const std::int64_t k = run_.done / period + 1;
    return k > never / period ? never : k * period;
  };
  const std::int64_t check_every = config.check.enabled ? config.check.every : 0;
  next_ = std::min({next_multiple(config.output.thermo_every), next_multiple(config.sample.every),
                    next_multiple(config.output.snapshot_every), next_multiple(config.output.contacts_every),
                    next_multiple(config.output.checkpoint_every), next_multiple(check_every),
                    next_multiple(config.neighbor.sort_every), config.derived.shear_steps});
}

void ShearLoop::interrupted(bool checkpoint_written) {
  ShearRun& run = run_;
  if (!checkpoint_written) checkpoint(run);
  const int signal = pending_signal();
  throw InterruptedError(signal, fmt::format("interrupted by {} at shear step {} of {}; wrote {}; `tremor run "
                                             "--resume {}` continues the run",
                                             signal_name(signal), run.done, run.config.derived.shear_steps,
                                             checkpoint_path(run.dir).string(), run.dir.string()));
}

bool ShearLoop::finish() {
  namespace fs = std::filesystem;
  ShearRun& run = run_;
  RunSystem& sim = run.sim;
  const std::int64_t checkpoint_every = run.config.output.checkpoint_every;
  const double seconds = std::chrono::duration<double>(Clock::now() - t0_).count();
  if (run.contacts) run.contacts->close();
  if (run.snapshots) {
    run.snapshots->close();
    write_xdmf((run.dir / "run.xdmf").string(), "run.h5", static_cast<int>(run.snapshots->snapshots()),
               run.snapshots->grain_count(), run.snapshots->times());
  }
  run.file.flush();
  // The final state, in the packing format: a later run can continue from it.
  const fs::path final_path = run.dir / "final.h5";
  write_packing_of(sim, run.density, final_path.string(), run.run_id, scene_hash_of(to_toml(run.config)));
  // The last checkpoint marks the run finished: `tremor run --resume` then does nothing.
  if (checkpoint_every > 0) write_checkpoint_file(run);
  if (run.overwritten != nullptr) run.overwritten->discard();
  const std::int64_t steps = run.done - first_;
  std::string wrote = (run.dir / "run.h5").string();
  if (first_ == 0) wrote += ", " + (run.dir / "packing.h5").string();
  wrote += ", " + final_path.string();
  if (checkpoint_every > 0) wrote += ", " + checkpoint_path(run.dir).string();
  run.messages->say(fmt::format(
      "done: {} + {} shear steps{}, {} grains, {:.3g} p-steps/s in the shear phase, {} "
      "neighbour rebuilds; wrote {}",
      preparation_text(run), run.done, first_ > 0 ? fmt::format(" (resumed at {})", first_) : "", sim.grain_count(),
      seconds > 0 ? static_cast<double>(steps) * sim.grain_count() / seconds : 0.0, last_.rebuilds, wrote));
  return true;
}

void write_prepared_packing(Simulation& sim, double density, const std::string& path) {
  LoneSystem system(sim);
  write_packing_of(system, density, path);
}

}  // namespace tremor
