// `tremor collapse`: the aggregate fits over a campaign (docs/collapse.md).
#include "src/collapse/collapse.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/analysis/report.hpp"
#include "src/analysis/statistics.hpp"
#include "src/config/config.hpp"
#include "src/files/atomic_write.hpp"
#include "src/model/closure_solver.hpp"
#include "tremor/version.hpp"

namespace tremor::collapse {

namespace fs = std::filesystem;

LayerChoice parse_layer_choice(const std::string& text) {
  if (text == "bulk") return LayerChoice::bulk;
  if (text == "paper") return LayerChoice::paper;
  if (text == "all") return LayerChoice::all;
  throw ConfigError(fmt::format("--layers {}: expected bulk, paper or all", text));
}

const char* layer_choice_name(LayerChoice choice) {
  switch (choice) {
    case LayerChoice::bulk: return "bulk";
    case LayerChoice::paper: return "paper";
    case LayerChoice::all: return "all";
  }
  return "?";
}

namespace {

bool positive(double v) { return std::isfinite(v) && v > 0; }

bool in_layers(const Record& r, LayerChoice choice) {
  switch (choice) {
    case LayerChoice::bulk: return r.bulk;
    case LayerChoice::paper: return r.paper;
    case LayerChoice::all: return r.bulk || r.paper;
  }
  return false;
}

// The friction analysed: the requested one (must exist), else the most common (ties: the
// one met first).
double choose_friction(const Campaign& c, double requested) {
  std::vector<std::pair<double, std::size_t>> counts;
  for (const RunInfo& run : c.runs) {
    auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& e) { return same_value(e.first, run.friction); });
    if (it == counts.end()) counts.emplace_back(run.friction, 1);
    else ++it->second;
  }
  if (std::isfinite(requested)) {
    for (const auto& [mu, n] : counts)
      if (same_value(mu, requested)) return mu;
    std::string present;
    for (const auto& [mu, n] : counts) present += fmt::format("{}{} ({} runs)", present.empty() ? "" : ", ", mu, n);
    throw ConfigError(fmt::format("--friction {}: no run of the campaign has this contact.friction (present: {})",
                                  requested, present));
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < counts.size(); ++i)
    if (counts[i].second > counts[best].second) best = i;
  return counts[best].first;
}

Summary stress_fabric_check(const CollapseResult& r) {
  std::vector<double> deviation;
  double absolute = 0;
  for (std::size_t i = 0; i < r.campaign.records.size(); ++i) {
    const Record& rec = r.campaign.records[i];
    if (!r.selected[i] || !(rec.theta.value < r.settings.theta_max) || !positive(rec.mu.value) ||
        !std::isfinite(rec.mu_fabric))
      continue;
    deviation.push_back((rec.mu_fabric - rec.mu.value) / rec.mu.value);
    absolute += std::abs(deviation.back());
  }
  const Summary m = mean_summary(deviation);
  Summary s;
  s.ok = m.ok;
  s.message = m.ok ? "" : fmt::format("no record with Theta < {} and a finite fabric", r.settings.theta_max);
  s.add("count", static_cast<double>(deviation.size()));
  if (m.ok) {
    s.add("mean_relative_deviation", m.estimate("mean"));
    s.add("mean_absolute_relative_deviation", absolute / static_cast<double>(deviation.size()));
    s.add("spread", m.number("spread"));
  }
  s.add("theta_max", r.settings.theta_max);
  return s;
}

// One run for the fit of the temperature equation: its I(z) (the source), its wall value
// and the Theta of its bulk layers.
struct TemperatureCase {
  double height = 0;
  std::optional<double> wall_theta;
  std::vector<double> I_z, ln_I, z, ln_theta;
};

// Linear interpolation of y(x) at t, x increasing, held constant beyond the ends.
double interpolate_held(const std::vector<double>& x, const std::vector<double>& y, double t) {
  if (t <= x.front()) return y.front();
  if (t >= x.back()) return y.back();
  const auto j = static_cast<std::size_t>(std::upper_bound(x.begin(), x.end(), t) - x.begin());
  const double w = (t - x[j - 1]) / (x[j] - x[j - 1]);
  return (1 - w) * y[j - 1] + w * y[j];
}

