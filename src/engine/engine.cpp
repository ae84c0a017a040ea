#include "src/engine/engine.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>

#include <fmt/format.h>

#include "kernels/sample/layer_sampler.hpp"
#include "src/engine/layer_observables.hpp"
#include "src/engine/simulation.hpp"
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
  void restart_phase() {
    last_ = Clock::now();
    last_done_ = 0;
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

// prepare.mode = "file": the packing must be one of the scene the config describes.
void check_packing_matches(const Config& config, const PackingData& packing) {
  const std::string& path = config.prepare.packing;
  const double L = config.cell.L;
  if (!(std::fabs(packing.L - L) <= 1e-12 * std::fabs(L)))
    throw std::runtime_error(fmt::format("prepare.packing = {}: the packing has L = {}, the scene has cell.L = {}", path,
                                         packing.L, L));
  std::int64_t count[3] = {0, 0, 0};
  for (const HostGrain& g : packing.grains) ++count[g.type];
  if (count[free_grain] != config.grains.count)
    throw std::runtime_error(fmt::format("prepare.packing = {}: the packing has {} free grains, the scene has "
                                         "grains.count = {}",
                                         path, count[free_grain], config.grains.count));
  const int per_wall = config.derived.wall_grains_per_wall;
  if (count[bottom_wall_grain] != per_wall || count[top_wall_grain] != per_wall)
    throw std::runtime_error(fmt::format("prepare.packing = {}: the packing has {} bottom-wall and {} top-wall grains, "
                                         "the scene has {} per wall ((cell.L / walls.spacing)^2)",
                                         path, count[bottom_wall_grain], count[top_wall_grain], per_wall));
}

// prepare.mode = "file": the simulation of the packing file as it was saved, grains,
// contact history, forces and walls, so that it takes the steps the saved one would have.
Simulation restored_simulation(const Config& config, const PackingData& packing, bool quiet) {
  check_packing_matches(config, packing);
  Simulation sim = new_simulation(packing_scene(packing, shear_params(config)), config);
  sim.initialize();
  const std::size_t dropped = sim.set_contact_history(scene_contact_history(packing));
  restore_packing_forces(sim.state(), packing);
  if (dropped > 0 && !quiet)
    std::fprintf(stderr, "%s\n",
                 fmt::format("warning: prepare.packing = {}: ignored the history of {} pairs that are not neighbours",
                             config.prepare.packing, dropped)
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

// Writes the prepared state. The neighbour list is rebuilt first: a simulation restored
// from the file builds its list from these positions, so the two then agree bit for bit.
void write_prepared_packing(Simulation& sim, double density, const std::string& path) {
  sim.neighbors().build(sim.state().grains, sim.params().L);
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
  Simulation sim = from_file ? restored_simulation(config, packing, options.quiet)
                             : new_simulation(build_scene(config), config);
  RunFile file((dir / "run.h5").string(), run_file_info(config));
  const std::int64_t every = config.output.thermo_every;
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
  const fs::path packing_path = dir / "packing.h5";
  write_prepared_packing(sim, from_file ? packing.density : config.grains.density, packing_path.string());

  start_shear(sim, config);
  // In-situ layer measurements: layers fixed in the lab frame from the walls at the start.
  const LayerGeometry geometry = layer_geometry(config, sim.walls(), config.derived.amplitude);
  LayerSampler sampler(geometry);
  ObservablesWriter& observables = file.create_observables({config.sample.every, geometry});
  // Particle snapshots (output.snapshot_every > 0), from the start of the shear.
  const std::int64_t snapshot_every = config.output.snapshot_every;
  std::unique_ptr<ParticleSnapshotWriter> snapshots;
  if (snapshot_every > 0) {
    snapshots = std::make_unique<ParticleSnapshotWriter>(file.file_id());
    append_snapshot(*snapshots, sim, 0);
  }
  progress.restart_phase();
  const std::int64_t total = config.derived.shear_steps;
  const std::int64_t sample_every = config.sample.every;
  const std::int64_t never = std::numeric_limits<std::int64_t>::max();
  std::int64_t done = 0;
  ThermoRecord last;
  const auto t0 = Clock::now();
  while (done < total) {
    // Advance to the next thermo or sample step (or the end); nothing else runs between.
    const std::int64_t next = std::min({(done / every + 1) * every, (done / sample_every + 1) * sample_every,
                                        snapshot_every > 0 ? (done / snapshot_every + 1) * snapshot_every : never, total});
    sim.advance(next - done);
    done = next;
    if (done % sample_every == 0) {
      const WallState w = sim.walls();
      const LayerSums sums = sampler.sample(sim.state(), sim.neighbors().contacts());
      observables.append(sample_record(done, w, derive(sums, geometry, gap_volume(config, w))));
    }
    if (snapshots && done % snapshot_every == 0) append_snapshot(*snapshots, sim, done);
    if (done % every == 0 || done == total) {
      last = sim.thermo();
      last.phase = 1;
      file.append_thermo(last);
      progress.report("shear", done, total, last, done == total);
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (snapshots) {
    snapshots->close();
    write_xdmf((dir / "run.xdmf").string(), "run.h5", static_cast<int>(snapshots->snapshots()),
               snapshots->grain_count(), snapshots->times());
  }
  file.flush();
  // The final state, in the packing format: a later run can continue from it.
  const fs::path final_path = dir / "final.h5";
  write_prepared_packing(sim, from_file ? packing.density : config.grains.density, final_path.string());
  if (!options.quiet) {
    std::fprintf(stderr, "%s\n",
                 fmt::format("done: {} + {} shear steps, {} grains, {:.3g} p-steps/s in the shear phase, {} "
                             "neighbour rebuilds; wrote {}, {} and {}",
                             from_file ? "packing " + config.prepare.packing : fmt::format("{} preparation", prep_steps),
                             done, sim.state().grains.count,
                             seconds > 0 ? static_cast<double>(done) * sim.state().grains.count / seconds : 0.0,
                             last.rebuilds, (dir / "run.h5").string(), packing_path.string(), final_path.string())
                     .c_str());
  }
  return 0;
}

}  // namespace tremor
