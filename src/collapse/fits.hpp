#pragma once
// The fits of `tremor collapse` (docs/collapse.md): power laws and log-quadratics with
// errors in both coordinates, the mu Theta^alpha = F(I) collapse with its bootstrap error,
// the wall temperature and decay length, and the fabric checks. Host code (Eigen inside).
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "src/analysis/statistics.hpp"

namespace tremor::collapse {

using analysis::Estimate;
using analysis::nan;

// A fit's outcome in a form every report writes the same way: named values with errors,
// plain numbers (counts, scatters, reference values) and arrays. ok = false carries the
// reason in `message` and no invented numbers.
struct Summary {
  bool ok = false;
  std::string message;
  std::vector<std::pair<std::string, Estimate>> estimates;
  std::vector<std::pair<std::string, double>> numbers;
  std::vector<std::pair<std::string, std::vector<double>>> arrays;

  void add(const std::string& name, Estimate e) { estimates.emplace_back(name, e); }
  void add(const std::string& name, double v) { numbers.emplace_back(name, v); }
  void add(const std::string& name, std::vector<double> v) { arrays.emplace_back(name, std::move(v)); }
  // NaN (or empty) when absent.
  Estimate estimate(const std::string& name) const;
  double number(const std::string& name) const;
  std::vector<double> array(const std::string& name) const;
};

// ln y = sum_{j<=degree} c_j (ln x)^j, weighted least squares in log space with the
// effective variance sigma^2 = (dy/y)^2 + (dP/dlnx)^2 (dx/x)^2 (iterated from the
// unweighted fit; equal weights when some error is missing). Parameter errors: the
// covariance of the weights, times chi2/dof when that exceeds 1 (so they cover both the
// data errors and the scatter about the fit). Needs y > 0, x > 0 and at least degree + 1
// distinct runs and degree + 2 points; `run` labels each point's run.
// degree 1: estimates "c" (= exp c_0), "b" (= c_1), "ln_c"; degree 2: "c0", "c1", "c2".
// Numbers: points, runs, chi2, dof, error_scale, x_min, x_max; array "covariance".
Summary fit_log_polynomial(const std::vector<Estimate>& x, const std::vector<Estimate>& y,
                           const std::vector<std::size_t>& run, int degree);

// The collapse ln q + alpha ln Theta = c0 + c1 ln I + c2 (ln I)^2 (q = mu, or a fabric
// anisotropy) over points with q, I, Theta > 0.
struct CollapseData {
  std::vector<double> ln_I, ln_q, ln_theta;
  std::vector<std::size_t> run;
  // 1 where the record's run is vibrated. Theta varies independently of I only through the
  // vibration, so the collapse needs records of at least two vibrated runs.
  std::vector<int> vibrated;
  std::size_t size() const { return ln_I.size(); }
};

// RMS deviation of ln q + alpha ln Theta from its least-squares log-quadratic in ln I
// (the scatter about F, refitted for this alpha); NaN with fewer than 4 points.
double collapse_scatter(const CollapseData& data, double alpha);

struct CollapseOptions {
  std::size_t bootstrap = 200;   // resamples over runs (0: none)
  std::uint64_t seed = 1;        // for the resampling
  double reference_alpha = nan;  // also report the scatter at this alpha (the paper's)
};

// Minimises collapse_scatter over alpha. The squared scatter is exactly quadratic in
// alpha, so its minimum is the least-squares solution of ln q = c0 + c1 ln I + c2 ln^2 I
// - alpha ln Theta (unweighted). Estimates: alpha (error: the bootstrap over runs, or the
// least-squares one when fewer than 10 resamples could be fitted), alpha_least_squares, c0, c1, c2
// (bootstrap errors likewise). Numbers: scatter_before (alpha = 0), scatter_after,
// scatter_reference, points, runs, bootstrap (replicas used), I_min, I_max, Theta_min,
// Theta_max. Arrays: F_coefficients, F_coefficients_error, covariance (alpha, c0, c1, c2;
// least squares), scan_alpha and scan_scatter (the objective around the minimum).
// Not ok with fewer than 6 points or 3 runs, or when ln Theta is (nearly) a smooth
// function of ln I (e.g. only no-vibration runs): alpha is then not determined.
Summary fit_collapse(const CollapseData& data, const CollapseOptions& options);

// The collapse with the power-crossover F (docs/collapse.md): ln q + alpha ln Theta =
// ln k + s0 ln I + (s1 - s0) ln(1 + I/I_c), unweighted least squares. For each I_c the
// problem is linear in (ln k, s0, s1 - s0, alpha); ln I_c is scanned over the data's range
// of ln I in steps of 0.2 and refined by golden-section search to 1e-4. With a finite
// `fixed_small_exponent` s0 is held there (the small-I asymptote of physics.md section 5,
// F ~ I^(b alpha)). Estimates: alpha, F_prefactor, F_exponent_small, F_exponent_large,
// F_crossover_I (errors: the bootstrap over runs, as fit_collapse); numbers scatter_after,
// scatter_log_quadratic, points, runs, I_min, I_max, bootstrap. Not ok as fit_collapse, or
// when the best fit has s0 <= 0 or s1 <= 0 (F would not increase).
Summary fit_collapse_crossover(const CollapseData& data, const CollapseOptions& options,
                               double fixed_small_exponent = nan);

// The wall slip: ln I_s = g0 + g1 ln mu_wall + g2 ln Theta_w over one value per run
// (unweighted least squares). Estimates g0, g1, g2 (errors scaled by the scatter); numbers
// points, rms (the RMS of the residuals of ln I_s). Needs 4 runs.
// With `gamma` (vibrated runs only): ln I_s = g0 + g1 ln mu_wall + g2 ln Theta_w + g3 ln Gamma,
// estimates g0 .. g3, 5 runs needed.
Summary fit_slip(const std::vector<double>& slip, const std::vector<double>& mu_wall,
                 const std::vector<double>& theta_wall, const std::vector<double>* gamma = nullptr);

// ln y = ln k + s ln x, weighted by dy/y (errors scaled by sqrt(chi2/dof) when > 1).
// Estimates "prefactor" (k), "exponent" (s), "ln_prefactor"; numbers points, chi2, dof,
// error_scale, and "ratio_geometric_mean" (exp of the mean of ln(y/x): k at s = 1) with
// "ratio_spread" (std of ln(y/x)). Needs 3 points with 2 distinct x.
Summary fit_power_law_xy(const std::vector<double>& x, const std::vector<Estimate>& y);

// Mean of values (unweighted): estimate "mean" with error std/sqrt(n) (n = 1: `single_error`),
// numbers count, spread (std, 1/(n-1)), min, max. Not ok for n = 0.
Summary mean_summary(const std::vector<double>& values, double single_error = nan);

// Values grouped by a key (equal within a relative 1e-9): per group the key, count, mean,
// spread (std) and the error of the mean.
struct GroupMeans {
  std::string key;
  std::vector<double> keys, counts, means, spreads, errors;
};
GroupMeans group_means(const std::string& key_name, const std::vector<double>& keys, const std::vector<double>& values,
                       const std::vector<double>& single_errors);

// True if a and b are equal within a relative 1e-9 (the grouping of run parameters).
bool same_value(double a, double b);

}  // namespace tremor::collapse
