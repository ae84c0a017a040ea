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
#include "src/model/calibration.hpp"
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
    case LayerChoice::bulk:
      return "bulk";
    case LayerChoice::paper:
      return "paper";
    case LayerChoice::all:
      return "all";
  }
  return "?";
}

namespace {

bool positive(double v) { return std::isfinite(v) && v > 0; }

bool in_layers(const Record& r, LayerChoice choice) {
  switch (choice) {
    case LayerChoice::bulk:
      return r.bulk;
    case LayerChoice::paper:
      return r.paper;
    case LayerChoice::all:
      return r.bulk || r.paper;
  }
  return false;
}

// The friction analysed: the requested one (must exist), else the most common (ties: the
// one met first).
double choose_friction(const Campaign& c, double requested) {
  std::vector<std::pair<double, std::size_t>> counts;
  for (const RunInfo& run : c.runs) {
    auto it =
        std::find_if(counts.begin(), counts.end(), [&](const auto& e) { return same_value(e.first, run.friction); });
    if (it == counts.end())
      counts.emplace_back(run.friction, 1);
    else
      ++it->second;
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
// (given, fitted from `wall_guess`, or none for zero flux) and the Theta of its bulk layers.
struct TemperatureCase {
  std::size_t run = 0;  // index into the campaign's runs
  double height = 0;
  std::optional<double> wall_theta;
  bool fit_wall = false;  // the wall value is a free parameter (wall_theta is its start)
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

// Theta of the steady temperature equation with a prescribed source at the case's layers.
std::vector<double> temperature_at_layers(const TemperatureCase& tc, double z0, double c, double a,
                                          std::optional<double> wall_theta) {
  model::ClosureLaw law;
  law.z0 = z0;
  law.source_prefactor = c;
  law.source_exponent = a;
  model::ClosureProblem problem;
  problem.height = tc.height;
  problem.points = 61;  // h = H/60: the fit's discretisation error is far below the scatter
  problem.wall_theta = wall_theta;
  problem.prescribed_I = [&](double z) { return std::exp(interpolate_held(tc.I_z, tc.ln_I, z)); };
  const model::SteadySolution solution = model::solve_steady(law, problem);
  std::vector<double> theta;
  for (double z : tc.z) theta.push_back(interpolate_held(solution.z, solution.theta, z));
  return theta;
}

// Golden-section minimum of f on [lo, hi] (to 1e-4 in the argument).
double golden_minimum(double lo, double hi, const std::function<double(double)>& f) {
  const double ratio = 0.5 * (std::sqrt(5.0) - 1);
  double x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo), f1 = f(x1), f2 = f(x2);
  for (int k = 0; k < 60 && hi - lo > 1e-4; ++k) {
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
}

// Sum over the cases' bulk layers of ln^2(Theta_model / Theta_DEM) for (z0, c); +inf if a
// solve fails. `count` receives the number of layers; `wall_values` (if given) each case's
// wall value (NaN for zero flux). A fitted wall value costs no more solves: with I
// prescribed the equation is linear, so Theta = s + t g (t the wall value) follows from
// two solves, and t minimises the case's sum along that line (golden section in ln t over
// e^-6 .. e^6 times the start).
double temperature_cost(const std::vector<TemperatureCase>& cases, double z0, double c, double a, std::size_t& count,
                        std::vector<double>* wall_values = nullptr) {
  double sum = 0;
  count = 0;
  if (wall_values != nullptr) wall_values->assign(cases.size(), nan);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const TemperatureCase& tc = cases[i];
    try {
      if (tc.fit_wall) {
        const double t1 = *tc.wall_theta;
        const std::vector<double> theta1 = temperature_at_layers(tc, z0, c, a, t1);
        const std::vector<double> theta2 = temperature_at_layers(tc, z0, c, a, 2 * t1);
        std::vector<double> g(theta1.size()), s(theta1.size());
        for (std::size_t k = 0; k < theta1.size(); ++k) {
          g[k] = (theta2[k] - theta1[k]) / t1;
          s[k] = theta1[k] - t1 * g[k];
        }
        auto case_sum = [&](double ln_t) {
          double total = 0;
          for (std::size_t k = 0; k < g.size(); ++k) {
            const double theta = s[k] + std::exp(ln_t) * g[k];
            if (!(theta > 0)) return std::numeric_limits<double>::infinity();
            const double r = std::log(theta) - tc.ln_theta[k];
            total += r * r;
          }
          return total;
        };
        const double ln_t = golden_minimum(std::log(t1) - 6, std::log(t1) + 6, case_sum);
        const double best = case_sum(ln_t);
        if (!std::isfinite(best)) return std::numeric_limits<double>::infinity();
        sum += best;
        count += g.size();
        if (wall_values != nullptr) (*wall_values)[i] = std::exp(ln_t);
      } else {
        const std::vector<double> theta = temperature_at_layers(tc, z0, c, a, tc.wall_theta);
        for (std::size_t k = 0; k < theta.size(); ++k) {
          const double r = std::log(theta[k]) - tc.ln_theta[k];
          sum += r * r;
          ++count;
        }
        if (wall_values != nullptr && tc.wall_theta) (*wall_values)[i] = *tc.wall_theta;
      }
    } catch (const std::exception&) {
      return std::numeric_limits<double>::infinity();
    }
  }
  return std::isfinite(sum) ? sum : std::numeric_limits<double>::infinity();
}

// The (z0, c) that minimise temperature_cost: a 12 x 12 grid in ln z0 over [ln 0.3, ln 10]
// and ln c over [ln(c_source / 1000), ln(3 c_source)], then golden-section searches along
// each coordinate in turn (3 rounds) from the best node. `wall_values` receives each
// case's wall value at the optimum.
Summary fit_temperature_equation(const std::vector<TemperatureCase>& cases, double c_source, double a,
                                 std::vector<double>& wall_values) {
  Summary s;
  s.add("runs", static_cast<double>(cases.size()));
  wall_values.assign(cases.size(), nan);
  if (cases.size() < 3) {
    s.message = fmt::format("too few data: {} runs with Theta and I profiles (3 needed)", cases.size());
    return s;
  }
  std::size_t count = 0;
  auto cost = [&](double ln_z0, double ln_c) {
    return temperature_cost(cases, std::exp(ln_z0), std::exp(ln_c), a, count);
  };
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
  const double step_z = (z_hi - z_lo) / 11.0, step_c = (c_hi - c_lo) / 11.0;
  for (int round = 0; round < 3; ++round) {
    const double z_try = golden_minimum(std::max(z_lo, best_z - step_z), std::min(z_hi, best_z + step_z),
                                        [&](double lz) { return cost(lz, best_c); });
    if (const double v = cost(z_try, best_c); v < best) {
      best = v;
      best_z = z_try;
    }
    const double c_try = golden_minimum(std::max(c_lo, best_c - step_c), std::min(c_hi, best_c + step_c),
                                        [&](double lc) { return cost(best_z, lc); });
    if (const double v = cost(best_z, c_try); v < best) {
      best = v;
      best_c = c_try;
    }
  }
  temperature_cost(cases, std::exp(best_z), std::exp(best_c), a, count, &wall_values);
  std::size_t fitted_walls = 0;
  for (const TemperatureCase& tc : cases) fitted_walls += tc.fit_wall ? 1 : 0;
  s.ok = true;
  s.add("z0", Estimate{std::exp(best_z), nan});
  s.add("c", Estimate{std::exp(best_c), nan});
  s.add("a", a);
  s.add("layers", static_cast<double>(count));
  s.add("rms", std::sqrt(best / static_cast<double>(count)));
  s.add("c_source", c_source);
  s.add("c_lower_bound", c_source / 1000);
  s.add("fitted_wall_values", static_cast<double>(fitted_walls));
  s.message = std::exp(best_c) <= 1.01 * c_source / 1000 ? "c at the lower end of its search range" : "";
  return s;
}

// Theta0 = k Gamma^m A~^q by unweighted least squares in logs (4 runs needed): a power law
// in the two dimensionless drive parameters, for wall temperatures that do not follow
// (A 2 pi f)^2 = Gamma A p / (rho d) alone.
Summary fit_drive_power(const std::vector<double>& ln_gamma, const std::vector<double>& ln_amplitude,
                        const std::vector<double>& ln_theta0) {
  Summary s;
  if (ln_theta0.size() < 4) {
    s.message = fmt::format("too few data: {} vibrated runs with a wall value (4 needed)", ln_theta0.size());
    return s;
  }
  const analysis::FitResult fit = analysis::weighted_least_squares(
      {std::vector<double>(ln_theta0.size(), 1.0), ln_gamma, ln_amplitude}, ln_theta0, {}, {"ln_k", "m", "q"});
  if (!fit.ok) {
    s.message = "least squares failed: " + fit.message;
    return s;
  }
  s.ok = true;
  const double k = std::exp(fit.values[0]);
  s.add("prefactor", Estimate{k, k * fit.error(0)});
  s.add("gamma_exponent", Estimate{fit.values[1], fit.error(1)});
  s.add("amplitude_exponent", Estimate{fit.values[2], fit.error(2)});
  s.add("points", static_cast<double>(ln_theta0.size()));
  s.add("rms", std::sqrt(fit.chi2 / static_cast<double>(ln_theta0.size())));
  return s;
}

// The wall values of one choice (Theta0 of some fit, or a measured layer) over the vibrated
// runs of the analysed friction with Gamma >= wall_gamma_min: the inputs of both wall relations.
struct WallValues {
  std::vector<double> x;     // (A 2 pi f)^2
  std::vector<Estimate> T0;  // Theta0 p / rho
  std::vector<double> ln_gamma, ln_amplitude, ln_theta0;
  void add(const RunInfo& run, Estimate theta0) {
    if (!positive(theta0.value) || !positive(run.T0_reference)) return;
    const double scale = run.pressure / run.density;
    x.push_back(run.T0_reference);
    T0.push_back(Estimate{theta0.value * scale, theta0.error * scale});
    ln_gamma.push_back(std::log(run.gamma));
    ln_amplitude.push_back(std::log(run.amplitude));  // A~ = A/d, d = 1
    ln_theta0.push_back(std::log(theta0.value));
  }
};

bool in_wall_set(const RunInfo& run, double friction, double wall_gamma_min) {
  return run.vibrated && same_value(run.friction, friction) && run.gamma >= wall_gamma_min * (1 - 1e-9);
}

// z0 = k Gamma^m A~^q: each vibrated case's own decay length of the temperature equation at
// the fitted c (golden section in ln z0 over [0.3, 10] d, its wall value as in the fit),
// then ln z0 regressed on ln Gamma and ln A~ over the runs with Gamma >= wall_gamma_min.
void fit_decay_lengths(CollapseResult& r, const std::vector<TemperatureCase>& cases, double c, double a) {
  std::vector<double> ln_gamma, ln_amplitude, ln_z0;
  for (const TemperatureCase& tc : cases) {
    const RunInfo& run = r.campaign.runs[tc.run];
    if (!run.vibrated) continue;
    const std::vector<TemperatureCase> one{tc};
    std::size_t count = 0;
    auto cost = [&](double ln_z) { return temperature_cost(one, std::exp(ln_z), c, a, count); };
    const double ln_z = golden_minimum(std::log(0.3), std::log(10.0), cost);
    if (!std::isfinite(cost(ln_z))) continue;
    r.z0_equation[tc.run] = std::exp(ln_z);
    if (!in_wall_set(run, r.friction, r.settings.wall_gamma_min)) continue;
    ln_gamma.push_back(std::log(run.gamma));
    ln_amplitude.push_back(std::log(run.amplitude));
    ln_z0.push_back(ln_z);
  }
  r.z0_drive = fit_drive_power(ln_gamma, ln_amplitude, ln_z0);
  r.z0_drive.message =
      r.z0_drive.ok ? fmt::format("each run's z0 at the temperature fit's c = {}", c) : r.z0_drive.message;
}

// The wall fits again with Theta0 and z0 from the exponential fit of Theta(z) over each of
// settings.theta0_ranges, and with the wall layer's measured Theta as Theta0: how much the
// wall relation and z0 owe to the extrapolation and its range.
void wall_sensitivity(CollapseResult& r) {
  const Campaign& c = r.campaign;
  const CollapseSettings& settings = r.settings;
  const std::size_t n_ranges = settings.theta0_ranges.size();
  r.theta0_by_range.assign(c.runs.size(), std::vector<double>(n_ranges, nan));
  r.z0_by_range.assign(c.runs.size(), std::vector<double>(n_ranges, nan));
  std::vector<double> z_min, z_max, runs, s, s_error, m, m_error, q, q_error, drive_rms, z0_mean, z0_error, z0_spread;
  for (std::size_t j = 0; j < n_ranges; ++j) {
    const auto [lo, hi] = settings.theta0_ranges[j];
    WallValues walls;
    std::vector<double> z0_values;
    for (std::size_t i = 0; i < c.runs.size(); ++i) {
      const RunInfo& run = c.runs[i];
      if (!run.vibrated || !same_value(run.friction, r.friction)) continue;
      const RunInfo::Layers& l = run.layers;
      std::vector<double> z, theta, sigma;
      for (std::size_t k = 0; k < l.z.size(); ++k)
        if (l.z[k] >= lo - 1e-9 && l.z[k] <= hi + 1e-9 && std::isfinite(l.theta[k])) {
          z.push_back(l.z[k]);
          theta.push_back(l.theta[k]);
          sigma.push_back(l.theta_error[k]);
        }
      const analysis::FitResult fit = analysis::fit_exponential(z, theta, sigma);
      if (!fit.ok || !positive(fit.value(1))) continue;
      r.theta0_by_range[i][j] = fit.value(0);
      r.z0_by_range[i][j] = fit.value(1);
      if (in_wall_set(run, r.friction, settings.wall_gamma_min)) walls.add(run, fit.estimate(0));
      if (run.gamma >= settings.gamma_min * (1 - 1e-9)) z0_values.push_back(fit.value(1));
    }
    const Summary T0 = fit_power_law_xy(walls.x, walls.T0);
    const Summary drive = fit_drive_power(walls.ln_gamma, walls.ln_amplitude, walls.ln_theta0);
    const Summary z0 = mean_summary(z0_values);
    z_min.push_back(lo);
    z_max.push_back(hi);
    runs.push_back(static_cast<double>(walls.x.size()));
    s.push_back(T0.estimate("exponent").value);
    s_error.push_back(T0.estimate("exponent").error);
    m.push_back(drive.estimate("gamma_exponent").value);
    m_error.push_back(drive.estimate("gamma_exponent").error);
    q.push_back(drive.estimate("amplitude_exponent").value);
    q_error.push_back(drive.estimate("amplitude_exponent").error);
    drive_rms.push_back(drive.number("rms"));
    z0_mean.push_back(z0.estimate("mean").value);
    z0_error.push_back(z0.estimate("mean").error);
    z0_spread.push_back(z0.number("spread"));
  }
  Summary& sr = r.theta0_ranges;
  sr.ok = n_ranges > 0;
  sr.message = sr.ok ? fmt::format("z0 means over the vibrated runs with Gamma >= {}; wall relations over Gamma >= {}",
                                   settings.gamma_min, settings.wall_gamma_min)
                     : "no ranges";
  for (auto& [name, v] :
       std::vector<std::pair<const char*, std::vector<double>*>>{{"z_min", &z_min},
                                                                 {"z_max", &z_max},
                                                                 {"runs", &runs},
                                                                 {"T0_exponent", &s},
                                                                 {"T0_exponent_error", &s_error},
                                                                 {"gamma_exponent", &m},
                                                                 {"gamma_exponent_error", &m_error},
                                                                 {"amplitude_exponent", &q},
                                                                 {"amplitude_exponent_error", &q_error},
                                                                 {"drive_rms", &drive_rms},
                                                                 {"z0_mean", &z0_mean},
                                                                 {"z0_mean_error", &z0_error},
                                                                 {"z0_spread", &z0_spread}})
    sr.add(name, *v);

  // The wall layer's Theta in place of Theta0.
  WallValues walls;
  std::vector<double> ln_ratio;
  for (const RunInfo& run : c.runs) {
    if (!in_wall_set(run, r.friction, settings.wall_gamma_min)) continue;
    walls.add(run, run.theta_wall_layer);
    if (run.exponential_ok && positive(run.theta0.value) && positive(run.theta_wall_layer.value))
      ln_ratio.push_back(std::log(run.theta_wall_layer.value / run.theta0.value));
  }
  const Summary T0 = fit_power_law_xy(walls.x, walls.T0);
  const Summary drive = fit_drive_power(walls.ln_gamma, walls.ln_amplitude, walls.ln_theta0);
  Summary& sw = r.theta0_wall_layer;
  sw.ok = T0.ok || drive.ok;
  sw.message = sw.ok ? "" : T0.message;
  sw.add("points", static_cast<double>(walls.x.size()));
  sw.add("exponent", T0.estimate("exponent"));
  sw.add("prefactor", T0.estimate("prefactor"));
  sw.add("gamma_exponent", drive.estimate("gamma_exponent"));
  sw.add("amplitude_exponent", drive.estimate("amplitude_exponent"));
  sw.add("drive_rms", drive.number("rms"));
  const Summary ratio = mean_summary(ln_ratio);
  sw.add("ratio_to_theta0_geometric_mean", ratio.ok ? std::exp(ratio.estimate("mean").value) : nan);
  sw.add("ratio_to_theta0_min", ratio.ok ? std::exp(ratio.number("min")) : nan);
  sw.add("ratio_to_theta0_max", ratio.ok ? std::exp(ratio.number("max")) : nan);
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
    if (!run.vibrated &&
        std::none_of(frictions.begin(), frictions.end(), [&](double f) { return same_value(f, run.friction); }))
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

  const FrictionFits* source = nullptr;
  for (const FrictionFits& f : r.no_vibration)
    if (same_value(f.friction, r.friction)) source = &f;

  // The temperature equation fitted to the runs' Theta(z) (before the wall relations, which
  // use its wall values with --fit-wall-values).
  if (settings.wall_values != "exponential" && settings.wall_values != "layer" && settings.wall_values != "fitted")
    throw ConfigError(fmt::format("--wall-values {}: expected exponential, layer or fitted", settings.wall_values));
  if (settings.wall_values == "fitted" && !settings.fit_temperature)
    throw ConfigError("--wall-values fitted needs --fit-temperature (the wall values are fitted with z0 and c)");
  const bool fit_wall_values = settings.wall_values == "fitted";
  if (settings.z0_form != "constant" && settings.z0_form != "drive_power")
    throw ConfigError(fmt::format("--z0-form {}: expected constant or drive_power", settings.z0_form));
  if (settings.z0_form == "drive_power" && !settings.fit_temperature)
    throw ConfigError("--z0-form drive_power needs --fit-temperature (each run's z0 is fitted with the equation's c)");
  // The wall value of each vibrated run of the analysed friction, before any fit ("fitted":
  // filled in by the temperature fit below).
  r.theta0_equation.assign(c.runs.size(), nan);
  r.z0_equation.assign(c.runs.size(), nan);
  r.wall_value.assign(c.runs.size(), nan);
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    const RunInfo& run = c.runs[i];
    if (!run.vibrated || !same_value(run.friction, r.friction)) continue;
    if (settings.wall_values == "exponential" && run.exponential_ok && positive(run.theta0.value))
      r.wall_value[i] = run.theta0.value;
    if (settings.wall_values == "layer" && positive(run.theta_wall_layer.value))
      r.wall_value[i] = run.theta_wall_layer.value;
  }
  if (settings.fit_temperature) {
    if (source == nullptr || !source->theta_power.ok) {
      r.temperature_fit.message = "needs the no-vibration source fit (c, b) of the analysed friction";
    } else {
      std::vector<TemperatureCase> cases;
      for (std::size_t i = 0; i < c.runs.size(); ++i) {
        const RunInfo& run = c.runs[i];
        if (!same_value(run.friction, r.friction) || !positive(run.gap.value)) continue;
        TemperatureCase tc;
        tc.run = i;
        tc.height = run.gap.value;
        if (run.vibrated) {
          if (fit_wall_values) {
            // The start of the fitted wall value: the extrapolation, else the wall layer's Theta.
            const bool exponential = run.exponential_ok && positive(run.theta0.value);
            const double start = exponential ? run.theta0.value : run.theta_wall_layer.value;
            if (!positive(start)) continue;
            tc.wall_theta = start;
            tc.fit_wall = true;
          } else {
            if (!positive(r.wall_value[i])) continue;
            tc.wall_theta = r.wall_value[i];
          }
        }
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
      std::vector<double> wall_values;
      r.temperature_fit = fit_temperature_equation(cases, source->theta_power.estimate("c").value,
                                                   source->theta_power.estimate("b").value, wall_values);
      if (fit_wall_values && r.temperature_fit.ok)
        for (std::size_t i = 0; i < cases.size(); ++i)
          if (cases[i].fit_wall) r.theta0_equation[cases[i].run] = r.wall_value[cases[i].run] = wall_values[i];
      if (settings.z0_form == "drive_power" && r.temperature_fit.ok)
        fit_decay_lengths(r, cases, r.temperature_fit.estimate("c").value, r.temperature_fit.number("a"));
    }
  }
  if (settings.z0_form == "drive_power" && !r.temperature_fit.ok && r.z0_drive.message.empty())
    r.z0_drive.message = "needs the temperature fit: " + r.temperature_fit.message;

  // The vibrating wall: T0 against (A 2 pi f)^2 and Theta0 against (Gamma, A~), from the
  // chosen wall values; z0 against the run parameters.
  WallValues walls;
  std::vector<double> z0_all, z0_all_error, gamma_all;
  std::vector<const RunInfo*> z0_runs;
  std::size_t failed = 0;
  std::string failed_example;
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    const RunInfo& run = c.runs[i];
    if (!run.vibrated || !same_value(run.friction, r.friction)) continue;
    if (in_wall_set(run, r.friction, settings.wall_gamma_min)) {
      // The exponential fit's Theta0 carries its error (the weights of the T0 fit).
      const bool exponential = settings.wall_values == "exponential";
      walls.add(run, exponential ? run.theta0 : Estimate{r.wall_value[i], nan});
    }
    if (!run.exponential_ok) {
      ++failed;
      if (failed_example.empty()) failed_example = fmt::format("point {}: {}", run.point, run.exponential_message);
      continue;
    }
    if (positive(run.z0.value)) {
      z0_runs.push_back(&run);
      z0_all.push_back(run.z0.value);
      z0_all_error.push_back(run.z0.error);
      gamma_all.push_back(run.gamma);
    }
  }
  if (failed > 0)
    r.notes.push_back(
        fmt::format("{} vibrated run(s) without an ok exponential fit of Theta(z), not used for z0{} "
                    "(e.g. {})",
                    failed, settings.wall_values == "exponential" ? " and T0" : "", failed_example));
  r.T0 = fit_power_law_xy(walls.x, walls.T0);
  r.theta0_drive = fit_drive_power(walls.ln_gamma, walls.ln_amplitude, walls.ln_theta0);
  if (settings.wall_values != "exponential") {
    const std::string why = settings.wall_values == "layer"
                                ? "wall values: the layer next to the wall (--wall-values layer)"
                                : "wall values of the temperature equation (--wall-values fitted)";
    r.T0.message = r.T0.ok ? why : r.T0.message;
    r.theta0_drive.message = r.theta0_drive.ok ? why : r.theta0_drive.message;
  }
  if (std::isfinite(settings.T0_exponent) && r.T0.ok) {
    // The exponent held (the paper: T0 parallel to A^2 (2 pi f)^2, s = 1): the prefactor is
    // the geometric mean of T0 / x^s, its error the spread over sqrt(n).
    std::vector<double> ln_k;
    for (std::size_t i = 0; i < walls.x.size(); ++i)
      ln_k.push_back(std::log(walls.T0[i].value) - settings.T0_exponent * std::log(walls.x[i]));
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
  wall_sensitivity(r);

  // The wall slip, one value per run of the analysed friction: the grains of the layer next to
  // each wall (the first and last occupied layers inside the gap) slide by u_s = I_s d sqrt(p/rho).
  // The bottom law's Theta is the one the closure will give it, Theta(0): a vibrated run's
  // wall value, else (no vibration: the homogeneous state) the layer's Theta.
  {
    std::vector<double> bottom, top, mu, theta_bottom, theta_top;
    std::vector<double> bottom_v, mu_v, theta_v, gamma_v;  // the vibrated runs
    for (std::size_t i = 0; i < c.runs.size(); ++i) {
      const RunInfo& run = c.runs[i];
      if (!same_value(run.friction, r.friction) || !positive(run.pressure) || !positive(run.gap.value)) continue;
      const RunInfo::Layers& l = run.layers;
      std::vector<std::size_t> inside;
      for (std::size_t k = 0; k < l.z.size(); ++k) {
        const bool occupied = !std::isfinite(l.count[k]) || l.count[k] > 0;
        const bool in_gap = l.z[k] >= -1e-9 && l.z[k] <= run.gap.value + 1e-9;
        if (in_gap && occupied && std::isfinite(l.u_x[k])) inside.push_back(k);
      }
      if (inside.size() < 2) continue;
      if (run.vibrated && !positive(r.wall_value[i])) continue;
      const std::size_t k0 = inside.front(), k1 = inside.back();
      const double sqrt_p = std::sqrt(run.pressure / run.density);
      bottom.push_back(l.u_x[k0] / sqrt_p);
      top.push_back((run.wall_speed - l.u_x[k1]) / sqrt_p);
      mu.push_back(run.mu_wall.value);
      theta_bottom.push_back(run.vibrated ? r.wall_value[i] : l.theta[k0]);
      theta_top.push_back(l.theta[k1]);
      if (run.vibrated) {
        bottom_v.push_back(bottom.back());
        mu_v.push_back(mu.back());
        theta_v.push_back(theta_bottom.back());
        gamma_v.push_back(run.gamma);
      }
    }
    r.slip_bottom = fit_slip(bottom, mu, theta_bottom);
    r.slip_top = fit_slip(top, mu, theta_top);
    // Vibrated and unvibrated runs slip differently (the vibration breaks contacts at the wall
    // at a rate set by Gamma): the vibrated runs' own law.
    r.slip_bottom_vibrated = fit_slip(bottom_v, mu_v, theta_v, &gamma_v);
    r.slip_bottom.message = fmt::format("bottom Theta: the {} wall value of vibrated runs", settings.wall_values) +
                            (r.slip_bottom.message.empty() ? "" : "; " + r.slip_bottom.message);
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
    auto value = [&](const Record& rec) { return f.name == "a_c" ? rec.a_c : f.name == "a_n" ? rec.a_n : rec.a_t; };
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
  std::vector<std::string> missing;
  const bool crossover = settings.F_form == "power_crossover";
  if (!crossover && !r.collapse.ok) missing.push_back("collapse: " + r.collapse.message);
  if (crossover && !r.collapse_crossover.ok)
    missing.push_back("power-crossover collapse: " + r.collapse_crossover.message);
  if (settings.slip && !r.slip_bottom.ok) missing.push_back("bottom slip: " + r.slip_bottom.message);
  if (settings.slip && !r.slip_top.ok) missing.push_back("top slip: " + r.slip_top.message);
  if (settings.slip_vibrated && !settings.slip)
    throw ConfigError("--slip-vibrated needs --slip (the law without vibration stays the slip.bottom of [slip])");
  if (settings.slip_vibrated && !r.slip_bottom_vibrated.ok)
    missing.push_back("bottom slip of the vibrated runs: " + r.slip_bottom_vibrated.message);
  if (source == nullptr)
    missing.push_back(fmt::format("source: no no-vibration run with mu_g = {}", r.friction));
  else if (!source->theta_power.ok)
    missing.push_back("source: " + source->theta_power.message);
  const bool drive_wall = settings.wall_form == "drive_power";
  if (!drive_wall && !r.T0.ok) missing.push_back("wall T0: " + r.T0.message);
  if (drive_wall && !r.theta0_drive.ok) missing.push_back("wall Theta0: " + r.theta0_drive.message);
  if (!r.z0.ok) missing.push_back("wall z0: " + r.z0.message);
  if (settings.fit_temperature && !r.temperature_fit.ok)
    missing.push_back("temperature equation: " + r.temperature_fit.message);
  if (settings.z0_form == "drive_power" && !r.z0_drive.ok) missing.push_back("z0 drive power: " + r.z0_drive.message);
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
      if (settings.slip_vibrated) {
        cl.has_slip_vibrated = true;
        for (std::size_t j = 0; j < 4; ++j)
          cl.slip_bottom_vibrated[j] = r.slip_bottom_vibrated.estimate(fmt::format("g{}", j)).value;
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
    if (settings.z0_form == "drive_power") {
      cl.has_z0_drive = true;
      cl.z0 = r.z0_drive.estimate("prefactor").value;
      cl.z0_error = r.z0_drive.estimate("prefactor").error;
      cl.z0_gamma_exponent = r.z0_drive.estimate("gamma_exponent").value;
      cl.z0_amplitude_exponent = r.z0_drive.estimate("amplitude_exponent").value;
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
  const bool version_2 = crossover || cl.has_slip || drive_wall || cl.has_z0_drive;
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
  if (cl.has_z0_drive) {
    out += "# decay length of a vibrated point: z0 Gamma^z0_gamma_exponent A~^z0_amplitude_exponent\n";
    out += fitted("z0", cl.z0, cl.z0_error);
    out += fmt::format("z0_gamma_exponent = {}\nz0_amplitude_exponent = {}\n", f(cl.z0_gamma_exponent),
                       f(cl.z0_amplitude_exponent));
  } else {
    out += fitted("z0", cl.z0, cl.z0_error);
  }
  if (cl.has_slip) {
    out += "\n[slip]                     # u_s = I_s d sqrt(p/rho), ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(wall)\n";
    out += fmt::format("bottom = [{}, {}, {}]\ntop = [{}, {}, {}]\n", f(cl.slip_bottom[0]), f(cl.slip_bottom[1]),
                       f(cl.slip_bottom[2]), f(cl.slip_top[0]), f(cl.slip_top[1]), f(cl.slip_top[2]));
    if (cl.has_slip_vibrated)
      out += fmt::format(
          "# at a vibrated point: ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(0) + g3 ln Gamma\n"
          "bottom_vibrated = [{}, {}, {}, {}]\n",
          f(cl.slip_bottom_vibrated[0]), f(cl.slip_bottom_vibrated[1]), f(cl.slip_bottom_vibrated[2]),
          f(cl.slip_bottom_vibrated[3]));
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

std::array<double, 2> parse_theta0_range(const std::string& text) {
  const std::size_t colon = text.find(':');
  auto number = [&](const std::string& part, double& value) {
    std::size_t used = 0;
    try {
      value = std::stod(part, &used);
    } catch (const std::exception&) {
      return false;
    }
    return used == part.size() && std::isfinite(value);
  };
  double lo = nan, hi = nan;
  if (colon == std::string::npos || !number(text.substr(0, colon), lo) || !number(text.substr(colon + 1), hi) ||
      !(lo < hi))
    throw ConfigError(fmt::format("--theta0-ranges {}: expected ZMIN:ZMAX with numbers ZMIN < ZMAX (e.g. 2:8)", text));
  return {lo, hi};
}

int collapse_command(const CollapseCommand& command) {
  CollapseSettings settings = command.settings;
  settings.layers = parse_layer_choice(command.layers);
  if (!command.theta0_ranges.empty()) {
    settings.theta0_ranges.clear();
    for (const std::string& text : command.theta0_ranges) settings.theta0_ranges.push_back(parse_theta0_range(text));
  }
  std::vector<std::string> held_out;
  Campaign campaign = read_campaign(command.campaign_dir);
  if (!command.hold_out.empty()) campaign = without_points(campaign, command.hold_out, held_out);
  CollapseResult result = analyze_campaign(std::move(campaign), settings);
  result.closure.held_out = held_out;
  const fs::path dir(command.campaign_dir);
  const fs::path h5 = dir / "collapse.h5", json = dir / "collapse.json", closure = dir / "closure.toml";
  std::string closure_text;
  if (result.closure.ok) {
    closure_text = format_closure(result.closure, command.campaign_dir);
    // What `tremor model` and validate-model would refuse (a fitted exponent of the wrong
    // sign, say) is not written: the reason goes where a missing fit's reason goes.
    try {
      model::parse_calibration(closure_text, closure.string());
    } catch (const ConfigError& e) {
      result.closure.ok = false;
      result.closure.message =
          fmt::format("not written: the fitted closure is not a usable calibration ({})", e.what());
    }
  }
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
    const std::string& text = closure_text;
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
