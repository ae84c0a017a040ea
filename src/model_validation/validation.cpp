// `tremor validate-model`: the closure against DEM runs it was not calibrated on (docs/model.md).
#include "src/model_validation/validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "src/analysis/json_object.hpp"
#include "src/analysis/report.hpp"
#include "src/collapse/campaign.hpp"
#include "src/config/config.hpp"
#include "src/files/atomic_write.hpp"
#include "src/h5/writer.hpp"
#include "src/model/closure_solver.hpp"
#include "src/model/model_command.hpp"
#include "tremor/version.hpp"

namespace tremor::model {

namespace {

namespace fs = std::filesystem;
using analysis::nan;

// Linear interpolation of (x, y) at t, x increasing; clamped to the ends.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double t) {
  if (x.empty()) return nan;
  if (t <= x.front()) return y.front();
  if (t >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), t);
  const std::size_t j = static_cast<std::size_t>(it - x.begin());
  const double w = (t - x[j - 1]) / (x[j] - x[j - 1]);
  return (1 - w) * y[j - 1] + w * y[j];
}

// The layers of a run inside the gap [0, H] where `field` is positive and finite (the
// layers the walls' grains occupy lie outside it).
struct GapSamples {
  std::vector<double> z, ln_value;
};
GapSamples gap_samples(const collapse::RunInfo& run, const std::vector<double>& field) {
  GapSamples s;
  const collapse::RunInfo::Layers& l = run.layers;
  for (std::size_t k = 0; k < l.z.size() && k < field.size(); ++k) {
    const bool occupied = !std::isfinite(l.count[k]) || l.count[k] > 0;
    if (l.z[k] < -1e-9 || l.z[k] > run.gap.value + 1e-9 || !occupied) continue;
    if (!(std::isfinite(field[k]) && field[k] > 0)) continue;
    s.z.push_back(l.z[k]);
    s.ln_value.push_back(std::log(field[k]));
  }
  return s;
}

// Rheology alone: the DEM's Theta(z) through the friction law (docs/model.md, "Which term fails").
void diagnose_rheology(const ClosureLaw& law, const collapse::RunInfo& run, std::size_t points, PointValidation& v) {
  const GapSamples theta = gap_samples(run, run.layers.theta);
  if (theta.z.size() < 2) {
    v.rheology_message = "fewer than 2 layers with Theta > 0 inside the gap";
    return;
  }
  const double H = v.gap.value, sqrt_p = std::sqrt(v.pressure), alpha = law.friction.alpha();
  const double I_wall = v.wall_speed / (H * sqrt_p);
  std::vector<double> z(points), ln_theta(points);
  double lo = -1e300, hi = 1e300;
  for (std::size_t j = 0; j < points; ++j) {
    z[j] = H * static_cast<double>(j) / static_cast<double>(points - 1);
    ln_theta[j] = interpolate(theta.z, theta.ln_value, z[j]);
    lo = std::max(lo, law.friction.ln_F_min() - alpha * ln_theta[j]);
    hi = std::min(hi, law.friction.ln_F_max() - alpha * ln_theta[j]);
  }
  auto inertial_numbers = [&](double y) {
    std::vector<double> I(points);
    for (std::size_t j = 0; j < points; ++j)
      I[j] = std::exp(law.friction.inverse_ln_I(y + alpha * ln_theta[j]).value());
    return I;
  };
  // With a slip law the walls' slip takes its share of the speed, from the DEM's Theta at each wall.
  auto slip = [&](double y) {
    if (!law.slip) return 0.0;
    auto one = [&](const std::array<double, 3>& g, double ln_theta_wall) {
      return std::exp(g[0] + g[1] * y + g[2] * ln_theta_wall);
    };
    return one(law.slip->bottom, ln_theta.front()) + one(law.slip->top, ln_theta.back());
  };
  auto mean_I = [&](double y) { return (cumulative_trapezoid(z, inertial_numbers(y)).back() + slip(y)) / H; };
  if (!(lo <= hi) || !(mean_I(lo) <= I_wall && mean_I(hi) >= I_wall)) {
    v.rheology_message = fmt::format(
        "the DEM's Theta(z) with I_wall = {:.4g} needs I outside the range of F, I in "
        "[{:.4g}, {:.4g}]",
        I_wall, law.friction.I_min(), law.friction.I_max());
    return;
  }
  for (int i = 0; i < 200 && hi - lo > 1e-14 * (1 + std::abs(lo)); ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mean_I(mid) < I_wall)
      lo = mid;
    else
      hi = mid;
  }
  const double y = 0.5 * (lo + hi);
  std::vector<double> rate = inertial_numbers(y);
  for (double& r : rate) r *= sqrt_p;
  std::vector<double> u = cumulative_trapezoid(z, rate);
  if (law.slip) {
    const double bottom =
        std::exp(law.slip->bottom[0] + law.slip->bottom[1] * y + law.slip->bottom[2] * ln_theta.front());
    for (double& value : u) value += bottom * sqrt_p;
  }
  v.rheology_ok = true;
  v.rheology_mu_wall = std::exp(y);
  v.rheology_mu_wall_relative_error = v.rheology_mu_wall / v.mu_wall_dem.value - 1.0;
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < v.z.size(); ++k) {
    v.rheology_u.push_back(interpolate(z, u, v.z[k]));
    if (!std::isfinite(v.u_dem[k])) continue;
    const double du = (v.rheology_u.back() - v.u_dem[k]) / v.wall_speed;
    sum += du * du;
    ++n;
  }
  if (n > 0) v.rheology_velocity_rms_error = std::sqrt(sum / static_cast<double>(n));
}

