#pragma once
// A group of appendable datasets ("columns") filled from one record struct per row, e.g.
// /thermo from ThermoRecord. Rows are buffered and written every `rows_per_write` rows or on
// write_buffered(). Each column carries the attributes `unit` (fixed-length ASCII, as the
// H5MD units module has it: units.hpp) and `description`, and a vector or tensor column
// its `components`.
#include <hdf5.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"

namespace tremor::h5 {

template <class Record>
class RecordTable {
 public:
  // Creates group `path` (absolute, e.g. "/thermo") in `file`; `file_name` is only used
  // in error messages ("/thermo/time in out/run.h5").
  RecordTable(hid_t file, std::string path, hsize_t rows_per_write, std::string file_name)
      : path_(std::move(path)), file_name_(std::move(file_name)), rows_per_write_(rows_per_write) {
    group_ = h5_take<H5Group>(H5Gcreate2(file, path_.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2",
                              where(path_));
  }

  hid_t group() const { return group_.get(); }

  // Adds column `name` of element type T; `get(record)` returns the T value (scalar rows)
  // or a pointer to the row's values (row_shape given, e.g. {3}). components > 0: the last
  // axis holds that many components of a vector or tensor (component_labels).
  template <class T, class Get>
  void add_column(const std::string& name, std::vector<hsize_t> row_shape, const std::string& unit,
                  const std::string& description, Get get, std::size_t components = 0) {
    const std::string object = where(path_ + "/" + name);
    auto dataset =
        std::make_unique<AppendableDataset<T>>(group_.get(), name, std::move(row_shape), rows_per_write_, object);
    write_unit_attribute(dataset->id(), unit, object);
    write_string_attribute(dataset->id(), "description", description, object);
    if (components > 0) write_components_attribute(dataset->id(), components, object);
    AppendableDataset<T>* target = dataset.get();
    columns_.push_back({std::move(dataset), [target, get](const Record& record) { target->push(get(record)); }});
  }

  // Buffers one row in every column; writes them all when rows_per_write rows are buffered.
  void append(const Record& record) {
    for (auto& column : columns_) column.push(record);
    ++rows_;
    if (auto_write_ && !columns_.empty() && columns_.front().data->buffered_rows() >= rows_per_write_) write_buffered();
  }

  // Every column or none: the room for all of them is reserved first (h5_space.hpp).
  void write_buffered() {
    prepay_space(group_.get(), pending_bytes());
    for (auto& column : columns_) column.data->write_buffered();
  }
  std::uint64_t pending_bytes() const {
    std::uint64_t bytes = 0;
    for (const auto& column : columns_) bytes += column.data->pending_bytes();
    return bytes;
  }
  std::size_t buffered_rows() const { return columns_.empty() ? 0 : columns_.front().data->buffered_rows(); }
  // false: append() never writes; the owner writes several tables together.
  void set_auto_write(bool on) { auto_write_ = on; }

  std::int64_t rows() const { return rows_; }  // written or buffered

  // Closes the datasets and the group (after write_buffered(); buffered rows are dropped).
  void close() {
    columns_.clear();
    h5_check(group_.close(), "H5Gclose", where(path_));
  }

 private:
  struct Column {
    std::unique_ptr<AppendableColumn> data;
    std::function<void(const Record&)> push;
  };
  std::string where(const std::string& object) const { return object + " in " + file_name_; }

  H5Group group_;
  std::string path_;
  std::string file_name_;
  hsize_t rows_per_write_;
  std::vector<Column> columns_;
  std::int64_t rows_ = 0;
  bool auto_write_ = true;
};

}  // namespace tremor::h5
