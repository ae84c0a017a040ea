// packing.h5 reader and writer; the layout is documented in docs/output.md.
#include "src/io/packing_file.hpp"
#include "src/files/atomic_write.hpp"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/read.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"
#include "tremor/version.hpp"

namespace tremor {

namespace {

using namespace h5;
namespace fs = std::filesystem;

constexpr const char* packing_format = "tremor-packing";
// 2: the checksummed format (src/h5/scalar.hpp) with run_id and scene_hash; version 1 files (a
// user's earlier packings) are still read.
constexpr std::int64_t packing_format_version = 2;
constexpr std::int64_t oldest_packing_format_version = 1;

// ---- WallState fields, one /walls attribute each -------------------------------------

// Member pointers through aliases: nvcc's front end re-emits a plain declaration with
// parentheses that GCC then warns about (-Wparentheses).
using WallScalarMember = double WallState::*;
using WallVectorMember = double (WallState::*)[3];
struct WallScalar {
  const char* name;
  WallScalarMember member;
};
struct WallVector {
  const char* name;
  WallVectorMember member;
};
constexpr WallScalar wall_scalars[] = {{"time", &WallState::time},         {"z_bottom_mean", &WallState::z_bottom_mean},
                                       {"z_bottom", &WallState::z_bottom}, {"vz_bottom", &WallState::vz_bottom},
                                       {"z_top", &WallState::z_top},       {"vz_top", &WallState::vz_top},
                                       {"vx_top", &WallState::vx_top},     {"strain", &WallState::strain}};
constexpr WallVector wall_vectors[] = {{"force_top", &WallState::force_top},
                                       {"force_bottom", &WallState::force_bottom}};
static_assert(sizeof(WallState) == (std::size(wall_scalars) + 3 * std::size(wall_vectors)) * sizeof(double),
              "WallState has changed: update wall_scalars / wall_vectors (and docs/output.md)");

// ---- validation shared by the writer and the reader -----------------------------------

bool finite3(const double* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

std::string grain_name(const PackingData& p, std::size_t k) {
  return k < p.ids.size() ? fmt::format("grain {} (id {})", k, p.ids[k]) : fmt::format("grain {}", k);
}

void require_positive(const char* name, double value) {
  if (!(std::isfinite(value) && value > 0))
    throw std::runtime_error(fmt::format("{} = {} must be finite and positive", name, value));
}

void validate(const PackingData& p) {
  require_positive("L", p.L);
  require_positive("density", p.density);
  require_positive("top_mass", p.top_mass);
  const std::size_t n = p.grains.size();
  if (p.ids.size() != n || p.force.size() != n || p.torque.size() != n)
    throw std::runtime_error(fmt::format("inconsistent grain counts: {} grains, {} ids, {} forces, {} torques", n,
                                         p.ids.size(), p.force.size(), p.torque.size()));
  int last_type = bottom_wall_grain;
  for (std::size_t k = 0; k < n; ++k) {
    const HostGrain& g = p.grains[k];
    if (g.type < bottom_wall_grain || g.type > free_grain)
      throw std::runtime_error(
          fmt::format("{}: type {} is not 0 (bottom wall), 1 (top wall) or 2 (free)", grain_name(p, k), g.type));
    if (g.type < last_type)
      throw std::runtime_error(
          fmt::format("{}: type {} after type {}: grain types must be ordered bottom wall (0), "
                      "top wall (1), free (2)",
                      grain_name(p, k), g.type, last_type));
    last_type = g.type;
    if (!std::isfinite(g.radius) || !(g.radius > 0))
      throw std::runtime_error(fmt::format("{}: radius {} is not positive", grain_name(p, k), g.radius));
    if (!std::isfinite(g.mass) || !(g.mass > 0))
      throw std::runtime_error(fmt::format("{}: mass {} is not positive", grain_name(p, k), g.mass));
    const std::pair<const char*, const double*> rows[] = {{"position", g.position},
                                                          {"velocity", g.velocity},
                                                          {"omega", g.omega},
                                                          {"force", p.force[k].data()},
                                                          {"torque", p.torque[k].data()}};
    for (const auto& [name, v] : rows)
      if (!finite3(v))
        throw std::runtime_error(
            fmt::format("{}: non-finite {} ({}, {}, {})", grain_name(p, k), name, v[0], v[1], v[2]));
  }
  std::vector<int> sorted_ids = p.ids;
  std::sort(sorted_ids.begin(), sorted_ids.end());
  const auto dup = std::adjacent_find(sorted_ids.begin(), sorted_ids.end());
  if (dup != sorted_ids.end()) throw std::runtime_error(fmt::format("duplicate grain id {}", *dup));

  for (const WallScalar& f : wall_scalars)
    if (!std::isfinite(p.walls.*f.member))
      throw std::runtime_error(fmt::format("walls: non-finite {} = {}", f.name, p.walls.*f.member));
  for (const WallVector& f : wall_vectors)
    if (!finite3(p.walls.*f.member)) throw std::runtime_error(fmt::format("walls: non-finite {}", f.name));

  auto known = [&](int id) { return std::binary_search(sorted_ids.begin(), sorted_ids.end(), id); };
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(p.contacts.size());
  for (std::size_t c = 0; c < p.contacts.size(); ++c) {
    const ContactHistoryEntry& e = p.contacts[c];
    if (!known(e.id_a) || !known(e.id_b))
      throw std::runtime_error(fmt::format("contact {}: pair ({}, {}) names grain id {}, which is not in /grains/id", c,
                                           e.id_a, e.id_b, known(e.id_a) ? e.id_b : e.id_a));
    if (!(e.id_a < e.id_b))
      throw std::runtime_error(
          fmt::format("contact {}: pair ({}, {}) must have the lower id first", c, e.id_a, e.id_b));
    if (!finite3(e.shear)) throw std::runtime_error(fmt::format("contact {}: non-finite shear", c));
    pairs.emplace_back(e.id_a, e.id_b);
  }
  std::sort(pairs.begin(), pairs.end());
  const auto dup_pair = std::adjacent_find(pairs.begin(), pairs.end());
  if (dup_pair != pairs.end())
    throw std::runtime_error(fmt::format("duplicate contact pair ({}, {})", dup_pair->first, dup_pair->second));
}

// ---- writing ---------------------------------------------------------------------------

// An array attribute (count values; count = 0: a scalar), beside the scalar one of h5_scalar.hpp.
using h5::write_double_attribute;
void write_double_attribute(hid_t owner, const std::string& name, const double* values, hsize_t count,
                            const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  const H5Dataspace space = count == 0
                                ? scalar_space(what)
                                : h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", what);
  auto attr = h5_take<H5Attribute>(
      H5Acreate2(owner, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2", what);
  h5_check(H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, values), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}
H5Group create_group(hid_t file, const char* name) {
  return h5_take<H5Group>(H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", name);
}

// A dataset [rows, width] (width 0: [rows]) filled by row(k, out) for k < rows, with its
// `unit` (src/h5/units.hpp) and, for a vector (`vector`: width 3, x y z), its `components`.
template <class T, class Row>
void write_rows(hid_t group, const std::string& group_name, const char* name, std::size_t rows, hsize_t width,
                const char* unit, bool vector, Row row) {
  const std::string object = group_name + "/" + name;
  std::vector<hsize_t> shape;
  if (width > 0) shape.push_back(width);
  const auto chunk = static_cast<hsize_t>(std::clamp<std::size_t>(rows, 1, 1u << 16));
  AppendableDataset<T> dataset(group, name, shape, chunk, object);
  h5::write_unit_attribute(dataset.id(), unit, object);
  if (vector) h5::write_components_attribute(dataset.id(), 3, object);
  std::vector<T> buffer(std::max<hsize_t>(width, 1));
  for (std::size_t k = 0; k < rows; ++k) {
    row(k, buffer.data());
    dataset.push(static_cast<const T*>(buffer.data()));
    if (dataset.buffered_rows() >= chunk) dataset.write_buffered();
  }
  dataset.write_buffered();
}

void copy3(const double* v, double* out) { std::copy(v, v + 3, out); }

// The packing layout below `base` ("" for the root of a packing file, "/packing" in a
// checkpoint) of the open file `file`; the group `base` is created unless it is the root.
void write_layout(hid_t file, const std::string& base, const PackingData& p) {
  H5Group base_group;
  if (!base.empty()) base_group = create_group(file, base.c_str());
  const hid_t root = base.empty() ? file : base_group.get();
  const std::string root_name = base.empty() ? "/" : base;
  const std::string grains_name = base + "/grains", walls_name = base + "/walls", contacts_name = base + "/contacts";
  write_fixed_string_attribute(root, "format", packing_format, root_name);
  write_int_attribute(root, "format_version", packing_format_version, root_name);
  write_double_attribute(root, "L", p.L, root_name);
  write_double_attribute(root, "density", p.density, root_name);
  write_double_attribute(root, "top_mass", p.top_mass, root_name);
  write_fixed_string_attribute(root, "tremor_version", version_string, root_name);
  write_fixed_string_attribute(root, "run_id", p.run_id, root_name);
  write_fixed_string_attribute(root, "scene_hash", p.scene_hash, root_name);
  {
    const H5Group grains = create_group(root, grains_name.c_str());
    const hid_t g = grains.get();
    const std::size_t n = p.grains.size();
    write_rows<std::int32_t>(g, grains_name, "id", n, 0, "1", false,
                             [&](std::size_t k, std::int32_t* o) { *o = p.ids[k]; });
    write_rows<std::int32_t>(g, grains_name, "type", n, 0, "1", false,
                             [&](std::size_t k, std::int32_t* o) { *o = p.grains[k].type; });
    write_rows<double>(g, grains_name, "radius", n, 0, "d", false,
                       [&](std::size_t k, double* o) { *o = p.grains[k].radius; });
    write_rows<double>(g, grains_name, "mass", n, 0, "rho d+3", false,
                       [&](std::size_t k, double* o) { *o = p.grains[k].mass; });
    write_rows<double>(g, grains_name, "position", n, 3, "d", true,
                       [&](std::size_t k, double* o) { copy3(p.grains[k].position, o); });
    write_rows<double>(g, grains_name, "velocity", n, 3, "d tau-1", true,
                       [&](std::size_t k, double* o) { copy3(p.grains[k].velocity, o); });
    write_rows<double>(g, grains_name, "omega", n, 3, "tau-1", true,
                       [&](std::size_t k, double* o) { copy3(p.grains[k].omega, o); });
    write_rows<double>(g, grains_name, "force", n, 3, "kn d", true,
                       [&](std::size_t k, double* o) { copy3(p.force[k].data(), o); });
    write_rows<double>(g, grains_name, "torque", n, 3, "kn d+2", true,
                       [&](std::size_t k, double* o) { copy3(p.torque[k].data(), o); });
  }
  {
    const H5Group walls = create_group(root, walls_name.c_str());
    for (const WallScalar& f : wall_scalars) write_double_attribute(walls.get(), f.name, p.walls.*f.member, walls_name);
    for (const WallVector& f : wall_vectors)
      write_double_attribute(walls.get(), f.name, p.walls.*f.member, 3, walls_name);
  }
  {
    const H5Group contacts = create_group(root, contacts_name.c_str());
    const hid_t c = contacts.get();
    const std::size_t m = p.contacts.size();
    write_rows<std::int32_t>(c, contacts_name, "pair", m, 2, "1", false, [&](std::size_t k, std::int32_t* o) {
      o[0] = p.contacts[k].id_a;
      o[1] = p.contacts[k].id_b;
    });
    write_rows<double>(c, contacts_name, "shear", m, 3, "d", true,
                       [&](std::size_t k, double* o) { copy3(p.contacts[k].shear, o); });
  }
}

void write_file(const std::string& file_path, const PackingData& p) {
  const H5PropertyList access = checksummed_file_access("the file");
  auto file =
      h5_take<H5File>(H5Fcreate(file_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), "H5Fcreate", "the file");
  const SpaceGuard space(file.get(), file_path);  // room on disk before each write (src/h5/space.hpp)
  write_layout(file.get(), "", p);
  h5_check(close_trimmed(file, file_path), "H5Fclose", "the file");
}

// ---- reading ---------------------------------------------------------------------------

// Opens attribute `name` of `owner` (named `object`), checking that it exists.
H5Attribute open_attribute(hid_t owner, const char* name, const std::string& object) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const htri_t exists = H5Aexists(owner, name);
  h5_check(exists, "H5Aexists", what);
  if (exists == 0) throw std::runtime_error("missing " + what);
  return h5_take<H5Attribute>(H5Aopen(owner, name, H5P_DEFAULT), "H5Aopen", what);
}

// The class (integer, float, string, ...) of an attribute's (H5Aget_type) or a dataset's
// (H5Dget_type) element type.
H5T_class_t type_class(hid_t object, hid_t (*get_type)(hid_t), const std::string& what) {
  const auto type = h5_take<H5Datatype>(get_type(object), "H5Aget_type/H5Dget_type", what);
  return H5Tget_class(type.get());
}

hssize_t attribute_elements(hid_t attr, const std::string& what) {
  const auto space = h5_take<H5Dataspace>(H5Aget_space(attr), "H5Aget_space", what);
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if (count < 0) throw_hdf5_error("H5Sget_simple_extent_npoints", what);
  return count;
}

// `count` float64 values (1: a scalar attribute, 3: a [3] attribute).
void read_double_attribute(hid_t owner, const char* name, const std::string& object, double* out, hssize_t count) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const H5Attribute attr = open_attribute(owner, name, object);
  const H5T_class_t cls = type_class(attr.get(), H5Aget_type, what);
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) throw std::runtime_error(what + " is not a number");
  const hssize_t got = attribute_elements(attr.get(), what);
  if (got != count) throw std::runtime_error(fmt::format("{} has {} values, expected {}", what, got, count));
  h5_check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, out), "H5Aread", what);
}
double read_double_attribute(hid_t owner, const char* name, const std::string& object) {
  double value = 0;
  read_double_attribute(owner, name, object, &value, 1);
  return value;
}

std::int64_t read_int_attribute(hid_t owner, const char* name, const std::string& object) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const H5Attribute attr = open_attribute(owner, name, object);
  if (type_class(attr.get(), H5Aget_type, what) != H5T_INTEGER) throw std::runtime_error(what + " is not an integer");
  if (attribute_elements(attr.get(), what) != 1) throw std::runtime_error(what + " is not a scalar");
  std::int64_t value = 0;
  h5_check(H5Aread(attr.get(), H5T_NATIVE_INT64, &value), "H5Aread", what);
  return value;
}

