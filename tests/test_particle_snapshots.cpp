// ParticleSnapshotWriter (H5MD particle snapshots) and write_xdmf (the XDMF sidecar). Plain
// GoogleTest, no Kokkos: HostGrain lists are built by hand. The file is written through
// RunFile (as `tremor run` does) or a bare H5Fcreate, then read back with the HDF5 C API and
// every H5MD requirement the writer claims is checked: /h5md metadata, box attributes and
// edges, step/time/value of every element (shapes, types, values, hard links), rows sorted
// by id. The XDMF text is checked for balanced tags, its hyperslabs and times, and each
// HDF5 path it names is opened and its shape compared with the XDMF dimensions.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/io/particle_snapshots.hpp"
#include "src/io/run_file.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/h5_inspect.hpp"
#include "tests/support/temp_dir.hpp"
#include "tremor/version.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using namespace tremor::h5;

namespace {

constexpr int kGrains = 5;
constexpr int kSnapshots = 3;
const std::int64_t kSteps[kSnapshots] = {100, 250, 400};
const double kTimes[kSnapshots] = {0.5, 1.25, 2.0};
constexpr double kL = 8.0;

double z_bottom_of(int s) { return -0.5 + 0.125 * s; }
double z_top_of(int s) { return 10.0 - 0.25 * s; }

int type_of(int id) { return id == 0 ? bottom_wall_grain : id == 1 ? top_wall_grain : free_grain; }

// Grain `id` in snapshot `s`: distinct, exactly representable values.
HostGrain make_grain(int id, int s) {
  const double i = id, t = s;
  HostGrain g;
  g.position[0] = i + 0.5;
  g.position[1] = 2.0 * i + 0.25;
  g.position[2] = 10.0 * t + i / 4.0;
  g.velocity[0] = t + i;
  g.velocity[1] = -i;
  g.velocity[2] = 0.5 * t;
  g.omega[0] = 0.125 * i;
  g.omega[1] = t;
  g.omega[2] = -i - 0.75 * t;
  g.radius = 0.4 + i / 16.0;
  g.mass = 1.0;
  g.type = type_of(id);
  return g;
}

// Snapshot `s` in a different (non-sorted) order each time.
void make_snapshot(int s, std::vector<HostGrain>& grains, std::vector<int>& ids) {
  const int orders[kSnapshots][kGrains] = {{3, 0, 4, 1, 2}, {4, 3, 2, 1, 0}, {1, 4, 0, 2, 3}};
  grains.clear();
  ids.clear();
  for (int k = 0; k < kGrains; ++k) {
    const int id = orders[s % kSnapshots][k];
    grains.push_back(make_grain(id, s));
    ids.push_back(id);
  }
}

void append_snapshot(ParticleSnapshotWriter& writer, int s) {
  std::vector<HostGrain> grains;
  std::vector<int> ids;
  make_snapshot(s, grains, ids);
  writer.append(kSteps[s], kTimes[s], kL, z_bottom_of(s), z_top_of(s), grains, ids);
}

RunFileInfo make_info() {
  RunFileInfo info;
  info.parameters_toml = "seed = 1\n";
  info.tremor_version = version_string;
  info.kokkos_version = "3.4.1";
  info.backend = "OpenMP";
  info.threads = 1;
  info.author = "Test Author";  // RunFile writes /h5md (output.author)
  return info;
}

using tremor::testing::TempDir;

// ---- reading helpers (plain HDF5 C API; failures throw, which fails the test) ----

H5File open_read_only(const std::string& path) {
  disable_hdf5_error_printing();
  return h5_take<H5File>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "H5Fopen", path);
}

H5File create_file(const std::string& path) {
  disable_hdf5_error_printing();
  return h5_take<H5File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate", path);
}

H5Dataset open_dataset(hid_t file, const std::string& name) {
  return h5_take<H5Dataset>(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "H5Dopen2", name);
}

bool exists(hid_t file, const std::string& path) {
  return H5Lexists(file, path.c_str(), H5P_DEFAULT) > 0 && H5Oexists_by_name(file, path.c_str(), H5P_DEFAULT) > 0;
}

using tremor::testing::chunk_of;
using tremor::testing::dims_of;
using tremor::testing::has_file_type;
using tremor::testing::read_all;

H5Attribute open_attribute(hid_t owner, const std::string& name) {
  return h5_take<H5Attribute>(H5Aopen(owner, name.c_str(), H5P_DEFAULT), "H5Aopen", name);
}

// Shape of an attribute: {} for a scalar dataspace.
std::vector<hsize_t> attribute_dims(hid_t attr) {
  const auto space = h5_take<H5Dataspace>(H5Aget_space(attr), "H5Aget_space", "attribute");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw std::runtime_error("H5Sget_simple_extent_ndims");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0)
    h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "H5Sget_simple_extent_dims", "attribute");
  return dims;
}

