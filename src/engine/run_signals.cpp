#include "src/engine/run_signals.hpp"

#include <csignal>

namespace tremor {

namespace {

volatile std::sig_atomic_t g_signal = 0;

extern "C" void record_signal(int signal) {
  g_signal = signal;
  std::signal(signal, SIG_DFL);
}

}  // namespace

SignalGuard::SignalGuard() {
  g_signal = 0;
  previous_int_ = std::signal(SIGINT, record_signal);
  previous_term_ = std::signal(SIGTERM, record_signal);
}

SignalGuard::~SignalGuard() {
  std::signal(SIGINT, previous_int_);
  std::signal(SIGTERM, previous_term_);
}

int pending_signal() { return g_signal; }

const char* signal_name(int signal) { return signal == SIGINT ? "SIGINT" : signal == SIGTERM ? "SIGTERM" : "a signal"; }

}  // namespace tremor
