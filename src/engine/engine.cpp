#include "src/engine/engine.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "src/engine/simulation.hpp"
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

}  // namespace

int run_scene(const Config& config, const RunOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));

  const DerivedConfig& d = config.derived;
  HostScene scene = build_scene(config);
  const bool friction = config.contact.friction > 0;
  const Damping damping = config.contact.damping == DampingMode::restitution ? Damping::restitution : Damping::lammps;
  Simulation sim(to_state(scene), damping, friction, config.neighbor.skin);

  RunFileInfo info;
  info.parameters_toml = to_toml(config);
  info.tremor_version = version_string;
  info.kokkos_version = fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, (KOKKOS_VERSION / 100) % 100, KOKKOS_VERSION % 100);
  info.backend = backend_name();
  info.threads = ExecSpace().concurrency();
  RunFile file((dir / "run.h5").string(), info);

  const int n_free = sim.free_grains();
  const std::int64_t every = config.output.thermo_every;
  Progress progress(config.output.progress_interval, options.quiet, sim.state().grains.count);

  // Preparation: compress under p with a viscous drag, no shear, no vibration.
  if (config.prepare.mode == PrepareMode::file)
    throw std::runtime_error("prepare.mode = \"file\" is not supported by this version yet; use \"compress\"");
  SystemParams prep = shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / d.inertial_time;
  sim.set_params(prep);
  sim.initialize();
  const double ke_scale = std::max(n_free, 1) * d.pressure;  // N p d^3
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
    if (settled) break;
    if (prep_steps >= config.prepare.max_steps) {
      file.flush();
      throw std::runtime_error(fmt::format(
          "preparation did not settle within prepare.max_steps = {} (KE/(N p d^3) = {:.3g}, tolerance {:.3g}); "
          "raise prepare.max_steps or prepare.drag",
          config.prepare.max_steps, r.ke_translational / ke_scale, config.prepare.ke_tolerance));
    }
  }
  file.flush();

  // Shear and vibration: the drive clock and the strain start at zero.
  WallState w = sim.walls();
  w.time = 0;
  w.strain = 0;
  w.vx_top = d.wall_speed;
  w.z_bottom_mean = w.z_bottom;
  sim.set_walls(w);
  sim.set_params(shear_params(config));
  progress.restart_phase();
  const std::int64_t total = d.shear_steps;
  std::int64_t done = 0;
  ThermoRecord last;
  const auto t0 = Clock::now();
  while (done < total) {
    const std::int64_t chunk = std::min(every, total - done);
    sim.advance(chunk);
    done += chunk;
    last = sim.thermo();
    last.phase = 1;
    file.append_thermo(last);
    progress.report("shear", done, total, last, done == total);
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  file.flush();
  if (!options.quiet) {
    std::fprintf(stderr, "%s\n",
                 fmt::format("done: {} preparation + {} shear steps, {} grains, {:.3g} p-steps/s in the shear phase, "
                             "{} neighbour rebuilds; wrote {}",
                             prep_steps, done, sim.state().grains.count,
                             seconds > 0 ? static_cast<double>(done) * sim.state().grains.count / seconds : 0.0,
                             last.rebuilds, (dir / "run.h5").string())
                     .c_str());
  }
  return 0;
}

}  // namespace tremor
