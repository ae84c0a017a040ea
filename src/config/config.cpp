// Scene files: parsing (toml++), --set overrides, validation, derived numbers, and the
// resolved configuration written back as TOML, each walking the declared keys
// (src/config/scene_keys.hpp). physics.md sections 1-3 give the formulas; docs/scene.md
// documents every key.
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
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "src/config/scene_keys.hpp"

namespace tremor {
namespace {

// Packing fraction assumed for the gap estimate H.
constexpr double kGapPackingFraction = 0.6;
// Scene text above this size is refused before parsing: a scene has a few dozen keys, so a
// bigger file is a mistake (a log, a binary, /dev/zero), and it bounds time and memory.
constexpr std::size_t kMaxSceneBytes = std::size_t{16} << 20;
// At most this many '.' outside strings and comments on one line. Dotted keys nest tables
// one level per '.', and toml++ recurses over the nesting (a 10^6-level key overflows the
// stack); Tremor's keys have one dot, and no key or value spans lines.
constexpr std::size_t kMaxDotsPerLine = 1000;

// ---------------------------------------------------------------------------------------
// Choices

// The name of a choice key's value, "?" for a value outside its enum.
template <typename E>
std::string_view choice_name(const SceneKey& key, E value) {
  const auto index = static_cast<std::size_t>(value);
  return index < key.choice_count ? key.choice_names[index] : std::string_view("?");
}

// "\"a\", \"b\"": a choice key's names for messages.
std::string choice_list(const SceneKey& key) {
  std::string out;
  for (std::size_t i = 0; i < key.choice_count; ++i)
    out += fmt::format("{}\"{}\"", i > 0 ? ", " : "", key.choice_names[i]);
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
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "an unknown value";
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
      return fmt::format("{}:{}:{}: ", source_, n->source().begin.line, n->source().begin.column);
    }
    return source_.empty() ? std::string() : source_ + ": ";
  }

