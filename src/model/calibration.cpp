// Reading and validating the closure calibration file (docs/model.md, "Calibration file").
#include "src/model/calibration.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "src/config/config.hpp"

namespace tremor::model {
namespace {

constexpr const char* kFormat = "tremor-closure";
constexpr std::int64_t kFormatVersionMin = 1, kFormatVersionMax = 2;
constexpr const char* kSections[] = {"rheology", "source", "wall", "slip"};

// "FILE:LINE:COL: " for a key, or "" where the location is unknown.
using Locator = std::function<std::string(const std::string& key)>;

std::string one_line(std::string_view text) {
  std::string out(text);
  std::replace(out.begin(), out.end(), '\n', ' ');
  return out;
}

std::string describe(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return fmt::format("string \"{}\"", n.as_string()->get());
    case toml::node_type::integer:
      return fmt::format("integer {}", n.as_integer()->get());
    case toml::node_type::floating_point:
      return fmt::format("float {}", n.as_floating_point()->get());
    case toml::node_type::boolean:
      return n.as_boolean()->get() ? "boolean true" : "boolean false";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date or time";
  }
}

// Reads the keys of one section; remembers where each key was, for the range checks.
class SectionReader {
 public:
  SectionReader(std::string source, const toml::table& table, std::string section,
                std::vector<std::pair<std::string, toml::source_region>>& locations)
      : source_(std::move(source)), table_(table), section_(std::move(section)), locations_(locations) {}

  double number(const char* key) {
    const toml::node& n = required(key);
    return as_number(n, full(key));
  }

  // `key` (required) and `key_error` (optional, NaN when absent).
  Fitted fitted(const char* key) {
    Fitted f;
    f.value = number(key);
    const std::string error_key = std::string(key) + "_error";
    if (const toml::node* n = find(error_key)) f.error = as_number(*n, full(error_key));
    return f;
  }

  bool has(const char* key) const { return table_.get(key) != nullptr; }

  std::string text(const char* key) {
    const toml::node& n = required(key);
    if (n.as_string() == nullptr) fail(n, fmt::format("{}: expected a string, got {}", full(key), describe(n)));
    return n.as_string()->get();
  }

  [[noreturn]] void fail_key(const char* key, const std::string& message) const { fail(*table_.get(key), message); }

  template <std::size_t N>
  std::array<double, N> numbers(const char* key) {
    const toml::node& n = required(key);
    const toml::array* a = n.as_array();
    if (a == nullptr || a->size() != N)
      fail(n, fmt::format("{}: expected an array of {} numbers, got {}", full(key), N,
                          a == nullptr ? describe(n) : fmt::format("an array of {} elements", a->size())));
    std::array<double, N> out{};
    for (std::size_t k = 0; k < N; ++k) out[k] = as_number(*a->get(k), fmt::format("{}[{}]", full(key), k));
    return out;
  }

  // Rejects the keys no reader function asked for (a misspelt key would go unnoticed).
  void finish() const {
    for (const auto& [k, node] : table_) {
      const std::string key(k.str());
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::string list;
      for (const std::string& known : known_) list += (list.empty() ? "" : ", ") + known;
      fail(node, fmt::format("unknown key {}.{} (keys of [{}]: {})", section_, key, section_, list));
    }
  }

 private:
  std::string full(const std::string& key) const { return section_ + "." + key; }

  const toml::node* find(const std::string& key) {
    known_.push_back(key);
    const toml::node* n = table_.get(key);
    if (n != nullptr) locations_.emplace_back(full(key), n->source());
    return n;
  }

  const toml::node& required(const char* key) {
    const toml::node* n = find(key);
    if (n == nullptr) throw ConfigError(fmt::format("{}: missing key {} in [{}]", source_, full(key), section_));
    return *n;
  }

  double as_number(const toml::node& n, const std::string& name) const {
    double value = 0;
    if (const auto* f = n.as_floating_point()) {
      value = f->get();
    } else if (const auto* i = n.as_integer()) {
      value = static_cast<double>(i->get());
    } else {
      fail(n, fmt::format("{}: expected a number, got {}", name, describe(n)));
    }
    if (!std::isfinite(value)) fail(n, fmt::format("{} = {}: must be a finite number", name, value));
    return value;
  }

