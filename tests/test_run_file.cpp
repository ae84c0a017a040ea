// RunFile (run.h5 writer): the file is read back with the HDF5 C API and every column,
// shape, type, attribute and the parameters text are checked exactly.
//
// "A reader after flush() sees every record" is tested on a byte copy of the file taken
// while the writer is still open: that is what another process reads from disk. (Opening
// the same file a second time in this process would share the writer's in-memory state and
// prove nothing, and another process cannot open it while the writer holds HDF5 1.10's file
// lock unless it sets HDF5_USE_FILE_LOCKING=FALSE; see docs/output.md.)
#include <gtest/gtest.h>
#include <hdf5.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/io/run_file.hpp"
#include "tests/support/h5_inspect.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using namespace tremor::h5;

namespace {

constexpr std::int64_t kRecords = 2500;  // crosses the 1024-row buffer twice

// Distinct, exactly representable values for every field of record i.
ThermoRecord make_record(std::int64_t i) {
  const auto x = static_cast<double>(i);
  ThermoRecord r;
  r.step = 1000 * i + 7;
  r.time = 0.25 * x + 0.125;
  r.strain = x / 1024.0;
  r.z_top = 20.0 + x / 8.0;
  r.z_bottom = -1.0 - x / 16.0;
  r.force_top[0] = x + 0.5;
  r.force_top[1] = -2.0 * x;
  r.force_top[2] = -1000.0 - x;
  r.force_bottom[0] = -x - 0.5;
  r.force_bottom[1] = 2.0 * x + 0.25;
  r.force_bottom[2] = 1000.0 + 3.0 * x;
  r.mu_wall = x / 4096.0;
  r.ke_translational = x * x;
  r.ke_rotational = x * x / 2.0;
  r.contacts = 3 * i + 1;
  r.max_overlap = x / 65536.0;
  r.rebuilds = i / 3;
  r.phase = i >= 1200 ? 1 : 0;
  return r;
}

RunFileInfo make_info() {
  RunFileInfo info;
  info.parameters_toml =
      "name = \"shear \\\"test\\\" – µ\"\nseed = 42\n\n[grains]\ncount = 1000\n"
      "diameter_min = 0.8\n# trailing comment\n";
  info.tremor_version = "0.1.0";
  info.kokkos_version = "3.4.1";
  info.backend = "OpenMP";
  info.threads = 2;
  return info;
}

using tremor::testing::TempDir;

// ---- reading helpers (plain HDF5 C API; failures throw, which fails the test) ----

H5File open_read_only(const std::string& path) {
  disable_hdf5_error_printing();
  return h5_take<H5File>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "H5Fopen", path);
}

H5Dataset open_dataset(hid_t file, const std::string& name) {
  return h5_take<H5Dataset>(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "H5Dopen2", name);
}

using tremor::testing::chunk_of;
using tremor::testing::dims_of;
using tremor::testing::has_file_type;
using tremor::testing::read_all;

H5Datatype vlen_string_type() {
  auto type = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", "string");
  h5_check(H5Tset_size(type.get(), H5T_VARIABLE), "H5Tset_size", "string");
  h5_check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset", "string");
  return type;
}

// Checks the stored type is a scalar variable-length UTF-8 string, then reads it.
std::string read_string_attribute(hid_t owner, const std::string& name) {
  const auto attr = h5_take<H5Attribute>(H5Aopen(owner, name.c_str(), H5P_DEFAULT), "H5Aopen", name);
  const auto stored = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  if (H5Tget_class(stored.get()) != H5T_STRING || H5Tis_variable_str(stored.get()) <= 0 ||
      H5Tget_cset(stored.get()) != H5T_CSET_UTF8)
    throw std::runtime_error("attribute " + name + " is not a variable-length UTF-8 string");
  const auto type = vlen_string_type();
  char* text = nullptr;
  h5_check(H5Aread(attr.get(), type.get(), &text), "H5Aread", name);
  std::string value = text != nullptr ? text : "";
  H5free_memory(text);
  return value;
}

