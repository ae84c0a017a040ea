#pragma once
// Campaign files of `tremor sweep` (docs/sweep.md): a base scene, overrides common to every
// point, and groups of points, each the cartesian product of a grid of axes and an explicit
// list. Parsing expands the campaign into its points and validates every point's scene with
// tremor::parse_config, so a bad point fails before anything runs.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/config/config.hpp"

namespace tremor::sweep {

// One scene override in --set spelling ("drive.gamma"), its value in TOML syntax ("10.0").
struct Setting {
  std::string key;
  std::string value;
  bool operator==(const Setting& o) const { return key == o.key && value == o.value; }
  std::string text() const { return key + "=" + value; }  // as given to `tremor run --set`
};

struct CampaignPoint {
  std::size_t index = 0;          // position in the expansion, from 0
  std::string group;              // label of its group (may be empty)
  std::vector<Setting> own;       // what sets it apart: group set, then grid axes, then list entry
  std::vector<std::string> sets;  // every --set of its run: the campaign's [set], then `own`
  std::string dir;                // run directory, relative to the campaign directory
  Config config;                  // the resolved, validated scene
};

struct AnalysisSettings {
  double from_strain = 1.0;  // analysis.from_strain: `tremor analyze --from-strain`
  std::size_t blocks = 10;   // analysis.blocks: `tremor analyze --blocks`
};

struct Campaign {
  std::string file;               // the campaign file as given ("" when parsed from text)
  std::string name;               // name (default: the file's stem)
  std::string scene;              // the base scene, as an absolute path
  std::string output;             // default campaign directory (absolute): `output`, else name
  std::vector<Setting> common;    // [set]
  AnalysisSettings analysis;      // [analysis]
  std::vector<std::string> keys;  // the keys of `own` over all points, first seen first
  std::vector<CampaignPoint> points;
};

// Reads and expands a campaign file. Throws ConfigError naming the file and the key, or the
// point and its key; duplicate points (same resolved scene) are an error.
Campaign load_campaign(const std::string& path);
// The same from text; `base_dir` is the directory relative paths (scene, output) start from.
Campaign parse_campaign(const std::string& text, const std::string& source_name, const std::string& base_dir);

// Run directory name of a point: "p0007_gamma10_amp0.05", the index zero-padded to at least 4
// digits (more when the campaign has more than 10000 points), then short names of its own
// keys with their values; only "p0007" when that would be longer than 100 characters.
std::string point_dir_name(std::size_t index, std::size_t point_count, const std::vector<Setting>& own);

// The values of scene keys (--set spelling) in the resolved configuration, in TOML syntax:
// what the point actually runs with. Throws ConfigError for an unknown key.
std::vector<std::string> resolved_values(const Config& config, const std::vector<std::string>& keys);

// Cost of one point, without running it: free grains plus both walls' grains, times the
// shear steps that tremor::resolve derives from time.strain (or time.steps). The preparation
// (compression until settled) is not included: its length is known only once it has run.
struct PointCost {
  std::int64_t grains = 0;  // free + wall grains
  std::int64_t shear_steps = 0;
  double particle_steps = 0;
};
PointCost point_cost(const Config& config);

// Throughput assumed for cost estimates: particle-steps per second per core, a round figure
// below the 1-thread rate of the small campaign cells (docs/sweep.md, "Cost estimate"), so
// that an estimate errs on the long side.
constexpr double kParticleStepsPerCoreSecond = 2e7;

}  // namespace tremor::sweep
