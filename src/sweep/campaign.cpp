// Campaign files (docs/sweep.md): parsing with toml++, expansion of groups (grid x list) into
// points, validation of every point's scene, run-directory names and cost estimates.
#include "src/sweep/campaign.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string_view>
#include <utility>

namespace tremor::sweep {
namespace {

namespace fs = std::filesystem;

// Prefix of every message: "campaign FILE" (or "campaign" for text without a name).
std::string campaign_label(const std::string& source) {
  return source.empty() ? std::string("campaign") : "campaign " + source;
}

std::string one_line(std::string_view s) {
  std::string out(s);
  std::replace(out.begin(), out.end(), '\n', ' ');
  std::replace(out.begin(), out.end(), '\r', ' ');
  return out;
}

toml::table parse_toml(const std::string& text, const std::string& source) {
#if TOML_EXCEPTIONS
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: {}", campaign_label(source), e.source().begin.line,
                                  e.source().begin.column, one_line(e.description())));
  }
#else
  toml::parse_result result = toml::parse(text, source);
  if (!result)
    throw ConfigError(fmt::format("{}:{}:{}: {}", campaign_label(source), result.error().source().begin.line,
                                  result.error().source().begin.column, one_line(result.error().description())));
  return std::move(result).table();
#endif
}

// A scene value in TOML syntax, as `tremor run --set` reads it. Throws with `where`.
std::string value_text(const toml::node& n, const std::string& where) {
  switch (n.type()) {
    case toml::node_type::integer:
      return fmt::format("{}", n.as_integer()->get());
    case toml::node_type::floating_point:
      return toml_double(n.as_floating_point()->get());
    case toml::node_type::boolean:
      return n.as_boolean()->get() ? "true" : "false";
    case toml::node_type::string:
      return toml_string(n.as_string()->get());
    case toml::node_type::array: {
      std::string out = "[";
      const toml::array& a = *n.as_array();
      for (std::size_t k = 0; k < a.size(); ++k) {
        if (k > 0) out += ", ";
        out += value_text(*a.get(k), where);
      }
      return out + "]";
    }
    default:
      throw ConfigError(where + ": not a scene value (a number, string, boolean or array of them)");
  }
}

// "FILE:LINE" of a node, for messages about the campaign file itself.
std::string at(const std::string& source, const toml::node& n) {
  const auto line = n.source().begin.line;
  return line > 0 ? fmt::format("{}:{}", campaign_label(source), line) : campaign_label(source);
}

// The leaves of a table as (dotted key, node), in the order they appear in the file:
// `time.strain = 4` (a nested table) and `"time.strain" = 4` give the same key.
struct Leaf {
  std::string key;
  const toml::node* node;
};
void collect_leaves(const toml::table& table, const std::string& prefix, std::vector<Leaf>& out) {
  for (auto&& [name, node] : table) {
    const std::string key = prefix + std::string(name.str());
    if (const toml::table* sub = node.as_table())
      collect_leaves(*sub, key + ".", out);
    else
      out.push_back({key, &node});
  }
}
std::vector<Leaf> leaves(const toml::table& table) {
  std::vector<Leaf> out;
  collect_leaves(table, "", out);
  std::stable_sort(out.begin(), out.end(), [](const Leaf& a, const Leaf& b) {
    const auto &pa = a.node->source().begin, &pb = b.node->source().begin;
    return pa.line != pb.line ? pa.line < pb.line : pa.column < pb.column;
  });
  return out;
}

const toml::table& require_table(const toml::node& n, const std::string& source, const std::string& what) {
  const toml::table* t = n.as_table();
  if (t == nullptr) throw ConfigError(fmt::format("{}: {} must be a table", at(source, n), what));
  return *t;
}

std::string require_string(const toml::node& n, const std::string& source, const std::string& what) {
  const auto* s = n.as_string();
  if (s == nullptr || s->get().empty())
    throw ConfigError(fmt::format("{}: {} must be a non-empty string", at(source, n), what));
  return s->get();
}

std::vector<Setting> settings_of(const toml::table& table, const std::string& source, const std::string& what) {
  std::vector<Setting> out;
  for (const Leaf& leaf : leaves(table))
    out.push_back(
        {leaf.key, value_text(*leaf.node, fmt::format("{}: {}.\"{}\"", at(source, *leaf.node), what, leaf.key))});
  return out;
}

