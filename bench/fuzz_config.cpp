// Time-bounded mutation fuzzer of the scene-file loader (docs/robustness.md, "Hostile
// input"): mutants of a corpus of scene files (tests/support/toml_fuzz.hpp, the engine
// test_hostile_input also uses) go through parse_config; every mutant that breaks the
// oracle (another exception, a multi-line message, an accepted scene with non-finite
// derived numbers or one that does not round-trip), takes longer than --slow seconds,
// crashes or hangs is saved in --out. Single-threaded; run it niced.
//
//   fuzz_config --seconds 600 --corpus inputs --corpus tests/fuzz_cases --out fuzz_out
//
// With --runs it fuzzes whole runs instead: random accepted scenes (the base scene with the
// extremes of the ranges of docs/scene.md, one key at a time or several combined), each run
// by the tremor executable given (build/debug/tremor: ASan + UBSan) for a few hundred steps.
// The oracle: exit status 0, 1 or 3 (2: the scene was refused, counted apart), a message on
// stderr for 1 and 3, no sanitizer report, finite rows in run.h5, no hang. Failing scenes are
// saved, resolved (`tremor check`), in --out; counts per class are printed at the end.
//
//   fuzz_config --runs --tremor build/debug/tremor --seconds 1800 --out fuzz_runs
#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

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
  struct sigaction crash {};
  crash.sa_handler = on_crash;
  crash.sa_flags = SA_ONSTACK;
  for (const int s : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) sigaction(s, &crash, nullptr);
  struct sigaction hang {};
  hang.sa_handler = on_alarm;
  sigaction(SIGALRM, &hang, nullptr);
}

void copy_path(char* out, std::size_t size, const std::string& path) { std::snprintf(out, size, "%s", path.c_str()); }

// ---- the run fuzzer (--runs) ---------------------------------------------------------------

// The extremes of every range of docs/scene.md that a run can take in a few hundred steps.
struct Extreme {
  const char* key;
  std::vector<const char*> values;
};
const std::vector<Extreme>& extremes() {
  static const std::vector<Extreme> table = {
      {"drive.gravity", {"[0.0, 0.0, -1e300]", "[1e300, 0.0, 0.0]", "[0.0, 1e-300, 0.0]", "[-1e12, 1e12, -1e12]"}},
      {"drive.pressure", {"1e-12", "0.1"}},
      {"drive.gamma", {"1e-300", "1e300", "1e6"}},
      {"drive.amplitude", {"1e-9", "10.0"}},
      {"drive.inertial_number", {"1e-300", "1.0"}},
      {"contact.kn", {"1e-6", "1e6"}},
      {"contact.kt_over_kn", {"1e-6", "1.0"}},
      {"contact.restitution", {"1e-300", "1.0"}},
      {"contact.friction", {"0.0", "10.0"}},
      {"contact.gammat_over_gamman", {"0.0", "1.0"}},
      {"grains.density", {"1e-6", "1e6"}},
      {"grains.count", {"1", "400"}},
      {"grains.distribution", {"\"monodisperse\"", "\"bidisperse\""}},
      {"grains.diameter_min", {"0.001"}},
      {"walls.jitter", {"0.0", "0.49"}},
      {"walls.top_mass", {"1e-300", "1e12"}},
      {"walls.diameter", {"0.5", "2.0"}},
      {"time.dt_over_tc", {"1e-300", "0.2"}},
      {"neighbor.skin", {"1e-300", "1.0"}},
      {"neighbor.near_skin", {"0.0"}},
      {"neighbor.sort_every", {"0", "1"}},
      {"output.thermo_every", {"1", "9223372036854775807"}},
      {"sample.every", {"1", "9223372036854775807"}},
      {"output.snapshot_every", {"1", "9223372036854775807"}},
      {"output.checkpoint_every", {"0", "1", "9223372036854775807"}},
      {"output.progress_interval", {"0.0"}},
      {"check.max_overlap", {"1e-300", "1.0"}},
      {"check.ke_jump", {"1.0", "1e300"}},
      {"check.gap_min", {"1e-300", "1.0"}},
      {"check.gap_max", {"1.0", "1e300"}},
      {"check.every", {"1", "9223372036854775807"}},
      {"check.keep_last_good", {"false"}},
      {"check.enabled", {"false"}},
      {"prepare.initial_fraction", {"1e-300", "0.5"}},
      {"prepare.drag", {"1e-300", "1e300"}},
      {"prepare.max_steps", {"1", "9223372036854775807"}},
      {"prepare.ke_tolerance", {"1e-300"}},
      {"sample.layer_thickness", {"0.05", "10.0"}},
  };
  return table;
}

