// Hostile input (issue 4): scene files and HDF5 inputs that are truncated, binary, huge,
// deeply nested, of the wrong type, duplicated, non-finite, out of range or damaged. Each
// must give one line naming the key (TOML) or the file and the object (HDF5); never a
// crash, a hang, an unbounded allocation or a silent acceptance. docs/robustness.md
// ("Hostile input") lists the rules tested here.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/analysis/run_data.hpp"
#include "src/config/config.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/detail/h5_handle.hpp"
#include "src/io/detail/h5_scalar.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/synthetic_run.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/toml_fuzz.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::classify_scene;
using testing::SceneOutcome;
using testing::SceneVerdict;
using testing::TempDir;

const fs::path kSource = TREMOR_SOURCE_DIR;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string quick_text() { return read_text(kSource / "inputs" / "quick.toml"); }

bool one_line(const std::string& s) { return !s.empty() && s.find_first_of("\r\n") == std::string::npos; }

// The ConfigError message of parse_config(text), or "" (plus a test failure) if it accepted.
std::string config_error(const std::string& text, const std::string& source = "scene.toml") {
  try {
    static_cast<void>(parse_config(text, source));
  } catch (const ConfigError& e) {
    EXPECT_TRUE(one_line(e.what())) << "not one line: " << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "exception other than ConfigError: " << e.what();
    return e.what();
  }
  ADD_FAILURE() << "accepted:\n" << text.substr(0, 400);
  return {};
}

::testing::AssertionResult passes_oracle(const SceneVerdict& v) {
  if (v.outcome != SceneOutcome::failure) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << v.message;
}

// "scene.toml:LINE:COL: ..." (a syntax error located in the file).
bool names_position(const std::string& message, const std::string& source = "scene.toml") {
  const std::string prefix = source + ":";
  if (message.rfind(prefix, 0) != 0) return false;
  std::size_t k = prefix.size(), digits = 0;
  while (k < message.size() && std::isdigit(static_cast<unsigned char>(message[k]))) ++k, ++digits;
  if (digits == 0 || k >= message.size() || message[k] != ':') return false;
  ++k;
  digits = 0;
  while (k < message.size() && std::isdigit(static_cast<unsigned char>(message[k]))) ++k, ++digits;
  return digits > 0 && k < message.size() && message[k] == ':';
}

// ---- scene files: the resolved quick scene as a template with every key on its own line --

struct SceneKey {
  std::string section;  // "" for the top-level keys
  std::string key;
  std::string value;    // as to_toml wrote it
  std::size_t line;     // index in the template's lines
  std::string full() const { return section.empty() ? key : section + "." + key; }
  bool is_string() const { return value.front() == '"'; }
  bool is_bool() const { return value == "true" || value == "false"; }
  bool is_array() const { return value.front() == '['; }
  bool is_float() const {
    return !is_string() && !is_array() && value.find_first_of(".en") != std::string::npos;
  }
  bool is_integer() const { return !is_string() && !is_bool() && !is_array() && !is_float(); }
};

struct SceneTemplate {
  std::vector<std::string> lines;
  std::vector<SceneKey> keys;

  SceneTemplate() {
    const std::string text = to_toml(parse_config(quick_text(), "quick.toml"));
    std::istringstream in(text);
    std::string line, section;
    while (std::getline(in, line)) {
      if (!line.empty() && line.front() == '[') section = line.substr(1, line.size() - 2);
      const auto eq = line.find(" = ");
      if (eq != std::string::npos && line.front() != '#')
        keys.push_back({section, line.substr(0, eq), line.substr(eq + 3), lines.size()});
      lines.push_back(line);
    }
  }
  // The template with `key`'s line replaced by "key = value".
  std::string with(const SceneKey& key, const std::string& value) const {
    std::string doc;
    for (std::size_t k = 0; k < lines.size(); ++k) doc += (k == key.line ? key.key + " = " + value : lines[k]) + "\n";
    return doc;
  }
  std::string text() const {
    std::string doc;
    for (const std::string& l : lines) doc += l + "\n";
    return doc;
  }
};

const SceneTemplate& scene_template() {
  static const SceneTemplate t;
  return t;
}