struct IntAttribute {
  std::vector<hsize_t> dims;
  std::vector<std::int64_t> values;
  H5T_class_t type_class = H5T_NO_CLASS;
  std::size_t type_size = 0;
};

IntAttribute read_int_attribute(hid_t owner, const std::string& name) {
  const auto attr = open_attribute(owner, name);
  IntAttribute result;
  result.dims = attribute_dims(attr.get());
  const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  result.type_class = H5Tget_class(type.get());
  result.type_size = H5Tget_size(type.get());
  std::size_t n = 1;
  for (hsize_t d : result.dims) n *= static_cast<std::size_t>(d);
  result.values.resize(n);
  h5_check(H5Aread(attr.get(), H5T_NATIVE_INT64, result.values.data()), "H5Aread", name);
  return result;
}

struct StringAttribute {
  std::vector<hsize_t> dims;
  std::vector<std::string> values;
  bool fixed_length = false;
};

// A fixed- or variable-length string attribute (scalar or 1-D).
StringAttribute read_string_attribute(hid_t owner, const std::string& name) {
  const auto attr = open_attribute(owner, name);
  StringAttribute result;
  result.dims = attribute_dims(attr.get());
  std::size_t n = 1;
  for (hsize_t d : result.dims) n *= static_cast<std::size_t>(d);
  const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  if (H5Tget_class(type.get()) != H5T_STRING) throw std::runtime_error(name + " is no string");
  result.fixed_length = H5Tis_variable_str(type.get()) == 0;
  if (result.fixed_length) {
    const std::size_t size = H5Tget_size(type.get());
    std::vector<char> buffer(n * size);
    h5_check(H5Aread(attr.get(), type.get(), buffer.data()), "H5Aread", name);
    for (std::size_t i = 0; i < n; ++i) {
      const char* begin = buffer.data() + i * size;
      result.values.emplace_back(begin, std::find(begin, begin + size, '\0'));
    }
  } else {
    std::vector<char*> pointers(n, nullptr);
    h5_check(H5Aread(attr.get(), type.get(), pointers.data()), "H5Aread", name);
    for (char* p : pointers) result.values.emplace_back(p != nullptr ? p : "");
    const auto space = h5_take<H5Dataspace>(H5Aget_space(attr.get()), "H5Aget_space", name);
    h5_check(H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, pointers.data()), "H5Dvlen_reclaim", name);
  }
  return result;
}