// A few hundred steps of a small cell, settled at its first preparation event.
const std::vector<std::string> kRunBase = {"grains.count=40",
                                           "cell.L=5.0",
                                           "time.steps=300",
                                           "prepare.ke_tolerance=1e30",
                                           "prepare.wall_speed_tolerance=1e30",
                                           "prepare.max_steps=400",
                                           "output.thermo_every=50",
                                           "sample.every=50",
                                           "output.checkpoint_every=100"};

struct ChildResult {
  int status = 0;  // exit status, 1000 + signal, or -1 for a hang (killed)
  std::string output;
};

ChildResult run_child(const std::vector<std::string>& args, const fs::path& log, double seconds) {
  std::vector<std::string> text = args;
  std::vector<char*> argv;
  for (std::string& a : text) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  ChildResult r;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) {
    posix_spawn_file_actions_destroy(&actions);
    r.status = 127;
    return r;
  }
  posix_spawn_file_actions_destroy(&actions);
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      r.status = -1;
      break;
    }
    ::usleep(20000);
  }
  if (r.status != -1) r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  return r;
}

// "" when every /thermo and /observables series of `path` reads back finite (layer
// quantities may be NaN: an empty layer), else what is wrong.
std::string nonfinite_rows(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return "run.h5 cannot be opened";
  std::string why;
  for (const char* group : {"/thermo", "/observables", "/observables/walls"}) {
    if (H5Lexists(file, group, H5P_DEFAULT) <= 0) continue;
    const hid_t g = H5Gopen2(file, group, H5P_DEFAULT);
    H5G_info_t info{};
    H5Gget_info(g, &info);
    for (hsize_t k = 0; k < info.nlinks && why.empty(); ++k) {
      char name[256] = "";
      H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, name, sizeof name, H5P_DEFAULT);
      const hid_t object = H5Oopen(g, name, H5P_DEFAULT);
      if (object >= 0 && H5Iget_type(object) == H5I_DATASET) {
        const hid_t space = H5Dget_space(object);
        std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
        if (!v.empty() && H5Dread(object, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
          why = fmt::format("{}/{} cannot be read", group, name);
        for (double x : v)
          if (!std::isfinite(x)) why = fmt::format("{}/{} holds {}", group, name, x);
        H5Sclose(space);
      }
      if (object >= 0) H5Oclose(object);
    }
    H5Gclose(g);
  }
  H5Fclose(file);
  return why;
}

int fuzz_runs(const std::string& tremor, const std::string& scene, double seconds, const std::string& out_dir,
              std::uint64_t seed, double hang_seconds) {
  std::mt19937_64 rng(seed);
  const auto& table = extremes();
  struct Counts {
    int tried = 0, refused = 0, finished = 0, failed = 0, stopped = 0, bad = 0, crashes = 0, hangs = 0;
  };
  std::map<std::string, Counts> counts;
  const fs::path work = fs::path(out_dir) / "work";
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  int saved = 0;
  for (std::uint64_t n = 0; std::chrono::duration<double>(Clock::now() - start).count() < seconds; ++n) {
    std::vector<std::string> sets = kRunBase;
    std::string cls;
    const bool combined = rng() % 3 == 0;
    const int keys = combined ? 2 + static_cast<int>(rng() % 5) : 1;
    for (int k = 0; k < keys; ++k) {
      const Extreme& e = table[rng() % table.size()];
      const std::string value = e.values[rng() % e.values.size()];
      sets.push_back(std::string(e.key) + "=" + value);
      if (!combined) cls = e.key;
      if (std::string(e.key) == "time.dt_over_tc" || rng() % 8 == 0) sets.push_back("time.force_dt=true");
    }
    if (combined) cls = "combined";
    Counts& c = counts[cls];
    ++c.tried;
    std::vector<std::string> check = {tremor, "check", scene};
    for (const std::string& s : sets) check.insert(check.end(), {"--set", s});
    const ChildResult resolved = run_child(check, work.string() + ".toml", hang_seconds);
    if (resolved.status == 2) {
      ++c.refused;
      continue;
    }
    std::error_code ec;
    fs::remove_all(work, ec);
    const fs::path case_file = fs::path(out_dir) / "case.toml";
    std::ofstream(case_file) << resolved.output;
    const ChildResult run =
        run_child({tremor, "run", case_file.string(), "--out", work.string(), "--quiet", "--threads", "1"},
                  work.string() + ".log", hang_seconds);
    std::string wrong;
    if (run.status == -1) {
      ++c.hangs;
      wrong = "hang";
    } else if (run.status >= 1000) {
      ++c.crashes;
      wrong = fmt::format("killed by signal {}", run.status - 1000);
    } else if (run.status != 0 && run.status != 1 && run.status != 3) {
      wrong = fmt::format("exit status {}", run.status);
    } else if (run.output.find("Sanitizer") != std::string::npos ||
               run.output.find("runtime error:") != std::string::npos) {
      wrong = "sanitizer report";
    } else if (run.status != 0 && run.output.find("tremor: error: ") == std::string::npos) {
      wrong = "no error message";
    } else if (fs::exists(work / "run.h5") &&
               std::find(sets.begin(), sets.end(), "check.enabled=false") == sets.end()) {
      // (Without the health check a run writes whatever state it reaches: NaN rows there are
      // what check.enabled = false asks for, docs/robustness.md.)
      wrong = nonfinite_rows((work / "run.h5").string());
    }
    if (wrong.empty()) {
      (run.status == 0 ? c.finished : run.status == 1 ? c.failed : c.stopped)++;
      continue;
    }
    ++c.bad;
    const std::string stem = fmt::format("run-{}-{}", seed, n);
    fs::copy_file(case_file, fs::path(out_dir) / (stem + ".toml"), fs::copy_options::overwrite_existing, ec);
    std::ofstream(fs::path(out_dir) / (stem + ".txt")) << wrong << "\n" << run.output;
    std::fprintf(stderr, "fuzz_config --runs: %s: %s\n", stem.c_str(), wrong.c_str());
    ++saved;
  }
  Counts total;
  std::printf("%-28s %6s %7s %8s %6s %7s %4s %7s %5s\n", "class", "tried", "refused", "finished", "failed", "stopped",
              "bad", "crashes", "hangs");
  for (const auto& [cls, c] : counts) {
    std::printf("%-28s %6d %7d %8d %6d %7d %4d %7d %5d\n", cls.c_str(), c.tried, c.refused, c.finished, c.failed,
                c.stopped, c.bad, c.crashes, c.hangs);
    total.tried += c.tried, total.refused += c.refused, total.finished += c.finished, total.failed += c.failed;
    total.stopped += c.stopped, total.bad += c.bad, total.crashes += c.crashes, total.hangs += c.hangs;
  }
  std::printf("%-28s %6d %7d %8d %6d %7d %4d %7d %5d\n", "total", total.tried, total.refused, total.finished,
              total.failed, total.stopped, total.bad, total.crashes, total.hangs);
  std::printf("fuzz_config --runs: seed %llu, %.0f s, %d saved to %s\n", static_cast<unsigned long long>(seed),
              std::chrono::duration<double>(Clock::now() - start).count(), saved, out_dir.c_str());
  return saved == 0 ? 0 : 1;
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
  app.add_option("--corpus", corpus_dirs, "directory of *.toml seeds (repeatable; the scene loader's fuzzer)");
  bool runs = false;
  std::string tremor = "build/debug/tremor";
  std::string base_scene = "inputs/quick.toml";
  app.add_flag("--runs", runs, "fuzz whole runs of the --tremor executable instead of the scene loader");
  app.add_option("--tremor", tremor, "the tremor executable of --runs (a sanitizer build)");
  app.add_option("--scene", base_scene, "the base scene of --runs");
  app.add_option("--out", out_dir, "directory for the inputs that fail, are slow, crash or hang");
  app.add_option("--seed", seed, "seed of the mutation sequence (runs are reproducible)");
  app.add_option("--slow", slow, "save inputs that take longer than this [s]")->check(CLI::PositiveNumber);
  app.add_option("--hang", hang_seconds, "an input still running after this is a hang [s]")
      ->check(CLI::Range(1u, 3600u));
  CLI11_PARSE(app, argc, argv);
  if (runs) {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    return fuzz_runs(tremor, base_scene, seconds, out_dir, seed, std::max(60.0, static_cast<double>(hang_seconds)));
  }
  if (corpus_dirs.empty()) {
    std::fprintf(stderr, "fuzz_config: give --corpus DIR (or --runs)\n");
    return 2;
  }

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