// Temperature equation alone: the DEM's I(z) as its source, the calibration's walls.
void diagnose_temperature(const ClosureCalibration& calibration, const ClosureLaw& law,
                          const ValidationCommand& command, const collapse::RunInfo& run, PointValidation& v) {
  const GapSamples shear = gap_samples(run, run.layers.I);
  if (shear.z.size() < 2) {
    v.temperature_message = "fewer than 2 layers with I > 0 inside the gap";
    return;
  }
  ClosureProblem problem;
  problem.height = v.gap.value;
  problem.points = command.grid_points;
  problem.top = parse_top_boundary(command.top_boundary);
  problem.wall_theta = v.vibrated ? wall_temperature(calibration, v.gamma, v.amplitude, v.pressure) : std::nullopt;
  problem.prescribed_I = [&](double z) { return std::exp(interpolate(shear.z, shear.ln_value, z)); };
  SteadySolution s;
  try {
    s = solve_steady(law, problem);
  } catch (const std::exception& e) {  // ClosureError, or invalid_argument for an ill-posed problem
    v.temperature_message = e.what();
    return;
  }
  v.temperature_ok = true;
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < v.z.size(); ++k) {
    v.temperature_theta.push_back(interpolate(s.z, s.theta, v.z[k]));
    if (!(v.theta_dem[k] > 0 && v.temperature_theta.back() > 0)) continue;
    const double l = std::log(v.temperature_theta.back() / v.theta_dem[k]);
    sum += l * l;
    ++n;
  }
  if (n > 0) v.temperature_theta_rms_log_error = std::sqrt(sum / static_cast<double>(n));
}

// Where the DEM's shear localises and where its bulk sits relative to the calibration's
// homogeneous state (PointValidation, "flow").
void diagnose_flow(const ClosureLaw& law, const collapse::RunInfo& run, PointValidation& v) {
  const collapse::RunInfo::Layers& l = run.layers;
  std::vector<std::size_t> inside;
  for (std::size_t k = 0; k < l.z.size(); ++k) {
    const bool occupied = !std::isfinite(l.count[k]) || l.count[k] > 0;
    if (l.z[k] >= -1e-9 && l.z[k] <= v.gap.value + 1e-9 && occupied && std::isfinite(l.u_x[k])) inside.push_back(k);
  }
  std::vector<double> z_bulk;
  for (std::size_t k = 0; k < l.z.size(); ++k)
    if (l.bulk[k] && l.I[k] > 0 && l.theta[k] > 0) z_bulk.push_back(l.z[k]);
  if (inside.size() < 2 || z_bulk.empty()) return;
  const double v_top = v.wall_speed;
  v.bottom_slip = l.u_x[inside.front()] / v_top;
  v.top_slip = 1.0 - l.u_x[inside.back()] / v_top;
  v.z_half_speed = l.z[inside.front()];
  for (std::size_t j = 0; j < inside.size(); ++j) {
    const std::size_t k = inside[j];
    if (l.u_x[k] / v_top < 0.5) continue;
    if (j > 0) {
      const std::size_t p = inside[j - 1];
      const double w = (0.5 - l.u_x[p] / v_top) / ((l.u_x[k] - l.u_x[p]) / v_top);
      v.z_half_speed = l.z[p] + w * (l.z[k] - l.z[p]);
    }
    break;
  }
  std::sort(z_bulk.begin(), z_bulk.end());
  const double z_median = z_bulk[(z_bulk.size() - 1) / 2];
  const double c = law.source_prefactor, a = law.source_exponent, alpha = law.friction.alpha();
  const double sqrt_p = std::sqrt(v.pressure), I_wall = v.wall_speed / (v.gap.value * sqrt_p);
  double ln_I = 0, ln_ratio = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < l.z.size(); ++k) {
    if (!l.bulk[k] || !(l.I[k] > 0) || !(l.theta[k] > 0) || l.z[k] < z_median - 1e-9) continue;
    ln_I += std::log(l.I[k]);
    ln_ratio += std::log(l.theta[k] / (c * std::pow(l.I[k], a)));
    ++n;
  }
  ln_I /= static_cast<double>(n);
  v.flow_ok = true;
  v.bulk_I = std::exp(ln_I);
  v.bulk_I_ratio = v.bulk_I / I_wall;
  v.bulk_theta_over_source = std::exp(ln_ratio / static_cast<double>(n));
  v.homogeneous_mu = std::exp(law.friction.ln_F(ln_I) - alpha * (std::log(c) + a * ln_I));
  v.degeneracy_slope = law.friction.slope(ln_I) - a * alpha;
}

