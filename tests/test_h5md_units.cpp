// run.h5 as H5MD 1.1 with its units module (docs/output.md, "H5MD" and "Units"): /h5md with
// the author (output.author, else the login name), the creator and modules/units; every
// numeric dataset of run.h5, packing.h5, final.h5 and checkpoint.h5 with a `unit` of fixed
// length and ASCII in the module's notation, and every vector or tensor with its
// `components`; the layer samples out of H5MD's reserved /observables; no variable-length
// string in the checksummed files.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/h5/units.hpp"
#include "src/io/h5md.hpp"
#include "tests/support/kernel_sets.hpp"

namespace tremor {
namespace {

namespace fs = std::filesystem;

Config tiny(std::vector<std::string> more) {
  std::vector<std::string> sets = {"grains.count=40",
                                   "cell.L=5.0",
                                   "time.steps=400",
                                   "output.thermo_every=100",
                                   "sample.every=100",
                                   "output.snapshot_every=200",
                                   "output.checkpoint_every=200",
                                   "prepare.ke_tolerance=1e-5",
                                   "prepare.wall_speed_tolerance=1e-3"};
  sets.insert(sets.end(), more.begin(), more.end());
  return load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", sets);
}

// A string attribute as the file stores it.
struct StringAttribute {
  bool found = false;
  bool fixed = false;  // fixed length (not variable)
  bool ascii = false;  // H5T_CSET_ASCII
  std::vector<std::string> values;
};

StringAttribute string_attribute(hid_t object, const char* name) {
  StringAttribute out;
  if (H5Aexists(object, name) <= 0) return out;
  const hid_t a = H5Aopen(object, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(a);
  const hid_t space = H5Aget_space(a);
  out.found = H5Tget_class(type) == H5T_STRING;
  const auto count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  if (out.found && H5Tis_variable_str(type) == 0) {
    out.fixed = true;
    out.ascii = H5Tget_cset(type) == H5T_CSET_ASCII;
    const std::size_t size = H5Tget_size(type);
    std::vector<char> buffer(count * size + 1, '\0');
    H5Aread(a, type, buffer.data());
    for (std::size_t k = 0; k < count; ++k) out.values.emplace_back(buffer.data() + k * size);
  }
  H5Sclose(space);
  H5Tclose(type);
  H5Aclose(a);
  return out;
}

std::vector<int> int_array_attribute(hid_t object, const char* name) {
  if (H5Aexists(object, name) <= 0) return {};
  const hid_t a = H5Aopen(object, name, H5P_DEFAULT);
  const hid_t space = H5Aget_space(a);
  std::vector<int> values(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Aread(a, H5T_NATIVE_INT, values.data());
  H5Sclose(space);
  H5Aclose(a);
  return values;
}

// The H5MD units module's grammar: factors separated by one space, at most one number (the
// first), each unit symbol (Tremor's system: d, tau, kn, rho) at most once, with an optional
// signed power.
bool is_unit_string(const std::string& unit) {
  static const std::regex number(R"([0-9]+(\.[0-9]+)?([+-][0-9]+)?)");
  static const std::regex symbol(R"((d|tau|kn|rho)([+-][1-9][0-9]*)?)");
  std::istringstream in(unit);
  std::string factor;
  std::set<std::string> seen;
  bool first = true;
  std::size_t count = 0;
  while (std::getline(in, factor, ' ')) {
    ++count;
    std::smatch m;
    if (first && std::regex_match(factor, number)) {
      first = false;
      continue;
    }
    first = false;
    if (!std::regex_match(factor, m, symbol) || !seen.insert(m[1].str()).second) return false;
  }
  return count > 0 && unit.find("  ") == std::string::npos && unit.back() != ' ';
}

// Every dataset of a file by path, with its last extent.
std::map<std::string, std::size_t> datasets_of(hid_t file) {
  std::map<std::string, std::size_t> out;
  auto visit = [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    if (info->type != H5O_TYPE_DATASET) return 0;
    auto& found = *static_cast<std::map<std::string, std::size_t>*>(data);
    found[std::string("/") + name] = 0;
    return 0;
  };
#if H5_VERSION_GE(1, 12, 0)
  H5Ovisit3(file, H5_INDEX_NAME, H5_ITER_NATIVE, visit, &out, H5O_INFO_BASIC);
#else
  H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_NATIVE, visit, &out, H5O_INFO_BASIC);
#endif
  for (auto& [path, last] : out) {
    const hid_t d = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
    const hid_t space = H5Dget_space(d);
    const int rank = H5Sget_simple_extent_ndims(space);
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank > 0 ? rank : 0));
    if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
    last = dims.empty() ? 0 : static_cast<std::size_t>(dims.back());
    H5Sclose(space);
    H5Dclose(d);
  }
  return out;
}

bool ends_with(const std::string& text, const std::string& tail) {
  return text.size() >= tail.size() && text.compare(text.size() - tail.size(), tail.size(), tail) == 0;
}

// Vectors and tensors by their dataset name (as docs/output.md lists them).
bool is_vector_or_tensor(const std::string& path) {
  static const std::set<std::string> names = {"force_top",
                                              "force_bottom",
                                              "velocity",
                                              "temperature",
                                              "stress_kinetic",
                                              "stress_contact",
                                              "fabric_contact",
                                              "fabric_normal",
                                              "fabric_tangential_lammps",
                                              "fabric_tangential_vector",
                                              "position",
                                              "omega",
                                              "force",
                                              "torque",
                                              "shear"};
  std::string name = path.substr(path.rfind('/') + 1);
  if (name == "value") {  // an H5MD element: named by its group
    const std::string group = path.substr(0, path.rfind('/'));
    name = group.substr(group.rfind('/') + 1);
    if (name == "edges") return true;
  }
  return names.count(name) > 0;
}

// Every numeric dataset of `path` has a fixed-length ASCII `unit` in the module's notation
// (except the H5MD steps, ids and species, indices without a unit), and every vector or
// tensor its `components`.
void expect_units_everywhere(const fs::path& path) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0) << path;
  const auto datasets = datasets_of(file);
  EXPECT_GT(datasets.size(), 5u) << path;
  for (const auto& [name, last] : datasets) {
    const hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
    const hid_t type = H5Dget_type(d);
    const bool text = H5Tget_class(type) == H5T_STRING;
    H5Tclose(type);
    const bool index = name.rfind("/particles/", 0) == 0 &&
                       (ends_with(name, "/step") || ends_with(name, "/id/value") || ends_with(name, "/species/value"));
    const StringAttribute unit = string_attribute(d, "unit");
    if (text || index) {
      EXPECT_FALSE(unit.found) << name << " in " << path << " has a unit";
    } else {
      ASSERT_TRUE(unit.found) << name << " in " << path << " has no unit";
      EXPECT_TRUE(unit.fixed && unit.ascii) << name << " in " << path << ": unit is not fixed-length ASCII";
      ASSERT_EQ(unit.values.size(), 1u) << name;
      EXPECT_TRUE(is_unit_string(unit.values[0])) << name << " in " << path << ": unit \"" << unit.values[0] << "\"";
    }
    const StringAttribute components = string_attribute(d, "components");
    if (!text && is_vector_or_tensor(name)) {
      ASSERT_TRUE(components.found) << name << " in " << path << " has no components";
      EXPECT_TRUE(components.fixed && components.ascii) << name;
      EXPECT_EQ(components.values, h5::component_labels(last)) << name << " in " << path;
    } else {
      EXPECT_FALSE(components.found) << name << " in " << path << " has components";
    }
    H5Dclose(d);
  }
  H5Fclose(file);
}