// A scalar string attribute, variable- or fixed-length.
std::string read_string_attribute(hid_t owner, const char* name, const std::string& object) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const H5Attribute attr = open_attribute(owner, name, object);
  const auto file_type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", what);
  if (H5Tget_class(file_type.get()) != H5T_STRING) throw std::runtime_error(what + " is not a string");
  if (attribute_elements(attr.get(), what) != 1) throw std::runtime_error(what + " is not a scalar");
  const htri_t variable = H5Tis_variable_str(file_type.get());
  h5_check(variable, "H5Tis_variable_str", what);
  if (variable > 0) {
    const H5Datatype memory = utf8_string_type(what);
    char* text = nullptr;
    h5_check(H5Aread(attr.get(), memory.get(), &text), "H5Aread", what);
    std::string value = text != nullptr ? text : "";
    H5free_memory(text);
    return value;
  }
  const std::size_t size = H5Tget_size(file_type.get());
  auto memory = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", what);
  h5_check(H5Tset_size(memory.get(), size + 1), "H5Tset_size", what);
  h5_check(H5Tset_cset(memory.get(), H5Tget_cset(file_type.get())), "H5Tset_cset", what);  // HDF5 converts no cset
  std::vector<char> buffer(size + 1, '\0');
  h5_check(H5Aread(attr.get(), memory.get(), buffer.data()), "H5Aread", what);
  return std::string(buffer.data());
}