// Sum over the cases' bulk layers of ln^2(Theta_model / Theta_DEM) for (z0, c); +inf if a
// solve fails. `count` receives the number of layers.
double temperature_cost(const std::vector<TemperatureCase>& cases, double z0, double c, double a,
                        std::size_t& count) {
  double sum = 0;
  count = 0;
  for (const TemperatureCase& tc : cases) {
    model::ClosureLaw law;
    law.z0 = z0;
    law.source_prefactor = c;
    law.source_exponent = a;
    model::ClosureProblem problem;
    problem.height = tc.height;
    problem.points = 61;  // h = H/60: the fit's discretisation error is far below the scatter
    problem.wall_theta = tc.wall_theta;
    problem.prescribed_I = [&](double z) { return std::exp(interpolate_held(tc.I_z, tc.ln_I, z)); };
    try {
      const model::SteadySolution solution = model::solve_steady(law, problem);
      for (std::size_t k = 0; k < tc.z.size(); ++k) {
        const double r = std::log(interpolate_held(solution.z, solution.theta, tc.z[k])) - tc.ln_theta[k];
        sum += r * r;
        ++count;
      }
    } catch (const std::exception&) {
      return std::numeric_limits<double>::infinity();
    }
  }
  return sum;
}

// The (z0, c) that minimise temperature_cost: a 12 x 12 grid in ln z0 over [ln 0.3, ln 10]
// and ln c over [ln(c_source / 1000), ln(3 c_source)], then golden-section searches along
// each coordinate in turn (3 rounds) from the best node.
Summary fit_temperature_equation(const std::vector<TemperatureCase>& cases, double c_source, double a) {
  Summary s;
  s.add("runs", static_cast<double>(cases.size()));
  if (cases.size() < 3) {
    s.message = fmt::format("too few data: {} runs with Theta and I profiles (3 needed)", cases.size());
    return s;
  }
  std::size_t count = 0;
  auto cost = [&](double ln_z0, double ln_c) { return temperature_cost(cases, std::exp(ln_z0), std::exp(ln_c), a, count); };
  const double z_lo = std::log(0.3), z_hi = std::log(10.0);
  const double c_lo = std::log(c_source / 1000), c_hi = std::log(3 * c_source);
  double best = std::numeric_limits<double>::infinity(), best_z = 0, best_c = 0;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      const double lz = z_lo + (z_hi - z_lo) * i / 11.0, lc = c_lo + (c_hi - c_lo) * j / 11.0;
      const double v = cost(lz, lc);
      if (v < best) {
        best = v;
        best_z = lz;
        best_c = lc;
      }
    }
  if (!std::isfinite(best)) {
    s.message = "the temperature equation could not be solved for any (z0, c) of the grid";
    return s;
  }
  auto golden = [&](double lo, double hi, const std::function<double(double)>& f) {
    const double ratio = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo), f1 = f(x1), f2 = f(x2);
    for (int k = 0; k < 30 && hi - lo > 1e-4; ++k) {
      if (f1 < f2) {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - ratio * (hi - lo);
        f1 = f(x1);
      } else {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + ratio * (hi - lo);
        f2 = f(x2);
      }
    }
    return f1 < f2 ? x1 : x2;
  };
  const double step_z = (z_hi - z_lo) / 11.0, step_c = (c_hi - c_lo) / 11.0;
  for (int round = 0; round < 3; ++round) {
    const double z_try = golden(std::max(z_lo, best_z - step_z), std::min(z_hi, best_z + step_z),
                                [&](double lz) { return cost(lz, best_c); });
    if (const double v = cost(z_try, best_c); v < best) {
      best = v;
      best_z = z_try;
    }
    const double c_try = golden(std::max(c_lo, best_c - step_c), std::min(c_hi, best_c + step_c),
                                [&](double lc) { return cost(best_z, lc); });
    if (const double v = cost(best_z, c_try); v < best) {
      best = v;
      best_c = c_try;
    }
  }
  cost(best_z, best_c);
  s.ok = true;
  s.add("z0", Estimate{std::exp(best_z), nan});
  s.add("c", Estimate{std::exp(best_c), nan});
  s.add("a", a);
  s.add("layers", static_cast<double>(count));
  s.add("rms", std::sqrt(best / static_cast<double>(count)));
  s.add("c_source", c_source);
  s.add("c_lower_bound", c_source / 1000);
  s.message = std::exp(best_c) <= 1.01 * c_source / 1000 ? "c at the lower end of its search range" : "";
  return s;
}

}  // namespace

