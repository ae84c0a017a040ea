// Reports of `tremor analyze`: analysis.h5, the table, JSON and the plot (docs/analysis.md).
#include "src/analysis/report.hpp"

#include "src/analysis/json_object.hpp"

#include <hdf5.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "src/analysis/profiles.hpp"
#include "src/analysis/run_data.hpp"
#include "src/config/config.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/writer.hpp"
#include "tremor/version.hpp"

namespace tremor::analysis {

namespace {

using namespace h5;
namespace fs = std::filesystem;

constexpr const char* analysis_format = "tremor-analysis";
constexpr std::int64_t analysis_format_version = 1;

// ---- analysis.h5 ------------------------------------------------------------------------

// H5Writer, plus an Estimate as the two attributes `name` and `name`_error.
struct AnalysisWriter : H5Writer {
  using H5Writer::attribute;
  using H5Writer::H5Writer;
  void attribute(const std::string& owner, const std::string& name, Estimate value) const {
    attribute(owner, name, value.value);
    attribute(owner, name + "_error", value.error);
  }
};

std::vector<std::int64_t> to_int64(const std::vector<std::size_t>& v) {
  return std::vector<std::int64_t>(v.begin(), v.end());
}

void write_fit(const AnalysisWriter& w, const std::string& path, const FitResult& fit, Estimate T0) {
  w.group(path);
  w.attribute(path, "ok", static_cast<std::int64_t>(fit.ok ? 1 : 0));
  w.attribute(path, "message", fit.message.empty() ? std::string("ok") : fit.message);
  w.attribute(path, "points", static_cast<std::int64_t>(fit.points));
  w.attribute(path, "dof", static_cast<std::int64_t>(fit.dof));
  w.attribute(path, "chi2", fit.chi2);
  w.attribute(path, "weighted", static_cast<std::int64_t>(fit.weighted ? 1 : 0));
  w.attribute(path, "iterations", static_cast<std::int64_t>(fit.iterations));
  for (std::size_t i = 0; i < fit.names.size(); ++i) w.attribute(path, fit.names[i], fit.estimate(i));
  w.attribute(path, "T0", T0);
  const std::size_t n = fit.names.size();
  std::vector<double> cov = fit.covariance;
  if (cov.size() != n * n) cov.assign(n * n, nan);
  w.dataset(path + "/covariance", cov, {static_cast<hsize_t>(n), static_cast<hsize_t>(n)}, "",
            "parameter covariance, order of the attribute 'parameters'");
  std::string names;
  for (const std::string& s : fit.names) names += (names.empty() ? "" : " ") + s;
  w.attribute(path, "parameters", names);
}

double bulk_mean(const Analysis& a, const std::string& name) {
  const Profile& p = a.profile(name);
  double sum = 0;
  for (std::size_t k : a.bulk_layers) sum += p.value[k];
  return a.bulk_layers.empty() ? nan : sum / static_cast<double>(a.bulk_layers.size());
}

std::string joined_notes(const Analysis& a) {
  std::string text;
  for (const std::string& n : a.notes) text += (text.empty() ? "" : "\n") + n;
  return text;
}

// ---- text -------------------------------------------------------------------------------

std::string num(double v, int digits = 4) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return fmt::format("{:.{}g}", v, digits);
}

std::string pm(Estimate e, int digits = 4) {
  if (std::isfinite(e.error)) return fmt::format("{} +- {}", num(e.value, digits), num(e.error, 2));
  return num(e.value, digits);
}

Estimate at(const Profile& p, std::size_t k) { return {p.value[k], p.error[k]}; }

std::string fit_text(const FitResult& fit, Estimate T0) {
  if (!fit.ok) return fit.message;
  std::string out;
  for (std::size_t i = 0; i < fit.names.size(); ++i)
    out += fmt::format("{}{} = {}", i == 0 ? "" : ", ", fit.names[i], pm(fit.estimate(i)));
  out += fmt::format(", T0 = Theta0 p/rho = {}; chi2/dof = {}/{} ({})", pm(T0), num(fit.chi2, 3), fit.dof,
                     fit.weighted ? "weighted by the block errors" : "unweighted: no usable errors");
  return out;
}

// ---- JSON -------------------------------------------------------------------------------

std::string fit_json(const FitResult& fit, Estimate T0) {
  JsonObject o;
  o.boolean("ok", fit.ok);
  o.string("message", fit.message);
  for (std::size_t i = 0; i < fit.names.size(); ++i) o.estimate(fit.names[i], fit.estimate(i));
  o.estimate("T0", T0);
  o.number("chi2", fit.chi2);
  o.integer("dof", fit.dof);
  o.integer("points", static_cast<std::int64_t>(fit.points));
  o.boolean("weighted", fit.weighted);
  std::vector<std::string> cov;
  for (double c : fit.covariance) cov.push_back(json_number(c));
  o.raw("covariance", json_list(cov, ", "));
  return o.str();
}

}  // namespace

