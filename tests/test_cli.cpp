// The `tremor` command line as a user meets it (runs the executable): Kokkos' OMP_PROC_BIND
// advice goes to stderr, never into the stdout that scripts read.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/support/temp_dir.hpp"

namespace {

using tremor::testing::TempDir;

std::string text_of(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Result {
  int status = -1;
  std::string out, err;
};

// `tremor ARGS` through the shell (ARGS as typed there), with `env` before it: stdout and
// stderr apart.
Result tremor(const TempDir& dir, const std::string& args, const std::string& env = "env OMP_PROC_BIND=false") {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string command = env + " '" TREMOR_EXECUTABLE "' " + args + " > '" + out + "' 2> '" + err + "'";
  const int raw = std::system(command.c_str());
  Result r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = text_of(out);
  r.err = text_of(err);
  return r;
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// Without OMP_PROC_BIND, Kokkos' OpenMP backend advises setting it as it starts: that text
// goes to stderr, and stdout stays empty (a quiet run prints nothing there).
TEST(CliOutput, TheOmpProcBindAdviceNeverReachesStdout) {
  TempDir dir("tremor_test_cli");
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const Result r = tremor(dir,
                          "run '" + scene + "' --set grains.count=40 --set cell.L=5.0 --set time.steps=20 "
                          "--set prepare.ke_tolerance=1 --set prepare.wall_speed_tolerance=1 --threads 1 --quiet "
                          "--out '" + dir.file("run") + "'",
                          "env -u OMP_PROC_BIND -u OMP_PLACES");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_TRUE(has(r.err, "OMP_PROC_BIND")) << "Kokkos gave no advice to check against:\n" << r.err;
}

}  // namespace
