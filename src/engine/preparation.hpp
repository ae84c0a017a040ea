#pragma once
// The preparation of a new run (prepare.mode = "compress"): the packing compressed under p
// with a viscous drag, no shear and no vibration, until the kinetic energy has decayed and
// the top wall is stationary.
#include <cstdint>
#include <filesystem>

#include "kernels/state/system_params.hpp"
#include "src/config/config.hpp"
#include "src/engine/health.hpp"
#include "src/engine/run_progress.hpp"
#include "src/engine/run_system.hpp"
#include "src/io/run_file.hpp"

namespace tremor {

// The preparation's parameters: the shear's (shear_params) without the drive, with the drag
// prepare.drag (0: a tenth of the inertial rate, 0.1 / t_p).
SystemParams preparation_params(const Config& config);

// Advances in steps of output.thermo_every until settled. The system has the preparation's
// parameters (preparation_params) and its first force evaluation before start(); the caller
// advances it by steps_to_event() before each after_advance().
class Preparation {
 public:
  Preparation(const Config& config, RunSystem& system, RunFile& file, Progress& progress, HealthMonitor& health,
              std::filesystem::path dir);

  void start();
  // Events: every thermo row, every check.every steps, every kSettleEvery steps (whatever the
  // output and check intervals: the settling test has its own cadence), and
  // prepare.max_steps, where the preparation ends one way or the other.
  static constexpr std::int64_t kSettleEvery = 1000;
  std::int64_t steps_to_event() const;
  std::int64_t steps() const { return steps_; }

  // Between events, `left` steps before the next (run_between_events): a signal stops the
  // preparation here, a progress line is printed when due.
  void poll(std::int64_t left);

  // After steps_to_event() more steps: true once settled. Throws BlowUpError,
  // InterruptedError, or std::runtime_error at prepare.max_steps.
  bool after_advance();

 private:
  [[noreturn]] void blown_up(const BlowUp& blowup);
  [[noreturn]] void interrupted(std::int64_t at);

  const Config& config_;
  RunSystem& sys_;
  RunFile& file_;
  Progress& progress_;
  HealthMonitor& health_;
  std::filesystem::path dir_;
  double ke_scale_ = 1;
  std::int64_t steps_ = 0;
};

}  // namespace tremor