// ---- public -----------------------------------------------------------------------------

void write_analysis_file(const Analysis& a, const std::string& path) {
  disable_hdf5_error_printing();
  const std::string tmp = path + ".tmp";
  AnalysisWriter w(h5_take<H5File>(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate",
                                   "analysis file '" + tmp + "'"),
                   tmp);
  w.attribute("/", "format", std::string(analysis_format));
  w.attribute("/", "format_version", analysis_format_version);
  w.attribute("/", "tremor_version", std::string(version_string));
  w.attribute("/", "source", a.run_path);
  w.attribute("/", "notes", joined_notes(a));

  {
    const Window& win = a.window;
    w.group("/window");
    w.attribute("/window", "from_strain", win.from_strain);
    w.attribute("/window", "strain_first", win.strain_first);
    w.attribute("/window", "strain_last", win.strain_last);
    w.attribute("/window", "time_first", win.time_first);
    w.attribute("/window", "time_last", win.time_last);
    w.attribute("/window", "duration", win.duration);
    w.attribute("/window", "sample_interval", win.sample_interval);
    w.attribute("/window", "frequency", win.frequency);
    w.attribute("/window", "vibration_periods", win.vibration_periods);
    w.attribute("/window", "samples", static_cast<std::int64_t>(win.samples.size()));
    w.attribute("/window", "blocks", static_cast<std::int64_t>(win.blocks));
    w.attribute("/window", "block_samples", static_cast<std::int64_t>(win.block_samples));
    w.attribute("/window", "run_samples", static_cast<std::int64_t>(win.run_samples));
    w.attribute("/window", "run_strain_max", win.run_strain_max);
    w.attribute("/window", "correlation_series", a.correlation.series);
    w.attribute("/window", "correlation_time_samples", a.correlation.tau.tau);
    w.attribute("/window", "correlation_time", a.correlation.time);
    w.attribute("/window", "correlation_strain", a.correlation.strain);
    w.attribute("/window", "correlation_window", static_cast<std::int64_t>(a.correlation.tau.window));
    w.attribute("/window", "correlation_reliable", static_cast<std::int64_t>(a.correlation.tau.reliable ? 1 : 0));
    w.dataset("/window/sample_index", to_int64(win.samples), {}, "1",
              "indices into the samples of run.h5 (/samples; /observables in format 1) of those averaged over");
  }
  {
    w.group("/global");
    const std::string n = "/global";
    w.attribute(n, "pressure", a.pressure);
    w.attribute(n, "density", a.density);
    w.attribute(n, "diameter", a.diameter);
    w.attribute(n, "L", a.L);
    w.attribute(n, "area", a.area);
    w.attribute(n, "layer_thickness", a.layer_thickness);
    w.attribute(n, "z_origin", a.z_origin);
    w.attribute(n, "wall_diameter", a.wall_diameter);
    w.attribute(n, "amplitude", a.amplitude);
    w.attribute(n, "frequency", a.frequency);
    w.attribute(n, "wall_speed", a.wall_speed);
    w.attribute(n, "vibration_gamma", a.vibration_gamma);
    w.attribute(n, "mu_wall", a.mu_wall);
    w.attribute(n, "mu_wall_thermo", a.mu_wall_thermo);
    w.attribute(n, "thermo_rows", static_cast<std::int64_t>(a.thermo_rows));
    w.attribute(n, "gap", a.gap);
  }
  {
    const std::size_t K = a.layers();
    w.group("/profiles");
    w.dataset("/profiles/z", a.z, {}, "d", "layer centre relative to z0 (mean bottom-wall surface)");
    std::vector<std::int64_t> bulk(a.bulk.begin(), a.bulk.end());
    w.dataset("/profiles/bulk", bulk, {}, "1", "1 for the bulk layers (inside the gap, not next to a wall)");
    for (const Profile& p : a.profiles) {
      w.dataset("/profiles/" + p.name, p.value, {}, p.unit, p.description);
      w.dataset("/profiles/" + p.name + "_error", p.error, {}, p.unit, "block standard error of " + p.name);
    }
    w.group("/tensors");
    for (const TensorProfile& p : a.tensors) {
      const std::vector<hsize_t> dims{static_cast<hsize_t>(K), static_cast<hsize_t>(p.components)};
      w.dataset("/tensors/" + p.name, p.value, dims, p.unit, p.description);
      w.dataset("/tensors/" + p.name + "_error", p.error, dims, p.unit, "block standard error of " + p.name);
    }
  }
  {
    w.group("/paper_layers");
    std::vector<double> target, z;
    std::vector<std::int64_t> layer, bulk;
    for (const PaperLayer& p : a.paper_layers) {
      target.push_back(p.target);
      z.push_back(p.z);
      layer.push_back(static_cast<std::int64_t>(p.layer));
      bulk.push_back(p.bulk ? 1 : 0);
    }
    w.dataset("/paper_layers/target", target, {}, "d", "target heights of the paper's layers");
    w.dataset("/paper_layers/layer", layer, {}, "1", "index of the layer centred nearest the target");
    w.dataset("/paper_layers/z", z, {}, "d", "centre of that layer");
    w.dataset("/paper_layers/bulk", bulk, {}, "1", "1 if that layer is a bulk layer");
    w.dataset("/paper_layers/bulk_layers", to_int64(a.bulk_layers), {}, "1", "indices of all bulk layers");
  }
  {
    w.group("/fits");
    w.attribute("/fits", "T0_reference", a.T0_reference);
    write_fit(w, "/fits/exponential", a.exponential, a.T0);
    write_fit(w, "/fits/exponential_plateau", a.plateau, a.T0_plateau);
  }
  {
    w.group("/diagnostics");
    const std::string n = "/diagnostics";
    std::vector<double> lv, le, bv, be, diff;
    for (std::size_t c = 0; c < 9; ++c) {
      lv.push_back(a.virial.layers[c].value);
      le.push_back(a.virial.layers[c].error);
      bv.push_back(a.virial.bulk[c].value);
      be.push_back(a.virial.bulk[c].error);
      diff.push_back(a.virial.difference[c]);
    }
    w.dataset(n + "/virial_layers", lv, {}, "kn d^2", "sum over layers of stress_contact * area * h (row-major ab)");
    w.dataset(n + "/virial_layers_error", le, {}, "kn d^2", "block standard error");
    w.dataset(n + "/virial_bulk", bv, {}, "kn d^2",
              "bulk stress_contact * area * (z_top - z_bottom) (row-major ab; gap in files without bulk_stress_span)");
    w.dataset(n + "/virial_bulk_error", be, {}, "kn d^2", "block standard error");
    w.dataset(n + "/virial_difference", diff, {}, "1", "(virial_layers - virial_bulk) / (|trace virial_bulk| / 3)");
    w.attribute(n, "virial_scale", a.virial.scale);
    w.attribute(n, "virial_max_difference", a.virial.max_difference);
    w.attribute(n, "sigma_zz_over_p_bulk_mean", bulk_mean(a, "sigma_zz_over_p"));
    w.attribute(n, "sigma_xz_over_mu_wall_p_bulk_mean", bulk_mean(a, "sigma_xz_over_mu_wall_p"));
    w.attribute(n, "mu_wall", a.mu_wall);
    for (const char* name : {"sigma_zz_over_p", "sigma_xz_over_mu_wall_p"}) {
      w.link(fmt::format("/profiles/{}", name), fmt::format("/diagnostics/{}", name));
      w.link(fmt::format("/profiles/{}_error", name), fmt::format("/diagnostics/{}_error", name));
    }
  }
  w.close();
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot rename {} to {}: {}", tmp, path, ec.message()));
}

