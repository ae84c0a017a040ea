// main() for tests that use Kokkos: initialise once, run every test, finalise.
// Threads: TREMOR_TEST_THREADS (default 1), so that ctest -j2 on two cores does not
// oversubscribe them (OpenMP barriers then stall); --kokkos-*threads on the command line wins.
#include <gtest/gtest.h>

#include <Kokkos_Core.hpp>

#include <cstdlib>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  // Kokkos warns on stdout when OMP_PROC_BIND is unset; ctest's test discovery would read
  // that line as a test name. Unbound threads are what the tests want anyway.
  setenv("OMP_PROC_BIND", "false", 0);
  ::testing::InitGoogleTest(&argc, argv);
#if KOKKOS_VERSION >= 40000
  const std::string flag = "--kokkos-num-threads=";
#else
  const std::string flag = "--kokkos-threads=";
#endif
  std::vector<char*> args(argv, argv + argc);
  bool given = false;
  for (int i = 1; i < argc; ++i) given = given || std::string(argv[i]).find("threads=") != std::string::npos;
  const char* env = std::getenv("TREMOR_TEST_THREADS");
  std::string threads = flag + (env ? env : "1");
  if (!given) args.push_back(threads.data());
  int n = static_cast<int>(args.size());
  args.push_back(nullptr);
  Kokkos::ScopeGuard kokkos(n, args.data());
  return RUN_ALL_TESTS();
}
