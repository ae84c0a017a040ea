// `tremor sweep`: the points of a campaign as child processes (posix_spawn + waitpid), the
// index, resume, sharding, progress and the --dry-run cost estimate (docs/sweep.md).
#include "src/sweep/sweep.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "src/files/atomic_write.hpp"
#include "src/files/directory_lock.hpp"
#include "src/sweep/progress.hpp"

extern char** environ;

namespace tremor::sweep {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// ---- small helpers ----------------------------------------------------------------------

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  return text.str();
}

// A temporary name no other process uses: files such as index.csv may be rewritten by
// several shards at once, on several hosts.
std::string unique_tmp(const fs::path& path) {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "host");
  return fmt::format("{}.tmp.{}.{}", path.string(), host, static_cast<long>(getpid()));
}

void write_text_atomically(const fs::path& path, const std::string& text, const char* what) {
  files::write_atomically(path.string(), unique_tmp(path), what, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot create '{}': {}", tmp, std::strerror(errno)));
    out << text;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", tmp));
  });
}

bool path_exists(const fs::path& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const long s = std::lround(seconds);
  return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
}

int usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(n) : 1;
}

std::string host_name() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "host");
  return host;
}

std::string self_executable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error(fmt::format("cannot find the tremor executable (/proc/self/exe): {}", ec.message()));
  return self.string();
}

std::string last_line(const fs::path& path) {
  std::istringstream in(read_file(path));
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

// ---- point directories ------------------------------------------------------------------

fs::path point_path(const std::string& campaign_dir, const CampaignPoint& p) { return fs::path(campaign_dir) / p.dir; }

PointStatus status_from_disk(DiskState state) {
  return state == DiskState::done     ? PointStatus::done
         : state == DiskState::failed ? PointStatus::failed
                                      : PointStatus::pending;
}

// A point directory that is not one of this campaign's points, or that holds another scene,
// is refused before anything runs: clearing or resuming it could destroy someone's data.
void check_point_dir(const CampaignPoint& p, const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    if (path_exists(dir))
      throw ConfigError(fmt::format("point {}: {} exists and is not a directory", p.index, dir.string()));
    return;
  }
  const fs::path scene = dir / point_files::scene;
  if (!path_exists(scene)) {
    if (fs::is_empty(dir, ec)) return;
    throw ConfigError(
        fmt::format("point {}: {} exists but was not made by tremor sweep (it has no {}): remove it "
                    "or use another --out",
                    p.index, dir.string(), point_files::scene));
  }
  const std::string expected = to_toml(p.config);
  const std::string found = read_file(scene);
  if (found == expected) return;
  std::istringstream a(found), b(expected);
  std::string la, lb;
  int line = 0;
  for (;;) {
    ++line;
    const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) break;
    if (la != lb || more_a != more_b) break;
  }
  throw ConfigError(
      fmt::format("point {}: {} holds another scene than the campaign's point {} (line {}: '{}' there, "
                  "'{}' now): the campaign or its base scene changed since it ran; use another --out, "
                  "or remove {}",
                  p.index, scene.string(), p.index, line, la, lb, dir.string()));
}

void clear_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create {}: {}", dir.string(), ec.message()));
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename() == files::kLockFile) continue;  // held by this sweep: never removed
    fs::remove_all(entry.path(), ec);
    if (ec) throw std::runtime_error(fmt::format("cannot remove {}: {}", entry.path().string(), ec.message()));
  }
}

void remove_marker(const fs::path& path) {
  std::error_code ec;
  fs::remove(path, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot remove {}: {}", path.string(), ec.message()));
}

// ---- index files ------------------------------------------------------------------------

std::string shard_index_name(const Shard& s) { return fmt::format("index.shard-{}-of-{}.csv", s.index, s.count); }

Index make_index(const Campaign& c, const std::vector<std::vector<std::string>>& values,
                 const std::vector<PointStatus>& status, const Shard* only) {
  Index index;
  index.keys = c.keys;
  for (const CampaignPoint& p : c.points) {
    if (only != nullptr && !in_shard(p.index, *only)) continue;
    index.rows.push_back({p.index, p.dir, status[p.index], values[p.index]});
  }
  return index;
}

std::vector<std::vector<std::string>> index_values(const Campaign& c) {
  std::vector<std::vector<std::string>> values;
  for (const CampaignPoint& p : c.points) values.push_back(resolved_values(p.config, c.keys));
  return values;
}

// Statuses of every point as the directory shows them; `live` (may be null) overrides the
// points of `live_shard`.
std::vector<PointStatus> merged_status(const Campaign& c, const std::string& dir, const std::vector<PointStatus>* live,
                                       const Shard& live_shard) {
  std::vector<PointStatus> status(c.points.size(), PointStatus::pending);
  std::vector<bool> running(c.points.size(), false);
  std::error_code ec;
  const std::regex shard_file(R"(index\.shard-[0-9]+-of-[0-9]+\.csv)");
  if (fs::is_directory(dir, ec)) {
    for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!std::regex_match(name, shard_file)) continue;
      try {
        for (const IndexRow& row : read_index_file(entry.path().string()).rows)
          if (row.point < running.size() && row.status == PointStatus::running) running[row.point] = true;
      } catch (const std::runtime_error& e) {
        std::fprintf(stderr, "tremor sweep: warning: ignoring %s\n", e.what());
      }
    }
  }
  for (const CampaignPoint& p : c.points) {
    if (live != nullptr && in_shard(p.index, live_shard)) {
      status[p.index] = (*live)[p.index];
      continue;
    }
    status[p.index] = status_from_disk(disk_state(point_path(dir, p).string()));
    if (status[p.index] == PointStatus::pending && running[p.index]) status[p.index] = PointStatus::running;
  }
  return status;
}

