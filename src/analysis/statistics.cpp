// Statistics for `tremor analyze`; equations in docs/analysis.md.
#include "src/analysis/statistics.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace tremor::analysis {

// ---- block averages ---------------------------------------------------------------------

Blocks::Blocks(std::size_t samples, std::size_t blocks) {
  const std::size_t n = std::max<std::size_t>(1, std::min(blocks, samples));
  bounds_.resize(n + 1);
  for (std::size_t b = 0; b <= n; ++b) bounds_[b] = b * samples / n;
}

std::size_t Blocks::min_size() const {
  std::size_t smallest = samples();
  for (std::size_t b = 0; b < count(); ++b) smallest = std::min(smallest, end(b) - begin(b));
  return smallest;
}

double mean(const std::vector<double>& x, std::size_t begin, std::size_t end) {
  if (end <= begin) return nan;
  double sum = 0;
  for (std::size_t i = begin; i < end; ++i) sum += x[i];
  return sum / static_cast<double>(end - begin);
}

double mean(const std::vector<double>& x) { return mean(x, 0, x.size()); }

double block_error(const std::vector<double>& block_values) {
  const std::size_t n = block_values.size();
  if (n < 2) return nan;
  for (double v : block_values)
    if (!std::isfinite(v)) return nan;
  const double m = mean(block_values);
  double ss = 0;
  for (double v : block_values) ss += (v - m) * (v - m);
  const double population_std = std::sqrt(ss / static_cast<double>(n));
  return population_std / std::sqrt(static_cast<double>(n - 1));
}

Estimate block_average(const std::vector<double>& series, const Blocks& blocks) {
  std::vector<double> means(blocks.count());
  for (std::size_t b = 0; b < blocks.count(); ++b) means[b] = mean(series, blocks.begin(b), blocks.end(b));
  return {mean(series, 0, blocks.samples()), block_error(means)};
}

// ---- autocorrelation time ---------------------------------------------------------------

AutocorrelationTime integrated_autocorrelation_time(const std::vector<double>& x, double c) {
  AutocorrelationTime out;
  const std::size_t n = x.size();
  if (n < 4) {
    out.message = fmt::format("only {} samples", n);
    return out;
  }
  for (double v : x)
    if (!std::isfinite(v)) {
      out.message = "the series has non-finite values";
      return out;
    }
  const double m = mean(x);
  // Autocovariance C(t) = (1/n) sum_i d_i d_{i+t} by FFT of the zero-padded series.
  std::size_t size = 1;
  while (size < 2 * n) size *= 2;
  std::vector<double> padded(size, 0.0);
  for (std::size_t i = 0; i < n; ++i) padded[i] = x[i] - m;
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, padded);
  for (auto& s : spectrum) s = std::complex<double>(std::norm(s), 0.0);
  std::vector<double> acov;
  fft.inv(acov, spectrum);  // Eigen's inverse includes the 1/size factor
  const double c0 = acov[0];
  double scale = 0;
  for (double v : x) scale = std::max(scale, std::abs(v));
  // Constant up to round-off: no fluctuations to correlate.
  if (!(c0 > 1e-300) || c0 <= 1e-24 * scale * scale) {
    out.message = "the series is constant";
    return out;
  }
  const std::size_t max_window = std::max<std::size_t>(1, n / 4);
  double tau = 0.5;
  for (std::size_t t = 1; t <= max_window; ++t) {
    tau += acov[t] / c0;
    if (static_cast<double>(t) >= c * tau) {
      out.tau = tau;
      out.window = t;
      out.reliable = true;
      return out;
    }
  }
  out.tau = tau;
  out.window = max_window;
  out.message = fmt::format(
      "the window condition M >= {} tau was not met for M <= n/4 = {}: "
      "the series is short for its correlation time",
      c, max_window);
  return out;
}

// ---- least squares ----------------------------------------------------------------------

double FitResult::error(std::size_t i) const {
  const std::size_t n = values.size();
  if (i >= n || covariance.size() != n * n) return nan;
  const double v = covariance[i * n + i];
  return v >= 0 ? std::sqrt(v) : nan;
}

std::size_t FitResult::index(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return i;
  return names.size();
}