CollapseResult analyze_campaign(Campaign campaign, const CollapseSettings& settings) {
  CollapseResult r;
  r.campaign = std::move(campaign);
  r.settings = settings;
  const Campaign& c = r.campaign;
  r.friction = choose_friction(c, settings.friction);
  const std::size_t n_records = c.records.size();
  r.selected.assign(n_records, 0);
  r.in_collapse.assign(n_records, 0);
  for (std::size_t i = 0; i < n_records; ++i) {
    const Record& rec = c.records[i];
    r.selected[i] = in_layers(rec, settings.layers) && same_value(c.runs[rec.run].friction, r.friction) ? 1 : 0;
  }

  // No-vibration fits per friction (all frictions, the chosen layers).
  std::vector<double> frictions;
  for (const RunInfo& run : c.runs)
    if (!run.vibrated && std::none_of(frictions.begin(), frictions.end(),
                                      [&](double f) { return same_value(f, run.friction); }))
      frictions.push_back(run.friction);
  std::sort(frictions.rbegin(), frictions.rend());
  for (double mu_g : frictions) {
    FrictionFits f;
    f.friction = mu_g;
    std::vector<Estimate> I, theta, mu;
    std::vector<std::size_t> label;
    for (const RunInfo& run : c.runs) f.runs += !run.vibrated && same_value(run.friction, mu_g) ? 1 : 0;
    for (const Record& rec : c.records) {
      const RunInfo& run = c.runs[rec.run];
      if (run.vibrated || !same_value(run.friction, mu_g) || !in_layers(rec, settings.layers)) continue;
      I.push_back(rec.I);
      theta.push_back(rec.theta);
      mu.push_back(rec.mu);
      label.push_back(rec.run);
    }
    f.theta_power = fit_log_polynomial(I, theta, label, 1);
    f.mu_of_I = fit_log_polynomial(I, mu, label, 2);
    r.no_vibration.push_back(std::move(f));
  }

  // The collapse mu Theta^alpha = F(I) over the chosen friction, mu >= mu_min.
  CollapseData data;
  for (std::size_t i = 0; i < n_records; ++i) {
    const Record& rec = c.records[i];
    if (!r.selected[i] || !positive(rec.mu.value) || !positive(rec.I.value) || !positive(rec.theta.value) ||
        rec.mu.value < settings.mu_min)
      continue;
    r.in_collapse[i] = 1;
    data.ln_I.push_back(std::log(rec.I.value));
    data.ln_q.push_back(std::log(rec.mu.value));
    data.ln_theta.push_back(std::log(rec.theta.value));
    data.run.push_back(rec.run);
    data.vibrated.push_back(c.runs[rec.run].vibrated ? 1 : 0);
  }
  CollapseOptions collapse_options;
  collapse_options.bootstrap = settings.bootstrap;
  collapse_options.seed = settings.seed;
  collapse_options.reference_alpha = 1.0 / 6.0;
  r.collapse = fit_collapse(data, collapse_options);
  r.collapse_crossover = fit_collapse_crossover(data, collapse_options, settings.F_small_exponent);

  // The wall slip, one value per run of the analysed friction: the grains of the layer next to
  // each wall (the first and last occupied layers inside the gap) slide by u_s = I_s d sqrt(p/rho).
  {
    std::vector<double> bottom, top, mu, theta_bottom, theta_top;
    for (const RunInfo& run : c.runs) {
      if (!same_value(run.friction, r.friction) || !positive(run.pressure) || !positive(run.gap.value)) continue;
      const RunInfo::Layers& l = run.layers;
      std::vector<std::size_t> inside;
      for (std::size_t k = 0; k < l.z.size(); ++k) {
        const bool occupied = !std::isfinite(l.count[k]) || l.count[k] > 0;
        const bool in_gap = l.z[k] >= -1e-9 && l.z[k] <= run.gap.value + 1e-9;
        if (in_gap && occupied && std::isfinite(l.u_x[k])) inside.push_back(k);
      }
      if (inside.size() < 2) continue;
      const std::size_t k0 = inside.front(), k1 = inside.back();
      const double sqrt_p = std::sqrt(run.pressure / run.density);
      bottom.push_back(l.u_x[k0] / sqrt_p);
      top.push_back((run.wall_speed - l.u_x[k1]) / sqrt_p);
      mu.push_back(run.mu_wall.value);
      theta_bottom.push_back(l.theta[k0]);
      theta_top.push_back(l.theta[k1]);
    }
    r.slip_bottom = fit_slip(bottom, mu, theta_bottom);
    r.slip_top = fit_slip(top, mu, theta_top);
  }

  // The vibrating wall: T0 against (A 2 pi f)^2, z0 against the run parameters.
  std::vector<double> T0_x, z0_all, z0_all_error, gamma_all, drive_gamma, drive_amplitude, drive_theta0;
  std::vector<Estimate> T0_y;
  std::vector<const RunInfo*> z0_runs;
  std::size_t failed = 0;
  std::string failed_example;
  for (const RunInfo& run : c.runs) {
    if (!run.vibrated || !same_value(run.friction, r.friction)) continue;
    if (!run.exponential_ok) {
      ++failed;
      if (failed_example.empty()) failed_example = fmt::format("point {}: {}", run.point, run.exponential_message);
      continue;
    }
    if (positive(run.T0.value) && positive(run.T0_reference) &&
        run.gamma >= settings.wall_gamma_min * (1 - 1e-9)) {
      T0_x.push_back(run.T0_reference);
      T0_y.push_back(run.T0);
      drive_gamma.push_back(std::log(run.gamma));
      drive_amplitude.push_back(std::log(run.amplitude));  // A~ = A/d, d = 1
      drive_theta0.push_back(std::log(run.theta0.value));
    }
    if (positive(run.z0.value)) {
      z0_runs.push_back(&run);
      z0_all.push_back(run.z0.value);
      z0_all_error.push_back(run.z0.error);
      gamma_all.push_back(run.gamma);
    }
  }
  if (failed > 0)
    r.notes.push_back(fmt::format("{} vibrated run(s) without an ok exponential fit of Theta(z), not used for T0 "
                                  "and z0 (e.g. {})",
                                  failed, failed_example));
  r.T0 = fit_power_law_xy(T0_x, T0_y);
  // Theta0 = k Gamma^m A~^q: a power law in the two dimensionless drive parameters, for wall
  // temperatures that do not follow (A 2 pi f)^2 = Gamma A p / (rho d) alone.
  if (drive_theta0.size() >= 4) {
    const analysis::FitResult fit = analysis::weighted_least_squares(
        {std::vector<double>(drive_theta0.size(), 1.0), drive_gamma, drive_amplitude}, drive_theta0, {},
        {"ln_k", "m", "q"});
    if (fit.ok) {
      r.theta0_drive.ok = true;
      const double k = std::exp(fit.values[0]);
      r.theta0_drive.add("prefactor", Estimate{k, k * fit.error(0)});
      r.theta0_drive.add("gamma_exponent", Estimate{fit.values[1], fit.error(1)});
      r.theta0_drive.add("amplitude_exponent", Estimate{fit.values[2], fit.error(2)});
      r.theta0_drive.add("points", static_cast<double>(drive_theta0.size()));
      r.theta0_drive.add("rms", std::sqrt(fit.chi2 / static_cast<double>(drive_theta0.size())));
    } else {
      r.theta0_drive.message = "least squares failed: " + fit.message;
    }
  } else {
    r.theta0_drive.message = fmt::format("too few data: {} vibrated runs with a wall fit (4 needed)", drive_theta0.size());
  }
  if (std::isfinite(settings.T0_exponent) && r.T0.ok) {
    // The exponent held (the paper: T0 parallel to A^2 (2 pi f)^2, s = 1): the prefactor is
    // the geometric mean of T0 / x^s, its error the spread over sqrt(n).
    std::vector<double> ln_k;
    for (std::size_t i = 0; i < T0_x.size(); ++i)
      ln_k.push_back(std::log(T0_y[i].value) - settings.T0_exponent * std::log(T0_x[i]));
    const Summary m = mean_summary(ln_k);
    const double k = std::exp(m.estimate("mean").value);
    Summary fixed;
    fixed.ok = true;
    fixed.message = fmt::format("exponent held at {} (--T0-exponent)", settings.T0_exponent);
    fixed.add("prefactor", Estimate{k, k * m.estimate("mean").error});
    fixed.add("exponent", Estimate{settings.T0_exponent, 0.0});
    fixed.add("ln_prefactor", m.estimate("mean"));
    fixed.add("spread_ln", m.number("spread"));
    fixed.add("fitted_exponent", r.T0.estimate("exponent"));
    for (const char* name : {"points", "ratio_geometric_mean", "ratio_spread", "x_min", "x_max"})
      fixed.add(name, r.T0.number(name));
    r.T0 = fixed;
  }
  std::vector<const RunInfo*> z0_set;
  for (const RunInfo* run : z0_runs)
    // Gamma comes back from f and A with rounding (10 can read 9.999999999999998).
    if (run->gamma >= settings.gamma_min * (1 - 1e-9)) z0_set.push_back(run);
  r.z0_set = fmt::format("vibrated runs with Gamma >= {}", settings.gamma_min);
  if (z0_set.empty()) {
    z0_set = z0_runs;
    r.z0_set = fmt::format("all vibrated runs (none has Gamma >= {})", settings.gamma_min);
  }
  std::vector<double> z0_values, z0_errors, pressures, restitutions, amplitudes;
  for (const RunInfo* run : z0_set) {
    z0_values.push_back(run->z0.value);
    z0_errors.push_back(run->z0.error);
    pressures.push_back(run->pressure);
    restitutions.push_back(run->restitution);
    amplitudes.push_back(run->amplitude);
  }
  r.z0 = mean_summary(z0_values, z0_errors.empty() ? nan : z0_errors.front());
  if (!r.z0.ok) r.z0.message = "no vibrated run with an ok exponential fit of Theta(z)";
  r.z0_groups.push_back(group_means("gamma", gamma_all, z0_all, z0_all_error));
  r.z0_groups.push_back(group_means("pressure", pressures, z0_values, z0_errors));
  r.z0_groups.push_back(group_means("restitution", restitutions, z0_values, z0_errors));
  r.z0_groups.push_back(group_means("amplitude", amplitudes, z0_values, z0_errors));

  // Fabric.
  r.stress_fabric = stress_fabric_check(r);
  const std::pair<const char*, double> anisotropies[] = {{"a_c", -1.0 / 6.0}, {"a_n", -0.4}, {"a_t", -0.4}};
  for (const auto& [name, exponent] : anisotropies) {
    FabricFits f;
    f.name = name;
    f.paper_exponent = exponent;
    auto value = [&](const Record& rec) {
      return f.name == "a_c" ? rec.a_c : f.name == "a_n" ? rec.a_n : rec.a_t;
    };
    std::vector<Estimate> theta, a;
    std::vector<std::size_t> label;
    CollapseData fabric_data;
    for (std::size_t i = 0; i < n_records; ++i) {
      const Record& rec = c.records[i];
      if (!r.selected[i]) continue;
      const Estimate q = value(rec);
      if (std::abs(rec.I.value / settings.fabric_I - 1.0) <= settings.fabric_window) {
        theta.push_back(rec.theta);
        a.push_back(q);
        label.push_back(rec.run);
      }
      if (r.in_collapse[i] && positive(q.value)) {
        fabric_data.ln_I.push_back(std::log(rec.I.value));
        fabric_data.ln_q.push_back(std::log(q.value));
        fabric_data.ln_theta.push_back(std::log(rec.theta.value));
        fabric_data.run.push_back(rec.run);
        fabric_data.vibrated.push_back(c.runs[rec.run].vibrated ? 1 : 0);
      }
    }
    f.vs_theta = fit_log_polynomial(theta, a, label, 1);
    f.vs_theta.add("I_target", settings.fabric_I);
    f.vs_theta.add("I_window", settings.fabric_window);
    f.vs_theta.add("paper_exponent", exponent);
    CollapseOptions o = collapse_options;
    o.reference_alpha = -exponent;
    f.collapse = fit_collapse(fabric_data, o);
    r.fabric.push_back(std::move(f));
  }

  // The closure of the chosen friction.
  Closure& cl = r.closure;
  cl.friction = r.friction;
  const FrictionFits* source = nullptr;
  for (const FrictionFits& f : r.no_vibration)
    if (same_value(f.friction, r.friction)) source = &f;

  if (settings.fit_temperature) {
    if (source == nullptr || !source->theta_power.ok) {
      r.temperature_fit.message = "needs the no-vibration source fit (c, b) of the analysed friction";
    } else {
      std::vector<TemperatureCase> cases;
      for (const RunInfo& run : c.runs) {
        if (!same_value(run.friction, r.friction) || !positive(run.gap.value)) continue;
        if (run.vibrated && !(run.exponential_ok && positive(run.theta0.value))) continue;
        TemperatureCase tc;
        tc.height = run.gap.value;
        if (run.vibrated) tc.wall_theta = run.theta0.value;
        const RunInfo::Layers& l = run.layers;
        for (std::size_t k = 0; k < l.z.size(); ++k) {
          const bool occupied = !std::isfinite(l.count[k]) || l.count[k] > 0;
          if (l.z[k] >= -1e-9 && l.z[k] <= run.gap.value + 1e-9 && occupied && positive(l.I[k])) {
            tc.I_z.push_back(l.z[k]);
            tc.ln_I.push_back(std::log(l.I[k]));
          }
          if (l.bulk[k] && positive(l.theta[k])) {
            tc.z.push_back(l.z[k]);
            tc.ln_theta.push_back(std::log(l.theta[k]));
          }
        }
        if (tc.I_z.size() >= 2 && !tc.z.empty()) cases.push_back(std::move(tc));
      }
      r.temperature_fit = fit_temperature_equation(cases, source->theta_power.estimate("c").value,
                                                   source->theta_power.estimate("b").value);
    }
  }
  std::vector<std::string> missing;
  const bool crossover = settings.F_form == "power_crossover";
  if (!crossover && !r.collapse.ok) missing.push_back("collapse: " + r.collapse.message);
  if (crossover && !r.collapse_crossover.ok)
    missing.push_back("power-crossover collapse: " + r.collapse_crossover.message);
  if (settings.slip && !r.slip_bottom.ok) missing.push_back("bottom slip: " + r.slip_bottom.message);
  if (settings.slip && !r.slip_top.ok) missing.push_back("top slip: " + r.slip_top.message);
  if (source == nullptr) missing.push_back(fmt::format("source: no no-vibration run with mu_g = {}", r.friction));
  else if (!source->theta_power.ok) missing.push_back("source: " + source->theta_power.message);
  const bool drive_wall = settings.wall_form == "drive_power";
  if (!drive_wall && !r.T0.ok) missing.push_back("wall T0: " + r.T0.message);
  if (drive_wall && !r.theta0_drive.ok) missing.push_back("wall Theta0: " + r.theta0_drive.message);
  if (!r.z0.ok) missing.push_back("wall z0: " + r.z0.message);
  if (settings.fit_temperature && !r.temperature_fit.ok)
    missing.push_back("temperature equation: " + r.temperature_fit.message);
  if (!missing.empty()) {
    cl.message = "not written: ";
    for (std::size_t i = 0; i < missing.size(); ++i) cl.message += (i ? "; " : "") + missing[i];
  } else {
    cl.ok = true;
    cl.F_form = crossover ? "power_crossover" : "log_quadratic";
    const Summary& col = crossover ? r.collapse_crossover : r.collapse;
    const Estimate alpha = col.estimate("alpha");
    cl.alpha = alpha.value;
    cl.alpha_error = alpha.error;
    if (crossover) {
      cl.F_prefactor = col.estimate("F_prefactor").value;
      cl.F_exponent_small = col.estimate("F_exponent_small").value;
      cl.F_exponent_large = col.estimate("F_exponent_large").value;
      cl.F_crossover_I = col.estimate("F_crossover_I").value;
    } else {
      for (std::size_t j = 0; j < 3; ++j) cl.F_coefficients[j] = col.estimate(fmt::format("c{}", j)).value;
    }
    cl.I_range = {col.number("I_min"), col.number("I_max")};
    if (settings.slip) {
      cl.has_slip = true;
      for (std::size_t j = 0; j < 3; ++j) {
        cl.slip_bottom[j] = r.slip_bottom.estimate(fmt::format("g{}", j)).value;
        cl.slip_top[j] = r.slip_top.estimate(fmt::format("g{}", j)).value;
      }
    }
    cl.c = source->theta_power.estimate("c").value;
    cl.c_error = source->theta_power.estimate("c").error;
    if (settings.fit_temperature) {
      cl.c = r.temperature_fit.estimate("c").value;
      cl.c_error = nan;
    }
    cl.b = source->theta_power.estimate("b").value;
    cl.b_error = source->theta_power.estimate("b").error;
    cl.wall_form = drive_wall ? "drive_power" : "velocity_power";
    if (drive_wall) {
      cl.theta0_prefactor = r.theta0_drive.estimate("prefactor").value;
      cl.theta0_prefactor_error = r.theta0_drive.estimate("prefactor").error;
      cl.theta0_gamma_exponent = r.theta0_drive.estimate("gamma_exponent").value;
      cl.theta0_gamma_exponent_error = r.theta0_drive.estimate("gamma_exponent").error;
      cl.theta0_amplitude_exponent = r.theta0_drive.estimate("amplitude_exponent").value;
      cl.theta0_amplitude_exponent_error = r.theta0_drive.estimate("amplitude_exponent").error;
    }
    cl.T0_prefactor = r.T0.estimate("prefactor").value;
    cl.T0_prefactor_error = r.T0.estimate("prefactor").error;
    cl.T0_exponent = r.T0.estimate("exponent").value;
    cl.T0_exponent_error = r.T0.estimate("exponent").error;
    cl.z0 = r.z0.estimate("mean").value;
    cl.z0_error = r.z0.estimate("mean").error;
    if (settings.fit_temperature) {
      cl.z0 = r.temperature_fit.estimate("z0").value;
      cl.z0_error = nan;
    }
  }
  r.notes.insert(r.notes.begin(), c.notes.begin(), c.notes.end());
  return r;
}