H5Group open_group(hid_t file, const char* name) {
  const htri_t exists = H5Lexists(file, name, H5P_DEFAULT);
  h5_check(exists, "H5Lexists", name);
  if (exists == 0) throw std::runtime_error(fmt::format("missing group {}", name));
  return h5_take<H5Group>(H5Gopen2(file, name, H5P_DEFAULT), "H5Gopen2", name);
}

// Dataset `name` of `group`: shape [rows] (width 0) or [rows][width], numeric of T's class.
// With `rows_of` given, the dataset must have `rows` rows (those of the dataset `rows_of`),
// checked before its storage or values are looked at.
template <class T>
std::vector<T> read_rows(hid_t group, const std::string& group_name, const char* name, hsize_t width, hsize_t& rows,
                         const std::string& rows_of = "") {
  const std::string object = group_name + "/" + name;
  const htri_t exists = H5Lexists(group, name, H5P_DEFAULT);
  h5_check(exists, "H5Lexists", object);
  if (exists == 0) throw std::runtime_error("missing dataset " + object);
  const auto dataset = h5_take<H5Dataset>(H5Dopen2(group, name, H5P_DEFAULT), "H5Dopen2", object);
  const H5T_class_t expected = std::is_integral_v<T> ? H5T_INTEGER : H5T_FLOAT;
  if (type_class(dataset.get(), H5Dget_type, object) != expected)
    throw std::runtime_error(
        fmt::format("{} is not {}", object, std::is_integral_v<T> ? "an integer dataset" : "a floating-point dataset"));
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", object);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw_hdf5_error("H5Sget_simple_extent_ndims", object);
  const int want_rank = width > 0 ? 2 : 1;
  hsize_t dims[2] = {0, 0};
  if (rank == 1 || rank == 2)
    h5_check(H5Sget_simple_extent_dims(space.get(), dims, nullptr), "H5Sget_simple_extent_dims", object);
  if (rank != want_rank || (width > 0 && dims[1] != width)) {
    const std::string want = width > 0 ? fmt::format("[n][{}]", width) : std::string("[n]");
    const std::string got = rank == 2   ? fmt::format("shape [{}][{}]", dims[0], dims[1])
                            : rank == 1 ? fmt::format("shape [{}]", dims[0])
                                        : fmt::format("rank {}", rank);
    throw std::runtime_error(fmt::format("{} has {}, expected {}", object, got, want));
  }
  if (!rows_of.empty() && dims[0] != rows)
    throw std::runtime_error(
        fmt::format("inconsistent shapes: {}/{} has {} rows, {} has {}", group_name, name, dims[0], rows_of, rows));
  rows = dims[0];
  const auto count = static_cast<std::size_t>(checked_element_count(dataset.get(), object));
  if constexpr (std::is_same_v<T, std::int32_t>) {
    // Read as int64 and check the range: HDF5 would clamp a wider value to int32 silently.
    std::vector<std::int64_t> wide(count);
    if (count > 0)
      h5_check(H5Dread(dataset.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, wide.data()), "H5Dread", object);
    std::vector<T> values(count);
    for (std::size_t k = 0; k < count; ++k) {
      if (wide[k] < INT32_MIN || wide[k] > INT32_MAX)
        throw std::runtime_error(
            fmt::format("{}: value {} (element {}) is outside the int32 range", object, wide[k], k));
      values[k] = static_cast<T>(wide[k]);
    }
    return values;
  } else {
    std::vector<T> values(count);
    if (count > 0)
      h5_check(H5Dread(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dread",
               object);
    return values;
  }
}

void open_checked(const std::string& path, H5File& file) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw std::runtime_error("no such file");
  if (!fs::is_regular_file(status)) throw std::runtime_error("not a regular file");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) throw std::runtime_error("not an HDF5 file");
  h5_check(is_hdf5, "H5Fis_hdf5", "the file");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) {
    std::string detail = hdf5_error_message();
    static_cast<void>(H5Eclear2(H5E_DEFAULT));
    throw std::runtime_error("cannot be opened (damaged or truncated HDF5 file?)" +
                             (detail.empty() ? std::string() : ": " + detail));
  }
  file = H5File(id);
}