class H5mdLayout : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("tremor_test_h5md_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    RunOptions o;
    o.kernels = testing::kernels();
    o.quiet = true;
    o.out_dir = (*root_ / "named").string();
    ASSERT_EQ(run_scene(tiny({"output.author=\"Ada Lovelace\""}), o), 0);
    o.out_dir = (*root_ / "default").string();
    ASSERT_EQ(run_scene(tiny({"output.snapshot_every=0"}), o), 0);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (root_ != nullptr) fs::remove_all(*root_, ec);
    delete root_;
    root_ = nullptr;
  }
  static fs::path* root_;
};
fs::path* H5mdLayout::root_ = nullptr;

void expect_h5md_metadata(const fs::path& run_h5, const std::string& author) {
  const hid_t file = H5Fopen(run_h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0) << run_h5;
  const hid_t h5md = H5Gopen2(file, "/h5md", H5P_DEFAULT);
  ASSERT_GE(h5md, 0) << "no /h5md in " << run_h5;
  EXPECT_EQ(int_array_attribute(h5md, "version"), (std::vector<int>{1, 1}));
  auto group_string = [&](const char* group, const char* name) {
    const hid_t g = H5Gopen2(file, group, H5P_DEFAULT);
    EXPECT_GE(g, 0) << group;
    const StringAttribute a = string_attribute(g, name);
    if (g >= 0) H5Gclose(g);
    EXPECT_TRUE(a.found && a.fixed) << group << "@" << name << " must be a fixed-length string";
    return a.values.empty() ? std::string() : a.values[0];
  };
  EXPECT_EQ(group_string("/h5md/author", "name"), author);
  EXPECT_EQ(group_string("/h5md/creator", "name"), "tremor");
  EXPECT_FALSE(group_string("/h5md/creator", "version").empty());
  EXPECT_EQ(group_string("/h5md/modules/units", "system"), "tremor");
  const hid_t units = H5Gopen2(file, "/h5md/modules/units", H5P_DEFAULT);
  EXPECT_EQ(int_array_attribute(units, "version"), (std::vector<int>{1, 0}));
  H5Gclose(units);
  // Tremor's layer samples stay out of the group name H5MD reserves for its observables.
  EXPECT_EQ(H5Lexists(file, "/observables", H5P_DEFAULT), 0);
  EXPECT_GT(H5Lexists(file, "/samples", H5P_DEFAULT), 0);
  H5Gclose(h5md);
  H5Fclose(file);
}

