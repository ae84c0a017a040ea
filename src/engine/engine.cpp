#include "src/engine/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <utility>

#include <fmt/format.h>

#include "kernels/sample/layer_sampler.hpp"
#include "src/engine/layer_observables.hpp"
#include "src/engine/simulation.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/observables_file.hpp"
#include "src/io/packing_file.hpp"
#include "src/io/particle_snapshots.hpp"
#include "src/io/run_file.hpp"
#include "src/scene/scene.hpp"
#include "tremor/version.hpp"

namespace tremor {

namespace {

using Clock = std::chrono::steady_clock;

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const long s = std::lround(seconds);
  return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
}

class Progress {
 public:
  Progress(double interval, bool quiet, int particles) : interval_(interval), quiet_(quiet), particles_(particles) {
    last_ = start_ = Clock::now();
  }
  // Prints at most once per interval of wall time.
  void report(const char* phase, std::int64_t done, std::int64_t total, const ThermoRecord& r, bool force = false) {
    if (quiet_) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (!force && since < interval_) return;
    const double rate = static_cast<double>(done - last_done_) / std::max(since, 1e-9);
    last_ = now;
    last_done_ = done;
    const double eta = total > 0 && rate > 0 ? static_cast<double>(total - done) / rate : NAN;
    std::fprintf(stderr, "%s\n",
                 fmt::format("{:8} step {:>10}/{:<10} strain {:8.4f}  {:9.3g} steps/s  {:9.3g} p-steps/s  ETA {}  "
                             "mu_wall {:7.4f}  KE {:9.3e}",
                             phase, done, total > 0 ? fmt::format("{}", total) : std::string("?"), r.strain, rate,
                             rate * particles_, format_duration(eta), r.mu_wall, r.ke_translational)
                     .c_str());
  }
  void restart_phase(std::int64_t done) {
    last_ = Clock::now();
    last_done_ = done;
  }
  double elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  double interval_;
  bool quiet_;
  int particles_;
  Clock::time_point start_, last_;
  std::int64_t last_done_ = 0;
};

const char* backend_name() { return ExecSpace::name(); }

Simulation new_simulation(const HostScene& scene, const Config& config) {
  const bool friction = config.contact.friction > 0;
  const Damping damping = config.contact.damping == DampingMode::restitution ? Damping::restitution : Damping::lammps;
  return Simulation(to_state(scene), damping, friction, config.neighbor.skin);
}

RunFileInfo run_file_info(const Config& config) {
  RunFileInfo info;
  info.parameters_toml = to_toml(config);
  info.tremor_version = version_string;
  info.kokkos_version = fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, (KOKKOS_VERSION / 100) % 100, KOKKOS_VERSION % 100);
  info.backend = backend_name();
  info.threads = ExecSpace().concurrency();
  return info;
}

PackingData read_prepared_packing(const Config& config) {
  try {
    return read_packing(config.prepare.packing);  // a relative path is relative to the current directory
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("prepare.packing: {}", e.what()));
  }
}

// The packing (of prepare.packing, or of a checkpoint) must be one of the scene the config
// describes; `what` names its source in messages ("prepare.packing = FILE").
void check_packing_matches(const Config& config, const PackingData& packing, const std::string& what) {
  const double L = config.cell.L;
  if (!(std::fabs(packing.L - L) <= 1e-12 * std::fabs(L)))
    throw std::runtime_error(fmt::format("{}: the packing has L = {}, the scene has cell.L = {}", what, packing.L, L));
  std::int64_t count[3] = {0, 0, 0};
  for (const HostGrain& g : packing.grains) ++count[g.type];
  if (count[free_grain] != config.grains.count)
    throw std::runtime_error(fmt::format("{}: the packing has {} free grains, the scene has "
                                         "grains.count = {}",
                                         what, count[free_grain], config.grains.count));
  const int per_wall = config.derived.wall_grains_per_wall;
  if (count[bottom_wall_grain] != per_wall || count[top_wall_grain] != per_wall)
    throw std::runtime_error(fmt::format("{}: the packing has {} bottom-wall and {} top-wall grains, "
                                         "the scene has {} per wall ((cell.L / walls.spacing)^2)",
                                         what, count[bottom_wall_grain], count[top_wall_grain], per_wall));
}