// The packing layout below `base` ("" or "/packing", as write_layout), not yet validated.
PackingData read_layout(hid_t file, const std::string& base) {
  H5Group base_group;
  if (!base.empty()) base_group = open_group(file, base.c_str());
  const hid_t root = base.empty() ? file : base_group.get();
  const std::string root_name = base.empty() ? "/" : base;
  const std::string grains_name = base + "/grains", walls_name = base + "/walls", contacts_name = base + "/contacts";
  PackingData p;
  const std::string format = read_string_attribute(root, "format", root_name);
  if (format != packing_format)
    throw std::runtime_error(
        fmt::format("format attribute is \"{}\", expected \"{}\" (not a packing file)", format, packing_format));
  const std::int64_t version = read_int_attribute(root, "format_version", root_name);
  if (version < oldest_packing_format_version || version > packing_format_version)
    throw std::runtime_error(fmt::format("format_version {} is not supported (this Tremor reads versions {} to {})",
                                         version, oldest_packing_format_version, packing_format_version));
  p.format_version = version;
  if (version >= 2) {
    p.run_id = read_string_attribute(root, "run_id", root_name);
    p.scene_hash = read_string_attribute(root, "scene_hash", root_name);
  }
  p.L = read_double_attribute(root, "L", root_name);
  p.density = read_double_attribute(root, "density", root_name);
  p.top_mass = read_double_attribute(root, "top_mass", root_name);
  p.tremor_version = read_string_attribute(root, "tremor_version", root_name);
  {
    const H5Group grains = open_group(root, grains_name.c_str());
    const hid_t g = grains.get();
    hsize_t n = 0;
    const auto id = read_rows<std::int32_t>(g, grains_name, "id", 0, n);
    const std::string of = grains_name + "/id";
    const auto type = read_rows<std::int32_t>(g, grains_name, "type", 0, n, of);
    const auto radius = read_rows<double>(g, grains_name, "radius", 0, n, of);
    const auto mass = read_rows<double>(g, grains_name, "mass", 0, n, of);
    const auto position = read_rows<double>(g, grains_name, "position", 3, n, of);
    const auto velocity = read_rows<double>(g, grains_name, "velocity", 3, n, of);
    const auto omega = read_rows<double>(g, grains_name, "omega", 3, n, of);
    const auto force = read_rows<double>(g, grains_name, "force", 3, n, of);
    const auto torque = read_rows<double>(g, grains_name, "torque", 3, n, of);
    const auto count = static_cast<std::size_t>(n);
    p.grains.resize(count);
    p.ids.assign(id.begin(), id.end());
    p.force.resize(count);
    p.torque.resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      HostGrain& h = p.grains[k];
      h.type = type[k];
      h.radius = radius[k];
      h.mass = mass[k];
      for (std::size_t a = 0; a < 3; ++a) {
        h.position[a] = position[3 * k + a];
        h.velocity[a] = velocity[3 * k + a];
        h.omega[a] = omega[3 * k + a];
        p.force[k][a] = force[3 * k + a];
        p.torque[k][a] = torque[3 * k + a];
      }
    }
  }
  {
    const H5Group walls = open_group(root, walls_name.c_str());
    for (const WallScalar& f : wall_scalars) p.walls.*f.member = read_double_attribute(walls.get(), f.name, walls_name);
    for (const WallVector& f : wall_vectors)
      read_double_attribute(walls.get(), f.name, walls_name, p.walls.*f.member, 3);
  }
  {
    const H5Group contacts = open_group(root, contacts_name.c_str());
    hsize_t m = 0;
    const auto pair = read_rows<std::int32_t>(contacts.get(), contacts_name, "pair", 2, m);
    const auto shear = read_rows<double>(contacts.get(), contacts_name, "shear", 3, m, contacts_name + "/pair");
    p.contacts.resize(static_cast<std::size_t>(m));
    for (std::size_t k = 0; k < p.contacts.size(); ++k) {
      ContactHistoryEntry& e = p.contacts[k];
      e.id_a = pair[2 * k];
      e.id_b = pair[2 * k + 1];
      for (std::size_t a = 0; a < 3; ++a) e.shear[a] = shear[3 * k + a];
    }
  }
  return p;
}