TEST(HostileScene, TemplateIsValidAndHasEveryKey) {
  const SceneTemplate& t = scene_template();
  EXPECT_TRUE(passes_oracle(classify_scene(t.text())));
  EXPECT_EQ(classify_scene(t.text()).outcome, SceneOutcome::valid);
  EXPECT_GE(t.keys.size(), 45u);  // every key of docs/scene.md
}

TEST(HostileScene, WrongTypeForEveryKeyNamesTheKey) {
  const SceneTemplate& t = scene_template();
  int cases = 0;
  for (const SceneKey& key : t.keys) {
    std::vector<std::string> wrong = {"\"text\"", "[1, 2]", "{ a = 1 }", "1979-05-27", "07:32:00"};
    if (!key.is_bool()) wrong.push_back("true");
    if (key.is_string() || key.is_bool() || key.is_integer()) wrong.push_back("1.5");
    if (key.is_string() || key.is_bool() || key.is_array()) wrong.push_back("7");
    if (key.is_string()) wrong.erase(wrong.begin());
    if (key.is_array()) wrong.erase(wrong.begin() + 1);
    for (const std::string& value : wrong) {
      SCOPED_TRACE(key.full() + " = " + value);
      const std::string message = config_error(t.with(key, value));
      EXPECT_NE(message.find(key.full()), std::string::npos) << message;
      EXPECT_TRUE(names_position(message)) << message;
      ++cases;
    }
  }
  EXPECT_GT(cases, 250);
}

TEST(HostileScene, NonFiniteValuesForEveryNumericKeyNameTheKey) {
  const SceneTemplate& t = scene_template();
  for (const SceneKey& key : t.keys) {
    if (!key.is_float() && !key.is_integer() && !key.is_array()) continue;
    for (const char* value : {"nan", "+nan", "-nan", "inf", "+inf", "-inf"}) {
      const std::string v = key.is_array() ? std::string("[0.0, ") + value + ", 0.0]" : value;
      SCOPED_TRACE(key.full() + " = " + v);
      const std::string message = config_error(t.with(key, v));
      EXPECT_NE(message.find(key.full()), std::string::npos) << message;
    }
  }
}

// Zero, negative, tiny and huge values: each is either a valid scene (one that round-trips,
// with finite derived numbers) or an error naming the key (the one set, or for a rule that
// ties two keys together, the key set or its partner, named in the same message).
TEST(HostileScene, ZeroNegativeTinyAndHugeValuesAreCheckedPerKey) {
  const SceneTemplate& t = scene_template();
  int refused = 0, accepted = 0;
  for (const SceneKey& key : t.keys) {
    std::vector<std::string> values;
    if (key.is_float())
      values = {"0.0", "-0.0", "-1.0", "-1e-300", "5e-324", "1e-300", "1e300", "1.7976931348623157e308", "-1e300"};
    if (key.is_integer())
      values = {"0", "-1", "1", "2147483647", "2147483648", "9223372036854775807", "-9223372036854775808"};
    if (key.is_array()) values = {"[1e308, 1e308, 1e308]", "[-1e308, 0, 0]", "[0, 0]", "[0, 0, 0, 0]", "[[0], 0, 0]"};
    for (const std::string& value : values) {
      SCOPED_TRACE(key.full() + " = " + value);
      const std::string doc = t.with(key, value);
      const SceneVerdict v = classify_scene(doc, "scene.toml");
      EXPECT_TRUE(passes_oracle(v));
      if (v.outcome == SceneOutcome::config_error) {
        ++refused;
        EXPECT_NE(v.message.find(key.full()), std::string::npos) << v.message;
      } else {
        ++accepted;
      }
    }
  }
  EXPECT_GT(refused, 100);
  EXPECT_GT(accepted, 20);
}

// Integers beyond int64 and floats beyond double are syntax errors at their line.
TEST(HostileScene, NumbersBeyondTheirTypeAreSyntaxErrorsAtTheirLine) {
  const SceneTemplate& t = scene_template();
  for (const SceneKey& key : t.keys) {
    if (!key.is_integer()) continue;
    for (const char* value : {"9223372036854775808", "-9223372036854775809", "99999999999999999999999"}) {
      SCOPED_TRACE(key.full() + " = " + value);
      const std::string message = config_error(t.with(key, value));
      EXPECT_EQ(message.rfind("scene.toml:" + std::to_string(key.line + 1) + ":", 0), 0u) << message;
    }
  }
}

