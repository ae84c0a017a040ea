// run.h5 reader for `tremor analyze` (docs/analysis.md, src/io/observables_layout.hpp).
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
#include <vector>

#include <fmt/format.h>

#include "src/config/config.hpp"
#include "src/io/detail/h5_handle.hpp"
#include "src/io/detail/h5_read.hpp"
#include "src/io/detail/h5_scalar.hpp"
#include "src/io/observables_layout.hpp"

namespace tremor::analysis {

namespace {

using namespace io::detail;

constexpr std::int64_t kRunFormatVersion = 1;  // docs/output.md
namespace fs = std::filesystem;

struct Reader {
  std::string file_name;
  H5File file;

  std::string where(const std::string& object) const { return object + " in " + file_name; }
  [[noreturn]] void fail(const std::string& message) const {
    throw std::runtime_error(file_name + ": " + message);
  }

  bool exists(const std::string& path) const {
    // Check each prefix: H5Lexists fails (rather than returning 0) for a/b if a is absent.
    std::size_t pos = 0;
    while (true) {
      pos = path.find('/', pos + 1);
      const std::string prefix = path.substr(0, pos);
      const htri_t found = H5Lexists(file.get(), prefix.c_str(), H5P_DEFAULT);
      h5_check(found, "H5Lexists", where(prefix));
      if (found == 0) return false;
      if (pos == std::string::npos) return true;
    }
  }

  void require(const std::string& path, const char* kind) const {
    if (!exists(path)) fail(fmt::format("missing {} {}", kind, path));
  }

  H5Dataset open_dataset(const std::string& path) const {
    require(path, "dataset");
    return h5_take<H5Dataset>(H5Dopen2(file.get(), path.c_str(), H5P_DEFAULT), "H5Dopen2", where(path));
  }

  // A numeric (integer or float) dataset of any rank, converted to double.
  struct Array {
    std::vector<hsize_t> dims;
    std::vector<double> values;
  };
  Array read_numeric(const std::string& path) const {
    const H5Dataset dataset = open_dataset(path);
    const auto type = h5_take<H5Datatype>(H5Dget_type(dataset.get()), "H5Dget_type", where(path));
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) fail(fmt::format("dataset {} is not numeric", path));
    const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", where(path));
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) throw_hdf5_error("H5Sget_simple_extent_ndims", where(path));
    Array out;
    out.dims.resize(static_cast<std::size_t>(rank));
    if (rank > 0)
      h5_check(H5Sget_simple_extent_dims(space.get(), out.dims.data(), nullptr), "H5Sget_simple_extent_dims",
               where(path));
    const auto count = static_cast<std::size_t>(checked_element_count(dataset.get(), where(path)));
    out.values.resize(count);
    if (count > 0)
      h5_check(H5Dread(dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.values.data()),
               "H5Dread", where(path));
    return out;
  }

  static std::string shape_text(const std::vector<hsize_t>& dims) {
    if (dims.empty()) return "scalar";
    std::string text;
    for (hsize_t d : dims) text += fmt::format("[{}]", d);
    return text;
  }

  // Reads `path` and checks its shape; `expected` uses 0 for "any extent" and `names` the
  // symbolic shape for the message (e.g. "[S][K][6]").
  std::vector<double> read_shaped(const std::string& path, const std::vector<hsize_t>& expected,
                                  const std::string& names) const {
    Array a = read_numeric(path);
    bool fits = a.dims.size() == expected.size();
    for (std::size_t i = 0; fits && i < expected.size(); ++i) fits = expected[i] == 0 || a.dims[i] == expected[i];
    if (!fits) {
      std::vector<hsize_t> want = expected;
      std::string want_text;
      for (hsize_t d : want) want_text += d == 0 ? std::string("[n]") : fmt::format("[{}]", d);
      fail(fmt::format("dataset {} has shape {}, expected {} = {}", path, shape_text(a.dims), names, want_text));
    }
    return std::move(a.values);
  }

  // Sample axes and wall series: a NaN or Inf there would silently drop samples from every
  // window or spoil every average, so they are refused (layer quantities may be NaN).
  const std::vector<double>& require_finite(const std::string& path, const std::vector<double>& values) const {
    for (std::size_t k = 0; k < values.size(); ++k)
      if (!std::isfinite(values[k])) fail(fmt::format("dataset {} has the non-finite value {} at element {}", path, values[k], k));
    return values;
  }

  std::string read_string_dataset(const std::string& path) const {
    const H5Dataset dataset = open_dataset(path);
    const auto type = h5_take<H5Datatype>(H5Dget_type(dataset.get()), "H5Dget_type", where(path));
    if (H5Tget_class(type.get()) != H5T_STRING) fail(fmt::format("dataset {} is not a string", path));
    const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", where(path));
    if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(fmt::format("dataset {} is not a scalar string", path));
    const htri_t variable = H5Tis_variable_str(type.get());
    h5_check(variable, "H5Tis_variable_str", where(path));
    if (variable > 0) {
      const H5Datatype memory = utf8_string_type(where(path));
      char* text = nullptr;
      h5_check(H5Dread(dataset.get(), memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text), "H5Dread", where(path));
      std::string value = text != nullptr ? text : "";
      H5free_memory(text);
      return value;
    }
    const std::size_t size = H5Tget_size(type.get());
    auto memory = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", where(path));
    h5_check(H5Tset_size(memory.get(), size + 1), "H5Tset_size", where(path));
    std::vector<char> buffer(size + 1, '\0');
    h5_check(H5Dread(dataset.get(), memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()), "H5Dread",
             where(path));
    return std::string(buffer.data());
  }

