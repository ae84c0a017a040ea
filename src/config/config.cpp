// Scene files: parsing (toml++), --set overrides, validation, derived numbers, and the
// resolved configuration written back as TOML. physics.md sections 1-3 give the formulas;
// docs/scene.md documents every key.
#include "src/config/config.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tremor {
namespace {

// Packing fraction assumed for the gap estimate H.
constexpr double kGapPackingFraction = 0.6;
// Largest allowed number of free grains (grains.count) and of wall grains per wall.
constexpr std::int64_t kMaxGrains = 100000000;
// Scene text above this size is refused before parsing: a scene has a few dozen keys, so a
// bigger file is a mistake (a log, a binary, /dev/zero), and it bounds time and memory.
constexpr std::size_t kMaxSceneBytes = std::size_t{16} << 20;
// At most this many '.' outside strings and comments on one line. Dotted keys nest tables
// one level per '.', and toml++ recurses over the nesting (a 10^6-level key overflows the
// stack); Tremor's keys have one dot, and no key or value spans lines.
constexpr std::size_t kMaxDotsPerLine = 1000;
// Ranges of the dimensional keys (docs/scene.md), in units of d, rho and E.
constexpr double kMinDiameter = 1e-3, kMaxDiameter = 1e3;     // grain and wall diameters [d]
constexpr double kMinUnitScale = 1e-6, kMaxUnitScale = 1e6;   // grains.density [rho], contact.kn [E d]
constexpr double kMaxCellSide = 1e5;                          // cell.L [d]
constexpr double kMinPressure = 1e-12;                        // drive.pressure (p~)
constexpr double kMinAmplitude = 1e-9;                        // drive.amplitude when not 0 [d]

// ---------------------------------------------------------------------------------------
// Enum names

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

constexpr EnumName<SizeDistribution> kDistributionNames[] = {
    {SizeDistribution::uniform, "uniform"},
    {SizeDistribution::monodisperse, "monodisperse"},
    {SizeDistribution::bidisperse, "bidisperse"}};
constexpr EnumName<Damping> kDampingNames[] = {{Damping::restitution, "restitution"},
                                                   {Damping::lammps, "lammps"}};
constexpr EnumName<PrepareMode> kPrepareNames[] = {{PrepareMode::compress, "compress"},
                                                   {PrepareMode::file, "file"}};

template <typename E, std::size_t N>
const char* enum_name(const EnumName<E> (&names)[N], E value) {
  for (const auto& entry : names) {
    if (entry.value == value) return entry.name;
  }
  return "?";
}

template <typename E, std::size_t N>
std::string enum_choices(const EnumName<E> (&names)[N]) {
  std::string out;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) out += ", ";
    out += fmt::format("\"{}\"", names[i].name);
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Formatting

// A number for messages: shortest round-trip form.
std::string num(double x) { return fmt::format("{}", x); }

std::string one_line(std::string_view s) {
  std::string out(s);
  std::replace(out.begin(), out.end(), '\n', ' ');
  std::replace(out.begin(), out.end(), '\r', ' ');
  return out;
}

std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return std::string(s.substr(first, last - first + 1));
}

// A key as written in messages: bare keys as they are, any other one quoted and escaped, so
// that a key holding a line break or a control character cannot break the one-line message.
std::string key_text(std::string_view key) {
  const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
  });
  return bare ? std::string(key) : toml_string(key);
}

// "string \"abc\"", "float 1.5", ... for type errors.
std::string describe_node(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "string " + toml_string(n.as_string()->get());
    case toml::node_type::integer:
      return fmt::format("integer {}", n.as_integer()->get());
    case toml::node_type::floating_point:
      return "float " + toml_double(n.as_floating_point()->get());
    case toml::node_type::boolean:
      return n.as_boolean()->get() ? "boolean true" : "boolean false";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "an unknown value";
  }
}

// ---------------------------------------------------------------------------------------
// Reading a parsed document into Config

struct Override {
  std::string text;       // the whole "section.key=value" argument
  std::string raw_value;  // the text after '=' (used as a bare string for string keys)
};

class Reader {
 public:
  Reader(std::string source, std::map<std::string, Override> overrides)
      : source_(std::move(source)), overrides_(std::move(overrides)) {}

  // Prefix locating a value: "--set k=v: " for overrides, "file:line:col: " otherwise.
  std::string where(const std::string& full_key, const toml::node* n) const {
    const auto it = overrides_.find(full_key);
    if (it != overrides_.end()) return fmt::format("--set {}: ", it->second.text);
    if (n != nullptr && n->source().begin.line > 0) {
      return fmt::format("{}:{}:{}: ", source_, n->source().begin.line,
                         n->source().begin.column);
    }
    return source_.empty() ? std::string() : source_ + ": ";
  }

  [[noreturn]] void fail(const std::string& full_key, const toml::node* n,
                         const std::string& message) const {
    throw ConfigError(where(full_key, n) + message);
  }

  const Override* override_for(const std::string& full_key) const {
    const auto it = overrides_.find(full_key);
    return it == overrides_.end() ? nullptr : &it->second;
  }

 private:
  std::string source_;
  std::map<std::string, Override> overrides_;
};

class Section {
 public:
  // `table` may be null (section absent: every key keeps its default).
  Section(const Reader& reader, const toml::table* table, std::string name)
      : reader_(reader), table_(table), name_(std::move(name)) {}

  void number(const char* key, double& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    double value = 0;
    if (const auto* f = n->as_floating_point()) {
      value = f->get();
    } else if (const auto* i = n->as_integer()) {
      value = static_cast<double>(i->get());
    } else {
      fail(key, n, fmt::format("{}: expected a number, got {}", full(key), describe_node(*n)));
    }
    if (!std::isfinite(value)) {
      fail(key, n, fmt::format("{} = {}: must be a finite number", full(key), num(value)));
    }
    out = value;
  }

