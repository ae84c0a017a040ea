// `tremor model`: inputs, the prediction, and its reports (docs/model.md).
#include "src/model/model_command.hpp"

#include <hdf5.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/analysis/json_object.hpp"
#include "src/analysis/report.hpp"
#include "src/config/config.hpp"
#include "src/files/atomic_write.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "tremor/version.hpp"

namespace tremor::model {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kFormat = "tremor-model";
constexpr std::int64_t kFormatVersion = 1;

bool vibrated(double gamma, double amplitude) { return gamma > 0 && amplitude > 0; }

void require(bool ok, const std::string& message) {
  if (!ok) throw ConfigError(message);
}

void check_command(const ModelCommand& c) {
  auto finite = [](double x) { return std::isfinite(x); };
  require(finite(c.pressure) && c.pressure > 0, fmt::format("--pressure = {}: p~ must be > 0", c.pressure));
  require(finite(c.gamma) && c.gamma >= 0, fmt::format("--gamma = {}: must be >= 0 (0: no vibration)", c.gamma));
  require(finite(c.amplitude) && c.amplitude >= 0,
          fmt::format("--amplitude = {}: must be >= 0 (0: no vibration)", c.amplitude));
  require(finite(c.height) && c.height > 0, fmt::format("--height = {}: H must be > 0", c.height));
  require(c.points >= 3, fmt::format("--points = {}: must be >= 3", c.points));
  require(finite(c.wall_speed) && c.wall_speed >= 0, fmt::format("--wall-speed = {}: must be > 0", c.wall_speed));
  require(finite(c.inertial_number) && c.inertial_number >= 0,
          fmt::format("--inertial-number = {}: must be > 0", c.inertial_number));
  require((c.wall_speed > 0) != (c.inertial_number > 0),
          "--wall-speed / --inertial-number: give exactly one of them, > 0 (the closure needs a shear)");
  require(finite(c.extrapolate) && c.extrapolate >= 0 && c.extrapolate <= 10,
          fmt::format("--extrapolate = {}: must be in [0, 10] decades", c.extrapolate));
  require(finite(c.tolerance) && c.tolerance > 0 && c.tolerance < 1,
          fmt::format("--tolerance = {}: must be in (0, 1)", c.tolerance));
  require(c.max_iterations > 0, fmt::format("--max-iterations = {}: must be > 0", c.max_iterations));
  static_cast<void>(parse_top_boundary(c.top_boundary));
  if (c.transient) {
    require(finite(c.t_end) && c.t_end > 0,
            fmt::format("--t-end = {}: the transient needs t_end > 0 (in t_p)", c.t_end));
    require(finite(c.dt) && c.dt >= 0 && c.dt <= c.t_end,
            fmt::format("--dt = {}: must be in (0, t_end] (0: t_end/1000)", c.dt));
    require(finite(c.rate) && c.rate > 0, fmt::format("--rate = {}: B must be > 0 (in 1/t_p)", c.rate));
  } else {
    require(c.t_end == 0 && c.dt == 0, "--t-end / --dt: only with --transient");
  }
}

std::string num(double v) { return analysis::json_number(v); }

// ---- HDF5 ------------------------------------------------------------------------------

using namespace h5;

void write_double_attribute(hid_t owner, const std::string& name, double value, const std::string& where) {
  const std::string what = fmt::format("attribute '{}' of {}", name, where);
  const H5Dataspace space = scalar_space(what);
  auto attr = h5_take<H5Attribute>(
      H5Acreate2(owner, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2", what);
  h5_check(H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

// A dataset of doubles, shape `dims` (row-major), with a unit and a description.
void write_doubles(hid_t parent, const std::string& path, const std::vector<double>& values,
                   const std::vector<hsize_t>& dims, const std::string& unit, const std::string& description) {
  const auto space = h5_take<H5Dataspace>(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                                          "H5Screate_simple", path);
  auto ds = h5_take<H5Dataset>(
      H5Dcreate2(parent, path.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      "H5Dcreate2", path);
  if (!values.empty())
    h5_check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite", path);
  write_string_attribute(ds.get(), "unit", unit, path);
  write_string_attribute(ds.get(), "description", description, path);
  h5_check(ds.close(), "H5Dclose", path);
}

void write_h5(const std::string& file_name, const ModelCommand& c, const ModelPrediction& p) {
  disable_hdf5_error_printing();
  auto file =
      h5_take<H5File>(H5Fcreate(file_name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate", file_name);
  const hid_t root = file.get();
  write_string_attribute(root, "format", kFormat, "/");
  write_int_attribute(root, "format_version", kFormatVersion, "/");
  write_string_attribute(root, "tremor_version", tremor::version_string, "/");
  write_string_attribute(root, "calibration", c.calibration, "/");
  write_string_attribute(root, "bottom_boundary", p.theta0 ? "wall_temperature" : "zero_flux", "/");
  write_string_attribute(root, "top_boundary", c.top_boundary, "/");
  write_string_attribute(root, "state", p.transient ? "transient_end" : "steady", "/");
  const std::pair<const char*, double> numbers[] = {{"mu_wall", p.state.mu_wall},
                                                    {"theta0", p.theta0.value_or(kNaN)},
                                                    {"gamma", c.gamma},
                                                    {"amplitude", c.amplitude},
                                                    {"frequency", p.frequency},
                                                    {"pressure", c.pressure},
                                                    {"height", c.height},
                                                    {"wall_speed", p.wall_speed},
                                                    {"z0", p.z0},
                                                    {"inertial_number_wall", p.wall_inertial_number}};
  for (const auto& [name, value] : numbers) write_double_attribute(root, name, value, "/");
  if (p.has_slip) {
    write_double_attribute(root, "slip_bottom", p.state.slip_bottom * std::sqrt(c.pressure), "/");
    write_double_attribute(root, "slip_top", p.state.slip_top * std::sqrt(c.pressure), "/");
  }
  const hsize_t n = p.state.z.size();
  std::vector<double> mu(n, p.state.mu_wall);
  write_doubles(root, "/z", p.state.z, {n}, "d", "distance from the vibrating wall");
  write_doubles(root, "/theta", p.state.theta, {n}, "1", "Theta = rho T / p");
  write_doubles(root, "/inertial_number", p.state.inertial_number, {n}, "1", "I = gammadot d sqrt(rho/p)");
  write_doubles(root, "/velocity", p.velocity, {n}, "d/t", "v(z), v(0) = 0 in the frame of the vibrating wall");
  write_doubles(root, "/shear_rate", p.shear_rate, {n}, "1/t", "gammadot(z)");
  write_doubles(root, "/mu", mu, {n}, "1", "mu(z) = mu_wall (uniform shear stress)");
  if (p.steady) {
    write_doubles(root, "/steady_theta", p.steady->theta, {n}, "1", "steady-state Theta(z)");
    write_double_attribute(root, "mu_wall_steady", p.steady->mu_wall, "/");
  }
  if (p.transient) {
    const TransientSolution& t = *p.transient;
    auto group = h5_take<H5Group>(H5Gcreate2(root, "/transient", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2",
                                  "/transient");
    write_double_attribute(group.get(), "dt", t.dt, "/transient");
    write_double_attribute(group.get(), "rate", c.rate, "/transient");
    write_doubles(root, "/transient/time", t.time, {t.time.size()}, "t_p", "time of every step");
    write_doubles(root, "/transient/mu_wall", t.mu_wall, {t.mu_wall.size()}, "1", "mu_wall at every step");
    write_doubles(root, "/transient/frame_time", t.frame_time, {t.frame_time.size()}, "t_p", "time of each frame");
    std::vector<double> frames;
    for (const auto& f : t.frame_theta) frames.insert(frames.end(), f.begin(), f.end());
    write_doubles(root, "/transient/theta", frames, {t.frame_theta.size(), n}, "1", "Theta(z) per frame [frame, z]");
    h5_check(group.close(), "H5Gclose", "/transient");
  }
  h5_check(file.close(), "H5Fclose", file_name);
}

void write_csv(const std::string& file_name, const ModelPrediction& p) {
  std::ofstream out(file_name);
  out << "z,Theta,I,v,gammadot,mu\n";
  for (std::size_t j = 0; j < p.state.z.size(); ++j)
    out << fmt::format("{},{},{},{},{},{}\n", p.state.z[j], p.state.theta[j], p.state.inertial_number[j], p.velocity[j],
                       p.shear_rate[j], p.state.mu_wall);
  out.flush();
  if (!out) throw std::runtime_error("write failed");
}

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

double max_relative_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0;
  for (std::size_t j = 0; j < a.size() && j < b.size(); ++j) d = std::max(d, std::abs(a[j] - b[j]) / std::abs(b[j]));
  return d;
}

}  // namespace

TopBoundary parse_top_boundary(const std::string& name) {
  if (name == "flux") return TopBoundary::zero_flux;
  if (name == "equilibrium") return TopBoundary::equilibrium;
  throw ConfigError(fmt::format("--top-bc = \"{}\": must be \"flux\" or \"equilibrium\"", name));
}

std::optional<double> wall_temperature(const ClosureCalibration& cal, double gamma, double amplitude, double pressure) {
  if (!vibrated(gamma, amplitude)) return std::nullopt;
  if (cal.wall_form == ClosureCalibration::WallForm::drive_power)
    return cal.theta0_prefactor.value * std::pow(gamma, cal.theta0_gamma_exponent.value) *
           std::pow(amplitude, cal.theta0_amplitude_exponent.value);
  const double wall_velocity_squared = gamma * pressure * amplitude;  // (A 2 pi f)^2 with rho = d = 1
  const double T0 = cal.T0_prefactor.value * std::pow(wall_velocity_squared, cal.T0_exponent.value);
  return T0 / pressure;
}

double vibration_frequency(double gamma, double amplitude, double pressure) {
  if (!vibrated(gamma, amplitude)) return kNaN;
  return std::sqrt(gamma * pressure / amplitude) / (2 * kPi);
}

ClosureLaw closure_law(const ClosureCalibration& cal, double extrapolate_decades) {
  const double widen = std::pow(10.0, extrapolate_decades);
  try {
    const double I_min = cal.I_range[0] / widen, I_max = cal.I_range[1] * widen;
    ClosureLaw law{cal.z0.value, cal.c.value, cal.b.value,
                   cal.form == FrictionForm::power_crossover
                       ? FrictionLaw(cal.alpha.value, cal.F_crossover, I_min, I_max)
                       : FrictionLaw(cal.alpha.value, cal.F_coefficients, I_min, I_max),
                   cal.slip};
    return law;
  } catch (const std::invalid_argument& e) {
    throw ConfigError(fmt::format("rheology.{} with --extrapolate {}: {}",
                                  cal.form == FrictionForm::power_crossover ? "F_prefactor" : "F_coefficients",
                                  extrapolate_decades, e.what()));
  }
}

double decay_length(const ClosureCalibration& cal, double gamma, double amplitude) {
  if (!cal.z0_drive_exponents || !vibrated(gamma, amplitude)) return cal.z0.value;
  return cal.z0.value * std::pow(gamma, (*cal.z0_drive_exponents)[0]) *
         std::pow(amplitude, (*cal.z0_drive_exponents)[1]);
}

ClosureLaw point_law(const ClosureCalibration& cal, double extrapolate_decades, double gamma, double amplitude) {
  ClosureLaw law = closure_law(cal, extrapolate_decades);
  law.z0 = decay_length(cal, gamma, amplitude);
  if (law.slip && cal.slip_bottom_vibrated && vibrated(gamma, amplitude)) {
    const std::array<double, 4>& g = *cal.slip_bottom_vibrated;
    law.slip->bottom = {g[0] + g[3] * std::log(gamma), g[1], g[2]};
  }
  return law;
}

ModelPrediction predict(const ClosureCalibration& calibration, const ModelCommand& c) {
  check_command(c);
  const ClosureLaw law = point_law(calibration, c.extrapolate, c.gamma, c.amplitude);
  ModelPrediction p;
  p.z0 = law.z0;
  p.has_slip = law.slip.has_value();
  const double sqrt_p = std::sqrt(c.pressure);  // sqrt(p/rho) with rho = 1
  p.wall_inertial_number = c.inertial_number > 0 ? c.inertial_number : c.wall_speed / (c.height * sqrt_p);
  p.wall_speed = p.wall_inertial_number * c.height * sqrt_p;
  const double I_lo = law.friction.I_min(), I_hi = law.friction.I_max();
  if (!(p.wall_inertial_number >= I_lo && p.wall_inertial_number <= I_hi)) {
    const std::string option =
        c.inertial_number > 0 ? fmt::format("--inertial-number = {}", c.inertial_number)
                              : fmt::format("--wall-speed = {} (I_wall = {})", c.wall_speed, p.wall_inertial_number);
    throw ConfigError(
        fmt::format("{}: I_wall must lie in F's range of I, [{:.6g}, {:.6g}] (rheology.I_range "
                    "widened by --extrapolate {} decades)",
                    option, I_lo, I_hi, c.extrapolate));
  }
  // d ln mu_hom / d ln I = d ln F/d ln I - a alpha for the homogeneous state Theta = c I^a:
  // negative means velocity weakening, where the closure may have several solutions.
  const double weakening =
      law.friction.slope(std::log(p.wall_inertial_number)) - law.source_exponent * law.friction.alpha();
  if (weakening < 0)
    p.notes.push_back(fmt::format(
        "d ln F/d ln I - a alpha = {:.3g} < 0 at I_wall: the no-vibration friction mu(I) = F(I) (c I^a)^(-alpha) "
        "decreases with I there (velocity weakening); the steady solution may not be unique",
        weakening));
  p.theta0 = wall_temperature(calibration, c.gamma, c.amplitude, c.pressure);
  p.frequency = vibration_frequency(c.gamma, c.amplitude, c.pressure);

  ClosureProblem problem;
  problem.height = c.height;
  problem.points = c.points;
  problem.wall_theta = p.theta0;
  problem.top = parse_top_boundary(c.top_boundary);
  problem.wall_inertial_number = p.wall_inertial_number;
  problem.newton.tolerance = c.tolerance;
  problem.newton.max_iterations = c.max_iterations;

  if (!c.transient) {
    p.steady = solve_steady(law, problem);
    p.state = *p.steady;
  } else {
    try {
      p.steady = solve_steady(law, problem);
    } catch (const ClosureError& e) {
      p.steady_failure = e.what();
    }
    TransientSettings settings;
    settings.rate = c.rate;
    settings.t_end = c.t_end;
    settings.dt = c.dt > 0 ? c.dt : c.t_end / 1000;
    p.transient = solve_transient(law, problem, settings);
    p.state = p.transient->final_state;
  }
  p.shear_rate.resize(p.state.z.size());
  for (std::size_t j = 0; j < p.state.z.size(); ++j) p.shear_rate[j] = p.state.inertial_number[j] * sqrt_p;
  p.velocity = cumulative_trapezoid(p.state.z, p.shear_rate);
  // The grains next to the vibrating wall slide by u_s = I_s d sqrt(p/rho) (0 without slip).
  for (double& u : p.velocity) u += p.state.slip_bottom * sqrt_p;
  return p;
}

std::string format_model_table(const ModelCommand& c, const ModelPrediction& p) {
  std::string out = fmt::format("# tremor model, calibration {}\n", c.calibration);
  if (p.theta0)
    out += fmt::format("# Gamma = {}, A~ = {}, p~ = {}: f = {:.6g} 1/t, Theta0 = {:.6g} (wall relation)\n", c.gamma,
                       c.amplitude, c.pressure, p.frequency, *p.theta0);
  else
    out += fmt::format("# no vibration (Gamma = {}, A~ = {}), p~ = {}: zero flux at z = 0\n", c.gamma, c.amplitude,
                       c.pressure);
  out += fmt::format("# H = {} d, {} points, top wall: {}; z0 = {:.6g} d\n", c.height, c.points,
                     c.top_boundary == "flux" ? "zero flux" : "Theta = c I^a (local equilibrium)", p.z0);
  for (const std::string& note : p.notes) out += "# note: " + note + "\n";
  out += fmt::format("I_wall = {:.6g}\nwall_speed = {:.6g} d/t\n", p.wall_inertial_number, p.wall_speed);
  if (p.has_slip)
    out += fmt::format("slip_bottom = {:.6g} d/t\nslip_top = {:.6g} d/t\n", p.state.slip_bottom * std::sqrt(c.pressure),
                       p.state.slip_top * std::sqrt(c.pressure));
  if (p.steady) {
    out += fmt::format("mu_wall{} = {:.6g}\n", p.transient ? "_steady" : "", p.steady->mu_wall);
    out += fmt::format(
        "# steady: Newton converged in {} iterations (last update {:.2g} <= {}){}\n", p.steady->newton_iterations,
        p.steady->last_update, c.tolerance,
        p.steady->continuation_steps > 0
            ? fmt::format(", after {} continuation steps from the no-vibration state", p.steady->continuation_steps)
            : std::string());
  } else {
    out += fmt::format("# steady state not found: {}\n", p.steady_failure);
  }
  if (p.transient) {
    const TransientSolution& t = *p.transient;
    out += fmt::format("mu_wall(t_end) = {:.6g}\n", p.state.mu_wall);
    out += fmt::format(
        "# transient: backward Euler, B = {} / t_p, {} steps of dt = {:.6g} t_p to t = {} t_p, {} Newton "
        "iterations\n",
        c.rate, t.time.size() - 1, t.dt, c.t_end, t.newton_iterations);
    if (p.steady)
      out += fmt::format("# max |Theta(t_end) - Theta_steady| / Theta_steady = {:.3g}\n",
                         max_relative_difference(p.state.theta, p.steady->theta));
    out += "# profile at t_end:\n";
  }
  out += fmt::format("{:>12} {:>14} {:>14} {:>14}\n", "z", "Theta", "I", "v");
  for (std::size_t j = 0; j < p.state.z.size(); ++j)
    out += fmt::format("{:>12.6g} {:>14.6g} {:>14.6g} {:>14.6g}\n", p.state.z[j], p.state.theta[j],
                       p.state.inertial_number[j], p.velocity[j]);
  return out;
}

std::string format_model_json(const ModelCommand& c, const ModelPrediction& p) {
  using analysis::json_string;
  std::string out = "{";
  out += fmt::format("\"format\": {}, \"calibration\": {}, ", json_string(kFormat), json_string(c.calibration));
  out += fmt::format("\"state\": {}, ", json_string(p.transient ? "transient_end" : "steady"));
  out += fmt::format("\"gamma\": {}, \"amplitude\": {}, \"pressure\": {}, \"height\": {}, \"points\": {}, ",
                     num(c.gamma), num(c.amplitude), num(c.pressure), num(c.height), c.points);
  out += fmt::format("\"frequency\": {}, \"z0\": {}, \"theta0\": {}, \"bottom_boundary\": {}, \"top_boundary\": {}, ",
                     num(p.frequency), num(p.z0), p.theta0 ? num(*p.theta0) : "null",
                     json_string(p.theta0 ? "wall_temperature" : "zero_flux"), json_string(c.top_boundary));
  out += fmt::format("\"inertial_number_wall\": {}, \"wall_speed\": {}, \"mu_wall\": {}, ", num(p.wall_inertial_number),
                     num(p.wall_speed), num(p.state.mu_wall));
  out += fmt::format("\"slip_bottom\": {}, \"slip_top\": {}, ",
                     p.has_slip ? num(p.state.slip_bottom * std::sqrt(c.pressure)) : "null",
                     p.has_slip ? num(p.state.slip_top * std::sqrt(c.pressure)) : "null");
  if (p.steady)
    out += fmt::format(
        "\"steady\": {{\"mu_wall\": {}, \"newton_iterations\": {}, \"continuation_steps\": {}, "
        "\"last_update\": {}}}, ",
        num(p.steady->mu_wall), p.steady->newton_iterations, p.steady->continuation_steps, num(p.steady->last_update));
  else
    out += fmt::format("\"steady\": null, \"steady_failure\": {}, ", json_string(p.steady_failure));
  if (p.transient) {
    const TransientSolution& t = *p.transient;
    std::vector<double> frame_mu;
    for (double time : t.frame_time) {
      const auto step = static_cast<std::size_t>(std::llround(time / t.dt));
      frame_mu.push_back(t.mu_wall[std::min(step, t.mu_wall.size() - 1)]);
    }
    out += fmt::format(
        "\"transient\": {{\"rate\": {}, \"dt\": {}, \"t_end\": {}, \"steps\": {}, \"newton_iterations\": "
        "{}, \"max_relative_difference_to_steady\": {}, \"frame_time\": {}, \"frame_mu_wall\": {}}}, ",
        num(c.rate), num(t.dt), num(c.t_end), t.time.size() - 1, t.newton_iterations,
        p.steady ? num(max_relative_difference(p.state.theta, p.steady->theta)) : "null",
        analysis::json_array(t.frame_time), analysis::json_array(frame_mu));
  }
  std::string notes;
  for (const std::string& note : p.notes) notes += (notes.empty() ? "" : ", ") + json_string(note);
  out += fmt::format("\"notes\": [{}], ", notes);
  out += fmt::format(
      "\"profile\": {{\"z\": {}, \"theta\": {}, \"inertial_number\": {}, \"velocity\": {}, "
      "\"shear_rate\": {}}}",
      analysis::json_array(p.state.z), analysis::json_array(p.state.theta),
      analysis::json_array(p.state.inertial_number), analysis::json_array(p.velocity),
      analysis::json_array(p.shear_rate));
  return out + "}\n";
}

void write_model_output(const std::string& path, const ModelCommand& command, const ModelPrediction& prediction) {
  if (ends_with(path, ".h5")) {
    files::write_atomically(path, "model profile", [&](const std::string& tmp) { write_h5(tmp, command, prediction); });
  } else if (ends_with(path, ".csv")) {
    files::write_atomically(path, "model profile", [&](const std::string& tmp) { write_csv(tmp, prediction); });
  } else {
    throw ConfigError(fmt::format("--out {}: the file name must end in .h5 or .csv", path));
  }
}

int model_command(const ModelCommand& command) {
  if (!command.out.empty() && !ends_with(command.out, ".h5") && !ends_with(command.out, ".csv"))
    throw ConfigError(fmt::format("--out {}: the file name must end in .h5 or .csv", command.out));
  const ClosureCalibration calibration = read_calibration(command.calibration);
  const ModelPrediction prediction = predict(calibration, command);
  if (!command.out.empty()) write_model_output(command.out, command, prediction);
  const std::string report =
      command.json ? format_model_json(command, prediction) : format_model_table(command, prediction);
  std::fwrite(report.data(), 1, report.size(), stdout);
  std::fflush(stdout);
  return 0;
}

}  // namespace tremor::model