// A group: its own overrides, grid axes (cartesian product, first axis slowest) and list.
struct Axis {
  std::string key;
  std::vector<std::string> values;
};
struct Group {
  std::string label;
  std::string where;  // "[[group]] 2 (name)", for messages
  std::vector<Setting> set;
  std::vector<Axis> axes;
  std::vector<std::vector<Setting>> list;
};

Group parse_group(const toml::table& table, const std::string& source, const std::string& where, bool top_level) {
  Group g;
  g.where = where;
  for (auto&& [name_key, node] : table) {
    const std::string name(name_key.str());
    if (top_level && name != "grid" && name != "points") continue;  // the campaign's own keys
    if (name == "name" && !top_level) {
      g.label = require_string(node, source, where + " name");
    } else if (name == "set" && !top_level) {
      g.set = settings_of(require_table(node, source, where + " set"), source, where + " set");
    } else if (name == "grid") {
      for (const Leaf& leaf : leaves(require_table(node, source, where + " grid"))) {
        const std::string what = fmt::format("{} grid.\"{}\"", where, leaf.key);
        const toml::array* values = leaf.node->as_array();
        if (values == nullptr || values->empty())
          throw ConfigError(fmt::format("{}: {} must be a non-empty array of values", at(source, *leaf.node), what));
        Axis axis{leaf.key, {}};
        std::set<std::string> seen;
        for (const toml::node& v : *values) {
          std::string text = value_text(v, fmt::format("{}: {}", at(source, v), what));
          if (!seen.insert(text).second)
            throw ConfigError(fmt::format("{}: {} lists {} twice", at(source, v), what, text));
          axis.values.push_back(std::move(text));
        }
        g.axes.push_back(std::move(axis));
      }
    } else if (name == "points") {
      const toml::array* entries = node.as_array();
      if (entries == nullptr || entries->empty() || !entries->is_array_of_tables())
        throw ConfigError(
            fmt::format("{}: {} points must be a non-empty array of tables ([[points]])", at(source, node), where));
      for (std::size_t k = 0; k < entries->size(); ++k)
        g.list.push_back(settings_of(*entries->get(k)->as_table(), source, fmt::format("{} points[{}]", where, k)));
    } else {
      throw ConfigError(fmt::format("{}: unknown key {} in {} (allowed: {})", at(source, node), name, where,
                                    top_level ? "grid, points" : "name, set, grid, points"));
    }
  }
  if (!g.label.empty()) g.where += " (" + g.label + ")";
  // A key may be given at one level of a group only: which one would win is not obvious.
  std::map<std::string, std::string> origin;
  auto claim = [&](const std::string& key, const std::string& from) {
    const auto [it, fresh] = origin.emplace(key, from);
    if (!fresh && it->second != from)
      throw ConfigError(fmt::format("{}: {}: key {} is given in {} and in {}", campaign_label(source), g.where, key,
                                    it->second, from));
    if (!fresh)
      throw ConfigError(fmt::format("{}: {}: key {} is given twice in {}", campaign_label(source), g.where, key, from));
  };
  for (const Setting& s : g.set) claim(s.key, "set");
  for (const Axis& a : g.axes) claim(a.key, "grid");
  const std::map<std::string, std::string> fixed = origin;
  for (std::size_t k = 0; k < g.list.size(); ++k) {
    origin = fixed;
    for (const Setting& s : g.list[k]) claim(s.key, fmt::format("points[{}]", k));
  }
  return g;
}

// The points of a group: every list entry (outer) with every grid combination (inner; the
// first axis varies slowest, the last fastest).
std::vector<std::vector<Setting>> expand(const Group& g) {
  std::vector<std::vector<Setting>> out;
  const std::vector<std::vector<Setting>> list = g.list.empty() ? std::vector<std::vector<Setting>>(1) : g.list;
  std::size_t combinations = 1;
  for (const Axis& a : g.axes) combinations *= a.values.size();
  for (const std::vector<Setting>& entry : list) {
    for (std::size_t combination = 0; combination < combinations; ++combination) {
      std::vector<std::size_t> choice(g.axes.size());
      std::size_t rest = combination;
      for (std::size_t a = g.axes.size(); a-- > 0;) {
        choice[a] = rest % g.axes[a].values.size();
        rest /= g.axes[a].values.size();
      }
      std::vector<Setting> own = g.set;
      for (std::size_t a = 0; a < g.axes.size(); ++a) own.push_back({g.axes[a].key, g.axes[a].values[choice[a]]});
      own.insert(own.end(), entry.begin(), entry.end());
      out.push_back(std::move(own));
    }
  }
  return out;
}

