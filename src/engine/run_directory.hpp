#pragma once
// A run's output directory: its files, its owner (a lock held for the whole run), the rules
// for a directory that already holds a run (refused, or replaced with --overwrite) and the
// checks before a run starts (writable, room for the outputs).
#include <filesystem>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/files/directory_lock.hpp"

namespace tremor {

// DIR/checkpoint.h5.
std::filesystem::path checkpoint_path(const std::filesystem::path& dir);

// DIR owned by this process for `owner` ("tremor run"): created if missing, then locked;
// another process writing into DIR is refused at once (ConfigError naming its pid).
files::DirectoryLock lock_run_directory(const std::filesystem::path& dir, const std::string& owner);

// Creates DIR, refuses one that holds an earlier run unless `overwrite`, and checks before
// the run starts that DIR is writable and has room. Returns the earlier run's files that
// --overwrite replaces; nothing is removed here (the caller moves them aside once every
// check of the new run has passed: OverwrittenRun).
std::vector<std::string> prepare_output_directory(const Config& config, const std::filesystem::path& dir,
                                                  bool overwrite);

// `--overwrite`: the earlier run's files, moved into DIR/.tremor-overwritten once every check
// of the new run has passed, and deleted once the new run has written its first checkpoint
// (or finished without any). A new run that fails before that leaves them there, and says so.
class OverwrittenRun {
 public:
  static constexpr const char* kAside = ".tremor-overwritten";

  OverwrittenRun() = default;
  // Moves `names` (prepare_output_directory's) of DIR aside. Throws std::runtime_error.
  OverwrittenRun(const std::filesystem::path& dir, const std::vector<std::string>& names, bool quiet);
  OverwrittenRun(OverwrittenRun&&) = default;
  OverwrittenRun& operator=(OverwrittenRun&&) = default;
  ~OverwrittenRun();  // a note on stderr (unless quiet) while the earlier run is still aside
  // The new run has a checkpoint (or has finished): the earlier one is no longer needed.
  void discard();

 private:
  std::filesystem::path aside_;
  bool quiet_ = false;
  bool active_ = false;
};

}  // namespace tremor
