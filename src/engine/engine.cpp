#include "src/engine/engine.hpp"

#include <algorithm>
#include <exception>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <utility>

#include <sched.h>

#include <fmt/format.h>

#include "kernels/sample/layer_sampler.hpp"
#include "src/engine/ensemble.hpp"
#include "src/engine/health.hpp"
#include "src/observables/layer_profile.hpp"
#include "src/engine/run_system.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/simulation_batch.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/io/checkpoint.hpp"
#include "src/files/directory_lock.hpp"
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
    last_ = Clock::now();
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
  // Whether report() would print now: the caller computes the record only then.
  bool due() const {
    return !quiet_ && std::chrono::duration<double>(Clock::now() - last_).count() >= interval_;
  }
  void restart_phase(std::int64_t done) {
    last_ = Clock::now();
    last_done_ = done;
  }

 private:
  double interval_;
  bool quiet_;
  int particles_;
  Clock::time_point last_;
  std::int64_t last_done_ = 0;
};

const char* backend_name() { return ExecSpace::name(); }

// SIGINT / SIGTERM: the handler only records the signal (and restores the default action, so
// a second one ends the process at once); the loops act on it at their next output event.
volatile std::sig_atomic_t g_signal = 0;

extern "C" void record_signal(int signal) {
  g_signal = signal;
  std::signal(signal, SIG_DFL);
}

class SignalGuard {
 public:
  SignalGuard() {
    g_signal = 0;
    previous_int_ = std::signal(SIGINT, record_signal);
    previous_term_ = std::signal(SIGTERM, record_signal);
  }
  ~SignalGuard() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

const char* signal_name(int signal) { return signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "a signal"; }

// The steps between two events are taken in pieces of about kPollSeconds of wall time, and
// between the pieces the run looks at signals and progress: so a signal is acted on within
// a second, and progress lines appear, whatever the output intervals. A piece boundary
// changes nothing in the trajectory (Simulation::advance(a) then advance(b) is advance(a + b)
// bit for bit), so the pieces may follow the clock.
class StepPacer {
 public:
  static constexpr double kPollSeconds = 0.2;
  // max_piece > 0: pieces of at most that many steps (RunOptions::poll_every_steps).
  explicit StepPacer(std::int64_t max_piece) : max_piece_(max_piece) {}
  std::int64_t piece(std::int64_t left) const {
    const std::int64_t n = max_piece_ > 0 ? std::min(steps_, max_piece_) : steps_;
    return std::max<std::int64_t>(1, std::min(n, left));
  }
  // `steps` took `seconds`: the next pieces aim at kPollSeconds (growing at most 4x a piece).
  void took(std::int64_t steps, double seconds) {
    const double rate = static_cast<double>(steps) / std::max(seconds, 1e-6);
    const double target = std::min(rate * kPollSeconds, 4.0 * static_cast<double>(steps_));
    steps_ = static_cast<std::int64_t>(std::clamp(target, 1.0, 1e12));
  }

 private:
  std::int64_t max_piece_;
  std::int64_t steps_ = 1;
};

// Advances `system` (anything with advance(steps)) by `steps` in the pacer's pieces, calling
// poll(left) between them with the steps still to go.
template <class System, class Poll>
void run_between_events(System& system, std::int64_t steps, StepPacer& pacer, Poll&& poll) {
  for (std::int64_t left = steps; left > 0;) {
    const std::int64_t n = pacer.piece(left);
    const auto t0 = Clock::now();
    system.advance(n);
    pacer.took(n, std::chrono::duration<double>(Clock::now() - t0).count());
    left -= n;
    if (left > 0) poll(left);
  }
}

// The scene key's default is the library's (written in config.hpp, which knows no kernels).
static_assert(NeighborConfig{}.near_skin == default_near_skin, "neighbor.near_skin default differs from the kernels'");

Simulation new_simulation(const HostScene& scene, const Config& config, KernelSetName kernels) {
  const bool friction = config.contact.friction > 0;
  const Damping damping = config.contact.damping == DampingMode::restitution ? Damping::restitution : Damping::lammps;
  return Simulation(to_state(scene), damping, friction, config.neighbor.skin, KernelChoice::specialised,
                    config.neighbor.near_skin, kernels);
}

// The kernel set of a new run, and where its kernels launch, for the run's first line.
std::string kernels_line(KernelSetName kernels) {
  const int threads = ExecSpace().concurrency();
  return fmt::format("kernels {} on {} ({} {} of {})", kernel_set_label(kernels), kernel_set_space(kernels), threads,
                     threads == 1 ? "thread" : "threads", backend_name());
}

RunFileInfo run_file_info(const Config& config, const std::string& run_id, KernelSetName kernels) {
  RunFileInfo info;
  info.parameters_toml = to_toml(config);
  info.run_id = run_id;
  info.scene_hash = scene_hash_of(info.parameters_toml);
  info.tremor_version = version_string;
  info.kokkos_version = fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, (KOKKOS_VERSION / 100) % 100, KOKKOS_VERSION % 100);
  info.backend = backend_name();
  info.threads = ExecSpace().concurrency();
  info.kernels = kernel_set_label(kernels);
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
  // The grains themselves must be the scene's: its density, its size distribution, its wall
  // grains (the run and run.h5 take these from the scene, so a packing that contradicts
  // them would run silently as something else).
  const GrainsConfig& g = config.grains;
  const auto same = [](double a, double b) { return std::fabs(a - b) <= 1e-9 * std::fabs(b); };
  if (!same(packing.density, g.density))
    throw std::runtime_error(fmt::format("{}: the packing's grains have density {}, the scene has grains.density = {}",
                                         what, packing.density, g.density));
  for (std::size_t k = 0; k < packing.grains.size(); ++k) {
    const HostGrain& grain = packing.grains[k];
    const int id = k < packing.ids.size() ? packing.ids[k] : static_cast<int>(k);
    const double d = 2 * grain.radius;
    const double mass = g.density * 4.0 / 3.0 * pi * grain.radius * grain.radius * grain.radius;
    if (!same(grain.mass, mass))
      throw std::runtime_error(fmt::format("{}: grain id {} has mass {}, but its diameter {} and grains.density = {} "
                                           "give {}",
                                           what, id, grain.mass, d, g.density, mass));
    std::string expected;
    if (grain.type != free_grain) {
      if (!same(d, config.walls.diameter)) expected = fmt::format("walls.diameter = {}", config.walls.diameter);
    } else if (g.distribution == SizeDistribution::monodisperse) {
      if (!same(d, 1.0)) expected = "1 (grains.distribution = \"monodisperse\")";
    } else if (g.distribution == SizeDistribution::bidisperse) {
      if (!same(d, g.diameter_small) && !same(d, g.diameter_large))
        expected = fmt::format("grains.diameter_small = {} or grains.diameter_large = {}", g.diameter_small,
                               g.diameter_large);
    } else if (!(d >= g.diameter_min * (1 - 1e-9) && d <= g.diameter_max * (1 + 1e-9))) {
      expected = fmt::format("in [grains.diameter_min, grains.diameter_max] = [{}, {}]", g.diameter_min, g.diameter_max);
    }
    if (!expected.empty())
      throw std::runtime_error(fmt::format("{}: {} grain id {} has diameter {}; the scene's are {}", what,
                                           grain.type == free_grain ? "free" : "wall", id, d, expected));
  }
}

// After the first force evaluation of a system built from a saved packing (prepare.mode =
// "file", or a checkpoint; packing_scene with shear_params, so that it takes the steps the
// saved one would have): its contact history, forces and walls as saved.
void restore_packing(RunSystem& system, const PackingData& packing, const std::string& what, bool quiet) {
  const std::size_t dropped = system.set_contact_history(scene_contact_history(packing));
  system.restore_packing_forces(packing);
  if (dropped > 0 && !quiet)
    std::fprintf(stderr, "%s\n",
                 fmt::format("warning: {}: ignored the history of {} pairs that are not neighbours", what, dropped)
                     .c_str());
}