H5O_info_t object_info(hid_t file, const std::string& path) {
  H5O_info_t info;
  h5_check(H5Oget_info_by_name2(file, path.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT), "H5Oget_info_by_name2", path);
  return info;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::vector<hsize_t> parse_dims(const std::string& text) {
  std::istringstream in(text);
  std::vector<hsize_t> dims;
  hsize_t d = 0;
  while (in >> d) dims.push_back(d);
  return dims;
}

// Elements that hold per-grain data, their H5MD value shape per snapshot, and unit.
struct ElementSpec {
  const char* name;
  std::vector<hsize_t> row;  // shape after the snapshot dimension
  const char* unit;          // nullptr: no unit attribute
  bool integer;
};

const std::vector<ElementSpec>& element_specs() {
  static const std::vector<ElementSpec> specs = {
      {"position", {kGrains, 3}, "d", false},  {"velocity", {kGrains, 3}, "d tau-1", false},
      {"omega", {kGrains, 3}, "tau-1", false}, {"radius", {kGrains}, "d", false},
      {"id", {kGrains}, nullptr, true},        {"species", {kGrains}, nullptr, true},
  };
  return specs;
}

// Expected value row k (row = grain with the k-th smallest id, i.e. id k) of snapshot s.
std::vector<double> expected_row(const std::string& element, int s, int id) {
  const HostGrain g = make_grain(id, s);
  if (element == "position") return {g.position[0], g.position[1], g.position[2]};
  if (element == "velocity") return {g.velocity[0], g.velocity[1], g.velocity[2]};
  if (element == "omega") return {g.omega[0], g.omega[1], g.omega[2]};
  if (element == "radius") return {g.radius};
  if (element == "id") return {static_cast<double>(id)};
  if (element == "species") return {static_cast<double>(type_of(id))};
  throw std::logic_error("unknown element " + element);
}

// Checks the whole H5MD structure for `snapshots` snapshots (0..snapshots-1 as written).
void check_h5md(hid_t file, int snapshots) {
  // /h5md metadata
  {
    const auto h5md = h5_take<H5Group>(H5Gopen2(file, "/h5md", H5P_DEFAULT), "H5Gopen2", "/h5md");
    const IntAttribute version = read_int_attribute(h5md.get(), "version");
    EXPECT_EQ(version.dims, (std::vector<hsize_t>{2}));
    EXPECT_EQ(version.type_class, H5T_INTEGER);
    EXPECT_EQ(version.type_size, 4u);
    EXPECT_EQ(version.values, (std::vector<std::int64_t>{1, 1}));

    const auto author = h5_take<H5Group>(H5Gopen2(file, "/h5md/author", H5P_DEFAULT), "H5Gopen2", "/h5md/author");
    const StringAttribute name = read_string_attribute(author.get(), "name");
    EXPECT_TRUE(name.fixed_length);
    EXPECT_TRUE(name.dims.empty());
    ASSERT_EQ(name.values.size(), 1u);
    EXPECT_EQ(name.values[0], "Test Author");

    const auto creator = h5_take<H5Group>(H5Gopen2(file, "/h5md/creator", H5P_DEFAULT), "H5Gopen2", "/h5md/creator");
    const StringAttribute cname = read_string_attribute(creator.get(), "name");
    const StringAttribute cversion = read_string_attribute(creator.get(), "version");
    EXPECT_TRUE(cname.fixed_length);
    EXPECT_TRUE(cversion.fixed_length);
    EXPECT_TRUE(cname.dims.empty());
    EXPECT_TRUE(cversion.dims.empty());
    EXPECT_EQ(cname.values, (std::vector<std::string>{"tremor"}));
    EXPECT_EQ(cversion.values, (std::vector<std::string>{version_string}));
  }

  // box attributes
  {
    const auto box =
        h5_take<H5Group>(H5Gopen2(file, "/particles/all/box", H5P_DEFAULT), "H5Gopen2", "/particles/all/box");
    const IntAttribute dimension = read_int_attribute(box.get(), "dimension");
    EXPECT_TRUE(dimension.dims.empty());
    EXPECT_EQ(dimension.type_class, H5T_INTEGER);
    EXPECT_EQ(dimension.values, (std::vector<std::int64_t>{3}));
    const StringAttribute boundary = read_string_attribute(box.get(), "boundary");
    EXPECT_TRUE(boundary.fixed_length);
    EXPECT_EQ(boundary.dims, (std::vector<hsize_t>{3}));
    EXPECT_EQ(boundary.values, (std::vector<std::string>{"periodic", "periodic", "none"}));
  }

  const auto S = static_cast<hsize_t>(snapshots);
  std::vector<std::int64_t> steps(kSteps, kSteps + snapshots);
  std::vector<double> times(kTimes, kTimes + snapshots);

  // One shared step and one shared time dataset: 6 elements plus box/edges link to them.
  const H5O_info_t step_info = object_info(file, "/particles/all/position/step");
  const H5O_info_t time_info = object_info(file, "/particles/all/position/time");
  EXPECT_EQ(step_info.rc, 7u);
  EXPECT_EQ(time_info.rc, 7u);

  std::vector<std::string> elements;
  for (const ElementSpec& e : element_specs()) elements.push_back(e.name);
  elements.push_back("box/edges");
  for (const std::string& element : elements) {
    SCOPED_TRACE(element);
    const std::string base = "/particles/all/" + element;
    for (const char* member : {"step", "time", "value"})
      ASSERT_TRUE(exists(file, base + "/" + member)) << base << "/" << member;
    EXPECT_EQ(object_info(file, base + "/step").addr, step_info.addr);
    EXPECT_EQ(object_info(file, base + "/time").addr, time_info.addr);

    const auto step = open_dataset(file, base + "/step");
    const auto time = open_dataset(file, base + "/time");
    std::vector<hsize_t> max;
    EXPECT_EQ(dims_of(step.get(), &max), (std::vector<hsize_t>{S}));
    EXPECT_EQ(max, (std::vector<hsize_t>{H5S_UNLIMITED}));
    EXPECT_EQ(dims_of(time.get()), (std::vector<hsize_t>{S}));
    EXPECT_TRUE(has_file_type(step.get(), H5T_STD_I64LE));
    EXPECT_TRUE(has_file_type(time.get(), H5T_IEEE_F64LE));
    EXPECT_EQ(read_all<std::int64_t>(step.get(), H5T_NATIVE_INT64), steps);
    EXPECT_EQ(read_all<double>(time.get(), H5T_NATIVE_DOUBLE), times);
    EXPECT_EQ(read_string_attribute(time.get(), "unit").values, (std::vector<std::string>{"tau"}));
  }

  // box/edges values
  {
    const auto edges = open_dataset(file, "/particles/all/box/edges/value");
    std::vector<hsize_t> max;
    EXPECT_EQ(dims_of(edges.get(), &max), (std::vector<hsize_t>{S, 3}));
    EXPECT_EQ(max, (std::vector<hsize_t>{H5S_UNLIMITED, 3}));
    EXPECT_TRUE(has_file_type(edges.get(), H5T_IEEE_F64LE));
    EXPECT_EQ(read_string_attribute(edges.get(), "unit").values, (std::vector<std::string>{"d"}));
    std::vector<double> expected;
    for (int s = 0; s < snapshots; ++s) expected.insert(expected.end(), {kL, kL, z_top_of(s) - z_bottom_of(s)});
    EXPECT_EQ(read_all<double>(edges.get(), H5T_NATIVE_DOUBLE), expected);
  }

  // per-grain values: shapes, types, chunks, units, rows sorted by id
  for (const ElementSpec& e : element_specs()) {
    SCOPED_TRACE(e.name);
    const auto value = open_dataset(file, std::string("/particles/all/") + e.name + "/value");
    std::vector<hsize_t> shape{S}, max_shape{H5S_UNLIMITED}, chunk{1};
    for (hsize_t d : e.row) {
      shape.push_back(d);
      max_shape.push_back(d);
      chunk.push_back(d);
    }
    std::vector<hsize_t> max;
    EXPECT_EQ(dims_of(value.get(), &max), shape);
    EXPECT_EQ(max, max_shape);
    EXPECT_EQ(chunk_of(value.get()), chunk);
    EXPECT_TRUE(has_file_type(value.get(), e.integer ? H5T_STD_I32LE : H5T_IEEE_F64LE));
    if (e.unit != nullptr) {
      EXPECT_EQ(read_string_attribute(value.get(), "unit").values, (std::vector<std::string>{e.unit}));
    } else {
      EXPECT_EQ(H5Aexists(value.get(), "unit"), 0);
    }
    const std::vector<double> data = read_all<double>(value.get(), H5T_NATIVE_DOUBLE);
    const std::size_t width = e.row.size() == 2 ? 3 : 1;
    ASSERT_EQ(data.size(), static_cast<std::size_t>(snapshots) * kGrains * width);
    for (int s = 0; s < snapshots; ++s)
      for (int k = 0; k < kGrains; ++k) {
        const std::vector<double> want = expected_row(e.name, s, k);  // row k holds id k
        for (std::size_t a = 0; a < width; ++a)
          EXPECT_EQ(data[(static_cast<std::size_t>(s) * kGrains + k) * width + a], want[a])
              << "snapshot " << s << " row " << k << " component " << a;
      }
  }
}

TEST(ParticleSnapshots, H5mdLayoutInRunFile) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string path = dir.file("run.h5");
  {
    RunFile run(path, make_info());
    ThermoRecord record;
    run.append_thermo(record);
    ParticleSnapshotWriter writer(run.file_id(), "Test Author");
    EXPECT_EQ(writer.snapshots(), 0);
    EXPECT_EQ(writer.grain_count(), 0);
    for (int s = 0; s < kSnapshots; ++s) append_snapshot(writer, s);
    EXPECT_EQ(writer.snapshots(), kSnapshots);
    EXPECT_EQ(writer.grain_count(), kGrains);
    EXPECT_EQ(writer.times(), std::vector<double>(kTimes, kTimes + kSnapshots));
    EXPECT_EQ(fs::path(writer.file_name()).filename(), "run.h5");
    writer.flush();
    run.flush();
    writer.close();
    writer.close();  // idempotent
  }
  const H5File file = open_read_only(path);
  check_h5md(file.get(), kSnapshots);
  // RunFile's own groups are still there, untouched.
  EXPECT_TRUE(exists(file.get(), "/parameters/toml"));
  EXPECT_EQ(dims_of(open_dataset(file.get(), "/thermo/step").get()), (std::vector<hsize_t>{1}));
}

