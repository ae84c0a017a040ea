#pragma once
// The progress lines of runs on stderr: one run's (Progress: phase, step, strain, speed,
// ETA, mu_wall, KE; also in its run.log, quiet or not) and a batch's (BatchProgress: points
// running, finished and failed, speed, ETA), each at most once per interval of wall time.
#include <chrono>
#include <cstdint>
#include <string>

#include "src/observables/records.hpp"

namespace tremor {

class RunMessages;  // src/engine/run_messages.hpp

// "H:MM:SS", or "--:--:--" for a negative or non-finite time.
std::string format_duration(double seconds);

class Progress {
 public:
  // interval: [s] of wall time between lines; particles: grains, for the p-steps/s;
  // messages: the run's, whose log gets every progress line (quiet or not); nullptr: none.
  Progress(double interval, bool quiet, int particles, RunMessages* messages = nullptr);
  // Prints at most once per interval of wall time (force: now).
  void report(const char* phase, std::int64_t done, std::int64_t total, const ThermoRecord& r, bool force = false);
  // Whether report() would print now: the caller computes the record only then.
  bool due() const;
  void restart_phase(std::int64_t done);

 private:
  double interval_;
  bool quiet_;
  int particles_;
  RunMessages* messages_;
  std::chrono::steady_clock::time_point last_;
  std::int64_t last_done_ = 0;
};

class BatchProgress {
 public:
  BatchProgress(bool quiet, double interval, int points);
  // The layout advanced `steps` with `running_grains` grains in the points that run.
  void advanced(std::int64_t steps, std::int64_t running_grains);
  // steps_left: the most known steps any running point has left (PointRun::known_steps_left).
  void report(std::int64_t step, int running, int finished, int failed, std::int64_t steps_left, bool force = false);

 private:
  bool quiet_;
  double interval_;
  int points_;
  std::chrono::steady_clock::time_point last_;
  double particle_steps_ = 0;
  std::int64_t steps_ = 0;
};

}  // namespace tremor