bool usable_weights(const std::vector<double>& sigma, std::size_t n) {
  if (sigma.size() != n || n == 0) return false;
  for (double s : sigma)
    if (!(std::isfinite(s) && s > 0)) return false;
  return true;
}

namespace {

void store_covariance(FitResult& fit, const Eigen::MatrixXd& cov) {
  const auto n = static_cast<std::size_t>(cov.rows());
  fit.covariance.assign(n * n, nan);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      fit.covariance[i * n + j] = cov(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
}

// Covariance of least-squares parameters from the weighted Jacobian J (rows scaled by
// 1/sigma): (J^T J)^-1, times chi2/dof when the weights are not absolute.
bool covariance_from_jacobian(const Eigen::MatrixXd& J, double chi2, int dof, bool weighted, Eigen::MatrixXd& cov) {
  const Eigen::MatrixXd H = J.transpose() * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(H);
  if (!lu.isInvertible()) return false;
  cov = lu.inverse();
  if (!weighted) cov *= dof > 0 ? chi2 / dof : nan;
  return true;
}

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

}  // namespace

FitResult weighted_least_squares(const std::vector<std::vector<double>>& basis, const std::vector<double>& y,
                                 const std::vector<double>& sigma, const std::vector<std::string>& names) {
  FitResult fit;
  const std::size_t m = basis.size(), n = y.size();
  fit.names = names;
  fit.values.assign(m, nan);
  fit.points = n;
  fit.dof = static_cast<int>(n) - static_cast<int>(m);
  if (names.size() != m || m == 0) {
    fit.message = fmt::format("{} basis functions but {} parameter names", m, names.size());
    return fit;
  }
  for (const std::vector<double>& column : basis)
    if (column.size() != n) {
      fit.message = fmt::format("a basis function has {} values for {} data points", column.size(), n);
      return fit;
    }
  if (n < m) {
    fit.message = fmt::format("{} points for {} parameters", n, m);
    return fit;
  }
  if (!all_finite(y) || !std::all_of(basis.begin(), basis.end(), all_finite)) {
    fit.message = "non-finite data";
    return fit;
  }
  fit.weighted = usable_weights(sigma, n);
  const auto rows = static_cast<Eigen::Index>(n), cols = static_cast<Eigen::Index>(m);
  Eigen::MatrixXd A(rows, cols);
  Eigen::VectorXd b(rows);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double w = fit.weighted ? 1.0 / sigma[k] : 1.0;
    for (Eigen::Index j = 0; j < cols; ++j) A(i, j) = w * basis[static_cast<std::size_t>(j)][k];
    b(i) = w * y[k];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < cols) {
    fit.message = fmt::format("the {} basis functions are linearly dependent on these points", m);
    return fit;
  }
  const Eigen::VectorXd beta = qr.solve(b);
  for (std::size_t j = 0; j < m; ++j) fit.values[j] = beta(static_cast<Eigen::Index>(j));
  fit.chi2 = (A * beta - b).squaredNorm();
  Eigen::MatrixXd cov;
  if (!covariance_from_jacobian(A, fit.chi2, fit.dof, fit.weighted, cov)) {
    fit.message = "singular normal matrix";
    return fit;
  }
  store_covariance(fit, cov);
  fit.ok = true;
  return fit;
}

FitResult weighted_linear_fit(const std::vector<double>& x, const std::vector<double>& y,
                              const std::vector<double>& sigma) {
  // y = intercept + slope x: the general fit with the basis {1, x}, with a line's own messages.
  const std::size_t n = x.size();
  if (y.size() != n || n < 2) {
    FitResult fit;
    fit.names = {"intercept", "slope"};
    fit.values = {nan, nan};
    fit.points = n;
    fit.dof = static_cast<int>(n) - 2;
    fit.message = y.size() != n ? fmt::format("{} x values but {} y values", n, y.size())
                                : fmt::format("{} points: a line needs at least 2", n);
    return fit;
  }
  FitResult fit = weighted_least_squares({std::vector<double>(n, 1.0), x}, y, sigma, {"intercept", "slope"});
  if (!fit.ok && fit.message.find("linearly dependent") != std::string::npos) fit.message = "all x values are equal";
  return fit;
}

