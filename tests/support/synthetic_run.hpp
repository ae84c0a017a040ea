#pragma once
// A small, independent HDF5 writer of synthetic run.h5 files for the `tremor analyze`
// tests. It follows src/observables/layout.hpp (names, shapes [S][K](c), component
// order) and docs/output.md (/parameters/toml, /thermo columns, root attributes) exactly,
// without using the production writers, so that the reader is tested against the spec.
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/config/config.hpp"
#include "src/io/run_file.hpp"
#include "src/observables/layout.hpp"

namespace tremor::testing {

struct SyntheticThermoRow {
  double time = 0, strain = 0, z_top = 0, z_bottom = 0, mu_wall = 0;
  double force_top[3] = {0, 0, 0};
  double force_bottom[3] = {0, 0, 0};
  int phase = 1;
};

// Everything a synthetic run.h5 holds; allocate() sizes the arrays (zero-filled).
struct SyntheticRun {
  Config config;  // written as to_toml(config) to /parameters/toml
  // The layout: the current one, or 1 (the samples in /observables: docs/output.md, "Older files").
  std::int64_t format_version = run_file_format_version;
  // /observables attributes
  std::int64_t every = 100;
  double layer_thickness = 1.0;
  double z0 = 0.0;
  std::int64_t k_min = -2;
  double area = 100.0;
  // /observables datasets
  std::size_t S = 0, K = 0;
  std::vector<double> time, step, strain, z_top, z_bottom;  // [S]
  std::vector<double> force_top, force_bottom;              // [S][3]
  std::vector<double> z;                                    // [K]
  std::map<std::string, std::vector<double>> layers;        // [S][K][C]
  std::map<std::string, std::vector<double>> bulk;          // [S][C]
  std::vector<SyntheticThermoRow> thermo;
  // Absolute paths of datasets/groups/attributes ("/samples@area") not to write.
  std::set<std::string> omit;

  static std::size_t components(const std::string& name) {
    for (const auto& q : observables::quantities)
      if (name == q.name) return static_cast<std::size_t>(q.components);
    throw std::invalid_argument("unknown quantity " + name);
  }

  void allocate(std::size_t samples, std::size_t layer_count) {
    S = samples;
    K = layer_count;
    time.assign(S, 0.0);
    step.assign(S, 0.0);
    strain.assign(S, 0.0);
    z_top.assign(S, 0.0);
    z_bottom.assign(S, 0.0);
    force_top.assign(3 * S, 0.0);
    force_bottom.assign(3 * S, 0.0);
    z.assign(K, 0.0);
    for (std::size_t k = 0; k < K; ++k)
      z[k] = (static_cast<double>(k_min) + static_cast<double>(k) + 0.5) * layer_thickness;
    for (const auto& q : observables::quantities) {
      const auto C = static_cast<std::size_t>(q.components);
      layers[q.name].assign(S * K * C, 0.0);
      bulk[q.name].assign(S * C, 0.0);
    }
  }

  double& layer(const std::string& name, std::size_t s, std::size_t k, std::size_t c = 0) {
    const std::size_t C = components(name);
    return layers.at(name)[(s * K + k) * C + c];
  }
  double& bulk_value(const std::string& name, std::size_t s, std::size_t c = 0) {
    return bulk.at(name)[s * components(name) + c];
  }
};

namespace synthetic_detail {

struct Id {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Id() {
    if (id >= 0) close(id);
  }
};

inline void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("synthetic run writer: " + what);
}
inline hid_t check_id(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("synthetic run writer: " + what);
  return id;
}

inline void write_array(hid_t file, const std::string& path, hid_t file_type, hid_t memory_type, const void* data,
                        std::vector<hsize_t> dims) {
  Id space{check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), path), H5Sclose};
  Id set{check_id(H5Dcreate2(file, path.c_str(), file_type, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), path),
         H5Dclose};
  std::size_t count = 1;
  for (hsize_t d : dims) count *= static_cast<std::size_t>(d);
  if (count > 0) check(H5Dwrite(set.id, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path);
}

