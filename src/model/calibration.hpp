#pragma once
// The closure calibration file (format "tremor-closure", versions 1 and 2), written by
// `tremor collapse` and read by `tremor model`. docs/model.md lists every key; simulation
// units d = rho = 1 and E = k_n/d = 1, so p = p~.
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include "src/model/closure_solver.hpp"
#include "src/model/friction_law.hpp"

namespace tremor::model {

// One fitted number of the calibration; `error` is NaN when the file gives none.
struct Fitted {
  double value = std::numeric_limits<double>::quiet_NaN();
  double error = std::numeric_limits<double>::quiet_NaN();
};

struct ClosureCalibration {
  int format_version = 1;  // 2: `form`, the power-crossover F or [slip] present
  // [rheology]: mu = F(I) Theta^(-alpha); F of the given form (friction_law.hpp).
  FrictionForm form = FrictionForm::log_quadratic;
  Fitted alpha;
  std::array<double, 3> F_coefficients{};  // log_quadratic: c0, c1, c2
  PowerCrossover F_crossover{};            // power_crossover: k, s0, s1, I_c
  std::array<double, 2> I_range{};         // range of I the F fit covered
  // [source]: no-vibration homogeneous state Theta = c I^b, i.e. A_s/B = c and a = b.
  Fitted c;
  Fitted b;
  // [wall], form "velocity_power" (version 1): T0 = k ((A 2 pi f)^2)^s and Theta0 = rho T0 / p;
  // form "drive_power" (version 2): Theta0 = k_Theta Gamma^m A~^q, the dimensionless drive
  // parameters; z0 = sqrt(D/B) [d] in both.
  enum class WallForm { velocity_power, drive_power } wall_form = WallForm::velocity_power;
  Fitted T0_prefactor;               // k
  Fitted T0_exponent;                // s
  Fitted theta0_prefactor;           // k_Theta
  Fitted theta0_gamma_exponent;      // m
  Fitted theta0_amplitude_exponent;  // q
  Fitted z0;
  // Version 2, both keys z0_gamma_exponent and z0_amplitude_exponent given: the decay length
  // of a vibrated point is z0 Gamma^m_z A~^q_z (z0 is then the prefactor), a calibrated
  // alternative to the paper's constant z0; none: z0 at every point.
  std::optional<std::array<double, 2>> z0_drive_exponents;
  // [slip] (version 2): none (no slip) or the calibrated slip at both walls, ln I_s =
  // g0 + g1 ln mu_wall + g2 ln Theta(wall) (closure_solver.hpp).
  std::optional<SlipLaw> slip;
  // [slip] bottom_vibrated (optional): at a vibrated point the bottom slip is ln I_s = g0 + g1
  // ln mu_wall + g2 ln Theta(0) + g3 ln Gamma instead of slip.bottom.
  std::optional<std::array<double, 4>> slip_bottom_vibrated;
};

// Reads and validates a calibration file. Any problem (unreadable file, TOML syntax,
// missing or unknown key, wrong type, value out of range, F not increasing over I_range)
// throws tremor::ConfigError whose message starts with "FILE:LINE:COL: " where known and
// names the key (e.g. "rheology.alpha").
ClosureCalibration read_calibration(const std::string& path);

// The same for TOML text; `source_name` stands for the file in messages.
ClosureCalibration parse_calibration(std::string_view text, const std::string& source_name);

// The checks of parse_calibration on a calibration built in code (messages name the key,
// without a location). Throws tremor::ConfigError.
void validate_calibration(const ClosureCalibration& calibration);

}  // namespace tremor::model