std::string format_table(const Analysis& a) {
  const Window& w = a.window;
  std::string out;
  auto line = [&out](const std::string& s) { out += s + "\n"; };
  line(fmt::format("tremor analyze: {}", a.run_path));
  line(fmt::format("window: strain {} .. {} (--from-strain {}), {} of {} samples, t = {} .. {} ({} tau)",
                   num(w.strain_first), num(w.strain_last), num(w.from_strain), w.samples.size(), w.run_samples,
                   num(w.time_first, 6), num(w.time_last, 6), num(w.duration)));
  line(fmt::format("vibration: {} periods averaged over (f = {}, A = {}, Gamma = {})", num(w.vibration_periods),
                   num(a.frequency), num(a.amplitude), num(a.vibration_gamma)));
  line(fmt::format(
      "errors: block averages over {} blocks of >= {} samples; correlation time of the {}: "
      "tau_int = {} samples = {} tau = strain {}{}",
      w.blocks, w.block_samples, a.correlation.series, num(a.correlation.tau.tau, 3), num(a.correlation.time, 3),
      num(a.correlation.strain, 3), a.correlation.tau.reliable ? "" : " (unreliable)"));
  line(fmt::format("scene: p = {}, rho = {}, d = {}, L = {}; layers h = {} d from z0 = {}; gap H = {} d",
                   num(a.pressure), num(a.density), num(a.diameter), num(a.L), num(a.layer_thickness),
                   num(a.z_origin, 6), pm(a.gap)));
  line(fmt::format("mu_wall = -<F_x>/<F_z> (top wall) = {}   [/thermo, {} rows: {}]", pm(a.mu_wall), a.thermo_rows,
                   pm(a.mu_wall_thermo)));
  line("");
  line(fmt::format("{:>3} {:>7} {:>1} {:>10} {:>10} {:>8} {:>8} {:>19} {:>21} {:>21} {:>7} {:>7} {:>7} {:>7}", "k", "z",
                   "b", "u_x", "gammadot", "szz/p", "sxz/mwp", "mu", "I", "Theta", "a_c", "a_n", "a_t", "mu_fab"));
  const Profile &ux = a.profile("u_x"), &gd = a.profile("gammadot"), &szz = a.profile("sigma_zz_over_p"),
                &sxz = a.profile("sigma_xz_over_mu_wall_p"), &mu = a.profile("mu"), &I = a.profile("I"),
                &th = a.profile("Theta"), &ac = a.profile("a_c"), &an = a.profile("a_n"), &a_t = a.profile("a_t"),
                &muf = a.profile("mu_fabric");
  for (std::size_t k = 0; k < a.layers(); ++k) {
    line(fmt::format("{:>3} {:>7} {:>1} {:>10} {:>10} {:>8} {:>8} {:>19} {:>21} {:>21} {:>7} {:>7} {:>7} {:>7}", k,
                     num(a.z[k], 4), a.bulk[k] ? "*" : "", num(ux.value[k]), num(gd.value[k]), num(szz.value[k]),
                     num(sxz.value[k]), pm(at(mu, k)), pm(at(I, k), 3), pm(at(th, k), 3), num(ac.value[k], 3),
                     num(an.value[k], 3), num(a_t.value[k], 3), num(muf.value[k], 3)));
  }
  line(
      "(* bulk layer; szz/p = sigma_zz/p, sxz/mwp = sigma_xz/(mu_wall p); mu = <sigma_xz/sigma_zz>; "
      "mu_fab = (2/5)(a_c + a_n + 3/2 a_t))");
  line("");
  line("paper layers (centred nearest z = 2d, 4d, 6d):");
  const Profile &mua = a.profile("mu_ratio_of_averages"), &atv = a.profile("a_t_vector"),
                &mufv = a.profile("mu_fabric_vector");
  for (const PaperLayer& p : a.paper_layers) {
    const std::size_t k = p.layer;
    line(fmt::format("  z = {} (layer {}{}): mu = {} (ratio of averages {}), I = {}, Theta = {}", num(p.z), k,
                     p.bulk ? "" : ", not a bulk layer", pm(at(mu, k)), pm(at(mua, k)), pm(at(I, k)), pm(at(th, k))));
    line(
        fmt::format("      a_c = {}, a_n = {}, a_t = {} (vector form {}); (2/5)(a_c + a_n + 3/2 a_t) = {} "
                    "(vector a_t: {})",
                    pm(at(ac, k), 3), pm(at(an, k), 3), pm(at(a_t, k), 3), pm(at(atv, k), 3), pm(at(muf, k), 3),
                    pm(at(mufv, k), 3)));
  }
  line("");
  line(fmt::format("Theta(z) = Theta0 exp(-z/z0) over {} bulk layers: {}", a.bulk_layers.size(),
                   fit_text(a.exponential, a.T0)));
  line(fmt::format("Theta(z) = Theta0 exp(-z/z0) + Theta_inf: {}", fit_text(a.plateau, a.T0_plateau)));
  line(fmt::format("  reference T0 = (2 pi f A)^2 = {}", num(a.T0_reference)));
  line("");
  double szz_min = nan, szz_max = nan, sxz_min = nan, sxz_max = nan;
  for (std::size_t k : a.bulk_layers) {
    szz_min = std::isnan(szz_min) ? szz.value[k] : std::min(szz_min, szz.value[k]);
    szz_max = std::isnan(szz_max) ? szz.value[k] : std::max(szz_max, szz.value[k]);
    sxz_min = std::isnan(sxz_min) ? sxz.value[k] : std::min(sxz_min, sxz.value[k]);
    sxz_max = std::isnan(sxz_max) ? sxz.value[k] : std::max(sxz_max, sxz.value[k]);
  }
  line(
      fmt::format("consistency (bulk layers, should be 1): sigma_zz/p = {} .. {} (mean {}), "
                  "sigma_xz/(mu_wall p) = {} .. {} (mean {})",
                  num(szz_min), num(szz_max), num(bulk_mean(a, "sigma_zz_over_p")), num(sxz_min), num(sxz_max),
                  num(bulk_mean(a, "sigma_xz_over_mu_wall_p"))));
  line(
      fmt::format("virial: sum_k stress_contact(k) area h vs bulk stress_contact area (z_top - z_bottom): zz {} vs {}, "
                  "zx {} vs {}; max |difference| / (|tr|/3) = {}",
                  pm(a.virial.layers[8]), pm(a.virial.bulk[8]), pm(a.virial.layers[6]), pm(a.virial.bulk[6]),
                  num(a.virial.max_difference, 3)));
  for (const std::string& n : a.notes) line("note: " + n);
  return out;
}

