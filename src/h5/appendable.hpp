#pragma once
// Appendable HDF5 dataset: shape [n, row_shape...] with n growing without limit, chunked by
// rows, each chunk Fletcher32-checksummed. Rows are buffered in memory and written (H5Dset_extent + hyperslab write) by
// write_buffered(). AppendableColumn is the type-erased interface used to flush many.
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/h5/space.hpp"

namespace tremor::h5 {

// Memory (native) and file (little-endian, fixed-size) HDF5 types of an element type.
template <class T>
struct H5Types;
template <>
struct H5Types<std::int32_t> {
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static hid_t file() { return H5T_STD_I32LE; }
};
template <>
struct H5Types<std::int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};
template <>
struct H5Types<float> {
  static hid_t memory() { return H5T_NATIVE_FLOAT; }
  static hid_t file() { return H5T_IEEE_F32LE; }
};
template <>
struct H5Types<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};

class AppendableColumn {
 public:
  virtual ~AppendableColumn() = default;
  virtual hid_t id() const = 0;
  virtual std::size_t buffered_rows() const = 0;
  virtual std::int64_t written_rows() const = 0;
  // Extends the dataset by the buffered rows and writes them; the buffer is then empty.
  virtual void write_buffered() = 0;
  // The bytes on disk write_buffered() may allocate (h5_space.hpp).
  virtual std::uint64_t pending_bytes() const = 0;
};

template <class T>
class AppendableDataset final : public AppendableColumn {
 public:
  // Creates dataset `name` in `parent` with zero rows. `row_shape` is empty for scalar rows
  // (a 1-D dataset) or e.g. {3} for [n][3]. `object` is its full path, for error messages.
  AppendableDataset(hid_t parent, const std::string& name, std::vector<hsize_t> row_shape, hsize_t chunk_rows,
                    std::string object)
      : row_shape_(std::move(row_shape)), object_(std::move(object)) {
    if (chunk_rows == 0) throw std::invalid_argument("chunk_rows = 0 for " + object_);
    std::vector<hsize_t> dims{0}, max_dims{H5S_UNLIMITED}, chunk{chunk_rows};
    for (hsize_t extent : row_shape_) {
      if (extent == 0) throw std::invalid_argument("zero row extent for " + object_);
      dims.push_back(extent);
      max_dims.push_back(extent);
      chunk.push_back(extent);
      row_size_ *= static_cast<std::size_t>(extent);
    }
    const int rank = static_cast<int>(dims.size());
    const auto space =
        h5_take<H5Dataspace>(H5Screate_simple(rank, dims.data(), max_dims.data()), "H5Screate_simple", object_);
    const auto create = h5_take<H5PropertyList>(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", object_);
    h5_check(H5Pset_chunk(create.get(), rank, chunk.data()), "H5Pset_chunk", object_);
    // Every chunk carries a checksum: a damaged row is refused when read, not used.
    h5_check(H5Pset_fletcher32(create.get()), "H5Pset_fletcher32", object_);
    dataset_ = h5_take<H5Dataset>(
        H5Dcreate2(parent, name.c_str(), H5Types<T>::file(), space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT),
        "H5Dcreate2", object_);
    buffer_.reserve(static_cast<std::size_t>(chunk_rows) * row_size_);
    chunk_rows_ = chunk_rows;
  }

  hid_t id() const override { return dataset_.get(); }
  const std::string& object() const { return object_; }
  std::size_t row_size() const { return row_size_; }

  void push(T value) {
    if (row_size_ != 1) throw std::logic_error("scalar pushed to non-scalar rows of " + object_);
    buffer_.push_back(value);
  }
  void push(const T* row) { buffer_.insert(buffer_.end(), row, row + row_size_); }

  std::size_t buffered_rows() const override { return buffer_.size() / row_size_; }
  std::int64_t written_rows() const override { return static_cast<std::int64_t>(written_); }
  std::uint64_t pending_bytes() const override {
    return bytes_for_rows(written_, buffered_rows(), chunk_rows_, row_size_ * sizeof(T));
  }

  void write_buffered() override {
    const auto rows = static_cast<hsize_t>(buffered_rows());
    if (rows == 0) return;
    std::vector<hsize_t> start{written_}, count{rows}, extent{written_ + rows};
    for (hsize_t e : row_shape_) {
      start.push_back(0);
      count.push_back(e);
      extent.push_back(e);
    }
    const int rank = static_cast<int>(count.size());
    reserve_rows(dataset_.get(), written_, rows, chunk_rows_, row_size_ * sizeof(T));  // before HDF5 sees the rows
    h5_check(H5Dset_extent(dataset_.get(), extent.data()), "H5Dset_extent", object_);
    const auto file_space = h5_take<H5Dataspace>(H5Dget_space(dataset_.get()), "H5Dget_space", object_);
    h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
             "H5Sselect_hyperslab", object_);
    const auto memory_space =
        h5_take<H5Dataspace>(H5Screate_simple(rank, count.data(), nullptr), "H5Screate_simple", object_);
    h5_check(H5Dwrite(dataset_.get(), H5Types<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT,
                      buffer_.data()),
             "H5Dwrite", object_);
    written_ += rows;
    buffer_.clear();
  }

 private:
  H5Dataset dataset_;
  std::vector<hsize_t> row_shape_;
  std::string object_;
  std::size_t row_size_ = 1;
  hsize_t written_ = 0;
  hsize_t chunk_rows_ = 1;
  std::vector<T> buffer_;
};

}  // namespace tremor::h5