TEST(ParticleSnapshots, NoSnapshotsWritesOnlyMetadata) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string path = dir.file("empty.h5");
  {
    H5File file = create_file(path);
    ParticleSnapshotWriter writer(file.get(), "Test Author");
    writer.close();
  }
  const H5File file = open_read_only(path);
  EXPECT_TRUE(exists(file.get(), "/h5md/author"));
  EXPECT_TRUE(exists(file.get(), "/h5md/creator"));
  EXPECT_FALSE(exists(file.get(), "/particles"));
}

TEST(ParticleSnapshots, MismatchedGrainCountThrowsAndLeavesFileConsistent) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string path = dir.file("run.h5");
  {
    H5File file = create_file(path);
    ParticleSnapshotWriter writer(file.get(), "Test Author");
    append_snapshot(writer, 0);
    append_snapshot(writer, 1);
    std::vector<HostGrain> grains;
    std::vector<int> ids;
    make_snapshot(2, grains, ids);
    grains.push_back(make_grain(kGrains, 2));
    ids.push_back(kGrains);
    EXPECT_THROW(writer.append(kSteps[2], kTimes[2], kL, z_bottom_of(2), z_top_of(2), grains, ids),
                 std::invalid_argument);
    grains.resize(kGrains - 2);
    ids.resize(kGrains - 2);
    EXPECT_THROW(writer.append(kSteps[2], kTimes[2], kL, z_bottom_of(2), z_top_of(2), grains, ids),
                 std::invalid_argument);
    EXPECT_EQ(writer.snapshots(), 2);
    append_snapshot(writer, 2);  // the writer is still usable
    writer.close();
  }
  const H5File file = open_read_only(path);
  check_h5md(file.get(), kSnapshots);
}