// Checks the stored type is a scalar fixed-length ASCII string (an H5MD unit), then reads it.
std::string read_unit_attribute(hid_t owner) {
  const auto attr = h5_take<H5Attribute>(H5Aopen(owner, "unit", H5P_DEFAULT), "H5Aopen", "unit");
  const auto stored = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", "unit");
  if (H5Tget_class(stored.get()) != H5T_STRING || H5Tis_variable_str(stored.get()) != 0 ||
      H5Tget_cset(stored.get()) != H5T_CSET_ASCII)
    throw std::runtime_error("attribute unit is not a fixed-length ASCII string");
  std::string value(H5Tget_size(stored.get()), '\0');
  h5_check(H5Aread(attr.get(), stored.get(), value.data()), "H5Aread", "unit");
  return value.substr(0, value.find('\0'));
}

std::int64_t read_int_attribute(hid_t owner, const std::string& name) {
  const auto attr = h5_take<H5Attribute>(H5Aopen(owner, name.c_str(), H5P_DEFAULT), "H5Aopen", name);
  const auto stored = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  if (H5Tget_class(stored.get()) != H5T_INTEGER) throw std::runtime_error("attribute " + name + " is not an integer");
  std::int64_t value = 0;
  h5_check(H5Aread(attr.get(), H5T_NATIVE_INT64, &value), "H5Aread", name);
  return value;
}

std::string read_string_dataset(hid_t file, const std::string& name) {
  const auto dataset = open_dataset(file, name);
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", name);
  if (H5Sget_simple_extent_type(space.get()) != H5S_SCALAR) throw std::runtime_error(name + " is not scalar");
  const auto type = vlen_string_type();
  char* text = nullptr;
  h5_check(H5Dread(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text), "H5Dread", name);
  std::string value = text != nullptr ? text : "";
  H5free_memory(text);
  return value;
}

std::set<std::string> member_names(hid_t file, const std::string& group_name) {
  const auto group = h5_take<H5Group>(H5Gopen2(file, group_name.c_str(), H5P_DEFAULT), "H5Gopen2", group_name);
  H5G_info_t info;
  h5_check(H5Gget_info(group.get(), &info), "H5Gget_info", group_name);
  std::set<std::string> names;
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    char name[256] = {};
    if (H5Lget_name_by_idx(group.get(), ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT) < 0)
      throw std::runtime_error("H5Lget_name_by_idx");
    names.insert(name);
  }
  return names;
}

// Expected element type, row width and unit of every /thermo column.
struct ColumnSpec {
  hid_t file_type;
  hsize_t width;  // 0: 1-D dataset
  const char* unit;
};

const std::map<std::string, ColumnSpec>& thermo_columns() {
  const hid_t i64 = H5T_STD_I64LE, i32 = H5T_STD_I32LE, f64 = H5T_IEEE_F64LE;
  static const std::map<std::string, ColumnSpec> columns = {
      {"step", {i64, 0, "1"}},
      {"time", {f64, 0, "tau"}},
      {"strain", {f64, 0, "1"}},
      {"z_top", {f64, 0, "d"}},
      {"z_bottom", {f64, 0, "d"}},
      {"force_top", {f64, 3, "kn d"}},
      {"force_bottom", {f64, 3, "kn d"}},
      {"mu_wall", {f64, 0, "1"}},
      {"ke_translational", {f64, 0, "kn d+2"}},
      {"ke_rotational", {f64, 0, "kn d+2"}},
      {"contacts", {i64, 0, "1"}},
      {"max_overlap", {f64, 0, "1"}},
      {"rebuilds", {i64, 0, "1"}},
      {"phase", {i32, 0, "1"}},
  };
  return columns;
}

