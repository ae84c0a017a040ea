#include "src/engine/run_directory.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

namespace tremor {

namespace {

// The files a run writes into its directory (and `tremor analyze` / `--plot` add), and the
// earlier run that an unfinished --overwrite set aside.
constexpr const char* kRunOutputs[] = {
    "run.h5",    "run.xdmf",    "run.log",      "packing.h5",          "final.h5", "checkpoint.h5", "checkpoint.h5.tmp",
    "blowup.h5", "analysis.h5", "profiles.png", OverwrittenRun::kAside};

// Bytes a run will write, roughly: thermo rows, samples, snapshots, and two checkpoints and
// packings (a checkpoint is written next to the old one, then renamed).
double estimated_output_bytes(const Config& config) {
  const DerivedConfig& d = config.derived;
  const double grains = static_cast<double>(total_grains(config));
  const double steps = static_cast<double>(d.shear_steps);
  const double thermo_rows = steps / static_cast<double>(config.output.thermo_every) + 1e4;
  const double layers = d.gap_estimate / config.sample.layer_thickness + 16;
  const double samples = steps / static_cast<double>(config.sample.every);
  const double snapshots =
      config.output.snapshot_every > 0 ? steps / static_cast<double>(config.output.snapshot_every) : 0;
  const double per_grain_state = 20 * 8, per_grain_contacts = 6 * 5 * 8;
  return thermo_rows * 24 * 8 + samples * (layers + 1) * 65 * 8 + snapshots * grains * 14 * 8 +
         4 * grains * (per_grain_state + per_grain_contacts);
}

}  // namespace

std::filesystem::path checkpoint_path(const std::filesystem::path& dir) { return dir / "checkpoint.h5"; }

files::DirectoryLock lock_run_directory(const std::filesystem::path& dir, const std::string& owner) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw ConfigError(fmt::format("--out {}: exists and is not a directory", dir.string()));
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));
  return files::DirectoryLock(dir, owner);
}

std::vector<std::string> prepare_output_directory(const Config& config, const std::filesystem::path& dir,
                                                  bool overwrite) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw ConfigError(fmt::format("--out {}: exists and is not a directory", dir.string()));
  std::vector<std::string> found;
  for (const char* name : kRunOutputs)
    if (fs::exists(dir / name, ec)) found.push_back(name);
  if (!found.empty() && !overwrite) {
    std::string list = found.front();
    for (std::size_t k = 1; k < found.size(); ++k) list += ", " + found[k];
    throw ConfigError(
        fmt::format("--out {} already holds a run ({}); pass --overwrite to replace it, or `tremor run "
                    "--resume {}` to continue it",
                    dir.string(), list, dir.string()));
  }
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));
  const fs::path probe = dir / ".tremor-write-probe";
  {
    std::FILE* f = std::fopen(probe.c_str(), "wb");
    const bool ok = f != nullptr && std::fputc('t', f) != EOF && std::fflush(f) == 0;
    const int error = errno;
    if (f != nullptr) std::fclose(f);
    fs::remove(probe, ec);
    if (!ok)
      throw std::runtime_error(
          fmt::format("cannot write into the output directory {}: {}", dir.string(), std::strerror(error)));
  }
  const fs::space_info space = fs::space(dir, ec);
  const double need = estimated_output_bytes(config);
  if (!ec && static_cast<double>(space.available) < need)
    throw std::runtime_error(
        fmt::format("the output directory {} has {:.3g} MB free; the run will write about {:.3g} MB "
                    "(thermo rows, samples, snapshots, checkpoints){}",
                    dir.string(), static_cast<double>(space.available) / 1e6, need / 1e6,
                    found.empty() ? ""
                                  : "; --overwrite keeps the earlier run until the new "
                                    "one's first checkpoint: remove it first to make room"));
  return found;
}

OverwrittenRun::OverwrittenRun(const std::filesystem::path& dir, const std::vector<std::string>& names, bool quiet)
    : aside_(dir / kAside), quiet_(quiet) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // Files already aside are the last complete earlier run: the outputs now in DIR are then
  // those of an overwrite that failed before its first checkpoint, which are dropped.
  const bool kept = fs::exists(aside_, ec);
  if (!kept) fs::create_directories(aside_, ec);
  if (ec) throw std::runtime_error(fmt::format("--overwrite: cannot create {}: {}", aside_.string(), ec.message()));
  for (const std::string& name : names) {
    if (name == kAside) continue;
    if (kept)
      fs::remove(dir / name, ec);
    else
      fs::rename(dir / name, aside_ / name, ec);
    if (ec)
      throw std::runtime_error(
          fmt::format("--overwrite: cannot move {} aside: {}", (dir / name).string(), ec.message()));
  }
  active_ = true;
}

OverwrittenRun::~OverwrittenRun() {
  if (active_ && !quiet_)
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor: note: the earlier run's files are kept in {} (move them back to restore it)",
                             aside_.string())
                     .c_str());
}

void OverwrittenRun::discard() {
  if (!active_) return;
  std::error_code ec;
  std::filesystem::remove_all(aside_, ec);
  active_ = false;
}

}  // namespace tremor