  // An integer key; values outside [lo, hi] are rejected here (they may not fit `out`).
  template <typename T>
  void integer(const char* key, T& out, std::int64_t lo, std::int64_t hi) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* i = n->as_integer();
    if (i == nullptr) {
      fail(key, n,
           fmt::format("{}: expected an integer, got {}", full(key), describe_node(*n)));
    }
    const std::int64_t value = i->get();
    if (value < lo || value > hi) {
      fail(key, n, fmt::format("{} = {}: must be in [{}, {}]", full(key), value, lo, hi));
    }
    out = static_cast<T>(value);
  }

  void boolean(const char* key, bool& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* b = n->as_boolean();
    if (b == nullptr) {
      fail(key, n,
           fmt::format("{}: expected true or false, got {}", full(key), describe_node(*n)));
    }
    out = b->get();
  }

  void string(const char* key, std::string& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    std::string value = string_value(key, n, "");
    // A NUL would silently cut a path short (prepare.packing) and cannot be stored in HDF5.
    if (value.find('\0') != std::string::npos)
      fail(key, n, fmt::format("{} = {}: must not contain NUL characters", full(key), toml_string(value)));
    out = std::move(value);
  }

  template <typename E, std::size_t N>
  void enumeration(const char* key, E& out, const EnumName<E> (&names)[N]) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const std::string value = string_value(key, n, " (one of " + enum_choices(names) + ")");
    for (const auto& entry : names) {
      if (value == entry.name) {
        out = entry.value;
        return;
      }
    }
    fail(key, n,
         fmt::format("{} = {}: must be one of {}", full(key), toml_string(value),
                     enum_choices(names)));
  }

  void vector3(const char* key, std::array<double, 3>& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* a = n->as_array();
    if (a == nullptr || a->size() != 3) {
      fail(key, n,
           fmt::format("{}: expected an array of 3 numbers [x, y, z], got {}", full(key),
                       a == nullptr ? describe_node(*n)
                                    : fmt::format("an array of {} elements", a->size())));
    }
    std::array<double, 3> value{};
    for (std::size_t k = 0; k < 3; ++k) {
      const toml::node& e = *a->get(k);
      if (const auto* f = e.as_floating_point()) {
        value[k] = f->get();
      } else if (const auto* i = e.as_integer()) {
        value[k] = static_cast<double>(i->get());
      } else {
        fail(key, n,
             fmt::format("{}[{}]: expected a number, got {}", full(key), k, describe_node(e)));
      }
      if (!std::isfinite(value[k])) {
        fail(key, n,
             fmt::format("{}[{}] = {}: must be a finite number", full(key), k, num(value[k])));
      }
    }
    out = value;
  }

  // Rejects every key of the table that no reader function asked for.
  void finish() const {
    if (table_ == nullptr) return;
    for (const auto& [k, node] : *table_) {
      const std::string key(k.str());
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::string list;
      for (const auto& known : known_) list += (list.empty() ? "" : ", ") + known;
      const std::string full_key = name_ + "." + key_text(key);
      reader_.fail(full_key, &node,
                   fmt::format("unknown key {} (keys of [{}]: {})", full_key, name_, list));
    }
  }

 private:
  const toml::node* find(const char* key) {
    known_.emplace_back(key);
    return table_ == nullptr ? nullptr : table_->get(key);
  }

  std::string full(const char* key) const {
    return name_.empty() ? std::string(key) : name_ + "." + key;
  }

  [[noreturn]] void fail(const char* key, const toml::node* n, const std::string& msg) const {
    reader_.fail(full(key), n, msg);
  }

  std::string string_value(const char* key, const toml::node* n, const std::string& hint) {
    if (const auto* s = n->as_string()) return s->get();
    // --set name=2024: the value is TOML for an integer, but the key wants a string.
    if (const Override* o = reader_.override_for(full(key))) return o->raw_value;
    fail(key, n,
         fmt::format("{}: expected a string{}, got {}", full(key), hint, describe_node(*n)));
  }

  const Reader& reader_;
  const toml::table* table_;
  std::string name_;
  std::vector<std::string> known_;
};

constexpr const char* kSections[] = {"grains", "contact", "cell",     "walls",  "drive",
                                     "time",   "prepare", "neighbor", "output", "sample", "check"};
constexpr const char* kTopLevelKeys[] = {"seed", "name"};

bool is_section(std::string_view name) {
  return std::any_of(std::begin(kSections), std::end(kSections),
                     [&](const char* s) { return name == s; });
}
bool is_top_level_key(std::string_view name) {
  return std::any_of(std::begin(kTopLevelKeys), std::end(kTopLevelKeys),
                     [&](const char* s) { return name == s; });
}

std::string section_list() {
  std::string out;
  for (const char* s : kSections) out += fmt::format("{}[{}]", out.empty() ? "" : ", ", s);
  return out;
}

const toml::table* section_table(const Reader& reader, const toml::table& root,
                                 const char* name) {
  const toml::node* n = root.get(name);
  if (n == nullptr) return nullptr;
  const toml::table* t = n->as_table();
  if (t == nullptr) {
    reader.fail(name, n,
                fmt::format("{}: expected a table [{}], got {}", name, name, describe_node(*n)));
  }
  return t;
}