// A TOML basic string (toml_string, src/config/config.hpp) is a JSON string: the same
// escapes, control characters as \u00XX, UTF-8 as it is.
std::string json_string(const std::string& text) { return toml_string(text); }

std::string json_number(double value) { return std::isfinite(value) ? fmt::format("{}", value) : "null"; }

std::string format_json(const Analysis& a) {
  JsonObject root;
  root.string("run", a.run_path);
  root.string("tremor_version", version_string);
  {
    const Window& w = a.window;
    JsonObject o;
    o.number("from_strain", w.from_strain);
    o.number("strain_first", w.strain_first);
    o.number("strain_last", w.strain_last);
    o.number("time_first", w.time_first);
    o.number("time_last", w.time_last);
    o.number("duration", w.duration);
    o.number("sample_interval", w.sample_interval);
    o.integer("samples", static_cast<std::int64_t>(w.samples.size()));
    o.integer("run_samples", static_cast<std::int64_t>(w.run_samples));
    o.number("run_strain_max", w.run_strain_max);
    o.number("frequency", w.frequency);
    o.number("vibration_periods", w.vibration_periods);
    o.integer("blocks", static_cast<std::int64_t>(w.blocks));
    o.integer("block_samples", static_cast<std::int64_t>(w.block_samples));
    JsonObject c;
    c.string("series", a.correlation.series);
    c.number("samples", a.correlation.tau.tau);
    c.number("time", a.correlation.time);
    c.number("strain", a.correlation.strain);
    c.integer("window", static_cast<std::int64_t>(a.correlation.tau.window));
    c.boolean("reliable", a.correlation.tau.reliable);
    o.raw("correlation_time", c.str());
    root.raw("window", o.str());
  }
  {
    JsonObject o;
    o.number("pressure", a.pressure);
    o.number("density", a.density);
    o.number("diameter", a.diameter);
    o.number("L", a.L);
    o.number("area", a.area);
    o.number("layer_thickness", a.layer_thickness);
    o.number("z_origin", a.z_origin);
    o.number("wall_diameter", a.wall_diameter);
    o.number("amplitude", a.amplitude);
    o.number("frequency", a.frequency);
    o.number("wall_speed", a.wall_speed);
    o.number("vibration_gamma", a.vibration_gamma);
    root.raw("parameters", o.str());
  }
  root.estimate("mu_wall", a.mu_wall);
  root.estimate("mu_wall_thermo", a.mu_wall_thermo);
  root.integer("thermo_rows", static_cast<std::int64_t>(a.thermo_rows));
  root.estimate("gap", a.gap);

  std::vector<std::string> layers;
  for (std::size_t k = 0; k < a.layers(); ++k) {
    JsonObject o;
    o.integer("index", static_cast<std::int64_t>(k));
    o.number("z", a.z[k]);
    o.boolean("bulk", a.bulk[k] != 0);
    std::string paper = "null";
    for (const PaperLayer& p : a.paper_layers)
      if (p.layer == k) paper = json_number(p.target);
    o.raw("paper_layer", paper);
    for (const Profile& p : a.profiles) {
      o.number(p.name, p.value[k]);
      o.number(p.name + "_error", p.error[k]);
    }
    layers.push_back(o.str());
  }
  root.raw("layers", json_list(layers, ",\n  "));
  {
    std::vector<std::string> bulk, paper;
    for (std::size_t k : a.bulk_layers) bulk.push_back(fmt::format("{}", k));
    root.raw("bulk_layers", json_list(bulk, ", "));
    for (const PaperLayer& p : a.paper_layers) {
      JsonObject o;
      o.number("target", p.target);
      o.integer("layer", static_cast<std::int64_t>(p.layer));
      o.number("z", p.z);
      o.boolean("bulk", p.bulk);
      for (const char* name : {"mu", "mu_ratio_of_averages", "I", "Theta", "a_c", "a_n", "a_t", "a_t_vector",
                               "mu_fabric", "mu_fabric_vector"}) {
        const Profile& pr = a.profile(name);
        o.number(name, pr.value[p.layer]);
        o.number(std::string(name) + "_error", pr.error[p.layer]);
      }
      paper.push_back(o.str());
    }
    root.raw("paper_layers", json_list(paper, ", "));
  }
  {
    JsonObject o;
    o.raw("exponential", fit_json(a.exponential, a.T0));
    o.raw("exponential_plateau", fit_json(a.plateau, a.T0_plateau));
    o.number("T0_reference", a.T0_reference);
    root.raw("fits", o.str());
  }
  {
    JsonObject o;
    o.number("sigma_zz_over_p_bulk_mean", bulk_mean(a, "sigma_zz_over_p"));
    o.number("sigma_xz_over_mu_wall_p_bulk_mean", bulk_mean(a, "sigma_xz_over_mu_wall_p"));
    JsonObject v;
    std::vector<std::string> lv, le, bv, be, d;
    for (std::size_t c = 0; c < 9; ++c) {
      lv.push_back(json_number(a.virial.layers[c].value));
      le.push_back(json_number(a.virial.layers[c].error));
      bv.push_back(json_number(a.virial.bulk[c].value));
      be.push_back(json_number(a.virial.bulk[c].error));
      d.push_back(json_number(a.virial.difference[c]));
    }
    v.raw("layers", json_list(lv, ", "));
    v.raw("layers_error", json_list(le, ", "));
    v.raw("bulk", json_list(bv, ", "));
    v.raw("bulk_error", json_list(be, ", "));
    v.raw("difference", json_list(d, ", "));
    v.number("scale", a.virial.scale);
    v.number("max_difference", a.virial.max_difference);
    o.raw("virial", v.str());
    root.raw("diagnostics", o.str());
  }
  std::vector<std::string> notes;
  for (const std::string& n : a.notes) notes.push_back(json_string(n));
  root.raw("notes", json_list(notes, ", "));
  return root.str() + "\n";
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string find_script(const std::string& file_name) {
  std::vector<fs::path> candidates;
#ifdef TREMOR_SOURCE_DIR
  candidates.push_back(fs::path(TREMOR_SOURCE_DIR) / "scripts" / file_name);
#endif
  // The source tree this file was compiled from (CMake passes absolute source paths).
  const fs::path here(__FILE__);
  if (here.is_absolute()) candidates.push_back(here.parent_path().parent_path().parent_path() / "scripts" / file_name);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path dir = exe.parent_path();
    candidates.push_back(dir / file_name);
    candidates.push_back(dir.parent_path() / "scripts" / file_name);
    candidates.push_back(dir.parent_path().parent_path() / "scripts" / file_name);
    candidates.push_back(dir.parent_path() / "share" / "tremor" / file_name);
  }
  for (const fs::path& p : candidates)
    if (fs::is_regular_file(p, ec)) return p.string();
  return {};
}

