// checkpoint.h5 reader and writer, and the reopened appendable datasets of a resumed
// run.h5; the layout is documented in docs/output.md ("Checkpoints: checkpoint.h5").
#include "src/io/checkpoint.hpp"
#include "src/files/atomic_write.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

#include <fmt/format.h>
#include <openssl/evp.h>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/read.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"
#include "tremor/version.hpp"

namespace tremor {

static_assert(std::is_same_v<hid_t, std::int64_t>, "checkpoint code passes HDF5 identifiers as int64");
static_assert(std::is_same_v<hsize_t, unsigned long long>, "ReopenedDataset::Extents must be std::vector<hsize_t>");

namespace {

using namespace h5;
namespace fs = std::filesystem;

constexpr const char* checkpoint_format = "tremor-checkpoint";
// 2: /layers@layer_offset, /@shear_start_gap; 3: the checksummed format (src/h5/scalar.hpp), run_id
// and scene_hash. Version 2 is still read (a run checkpointed before is resumed, unverified).
constexpr std::int64_t checkpoint_format_version = 3;
constexpr std::int64_t oldest_checkpoint_format_version = 2;
constexpr const char* packing_group = "/packing";

// ---- small attribute and dataset helpers --------------------------------------------

bool link_exists(hid_t file, const std::string& path) {
  // H5Lexists fails, rather than answering 0, when an intermediate group is missing.
  if (path == "/") return true;
  std::string prefix;
  std::size_t from = 1;
  while (from <= path.size()) {
    const std::size_t slash = path.find('/', from);
    prefix = path.substr(0, slash);
    const htri_t exists = H5Lexists(file, prefix.c_str(), H5P_DEFAULT);
    h5_check(exists, "H5Lexists", prefix);
    if (exists == 0) return false;
    if (slash == std::string::npos) break;
    from = slash + 1;
  }
  return true;
}

H5Group create_group(hid_t file, const std::string& path) {
  return h5_take<H5Group>(H5Gcreate2(file, path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", path);
}

// A 1-D dataset of `values` (chunked, like every dataset Tremor writes).
template <class T>
void write_series(hid_t group, const char* name, const std::vector<T>& values, const char* unit,
                  const std::string& object) {
  const auto chunk = static_cast<hsize_t>(std::clamp<std::size_t>(values.size(), 1, 1u << 16));
  AppendableDataset<T> dataset(group, name, {}, chunk, object);
  h5::write_unit_attribute(dataset.id(), unit, object);
  for (const T& v : values) dataset.push(v);
  dataset.write_buffered();
}

template <class T>
std::vector<T> read_series(hid_t file, const std::string& path) {
  if (!link_exists(file, path)) throw std::runtime_error("missing dataset " + path);
  const auto dataset = h5_take<H5Dataset>(H5Dopen2(file, path.c_str(), H5P_DEFAULT), "H5Dopen2", path);
  const auto type = h5_take<H5Datatype>(H5Dget_type(dataset.get()), "H5Dget_type", path);
  const H5T_class_t expected = std::is_integral_v<T> ? H5T_INTEGER : H5T_FLOAT;
  if (H5Tget_class(type.get()) != expected)
    throw std::runtime_error(path + (std::is_integral_v<T> ? " is not an integer dataset" : " is not a float dataset"));
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", path);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) throw std::runtime_error(path + " is not one-dimensional");
  hsize_t n = 0;
  h5_check(H5Sget_simple_extent_dims(space.get(), &n, nullptr), "H5Sget_simple_extent_dims", path);
  static_cast<void>(checked_element_count(dataset.get(), path));
  std::vector<T> values(static_cast<std::size_t>(n));
  if (n > 0)
    h5_check(H5Dread(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dread",
             path);
  return values;
}

}  // namespace

// ---- attribute and string helpers (io::) ---------------------------------------------------

namespace io {

namespace {

H5Attribute open_attribute(hid_t file, const std::string& object, const std::string& name, const std::string& what) {
  if (!link_exists(file, object)) throw std::runtime_error("missing " + (object == "/" ? "root" : object));
  const htri_t exists = H5Aexists_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT);
  h5_check(exists, "H5Aexists_by_name", what);
  if (exists == 0) throw std::runtime_error("missing " + what);
  return h5_take<H5Attribute>(H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                              "H5Aopen_by_name", what);
}

// A scalar attribute of class `cls` (H5T_INTEGER or H5T_FLOAT), read as `memory`.
void read_scalar_attribute(hid_t file, const std::string& object, const std::string& name, H5T_class_t cls,
                           hid_t memory, void* out) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const H5Attribute attr = open_attribute(file, object, name, what);
  const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", what);
  if (H5Tget_class(type.get()) != cls)
    throw std::runtime_error(what + (cls == H5T_INTEGER ? " is not an integer" : " is not a floating-point number"));
  const auto space = h5_take<H5Dataspace>(H5Aget_space(attr.get()), "H5Aget_space", what);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) throw std::runtime_error(what + " is not a scalar");
  h5_check(H5Aread(attr.get(), memory, out), "H5Aread", what);
}

// A scalar variable-length string, attribute (is_attribute) or dataset.
std::string read_vlen_string(hid_t object_id, bool is_attribute, const std::string& what) {
  const auto type = h5_take<H5Datatype>(is_attribute ? H5Aget_type(object_id) : H5Dget_type(object_id),
                                        "H5Aget_type/H5Dget_type", what);
  if (H5Tget_class(type.get()) != H5T_STRING) throw std::runtime_error(what + " is not a string");
  const htri_t variable = H5Tis_variable_str(type.get());
  h5_check(variable, "H5Tis_variable_str", what);
  const auto space = h5_take<H5Dataspace>(is_attribute ? H5Aget_space(object_id) : H5Dget_space(object_id),
                                          "H5Aget_space/H5Dget_space", what);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) throw std::runtime_error(what + " is not a scalar");
  if (variable == 0) {  // fixed length (the checksummed format), NUL-padded
    const std::size_t size = H5Tget_size(type.get());
    const H5Datatype memory = fixed_string_type(size + 1, what);
    h5_check(H5Tset_cset(memory.get(), H5Tget_cset(type.get())), "H5Tset_cset", what);  // HDF5 converts no cset
    std::vector<char> buffer(size + 1, '\0');
    h5_check(is_attribute ? H5Aread(object_id, memory.get(), buffer.data())
                          : H5Dread(object_id, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()),
             "H5Aread/H5Dread", what);
    return std::string(buffer.data(), ::strnlen(buffer.data(), size));
  }
  const H5Datatype memory = utf8_string_type(what);
  char* text = nullptr;
  h5_check(is_attribute ? H5Aread(object_id, memory.get(), &text)
                        : H5Dread(object_id, memory.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &text),
           "H5Aread/H5Dread", what);
  std::string value = text != nullptr ? text : "";
  H5free_memory(text);
  return value;
}

}  // namespace

std::int64_t read_int_attribute(std::int64_t file, const std::string& object, const std::string& name) {
  std::int64_t value = 0;
  read_scalar_attribute(file, object, name, H5T_INTEGER, H5T_NATIVE_INT64, &value);
  return value;
}

double read_double_attribute(std::int64_t file, const std::string& object, const std::string& name) {
  double value = 0;
  read_scalar_attribute(file, object, name, H5T_FLOAT, H5T_NATIVE_DOUBLE, &value);
  return value;
}

std::string read_string_attribute(std::int64_t file, const std::string& object, const std::string& name) {
  const std::string what = fmt::format("attribute '{}' of {}", name, object);
  const H5Attribute attr = open_attribute(file, object, name, what);
  return read_vlen_string(attr.get(), true, what);
}

std::string read_string_dataset(std::int64_t file, const std::string& path) {
  if (!link_exists(file, path)) throw std::runtime_error("missing dataset " + path);
  const auto dataset = h5_take<H5Dataset>(H5Dopen2(file, path.c_str(), H5P_DEFAULT), "H5Dopen2", path);
  return read_vlen_string(dataset.get(), false, path);
}

std::int64_t open_existing_file(const std::string& path, bool writable) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw std::runtime_error("no such file");
  if (!fs::is_regular_file(status)) throw std::runtime_error("not a regular file");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) throw std::runtime_error("not an HDF5 file");
  if (is_hdf5 < 0) {
    const std::string detail = hdf5_error_message();
    static_cast<void>(H5Eclear2(H5E_DEFAULT));
    throw std::runtime_error("cannot be read (damaged or truncated HDF5 file?)" +
                             (detail.empty() ? std::string() : ": " + detail));
  }
  const hid_t id = H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) {
    const std::string detail = hdf5_error_message();
    static_cast<void>(H5Eclear2(H5E_DEFAULT));
    throw std::runtime_error("cannot be opened (damaged or truncated HDF5 file?)" +
                             (detail.empty() ? std::string() : ": " + detail));
  }
  return id;
}

}  // namespace io