struct TextCase {
  const char* name;
  std::string text;
  std::vector<std::string> expected;  // fragments of the message; empty: must be accepted
  bool syntax = false;                // the message must start with scene.toml:LINE:COL:
};

std::string repeat(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t k = 0; k < n; ++k) out += s;
  return out;
}

std::string with_crlf(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '\n') out += '\r';
    out += c;
  }
  return out;
}

std::string garbage(std::size_t bytes, std::uint64_t seed) {
  testing::FuzzRandom rng(seed);
  std::string out(bytes, '\0');
  for (char& c : out) c = static_cast<char>(rng.below(256));
  return out;
}

std::string insert_at(std::string text, const std::string& after, const std::string& what) {
  const auto at = text.find(after);
  text.insert(at == std::string::npos ? 0 : at + after.size(), what);
  return text;
}

std::vector<TextCase> text_cases() {
  const std::string quick = quick_text();
  const std::string nul(1, '\0');
  return {
      {"empty file", "", {"scene.toml", "empty"}},
      {"blank lines only", "\n\n  \n\t\n", {"scene.toml", "empty"}},
      {"comments only", "# a scene\n# with nothing in it\n", {"scene.toml", "empty"}},
      {"UTF-8 byte-order mark", "\xef\xbb\xbf" + quick, {}},
      {"CRLF line endings", with_crlf(quick), {}},
      {"byte-order mark and CRLF", "\xef\xbb\xbf" + with_crlf(quick), {}},
      {"bare CR line endings", insert_at(quick, "seed = 1", "\r[grains]\r"), {"scene.toml:"}, true},
      {"binary garbage", garbage(4096, 1), {"scene.toml:"}, true},
      {"binary garbage after a valid scene", quick + garbage(512, 2), {"scene.toml:"}, true},
      {"ELF header", std::string("\x7f" "ELF\x02\x01\x01", 7) + garbage(200, 3), {"scene.toml:1:"}, true},
      {"NUL byte in a comment", insert_at(quick, "# Quick", nul), {"scene.toml:1:"}, true},
      {"NUL byte in a value", insert_at(quick, "count = 5", nul), {"scene.toml:"}, true},
      {"NUL byte in a key", insert_at(quick, "\ncou", nul), {"scene.toml:"}, true},
      {"escaped NUL in a string", insert_at(quick, "name = \"quick", "\\u0000"), {"name", "NUL"}},
      {"escaped NUL in the packing path",
       quick + "[prepare]\nmode = \"file\"\npacking = \"a.h5\\u0000b.h5\"\n", {"prepare.packing", "NUL"}},
      {"invalid UTF-8 in a comment", insert_at(quick, "# Quick", "\xff\xfe"), {"scene.toml:1:"}, true},
      {"invalid UTF-8 in a string", insert_at(quick, "name = \"quick", "\xc3\x28"), {"scene.toml:"}, true},
      {"UTF-16 surrogate in a string", insert_at(quick, "name = \"quick", "\xed\xa0\x80"), {"scene.toml:"}, true},
      {"overlong UTF-8 in a string", insert_at(quick, "name = \"quick", "\xc0\xaf"), {"scene.toml:"}, true},
      {"duplicated key", insert_at(quick, "count = 500", "\ncount = 600"), {"scene.toml:"}, true},
      {"duplicated table", quick + "\n[grains]\ncount = 10\n", {"scene.toml:"}, true},
      {"table after its dotted keys", "grains.count = 10\n[grains]\ndensity = 1.0\n", {"scene.toml:2:"}, true},
      {"key redefined as a table", "[grains]\ncount = 10\n[grains.count]\n", {"scene.toml:3:"}, true},
      {"section given as a value", "grains = 1\n", {"scene.toml:1:", "grains", "expected a table"}},
      {"section as an array of tables", "[[grains]]\ncount = 1\n", {"scene.toml:1:", "grains", "expected a table"}},
      {"key given as a table", insert_at(quick, "[grains]\n", "[grains.count]\n"), {"scene.toml:"}, true},
      {"newline in an unknown key", "[grains]\n\"co\\nunt\" = 1\n", {"grains.\"co\\nunt\"", "unknown key"}},
      {"escape character in an unknown section", "[\"\\u001b[31m\"]\nx = 1\n", {"unknown section", "\\u001B"}},
      {"unknown top-level key", quick + "sed = 2\n", {"scene.toml:", "sed", "unknown key"}},
      {"unterminated string", "name = \"quick\n", {"scene.toml:1:"}, true},
      {"unterminated multi-line string", "name = \"\"\"quick\n[grains]\n", {"scene.toml:"}, true},
      {"unterminated array", "[drive]\ngravity = [0, 0,\n", {"scene.toml:"}, true},
      {"unterminated table header", "[grains\ncount = 1\n", {"scene.toml:1:"}, true},
      {"deep table header (10^5 levels)", "[" + repeat("a.", 100000) + "a]\nx = 1\n", {"scene.toml:1:"}, true},
      {"deep table header (10^6 levels)", "[" + repeat("a.", 1000000) + "a]\nx = 1\n", {"scene.toml:1:"}, true},
      {"deep dotted key (10^6 levels)", repeat("a.", 1000000) + "a = 1\n", {"scene.toml:1:"}, true},
      {"deep quoted dotted key", repeat("\"a\".", 300000) + "a = 1\n", {"scene.toml:1:"}, true},
      {"deep dotted keys split over headers and keys",
       "[" + repeat("a.", 900) + "a]\n" + repeat("b.", 900) + "b = 1\n", {"scene.toml:"}},
      {"deep arrays (10^5 levels)", "x = " + repeat("[", 100000) + repeat("]", 100000) + "\n", {"scene.toml:1:"}, true},
      {"deep unterminated arrays", "x = " + repeat("[", 1000000), {"scene.toml:1:"}, true},
      {"deep inline tables", "x = " + repeat("{a=", 100000) + "1" + repeat("}", 100000), {"scene.toml:1:"}, true},
      {"many dots inside strings are fine", quick + "[prepare]\n" +
                                                "packing = \"" + repeat(".", 5000) + "\"\n", {"prepare.packing"}},
  };
}