std::string find_plot_script() { return find_script("plot_profiles.py"); }

int analyze_command(const AnalyzeCommand& command) {
  // A bad argument is a usage error (exit 2), before any file is read.
  if (!(std::isfinite(command.from_strain) && command.from_strain >= 0))
    throw ConfigError(fmt::format("--from-strain {}: must be a finite number >= 0", command.from_strain));
  if (command.blocks < 2) throw ConfigError(fmt::format("--blocks {}: must be >= 2", command.blocks));
  std::error_code ec;
  fs::path run_h5 = command.run_dir;
  fs::path dir = command.run_dir;
  if (fs::is_regular_file(run_h5, ec)) {
    dir = run_h5.parent_path();
    if (dir.empty()) dir = ".";
  } else {
    if (!fs::exists(dir, ec)) throw std::runtime_error(fmt::format("{}: no such run directory", command.run_dir));
    run_h5 = dir / "run.h5";
  }
  const RunData run = read_run(run_h5.string());
  AnalysisOptions options;
  options.from_strain = command.from_strain;
  options.blocks = command.blocks;
  const Analysis analysis = analyze(run, options);
  const fs::path out = dir / "analysis.h5";
  write_analysis_file(analysis, out.string());
  std::FILE* notes = command.json ? stderr : stdout;
  if (command.json) {
    fmt::print("{}", format_json(analysis));
  } else {
    fmt::print("{}", format_table(analysis));
    fmt::print("wrote {}\n", out.string());
  }
  std::fflush(stdout);
  if (!command.plot) return 0;

  return run_plot_script("plot_profiles.py", {out.string(), (dir / "profiles.png").string()},
                         (dir / "profiles.png").string(), notes);
}

