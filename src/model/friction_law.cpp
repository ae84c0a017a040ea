// F(I), its slope and its safeguarded inverse (docs/model.md, "Coupling").
#include "src/model/friction_law.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace tremor::model {

FrictionLaw::FrictionLaw(double alpha, const std::array<double, 3>& coefficients, double I_min, double I_max)
    : form_(FrictionForm::log_quadratic), alpha_(alpha), coefficients_(coefficients), I_min_(I_min), I_max_(I_max) {
  check_range_and_slope(I_min, I_max);
}

FrictionLaw::FrictionLaw(double alpha, const PowerCrossover& crossover, double I_min, double I_max)
    : form_(FrictionForm::power_crossover), alpha_(alpha), crossover_(crossover), I_min_(I_min), I_max_(I_max) {
  if (!(std::isfinite(crossover.prefactor) && crossover.prefactor > 0 && std::isfinite(crossover.crossover_I) &&
        crossover.crossover_I > 0 && std::isfinite(crossover.exponent_small) &&
        std::isfinite(crossover.exponent_large)))
    throw std::invalid_argument(
        fmt::format("the power-crossover F needs k > 0, I_c > 0 and finite exponents (k = {}, "
                    "I_c = {}, s0 = {}, s1 = {})",
                    crossover.prefactor, crossover.crossover_I, crossover.exponent_small, crossover.exponent_large));
  check_range_and_slope(I_min, I_max);
}

void FrictionLaw::check_range_and_slope(double I_min, double I_max) {
  if (!(std::isfinite(I_min) && std::isfinite(I_max) && I_min > 0 && I_min < I_max))
    throw std::invalid_argument(fmt::format("the range of I [{}, {}] must satisfy 0 < I_min < I_max", I_min, I_max));
  ln_I_min_ = std::log(I_min);
  ln_I_max_ = std::log(I_max);
  // The slope is monotone in ln I in both forms (linear, or a logistic step from s0 to s1):
  // positive at both ends means positive throughout.
  for (double x : {ln_I_min_, ln_I_max_})
    if (!(slope(x) > 0))
      throw std::invalid_argument(
          fmt::format("F(I) does not increase over I in [{}, {}] (d ln F/d ln I = {} at I = {})", I_min, I_max,
                      slope(x), std::exp(x)));
}

double power_crossover_ln_F(const PowerCrossover& p, double ln_I) {
  const double u = ln_I - std::log(p.crossover_I);
  // ln(1 + e^u) without overflow for large u.
  const double softplus = u > 0 ? u + std::log1p(std::exp(-u)) : std::log1p(std::exp(u));
  return std::log(p.prefactor) + p.exponent_small * ln_I + (p.exponent_large - p.exponent_small) * softplus;
}

double power_crossover_slope(const PowerCrossover& p, double ln_I) {
  const double u = ln_I - std::log(p.crossover_I);
  const double logistic = u > 0 ? 1 / (1 + std::exp(-u)) : std::exp(u) / (1 + std::exp(u));
  return p.exponent_small + (p.exponent_large - p.exponent_small) * logistic;
}

double FrictionLaw::ln_F(double ln_I) const {
  if (form_ == FrictionForm::power_crossover) return power_crossover_ln_F(crossover_, ln_I);
  return coefficients_[0] + ln_I * (coefficients_[1] + ln_I * coefficients_[2]);
}

double FrictionLaw::slope(double ln_I) const {
  if (form_ == FrictionForm::power_crossover) return power_crossover_slope(crossover_, ln_I);
  return coefficients_[1] + 2 * coefficients_[2] * ln_I;
}

double FrictionLaw::mu(double I, double theta) const { return std::exp(ln_F(std::log(I)) - alpha_ * std::log(theta)); }

std::optional<double> FrictionLaw::inverse_ln_I(double ln_F_target) const {
  double lo = ln_I_min_, hi = ln_I_max_;
  const double f_lo = ln_F(lo) - ln_F_target, f_hi = ln_F(hi) - ln_F_target;
  // A target at an end of the range up to rounding counts as that end.
  const double rounding = 1e-13 * (1 + std::abs(ln_F_target));
  if (f_lo > 0 && f_lo <= rounding) return lo;
  if (f_hi < 0 && f_hi >= -rounding) return hi;
  if (!(f_lo <= 0 && f_hi >= 0)) return std::nullopt;  // also rejects NaN
  if (f_lo == 0) return lo;
  if (f_hi == 0) return hi;
  double x = lo - f_lo * (hi - lo) / (f_hi - f_lo);  // secant start inside the bracket
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double f = ln_F(x) - ln_F_target;
    if (f == 0) return x;
    if (f < 0)
      lo = x;
    else
      hi = x;
    double next = x - f / slope(x);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    const double step = std::abs(next - x);
    x = next;
    if (step <= 1e-15 * (1 + std::abs(x)) || hi - lo <= 1e-15 * (1 + std::abs(x))) return x;
  }
  return x;  // the bracket has shrunk to rounding level long before this
}

}  // namespace tremor::model
