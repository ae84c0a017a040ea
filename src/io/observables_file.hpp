#pragma once
// /observables in run.h5: the layer measurements of the shear phase, one sample every
// sample.every steps. Layout (names, shapes, units) in src/observables/layout.hpp and
// docs/output.md:
//   /observables           attributes every, layer_thickness, z0, k_min, layers, area
//   /observables/time, step, strain                         [S]
//   /observables/walls/z_top, z_bottom [S], force_top, force_bottom [S][3]
//   /observables/layers/z [K], layers/<quantity> [S][K](c), bulk/<quantity> [S](c)
// Usually created through RunFile::create_observables(), which owns the writer, writes its
// buffered samples on RunFile::flush() and closes it before the file.
#include <cstdint>
#include <memory>
#include <string>

#include "kernels/sample/sample_data.hpp"
#include "src/observables/records.hpp"

namespace tremor {

// The header attributes of /observables.
struct ObservablesHeader {
  std::int64_t every = 1;  // steps between samples (sample.every)
  LayerGeometry geometry;  // layer_geometry(): z0, h, k_min, layers K, area
};

class ObservablesWriter {
 public:
  // Creates /observables and every dataset (with 0 rows) in the open HDF5 file `file_id`
  // (an hid_t); `file_name` names the file in error messages. Throws std::runtime_error
  // naming the object on an HDF5 failure, std::invalid_argument for a header with no layers.
  ObservablesWriter(std::int64_t file_id, const std::string& file_name, const ObservablesHeader& header);
  // Reopens the /observables of an existing file (a resumed run): checks that its attributes
  // are those of `header` and shortens every per-sample dataset to `keep_samples` samples.
  // Throws std::runtime_error naming the object if something is missing or differs.
  ObservablesWriter(std::int64_t file_id, const std::string& file_name, const ObservablesHeader& header,
                    std::int64_t keep_samples);
  ~ObservablesWriter();
  ObservablesWriter(const ObservablesWriter&) = delete;
  ObservablesWriter& operator=(const ObservablesWriter&) = delete;

  // Buffers one sample; full blocks of rows are written as they fill. Throws
  // std::invalid_argument if the profile does not have the header's layers (or a quantity
  // has the wrong size), std::logic_error after close().
  void append(const SampleRecord& record);
  // Writes the buffered samples to the datasets (RunFile::flush() then flushes the file).
  void flush();
  // flush(), then closes the datasets and groups; later calls do nothing.
  void close();

  std::int64_t samples() const;  // appended so far (written or buffered)
  const ObservablesHeader& header() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tremor
