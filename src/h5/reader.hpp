#pragma once
// A checked reader of existing HDF5 files (for `tremor analyze` and `tremor collapse`):
// presence, numeric type and shape of datasets, numeric and string attributes. Every
// failure is a std::runtime_error naming the object and the file.
#include <hdf5.h>

#include <cmath>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/h5/handle.hpp"
#include "src/h5/read.hpp"
#include "src/h5/scalar.hpp"

namespace tremor::h5 {

struct H5Reader {
  std::string file_name;
  H5File file;

  std::string where(const std::string& object) const { return object + " in " + file_name; }
  [[noreturn]] void fail(const std::string& message) const { throw std::runtime_error(file_name + ": " + message); }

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
      h5_check(H5Dread(dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.values.data()), "H5Dread",
               where(path));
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

  // A NaN or Inf in a series that indexes or weights every sample (time, strain, walls)
  // would silently drop samples or spoil every average: refused, naming the element.
  const std::vector<double>& require_finite(const std::string& path, const std::vector<double>& values) const {
    for (std::size_t k = 0; k < values.size(); ++k)
      if (!std::isfinite(values[k]))
        fail(fmt::format("dataset {} has the non-finite value {} at element {}", path, values[k], k));
    return values;
  }

  std::string read_string_dataset(const std::string& path) const {
    const H5Dataset dataset = open_dataset(path);
    const auto type = h5_take<H5Datatype>(H5Dget_type(dataset.get()), "H5Dget_type", where(path));
    if (H5Tget_class(type.get()) != H5T_STRING) fail(fmt::format("dataset {} is not a string", path));
    const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", where(path));
    if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(fmt::format("dataset {} is not a scalar string", path));
    return read_string(type.get(), where(path), "H5Dread", [&](hid_t memory, void* buffer) {
      return H5Dread(dataset.get(), memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
    });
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
  std::optional<std::string> root_string_attribute(const char* name) const { return string_attribute("/", name); }

  // A scalar string attribute of the object at `path`, or nullopt if absent.
  std::optional<std::string> string_attribute(const std::string& path, const char* name) const {
    const std::string what = fmt::format("attribute '{}' of {}", name, path);
    const htri_t found = H5Aexists_by_name(file.get(), path.c_str(), name, H5P_DEFAULT);
    h5_check(found, "H5Aexists_by_name", where(what));
    if (found == 0) return std::nullopt;
    const auto attr = h5_take<H5Attribute>(H5Aopen_by_name(file.get(), path.c_str(), name, H5P_DEFAULT, H5P_DEFAULT),
                                           "H5Aopen_by_name", where(what));
    const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", where(what));
    if (H5Tget_class(type.get()) != H5T_STRING) fail(what + " is not a string");
    return read_string(type.get(), where(what), "H5Aread",
                       [&](hid_t memory, void* buffer) { return H5Aread(attr.get(), memory, buffer); });
  }

 private:
  // A scalar string of file type `type` (variable or fixed length) through `read(memory
  // type, buffer)`: the one place that knows both layouts, for datasets and attributes.
  template <class Read>
  static std::string read_string(hid_t type, const std::string& object, const char* call, Read read) {
    const htri_t variable = H5Tis_variable_str(type);
    h5_check(variable, "H5Tis_variable_str", object);
    if (variable > 0) {
      const H5Datatype memory = utf8_string_type(object);
      char* text = nullptr;
      h5_check(read(memory.get(), static_cast<void*>(&text)), call, object);
      std::string value = text != nullptr ? text : "";
      H5free_memory(text);
      return value;
    }
    const std::size_t size = H5Tget_size(type);
    auto memory = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", object);
    h5_check(H5Tset_size(memory.get(), size + 1), "H5Tset_size", object);
    h5_check(H5Tset_cset(memory.get(), H5Tget_cset(type)), "H5Tset_cset", object);  // HDF5 converts no cset
    std::vector<char> buffer(size + 1, '\0');
    h5_check(read(memory.get(), static_cast<void*>(buffer.data())), call, object);
    return std::string(buffer.data());
  }
};

// Opens `path` read-only into `reader` (setting its file): refuses a missing or
// non-regular file, a file that is not HDF5, and a damaged or truncated one.
inline void open_hdf5_file(H5Reader& reader, const std::string& path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw std::runtime_error(fmt::format("{}: no such file", path));
  if (!std::filesystem::is_regular_file(status)) throw std::runtime_error(fmt::format("{}: not a regular file", path));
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
    throw std::runtime_error(
        fmt::format("{}: cannot be opened (damaged or truncated HDF5 file, or still open for writing?){}", path,
                    detail.empty() ? std::string() : ": " + detail));
  }
  reader.file = H5File(id);
}

}  // namespace tremor::h5