// The simulation of a packing as it was saved (prepare.mode = "file", or a checkpoint):
// grains, contact history, forces and walls, with the parameters of the shear phase
// (shear_params), so that it takes the steps the saved one would have.
Simulation restored_simulation(const Config& config, const PackingData& packing, const std::string& what,
                               bool quiet) {
  check_packing_matches(config, packing, what);
  Simulation sim = new_simulation(packing_scene(packing, shear_params(config)), config);
  sim.initialize();
  const std::size_t dropped = sim.set_contact_history(scene_contact_history(packing));
  restore_packing_forces(sim.state(), packing);
  if (dropped > 0 && !quiet)
    std::fprintf(stderr, "%s\n",
                 fmt::format("warning: {}: ignored the history of {} pairs that are not neighbours", what, dropped)
                     .c_str());
  return sim;
}

// prepare.mode = "compress": compress under p with a viscous drag, no shear, no vibration,
// until the kinetic energy has decayed and the top wall is stationary. Returns the steps.
std::int64_t compress(Simulation& sim, const Config& config, RunFile& file, Progress& progress) {
  const DerivedConfig& d = config.derived;
  const std::int64_t every = config.output.thermo_every;
  SystemParams prep = shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / d.inertial_time;
  sim.set_params(prep);
  sim.initialize();
  const double ke_scale = std::max(sim.free_grains(), 1) * d.pressure;  // N p d^3
  std::int64_t prep_steps = 0;
  for (;;) {
    sim.advance(every);
    prep_steps += every;
    ThermoRecord r = sim.thermo();
    r.phase = 0;
    file.append_thermo(r);
    progress.report("prepare", prep_steps, 0, r);
    const bool settled = r.ke_translational / ke_scale < config.prepare.ke_tolerance &&
                         std::fabs(sim.walls().vz_top) * d.inertial_time < config.prepare.wall_speed_tolerance;
    if (settled) return prep_steps;
    if (prep_steps >= config.prepare.max_steps) {
      file.flush();
      throw std::runtime_error(fmt::format(
          "preparation did not settle within prepare.max_steps = {} (KE/(N p d^3) = {:.3g}, tolerance {:.3g}); "
          "raise prepare.max_steps or prepare.drag",
          config.prepare.max_steps, r.ke_translational / ke_scale, config.prepare.ke_tolerance));
    }
  }
}

// The neighbour-list rebuild before a state is saved (packing.h5, checkpoint.h5, final.h5):
// a simulation restored from the file builds its list from these positions, so the two then
// agree bit for bit. The run that saves goes on from the rebuilt list too.
void rebuild_neighbors(Simulation& sim) { sim.neighbors().build(sim.state().grains, sim.params().L); }

// Writes the prepared state, after rebuild_neighbors().
void write_prepared_packing(Simulation& sim, double density, const std::string& path) {
  rebuild_neighbors(sim);
  write_packing(path, packing_from_state(sim.state(), sim.contact_history(), density));
}

// Appends an H5MD snapshot of every grain, by permanent id, at the shear clock's time.
void append_snapshot(ParticleSnapshotWriter& writer, Simulation& sim, std::int64_t step) {
  const WallState w = sim.walls();
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.state().grains.id);
  std::vector<int> ids(id.data(), id.data() + id.extent(0));
  writer.append(step, w.time, sim.params().L, w.z_bottom, w.z_top, download_grains(sim.state()), ids);
}

// Shear and vibration: the drive clock and the strain start at zero.
void start_shear(Simulation& sim, const Config& config) {
  WallState w = sim.walls();
  w.time = 0;
  w.strain = 0;
  w.vx_top = config.derived.wall_speed;
  w.z_bottom_mean = w.z_bottom;
  sim.set_walls(w);
  sim.set_params(shear_params(config));
}

// The shear phase of a new or a resumed run: the simulation, the open run.h5 with its
// writers, and the counters a checkpoint saves.
struct ShearRun {
  ShearRun(const Config& config_, const RunOptions& options_, std::filesystem::path dir_, Simulation& sim_,
           RunFile& file_, ObservablesWriter& observables_, const LayerGeometry& geometry_)
      : config(config_),
        options(options_),
        dir(std::move(dir_)),
        sim(sim_),
        file(file_),
        observables(observables_),
        geometry(geometry_) {}

  const Config& config;
  const RunOptions& options;
  std::filesystem::path dir;
  Simulation& sim;
  RunFile& file;
  ObservablesWriter& observables;
  LayerGeometry geometry;
  std::unique_ptr<ParticleSnapshotWriter> snapshots;  // output.snapshot_every > 0
  std::vector<std::int64_t> snapshot_steps;           // of every snapshot in run.h5
  double density = 1;                                 // of the grains (packing files)
  std::int64_t preparation_steps = 0;
  // A resumed simulation counts its steps and rebuilds from zero: these make /thermo/step
  // and /thermo/rebuilds continue those of the run that wrote the checkpoint.
  std::int64_t step_offset = 0;
  std::int64_t rebuild_offset = 0;
  std::int64_t done = 0;  // shear steps taken
};

