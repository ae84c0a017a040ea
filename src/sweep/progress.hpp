#pragma once
// What `tremor sweep --status` knows about the shards of a campaign (docs/sweep.md, "Status
// of a sharded campaign"): each running sweep keeps CAMPAIGN_DIR/progress.shard-I-of-N.toml
// up to date (host, pid, when it started and last wrote, its jobs and threads, the throughput
// measured on the points it finished, whether it is running, stopped or finished); the status
// report adds what the point directories show (markers, the checkpoints' shear steps) to give
// the remaining cost and an ETA per shard and for the campaign.
#include <optional>
#include <string>

#include "src/sweep/campaign.hpp"
#include "src/sweep/index.hpp"
#include "src/sweep/sweep.hpp"

namespace tremor::sweep {

struct ShardProgress {
  Shard shard;
  std::string host;
  long long pid = 0;
  double started = 0;  // [s] since the Unix epoch
  double updated = 0;  // [s] since the Unix epoch: when the file was written
  int jobs = 1;
  int threads = 1;
  double rate = 0;    // particle-steps/s per job, measured on the points finished (in an earlier
                      // sweep of the shard, with the same threads, until one finishes); 0: none
  std::string state;  // "running", "stopped" (by a signal) or "finished"
};

std::string progress_file_name(const Shard& shard);  // "progress.shard-I-of-N.toml"
// Writes it atomically (a temporary unique to host and process, then a rename). Throws
// std::runtime_error naming the file.
void write_progress(const std::string& campaign_dir, const ShardProgress& progress);
// Reads one; nullopt if it does not exist. Throws std::runtime_error naming the file and
// the key for a malformed one.
std::optional<ShardProgress> read_progress(const std::string& path);

// Seconds since the Unix epoch, now.
double unix_now();

// The --status report: counts, remaining cost and ETA of every shard of the shard count
// the campaign directory was last run with (from its progress and shard index files), and
// the campaign's; the points that failed, with their logs. `index` is merged_index().
std::string status_report(const Campaign& campaign, const std::string& campaign_dir, const Index& index);

}  // namespace tremor::sweep