Config read_document(const toml::table& root, const Reader& reader) {
  // Unknown top-level entries first: a misspelt section would otherwise go unnoticed.
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (is_section(key) || is_top_level_key(key)) continue;
    if (node.is_table()) {
      reader.fail(key, &node,
                  fmt::format("unknown section [{}] (sections: {})", key_text(key), section_list()));
    }
    reader.fail(key, &node,
                fmt::format("unknown key {} (top-level keys: seed, name; sections: {})", key_text(key),
                            section_list()));
  }

  Config c;
  {
    Section s(reader, &root, "");
    s.integer("seed", c.seed, 0, std::numeric_limits<std::int64_t>::max());
    s.string("name", c.name);
  }
  {
    Section s(reader, section_table(reader, root, "grains"), "grains");
    auto& g = c.grains;
    s.integer("count", g.count, 1, kMaxGrains);
    s.enumeration("distribution", g.distribution, kDistributionNames);
    s.number("diameter_min", g.diameter_min);
    s.number("diameter_max", g.diameter_max);
    s.number("diameter_small", g.diameter_small);
    s.number("diameter_large", g.diameter_large);
    s.number("fraction_large", g.fraction_large);
    s.number("density", g.density);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "contact"), "contact");
    auto& k = c.contact;
    s.number("kn", k.kn);
    s.number("kt_over_kn", k.kt_over_kn);
    s.enumeration("damping", k.damping, kDampingNames);
    s.number("restitution", k.restitution);
    s.number("gamma_n", k.gamma_n);
    s.number("gammat_over_gamman", k.gammat_over_gamman);
    s.number("friction", k.friction);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "cell"), "cell");
    s.number("L", c.cell.L);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "walls"), "walls");
    auto& w = c.walls;
    s.number("diameter", w.diameter);
    s.number("spacing", w.spacing);
    s.number("jitter", w.jitter);
    s.number("top_mass", w.top_mass);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "drive"), "drive");
    auto& d = c.drive;
    s.number("pressure", d.pressure);
    s.number("wall_speed", d.wall_speed);
    s.number("inertial_number", d.inertial_number);
    s.number("gamma", d.gamma);
    s.number("amplitude", d.amplitude);
    s.number("frequency", d.frequency);
    s.vector3("gravity", d.gravity);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "time"), "time");
    auto& t = c.time;
    s.number("dt", t.dt);
    s.number("dt_over_tc", t.dt_over_tc);
    s.boolean("force_dt", t.force_dt);
    s.number("strain", t.strain);
    s.integer("steps", t.steps, 0, std::numeric_limits<std::int64_t>::max());
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "prepare"), "prepare");
    auto& p = c.prepare;
    s.enumeration("mode", p.mode, kPrepareNames);
    s.string("packing", p.packing);
    s.number("initial_fraction", p.initial_fraction);
    s.number("drag", p.drag);
    s.number("ke_tolerance", p.ke_tolerance);
    s.number("wall_speed_tolerance", p.wall_speed_tolerance);
    s.integer("max_steps", p.max_steps, 1, std::numeric_limits<std::int64_t>::max());
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "neighbor"), "neighbor");
    s.number("skin", c.neighbor.skin);
    s.integer("sort_every", c.neighbor.sort_every, 0, std::numeric_limits<std::int64_t>::max());
    s.number("near_skin", c.neighbor.near_skin);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "output"), "output");
    s.integer("thermo_every", c.output.thermo_every, 1,
              std::numeric_limits<std::int64_t>::max());
    s.number("progress_interval", c.output.progress_interval);
    s.integer("snapshot_every", c.output.snapshot_every, 0, std::numeric_limits<std::int64_t>::max());
    s.integer("checkpoint_every", c.output.checkpoint_every, 0, std::numeric_limits<std::int64_t>::max());
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "sample"), "sample");
    s.integer("every", c.sample.every, 1, std::numeric_limits<std::int64_t>::max());
    s.number("layer_thickness", c.sample.layer_thickness);
    s.number("layer_offset", c.sample.layer_offset);
    s.finish();
  }
  {
    Section s(reader, section_table(reader, root, "check"), "check");
    s.boolean("enabled", c.check.enabled);
    s.integer("every", c.check.every, 1, std::numeric_limits<std::int64_t>::max());
    s.number("max_overlap", c.check.max_overlap);
    s.number("ke_jump", c.check.ke_jump);
    s.number("gap_min", c.check.gap_min);
    s.number("gap_max", c.check.gap_max);
    s.boolean("keep_last_good", c.check.keep_last_good);
    s.finish();
  }
  return c;
}

// ---------------------------------------------------------------------------------------
// Parsing

// Refuses, before toml++ sees it, text over kMaxSceneBytes and a line with more than
// kMaxDotsPerLine '.' outside strings and comments (see the constants).
void check_scene_text(std::string_view text, const std::string& source_name) {
  if (text.size() > kMaxSceneBytes) {
    throw ConfigError(fmt::format("{}: {} bytes or more, above the 16 MiB limit for a scene file",
                                  source_name, text.size()));
  }
  enum class Lex { code, comment, basic, literal, ml_basic, ml_literal } state = Lex::code;
  std::size_t line = 1, column = 0, dots = 0;
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    ++column;
    const std::string_view rest = text.substr(k);
    switch (state) {
      case Lex::code:
        if (ch == '#') state = Lex::comment;
        else if (rest.substr(0, 3) == "\"\"\"") state = Lex::ml_basic, k += 2;
        else if (rest.substr(0, 3) == "'''") state = Lex::ml_literal, k += 2;
        else if (ch == '"') state = Lex::basic;
        else if (ch == '\'') state = Lex::literal;
        else if (ch == '.' && ++dots > kMaxDotsPerLine) {
          throw ConfigError(fmt::format(
              "{}:{}:{}: more than {} '.' on one line outside strings and comments: keys nested this deep "
              "are not scene keys (section.key)", source_name, line, column, kMaxDotsPerLine));
        }
        break;
      case Lex::comment: break;
      case Lex::basic:
        if (ch == '\\') ++k;
        else if (ch == '"') state = Lex::code;
        break;
      case Lex::literal:
        if (ch == '\'') state = Lex::code;
        break;
      case Lex::ml_basic:
        if (ch == '\\') ++k;
        else if (rest.substr(0, 3) == "\"\"\"") state = Lex::code, k += 2;
        break;
      case Lex::ml_literal:
        if (rest.substr(0, 3) == "'''") state = Lex::code, k += 2;
        break;
    }
    if (k < text.size() && text[k] == '\n') {
      ++line;
      column = 0;
      dots = 0;
      if (state == Lex::comment || state == Lex::basic || state == Lex::literal) state = Lex::code;
    }
  }
}

toml::table parse_toml(std::string_view text, const std::string& source_name) {
  check_scene_text(text, source_name);
#if TOML_EXCEPTIONS
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, begin.line, begin.column,
                                  one_line(e.description())));
  }
#else
  toml::parse_result result = toml::parse(text, source_name);
  if (!result) {
    const auto& e = result.error();
    const auto& begin = e.source().begin;
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, begin.line, begin.column,
                                  one_line(e.description())));
  }
  return std::move(result).table();
#endif
}

// The value of a --set as a TOML node; a value that is not TOML becomes a string.
toml::table parse_override_value(const std::string& value) {
  const std::string doc = "v = " + value;
#if TOML_EXCEPTIONS
  try {
    toml::table t = toml::parse(doc, std::string_view("--set"));
    if (t.size() == 1 && t.contains("v")) return t;
  } catch (const toml::parse_error&) {
  }
#else
  toml::parse_result result = toml::parse(doc, std::string_view("--set"));
  if (result && result.table().size() == 1 && result.table().contains("v")) {
    return std::move(result).table();
  }
#endif
  toml::table t;
  t.insert("v", value);
  return t;
}

