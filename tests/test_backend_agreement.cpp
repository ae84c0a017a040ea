// Serial and OpenMP (2 threads) runs of the same 2000-step scene agree. Pair forces are
// summed per grain in a fixed order (no atomics), so the documented tolerance is exact
// agreement; we assert a relative 1e-12 and report the largest difference seen.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

std::vector<double> read_state(const char* path, long& n) {
  std::FILE* f = std::fopen(path, "rb");
  if (!f) return {};
  std::vector<double> out;
  if (std::fread(&n, sizeof n, 1, f) == 1 && n > 0) {
    out.resize(static_cast<std::size_t>(n) * 9);
    if (std::fread(out.data(), sizeof(double), out.size(), f) != out.size()) out.clear();
  }
  std::fclose(f);
  return out;
}

TEST(BackendAgreement, SerialAndOpenMPGiveTheSameTrajectory) {
  long na = 0, nb = 0;
  const auto a = read_state(TRAJECTORY_A, na);
  const auto b = read_state(TRAJECTORY_B, nb);
  ASSERT_FALSE(a.empty()) << TRAJECTORY_A;
  ASSERT_FALSE(b.empty()) << TRAJECTORY_B;
  ASSERT_EQ(na, nb);
  double worst = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const double scale = std::max({std::fabs(a[k]), std::fabs(b[k]), 1e-3});
    worst = std::max(worst, std::fabs(a[k] - b[k]) / scale);
  }
  std::printf("largest relative difference: %g\n", worst);
  EXPECT_LE(worst, 1e-12);
}

}  // namespace