// ---- child processes --------------------------------------------------------------------

enum class Stage { run, resume, batch, analyze };
const char* stage_command(Stage s) {
  switch (s) {
    case Stage::analyze:
      return "tremor analyze";
    case Stage::resume:
      return "tremor run --resume";
    case Stage::batch:
      return "tremor batch";
    default:
      return "tremor run";
  }
}

std::string describe_exit(int wait_status) {
  if (WIFEXITED(wait_status)) return fmt::format("exited with status {}", WEXITSTATUS(wait_status));
  if (WIFSIGNALED(wait_status))
    return fmt::format("was killed by signal {} ({})", WTERMSIG(wait_status), strsignal(WTERMSIG(wait_status)));
  return fmt::format("ended with wait status {}", wait_status);
}

// The environment of a child: one OpenMP thread pool of `threads`, not bound (bound threads
// of several single-thread processes would all land on the first core).
std::vector<std::string> child_environment(int threads) {
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    const std::string entry(*e);
    if (entry.rfind("OMP_PROC_BIND=", 0) == 0 || entry.rfind("OMP_NUM_THREADS=", 0) == 0) continue;
    env.push_back(entry);
  }
  env.push_back("OMP_PROC_BIND=false");
  env.push_back(fmt::format("OMP_NUM_THREADS={}", threads));
  return env;
}

// Starts `args` (args[0] the executable) with stdin from /dev/null and stdout and stderr
// appended to `log`. Returns the pid; throws std::runtime_error if it cannot start.
// `locks`: locked descriptors (files::DirectoryLock) the child inherits, as fds 200, 201,
// ... named in TREMOR_LOCK_FDS, so that it owns those directories with this process.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log, std::vector<std::string> env,
            const std::vector<int>& locks = {}) {
  constexpr int kFirstInheritedFd = 200;
  std::string inherited;
  for (std::size_t k = 0; k < locks.size(); ++k) {
    if (locks[k] >= kFirstInheritedFd) throw std::logic_error("spawn: lock descriptor above the inherited range");
    inherited += fmt::format("{}{}", k == 0 ? "" : ",", kFirstInheritedFd + static_cast<int>(k));
  }
  if (!inherited.empty()) env.push_back(fmt::format("{}={}", files::kInheritedLocksVariable, inherited));
  {
    std::ofstream header(log, std::ios::app);
    std::string line = "$";
    for (const std::string& a : args) line += " " + a;
    header << line << "\n";
    if (!header) throw std::runtime_error(fmt::format("cannot write {}", log.string()));
  }
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const std::string log_path = log.string();
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  for (std::size_t k = 0; k < locks.size(); ++k)  // dup2 clears close-on-exec on the copy only
    posix_spawn_file_actions_adddup2(&actions, locks[k], kFirstInheritedFd + static_cast<int>(k));
  pid_t pid = 0;
  const int error = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) throw std::runtime_error(fmt::format("cannot start {}: {}", args[0], std::strerror(error)));
  return pid;
}

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int signal_number) { g_stop_signal = signal_number; }

