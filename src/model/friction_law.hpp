#pragma once
// The friction law of the closure: mu(I, Theta) = F(I) Theta^(-alpha), used over a range of I
// where F increases, so that I = F^(-1)(mu Theta^alpha) is single-valued (docs/model.md,
// "Coupling"). Two forms of F:
//   log_quadratic:   ln F = c0 + c1 ln I + c2 (ln I)^2 (the fit of `tremor collapse`);
//   power_crossover: F = k I^s0 (1 + I/I_c)^(s1 - s0), a power law of exponent s0 at small I
//                    and s1 at large I, so that F keeps its slope beyond the data instead of
//                    bending like a quadratic in ln I (docs/model.md, "Friction law").
#include <array>
#include <optional>

namespace tremor::model {

enum class FrictionForm { log_quadratic, power_crossover };

// The parameters of the power_crossover form.
struct PowerCrossover {
  PowerCrossover() = default;
  // Four numbers, so that a braced list of three (the log-quadratic coefficients) never reads as one.
  PowerCrossover(double k, double s0, double s1, double I_c)
      : prefactor(k), exponent_small(s0), exponent_large(s1), crossover_I(I_c) {}
  double prefactor = 1;       // k
  double exponent_small = 0;  // s0: d ln F / d ln I as I -> 0
  double exponent_large = 0;  // s1: d ln F / d ln I as I -> infinity
  double crossover_I = 1;     // I_c
};

class FrictionLaw {
 public:
  // The log_quadratic form on I in [I_min, I_max]. Throws std::invalid_argument if the range
  // is not 0 < I_min < I_max or if F does not increase strictly over it.
  FrictionLaw(double alpha, const std::array<double, 3>& coefficients, double I_min, double I_max);
  // The power_crossover form; the same checks (and k, I_c > 0, finite exponents).
  FrictionLaw(double alpha, const PowerCrossover& crossover, double I_min, double I_max);

  FrictionForm form() const { return form_; }
  double alpha() const { return alpha_; }
  // log_quadratic only (zeros for the other form).
  const std::array<double, 3>& coefficients() const { return coefficients_; }
  const PowerCrossover& crossover() const { return crossover_; }
  double ln_I_min() const { return ln_I_min_; }
  double ln_I_max() const { return ln_I_max_; }
  double I_min() const { return I_min_; }
  double I_max() const { return I_max_; }

  double ln_F(double ln_I) const;
  // d ln F / d ln I (> 0 over the range).
  double slope(double ln_I) const;
  double ln_F_min() const { return ln_F(ln_I_min_); }
  double ln_F_max() const { return ln_F(ln_I_max_); }

  // mu = F(I) Theta^(-alpha).
  double mu(double I, double theta) const;

  // The ln I in [ln_I_min, ln_I_max] with ln F(ln I) = ln_F_target, by Newton's method
  // safeguarded by bisection (relative accuracy of about 1e-15 in I); nullopt if the
  // target lies outside [ln_F_min, ln_F_max].
  std::optional<double> inverse_ln_I(double ln_F_target) const;

 private:
  void check_range_and_slope(double I_min, double I_max);

  FrictionForm form_;
  double alpha_;
  std::array<double, 3> coefficients_{};
  PowerCrossover crossover_{};
  double I_min_;
  double I_max_;
  double ln_I_min_ = 0;
  double ln_I_max_ = 0;
};

// ln F of the power_crossover form at ln I, and its slope (for the fits of `tremor collapse`).
double power_crossover_ln_F(const PowerCrossover& p, double ln_I);
double power_crossover_slope(const PowerCrossover& p, double ln_I);

}  // namespace tremor::model