int run_plot_script(const std::string& script_name, const std::vector<std::string>& arguments,
                    const std::string& written, std::FILE* notes) {
  std::error_code ec;
  const std::string python = "/usr/bin/python3";
  std::string args;
  for (const std::string& a : arguments) args += " " + shell_quote(a);
  if (!fs::exists(python, ec)) {
    fmt::print(notes, "note: {} not found: no figure (run scripts/{}{} yourself)\n", python, script_name, args);
    return 0;
  }
  const std::string script = find_script(script_name);
  if (script.empty()) {
    fmt::print(notes,
               "note: scripts/{} not found (looked in the source tree and next to the executable): no "
               "figure\n",
               script_name);
    return 0;
  }
  const std::string cmd = fmt::format("{} {}{} 1>&2", shell_quote(python), shell_quote(script), args);
  std::fflush(stdout);
  std::fflush(stderr);
  const int status = std::system(cmd.c_str());
  const int code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 0) {
    fmt::print(notes, "wrote {}\n", written);
    return 0;
  }
  if (code == 3) {
    fmt::print(notes, "note: numpy, h5py or matplotlib is missing for {}: no figure\n", python);
    return 0;
  }
  fmt::print(stderr, "tremor: error: the plot script failed ({}, exit status {})\n", script, code);
  return 1;
}

}  // namespace tremor::analysis