namespace {

using io::read_double_attribute;
using io::read_int_attribute;
using io::read_string_attribute;

// ---- validation --------------------------------------------------------------------------

void require_count(const char* name, std::int64_t value) {
  if (value < 0) throw std::runtime_error(fmt::format("{} = {} is negative", name, value));
}

void validate(const CheckpointData& c) {
  if (c.config_toml.empty()) throw std::runtime_error("the configuration text is empty");
  for (const auto& [name, value] : {std::pair<const char*, std::int64_t>{"shear_steps_done", c.shear_steps_done},
                                    {"shear_steps_total", c.shear_steps_total},
                                    {"preparation_steps", c.preparation_steps},
                                    {"simulation_step", c.simulation_step},
                                    {"neighbor_rebuilds", c.neighbor_rebuilds},
                                    {"threads", c.threads},
                                    {"thermo_rows", c.thermo_rows},
                                    {"observable_samples", c.observable_samples},
                                    {"snapshots", c.snapshots},
                                    {"contact_frames", c.contact_frames}})
    require_count(name, value);
  if (c.shear_steps_done > c.shear_steps_total)
    throw std::runtime_error(
        fmt::format("shear_steps_done = {} exceeds shear_steps_total = {}", c.shear_steps_done, c.shear_steps_total));
  if (c.simulation_step < c.shear_steps_done)
    throw std::runtime_error(
        fmt::format("simulation_step = {} is below shear_steps_done = {}", c.simulation_step, c.shear_steps_done));
  const auto snapshots = static_cast<std::size_t>(c.snapshots);
  if (c.snapshot_steps.size() != snapshots || c.snapshot_times.size() != snapshots)
    throw std::runtime_error(fmt::format("inconsistent shapes: snapshots = {}, but {} snapshot steps and {} times",
                                         c.snapshots, c.snapshot_steps.size(), c.snapshot_times.size()));
  for (std::size_t k = 0; k < snapshots; ++k) {
    if (k > 0 && !(c.snapshot_steps[k] > c.snapshot_steps[k - 1]))
      throw std::runtime_error(fmt::format("snapshot steps are not increasing at snapshot {}", k));
    if (!std::isfinite(c.snapshot_times[k]) || (k > 0 && !(c.snapshot_times[k] >= c.snapshot_times[k - 1])))
      throw std::runtime_error(fmt::format("snapshot times are not finite and non-decreasing at snapshot {}", k));
  }
  const LayerGeometry& g = c.geometry;
  if (!(g.layers >= 1) || !(g.h > 0) || !(g.area > 0) || !std::isfinite(g.z0) || !std::isfinite(g.h) ||
      !std::isfinite(g.offset) || !std::isfinite(g.area))
    throw std::runtime_error(
        fmt::format("bad layer geometry: z0 = {}, layer_thickness = {}, k_min = {}, layers = {}, "
                    "area = {}",
                    g.z0, g.h, g.k_min, g.layers, g.area));
}

// ---- writing -----------------------------------------------------------------------------

void write_file(const std::string& path, const CheckpointData& c) {
  const H5PropertyList access = checksummed_file_access("the file");
  auto file =
      h5_take<H5File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), "H5Fcreate", "the file");
  SpaceGuard space(file.get(), path);  // room on disk before each write: a full disk is refused before HDF5 writes
  space.reserve(c.config_toml.size());
  const hid_t root = file.get();
  write_fixed_string_attribute(root, "format", checkpoint_format, "/");
  write_int_attribute(root, "format_version", checkpoint_format_version, "/");
  write_fixed_string_attribute(root, "tremor_version", version_string, "/");
  write_fixed_string_attribute(root, "backend", c.backend, "/");
  write_fixed_string_attribute(root, "run_id", c.run_id, "/");
  write_fixed_string_attribute(root, "scene_hash", scene_hash_of(c.config_toml), "/");
  write_int_attribute(root, "threads", c.threads, "/");
  write_fixed_string_attribute(root, "kernels", c.kernels, "/");
  write_int_attribute(root, "shear_steps_done", c.shear_steps_done, "/");
  write_int_attribute(root, "shear_steps_total", c.shear_steps_total, "/");
  write_int_attribute(root, "preparation_steps", c.preparation_steps, "/");
  write_int_attribute(root, "simulation_step", c.simulation_step, "/");
  write_int_attribute(root, "neighbor_rebuilds", c.neighbor_rebuilds, "/");
  write_double_attribute(root, "shear_start_gap", c.shear_start_gap, "/");
  {
    const H5Group config = create_group(root, "/config");
    write_fixed_string_dataset(config.get(), "toml", c.config_toml, "/config/toml");
  }
  {
    const H5Group run = create_group(root, "/run_file");
    write_int_attribute(run.get(), "thermo_rows", c.thermo_rows, "/run_file");
    write_int_attribute(run.get(), "observable_samples", c.observable_samples, "/run_file");
    write_int_attribute(run.get(), "snapshots", c.snapshots, "/run_file");
    write_int_attribute(run.get(), "contact_frames", c.contact_frames, "/run_file");
    write_series<std::int64_t>(run.get(), "snapshot_step", c.snapshot_steps, "1", "/run_file/snapshot_step");
    write_series<double>(run.get(), "snapshot_time", c.snapshot_times, "tau", "/run_file/snapshot_time");
  }
  {
    const H5Group layers = create_group(root, "/layers");
    const LayerGeometry& g = c.geometry;
    write_double_attribute(layers.get(), "z0", g.z0, "/layers");
    write_double_attribute(layers.get(), "layer_thickness", g.h, "/layers");
    write_double_attribute(layers.get(), "layer_offset", g.offset, "/layers");
    write_int_attribute(layers.get(), "k_min", g.k_min, "/layers");
    write_int_attribute(layers.get(), "layers", g.layers, "/layers");
    write_double_attribute(layers.get(), "area", g.area, "/layers");
  }
  write_packing_group(root, packing_group, c.packing);
  h5_check(close_trimmed(file, path), "H5Fclose", "the file");
}