// Reading only (a running simulation may write a state that the run-time checks catch):
// the walls in order and every grain near the cell. A grain far outside it would stretch
// the neighbour grid of the run that loads the file to absurd sizes.
void validate_geometry(const PackingData& p) {
  const WallState& w = p.walls;
  if (!(w.z_top > w.z_bottom))
    throw std::runtime_error(fmt::format("walls: z_top = {} is not above z_bottom = {}", w.z_top, w.z_bottom));
  const double gap = w.z_top - w.z_bottom;
  for (std::size_t k = 0; k < p.grains.size(); ++k) {
    const double* x = p.grains[k].position;
    const bool inside = x[0] >= -p.L && x[0] <= 2 * p.L && x[1] >= -p.L && x[1] <= 2 * p.L &&
                        x[2] >= w.z_bottom - gap && x[2] <= w.z_top + gap;
    if (!inside)
      throw std::runtime_error(
          fmt::format("{}: position ({}, {}, {}) is outside the cell (x and y in [-L, 2L] = "
                      "[{}, {}], z within one gap of the walls, [{}, {}])",
                      grain_name(p, k), x[0], x[1], x[2], -p.L, 2 * p.L, w.z_bottom - gap, w.z_top + gap));
  }
}

PackingData read_file(const std::string& path) {
  H5File file;
  open_checked(path, file);
  PackingData p = read_layout(file.get(), "");
  h5_check(file.close(), "H5Fclose", "the file");
  validate(p);
  validate_geometry(p);
  return p;
}

}  // namespace