// prepare.mode = "compress": under p with a viscous drag, no shear, no vibration.
SystemParams preparation_params(const Config& config) {
  SystemParams prep = shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / config.derived.inertial_time;
  return prep;
}

// prepare.mode = "compress": advances in steps of output.thermo_every until the kinetic
// energy has decayed and the top wall is stationary. The system has the preparation's
// parameters (preparation_params) and its first force evaluation before start().
class Preparation {
 public:
  Preparation(const Config& config, RunSystem& system, RunFile& file, Progress& progress, HealthMonitor& health,
              std::filesystem::path dir)
      : config_(config), sys_(system), file_(file), progress_(progress), health_(health), dir_(std::move(dir)) {}

  void start() {
    ke_scale_ = std::max(sys_.free_grains(), 1) * config_.derived.pressure;  // N p d^3
    const WallState w = sys_.walls();
    health_.start_phase("preparation", w.z_top - w.z_bottom, false);
  }
  // Events: every thermo row, every check.every steps, every kSettleEvery steps (whatever the
  // output and check intervals: the settling test has its own cadence), and
  // prepare.max_steps, where the preparation ends one way or the other.
  static constexpr std::int64_t kSettleEvery = 1000;
  std::int64_t steps_to_event() const {
    const auto next_multiple = [&](std::int64_t period) {  // saturating: periods go up to INT64_MAX
      const std::int64_t k = steps_ / period + 1;
      return k > std::numeric_limits<std::int64_t>::max() / period ? std::numeric_limits<std::int64_t>::max()
                                                                   : k * period;
    };
    const std::int64_t check_every = config_.check.enabled ? config_.check.every : config_.output.thermo_every;
    return std::min({next_multiple(config_.output.thermo_every), next_multiple(check_every),
                     next_multiple(kSettleEvery), config_.prepare.max_steps}) -
           steps_;
  }
  std::int64_t steps() const { return steps_; }

  // Between events, `left` steps before the next (run_between_events): a signal stops the
  // preparation here, a progress line is printed when due.
  void poll(std::int64_t left) {
    const std::int64_t at = steps_ + steps_to_event() - left;
    if (g_signal != 0) interrupted(at);
    if (progress_.due()) progress_.report("prepare", at, 0, sys_.thermo());
  }

  // After steps_to_event() more steps: true once settled. Throws BlowUpError,
  // InterruptedError, or std::runtime_error at prepare.max_steps.
  bool after_advance() {
    const std::int64_t taken = steps_to_event();
    const DerivedConfig& d = config_.derived;
    steps_ += taken;
    // Memory order by position whenever the preparation passed a multiple of sort_every.
    if (const std::int64_t se = config_.neighbor.sort_every; se > 0 && steps_ / se != (steps_ - taken) / se)
      sys_.sort_spatially();
    // Settling is tested at every event; a thermo row is written at the thermo steps, and at
    // the last step of the preparation (settled, or at max_steps).
    const bool thermo_step = steps_ % config_.output.thermo_every == 0 || steps_ >= config_.prepare.max_steps;
    ThermoRecord r = sys_.thermo();
    r.phase = 0;
    if (const auto blowup = sys_.check_health(health_, steps_, thermo_step ? &r.ke_translational : nullptr))
      blown_up(*blowup);
    const bool settled = r.ke_translational / ke_scale_ < config_.prepare.ke_tolerance &&
                         std::fabs(sys_.walls().vz_top) * d.inertial_time < config_.prepare.wall_speed_tolerance;
    if (thermo_step || settled) file_.append_thermo(r);
    if (g_signal != 0) interrupted(steps_);
    progress_.report("prepare", steps_, 0, r);
    if (settled) return true;
    if (steps_ >= config_.prepare.max_steps) {
      file_.flush();
      throw std::runtime_error(fmt::format(
          "preparation did not settle within prepare.max_steps = {} (KE/(N p d^3) = {:.3g}, tolerance {:.3g}); "
          "raise prepare.max_steps or prepare.drag",
          config_.prepare.max_steps, r.ke_translational / ke_scale_, config_.prepare.ke_tolerance));
    }
    return false;
  }

 private:
  [[noreturn]] void blown_up(const BlowUp& blowup) {
    file_.flush();
    const std::string dump = (dir_ / "blowup.h5").string();
    write_blowup_dump(dump, blowup);
    throw BlowUpError(fmt::format("{}\nwrote {} (the grains above and their contacts); no checkpoint: the shear "
                                  "had not started. run.h5 holds every row before step {}.",
                                  blowup.summary(), dump, steps_));
  }
  [[noreturn]] void interrupted(std::int64_t at) {
    file_.flush();
    throw InterruptedError(g_signal, fmt::format("interrupted by {} in the preparation (step {}); run.h5 is "
                                                 "flushed; there is no checkpoint before the shear starts, so "
                                                 "run the scene again (with --overwrite)",
                                                 signal_name(g_signal), at));
  }

  const Config& config_;
  RunSystem& sys_;
  RunFile& file_;
  Progress& progress_;
  HealthMonitor& health_;
  std::filesystem::path dir_;
  double ke_scale_ = 1;
  std::int64_t steps_ = 0;
};

// The neighbour-list rebuild before a state is saved (packing.h5, checkpoint.h5, final.h5):
// a simulation restored from the file builds its list from these positions, so the two then
// agree bit for bit. The run that saves goes on from the rebuilt list too.
void write_packing_of(RunSystem& sys, double density, const std::string& path, const std::string& run_id = {},
                      const std::string& scene_hash = {}) {
  sys.rebuild_neighbors();
  PackingData packing = sys.packing(density);
  packing.run_id = run_id;
  packing.scene_hash = scene_hash;
  write_packing(path, packing);
}

// Appends an H5MD snapshot of every grain, by permanent id, at the shear clock's time.
void append_snapshot(ParticleSnapshotWriter& writer, RunSystem& sim, std::int64_t step) {
  const WallState w = sim.walls();
  writer.append(step, w.time, sim.params().L, w.z_bottom, w.z_top, sim.grains(), sim.ids());
}

// Shear and vibration: the drive clock and the strain start at zero.
void start_shear(RunSystem& sim, const Config& config) {
  WallState w = sim.walls();
  w.time = 0;
  w.strain = 0;
  w.vx_top = config.derived.wall_speed;
  w.z_bottom_mean = w.z_bottom;
  sim.set_walls(w);
  sim.set_params(shear_params(config));
}

// `--overwrite`: the earlier run's files, moved into DIR/.tremor-overwritten once every check
// of the new run has passed, and deleted once the new run has written its first checkpoint
// (or finished without any). A new run that fails before that leaves them there, and says so.
class OverwrittenRun {
 public:
  static constexpr const char* kAside = ".tremor-overwritten";

  OverwrittenRun() = default;
  OverwrittenRun(const std::filesystem::path& dir, const std::vector<std::string>& names, bool quiet)
      : aside_(dir / kAside), quiet_(quiet) {
    namespace fs = std::filesystem;
    std::error_code ec;
    // Files already aside are the last complete earlier run: the outputs now in DIR are then
    // those of an overwrite that failed before its first checkpoint, which are dropped.
    const bool kept = fs::exists(aside_, ec);
    if (!kept) fs::create_directories(aside_, ec);
    if (ec) throw std::runtime_error(fmt::format("--overwrite: cannot create {}: {}", aside_.string(), ec.message()));
    for (const std::string& name : names) {
      if (name == kAside) continue;
      if (kept)
        fs::remove(dir / name, ec);
      else
        fs::rename(dir / name, aside_ / name, ec);
      if (ec)
        throw std::runtime_error(fmt::format("--overwrite: cannot move {} aside: {}", (dir / name).string(), ec.message()));
    }
    active_ = true;
  }
  OverwrittenRun(OverwrittenRun&&) = default;
  OverwrittenRun& operator=(OverwrittenRun&&) = default;
  ~OverwrittenRun() {
    if (active_ && !quiet_)
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor: note: the earlier run's files are kept in {} (move them back to restore it)",
                               aside_.string())
                       .c_str());
  }
  // The new run has a checkpoint (or has finished): the earlier one is no longer needed.
  void discard() {
    if (!active_) return;
    std::error_code ec;
    std::filesystem::remove_all(aside_, ec);
    active_ = false;
  }

 private:
  std::filesystem::path aside_;
  bool quiet_ = false;
  bool active_ = false;
};