  [[noreturn]] void fail(const std::string& full_key, const toml::node* n, const std::string& message) const {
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

// What a numeric key's range allows, as said after "KEY = VALUE: ": "must be in [0, 1]",
// "must be >= 1", "must be in [0, neighbor.skin = 0.2]"; then the key's reason, if it has
// one (for a range that also allows 0, what 0 means: "must be 0 (no vibration) or in ...").
// hi: the upper bound (for hi_key, that key's value times hi_scale). integer: the bounds
// are written as integers.
std::string range_text(const SceneKey& key, double hi, bool integer) {
  const KeyRange& r = key.range;
  auto bound = [integer](double x) { return integer ? fmt::format("{}", static_cast<std::int64_t>(x)) : num(x); };
  std::string text;
  if (!r.hi_key.empty()) {
    const std::string lo = fmt::format("{}{}, ", r.lo_open ? "(" : "[", bound(r.lo));
    text = r.hi_scale == 1 ? fmt::format("must be in {}{} = {}{}", lo, r.hi_key, num(hi), r.hi_open ? ")" : "]")
                           : fmt::format("must be in {}{} {}{} = {}{}{}", lo, num(r.hi_scale), r.hi_key,
                                         r.hi_open ? ")" : "]", lo, num(hi), r.hi_open ? ")" : "]");
  } else if (std::isinf(r.hi)) {
    text = fmt::format("must be {} {}", r.lo_open ? ">" : ">=", bound(r.lo));
  } else if (r.or_zero) {
    // The reason says what 0 means: "must be 0 (no vibration) or in [1e-09, 10]".
    return fmt::format("must be 0{} or in {}{}, {}{}", key.why.empty() ? "" : fmt::format(" ({})", key.why),
                       r.lo_open ? "(" : "[", bound(r.lo), bound(r.hi), r.hi_open ? ")" : "]");
  } else {
    text = fmt::format("must be in {}{}, {}{}", r.lo_open ? "(" : "[", bound(r.lo), bound(r.hi), r.hi_open ? ")" : "]");
  }
  if (!key.why.empty()) text += fmt::format(" ({})", key.why);
  return text;
}

// Whether x lies in the key's range (hi as for range_text); NaN never does.
bool in_range(const KeyRange& r, double x, double hi) {
  if (r.or_zero && x == 0) return true;
  return (r.lo_open ? x > r.lo : x >= r.lo) && (r.hi_open ? x < hi : x <= hi);
}

class Section {
 public:
  // `table` may be null (section absent: every key keeps its default).
  Section(const Reader& reader, const toml::table* table, std::string name)
      : reader_(reader), table_(table), name_(std::move(name)) {}

  // Reads `key` into `member`, if the table has it; a value of the wrong type (or, for an
  // integer key, outside its range: it may not fit the member) is refused, naming the key.
  void read(const SceneKey& key, double& out) { number(key, out); }
  void read(const SceneKey& key, bool& out) { boolean(key, out); }
  void read(const SceneKey& key, std::string& out) { string(key, out); }
  void read(const SceneKey& key, std::array<double, 3>& out) { vector3(key, out); }
  template <typename T>
  void read(const SceneKey& key, T& out) {
    if constexpr (std::is_enum_v<T>) {
      enumeration(key, out);
    } else {
      static_assert(std::is_integral_v<T>, "a scene key's member is a number, bool, string, enum or 3-vector");
      integer(key, out);
    }
  }

  // Rejects every key of the table that no read() asked for.
  void finish() const {
    if (table_ == nullptr) return;
    for (const auto& [k, node] : *table_) {
      const std::string key(k.str());
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::string list;
      for (const auto& known : known_) list += (list.empty() ? "" : ", ") + known;
      const std::string full_key = name_ + "." + key_text(key);
      reader_.fail(full_key, &node, fmt::format("unknown key {} (keys of [{}]: {})", full_key, name_, list));
    }
  }

 private:
  void number(const SceneKey& key, double& out) {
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

  // Values outside the key's range are refused here: they may not fit `out`.
  template <typename T>
  void integer(const SceneKey& key, T& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* i = n->as_integer();
    if (i == nullptr) {
      fail(key, n, fmt::format("{}: expected an integer, got {}", full(key), describe_node(*n)));
    }
    const std::int64_t value = i->get();
    const KeyRange& r = key.range;
    if (!in_range(r, static_cast<double>(value), r.hi)) {
      fail(key, n, fmt::format("{} = {}: {}", full(key), value, range_text(key, r.hi, true)));
    }
    // A range that lets through values the member cannot hold is a declaration's mistake;
    // still refused, with the member's limits.
    const bool fits = std::is_signed_v<T> ? value >= static_cast<std::int64_t>(std::numeric_limits<T>::min()) &&
                                                value <= static_cast<std::int64_t>(std::numeric_limits<T>::max())
                                          : value >= 0;
    if (!fits) {
      fail(key, n,
           fmt::format("{} = {}: must be in [{}, {}]", full(key), value, std::numeric_limits<T>::min(),
                       std::numeric_limits<T>::max()));
    }
    out = static_cast<T>(value);
  }

  void boolean(const SceneKey& key, bool& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* b = n->as_boolean();
    if (b == nullptr) {
      fail(key, n, fmt::format("{}: expected true or false, got {}", full(key), describe_node(*n)));
    }
    out = b->get();
  }

  void string(const SceneKey& key, std::string& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    std::string value = string_value(key, n, "");
    // A NUL would silently cut a path short (prepare.packing) and cannot be stored in HDF5.
    if (value.find('\0') != std::string::npos)
      fail(key, n, fmt::format("{} = {}: must not contain NUL characters", full(key), toml_string(value)));
    out = std::move(value);
  }

  template <typename E>
  void enumeration(const SceneKey& key, E& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const std::string value = string_value(key, n, " (one of " + choice_list(key) + ")");
    for (std::size_t i = 0; i < key.choice_count; ++i) {
      if (value == key.choice_names[i]) {
        out = static_cast<E>(i);
        return;
      }
    }
    fail(key, n, fmt::format("{} = {}: must be one of {}", full(key), toml_string(value), choice_list(key)));
  }

  void vector3(const SceneKey& key, std::array<double, 3>& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const auto* a = n->as_array();
    if (a == nullptr || a->size() != 3) {
      fail(key, n,
           fmt::format("{}: expected an array of 3 numbers [x, y, z], got {}", full(key),
                       a == nullptr ? describe_node(*n) : fmt::format("an array of {} elements", a->size())));
    }
    std::array<double, 3> value{};
    for (std::size_t k = 0; k < 3; ++k) {
      const toml::node& e = *a->get(k);
      if (const auto* f = e.as_floating_point()) {
        value[k] = f->get();
      } else if (const auto* i = e.as_integer()) {
        value[k] = static_cast<double>(i->get());
      } else {
        fail(key, n, fmt::format("{}[{}]: expected a number, got {}", full(key), k, describe_node(e)));
      }
      if (!std::isfinite(value[k])) {
        fail(key, n, fmt::format("{}[{}] = {}: must be a finite number", full(key), k, num(value[k])));
      }
    }
    out = value;
  }

  const toml::node* find(const SceneKey& key) {
    known_.emplace_back(key.name);
    return table_ == nullptr ? nullptr : table_->get(key.name);
  }

  std::string full(const SceneKey& key) const { return key.full_name(); }

  [[noreturn]] void fail(const SceneKey& key, const toml::node* n, const std::string& msg) const {
    reader_.fail(full(key), n, msg);
  }

  std::string string_value(const SceneKey& key, const toml::node* n, const std::string& hint) {
    if (const auto* s = n->as_string()) return s->get();
    // --set name=2024: the value is TOML for an integer, but the key wants a string.
    if (const Override* o = reader_.override_for(full(key))) return o->raw_value;
    fail(key, n, fmt::format("{}: expected a string{}, got {}", full(key), hint, describe_node(*n)));
  }

  const Reader& reader_;
  const toml::table* table_;
  std::string name_;
  std::vector<std::string> known_;
};

bool is_section(std::string_view name) {
  if (name.empty()) return false;
  const std::vector<std::string_view> tables = scene_tables();
  return std::find(tables.begin(), tables.end(), name) != tables.end();
}
bool is_top_level_key(std::string_view name) {
  for (const DeclaredKey& k : scene_keys()) {
    if (k.key.table.empty() && k.key.name == name) return true;
  }
  return false;
}

std::string section_list() {
  std::string out;
  for (std::string_view s : scene_tables()) {
    if (!s.empty()) out += fmt::format("{}[{}]", out.empty() ? "" : ", ", s);
  }
  return out;
}

// "seed, name": the top-level keys, for messages.
std::string top_level_key_list() {
  std::string out;
  for (const DeclaredKey& k : scene_keys()) {
    if (k.key.table.empty()) out += fmt::format("{}{}", out.empty() ? "" : ", ", k.key.name);
  }
  return out;
}

const toml::table* section_table(const Reader& reader, const toml::table& root, std::string_view name) {
  const toml::node* n = root.get(name);
  if (n == nullptr) return nullptr;
  const toml::table* t = n->as_table();
  if (t == nullptr) {
    reader.fail(std::string(name), n, fmt::format("{}: expected a table [{}], got {}", name, name, describe_node(*n)));
  }
  return t;
}

Config read_document(const toml::table& root, const Reader& reader) {
  // Unknown top-level entries first: a misspelt section would otherwise go unnoticed.
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (is_section(key) || is_top_level_key(key)) continue;
    if (node.is_table()) {
      reader.fail(key, &node, fmt::format("unknown section [{}] (sections: {})", key_text(key), section_list()));
    }
    reader.fail(key, &node,
                fmt::format("unknown key {} (top-level keys: {}; sections: {})", key_text(key), top_level_key_list(),
                            section_list()));
  }

  // Table by table, each key in its declared order; a table's unknown keys are refused once
  // its keys are read (the top level's were above).
  Config c;
  std::optional<Section> section;
  std::string_view table;
  for_each_scene_key(c, [&](const SceneKey& key, auto& member) {
    if (!section || key.table != table) {
      if (section && !table.empty()) section->finish();
      table = key.table;
      section.emplace(reader, table.empty() ? &root : section_table(reader, root, table), std::string(table));
    }
    section->read(key, member);
  });
  if (section && !table.empty()) section->finish();
  return c;
}

// ---------------------------------------------------------------------------------------
// Parsing

// Refuses, before toml++ sees it, text over kMaxSceneBytes and a line with more than
// kMaxDotsPerLine '.' outside strings and comments (see the constants).
void check_scene_text(std::string_view text, const std::string& source_name) {
  if (text.size() > kMaxSceneBytes) {
    throw ConfigError(
        fmt::format("{}: {} bytes or more, above the 16 MiB limit for a scene file", source_name, text.size()));
  }
  enum class Lex { code, comment, basic, literal, ml_basic, ml_literal } state = Lex::code;
  std::size_t line = 1, column = 0, dots = 0;
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    ++column;
    const std::string_view rest = text.substr(k);
    switch (state) {
      case Lex::code:
        if (ch == '#')
          state = Lex::comment;
        else if (rest.substr(0, 3) == "\"\"\"")
          state = Lex::ml_basic, k += 2;
        else if (rest.substr(0, 3) == "'''")
          state = Lex::ml_literal, k += 2;
        else if (ch == '"')
          state = Lex::basic;
        else if (ch == '\'')
          state = Lex::literal;
        else if (ch == '.' && ++dots > kMaxDotsPerLine) {
          throw ConfigError(
              fmt::format("{}:{}:{}: more than {} '.' on one line outside strings and comments: keys nested this deep "
                          "are not scene keys (section.key)",
                          source_name, line, column, kMaxDotsPerLine));
        }
        break;
      case Lex::comment:
        break;
      case Lex::basic:
        if (ch == '\\')
          ++k;
        else if (ch == '"')
          state = Lex::code;
        break;
      case Lex::literal:
        if (ch == '\'') state = Lex::code;
        break;
      case Lex::ml_basic:
        if (ch == '\\')
          ++k;
        else if (rest.substr(0, 3) == "\"\"\"")
          state = Lex::code, k += 2;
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
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, begin.line, begin.column, one_line(e.description())));
  }
#else
  toml::parse_result result = toml::parse(text, source_name);
  if (!result) {
    const auto& e = result.error();
    const auto& begin = e.source().begin;
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name, begin.line, begin.column, one_line(e.description())));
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
  } catch (const toml::parse_error&) {}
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