// Checks that /thermo holds exactly records 0..n-1 of make_record, with the
// expected shapes, types, chunking and attributes.
void expect_thermo(hid_t file, std::int64_t n) {
  std::set<std::string> expected_names;
  for (const auto& [name, spec] : thermo_columns()) expected_names.insert(name);
  EXPECT_EQ(member_names(file, "/thermo"), expected_names);

  const auto rows = static_cast<hsize_t>(n);
  for (const auto& [name, spec] : thermo_columns()) {
    SCOPED_TRACE("/thermo/" + name);
    const auto dataset = open_dataset(file, "/thermo/" + name);
    std::vector<hsize_t> max_dims;
    const auto dims = dims_of(dataset.get(), &max_dims);
    if (spec.width == 0) {
      EXPECT_EQ(dims, (std::vector<hsize_t>{rows}));
      EXPECT_EQ(max_dims, (std::vector<hsize_t>{H5S_UNLIMITED}));
      EXPECT_EQ(chunk_of(dataset.get()), (std::vector<hsize_t>{1024}));
    } else {
      EXPECT_EQ(dims, (std::vector<hsize_t>{rows, spec.width}));
      EXPECT_EQ(max_dims, (std::vector<hsize_t>{H5S_UNLIMITED, spec.width}));
      EXPECT_EQ(chunk_of(dataset.get()), (std::vector<hsize_t>{1024, spec.width}));
    }
    EXPECT_TRUE(has_file_type(dataset.get(), spec.file_type));
    EXPECT_EQ(read_unit_attribute(dataset.get()), spec.unit);
    EXPECT_FALSE(read_string_attribute(dataset.get(), "description").empty());
  }

  auto i64 = [&](const char* name) { return read_all<std::int64_t>(open_dataset(file, name).get(), H5T_NATIVE_INT64); };
  auto f64 = [&](const char* name) { return read_all<double>(open_dataset(file, name).get(), H5T_NATIVE_DOUBLE); };
  const auto step = i64("/thermo/step"), contacts = i64("/thermo/contacts"), rebuilds = i64("/thermo/rebuilds");
  const auto phase = read_all<std::int32_t>(open_dataset(file, "/thermo/phase").get(), H5T_NATIVE_INT32);
  const auto time = f64("/thermo/time"), strain = f64("/thermo/strain"), z_top = f64("/thermo/z_top"),
             z_bottom = f64("/thermo/z_bottom"), force_top = f64("/thermo/force_top"),
             force_bottom = f64("/thermo/force_bottom"), mu_wall = f64("/thermo/mu_wall"),
             ke_t = f64("/thermo/ke_translational"), ke_r = f64("/thermo/ke_rotational"),
             max_overlap = f64("/thermo/max_overlap");
  ASSERT_EQ(step.size(), rows);
  ASSERT_EQ(force_top.size(), 3 * rows);
  ASSERT_EQ(force_bottom.size(), 3 * rows);

  std::int64_t mismatches = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    const ThermoRecord r = make_record(i);
    const auto k = static_cast<std::size_t>(i);
    const bool ok = step[k] == r.step && time[k] == r.time && strain[k] == r.strain && z_top[k] == r.z_top &&
                    z_bottom[k] == r.z_bottom && force_top[3 * k] == r.force_top[0] &&
                    force_top[3 * k + 1] == r.force_top[1] && force_top[3 * k + 2] == r.force_top[2] &&
                    force_bottom[3 * k] == r.force_bottom[0] && force_bottom[3 * k + 1] == r.force_bottom[1] &&
                    force_bottom[3 * k + 2] == r.force_bottom[2] && mu_wall[k] == r.mu_wall &&
                    ke_t[k] == r.ke_translational && ke_r[k] == r.ke_rotational && contacts[k] == r.contacts &&
                    max_overlap[k] == r.max_overlap && rebuilds[k] == r.rebuilds && phase[k] == r.phase;
    if (!ok && mismatches++ < 5) ADD_FAILURE() << "thermo row " << i << " differs";
  }
  EXPECT_EQ(mismatches, 0);
}

}  // namespace

TEST(RunFile, WritesEveryThermoColumnAcrossBufferBoundaries) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  {
    RunFile run(path, make_info());
    EXPECT_EQ(run.path(), path);
    for (std::int64_t i = 0; i < kRecords; ++i) {
      run.append_thermo(make_record(i));
      EXPECT_EQ(run.thermo_count(), i + 1);
    }
    run.flush();
    EXPECT_EQ(run.thermo_count(), kRecords);
  }
  const auto file = open_read_only(path);
  expect_thermo(file.get(), kRecords);
}

