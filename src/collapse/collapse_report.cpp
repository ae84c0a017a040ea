// Reports of `tremor collapse`: collapse.h5, the JSON summary and the table (docs/collapse.md).
#include <hdf5.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/analysis/json_object.hpp"
#include "src/analysis/report.hpp"
#include "src/collapse/collapse.hpp"
#include "src/files/atomic_write.hpp"
#include "src/h5/writer.hpp"
#include "tremor/version.hpp"

namespace tremor::collapse {

namespace {

using namespace h5;
using analysis::json_number;
using analysis::json_string;

constexpr const char* collapse_format = "tremor-collapse";
constexpr std::int64_t collapse_format_version = 1;

// ---- collapse.h5 ------------------------------------------------------------------------

void write_summary(const H5Writer& w, const std::string& path, const Summary& s) {
  w.group(path);
  w.attribute(path, "ok", static_cast<std::int64_t>(s.ok ? 1 : 0));
  w.attribute(path, "message", s.message);
  for (const auto& [name, e] : s.estimates) {
    w.attribute(path, name, e.value);
    w.attribute(path, name + "_error", e.error);
  }
  for (const auto& [name, v] : s.numbers) w.attribute(path, name, v);
  for (const auto& [name, v] : s.arrays) {
    const auto n = static_cast<hsize_t>(std::llround(std::sqrt(static_cast<double>(v.size()))));
    if (name == "covariance" && n * n == v.size())
      w.dataset(path + "/" + name, v, {n, n});
    else
      w.dataset(path + "/" + name, v);
  }
}

std::vector<std::int64_t> to_int64(const std::vector<int>& v) { return {v.begin(), v.end()}; }

// ---- JSON -------------------------------------------------------------------------------

using Json = analysis::JsonObject;
using analysis::json_list;

std::string summary_json(const Summary& s) {
  Json o;
  o.boolean("ok", s.ok);
  o.string("message", s.message);
  for (const auto& [name, e] : s.estimates) o.estimate(name, e);
  for (const auto& [name, v] : s.numbers) o.number(name, v);
  for (const auto& [name, v] : s.arrays)
    if (name.rfind("scan_", 0) != 0) o.array(name, v);  // the objective's scan is in collapse.h5 only
  return o.str();
}

std::string groups_json(const GroupMeans& g) {
  std::vector<std::string> items;
  for (std::size_t i = 0; i < g.keys.size(); ++i) {
    Json o;
    o.number(g.key, g.keys[i]);
    o.number("count", g.counts[i]);
    o.estimate("z0", Estimate{g.means[i], g.errors[i]});
    o.number("spread", g.spreads[i]);
    items.push_back(o.str());
  }
  return json_list(items, ", ");
}

// ---- text -------------------------------------------------------------------------------

std::string num(double v, int digits = 4) {
  if (std::isnan(v)) return "nan";
  return fmt::format("{:.{}g}", v, digits);
}

std::string pm(Estimate e, int digits = 4) {
  if (std::isfinite(e.error)) return fmt::format("{} +- {}", num(e.value, digits), num(e.error, 2));
  return num(e.value, digits);
}

}  // namespace

void write_collapse_file(const CollapseResult& r, const std::string& path) {
  disable_hdf5_error_printing();
  files::write_atomically(path, "collapse", [&](const std::string& tmp) {
    H5Writer w(tmp);
    const Campaign& c = r.campaign;
    const CollapseSettings& s = r.settings;
    w.attribute("/", "format", std::string(collapse_format));
    w.attribute("/", "format_version", collapse_format_version);
    w.attribute("/", "tremor_version", std::string(version_string));
    w.attribute("/", "campaign", c.dir);
    w.attribute("/", "source", c.source);
    w.attribute("/", "friction", r.friction);
    w.attribute("/", "layers", std::string(layer_choice_name(s.layers)));
    std::string notes;
    for (const std::string& n : r.notes) notes += (notes.empty() ? "" : "\n") + n;
    w.attribute("/", "notes", notes);

    w.group("/options");
    w.attribute("/options", "mu_min", s.mu_min);
    w.attribute("/options", "theta_max", s.theta_max);
    w.attribute("/options", "fabric_I", s.fabric_I);
    w.attribute("/options", "fabric_window", s.fabric_window);
    w.attribute("/options", "gamma_min", s.gamma_min);
    w.attribute("/options", "bootstrap", static_cast<std::int64_t>(s.bootstrap));
    w.attribute("/options", "seed", static_cast<std::int64_t>(s.seed));
    w.attribute("/options", "fit_temperature", static_cast<std::int64_t>(s.fit_temperature ? 1 : 0));
    w.attribute("/options", "wall_values", s.wall_values);
    w.attribute("/options", "z0_form", s.z0_form);

    w.group("/runs");
    {
      std::vector<std::string> point, dir;
      std::vector<std::int64_t> vibrated, selected, exp_ok;
      std::map<std::string, std::vector<double>> columns;
      for (const RunInfo& run : c.runs) {
        point.push_back(run.point);
        dir.push_back(run.dir);
        vibrated.push_back(run.vibrated ? 1 : 0);
        selected.push_back(same_value(run.friction, r.friction) ? 1 : 0);
        exp_ok.push_back(run.exponential_ok ? 1 : 0);
        const std::pair<const char*, double> values[] = {{"friction", run.friction},
                                                         {"restitution", run.restitution},
                                                         {"pressure", run.pressure},
                                                         {"density", run.density},
                                                         {"L", run.L},
                                                         {"amplitude", run.amplitude},
                                                         {"frequency", run.frequency},
                                                         {"wall_speed", run.wall_speed},
                                                         {"gamma", run.gamma},
                                                         {"mu_wall", run.mu_wall.value},
                                                         {"mu_wall_error", run.mu_wall.error},
                                                         {"Theta0", run.theta0.value},
                                                         {"Theta0_error", run.theta0.error},
                                                         {"z0", run.z0.value},
                                                         {"z0_error", run.z0.error},
                                                         {"T0", run.T0.value},
                                                         {"T0_error", run.T0.error},
                                                         {"T0_reference", run.T0_reference},
                                                         {"wall_layer_z", run.wall_layer_z},
                                                         {"Theta_wall_layer", run.theta_wall_layer.value},
                                                         {"Theta_wall_layer_error", run.theta_wall_layer.error}};
        for (const auto& [name, v] : values) columns[name].push_back(v);
      }
      columns["Theta0_equation"] = r.theta0_equation;
      columns["wall_value"] = r.wall_value;
      columns["z0_equation"] = r.z0_equation;
      w.string_dataset("/runs/point", point, "index.csv point (or the directory name)");
      w.string_dataset("/runs/dir", dir, "point directory relative to the campaign");
      w.dataset("/runs/vibrated", vibrated, {}, "", "1: A, f and Gamma > 0");
      w.dataset("/runs/selected", selected, {}, "", "1: the friction analysed");
      w.dataset("/runs/exponential_ok", exp_ok, {}, "", "ok flag of /fits/exponential of its analysis.h5");
      for (const auto& [name, v] : columns) w.dataset("/runs/" + name, v);
      // [runs][ranges] of /walls/theta0_ranges.
      const auto n_ranges = static_cast<hsize_t>(s.theta0_ranges.size());
      std::vector<double> theta0_by_range, z0_by_range;
      for (std::size_t i = 0; i < c.runs.size(); ++i)
        for (std::size_t j = 0; j < s.theta0_ranges.size(); ++j) {
          theta0_by_range.push_back(i < r.theta0_by_range.size() ? r.theta0_by_range[i][j] : nan);
          z0_by_range.push_back(i < r.z0_by_range.size() ? r.z0_by_range[i][j] : nan);
        }
      if (n_ranges > 0) {
        const auto n_runs = static_cast<hsize_t>(c.runs.size());
        w.dataset("/runs/Theta0_by_range", theta0_by_range, {n_runs, n_ranges});
        w.dataset("/runs/z0_by_range", z0_by_range, {n_runs, n_ranges});
      }
    }
    w.group("/records");
    {
      std::vector<std::int64_t> run, layer, paper, bulk;
      std::map<std::string, std::vector<double>> columns;
      for (const Record& rec : c.records) {
        run.push_back(static_cast<std::int64_t>(rec.run));
        layer.push_back(static_cast<std::int64_t>(rec.layer));
        paper.push_back(rec.paper ? 1 : 0);
        bulk.push_back(rec.bulk ? 1 : 0);
        const std::pair<const char*, Estimate> values[] = {{"mu", rec.mu},   {"I", rec.I},     {"Theta", rec.theta},
                                                           {"a_c", rec.a_c}, {"a_n", rec.a_n}, {"a_t", rec.a_t}};
        for (const auto& [name, e] : values) {
          columns[name].push_back(e.value);
          columns[std::string(name) + "_error"].push_back(e.error);
        }
        columns["z"].push_back(rec.z);
        columns["mu_fabric"].push_back(rec.mu_fabric);
      }
      w.dataset("/records/run", run, {}, "", "index into /runs");
      w.dataset("/records/layer", layer, {}, "", "layer index in the run's analysis.h5 profiles");
      w.dataset("/records/paper", paper, {}, "", "1: one of the paper's layers (z = 2, 4, 6 d)");
      w.dataset("/records/bulk", bulk, {}, "", "1: a bulk layer");
      w.dataset("/records/selected", to_int64(r.selected), {}, "", "1: in the chosen layers, of the friction analysed");
      w.dataset("/records/in_collapse", to_int64(r.in_collapse), {}, "", "1: used by the mu collapse");
      for (const auto& [name, v] : columns) w.dataset("/records/" + name, v);
    }

    w.group("/no_vibration");
    for (std::size_t i = 0; i < r.no_vibration.size(); ++i) {
      const FrictionFits& f = r.no_vibration[i];
      const std::string g = fmt::format("/no_vibration/friction_{}", i);
      w.group(g);
      w.attribute(g, "friction", f.friction);
      w.attribute(g, "runs", static_cast<std::int64_t>(f.runs));
      write_summary(w, g + "/theta_power", f.theta_power);
      write_summary(w, g + "/mu_of_I", f.mu_of_I);
    }
    write_summary(w, "/collapse", r.collapse);
    write_summary(w, "/collapse_crossover", r.collapse_crossover);
    w.group("/slip");
    write_summary(w, "/slip/bottom", r.slip_bottom);
    write_summary(w, "/slip/top", r.slip_top);
    write_summary(w, "/slip/bottom_vibrated", r.slip_bottom_vibrated);
    w.group("/walls");
    write_summary(w, "/walls/T0", r.T0);
    write_summary(w, "/walls/theta0_drive", r.theta0_drive);
    write_summary(w, "/temperature_fit", r.temperature_fit);
    write_summary(w, "/walls/theta0_ranges", r.theta0_ranges);
    write_summary(w, "/walls/theta0_wall_layer", r.theta0_wall_layer);
    write_summary(w, "/walls/z0_drive", r.z0_drive);
    write_summary(w, "/walls/z0", r.z0);
    w.attribute("/walls/z0", "set", r.z0_set);
    for (const GroupMeans& g : r.z0_groups) {
      const std::string p = "/walls/z0_by_" + g.key;
      w.group(p);
      w.dataset(p + "/" + g.key, g.keys);
      w.dataset(p + "/count", g.counts);
      w.dataset(p + "/mean", g.means);
      w.dataset(p + "/error", g.errors);
      w.dataset(p + "/spread", g.spreads);
    }
    w.group("/fabric");
    write_summary(w, "/fabric/stress_fabric", r.stress_fabric);
    for (const FabricFits& f : r.fabric) {
      const std::string p = "/fabric/" + f.name;
      w.group(p);
      w.attribute(p, "paper_exponent", f.paper_exponent);
      write_summary(w, p + "/vs_theta", f.vs_theta);
      write_summary(w, p + "/collapse", f.collapse);
    }
    const Closure& cl = r.closure;
    w.group("/closure");
    w.attribute("/closure", "ok", static_cast<std::int64_t>(cl.ok ? 1 : 0));
    w.attribute("/closure", "message", cl.message);
    const std::pair<const char*, double> closure_values[] = {{"friction", cl.friction},
                                                             {"alpha", cl.alpha},
                                                             {"alpha_error", cl.alpha_error},
                                                             {"c", cl.c},
                                                             {"c_error", cl.c_error},
                                                             {"b", cl.b},
                                                             {"b_error", cl.b_error},
                                                             {"T0_prefactor", cl.T0_prefactor},
                                                             {"T0_prefactor_error", cl.T0_prefactor_error},
                                                             {"T0_exponent", cl.T0_exponent},
                                                             {"T0_exponent_error", cl.T0_exponent_error},
                                                             {"z0", cl.z0},
                                                             {"z0_error", cl.z0_error}};
    for (const auto& [name, v] : closure_values) w.attribute("/closure", name, v);
    w.attribute("/closure", "F_form", cl.F_form);
    w.attribute("/closure", "wall_form", cl.wall_form);
    if (cl.has_z0_drive) {
      w.attribute("/closure", "z0_gamma_exponent", cl.z0_gamma_exponent);
      w.attribute("/closure", "z0_amplitude_exponent", cl.z0_amplitude_exponent);
    }
    if (cl.wall_form == "drive_power") {
      w.attribute("/closure", "theta0_prefactor", cl.theta0_prefactor);
      w.attribute("/closure", "theta0_gamma_exponent", cl.theta0_gamma_exponent);
      w.attribute("/closure", "theta0_amplitude_exponent", cl.theta0_amplitude_exponent);
    }
    if (cl.F_form == "power_crossover") {
      w.attribute("/closure", "F_prefactor", cl.F_prefactor);
      w.attribute("/closure", "F_exponent_small", cl.F_exponent_small);
      w.attribute("/closure", "F_exponent_large", cl.F_exponent_large);
      w.attribute("/closure", "F_crossover_I", cl.F_crossover_I);
    }
    if (cl.has_slip) {
      w.dataset("/closure/slip_bottom", std::vector<double>(cl.slip_bottom.begin(), cl.slip_bottom.end()));
      w.dataset("/closure/slip_top", std::vector<double>(cl.slip_top.begin(), cl.slip_top.end()));
      if (cl.has_slip_vibrated)
        w.dataset("/closure/slip_bottom_vibrated",
                  std::vector<double>(cl.slip_bottom_vibrated.begin(), cl.slip_bottom_vibrated.end()));
    }
    w.dataset("/closure/F_coefficients", std::vector<double>(cl.F_coefficients.begin(), cl.F_coefficients.end()));
    w.dataset("/closure/I_range", std::vector<double>(cl.I_range.begin(), cl.I_range.end()));
    w.close();
  });
}

std::string format_collapse_json(const CollapseResult& r) {
  const Campaign& c = r.campaign;
  const CollapseSettings& s = r.settings;
  Json root;
  root.string("campaign", c.dir);
  root.string("tremor_version", version_string);
  root.string("source", c.source);
  root.number("friction", r.friction);
  root.string("layers", layer_choice_name(s.layers));
  {
    Json o;
    o.number("mu_min", s.mu_min);
    o.number("theta_max", s.theta_max);
    o.number("fabric_I", s.fabric_I);
    o.number("fabric_window", s.fabric_window);
    o.number("gamma_min", s.gamma_min);
    o.number("bootstrap", static_cast<double>(s.bootstrap));
    o.number("seed", static_cast<double>(s.seed));
    o.boolean("fit_temperature", s.fit_temperature);
    o.string("wall_values", s.wall_values);
    o.string("z0_form", s.z0_form);
    std::vector<std::string> ranges;
    for (const auto& range : s.theta0_ranges) ranges.push_back(analysis::json_array({range[0], range[1]}));
    o.raw("theta0_ranges", json_list(ranges, ", "));
    root.raw("options", o.str());
  }
  std::vector<std::string> runs;
  for (std::size_t i = 0; i < c.runs.size(); ++i) {
    const RunInfo& run = c.runs[i];
    Json o;
    o.string("point", run.point);
    o.string("dir", run.dir);
    o.number("friction", run.friction);
    o.number("restitution", run.restitution);
    o.number("pressure", run.pressure);
    o.number("amplitude", run.amplitude);
    o.number("frequency", run.frequency);
    o.number("wall_speed", run.wall_speed);
    o.number("gamma", run.gamma);
    o.boolean("vibrated", run.vibrated);
    o.estimate("mu_wall", run.mu_wall);
    o.boolean("exponential_ok", run.exponential_ok);
    o.estimate("Theta0", run.theta0);
    o.estimate("z0", run.z0);
    o.estimate("T0", run.T0);
    o.number("T0_reference", run.T0_reference);
    o.number("wall_layer_z", run.wall_layer_z);
    o.estimate("Theta_wall_layer", run.theta_wall_layer);
    o.number("Theta0_equation", i < r.theta0_equation.size() ? r.theta0_equation[i] : nan);
    o.number("wall_value", i < r.wall_value.size() ? r.wall_value[i] : nan);
    o.number("z0_equation", i < r.z0_equation.size() ? r.z0_equation[i] : nan);
    if (i < r.theta0_by_range.size()) {
      o.array("Theta0_by_range", r.theta0_by_range[i]);
      o.array("z0_by_range", r.z0_by_range[i]);
    }
    double records = 0;
    for (const Record& rec : c.records) records += rec.run == i ? 1 : 0;
    o.number("records", records);
    runs.push_back(o.str());
  }
  root.raw("runs", json_list(runs));
  std::vector<std::string> nv;
  for (const FrictionFits& f : r.no_vibration) {
    Json o;
    o.number("friction", f.friction);
    o.number("runs", static_cast<double>(f.runs));
    o.raw("theta_power", summary_json(f.theta_power));
    o.raw("mu_of_I", summary_json(f.mu_of_I));
    nv.push_back(o.str());
  }
  root.raw("no_vibration", json_list(nv));
  root.raw("collapse", summary_json(r.collapse));
  root.raw("collapse_crossover", summary_json(r.collapse_crossover));
  {
    Json o;
    o.raw("bottom", summary_json(r.slip_bottom));
    o.raw("top", summary_json(r.slip_top));
    o.raw("bottom_vibrated", summary_json(r.slip_bottom_vibrated));
    root.raw("slip", o.str());
  }
  {
    Json o;
    o.raw("T0", summary_json(r.T0));
    o.raw("theta0_drive", summary_json(r.theta0_drive));
    o.raw("temperature_fit", summary_json(r.temperature_fit));
    o.raw("theta0_ranges", summary_json(r.theta0_ranges));
    o.raw("theta0_wall_layer", summary_json(r.theta0_wall_layer));
    o.raw("z0_drive", summary_json(r.z0_drive));
    o.raw("z0", summary_json(r.z0));
    o.string("z0_set", r.z0_set);
    Json g;
    for (const GroupMeans& m : r.z0_groups) g.raw(m.key, groups_json(m));
    o.raw("z0_groups", g.str());
    root.raw("walls", o.str());
  }
  {
    Json o;
    o.raw("stress_fabric", summary_json(r.stress_fabric));
    for (const FabricFits& f : r.fabric) {
      Json a;
      a.number("paper_exponent", f.paper_exponent);
      a.raw("vs_theta", summary_json(f.vs_theta));
      a.raw("collapse", summary_json(f.collapse));
      o.raw(f.name, a.str());
    }
    root.raw("fabric", o.str());
  }
  {
    const Closure& cl = r.closure;
    Json o;
    o.boolean("ok", cl.ok);
    o.string("message", cl.message);
    o.number("friction", cl.friction);
    o.estimate("alpha", {cl.alpha, cl.alpha_error});
    o.array("F_coefficients", {cl.F_coefficients.begin(), cl.F_coefficients.end()});
    o.array("I_range", {cl.I_range.begin(), cl.I_range.end()});
    o.estimate("c", {cl.c, cl.c_error});
    o.estimate("b", {cl.b, cl.b_error});
    o.estimate("T0_prefactor", {cl.T0_prefactor, cl.T0_prefactor_error});
    o.estimate("T0_exponent", {cl.T0_exponent, cl.T0_exponent_error});
    o.estimate("z0", {cl.z0, cl.z0_error});
    root.raw("closure", o.str());
  }
  std::vector<std::string> notes;
  for (const std::string& n : r.notes) notes.push_back(json_string(n));
  root.raw("notes", json_list(notes, ", "));
  return root.str() + "\n";
}

std::string format_collapse_table(const CollapseResult& r) {
  const Campaign& c = r.campaign;
  std::string out;
  auto line = [&out](const std::string& s) { out += s + "\n"; };
  std::size_t vibrated = 0;
  for (const RunInfo& run : c.runs) vibrated += run.vibrated ? 1 : 0;
  line(fmt::format("tremor collapse: {} ({} runs from {}: {} vibrated, {} without vibration; {} layer records)", c.dir,
                   c.runs.size(), c.source, vibrated, c.runs.size() - vibrated, c.records.size()));
  line(fmt::format("analysed friction mu_g = {}; layers: {}", num(r.friction), layer_choice_name(r.settings.layers)));
  line("");
  line(fmt::format("{:>10} {:>6} {:>5} {:>9} {:>9} {:>8} {:>9} {:>17} {:>17} {:>17} {:>19}", "point", "mu_g", "e_n",
                   "p", "A", "Gamma", "v", "mu_wall", "Theta0", "z0", "Theta(wall layer)"));
  for (const RunInfo& run : c.runs)
    line(fmt::format("{:>10} {:>6} {:>5} {:>9} {:>9} {:>8} {:>9} {:>17} {:>17} {:>17} {:>19}", run.point,
                     num(run.friction, 3), num(run.restitution, 3), num(run.pressure, 3), num(run.amplitude, 3),
                     num(run.gamma, 3), num(run.wall_speed, 3), pm(run.mu_wall, 3),
                     run.vibrated && run.exponential_ok ? pm(run.theta0, 3) : "-",
                     run.vibrated && run.exponential_ok ? pm(run.z0, 3) : "-", pm(run.theta_wall_layer, 3)));
  line("");
  auto status = [](const Summary& s) { return s.ok ? std::string() : "not fitted: " + s.message; };
  line("No vibration:");
  for (const FrictionFits& f : r.no_vibration) {
    const Summary& t = f.theta_power;
    const Summary& m = f.mu_of_I;
    line(fmt::format(
        "  mu_g = {} ({} runs): Theta = c I^b: {}", num(f.friction), f.runs,
        t.ok ? fmt::format("c = {}, b = {} ({} points, I = {} .. {})", pm(t.estimate("c")), pm(t.estimate("b")),
                           t.number("points"), num(t.number("x_min"), 3), num(t.number("x_max"), 3))
             : status(t)));
    line(fmt::format("      ln mu = c0 + c1 ln I + c2 ln^2 I: {}",
                     m.ok ? fmt::format("c0 = {}, c1 = {}, c2 = {}", pm(m.estimate("c0")), pm(m.estimate("c1")),
                                        pm(m.estimate("c2")))
                          : status(m)));
  }
  if (r.no_vibration.empty()) line("  (no run without vibration)");
  line("");
  const Summary& col = r.collapse;
  line(fmt::format("Collapse mu Theta^alpha = F(I), mu >= {}:", num(r.settings.mu_min)));
  if (col.ok) {
    line(fmt::format("  alpha = {} ({}; least squares {}), {} points from {} runs", pm(col.estimate("alpha")),
                     col.message.substr(col.message.find(':') + 2), pm(col.estimate("alpha_least_squares")),
                     col.number("points"), col.number("runs")));
    line(fmt::format("  ln F = c0 + c1 ln I + c2 ln^2 I: c0 = {}, c1 = {}, c2 = {}; I = {} .. {}, Theta = {} .. {}",
                     pm(col.estimate("c0")), pm(col.estimate("c1")), pm(col.estimate("c2")),
                     num(col.number("I_min"), 3), num(col.number("I_max"), 3), num(col.number("Theta_min"), 3),
                     num(col.number("Theta_max"), 3)));
    line(fmt::format("  scatter of ln(mu Theta^alpha) about F: {} at alpha = 0, {} at alpha, {} at alpha = 1/6",
                     num(col.number("scatter_before"), 3), num(col.number("scatter_after"), 3),
                     num(col.number("scatter_reference"), 3)));
  } else {
    line("  " + status(col));
  }
  const Summary& cc = r.collapse_crossover;
  line("  power-crossover F = k I^s0 (1 + I/I_c)^(s1 - s0):");
  line("  " + (cc.ok ? fmt::format("alpha = {}, k = {}, s0 = {}{}, s1 = {}, I_c = {}; scatter {} (log-quadratic {})",
                                   pm(cc.estimate("alpha")), pm(cc.estimate("F_prefactor")),
                                   pm(cc.estimate("F_exponent_small")),
                                   std::isfinite(cc.number("fixed_small_exponent")) ? " (held)" : "",
                                   pm(cc.estimate("F_exponent_large")), pm(cc.estimate("F_crossover_I")),
                                   num(cc.number("scatter_after"), 3), num(cc.number("scatter_log_quadratic"), 3))
                     : status(cc)));
  line("");
  line("Wall slip, ln I_s = g0 + g1 ln mu_wall + g2 ln Theta (layer next to the wall; u_s = I_s d sqrt(p/rho)):");
  for (const auto& [name, sl] : {std::pair<const char*, const Summary*>{"bottom", &r.slip_bottom},
                                 std::pair<const char*, const Summary*>{"top", &r.slip_top}})
    line(fmt::format("  {}: {}", name,
                     sl->ok ? fmt::format("g0 = {}, g1 = {}, g2 = {} ({} runs, rms of ln I_s {})",
                                          pm(sl->estimate("g0")), pm(sl->estimate("g1")), pm(sl->estimate("g2")),
                                          sl->number("points"), num(sl->number("rms"), 3))
                            : status(*sl)));
  const Summary& sv = r.slip_bottom_vibrated;
  line(fmt::format("  bottom, vibrated runs, + g3 ln Gamma: {}",
                   sv.ok ? fmt::format("g0 = {}, g1 = {}, g2 = {}, g3 = {} ({} runs, rms of ln I_s {})",
                                       pm(sv.estimate("g0")), pm(sv.estimate("g1")), pm(sv.estimate("g2")),
                                       pm(sv.estimate("g3")), sv.number("points"), num(sv.number("rms"), 3))
                         : status(sv)));
  line("");
  line("Vibrating wall:");
  const Summary& T0 = r.T0;
  line(fmt::format("  T0 = k ((A 2 pi f)^2)^s: {}",
                   T0.ok ? fmt::format("k = {}, s = {} ({} runs); T0/(A 2 pi f)^2 = {} (geometric mean, ln spread {})",
                                       pm(T0.estimate("prefactor")), pm(T0.estimate("exponent")), T0.number("points"),
                                       num(T0.number("ratio_geometric_mean"), 3), num(T0.number("ratio_spread"), 3))
                         : status(T0)));
  const Summary& td = r.theta0_drive;
  line(fmt::format(
      "  Theta0 = k Gamma^m A~^q: {}",
      td.ok ? fmt::format("k = {}, m = {}, q = {} ({} runs, rms of ln Theta0 {})", pm(td.estimate("prefactor")),
                          pm(td.estimate("gamma_exponent")), pm(td.estimate("amplitude_exponent")), td.number("points"),
                          num(td.number("rms"), 3))
            : status(td)));
  if (r.settings.fit_temperature) {
    const Summary& tf = r.temperature_fit;
    line(fmt::format("  temperature equation fitted to Theta(z) of {} runs: {}", tf.number("runs"),
                     tf.ok ? fmt::format("z0 = {}, c = {} (no-vibration c {}), rms of ln Theta {} over {} layers{}",
                                         num(tf.estimate("z0").value, 4), num(tf.estimate("c").value, 4),
                                         num(tf.number("c_source"), 4), num(tf.number("rms"), 3), tf.number("layers"),
                                         tf.message.empty() ? "" : "; " + tf.message)
                           : status(tf)));
    if (r.settings.z0_form == "drive_power") {
      const Summary& zd = r.z0_drive;
      line(fmt::format(
          "  z0 = k Gamma^m A~^q from each run's own z0: {}",
          zd.ok ? fmt::format("k = {}, m = {}, q = {} ({} runs, rms of ln z0 {})", pm(zd.estimate("prefactor")),
                              pm(zd.estimate("gamma_exponent")), pm(zd.estimate("amplitude_exponent")),
                              zd.number("points"), num(zd.number("rms"), 3))
                : status(zd)));
    }
    if (r.settings.wall_values == "fitted" && tf.ok) {
      std::string values;
      for (std::size_t i = 0; i < c.runs.size(); ++i)
        if (std::isfinite(r.theta0_equation[i]))
          values += fmt::format("{}{}: {}", values.empty() ? "" : ", ", c.runs[i].point, num(r.theta0_equation[i], 3));
      line("  its wall values (the wall relations above are fitted to them): " + values);
    }
  }
  const Summary& tw = r.theta0_wall_layer;
  line(
      fmt::format("  with the wall layer's Theta in place of Theta0 ({} runs; Theta_wall_layer/Theta0 = {}, {} .. {}): "
                  "s = {}, m = {}, q = {} (rms {})",
                  tw.number("points"), num(tw.number("ratio_to_theta0_geometric_mean"), 3),
                  num(tw.number("ratio_to_theta0_min"), 3), num(tw.number("ratio_to_theta0_max"), 3),
                  pm(tw.estimate("exponent"), 3), pm(tw.estimate("gamma_exponent"), 3),
                  pm(tw.estimate("amplitude_exponent"), 3), num(tw.number("drive_rms"), 3)));
  const Summary& ranges = r.theta0_ranges;
  const std::vector<double> z_min = ranges.array("z_min"), z_max = ranges.array("z_max");
  for (std::size_t j = 0; j < z_min.size(); ++j) {
    auto at = [&](const char* name) { return ranges.array(name).at(j); };
    line(fmt::format("  exponential fit over z = {} .. {} d ({} runs): s = {}, m = {}, q = {}, z0 mean {} (spread {})",
                     num(z_min[j]), num(z_max[j]), at("runs"),
                     pm(Estimate{at("T0_exponent"), at("T0_exponent_error")}, 3),
                     pm(Estimate{at("gamma_exponent"), at("gamma_exponent_error")}, 3),
                     pm(Estimate{at("amplitude_exponent"), at("amplitude_exponent_error")}, 3),
                     pm(Estimate{at("z0_mean"), at("z0_mean_error")}, 3), num(at("z0_spread"), 3)));
  }
  const Summary& z0 = r.z0;
  line(fmt::format("  z0 over {}: {}", r.z0_set,
                   z0.ok ? fmt::format("mean {} (spread {}, {} runs)", pm(z0.estimate("mean")),
                                       num(z0.number("spread"), 3), z0.number("count"))
                         : status(z0)));
  for (const GroupMeans& g : r.z0_groups) {
    std::string items;
    for (std::size_t i = 0; i < g.keys.size(); ++i)
      items += fmt::format("{}{} = {}: {} (n = {})", items.empty() ? "" : "; ", g.key, num(g.keys[i], 3),
                           pm(Estimate{g.means[i], g.errors[i]}, 3), g.counts[i]);
    line(fmt::format("  z0 by {}: {}", g.key, items.empty() ? "-" : items));
  }
  line("");
  line("Fabric:");
  const Summary& sf = r.stress_fabric;
  line(fmt::format("  mu vs (2/5)(a_c + a_n + 3/2 a_t), Theta < {}: {}", num(r.settings.theta_max),
                   sf.ok ? fmt::format("mean relative deviation {} (mean |deviation| {}, {} records)",
                                       pm(sf.estimate("mean_relative_deviation"), 3),
                                       num(sf.number("mean_absolute_relative_deviation"), 3), sf.number("count"))
                         : status(sf)));
  for (const FabricFits& f : r.fabric) {
    const Summary& v = f.vs_theta;
    const Summary& fc = f.collapse;
    line(fmt::format(
        "  {} = c Theta^b at I = {} (+-{}%): {} (paper {})", f.name, num(r.settings.fabric_I),
        num(100 * r.settings.fabric_window),
        v.ok ? fmt::format("b = {}, c = {}, {} points", pm(v.estimate("b")), pm(v.estimate("c")), v.number("points"))
             : status(v),
        num(f.paper_exponent, 3)));
    line(fmt::format(
        "      {} Theta^alpha vs I: {}", f.name,
        fc.ok ? fmt::format("alpha = {}; scatter {} -> {} (at the paper's alpha {}: {})", pm(fc.estimate("alpha")),
                            num(fc.number("scatter_before"), 3), num(fc.number("scatter_after"), 3),
                            num(-f.paper_exponent, 3), num(fc.number("scatter_reference"), 3))
              : status(fc)));
  }
  line("");
  if (r.closure.ok)
    line(fmt::format("closure (mu_g = {}): alpha = {}, c = {}, b = {}, T0 = {} ((A 2 pi f)^2)^{}, z0 = {}",
                     num(r.closure.friction), num(r.closure.alpha), num(r.closure.c), num(r.closure.b),
                     num(r.closure.T0_prefactor), num(r.closure.T0_exponent), num(r.closure.z0)));
  for (const std::string& n : r.notes) line("note: " + n);
  return out;
}

}  // namespace tremor::collapse