bool same_friction(double a, double b) { return std::abs(a - b) <= 1e-12 * std::max(1.0, std::abs(b)); }

// The closure for one point and the comparison with its bulk layers.
void predict_point(const ClosureCalibration& calibration, const ValidationCommand& command,
                   const std::vector<collapse::Record>& records, std::size_t run_index, PointValidation& v) {
  for (const collapse::Record& rec : records) {
    if (rec.run != run_index || !rec.bulk) continue;
    v.z.push_back(rec.z);
    v.theta_dem.push_back(rec.theta.value);
    v.theta_dem_error.push_back(rec.theta.error);
    v.u_dem.push_back(rec.u_x.value);
    v.u_dem_error.push_back(rec.u_x.error);
  }
  if (!(v.gap.value > 0) || !(v.wall_speed > 0) || !(v.pressure > 0)) {
    v.message = fmt::format("the run's gap ({}), wall speed ({}) or pressure ({}) is not positive: nothing to predict",
                            v.gap.value, v.wall_speed, v.pressure);
    return;
  }
  ModelCommand m;
  m.calibration = command.calibration;
  m.gamma = v.vibrated ? v.gamma : 0.0;
  m.amplitude = v.vibrated ? v.amplitude : 0.0;
  m.pressure = v.pressure;
  m.wall_speed = v.wall_speed;
  m.height = v.gap.value;
  m.points = command.grid_points;
  m.top_boundary = command.top_boundary;
  m.extrapolate = command.extrapolate;
  ModelPrediction p;
  try {
    p = predict(calibration, m);
  } catch (const ConfigError& e) {  // I_wall outside F's range: a property of this point, not bad input
    v.message = e.what();
    return;
  } catch (const ClosureError& e) {
    v.message = e.what();
    return;
  } catch (const std::invalid_argument& e) {
    v.message = e.what();
    return;
  }
  v.ok = true;
  v.model_z = p.state.z;
  v.model_theta = p.state.theta;
  v.model_velocity = p.velocity;
  v.mu_wall_model = p.state.mu_wall;
  v.mu_wall_relative_error = v.mu_wall_model / v.mu_wall_dem.value - 1.0;
  v.mu_wall_sigmas = (v.mu_wall_model - v.mu_wall_dem.value) / v.mu_wall_dem.error;
  double sum_log2 = 0, max_log = 0, sum_u2 = 0;
  std::size_t n_theta = 0, n_u = 0;
  for (std::size_t k = 0; k < v.z.size(); ++k) {
    v.theta_model.push_back(interpolate(p.state.z, p.state.theta, v.z[k]));
    v.u_model.push_back(interpolate(p.state.z, p.velocity, v.z[k]));
    if (v.theta_dem[k] > 0 && v.theta_model[k] > 0) {
      const double l = std::log(v.theta_model[k] / v.theta_dem[k]);
      sum_log2 += l * l;
      max_log = std::max(max_log, std::abs(l));
      ++n_theta;
    }
    if (std::isfinite(v.u_dem[k])) {
      const double du = (v.u_model[k] - v.u_dem[k]) / v.wall_speed;
      sum_u2 += du * du;
      ++n_u;
    }
  }
  if (n_theta > 0) {
    v.theta_rms_log_error = std::sqrt(sum_log2 / static_cast<double>(n_theta));
    v.theta_max_log_error = max_log;
  }
  if (n_u > 0) v.velocity_rms_error = std::sqrt(sum_u2 / static_cast<double>(n_u));
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

CalibrationProvenance read_provenance(const std::string& calibration_path) {
  CalibrationProvenance p;
  toml::table root;
#if TOML_EXCEPTIONS
  try {
    root = toml::parse_file(calibration_path);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}: {}", calibration_path, e.description()));
  }
#else
  toml::parse_result result = toml::parse_file(calibration_path);
  if (!result) throw ConfigError(fmt::format("{}: {}", calibration_path, result.error().description()));
  root = std::move(result).table();
#endif
  const toml::table* prov = root["provenance"].as_table();
  if (prov == nullptr) return p;
  if (const auto campaign = (*prov)["campaign"].value<std::string>()) p.campaign = *campaign;
  if (const auto friction = (*prov)["friction"].value<double>()) p.friction = *friction;
  if (const toml::node* node = prov->get("held_out")) {
    const toml::array* list = node->as_array();
    if (list == nullptr)
      throw ConfigError(fmt::format("{}: provenance.held_out must be an array of point directories", calibration_path));
    p.has_held_out = true;
    for (const toml::node& item : *list) {
      const auto dir = item.value<std::string>();
      if (!dir)
        throw ConfigError(
            fmt::format("{}: provenance.held_out must hold strings (point directories)", calibration_path));
      p.held_out.push_back(*dir);
    }
  }
  return p;
}