// SIGINT, SIGTERM and SIGHUP stop the sweep cleanly while it runs: the children are
// terminated (they resume from their checkpoints later) and the index is written.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    for (std::size_t k = 0; k < kSignals.size(); ++k) sigaction(kSignals[k], &action, &old_[k]);
  }
  ~StopSignals() {
    for (std::size_t k = 0; k < kSignals.size(); ++k) sigaction(kSignals[k], &old_[k], nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  static constexpr std::array<int, 3> kSignals{SIGINT, SIGTERM, SIGHUP};
  std::array<struct sigaction, 3> old_{};
};

// --jobs, or by default usable cores / --threads; one for ensemble batches, which share
// one device.
int default_jobs(const SweepOptions& o) {
  if (o.jobs > 0) return o.jobs;
  if (o.batch > 1 && o.layout == "ensemble") return 1;
  return std::max(1, usable_cores() / std::max(1, o.threads));
}

// ---- the sweep --------------------------------------------------------------------------

struct Child {
  std::size_t point = 0;
  Stage stage = Stage::run;
  pid_t pid = 0;
  Clock::time_point point_start;
  std::vector<std::size_t> batch;  // Stage::batch: its points (`point` is the first)
  fs::path batch_log;
};

class Sweep {
 public:
  Sweep(const Campaign& c, const SweepOptions& o)
      : c_(c),
        o_(o),
        dir_(campaign_directory(c, o)),
        values_(index_values(c)),
        status_(c.points.size(), PointStatus::pending) {
    exe_ = o.executable.empty() ? self_executable() : o.executable;
    ensemble_ = o.batch > 1 && o.layout == "ensemble";
    jobs_ = default_jobs(o);
    env_ = child_environment(o.threads);
    progress_.shard = o.shard;
    progress_.host = host_name();
    progress_.pid = static_cast<long long>(getpid());
    progress_.started = unix_now();
    progress_.jobs = jobs_;
    progress_.threads = o.threads;
    // Until a point finishes, the rate this shard measured in an earlier sweep.
    try {
      const auto earlier = read_progress((fs::path(dir_) / progress_file_name(o.shard)).string());
      if (earlier && earlier->threads == o.threads) earlier_rate_ = earlier->rate;
    } catch (const std::runtime_error&) {}
  }

  SweepResult run() {
    std::error_code ec;
    fs::create_directories(dir_, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot create the campaign directory {}: {}", dir_, ec.message()));
    // One sweep per shard of a campaign directory: a second is refused at once (shards of
    // another split may run beside it; the point locks keep them off each other's points).
    const std::string shard_lock = fmt::format(".tremor-sweep-{}-of-{}.lock", o_.shard.index, o_.shard.count);
    const files::DirectoryLock lock(dir_, "tremor sweep", shard_lock.c_str());
    std::vector<std::size_t> todo;
    for (const CampaignPoint& p : c_.points) {
      if (!in_shard(p.index, o_.shard)) continue;
      check_point_dir(p, point_path(dir_, p));
    }
    if (!c_.file.empty()) write_text_atomically(fs::path(dir_) / "campaign.toml", read_file(c_.file), "campaign copy");
    for (const CampaignPoint& p : c_.points) {
      const DiskState state = disk_state(point_path(dir_, p).string());
      status_[p.index] = status_from_disk(state);
      if (!in_shard(p.index, o_.shard)) continue;
      if (state == DiskState::done) {
        result_.skipped_done.push_back(p.index);
      } else if (state == DiskState::failed && !o_.retry_failed) {
        result_.failed.push_back(p.index);
        report_earlier_failure(p);
      } else {
        status_[p.index] = PointStatus::pending;
        todo.push_back(p.index);
      }
    }
    for (std::size_t i : todo) remaining_cost_ += cost(i);
    start_ = last_print_ = Clock::now();
    write_index(true);
    bool changed = true;
    while (!todo.empty() || !children_.empty() || !analyze_queue_.empty()) {
      if (g_stop_signal != 0) {
        stop(todo);
        break;
      }
      while (static_cast<int>(children_.size()) < jobs_ && (!analyze_queue_.empty() || !todo.empty())) {
        if (!analyze_queue_.empty()) {
          start_analyze(analyze_queue_.front());
          analyze_queue_.erase(analyze_queue_.begin());
        } else if (o_.batch > 1) {
          start_batch(todo);
        } else {
          start_point(c_.points[todo.front()]);
          todo.erase(todo.begin());
        }
        changed = true;
      }
      changed = reap() || changed;
      print_progress(changed, false);
      if (std::chrono::duration<double>(Clock::now() - last_progress_).count() >= o_.progress_interval)
        write_progress_file("running");
      changed = false;
      if (!children_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    write_index(true);
    write_progress_file(result_.signal != 0 ? "stopped" : "finished");
    print_progress(true, true);
    for (auto* list : {&result_.started, &result_.resumed, &result_.failed, &result_.interrupted})
      std::sort(list->begin(), list->end());
    return result_;
  }

 private:
  double cost(std::size_t i) const { return std::max(point_cost(c_.points[i].config).particle_steps, 1.0); }

  // Readies the point's directory for its run: a point with a checkpoint loses its
  // markers and is resumed; any other starts from an emptied directory with its scene.toml
  // (`tremor run` would overwrite run.h5 but leave the files of an earlier attempt:
  // analysis.h5, final.h5, markers). Returns whether it is a resume; throws
  // std::runtime_error for file-system errors.
  bool prepare_point_directory(const CampaignPoint& p) {
    const fs::path dir = point_path(dir_, p);
    const bool resume = disk_state(dir.string()) == DiskState::resumable;
    if (resume) {
      remove_marker(dir / point_files::failed);
      remove_marker(dir / point_files::done);
    } else {
      clear_directory(dir);
      write_text_atomically(dir / point_files::scene, to_toml(p.config), "point scene");
    }
    return resume;
  }

  void start_point(const CampaignPoint& p) {
    Child child;
    child.point = p.index;
    child.point_start = Clock::now();
    try {
      if (!own_point(p)) return;
      const bool resume = prepare_point_directory(p);
      (resume ? result_.resumed : result_.started).push_back(p.index);
      child.stage = resume ? Stage::resume : Stage::run;
      child.pid = spawn_stage(p, child.stage);
    } catch (const std::runtime_error& e) {
      fail(p, child.stage, e.what());
      return;
    }
    set_status(p.index, PointStatus::running);
    children_.push_back(child);
  }

  // Up to --batch points from the front of `todo` that can share a batch (the ensemble
  // layout needs the same cell.L, damping and skin), started as one `tremor batch
  // --in-place` child, points with a checkpoint as its `--resume DIR`; they leave `todo`.
  void start_batch(std::vector<std::size_t>& todo) {
    const Config& lead = c_.points[todo.front()].config;
    std::vector<std::size_t> members;
    for (std::size_t k = 0; k < todo.size() && members.size() < static_cast<std::size_t>(o_.batch);) {
      const CampaignPoint& p = c_.points[todo[k]];
      const bool fits = members.empty() || !ensemble_ || ensemble_mismatch(lead, p.config).empty();
      if (fits) {
        members.push_back(todo[k]);
        todo.erase(todo.begin() + static_cast<std::ptrdiff_t>(k));
      } else {
        ++k;
      }
    }
    Child child;
    child.point = members.front();
    child.stage = Stage::batch;
    child.point_start = Clock::now();
    child.batch_log = fs::path(dir_) / "batches" / fmt::format("batch-{}.log", members.front());
    std::vector<std::string> args{exe_, "batch"};
    std::vector<std::size_t> started, resumed;
    for (const std::size_t i : members) {
      const CampaignPoint& p = c_.points[i];
      const fs::path dir = point_path(dir_, p);
      bool resume = disk_state(dir.string()) == DiskState::resumable;
      try {
        if (!own_point(p)) continue;
        resume = prepare_point_directory(p);
        std::ofstream log(dir / point_files::log, std::ios::app);
        log << fmt::format("{} in a batch of {} point{} (first point {}); its log: {}\n", resume ? "resumed" : "run",
                           members.size(), members.size() == 1 ? "" : "s", members.front(), child.batch_log.string());
      } catch (const std::runtime_error& e) {
        fail(p, resume ? Stage::resume : Stage::run, e.what());
        continue;
      }
      if (resume) {
        args.insert(args.end(), {"--resume", dir.string()});
        resumed.push_back(i);
      } else {
        args.push_back((dir / point_files::scene).string());
      }
      started.push_back(i);
    }
    if (started.empty()) return;
    args.insert(args.end(), {"--in-place", "--threads", fmt::format("{}", o_.threads), "--quiet", "--layout",
                             ensemble_ ? "ensemble" : "host"});
    if (!o_.kernels.empty()) args.insert(args.end(), {"--kernels", o_.kernels});
    child.point = started.front();
    child.batch = started;
    try {
      std::error_code ec;
      fs::create_directories(child.batch_log.parent_path(), ec);
      if (ec)
        throw std::runtime_error(
            fmt::format("cannot create {}: {}", child.batch_log.parent_path().string(), ec.message()));
      std::vector<int> held;
      for (const std::size_t i : started) held.push_back(point_locks_.at(i).fd());
      child.pid = spawn(args, child.batch_log, env_, held);
    } catch (const std::runtime_error& e) {
      for (const std::size_t i : started) fail(c_.points[i], Stage::batch, e.what());
      return;
    }
    for (const std::size_t i : started) {
      const bool resume = std::find(resumed.begin(), resumed.end(), i) != resumed.end();
      (resume ? result_.resumed : result_.started).push_back(i);
      set_status(i, PointStatus::running);
    }
    children_.push_back(child);
  }

  void start_analyze(std::size_t point) {
    const CampaignPoint& p = c_.points[point];
    Child child;
    child.point = point;
    child.stage = Stage::analyze;
    child.point_start = Clock::now();
    try {
      child.pid = spawn_stage(p, child.stage);
    } catch (const std::runtime_error& e) {
      fail(p, Stage::analyze, e.what());
      return;
    }
    children_.push_back(child);
  }

  // A batch child ended: its points that finished their runs (final.h5 written) go on to
  // `tremor analyze`; the others failed (their errors are in the batch's log).
  void reap_batch(const Child& child, int wait_status) {
    if (g_stop_signal != 0 && WIFSIGNALED(wait_status)) {
      for (const std::size_t i : child.batch) interrupted(i);
      return;
    }
    for (const std::size_t i : child.batch) {
      const CampaignPoint& p = c_.points[i];
      if (path_exists(point_path(dir_, p) / "final.h5")) {
        analyze_queue_.push_back(i);
      } else {
        fail(p, Stage::batch,
             fmt::format("tremor batch {}; this point's run did not finish (see the batch log {})",
                         describe_exit(wait_status), child.batch_log.string()));
      }
    }
  }

  pid_t spawn_stage(const CampaignPoint& p, Stage stage) {
    const fs::path dir = point_path(dir_, p);
    std::vector<std::string> args{exe_};
    const std::string threads = fmt::format("{}", o_.threads);
    if (stage == Stage::run) {
      args.insert(args.end(), {"run", c_.scene});
      for (const std::string& s : p.sets) args.insert(args.end(), {"--set", s});
      args.insert(args.end(), {"--out", dir.string(), "--threads", threads, "--quiet"});
      if (!o_.kernels.empty()) args.insert(args.end(), {"--kernels", o_.kernels});
    } else if (stage == Stage::resume) {
      args.insert(args.end(), {"run", "--resume", dir.string(), "--threads", threads, "--quiet"});
      if (!o_.kernels.empty()) args.insert(args.end(), {"--kernels", o_.kernels});
    } else {
      args.insert(args.end(), {"analyze", dir.string(), "--from-strain", fmt::format("{}", c_.analysis.from_strain),
                               "--blocks", fmt::format("{}", c_.analysis.blocks)});
    }
    std::vector<int> held;
    if (const auto it = point_locks_.find(p.index); it != point_locks_.end()) held.push_back(it->second.fd());
    return spawn(args, dir / point_files::log, env_, held);
  }

  // Locks the point's directory for this sweep (and its children) until the point is over;
  // false, with a note, when another process writes into it (the point is left to it).
  bool own_point(const CampaignPoint& p) {
    const fs::path dir = point_path(dir_, p);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot create {}: {}", dir.string(), ec.message()));
    try {
      point_locks_.insert_or_assign(p.index, files::DirectoryLock(dir, "tremor sweep"));
      return true;
    } catch (const ConfigError& e) {
      result_.busy.push_back(p.index);
      status_[p.index] = PointStatus::running;
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor sweep: point {} ({}) left alone: {}", p.index, p.dir, e.what()).c_str());
      return false;
    }
  }

  // Collects finished children and starts their next stage. Returns whether anything changed.
  bool reap() {
    bool changed = false;
    for (std::size_t k = 0; k < children_.size();) {
      int wait_status = 0;
      const pid_t r = waitpid(children_[k].pid, &wait_status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++k;
        continue;
      }
      Child child = children_[k];
      children_.erase(children_.begin() + static_cast<std::ptrdiff_t>(k));
      changed = true;
      if (child.stage == Stage::batch) {
        if (r < 0) {
          for (const std::size_t i : child.batch)
            fail(c_.points[i], child.stage, fmt::format("waitpid failed: {}", std::strerror(errno)));
        } else {
          reap_batch(child, wait_status);
        }
        continue;
      }
      const CampaignPoint& p = c_.points[child.point];
      if (r < 0) {
        fail(p, child.stage, fmt::format("waitpid failed: {}", std::strerror(errno)));
        continue;
      }
      if (g_stop_signal != 0 && WIFSIGNALED(wait_status)) {  // the terminal's Ctrl-C reached it too
        interrupted(child.point);
        continue;
      }
      if (!(WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 0)) {
        fail(p, child.stage, fmt::format("{} {}", stage_command(child.stage), describe_exit(wait_status)));
        continue;
      }
      const fs::path dir = point_path(dir_, p);
      if (child.stage != Stage::analyze) {
        try {
          child.stage = Stage::analyze;
          child.pid = spawn_stage(p, child.stage);
          children_.insert(children_.begin() + static_cast<std::ptrdiff_t>(k), child);
          ++k;
        } catch (const std::runtime_error& e) {
          fail(p, Stage::analyze, e.what());
        }
        continue;
      }
      if (!path_exists(dir / point_files::analysis)) {
        fail(p, child.stage, fmt::format("tremor analyze exited with status 0 but wrote no {}", point_files::analysis));
        continue;
      }
      try {
        write_text_atomically(dir / point_files::done, fmt::format("point = {}\n", p.index), "done marker");
      } catch (const std::runtime_error& e) {
        fail(p, child.stage, e.what());
        continue;
      }
      finished_cost_ += cost(p.index);
      finished_seconds_ += std::chrono::duration<double>(Clock::now() - child.point_start).count();
      remaining_cost_ -= cost(p.index);
      set_status(p.index, PointStatus::done);
    }
    return changed;
  }

  void fail(const CampaignPoint& p, Stage stage, const std::string& what) {
    const fs::path dir = point_path(dir_, p);
    const fs::path log = dir / point_files::log;
    const char* stage_name = stage == Stage::analyze  ? "analyze"
                             : stage == Stage::resume ? "resume"
                             : stage == Stage::batch  ? "batch"
                                                      : "run";
    std::string quoted = what;  // a TOML basic string: no double quotes or backslashes inside
    std::replace(quoted.begin(), quoted.end(), '"', '\'');
    std::replace(quoted.begin(), quoted.end(), '\\', '/');
    try {
      write_text_atomically(dir / point_files::failed,
                            fmt::format("stage = \"{}\"\nwhat = \"{}\"\n", stage_name, quoted), "failed marker");
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "tremor sweep: %s\n", e.what());
    }
    remaining_cost_ -= cost(p.index);
    result_.failed.push_back(p.index);
    set_status(p.index, PointStatus::failed);
    const std::string last = path_exists(log) ? last_line(log) : std::string();
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor sweep: point {} ({}) failed: {}{}; log: {}", p.index, p.dir, what,
                             last.empty() ? "" : fmt::format(" (last log line: {})", last), log.string())
                     .c_str());
  }

  void report_earlier_failure(const CampaignPoint& p) {
    const fs::path dir = point_path(dir_, p);
    std::istringstream marker(read_file(dir / point_files::failed));
    std::string line, what = "(no details)";
    while (std::getline(marker, line))
      if (line.rfind("what = ", 0) == 0) what = line.substr(7);
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor sweep: point {} ({}) failed in an earlier sweep: {}; log: {} (--retry-failed "
                             "runs it again)",
                             p.index, p.dir, what, (dir / point_files::log).string())
                     .c_str());
  }

  void interrupted(std::size_t point) {
    result_.interrupted.push_back(point);
    set_status(point, PointStatus::pending);
  }

  // Terminates the children; they resume from their checkpoints in a later sweep.
  void stop(const std::vector<std::size_t>& todo) {
    result_.signal = g_stop_signal;
    for (const Child& child : children_) kill(child.pid, SIGTERM);
    for (const Child& child : children_) {
      int wait_status = 0;
      while (waitpid(child.pid, &wait_status, 0) < 0 && errno == EINTR) {}
      if (child.stage == Stage::batch)
        for (const std::size_t i : child.batch) interrupted(i);
      else
        interrupted(child.point);
    }
    children_.clear();
    // Points whose run finished but whose analysis had not started: analysed next time.
    for (const std::size_t i : analyze_queue_) interrupted(i);
    analyze_queue_.clear();
    for (const std::size_t i : todo) result_.interrupted.push_back(i);
    std::fprintf(stderr, "tremor sweep: stopped by signal %d (%s); run the same command again to continue\n",
                 static_cast<int>(result_.signal), strsignal(result_.signal));
  }

  void set_status(std::size_t point, PointStatus status) {
    status_[point] = status;
    if (status != PointStatus::running) point_locks_.erase(point);  // over: the directory is free again
    write_index(false);
  }

  // Unsharded: index.csv after every change. Sharded: this shard's own file after every
  // change, and the merged index.csv at the start and the end.
  void write_index(bool merge) {
    const bool sharded = o_.shard.count > 1;
    if (sharded)
      write_index_file((fs::path(dir_) / shard_index_name(o_.shard)).string(),
                       unique_tmp(fs::path(dir_) / shard_index_name(o_.shard)),
                       make_index(c_, values_, status_, &o_.shard));
    if (!sharded || merge) {
      const std::vector<PointStatus> all = sharded ? merged_status(c_, dir_, &status_, o_.shard) : status_;
      const fs::path path = fs::path(dir_) / "index.csv";
      write_index_file(path.string(), unique_tmp(path), make_index(c_, values_, all, nullptr));
    }
    write_progress_file("running");
  }

  // progress.shard-I-of-N.toml for `tremor sweep --status` (src/sweep/progress.hpp); a failed
  // write costs only the status report its ETA, so it is reported and the sweep goes on.
  void write_progress_file(const char* state) {
    last_progress_ = Clock::now();
    progress_.updated = unix_now();
    progress_.rate = finished_seconds_ > 0 ? finished_cost_ / finished_seconds_ : earlier_rate_;
    progress_.state = state;
    try {
      write_progress(dir_, progress_);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "tremor sweep: warning: %s\n", e.what());
    }
  }

  void print_progress(bool changed, bool final) {
    if (o_.quiet) return;
    const auto now = Clock::now();
    const double since = std::chrono::duration<double>(now - last_print_).count();
    if (!final && !(changed && since >= 1.0) && since < o_.progress_interval) return;
    last_print_ = now;
    std::size_t counts[4] = {0, 0, 0, 0};
    for (const CampaignPoint& p : c_.points)
      if (in_shard(p.index, o_.shard)) ++counts[static_cast<int>(status_[p.index])];
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    // Throughput per job from the points finished in this sweep; before the first, the
    // documented per-core throughput.
    const bool measured = finished_seconds_ > 0;
    const double rate = measured ? finished_cost_ / finished_seconds_ : kParticleStepsPerCoreSecond * o_.threads;
    double work = std::max(remaining_cost_, 0.0);
    for (const Child& child : children_)
      work -= std::min(cost(child.point), rate * std::chrono::duration<double>(now - child.point_start).count());
    const std::size_t open = counts[0] + counts[1];
    const double parallel =
        static_cast<double>(std::min<std::size_t>(static_cast<std::size_t>(jobs_), std::max<std::size_t>(open, 1)));
    const std::string shard =
        o_.shard.count > 1 ? fmt::format(" shard {}/{}", o_.shard.index, o_.shard.count) : std::string();
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor sweep{}: {} done, {} running, {} failed, {} pending of {}; elapsed {}{}", shard,
                             counts[2], counts[1], counts[3], counts[0], counts[0] + counts[1] + counts[2] + counts[3],
                             format_duration(elapsed),
                             final ? std::string()
                                   : fmt::format(", ETA {}{}", format_duration(std::max(work, 0.0) / (rate * parallel)),
                                                 measured ? std::string()
                                                          : fmt::format(" (assuming {:.3g} particle-steps/s per core)",
                                                                        kParticleStepsPerCoreSecond)))
                     .c_str());
  }

  const Campaign& c_;
  const SweepOptions& o_;
  std::string dir_;
  std::string exe_;
  int jobs_ = 1;
  std::vector<std::string> env_;
  std::vector<std::vector<std::string>> values_;
  std::vector<PointStatus> status_;
  std::vector<Child> children_;
  std::vector<std::size_t> analyze_queue_;  // points whose batch run finished, to analyse
  bool ensemble_ = false;                   // --batch: the layout of the batches
  SweepResult result_;
  Clock::time_point start_, last_print_, last_progress_;
  ShardProgress progress_;
  double earlier_rate_ = 0;  // particle-steps/s per job of this shard's earlier sweep, 0 if none
  std::map<std::size_t, files::DirectoryLock> point_locks_;  // the points this sweep runs
  double finished_cost_ = 0, finished_seconds_ = 0, remaining_cost_ = 0;
};