ThermoRecord shear_thermo(ShearRun& run) {
  ThermoRecord r = run.sim.thermo();
  r.step += run.step_offset;
  r.rebuilds += run.rebuild_offset;
  r.phase = 1;
  return r;
}

std::filesystem::path checkpoint_path(const std::filesystem::path& dir) { return dir / "checkpoint.h5"; }

// Writes DIR/checkpoint.h5 (atomically) of the current state; the caller has flushed run.h5
// and rebuilt the neighbour list.
void write_checkpoint_file(ShearRun& run) {
  CheckpointData c;
  c.config_toml = to_toml(run.config);
  c.shear_steps_done = run.done;
  c.shear_steps_total = run.config.derived.shear_steps;
  c.preparation_steps = run.preparation_steps;
  c.simulation_step = run.step_offset + run.sim.step();
  c.neighbor_rebuilds = run.rebuild_offset + run.sim.neighbors().rebuilds();
  c.backend = backend_name();
  c.threads = ExecSpace().concurrency();
  c.thermo_rows = run.file.thermo_count();
  c.observable_samples = run.observables.samples();
  if (run.snapshots) {
    c.snapshots = run.snapshots->snapshots();
    c.snapshot_steps = run.snapshot_steps;
    c.snapshot_times = run.snapshots->times();
  }
  c.geometry = {run.geometry.z0,     run.geometry.h,      run.geometry.offset,
                run.geometry.k_min,  run.geometry.layers, run.geometry.area};
  c.packing = packing_from_state(run.sim.state(), run.sim.contact_history(), run.density);
  write_checkpoint(checkpoint_path(run.dir).string(), c);
}

// A checkpoint in the shear loop: run.h5 on disk up to this step, then the same rebuild as
// for a packing (the run goes on from the rebuilt list, as a resumed one does), then the file.
void checkpoint(ShearRun& run) {
  run.file.flush();
  rebuild_neighbors(run.sim);
  write_checkpoint_file(run);
}

std::string preparation_text(const ShearRun& run) {
  return run.config.prepare.mode == PrepareMode::file ? "packing " + run.config.prepare.packing
                                                      : fmt::format("{} preparation", run.preparation_steps);
}

