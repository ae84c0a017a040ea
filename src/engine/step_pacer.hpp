#pragma once
// The steps between two events of a run are taken in pieces of about kPollSeconds of wall
// time, and between the pieces the run looks at signals and progress: so a signal is acted
// on within a second, and progress lines appear, whatever the output intervals. A piece
// boundary changes nothing in the trajectory (Simulation::advance(a) then advance(b) is
// advance(a + b) bit for bit), so the pieces may follow the clock.
#include <algorithm>
#include <chrono>
#include <cstdint>

namespace tremor {

class StepPacer {
 public:
  static constexpr double kPollSeconds = 0.2;
  // max_piece > 0: pieces of at most that many steps (RunFaults::poll_every_steps).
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
  using Clock = std::chrono::steady_clock;
  for (std::int64_t left = steps; left > 0;) {
    const std::int64_t n = pacer.piece(left);
    const auto t0 = Clock::now();
    system.advance(n);
    pacer.took(n, std::chrono::duration<double>(Clock::now() - t0).count());
    left -= n;
    if (left > 0) poll(left);
  }
}

}  // namespace tremor