ValidationReport validate_model(const ValidationCommand& command) {
  ValidationReport report;
  report.campaign_dir = command.campaign_dir;
  report.calibration =
      command.calibration.empty() ? (fs::path(command.campaign_dir) / "closure.toml").string() : command.calibration;
  const ClosureCalibration calibration = read_calibration(report.calibration);
  report.provenance = read_provenance(report.calibration);
  const collapse::Campaign campaign = collapse::read_campaign(command.campaign_dir);
  report.notes = campaign.notes;
  const std::vector<std::string>& held = report.provenance.held_out;
  auto is_held_out = [&](const collapse::RunInfo& run) {
    return std::find(held.begin(), held.end(), run.dir) != held.end();
  };
  auto named = [](const std::vector<std::string>& names, const collapse::RunInfo& run) {
    return std::find_if(names.begin(), names.end(),
                        [&](const std::string& n) { return n == run.point || n == run.dir; }) != names.end();
  };
  for (const std::string& name : command.points)
    if (std::none_of(campaign.runs.begin(), campaign.runs.end(),
                     [&](const collapse::RunInfo& run) { return name == run.point || name == run.dir; }))
      throw ConfigError(fmt::format("--points {}: no finished point of {} has this point number or directory", name,
                                    command.campaign_dir));
  const bool use_held_out = command.points.empty() && !held.empty();
  if (!command.points.empty())
    report.selection = "the points named by --points";
  else if (use_held_out)
    report.selection = "the points held out of the calibration (closure.toml provenance.held_out)";
  else {
    report.selection = "every finished point (the calibration held none out: these are in-sample checks)";
    report.notes.push_back(
        "the calibration holds no point out (calibrate with `tremor collapse --hold-out ...` for an out-of-sample "
        "check): every point below was used to calibrate the model");
  }
  for (std::size_t i = 0; i < campaign.runs.size(); ++i) {
    const collapse::RunInfo& run = campaign.runs[i];
    if (!command.points.empty() && !named(command.points, run)) continue;
    if (use_held_out && !is_held_out(run)) continue;
    if (std::isfinite(report.provenance.friction) && !same_friction(run.friction, report.provenance.friction)) {
      report.notes.push_back(fmt::format("point {} ({}): mu_g = {}, the calibration is for mu_g = {}: skipped",
                                         run.point, run.dir, run.friction, report.provenance.friction));
      continue;
    }
    PointValidation v;
    v.point = run.point;
    v.dir = run.dir;
    v.held_out = is_held_out(run);
    v.gamma = run.gamma;
    v.amplitude = run.amplitude;
    v.pressure = run.pressure;
    v.wall_speed = run.wall_speed;
    v.friction = run.friction;
    v.gap = run.gap;
    v.vibrated = run.vibrated;
    v.mu_wall_dem = run.mu_wall;
    predict_point(calibration, command, campaign.records, i, v);
    if (v.gap.value > 0 && v.wall_speed > 0 && v.pressure > 0) {
      try {
        const ClosureLaw law =
            point_law(calibration, command.extrapolate, v.vibrated ? v.gamma : 0.0, v.vibrated ? v.amplitude : 0.0);
        diagnose_rheology(law, run, command.grid_points, v);
        diagnose_temperature(calibration, law, command, run, v);
        diagnose_flow(law, run, v);
      } catch (const ConfigError& e) {  // F does not increase over the widened range
        v.rheology_message = v.temperature_message = e.what();
      }
    }
    report.points.push_back(std::move(v));
  }
  {
    const ClosureLaw law = closure_law(calibration, 0.0);
    const double alpha = law.friction.alpha(), c = law.source_prefactor, a = law.source_exponent;
    for (int j = 0; j < 200; ++j) {
      const double ln_I = law.friction.ln_I_min() + (law.friction.ln_I_max() - law.friction.ln_I_min()) * j / 199.0;
      const double mu = std::exp(law.friction.ln_F(ln_I) - alpha * (std::log(c) + a * ln_I));
      report.homogeneous_mu_min = j == 0 ? mu : std::min(report.homogeneous_mu_min, mu);
      report.homogeneous_mu_max = j == 0 ? mu : std::max(report.homogeneous_mu_max, mu);
    }
  }
  double sum_mu = 0, sum_theta = 0, sum_u = 0;
  std::size_t n_theta = 0, n_u = 0;
  for (const PointValidation& v : report.points) {
    if (!v.ok) {
      ++report.failed;
      continue;
    }
    ++report.solved;
    sum_mu += std::abs(v.mu_wall_relative_error);
    if (std::isfinite(v.theta_rms_log_error)) {
      sum_theta += v.theta_rms_log_error * v.theta_rms_log_error;
      ++n_theta;
    }
    if (std::isfinite(v.velocity_rms_error)) {
      sum_u += v.velocity_rms_error * v.velocity_rms_error;
      ++n_u;
    }
  }
  double rheology_mu = 0, rheology_u = 0, temperature_theta = 0;
  std::size_t n_rheology = 0, n_rheology_u = 0, n_temperature = 0;
  for (const PointValidation& v : report.points) {
    if (v.rheology_ok) {
      rheology_mu += std::abs(v.rheology_mu_wall_relative_error);
      ++n_rheology;
      if (std::isfinite(v.rheology_velocity_rms_error)) {
        rheology_u += v.rheology_velocity_rms_error * v.rheology_velocity_rms_error;
        ++n_rheology_u;
      }
    }
    if (v.temperature_ok && std::isfinite(v.temperature_theta_rms_log_error)) {
      temperature_theta += v.temperature_theta_rms_log_error * v.temperature_theta_rms_log_error;
      ++n_temperature;
    }
  }
  if (n_rheology > 0) report.rheology_mean_abs_mu_wall_error = rheology_mu / static_cast<double>(n_rheology);
  if (n_rheology_u > 0) report.rheology_rms_velocity_error = std::sqrt(rheology_u / static_cast<double>(n_rheology_u));
  if (n_temperature > 0)
    report.temperature_rms_theta_log_error = std::sqrt(temperature_theta / static_cast<double>(n_temperature));
  if (report.solved > 0) report.mean_abs_mu_wall_error = sum_mu / static_cast<double>(report.solved);
  if (n_theta > 0) report.rms_theta_log_error = std::sqrt(sum_theta / static_cast<double>(n_theta));
  if (n_u > 0) report.rms_velocity_error = std::sqrt(sum_u / static_cast<double>(n_u));
  return report;
}

