// Thread counts of `tremor run` (src/engine/engine.hpp): the host backend's limit, the
// environment's counts, the default for a scene and for a resume.
#include "src/engine/engine.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <optional>
#include <string>

#include <sched.h>

#include <Kokkos_Core.hpp>

#include <fmt/format.h>

#include "src/engine/run_directory.hpp"
#include "src/io/checkpoint.hpp"

namespace tremor {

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

// A thread count the environment sets (a malformed OMP_NUM_THREADS, which OpenMP ignores, sets none).
bool threads_from_environment() {
  bool valid = true;
  const bool omp = environment_count("OMP_NUM_THREADS", valid).has_value() && valid;
  return omp || std::getenv("KOKKOS_NUM_THREADS") != nullptr;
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
      throw ConfigError(
          fmt::format("KOKKOS_NUM_THREADS = \"{}\": not a thread count", std::getenv("KOKKOS_NUM_THREADS")));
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

}  // namespace tremor
