// Reading a campaign for `tremor collapse` (docs/collapse.md).
#include "src/collapse/campaign.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "src/config/config.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/reader.hpp"

namespace tremor::collapse {

namespace {

namespace fs = std::filesystem;
using h5::H5Reader;

std::string trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return {};
  const std::size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// A numeric TOML value as written in index.csv (e.g. "0.5", "1e-4"); nullopt if not a number.
std::optional<double> toml_number(const std::string& text) {
  const std::string doc = "v = " + text;
#if TOML_EXCEPTIONS
  try {
    const toml::table t = toml::parse(doc, std::string_view("index.csv"));
    if (const auto v = t["v"].value<double>()) return *v;
  } catch (const toml::parse_error&) {}
  return std::nullopt;
#else
  const toml::parse_result result = toml::parse(doc, std::string_view("index.csv"));
  if (!result) return std::nullopt;
  if (const auto v = result.table()["v"].value<double>()) return *v;
  return std::nullopt;
#endif
}

struct IndexRow {
  std::string point, dir, status;
  std::vector<std::pair<std::string, std::string>> values;  // the varied keys
};

std::vector<IndexRow> read_index(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot be read", path.string()));
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(fmt::format("{}: empty (no header line)", path.string()));
  const std::vector<std::string> header = split_csv_line(line);
  if (header.size() < 3 || header[0] != "point" || header[1] != "dir" || header[2] != "status")
    throw std::runtime_error(
        fmt::format("{}: the header must start with point,dir,status (found \"{}\")", path.string(), trim(line)));
  std::vector<IndexRow> rows;
  std::size_t number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (trim(line).empty()) continue;
    const std::vector<std::string> fields = split_csv_line(line);
    if (fields.size() != header.size())
      throw std::runtime_error(
          fmt::format("{}:{}: {} fields, the header has {}", path.string(), number, fields.size(), header.size()));
    IndexRow row;
    row.point = fields[0];
    row.dir = fields[1];
    row.status = fields[2];
    for (std::size_t i = 3; i < fields.size(); ++i) row.values.emplace_back(header[i], fields[i]);
    rows.push_back(std::move(row));
  }
  return rows;
}

double attribute_or(const H5Reader& r, const std::string& path, const char* name, double fallback) {
  return r.numeric_attribute(path, name).value_or(fallback);
}

double required_attribute(const H5Reader& r, const std::string& path, const char* name) {
  const auto v = r.numeric_attribute(path, name);
  if (!v) r.fail(fmt::format("missing attribute '{}' of {}", name, path));
  return *v;
}

// A profile [K] of analysis.h5 with its error.
std::vector<double> profile(const H5Reader& r, const std::string& name, hsize_t K) {
  return r.read_shaped("/profiles/" + name, {K}, "[K]");
}

// Friction and restitution of the scene stored in run.h5 (nullopt if no run.h5 exists). Only
// these two keys are read, not the whole scene: a run written by an older Tremor keeps
// counting when a newer scene check refuses one of its other keys.
std::optional<std::pair<double, double>> scene_contact(const fs::path& run_h5) {
  std::error_code ec;
  if (!fs::is_regular_file(run_h5, ec)) return std::nullopt;
  H5Reader r;
  r.file_name = run_h5.string();
  h5::open_hdf5_file(r, run_h5.string());
  const std::string text = r.read_string_dataset("/parameters/toml");
  toml::table scene;
#if TOML_EXCEPTIONS
  try {
    scene = toml::parse(text, run_h5.string() + ":/parameters/toml");
  } catch (const toml::parse_error& e) {
    r.fail(fmt::format("/parameters/toml is not TOML: {}", e.description()));
  }
#else
  toml::parse_result parsed = toml::parse(text, run_h5.string() + ":/parameters/toml");
  if (!parsed) r.fail(fmt::format("/parameters/toml is not TOML: {}", parsed.error().description()));
  scene = std::move(parsed).table();
#endif
  auto number = [&](const char* key) {
    const std::optional<double> value = scene["contact"][key].value<double>();
    if (!value || !std::isfinite(*value))
      r.fail(fmt::format("/parameters/toml has no numeric contact.{} (the resolved scene names every key)", key));
    return *value;
  };
  return std::make_pair(number("friction"), number("restitution"));
}

}  // namespace