bool contact_entry_less(const ContactHistoryEntry& a, const ContactHistoryEntry& b) {
  return a.id_a != b.id_a ? a.id_a < b.id_a : a.id_b < b.id_b;
}

void write_packing(const std::string& path, const PackingData& packing) {
  disable_hdf5_error_printing();
  files::write_atomically(path, "packing", [&](const std::string& tmp) {
    validate(packing);
    write_file(tmp, packing);
  });
}

PackingData read_packing(const std::string& path) {
  disable_hdf5_error_printing();
  try {
    return read_file(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("packing file '{}': {}", path, e.what()));
  }
}

void write_packing_group(std::int64_t file_id, const std::string& group, const PackingData& packing) {
  disable_hdf5_error_printing();
  if (group.empty() || group.front() != '/' || group == "/")
    throw std::invalid_argument("write_packing_group: the group must be an absolute path below the root");
  validate(packing);
  write_layout(static_cast<hid_t>(file_id), group, packing);
}

PackingData read_packing_group(std::int64_t file_id, const std::string& group) {
  disable_hdf5_error_printing();
  if (group.empty() || group.front() != '/' || group == "/")
    throw std::invalid_argument("read_packing_group: the group must be an absolute path below the root");
  PackingData p = read_layout(static_cast<hid_t>(file_id), group);
  validate(p);
  validate_geometry(p);
  return p;
}

