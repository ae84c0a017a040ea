#pragma once
// Writes a new HDF5 file object by object, each named by its absolute path ("/fits/exponential"):
// groups, scalar attributes (double, 64-bit integer, UTF-8 string), numeric datasets with
// optional "unit" and "description" attributes, string datasets and hard links. For report
// files written in one go (analysis.h5, collapse.h5, blowup.h5); the appendable run files
// have their own helpers. Every error names "<object> in <file>".
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"

namespace tremor::h5 {

// Any object opened by path (group or dataset), closed with H5Oclose.
using H5Object = H5Handle<H5Oclose>;

// Owns the file: close() closes it checked at the end of a successful write; the destructor
// closes it unchecked (on the way out of an error, when the file is discarded anyway).
// Objects are created and closed again by each call, so that no handle outlives the file.
class H5Writer {
 public:
  // Creates (or truncates) the file `path`; messages name it `file_name` (default: `path`).
  explicit H5Writer(const std::string& path, std::string file_name = {})
      : H5Writer(h5_take<H5File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate", path),
                 file_name.empty() ? path : std::move(file_name)) {
    path_ = path;
  }
  // Takes over a file created by the caller.
  H5Writer(H5File file, std::string file_name)
      : file_(std::move(file)),
        file_name_(std::move(file_name)),
        space_(std::make_unique<SpaceGuard>(file_.get(), file_name_)) {}

  const std::string& file_name() const { return file_name_; }
  std::string where(const std::string& object) const { return object + " in " + file_name_; }

  void group(const std::string& path) const {
    h5_check(h5_take<H5Group>(H5Gcreate2(file_.get(), path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                              "H5Gcreate2", where(path))
                 .close(),
             "H5Gclose", where(path));
  }

  // Scalar attribute `name` of the group or dataset `owner` (the root is "/").
  void attribute(const std::string& owner, const std::string& name, double value) const {
    write_double_attribute(open(owner).get(), name, value, where(owner));
  }
  void attribute(const std::string& owner, const std::string& name, std::int64_t value) const {
    write_int_attribute(open(owner).get(), name, value, where(owner));
  }
  void attribute(const std::string& owner, const std::string& name, const std::string& value) const {
    write_string_attribute(open(owner).get(), name, value, where(owner));
  }

  // Dataset of doubles or 64-bit integers, row-major with shape `dims` (default: one
  // dimension of values.size()); the attributes "unit" and "description" where not empty.
  template <class T>
  void dataset(const std::string& path, const std::vector<T>& values, std::vector<hsize_t> dims = {},
               const std::string& unit = "", const std::string& description = "") const {
    if (dims.empty()) dims = {static_cast<hsize_t>(values.size())};
    hsize_t count = 1;
    for (const hsize_t d : dims) count *= d;
    if (count != values.size())
      throw std::runtime_error("HDF5 dataset " + where(path) + ": " + std::to_string(values.size()) +
                               " values for a shape of " + std::to_string(count) + " elements");
    write(path, H5Number<T>::file_type(), H5Number<T>::memory_type(), values.empty() ? nullptr : values.data(), dims,
          unit, description);
  }

  // One-dimensional dataset of variable-length UTF-8 strings.
  void string_dataset(const std::string& path, const std::vector<std::string>& values,
                      const std::string& description = "") const {
    std::vector<const char*> pointers;
    for (const std::string& s : values) {
      check_no_nul(s, where(path));
      pointers.push_back(s.c_str());
    }
    const H5Datatype type = utf8_string_type(where(path));
    write(path, type.get(), type.get(), pointers.empty() ? nullptr : pointers.data(),
          {static_cast<hsize_t>(values.size())}, "", description);
  }
  // Scalar UTF-8 string dataset.
  void string_dataset(const std::string& path, const std::string& value) const {
    write_string_dataset(file_.get(), path, value, where(path));
  }

  // A second name `link_path` for the existing object `target`.
  void link(const std::string& target, const std::string& link_path) const {
    h5_check(H5Lcreate_hard(file_.get(), target.c_str(), file_.get(), link_path.c_str(), H5P_DEFAULT, H5P_DEFAULT),
             "H5Lcreate_hard", where(link_path));
  }

  // Closes the file, checked: the last step of a successful write.
  void close() {
    space_.reset();
    h5_check(path_.empty() ? file_.close() : close_trimmed(file_, path_), "H5Fclose", file_name_);
  }

 private:
  H5Object open(const std::string& path) const {
    return h5_take<H5Object>(H5Oopen(file_.get(), path.c_str(), H5P_DEFAULT), "H5Oopen", where(path));
  }

  void write(const std::string& path, hid_t file_type, hid_t memory_type, const void* data,
             const std::vector<hsize_t>& dims, const std::string& unit, const std::string& description) const {
    const auto space = h5_take<H5Dataspace>(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                                            "H5Screate_simple", where(path));
    auto ds = h5_take<H5Dataset>(
        H5Dcreate2(file_.get(), path.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
        "H5Dcreate2", where(path));
    if (data != nullptr) {
      hsize_t count = 1;
      for (const hsize_t d : dims) count *= d;
      if (space_) space_->reserve(count * H5Tget_size(file_type));
      h5_check(H5Dwrite(ds.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "H5Dwrite", where(path));
    }
    if (!unit.empty()) write_string_attribute(ds.get(), "unit", unit, where(path));
    if (!description.empty()) write_string_attribute(ds.get(), "description", description, where(path));
    h5_check(ds.close(), "H5Dclose", where(path));
  }

  H5File file_;
  std::string file_name_;
  std::string path_;                   // where the file is, if this writer created it
  std::unique_ptr<SpaceGuard> space_;  // room on disk before each write (h5_space.hpp)
};

}  // namespace tremor::h5