inline void write_doubles(hid_t file, const std::string& path, const std::vector<double>& v,
                          std::vector<hsize_t> dims) {
  write_array(file, path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v.data(), std::move(dims));
}

inline hid_t string_type() {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

inline void string_attribute(hid_t owner, const char* name, const std::string& value) {
  Id type{string_type(), H5Tclose};
  Id space{H5Screate(H5S_SCALAR), H5Sclose};
  Id attr{check_id(H5Acreate2(owner, name, type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  const char* text = value.c_str();
  check(H5Awrite(attr.id, type.id, &text), name);
}

inline void int_attribute(hid_t owner, const char* name, std::int64_t value) {
  Id space{H5Screate(H5S_SCALAR), H5Sclose};
  Id attr{check_id(H5Acreate2(owner, name, H5T_STD_I64LE, space.id, H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  check(H5Awrite(attr.id, H5T_NATIVE_INT64, &value), name);
}

inline void double_attribute(hid_t owner, const char* name, double value) {
  Id space{H5Screate(H5S_SCALAR), H5Sclose};
  Id attr{check_id(H5Acreate2(owner, name, H5T_IEEE_F64LE, space.id, H5P_DEFAULT, H5P_DEFAULT), name), H5Aclose};
  check(H5Awrite(attr.id, H5T_NATIVE_DOUBLE, &value), name);
}

inline hid_t group(hid_t file, const std::string& path) {
  return check_id(H5Gcreate2(file, path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), path);
}

}  // namespace synthetic_detail

// Writes `run` to `path` (created fresh).
inline void write_synthetic_run(const std::string& path, const SyntheticRun& run) {
  using namespace synthetic_detail;
  auto keep = [&](const std::string& p) { return run.omit.count(p) == 0; };
  Id file{check_id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), path), H5Fclose};
  const hid_t f = file.id;
  string_attribute(f, "format", "tremor-run");
  int_attribute(f, "format_version", run.format_version);
  string_attribute(f, "tremor_version", "synthetic");
  string_attribute(f, "kokkos_version", "none");
  string_attribute(f, "backend", "none");
  int_attribute(f, "threads", 1);

  if (keep("/parameters")) {
    Id g{group(f, "/parameters"), H5Gclose};
    if (keep("/parameters/toml")) {
      Id type{string_type(), H5Tclose};
      Id space{H5Screate(H5S_SCALAR), H5Sclose};
      Id set{check_id(H5Dcreate2(g.id, "toml", type.id, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "toml"),
             H5Dclose};
      const std::string text = to_toml(run.config);
      const char* c = text.c_str();
      check(H5Dwrite(set.id, type.id, H5S_ALL, H5S_ALL, H5P_DEFAULT, &c), "toml");
    }
  }

  if (keep("/thermo")) {
    Id g{group(f, "/thermo"), H5Gclose};
    const hsize_t n = run.thermo.size();
    std::vector<double> time, strain, z_top, z_bottom, mu, ft, fb, zero(n, 0.0);
    std::vector<std::int64_t> step, zero_i(n, 0);
    std::vector<std::int32_t> phase;
    for (std::size_t i = 0; i < run.thermo.size(); ++i) {
      const SyntheticThermoRow& r = run.thermo[i];
      step.push_back(static_cast<std::int64_t>(100 * i));
      time.push_back(r.time);
      strain.push_back(r.strain);
      z_top.push_back(r.z_top);
      z_bottom.push_back(r.z_bottom);
      mu.push_back(r.mu_wall);
      for (int c = 0; c < 3; ++c) {
        ft.push_back(r.force_top[c]);
        fb.push_back(r.force_bottom[c]);
      }
      phase.push_back(r.phase);
    }
    auto d = [&](const char* name, const std::vector<double>& v, std::vector<hsize_t> dims) {
      if (keep(std::string("/thermo/") + name)) write_doubles(g.id, name, v, std::move(dims));
    };
    auto i64 = [&](const char* name, const std::vector<std::int64_t>& v) {
      if (keep(std::string("/thermo/") + name)) write_array(g.id, name, H5T_STD_I64LE, H5T_NATIVE_INT64, v.data(), {n});
    };
    i64("step", step);
    d("time", time, {n});
    d("strain", strain, {n});
    d("z_top", z_top, {n});
    d("z_bottom", z_bottom, {n});
    d("force_top", ft, {n, 3});
    d("force_bottom", fb, {n, 3});
    d("mu_wall", mu, {n});
    d("ke_translational", zero, {n});
    d("ke_rotational", zero, {n});
    i64("contacts", zero_i);
    d("max_overlap", zero, {n});
    i64("rebuilds", zero_i);
    if (keep("/thermo/phase")) write_array(g.id, "phase", H5T_STD_I32LE, H5T_NATIVE_INT32, phase.data(), {n});
  }

  const std::string obs =
      run.format_version < observables::legacy_group_before_format ? observables::legacy_group : observables::group;
  if (!keep(obs)) return;
  Id og{group(f, obs), H5Gclose};
  if (keep(obs + "@every")) int_attribute(og.id, "every", run.every);
  if (keep(obs + "@layer_thickness")) double_attribute(og.id, "layer_thickness", run.layer_thickness);
  if (keep(obs + "@z0")) double_attribute(og.id, "z0", run.z0);
  if (keep(obs + "@k_min")) int_attribute(og.id, "k_min", run.k_min);
  if (keep(obs + "@layers")) int_attribute(og.id, "layers", static_cast<std::int64_t>(run.K));
  if (keep(obs + "@area")) double_attribute(og.id, "area", run.area);
  const hsize_t S = run.S, K = run.K;
  auto d = [&](const std::string& p, const std::vector<double>& v, std::vector<hsize_t> dims) {
    if (keep(p)) write_doubles(f, p, v, std::move(dims));
  };
  d(obs + "/time", run.time, {S});
  if (keep(obs + "/step")) {
    std::vector<std::int64_t> step(run.step.begin(), run.step.end());
    write_array(f, obs + "/step", H5T_STD_I64LE, H5T_NATIVE_INT64, step.data(), {S});
  }
  d(obs + "/strain", run.strain, {S});
  const std::string walls = obs + "/walls", layers = obs + "/layers", bulk = obs + "/bulk";
  if (keep(walls)) {
    Id g{group(f, walls), H5Gclose};
    d(walls + "/z_top", run.z_top, {S});
    d(walls + "/z_bottom", run.z_bottom, {S});
    d(walls + "/force_top", run.force_top, {S, 3});
    d(walls + "/force_bottom", run.force_bottom, {S, 3});
  }
  if (keep(layers)) {
    Id g{group(f, layers), H5Gclose};
    d(layers + "/z", run.z, {K});
    for (const auto& q : observables::quantities) {
      const auto C = static_cast<hsize_t>(q.components);
      const std::string p = layers + "/" + q.name;
      if (!keep(p)) continue;
      const std::vector<double>& v = run.layers.at(q.name);
      if (q.name == std::string("count") || q.name == std::string("contacts")) {
        std::vector<std::int64_t> iv;
        for (double x : v) iv.push_back(static_cast<std::int64_t>(x));
        write_array(f, p, H5T_STD_I64LE, H5T_NATIVE_INT64, iv.data(), {S, K});
      } else {
        write_doubles(f, p, v, C == 1 ? std::vector<hsize_t>{S, K} : std::vector<hsize_t>{S, K, C});
      }
    }
  }
  if (keep(bulk)) {
    Id g{group(f, bulk), H5Gclose};
    for (const auto& q : observables::quantities) {
      const auto C = static_cast<hsize_t>(q.components);
      d(bulk + "/" + q.name, run.bulk.at(q.name), C == 1 ? std::vector<hsize_t>{S} : std::vector<hsize_t>{S, C});
    }
  }
}

}  // namespace tremor::testing