std::string format_validation_table(const ValidationReport& r) {
  std::string out = fmt::format("# tremor validate-model: calibration {} against the DEM runs of {}\n", r.calibration,
                                r.campaign_dir);
  out += fmt::format("# points: {}\n", r.selection);
  out += fmt::format("{:<40} {:>4} {:>6} {:>7} {:>9} {:>17} {:>8} {:>8} {:>7} {:>9} {:>8}\n", "point", "out", "Gamma",
                     "A~", "I_wall", "mu_wall DEM", "model", "rel.err", "sigmas", "Theta rms", "v rms");
  for (const PointValidation& v : r.points) {
    const double I_wall = v.wall_speed / (v.gap.value * std::sqrt(v.pressure));
    out += fmt::format("{:<40} {:>4} {:>6.3g} {:>7.3g} {:>9.3g} {:>9.4f}+-{:<6.4f}", v.dir, v.held_out ? "yes" : "no",
                       v.gamma, v.amplitude, I_wall, v.mu_wall_dem.value, v.mu_wall_dem.error);
    if (!v.ok) {
      out += fmt::format("  not solved: {}\n", v.message);
      continue;
    }
    out += fmt::format(" {:>8.4f} {:>+8.3f} {:>+7.2f} {:>9.3f} {:>8.3f}\n", v.mu_wall_model, v.mu_wall_relative_error,
                       v.mu_wall_sigmas, v.theta_rms_log_error, v.velocity_rms_error);
  }
  out += fmt::format(
      "# {} point(s) solved, {} not. Mean |mu_wall error| {:.3f}; RMS of ln(Theta_model/Theta_DEM) {:.3f} (a factor "
      "{:.2f}); RMS of (u_model - u_DEM)/v {:.3f}\n",
      r.solved, r.failed, r.mean_abs_mu_wall_error, r.rms_theta_log_error, std::exp(r.rms_theta_log_error),
      r.rms_velocity_error);
  out +=
      "# Theta rms: sqrt(mean over the bulk layers of ln^2(Theta_model/Theta_DEM)); v rms: the same for "
      "(u_model - u_DEM)/v\n";
  out +=
      "# which term fails: the friction law fed with the DEM's Theta(z) (rheology alone), and the temperature\n"
      "# equation fed with the DEM's I(z) (temperature alone)\n";
  out += fmt::format("{:<40} {:>10} {:>9} {:>9} {:>12}\n", "point", "rheo mu", "rel.err", "v rms", "temp Theta");
  for (const PointValidation& v : r.points) {
    out += fmt::format("{:<40}", v.dir);
    out += v.rheology_ok ? fmt::format(" {:>10.4f} {:>+9.3f} {:>9.3f}", v.rheology_mu_wall,
                                       v.rheology_mu_wall_relative_error, v.rheology_velocity_rms_error)
                         : fmt::format(" {:>30}", "not solved");
    out += v.temperature_ok ? fmt::format(" {:>12.3f}", v.temperature_theta_rms_log_error)
                            : fmt::format(" {:>12}", "not solved");
    out += "\n";
    if (!v.rheology_ok && !v.rheology_message.empty()) out += "#   rheology alone: " + v.rheology_message + "\n";
    if (!v.temperature_ok && !v.temperature_message.empty())
      out += "#   temperature alone: " + v.temperature_message + "\n";
  }
  out += fmt::format(
      "# rheology alone: mean |mu_wall error| {:.3f}, RMS of (u - u_DEM)/v {:.3f}; temperature alone: RMS of "
      "ln(Theta/Theta_DEM) {:.3f} (a factor {:.2f})\n",
      r.rheology_mean_abs_mu_wall_error, r.rheology_rms_velocity_error, r.temperature_rms_theta_log_error,
      std::exp(r.temperature_rms_theta_log_error));
  out += fmt::format(
      "# the DEM's flow: slip at each wall (/v), z where u_x = v/2, and over the upper half of the bulk I/I_wall and\n"
      "# Theta/(c I^a); the homogeneous state's friction F(I)(c I^a)^-alpha there (over the calibrated I: {:.4f} .. "
      "{:.4f}) and its slope in ln I\n",
      r.homogeneous_mu_min, r.homogeneous_mu_max);
  out += fmt::format("{:<40} {:>7} {:>7} {:>7} {:>9} {:>11} {:>9} {:>9} {:>8}\n", "point", "bot.sl", "top.sl", "z(v/2)",
                     "I/I_wall", "Th/(cI^a)", "mu_hom", "mu/mu_h", "slope");
  for (const PointValidation& v : r.points) {
    if (!v.flow_ok) continue;
    out += fmt::format("{:<40} {:>7.3f} {:>7.3f} {:>7.2f} {:>9.3f} {:>11.3g} {:>9.4f} {:>9.3f} {:>+8.4f}\n", v.dir,
                       v.bottom_slip, v.top_slip, v.z_half_speed, v.bulk_I_ratio, v.bulk_theta_over_source,
                       v.homogeneous_mu, v.mu_wall_dem.value / v.homogeneous_mu, v.degeneracy_slope);
  }
  for (const std::string& n : r.notes) out += "note: " + n + "\n";
  return out;
}

