// main() for tests that use Kokkos: initialise once, run every test, finalise.
// Threads: --tremor-test-threads=N, else TREMOR_TEST_THREADS, else 1, so that ctest -j2 on
// two cores does not oversubscribe them (OpenMP barriers then stall); --kokkos-*threads on
// the command line wins.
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
  std::vector<char*> args;
  bool given = false;
  const std::string own = "--tremor-test-threads=";
  const char* env = std::getenv("TREMOR_TEST_THREADS");
  std::string count = env ? env : "1";
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind(own, 0) == 0) {
      count = a.substr(own.size());
      continue;
    }
    given = given || (i > 0 && a.find("threads=") != std::string::npos);
    args.push_back(argv[i]);
  }
  std::string threads = flag + count;
  if (!given) args.push_back(threads.data());
  int n = static_cast<int>(args.size());
  args.push_back(nullptr);
  Kokkos::ScopeGuard kokkos(n, args.data());
  return RUN_ALL_TESTS();
}
