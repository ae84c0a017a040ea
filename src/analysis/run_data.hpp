#pragma once
// Reads a run.h5 (docs/output.md; /observables as in src/observables/layout.hpp) into
// plain structs for `tremor analyze`. Every dataset is checked for presence, numeric type
// and shape; errors are std::runtime_error naming the dataset and the file.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "src/config/config.hpp"

namespace tremor::analysis {

// A time series of per-layer (or bulk, layers = 1) values with `components` components:
// [samples][layers][components], row-major.
struct Series {
  std::size_t samples = 0;
  std::size_t layers = 1;
  std::size_t components = 1;
  std::vector<double> data;

  double operator()(std::size_t s, std::size_t k, std::size_t c = 0) const {
    return data[(s * layers + k) * components + c];
  }
};

// /observables: samples of the shear phase, S samples and K layers.
struct ObservablesData {
  std::string group = "/samples";  // where they are: /samples, or /observables in a run file of format 1
  // Group attributes; `has_*` is false where the attribute is absent (the reader then uses
  // the fallbacks documented in docs/analysis.md).
  double every = 0;             // sample interval [steps]
  double layer_thickness = 0;   // h [d]
  double z0 = 0;                // layer origin: mean bottom-wall surface [d]
  double k_min = 0;             // index of the first layer relative to z0
  double area = 0;              // L^2 [d^2]
  double bulk_stress_span = 0;  // 1: bulk stresses over L^2 (z_top - z_bottom); 0: over the gap volume
  bool has_every = false, has_layer_thickness = false, has_z0 = false, has_k_min = false, has_area = false,
       has_bulk_stress_span = false;

  std::vector<double> time, step, strain;       // [S]
  std::vector<double> z_top, z_bottom;          // [S], wall grain centres [d]
  std::vector<double> force_top, force_bottom;  // [S][3], row-major
  std::vector<double> z;                        // [K] layer centres relative to z0

  std::map<std::string, Series> layers;  // every quantity of observables::quantities
  std::map<std::string, Series> bulk;    // stress_kinetic, stress_contact (+ any others present)

  std::size_t samples() const { return time.size(); }
  std::size_t layer_count() const { return z.size(); }
  const Series& layer(const std::string& name) const;
  const Series& bulk_series(const std::string& name) const;
};

// /thermo rows of the shear phase (phase == 1).
struct ThermoShear {
  std::vector<double> time, strain, mu_wall, z_top;
  std::vector<double> force_top;  // [n][3]
  std::size_t total_rows = 0;     // all rows, preparation included
  std::size_t rows() const { return time.size(); }
};

struct RunData {
  std::string path;             // the run.h5 read
  std::string parameters_toml;  // /parameters/toml
  Config config;                // parse_config(parameters_toml)
  std::int64_t format_version = 0;
  std::string tremor_version;  // root attribute (empty if absent)
  ObservablesData observables;
  ThermoShear thermo;
};

// Reads and validates `path` (a run.h5). Refuses missing or damaged/truncated files, a
// `format` other than "tremor-run", missing groups/datasets, non-numeric datasets, and
// shapes that do not fit [S], [S][3], [K], [S][K](C), [S](C).
RunData read_run(const std::string& path);

}  // namespace tremor::analysis
