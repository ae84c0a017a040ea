#pragma once
// Reading a campaign for `tremor collapse` (docs/collapse.md): CAMPAIGN_DIR/index.csv (or
// every subdirectory holding analysis.h5), each point's analysis.h5 (docs/analysis.md) and
// the friction and restitution from the resolved scene in its run.h5 /parameters/toml.
// Host code only.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "src/analysis/statistics.hpp"

namespace tremor::collapse {

using analysis::Estimate;
using analysis::nan;

// One finished point of the campaign: its parameters and the wall fit of its analysis.
struct RunInfo {
  std::string point;          // the index.csv `point` (the directory name without an index)
  std::string dir;            // relative to the campaign directory
  std::string analysis_path;  // the analysis.h5 read
  // /global of analysis.h5 (simulation units d = rho = kn/d = 1)
  double pressure = nan, density = nan, L = nan;
  double amplitude = 0, frequency = 0, wall_speed = 0, gamma = 0;
  Estimate mu_wall;
  Estimate gap;  // H over the window (NaN in files without it)
  // From run.h5 /parameters/toml (or the index.csv columns when run.h5 is absent).
  double friction = nan;     // contact.friction, mu_g
  double restitution = nan;  // contact.restitution, e_n
  bool vibrated = false;     // A > 0, f > 0 and Gamma > 0
  // /fits/exponential of analysis.h5: Theta(z) = Theta0 exp(-z/z0) over the bulk layers.
  bool exponential_ok = false;
  std::string exponential_message;
  Estimate theta0, z0, T0;    // T0 = Theta0 p / rho
  double T0_reference = nan;  // (A 2 pi f)^2
  // The layer next to the vibrating wall (the first occupied layer inside the gap): its
  // centre and measured Theta, to set beside Theta0, which the fit extrapolates to z = 0.
  double wall_layer_z = nan;
  Estimate theta_wall_layer;
  // Every layer of analysis.h5's profiles, the walls' layers included (the records keep only
  // the bulk and the paper's layers): for the closure's diagnostics and the wall layers.
  struct Layers {
    std::vector<double> z, count, theta, theta_error, I, I_error, u_x, u_x_error;
    std::vector<int> bulk;
  } layers;
};

// One layer of one run: the paper's layers (z = 2, 4, 6 d) and every bulk layer.
struct Record {
  std::size_t run = 0;    // index into Campaign::runs
  std::size_t layer = 0;  // layer index in that run's profiles
  double z = nan;         // layer centre above the bottom wall [d]
  bool paper = false;     // one of the paper's three layers
  bool bulk = false;      // a bulk layer (inside the gap, not next to a wall)
  Estimate mu, I, theta, a_c, a_n, a_t;
  Estimate u_x;            // mean x velocity (NaN if the file has no u_x profile)
  double mu_fabric = nan;  // (2/5)(a_c + a_n + 3/2 a_t)
};

struct Campaign {
  std::string dir;
  std::string source;  // "index.csv" or "subdirectories"
  std::vector<RunInfo> runs;
  std::vector<Record> records;
  std::vector<std::string> notes;  // points skipped and why
};

// Reads every finished point. A point without analysis.h5 is skipped with a note; a
// damaged analysis.h5, a missing dataset, or a point whose friction cannot be found is
// an error (std::runtime_error naming the file). Throws if no point can be read.
Campaign read_campaign(const std::string& campaign_dir);

// The campaign without the points named in `points` (index.csv `point` values or
// directory names): their runs and records are removed, and `held_out` receives their
// directory names. Throws ConfigError naming a point that is not in the campaign.
Campaign without_points(const Campaign& campaign, const std::vector<std::string>& points,
                        std::vector<std::string>& held_out);

// Reads one point (exposed for the tests). `index_values` are the index.csv columns of
// the point (key, TOML value), used when run.h5 is absent.
RunInfo read_point(const std::string& campaign_dir, const std::string& point, const std::string& dir,
                   const std::vector<std::pair<std::string, std::string>>& index_values, std::vector<Record>& records,
                   std::size_t run_index);

}  // namespace tremor::collapse
