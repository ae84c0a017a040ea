#include "src/engine/preparation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "src/engine/engine.hpp"
#include "src/engine/run_signals.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

SystemParams preparation_params(const Config& config) {
  SystemParams prep = shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / config.derived.inertial_time;
  return prep;
}

Preparation::Preparation(const Config& config, RunSystem& system, RunFile& file, Progress& progress,
                         HealthMonitor& health, std::filesystem::path dir)
    : config_(config), sys_(system), file_(file), progress_(progress), health_(health), dir_(std::move(dir)) {}

void Preparation::start() {
  ke_scale_ = std::max(sys_.free_grains(), 1) * config_.derived.pressure;  // N p d^3
  const WallState w = sys_.walls();
  health_.start_phase("preparation", w.z_top - w.z_bottom, false);
}

std::int64_t Preparation::steps_to_event() const {
  const auto next_multiple = [&](std::int64_t period) {  // saturating: periods go up to INT64_MAX
    const std::int64_t k = steps_ / period + 1;
    return k > std::numeric_limits<std::int64_t>::max() / period ? std::numeric_limits<std::int64_t>::max()
                                                                 : k * period;
  };
  const std::int64_t check_every = config_.check.enabled ? config_.check.every : config_.output.thermo_every;
  return std::min({next_multiple(config_.output.thermo_every), next_multiple(check_every), next_multiple(kSettleEvery),
                   config_.prepare.max_steps}) -
         steps_;
}

void Preparation::poll(std::int64_t left) {
  const std::int64_t at = steps_ + steps_to_event() - left;
  if (pending_signal() != 0) interrupted(at);
  if (progress_.due()) progress_.report("prepare", at, 0, sys_.thermo());
}

bool Preparation::after_advance() {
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
  // A non-finite state never settles (and no row of it is written); the health check stops it
  // first unless it is off.
  if (!std::isfinite(r.ke_translational) || !std::isfinite(r.ke_rotational) || !std::isfinite(sys_.walls().vz_top)) {
    file_.flush();
    throw std::runtime_error(fmt::format(
        "the preparation cannot settle: its state is not finite at step {} (KE/(N p d^3) = {:.3g}, top wall "
        "speed {:.3g}) and check.enabled = false lets nothing else stop it",
        steps_, r.ke_translational / ke_scale_, sys_.walls().vz_top));
  }
  if (thermo_step || settled) file_.append_thermo(r);
  if (pending_signal() != 0) interrupted(steps_);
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

void Preparation::blown_up(const BlowUp& blowup) {
  file_.flush();
  const std::string dump = (dir_ / "blowup.h5").string();
  write_blowup_dump(dump, blowup);
  throw BlowUpError(
      fmt::format("{}\nwrote {} (the grains above and their contacts); no checkpoint: the shear "
                  "had not started. run.h5 holds every row before step {}.",
                  blowup.summary(), dump, steps_));
}

void Preparation::interrupted(std::int64_t at) {
  file_.flush();
  const int signal = pending_signal();
  throw InterruptedError(signal, fmt::format("interrupted by {} in the preparation (step {}); run.h5 is "
                                             "flushed; there is no checkpoint before the shear starts, so "
                                             "run the scene again (with --overwrite)",
                                             signal_name(signal), at));
}

}  // namespace tremor
