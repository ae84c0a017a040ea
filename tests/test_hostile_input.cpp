// Hostile input (issue 4): scene files and HDF5 inputs that are truncated, binary, huge,
// deeply nested, of the wrong type, duplicated, non-finite, out of range or damaged. Each
// must give one line naming the key (TOML) or the file and the object (HDF5); never a
// crash, a hang, an unbounded allocation or a silent acceptance. docs/robustness.md
// ("Hostile input") lists the rules tested here.
#include <execinfo.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>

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
#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/packing_files.hpp"
#include "tests/support/synthetic_run.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/toml_fuzz.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;
using testing::classify_scene;
using testing::edit_file;
using testing::SceneOutcome;
using testing::SceneVerdict;
using testing::small_packing;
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
  std::string value;  // as to_toml wrote it
  std::size_t line;   // index in the template's lines
  std::string full() const { return section.empty() ? key : section + "." + key; }
  bool is_string() const { return value.front() == '"'; }
  bool is_bool() const { return value == "true" || value == "false"; }
  bool is_array() const { return value.front() == '['; }
  bool is_float() const { return !is_string() && !is_array() && value.find_first_of(".en") != std::string::npos; }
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
      {"ELF header",
       std::string("\x7f"
                   "ELF\x02\x01\x01",
                   7) +
           garbage(200, 3),
       {"scene.toml:1:"},
       true},
      {"NUL byte in a comment", insert_at(quick, "# Quick", nul), {"scene.toml:1:"}, true},
      {"NUL byte in a value", insert_at(quick, "count = 5", nul), {"scene.toml:"}, true},
      {"NUL byte in a key", insert_at(quick, "\ncou", nul), {"scene.toml:"}, true},
      {"escaped NUL in a string", insert_at(quick, "name = \"quick", "\\u0000"), {"name", "NUL"}},
      {"escaped NUL in the packing path",
       quick + "[prepare]\nmode = \"file\"\npacking = \"a.h5\\u0000b.h5\"\n",
       {"prepare.packing", "NUL"}},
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
       "[" + repeat("a.", 900) + "a]\n" + repeat("b.", 900) + "b = 1\n",
       {"scene.toml:"}},
      {"deep arrays (10^5 levels)", "x = " + repeat("[", 100000) + repeat("]", 100000) + "\n", {"scene.toml:1:"}, true},
      {"deep unterminated arrays", "x = " + repeat("[", 1000000), {"scene.toml:1:"}, true},
      {"deep inline tables", "x = " + repeat("{a=", 100000) + "1" + repeat("}", 100000), {"scene.toml:1:"}, true},
      {"many dots inside strings are fine",
       quick + "[prepare]\n" + "packing = \"" + repeat(".", 5000) + "\"\n",
       {"prepare.packing"}},
  };
}

