#pragma once
// Scalar HDF5 objects: string and numeric (double, 64-bit integer) attributes, scalar string
// datasets. Strings are stored as variable-length UTF-8 (h5py reads the attributes as str);
// they must not contain NUL characters. Numbers are stored as little-endian 64-bit.
#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>

#include "src/h5/handle.hpp"
#include "src/h5/space.hpp"

namespace tremor::h5 {

// Variable-length UTF-8 string type.
inline H5Datatype utf8_string_type(const std::string& object) {
  auto type = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", object);
  h5_check(H5Tset_size(type.get(), H5T_VARIABLE), "H5Tset_size", object);
  h5_check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset", object);
  return type;
}

inline H5Dataspace scalar_space(const std::string& object) {
  return h5_take<H5Dataspace>(H5Screate(H5S_SCALAR), "H5Screate", object);
}

inline void check_no_nul(const std::string& value, const std::string& object) {
  if (value.find('\0') != std::string::npos)
    throw std::runtime_error("HDF5 string for " + object + " contains a NUL character");
}

// `object` names the attribute's owner in error messages (e.g. "/thermo/time").
inline void write_string_attribute(hid_t owner, const std::string& name, const std::string& value,
                                   const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  check_no_nul(value, what);
  const H5Datatype type = utf8_string_type(what);
  const H5Dataspace space = scalar_space(what);
  auto attr = h5_take<H5Attribute>(H5Acreate2(owner, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                   "H5Acreate2", what);
  const char* text = value.c_str();
  h5_check(H5Awrite(attr.get(), type.get(), &text), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

// ---- checksummed files (packing.h5, checkpoint.h5, final.h5) ----------------------------
// Written in HDF5's 1.10 file format, whose superblock, object headers and chunk indexes
// carry checksums (a damaged one is refused when read), with every dataset chunked and
// Fletcher32-checksummed, and strings of fixed length, which live in the checksummed object
// headers rather than in the global heap (which has no checksum, and whose damage libhdf5
// 1.10 does not always survive: docs/robustness.md).

// A file-access property list for the checksummed format.
inline H5PropertyList checksummed_file_access(const std::string& object) {
  auto fapl = h5_take<H5PropertyList>(H5Pcreate(H5P_FILE_ACCESS), "H5Pcreate", object);
  h5_check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V110, H5F_LIBVER_LATEST), "H5Pset_libver_bounds", object);
  return fapl;
}

// Fixed-length UTF-8 string type of `size` bytes (at least 1).
inline H5Datatype fixed_string_type(std::size_t size, const std::string& object) {
  auto type = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", object);
  h5_check(H5Tset_size(type.get(), size > 0 ? size : 1), "H5Tset_size", object);
  h5_check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "H5Tset_strpad", object);
  h5_check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset", object);
  return type;
}

inline void write_fixed_string_attribute(hid_t owner, const std::string& name, const std::string& value,
                                         const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  check_no_nul(value, what);
  const H5Datatype type = fixed_string_type(value.size(), what);
  const H5Dataspace space = scalar_space(what);
  auto attr = h5_take<H5Attribute>(H5Acreate2(owner, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                   "H5Acreate2", what);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  h5_check(H5Awrite(attr.get(), type.get(), padded.data()), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

// A scalar fixed-length string dataset; compact (inside its checksummed object header) when
// it fits there, else contiguous (then only the writer's own hash of it guards it).
inline void write_fixed_string_dataset(hid_t parent, const std::string& name, const std::string& value,
                                       const std::string& object) {
  check_no_nul(value, object);
  const H5Datatype type = fixed_string_type(value.size(), object);
  const H5Dataspace space = scalar_space(object);
  auto create = h5_take<H5PropertyList>(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", object);
  if (value.size() < 48 * 1024) h5_check(H5Pset_layout(create.get(), H5D_COMPACT), "H5Pset_layout", object);
  auto dataset = h5_take<H5Dataset>(
      H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT), "H5Dcreate2",
      object);
  if (SpaceGuard* guard = space_guard_of(dataset.get())) guard->reserve(value.size());
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  h5_check(H5Dwrite(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, padded.data()), "H5Dwrite", object);
  h5_check(dataset.close(), "H5Dclose", object);
}

// The file and memory types of the numbers stored: little-endian 64-bit in the file.
// Defined for double and std::int64_t only, so that other types do not compile.
template <class T>
struct H5Number;

template <>
struct H5Number<double> {
  static hid_t file_type() { return H5T_IEEE_F64LE; }
  static hid_t memory_type() { return H5T_NATIVE_DOUBLE; }
};

template <>
struct H5Number<std::int64_t> {
  static hid_t file_type() { return H5T_STD_I64LE; }
  static hid_t memory_type() { return H5T_NATIVE_INT64; }
};

// Scalar numeric attribute `name` of `owner`; `object` names the owner as above.
template <class T>
void write_number_attribute(hid_t owner, const std::string& name, T value, const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  const H5Dataspace space = scalar_space(what);
  auto attr = h5_take<H5Attribute>(
      H5Acreate2(owner, name.c_str(), H5Number<T>::file_type(), space.get(), H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2",
      what);
  h5_check(H5Awrite(attr.get(), H5Number<T>::memory_type(), &value), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

inline void write_double_attribute(hid_t owner, const std::string& name, double value, const std::string& object) {
  write_number_attribute<double>(owner, name, value, object);
}

inline void write_int_attribute(hid_t owner, const std::string& name, std::int64_t value, const std::string& object) {
  write_number_attribute<std::int64_t>(owner, name, value, object);
}

// Scalar string dataset `name` in group `parent`; `object` is its full path for messages.
inline void write_string_dataset(hid_t parent, const std::string& name, const std::string& value,
                                 const std::string& object) {
  check_no_nul(value, object);
  const H5Datatype type = utf8_string_type(object);
  const H5Dataspace space = scalar_space(object);
  auto dataset = h5_take<H5Dataset>(
      H5Dcreate2(parent, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Dcreate2",
      object);
  const char* text = value.c_str();
  if (SpaceGuard* guard = space_guard_of(dataset.get())) guard->reserve(value.size());
  h5_check(H5Dwrite(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text), "H5Dwrite", object);
  h5_check(dataset.close(), "H5Dclose", object);
}

}  // namespace tremor::h5