// ---- reading -----------------------------------------------------------------------------

CheckpointData read_file(const std::string& path) {
  H5File file(io::open_existing_file(path, false));
  const hid_t root = file.get();
  CheckpointData c;
  const std::string format = read_string_attribute(root, "/", "format");
  if (format != checkpoint_format)
    throw std::runtime_error(
        fmt::format("format attribute is \"{}\", expected \"{}\" (not a checkpoint)", format, checkpoint_format));
  const std::int64_t version = read_int_attribute(root, "/", "format_version");
  if (version < oldest_checkpoint_format_version || version > checkpoint_format_version)
    throw std::runtime_error(fmt::format("format_version {} is not supported (this Tremor reads versions {} to {})",
                                         version, oldest_checkpoint_format_version, checkpoint_format_version));
  c.format_version = version;
  c.tremor_version = read_string_attribute(root, "/", "tremor_version");
  if (version >= 3) {
    c.run_id = read_string_attribute(root, "/", "run_id");
    c.scene_hash = read_string_attribute(root, "/", "scene_hash");
  }
  c.backend = read_string_attribute(root, "/", "backend");
  c.threads = read_int_attribute(root, "/", "threads");
  // Files written before the kernel sets had one, the host-tuned.
  const htri_t has_kernels = H5Aexists(root, "kernels");
  h5_check(has_kernels, "H5Aexists", "/");
  c.kernels = has_kernels > 0 ? read_string_attribute(root, "/", "kernels") : std::string("host");
  if (c.kernels != "host" && c.kernels != "portable")
    throw std::runtime_error(
        fmt::format("attribute kernels of / is \"{}\", expected \"host\" or \"portable\"", c.kernels));
  c.shear_steps_done = read_int_attribute(root, "/", "shear_steps_done");
  c.shear_steps_total = read_int_attribute(root, "/", "shear_steps_total");
  c.preparation_steps = read_int_attribute(root, "/", "preparation_steps");
  c.simulation_step = read_int_attribute(root, "/", "simulation_step");
  c.neighbor_rebuilds = read_int_attribute(root, "/", "neighbor_rebuilds");
  c.shear_start_gap = read_double_attribute(root, "/", "shear_start_gap");
  if (!(c.shear_start_gap > 0) || !std::isfinite(c.shear_start_gap))
    throw std::runtime_error(fmt::format("attribute shear_start_gap = {} of / must be > 0", c.shear_start_gap));
  c.config_toml = io::read_string_dataset(root, "/config/toml");
  {
    c.thermo_rows = read_int_attribute(root, "/run_file", "thermo_rows");
    c.observable_samples = read_int_attribute(root, "/run_file", "observable_samples");
    c.snapshots = read_int_attribute(root, "/run_file", "snapshots");
    // Checkpoints written before output.contacts_every have none.
    const htri_t frames = H5Aexists_by_name(root, "/run_file", "contact_frames", H5P_DEFAULT);
    h5_check(frames, "H5Aexists_by_name", "attribute 'contact_frames' of /run_file");
    c.contact_frames = frames > 0 ? read_int_attribute(root, "/run_file", "contact_frames") : 0;
    c.snapshot_steps = read_series<std::int64_t>(root, "/run_file/snapshot_step");
    c.snapshot_times = read_series<double>(root, "/run_file/snapshot_time");
  }
  {
    LayerGeometry& g = c.geometry;
    g.z0 = read_double_attribute(root, "/layers", "z0");
    g.h = read_double_attribute(root, "/layers", "layer_thickness");
    g.offset = read_double_attribute(root, "/layers", "layer_offset");
    const std::int64_t k_min = read_int_attribute(root, "/layers", "k_min");
    const std::int64_t count = read_int_attribute(root, "/layers", "layers");
    constexpr std::int64_t int_max = std::numeric_limits<int>::max();
    if (k_min < -int_max || k_min > int_max || count < 1 || count > int_max)
      throw std::runtime_error(fmt::format("/layers: k_min = {} or layers = {} out of range", k_min, count));
    g.k_min = static_cast<int>(k_min);
    g.layers = static_cast<int>(count);
    g.area = read_double_attribute(root, "/layers", "area");
  }
  c.packing = read_packing_group(root, packing_group);
  validate(c);
  if (version >= 3 && scene_hash_of(c.config_toml) != c.scene_hash)
    throw std::runtime_error("/config/toml is damaged: its SHA-256 is not the scene_hash the file was written with");
  return c;
}

}  // namespace