// The shear phase of a new or a resumed run: the simulation, the open run.h5 with its
// writers, and the counters a checkpoint saves.
struct ShearRun {
  ShearRun(const Config& config_, const RunOptions& options_, std::filesystem::path dir_, RunSystem& sim_,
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
  RunSystem& sim;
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
  HealthMonitor* health = nullptr;
  std::optional<CheckpointData> last_good;  // the state at the last passed check (check.keep_last_good)
  double shear_start_gap = 0;               // z_top - z_bottom when the shear started
  OverwrittenRun* overwritten = nullptr;    // --overwrite: the earlier run, until the first checkpoint
  std::string run_id;                       // the run's identity ("" for a run resumed from a version-2 checkpoint)
};

ThermoRecord shear_thermo(ShearRun& run) {
  ThermoRecord r = run.sim.thermo();
  r.step += run.step_offset;
  r.rebuilds += run.rebuild_offset;
  r.phase = 1;
  return r;
}

std::filesystem::path checkpoint_path(const std::filesystem::path& dir) { return dir / "checkpoint.h5"; }

std::optional<std::int64_t> environment_count(const char* name, bool& valid);

// A thread count the environment sets (a malformed OMP_NUM_THREADS, which OpenMP ignores, sets none).
bool threads_from_environment() {
  bool valid = true;
  const bool omp = environment_count("OMP_NUM_THREADS", valid).has_value() && valid;
  return omp || std::getenv("KOKKOS_NUM_THREADS") != nullptr;
}

// Writes DIR/checkpoint.h5 (atomically) of the current state; the caller has flushed run.h5
// and rebuilt the neighbour list.
CheckpointData checkpoint_data(ShearRun& run) {
  CheckpointData c;
  c.config_toml = to_toml(run.config);
  c.shear_steps_done = run.done;
  c.shear_steps_total = run.config.derived.shear_steps;
  c.preparation_steps = run.preparation_steps;
  c.shear_start_gap = run.shear_start_gap;
  c.simulation_step = run.step_offset + run.sim.step();
  c.neighbor_rebuilds = run.rebuild_offset + run.sim.rebuilds();
  c.backend = backend_name();
  c.threads = ExecSpace().concurrency();
  c.kernels = kernel_set_label(run.sim.kernels());
  c.thermo_rows = run.file.thermo_count();
  c.observable_samples = run.observables.samples();
  if (run.snapshots) {
    c.snapshots = run.snapshots->snapshots();
    c.snapshot_steps = run.snapshot_steps;
    c.snapshot_times = run.snapshots->times();
  }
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
    saved = fmt::format("{} holds the state at shear step {}, the last passed check (`tremor run --resume {}` "
                        "continues from it; not bit-identical to an uninterrupted run)",
                        checkpoint_path(run.dir).string(), run.last_good->shear_steps_done, run.dir.string());
  } else {
    saved = "no last-good state was kept (check.keep_last_good = false, or the first check failed); "
            "checkpoint.h5, if any, is the last regular one";
  }
  throw BlowUpError(fmt::format("{}\nwrote {} (the grains above and their contacts); {}. run.h5 holds every row "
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

// The shear loop from run.done to the end, then run.xdmf, final.h5 and the last checkpoint.
// Every schedule (thermo, samples, snapshots, checkpoints) is on absolute shear steps, so a
// resumed run takes the same steps as one that was never interrupted. The caller advances
// the system by steps_to_event() between the calls of after_advance().
class ShearLoop {
 public:
  ShearLoop(ShearRun& run, Progress& progress)
      : run_(run), progress_(progress), sampler_(run.geometry), first_(run.done), t0_(Clock::now()) {}

  // True (with the final files written) if there is nothing left to do.
  bool start() {
    if (run_.done >= run_.config.derived.shear_steps) return finish();
    plan_next();
    return false;
  }
  std::int64_t steps_to_event() const { return next_ - run_.done; }

  // Between events, `left` steps before the next (run_between_events): a signal stops the
  // run here with a checkpoint of this step, a progress line is printed when due.
  void poll(std::int64_t left) {
    if (g_signal == 0 && !progress_.due()) return;
    run_.done = next_ - left;
    if (g_signal != 0) interrupted(false);
    progress_.report("shear", run_.done, run_.config.derived.shear_steps, shear_thermo(run_));
  }

  // The events of the step reached; true when the run is over (finished, or stopped by
  // RunOptions::stop_after_checkpoints). Throws BlowUpError or InterruptedError.
  bool after_advance() {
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
      run.observables.append(sample_record(done, w, derive(sums, run.geometry, bulk_volumes(config, w))));
      ++extra_samples_;
    }
    if (run.snapshots && done % snapshot_every == 0) {
      append_snapshot(*run.snapshots, sim, done);
      run.snapshot_steps.push_back(done);
    }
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
        if (!run.options.quiet)
          std::fprintf(stderr, "%s\n",
                       fmt::format("stopped at shear step {} (RunOptions::stop_after_checkpoints = {})", done,
                                   run.options.stop_after_checkpoints)
                           .c_str());
        return true;
      }
      plan_next();
      return false;
    }
    if (checkpoint_step) {
      checkpoint(run);
      ++checkpoints_;
      if (run.options.stop_after_checkpoints > 0 && checkpoints_ == run.options.stop_after_checkpoints) {
        stopping_ = true;
        extra_thermo_ = extra_samples_ = 0;
      }
    }
    if (g_signal != 0) interrupted(checkpoint_step);
    if (run.health != nullptr && config.check.keep_last_good && done < total) run.last_good = checkpoint_data(run);
    // Memory order by position (after this step's outputs; a checkpoint step sorted already).
    if (config.neighbor.sort_every > 0 && done % config.neighbor.sort_every == 0 && done < total && !checkpoint_step)
      sim.sort_spatially();
    if (done == run.options.kick_step) sim.set_velocity(run.options.kick_id, run.options.kick_velocity);
    if (done >= total) return finish();
    plan_next();
    return false;
  }

 private:
  // The next event (thermo, sample, snapshot, checkpoint, check, sort) or the end; nothing
  // else runs between.
  void plan_next() {
    const Config& config = run_.config;
    const std::int64_t never = std::numeric_limits<std::int64_t>::max();
    auto next_multiple = [&](std::int64_t period) {  // saturating: periods go up to INT64_MAX
      if (period <= 0) return never;
      const std::int64_t k = run_.done / period + 1;
      return k > never / period ? never : k * period;
    };
    const std::int64_t check_every = config.check.enabled ? config.check.every : 0;
    next_ = std::min({next_multiple(config.output.thermo_every), next_multiple(config.sample.every),
                      next_multiple(config.output.snapshot_every), next_multiple(config.output.checkpoint_every),
                      next_multiple(check_every), next_multiple(config.neighbor.sort_every),
                      config.derived.shear_steps});
  }

