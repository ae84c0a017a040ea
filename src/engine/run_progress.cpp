#include "src/engine/run_progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "src/engine/run_messages.hpp"

namespace tremor {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const long s = std::lround(seconds);
  return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
}

Progress::Progress(double interval, bool quiet, int particles, RunMessages* messages)
    : interval_(interval), quiet_(quiet), particles_(particles), messages_(messages), last_(Clock::now()) {}

void Progress::report(const char* phase, std::int64_t done, std::int64_t total, const ThermoRecord& r, bool force) {
  if (quiet_ && messages_ == nullptr) return;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (!force && since < interval_) return;
  const double rate = static_cast<double>(done - last_done_) / std::max(since, 1e-9);
  last_ = now;
  last_done_ = done;
  const double eta = total > 0 && rate > 0 ? static_cast<double>(total - done) / rate : NAN;
  const std::string text = fmt::format(
      "{:8} step {:>10}/{:<10} strain {:8.4f}  {:9.3g} steps/s  {:9.3g} p-steps/s  ETA {}  "
      "mu_wall {:7.4f}  KE {:9.3e}",
      phase, done, total > 0 ? fmt::format("{}", total) : std::string("?"), r.strain, rate, rate * particles_,
      format_duration(eta), r.mu_wall, r.ke_translational);
  if (!quiet_) std::fprintf(stderr, "%s\n", text.c_str());
  if (messages_ != nullptr) messages_->log(text);
}

bool Progress::due() const {
  return (!quiet_ || messages_ != nullptr) && std::chrono::duration<double>(Clock::now() - last_).count() >= interval_;
}

void Progress::restart_phase(std::int64_t done) {
  last_ = Clock::now();
  last_done_ = done;
}

BatchProgress::BatchProgress(bool quiet, double interval, int points)
    : quiet_(quiet), interval_(interval), points_(points), last_(Clock::now()) {}

void BatchProgress::advanced(std::int64_t steps, std::int64_t running_grains) {
  particle_steps_ += static_cast<double>(steps) * static_cast<double>(running_grains);
  steps_ += steps;
}

void BatchProgress::report(std::int64_t step, int running, int finished, int failed, std::int64_t steps_left,
                           bool force) {
  if (quiet_) return;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (!force && since < interval_) return;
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

}  // namespace tremor