std::map<std::string, Override> apply_overrides(toml::table& root, const std::vector<std::string>& overrides) {
  std::map<std::string, Override> applied;
  for (const std::string& text : overrides) {
    if (text.find_first_of("\n\r") != std::string::npos) {
      throw ConfigError(fmt::format("--set {}: must be on one line", toml_string(text)));
    }
    const auto eq = text.find('=');
    if (eq == std::string::npos) {
      throw ConfigError(fmt::format("--set {}: expected section.key=value (e.g. drive.gamma=10)", text));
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
        throw ConfigError(
            fmt::format("--set {}: [{}] is a section; give a key in it, as {}.KEY=VALUE", text, key, key));
      }
      if (!is_top_level_key(key)) {
        throw ConfigError(fmt::format("--set {}: unknown key {} (top-level keys: {}; sections: {})", text, key,
                                      top_level_key_list(), section_list()));
      }
      root.insert_or_assign(key, std::move(node));
    } else {
      const std::string section = key.substr(0, dot);
      const std::string name = key.substr(dot + 1);
      if (!is_section(section)) {
        throw ConfigError(fmt::format("--set {}: unknown key {}: no section [{}] (sections: {})", text, key, section,
                                      section_list()));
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
        throw ConfigError(fmt::format("--set {}: {} in the scene is not a table [{}]", text, section, section));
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

// The value of the number key named `full_name` ("neighbor.skin") in `c`.
double number_key(const Config& c, std::string_view full_name) {
  double value = std::nan("");
  bool found = false;
  for_each_scene_key(c, [&](const SceneKey& key, const auto& member) {
    if constexpr (std::is_same_v<std::decay_t<decltype(member)>, double>) {
      if (key.full_name() == full_name) {
        value = member;
        found = true;
      }
    }
  });
  if (!found) throw std::logic_error(fmt::format("scene key {} is not a declared number key", full_name));
  return value;
}

// The upper bound of `key`'s range in `c`: hi, or hi_scale times the hi_key's value.
double upper_bound(const Config& c, const SceneKey& key) {
  return key.range.hi_key.empty() ? key.range.hi : key.range.hi_scale * number_key(c, key.range.hi_key);
}

// The range of one key (scene_keys.hpp); a number must be finite too (NaN and Inf always fail).
void check_range(const Config& c, const SceneKey& key, double value) {
  const double hi = upper_bound(c, key);
  if (std::isfinite(value) && in_range(key.range, value, hi)) return;
  const bool bounded = !std::isinf(key.range.lo) || !std::isinf(hi) || !key.range.hi_key.empty();
  if (!bounded) bad(key.full_name(), value, "must be a finite number");
  const std::string text = range_text(key, hi, false);
  bad(key.full_name(), value, std::isfinite(value) ? text : "must be a finite number and " + text.substr(5));
}
void check_range(const Config&, const SceneKey& key, const std::array<double, 3>& value) {
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!std::isfinite(value[i])) bad(fmt::format("{}[{}]", key.full_name(), i), value[i], "must be a finite number");
  }
}
template <typename T>
void check_range(const Config& c, const SceneKey& key, const T& value) {
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // A scene file holds 64-bit signed integers: a larger unsigned value cannot be written back.
    constexpr auto kMaxInteger = std::numeric_limits<std::int64_t>::max();
    if constexpr (std::is_unsigned_v<T>) {
      if (value > static_cast<std::make_unsigned_t<std::int64_t>>(kMaxInteger))
        throw ConfigError(fmt::format("{} = {}: must be in [{}, {}]", key.full_name(), value,
                                      static_cast<std::int64_t>(key.range.lo), kMaxInteger));
    }
    if (!in_range(key.range, static_cast<double>(value), upper_bound(c, key)))
      throw ConfigError(fmt::format("{} = {}: {}", key.full_name(), value, range_text(key, upper_bound(c, key), true)));
  }
  // Booleans, strings and choices have no range.
}

