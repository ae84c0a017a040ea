#pragma once
// Statistics for `tremor analyze` (docs/analysis.md): block averages with standard errors,
// the integrated autocorrelation time, weighted linear least squares, and the exponential
// fits of Theta(z). Host code only; the implementation uses Eigen, this header does not.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace tremor::analysis {

inline constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// A value with its standard error (NaN where unknown).
struct Estimate {
  double value = nan;
  double error = nan;
};

// Splits n consecutive samples into `blocks` contiguous blocks whose sizes differ by at
// most one: block b covers [b n / N, (b + 1) n / N). `blocks` is clamped to [1, n].
class Blocks {
 public:
  Blocks(std::size_t samples, std::size_t blocks);
  std::size_t count() const { return bounds_.size() - 1; }
  std::size_t samples() const { return bounds_.back(); }
  std::size_t begin(std::size_t b) const { return bounds_[b]; }
  std::size_t end(std::size_t b) const { return bounds_[b + 1]; }
  std::size_t min_size() const;  // samples in the smallest block

 private:
  std::vector<std::size_t> bounds_;
};

// Mean of x over [begin, end) (NaN if empty).
double mean(const std::vector<double>& x, std::size_t begin, std::size_t end);
double mean(const std::vector<double>& x);

// Standard error from N block values: std(values) / sqrt(N - 1), with the population
// standard deviation (divide by N); i.e. the sample standard error of the block mean.
// NaN for N < 2 or if any value is not finite.
double block_error(const std::vector<double>& block_values);

// The mean of `series` over all its samples, with the block error of its block means.
Estimate block_average(const std::vector<double>& series, const Blocks& blocks);

// Integrated autocorrelation time tau_int = 1/2 + sum_{t=1}^{M} rho(t) in samples, with
// Sokal's self-consistent window: the smallest M with M >= c tau_int(M). White noise gives
// 1/2; the variance of the mean of n samples is 2 tau_int var(x) / n.
struct AutocorrelationTime {
  double tau = nan;        // tau_int [samples]
  std::size_t window = 0;  // M
  bool reliable = false;   // the window condition was met with M < n / 4
  std::string message;     // why not reliable (empty if reliable)
};
AutocorrelationTime integrated_autocorrelation_time(const std::vector<double>& x, double c = 5.0);

// A least-squares fit: parameter values with their covariance (row-major n x n).
struct FitResult {
  bool ok = false;
  std::string message;             // why not ok, or a note
  std::vector<std::string> names;  // parameter names
  std::vector<double> values;
  std::vector<double> covariance;  // n x n, row-major
  double chi2 = nan;               // sum of squared (weighted) residuals
  int dof = 0;                     // points - parameters
  std::size_t points = 0;
  bool weighted = false;  // true: 1/sigma^2 weights, absolute covariance;
                          // false: equal weights, covariance scaled by chi2/dof
  int iterations = 0;     // for iterative fits

  std::size_t size() const { return values.size(); }
  double value(std::size_t i) const { return i < values.size() ? values[i] : nan; }
  double error(std::size_t i) const;  // sqrt of the covariance diagonal
  Estimate estimate(std::size_t i) const { return {value(i), error(i)}; }
  // Index of a parameter by name (size() if absent).
  std::size_t index(const std::string& name) const;
};

// True if every sigma is finite and > 0 (the weighted fits then use 1/sigma^2 weights);
// otherwise the fits use equal weights (e.g. noise-free data with zero block errors).
bool usable_weights(const std::vector<double>& sigma, std::size_t n);

// y = intercept + slope x, weighted by 1/sigma^2 if usable_weights(sigma) (sigma may be
// empty). Parameters "intercept", "slope". Needs >= 2 distinct x.
FitResult weighted_linear_fit(const std::vector<double>& x, const std::vector<double>& y,
                              const std::vector<double>& sigma = {});

// y = sum_j beta_j basis_j (linear least squares, Eigen QR), weighted by 1/sigma^2 if
// usable_weights(sigma) (sigma may be empty; otherwise equal weights and the covariance is
// scaled by chi2/dof). basis[j] holds basis function j at every point; names[j] names
// beta_j. Not ok with fewer points than parameters or linearly dependent basis functions.
FitResult weighted_least_squares(const std::vector<std::vector<double>>& basis, const std::vector<double>& y,
                                 const std::vector<double>& sigma, const std::vector<std::string>& names);

// Local slope dy/dx at point k: unweighted least-squares line through points
// k - half_width .. k + half_width, truncated at the ends (one-sided there).
double local_slope(const std::vector<double>& x, const std::vector<double>& y, std::size_t k,
                   std::size_t half_width = 1);

// y = Theta0 exp(-z / z0) by the weighted linear fit of ln y = ln Theta0 - z / z0 with
// sigma_ln = sigma / y. Parameters "Theta0", "z0" (covariance propagated linearly).
// Not ok with fewer than 3 points or any y <= 0 or non-finite.
FitResult fit_exponential(const std::vector<double>& z, const std::vector<double>& y,
                          const std::vector<double>& sigma = {});

// y = Theta0 exp(-z / z0) + Theta_inf by Levenberg-Marquardt on y itself, weighted by
// 1/sigma^2 if usable. Parameters "Theta0", "z0", "Theta_inf". Needs >= 4 points.
// The start is the exponential fit of y - Theta_inf,start (Theta_inf,start = min(y) / 2).
FitResult fit_exponential_plateau(const std::vector<double>& z, const std::vector<double>& y,
                                  const std::vector<double>& sigma = {});

}  // namespace tremor::analysis