std::map<std::string, Override> apply_overrides(toml::table& root,
                                                const std::vector<std::string>& overrides) {
  std::map<std::string, Override> applied;
  for (const std::string& text : overrides) {
    if (text.find_first_of("\n\r") != std::string::npos) {
      throw ConfigError(fmt::format("--set {}: must be on one line", toml_string(text)));
    }
    const auto eq = text.find('=');
    if (eq == std::string::npos) {
      throw ConfigError(fmt::format(
          "--set {}: expected section.key=value (e.g. drive.gamma=10)", text));
    }
    const std::string key = trim(std::string_view(text).substr(0, eq));
    const std::string value = trim(std::string_view(text).substr(eq + 1));
    if (key.empty()) {
      throw ConfigError(fmt::format("--set {}: expected section.key=value", text));
    }
    if (value.empty()) {
      throw ConfigError(fmt::format("--set {}: missing value after '='", text));
    }
    const auto dot = key.find('.');
    toml::table parsed = parse_override_value(value);
    toml::node& node = *parsed.get("v");
    if (dot == std::string::npos) {
      if (is_section(key)) {
        throw ConfigError(fmt::format(
            "--set {}: [{}] is a section; give a key in it, as {}.KEY=VALUE", text, key, key));
      }
      if (!is_top_level_key(key)) {
        throw ConfigError(fmt::format(
            "--set {}: unknown key {} (top-level keys: seed, name; sections: {})", text, key,
            section_list()));
      }
      root.insert_or_assign(key, std::move(node));
    } else {
      const std::string section = key.substr(0, dot);
      const std::string name = key.substr(dot + 1);
      if (!is_section(section)) {
        throw ConfigError(fmt::format("--set {}: unknown key {}: no section [{}] (sections: {})",
                                      text, key, section, section_list()));
      }
      if (name.empty() || name.find('.') != std::string::npos) {
        throw ConfigError(fmt::format("--set {}: unknown key {}", text, key));
      }
      toml::node* sec = root.get(section);
      if (sec == nullptr) {
        root.insert(section, toml::table{});
        sec = root.get(section);
      }
      toml::table* table = sec->as_table();
      if (table == nullptr) {
        throw ConfigError(
            fmt::format("--set {}: {} in the scene is not a table [{}]", text, section, section));
      }
      table->insert_or_assign(name, std::move(node));
    }
    applied[key] = Override{text, value};
  }
  return applied;
}

// ---------------------------------------------------------------------------------------
// Validation helpers

[[noreturn]] void bad(const std::string& key, double value, const std::string& what) {
  throw ConfigError(fmt::format("{} = {}: {}", key, num(value), what));
}

// lo/hi with open (exclusive) or closed ends; hi = +inf for none. NaN and Inf always fail.
void require(const std::string& key, double value, double lo, bool lo_open, double hi,
             bool hi_open) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) &&
                  (hi_open ? value < hi : value <= hi);
  if (ok) return;
  std::string range;
  if (std::isinf(hi)) {
    range = fmt::format("must be {} {}", lo_open ? ">" : ">=", num(lo));
  } else {
    range = fmt::format("must be in {}{}, {}{}", lo_open ? "(" : "[", num(lo), num(hi),
                        hi_open ? ")" : "]");
  }
  if (!std::isfinite(value)) range = "must be a finite number and " + range.substr(5);
  bad(key, value, range);
}

constexpr double kInf = std::numeric_limits<double>::infinity();

void require_positive(const std::string& key, double v) { require(key, v, 0, true, kInf, false); }
void require_nonnegative(const std::string& key, double v) {
  require(key, v, 0, false, kInf, false);
}
void require_finite(const std::string& key, double v) {
  if (!std::isfinite(v)) bad(key, v, "must be a finite number");
}

double grain_mass(double density, double diameter) {
  return density * pi * diameter * diameter * diameter / 6.0;
}

// Smallest, largest and mean-cube diameters of the size distribution (d).
struct Sizes {
  double d_min = 1, d_max = 1, mean_d3 = 1;
};

Sizes grain_sizes(const GrainsConfig& g) {
  Sizes s;
  switch (g.distribution) {
    case SizeDistribution::monodisperse:
      break;  // every grain has diameter d = 1
    case SizeDistribution::uniform: {
      const double a = g.diameter_min;
      const double b = g.diameter_max;
      s.d_min = a;
      s.d_max = b;
      s.mean_d3 = b > a ? (b * b * b * b - a * a * a * a) / (4.0 * (b - a)) : a * a * a;
      break;
    }
    case SizeDistribution::bidisperse: {
      const double sm = g.diameter_small;
      const double lg = g.diameter_large;
      const double f = g.fraction_large;
      s.d_min = f < 1 ? sm : lg;
      s.d_max = f > 0 ? lg : sm;
      s.mean_d3 = (1 - f) * sm * sm * sm + f * lg * lg * lg;
      break;
    }
  }
  return s;
}

// The normal contact of effective mass m_eff under the scene's damping
// (kernels/contact/hooke_params.hpp): gamma_n from contact.restitution, or contact.gamma_n.
NormalContact contact_of(const ContactConfig& k, double m_eff) {
  const double gamma_n = k.damping == Damping::restitution ? restitution_gamma_n(k.kn, k.restitution, m_eff) : k.gamma_n;
  return normal_contact(k.kn, gamma_n, m_eff);
}

std::string bool_text(bool b) { return b ? "true" : "false"; }

}  // namespace

// Shortest text that reads back to the same double, always recognisable as a TOML float.
std::string toml_double(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  std::string s = fmt::format("{}", x);
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

// TOML basic string with escapes, quotes included.
std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\t': out += "\\t"; break;
      case '\n': out += "\\n"; break;
      case '\f': out += "\\f"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(c));
        } else {
          out += ch;
        }
    }
  }
  out += '"';
  return out;
}


// -----------------------------------------------------------------------------------------

Config parse_config(const std::string& toml_text, const std::string& source_name,
                    const std::vector<std::string>& overrides) {
  toml::table root = parse_toml(toml_text, source_name);
  if (root.empty() && overrides.empty()) {
    throw ConfigError(fmt::format("{}: the scene is empty (no keys; docs/scene.md lists them)",
                                  source_name.empty() ? std::string("scene") : source_name));
  }
  std::map<std::string, Override> applied = apply_overrides(root, overrides);
  std::map<std::string, std::string> set_texts;  // key -> the --set that gave its value
  for (const auto& [key, o] : applied) set_texts[key] = o.text;
  const Reader reader(source_name, std::move(applied));
  Config config = read_document(root, reader);
  try {
    resolve(config);
  } catch (const ConfigError& e) {
    // resolve()'s messages start with the key they blame ("drive.pressure = 5: ..."): a key
    // given by --set is blamed on that --set, not on the scene file.
    const std::string message = e.what();
    const std::string key = message.substr(0, std::min(message.find(" = "), message.find(": ")));
    if (const auto it = set_texts.find(key); it != set_texts.end())
      throw ConfigError(fmt::format("--set {}: {}", it->second, message));
    if (source_name.empty()) throw;
    throw ConfigError(source_name + ": " + message);
  }
  return config;
}