// The rules of a table that involve other keys, checked once its keys' ranges have passed.
void check_table_rules(const Config& c, std::string_view table) {
  const auto& g = c.grains;
  const auto& k = c.contact;
  const auto& p = c.prepare;
  if (table == "grains") {
    if (g.diameter_min > g.diameter_max) {
      bad("grains.diameter_min", g.diameter_min,
          fmt::format("must be <= grains.diameter_max = {}", num(g.diameter_max)));
    }
    if (g.diameter_small >= g.diameter_large) {
      bad("grains.diameter_small", g.diameter_small,
          fmt::format("must be < grains.diameter_large = {}", num(g.diameter_large)));
    }
  } else if (table == "contact") {
    if (k.damping == Damping::restitution && k.gamma_n != 0) {
      bad("contact.gamma_n", k.gamma_n,
          "only used with contact.damping = \"lammps\" (\"restitution\" computes it per pair "
          "from contact.restitution); remove it or set it to 0");
    }
  } else if (table == "output") {
    // The contacts go with the particle snapshots: each contact frame has its snapshot.
    if (c.output.contacts_every > 0 &&
        (c.output.snapshot_every == 0 || c.output.contacts_every % c.output.snapshot_every != 0))
      throw ConfigError(
          fmt::format("output.contacts_every = {}: must be a multiple of output.snapshot_every = {} "
                      "(the contacts are written with the particle snapshots)",
                      c.output.contacts_every, c.output.snapshot_every));
  } else if (table == "prepare") {
    if (p.mode == PrepareMode::file && p.packing.empty()) {
      throw ConfigError(
          "prepare.packing: prepare.mode = \"file\" needs a packing file (prepare.packing = "
          "\"PATH\")");
    }
    if (p.mode == PrepareMode::compress && !p.packing.empty()) {
      throw ConfigError(
          fmt::format("prepare.packing = {}: only used with prepare.mode = \"file\" (mode is \"compress\")",
                      toml_string(p.packing)));
    }
  }
}