std::string format_closure(const Closure& cl, const std::string& campaign_dir) {
  const auto f = toml_double;
  std::string out;
  out += fmt::format("# Closure calibrated by `tremor collapse` ({}) from the campaign {}\n", version_string,
                     campaign_dir);
  out += fmt::format("# grain friction mu_g = {}; details in collapse.h5 / collapse.json (docs/collapse.md)\n",
                     cl.friction);
  const bool crossover = cl.F_form == "power_crossover";
  const bool drive_wall = cl.wall_form == "drive_power";
  const bool version_2 = crossover || cl.has_slip || drive_wall;
  // Version 1 unless a version-2 feature is used, so that older readers keep reading the rest.
  out += fmt::format("format = \"tremor-closure\"\nformat_version = {}\n\n", version_2 ? 2 : 1);
  if (crossover) {
    out += "[rheology]                 # mu = F(I) * Theta^(-alpha),  F = k I^s0 (1 + I/I_c)^(s1 - s0)\n";
    out += "form = \"power_crossover\"\n";
  } else {
    out += "[rheology]                 # mu = F(I) * Theta^(-alpha),  ln F = c0 + c1 ln I + c2 (ln I)^2\n";
    if (version_2) out += "form = \"log_quadratic\"\n";
  }
  // A value and its error; an error that was not determined (NaN) is left out, which the
  // reader takes as "not given" (a written nan would be refused).
  auto fitted = [&](const char* key, double value, double error) {
    std::string text = fmt::format("{} = {}\n", key, f(value));
    if (std::isfinite(error)) text += fmt::format("{}_error = {}\n", key, f(error));
    return text;
  };
  out += fitted("alpha", cl.alpha, cl.alpha_error);
  if (crossover)
    out += fmt::format("F_prefactor = {}\nF_exponent_small = {}\nF_exponent_large = {}\nF_crossover_I = {}\n",
                       f(cl.F_prefactor), f(cl.F_exponent_small), f(cl.F_exponent_large), f(cl.F_crossover_I));
  else
    out += fmt::format("F_coefficients = [{}, {}, {}]\n", f(cl.F_coefficients[0]), f(cl.F_coefficients[1]),
                       f(cl.F_coefficients[2]));
  out += fmt::format("I_range = [{}, {}]\n\n", f(cl.I_range[0]), f(cl.I_range[1]));
  out += "[source]                   # no-vibration homogeneous state: Theta = c I^b\n";
  out += fitted("c", cl.c, cl.c_error) + fitted("b", cl.b, cl.b_error) + "\n";
  if (drive_wall) {
    out += "[wall]                     # vibrating wall: Theta0 = k Gamma^m A~^q\n";
    out += "form = \"drive_power\"\n";
    out += fitted("theta0_prefactor", cl.theta0_prefactor, cl.theta0_prefactor_error);
    out += fitted("theta0_gamma_exponent", cl.theta0_gamma_exponent, cl.theta0_gamma_exponent_error);
    out += fitted("theta0_amplitude_exponent", cl.theta0_amplitude_exponent, cl.theta0_amplitude_exponent_error);
  } else {
    out += "[wall]                     # vibrating wall: T0 = k * ((A 2 pi f)^2)^s, Theta0 = rho T0 / p\n";
    out += fitted("T0_prefactor", cl.T0_prefactor, cl.T0_prefactor_error);
    out += fitted("T0_exponent", cl.T0_exponent, cl.T0_exponent_error);
  }
  out += fitted("z0", cl.z0, cl.z0_error);
  if (cl.has_slip) {
    out += "\n[slip]                     # u_s = I_s d sqrt(p/rho), ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(wall)\n";
    out += fmt::format("bottom = [{}, {}, {}]\ntop = [{}, {}, {}]\n", f(cl.slip_bottom[0]), f(cl.slip_bottom[1]),
                       f(cl.slip_bottom[2]), f(cl.slip_top[0]), f(cl.slip_top[1]), f(cl.slip_top[2]));
  }
  // Read by `tremor validate-model` (the points it checks by default); ignored by `tremor model`.
  out += "\n[provenance]\n";
  out += fmt::format("campaign = {}\n", toml_string(campaign_dir));
  out += fmt::format("friction = {}\n", toml_double(cl.friction));
  out += "held_out = [";
  for (std::size_t i = 0; i < cl.held_out.size(); ++i)
    out += fmt::format("{}{}", i ? ", " : "", toml_string(cl.held_out[i]));
  out += "]\n";
  return out;
}