TEST(HostileScene, TextCases) {
  for (const TextCase& c : text_cases()) {
    SCOPED_TRACE(c.name);
    const auto start = std::chrono::steady_clock::now();
    if (c.expected.empty()) {
      const SceneVerdict v = classify_scene(c.text, "scene.toml");
      EXPECT_EQ(v.outcome, SceneOutcome::valid) << v.message;
      continue;
    }
    const std::string message = config_error(c.text);
    for (const std::string& fragment : c.expected)
      EXPECT_NE(message.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in: " << message;
    if (c.syntax) {
      EXPECT_TRUE(names_position(message)) << message;
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 5.0);
  }
}

TEST(HostileScene, EveryPrefixOfTheShippedScenesIsAConfigOrAOneLineError) {
  int valid = 0, errors = 0;
  for (const char* name : {"quick.toml", "paper_gamma10.toml", "paper_novib.toml"}) {
    const std::string text = read_text(kSource / "inputs" / name);
    ASSERT_FALSE(text.empty()) << name;
    const std::size_t stride = std::string(name) == "quick.toml" ? 1 : 7;
    for (std::size_t n = 0; n <= text.size(); n += stride) {
      const SceneVerdict v = classify_scene(text.substr(0, n), name);
      ASSERT_TRUE(passes_oracle(v)) << name << " cut at " << n << ": " << text.substr(0, n);
      (v.outcome == SceneOutcome::valid ? valid : errors)++;
    }
  }
  EXPECT_GT(valid, 10);   // cuts at line ends that leave a complete, shearing scene
  EXPECT_GT(errors, 1000);
}

// ---- load_config: files that are huge, endless, not regular, or missing ----------------

TEST(HostileScene, HugeFilesAreRefusedQuicklyNamingTheFile) {
  TempDir dir("tremor_test_hostile");
  const std::string comments = dir.file("comments.toml");
  {
    std::ofstream out(comments, std::ios::binary);
    const std::string line = "# " + std::string(77, 'c') + "\n";
    for (std::size_t bytes = 0; bytes < 50u << 20; bytes += line.size()) out << line;
  }
  const auto start = std::chrono::steady_clock::now();
  try {
    static_cast<void>(load_config(comments));
    ADD_FAILURE() << "a 50 MB scene file was accepted";
  } catch (const ConfigError& e) {
    const std::string message = e.what();
    EXPECT_TRUE(one_line(message)) << message;
    EXPECT_NE(message.find(comments), std::string::npos) << message;
    EXPECT_NE(message.find("16 MiB"), std::string::npos) << message;
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);

  // The same limit for text that does not come from a file (e.g. run.h5's /parameters/toml).
  const std::string big(17u << 20, '#');
  EXPECT_NE(config_error(big, "run.h5:/parameters/toml").find("16 MiB"), std::string::npos);

  // Endless input: read at most the limit, then refuse.
  if (fs::exists("/dev/zero")) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_THROW(static_cast<void>(load_config("/dev/zero")), ConfigError);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  }
}