// Every key's range and every table's rules, in the declared order.
void check_keys(const Config& c) {
  std::string_view table;
  bool first = true;
  for_each_scene_key(c, [&](const SceneKey& key, const auto& member) {
    if (first || key.table != table) {
      if (!first) check_table_rules(c, table);
      table = key.table;
      first = false;
    }
    check_range(c, key, member);
  });
  check_table_rules(c, table);
}

double grain_mass(double density, double diameter) { return density * pi * diameter * diameter * diameter / 6.0; }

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
  const double gamma_n =
      k.damping == Damping::restitution ? restitution_gamma_n(k.kn, k.restitution, m_eff) : k.gamma_n;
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
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\r':
        out += "\\r";
        break;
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

namespace {

Config config_from_table(toml::table root, const std::string& source_name, const std::vector<std::string>& overrides);

// What an earlier Tremor wrote that the current keys refuse, read as they would hold it.
void upgrade_stored_scene(toml::table& root) {
  // check.every = 0 meant checks at the output events only; the check now also runs every
  // check.every >= 1 steps, which adds checks and changes no result.
  if (toml::table* check = root["check"].as_table()) {
    if (const auto every = (*check)["every"].value<std::int64_t>(); every && *every == 0) check->erase("every");
  }
}

}  // namespace

