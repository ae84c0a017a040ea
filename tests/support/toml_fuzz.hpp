#pragma once
// Corpus-driven mutation of scene files and the oracle every mutant must satisfy, shared by
// tests/test_hostile_input.cpp (a few thousand mutants, deterministic) and
// bench/fuzz_config.cpp (time-bounded, saves the offending inputs). No libFuzzer needed.
//
// Oracle (classify_scene): parse_config either returns a Config whose derived numbers are
// finite and which survives to_toml -> parse_config unchanged, or throws a ConfigError
// whose message is one non-empty line. Anything else (another exception, a message with a
// line break, a config that does not round-trip) is a failure; a crash or hang is one too,
// which the callers detect (the test by dying, the fuzzer by signal handlers).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "src/config/config.hpp"

namespace tremor::testing {

// splitmix64: tiny, fast, and the same sequence on every platform and standard library.
class FuzzRandom {
 public:
  explicit FuzzRandom(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n) (n > 0); the modulo bias is irrelevant here.
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
  bool chance(unsigned percent) { return below(100) < percent; }

 private:
  std::uint64_t state_;
};

// Every regular file of `dir` ending in `extension`, sorted by name, as (name, text).
inline std::vector<std::pair<std::string, std::string>> read_corpus(const std::filesystem::path& dir,
                                                                    const std::string& extension = ".toml") {
  std::vector<std::pair<std::string, std::string>> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file() || entry.path().extension() != extension) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    files.emplace_back(entry.path().string(), text.str());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Produces mutants of the corpus documents: byte flips, insertions of TOML tokens and
// scene key names, deletions, duplicated/deleted/swapped lines, value replacements,
// truncations and splices between documents; one to four mutations stacked per mutant.
class SceneMutator {
 public:
  SceneMutator(std::vector<std::string> corpus, std::uint64_t seed) : corpus_(std::move(corpus)), rng_(seed) {
    if (corpus_.empty()) corpus_.emplace_back();
  }

  std::string next() {
    std::string doc = corpus_[rng_.below(corpus_.size())];
    const std::size_t mutations = 1 + rng_.below(4);
    for (std::size_t m = 0; m < mutations; ++m) mutate(doc);
    return doc;
  }