TEST(ParticleSnapshots, InvalidSnapshotsThrow) {
  TempDir dir("tremor_test_particle_snapshots");
  H5File file = create_file(dir.file("run.h5"));
  ParticleSnapshotWriter writer(file.get(), "Test Author");
  std::vector<HostGrain> grains;
  std::vector<int> ids;
  make_snapshot(0, grains, ids);

  std::vector<int> short_ids(ids.begin(), ids.end() - 1);
  EXPECT_THROW(writer.append(1, 0.0, kL, 0.0, 1.0, grains, short_ids), std::invalid_argument);
  EXPECT_THROW(writer.append(1, 0.0, kL, 0.0, 1.0, {}, {}), std::invalid_argument);
  std::vector<int> duplicate = ids;
  duplicate[1] = duplicate[0];
  EXPECT_THROW(writer.append(1, 0.0, kL, 0.0, 1.0, grains, duplicate), std::invalid_argument);
  EXPECT_THROW(writer.append(1, std::nan(""), kL, 0.0, 1.0, grains, ids), std::invalid_argument);
  EXPECT_EQ(writer.snapshots(), 0);

  writer.append(10, 1.0, kL, 0.0, 1.0, grains, ids);
  EXPECT_THROW(writer.append(10, 2.0, kL, 0.0, 1.0, grains, ids), std::invalid_argument);
  EXPECT_THROW(writer.append(5, 2.0, kL, 0.0, 1.0, grains, ids), std::invalid_argument);
  EXPECT_THROW(writer.append(11, 0.5, kL, 0.0, 1.0, grains, ids), std::invalid_argument);
  writer.append(11, 1.0, kL, 0.0, 1.0, grains, ids);  // equal time is allowed
  EXPECT_EQ(writer.snapshots(), 2);

  writer.close();
  EXPECT_THROW(writer.append(12, 2.0, kL, 0.0, 1.0, grains, ids), std::logic_error);
}

// A file that has snapshots already is refused; its /h5md (RunFile's, or the first writer's)
// is kept.
TEST(ParticleSnapshots, RefusesFileWithSnapshotsOrBadIdentifier) {
  TempDir dir("tremor_test_particle_snapshots");
  H5File file = create_file(dir.file("run.h5"));
  ParticleSnapshotWriter first(file.get(), "Test Author");
  EXPECT_NO_THROW(ParticleSnapshotWriter(file.get(), "Another Author"));  // no /particles yet
  append_snapshot(first, 0);
  EXPECT_THROW(ParticleSnapshotWriter(file.get(), "Test Author"), std::runtime_error);
  EXPECT_THROW(ParticleSnapshotWriter(-1), std::invalid_argument);
}

TEST(ParticleSnapshots, DefaultAuthorIsNotEmpty) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string path = dir.file("run.h5");
  {
    H5File file = create_file(path);
    ParticleSnapshotWriter writer(file.get());
  }
  const H5File file = open_read_only(path);
  const auto author = h5_take<H5Group>(H5Gopen2(file.get(), "/h5md/author", H5P_DEFAULT), "H5Gopen2", "/h5md/author");
  const StringAttribute name = read_string_attribute(author.get(), "name");
  ASSERT_EQ(name.values.size(), 1u);
  EXPECT_FALSE(name.values[0].empty());
}

// After flush(), a byte copy of the file (what another process reads from disk) holds every
// snapshot so far, while the writer and the file are still open.
TEST(ParticleSnapshots, FlushMakesSnapshotsVisibleInCopy) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string path = dir.file("run.h5");
  const std::string copy = dir.file("copy.h5");
  H5File file = create_file(path);
  ParticleSnapshotWriter writer(file.get(), "Test Author");
  append_snapshot(writer, 0);
  append_snapshot(writer, 1);
  writer.flush();
  fs::copy_file(path, copy);
  {
    const H5File reader = open_read_only(copy);
    check_h5md(reader.get(), 2);
  }
  append_snapshot(writer, 2);
  writer.flush();
  fs::remove(copy);
  fs::copy_file(path, copy);
  const H5File reader = open_read_only(copy);
  check_h5md(reader.get(), 3);
}

// ---- XDMF ----

struct XmlTag {
  std::string name;
  std::string attributes;
  bool closing = false;
  bool self_closing = false;
  std::size_t text_end = 0;  // offset just after the tag
};