Config parse_stored_config(const std::string& toml_text, const std::string& source_name) {
  toml::table root = parse_toml(toml_text, source_name);
  upgrade_stored_scene(root);
  return config_from_table(std::move(root), source_name, {});
}

Config parse_config(const std::string& toml_text, const std::string& source_name,
                    const std::vector<std::string>& overrides) {
  return config_from_table(parse_toml(toml_text, source_name), source_name, overrides);
}

namespace {

Config config_from_table(toml::table root, const std::string& source_name, const std::vector<std::string>& overrides) {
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

}  // namespace

Config load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(fmt::format("cannot read scene file '{}': it is a directory", path));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(fmt::format("cannot open scene file '{}': {}", path, std::strerror(errno)));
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
  DerivedConfig out;

  // --- each key's range (src/config/scene_keys.hpp), then the rules between keys ------
  check_keys(c);

  // --- geometry ------------------------------------------------------------------------
  const Sizes sizes = grain_sizes(g);
  {
    const double by_grain = 4.0 * sizes.d_max;
    const double by_cutoff = 2.0 * (sizes.d_max + c.neighbor.skin);
    const double min_L = std::max(by_grain, by_cutoff);
    if (!(c.cell.L >= min_L)) {
      bad("cell.L", c.cell.L,
          by_grain >= by_cutoff
              ? fmt::format("must be >= {} (4 x the largest grain diameter {})", num(min_L), num(sizes.d_max))
              : fmt::format("must be >= {} (2 x the neighbour cutoff: largest diameter {} + "
                            "neighbor.skin {})",
                            num(min_L), num(sizes.d_max), num(c.neighbor.skin)));
    }
  }
  {
    const double n = std::round(c.cell.L / w.spacing);
    if (n < 1 || std::abs(n * w.spacing - c.cell.L) > 1e-9 * c.cell.L) {
      bad("walls.spacing", w.spacing,
          fmt::format("cell.L = {} must be a whole multiple of it (within 1e-9 L)", num(c.cell.L)));
    }
    if (n * n > static_cast<double>(kMaxGrains)) {
      bad("walls.spacing", w.spacing, fmt::format("gives {} wall grains per wall, more than {}", n * n, kMaxGrains));
    }
    const int per_side = static_cast<int>(n);
    out.wall_grains_per_wall = per_side * per_side;
  }

  // --- drive ---------------------------------------------------------------------------
  if (d.wall_speed > 0 && d.inertial_number > 0) {
    throw ConfigError(fmt::format("drive.wall_speed = {} and drive.inertial_number = {}: give only one of them",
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
                                  d.gamma > 0 ? "gamma" : "frequency", num(d.gamma > 0 ? d.gamma : d.frequency)));
  }
  if (d.amplitude > 0 && d.gamma == 0 && d.frequency == 0) {
    bad("drive.amplitude", d.amplitude,
        "set drive.gamma or drive.frequency as well (or amplitude = 0 for no vibration)");
  }