TEST(HostileScene, TextCases) {
  for (const TextCase& c : text_cases()) {
    SCOPED_TRACE(c.name);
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
  EXPECT_GT(valid, 10);  // cuts at line ends that leave a complete, shearing scene
  EXPECT_GT(errors, 1000);
}

// ---- load_config: files that are huge, endless, not regular, or missing ----------------

// No time is asserted (speed is not a test's business, and sanitizer builds are slow): a
// hang or an unbounded read shows as the ctest timeout.
TEST(HostileScene, HugeFilesAreRefusedNamingTheFile) {
  TempDir dir("tremor_test_hostile");
  const std::string comments = dir.file("comments.toml");
  {
    std::ofstream out(comments, std::ios::binary);
    const std::string line = "# " + std::string(77, 'c') + "\n";
    for (std::size_t bytes = 0; bytes < 50u << 20; bytes += line.size()) out << line;
  }
  try {
    static_cast<void>(load_config(comments));
    ADD_FAILURE() << "a 50 MB scene file was accepted";
  } catch (const ConfigError& e) {
    const std::string message = e.what();
    EXPECT_TRUE(one_line(message)) << message;
    EXPECT_NE(message.find(comments), std::string::npos) << message;
    EXPECT_NE(message.find("16 MiB"), std::string::npos) << message;
  }

  // The same limit for text that does not come from a file (e.g. run.h5's /parameters/toml).
  const std::string big(17u << 20, '#');
  EXPECT_NE(config_error(big, "run.h5:/parameters/toml").find("16 MiB"), std::string::npos);

  // Endless input: read at most the limit, then refuse.
  if (fs::exists("/dev/zero")) {
    EXPECT_THROW(static_cast<void>(load_config("/dev/zero")), ConfigError);
  }
}

TEST(HostileScene, LongValuesBelowTheLimitAreAccepted) {
  TempDir dir("tremor_test_hostile");
  const std::string path = dir.file("long_name.toml");
  {  // a 10 MB string value: the name
    std::string text = quick_text();
    const auto at = text.find("name = \"quick\"");
    text.replace(at, 14, "name = \"" + std::string(10u << 20, 'x') + "\"");
    std::ofstream(path, std::ios::binary) << text;
  }
  const Config c = load_config(path);
  EXPECT_EQ(c.name.size(), 10u << 20);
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
  for (int k = 0; k < kMutants; ++k) {
    const std::string doc = mutator.next();
    const SceneVerdict v = classify_scene(doc);
    ASSERT_TRUE(passes_oracle(v)) << "mutant " << k << ":\n" << doc;
    (v.outcome == SceneOutcome::valid ? valid : errors)++;
  }
  std::printf("%d mutants: %d valid scenes, %d ConfigErrors\n", kMutants, valid, errors);
  // The mutations must reach both outcomes (a mutator producing only garbage tests little).
  EXPECT_GT(valid, kMutants / 50);
  EXPECT_GT(errors, kMutants / 2);
}

// ---- HDF5 inputs: packing.h5, checkpoint.h5, run.h5 -------------------------------------

using namespace h5;

CheckpointData small_checkpoint() {
  CheckpointData c;
  c.config_toml = to_toml(parse_config(quick_text(), "quick.toml"));
  c.shear_steps_done = 200;
  c.shear_steps_total = 1000;
  c.preparation_steps = 5000;
  c.shear_start_gap = 9.5;
  c.simulation_step = 5200;
  c.neighbor_rebuilds = 12;
  c.backend = "Serial";
  c.threads = 1;
  c.thermo_rows = 11;
  c.observable_samples = 2;
  c.snapshots = 2;
  c.snapshot_steps = {5100, 5200};
  c.snapshot_times = {1.0, 2.0};
  c.geometry.layers = 3;
  c.geometry.area = 16.0;
  c.packing = small_packing();
  return c;
}

testing::SyntheticRun small_run() {
  testing::SyntheticRun r;
  r.config = parse_config(quick_text(), "quick.toml");
  r.allocate(6, 3);
  for (std::size_t s = 0; s < r.S; ++s) {
    r.time[s] = static_cast<double>(s);
    r.step[s] = 100.0 * static_cast<double>(s);
    r.strain[s] = 0.1 * static_cast<double>(s);
    r.z_top[s] = 5.0;
  }
  for (std::size_t i = 0; i < 4; ++i) {
    testing::SyntheticThermoRow row;
    row.time = static_cast<double>(i);
    row.phase = i < 1 ? 0 : 1;
    r.thermo.push_back(row);
  }
  return r;
}

// Replaces (or creates) dataset `path` by one of `file_type` and `dims`, filled from `data`
// (of `memory_type`; nullptr: no data written, only the extent).
void put_dataset(hid_t file, const std::string& path, hid_t file_type, std::vector<hsize_t> dims,
                 hid_t memory_type = -1, const void* data = nullptr, bool chunked = false) {
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) > 0)
    h5_check(H5Ldelete(file, path.c_str(), H5P_DEFAULT), "H5Ldelete", path);
  auto space = h5_take<H5Dataspace>(
      dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
      "H5Screate", path);
  auto create = h5_take<H5PropertyList>(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", path);
  if (chunked) {
    std::vector<hsize_t> chunk(dims.size(), 1);
    chunk[0] = 1024;
    h5_check(H5Pset_chunk(create.get(), static_cast<int>(chunk.size()), chunk.data()), "H5Pset_chunk", path);
  }
  auto set =
      h5_take<H5Dataset>(H5Dcreate2(file, path.c_str(), file_type, space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT),
                         "H5Dcreate2", path);
  if (data != nullptr)
    h5_check(H5Dwrite(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "H5Dwrite", path);
}

template <class T>
void change_values(hid_t file, const std::string& path, const std::function<void(std::vector<T>&)>& change) {
  auto set = h5_take<H5Dataset>(H5Dopen2(file, path.c_str(), H5P_DEFAULT), "H5Dopen2", path);
  auto space = h5_take<H5Dataspace>(H5Dget_space(set.get()), "H5Dget_space", path);
  std::vector<T> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())));
  const hid_t memory =
      std::is_integral_v<T> ? (sizeof(T) == 8 ? H5T_NATIVE_INT64 : H5T_NATIVE_INT32) : H5T_NATIVE_DOUBLE;
  h5_check(H5Dread(set.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dread", path);
  change(values);
  h5_check(H5Dwrite(set.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite", path);
}

// Attribute `name` of the object at `owner_path`, replaced by a writer's.
void put_attribute(hid_t file, const std::string& owner_path, const char* name,
                   const std::function<void(hid_t)>& write) {
  auto owner = h5_take<H5Handle<H5Oclose>>(H5Oopen(file, owner_path.c_str(), H5P_DEFAULT), "H5Oopen", owner_path);
  if (H5Aexists(owner.get(), name) > 0) h5_check(H5Adelete(owner.get(), name), "H5Adelete", name);
  write(owner.get());
}
void put_double_attribute(hid_t file, const std::string& owner, const char* name, double value) {
  put_attribute(file, owner, name, [&](hid_t o) {
    auto space = h5_take<H5Dataspace>(H5Screate(H5S_SCALAR), "H5Screate", name);
    auto a = h5_take<H5Attribute>(H5Acreate2(o, name, H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                  "H5Acreate2", name);
    h5_check(H5Awrite(a.get(), H5T_NATIVE_DOUBLE, &value), "H5Awrite", name);
  });
}
void put_int_attribute(hid_t file, const std::string& owner, const char* name, std::int64_t value) {
  put_attribute(file, owner, name, [&](hid_t o) { write_int_attribute(o, name, value, owner); });
}
void put_string_attribute(hid_t file, const std::string& owner, const char* name, const std::string& value) {
  put_attribute(file, owner, name, [&](hid_t o) { write_string_attribute(o, name, value, owner); });
}
void remove(hid_t file, const char* path) { h5_check(H5Ldelete(file, path, H5P_DEFAULT), "H5Ldelete", path); }

struct H5Case {
  const char* name;
  std::function<void(hid_t)> edit;
  std::vector<std::string> expected;  // fragments of the message (besides the file name)
};

// `read(path)` must throw a one-line std::runtime_error naming `path` and every fragment,
// and print nothing (HDF5's own error stack must not leak to stderr).
void expect_refused(const std::function<void(const std::string&)>& read, const std::string& path,
                    const std::vector<std::string>& expected) {
  ::testing::internal::CaptureStderr();
  std::string message;
  try {
    read(path);
    ADD_FAILURE() << "accepted " << path;
  } catch (const std::runtime_error& e) {
    message = e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a runtime_error: " << e.what();
  }
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "") << "printed on stderr";
  if (message.empty()) return;
  EXPECT_TRUE(one_line(message)) << message;
  EXPECT_NE(message.find(path), std::string::npos) << message;
  for (const std::string& fragment : expected)
    EXPECT_NE(message.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in: " << message;
}

void read_packing_file(const std::string& path) { static_cast<void>(read_packing(path)); }
void read_checkpoint_file(const std::string& path) { static_cast<void>(read_checkpoint(path)); }
void read_run_file(const std::string& path) { static_cast<void>(analysis::read_run(path)); }

// Cases not already in tests/test_packing_file.cpp (which covers truncation to half, a text
// file, missing dataset/group/attribute, wrong format and version, row mismatches, two
// columns, a NaN velocity, a negative radius, type order, duplicate ids, unknown or
// unordered contact ids, float ids).
std::vector<H5Case> packing_cases() {
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  return {
      {"Inf in a position",
       [=](hid_t f) { change_values<double>(f, "/grains/position", [=](auto& v) { v[3 * 2 + 2] = inf; }); },
       {"grain 2 (id 12): non-finite position"}},
      {"NaN radius",
       [=](hid_t f) { change_values<double>(f, "/grains/radius", [=](auto& v) { v[5] = nan; }); },
       {"grain 5 (id 15): radius nan"}},
      {"Inf radius",
       [=](hid_t f) { change_values<double>(f, "/grains/radius", [=](auto& v) { v[0] = inf; }); },
       {"grain 0 (id 10): radius inf"}},
      {"zero radius",
       [](hid_t f) { change_values<double>(f, "/grains/radius", [](auto& v) { v[6] = 0; }); },
       {"grain 6 (id 16): radius 0 is not positive"}},
      {"negative mass",
       [](hid_t f) { change_values<double>(f, "/grains/mass", [](auto& v) { v[4] = -0.5; }); },
       {"grain 4 (id 14): mass -0.5 is not positive"}},
      {"NaN torque",
       [=](hid_t f) { change_values<double>(f, "/grains/torque", [=](auto& v) { v[1] = nan; }); },
       {"grain 0 (id 10): non-finite torque"}},
      {"grain type 7",
       [](hid_t f) { change_values<std::int32_t>(f, "/grains/type", [](auto& v) { v[6] = 7; }); },
       {"grain 6 (id 16): type 7"}},
      {"ids beyond int32 in an int64 dataset",
       [](hid_t f) {
         const std::int64_t ids[7] = {10, 11, 12, 13, 14, 15, std::int64_t{1} << 40};
         put_dataset(f, "/grains/id", H5T_STD_I64LE, {7}, H5T_NATIVE_INT64, ids);
       },
       {"/grains/id: value 1099511627776 (element 6) is outside the int32 range"}},
      {"unsigned 64-bit ids beyond int64",
       [](hid_t f) {
         const std::uint64_t ids[7] = {10, 11, 12, 13, 14, 15, UINT64_MAX};
         put_dataset(f, "/grains/id", H5T_STD_U64LE, {7}, H5T_NATIVE_UINT64, ids);
       },
       {"/grains/id", "outside the int32 range"}},
      {"negative duplicate ids",
       [](hid_t f) {
         change_values<std::int32_t>(f, "/grains/id", [](auto& v) {
           v[0] = -1;
           v[1] = -1;
         });
       },
       {"duplicate grain id -1"}},
      {"contact of a grain with itself",
       [](hid_t f) { change_values<std::int32_t>(f, "/contacts/pair", [](auto& v) { v[1] = v[0]; }); },
       {"contact 0: pair (10, 10) must have the lower id first"}},
      {"duplicate contact pair",
       [](hid_t f) {
         change_values<std::int32_t>(f, "/contacts/pair", [](auto& v) {
           v[2] = v[0];
           v[3] = v[1];
         });
       },
       {"duplicate contact pair (10, 14)"}},
      {"contact naming a negative id",
       [](hid_t f) { change_values<std::int32_t>(f, "/contacts/pair", [](auto& v) { v[0] = -5; }); },
       {"contact 0: pair (-5, 14) names grain id -5, which is not in /grains/id"}},
      {"NaN contact shear",
       [=](hid_t f) { change_values<double>(f, "/contacts/shear", [=](auto& v) { v[4] = nan; }); },
       {"contact 1: non-finite shear"}},
      {"L is NaN", [=](hid_t f) { put_double_attribute(f, "/", "L", nan); }, {"L = nan must be finite and positive"}},
      {"density negative", [](hid_t f) { put_double_attribute(f, "/", "density", -1); }, {"density = -1"}},
      {"top_mass zero", [](hid_t f) { put_double_attribute(f, "/", "top_mass", 0); }, {"top_mass = 0"}},
      {"L as a string", [](hid_t f) { put_string_attribute(f, "/", "L", "4.0"); }, {"attribute 'L' of /"}},
      {"format as an integer",
       [](hid_t f) { put_int_attribute(f, "/", "format", 1); },
       {"attribute 'format' of / is not a string"}},
      {"format_version as a string",
       [](hid_t f) { put_string_attribute(f, "/", "format_version", "1"); },
       {"attribute 'format_version' of / is not an integer"}},
      {"format_version as a float",
       [](hid_t f) { put_double_attribute(f, "/", "format_version", 1.0); },
       {"attribute 'format_version' of / is not an integer"}},
      {"format_version huge",
       [](hid_t f) { put_int_attribute(f, "/", "format_version", INT64_MAX); },
       {"format_version 9223372036854775807 is not supported"}},
      {"radius as strings",
       [](hid_t f) {
         const H5Datatype type = utf8_string_type("radius");
         const char* text[7] = {"a", "b", "c", "d", "e", "f", "g"};
         put_dataset(f, "/grains/radius", type.get(), {7}, type.get(), text);
       },
       {"/grains/radius is not a floating-point dataset"}},
      {"id as a scalar",
       [](hid_t f) {
         const std::int32_t one = 1;
         put_dataset(f, "/grains/id", H5T_STD_I32LE, {}, H5T_NATIVE_INT32, &one);
       },
       {"/grains/id has rank 0, expected [n]"}},
      {"position of rank 3",
       [](hid_t f) {
         const std::vector<double> zeros(21, 0.0);
         put_dataset(f, "/grains/position", H5T_IEEE_F64LE, {7, 3, 1}, H5T_NATIVE_DOUBLE, zeros.data());
       },
       {"/grains/position has rank 3, expected [n][3]"}},
      {"position as a compound",
       [](hid_t f) {
         auto type = h5_take<H5Datatype>(H5Tcreate(H5T_COMPOUND, 24), "H5Tcreate", "compound");
         H5Tinsert(type.get(), "x", 0, H5T_NATIVE_DOUBLE);
         H5Tinsert(type.get(), "y", 8, H5T_NATIVE_DOUBLE);
         H5Tinsert(type.get(), "z", 16, H5T_NATIVE_DOUBLE);
         const std::vector<double> zeros(21, 0.0);
         put_dataset(f, "/grains/position", type.get(), {7}, type.get(), zeros.data());
       },
       {"/grains/position is not a floating-point dataset"}},
      {"10^12 ids that were never written",
       [](hid_t f) { put_dataset(f, "/grains/id", H5T_STD_I32LE, {hsize_t{1} << 40}, -1, nullptr, true); },
       {"/grains/id has 1099511627776 elements", "damaged or incomplete file"}},
      {"a grains dataset instead of the group",
       [](hid_t f) {
         remove(f, "/grains");
         const double one = 1;
         put_dataset(f, "/grains", H5T_IEEE_F64LE, {}, H5T_NATIVE_DOUBLE, &one);
       },
       {"/grains"}},
      {"wall force with 2 components",
       [](hid_t f) {
         put_attribute(f, "/walls", "force_top", [](hid_t o) {
           const hsize_t two = 2;
           auto space = h5_take<H5Dataspace>(H5Screate_simple(1, &two, nullptr), "H5Screate_simple", "force_top");
           auto a =
               h5_take<H5Attribute>(H5Acreate2(o, "force_top", H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                    "H5Acreate2", "force_top");
           const double v[2] = {0, 0};
           h5_check(H5Awrite(a.get(), H5T_NATIVE_DOUBLE, v), "H5Awrite", "force_top");
         });
       },
       {"attribute 'force_top' of /walls has 2 values, expected 3"}},
      {"wall z_top NaN",
       [=](hid_t f) { put_double_attribute(f, "/walls", "z_top", nan); },
       {"walls: non-finite z_top"}},
      {"walls in the wrong order",
       [](hid_t f) { put_double_attribute(f, "/walls", "z_top", -1.0); },
       {"walls: z_top = -1 is not above z_bottom = 0"}},
      {"a grain far above the walls",
       [](hid_t f) { change_values<double>(f, "/grains/position", [](auto& v) { v[3 * 5 + 2] = 1e300; }); },
       {"grain 5 (id 15): position (3, 1, 1e+300) is outside the cell"}},
      {"a grain far outside in x",
       [](hid_t f) { change_values<double>(f, "/grains/position", [](auto& v) { v[3 * 6] = -1e9; }); },
       {"grain 6 (id 16): position", "outside the cell"}},
  };
}

class HostileHdf5 : public ::testing::Test {
 protected:
  TempDir dir_{"tremor_test_hostile"};
};

TEST_F(HostileHdf5, PackingFileCases) {
  const std::string path = dir_.file("packing.h5");
  write_packing(path, small_packing());
  ASSERT_NO_THROW(read_packing(path));
  for (const H5Case& c : packing_cases()) {
    SCOPED_TRACE(c.name);
    write_packing(path, small_packing());
    edit_file(path, c.edit);
    expect_refused(read_packing_file, path, c.expected);
  }
}

TEST_F(HostileHdf5, PackingWithAFixedLengthFormatStringIsRead) {
  const std::string path = dir_.file("packing.h5");
  write_packing(path, small_packing());
  edit_file(path, [](hid_t f) {
    put_attribute(f, "/", "format", [](hid_t o) {
      auto type = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", "format");
      H5Tset_size(type.get(), 14);
      auto space = h5_take<H5Dataspace>(H5Screate(H5S_SCALAR), "H5Screate", "format");
      auto a = h5_take<H5Attribute>(H5Acreate2(o, "format", type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                    "H5Acreate2", "format");
      h5_check(H5Awrite(a.get(), type.get(), "tremor-packing"), "H5Awrite", "format");
    });
  });
  EXPECT_EQ(read_packing(path).ids, small_packing().ids);
}

// The checkpoint's own objects; its /packing group is read by the packing reader (above).
std::vector<H5Case> checkpoint_cases() {
  const double nan = std::nan("");
  return {
      {"a packing file's format",
       [](hid_t f) { put_string_attribute(f, "/", "format", "tremor-packing"); },
       {"format attribute is \"tremor-packing\", expected \"tremor-checkpoint\""}},
      {"format_version 1",
       [](hid_t f) { put_int_attribute(f, "/", "format_version", 1); },
       {"format_version 1 is not supported"}},
      {"missing /config/toml", [](hid_t f) { remove(f, "/config/toml"); }, {"missing dataset /config/toml"}},
      {"missing /config", [](hid_t f) { remove(f, "/config"); }, {"missing dataset /config/toml"}},
      {"missing /packing", [](hid_t f) { remove(f, "/packing"); }, {"missing group /packing"}},
      {"missing /packing/contacts",
       [](hid_t f) { remove(f, "/packing/contacts"); },
       {"missing group /packing/contacts"}},
      {"negative radius in /packing",
       [](hid_t f) { change_values<double>(f, "/packing/grains/radius", [](auto& v) { v[4] = -1; }); },
       {"grain 4 (id 14): radius -1 is not positive"}},
      {"/config/toml as an integer",
       [](hid_t f) {
         const std::int64_t one = 1;
         put_dataset(f, "/config/toml", H5T_STD_I64LE, {}, H5T_NATIVE_INT64, &one);
       },
       {"/config/toml is not a string"}},
      {"more snapshots than steps",
       [](hid_t f) { put_int_attribute(f, "/run_file", "snapshots", 5); },
       {"inconsistent shapes: snapshots = 5, but 2 snapshot steps"}},
      {"NaN snapshot time",
       [=](hid_t f) { change_values<double>(f, "/run_file/snapshot_time", [=](auto& v) { v[1] = nan; }); },
       {"snapshot times are not finite"}},
      {"snapshot steps decreasing",
       [](hid_t f) { change_values<std::int64_t>(f, "/run_file/snapshot_step", [](auto& v) { v[1] = 1; }); },
       {"snapshot steps are not increasing at snapshot 1"}},
      {"float snapshot steps",
       [](hid_t f) {
         const double steps[2] = {5100, 5200};
         put_dataset(f, "/run_file/snapshot_step", H5T_IEEE_F64LE, {2}, H5T_NATIVE_DOUBLE, steps);
       },
       {"/run_file/snapshot_step is not an integer dataset"}},
      {"2-D snapshot times",
       [](hid_t f) {
         const double t[2] = {1, 2};
         put_dataset(f, "/run_file/snapshot_time", H5T_IEEE_F64LE, {1, 2}, H5T_NATIVE_DOUBLE, t);
       },
       {"/run_file/snapshot_time is not one-dimensional"}},
      {"10^12 snapshot times never written",
       [](hid_t f) {
         put_dataset(f, "/run_file/snapshot_time", H5T_IEEE_F64LE, {hsize_t{1} << 40}, -1, nullptr, true);
       },
       {"/run_file/snapshot_time has 1099511627776 elements", "damaged or incomplete file"}},
      {"done beyond total",
       [](hid_t f) { put_int_attribute(f, "/", "shear_steps_done", 2000); },
       {"shear_steps_done = 2000 exceeds shear_steps_total = 1000"}},
      {"negative thermo rows",
       [](hid_t f) { put_int_attribute(f, "/run_file", "thermo_rows", -1); },
       {"thermo_rows = -1 is negative"}},
      {"zero layers",
       [](hid_t f) { put_int_attribute(f, "/layers", "layers", 0); },
       {"/layers: k_min = 0 or layers = 0"}},
      {"k_min beyond int", [](hid_t f) { put_int_attribute(f, "/layers", "k_min", INT64_MIN); }, {"out of range"}},
      {"NaN layer thickness",
       [=](hid_t f) { put_double_attribute(f, "/layers", "layer_thickness", nan); },
       {"bad layer geometry"}},
      {"threads as a float",
       [](hid_t f) { put_double_attribute(f, "/", "threads", 1.0); },
       {"attribute 'threads' of / is not an integer"}},
      {"zero shear start gap",
       [](hid_t f) { put_double_attribute(f, "/", "shear_start_gap", 0.0); },
       {"shear_start_gap = 0 of / must be > 0"}},
      {"NaN shear start gap",
       [=](hid_t f) { put_double_attribute(f, "/", "shear_start_gap", nan); },
       {"shear_start_gap = nan of / must be > 0"}},
  };
}

TEST_F(HostileHdf5, CheckpointFileCases) {
  const std::string path = dir_.file("checkpoint.h5");
  write_checkpoint(path, small_checkpoint());
  ASSERT_NO_THROW(read_checkpoint(path));
  for (const H5Case& c : checkpoint_cases()) {
    SCOPED_TRACE(c.name);
    write_checkpoint(path, small_checkpoint());
    edit_file(path, c.edit);
    expect_refused(read_checkpoint_file, path, c.expected);
  }
}

// run.h5 for `tremor analyze`, beyond tests/test_analysis.cpp (missing datasets, a wrong
// shape, truncation to half, a text file).
std::vector<H5Case> run_cases() {
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  return {
      {"a packing file's format",
       [](hid_t f) { put_string_attribute(f, "/", "format", "tremor-packing"); },
       {"format attribute is \"tremor-packing\""}},
      {"no format attribute",
       [](hid_t f) { h5_check(H5Adelete(f, "format"), "H5Adelete", "format"); },
       {"missing attribute 'format'"}},
      {"format_version 3",
       [](hid_t f) { put_int_attribute(f, "/", "format_version", 3); },
       {"format_version 3 is not supported"}},
      {"format_version 1.5",
       [](hid_t f) { put_double_attribute(f, "/", "format_version", 1.5); },
       {"format_version 1.5 is not supported"}},
      {"format_version NaN",
       [=](hid_t f) { put_double_attribute(f, "/", "format_version", nan); },
       {"format_version nan is not supported"}},
      {"no format_version",
       [](hid_t f) { h5_check(H5Adelete(f, "format_version"), "H5Adelete", "v"); },
       {"missing attribute 'format_version'"}},
      {"NaN sample time",
       [=](hid_t f) { change_values<double>(f, "/samples/time", [=](auto& v) { v[2] = nan; }); },
       {"dataset /samples/time has the non-finite value nan at element 2"}},
      {"Inf strain",
       [=](hid_t f) { change_values<double>(f, "/samples/strain", [=](auto& v) { v[5] = inf; }); },
       {"dataset /samples/strain has the non-finite value inf at element 5"}},
      {"NaN wall force",
       [=](hid_t f) { change_values<double>(f, "/samples/walls/force_top", [=](auto& v) { v[4] = nan; }); },
       {"/samples/walls/force_top has the non-finite value"}},
      {"NaN layer position",
       [=](hid_t f) { change_values<double>(f, "/samples/layers/z", [=](auto& v) { v[0] = nan; }); },
       {"/samples/layers/z has the non-finite value"}},
      {"NaN thermo phase",
       [=](hid_t f) {
         const std::vector<double> phase = {0, nan, 1, 1};
         put_dataset(f, "/thermo/phase", H5T_IEEE_F64LE, {4}, H5T_NATIVE_DOUBLE, phase.data());
       },
       {"/thermo/phase has the non-finite value"}},
      {"time as strings",
       [](hid_t f) {
         const H5Datatype type = utf8_string_type("time");
         const char* text[6] = {"a", "b", "c", "d", "e", "f"};
         put_dataset(f, "/samples/time", type.get(), {6}, type.get(), text);
       },
       {"dataset /samples/time is not numeric"}},
      {"time of rank 2",
       [](hid_t f) {
         const std::vector<double> t(6, 0.0);
         put_dataset(f, "/samples/time", H5T_IEEE_F64LE, {2, 3}, H5T_NATIVE_DOUBLE, t.data());
       },
       {"dataset /samples/time has shape [2][3], expected [S]"}},
      {"2^64 layers claimed in a 2-D dataset",
       [](hid_t f) {
         put_dataset(f, "/samples/layers/count", H5T_STD_I64LE, {hsize_t{1} << 32, hsize_t{1} << 33}, -1, nullptr,
                     true);
       },
       {"/samples/layers/count in", "more elements than can be counted"}},
      {"10^12 samples never written",
       [](hid_t f) { put_dataset(f, "/samples/time", H5T_IEEE_F64LE, {hsize_t{1} << 40}, -1, nullptr, true); },
       {"/samples/time", "damaged or incomplete file"}},
      {"invalid scene in /parameters/toml",
       [](hid_t f) {
         remove(f, "/parameters/toml");
         write_string_dataset(f, "/parameters/toml", "[grains]\ncount = -3\n", "/parameters/toml");
       },
       {"/parameters/toml is not a valid scene", "grains.count"}},
      {"an empty /parameters/toml",
       [](hid_t f) {
         remove(f, "/parameters/toml");
         write_string_dataset(f, "/parameters/toml", "", "/parameters/toml");
       },
       {"/parameters/toml is not a valid scene", "empty"}},
  };
}

TEST_F(HostileHdf5, RunFileCases) {
  const std::string path = dir_.file("run.h5");
  testing::write_synthetic_run(path, small_run());
  ASSERT_NO_THROW(analysis::read_run(path));
  for (const H5Case& c : run_cases()) {
    SCOPED_TRACE(c.name);
    testing::write_synthetic_run(path, small_run());
    edit_file(path, c.edit);
    expect_refused(read_run_file, path, c.expected);
  }
}

// Truncation at 64 cut points, a zero-length file, foreign files, and every reader given
// the other two kinds of Tremor file.
TEST_F(HostileHdf5, TruncatedEmptyAndForeignFilesAreRefusedByEveryReader) {
  struct Kind {
    const char* name;
    std::function<void(const std::string&)> write, read;
  };
  const std::vector<Kind> kinds = {
      {"packing", [](const std::string& p) { write_packing(p, small_packing()); }, read_packing_file},
      {"checkpoint", [](const std::string& p) { write_checkpoint(p, small_checkpoint()); }, read_checkpoint_file},
      {"run", [](const std::string& p) { testing::write_synthetic_run(p, small_run()); }, read_run_file},
  };
  for (const Kind& kind : kinds) {
    SCOPED_TRACE(kind.name);
    const std::string path = dir_.file(std::string(kind.name) + ".h5");
    kind.write(path);
    const std::string whole = read_text(path);
    ASSERT_GT(whole.size(), 1000u);
    constexpr std::size_t kCuts = 64;
    for (std::size_t k = 0; k < kCuts; ++k) {
      const std::size_t size = whole.size() * k / kCuts;
      SCOPED_TRACE("cut at " + std::to_string(size) + " of " + std::to_string(whole.size()) + " bytes");
      std::ofstream(path, std::ios::binary | std::ios::trunc) << whole.substr(0, size);
      expect_refused(kind.read, path, {size == 0 ? "not an HDF5 file" : ""});
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << garbage(4096, 7);
    expect_refused(kind.read, path, {"not an HDF5 file"});
    std::ofstream(path, std::ios::binary | std::ios::trunc) << quick_text();
    expect_refused(kind.read, path, {"not an HDF5 file"});
    expect_refused(kind.read, dir_.path().string(), {"not a regular file"});
    for (const Kind& other : kinds) {
      if (&other == &kind) continue;
      other.write(path);
      expect_refused(kind.read, path, {"format"});
    }
  }
}

// Bytes overwritten at 256 places (metadata and data alike): each file is either read (a
// changed value that is still valid) or refused with one line naming it and nothing on
// stderr; never a crash. Each read runs in a child process with a 3 s alarm, whose
// handler prints a backtrace. A damaged global heap (where HDF5 keeps variable-length
// strings) trips a bug of libhdf5 1.10.8 inside H5Aread: an endless loop, or under ASan a
// memcpy of negative size in H5HG_read (docs/robustness.md). No check in Tremor can reach
// inside that call, so a hang or crash whose backtrace is in libhdf5's global heap
// (H5HG_) is reported, not failed; any other hang or crash fails.
extern "C" void print_backtrace_and_exit(int) {
  void* frames[64];
  const int n = backtrace(frames, 64);
  backtrace_symbols_fd(frames, n, 2);
  _exit(20);
}

TEST_F(HostileHdf5, CorruptedBytesAreReadOrRefusedNeverACrash) {
  const std::string path = dir_.file("packing.h5");
  const std::string log = dir_.file("stderr.txt");
  write_packing(path, small_packing());
  const std::string whole = read_text(path);
  constexpr std::size_t kPlaces = 256;
  constexpr int kRead = 10, kRefused = 11, kBadMessage = 12;
  int read = 0, refused = 0;
  std::string library_faults;
  for (std::size_t k = 0; k < kPlaces; ++k) {
    std::string damaged = whole;
    const std::size_t at = (whole.size() * k) / kPlaces + k % 7;
    for (std::size_t b = at; b < std::min(at + 8, damaged.size()); ++b) damaged[b] = static_cast<char>(~damaged[b]);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << damaged;
    std::fflush(nullptr);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      if (std::freopen(log.c_str(), "w", stderr) == nullptr) _exit(3);
      void* warm_up[1];
      static_cast<void>(backtrace(warm_up, 1));  // loads the unwinder outside the handler
      std::signal(SIGALRM, print_backtrace_and_exit);
      alarm(3);
      int status = kRead;
      try {
        static_cast<void>(read_packing(path));
      } catch (const std::runtime_error& e) {
        const std::string message = e.what();
        status = one_line(message) && message.find(path) != std::string::npos ? kRefused : kBadMessage;
      } catch (...) {
        status = kBadMessage;
      }
      std::fflush(stderr);
      _exit(status);
    }
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    const std::string printed = read_text(log);
    const bool finished = WIFEXITED(status) && WEXITSTATUS(status) >= kRead && WEXITSTATUS(status) <= kBadMessage;
    const std::string where = "bytes " + std::to_string(at) + ".." + std::to_string(at + 7) + " overwritten";
    if (!finished) {
      if (printed.find("H5HG_") != std::string::npos) {
        library_faults +=
            " " + std::to_string(at) + (WIFEXITED(status) && WEXITSTATUS(status) == 20 ? " (hang)" : " (crash)");
        continue;
      }
      ADD_FAILURE() << "the reader crashed or hung, " << where << ":\n" << printed;
      continue;
    }
    EXPECT_NE(WEXITSTATUS(status), kBadMessage) << "bad message or exception, " << where;
    EXPECT_EQ(printed, "") << "printed on stderr, " << where;
    (WEXITSTATUS(status) == kRead ? read : refused)++;
  }
  EXPECT_GT(refused, 10);
  std::printf("corrupted packing files: %d refused, %d read, libhdf5 global-heap faults at:%s\n", refused, read,
              library_faults.empty() ? " none" : library_faults.c_str());
}

}  // namespace
}  // namespace tremor