// Tags of the document (declaration, DOCTYPE and comments skipped); throws if a '<' does not
// start a tag.
std::vector<XmlTag> tags_of(const std::string& xml) {
  // <name attr="value" ...> with optional / before the name (end tag) or before '>'.
  static const std::regex tag(R"(<(/?)([A-Za-z_][A-Za-z0-9_:.-]*))"
                              R"(((?:\s+[A-Za-z_:][A-Za-z0-9_:.-]*\s*=\s*"[^"<]*")*)\s*(/?)>)");
  std::vector<XmlTag> tags;
  std::size_t pos = 0;
  while ((pos = xml.find('<', pos)) != std::string::npos) {
    if (xml.compare(pos, 2, "<?") == 0) {
      pos = xml.find("?>", pos);
      if (pos == std::string::npos) throw std::runtime_error("unterminated <?");
      continue;
    }
    if (xml.compare(pos, 2, "<!") == 0) {
      pos = xml.find('>', pos);
      if (pos == std::string::npos) throw std::runtime_error("unterminated <!");
      continue;
    }
    std::smatch m;
    const std::string rest = xml.substr(pos, xml.find('>', pos) - pos + 1);
    if (!std::regex_match(rest, m, tag)) throw std::runtime_error("bad tag: " + rest);
    XmlTag t;
    t.closing = m[1].length() > 0;
    t.name = m[2];
    t.attributes = m[3];
    t.self_closing = m[4].length() > 0;
    if (t.closing && (t.self_closing || !t.attributes.empty())) throw std::runtime_error("bad closing tag: " + rest);
    pos += rest.size();
    t.text_end = pos;
    tags.push_back(t);
  }
  return tags;
}

// Balanced tags with exactly one root element; returns the tags.
std::vector<XmlTag> check_well_formed(const std::string& xml) {
  const std::vector<XmlTag> tags = tags_of(xml);
  std::vector<std::string> stack;
  int roots = 0;
  for (const XmlTag& t : tags) {
    if (t.closing) {
      if (stack.empty() || stack.back() != t.name) throw std::runtime_error("unbalanced </" + t.name + ">");
      stack.pop_back();
    } else {
      if (stack.empty()) ++roots;
      if (!t.self_closing) stack.push_back(t.name);
    }
  }
  if (!stack.empty()) throw std::runtime_error("unclosed <" + stack.back() + ">");
  if (roots != 1) throw std::runtime_error("not exactly one root element");
  return tags;
}

std::string attribute_of(const XmlTag& tag, const std::string& name) {
  const std::regex re("\\s" + name + "=\"([^\"]*)\"");
  std::smatch m;
  if (!std::regex_search(tag.attributes, m, re)) return {};
  return m[1];
}