RunInfo read_point(const std::string& campaign_dir, const std::string& point, const std::string& dir,
                   const std::vector<std::pair<std::string, std::string>>& index_values, std::vector<Record>& records,
                   std::size_t run_index) {
  h5::disable_hdf5_error_printing();
  const fs::path point_dir = fs::path(campaign_dir) / dir;
  RunInfo run;
  run.point = point;
  run.dir = dir;
  run.analysis_path = (point_dir / "analysis.h5").string();

  H5Reader r;
  r.file_name = run.analysis_path;
  h5::open_hdf5_file(r, run.analysis_path);
  if (const auto format = r.root_string_attribute("format"); !format || *format != "tremor-analysis")
    r.fail(fmt::format("format attribute is {}, expected \"tremor-analysis\" (not written by tremor analyze)",
                       format ? "\"" + *format + "\"" : std::string("missing")));
  const std::string g = "/global";
  r.require(g, "group");
  run.pressure = required_attribute(r, g, "pressure");
  run.density = required_attribute(r, g, "density");
  run.L = attribute_or(r, g, "L", nan);
  run.amplitude = required_attribute(r, g, "amplitude");
  run.frequency = required_attribute(r, g, "frequency");
  run.wall_speed = attribute_or(r, g, "wall_speed", nan);
  run.gamma = required_attribute(r, g, "vibration_gamma");
  run.mu_wall = {attribute_or(r, g, "mu_wall", nan), attribute_or(r, g, "mu_wall_error", nan)};
  run.gap = {attribute_or(r, g, "gap", nan), attribute_or(r, g, "gap_error", nan)};
  run.vibrated = run.amplitude > 0 && run.frequency > 0 && run.gamma > 0;

  // The wall fit (its ok flag decides whether Theta0 and z0 are used).
  const std::string fe = "/fits/exponential";
  r.require(fe, "group");
  run.exponential_ok = required_attribute(r, fe, "ok") != 0;
  run.exponential_message = r.string_attribute(fe, "message").value_or("");
  run.theta0 = {attribute_or(r, fe, "Theta0", nan), attribute_or(r, fe, "Theta0_error", nan)};
  run.z0 = {attribute_or(r, fe, "z0", nan), attribute_or(r, fe, "z0_error", nan)};
  run.T0 = {attribute_or(r, fe, "T0", nan), attribute_or(r, fe, "T0_error", nan)};
  const double two_pi_f_A = 2.0 * 3.14159265358979323846 * run.frequency * run.amplitude;
  run.T0_reference = attribute_or(r, "/fits", "T0_reference", two_pi_f_A * two_pi_f_A);

  // Friction and restitution: the resolved scene of run.h5, else the index columns.
  if (const auto contact = scene_contact(point_dir / "run.h5")) {
    run.friction = contact->first;
    run.restitution = contact->second;
  } else {
    for (const auto& [key, value] : index_values) {
      if (key == "contact.friction") run.friction = toml_number(value).value_or(nan);
      if (key == "contact.restitution") run.restitution = toml_number(value).value_or(nan);
    }
  }
  if (!std::isfinite(run.friction))
    throw std::runtime_error(fmt::format(
        "point {} ({}): no run.h5 with /parameters/toml and no numeric contact.friction column in index.csv: "
        "the grain friction mu_g is unknown",
        point, point_dir.string()));

  // The layers: the paper's three and every bulk layer.
  const std::vector<double> z = r.read_shaped("/profiles/z", {0}, "[K]");
  const auto K = static_cast<hsize_t>(z.size());
  const std::vector<double> bulk = r.read_shaped("/profiles/bulk", {K}, "[K]");
  const std::vector<double> paper = r.read_shaped("/paper_layers/layer", {0}, "[n]");
  std::map<std::string, std::vector<double>> p;
  for (const char* name : {"mu", "I", "Theta", "a_c", "a_n", "a_t"}) {
    p[name] = profile(r, name, K);
    p[std::string(name) + "_error"] = profile(r, std::string(name) + "_error", K);
  }
  const bool has_u_x = r.exists("/profiles/u_x") && r.exists("/profiles/u_x_error");
  p["u_x"] = has_u_x ? profile(r, "u_x", K) : std::vector<double>(z.size(), nan);
  p["u_x_error"] = has_u_x ? profile(r, "u_x_error", K) : std::vector<double>(z.size(), nan);
  run.layers.z = z;
  run.layers.count = r.exists("/profiles/count") ? profile(r, "count", K) : std::vector<double>(z.size(), nan);
  run.layers.theta = p["Theta"];
  run.layers.theta_error = p["Theta_error"];
  run.layers.I = p["I"];
  run.layers.I_error = p["I_error"];
  run.layers.u_x = p["u_x"];
  run.layers.u_x_error = p["u_x_error"];
  for (double b : bulk) run.layers.bulk.push_back(b != 0 ? 1 : 0);
  for (std::size_t k = 0; k < z.size(); ++k) {
    const bool occupied = !std::isfinite(run.layers.count[k]) || run.layers.count[k] > 0;
    const bool in_gap = z[k] >= -1e-9 && (!std::isfinite(run.gap.value) || z[k] <= run.gap.value + 1e-9);
    if (in_gap && occupied && std::isfinite(run.layers.theta[k])) {
      run.wall_layer_z = z[k];
      run.theta_wall_layer = {run.layers.theta[k], run.layers.theta_error[k]};
      break;
    }
  }
  for (std::size_t k = 0; k < z.size(); ++k) {
    Record rec;
    rec.run = run_index;
    rec.layer = k;
    rec.z = z[k];
    rec.bulk = bulk[k] != 0;
    rec.paper = std::find(paper.begin(), paper.end(), static_cast<double>(k)) != paper.end();
    if (!rec.bulk && !rec.paper) continue;
    auto est = [&](const char* name) { return Estimate{p[name][k], p[std::string(name) + "_error"][k]}; };
    rec.mu = est("mu");
    rec.I = est("I");
    rec.theta = est("Theta");
    rec.a_c = est("a_c");
    rec.a_n = est("a_n");
    rec.a_t = est("a_t");
    rec.u_x = est("u_x");
    rec.mu_fabric = 0.4 * (rec.a_c.value + rec.a_n.value + 1.5 * rec.a_t.value);
    records.push_back(rec);
  }
  return run;
}