// The shear loop from run.done to the end, then run.xdmf, final.h5 and the last checkpoint.
// Every schedule (thermo, samples, snapshots, checkpoints) is on absolute shear steps, so a
// resumed run takes the same steps as one that was never interrupted.
int shear_loop(ShearRun& run, Progress& progress) {
  namespace fs = std::filesystem;
  const Config& config = run.config;
  Simulation& sim = run.sim;
  const LayerGeometry& geometry = run.geometry;
  LayerSampler sampler(geometry);
  const std::int64_t every = config.output.thermo_every;
  const std::int64_t sample_every = config.sample.every;
  const std::int64_t snapshot_every = config.output.snapshot_every;
  const std::int64_t checkpoint_every = config.output.checkpoint_every;
  const std::int64_t total = config.derived.shear_steps;
  const std::int64_t never = std::numeric_limits<std::int64_t>::max();
  auto next_multiple = [&](std::int64_t period) { return period > 0 ? (run.done / period + 1) * period : never; };
  const std::int64_t first = run.done;
  std::int64_t checkpoints = 0;
  // Test only (RunOptions::stop_after_checkpoints): rows appended since the last checkpoint.
  bool stopping = false;
  std::int64_t extra_thermo = 0, extra_samples = 0;
  ThermoRecord last;
  const auto t0 = Clock::now();
  while (run.done < total) {
    // Advance to the next event (thermo, sample, snapshot, checkpoint) or the end; nothing
    // else runs between.
    const std::int64_t next = std::min({next_multiple(every), next_multiple(sample_every),
                                        next_multiple(snapshot_every), next_multiple(checkpoint_every), total});
    sim.advance(next - run.done);
    run.done = next;
    const std::int64_t done = run.done;
    if (done % sample_every == 0) {
      const WallState w = sim.walls();
      const LayerSums sums = sampler.sample(sim.state(), sim.neighbors().contacts());
      run.observables.append(sample_record(done, w, derive(sums, geometry, bulk_volumes(config, w))));
      ++extra_samples;
    }
    if (run.snapshots && done % snapshot_every == 0) {
      append_snapshot(*run.snapshots, sim, done);
      run.snapshot_steps.push_back(done);
    }
    if (done % every == 0 || done == total) {
      last = shear_thermo(run);
      run.file.append_thermo(last);
      ++extra_thermo;
      progress.report("shear", done, total, last, done == total);
    }
    const bool checkpoint_step = checkpoint_every > 0 && done % checkpoint_every == 0 && done < total;
    if (stopping) {
      // As if killed here: the rows since the checkpoint reach the file, nothing else does.
      if ((extra_thermo >= 2 && extra_samples >= 2) || checkpoint_step || done == total) {
        run.file.flush();
        if (!run.options.quiet)
          std::fprintf(stderr, "%s\n",
                       fmt::format("stopped at shear step {} (RunOptions::stop_after_checkpoints = {})", done,
                                   run.options.stop_after_checkpoints)
                           .c_str());
        return 0;
      }
      continue;
    }
    if (checkpoint_step) {
      checkpoint(run);
      ++checkpoints;
      if (run.options.stop_after_checkpoints > 0 && checkpoints == run.options.stop_after_checkpoints) {
        stopping = true;
        extra_thermo = extra_samples = 0;
      }
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (run.snapshots) {
    run.snapshots->close();
    write_xdmf((run.dir / "run.xdmf").string(), "run.h5", static_cast<int>(run.snapshots->snapshots()),
               run.snapshots->grain_count(), run.snapshots->times());
  }
  run.file.flush();
  // The final state, in the packing format: a later run can continue from it.
  const fs::path final_path = run.dir / "final.h5";
  write_prepared_packing(sim, run.density, final_path.string());
  // The last checkpoint marks the run finished: `tremor run --resume` then does nothing.
  if (checkpoint_every > 0) write_checkpoint_file(run);
  if (!run.options.quiet) {
    const std::int64_t steps = run.done - first;
    std::string wrote = (run.dir / "run.h5").string();
    if (first == 0) wrote += ", " + (run.dir / "packing.h5").string();
    wrote += ", " + final_path.string();
    if (checkpoint_every > 0) wrote += ", " + checkpoint_path(run.dir).string();
    std::fprintf(stderr, "%s\n",
                 fmt::format("done: {} + {} shear steps{}, {} grains, {:.3g} p-steps/s in the shear phase, {} "
                             "neighbour rebuilds; wrote {}",
                             preparation_text(run), run.done, first > 0 ? fmt::format(" (resumed at {})", first) : "",
                             sim.state().grains.count,
                             seconds > 0 ? static_cast<double>(steps) * sim.state().grains.count / seconds : 0.0,
                             last.rebuilds, wrote)
                     .c_str());
  }
  return 0;
}

}  // namespace

int run_scene(const Config& config, const RunOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));

  if (!options.quiet)
    for (const std::string& w : config_warnings(config)) std::fprintf(stderr, "tremor: warning: %s\n", w.c_str());
  // The packing (prepare.mode = "file") is read before run.h5 is created: a bad one fails fast.
  const bool from_file = config.prepare.mode == PrepareMode::file;
  const PackingData packing = from_file ? read_prepared_packing(config) : PackingData{};
  Simulation sim = from_file ? restored_simulation(config, packing, "prepare.packing = " + config.prepare.packing,
                                                   options.quiet)
                             : new_simulation(build_scene(config), config);
  // A checkpoint of an earlier run in DIR would not fit the new run.h5.
  for (const fs::path& stale : {checkpoint_path(dir), fs::path(checkpoint_path(dir).string() + ".tmp")}) {
    fs::remove(stale, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot remove the old {}: {}", stale.string(), ec.message()));
  }
  RunFile file((dir / "run.h5").string(), run_file_info(config));
  Progress progress(config.output.progress_interval, options.quiet, sim.state().grains.count);

  std::int64_t prep_steps = 0;
  if (from_file) {
    ThermoRecord r = sim.thermo();  // the one phase-0 record: the packing as read
    r.phase = 0;
    file.append_thermo(r);
  } else {
    prep_steps = compress(sim, config, file, progress);
  }
  file.flush();
  const double density = from_file ? packing.density : config.grains.density;
  write_prepared_packing(sim, density, (dir / "packing.h5").string());

  start_shear(sim, config);
  // In-situ layer measurements: layers fixed in the lab frame from the walls at the start.
  const LayerGeometry geometry = layer_geometry(config, sim.walls(), config.derived.amplitude);
  ShearRun run(config, options, dir, sim, file, file.create_observables({config.sample.every, geometry}), geometry);
  run.density = density;
  run.preparation_steps = prep_steps;
  // Particle snapshots (output.snapshot_every > 0), from the start of the shear.
  if (config.output.snapshot_every > 0) {
    run.snapshots = std::make_unique<ParticleSnapshotWriter>(file.file_id());
    append_snapshot(*run.snapshots, sim, 0);
    run.snapshot_steps.push_back(0);
  }
  progress.restart_phase(0);
  return shear_loop(run, progress);
}

