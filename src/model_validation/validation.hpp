#pragma once
// `tremor validate-model` (docs/model.md, "Validation against DEM runs"): the closure's
// prediction for each finished point of a campaign, from the point's own (Gamma, A~, p~, v,
// H), next to what the DEM measured there: mu_wall, Theta(z) and u_x(z) over the bulk
// layers. By default the points are those `tremor collapse --hold-out` kept out of the
// calibration (closure.toml [provenance] held_out), so the check is out of sample. Host
// code only.
#include <cstddef>
#include <string>
#include <vector>

#include "src/analysis/statistics.hpp"
#include "src/model/calibration.hpp"

namespace tremor::model {

using analysis::Estimate;

struct ValidationCommand {
  std::string campaign_dir;
  std::string calibration;            // --calibration (default CAMPAIGN_DIR/closure.toml)
  std::vector<std::string> points;    // --points; empty: the calibration's held-out points, else all
  std::string top_boundary = "flux";  // --top-bc, as `tremor model`
  double extrapolate = 0;             // --extrapolate, as `tremor model`
  std::size_t grid_points = 201;      // --grid-points: nodes of the closure's grid
  bool json = false;                  // --json
  std::string out;                    // --out: validation.h5
  bool plot = false;                  // --plot: CAMPAIGN_DIR/validation.png
};

// What [provenance] of a closure.toml says (written by `tremor collapse`); fields absent
// from older files stay empty / NaN.
struct CalibrationProvenance {
  std::string campaign;
  double friction = analysis::nan;
  bool has_held_out = false;
  std::vector<std::string> held_out;  // point directories
};
CalibrationProvenance read_provenance(const std::string& calibration_path);

struct PointValidation {
  std::string point, dir;
  bool held_out = false;  // kept out of the calibration (out of sample)
  double gamma = 0, amplitude = 0, pressure = 0, wall_speed = 0, friction = analysis::nan;
  Estimate gap;  // H of the DEM run, the closure's height
  bool vibrated = false;
  bool ok = false;      // the closure found a solution
  std::string message;  // why not (solver failure, I_wall outside F's range)
  Estimate mu_wall_dem;
  double mu_wall_model = analysis::nan;
  double mu_wall_relative_error = analysis::nan;  // model / DEM - 1
  double mu_wall_sigmas = analysis::nan;          // (model - DEM) / DEM error
  // Bulk layers of the DEM run: centres z [d] above the vibrating wall's mean surface.
  std::vector<double> z, theta_dem, theta_dem_error, u_dem, u_dem_error;
  std::vector<double> theta_model, u_model;    // the closure at the same z (linear interpolation)
  double theta_rms_log_error = analysis::nan;  // sqrt(mean ln^2(Theta_model/Theta_DEM))
  double theta_max_log_error = analysis::nan;  // max |ln(Theta_model/Theta_DEM)|
  double velocity_rms_error = analysis::nan;   // sqrt(mean ((u_model - u_DEM)/v)^2)
  // The closure's own grid, for the figures.
  std::vector<double> model_z, model_theta, model_velocity;

  // Diagnostics: each half of the closure alone, fed with the DEM's measurement of the other
  // half's field, so that an error can be traced to the friction law or to the temperature
  // equation (docs/model.md, "Which term fails").
  // Rheology alone: Theta(z) as the DEM measured it in every layer inside the gap (ln Theta
  // interpolated linearly between layer centres, constant beyond the outermost ones),
  // I(z) = F^(-1)(mu_wall Theta^alpha), mu_wall from the wall speed (less the walls' slip, with
  // a slip law, from the DEM's Theta at the walls).
  bool rheology_ok = false;
  std::string rheology_message;
  double rheology_mu_wall = analysis::nan;
  double rheology_mu_wall_relative_error = analysis::nan;
  double rheology_velocity_rms_error = analysis::nan;
  std::vector<double> rheology_u;  // at the bulk layers
  // Temperature equation alone: its source c I^a from the DEM's I(z) (linear between layer
  // centres), with the calibration's wall conditions.
  bool temperature_ok = false;
  std::string temperature_message;
  double temperature_theta_rms_log_error = analysis::nan;
  std::vector<double> temperature_theta;  // at the bulk layers

  // The DEM's flow against the closure's assumptions (docs/model.md, "Why the closure can
  // fail"): where the shear localises, and where the bulk sits relative to the homogeneous
  // no-vibration state Theta = c I^a of the calibration.
  bool flow_ok = false;
  double bottom_slip = analysis::nan;   // u_x of the layer next to the vibrating wall / v
  double top_slip = analysis::nan;      // 1 - u_x of the layer next to the sheared wall / v
  double z_half_speed = analysis::nan;  // z [d] where u_x first reaches v/2 (linear between layer centres)
  // Over the upper half of the bulk layers (z >= their median), geometric means:
  double bulk_I_ratio = analysis::nan;            // I / I_wall
  double bulk_theta_over_source = analysis::nan;  // Theta / (c I^a)
  double bulk_I = analysis::nan;                  // I
  // The friction of the homogeneous state at that I, F(I) (c I^a)^(-alpha), and its slope
  // in ln I, d ln F/d ln I - a alpha: near zero the bulk equation is degenerate (mu hardly
  // depends on I along Theta = c I^a, so small errors in F or c move I by decades).
  double homogeneous_mu = analysis::nan;
  double degeneracy_slope = analysis::nan;
};

struct ValidationReport {
  std::string campaign_dir, calibration;
  CalibrationProvenance provenance;
  std::string selection;  // how the points were chosen
  std::vector<PointValidation> points;
  std::vector<std::string> notes;  // points skipped and why
  // Over the points with ok (NaN when none): mean |mu_wall relative error|, the RMS of the
  // per-point theta_rms_log_error and velocity_rms_error.
  double mean_abs_mu_wall_error = analysis::nan;
  double rms_theta_log_error = analysis::nan;
  double rms_velocity_error = analysis::nan;
  // The same over the diagnostics (NaN when none was solved).
  double rheology_mean_abs_mu_wall_error = analysis::nan;
  double rheology_rms_velocity_error = analysis::nan;
  double temperature_rms_theta_log_error = analysis::nan;
  std::size_t solved = 0, failed = 0;
  // The homogeneous state's friction F(I) (c I^a)^(-alpha) over the calibrated range of I
  // (its lowest and highest value, 200 points in ln I): a DEM mu_wall below the lowest
  // admits no homogeneous bulk, and no sheared-wall condition Theta(H) = c I(H)^a.
  double homogeneous_mu_min = analysis::nan, homogeneous_mu_max = analysis::nan;
};

// Reads the calibration and the campaign, predicts every chosen point, compares. Throws
// ConfigError for a bad calibration or an unknown --points entry, std::runtime_error for
// an unreadable campaign. Points whose closure fails are reported (ok = false), not thrown.
ValidationReport validate_model(const ValidationCommand& command);

std::string format_validation_table(const ValidationReport& report);
std::string format_validation_json(const ValidationReport& report);
void write_validation_file(const ValidationReport& report, const std::string& path);

// `tremor validate-model`: validate, print, write --out, draw --plot. Returns the exit
// status (0; 1 when no point could be solved or the plot script failed).
int validate_model_command(const ValidationCommand& command);

}  // namespace tremor::model
