// The same 2000-step scene (tests/backend_trajectory_fixture.cpp) on one thread and on two,
// per kernel set. The host-tuned kernels sum each grain's pair forces in a fixed order (the
// row schedule, no atomics), so one thread (Kokkos::Serial) and two (Kokkos::OpenMP) must
// agree bit for bit; we assert a relative 1e-12 and report the largest difference seen. The
// portable kernels on two threads add the partners' shares atomically, in an order that
// varies from run to run: the states differ by round-off grown over 2000 steps (2e-10
// relative when measured), asserted below 1e-6.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

std::vector<double> read_state(const std::string& path, long& n) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {};
  std::vector<double> out;
  if (std::fread(&n, sizeof n, 1, f) == 1 && n > 0) {
    out.resize(static_cast<std::size_t>(n) * 9);
    if (std::fread(out.data(), sizeof(double), out.size(), f) != out.size()) out.clear();
  }
  std::fclose(f);
  return out;
}

double largest_relative_difference(const std::string& run_a, const std::string& run_b) {
  long na = 0, nb = 0;
  const std::string dir = TRAJECTORY_DIR;
  const auto a = read_state(dir + "/trajectory_" + run_a + ".bin", na);
  const auto b = read_state(dir + "/trajectory_" + run_b + ".bin", nb);
  EXPECT_FALSE(a.empty()) << run_a;
  EXPECT_FALSE(b.empty()) << run_b;
  EXPECT_EQ(na, nb);
  if (a.empty() || a.size() != b.size()) return 1e300;
  double worst = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(std::isfinite(a[k]) && std::isfinite(b[k])) << k;
    const double scale = std::max({std::fabs(a[k]), std::fabs(b[k]), 1e-3});
    worst = std::max(worst, std::fabs(a[k] - b[k]) / scale);
  }
  std::printf("%s against %s: largest relative difference %g\n", run_a.c_str(), run_b.c_str(), worst);
  return worst;
}

TEST(BackendAgreement, HostKernelsGiveTheSameTrajectoryOnSerialAndOpenMP) {
  EXPECT_LE(largest_relative_difference("host_1", "host_2"), 1e-12);
}

TEST(BackendAgreement, PortableKernelsOnSerialAndOnOpenMPWithAtomicsDifferByRoundOff) {
  EXPECT_LE(largest_relative_difference("portable_1", "portable_2"), 1e-6);
}

}  // namespace