std::string scene_hash_of(const std::string& config_toml) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(config_toml.data(), config_toml.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 of the configuration failed (OpenSSL)");
  std::string hex;
  for (unsigned int k = 0; k < length; ++k) hex += fmt::format("{:02x}", digest[k]);
  return hex;
}

std::string new_run_id() {
  std::random_device entropy;
  std::string hex;
  for (int k = 0; k < 4; ++k) hex += fmt::format("{:08x}", static_cast<std::uint32_t>(entropy()));
  return hex;
}

void write_checkpoint(const std::string& path, const CheckpointData& checkpoint) {
  disable_hdf5_error_printing();
  files::write_atomically(path, "checkpoint", [&](const std::string& tmp) {
    validate(checkpoint);
    write_file(tmp, checkpoint);
  });
}

// read(path), with HDF5's own error printing off and any error re-thrown naming the file.
template <class Read>
auto reading_checkpoint(const std::string& path, const Read& read) {
  disable_hdf5_error_printing();
  try {
    return read(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("checkpoint file '{}': {}", path, e.what()));
  }
}

CheckpointData read_checkpoint(const std::string& path) { return reading_checkpoint(path, read_file); }

std::int64_t read_checkpoint_threads(const std::string& path) {
  return reading_checkpoint(path, [](const std::string& p) {
    H5File file(io::open_existing_file(p, false));
    return read_int_attribute(file.get(), "/", "threads");
  });
}