 private:
  static constexpr std::string_view kTokens[] = {"[",
                                                 "]",
                                                 "[[",
                                                 "]]",
                                                 "=",
                                                 " = ",
                                                 "\"",
                                                 "'",
                                                 "\"\"\"",
                                                 "'''",
                                                 ".",
                                                 ",",
                                                 "{",
                                                 "}",
                                                 "#",
                                                 "\n",
                                                 "\r\n",
                                                 "\r",
                                                 "\\",
                                                 "\\u0000",
                                                 "\\U0010FFFF",
                                                 "\\x",
                                                 "\t",
                                                 " ",
                                                 "nan",
                                                 "+nan",
                                                 "-nan",
                                                 "inf",
                                                 "+inf",
                                                 "-inf",
                                                 "1e308",
                                                 "1e309",
                                                 "-1e308",
                                                 "5e-324",
                                                 "1e-400",
                                                 "0",
                                                 "-0",
                                                 "-1",
                                                 "-0.0",
                                                 "1",
                                                 "0.5",
                                                 "2",
                                                 "1000",
                                                 "1_000",
                                                 "0x7f",
                                                 "0o17",
                                                 "0b101",
                                                 "9223372036854775807",
                                                 "9223372036854775808",
                                                 "-9223372036854775808",
                                                 "99999999999999999999",
                                                 "true",
                                                 "false",
                                                 "1979-05-27T07:32:00Z",
                                                 "07:32:00",
                                                 "1979-05-27",
                                                 "\"\"",
                                                 "''",
                                                 "[]",
                                                 "{}",
                                                 "[1, 2]",
                                                 "[1, 2, 3]",
                                                 "{a = 1}",
                                                 "\xef\xbb\xbf",
                                                 "\xff",
                                                 "\xc3",
                                                 "\xed\xa0\x80",
                                                 "\x7f",
                                                 std::string_view("\0", 1),
                                                 "grains",
                                                 "contact",
                                                 "cell",
                                                 "walls",
                                                 "drive",
                                                 "time",
                                                 "prepare",
                                                 "neighbor",
                                                 "output",
                                                 "sample",
                                                 "seed",
                                                 "name",
                                                 "count",
                                                 "distribution",
                                                 "diameter_min",
                                                 "diameter_max",
                                                 "fraction_large",
                                                 "density",
                                                 "kn",
                                                 "restitution",
                                                 "damping",
                                                 "gamma_n",
                                                 "friction",
                                                 "L",
                                                 "spacing",
                                                 "jitter",
                                                 "top_mass",
                                                 "pressure",
                                                 "wall_speed",
                                                 "inertial_number",
                                                 "gamma",
                                                 "amplitude",
                                                 "frequency",
                                                 "gravity",
                                                 "dt",
                                                 "dt_over_tc",
                                                 "force_dt",
                                                 "strain",
                                                 "steps",
                                                 "mode",
                                                 "packing",
                                                 "\"file\"",
                                                 "\"lammps\"",
                                                 "\"bidisperse\"",
                                                 "\"monodisperse\"",
                                                 "initial_fraction",
                                                 "drag",
                                                 "max_steps",
                                                 "skin",
                                                 "thermo_every",
                                                 "snapshot_every",
                                                 "checkpoint_every",
                                                 "every",
                                                 "layer_thickness",
                                                 "layer_offset"};
  static constexpr std::string_view kValues[] = {"nan",
                                                 "inf",
                                                 "-inf",
                                                 "0",
                                                 "-1",
                                                 "1",
                                                 "0.0",
                                                 "-0.0",
                                                 "1e308",
                                                 "-1e308",
                                                 "1e-308",
                                                 "5e-324",
                                                 "0.999999",
                                                 "1.0000001",
                                                 "9223372036854775807",
                                                 "-9223372036854775808",
                                                 "100000000",
                                                 "100000001",
                                                 "2147483648",
                                                 "1e18",
                                                 "1e19",
                                                 "true",
                                                 "\"x\"",
                                                 "\"\"",
                                                 "[]",
                                                 "[0, 0, -1]",
                                                 "[nan, 0, 0]",
                                                 "{}",
                                                 "1979-05-27",
                                                 "0.2",
                                                 "0.2000001",
                                                 "10",
                                                 "0.05",
                                                 "0.5",
                                                 "3",
                                                 "7.0",
                                                 "4.8"};

  std::size_t position(const std::string& doc) { return doc.empty() ? 0 : rng_.below(doc.size() + 1); }

  static std::vector<std::string> lines_of(const std::string& doc) {
    std::vector<std::string> lines;
    std::size_t start = 0;
    while (start < doc.size()) {
      const std::size_t end = doc.find('\n', start);
      if (end == std::string::npos) {
        lines.push_back(doc.substr(start));
        break;
      }
      lines.push_back(doc.substr(start, end - start + 1));
      start = end + 1;
    }
    return lines;
  }
  static std::string join(const std::vector<std::string>& lines) {
    std::string doc;
    for (const std::string& line : lines) doc += line;
    return doc;
  }