std::string describe(const std::vector<Setting>& own) {
  if (own.empty()) return "no own settings";
  std::string out;
  for (const Setting& s : own) out += (out.empty() ? "" : ", ") + s.text();
  return out;
}

std::string read_text(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("cannot open {} '{}': {}", what, path, std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(fmt::format("cannot read {} '{}'", what, path));
  return text.str();
}

// Short names of the keys in run-directory names; other keys use their last component.
std::string short_key(const std::string& key) {
  static const std::map<std::string, std::string> names = {
      {"drive.gamma", "gamma"}, {"drive.amplitude", "amp"}, {"drive.wall_speed", "v"},  {"drive.inertial_number", "I"},
      {"drive.frequency", "f"}, {"drive.pressure", "p"},    {"contact.friction", "mu"}, {"contact.restitution", "en"},
      {"cell.L", "L"},          {"grains.count", "N"},      {"time.strain", "strain"},  {"seed", "seed"}};
  const auto it = names.find(key);
  if (it != names.end()) return it->second;
  const auto dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

// A value as part of a directory name: numbers in shortest form (10, 0.05, 1e-05), strings
// and arrays reduced to letters, digits and . + -.
std::string name_fragment(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::integer:
      return fmt::format("{}", n.as_integer()->get());
    case toml::node_type::floating_point:
      return fmt::format("{}", n.as_floating_point()->get());
    case toml::node_type::boolean:
      return n.as_boolean()->get() ? "true" : "false";
    case toml::node_type::array: {
      std::string out;
      for (const toml::node& e : *n.as_array()) out += (out.empty() ? "" : "x") + name_fragment(e);
      return out;
    }
    default: {
      std::string out;
      const std::string s = n.is_string() ? n.as_string()->get() : std::string();
      for (const char ch : s)
        if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '+' || ch == '-') out += ch;
      return out;
    }
  }
}

}  // namespace

std::string point_dir_name(std::size_t index, std::size_t point_count, const std::vector<Setting>& own) {
  int digits = 1;
  for (std::size_t n = point_count > 0 ? point_count - 1 : 0; n >= 10; n /= 10) ++digits;
  const std::string base = fmt::format("p{:0{}}", index, std::max(digits, 4));
  std::string name = base;
  for (const Setting& s : own) {
    const toml::table parsed = parse_toml("v = " + s.value, "");
    name += "_" + short_key(s.key) + name_fragment(*parsed.get("v"));
  }
  return name.size() > 100 ? base : name;
}

std::vector<std::string> resolved_values(const Config& config, const std::vector<std::string>& keys) {
  const toml::table resolved = parse_toml(to_toml(config), "resolved scene");
  std::vector<std::string> out;
  for (const std::string& key : keys) {
    const auto dot = key.find('.');
    const toml::node* node = nullptr;
    if (dot == std::string::npos) {
      node = resolved.get(key);
    } else if (const toml::table* section = resolved.get_as<toml::table>(key.substr(0, dot))) {
      node = section->get(key.substr(dot + 1));
    }
    if (node == nullptr) throw ConfigError(fmt::format("unknown scene key {}", key));
    out.push_back(value_text(*node, key));
  }
  return out;
}

PointCost point_cost(const Config& config) {
  PointCost cost;
  cost.grains = total_grains(config);
  cost.shear_steps = config.derived.shear_steps;
  cost.particle_steps = static_cast<double>(cost.grains) * static_cast<double>(cost.shear_steps);
  return cost;
}