// ---- ReopenedDataset -----------------------------------------------------------------------

namespace io {

template <class T>
ReopenedDataset<T>::ReopenedDataset(std::int64_t file, const std::string& path, const Extents& row_shape,
                                    std::int64_t keep_rows, std::string object)
    : row_shape_(row_shape), object_(std::move(object)) {
  disable_hdf5_error_printing();
  for (const unsigned long long e : row_shape_) row_size_ *= static_cast<std::size_t>(e);
  if (keep_rows < 0) throw std::invalid_argument("negative row count for " + object_);
  if (!link_exists(file, path)) throw std::runtime_error("missing dataset " + object_);
  const hid_t id = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  if (id < 0) throw_hdf5_error("H5Dopen2", object_);
  dataset_ = id;  // the destructor does not run if the constructor throws: close it there
  try {
    const auto type = h5_take<H5Datatype>(H5Dget_type(id), "H5Dget_type", object_);
    const H5T_class_t expected = std::is_integral_v<T> ? H5T_INTEGER : H5T_FLOAT;
    if (H5Tget_class(type.get()) != expected || H5Tget_size(type.get()) != sizeof(T))
      throw std::runtime_error(object_ + " does not have the element type this Tremor writes");
    const auto space = h5_take<H5Dataspace>(H5Dget_space(id), "H5Dget_space", object_);
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) throw_hdf5_error("H5Sget_simple_extent_ndims", object_);
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank)), max_dims(static_cast<std::size_t>(rank));
    if (rank > 0)
      h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), max_dims.data()), "H5Sget_simple_extent_dims",
               object_);
    const auto shape_text = [](auto begin, auto end) {
      std::string text;
      for (auto it = begin; it != end; ++it) text += fmt::format("[{}]", *it);
      return text;
    };
    bool fits = static_cast<std::size_t>(rank) == row_shape_.size() + 1 && max_dims[0] == H5S_UNLIMITED;
    for (std::size_t k = 0; fits && k < row_shape_.size(); ++k) fits = dims[k + 1] == row_shape_[k];
    if (!fits)
      throw std::runtime_error(fmt::format("{} has shape {}, expected an appendable [n]{}", object_,
                                           shape_text(dims.begin(), dims.end()),
                                           shape_text(row_shape_.begin(), row_shape_.end())));
    const auto keep = static_cast<hsize_t>(keep_rows);
    if (dims[0] < keep)
      throw std::runtime_error(
          fmt::format("{} has {} rows, fewer than the {} the checkpoint recorded (rows were "
                      "lost, or the file belongs to another run)",
                      object_, dims[0], keep));
    if (dims[0] > keep) {
      dims[0] = keep;
      h5_check(H5Dset_extent(id, dims.data()), "H5Dset_extent", object_);
    }
    const auto create = h5_take<H5PropertyList>(H5Dget_create_plist(id), "H5Dget_create_plist", object_);
    std::vector<hsize_t> chunk(static_cast<std::size_t>(rank), 1);
    if (H5Pget_chunk(create.get(), rank, chunk.data()) > 0) chunk_rows_ = chunk[0];
  } catch (...) {
    static_cast<void>(H5Dclose(id));
    dataset_ = -1;
    throw;
  }
  written_ = keep_rows;
}

