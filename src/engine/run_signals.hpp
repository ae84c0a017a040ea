#pragma once
// SIGINT and SIGTERM during a run: the handler only records the signal (and restores the
// default action, so a second one ends the process at once); the run's loops look at
// pending_signal() between pieces of steps and act on it (a checkpoint in the shear phase,
// then InterruptedError, src/engine/engine.hpp).

namespace tremor {

// Records SIGINT and SIGTERM while it lives (pending_signal() is 0 when it starts) and puts
// the previous handlers back when it ends.
class SignalGuard {
 public:
  SignalGuard();
  ~SignalGuard();
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  void (*previous_int_)(int);
  void (*previous_term_)(int);
};

// The signal recorded since the SignalGuard started, 0 if none.
int pending_signal();
// "SIGINT", "SIGTERM" or "a signal".
const char* signal_name(int signal);

}  // namespace tremor
