// Fits of `tremor collapse`; equations in docs/collapse.md.
#include "src/collapse/fits.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/analysis/statistics.hpp"

namespace tremor::collapse {

using analysis::FitResult;
using analysis::weighted_least_squares;

Estimate Summary::estimate(const std::string& name) const {
  for (const auto& [n, e] : estimates)
    if (n == name) return e;
  return {};
}

double Summary::number(const std::string& name) const {
  for (const auto& [n, v] : numbers)
    if (n == name) return v;
  return nan;
}

std::vector<double> Summary::array(const std::string& name) const {
  for (const auto& [n, v] : arrays)
    if (n == name) return v;
  return {};
}

bool same_value(double a, double b) {
  if (a == b) return true;
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

namespace {

std::size_t distinct(const std::vector<std::size_t>& labels) {
  return std::set<std::size_t>(labels.begin(), labels.end()).size();
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? nan : s / static_cast<double>(v.size());
}

// Sample standard deviation (1/(n-1)); NaN for n < 2.
double std_of(const std::vector<double>& v) {
  if (v.size() < 2) return nan;
  const double m = mean_of(v);
  double ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

std::vector<std::vector<double>> power_basis(const std::vector<double>& u, int degree) {
  std::vector<std::vector<double>> basis(static_cast<std::size_t>(degree + 1), std::vector<double>(u.size(), 1.0));
  for (std::size_t j = 1; j < basis.size(); ++j)
    for (std::size_t i = 0; i < u.size(); ++i) basis[j][i] = basis[j - 1][i] * u[i];
  return basis;
}

std::vector<std::string> coefficient_names(int degree) {
  std::vector<std::string> names;
  for (int j = 0; j <= degree; ++j) names.push_back(fmt::format("c{}", j));
  return names;
}

bool positive_finite(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

Summary fit_log_polynomial(const std::vector<Estimate>& x, const std::vector<Estimate>& y,
                           const std::vector<std::size_t>& run, int degree) {
  Summary s;
  std::vector<double> u, su, v, sv;
  std::vector<std::size_t> runs;
  for (std::size_t i = 0; i < std::min({x.size(), y.size(), run.size()}); ++i) {
    if (!positive_finite(x[i].value) || !positive_finite(y[i].value)) continue;
    u.push_back(std::log(x[i].value));
    su.push_back(std::isfinite(x[i].error) ? std::abs(x[i].error) / x[i].value : 0.0);
    v.push_back(std::log(y[i].value));
    sv.push_back(y[i].error / y[i].value);
    runs.push_back(run[i]);
  }
  const std::size_t n = u.size(), n_runs = distinct(runs);
  const auto params = static_cast<std::size_t>(degree + 1);
  s.add("points", static_cast<double>(n));
  s.add("runs", static_cast<double>(n_runs));
  if (n_runs < params || n < params + 1) {
    s.message = fmt::format(
        "too few data: {} points from {} runs (x, y > 0); a degree-{} fit in log space needs "
        "{} runs and {} points",
        n, n_runs, degree, params, params + 1);
    return s;
  }
  const std::vector<std::vector<double>> basis = power_basis(u, degree);
  const std::vector<std::string> names = coefficient_names(degree);
  FitResult fit = weighted_least_squares(basis, v, {}, names);
  if (fit.ok && analysis::usable_weights(sv, n)) {
    // Effective variance: the x error enters through the local slope of the fit.
    for (int iteration = 0; iteration < 5; ++iteration) {
      std::vector<double> sigma(n);
      for (std::size_t i = 0; i < n; ++i) {
        double slope = 0, power = 1;
        for (std::size_t j = 1; j < params; ++j) {
          slope += static_cast<double>(j) * fit.values[j] * power;
          power *= u[i];
        }
        sigma[i] = std::sqrt(sv[i] * sv[i] + slope * slope * su[i] * su[i]);
      }
      const FitResult next = weighted_least_squares(basis, v, sigma, names);
      if (!next.ok) break;
      fit = next;
    }
  }
  if (!fit.ok) {
    s.message = "least squares failed: " + fit.message;
    return s;
  }
  const double scale = fit.weighted && fit.dof > 0 ? std::max(1.0, std::sqrt(fit.chi2 / fit.dof)) : 1.0;
  std::vector<double> cov = fit.covariance;
  for (double& c : cov) c *= scale * scale;
  auto error = [&](std::size_t j) { return std::sqrt(cov[j * params + j]); };
  if (degree == 1) {
    const double c = std::exp(fit.values[0]);
    s.add("c", Estimate{c, c * error(0)});
    s.add("b", Estimate{fit.values[1], error(1)});
    s.add("ln_c", Estimate{fit.values[0], error(0)});
  } else {
    for (std::size_t j = 0; j < params; ++j) s.add(names[j], Estimate{fit.values[j], error(j)});
  }
  s.add("chi2", fit.chi2);
  s.add("dof", static_cast<double>(fit.dof));
  s.add("weighted", fit.weighted ? 1.0 : 0.0);
  s.add("error_scale", scale);
  s.add("x_min", std::exp(*std::min_element(u.begin(), u.end())));
  s.add("x_max", std::exp(*std::max_element(u.begin(), u.end())));
  s.add("covariance", cov);
  s.ok = true;
  return s;
}

namespace {

std::vector<std::vector<double>> quadratic_basis(const std::vector<double>& ln_I) { return power_basis(ln_I, 2); }

// The joint least squares ln q = c0 + c1 x + c2 x^2 - alpha ln Theta (unweighted).
FitResult joint_fit(const CollapseData& d) {
  std::vector<std::vector<double>> basis = quadratic_basis(d.ln_I);
  std::vector<double> minus_theta(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) minus_theta[i] = -d.ln_theta[i];
  basis.push_back(std::move(minus_theta));
  return weighted_least_squares(basis, d.ln_q, {}, {"c0", "c1", "c2", "alpha"});
}

CollapseData subset(const CollapseData& d, const std::vector<std::size_t>& rows) {
  CollapseData out;
  for (std::size_t i : rows) {
    out.ln_I.push_back(d.ln_I[i]);
    out.ln_q.push_back(d.ln_q[i]);
    out.ln_theta.push_back(d.ln_theta[i]);
    out.run.push_back(d.run[i]);
    out.vibrated.push_back(d.vibrated[i]);
  }
  return out;
}

}  // namespace

double collapse_scatter(const CollapseData& d, double alpha) {
  if (d.size() < 4) return nan;
  std::vector<double> y(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) y[i] = d.ln_q[i] + alpha * d.ln_theta[i];
  const FitResult fit = weighted_least_squares(quadratic_basis(d.ln_I), y, {}, {"c0", "c1", "c2"});
  return fit.ok ? std::sqrt(fit.chi2 / static_cast<double>(d.size())) : nan;
}

Summary fit_collapse(const CollapseData& d, const CollapseOptions& options) {
  Summary s;
  const std::size_t n = d.size(), n_runs = distinct(d.run);
  s.add("points", static_cast<double>(n));
  s.add("runs", static_cast<double>(n_runs));
  if (n < 6 || n_runs < 3) {
    s.message = fmt::format("too few data: {} points from {} runs; the collapse needs 6 points from 3 runs", n, n_runs);
    return s;
  }
  // Is Theta independent enough of I? Regress ln Theta on the quadratic in ln I.
  const FitResult theta_on_I = weighted_least_squares(quadratic_basis(d.ln_I), d.ln_theta, {}, {"c0", "c1", "c2"});
  const double m = mean_of(d.ln_theta);
  double total = 0;
  for (double t : d.ln_theta) total += (t - m) * (t - m);
  const double independent = theta_on_I.ok && total > 0 ? std::sqrt(theta_on_I.chi2 / total) : 0.0;
  s.add("theta_independent_fraction", independent);
  if (d.vibrated.size() != n) throw std::logic_error("fit_collapse: CollapseData.vibrated has the wrong size");
  std::set<std::size_t> vibrated_runs;
  for (std::size_t i = 0; i < n; ++i)
    if (d.vibrated[i]) vibrated_runs.insert(d.run[i]);
  s.add("vibrated_runs", static_cast<double>(vibrated_runs.size()));
  if (vibrated_runs.size() < 2) {
    // Without vibration Theta = c I^b up to noise: a fitted alpha would only fit the noise.
    s.message = fmt::format(
        "{} vibrated run(s) among the {} runs of the collapse: alpha is not determined (vibrated runs are needed, "
        "at least 2)",
        vibrated_runs.size(), n_runs);
    return s;
  }
  if (!(independent > 0.01)) {
    s.message = fmt::format(
        "ln Theta is (nearly) a smooth function of ln I in these data (its part independent of I is {:.3g} of its "
        "spread): alpha is not determined (vibrated runs are needed)",
        independent);
    return s;
  }
  const FitResult fit = joint_fit(d);
  if (!fit.ok) {
    s.message = "least squares failed: " + fit.message;
    return s;
  }
  const double alpha = fit.values[3];
  const Estimate alpha_ls{alpha, fit.error(3)};
  std::vector<double> coefficients{fit.values[0], fit.values[1], fit.values[2]};
  std::vector<double> coefficient_errors{fit.error(0), fit.error(1), fit.error(2)};
  Estimate alpha_estimate = alpha_ls;
  std::string error_method = "least squares";

  // Bootstrap over runs: records of one run share its systematic deviations.
  std::size_t replicas_used = 0;
  if (options.bootstrap > 0 && n_runs >= 3) {
    std::map<std::size_t, std::vector<std::size_t>> rows_of_run;
    for (std::size_t i = 0; i < n; ++i) rows_of_run[d.run[i]].push_back(i);
    std::vector<const std::vector<std::size_t>*> groups;
    for (const auto& [label, rows] : rows_of_run) groups.push_back(&rows);
    std::mt19937_64 rng(options.seed);
    std::vector<std::vector<double>> samples(4);
    for (std::size_t b = 0; b < options.bootstrap; ++b) {
      std::vector<std::size_t> rows;
      std::set<std::size_t> drawn;
      for (std::size_t k = 0; k < groups.size(); ++k) {
        const std::size_t g = static_cast<std::size_t>(rng() % groups.size());
        drawn.insert(g);
        rows.insert(rows.end(), groups[g]->begin(), groups[g]->end());
      }
      if (drawn.size() < 2 || rows.size() < 6) continue;
      const FitResult replica = joint_fit(subset(d, rows));
      if (!replica.ok) continue;
      for (std::size_t j = 0; j < 4; ++j) samples[j].push_back(replica.values[j]);
      ++replicas_used;
    }
    if (replicas_used >= 10) {
      alpha_estimate.error = std_of(samples[3]);
      for (std::size_t j = 0; j < 3; ++j) coefficient_errors[j] = std_of(samples[j]);
      error_method = "bootstrap over runs";
    }
  }
  s.add("alpha", alpha_estimate);
  s.add("alpha_least_squares", alpha_ls);
  for (std::size_t j = 0; j < 3; ++j) s.add(fmt::format("c{}", j), Estimate{coefficients[j], coefficient_errors[j]});
  s.add("scatter_before", collapse_scatter(d, 0.0));
  s.add("scatter_after", collapse_scatter(d, alpha));
  s.add("scatter_reference",
        std::isfinite(options.reference_alpha) ? collapse_scatter(d, options.reference_alpha) : nan);
  s.add("reference_alpha", options.reference_alpha);
  s.add("bootstrap", static_cast<double>(replicas_used));
  s.add("error_from_bootstrap", error_method == "bootstrap over runs" ? 1.0 : 0.0);
  auto range = [&](const std::vector<double>& v, const char* lo, const char* hi) {
    s.add(lo, std::exp(*std::min_element(v.begin(), v.end())));
    s.add(hi, std::exp(*std::max_element(v.begin(), v.end())));
  };
  range(d.ln_I, "I_min", "I_max");
  range(d.ln_theta, "Theta_min", "Theta_max");
  s.add("F_coefficients", coefficients);
  s.add("F_coefficients_error", coefficient_errors);
  // Least-squares covariance in the order alpha, c0, c1, c2.
  const std::size_t order[4] = {3, 0, 1, 2};
  std::vector<double> cov(16);
  for (std::size_t i = 0; i < 4; ++i)
    for (std::size_t j = 0; j < 4; ++j) cov[i * 4 + j] = fit.covariance[order[i] * 4 + order[j]];
  s.add("covariance", cov);
  std::vector<double> scan_alpha, scan_scatter;
  for (int k = -50; k <= 50; ++k) {
    const double a = alpha + 0.01 * k;
    scan_alpha.push_back(a);
    scan_scatter.push_back(collapse_scatter(d, a));
  }
  s.add("scan_alpha", scan_alpha);
  s.add("scan_scatter", scan_scatter);
  s.message = "alpha error: " + error_method;
  s.ok = true;
  return s;
}

namespace {

double softplus(double u) { return u > 0 ? u + std::log1p(std::exp(-u)) : std::log1p(std::exp(u)); }

// The crossover collapse at one ln I_c: values (ln k, s0, s1 - s0, alpha) and the RMS residual.
struct CrossoverFit {
  bool ok = false;
  double ln_I_c = 0, rms = nan;
  std::vector<double> values;  // ln k, s0, delta, alpha
};

CrossoverFit crossover_at(const CollapseData& d, double ln_I_c, double fixed_s0) {
  const std::size_t n = d.size();
  const bool fixed = std::isfinite(fixed_s0);
  std::vector<std::vector<double>> basis;
  basis.emplace_back(n, 1.0);
  if (!fixed) basis.push_back(d.ln_I);
  std::vector<double> bend(n), minus_theta(n), y(n);
  for (std::size_t i = 0; i < n; ++i) {
    bend[i] = softplus(d.ln_I[i] - ln_I_c);
    minus_theta[i] = -d.ln_theta[i];
    y[i] = d.ln_q[i] - (fixed ? fixed_s0 * d.ln_I[i] : 0.0);
  }
  basis.push_back(std::move(bend));
  basis.push_back(std::move(minus_theta));
  std::vector<std::string> names;
  for (std::size_t j = 0; j < basis.size(); ++j) names.push_back(fmt::format("p{}", j));
  const FitResult fit = weighted_least_squares(basis, y, {}, names);
  CrossoverFit out;
  out.ln_I_c = ln_I_c;
  if (!fit.ok) return out;
  out.ok = true;
  out.rms = std::sqrt(fit.chi2 / static_cast<double>(n));
  if (fixed)
    out.values = {fit.values[0], fixed_s0, fit.values[1], fit.values[2]};
  else
    out.values = {fit.values[0], fit.values[1], fit.values[2], fit.values[3]};
  return out;
}

// The best ln I_c over [lo, hi]: a scan in steps of 0.2, then golden-section search around the
// minimum to 1e-4 in ln I_c (far below its bootstrap error).
CrossoverFit best_crossover(const CollapseData& d, double lo, double hi, double fixed_s0) {
  CrossoverFit best;
  const int steps = std::max(2, static_cast<int>(std::ceil((hi - lo) / 0.2)));
  int best_k = -1;
  for (int k = 0; k <= steps; ++k) {
    const CrossoverFit f = crossover_at(d, lo + (hi - lo) * k / steps, fixed_s0);
    if (f.ok && (!best.ok || f.rms < best.rms)) {
      best = f;
      best_k = k;
    }
  }
  if (!best.ok) return best;
  double a = lo + (hi - lo) * std::max(0, best_k - 1) / steps, b = lo + (hi - lo) * std::min(steps, best_k + 1) / steps;
  const double ratio = 0.5 * (std::sqrt(5.0) - 1);
  for (int i = 0; i < 40 && b - a > 1e-4; ++i) {
    const double c = b - ratio * (b - a), e = a + ratio * (b - a);
    const CrossoverFit fc = crossover_at(d, c, fixed_s0), fe = crossover_at(d, e, fixed_s0);
    if (!fc.ok || !fe.ok) break;
    if (fc.rms < fe.rms)
      b = e;
    else
      a = c;
    const CrossoverFit& better = fc.rms < fe.rms ? fc : fe;
    if (better.rms < best.rms) best = better;
  }
  return best;
}

}  // namespace

Summary fit_collapse_crossover(const CollapseData& d, const CollapseOptions& options, double fixed_small_exponent) {
  Summary s;
  const std::size_t n = d.size(), n_runs = distinct(d.run);
  s.add("points", static_cast<double>(n));
  s.add("runs", static_cast<double>(n_runs));
  s.add("fixed_small_exponent", fixed_small_exponent);
  // The same guards as the log-quadratic collapse (alpha must be determined).
  const Summary quadratic = fit_collapse(d, CollapseOptions{0, options.seed, nan});
  if (!quadratic.ok) {
    s.message = quadratic.message;
    return s;
  }
  const double lo = *std::min_element(d.ln_I.begin(), d.ln_I.end());
  const double hi = *std::max_element(d.ln_I.begin(), d.ln_I.end());
  const CrossoverFit best = best_crossover(d, lo, hi, fixed_small_exponent);
  if (!best.ok) {
    s.message = "least squares failed";
    return s;
  }
  const double s0 = best.values[1], s1 = best.values[1] + best.values[2];
  if (!(s0 > 0 && s1 > 0)) {
    s.message = fmt::format("the best power-crossover F does not increase (s0 = {:.4g}, s1 = {:.4g}, I_c = {:.4g})", s0,
                            s1, std::exp(best.ln_I_c));
    return s;
  }
  // Bootstrap over runs, as fit_collapse.
  std::vector<std::vector<double>> samples(5);
  std::size_t replicas_used = 0;
  if (options.bootstrap > 0) {
    std::map<std::size_t, std::vector<std::size_t>> rows_of_run;
    for (std::size_t i = 0; i < n; ++i) rows_of_run[d.run[i]].push_back(i);
    std::vector<const std::vector<std::size_t>*> groups;
    for (const auto& [label, rows] : rows_of_run) groups.push_back(&rows);
    std::mt19937_64 rng(options.seed);
    for (std::size_t b = 0; b < options.bootstrap; ++b) {
      std::vector<std::size_t> rows;
      std::set<std::size_t> drawn;
      for (std::size_t k = 0; k < groups.size(); ++k) {
        const std::size_t g = static_cast<std::size_t>(rng() % groups.size());
        drawn.insert(g);
        rows.insert(rows.end(), groups[g]->begin(), groups[g]->end());
      }
      if (drawn.size() < 3 || rows.size() < 6) continue;
      const CrossoverFit r = best_crossover(subset(d, rows), lo, hi, fixed_small_exponent);
      if (!r.ok) continue;
      samples[0].push_back(r.values[3]);
      samples[1].push_back(std::exp(r.values[0]));
      samples[2].push_back(r.values[1]);
      samples[3].push_back(r.values[1] + r.values[2]);
      samples[4].push_back(r.ln_I_c);
      ++replicas_used;
    }
  }
  const bool from_bootstrap = replicas_used >= 10;
  auto err = [&](std::size_t j) { return from_bootstrap ? std_of(samples[j]) : nan; };
  s.add("alpha", Estimate{best.values[3], err(0)});
  s.add("F_prefactor", Estimate{std::exp(best.values[0]), err(1)});
  s.add("F_exponent_small", Estimate{s0, std::isfinite(fixed_small_exponent) ? 0.0 : err(2)});
  s.add("F_exponent_large", Estimate{s1, err(3)});
  const double ln_I_c_error = err(4);
  s.add("F_crossover_I", Estimate{std::exp(best.ln_I_c), std::exp(best.ln_I_c) * ln_I_c_error});
  s.add("scatter_after", best.rms);
  s.add("scatter_log_quadratic", quadratic.number("scatter_after"));
  s.add("bootstrap", static_cast<double>(replicas_used));
  s.add("I_min", std::exp(lo));
  s.add("I_max", std::exp(hi));
  s.message = from_bootstrap ? "errors: bootstrap over runs" : "no errors (too few bootstrap replicas)";
  s.ok = true;
  return s;
}

Summary fit_slip(const std::vector<double>& slip, const std::vector<double>& mu_wall,
                 const std::vector<double>& theta_wall, const std::vector<double>* gamma) {
  Summary s;
  std::vector<double> y, one, ln_mu, ln_theta, ln_gamma;
  for (std::size_t i = 0; i < std::min({slip.size(), mu_wall.size(), theta_wall.size()}); ++i) {
    if (!positive_finite(slip[i]) || !positive_finite(mu_wall[i]) || !positive_finite(theta_wall[i])) continue;
    if (gamma != nullptr && !(i < gamma->size() && positive_finite((*gamma)[i]))) continue;
    y.push_back(std::log(slip[i]));
    one.push_back(1.0);
    ln_mu.push_back(std::log(mu_wall[i]));
    ln_theta.push_back(std::log(theta_wall[i]));
    if (gamma != nullptr) ln_gamma.push_back(std::log((*gamma)[i]));
  }
  const std::size_t parameters = gamma != nullptr ? 4 : 3;
  s.add("points", static_cast<double>(y.size()));
  if (y.size() < parameters + 1) {
    s.message = fmt::format("too few data: {} runs with a positive slip, mu_wall{} and wall Theta ({} needed)",
                            y.size(), gamma != nullptr ? ", Gamma" : "", parameters + 1);
    return s;
  }
  std::vector<std::vector<double>> basis{one, ln_mu, ln_theta};
  std::vector<std::string> names{"g0", "g1", "g2"};
  if (gamma != nullptr) {
    basis.push_back(ln_gamma);
    names.push_back("g3");
  }
  const FitResult fit = weighted_least_squares(basis, y, {}, names);
  if (!fit.ok) {
    s.message = "least squares failed: " + fit.message;
    return s;
  }
  for (std::size_t j = 0; j < parameters; ++j) s.add(fmt::format("g{}", j), Estimate{fit.values[j], fit.error(j)});
  s.add("rms", std::sqrt(fit.chi2 / static_cast<double>(y.size())));
  s.ok = true;
  return s;
}

Summary fit_power_law_xy(const std::vector<double>& x, const std::vector<Estimate>& y) {
  std::vector<Estimate> xe;
  std::vector<std::size_t> label;
  std::vector<double> log_ratio;
  for (std::size_t i = 0; i < std::min(x.size(), y.size()); ++i) {
    xe.push_back(Estimate{x[i], 0.0});
    label.push_back(i);
    if (positive_finite(x[i]) && positive_finite(y[i].value)) log_ratio.push_back(std::log(y[i].value / x[i]));
  }
  const Summary p = fit_log_polynomial(xe, y, label, 1);
  Summary s;
  s.ok = p.ok;
  s.message = p.ok ? "" : p.message;
  if (p.ok) {
    s.add("prefactor", p.estimate("c"));
    s.add("exponent", p.estimate("b"));
    s.add("ln_prefactor", p.estimate("ln_c"));
  }
  for (const char* name : {"points", "chi2", "dof", "error_scale", "x_min", "x_max"}) s.add(name, p.number(name));
  const double spread = std_of(log_ratio);
  s.add("ratio_geometric_mean", log_ratio.empty() ? nan : std::exp(mean_of(log_ratio)));
  s.add("ratio_spread", spread);
  if (p.ok) s.add("covariance", p.array("covariance"));
  return s;
}

Summary mean_summary(const std::vector<double>& values, double single_error) {
  Summary s;
  const std::size_t n = values.size();
  s.add("count", static_cast<double>(n));
  if (n == 0) {
    s.message = "no values";
    return s;
  }
  const double spread = std_of(values);
  s.add("mean", Estimate{mean_of(values), n == 1 ? single_error : spread / std::sqrt(static_cast<double>(n))});
  s.add("spread", spread);
  s.add("min", *std::min_element(values.begin(), values.end()));
  s.add("max", *std::max_element(values.begin(), values.end()));
  s.ok = true;
  return s;
}

GroupMeans group_means(const std::string& key_name, const std::vector<double>& keys, const std::vector<double>& values,
                       const std::vector<double>& single_errors) {
  GroupMeans g;
  g.key = key_name;
  std::vector<double> unique;
  for (double k : keys)
    if (std::none_of(unique.begin(), unique.end(), [&](double u) { return same_value(u, k); })) unique.push_back(k);
  std::sort(unique.begin(), unique.end());
  for (double u : unique) {
    std::vector<double> members;
    double single = nan;
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (same_value(keys[i], u)) {
        members.push_back(values[i]);
        single = i < single_errors.size() ? single_errors[i] : nan;
      }
    const Summary m = mean_summary(members, single);
    g.keys.push_back(u);
    g.counts.push_back(static_cast<double>(members.size()));
    g.means.push_back(m.estimate("mean").value);
    g.errors.push_back(m.estimate("mean").error);
    g.spreads.push_back(m.number("spread"));
  }
  return g;
}

}  // namespace tremor::collapse