template <class T>
std::uint64_t ReopenedDataset<T>::pending_bytes() const {
  return bytes_for_rows(static_cast<std::uint64_t>(written_), buffered_rows(), chunk_rows_, row_size_ * sizeof(T));
}

void prepay_file_space(std::int64_t object, std::uint64_t bytes) { prepay_space(static_cast<hid_t>(object), bytes); }

template <class T>
ReopenedDataset<T>::~ReopenedDataset() {
  if (dataset_ >= 0) static_cast<void>(H5Dclose(dataset_));
}

template <class T>
void ReopenedDataset<T>::write_buffered() {
  const auto rows = static_cast<hsize_t>(buffered_rows());
  if (rows == 0) return;
  const auto written = static_cast<hsize_t>(written_);
  std::vector<hsize_t> start{written}, count{rows}, extent{written + rows};
  for (const hsize_t e : row_shape_) {
    start.push_back(0);
    count.push_back(e);
    extent.push_back(e);
  }
  const int rank = static_cast<int>(count.size());
  reserve_rows(dataset_, written, rows, chunk_rows_, row_size_ * sizeof(T));
  h5_check(H5Dset_extent(dataset_, extent.data()), "H5Dset_extent", object_);
  const auto file_space = h5_take<H5Dataspace>(H5Dget_space(dataset_), "H5Dget_space", object_);
  h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
           "H5Sselect_hyperslab", object_);
  const auto memory_space =
      h5_take<H5Dataspace>(H5Screate_simple(rank, count.data(), nullptr), "H5Screate_simple", object_);
  h5_check(H5Dwrite(dataset_, H5Types<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT, buffer_.data()),
           "H5Dwrite", object_);
  written_ += static_cast<std::int64_t>(rows);
  buffer_.clear();
}

template <class T>
std::vector<T> ReopenedDataset<T>::read_all() const {
  std::vector<T> out(static_cast<std::size_t>(written_) * row_size_);
  if (written_ == 0) return out;
  std::vector<hsize_t> start{0}, count{static_cast<hsize_t>(written_)};
  for (const hsize_t e : row_shape_) {
    start.push_back(0);
    count.push_back(e);
  }
  const auto file_space = h5_take<H5Dataspace>(H5Dget_space(dataset_), "H5Dget_space", object_);
  h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
           "H5Sselect_hyperslab", object_);
  const auto memory_space = h5_take<H5Dataspace>(
      H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), "H5Screate_simple", object_);
  h5_check(H5Dread(dataset_, H5Types<T>::memory(), memory_space.get(), file_space.get(), H5P_DEFAULT, out.data()),
           "H5Dread", object_);
  return out;
}

template class ReopenedDataset<std::int32_t>;
template class ReopenedDataset<std::int64_t>;
template class ReopenedDataset<double>;

}  // namespace io
}  // namespace tremor
