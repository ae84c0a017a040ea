#pragma once
// The closure calibration file (format "tremor-closure", version 1), written by
// `tremor collapse` and read by `tremor model`. docs/model.md lists every key; simulation
// units d = rho = 1 and E = k_n/d = 1, so p = p~.
#include <array>
#include <limits>
#include <string>
#include <string_view>

namespace tremor::model {

// One fitted number of the calibration; `error` is NaN when the file gives none.
struct Fitted {
  double value = std::numeric_limits<double>::quiet_NaN();
  double error = std::numeric_limits<double>::quiet_NaN();
};

struct ClosureCalibration {
  // [rheology]: mu = F(I) Theta^(-alpha), ln F = c0 + c1 ln I + c2 (ln I)^2.
  Fitted alpha;
  std::array<double, 3> F_coefficients{};  // c0, c1, c2
  std::array<double, 2> I_range{};         // range of I the F fit covered
  // [source]: no-vibration homogeneous state Theta = c I^b, i.e. A_s/B = c and a = b.
  Fitted c;
  Fitted b;
  // [wall]: T0 = k ((A 2 pi f)^2)^s and Theta0 = rho T0 / p; z0 = sqrt(D/B) [d].
  Fitted T0_prefactor;  // k
  Fitted T0_exponent;   // s
  Fitted z0;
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