std::string format_validation_json(const ValidationReport& r) {
  using analysis::JsonObject;
  JsonObject root;
  root.string("format", "tremor-validation");
  root.string("campaign", r.campaign_dir);
  root.string("calibration", r.calibration);
  root.string("selection", r.selection);
  root.number("calibration_friction", r.provenance.friction);
  root.number("solved", static_cast<double>(r.solved));
  root.number("failed", static_cast<double>(r.failed));
  root.number("mean_abs_mu_wall_error", r.mean_abs_mu_wall_error);
  root.number("rms_theta_log_error", r.rms_theta_log_error);
  root.number("rms_velocity_error", r.rms_velocity_error);
  root.number("rheology_mean_abs_mu_wall_error", r.rheology_mean_abs_mu_wall_error);
  root.number("rheology_rms_velocity_error", r.rheology_rms_velocity_error);
  root.number("temperature_rms_theta_log_error", r.temperature_rms_theta_log_error);
  root.number("homogeneous_mu_min", r.homogeneous_mu_min);
  root.number("homogeneous_mu_max", r.homogeneous_mu_max);
  std::vector<std::string> points;
  for (const PointValidation& v : r.points) {
    JsonObject o;
    o.string("point", v.point);
    o.string("dir", v.dir);
    o.boolean("held_out", v.held_out);
    o.boolean("vibrated", v.vibrated);
    o.number("gamma", v.gamma);
    o.number("amplitude", v.amplitude);
    o.number("pressure", v.pressure);
    o.number("wall_speed", v.wall_speed);
    o.number("friction", v.friction);
    o.estimate("gap", v.gap);
    o.boolean("ok", v.ok);
    o.string("message", v.message);
    o.estimate("mu_wall_dem", v.mu_wall_dem);
    o.number("mu_wall_model", v.mu_wall_model);
    o.number("mu_wall_relative_error", v.mu_wall_relative_error);
    o.number("mu_wall_sigmas", v.mu_wall_sigmas);
    o.number("theta_rms_log_error", v.theta_rms_log_error);
    o.number("theta_max_log_error", v.theta_max_log_error);
    o.number("velocity_rms_error", v.velocity_rms_error);
    o.array("z", v.z);
    o.array("theta_dem", v.theta_dem);
    o.array("theta_dem_error", v.theta_dem_error);
    o.array("theta_model", v.theta_model);
    o.array("u_dem", v.u_dem);
    o.array("u_dem_error", v.u_dem_error);
    o.array("u_model", v.u_model);
    JsonObject rheology;
    rheology.boolean("ok", v.rheology_ok);
    rheology.string("message", v.rheology_message);
    rheology.number("mu_wall", v.rheology_mu_wall);
    rheology.number("mu_wall_relative_error", v.rheology_mu_wall_relative_error);
    rheology.number("velocity_rms_error", v.rheology_velocity_rms_error);
    rheology.array("u", v.rheology_u);
    o.raw("rheology_alone", rheology.str());
    JsonObject temperature;
    temperature.boolean("ok", v.temperature_ok);
    temperature.string("message", v.temperature_message);
    temperature.number("theta_rms_log_error", v.temperature_theta_rms_log_error);
    temperature.array("theta", v.temperature_theta);
    o.raw("temperature_alone", temperature.str());
    JsonObject flow;
    flow.boolean("ok", v.flow_ok);
    flow.number("bottom_slip", v.bottom_slip);
    flow.number("top_slip", v.top_slip);
    flow.number("z_half_speed", v.z_half_speed);
    flow.number("bulk_I", v.bulk_I);
    flow.number("bulk_I_ratio", v.bulk_I_ratio);
    flow.number("bulk_theta_over_source", v.bulk_theta_over_source);
    flow.number("homogeneous_mu", v.homogeneous_mu);
    flow.number("degeneracy_slope", v.degeneracy_slope);
    o.raw("flow", flow.str());
    points.push_back(o.str());
  }
  root.raw("points", analysis::json_list(points));
  std::vector<std::string> notes;
  for (const std::string& n : r.notes) notes.push_back(analysis::json_string(n));
  root.raw("notes", analysis::json_list(notes, ", "));
  return root.str() + "\n";
}

