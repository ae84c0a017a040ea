#pragma once
// `tremor sweep CAMPAIGN.toml` (docs/sweep.md): runs a campaign's points as child processes of
// the tremor executable (`tremor run`, then `tremor analyze`), --jobs at a time, each in its
// own directory under the campaign directory; resumable (done points are skipped, points
// with a checkpoint continue from it) and shardable (--shard i/n) with no coordination but
// the file system.
#include <cstddef>
#include <string>
#include <vector>

#include "src/sweep/campaign.hpp"
#include "src/sweep/index.hpp"

namespace tremor::sweep {

// --shard i/n: this process runs the points with index % n == i.
struct Shard {
  std::size_t index = 0;
  std::size_t count = 1;
};
// Parses "i/n" (0 <= i < n); throws ConfigError.
Shard parse_shard(const std::string& text);
inline bool in_shard(std::size_t point, const Shard& shard) { return point % shard.count == shard.index; }

struct SweepOptions {
  std::string campaign_file;
  std::string out_dir;            // --out; empty: the campaign's own directory
  int jobs = 0;                   // --jobs: concurrent points; 0 = usable cores / threads
  int threads = 1;                // --threads of each point's `tremor run`
  Shard shard;                    // --shard
  bool dry_run = false;           // --dry-run: print points and cost, run nothing
  bool status = false;            // --status: merge and print the index, run nothing
  bool retry_failed = false;      // --retry-failed: run failed points again
  bool quiet = false;             // --quiet: no progress lines (failures are still reported)
  int batch = 0;                  // --batch K: new points run K at a time in `tremor batch` children
  std::string layout = "host";    // their --layout: "host" or "ensemble" (the CLI resolves "auto")
  std::string kernels;            // --kernels of every child ("host", "portable"); empty: their default
  std::string executable;         // tremor binary for the children; empty: this process's own
  double progress_interval = 10;  // [s] between progress lines when nothing changes
};

// Files of a point directory.
namespace point_files {
constexpr const char* scene = "scene.toml";  // the resolved scene, written first
constexpr const char* log = "log.txt";       // the children's stdout and stderr
constexpr const char* checkpoint = "checkpoint.h5";
constexpr const char* analysis = "analysis.h5";
constexpr const char* done = "done";      // marker, written last
constexpr const char* failed = "failed";  // marker: stage and exit status
}  // namespace point_files

// A point's state from its directory alone.
enum class DiskState {
  absent,     // no directory (or an empty one)
  started,    // a directory, neither done nor resumable: restarted from scratch
  resumable,  // checkpoint.h5 and no done marker: `tremor run --resume`
  failed,     // failed marker (and not done)
  done,       // done marker and analysis.h5
};
DiskState disk_state(const std::string& point_dir);

// The campaign directory: --out if given, else the campaign's `output`.
std::string campaign_directory(const Campaign& campaign, const SweepOptions& options);

// The index of the whole campaign as the campaign directory shows it: done and failed from
// the points' markers, running from the shards' index.shard-I-of-N.csv files, else pending.
Index merged_index(const Campaign& campaign, const std::string& campaign_dir);

// What one sweep did with the points of its shard (point indices, ascending).
struct SweepResult {
  std::vector<std::size_t> started;       // run from scratch
  std::vector<std::size_t> resumed;       // continued with `tremor run --resume`
  std::vector<std::size_t> skipped_done;  // done before this sweep
  std::vector<std::size_t> failed;        // failed in this sweep, or earlier without --retry-failed
  std::vector<std::size_t> interrupted;   // stopped by a signal to the sweep
  std::vector<std::size_t> busy;          // left alone: another process writes into their directories
  int signal = 0;                         // that signal (0: none)
  int exit_status() const;                // 0 all done, 1 some failed or busy, 128 + signal if interrupted
};

// Runs (or resumes) the shard's points. Throws ConfigError for a campaign directory that
// does not fit the campaign (a point directory holding another scene), std::runtime_error
// for file-system errors.
SweepResult run_sweep(const Campaign& campaign, const SweepOptions& options);

// The --dry-run report: every point of the shard with its cost, and the total.
std::string dry_run_report(const Campaign& campaign, const SweepOptions& options);

// `tremor sweep`: returns the exit status; throws ConfigError for a bad campaign.
int sweep_command(const SweepOptions& options);

}  // namespace tremor::sweep