  const double rho = g.density;
  out.pressure = d.pressure * k.kn;  // p = p~ E, E = kn/d, d = 1
  out.inertial_time = std::sqrt(rho / out.pressure);
  const double mean_volume = pi / 6.0 * sizes.mean_d3;
  out.gap_estimate = static_cast<double>(g.count) * mean_volume / (kGapPackingFraction * c.cell.L * c.cell.L);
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
  out.mass_top_wall = w.top_mass > 0 ? w.top_mass : out.wall_grains_per_wall * grain_mass(rho, w.diameter);

  c.derived = out;
}

namespace {

// One key's value as TOML.
std::string toml_value(const SceneKey&, double v) { return toml_double(v); }
std::string toml_value(const SceneKey&, bool v) { return bool_text(v); }
std::string toml_value(const SceneKey&, const std::string& v) { return toml_string(v); }
std::string toml_value(const SceneKey&, const std::array<double, 3>& v) {
  return fmt::format("[{}, {}, {}]", toml_double(v[0]), toml_double(v[1]), toml_double(v[2]));
}
template <typename T>
std::string toml_value(const SceneKey& key, const T& v) {
  if constexpr (std::is_enum_v<T>) {
    return toml_string(choice_name(key, v));
  } else {
    return fmt::format("{}", v);
  }
}

}  // namespace

std::string to_toml(const Config& c) {
  std::string s = "# Tremor scene, resolved: every key with its value (defaults filled in).\n";
  std::string_view table;
  for_each_scene_key(c, [&](const SceneKey& key, const auto& member) {
    if (key.table != table) {
      table = key.table;
      s += fmt::format("\n[{}]\n", table);
    }
    s += fmt::format("{} = {}\n", key.name, toml_value(key, member));
  });
  return s;
}

std::string ensemble_mismatch(const Config& first, const Config& c) {
  if (c.neighbor.sort_every != 0)
    return fmt::format(
        "neighbor.sort_every = {}: the ensemble layout needs 0 (its systems share one state, which is "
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
      out.push_back(
          fmt::format("sample.every = {} is {:.4g} vibration periods: over the {:.0f} samples of the run "
                      "the phase advances by only {:.3g} periods, so time averages see a few phases; "
                      "choose sample.every well below {:.0f} steps (a period) or not near a multiple of it",
                      c.sample.every, per_sample, samples, drift * samples, 1.0 / (x.frequency * x.dt)));
  }
  // The deepest contacts of a packing under p~ overlap by about 10 p~ of the diameter
  // (measured: 11% at p~ = 1e-2, tests/test_stress.cpp): near check.max_overlap the health
  // check stops the run.
  if (c.check.enabled && 10.0 * c.drive.pressure > 0.5 * c.check.max_overlap)
    out.push_back(
        fmt::format("drive.pressure = {}: the deepest contacts will overlap by about {:.2g} of the diameter "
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
  const double i_wall = x.gap_estimate > 0 ? x.wall_speed * x.inertial_time / x.gap_estimate : 0.0;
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
    line("e_n grain pairs", fmt::format("{:.3g}..{:.3g}", heavy.e, light.e), "with the global gamma_n");
    line("e_n wall contacts", fmt::format("{:.3g}", wall.e), "largest grain on a wall");
  }
  line("dt", g(x.dt), c.time.dt > 0 ? "time.dt" : "time.dt_over_tc t_c,min");
  line("dt / t_c,min", g(x.tc_min > 0 ? x.dt / x.tc_min : 0), "limit 0.2 unless forced");
  line("shear steps", fmt::format("{}", x.shear_steps), c.time.steps > 0 ? "time.steps" : "ceil(strain H / (v dt))");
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
  line("M_top", g(x.mass_top_wall), c.walls.top_mass > 0 ? "walls.top_mass" : "sum of its wall-grain masses");
  line("wall grains", fmt::format("{}", x.wall_grains_per_wall), "per wall, (L/spacing)^2");
  const double drag = c.prepare.drag > 0 ? c.prepare.drag : (x.inertial_time > 0 ? 0.1 / x.inertial_time : 0);
  line("preparation drag", g(drag), c.prepare.drag > 0 ? "prepare.drag" : "0.1 / t_p");
  return s;
}

}  // namespace tremor