// The text between a start tag and the next tag.
std::string text_after(const std::string& xml, const XmlTag& tag) {
  const std::size_t end = xml.find('<', tag.text_end);
  std::string text = xml.substr(tag.text_end, end - tag.text_end);
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

std::vector<double> snapshot_times() { return std::vector<double>(kTimes, kTimes + kSnapshots); }

TEST(ParticleSnapshotsXdmf, StructureHyperslabsAndTimes) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string xdmf = dir.file("run.xdmf");
  const std::vector<double> times = {0.5, 0.1, 1e-3 / 3.0};
  write_xdmf(xdmf, "run.h5", kSnapshots, kGrains, times);
  EXPECT_FALSE(fs::exists(xdmf + ".tmp"));
  const std::string text = read_text(xdmf);
  std::vector<XmlTag> tags;
  ASSERT_NO_THROW(tags = check_well_formed(text)) << text;

  ASSERT_FALSE(tags.empty());
  EXPECT_EQ(tags.front().name, "Xdmf");
  int collections = 0, uniform = 0, polyvertex = 0, hyperslabs = 0, geometries = 0;
  std::vector<double> read_times;
  std::vector<std::string> attribute_names;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const XmlTag& t = tags[i];
    if (t.closing) continue;
    if (t.name == "Grid" && attribute_of(t, "GridType") == "Collection") {
      ++collections;
      EXPECT_EQ(attribute_of(t, "CollectionType"), "Temporal");
    }
    if (t.name == "Grid" && attribute_of(t, "GridType") == "Uniform") ++uniform;
    if (t.name == "Time") read_times.push_back(std::stod(attribute_of(t, "Value")));
    if (t.name == "Topology") {
      EXPECT_EQ(attribute_of(t, "TopologyType"), "Polyvertex");
      EXPECT_EQ(attribute_of(t, "NumberOfElements"), std::to_string(kGrains));
      ++polyvertex;
    }
    if (t.name == "Geometry") {
      EXPECT_EQ(attribute_of(t, "GeometryType"), "XYZ");
      ++geometries;
    }
    if (t.name == "Attribute") {
      attribute_names.push_back(attribute_of(t, "Name"));
      EXPECT_EQ(attribute_of(t, "Center"), "Node");
    }
    if (t.name == "DataItem" && attribute_of(t, "ItemType") == "HyperSlab") {
      ++hyperslabs;
      // children: the start/stride/count selection, then the HDF5 dataset
      ASSERT_LT(i + 3, tags.size());
      const XmlTag& selection = tags[i + 1];
      const XmlTag& data = tags[i + 3];
      ASSERT_EQ(selection.name, "DataItem");
      ASSERT_EQ(data.name, "DataItem");
      EXPECT_EQ(attribute_of(selection, "Format"), "XML");
      EXPECT_EQ(attribute_of(data, "Format"), "HDF");
      const std::vector<hsize_t> select = parse_dims(text_after(text, selection));
      const std::vector<hsize_t> full = parse_dims(attribute_of(data, "Dimensions"));
      const std::vector<hsize_t> result = parse_dims(attribute_of(t, "Dimensions"));
      const std::size_t rank = full.size();
      ASSERT_TRUE(rank == 2 || rank == 3);
      EXPECT_EQ(parse_dims(attribute_of(selection, "Dimensions")), (std::vector<hsize_t>{3, rank}));
      ASSERT_EQ(select.size(), 3 * rank);
      const hsize_t snapshot = select[0];                               // start
      EXPECT_EQ(snapshot, static_cast<hsize_t>((hyperslabs - 1) / 6));  // 6 slabs a grid
      for (std::size_t a = 1; a < rank; ++a) EXPECT_EQ(select[a], 0u);
      for (std::size_t a = 0; a < rank; ++a) EXPECT_EQ(select[rank + a], 1u);  // stride
      EXPECT_EQ(select[2 * rank], 1u);                                         // count
      for (std::size_t a = 1; a < rank; ++a) EXPECT_EQ(select[2 * rank + a], full[a]);
      EXPECT_EQ(full[0], static_cast<hsize_t>(kSnapshots));
      EXPECT_EQ(full[1], static_cast<hsize_t>(kGrains));
      EXPECT_EQ(result, std::vector<hsize_t>(full.begin() + 1, full.end()));
      const std::string path = text_after(text, data);
      const std::string element = path.substr(path.find(":/particles/all/") + 16);
      EXPECT_EQ(path.rfind("run.h5:/particles/all/", 0), 0u) << path;
      EXPECT_EQ(element.substr(element.find('/')), "/value") << path;
    }
  }
  EXPECT_EQ(collections, 1);
  EXPECT_EQ(uniform, kSnapshots);
  EXPECT_EQ(polyvertex, kSnapshots);
  EXPECT_EQ(geometries, kSnapshots);
  EXPECT_EQ(hyperslabs, 6 * kSnapshots);
  EXPECT_EQ(read_times, times);  // written with enough digits to read back exactly
  const std::vector<std::string> names = {"velocity", "omega", "radius", "id", "type"};
  for (int s = 0; s < kSnapshots; ++s)
    EXPECT_EQ(std::vector<std::string>(attribute_names.begin() + 5 * s, attribute_names.begin() + 5 * s + 5), names);

  // The exact paths, and the start rows "k 0 0" (vectors) / "k 0" (scalars) per snapshot.
  for (const char* element : {"position", "velocity", "omega", "radius", "id", "species"}) {
    const std::string p = std::string("run.h5:/particles/all/") + element + "/value";
    std::size_t count = 0;
    for (std::size_t pos = text.find(p); pos != std::string::npos; pos = text.find(p, pos + 1)) ++count;
    EXPECT_EQ(count, static_cast<std::size_t>(kSnapshots)) << p;
  }
  for (int s = 0; s < kSnapshots; ++s) {
    const std::string k = std::to_string(s);
    EXPECT_NE(text.find(">" + k + " 0 0  1 1 1  1 5 3</DataItem>"), std::string::npos) << k;
    EXPECT_NE(text.find(">" + k + " 0  1 1  1 5</DataItem>"), std::string::npos) << k;
  }
  EXPECT_NE(text.find(R"(AttributeType="Vector")"), std::string::npos);
  EXPECT_NE(text.find(R"(NumberType="Int" Precision="4" Format="HDF">)"
                      "run.h5:/particles/all/species/value"),
            std::string::npos);
}

