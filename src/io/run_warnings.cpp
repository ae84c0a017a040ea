// /warnings of run.h5; the layout is documented in docs/output.md.
#include "src/io/run_warnings.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"

namespace tremor::io {

namespace {

using namespace h5;

constexpr const char* kGroup = "/warnings";
constexpr hsize_t kChunkRows = 16;

H5Dataset create_series(hid_t group, const char* name, hid_t type, const std::string& object) {
  const hsize_t dims = 0, max_dims = H5S_UNLIMITED, chunk = kChunkRows;
  const auto space = h5_take<H5Dataspace>(H5Screate_simple(1, &dims, &max_dims), "H5Screate_simple", object);
  const auto create = h5_take<H5PropertyList>(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", object);
  h5_check(H5Pset_chunk(create.get(), 1, &chunk), "H5Pset_chunk", object);
  return h5_take<H5Dataset>(H5Dcreate2(group, name, type, space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT),
                            "H5Dcreate2", object);
}

hsize_t rows_of(hid_t dataset, const std::string& object) {
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", object);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) throw std::runtime_error(object + " is not one-dimensional");
  hsize_t rows = 0;
  h5_check(H5Sget_simple_extent_dims(space.get(), &rows, nullptr), "H5Sget_simple_extent_dims", object);
  return rows;
}

// Extends `dataset` by one row and writes `value` (of memory type `type`) there.
void append_row(hid_t dataset, hsize_t row, hid_t type, const void* value, const std::string& object) {
  const hsize_t extent = row + 1, count = 1;
  h5_check(H5Dset_extent(dataset, &extent), "H5Dset_extent", object);
  const auto file_space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", object);
  h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &row, nullptr, &count, nullptr), "H5Sselect_hyperslab",
           object);
  const auto memory = h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", object);
  h5_check(H5Dwrite(dataset, type, memory.get(), file_space.get(), H5P_DEFAULT, value), "H5Dwrite", object);
}

}  // namespace

struct WarningsTable::Impl {
  std::string file_name;
  H5Group group;
  H5Dataset step, message;
  hsize_t rows = 0;
  std::string where(const std::string& object) const { return object + " in " + file_name; }
};

WarningsTable::WarningsTable(std::int64_t file_id, const std::string& file_name, bool reopen)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.file_name = file_name;
  const auto file = static_cast<hid_t>(file_id);
  const std::string step_name = m.where(std::string(kGroup) + "/step");
  const std::string message_name = m.where(std::string(kGroup) + "/message");
  const htri_t exists = H5Lexists(file, kGroup, H5P_DEFAULT);
  h5_check(exists, "H5Lexists", m.where(kGroup));
  if (reopen && exists > 0) {
    m.group = h5_take<H5Group>(H5Gopen2(file, kGroup, H5P_DEFAULT), "H5Gopen2", m.where(kGroup));
    m.step = h5_take<H5Dataset>(H5Dopen2(m.group.get(), "step", H5P_DEFAULT), "H5Dopen2", step_name);
    m.message = h5_take<H5Dataset>(H5Dopen2(m.group.get(), "message", H5P_DEFAULT), "H5Dopen2", message_name);
    // A run stopped between the two writes of a row left the message one row ahead: dropped.
    m.rows = std::min(rows_of(m.step.get(), step_name), rows_of(m.message.get(), message_name));
    h5_check(H5Dset_extent(m.step.get(), &m.rows), "H5Dset_extent", step_name);
    h5_check(H5Dset_extent(m.message.get(), &m.rows), "H5Dset_extent", message_name);
    return;
  }
  m.group =
      h5_take<H5Group>(H5Gcreate2(file, kGroup, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", m.where(kGroup));
  m.step = create_series(m.group.get(), "step", H5T_STD_I64LE, step_name);
  write_unit_attribute(m.step.get(), "1", step_name);
  write_string_attribute(m.step.get(), "description",
                         "the run's step when the warning was given (-1: before the first step)", step_name);
  const H5Datatype text = utf8_string_type(message_name);
  m.message = create_series(m.group.get(), "message", text.get(), message_name);
  write_string_attribute(m.message.get(), "description", "the warning, as printed after \"tremor: warning: \"",
                         message_name);
}

WarningsTable::~WarningsTable() = default;

void WarningsTable::append(std::int64_t step, const std::string& message) {
  Impl& m = *impl_;
  if (!m.step.valid()) throw std::logic_error("append to closed " + m.where(kGroup));
  check_no_nul(message, m.where(kGroup));
  prepay_space(m.step.get(), message.size() + 64);
  const H5Datatype text_type = utf8_string_type(m.where(kGroup));
  const char* text = message.c_str();
  append_row(m.message.get(), m.rows, text_type.get(), &text, m.where(std::string(kGroup) + "/message"));
  append_row(m.step.get(), m.rows, H5T_NATIVE_INT64, &step, m.where(std::string(kGroup) + "/step"));
  ++m.rows;
}

std::int64_t WarningsTable::rows() const { return static_cast<std::int64_t>(impl_->rows); }

void WarningsTable::close() {
  impl_->message.reset();
  impl_->step.reset();
  impl_->group.reset();
}

}  // namespace tremor::io