TEST_F(H5mdLayout, MetadataNamesTheAuthorGiven) { expect_h5md_metadata(*root_ / "named/run.h5", "Ada Lovelace"); }

TEST_F(H5mdLayout, TheAuthorIsTheLoginNameByDefaultAndEveryRunHasH5md) {
  expect_h5md_metadata(*root_ / "default/run.h5", login_name());
}

TEST_F(H5mdLayout, EveryDatasetOfEveryFileHasItsUnit) {
  for (const char* file : {"run.h5", "packing.h5", "final.h5", "checkpoint.h5"}) {
    SCOPED_TRACE(file);
    expect_units_everywhere(*root_ / "named" / file);
  }
}

// Every variable-length string of a file (the attributes of every object, the string
// datasets), as "OBJECT@ATTRIBUTE" or "DATASET".
struct VariableStrings {
  hid_t file = -1;
  std::string object;  // the one whose attributes are iterated
  std::vector<std::string> found;
};

bool is_variable_string(hid_t type) { return H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0; }

herr_t check_attribute(hid_t owner, const char* name, const H5A_info_t*, void* data) {
  auto& v = *static_cast<VariableStrings*>(data);
  const hid_t a = H5Aopen(owner, name, H5P_DEFAULT);
  const hid_t type = H5Aget_type(a);
  if (is_variable_string(type)) v.found.push_back(v.object + "@" + name);
  H5Tclose(type);
  H5Aclose(a);
  return 0;
}

herr_t check_object(hid_t, const char* name, const H5O_info_t* info, void* data) {
  auto& v = *static_cast<VariableStrings*>(data);
  v.object = std::string(name) == "." ? "/" : std::string("/") + name;
  const hid_t o = H5Oopen(v.file, v.object.c_str(), H5P_DEFAULT);
  if (info->type == H5O_TYPE_DATASET) {
    const hid_t type = H5Dget_type(o);
    if (is_variable_string(type)) v.found.push_back(v.object);
    H5Tclose(type);
  }
  hsize_t at = 0;
  H5Aiterate2(o, H5_INDEX_NAME, H5_ITER_NATIVE, &at, check_attribute, &v);
  H5Oclose(o);
  return 0;
}

std::vector<std::string> variable_length_strings(const fs::path& path) {
  VariableStrings v;
  v.file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(v.file, 0) << path;
  if (v.file < 0) return {"(cannot open)"};
#if H5_VERSION_GE(1, 12, 0)
  H5Ovisit3(v.file, H5_INDEX_NAME, H5_ITER_NATIVE, check_object, &v, H5O_INFO_BASIC);
#else
  H5Ovisit2(v.file, H5_INDEX_NAME, H5_ITER_NATIVE, check_object, &v, H5O_INFO_BASIC);
#endif
  H5Fclose(v.file);
  return v.found;
}

// The checksummed files keep every string in a checksummed object header: none in HDF5's
// global heap, which has no checksum and whose damage libhdf5 does not survive (a damaged
// checkpoint must be refused, not hang the reader: docs/robustness.md).
TEST_F(H5mdLayout, TheChecksummedFilesHoldNoVariableLengthString) {
  for (const char* file : {"packing.h5", "final.h5", "checkpoint.h5"}) {
    const std::vector<std::string> found = variable_length_strings(*root_ / "named" / file);
    EXPECT_TRUE(found.empty()) << file << ": " << ::testing::PrintToString(found);
  }
}

TEST(UnitString, GrammarOfTheUnitsModule) {
  for (const char* good : {"d", "tau", "kn d", "d tau-1", "kn d-1", "d+2 tau-2", "rho d+3", "1", "kn d+2", "tau-1"})
    EXPECT_TRUE(is_unit_string(good)) << good;
  for (const char* bad : {"d/tau", "kn/d", "d^2", "d d", "", "tau -1", "d tau-1 ", "m"})
    EXPECT_FALSE(is_unit_string(bad)) << bad;
}

}  // namespace
}  // namespace tremor