std::string engineering(double x) { return fmt::format("{:.3g}", x); }

}  // namespace

Shard parse_shard(const std::string& text) {
  const std::regex pattern(R"(\s*([0-9]+)\s*/\s*([0-9]+)\s*)");
  std::smatch m;
  Shard s;
  if (std::regex_match(text, m, pattern)) {
    try {
      s.index = static_cast<std::size_t>(std::stoull(m[1].str()));
      s.count = static_cast<std::size_t>(std::stoull(m[2].str()));
      if (s.count >= 1 && s.index < s.count) return s;
    } catch (const std::exception&) {}
  }
  throw ConfigError(fmt::format("--shard {}: expected i/n with 0 <= i < n (e.g. --shard 0/4)", text));
}

DiskState disk_state(const std::string& point_dir) {
  const fs::path dir(point_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || fs::is_empty(dir, ec)) return DiskState::absent;
  if (path_exists(dir / point_files::done) && path_exists(dir / point_files::analysis)) return DiskState::done;
  if (path_exists(dir / point_files::failed)) return DiskState::failed;
  if (path_exists(dir / point_files::checkpoint)) return DiskState::resumable;
  return DiskState::started;
}

std::string campaign_directory(const Campaign& campaign, const SweepOptions& options) {
  if (options.out_dir.empty()) return campaign.output;
  return fs::absolute(fs::path(options.out_dir)).lexically_normal().string();
}