double local_slope(const std::vector<double>& x, const std::vector<double>& y, std::size_t k, std::size_t half_width) {
  const std::size_t n = std::min(x.size(), y.size());
  if (k >= n || n < 2) return nan;
  const std::size_t lo = k >= half_width ? k - half_width : 0;
  const std::size_t hi = std::min(n - 1, k + half_width);
  // Unweighted slope through the points lo..hi (centred sums: exact on a line).
  const auto count = static_cast<double>(hi - lo + 1);
  double xm = 0, ym = 0;
  for (std::size_t i = lo; i <= hi; ++i) {
    xm += x[i];
    ym += y[i];
  }
  xm /= count;
  ym /= count;
  double sxx = 0, sxy = 0;
  for (std::size_t i = lo; i <= hi; ++i) {
    sxx += (x[i] - xm) * (x[i] - xm);
    sxy += (x[i] - xm) * (y[i] - ym);
  }
  return sxx > 0 ? sxy / sxx : nan;
}

FitResult fit_exponential(const std::vector<double>& z, const std::vector<double>& y,
                          const std::vector<double>& sigma) {
  FitResult fit;
  fit.names = {"Theta0", "z0"};
  fit.values = {nan, nan};
  const std::size_t n = z.size();
  fit.points = n;
  fit.dof = static_cast<int>(n) - 2;
  if (y.size() != n || n < 3) {
    fit.message = fmt::format("{} points: the exponential fit needs at least 3", n);
    return fit;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!(std::isfinite(y[i]) && y[i] > 0)) {
      fit.message = fmt::format("value {} at z = {} is not positive: no logarithm", y[i], z[i]);
      return fit;
    }
  std::vector<double> log_y(n), log_sigma;
  for (std::size_t i = 0; i < n; ++i) log_y[i] = std::log(y[i]);
  if (usable_weights(sigma, n)) {
    log_sigma.resize(n);
    for (std::size_t i = 0; i < n; ++i) log_sigma[i] = sigma[i] / y[i];
  }
  const FitResult line = weighted_linear_fit(z, log_y, log_sigma);
  fit.weighted = line.weighted;
  fit.chi2 = line.chi2;
  if (!line.ok) {
    fit.message = "linear fit of ln Theta failed: " + line.message;
    return fit;
  }
  const double a = line.values[0], b = line.values[1];
  if (!(b < 0)) {
    fit.message = fmt::format("ln Theta does not decrease with z (slope {}): no decay length", b);
    return fit;
  }
  // Theta0 = exp(a), z0 = -1/b; linear propagation with J = diag(exp(a), 1/b^2).
  const double theta0 = std::exp(a), z0 = -1.0 / b;
  Eigen::Matrix2d C;
  C << line.covariance[0], line.covariance[1], line.covariance[2], line.covariance[3];
  Eigen::Matrix2d J = Eigen::Matrix2d::Zero();
  J(0, 0) = theta0;
  J(1, 1) = 1.0 / (b * b);
  store_covariance(fit, J * C * J.transpose());
  fit.values = {theta0, z0};
  fit.ok = true;
  return fit;
}