int resume_run(const RunOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.out_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw std::runtime_error(fmt::format("--resume {}: no such directory", dir.string()));
  const fs::path path = checkpoint_path(dir);
  if (!fs::exists(path, ec))
    throw std::runtime_error(fmt::format("--resume {}: there is no {} (the run wrote no checkpoint: it stopped "
                                         "before its first one, or output.checkpoint_every = 0)",
                                         dir.string(), path.string()));
  // Everything is checked before run.h5 is touched.
  const CheckpointData c = read_checkpoint(path.string());
  Config config;
  try {
    config = parse_config(c.config_toml, path.string() + ":/config/toml");
  } catch (const ConfigError& e) {
    throw std::runtime_error(fmt::format("checkpoint file '{}': its configuration is not valid: {}", path.string(),
                                         e.what()));
  }
  if (config.derived.shear_steps != c.shear_steps_total)
    throw std::runtime_error(fmt::format("checkpoint file '{}': its configuration resolves to {} shear steps, the "
                                         "checkpoint recorded {} (written by Tremor {}, this is {})",
                                         path.string(), config.derived.shear_steps, c.shear_steps_total,
                                         c.tremor_version, version_string));
  if (c.shear_steps_done >= c.shear_steps_total) {
    if (!options.quiet)
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor: the run in {} has already finished ({} of {} shear steps); nothing to do",
                               dir.string(), c.shear_steps_done, c.shear_steps_total)
                       .c_str());
    return 0;
  }
  const int threads = ExecSpace().concurrency();
  if (!options.quiet && (c.backend != backend_name() || c.threads != threads))
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: warning: the run was checkpointed on {} with {} threads and resumes on {} with "
                             "{}: its results will not be bit-identical to an uninterrupted run",
                             c.backend, c.threads, backend_name(), threads)
                     .c_str());
  if (config.output.snapshot_every > 0 && c.snapshots == 0)
    throw std::runtime_error(fmt::format("checkpoint file '{}': output.snapshot_every = {} but no snapshots were "
                                         "recorded",
                                         path.string(), config.output.snapshot_every));
  Simulation sim = restored_simulation(config, c.packing, fmt::format("checkpoint file '{}'", path.string()),
                                       options.quiet);

  LayerGeometry geometry;
  geometry.z0 = c.geometry.z0;
  geometry.h = c.geometry.h;
  geometry.offset = c.geometry.offset;
  geometry.k_min = c.geometry.k_min;
  geometry.layers = c.geometry.layers;
  geometry.area = c.geometry.area;
  // run.h5 back to the rows it had at the checkpoint.
  const fs::path run_path = dir / "run.h5";
  RunFile file(run_path.string(), RunFileResume{c.thermo_rows, c.config_toml});
  ShearRun run(config, options, dir, sim, file,
               file.resume_observables({config.sample.every, geometry}, c.observable_samples), geometry);
  run.density = c.packing.density;
  run.preparation_steps = c.preparation_steps;
  run.step_offset = c.simulation_step;  // the restored simulation starts at step 0
  run.rebuild_offset = c.neighbor_rebuilds - sim.neighbors().rebuilds();
  run.done = c.shear_steps_done;
  if (config.output.snapshot_every > 0) {
    run.snapshots = std::make_unique<ParticleSnapshotWriter>(file.file_id(), c.snapshots, sim.state().grains.count);
    const std::vector<double>& times = run.snapshots->times();
    const bool same = times.size() == c.snapshot_times.size() &&
                      std::memcmp(times.data(), c.snapshot_times.data(), times.size() * sizeof(double)) == 0;
    if (!same)
      throw std::runtime_error(fmt::format("run file '{}': the snapshot times differ from those of {} (the file "
                                           "belongs to another run)",
                                           run_path.string(), path.string()));
    run.snapshot_steps = c.snapshot_steps;
  }
  Progress progress(config.output.progress_interval, options.quiet, sim.state().grains.count);
  if (!options.quiet)
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: resuming {} at shear step {} of {} (strain {:.4g})", dir.string(), run.done,
                             c.shear_steps_total, sim.walls().strain)
                     .c_str());
  progress.restart_phase(run.done);
  return shear_loop(run, progress);
}

}  // namespace tremor