Index merged_index(const Campaign& campaign, const std::string& campaign_dir) {
  return make_index(campaign, index_values(campaign), merged_status(campaign, campaign_dir, nullptr, Shard{}), nullptr);
}

int SweepResult::exit_status() const {
  if (signal != 0) return 128 + signal;
  if (!busy.empty()) return 1;  // not all of the shard's points were run or are done
  return failed.empty() ? 0 : 1;
}

namespace {
void check_batch_options(const Campaign& campaign, const SweepOptions& options) {
  if (options.batch < 0) throw ConfigError("--batch must be >= 1");
  if (options.layout != "host" && options.layout != "ensemble")
    throw ConfigError(fmt::format("--layout {}: must be host or ensemble", options.layout));
  if (options.batch <= 1 || options.layout != "ensemble") return;
  // What no batch could hold (a point that differs in L, damping or skin from others just
  // goes into another batch): neighbor.sort_every > 0.
  for (const CampaignPoint& p : campaign.points)
    if (const std::string why = ensemble_mismatch(p.config, p.config); !why.empty())
      throw ConfigError(
          fmt::format("--batch with the ensemble layout: point {} ({}): {}; set "
                      "\"neighbor.sort_every\" = 0 in the campaign's [set]",
                      p.index, p.dir, why));
}

}  // namespace