TEST(RunFile, DestructorWritesBufferedRecords) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  {
    RunFile run(path, make_info());
    for (std::int64_t i = 0; i < 1500; ++i) run.append_thermo(make_record(i));
  }  // no flush(): 476 records still buffered here
  const auto file = open_read_only(path);
  expect_thermo(file.get(), 1500);
}

TEST(RunFile, RootAttributesAndParametersText) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  const RunFileInfo info = make_info();
  { RunFile run(path, info); }
  const auto file = open_read_only(path);
  const hid_t root = file.get();
  EXPECT_EQ(read_string_attribute(root, "format"), "tremor-run");
  EXPECT_EQ(read_int_attribute(root, "format_version"), 2);
  EXPECT_EQ(read_string_attribute(root, "tremor_version"), "0.1.0");
  EXPECT_EQ(read_string_attribute(root, "kokkos_version"), "3.4.1");
  EXPECT_EQ(read_string_attribute(root, "backend"), "OpenMP");
  EXPECT_EQ(read_int_attribute(root, "threads"), 2);
  EXPECT_EQ(read_string_dataset(root, "/parameters/toml"), info.parameters_toml);
  EXPECT_EQ(member_names(root, "/"), (std::set<std::string>{"h5md", "parameters", "thermo", "warnings"}));
  EXPECT_EQ(member_names(root, "/parameters"), (std::set<std::string>{"toml"}));
  expect_thermo(root, 0);  // columns exist, empty
}

TEST(RunFile, EmptyStringsAreStored) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  { RunFile run(path, RunFileInfo{}); }
  const auto file = open_read_only(path);
  EXPECT_EQ(read_string_dataset(file.get(), "/parameters/toml"), "");
  EXPECT_EQ(read_string_attribute(file.get(), "backend"), "");
  EXPECT_EQ(read_int_attribute(file.get(), "threads"), 1);
}

// After flush() the file on disk holds every record, while the writer stays open; flushing
// again with nothing new and appending after a flush leave no gaps.
TEST(RunFile, ReaderAfterFlushSeesEveryRecord) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  const std::string snapshot = dir.file("snapshot.h5");
  RunFile run(path, make_info());
  for (std::int64_t i = 0; i < 1100; ++i) run.append_thermo(make_record(i));
  run.flush();
  run.flush();
  for (std::int64_t i = 1100; i < kRecords; ++i) run.append_thermo(make_record(i));
  run.flush();

  fs::copy_file(path, snapshot);  // what a reader in another process sees on disk now
  {
    const auto file = open_read_only(snapshot);
    expect_thermo(file.get(), kRecords);
    EXPECT_EQ(read_string_dataset(file.get(), "/parameters/toml"), make_info().parameters_toml);
  }
  run.append_thermo(make_record(kRecords));  // the writer goes on after the reader
  EXPECT_EQ(run.thermo_count(), kRecords + 1);
}

TEST(RunFile, TruncatesAnExistingFile) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("run.h5");
  {
    RunFile run(path, make_info());
    for (std::int64_t i = 0; i < 10; ++i) run.append_thermo(make_record(i));
  }
  {
    RunFile run(path, make_info());
    for (std::int64_t i = 0; i < 3; ++i) run.append_thermo(make_record(i));
  }
  const auto file = open_read_only(path);
  expect_thermo(file.get(), 3);
}

TEST(RunFile, NonexistentDirectoryThrowsWithPathAndPrintsNothing) {
  TempDir dir("tremor_test_run_file");
  const std::string path = dir.file("no/such/dir/run.h5");
  ::testing::internal::CaptureStderr();
  try {
    RunFile run(path, make_info());
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("H5Fcreate"), std::string::npos) << message;
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");  // HDF5's error printing is off
  EXPECT_FALSE(fs::exists(path));
}