  // A signal arrived: a checkpoint of this step (unless one was just written), then the error.
  [[noreturn]] void interrupted(bool checkpoint_written) {
    ShearRun& run = run_;
    if (!checkpoint_written) checkpoint(run);
    throw InterruptedError(g_signal, fmt::format("interrupted by {} at shear step {} of {}; wrote {}; `tremor run "
                                                 "--resume {}` continues the run",
                                                 signal_name(g_signal), run.done, run.config.derived.shear_steps,
                                                 checkpoint_path(run.dir).string(), run.dir.string()));
  }

  bool finish() {
    namespace fs = std::filesystem;
    ShearRun& run = run_;
    RunSystem& sim = run.sim;
    const std::int64_t checkpoint_every = run.config.output.checkpoint_every;
    const double seconds = std::chrono::duration<double>(Clock::now() - t0_).count();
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
    if (!run.options.quiet) {
      const std::int64_t steps = run.done - first_;
      std::string wrote = (run.dir / "run.h5").string();
      if (first_ == 0) wrote += ", " + (run.dir / "packing.h5").string();
      wrote += ", " + final_path.string();
      if (checkpoint_every > 0) wrote += ", " + checkpoint_path(run.dir).string();
      std::fprintf(stderr, "%s\n",
                   fmt::format("done: {} + {} shear steps{}, {} grains, {:.3g} p-steps/s in the shear phase, {} "
                               "neighbour rebuilds; wrote {}",
                               preparation_text(run), run.done,
                               first_ > 0 ? fmt::format(" (resumed at {})", first_) : "", sim.grain_count(),
                               seconds > 0 ? static_cast<double>(steps) * sim.grain_count() / seconds : 0.0,
                               last_.rebuilds, wrote)
                       .c_str());
    }
    return true;
  }

  ShearRun& run_;
  Progress& progress_;
  LayerSampler sampler_;
  std::int64_t first_;
  Clock::time_point t0_;
  std::int64_t next_ = 0;
  std::int64_t checkpoints_ = 0;
  // Test only (RunOptions::stop_after_checkpoints): rows appended since the last checkpoint.
  bool stopping_ = false;
  std::int64_t extra_thermo_ = 0, extra_samples_ = 0;
  ThermoRecord last_;
};

// The files a run writes into its directory (and `tremor analyze` / `--plot` add), and the
// earlier run that an unfinished --overwrite set aside.
constexpr const char* kRunOutputs[] = {"run.h5",        "run.xdmf",          "packing.h5", "final.h5",
                                       "checkpoint.h5", "checkpoint.h5.tmp", "blowup.h5",  "analysis.h5",
                                       "profiles.png",  OverwrittenRun::kAside};

// Bytes a run will write, roughly: thermo rows, samples, snapshots, and two checkpoints and
// packings (a checkpoint is written next to the old one, then renamed).
double estimated_output_bytes(const Config& config) {
  const DerivedConfig& d = config.derived;
  const double grains = static_cast<double>(total_grains(config));
  const double steps = static_cast<double>(d.shear_steps);
  const double thermo_rows = steps / static_cast<double>(config.output.thermo_every) + 1e4;
  const double layers = d.gap_estimate / config.sample.layer_thickness + 16;
  const double samples = steps / static_cast<double>(config.sample.every);
  const double snapshots = config.output.snapshot_every > 0 ? steps / static_cast<double>(config.output.snapshot_every) : 0;
  const double per_grain_state = 20 * 8, per_grain_contacts = 6 * 5 * 8;
  return thermo_rows * 24 * 8 + samples * (layers + 1) * 65 * 8 + snapshots * grains * 14 * 8 +
         4 * grains * (per_grain_state + per_grain_contacts);
}

// DIR owned by this process for `owner` ("tremor run"): created if missing, then locked;
// another process writing into DIR is refused at once (ConfigError naming its pid).
files::DirectoryLock lock_run_directory(const std::filesystem::path& dir, const std::string& owner) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw ConfigError(fmt::format("--out {}: exists and is not a directory", dir.string()));
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));
  return files::DirectoryLock(dir, owner);
}

// Creates DIR, refuses one that holds an earlier run unless `overwrite` (then removes those
// outputs), and checks before the run starts that DIR is writable and has room.
// Returns the earlier run's files that --overwrite replaces; nothing is removed here (the
// caller moves them aside once every check of the new run has passed: OverwrittenRun).
std::vector<std::string> prepare_output_directory(const Config& config, const std::filesystem::path& dir,
                                                  bool overwrite) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw ConfigError(fmt::format("--out {}: exists and is not a directory", dir.string()));
  std::vector<std::string> found;
  for (const char* name : kRunOutputs)
    if (fs::exists(dir / name, ec)) found.push_back(name);
  if (!found.empty() && !overwrite) {
    std::string list = found.front();
    for (std::size_t k = 1; k < found.size(); ++k) list += ", " + found[k];
    throw ConfigError(fmt::format("--out {} already holds a run ({}); pass --overwrite to replace it, or `tremor run "
                                  "--resume {}` to continue it",
                                  dir.string(), list, dir.string()));
  }
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));
  const fs::path probe = dir / ".tremor-write-probe";
  {
    std::FILE* f = std::fopen(probe.c_str(), "wb");
    const bool ok = f != nullptr && std::fputc('t', f) != EOF && std::fflush(f) == 0;
    const int error = errno;
    if (f != nullptr) std::fclose(f);
    fs::remove(probe, ec);
    if (!ok)
      throw std::runtime_error(fmt::format("cannot write into the output directory {}: {}", dir.string(),
                                           std::strerror(error)));
  }
  const fs::space_info space = fs::space(dir, ec);
  const double need = estimated_output_bytes(config);
  if (!ec && static_cast<double>(space.available) < need)
    throw std::runtime_error(fmt::format("the output directory {} has {:.3g} MB free; the run will write about {:.3g} MB "
                                         "(thermo rows, samples, snapshots, checkpoints){}",
                                         dir.string(), static_cast<double>(space.available) / 1e6, need / 1e6,
                                         found.empty() ? "" : "; --overwrite keeps the earlier run until the new "
                                                              "one's first checkpoint: remove it first to make room"));
  return found;
}

// A packing read from a file (prepare.packing or a checkpoint) must pass the health check
// before it is run: no non-finite values, duplicate grains or overlaps above check.max_overlap.
void check_loaded_state(RunSystem& sys, const Config& config, const std::string& what) {
  HealthMonitor health(config);
  if (!health.enabled()) return;
  const WallState w = sys.walls();
  health.start_phase("loading", w.z_top - w.z_bottom, false);
  if (const auto blowup = sys.check_health(health, 0, nullptr)) {
    std::string text = fmt::format("{}: the packing is not fit to run: {}", what, blowup->condition);
    for (std::size_t k = 0; k < blowup->grains.size() && k < 4; ++k)
      text += fmt::format("; grain id {} {}", blowup->grains[k].id, blowup->grains[k].reason);
    throw std::runtime_error(text);
  }
}

// One point's run between the caller's advances: the caller builds the system (the scene's
// grains, or a packing's or a checkpoint's with shear_params: initial_scene), calls
// before_initialize(), evaluates the first forces (Simulation::initialize), calls start(),
// and then advances the system by steps_to_event() before each after_advance() until
// finished(). NewRun is `tremor run`, ResumedRun `tremor run --resume`.
class PointRun {
 public:
  virtual ~PointRun() = default;
  PointRun(const PointRun&) = delete;
  PointRun& operator=(const PointRun&) = delete;