SweepResult run_sweep(const Campaign& campaign, const SweepOptions& options) {
  check_batch_options(campaign, options);
  StopSignals signals;
  return Sweep(campaign, options).run();
}

std::string dry_run_report(const Campaign& c, const SweepOptions& o) {
  const int jobs = default_jobs(o);
  std::size_t width = 3;
  for (const CampaignPoint& p : c.points) width = std::max(width, p.dir.size());
  std::string out = fmt::format("campaign {}: {} points, base scene {}, into {}\n", c.name, c.points.size(), c.scene,
                                campaign_directory(c, o));
  if (!c.common.empty()) {
    out += "common settings:";
    for (const Setting& s : c.common) out += " " + s.text();
    out += "\n";
  }
  if (o.shard.count > 1)
    out += fmt::format("shard {}/{}: the points with index % {} == {}\n", o.shard.index, o.shard.count, o.shard.count,
                       o.shard.index);
  out += fmt::format("{:>6}  {:<{}}  {:>7}  {:>11}  {:>14}  {:>8}\n", "point", "dir", width, "grains", "shear steps",
                     "particle-steps", "CPU h");
  double total = 0;
  std::size_t count = 0;
  for (const CampaignPoint& p : c.points) {
    if (!in_shard(p.index, o.shard)) continue;
    const PointCost cost = point_cost(p.config);
    total += cost.particle_steps;
    ++count;
    out += fmt::format("{:>6}  {:<{}}  {:>7}  {:>11}  {:>14}  {:>8}\n", p.index, p.dir, width, cost.grains,
                       cost.shear_steps, engineering(cost.particle_steps),
                       engineering(cost.particle_steps / kParticleStepsPerCoreSecond / 3600));
  }
  for (const CampaignPoint& p : c.points)
    if (in_shard(p.index, o.shard))
      for (const std::string& w : config_warnings(p.config)) out += fmt::format("warning: point {}: {}\n", p.index, w);
  const double cpu_hours = total / kParticleStepsPerCoreSecond / 3600;
  out += fmt::format(
      "total: {} points, {} particle-steps = {} CPU hours at {} particle-steps/s per core; about {} h of wall time "
      "with {} jobs of {} thread{}\n",
      count, engineering(total), engineering(cpu_hours), engineering(kParticleStepsPerCoreSecond),
      engineering(
          cpu_hours /
          static_cast<double>(std::min<std::size_t>(static_cast<std::size_t>(jobs), std::max<std::size_t>(count, 1))) /
          o.threads),
      jobs, o.threads, o.threads == 1 ? "" : "s");
  out +=
      "(shear phase only: grains = free + both walls' grains, steps from time.strain as in `tremor check`; the "
      "preparation, which is not included, adds a few percent, see docs/sweep.md)\n";
  return out;
}

