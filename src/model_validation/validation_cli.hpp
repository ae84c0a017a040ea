#pragma once
// The options of `tremor validate-model` (docs/model.md, "Validation against DEM runs") for
// the command line in src/cli/main.cpp. Header-only: only the executable links CLI11.
#include <CLI/CLI.hpp>

#include "src/model_validation/validation.hpp"

namespace tremor::model {

inline CLI::App* add_validate_model_subcommand(CLI::App& app, ValidationCommand& options) {
  CLI::App* sub = app.add_subcommand(
      "validate-model",
      "The closure (`tremor model`) against the DEM runs of a campaign: for each point, the prediction from its own "
      "Gamma, A~, p~, v and gap next to the measured mu_wall, Theta(z) and u_x(z); by default the points "
      "`tremor collapse --hold-out` kept out of the calibration");
  sub->add_option("campaign_dir", options.campaign_dir, "Campaign directory (index.csv and the points' analysis.h5)")
      ->required()
      ->type_name("CAMPAIGN_DIR");
  sub->add_option("--calibration", options.calibration, "Closure calibration (default CAMPAIGN_DIR/closure.toml)")
      ->type_name("closure.toml");
  sub->add_option("--points", options.points,
                  "Points to check (index.csv point numbers or directories, comma-separated); default: the "
                  "calibration's held-out points, else every point")
      ->delimiter(',')
      ->type_name("POINT,...");
  sub->add_option("--top-bc", options.top_boundary, "Sheared-wall condition of the closure, as `tremor model`")
      ->type_name("flux|equilibrium")
      ->capture_default_str()
      ->check(CLI::IsMember({"flux", "equilibrium"}));
  sub->add_option("--extrapolate", options.extrapolate, "Decades of I beyond rheology.I_range F may be used in")
      ->type_name("DECADES")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));
  sub->add_option("--grid-points", options.grid_points, "Nodes of the closure's grid")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(3, 100000));
  sub->add_flag("--json", options.json, "Print one JSON object instead of the table");
  sub->add_option("--out", options.out, "Also write the comparison as HDF5 (validation.h5)")->type_name("FILE.h5");
  sub->add_flag("--plot", options.plot,
                "Draw CAMPAIGN_DIR/validation.png with scripts/plot_validation.py (writes CAMPAIGN_DIR/validation.h5 "
                "unless --out is given)");
  return sub;
}

}  // namespace tremor::model