Config load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(fmt::format("cannot read scene file '{}': it is a directory", path));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(
        fmt::format("cannot open scene file '{}': {}", path, std::strerror(errno)));
  }
  // In blocks, up to one block past the limit, so that endless input (/dev/zero) is refused
  // too; a scene is a few kB, so no buffer of the limit's size is filled first.
  std::string text;
  std::array<char, 1 << 16> block;
  while (in && text.size() <= kMaxSceneBytes) {
    in.read(block.data(), static_cast<std::streamsize>(block.size()));
    text.append(block.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw ConfigError(fmt::format("cannot read scene file '{}'", path));
  return parse_config(text, path, overrides);
}

void resolve(Config& c) {
  const auto& g = c.grains;
  const auto& k = c.contact;
  const auto& w = c.walls;
  const auto& d = c.drive;
  const auto& t = c.time;
  const auto& p = c.prepare;
  DerivedConfig out;

  // --- per-key ranges ------------------------------------------------------------------
  if (c.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    throw ConfigError(fmt::format("seed = {}: must be in [0, {}]", c.seed,
                                  std::numeric_limits<std::int64_t>::max()));
  }
  if (g.count < 1 || g.count > kMaxGrains) {
    throw ConfigError(
        fmt::format("grains.count = {}: must be in [1, {}]", g.count, kMaxGrains));
  }
  // Lengths, densities and stiffnesses are in units of d, rho and E (physics.md): bounded
  // to a range around 1 wide enough for any scene, so that masses, contact times and the
  // other derived numbers stay finite and positive (5e-324 or 1e300 would not).
  require("grains.diameter_min", g.diameter_min, kMinDiameter, false, kMaxDiameter, false);
  require("grains.diameter_max", g.diameter_max, kMinDiameter, false, kMaxDiameter, false);
  require("grains.diameter_small", g.diameter_small, kMinDiameter, false, kMaxDiameter, false);
  require("grains.diameter_large", g.diameter_large, kMinDiameter, false, kMaxDiameter, false);
  require("grains.fraction_large", g.fraction_large, 0, false, 1, false);
  require("grains.density", g.density, kMinUnitScale, false, kMaxUnitScale, false);
  if (g.diameter_min > g.diameter_max) {
    bad("grains.diameter_min", g.diameter_min,
        fmt::format("must be <= grains.diameter_max = {}", num(g.diameter_max)));
  }
  if (g.diameter_small >= g.diameter_large) {
    bad("grains.diameter_small", g.diameter_small,
        fmt::format("must be < grains.diameter_large = {}", num(g.diameter_large)));
  }

  require("contact.kn", k.kn, kMinUnitScale, false, kMaxUnitScale, false);
  // k_t > 0: a sliding contact's history is reset to the one that gives the capped force,
  // xi = -(F_cap + eta_t v_t) / k_t (LAMMPS' gran/hooke/history), which k_t = 0 makes NaN.
  if (!(k.kt_over_kn >= kMinUnitScale && k.kt_over_kn <= 1))
    bad("contact.kt_over_kn", k.kt_over_kn,
        fmt::format("must be {}in [{}, 1] (k_t = 0 leaves the sliding history undefined: it is divided by k_t)",
                    std::isfinite(k.kt_over_kn) ? "" : "a finite number ", num(kMinUnitScale)));
  require("contact.restitution", k.restitution, 0, true, 1, false);
  require_nonnegative("contact.gamma_n", k.gamma_n);
  require("contact.gammat_over_gamman", k.gammat_over_gamman, 0, false, 1, false);
  require("contact.friction", k.friction, 0, false, 10, false);
  if (k.damping == Damping::restitution && k.gamma_n != 0) {
    bad("contact.gamma_n", k.gamma_n,
        "only used with contact.damping = \"lammps\" (\"restitution\" computes it per pair "
        "from contact.restitution); remove it or set it to 0");
  }

  require("cell.L", c.cell.L, 0, true, kMaxCellSide, false);

  require("walls.diameter", w.diameter, kMinDiameter, false, kMaxDiameter, false);
  require_positive("walls.spacing", w.spacing);
  if (!(w.jitter >= 0 && w.jitter < 0.5 * w.spacing)) {
    bad("walls.jitter", w.jitter,
        fmt::format("must be in [0, 0.5 walls.spacing) = [0, {})", num(0.5 * w.spacing)));
  }
  require_nonnegative("walls.top_mass", w.top_mass);

  require("drive.pressure", d.pressure, kMinPressure, false, 0.1, false);
  require_nonnegative("drive.wall_speed", d.wall_speed);
  require("drive.inertial_number", d.inertial_number, 0, false, 1, false);
  require_nonnegative("drive.gamma", d.gamma);
  require("drive.amplitude", d.amplitude, 0, false, 10, false);
  if (d.amplitude > 0 && d.amplitude < kMinAmplitude) {
    bad("drive.amplitude", d.amplitude, fmt::format("must be 0 (no vibration) or in [{}, 10]", num(kMinAmplitude)));
  }
  require_nonnegative("drive.frequency", d.frequency);
  for (std::size_t i = 0; i < 3; ++i) {
    require_finite(fmt::format("drive.gravity[{}]", i), d.gravity[i]);
  }

  require_nonnegative("time.dt", t.dt);
  require("time.dt_over_tc", t.dt_over_tc, 0, true, 1, false);
  require_nonnegative("time.strain", t.strain);
  if (t.steps < 0) {
    throw ConfigError(fmt::format("time.steps = {}: must be >= 0", t.steps));
  }

  require("prepare.initial_fraction", p.initial_fraction, 0, true, 0.5, false);
  require_nonnegative("prepare.drag", p.drag);
  require_positive("prepare.ke_tolerance", p.ke_tolerance);
  require_positive("prepare.wall_speed_tolerance", p.wall_speed_tolerance);
  if (p.max_steps < 1) {
    throw ConfigError(fmt::format("prepare.max_steps = {}: must be >= 1", p.max_steps));
  }
  if (p.mode == PrepareMode::file && p.packing.empty()) {
    throw ConfigError(
        "prepare.packing: prepare.mode = \"file\" needs a packing file (prepare.packing = "
        "\"PATH\")");
  }
  if (p.mode == PrepareMode::compress && !p.packing.empty()) {
    throw ConfigError(fmt::format(
        "prepare.packing = {}: only used with prepare.mode = \"file\" (mode is \"compress\")",
        toml_string(p.packing)));
  }

  require("neighbor.skin", c.neighbor.skin, 0, true, 1, false);
  if (!(c.neighbor.near_skin >= 0 && c.neighbor.near_skin <= c.neighbor.skin)) {
    throw ConfigError(fmt::format("neighbor.near_skin = {}: must be in [0, neighbor.skin = {}]",
                                  num(c.neighbor.near_skin), num(c.neighbor.skin)));
  }

  if (c.output.thermo_every < 1) {
    throw ConfigError(
        fmt::format("output.thermo_every = {}: must be >= 1", c.output.thermo_every));
  }
  require_nonnegative("output.progress_interval", c.output.progress_interval);
  if (c.output.snapshot_every < 0)
    throw ConfigError(fmt::format("output.snapshot_every = {}: must be >= 0 (0 = no snapshots)", c.output.snapshot_every));
  if (c.output.checkpoint_every < 0)
    throw ConfigError(fmt::format("output.checkpoint_every = {}: must be >= 0 (0 = no checkpoints)",
                                  c.output.checkpoint_every));

  if (c.sample.every < 1) {
    throw ConfigError(fmt::format("sample.every = {}: must be >= 1", c.sample.every));
  }
  require("sample.layer_thickness", c.sample.layer_thickness, 0.05, false, 10, false);
  if (!(std::isfinite(c.sample.layer_offset) && c.sample.layer_offset >= 0 &&
        c.sample.layer_offset < c.sample.layer_thickness))
    throw ConfigError(fmt::format("sample.layer_offset = {}: must be in [0, sample.layer_thickness = {})",
                                  num(c.sample.layer_offset), num(c.sample.layer_thickness)));

  if (c.check.every < 1)
    throw ConfigError(fmt::format("check.every = {}: must be >= 1 (the check runs every this many steps, and at "
                                  "every output event)",
                                  c.check.every));
  require("check.max_overlap", c.check.max_overlap, 0, true, 1, false);
  require("check.ke_jump", c.check.ke_jump, 1, true, std::numeric_limits<double>::infinity(), false);
  require("check.gap_min", c.check.gap_min, 0, false, 1, true);
  require("check.gap_max", c.check.gap_max, 1, true, std::numeric_limits<double>::infinity(), false);

  // --- geometry ------------------------------------------------------------------------
  const Sizes sizes = grain_sizes(g);
  {
    const double by_grain = 4.0 * sizes.d_max;
    const double by_cutoff = 2.0 * (sizes.d_max + c.neighbor.skin);
    const double min_L = std::max(by_grain, by_cutoff);
    if (!(c.cell.L >= min_L)) {
      bad("cell.L", c.cell.L,
          by_grain >= by_cutoff
              ? fmt::format("must be >= {} (4 x the largest grain diameter {})", num(min_L),
                            num(sizes.d_max))
              : fmt::format("must be >= {} (2 x the neighbour cutoff: largest diameter {} + "
                            "neighbor.skin {})",
                            num(min_L), num(sizes.d_max), num(c.neighbor.skin)));
    }
  }
  {
    const double n = std::round(c.cell.L / w.spacing);
    if (n < 1 || std::abs(n * w.spacing - c.cell.L) > 1e-9 * c.cell.L) {
      bad("walls.spacing", w.spacing,
          fmt::format("cell.L = {} must be a whole multiple of it (within 1e-9 L)",
                      num(c.cell.L)));
    }
    if (n * n > static_cast<double>(kMaxGrains)) {
      bad("walls.spacing", w.spacing,
          fmt::format("gives {} wall grains per wall, more than {}", n * n, kMaxGrains));
    }
    const int per_side = static_cast<int>(n);
    out.wall_grains_per_wall = per_side * per_side;
  }

  // --- drive ---------------------------------------------------------------------------
  if (d.wall_speed > 0 && d.inertial_number > 0) {
    throw ConfigError(fmt::format(
        "drive.wall_speed = {} and drive.inertial_number = {}: give only one of them",
        num(d.wall_speed), num(d.inertial_number)));
  }
  if (d.gamma > 0 && d.frequency > 0) {
    throw ConfigError(
        fmt::format("drive.gamma = {} and drive.frequency = {}: give only one of them (with "
                    "drive.amplitude)",
                    num(d.gamma), num(d.frequency)));
  }
  if ((d.gamma > 0 || d.frequency > 0) && d.amplitude == 0) {
    throw ConfigError(fmt::format("drive.amplitude = 0: drive.{} = {} needs an amplitude > 0",
                                  d.gamma > 0 ? "gamma" : "frequency",
                                  num(d.gamma > 0 ? d.gamma : d.frequency)));
  }
  if (d.amplitude > 0 && d.gamma == 0 && d.frequency == 0) {
    bad("drive.amplitude", d.amplitude,
        "set drive.gamma or drive.frequency as well (or amplitude = 0 for no vibration)");
  }

  const double rho = g.density;
  out.pressure = d.pressure * k.kn;  // p = p~ E, E = kn/d, d = 1
  out.inertial_time = std::sqrt(rho / out.pressure);
  const double mean_volume = pi / 6.0 * sizes.mean_d3;
  out.gap_estimate = static_cast<double>(g.count) * mean_volume /
                     (kGapPackingFraction * c.cell.L * c.cell.L);
  if (d.wall_speed > 0) {
    out.wall_speed = d.wall_speed;
  } else if (d.inertial_number > 0) {
    out.wall_speed = d.inertial_number * out.gap_estimate / out.inertial_time;
  }
  out.amplitude = d.amplitude;
  if (d.gamma > 0) {
    out.frequency = std::sqrt(d.gamma * out.pressure / (rho * out.amplitude)) / (2.0 * pi);
  } else {
    out.frequency = d.frequency;
  }

  // --- contact time and time step ------------------------------------------------------
  const double m_eff_min = 0.5 * grain_mass(rho, sizes.d_min);  // the two smallest grains
  const NormalContact lightest = contact_of(k, m_eff_min);
  if (k.damping == Damping::lammps && !(k.gamma_n < 2.0 * lightest.w0)) {
    bad("contact.gamma_n", k.gamma_n,
        fmt::format("must be < 2 sqrt(kn/m_eff) = {} (critical damping of the lightest pair, "
                    "m_eff = {})",
                    num(2.0 * lightest.w0), num(m_eff_min)));
  }
  out.tc_min = lightest.tc;
  const double dt_limit = out.tc_min / 5.0;
  if (t.dt > 0) {
    out.dt = t.dt;
    if (!t.force_dt && t.dt > dt_limit * (1 + 1e-12)) {
      bad("time.dt", t.dt,
          fmt::format("must be <= t_c,min/5 = {} (t_c,min = {}); set time.force_dt = true to "
                      "allow it",
                      num(dt_limit), num(out.tc_min)));
    }
  } else {
    out.dt = t.dt_over_tc * out.tc_min;
    if (!t.force_dt && out.dt > dt_limit * (1 + 1e-12)) {
      bad("time.dt_over_tc", t.dt_over_tc,
          fmt::format("gives time.dt = {}, above t_c,min/5 = {}: must be <= 0.2, or set "
                      "time.force_dt = true",
                      num(out.dt), num(dt_limit)));
    }
  }

  // --- shear phase length --------------------------------------------------------------
  if (t.steps > 0) {
    out.shear_steps = t.steps;
  } else if (t.strain > 0) {
    if (out.wall_speed == 0) {
      throw ConfigError(
          "time.strain needs a shear: set drive.wall_speed or drive.inertial_number, or give "
          "time.steps");
    }
    const double steps = std::ceil(t.strain * out.gap_estimate / (out.wall_speed * out.dt));
    if (!(steps <= 1e18)) {
      bad("time.strain", t.strain,
          fmt::format("needs {} steps (strain H / (v dt) with v = {} from {} and dt = {} from {}), more than 1e18",
                      num(steps), num(out.wall_speed), d.wall_speed > 0 ? "drive.wall_speed" : "drive.inertial_number",
                      num(out.dt), t.dt > 0 ? "time.dt" : "time.dt_over_tc"));
    }
    out.shear_steps = static_cast<std::int64_t>(steps);
  } else {
    out.shear_steps = 0;
  }

  // --- top wall ------------------------------------------------------------------------
  out.mass_top_wall = w.top_mass > 0 ? w.top_mass
                                     : out.wall_grains_per_wall * grain_mass(rho, w.diameter);

  c.derived = out;
}

std::string to_toml(const Config& c) {
  std::string s;
  auto line = [&s](const char* key, const std::string& value) {
    s += fmt::format("{} = {}\n", key, value);
  };
  auto dbl = [&line](const char* key, double v) { line(key, toml_double(v)); };
  auto integer = [&line](const char* key, auto v) { line(key, fmt::format("{}", v)); };

  s += "# Tremor scene, resolved: every key with its value (defaults filled in).\n";
  integer("seed", c.seed);
  line("name", toml_string(c.name));

  const auto& g = c.grains;
  s += "\n[grains]\n";
  integer("count", g.count);
  line("distribution", toml_string(enum_name(kDistributionNames, g.distribution)));
  dbl("diameter_min", g.diameter_min);
  dbl("diameter_max", g.diameter_max);
  dbl("diameter_small", g.diameter_small);
  dbl("diameter_large", g.diameter_large);
  dbl("fraction_large", g.fraction_large);
  dbl("density", g.density);

  const auto& k = c.contact;
  s += "\n[contact]\n";
  dbl("kn", k.kn);
  dbl("kt_over_kn", k.kt_over_kn);
  line("damping", toml_string(enum_name(kDampingNames, k.damping)));
  dbl("restitution", k.restitution);
  dbl("gamma_n", k.gamma_n);
  dbl("gammat_over_gamman", k.gammat_over_gamman);
  dbl("friction", k.friction);

  s += "\n[cell]\n";
  dbl("L", c.cell.L);

  const auto& w = c.walls;
  s += "\n[walls]\n";
  dbl("diameter", w.diameter);
  dbl("spacing", w.spacing);
  dbl("jitter", w.jitter);
  dbl("top_mass", w.top_mass);

  const auto& d = c.drive;
  s += "\n[drive]\n";
  dbl("pressure", d.pressure);
  dbl("wall_speed", d.wall_speed);
  dbl("inertial_number", d.inertial_number);
  dbl("gamma", d.gamma);
  dbl("amplitude", d.amplitude);
  dbl("frequency", d.frequency);
  line("gravity", fmt::format("[{}, {}, {}]", toml_double(d.gravity[0]),
                              toml_double(d.gravity[1]), toml_double(d.gravity[2])));

  const auto& t = c.time;
  s += "\n[time]\n";
  dbl("dt", t.dt);
  dbl("dt_over_tc", t.dt_over_tc);
  line("force_dt", bool_text(t.force_dt));
  dbl("strain", t.strain);
  integer("steps", t.steps);

  const auto& p = c.prepare;
  s += "\n[prepare]\n";
  line("mode", toml_string(enum_name(kPrepareNames, p.mode)));
  line("packing", toml_string(p.packing));
  dbl("initial_fraction", p.initial_fraction);
  dbl("drag", p.drag);
  dbl("ke_tolerance", p.ke_tolerance);
  dbl("wall_speed_tolerance", p.wall_speed_tolerance);
  integer("max_steps", p.max_steps);

  s += "\n[neighbor]\n";
  dbl("skin", c.neighbor.skin);
  integer("sort_every", c.neighbor.sort_every);
  dbl("near_skin", c.neighbor.near_skin);

  s += "\n[output]\n";
  integer("thermo_every", c.output.thermo_every);
  dbl("progress_interval", c.output.progress_interval);
  integer("snapshot_every", c.output.snapshot_every);
  integer("checkpoint_every", c.output.checkpoint_every);

  s += "\n[sample]\n";
  integer("every", c.sample.every);
  dbl("layer_thickness", c.sample.layer_thickness);
  dbl("layer_offset", c.sample.layer_offset);

  s += "\n[check]\n";
  line("enabled", bool_text(c.check.enabled));
  integer("every", c.check.every);
  dbl("max_overlap", c.check.max_overlap);
  dbl("ke_jump", c.check.ke_jump);
  dbl("gap_min", c.check.gap_min);
  dbl("gap_max", c.check.gap_max);
  line("keep_last_good", bool_text(c.check.keep_last_good));
  return s;
}

std::string ensemble_mismatch(const Config& first, const Config& c) {
  if (c.neighbor.sort_every != 0)
    return fmt::format("neighbor.sort_every = {}: the ensemble layout needs 0 (its systems share one state, which is "
                       "not re-ordered)",
                       c.neighbor.sort_every);
  if (c.cell.L != first.cell.L)
    return fmt::format("cell.L = {}, the first point has {}: the ensemble layout needs one L", c.cell.L, first.cell.L);
  if (c.contact.damping != first.contact.damping)
    return "contact.damping differs from the first point's: the ensemble layout runs one damping mode";
  if (c.neighbor.skin != first.neighbor.skin)
    return fmt::format("neighbor.skin = {}, the first point has {}: the ensemble layout shares one skin",
                       c.neighbor.skin, first.neighbor.skin);
  if (c.neighbor.near_skin != first.neighbor.near_skin)
    return fmt::format("neighbor.near_skin = {}, the first point has {}: the ensemble layout shares one neighbour list",
                       c.neighbor.near_skin, first.neighbor.near_skin);
  return {};
}

std::vector<std::string> config_warnings(const Config& c) {
  std::vector<std::string> out;
  const DerivedConfig& x = c.derived;
  if (x.frequency > 0 && x.dt > 0 && c.sample.every > 0) {
    // Samples at nearly the same vibration phase bias every time average (stroboscopic
    // sampling): the phase advances by `drift` periods from one sample to the next.
    const double per_sample = static_cast<double>(c.sample.every) * x.dt * x.frequency;
    const double drift = std::fabs(per_sample - std::round(per_sample));
    const double samples = static_cast<double>(x.shear_steps) / static_cast<double>(c.sample.every);
    if (per_sample > 0.5 && drift * samples < 2.0)
      out.push_back(fmt::format("sample.every = {} is {:.4g} vibration periods: over the {:.0f} samples of the run "
                                "the phase advances by only {:.3g} periods, so time averages see a few phases; "
                                "choose sample.every well below {:.0f} steps (a period) or not near a multiple of it",
                                c.sample.every, per_sample, samples, drift * samples, 1.0 / (x.frequency * x.dt)));
  }
  // The deepest contacts of a packing under p~ overlap by about 10 p~ of the diameter
  // (measured: 11% at p~ = 1e-2, tests/test_stress.cpp): near check.max_overlap the health
  // check stops the run.
  if (c.check.enabled && 10.0 * c.drive.pressure > 0.5 * c.check.max_overlap)
    out.push_back(fmt::format("drive.pressure = {}: the deepest contacts will overlap by about {:.2g} of the diameter "
                              "(10 p~), near check.max_overlap = {}; the health check may stop the run: raise "
                              "check.max_overlap or lower the pressure",
                              c.drive.pressure, 10.0 * c.drive.pressure, c.check.max_overlap));
  return out;
}

std::int64_t total_grains(const Config& config) {
  return config.grains.count + 2 * static_cast<std::int64_t>(config.derived.wall_grains_per_wall);
}

std::string describe_derived(const Config& c) {
  const DerivedConfig& x = c.derived;
  const double rho = c.grains.density;
  std::string s;
  auto line = [&s](const char* name, const std::string& value, const char* how) {
    s += fmt::format("{:<22} = {:<14} {}\n", name, value, how);
  };
  auto g = [](double v) { return fmt::format("{:.6g}", v); };

  line("p", g(x.pressure), "pressure, p~ kn / d");
  line("t_p", g(x.inertial_time), "inertial time, d sqrt(rho/p)");
  line("H estimate", g(x.gap_estimate), "gap, N <V_grain> / (0.6 L^2)");
  line("v", g(x.wall_speed), "top-wall x speed");
  const double i_wall =
      x.gap_estimate > 0 ? x.wall_speed * x.inertial_time / x.gap_estimate : 0.0;
  line("I_wall", g(i_wall), "v t_p / H");
  line("A", g(x.amplitude), "bottom-wall amplitude");
  line("f", g(x.frequency), "bottom-wall frequency");
  const double omega = 2.0 * pi * x.frequency;
  const double big_gamma = x.pressure > 0 ? rho * x.amplitude * omega * omega / x.pressure : 0;
  line("Gamma", g(big_gamma), "rho d A (2 pi f)^2 / p");
  line("A (2 pi f)", g(x.amplitude * omega), "peak bottom-wall speed");

  const Sizes sizes = grain_sizes(c.grains);
  const double m_light = 0.5 * grain_mass(rho, sizes.d_min);
  const double m_heavy = 0.5 * grain_mass(rho, sizes.d_max);
  const double m_wall = grain_mass(rho, sizes.d_max);
  const NormalContact light = contact_of(c.contact, m_light);
  const NormalContact heavy = contact_of(c.contact, m_heavy);
  const NormalContact wall = contact_of(c.contact, m_wall);
  line("t_c,min", g(x.tc_min), "contact time of the two smallest grains");
  if (c.contact.damping == Damping::restitution) {
    line("gamma_n (lightest)", g(light.gamma_n), "from e_n, 2 w0 (-ln e)/sqrt(pi^2+ln^2 e)");
  } else {
    line("e_n grain pairs",
         fmt::format("{:.3g}..{:.3g}", heavy.e, light.e), "with the global gamma_n");
    line("e_n wall contacts", fmt::format("{:.3g}", wall.e), "largest grain on a wall");
  }
  line("dt", g(x.dt), c.time.dt > 0 ? "time.dt" : "time.dt_over_tc t_c,min");
  line("dt / t_c,min", g(x.tc_min > 0 ? x.dt / x.tc_min : 0), "limit 0.2 unless forced");
  line("shear steps", fmt::format("{}", x.shear_steps),
       c.time.steps > 0 ? "time.steps" : "ceil(strain H / (v dt))");
  const double shear_time = static_cast<double>(x.shear_steps) * x.dt;
  line("shear time", g(shear_time), "shear steps x dt");
  if (x.gap_estimate > 0 && x.wall_speed > 0) {
    line("strain", g(shear_time * x.wall_speed / x.gap_estimate), "v t / H");
  }
  if (x.frequency > 0 && x.dt > 0) {
    line("steps per period", g(1.0 / (x.frequency * x.dt)), "1 / (f dt)");
    line("vibration periods", g(shear_time * x.frequency), "in the shear phase");
    line("samples per period", g(1.0 / (x.frequency * x.dt * static_cast<double>(c.sample.every))),
         "1 / (f dt sample.every)");
  }
  for (const std::string& w : config_warnings(c)) s += "warning: " + w + "\n";
  line("M_top", g(x.mass_top_wall),
       c.walls.top_mass > 0 ? "walls.top_mass" : "sum of its wall-grain masses");
  line("wall grains", fmt::format("{}", x.wall_grains_per_wall), "per wall, (L/spacing)^2");
  const double drag = c.prepare.drag > 0 ? c.prepare.drag
                                         : (x.inertial_time > 0 ? 0.1 / x.inertial_time : 0);
  line("preparation drag", g(drag), c.prepare.drag > 0 ? "prepare.drag" : "0.1 / t_p");
  return s;
}

}  // namespace tremor