TEST(HostileScene, LongValuesBelowTheLimitAreHandledInSeconds) {
  TempDir dir("tremor_test_hostile");
  const std::string path = dir.file("long_name.toml");
  {  // a 10 MB string value: the name
    std::string text = quick_text();
    const auto at = text.find("name = \"quick\"");
    text.replace(at, 14, "name = \"" + std::string(10u << 20, 'x') + "\"");
    std::ofstream(path, std::ios::binary) << text;
  }
  const auto start = std::chrono::steady_clock::now();
  const Config c = load_config(path);
  EXPECT_EQ(c.name.size(), 10u << 20);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
}

TEST(HostileScene, DirectoriesAndMissingFilesNameThePath) {
  TempDir dir("tremor_test_hostile");
  for (const std::string& path : {dir.path().string(), dir.file("missing.toml")}) {
    try {
      static_cast<void>(load_config(path));
      ADD_FAILURE() << "accepted " << path;
    } catch (const ConfigError& e) {
      EXPECT_TRUE(one_line(e.what())) << e.what();
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST(HostileScene, OverridesWithLineBreaksAreRefusedOnOneLine) {
  const std::string quick = quick_text();
  for (const std::string& o : {std::string("gra\nins.count=1"), std::string("grains.count\r=1"),
                               std::string("grains.count=1\n"), std::string("name=\"a\\nb\"")}) {
    SCOPED_TRACE(o);
    try {
      const Config c = parse_config(quick, "quick.toml", {o});
      EXPECT_EQ(o, "name=\"a\\nb\"");  // a TOML escape: the name holds a newline, to_toml escapes it
      EXPECT_EQ(c.name, "a\nb");
    } catch (const ConfigError& e) {
      EXPECT_TRUE(one_line(e.what())) << e.what();
      EXPECT_NE(std::string(e.what()).find("--set"), std::string::npos) << e.what();
    }
  }
}

// ---- mutation: the shipped scenes and tests/fuzz_cases/, a few thousand mutants ---------

std::vector<std::string> corpus_texts() {
  std::vector<std::string> texts;
  for (const fs::path& dir : {kSource / "inputs", kSource / "tests" / "fuzz_cases"})
    for (auto& [name, text] : testing::read_corpus(dir)) texts.push_back(std::move(text));
  return texts;
}

TEST(HostileScene, RegressionCorpusPassesTheOracle) {
  const auto cases = testing::read_corpus(kSource / "tests" / "fuzz_cases");
  EXPECT_GE(cases.size(), 5u);
  for (const auto& [name, text] : cases) EXPECT_TRUE(passes_oracle(classify_scene(text, name))) << name;
}

TEST(HostileScene, MutantsOfTheCorpusAreConfigsOrOneLineErrors) {
  const std::vector<std::string> corpus = corpus_texts();
  ASSERT_GE(corpus.size(), 3u);
  testing::SceneMutator mutator(corpus, 20240611);
  constexpr int kMutants = 20000;
  int valid = 0, errors = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < kMutants; ++k) {
    const std::string doc = mutator.next();
    const SceneVerdict v = classify_scene(doc);
    ASSERT_TRUE(passes_oracle(v)) << "mutant " << k << ":\n" << doc;
    (v.outcome == SceneOutcome::valid ? valid : errors)++;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%d mutants in %.2f s: %d valid scenes, %d ConfigErrors\n", kMutants, seconds, valid, errors);
  // The mutations must reach both outcomes (a mutator producing only garbage tests little).
  EXPECT_GT(valid, kMutants / 50);
  EXPECT_GT(errors, kMutants / 2);
}

}  // namespace
}  // namespace tremor