  virtual void before_initialize() {}
  virtual void start() = 0;
  bool finished() const { return phase_ == Phase::finished; }
  std::int64_t steps_to_event() const {
    return phase_ == Phase::preparing ? preparation_->steps_to_event() : shear_->steps_to_event();
  }
  void after_advance() {
    if (phase_ == Phase::preparing) {
      if (preparation_->after_advance()) begin_shear(preparation_->steps());
    } else if (shear_->after_advance()) {
      phase_ = Phase::finished;
    }
  }
  // Between two events, `left` steps before the next: signals and progress (see
  // run_between_events); throws InterruptedError.
  void poll(std::int64_t left) {
    if (phase_ == Phase::preparing)
      preparation_->poll(left);
    else if (phase_ == Phase::shearing)
      shear_->poll(left);
  }
  // Steps left that are known: the shear's (all of them while preparing, whose length is not).
  std::int64_t known_steps_left() const {
    if (phase_ == Phase::finished) return 0;
    return config_.derived.shear_steps - (phase_ == Phase::shearing ? run_->done : 0);
  }

 protected:
  enum class Phase { preparing, shearing, finished };

  PointRun(const Config& config, const RunOptions& options, RunSystem& system)
      : config_(config), options_(options), dir_(options.out_dir), sys_(system), health_(config) {}

  // The new run's shear phase once prepared (NewRun).
  virtual void begin_shear(std::int64_t prep_steps) = 0;
  // The shear loop of run_ from run_->done.
  void shear_from_here() {
    shear_ = std::make_unique<ShearLoop>(*run_, *progress_);
    phase_ = shear_->start() ? Phase::finished : Phase::shearing;
  }

  const Config& config_;
  const RunOptions& options_;
  std::filesystem::path dir_;
  RunSystem& sys_;
  HealthMonitor health_;
  Phase phase_ = Phase::preparing;
  std::unique_ptr<RunFile> file_;
  std::unique_ptr<Progress> progress_;
  std::unique_ptr<Preparation> preparation_;
  std::unique_ptr<ShearRun> run_;
  std::unique_ptr<ShearLoop> shear_;
  std::string run_id_;  // the run's identity, in run.h5, packing.h5, checkpoint.h5 and final.h5
};

// A new run of a scene into its (prepared) output directory: the preparation, then the shear.
class NewRun final : public PointRun {
 public:
  // packing: prepare.packing as read (prepare.mode = "file"), else nullptr; kept by pointer.
  // overwritten: the earlier run of --overwrite (nullptr: none), discarded at the first checkpoint.
  NewRun(const Config& config, const RunOptions& options, RunSystem& system, const PackingData* packing,
         OverwrittenRun* overwritten = nullptr)
      : PointRun(config, options, system), packing_(packing), overwritten_(overwritten) {}

  void before_initialize() override {
    if (packing_ == nullptr) sys_.set_params(preparation_params(config_));
  }

  void start() override {
    if (packing_ != nullptr) {
      const std::string what = "prepare.packing = " + config_.prepare.packing;
      restore_packing(sys_, *packing_, what, options_.quiet);
      check_loaded_state(sys_, config_, what);
    }
    run_id_ = new_run_id();
    file_ = std::make_unique<RunFile>((dir_ / "run.h5").string(), run_file_info(config_, run_id_, sys_.kernels()));
    progress_ = std::make_unique<Progress>(config_.output.progress_interval, options_.quiet, sys_.grain_count());
    if (!options_.quiet)
      std::fprintf(stderr, "tremor: %d grains, %s\n", sys_.grain_count(), kernels_line(sys_.kernels()).c_str());
    if (packing_ != nullptr) {
      ThermoRecord r = sys_.thermo();  // the one phase-0 record: the packing as read
      r.phase = 0;
      file_->append_thermo(r);
      begin_shear(0);
    } else {
      preparation_ = std::make_unique<Preparation>(config_, sys_, *file_, *progress_, health_, dir_);
      preparation_->start();
      phase_ = Phase::preparing;
    }
  }

 private:
  void begin_shear(std::int64_t prep_steps) override {
    file_->flush();
    // The shear starts in memory order by position: a packing file holds its grains in id
    // order, which makes every step of a large cell slower until the first sort_every
    // (docs/performance.md, "Spatial sorting"). The sort depends on positions and ids
    // only, so a run from this run's packing.h5 starts in the same order as this run.
    if (config_.neighbor.sort_every > 0) sys_.sort_spatially();
    const double density = packing_ != nullptr ? packing_->density : config_.grains.density;
    write_packing_of(sys_, density, (dir_ / "packing.h5").string(), run_id_, scene_hash_of(to_toml(config_)));

    start_shear(sys_, config_);
    // In-situ layer measurements: layers fixed in the lab frame from the walls at the start.
    const LayerGeometry geometry = layer_geometry(config_, sys_.walls(), config_.derived.amplitude);
    run_ = std::make_unique<ShearRun>(config_, options_, dir_, sys_, *file_,
                                      file_->create_observables({config_.sample.every, geometry}), geometry);
    ShearRun& run = *run_;
    run.density = density;
    run.preparation_steps = prep_steps;
    run.health = &health_;
    run.overwritten = overwritten_;
    run.run_id = run_id_;
    {
      const WallState w = sys_.walls();
      run.shear_start_gap = w.z_top - w.z_bottom;
      health_.start_phase("shear", run.shear_start_gap, true);
    }
    // Particle snapshots (output.snapshot_every > 0), from the start of the shear.
    if (config_.output.snapshot_every > 0) {
      run.snapshots = std::make_unique<ParticleSnapshotWriter>(file_->file_id());
      append_snapshot(*run.snapshots, sys_, 0);
      run.snapshot_steps.push_back(0);
    }
    progress_->restart_phase(0);
    shear_from_here();
  }

  const PackingData* packing_;
  OverwrittenRun* overwritten_;
};

// What `tremor run --resume DIR` continues from: DIR/checkpoint.h5 and its configuration.
struct ResumeData {
  Config config;
  CheckpointData checkpoint;
  std::string what;  // "checkpoint file 'DIR/checkpoint.h5'", for messages
};

// The checks of a resume, before anything in DIR is touched; nullopt (with a message unless
// quiet) when the run has already finished. Throws std::runtime_error naming the file.
std::optional<ResumeData> read_resume(const RunOptions& options) {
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
  ResumeData data;
  data.what = fmt::format("checkpoint file '{}'", path.string());
  data.checkpoint = read_checkpoint(path.string());
  const CheckpointData& c = data.checkpoint;
  try {
    data.config = parse_config(c.config_toml, path.string() + ":/config/toml");
  } catch (const ConfigError& e) {
    throw std::runtime_error(fmt::format("checkpoint file '{}': its configuration is not valid: {}", path.string(),
                                         e.what()));
  }
  const Config& config = data.config;
  if (config.derived.shear_steps != c.shear_steps_total)
    throw std::runtime_error(fmt::format("checkpoint file '{}': its configuration resolves to {} shear steps, the "
                                         "checkpoint recorded {} (written by Tremor {}, this is {})",
                                         path.string(), config.derived.shear_steps, c.shear_steps_total,
                                         c.tremor_version, version_string));
  // The checkpoint and run.h5 must be of one run, finished or not (a checkpoint copied in
  // from another run is refused, never taken as this run's).
  if (c.format_version >= 3) {
    const std::string run_h5 = (dir / "run.h5").string();
    const std::string id = read_run_id(run_h5);
    if (id != c.run_id)
      throw std::runtime_error(fmt::format("--resume {}: {} belongs to run {}, {} to run {}: they are not of one run "
                                           "(was a file copied in from another run?)",
                                           dir.string(), path.string(), c.run_id, run_h5, id.empty() ? "none" : id));
  } else if (!options.quiet) {
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: warning: {} was written by Tremor {} without checksums or a run identity "
                             "(format_version {}): it cannot be checked for damage, nor against run.h5",
                             path.string(), c.tremor_version, c.format_version)
                     .c_str());
  }
  if (c.shear_steps_done >= c.shear_steps_total) {
    if (!options.quiet)
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor: the run in {} has already finished ({} of {} shear steps); nothing to do",
                               dir.string(), c.shear_steps_done, c.shear_steps_total)
                       .c_str());
    return std::nullopt;
  }
  const int threads = ExecSpace().concurrency();
  if (!options.quiet && options.kernels && c.kernels != kernel_set_label(*options.kernels))
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: warning: the run was checkpointed with --kernels {} and resumes with --kernels "
                             "{}: its results will not be bit-identical to an uninterrupted run",
                             c.kernels, kernel_set_label(*options.kernels))
                     .c_str());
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
  check_packing_matches(config, c.packing, data.what);
  return data;
}

