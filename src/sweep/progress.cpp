// The shards' progress files and the `tremor sweep --status` report (docs/sweep.md).
#include "src/sweep/progress.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <toml++/toml.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "src/files/atomic_write.hpp"
#include "src/h5/reader.hpp"

namespace tremor::sweep {
namespace {

namespace fs = std::filesystem;

std::string host_name() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) return "host";
  return host;
}

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const long long s = std::llround(seconds);
  return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
}

std::string short_number(double x) { return fmt::format("{:.3g}", x); }

// The fraction of a point's shear steps its checkpoint has done (0 without one, or when it
// cannot be read: the status is an estimate, not a check of the files).
double checkpoint_fraction(const fs::path& point_dir) {
  const fs::path path = point_dir / point_files::checkpoint;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return 0;
  try {
    h5::disable_hdf5_error_printing();
    h5::H5Reader r;
    r.file_name = path.string();
    h5::open_hdf5_file(r, r.file_name);
    const std::optional<double> done = r.numeric_attribute("/", "shear_steps_done");
    const std::optional<double> total = r.numeric_attribute("/", "shear_steps_total");
    if (!done || !total || !(*total > 0)) return 0;
    return std::clamp(*done / *total, 0.0, 1.0);
  } catch (const std::exception&) {
    return 0;
  }
}

// Whether process `pid` runs on this host (signal 0 probes it; EPERM: it exists).
bool alive_here(const ShardProgress& p) {
  if (p.host != host_name() || p.pid <= 0) return false;
  return kill(static_cast<pid_t>(p.pid), 0) == 0 || errno == EPERM;
}

struct ShardFiles {
  std::map<std::size_t, std::optional<ShardProgress>> progress;  // by shard index
  fs::file_time_type newest = fs::file_time_type::min();         // of the newest file
};

}  // namespace

std::string progress_file_name(const Shard& shard) {
  return fmt::format("progress.shard-{}-of-{}.toml", shard.index, shard.count);
}

double unix_now() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

