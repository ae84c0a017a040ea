#pragma once
// The friction law of the closure: mu(I, Theta) = F(I) Theta^(-alpha) with
// ln F = c0 + c1 ln I + c2 (ln I)^2, used over a range of I where F increases, so that
// I = F^(-1)(mu Theta^alpha) is single-valued (docs/model.md, "Coupling").
#include <array>
#include <optional>

namespace tremor::model {

class FrictionLaw {
 public:
  // F on I in [I_min, I_max]. Throws std::invalid_argument if the range is not
  // 0 < I_min < I_max or if F does not increase strictly over it.
  FrictionLaw(double alpha, const std::array<double, 3>& coefficients, double I_min, double I_max);

  double alpha() const { return alpha_; }
  const std::array<double, 3>& coefficients() const { return coefficients_; }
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
  double alpha_;
  std::array<double, 3> coefficients_;
  double I_min_;
  double I_max_;
  double ln_I_min_;
  double ln_I_max_;
};

}  // namespace tremor::model
