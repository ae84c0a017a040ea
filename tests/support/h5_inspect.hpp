#pragma once
// Looking inside HDF5 files written by the production writers (test_run_file.cpp,
// test_particle_snapshots.cpp): shapes, chunking, file types and whole datasets.
#include <hdf5.h>

#include <cstddef>
#include <stdexcept>
#include <vector>

#include "src/h5/handle.hpp"

namespace tremor::testing {

inline std::vector<hsize_t> dims_of(hid_t dataset, std::vector<hsize_t>* max_dims = nullptr) {
  using namespace h5;
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", "dataset");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw std::runtime_error("H5Sget_simple_extent_ndims");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank)), max(dims.size());
  h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), max.data()), "H5Sget_simple_extent_dims", "dataset");
  if (max_dims != nullptr) *max_dims = max;
  return dims;
}

// Chunk dimensions, or empty for a dataset that is not chunked.
inline std::vector<hsize_t> chunk_of(hid_t dataset) {
  using namespace h5;
  const auto plist = h5_take<H5PropertyList>(H5Dget_create_plist(dataset), "H5Dget_create_plist", "dataset");
  if (H5Pget_layout(plist.get()) != H5D_CHUNKED) return {};
  std::vector<hsize_t> chunk(8);
  const int rank = H5Pget_chunk(plist.get(), 8, chunk.data());
  if (rank < 0) throw std::runtime_error("H5Pget_chunk");
  chunk.resize(static_cast<std::size_t>(rank));
  return chunk;
}

inline bool has_file_type(hid_t dataset, hid_t expected) {
  using namespace h5;
  const auto type = h5_take<H5Datatype>(H5Dget_type(dataset), "H5Dget_type", "dataset");
  return H5Tequal(type.get(), expected) > 0;
}

template <class T>
std::vector<T> read_all(hid_t dataset, hid_t memory_type) {
  std::size_t n = 1;
  for (hsize_t d : dims_of(dataset)) n *= static_cast<std::size_t>(d);
  std::vector<T> values(n);
  if (n > 0)
    h5::h5_check(H5Dread(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dread", "dataset");
  return values;
}

}  // namespace tremor::testing