int sweep_command(const SweepOptions& options) {
  if (options.threads < 1) throw ConfigError("--threads must be >= 1");
  const Campaign campaign = load_campaign(options.campaign_file);
  if (options.dry_run) {
    std::fputs(dry_run_report(campaign, options).c_str(), stdout);
    std::fflush(stdout);
    return 0;
  }
  const std::string dir = campaign_directory(campaign, options);
  if (options.status) {
    const Index index = merged_index(campaign, dir);
    std::error_code ec;
    if (fs::is_directory(dir, ec)) {
      const fs::path path = fs::path(dir) / "index.csv";
      write_index_file(path.string(), unique_tmp(path), index);
    }
    std::fputs(status_report(campaign, dir, index).c_str(), stdout);
    std::fflush(stdout);
    return 0;
  }
  const SweepResult result = run_sweep(campaign, options);
  if (!options.quiet || !result.failed.empty())
    std::fprintf(
        stderr, "%s\n",
        fmt::format(
            "tremor sweep: {} started, {} resumed, {} already done, {} failed{}; index: {}", result.started.size(),
            result.resumed.size(), result.skipped_done.size(), result.failed.size(),
            result.interrupted.empty() ? std::string() : fmt::format(", {} interrupted", result.interrupted.size()),
            (fs::path(dir) / "index.csv").string())
            .c_str());
  return result.exit_status();
}

}  // namespace tremor::sweep