void write_validation_file(const ValidationReport& r, const std::string& path) {
  files::write_atomically(path, "validation file", [&](const std::string& tmp) {
    h5::H5Writer w(tmp, path);
    w.attribute("/", "format", std::string("tremor-validation"));
    w.attribute("/", "format_version", static_cast<std::int64_t>(1));
    w.attribute("/", "tremor_version", std::string(version_string));
    w.attribute("/", "campaign", r.campaign_dir);
    w.attribute("/", "calibration", r.calibration);
    w.attribute("/", "selection", r.selection);
    w.attribute("/", "mean_abs_mu_wall_error", r.mean_abs_mu_wall_error);
    w.attribute("/", "rms_theta_log_error", r.rms_theta_log_error);
    w.attribute("/", "rms_velocity_error", r.rms_velocity_error);
    w.attribute("/", "rheology_mean_abs_mu_wall_error", r.rheology_mean_abs_mu_wall_error);
    w.attribute("/", "rheology_rms_velocity_error", r.rheology_rms_velocity_error);
    w.attribute("/", "temperature_rms_theta_log_error", r.temperature_rms_theta_log_error);
    w.attribute("/", "homogeneous_mu_min", r.homogeneous_mu_min);
    w.attribute("/", "homogeneous_mu_max", r.homogeneous_mu_max);
    w.attribute("/", "notes", joined(r.notes));
    w.group("/points");
    std::vector<std::string> order;
    for (const PointValidation& v : r.points) {
      const std::string g = "/points/" + v.dir;
      order.push_back(v.dir);
      w.group(g);
      w.attribute(g, "point", v.point);
      w.attribute(g, "held_out", static_cast<std::int64_t>(v.held_out ? 1 : 0));
      w.attribute(g, "vibrated", static_cast<std::int64_t>(v.vibrated ? 1 : 0));
      w.attribute(g, "ok", static_cast<std::int64_t>(v.ok ? 1 : 0));
      w.attribute(g, "message", v.message);
      w.attribute(g, "gamma", v.gamma);
      w.attribute(g, "amplitude", v.amplitude);
      w.attribute(g, "pressure", v.pressure);
      w.attribute(g, "wall_speed", v.wall_speed);
      w.attribute(g, "friction", v.friction);
      w.attribute(g, "gap", v.gap.value);
      w.attribute(g, "gap_error", v.gap.error);
      w.attribute(g, "mu_wall_dem", v.mu_wall_dem.value);
      w.attribute(g, "mu_wall_dem_error", v.mu_wall_dem.error);
      w.attribute(g, "mu_wall_model", v.mu_wall_model);
      w.attribute(g, "theta_rms_log_error", v.theta_rms_log_error);
      w.attribute(g, "velocity_rms_error", v.velocity_rms_error);
      w.dataset(g + "/z", v.z, {}, "d", "bulk-layer centres above the vibrating wall's mean surface");
      w.dataset(g + "/theta_dem", v.theta_dem, {}, "1", "DEM Theta = rho T_yy / sigma_zz");
      w.dataset(g + "/theta_dem_error", v.theta_dem_error, {}, "1", "block error");
      w.dataset(g + "/u_dem", v.u_dem, {}, "d/t", "DEM mean x velocity");
      w.dataset(g + "/u_dem_error", v.u_dem_error, {}, "d/t", "block error");
      if (v.ok) {
        w.dataset(g + "/theta_model", v.theta_model, {}, "1", "closure Theta at the layer centres");
        w.dataset(g + "/u_model", v.u_model, {}, "d/t", "closure velocity at the layer centres");
        w.dataset(g + "/model_z", v.model_z, {}, "d", "closure grid");
        w.dataset(g + "/model_theta", v.model_theta, {}, "1", "closure Theta on its grid");
        w.dataset(g + "/model_velocity", v.model_velocity, {}, "d/t", "closure velocity on its grid");
      }
      w.attribute(g, "rheology_mu_wall", v.rheology_mu_wall);
      w.attribute(g, "rheology_velocity_rms_error", v.rheology_velocity_rms_error);
      w.attribute(g, "temperature_theta_rms_log_error", v.temperature_theta_rms_log_error);
      const std::pair<const char*, double> flow[] = {
          {"bottom_slip", v.bottom_slip},       {"top_slip", v.top_slip},
          {"z_half_speed", v.z_half_speed},     {"bulk_I", v.bulk_I},
          {"bulk_I_ratio", v.bulk_I_ratio},     {"bulk_theta_over_source", v.bulk_theta_over_source},
          {"homogeneous_mu", v.homogeneous_mu}, {"degeneracy_slope", v.degeneracy_slope}};
      for (const auto& [name, value] : flow) w.attribute(g, std::string("flow_") + name, value);
      if (v.rheology_ok)
        w.dataset(g + "/rheology_u", v.rheology_u, {}, "d/t",
                  "velocity from the DEM's Theta(z) through F (bulk layers)");
      if (v.temperature_ok)
        w.dataset(g + "/temperature_theta", v.temperature_theta, {}, "1",
                  "Theta from the DEM's I(z) through the temperature equation (bulk layers)");
    }
    w.string_dataset("/point_order", order);
    w.close();
  });
}

int validate_model_command(const ValidationCommand& command) {
  const ValidationReport report = validate_model(command);
  const std::string h5 =
      command.out.empty() && command.plot ? (fs::path(command.campaign_dir) / "validation.h5").string() : command.out;
  if (!h5.empty()) write_validation_file(report, h5);
  const std::string text = command.json ? format_validation_json(report) : format_validation_table(report);
  std::fwrite(text.data(), 1, text.size(), stdout);
  std::fflush(stdout);
  std::FILE* notes = command.json ? stderr : stdout;
  if (!h5.empty()) fmt::print(notes, "wrote {}\n", h5);
  int status = report.solved > 0 ? 0 : 1;
  if (report.solved == 0) fmt::print(stderr, "tremor: error: the closure could not be solved for any point\n");
  if (!command.plot) return status;
  const std::string png = (fs::path(command.campaign_dir) / "validation.png").string();
  return std::max(status, analysis::run_plot_script("plot_validation.py", {h5, png}, png, notes));
}

}  // namespace tremor::model