  void mutate(std::string& doc) {
    switch (rng_.below(11)) {
      case 0:  // flip one bit
        if (!doc.empty()) doc[rng_.below(doc.size())] ^= static_cast<char>(1u << rng_.below(8));
        break;
      case 1:  // replace one byte by any byte
        if (!doc.empty()) doc[rng_.below(doc.size())] = static_cast<char>(rng_.below(256));
        break;
      case 2:
      case 3: {  // insert a TOML token or a scene key name
        const std::string_view token = kTokens[rng_.below(std::size(kTokens))];
        doc.insert(position(doc), token.data(), token.size());
        break;
      }
      case 4: {  // delete a short range
        if (doc.empty()) break;
        const std::size_t at = rng_.below(doc.size());
        doc.erase(at, 1 + rng_.below(16));
        break;
      }
      case 5: {  // duplicate, delete or swap lines
        std::vector<std::string> lines = lines_of(doc);
        if (lines.empty()) break;
        const std::size_t a = rng_.below(lines.size()), b = rng_.below(lines.size());
        const std::size_t how = rng_.below(3);
        if (how == 0) lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(b), lines[a]);
        if (how == 1) lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(a));
        if (how == 2) std::swap(lines[a], lines[b]);
        doc = join(lines);
        break;
      }
      case 6:
      case 7: {  // replace the value of a "key = value" line
        std::vector<std::string> lines = lines_of(doc);
        std::vector<std::size_t> assignments;
        for (std::size_t k = 0; k < lines.size(); ++k)
          if (lines[k].find('=') != std::string::npos && lines[k].front() != '#') assignments.push_back(k);
        if (assignments.empty()) break;
        std::string& line = lines[assignments[rng_.below(assignments.size())]];
        const std::size_t eq = line.find('=');
        line = line.substr(0, eq + 1) + " " + std::string(kValues[rng_.below(std::size(kValues))]) + "\n";
        doc = join(lines);
        break;
      }
      case 8:  // truncate
        doc.resize(position(doc));
        break;
      case 9: {  // splice: this document's head, another one's tail
        const std::string& other = corpus_[rng_.below(corpus_.size())];
        const std::size_t tail = other.empty() ? 0 : rng_.below(other.size() + 1);
        doc = doc.substr(0, position(doc)) + other.substr(tail);
        break;
      }
      default: {  // repeat a short range many times (long runs of brackets, dots, quotes)
        if (doc.empty()) break;
        const std::size_t at = rng_.below(doc.size());
        const std::string piece = doc.substr(at, 1 + rng_.below(4));
        std::string run;
        for (std::size_t k = 0, n = 2 + rng_.below(300); k < n; ++k) run += piece;
        doc.insert(at, run);
        break;
      }
    }
  }

  std::vector<std::string> corpus_;
  FuzzRandom rng_;
};

enum class SceneOutcome { valid, config_error, failure };

struct SceneVerdict {
  SceneOutcome outcome = SceneOutcome::failure;
  std::string message;  // the ConfigError message, or what went wrong for a failure
};

// The oracle above, for one document.
inline SceneVerdict classify_scene(const std::string& text, const std::string& source = "fuzz.toml") {
  SceneVerdict verdict;
  try {
    const Config config = parse_config(text, source);
    const DerivedConfig& d = config.derived;
    const double derived[] = {d.pressure,  d.inertial_time, d.wall_speed, d.amplitude,
                              d.frequency, d.gap_estimate,  d.dt,         d.mass_top_wall};
    for (const double x : derived)
      if (!std::isfinite(x)) {
        verdict.message = "accepted, but a derived number is not finite:\n" + describe_derived(config);
        return verdict;
      }
    if (!(d.dt > 0) || !(d.pressure > 0) || d.shear_steps < 0 || d.wall_grains_per_wall < 1) {
      verdict.message = "accepted, but dt, p, shear steps or wall grains out of range:\n" + describe_derived(config);
      return verdict;
    }
    const std::string resolved = to_toml(config);
    const std::string again = to_toml(parse_config(resolved, "resolved"));
    if (again != resolved) {
      verdict.message = "accepted, but to_toml does not round-trip:\n" + resolved + "\n---\n" + again;
      return verdict;
    }
    static_cast<void>(describe_derived(config));
    verdict.outcome = SceneOutcome::valid;
  } catch (const ConfigError& e) {
    verdict.message = e.what();
    if (verdict.message.empty()) {
      verdict.message = "ConfigError with an empty message";
    } else if (verdict.message.find_first_of("\r\n") != std::string::npos) {
      verdict.message = "ConfigError message with a line break: " + verdict.message;
    } else {
      verdict.outcome = SceneOutcome::config_error;
    }
  } catch (const std::exception& e) {
    verdict.message = std::string("exception other than ConfigError: ") + e.what();
  } catch (...) {
    verdict.message = "a non-standard exception";
  }
  return verdict;
}

}  // namespace tremor::testing
