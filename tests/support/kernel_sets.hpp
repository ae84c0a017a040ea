#pragma once
// The kernel set (kernels/kernel_set.hpp) that the physics and engine tests run with. Each of
// those tests is written once and registered with ctest once per set and backend
// (tests/CMakeLists.txt, tremor_add_test ... PORTABLE): TREMOR_TEST_KERNELS=portable with one
// thread (Kokkos::Serial) and with two (Kokkos::OpenMP), under the label `portable`; unset,
// the build's default set.
#include <cstdlib>
#include <string>
#include <vector>

#include "kernels/kernel_set.hpp"

namespace tremor::testing {

inline KernelSetName kernels() {
  static const KernelSetName k = [] {
    const char* env = std::getenv("TREMOR_TEST_KERNELS");
    return env != nullptr && *env != '\0' ? parse_kernel_set(env) : default_kernel_set();
  }();
  return k;
}

inline bool host_kernels() { return kernels() == KernelSetName::host; }

// Whether every grain's force sum has one order whatever the thread schedule, so that runs
// repeat bit for bit: the host-tuned kernels (row schedule), and the portable ones while one
// thread runs every row. With atomic scatter on several threads (a GPU, OpenMP with two) the
// order varies, and so do the last bits.
inline bool deterministic_sums() {
  return with_kernel_set(kernels(), [](auto tag) { return !decltype(tag)::type::atomic_scatter; }) ||
         ExecSpace().concurrency() == 1;
}

// The command-line flags that give a `tremor` child process the same set.
inline std::vector<std::string> kernels_flags() { return {"--kernels", kernel_set_label(kernels())}; }

}  // namespace tremor::testing

// In a test that compares two runs bit for bit: skips it where the force sums' order varies
// from run to run (deterministic_sums() is false), which no such comparison survives.
#define TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS()                                                          \
  do {                                                                                                   \
    if (!::tremor::testing::deterministic_sums())                                                        \
      GTEST_SKIP() << "the portable kernels on several threads add forces atomically, in an order that " \
                      "varies from run to run: no two runs are bit for bit the same";                    \
  } while (0)