  // Attribute `name` of the object at `path`: a numeric scalar, or nullopt if absent.
  std::optional<double> numeric_attribute(const std::string& path, const char* name) const {
    const std::string what = fmt::format("attribute '{}' of {}", name, path);
    const htri_t found = H5Aexists_by_name(file.get(), path.c_str(), name, H5P_DEFAULT);
    h5_check(found, "H5Aexists_by_name", where(what));
    if (found == 0) return std::nullopt;
    const auto attr = h5_take<H5Attribute>(H5Aopen_by_name(file.get(), path.c_str(), name, H5P_DEFAULT, H5P_DEFAULT),
                                           "H5Aopen_by_name", where(what));
    const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", where(what));
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) fail(what + " is not numeric");
    const auto space = h5_take<H5Dataspace>(H5Aget_space(attr.get()), "H5Aget_space", where(what));
    if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(what + " is not a scalar");
    double value = 0;
    h5_check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &value), "H5Aread", where(what));
    return value;
  }

  // A scalar string attribute of the root, or nullopt if absent.
  std::optional<std::string> root_string_attribute(const char* name) const {
    const std::string what = fmt::format("attribute '{}' of /", name);
    const htri_t found = H5Aexists(file.get(), name);
    h5_check(found, "H5Aexists", where(what));
    if (found == 0) return std::nullopt;
    const auto attr = h5_take<H5Attribute>(H5Aopen(file.get(), name, H5P_DEFAULT), "H5Aopen", where(what));
    const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", where(what));
    if (H5Tget_class(type.get()) != H5T_STRING) fail(what + " is not a string");
    const htri_t variable = H5Tis_variable_str(type.get());
    h5_check(variable, "H5Tis_variable_str", where(what));
    if (variable > 0) {
      const H5Datatype memory = utf8_string_type(where(what));
      char* text = nullptr;
      h5_check(H5Aread(attr.get(), memory.get(), &text), "H5Aread", where(what));
      std::string value = text != nullptr ? text : "";
      H5free_memory(text);
      return value;
    }
    const std::size_t size = H5Tget_size(type.get());
    auto memory = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", where(what));
    h5_check(H5Tset_size(memory.get(), size + 1), "H5Tset_size", where(what));
    std::vector<char> buffer(size + 1, '\0');
    h5_check(H5Aread(attr.get(), memory.get(), buffer.data()), "H5Aread", where(what));
    return std::string(buffer.data());
  }
};

void open_run(Reader& reader, const std::string& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw std::runtime_error(fmt::format("{}: no such file", path));
  if (!fs::is_regular_file(status)) throw std::runtime_error(fmt::format("{}: not a regular file", path));
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) throw std::runtime_error(fmt::format("{}: not an HDF5 file", path));
  if (is_hdf5 < 0) {
    const std::string detail = hdf5_error_message();
    static_cast<void>(H5Eclear2(H5E_DEFAULT));
    throw std::runtime_error(fmt::format("{}: cannot be read as HDF5 (damaged or truncated file?){}", path,
                                         detail.empty() ? std::string() : ": " + detail));
  }
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) {
    const std::string detail = hdf5_error_message();
    static_cast<void>(H5Eclear2(H5E_DEFAULT));
    throw std::runtime_error(fmt::format(
        "{}: cannot be opened (damaged or truncated HDF5 file, or still open for writing?){}", path,
        detail.empty() ? std::string() : ": " + detail));
  }
  reader.file = H5File(id);
}

void read_observables(const Reader& r, ObservablesData& o) {
  namespace obs = tremor::observables;
  const std::string group = obs::group;
  r.require(group, "group");
  const std::string walls = obs::walls_group, layers = obs::layers_group, bulk = obs::bulk_group;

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
  if (*version != static_cast<double>(kRunFormatVersion))
    reader.fail(fmt::format("format_version {} is not supported (this Tremor reads version {})", *version,
                            kRunFormatVersion));
  run.format_version = kRunFormatVersion;
  run.tremor_version = reader.root_string_attribute("tremor_version").value_or("");
  run.parameters_toml = reader.read_string_dataset("/parameters/toml");
  try {
    run.config = parse_config(run.parameters_toml, path + ":/parameters/toml");
  } catch (const ConfigError& e) {
    reader.fail(fmt::format("/parameters/toml is not a valid scene: {}", e.what()));
  }
  read_observables(reader, run.observables);
  read_thermo(reader, run.thermo);
  return run;
}

}  // namespace tremor::analysis
