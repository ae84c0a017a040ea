// The declared scene keys as a list, and as the key tables of docs/scene.md
// (scene_keys.hpp).
#include "src/config/scene_keys.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

namespace tremor {
namespace {

// A number as docs/scene.md writes it: the shortest form that reads back to it, with the
// exponent's sign and leading zeros dropped ("1e-6", not "1e-06").
std::string doc_number(double x) {
  std::string s = fmt::format("{}", x);
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string exponent = s.substr(e + 1);
  const bool negative = !exponent.empty() && exponent[0] == '-';
  if (!exponent.empty() && (exponent[0] == '-' || exponent[0] == '+')) exponent.erase(0, 1);
  exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  return s.substr(0, e) + (negative ? "e-" : "e") + exponent;
}

// A value as the defaults column writes it: as `tremor check` does (to_toml), numbers as
// doc_number with ".0" for whole floats.
std::string doc_value(const SceneKey&, double v) {
  std::string s = doc_number(v);
  if (s.find_first_of(".e") == std::string::npos && std::isfinite(v)) s += ".0";
  return s;
}
std::string doc_value(const SceneKey&, bool v) { return v ? "true" : "false"; }
std::string doc_value(const SceneKey&, const std::string& v) { return toml_string(v); }
std::string doc_value(const SceneKey& k, const std::array<double, 3>& v) {
  return fmt::format("[{}, {}, {}]", doc_value(k, v[0]), doc_value(k, v[1]), doc_value(k, v[2]));
}
template <typename T>
std::string doc_value(const SceneKey& key, const T& v) {
  if constexpr (std::is_enum_v<T>) {
    const auto index = static_cast<std::size_t>(v);
    return index < key.choice_count ? fmt::format("\"{}\"", key.choice_names[index]) : "?";
  } else {
    return fmt::format("{}", v);
  }
}

const char* type_name(KeyType type) {
  switch (type) {
    case KeyType::integer:
      return "integer";
    case KeyType::number:
      return "float";
    case KeyType::boolean:
      return "bool";
    case KeyType::string:
      return "string";
    case KeyType::choice:
      return "choice";
    case KeyType::vector3:
      return "array of 3 floats";
  }
  return "?";
}

// The allowed column: the range ("[0, 1]", "> 0", "[0, neighbor.skin]"), the choices or
// "any", then the key's further rule.
std::string allowed_text(const DeclaredKey& d) {
  const SceneKey& k = d.key;
  const KeyRange& r = k.range;
  std::string text;
  if (d.type == KeyType::integer || d.type == KeyType::number) {
    const std::string lo = doc_number(r.lo);
    if (std::isinf(r.lo) && std::isinf(r.hi) && r.hi_key.empty()) {
      text = "finite";
    } else if (!r.hi_key.empty()) {
      const std::string hi =
          r.hi_scale == 1 ? std::string(r.hi_key) : doc_number(r.hi_scale) + " " + std::string(r.hi_key);
      text = fmt::format("{}{}, {}{}", r.lo_open ? "(" : "[", lo, hi, r.hi_open ? ")" : "]");
    } else if (std::isinf(r.hi)) {
      text = fmt::format("{} {}", r.lo_open ? ">" : ">=", lo);
    } else {
      text = fmt::format("{}{}{}, {}{}", r.or_zero ? "0 or " : "", r.lo_open ? "(" : "[", lo, doc_number(r.hi),
                         r.hi_open ? ")" : "]");
    }
  } else if (d.type == KeyType::choice) {
    for (std::size_t i = 0; i < k.choice_count; ++i)
      text += fmt::format("{}\"{}\"", i > 0 ? ", " : "", k.choice_names[i]);
  } else if (d.type == KeyType::boolean) {
    text = "true, false";
  } else if (d.type == KeyType::vector3) {
    text = "finite";
  } else if (k.rule.empty()) {
    text = "any";
  }
  if (!k.rule.empty()) text += text.empty() ? std::string(k.rule) : "; " + std::string(k.rule);
  return text;
}

// A Markdown table cell: '|' would end it.
std::string cell(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

}  // namespace

std::vector<DeclaredKey> scene_keys() {
  std::vector<DeclaredKey> out;
  const Config defaults;
  for_each_scene_key(defaults, [&](const SceneKey& key, const auto& member) {
    out.push_back({key, key_type_of<std::decay_t<decltype(member)>>()});
  });
  return out;
}

std::vector<std::string_view> scene_tables() {
  std::vector<std::string_view> out;
  for (const DeclaredKey& d : scene_keys()) {
    if (std::find(out.begin(), out.end(), d.key.table) == out.end()) out.push_back(d.key.table);
  }
  return out;
}

std::string scene_key_tables() {
  const std::vector<DeclaredKey> keys = scene_keys();
  std::vector<std::string> defaults;
  const Config config;
  for_each_scene_key(config,
                     [&](const SceneKey& key, const auto& member) { defaults.push_back(doc_value(key, member)); });
  std::string out;
  std::string_view table;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const DeclaredKey& d = keys[i];
    if (i == 0 || d.key.table != table) {
      table = d.key.table;
      if (i > 0) out += "\n";
      out += table.empty() ? "[top level]\n" : fmt::format("[{}]\n", table);
      out += "| key | type | unit | default | allowed | meaning |\n|---|---|---|---|---|---|\n";
    }
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", d.key.name, type_name(d.type), cell(d.key.unit_text),
                       cell(defaults[i]), cell(allowed_text(d)), cell(d.key.description));
  }
  return out;
}

}  // namespace tremor