  [[noreturn]] void fail(const toml::node& n, const std::string& message) const {
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_, n.source().begin.line, n.source().begin.column, message));
  }

  std::string source_;
  const toml::table& table_;
  std::string section_;
  std::vector<std::pair<std::string, toml::source_region>>& locations_;
  std::vector<std::string> known_;
};

// The range checks shared by files and calibrations built in code.
void check_values(const ClosureCalibration& cal, const Locator& where) {
  auto fail = [&](const std::string& key, const std::string& message) {
    throw ConfigError(where(key) + key + " " + message);
  };
  auto check_error = [&](const std::string& key, const Fitted& f) {
    const std::string error_key = key + "_error";
    if (std::isnan(f.error)) return;  // not given
    if (!std::isfinite(f.error) || f.error < 0) fail(error_key, fmt::format("= {}: must be >= 0", f.error));
  };
  auto check_positive = [&](const std::string& key, const Fitted& f) {
    if (!(std::isfinite(f.value) && f.value > 0)) fail(key, fmt::format("= {}: must be > 0", f.value));
    check_error(key, f);
  };

  if (!(std::isfinite(cal.alpha.value) && cal.alpha.value >= 0 && cal.alpha.value <= 1))
    fail("rheology.alpha", fmt::format("= {}: must be in [0, 1]", cal.alpha.value));
  check_error("rheology.alpha", cal.alpha);
  const double I_lo = cal.I_range[0], I_hi = cal.I_range[1];
  if (!(std::isfinite(I_lo) && std::isfinite(I_hi) && I_lo > 0 && I_lo < I_hi))
    fail("rheology.I_range", fmt::format("= [{}, {}]: must be [I_min, I_max] with 0 < I_min < I_max", I_lo, I_hi));
  if (cal.form == FrictionForm::log_quadratic) {
    for (double coefficient : cal.F_coefficients)
      if (!std::isfinite(coefficient)) fail("rheology.F_coefficients", "must hold 3 finite numbers");
    // d ln F / d ln I is linear in ln I: positive at both ends means F increases throughout.
    for (double I : {I_lo, I_hi}) {
      const double slope = cal.F_coefficients[1] + 2 * cal.F_coefficients[2] * std::log(I);
      if (!(slope > 0))
        fail("rheology.F_coefficients",
             fmt::format("= [{}, {}, {}]: F(I) must increase over rheology.I_range (d ln F/d ln I = {} at I = {})",
                         cal.F_coefficients[0], cal.F_coefficients[1], cal.F_coefficients[2], slope, I));
    }
  } else {
    const PowerCrossover& p = cal.F_crossover;
    if (!(std::isfinite(p.prefactor) && p.prefactor > 0))
      fail("rheology.F_prefactor", fmt::format("= {}: must be > 0", p.prefactor));
    if (!(std::isfinite(p.crossover_I) && p.crossover_I > 0))
      fail("rheology.F_crossover_I", fmt::format("= {}: must be > 0", p.crossover_I));
    // The slope runs monotonically from s0 (I -> 0) to s1 (I -> infinity): both > 0 means F
    // increases at every I, inside I_range and beyond it.
    if (!(std::isfinite(p.exponent_small) && p.exponent_small > 0))
      fail("rheology.F_exponent_small", fmt::format("= {}: must be > 0 (F must increase)", p.exponent_small));
    if (!(std::isfinite(p.exponent_large) && p.exponent_large > 0))
      fail("rheology.F_exponent_large", fmt::format("= {}: must be > 0 (F must increase)", p.exponent_large));
  }
  check_positive("source.c", cal.c);
  check_positive("source.b", cal.b);
  if (cal.wall_form == ClosureCalibration::WallForm::velocity_power) {
    check_positive("wall.T0_prefactor", cal.T0_prefactor);
    check_positive("wall.T0_exponent", cal.T0_exponent);
  } else {
    check_positive("wall.theta0_prefactor", cal.theta0_prefactor);
    for (const auto& [key, f] :
         {std::pair<const char*, const Fitted&>{"wall.theta0_gamma_exponent", cal.theta0_gamma_exponent},
          std::pair<const char*, const Fitted&>{"wall.theta0_amplitude_exponent", cal.theta0_amplitude_exponent}}) {
      if (!std::isfinite(f.value)) fail(key, fmt::format("= {}: must be a finite number", f.value));
      check_error(key, f);
    }
  }
  check_positive("wall.z0", cal.z0);
  if (cal.z0_drive_exponents)
    for (const auto& [key, x] :
         {std::pair<const char*, double>{"wall.z0_gamma_exponent", (*cal.z0_drive_exponents)[0]},
          std::pair<const char*, double>{"wall.z0_amplitude_exponent", (*cal.z0_drive_exponents)[1]}})
      if (!std::isfinite(x)) fail(key, fmt::format("= {}: must be a finite number", x));
  if (cal.slip) {
    for (const auto& [key, g] : {std::pair<const char*, const std::array<double, 3>&>{"slip.bottom", cal.slip->bottom},
                                 std::pair<const char*, const std::array<double, 3>&>{"slip.top", cal.slip->top}})
      for (double x : g)
        if (!std::isfinite(x)) fail(key, "must hold 3 finite numbers");
  }
  if (cal.slip_bottom_vibrated) {
    if (!cal.slip) fail("slip.bottom_vibrated", "needs slip.bottom and slip.top (the laws without vibration)");
    for (double x : *cal.slip_bottom_vibrated)
      if (!std::isfinite(x)) fail("slip.bottom_vibrated", "must hold 4 finite numbers");
  }
}