Campaign read_campaign(const std::string& campaign_dir) {
  std::error_code ec;
  if (!fs::is_directory(campaign_dir, ec))
    throw std::runtime_error(fmt::format("{}: no such campaign directory", campaign_dir));
  Campaign c;
  c.dir = campaign_dir;
  const fs::path index = fs::path(campaign_dir) / "index.csv";
  std::vector<IndexRow> rows;
  if (fs::is_regular_file(index, ec)) {
    c.source = "index.csv";
    std::map<std::string, std::size_t> not_done;
    for (IndexRow& row : read_index(index)) {
      if (row.status == "done")
        rows.push_back(std::move(row));
      else
        ++not_done[row.status];
    }
    for (const auto& [status, count] : not_done)
      c.notes.push_back(fmt::format("{} point(s) with status {} in index.csv: skipped", count, status));
  } else {
    c.source = "subdirectories";
    std::vector<std::string> dirs;
    for (const fs::directory_entry& e : fs::directory_iterator(campaign_dir))
      if (e.is_directory() && fs::is_regular_file(e.path() / "analysis.h5", ec))
        dirs.push_back(e.path().filename().string());
    std::sort(dirs.begin(), dirs.end());
    for (const std::string& d : dirs) rows.push_back(IndexRow{d, d, "done", {}});
  }
  for (const IndexRow& row : rows) {
    const fs::path point_dir = fs::path(campaign_dir) / row.dir;
    if (!fs::is_regular_file(point_dir / "analysis.h5", ec)) {
      c.notes.push_back(fmt::format("point {}: no {} (run `tremor analyze {}`): skipped", row.point,
                                    (point_dir / "analysis.h5").string(), point_dir.string()));
      continue;
    }
    c.runs.push_back(read_point(campaign_dir, row.point, row.dir, row.values, c.records, c.runs.size()));
  }
  if (c.runs.empty())
    throw std::runtime_error(
        fmt::format("{}: no finished point with an analysis.h5 ({})", campaign_dir,
                    c.source == "index.csv" ? "per index.csv" : "no index.csv and no subdirectory holds one"));
  return c;
}

Campaign without_points(const Campaign& campaign, const std::vector<std::string>& points,
                        std::vector<std::string>& held_out) {
  auto named = [&](const RunInfo& run) {
    return std::any_of(points.begin(), points.end(),
                       [&](const std::string& p) { return p == run.point || p == run.dir; });
  };
  for (const std::string& p : points)
    if (std::none_of(campaign.runs.begin(), campaign.runs.end(),
                     [&](const RunInfo& run) { return p == run.point || p == run.dir; }))
      throw ConfigError(
          fmt::format("--hold-out {}: no finished point of {} has this point number or directory", p, campaign.dir));
  Campaign kept;
  kept.dir = campaign.dir;
  kept.source = campaign.source;
  kept.notes = campaign.notes;
  std::vector<std::size_t> new_index(campaign.runs.size(), campaign.runs.size());
  held_out.clear();
  for (std::size_t i = 0; i < campaign.runs.size(); ++i) {
    if (named(campaign.runs[i])) {
      held_out.push_back(campaign.runs[i].dir);
      continue;
    }
    new_index[i] = kept.runs.size();
    kept.runs.push_back(campaign.runs[i]);
  }
  if (kept.runs.empty()) throw ConfigError("--hold-out: every point of the campaign is held out; nothing to fit");
  for (const Record& rec : campaign.records) {
    if (new_index[rec.run] == campaign.runs.size()) continue;
    Record moved = rec;
    moved.run = new_index[rec.run];
    kept.records.push_back(moved);
  }
  std::string list;
  for (const std::string& d : held_out) list += (list.empty() ? "" : ", ") + d;
  kept.notes.push_back(
      fmt::format("{} point(s) held out of every fit (for `tremor validate-model`): {}", held_out.size(), list));
  return kept;
}

}  // namespace tremor::collapse