// The XDMF written for a real file: every HDF5 path it names opens, with the shape and type
// the XDMF states.
TEST(ParticleSnapshotsXdmf, MatchesTheHdf5File) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string h5 = dir.file("run.h5");
  {
    H5File file = create_file(h5);
    ParticleSnapshotWriter writer(file.get(), "Test Author");
    for (int s = 0; s < kSnapshots; ++s) append_snapshot(writer, s);
    write_xdmf(dir.file("run.xdmf"), "run.h5", static_cast<int>(writer.snapshots()), writer.grain_count(),
               writer.times());
  }
  const std::string text = read_text(dir.file("run.xdmf"));
  const std::vector<XmlTag> tags = check_well_formed(text);
  const H5File file = open_read_only(h5);
  int checked = 0;
  for (const XmlTag& t : tags) {
    if (t.closing || t.name != "DataItem" || attribute_of(t, "Format") != "HDF") continue;
    const std::string ref = text_after(text, t);
    const std::size_t colon = ref.find(':');
    ASSERT_NE(colon, std::string::npos);
    EXPECT_TRUE(fs::exists(fs::path(dir.file("run.xdmf")).parent_path() / ref.substr(0, colon)));
    const auto dataset = open_dataset(file.get(), ref.substr(colon + 1));
    EXPECT_EQ(dims_of(dataset.get()), parse_dims(attribute_of(t, "Dimensions"))) << ref;
    const bool integer = attribute_of(t, "NumberType") == "Int";
    EXPECT_TRUE(has_file_type(dataset.get(), integer ? H5T_STD_I32LE : H5T_IEEE_F64LE)) << ref;
    EXPECT_EQ(attribute_of(t, "Precision"), integer ? "4" : "8");
    ++checked;
  }
  EXPECT_EQ(checked, 6 * kSnapshots);
}

TEST(ParticleSnapshotsXdmf, EscapesTheFileNameAndHandlesNoSnapshots) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string xdmf = dir.file("odd.xdmf");
  write_xdmf(xdmf, "a&b <\"x'>.h5", 1, 2, {0.0});
  const std::string text = read_text(xdmf);
  EXPECT_NO_THROW(check_well_formed(text)) << text;
  EXPECT_NE(text.find("a&amp;b &lt;&quot;x&apos;&gt;.h5:/particles/all/position/value"), std::string::npos) << text;

  write_xdmf(dir.file("none.xdmf"), "run.h5", 0, 0, {});
  const std::string none = read_text(dir.file("none.xdmf"));
  EXPECT_NO_THROW(check_well_formed(none)) << none;
  EXPECT_EQ(none.find("GridType=\"Uniform\""), std::string::npos);
}

TEST(ParticleSnapshotsXdmf, InvalidArgumentsThrow) {
  TempDir dir("tremor_test_particle_snapshots");
  const std::string xdmf = dir.file("run.xdmf");
  EXPECT_THROW(write_xdmf(xdmf, "run.h5", 2, kGrains, {0.0}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "run.h5", -1, kGrains, {}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "run.h5", 1, 0, {0.0}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "run.h5", 1, kGrains, {std::nan("")}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "/abs/run.h5", 1, kGrains, {0.0}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "", 1, kGrains, {0.0}), std::invalid_argument);
  EXPECT_THROW(write_xdmf(xdmf, "c:run.h5", 1, kGrains, {0.0}), std::invalid_argument);
  EXPECT_FALSE(fs::exists(xdmf));
  EXPECT_THROW(write_xdmf(dir.file("missing/run.xdmf"), "run.h5", 1, kGrains, {0.0}), std::runtime_error);
}

// A real XML parser agrees (python3's xml.etree), when there is one.
TEST(ParticleSnapshotsXdmf, PythonXmlParserAccepts) {
  const std::string python = "/usr/bin/python3";
  if (!fs::exists(python) || std::system((python + " -c 'import xml.etree.ElementTree' >/dev/null 2>&1").c_str()) != 0)
    GTEST_SKIP() << "no /usr/bin/python3 with xml.etree";
  TempDir dir("tremor_test_particle_snapshots");
  const std::string xdmf = dir.file("run.xdmf");
  write_xdmf(xdmf, "run&co.h5", kSnapshots, kGrains, snapshot_times());
  const std::string script =
      "import sys, xml.etree.ElementTree as E\n"
      "root = E.parse(sys.argv[1]).getroot()\n"
      "assert root.tag == 'Xdmf', root.tag\n"
      "c = root.find('Domain/Grid')\n"
      "assert c.get('CollectionType') == 'Temporal'\n"
      "grids = c.findall('Grid')\n"
      "assert len(grids) == 3, len(grids)\n"
      "for k, g in enumerate(grids):\n"
      "    slab = g.find('Geometry/DataItem')\n"
      "    items = slab.findall('DataItem')\n"
      "    assert items[0].text.split()[0] == str(k)\n"
      "    assert items[1].text.strip() == 'run&co.h5:/particles/all/position/value'\n"
      "    assert [a.get('Name') for a in g.findall('Attribute')] == "
      "['velocity', 'omega', 'radius', 'id', 'type']\n"
      "print([float(g.find('Time').get('Value')) for g in grids])\n";
  const std::string script_path = dir.file("check.py");
  std::ofstream(script_path) << script;
  const std::string command = python + " '" + script_path + "' '" + xdmf + "'";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
}

}  // namespace
