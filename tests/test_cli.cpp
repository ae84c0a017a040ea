// The `tremor` command line as a user meets it (runs the executable): a mistyped subcommand
// or option gets the name meant, a renamed option its new name; Kokkos' OMP_PROC_BIND advice
// goes to stderr, never into the stdout that scripts read.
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

TEST(CliSuggestions, AMistypedSubcommandGetsTheOneMeant) {
  TempDir dir("tremor_test_cli");
  Result r = tremor(dir, "rnu inputs/quick.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "tremor: 'rnu' is not a subcommand; did you mean `tremor run`?")) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  r = tremor(dir, "rn inputs/quick.toml");
  EXPECT_TRUE(has(r.err, "tremor: 'rn' is not a subcommand; did you mean `tremor run`?")) << r.err;
  r = tremor(dir, "analyse runs/quick");
  EXPECT_TRUE(has(r.err, "did you mean `tremor analyze`?")) << r.err;
  r = tremor(dir, "validate runs");
  EXPECT_TRUE(has(r.err, "did you mean `tremor validate-model`?")) << r.err;
  r = tremor(dir, "frobnicate");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "tremor: 'frobnicate' is not a subcommand: `tremor --help` lists them")) << r.err;
  EXPECT_FALSE(has(r.err, "did you mean")) << r.err;
}

TEST(CliSuggestions, AMistypedOptionGetsTheOneMeant) {
  TempDir dir("tremor_test_cli");
  Result r = tremor(dir, "run inputs/quick.toml --overwirte");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "tremor run: --overwirte is not an option; did you mean --overwrite?")) << r.err;
  r = tremor(dir, "analyze runs/quick --from-stain=2");
  EXPECT_TRUE(has(r.err, "tremor analyze: --from-stain is not an option; did you mean --from-strain?")) << r.err;
  r = tremor(dir, "sweep c.toml --dry");  // the one option it begins
  EXPECT_TRUE(has(r.err, "did you mean --dry-run?")) << r.err;
  r = tremor(dir, "run inputs/quick.toml --zzzzzz");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "tremor run: --zzzzzz is not an option: `tremor run --help` lists them")) << r.err;
  EXPECT_FALSE(has(r.err, "did you mean")) << r.err;
  // A short option's value may follow it directly: -t0 is -t with a bad value, and -x has no guess.
  r = tremor(dir, "run inputs/quick.toml -t0 -x");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(has(r.err, "-t0 is not")) << r.err;
  EXPECT_TRUE(has(r.err, "tremor run: -x is not an option: `tremor run --help` lists them")) << r.err;
  // A negative number is a value, not an option.
  r = tremor(dir, "model --calibration c.toml --pressure 1e-3 --height 10 --wall-speed -1 --grdi-points 5");
  EXPECT_TRUE(has(r.err, "--grdi-points is not an option; did you mean --grid-points?")) << r.err;
  EXPECT_FALSE(has(r.err, "-1 is not")) << r.err;
}

TEST(CliSuggestions, RenamedOptionsGetTheirNewNames) {
  TempDir dir("tremor_test_cli");
  Result r = tremor(dir, "model --calibration c.toml --pressure 1e-3 --height 10 --wall-speed 1e-3 --points 51");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "tremor model: --points is not an option: the grid's nodes are --grid-points N")) << r.err;
  r = tremor(dir, "model --calibration c.toml --pressure 1e-3 --height 10 --wall-speed 1e-3 --out p.csv");
  EXPECT_TRUE(has(r.err, "tremor model: --out is not an option: the profile file is --file FILE.h5|FILE.csv")) << r.err;
  r = tremor(dir, "export runs/quick --format extxyz --out a.xyz");
  EXPECT_TRUE(has(r.err, "tremor export: --out is not an option: the exported file is --file FILE")) << r.err;
}

TEST(CliSuggestions, ACorrectCommandLineGetsNone) {
  TempDir dir("tremor_test_cli");
  // A parse error that is not a mistyped name (a required option missing): no suggestion.
  const Result r = tremor(dir, "model --pressure 1e-3 --height 10 --wall-speed 1e-3");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.err, "--calibration is required")) << r.err;
  EXPECT_FALSE(has(r.err, "did you mean")) << r.err;
  EXPECT_FALSE(has(r.err, "is not an option")) << r.err;
}

// Without OMP_PROC_BIND, Kokkos' OpenMP backend advises setting it as it starts: that text
// goes to stderr, and stdout stays empty (a quiet run prints nothing there).
TEST(CliOutput, TheOmpProcBindAdviceNeverReachesStdout) {
  TempDir dir("tremor_test_cli");
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const Result r = tremor(dir,
                          "run '" + scene +
                              "' --set grains.count=40 --set cell.L=5.0 --set time.steps=20 "
                              "--set prepare.ke_tolerance=1 --set prepare.wall_speed_tolerance=1 --threads 1 --quiet "
                              "--out '" +
                              dir.file("run") + "'",
                          "env -u OMP_PROC_BIND -u OMP_PLACES");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_TRUE(has(r.err, "OMP_PROC_BIND")) << "Kokkos gave no advice to check against:\n" << r.err;
}

}  // namespace