int collapse_command(const CollapseCommand& command) {
  CollapseSettings settings = command.settings;
  settings.layers = parse_layer_choice(command.layers);
  std::vector<std::string> held_out;
  Campaign campaign = read_campaign(command.campaign_dir);
  if (!command.hold_out.empty()) campaign = without_points(campaign, command.hold_out, held_out);
  CollapseResult result = analyze_campaign(std::move(campaign), settings);
  result.closure.held_out = held_out;
  const fs::path dir(command.campaign_dir);
  const fs::path h5 = dir / "collapse.h5", json = dir / "collapse.json", closure = dir / "closure.toml";
  write_collapse_file(result, h5.string());
  const std::string json_text = format_collapse_json(result);
  files::write_atomically(json.string(), "JSON summary", [&](const std::string& tmp) {
    std::ofstream out(tmp);
    out << json_text;
    if (!out.flush()) throw std::runtime_error("write failed");
  });
  std::error_code ec;
  std::string closure_note;
  if (result.closure.ok) {
    const std::string text = format_closure(result.closure, command.campaign_dir);
    files::write_atomically(closure.string(), "closure", [&](const std::string& tmp) {
      std::ofstream out(tmp);
      out << text;
      if (!out.flush()) throw std::runtime_error("write failed");
    });
    closure_note = fmt::format("wrote {}", closure.string());
  } else {
    // A closure.toml of an earlier campaign state would no longer match collapse.h5.
    const bool removed = fs::remove(closure, ec);
    closure_note = fmt::format("closure.toml {}{}", result.closure.message,
                               removed ? " (the earlier closure.toml was removed)" : "");
  }
  std::FILE* notes = command.json ? stderr : stdout;
  if (command.json) {
    fmt::print("{}", json_text);
  } else {
    fmt::print("{}", format_collapse_table(result));
    fmt::print("wrote {} and {}\n", h5.string(), json.string());
  }
  fmt::print(notes, "{}\n", closure_note);
  std::fflush(stdout);
  if (!command.plot) return 0;

  return analysis::run_plot_script("plot_collapse.py", {h5.string(), dir.string()},
                                   "the figures collapse_fig*.png in " + dir.string(), notes);
}

}  // namespace tremor::collapse