// A run continued from its checkpoint (read_resume): the shear from the step it had reached,
// run.h5 back to the rows it had then.
class ResumedRun final : public PointRun {
 public:
  ResumedRun(const RunOptions& options, RunSystem& system, const ResumeData& data)
      : PointRun(data.config, options, system), data_(data) {}

  void start() override {
    namespace fs = std::filesystem;
    const CheckpointData& c = data_.checkpoint;
    restore_packing(sys_, c.packing, data_.what, options_.quiet);
    check_loaded_state(sys_, config_, data_.what);
    // The memory order the run had when it wrote the checkpoint (checkpoint() sorted then);
    // before the rebuild offset below, which then absorbs the sort's rebuild.
    if (config_.neighbor.sort_every > 0) sys_.sort_spatially();
    const LayerGeometry geometry = c.geometry;
    // run.h5 back to the rows it had at the checkpoint.
    const fs::path run_path = dir_ / "run.h5";
    file_ = std::make_unique<RunFile>(run_path.string(),
                                      RunFileResume{c.thermo_rows, c.config_toml, c.run_id, c.simulation_step});
    run_ = std::make_unique<ShearRun>(config_, options_, dir_, sys_, *file_,
                                      file_->resume_observables({config_.sample.every, geometry}, c.observable_samples),
                                      geometry);
    ShearRun& run = *run_;
    run.density = c.packing.density;
    run.preparation_steps = c.preparation_steps;
    run.step_offset = c.simulation_step;  // the restored simulation starts at step 0
    run.rebuild_offset = c.neighbor_rebuilds - sys_.rebuilds();
    run.done = c.shear_steps_done;
    run.health = &health_;
    run.run_id = c.run_id;
    run.shear_start_gap = c.shear_start_gap;
    health_.start_phase("shear", c.shear_start_gap, true);
    if (config_.output.snapshot_every > 0) {
      run.snapshots = std::make_unique<ParticleSnapshotWriter>(file_->file_id(), c.snapshots, sys_.grain_count());
      const std::vector<double>& times = run.snapshots->times();
      const bool same = times.size() == c.snapshot_times.size() &&
                        std::memcmp(times.data(), c.snapshot_times.data(), times.size() * sizeof(double)) == 0;
      if (!same)
        throw std::runtime_error(fmt::format("run file '{}': the snapshot times differ from those of {} (the file "
                                             "belongs to another run)",
                                             run_path.string(), checkpoint_path(dir_).string()));
      run.snapshot_steps = c.snapshot_steps;
    }
    progress_ = std::make_unique<Progress>(config_.output.progress_interval, options_.quiet, sys_.grain_count());
    if (!options_.quiet)
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor: resuming {} at shear step {} of {} (strain {:.4g}), {}", dir_.string(), run.done,
                               c.shear_steps_total, sys_.walls().strain, kernels_line(sys_.kernels()))
                       .c_str());
    progress_->restart_phase(run.done);
    shear_from_here();
  }

 private:
  void begin_shear(std::int64_t) override { throw std::logic_error("ResumedRun: no preparation"); }

  const ResumeData& data_;
};

// The configuration's warnings (config_warnings) on stderr, and prepare.packing read: a
// bad packing fails before run.h5 is created.
std::optional<PackingData> start_of_run(const Config& config, const RunOptions& options) {
  if (!options.quiet)
    for (const std::string& w : config_warnings(config)) std::fprintf(stderr, "tremor: warning: %s\n", w.c_str());
  if (config.prepare.mode != PrepareMode::file) return std::nullopt;
  PackingData packing = read_prepared_packing(config);
  check_packing_matches(config, packing, "prepare.packing = " + config.prepare.packing);
  if (packing.format_version < 2 && !options.quiet)
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: warning: prepare.packing = {} was written by Tremor {} without checksums "
                             "(format_version 1): damage to it cannot be detected",
                             config.prepare.packing, packing.tremor_version)
                     .c_str());
  return packing;
}

// The system a run starts from: the scene's grains, or prepare.packing's.
HostScene initial_scene(const Config& config, const std::optional<PackingData>& packing) {
  return packing ? packing_scene(*packing, shear_params(config)) : build_scene(config);
}

}  // namespace

void write_prepared_packing(Simulation& sim, double density, const std::string& path) {
  LoneSystem system(sim);
  write_packing_of(system, density, path);
}

int max_host_threads() {
#if defined(KOKKOS_ENABLE_OPENMP)
#if KOKKOS_VERSION < 40000
  static_assert(Kokkos::Impl::OpenMPExec::MAX_THREAD_COUNT == 512, "Kokkos' OpenMP pool size changed");
#endif
  return 512;
#else
  return 1;  // Kokkos' Serial host backend runs one thread, whatever it is asked for
#endif
}

void check_host_threads(std::int64_t threads, const std::string& source) {
  const int limit = max_host_threads();
  if (threads < 1 || threads > limit)
    throw ConfigError(fmt::format("{} = {}: must be in [1, {}], the host threads of Kokkos {}.{}.{}'s {} backend",
                                  source, threads, limit, KOKKOS_VERSION / 10000, KOKKOS_VERSION / 100 % 100,
                                  KOKKOS_VERSION % 100, Kokkos::DefaultHostExecutionSpace::name()));
}

namespace {

// The leading integer of an environment variable (OMP_NUM_THREADS may list one count per
// nesting level, "8,2"); nullopt when unset; `valid` false when it does not start with one.
std::optional<std::int64_t> environment_count(const char* name, bool& valid) {
  valid = true;
  const char* text = std::getenv(name);
  if (text == nullptr) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(text, &end, 10);
  if (end == text || errno == ERANGE) {
    valid = false;
    return std::nullopt;
  }
  while (*end == ' ' || *end == '\t') ++end;
  if (*end != '\0' && *end != ',') valid = false;
  return value;
}

int usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return 1;
}

}  // namespace

int checked_kokkos_threads(int requested) {
  if (requested != 0) {
    check_host_threads(requested, "--threads");
    return requested;
  }
  bool valid = true;
  // Kokkos reads KOKKOS_NUM_THREADS (and refuses a bad one itself, by aborting): checked here.
  if (const auto kokkos = environment_count("KOKKOS_NUM_THREADS", valid); kokkos || !valid) {
    if (!valid)
      throw ConfigError(fmt::format("KOKKOS_NUM_THREADS = \"{}\": not a thread count", std::getenv("KOKKOS_NUM_THREADS")));
    check_host_threads(*kokkos, "KOKKOS_NUM_THREADS");
    return 0;
  }
  // OpenMP ignores a malformed OMP_NUM_THREADS (then the cores count, as without it).
  if (const auto omp = environment_count("OMP_NUM_THREADS", valid); omp && valid) {
    check_host_threads(*omp, "OMP_NUM_THREADS");
    return 0;
  }
  return usable_cores() > max_host_threads() ? max_host_threads() : 0;
}

int default_run_threads(const Config& config) {
  if (threads_from_environment()) return 0;
  return total_grains(config) < one_thread_below_grains ? 1 : 0;
}

int default_resume_threads(const RunOptions& options) {
  if (threads_from_environment()) return 0;
  try {
    const std::int64_t saved = read_checkpoint_threads(checkpoint_path(options.out_dir).string());
    // A count this build cannot run (another backend's): the default, and resume_run warns.
    return saved > 0 && saved <= max_host_threads() ? static_cast<int>(saved) : 0;
  } catch (const std::exception&) {
    return 0;  // a missing or damaged checkpoint: resume_run reports it
  }
}

