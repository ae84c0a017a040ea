#pragma once
// Checks before reading a whole dataset into memory. A damaged or hand-made file can claim
// an extent its storage does not hold (e.g. [10^12] rows never written, which HDF5 would
// read back as fill values): the reader would allocate and fill that much memory, or with
// dimensions whose product overflows, allocate too little. Unfiltered datasets (Tremor
// writes no filters) must have at least as many bytes of storage as their elements need;
// filtered (compressed) ones are allowed up to kMaxFilteredElements elements.
#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "src/h5/handle.hpp"

namespace tremor::h5 {

inline constexpr std::uint64_t kMaxFilteredElements = std::uint64_t{1} << 32;

// The number of elements of `dataset` (every dimension multiplied, without overflow),
// refused if its storage cannot hold them. `object` names it in messages.
inline std::uint64_t checked_element_count(hid_t dataset, const std::string& object) {
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", object);
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (points < 0) throw_hdf5_error("H5Sget_simple_extent_npoints", object);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw_hdf5_error("H5Sget_simple_extent_ndims", object);
  hsize_t dims[H5S_MAX_RANK] = {};
  if (rank > 0) h5_check(H5Sget_simple_extent_dims(space.get(), dims, nullptr), "H5Sget_simple_extent_dims", object);
  std::uint64_t elements = 1;
  for (int k = 0; k < rank; ++k) {
    if (dims[k] != 0 && elements > UINT64_MAX / dims[k])
      throw std::runtime_error(fmt::format("{} has more elements than can be counted (damaged file?)", object));
    elements *= dims[k];
  }
  if (elements == 0) return 0;
  const auto type = h5_take<H5Datatype>(H5Dget_type(dataset), "H5Dget_type", object);
  const std::size_t element_size = H5Tget_size(type.get());
  const auto create = h5_take<H5PropertyList>(H5Dget_create_plist(dataset), "H5Dget_create_plist", object);
  const int filters = H5Pget_nfilters(create.get());
  if (filters < 0) throw_hdf5_error("H5Pget_nfilters", object);
  // A checksum (Fletcher32) does not shrink the data: such a dataset is checked as an
  // unfiltered one. Only compression makes the storage smaller than the elements.
  bool compressed = false;
  for (int k = 0; k < filters; ++k) {
    unsigned flags = 0;
    std::size_t values = 0;
    compressed |= H5Pget_filter2(create.get(), static_cast<unsigned>(k), &flags, &values, nullptr, 0, nullptr,
                                 nullptr) != H5Z_FILTER_FLETCHER32;
  }
  if (compressed) {
    if (elements > kMaxFilteredElements)
      throw std::runtime_error(fmt::format("{} has {} elements, more than the {} read from a compressed dataset",
                                           object, elements, kMaxFilteredElements));
    return elements;
  }
  const hsize_t storage = H5Dget_storage_size(dataset);
  const double needed = static_cast<double>(elements) * static_cast<double>(element_size);
  if (static_cast<double>(storage) < needed)
    throw std::runtime_error(
        fmt::format("{} has {} elements ({} bytes) but only {} bytes of data in the file "
                    "(damaged or incomplete file)",
                    object, elements, needed, storage));
  return elements;
}

}  // namespace tremor::h5