HostScene packing_scene(const PackingData& packing, const SystemParams& params) {
  HostScene scene;
  scene.grains = packing.grains;
  scene.params = params;
  scene.walls = packing.walls;
  scene.density = packing.density;
  return scene;
}

std::vector<ContactHistoryEntry> scene_contact_history(const PackingData& packing) {
  std::vector<std::pair<int, int>> index_of;  // (file id, scene id = row)
  index_of.reserve(packing.ids.size());
  for (std::size_t k = 0; k < packing.ids.size(); ++k) index_of.emplace_back(packing.ids[k], static_cast<int>(k));
  std::sort(index_of.begin(), index_of.end());
  auto scene_id = [&](int id) {
    const auto it = std::lower_bound(index_of.begin(), index_of.end(), std::make_pair(id, -1));
    if (it == index_of.end() || it->first != id)
      throw std::invalid_argument(fmt::format("scene_contact_history: unknown grain id {}", id));
    return it->second;
  };
  std::vector<ContactHistoryEntry> out;
  out.reserve(packing.contacts.size());
  for (const ContactHistoryEntry& e : packing.contacts) {
    ContactHistoryEntry s = e;
    s.id_a = scene_id(e.id_a);
    s.id_b = scene_id(e.id_b);
    if (s.id_a > s.id_b) {  // the history of b relative to a is the opposite of a's
      std::swap(s.id_a, s.id_b);
      for (double& h : s.shear) h = -h;
    }
    out.push_back(s);
  }
  std::sort(out.begin(), out.end(), contact_entry_less);
  return out;
}

}  // namespace tremor
