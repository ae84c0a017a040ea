// run.h5 reader for `tremor analyze` (docs/analysis.md, src/observables/layout.hpp).
#include "src/analysis/run_data.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "src/config/config.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/reader.hpp"
#include "src/h5/scalar.hpp"
#include "src/io/run_file.hpp"
#include "src/observables/layout.hpp"

namespace tremor::analysis {

namespace {

using namespace h5;

using Reader = H5Reader;

// Every format so far: 1 counted the samples' steps and times from the shear start and called
// them /observables; 2 counts from the start of the run (src/io/run_file.hpp, ShearStart) and
// calls them /samples. The analysis takes differences of the steps and times, and reads both.
constexpr std::int64_t kOldestRunFormatVersion = 1;

void open_run(Reader& reader, const std::string& path) { open_hdf5_file(reader, path); }

// `group`: /samples, or /observables in a file of format 1.
void read_observables(const Reader& r, ObservablesData& o, const std::string& group) {
  namespace obs = tremor::observables;
  r.require(group, "group");
  o.group = group;
  const std::string walls = group + "/walls", layers = group + "/layers", bulk = group + "/bulk";

  auto attr = [&](const char* name, double& value, bool& has) {
    if (const auto v = r.numeric_attribute(group, name)) {
      value = *v;
      has = true;
    }
  };
  attr("every", o.every, o.has_every);
  attr("layer_thickness", o.layer_thickness, o.has_layer_thickness);
  attr("z0", o.z0, o.has_z0);
  attr("k_min", o.k_min, o.has_k_min);
  attr("area", o.area, o.has_area);
  attr("bulk_stress_span", o.bulk_stress_span, o.has_bulk_stress_span);

  o.time = r.read_shaped(group + "/time", {0}, "[S]");
  r.require_finite(group + "/time", o.time);
  const auto S = static_cast<hsize_t>(o.time.size());
  const std::string s_text = fmt::format(" (S = {} samples from {}/time)", S, group);
  o.step = r.read_shaped(group + "/step", {S}, "[S]" + s_text);
  o.strain = r.read_shaped(group + "/strain", {S}, "[S]" + s_text);
  o.z_top = r.read_shaped(walls + "/z_top", {S}, "[S]" + s_text);
  o.z_bottom = r.read_shaped(walls + "/z_bottom", {S}, "[S]" + s_text);
  o.force_top = r.read_shaped(walls + "/force_top", {S, 3}, "[S][3]" + s_text);
  o.force_bottom = r.read_shaped(walls + "/force_bottom", {S, 3}, "[S][3]" + s_text);
  r.require_finite(group + "/step", o.step);
  r.require_finite(group + "/strain", o.strain);
  r.require_finite(walls + "/z_top", o.z_top);
  r.require_finite(walls + "/z_bottom", o.z_bottom);
  r.require_finite(walls + "/force_top", o.force_top);
  r.require_finite(walls + "/force_bottom", o.force_bottom);
  // The samples' axes: step and time increase, strain never decreases (the steady-state window
  // and the block averages take them in this order).
  for (std::size_t k = 1; k < o.step.size(); ++k) {
    if (!(o.step[k] > o.step[k - 1]) || !(o.time[k] > o.time[k - 1]))
      r.fail(
          fmt::format("datasets {0}/step and {0}/time must increase: sample {1} has step {2}, time {3} after step "
                      "{4}, time {5}",
                      group, k, o.step[k], o.time[k], o.step[k - 1], o.time[k - 1]));
    if (!(o.strain[k] >= o.strain[k - 1]))
      r.fail(
          fmt::format("dataset {}/strain decreases at sample {}: {} after {}", group, k, o.strain[k], o.strain[k - 1]));
  }
  // Positive, finite layer geometry (the layers' volumes and positions are computed from it).
  for (const auto& [name, value, has] :
       {std::tuple<const char*, double, bool>{"layer_thickness", o.layer_thickness, o.has_layer_thickness},
        {"area", o.area, o.has_area},
        {"every", o.every, o.has_every}})
    if (has && !(std::isfinite(value) && value > 0))
      r.fail(fmt::format("attribute '{}' of {} is {}: must be finite and positive", name, group, value));
  if (o.has_z0 && !std::isfinite(o.z0)) r.fail(fmt::format("attribute 'z0' of {} is {}: must be finite", group, o.z0));

  o.z = r.read_shaped(layers + "/z", {0}, "[K]");
  r.require_finite(layers + "/z", o.z);
  const auto K = static_cast<hsize_t>(o.z.size());
  if (K == 0) r.fail(fmt::format("dataset {}/z has no layers", layers));
  if (const auto k_attr = r.numeric_attribute(group, "layers"); k_attr && *k_attr != static_cast<double>(K))
    r.fail(fmt::format("attribute 'layers' of {} is {} but {}/z has {} layers", group, *k_attr, layers, K));
  const std::string sk_text = fmt::format(" (S = {}, K = {} from {}/z)", S, K, layers);

  for (const obs::Quantity& q : obs::quantities) {
    const auto C = static_cast<hsize_t>(q.components);
    Series series;
    series.samples = S;
    series.layers = K;
    series.components = C;
    const std::string path = layers + "/" + q.name;
    series.data = C == 1 ? r.read_shaped(path, {S, K}, "[S][K]" + sk_text)
                         : r.read_shaped(path, {S, K, C}, fmt::format("[S][K][{}]{}", C, sk_text));
    o.layers.emplace(q.name, std::move(series));
  }
  for (const obs::Quantity& q : obs::quantities) {
    const std::string name = q.name;
    const bool required = name == "stress_kinetic" || name == "stress_contact";
    const std::string path = bulk + "/" + name;
    if (!required && !r.exists(path)) continue;
    const auto C = static_cast<hsize_t>(q.components);
    Series series;
    series.samples = S;
    series.layers = 1;
    series.components = C;
    series.data = C == 1 ? r.read_shaped(path, {S}, "[S]" + s_text)
                         : r.read_shaped(path, {S, C}, fmt::format("[S][{}]{}", C, s_text));
    o.bulk.emplace(name, std::move(series));
  }
}

void read_thermo(const Reader& r, ThermoShear& t) {
  const std::string g = "/thermo";
  r.require(g, "group");
  const std::vector<double> phase = r.read_shaped(g + "/phase", {0}, "[n]");
  r.require_finite(g + "/phase", phase);
  const auto n = static_cast<hsize_t>(phase.size());
  const std::string n_text = fmt::format(" (n = {} rows from /thermo/phase)", n);
  const auto time = r.read_shaped(g + "/time", {n}, "[n]" + n_text);
  const auto strain = r.read_shaped(g + "/strain", {n}, "[n]" + n_text);
  r.require_finite(g + "/time", time);
  r.require_finite(g + "/strain", strain);
  const auto mu = r.read_shaped(g + "/mu_wall", {n}, "[n]" + n_text);
  const auto z_top = r.read_shaped(g + "/z_top", {n}, "[n]" + n_text);
  const auto force = r.read_shaped(g + "/force_top", {n, 3}, "[n][3]" + n_text);
  t.total_rows = static_cast<std::size_t>(n);
  for (std::size_t i = 0; i < t.total_rows; ++i) {
    if (phase[i] != 1) continue;
    t.time.push_back(time[i]);
    t.strain.push_back(strain[i]);
    t.mu_wall.push_back(mu[i]);
    t.z_top.push_back(z_top[i]);
    for (std::size_t c = 0; c < 3; ++c) t.force_top.push_back(force[3 * i + c]);
  }
}

}  // namespace

const Series& ObservablesData::layer(const std::string& name) const {
  const auto it = layers.find(name);
  if (it == layers.end()) throw std::runtime_error("no layer quantity " + name);
  return it->second;
}

const Series& ObservablesData::bulk_series(const std::string& name) const {
  const auto it = bulk.find(name);
  if (it == bulk.end()) throw std::runtime_error("no bulk quantity " + name);
  return it->second;
}

RunData read_run(const std::string& path) {
  disable_hdf5_error_printing();
  Reader reader;
  reader.file_name = path;
  open_run(reader, path);
  RunData run;
  run.path = path;
  const auto format = reader.root_string_attribute("format");
  if (!format) reader.fail("missing attribute 'format' of / (not a Tremor run file)");
  if (*format != "tremor-run")
    reader.fail(fmt::format("format attribute is \"{}\", expected \"tremor-run\" (not a run file)", *format));
  const auto version = reader.numeric_attribute("/", "format_version");
  if (!version) reader.fail("missing attribute 'format_version' of /");
  if (!(*version >= static_cast<double>(kOldestRunFormatVersion) &&
        *version <= static_cast<double>(run_file_format_version) && *version == std::floor(*version)))
    reader.fail(fmt::format("format_version {} is not supported (this Tremor reads versions {} to {})", *version,
                            kOldestRunFormatVersion, run_file_format_version));
  run.format_version = static_cast<std::int64_t>(*version);
  run.tremor_version = reader.root_string_attribute("tremor_version").value_or("");
  run.parameters_toml = reader.read_string_dataset("/parameters/toml");
  try {
    run.config = parse_stored_config(run.parameters_toml, path + ":/parameters/toml");
  } catch (const ConfigError& e) {
    reader.fail(fmt::format("/parameters/toml is not a valid scene: {}", e.what()));
  }
  read_observables(
      reader, run.observables,
      run.format_version < observables::legacy_group_before_format ? observables::legacy_group : observables::group);
  read_thermo(reader, run.thermo);
  return run;
}

}  // namespace tremor::analysis