int run_scene(const Config& config, const RunOptions& options) {
  const files::DirectoryLock lock = lock_run_directory(options.out_dir, "tremor run");
  // Every check first (the directory, its room, the scene's packing, which may lie in the
  // earlier run's directory); only then is an earlier run moved aside.
  const std::vector<std::string> earlier =
      prepare_output_directory(config, std::filesystem::path(options.out_dir), options.overwrite);
  SignalGuard signals;
  const std::optional<PackingData> packing = start_of_run(config, options);
  Simulation sim = new_simulation(initial_scene(config, packing), config, options.kernels.value_or(default_kernel_set()));
  OverwrittenRun overwritten;
  if (!earlier.empty()) overwritten = OverwrittenRun(options.out_dir, earlier, options.quiet);
  LoneSystem system(sim);
  NewRun program(config, options, system, packing ? &*packing : nullptr, earlier.empty() ? nullptr : &overwritten);
  program.before_initialize();
  sim.initialize();
  program.start();
  StepPacer pacer(options.poll_every_steps);
  while (!program.finished()) {
    run_between_events(sim, program.steps_to_event(), pacer, [&](std::int64_t left) { program.poll(left); });
    program.after_advance();
  }
  return 0;
}

namespace {

// The exit status and message of a point's exception, as `tremor run` reports them.
BatchOutcome outcome_of(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const BlowUpError& e) {
    return {kExitBlowUp, e.what()};
  } catch (const InterruptedError& e) {
    return {128 + e.signal(), e.what()};
  } catch (const ConfigError& e) {
    return {2, e.what()};
  } catch (const std::exception& e) {
    return {1, e.what()};
  }
}

// The one-State layout's requirements (the host layout takes any points).
// configs: each point's (a resume's from its checkpoint), nullptr for a point without a
// system (a resume that failed or is finished).
void check_batch(const std::vector<BatchPoint>& points, const std::vector<const Config*>& configs,
                 BatchLayout layout) {
  if (points.empty()) throw ConfigError("batch: no points");
  const Config* first = nullptr;
  for (const Config* c : configs)
    if (first == nullptr) first = c;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const std::string point = fmt::format("batch point {} ({})", k, points[k].options.out_dir);
    for (std::size_t j = 0; j < k; ++j)
      if (std::filesystem::path(points[j].options.out_dir).lexically_normal() ==
          std::filesystem::path(points[k].options.out_dir).lexically_normal())
        throw ConfigError(fmt::format("{}: the same output directory as batch point {}", point, j));
    if (layout != BatchLayout::ensemble || configs[k] == nullptr) continue;
    if (const std::string why = ensemble_mismatch(*first, *configs[k]); !why.empty())
      throw ConfigError(fmt::format("{}: {}", point, why));
  }
}

// The batch's systems in one Ensemble (device backends). A finished or failed system stays
// in the ensemble, which cannot drop it, but takes no more steps that change it: with
// dt = 0 no grain, wall or history moves.
class EnsembleLayout {
 public:
  EnsembleLayout(const std::vector<HostScene>& scenes, const Config& first, KernelSetName kernels)
      : ens_(scenes, first.contact.damping == DampingMode::restitution ? Damping::restitution : Damping::lammps,
             first.neighbor.skin, first.neighbor.near_skin, kernels) {
    for (int s = 0; s < ens_.systems(); ++s) members_.push_back(std::make_unique<EnsembleMember>(ens_, s));
  }
  RunSystem& member(int s) { return *members_[static_cast<std::size_t>(s)]; }
  void initialize() { ens_.initialize(); }
  std::int64_t step() const { return ens_.step(); }
  void advance(std::int64_t steps) { ens_.advance(steps); }
  void retire(int s) {
    SystemParams p = ens_.params(s);
    p.dt = 0;
    ens_.set_params(s, p);
  }

 private:
  Ensemble ens_;
  std::vector<std::unique_ptr<EnsembleMember>> members_;
};

// The batch's systems as lone Simulations in a SimulationBatch (host backends): each as
// `tremor run` builds it; a finished or failed one takes no more steps.
class HostLayout {
 public:
  HostLayout(const std::vector<HostScene>& scenes, const std::vector<const Config*>& configs, KernelSetName kernels)
      : batch_(simulations(scenes, configs, kernels)) {
    for (int s = 0; s < batch_.systems(); ++s) members_.push_back(std::make_unique<LoneSystem>(batch_.system(s)));
  }
  RunSystem& member(int s) { return *members_[static_cast<std::size_t>(s)]; }
  void initialize() { batch_.initialize(); }
  std::int64_t step() const { return batch_.step(); }
  void advance(std::int64_t steps) { batch_.advance(steps); }
  void retire(int s) { batch_.set_active(s, false); }

 private:
  static std::vector<Simulation> simulations(const std::vector<HostScene>& scenes,
                                             const std::vector<const Config*>& configs, KernelSetName kernels) {
    std::vector<Simulation> out;
    out.reserve(scenes.size());
    for (std::size_t k = 0; k < scenes.size(); ++k) out.push_back(new_simulation(scenes[k], *configs[k], kernels));
    return out;
  }
  SimulationBatch batch_;
  std::vector<std::unique_ptr<LoneSystem>> members_;
};

// The batch's progress line: steps, points running and over, throughput of the running.
class BatchProgress {
 public:
  BatchProgress(const BatchOptions& options, int points) : options_(options), points_(points) {
    last_ = Clock::now();
  }
  void advanced(std::int64_t steps, std::int64_t running_grains) {
    particle_steps_ += static_cast<double>(steps) * static_cast<double>(running_grains);
    steps_ += steps;
  }
  // steps_left: the most known steps any running point has left (PointRun::known_steps_left).
  void report(std::int64_t step, int running, int finished, int failed, std::int64_t steps_left,
              bool force = false) {
    if (options_.quiet) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (!force && since < options_.progress_interval) return;
    const double rate = static_cast<double>(steps_) / std::max(since, 1e-9);
    std::fprintf(stderr, "%s\n",
                 fmt::format("batch    step {:>10}  points: {} running, {} finished, {} failed of {}  {:9.3g} p-steps/s"
                             "  ETA {} (shear steps left)",
                             step, running, finished, failed, points_, particle_steps_ / std::max(since, 1e-9),
                             format_duration(rate > 0 ? static_cast<double>(steps_left) / rate : NAN))
                     .c_str());
    last_ = now;
    particle_steps_ = 0;
    steps_ = 0;
  }

 private:
  const BatchOptions& options_;
  int points_;
  Clock::time_point last_;
  double particle_steps_ = 0;
  std::int64_t steps_ = 0;
};

// A point of the batch that has a system: what its run starts from.
struct BatchMember {
  const Config* config = nullptr;
  const RunOptions* options = nullptr;
  const PackingData* packing = nullptr;  // prepare.packing of a new run in file mode
  const ResumeData* resume = nullptr;    // a resumed run's checkpoint
  OverwrittenRun* overwritten = nullptr;  // --overwrite: the earlier run, set aside
  BatchOutcome* outcome = nullptr;
};