FitResult fit_exponential_plateau(const std::vector<double>& z, const std::vector<double>& y,
                                  const std::vector<double>& sigma) {
  FitResult fit;
  fit.names = {"Theta0", "z0", "Theta_inf"};
  fit.values = {nan, nan, nan};
  const std::size_t n = z.size();
  fit.points = n;
  fit.dof = static_cast<int>(n) - 3;
  if (y.size() != n || n < 4) {
    fit.message = fmt::format("{} points: the fit with a plateau needs at least 4", n);
    return fit;
  }
  if (!all_finite(z) || !all_finite(y)) {
    fit.message = "non-finite data";
    return fit;
  }
  fit.weighted = usable_weights(sigma, n);
  std::vector<double> w(n, 1.0);
  if (fit.weighted)
    for (std::size_t i = 0; i < n; ++i) w[i] = 1.0 / sigma[i];

  // Start: plateau at half the smallest value, exponential fit of the rest.
  const double y_min = *std::min_element(y.begin(), y.end());
  Eigen::Vector3d q;  // (Theta0, k = 1/z0, Theta_inf)
  {
    const double c0 = y_min > 0 ? 0.5 * y_min : 0.0;
    std::vector<double> rest(n);
    for (std::size_t i = 0; i < n; ++i) rest[i] = y[i] - c0;
    const FitResult start = fit_exponential(z, rest, fit.weighted ? sigma : std::vector<double>{});
    if (start.ok) {
      q << start.values[0], 1.0 / start.values[1], c0;
    } else {
      const double span =
          std::max(1e-12, *std::max_element(z.begin(), z.end()) - *std::min_element(z.begin(), z.end()));
      q << std::max(1e-300, *std::max_element(y.begin(), y.end()) - c0), 3.0 / span, c0;
    }
  }

  const auto rows = static_cast<Eigen::Index>(n);
  auto residuals = [&](const Eigen::Vector3d& p, Eigen::VectorXd& r) {
    r.resize(rows);
    for (Eigen::Index i = 0; i < rows; ++i) {
      const auto k = static_cast<std::size_t>(i);
      r(i) = w[k] * (y[k] - (p(0) * std::exp(-p(1) * z[k]) + p(2)));
    }
    return r.squaredNorm();
  };
  // Jacobian of the model (not of the residual), rows scaled by the weights.
  auto jacobian = [&](const Eigen::Vector3d& p, Eigen::MatrixXd& J) {
    J.resize(rows, 3);
    for (Eigen::Index i = 0; i < rows; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double e = std::exp(-p(1) * z[k]);
      J(i, 0) = w[k] * e;
      J(i, 1) = -w[k] * p(0) * z[k] * e;
      J(i, 2) = w[k];
    }
  };

  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  double chi2 = residuals(q, r);
  double scale = 0;
  for (std::size_t i = 0; i < n; ++i) scale += w[i] * w[i] * y[i] * y[i];
  double lambda = 1e-3;
  bool converged = false;
  int iteration = 0;
  constexpr int max_iterations = 500;
  for (; iteration < max_iterations && !converged; ++iteration) {
    jacobian(q, J);
    const Eigen::Matrix3d H = J.transpose() * J;
    const Eigen::Vector3d g = J.transpose() * r;
    bool accepted = false;
    while (!accepted && lambda < 1e20) {
      Eigen::Matrix3d A = H;
      for (int d = 0; d < 3; ++d) A(d, d) += lambda * std::max(H(d, d), 1e-300);
      const Eigen::Vector3d step = A.ldlt().solve(g);
      if (!step.allFinite()) {
        lambda *= 10;
        continue;
      }
      const Eigen::Vector3d trial = q + step;
      Eigen::VectorXd r_trial;
      const double chi2_trial = residuals(trial, r_trial);
      if (std::isfinite(chi2_trial) && chi2_trial <= chi2) {
        const bool small_step = (step.array().abs() <= 1e-13 * (trial.array().abs() + 1e-300)).all();
        const bool small_change = chi2 - chi2_trial <= 1e-15 * chi2 || chi2_trial <= 1e-28 * scale;
        q = trial;
        r = r_trial;
        chi2 = chi2_trial;
        lambda = std::max(lambda / 10, 1e-15);
        accepted = true;
        converged = small_step || small_change;
      } else {
        lambda *= 10;
      }
    }
    if (!accepted) {
      converged = true;  // no downhill step left: at the minimum to working precision
      break;
    }
  }
  fit.iterations = iteration;
  fit.chi2 = chi2;
  if (!converged) {
    fit.message = fmt::format("Levenberg-Marquardt did not converge in {} iterations", max_iterations);
    return fit;
  }
  if (!(q(1) > 0)) {
    fit.message = fmt::format("no decay: the fitted rate 1/z0 = {} is not positive", q(1));
    return fit;
  }
  jacobian(q, J);
  Eigen::MatrixXd cov;
  if (!covariance_from_jacobian(J, chi2, fit.dof, fit.weighted, cov)) {
    fit.message = "singular normal matrix at the solution (parameters not determined)";
    return fit;
  }
  // (Theta0, k, Theta_inf) -> (Theta0, z0 = 1/k, Theta_inf).
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(1, 1) = -1.0 / (q(1) * q(1));
  store_covariance(fit, T * cov * T.transpose());
  fit.values = {q(0), 1.0 / q(1), q(2)};
  fit.ok = true;
  return fit;
}

}  // namespace tremor::analysis