Campaign parse_campaign(const std::string& text, const std::string& source_name, const std::string& base_dir) {
  const std::string& src = source_name;
  const toml::table root = parse_toml(text, src);
  Campaign c;
  c.file = source_name;
  c.name = source_name.empty() ? std::string("campaign") : fs::path(source_name).stem().string();
  std::string scene, output;
  std::vector<Group> groups;
  bool top_group = false;  // the top-level grid and points form the first group
  for (auto&& [name_key, node] : root) {
    const std::string name(name_key.str());
    if (name == "name") {
      c.name = require_string(node, src, "name");
      for (const char ch : c.name)
        if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-'))
          throw ConfigError(
              fmt::format("{}: name = {}: use letters, digits, '.', '_' and '-' only (it names the "
                          "campaign directory)",
                          at(src, node), toml_string(c.name)));
    } else if (name == "scene") {
      scene = require_string(node, src, "scene");
    } else if (name == "output") {
      output = require_string(node, src, "output");
    } else if (name == "set") {
      c.common = settings_of(require_table(node, src, "[set]"), src, "set");
    } else if (name == "analysis") {
      for (auto&& [akey, anode] : require_table(node, src, "[analysis]")) {
        const std::string aname(akey.str());
        if (aname == "from_strain") {
          const std::optional<double> v = anode.value<double>();
          if (!v || !(*v >= 0) || !std::isfinite(*v))
            throw ConfigError(fmt::format("{}: analysis.from_strain must be a number >= 0", at(src, anode)));
          c.analysis.from_strain = *v;
        } else if (aname == "blocks") {
          const auto* v = anode.as_integer();
          if (v == nullptr || v->get() < 2 || v->get() > 1000000)
            throw ConfigError(fmt::format("{}: analysis.blocks must be an integer in [2, 1000000]", at(src, anode)));
          c.analysis.blocks = static_cast<std::size_t>(v->get());
        } else {
          throw ConfigError(
              fmt::format("{}: unknown key analysis.{} (allowed: from_strain, blocks)", at(src, anode), aname));
        }
      }
    } else if (name == "grid" || name == "points") {
      top_group = true;
    } else if (name == "group") {
      const toml::array* entries = node.as_array();
      if (entries == nullptr || !entries->is_array_of_tables())
        throw ConfigError(fmt::format("{}: group must be an array of tables ([[group]])", at(src, node)));
    } else {
      throw ConfigError(
          fmt::format("{}: unknown key {} (allowed: name, scene, output, set, grid, points, group, "
                      "analysis)",
                      at(src, node), name));
    }
  }
  if (scene.empty()) throw ConfigError(fmt::format("{}: missing key scene (the base scene file)", campaign_label(src)));
  if (top_group) groups.push_back(parse_group(root, src, "the top-level grid/points", true));
  if (const toml::array* entries = root.get_as<toml::array>("group"))
    for (std::size_t k = 0; k < entries->size(); ++k)
      groups.push_back(parse_group(*entries->get(k)->as_table(), src, fmt::format("[[group]] {}", k), false));
  if (groups.empty())
    throw ConfigError(fmt::format("{}: no points: give [grid], [[points]] or [[group]] tables", campaign_label(src)));

  const fs::path base = fs::absolute(base_dir.empty() ? fs::path(".") : fs::path(base_dir));
  c.scene = (base / scene).lexically_normal().string();
  c.output = (base / (output.empty() ? c.name : output)).lexically_normal().string();
  const std::string scene_text = read_text(c.scene, "scene file");

  std::map<std::string, std::size_t> scenes;  // resolved scene -> first point with it
  std::vector<std::string> common_sets;
  for (const Setting& s : c.common) common_sets.push_back(s.text());
  for (const Group& g : groups) {
    for (std::vector<Setting>& own : expand(g)) {
      CampaignPoint p;
      p.index = c.points.size();
      p.group = g.label;
      p.own = std::move(own);
      p.sets = common_sets;
      for (const Setting& s : p.own) p.sets.push_back(s.text());
      try {
        p.config = parse_config(scene_text, c.scene, p.sets);
      } catch (const ConfigError& e) {
        throw ConfigError(fmt::format("{}: point {} of {} ({}): {}", campaign_label(src), p.index, g.where,
                                      describe(p.own), e.what()));
      }
      const auto [it, fresh] = scenes.emplace(to_toml(p.config), p.index);
      if (!fresh)
        throw ConfigError(fmt::format("{}: points {} ({}) and {} ({}) are the same scene", campaign_label(src),
                                      it->second, describe(c.points[it->second].own), p.index, describe(p.own)));
      for (const Setting& s : p.own)
        if (std::find(c.keys.begin(), c.keys.end(), s.key) == c.keys.end()) c.keys.push_back(s.key);
      c.points.push_back(std::move(p));
    }
  }
  for (CampaignPoint& p : c.points) p.dir = point_dir_name(p.index, c.points.size(), p.own);
  return c;
}

Campaign load_campaign(const std::string& path) {
  const std::string text = read_text(path, "campaign file");
  return parse_campaign(text, path, fs::absolute(fs::path(path)).parent_path().string());
}

}  // namespace tremor::sweep