// Steps the layout's systems through their runs: every advance goes to the nearest event
// of any running point, which then gets its events; a point that finishes or throws is
// retired. `members` are the points of the layout's systems, in order.
template <class Layout>
void drive_batch(Layout& layout, const std::vector<BatchMember>& members, BatchProgress& progress) {
  const int count = static_cast<int>(members.size());
  StepPacer pacer(0);
  std::vector<std::unique_ptr<PointRun>> runs;
  for (int s = 0; s < count; ++s) {
    const BatchMember& m = members[static_cast<std::size_t>(s)];
    if (m.resume != nullptr)
      runs.push_back(std::make_unique<ResumedRun>(*m.options, layout.member(s), *m.resume));
    else
      runs.push_back(std::make_unique<NewRun>(*m.config, *m.options, layout.member(s), m.packing, m.overwritten));
    runs.back()->before_initialize();
  }
  layout.initialize();
  // The layout's step at which each running point reaches its next event; -1 once it is
  // over (finished or failed).
  constexpr std::int64_t over = -1;
  std::vector<std::int64_t> event_at(static_cast<std::size_t>(count), over);
  auto handle = [&](int s, auto&& action) {
    PointRun& run = *runs[static_cast<std::size_t>(s)];
    std::int64_t& at = event_at[static_cast<std::size_t>(s)];
    try {
      action(run);
      at = run.finished() ? over : layout.step() + run.steps_to_event();
    } catch (...) {
      *members[static_cast<std::size_t>(s)].outcome = outcome_of(std::current_exception());
      at = over;
    }
    if (at == over) layout.retire(s);
  };
  for (int s = 0; s < count; ++s) handle(s, [](PointRun& r) { r.start(); });
  auto report = [&](bool force) {
    int running = 0, failed = 0;
    std::int64_t left = 0;
    for (int s = 0; s < count; ++s) {
      if (event_at[static_cast<std::size_t>(s)] != over) {
        ++running;
        left = std::max(left, runs[static_cast<std::size_t>(s)]->known_steps_left());
      } else if (members[static_cast<std::size_t>(s)].outcome->status != 0) {
        ++failed;
      }
    }
    progress.report(layout.step(), running, count - running - failed, failed, left, force);
  };
  for (;;) {
    std::int64_t next = std::numeric_limits<std::int64_t>::max(), running_grains = 0;
    for (int s = 0; s < count; ++s)
      if (const std::int64_t at = event_at[static_cast<std::size_t>(s)]; at != over) {
        next = std::min(next, at);
        running_grains += layout.member(s).grain_count();
      }
    if (next == std::numeric_limits<std::int64_t>::max()) break;
    progress.advanced(next - layout.step(), running_grains);
    run_between_events(layout, next - layout.step(), pacer, [&](std::int64_t left) {
      // Every running point polls with its own steps to go (its next event may be later).
      for (int s = 0; s < count; ++s) {
        std::int64_t& at = event_at[static_cast<std::size_t>(s)];
        if (at == over) continue;
        try {
          runs[static_cast<std::size_t>(s)]->poll(at - (next - left));
        } catch (...) {
          *members[static_cast<std::size_t>(s)].outcome = outcome_of(std::current_exception());
          at = over;
          layout.retire(s);
        }
      }
    });
    for (int s = 0; s < count; ++s)
      if (event_at[static_cast<std::size_t>(s)] == next) handle(s, [](PointRun& r) { r.after_advance(); });
    report(false);
  }
  report(true);
}

}  // namespace

BatchLayout default_batch_layout(KernelSetName kernels) {
  return kernels == KernelSetName::host ? BatchLayout::host : BatchLayout::ensemble;
}

std::vector<BatchOutcome> run_batch(const std::vector<BatchPoint>& points, const BatchOptions& options) {
  const BatchLayout layout = options.layout;
  std::vector<BatchOutcome> outcomes(points.size());
  // The configuration of each point: its own, or for a resume its checkpoint's (a point
  // whose checkpoint cannot be read fails here; a finished one is done).
  std::vector<std::unique_ptr<ResumeData>> resumes(points.size());
  std::vector<const Config*> configs(points.size(), nullptr);
  // What can be refused without a directory (no points, two points in one directory, new
  // points the layout cannot hold) is refused before any directory is made for the locks.
  {
    std::vector<const Config*> new_configs(points.size(), nullptr);
    for (std::size_t k = 0; k < points.size(); ++k)
      if (!points[k].resume) new_configs[k] = &points[k].config;
    check_batch(points, new_configs, layout);
  }
  // Every point's directory owned for the whole batch; a point whose directory another
  // process writes fails alone (exit status 2), as `tremor run` would.
  std::vector<files::DirectoryLock> locks(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const BatchPoint& p = points[k];
    try {
      if (!p.resume)
        locks[k] = lock_run_directory(p.options.out_dir, "tremor batch");
      else if (std::error_code ec; std::filesystem::is_directory(p.options.out_dir, ec))
        locks[k] = files::DirectoryLock(p.options.out_dir, "tremor batch --resume");
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
      continue;
    }
    if (!p.resume) {
      configs[k] = &p.config;
      continue;
    }
    try {
      if (std::optional<ResumeData> data = read_resume(p.options)) {
        resumes[k] = std::make_unique<ResumeData>(std::move(*data));
        configs[k] = &resumes[k]->config;
      }
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
    }
  }
  check_batch(points, configs, layout);
  SignalGuard signals;
  // Each new point's output directory and packing, as `tremor run` prepares them; a point
  // that fails here is left out of the batch.
  std::vector<BatchMember> members;
  std::vector<std::unique_ptr<PackingData>> packings;
  std::vector<std::unique_ptr<OverwrittenRun>> overwritten;
  std::vector<HostScene> scenes;
  std::vector<const Config*> member_configs;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const BatchPoint& p = points[k];
    if (configs[k] == nullptr) continue;  // a resume that failed or had nothing to do
    BatchMember m;
    m.config = configs[k];
    m.options = &p.options;
    m.outcome = &outcomes[k];
    try {
      if (p.resume) {
        m.resume = resumes[k].get();
        scenes.push_back(packing_scene(m.resume->checkpoint.packing, shear_params(*m.config)));
      } else {
        const std::vector<std::string> earlier =
            prepare_output_directory(p.config, std::filesystem::path(p.options.out_dir), p.options.overwrite);
        std::optional<PackingData> packing = start_of_run(p.config, p.options);
        scenes.push_back(initial_scene(p.config, packing));
        if (!earlier.empty()) {
          overwritten.push_back(std::make_unique<OverwrittenRun>(p.options.out_dir, earlier, p.options.quiet));
          m.overwritten = overwritten.back().get();
        }
        if (packing) {
          packings.push_back(std::make_unique<PackingData>(std::move(*packing)));
          m.packing = packings.back().get();
        }
      }
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
      continue;
    }
    members.push_back(m);
    member_configs.push_back(m.config);
  }
  if (members.empty()) return outcomes;
  BatchProgress progress(options, static_cast<int>(members.size()));
  if (layout == BatchLayout::ensemble) {
    EnsembleLayout ensemble(scenes, *member_configs.front(), options.kernels);
    scenes.clear();
    drive_batch(ensemble, members, progress);
  } else {
    HostLayout host(scenes, member_configs, options.kernels);
    scenes.clear();
    drive_batch(host, members, progress);
  }
  return outcomes;
}

int resume_run(const RunOptions& options) {
  // DIR is locked, then everything is checked before run.h5 is touched.
  files::DirectoryLock lock;
  if (std::error_code ec; std::filesystem::is_directory(options.out_dir, ec))
    lock = files::DirectoryLock(options.out_dir, "tremor run --resume");
  const std::optional<ResumeData> data = read_resume(options);
  if (!data) return 0;
  const KernelSetName kernels = options.kernels ? *options.kernels : parse_kernel_set(data->checkpoint.kernels);
  Simulation sim =
      new_simulation(packing_scene(data->checkpoint.packing, shear_params(data->config)), data->config, kernels);
  LoneSystem system(sim);
  ResumedRun run(options, system, *data);
  sim.initialize();
  SignalGuard signals;
  run.start();
  StepPacer pacer(options.poll_every_steps);
  while (!run.finished()) {
    run_between_events(sim, run.steps_to_event(), pacer, [&](std::int64_t left) { run.poll(left); });
    run.after_advance();
  }
  return 0;
}

}  // namespace tremor