toml::table parse_document(std::string_view text, const std::string& source_name) {
#if TOML_EXCEPTIONS
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, e.source().begin.line, e.source().begin.column,
                                  one_line(e.description())));
  }
#else
  toml::parse_result result = toml::parse(text, source_name);
  if (!result) {
    const auto& e = result.error();
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, e.source().begin.line, e.source().begin.column,
                                  one_line(e.description())));
  }
  return std::move(result).table();
#endif
}

}  // namespace

ClosureCalibration parse_calibration(std::string_view text, const std::string& source_name) {
  const toml::table root = parse_document(text, source_name);
  auto at = [&](const toml::node& n) {
    return fmt::format("{}:{}:{}: ", source_name, n.source().begin.line, n.source().begin.column);
  };

  const toml::node* format = root.get("format");
  if (format == nullptr)
    throw ConfigError(fmt::format("{}: missing key format (expected \"{}\")", source_name, kFormat));
  if (format->as_string() == nullptr || format->as_string()->get() != kFormat)
    throw ConfigError(fmt::format("{}format: expected \"{}\", got {}", at(*format), kFormat, describe(*format)));
  const toml::node* version = root.get("format_version");
  if (version == nullptr) throw ConfigError(fmt::format("{}: missing key format_version", source_name));
  if (version->as_integer() == nullptr || version->as_integer()->get() < kFormatVersionMin ||
      version->as_integer()->get() > kFormatVersionMax)
    throw ConfigError(fmt::format("{}format_version: expected {} or {} (the versions this Tremor reads), got {}",
                                  at(*version), kFormatVersionMin, kFormatVersionMax, describe(*version)));
  const auto format_version = static_cast<int>(version->as_integer()->get());
  // Other top-level tables (provenance, say) are ignored; other top-level keys are errors.
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (key == "format" || key == "format_version") continue;
    const bool is_section =
        std::any_of(std::begin(kSections), std::end(kSections), [&](const char* name) { return key == name; });
    if (is_section && !node.is_table())
      throw ConfigError(fmt::format("{}{}: expected a table [{}], got {}", at(node), key, key, describe(node)));
    if (node.is_table()) continue;
    throw ConfigError(
        fmt::format("{}unknown key {} (top-level keys: format, format_version; sections: [rheology], "
                    "[source], [wall], [slip])",
                    at(node), key));
  }
  if (format_version == 1)
    if (const toml::node* slip = root.get("slip"))
      throw ConfigError(fmt::format("{}slip: the section [slip] needs format_version = 2", at(*slip)));

  std::vector<std::pair<std::string, toml::source_region>> locations;
  auto section = [&](const char* name) -> const toml::table& {
    const toml::node* n = root.get(name);
    if (n == nullptr || !n->is_table()) throw ConfigError(fmt::format("{}: missing section [{}]", source_name, name));
    return *n->as_table();
  };
  ClosureCalibration cal;
  cal.format_version = format_version;
  {
    SectionReader r(source_name, section(kSections[0]), kSections[0], locations);
    if (r.has("form")) {
      if (format_version == 1) r.fail_key("form", "rheology.form: needs format_version = 2 (version 1 has one form)");
      const std::string form = r.text("form");
      if (form == "log_quadratic")
        cal.form = FrictionForm::log_quadratic;
      else if (form == "power_crossover")
        cal.form = FrictionForm::power_crossover;
      else
        r.fail_key("form",
                   fmt::format("rheology.form = \"{}\": must be \"log_quadratic\" or \"power_crossover\"", form));
    }
    cal.alpha = r.fitted("alpha");
    if (cal.form == FrictionForm::log_quadratic) {
      cal.F_coefficients = r.numbers<3>("F_coefficients");
    } else {
      cal.F_crossover.prefactor = r.number("F_prefactor");
      cal.F_crossover.exponent_small = r.number("F_exponent_small");
      cal.F_crossover.exponent_large = r.number("F_exponent_large");
      cal.F_crossover.crossover_I = r.number("F_crossover_I");
    }
    cal.I_range = r.numbers<2>("I_range");
    r.finish();
  }
  {
    SectionReader r(source_name, section(kSections[1]), kSections[1], locations);
    cal.c = r.fitted("c");
    cal.b = r.fitted("b");
    r.finish();
  }
  {
    SectionReader r(source_name, section(kSections[2]), kSections[2], locations);
    if (r.has("form")) {
      if (format_version == 1) r.fail_key("form", "wall.form: needs format_version = 2 (version 1 has one form)");
      const std::string form = r.text("form");
      if (form == "velocity_power")
        cal.wall_form = ClosureCalibration::WallForm::velocity_power;
      else if (form == "drive_power")
        cal.wall_form = ClosureCalibration::WallForm::drive_power;
      else
        r.fail_key("form", fmt::format("wall.form = \"{}\": must be \"velocity_power\" or \"drive_power\"", form));
    }
    if (cal.wall_form == ClosureCalibration::WallForm::velocity_power) {
      cal.T0_prefactor = r.fitted("T0_prefactor");
      cal.T0_exponent = r.fitted("T0_exponent");
    } else {
      cal.theta0_prefactor = r.fitted("theta0_prefactor");
      cal.theta0_gamma_exponent = r.fitted("theta0_gamma_exponent");
      cal.theta0_amplitude_exponent = r.fitted("theta0_amplitude_exponent");
    }
    cal.z0 = r.fitted("z0");
    const bool z0_gamma = r.has("z0_gamma_exponent"), z0_amplitude = r.has("z0_amplitude_exponent");
    if (z0_gamma || z0_amplitude) {
      const char* given = z0_gamma ? "z0_gamma_exponent" : "z0_amplitude_exponent";
      if (format_version == 1)
        r.fail_key(given, fmt::format("wall.{}: needs format_version = 2 (version 1 has a constant z0)", given));
      if (!(z0_gamma && z0_amplitude))
        r.fail_key(given, fmt::format("wall.{} without wall.{}: the decay length z0 Gamma^m_z A~^q_z needs both", given,
                                      z0_gamma ? "z0_amplitude_exponent" : "z0_gamma_exponent"));
      cal.z0_drive_exponents = std::array<double, 2>{r.number("z0_gamma_exponent"), r.number("z0_amplitude_exponent")};
    }
    r.finish();
  }
  if (const toml::node* slip = root.get("slip"); slip != nullptr && slip->is_table()) {
    SectionReader r(source_name, *slip->as_table(), kSections[3], locations);
    cal.slip = SlipLaw{r.numbers<3>("bottom"), r.numbers<3>("top")};
    if (r.has("bottom_vibrated")) cal.slip_bottom_vibrated = r.numbers<4>("bottom_vibrated");
    r.finish();
  }
  check_values(cal, [&](const std::string& key) {
    for (const auto& [name, region] : locations)
      if (name == key) return fmt::format("{}:{}:{}: ", source_name, region.begin.line, region.begin.column);
    return source_name + ": ";
  });
  return cal;
}

ClosureCalibration read_calibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open the calibration file", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(fmt::format("{}: cannot read the calibration file", path));
  return parse_calibration(text.str(), path);
}

void validate_calibration(const ClosureCalibration& calibration) {
  check_values(calibration, [](const std::string&) { return std::string(); });
}

}  // namespace tremor::model