void write_progress(const std::string& campaign_dir, const ShardProgress& p) {
  const fs::path path = fs::path(campaign_dir) / progress_file_name(p.shard);
  const std::string tmp = fmt::format("{}.tmp.{}.{}", path.string(), host_name(), static_cast<long>(getpid()));
  const std::string text = fmt::format(
      "# tremor sweep --shard {}/{}: written while it runs, read by tremor sweep --status\n"
      "shard = {}\nshards = {}\nhost = \"{}\"\npid = {}\nstarted = {:.3f}\nupdated = {:.3f}\njobs = {}\n"
      "threads = {}\nrate = {}          # particle-steps/s per job on the points finished (0: none yet)\n"
      "state = \"{}\"\n",
      p.shard.index, p.shard.count, p.shard.index, p.shard.count, p.host, p.pid, p.started, p.updated, p.jobs,
      p.threads, toml_double(p.rate), p.state);
  files::write_atomically(path.string(), tmp, "shard progress", [&](const std::string& t) {
    std::ofstream out(t, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot create '{}': {}", t, std::strerror(errno)));
    out << text;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", t));
  });
}

std::optional<ShardProgress> read_progress(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  toml::table t;
  try {
    t = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(fmt::format("{}: not valid TOML: {}", path, e.description()));
  }
  const auto number = [&](const char* key) {
    const std::optional<double> v = t[key].value<double>();
    if (!v || !std::isfinite(*v)) throw std::runtime_error(fmt::format("{}: {} is missing or not a number", path, key));
    return *v;
  };
  const auto text = [&](const char* key) {
    const std::optional<std::string> v = t[key].value<std::string>();
    if (!v) throw std::runtime_error(fmt::format("{}: {} is missing or not a string", path, key));
    return *v;
  };
  ShardProgress p;
  p.shard.index = static_cast<std::size_t>(number("shard"));
  p.shard.count = static_cast<std::size_t>(number("shards"));
  p.host = text("host");
  p.pid = static_cast<long long>(number("pid"));
  p.started = number("started");
  p.updated = number("updated");
  p.jobs = std::max(1, static_cast<int>(number("jobs")));
  p.threads = std::max(1, static_cast<int>(number("threads")));
  p.rate = std::max(0.0, number("rate"));
  p.state = text("state");
  if (p.shard.count < 1 || p.shard.index >= p.shard.count)
    throw std::runtime_error(fmt::format("{}: shard {} of {} is not a shard", path, p.shard.index, p.shard.count));
  return p;
}

std::string status_report(const Campaign& c, const std::string& dir, const Index& index) {
  // The shard count: that of the newest progress or shard index file (a campaign directory
  // may hold the files of an earlier split); 1 when there are none.
  std::map<std::size_t, ShardFiles> by_count;
  std::vector<std::string> notes;
  const std::regex file_pattern(R"((progress|index)\.shard-([0-9]+)-of-([0-9]+)\.(toml|csv))");
  std::error_code ec;
  if (fs::is_directory(dir, ec)) {
    for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      std::smatch m;
      if (!std::regex_match(name, m, file_pattern)) continue;
      const std::size_t i = std::stoul(m[2].str()), n = std::stoul(m[3].str());
      if (n < 1 || i >= n) continue;
      ShardFiles& files = by_count[n];
      const fs::file_time_type mtime = fs::last_write_time(entry.path(), ec);
      if (!ec) files.newest = std::max(files.newest, mtime);
      if (m[1].str() != "progress") {
        files.progress.emplace(i, std::nullopt);
        continue;
      }
      try {
        files.progress[i] = read_progress(entry.path().string());
      } catch (const std::runtime_error& e) {
        notes.push_back(fmt::format("ignoring {}", e.what()));
        files.progress.emplace(i, std::nullopt);
      }
    }
  }
  std::size_t shards = by_count.empty() ? 1 : by_count.begin()->first;
  for (const auto& [n, files] : by_count)
    if (files.newest > by_count[shards].newest) shards = n;
  for (const auto& [n, files] : by_count)
    if (n != shards)
      notes.push_back(fmt::format("files of an earlier split into {} shard{} are ignored", n, n == 1 ? "" : "s"));
  const std::map<std::size_t, std::optional<ShardProgress>> none;
  const auto& progress = by_count.count(shards) ? by_count[shards].progress : none;

  std::size_t counts[4] = {0, 0, 0, 0};
  for (const IndexRow& row : index.rows) ++counts[static_cast<int>(row.status)];
  std::string out = fmt::format("campaign {} in {}: {} points: {} done, {} running, {} failed, {} pending\n", c.name,
                                dir, index.rows.size(), counts[2], counts[1], counts[3], counts[0]);
  const double now = unix_now();
  double total_remaining = 0, campaign_eta = 0;
  std::string table =
      fmt::format("{:>7}  {:>6}  {:>5}  {:>7}  {:>6}  {:>7}  {:>14}  {:>22}  {:>4}  {:>9}  {}\n", "shard", "points",
                  "done", "running", "failed", "pending", "remaining", "particle-steps/s/job", "jobs", "ETA", "state");
  for (std::size_t i = 0; i < shards; ++i) {
    const Shard shard{i, shards};
    std::size_t n = 0, k[4] = {0, 0, 0, 0};
    double remaining = 0;
    for (const IndexRow& row : index.rows) {
      if (!in_shard(row.point, shard)) continue;
      ++n;
      ++k[static_cast<int>(row.status)];
      if (row.status == PointStatus::done || row.status == PointStatus::failed) continue;
      const CampaignPoint& p = c.points.at(row.point);
      remaining += point_cost(p.config).particle_steps * (1 - checkpoint_fraction(fs::path(dir) / p.dir));
    }
    const auto found = progress.find(i);
    const std::optional<ShardProgress> p = found == progress.end() ? std::nullopt : found->second;
    const bool measured = p && p->rate > 0;
    const int jobs = p ? p->jobs : 1;
    const double rate = measured ? p->rate : kParticleStepsPerCoreSecond * (p ? p->threads : 1);
    const std::size_t open = k[0] + k[1];
    const double parallel = static_cast<double>(std::max<std::size_t>(1, std::min<std::size_t>(open, jobs)));
    const double eta = open == 0 ? 0 : remaining / (rate * parallel);
    std::string state;
    if (!p) {
      state = open == 0 ? "no progress file" : "not started (or by a Tremor without progress files)";
    } else if (p->state == "running" && p->host == host_name() && !alive_here(*p)) {
      state = fmt::format("ended without a last word (pid {} on {} is gone; killed?)", p->pid, p->host);
    } else if (p->state == "running") {
      state = fmt::format("running on {}, pid {}, updated {} ago", p->host, p->pid, duration_text(now - p->updated));
    } else {
      state = fmt::format("{} {} ago on {}", p->state, duration_text(now - p->updated), p->host);
    }
    total_remaining += remaining;
    campaign_eta = std::max(campaign_eta, eta);
    table += fmt::format("{:>7}  {:>6}  {:>5}  {:>7}  {:>6}  {:>7}  {:>14}  {:>22}  {:>4}  {:>9}  {}\n",
                         fmt::format("{}/{}", i, shards), n, k[2], k[1], k[3], k[0], short_number(remaining),
                         short_number(rate) + (measured ? " measured" : " assumed"), jobs,
                         open == 0 ? std::string("done") : duration_text(eta), state);
  }
  out += fmt::format(
      "remaining: {} particle-steps = {} CPU hours at {} particle-steps/s per core; ETA {} (the slowest "
      "shard, each at its jobs and measured rate)\n",
      short_number(total_remaining), short_number(total_remaining / kParticleStepsPerCoreSecond / 3600),
      short_number(kParticleStepsPerCoreSecond), duration_text(campaign_eta));
  out += table;
  for (const IndexRow& row : index.rows)
    if (row.status == PointStatus::failed)
      out += fmt::format("failed: point {}: {}\n", row.point, (fs::path(dir) / row.dir / point_files::log).string());
  for (const std::string& note : notes) out += "note: " + note + "\n";
  return out;
}

}  // namespace tremor::sweep
