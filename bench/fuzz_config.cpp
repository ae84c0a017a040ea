// Time-bounded mutation fuzzer of the scene-file loader (docs/robustness.md, "Hostile
// input"): mutants of a corpus of scene files (tests/support/toml_fuzz.hpp, the engine
// test_hostile_input also uses) go through parse_config; every mutant that breaks the
// oracle (another exception, a multi-line message, an accepted scene with non-finite
// derived numbers or one that does not round-trip), takes longer than --slow seconds,
// crashes or hangs is saved in --out. Single-threaded; run it niced.
//
//   fuzz_config --seconds 600 --corpus inputs --corpus tests/fuzz_cases --out fuzz_out
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "tests/support/toml_fuzz.hpp"

namespace {

namespace fs = std::filesystem;

// The mutant being parsed, for the signal handlers (which may only use async-signal-safe
// calls: open, write, close, _exit).
const std::string* g_current = nullptr;
char g_crash_path[4096];
char g_hang_path[4096];

void save_from_handler(const char* path) {
  if (g_current == nullptr) return;
  const int fd = ::open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return;
  const char* data = g_current->data();
  std::size_t left = g_current->size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n <= 0) break;
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  ::close(fd);
}

extern "C" void on_crash(int signal_number) {
  save_from_handler(g_crash_path);
  static const char message[] = "fuzz_config: crashed; the input is saved as crash-<seed>.toml in --out\n";
  static_cast<void>(::write(2, message, sizeof message - 1));
  ::_exit(128 + signal_number);
}

extern "C" void on_alarm(int) {
  save_from_handler(g_hang_path);
  static const char message[] = "fuzz_config: an input hung; saved as hang-<seed>.toml in --out\n";
  static_cast<void>(::write(2, message, sizeof message - 1));
  ::_exit(124);
}

void install_handlers() {
  // An alternate stack, so that a stack overflow can still be reported.
  static std::vector<char> alternate(1 << 16);
  stack_t ss{};
  ss.ss_sp = alternate.data();
  ss.ss_size = alternate.size();
  sigaltstack(&ss, nullptr);
  struct sigaction crash{};
  crash.sa_handler = on_crash;
  crash.sa_flags = SA_ONSTACK;
  for (const int s : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) sigaction(s, &crash, nullptr);
  struct sigaction hang{};
  hang.sa_handler = on_alarm;
  sigaction(SIGALRM, &hang, nullptr);
}

void copy_path(char* out, std::size_t size, const std::string& path) {
  std::snprintf(out, size, "%s", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Mutation fuzzer of the Tremor scene-file loader (docs/robustness.md)"};
  double seconds = 60;
  std::vector<std::string> corpus_dirs;
  std::string out_dir = "fuzz_out";
  std::uint64_t seed = 1;
  double slow = 1.0;
  unsigned hang_seconds = 20;
  app.add_option("--seconds", seconds, "how long to run [s]")->check(CLI::PositiveNumber);
  app.add_option("--corpus", corpus_dirs, "directory of *.toml seeds (repeatable)")->required();
  app.add_option("--out", out_dir, "directory for the inputs that fail, are slow, crash or hang");
  app.add_option("--seed", seed, "seed of the mutation sequence (runs are reproducible)");
  app.add_option("--slow", slow, "save inputs that take longer than this [s]")->check(CLI::PositiveNumber);
  app.add_option("--hang", hang_seconds, "an input still running after this is a hang [s]")
      ->check(CLI::Range(1u, 3600u));
  CLI11_PARSE(app, argc, argv);

  std::vector<std::string> corpus;
  for (const std::string& dir : corpus_dirs)
    for (auto& [name, text] : tremor::testing::read_corpus(dir)) corpus.push_back(std::move(text));
  if (corpus.empty()) {
    std::fprintf(stderr, "fuzz_config: no *.toml files in the --corpus directories\n");
    return 2;
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir)) {
    std::fprintf(stderr, "fuzz_config: cannot create --out %s\n", out_dir.c_str());
    return 2;
  }
  copy_path(g_crash_path, sizeof g_crash_path, (fs::path(out_dir) / fmt::format("crash-{}.toml", seed)).string());
  copy_path(g_hang_path, sizeof g_hang_path, (fs::path(out_dir) / fmt::format("hang-{}.toml", seed)).string());
  install_handlers();

  tremor::testing::SceneMutator mutator(corpus, seed);
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::uint64_t executions = 0, valid = 0, errors = 0, saved = 0;
  double slowest = 0;
  auto last_report = start;
  while (Clock::now() < end) {
    const std::string doc = mutator.next();
    g_current = &doc;
    alarm(hang_seconds);
    const auto t0 = Clock::now();
    const tremor::testing::SceneVerdict verdict = tremor::testing::classify_scene(doc);
    const double took = std::chrono::duration<double>(Clock::now() - t0).count();
    alarm(0);
    g_current = nullptr;
    ++executions;
    if (took > slowest) slowest = took;
    const bool failed = verdict.outcome == tremor::testing::SceneOutcome::failure;
    if (verdict.outcome == tremor::testing::SceneOutcome::valid) ++valid;
    if (verdict.outcome == tremor::testing::SceneOutcome::config_error) ++errors;
    if (failed || took > slow) {
      const std::string stem = fmt::format("{}-{}-{}", failed ? "fail" : "slow", seed, executions);
      std::ofstream(fs::path(out_dir) / (stem + ".toml"), std::ios::binary) << doc;
      std::ofstream(fs::path(out_dir) / (stem + ".txt")) << fmt::format("{:.3f} s\n{}\n", took, verdict.message);
      ++saved;
    }
    const auto now = Clock::now();
    if (now - last_report > std::chrono::seconds(60)) {
      std::fprintf(stderr, "fuzz_config: %llu executions, %llu saved\n", static_cast<unsigned long long>(executions),
                   static_cast<unsigned long long>(saved));
      last_report = now;
    }
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf(
      "fuzz_config: %llu executions in %.0f s (%.0f/s), seed %llu, %zu corpus files: %llu valid scenes, %llu "
      "ConfigErrors, %llu saved to %s; slowest input %.3f s\n",
      static_cast<unsigned long long>(executions), elapsed, static_cast<double>(executions) / elapsed,
      static_cast<unsigned long long>(seed), corpus.size(), static_cast<unsigned long long>(valid),
      static_cast<unsigned long long>(errors), static_cast<unsigned long long>(saved), out_dir.c_str(), slowest);
  return saved == 0 ? 0 : 1;
}
