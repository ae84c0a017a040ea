// H5MD particle snapshots and their XDMF sidecar; the layout is documented in
// docs/output.md ("Particle snapshots (H5MD) and the XDMF sidecar").
#include "src/io/particle_snapshots.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <locale>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <type_traits>
#include <vector>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/h5md.hpp"
#include "tremor/version.hpp"

namespace tremor {

static_assert(std::is_same_v<hid_t, std::int64_t>, "ParticleSnapshotWriter passes HDF5 identifiers as int64");

namespace {

using namespace h5;

constexpr const char* particles_path = "/particles";
constexpr const char* group_path = "/particles/all";
constexpr hsize_t value_chunk_rows = 1;     // one snapshot per chunk for [S][N](3) values
constexpr hsize_t series_chunk_rows = 256;  // step, time [S] and box/edges/value [S][3]

// ---------------------------------------------------------------------------------------
// Attributes H5MD mandates with Integer arrays (its fixed-length strings: src/h5/units.hpp).

// Little-endian int32, of scalar dataspace when `scalar`, else [values.size()].
void write_int32_attribute(hid_t owner, const std::string& name, const std::vector<std::int32_t>& values, bool scalar,
                           const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  if (values.empty() || (scalar && values.size() != 1)) throw std::logic_error("bad value count for " + what);
  const hsize_t count = values.size();
  const auto space = scalar ? scalar_space(what)
                            : h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", what);
  auto attr = h5_take<H5Attribute>(
      H5Acreate2(owner, name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2", what);
  h5_check(H5Awrite(attr.get(), H5T_NATIVE_INT32, values.data()), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

H5Group create_group(hid_t parent, const std::string& name, const std::string& object) {
  return h5_take<H5Group>(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2",
                          object);
}

bool link_exists(hid_t file, const char* path, const std::string& object) {
  const htri_t exists = H5Lexists(file, path, H5P_DEFAULT);
  h5_check(exists, "H5Lexists", object);
  return exists > 0;
}

std::string hdf5_file_name(hid_t file) {
  const ssize_t length = H5Fget_name(file, nullptr, 0);
  if (length < 0) throw_hdf5_error("H5Fget_name", "an HDF5 file");
  std::string name(static_cast<std::size_t>(length) + 1, '\0');
  if (H5Fget_name(file, name.data(), name.size()) < 0) throw_hdf5_error("H5Fget_name", "an HDF5 file");
  name.resize(static_cast<std::size_t>(length));
  return name;
}

// ---------------------------------------------------------------------------------------

// The datasets of /particles/all: h5::AppendableDataset (a new file) or
// io::ReopenedDataset (a resumed one). position owns step and time; every other element
// hard-links them.
template <template <class> class D>
struct SnapshotDatasets {
  std::unique_ptr<D<std::int64_t>> step;
  std::unique_ptr<D<double>> time;
  std::unique_ptr<D<double>> edges, position, velocity, omega, radius;
  std::unique_ptr<D<std::int32_t>> id, species;

  bool valid() const { return step != nullptr; }
  void reset() {
    step.reset();
    time.reset();
    edges.reset();
    position.reset();
    velocity.reset();
    omega.reset();
    radius.reset();
    id.reset();
    species.reset();
  }
};

}  // namespace

struct ParticleSnapshotWriter::Impl {
  hid_t file = H5I_INVALID_HID;  // borrowed
  std::string file_name;
  bool open = true;
  bool failed = false;  // an HDF5 call failed mid-append: the shapes may disagree
  int n = 0;
  std::int64_t last_step = 0;
  std::vector<double> times;

  SnapshotDatasets<AppendableDataset> created;    // a new file
  SnapshotDatasets<io::ReopenedDataset> resumed;  // a reopened one

  // Sorted rows of one snapshot, filled before anything is written.
  std::vector<double> position_row, velocity_row, omega_row, radius_row;
  std::vector<std::int32_t> id_row, species_row;

  std::string where(const std::string& object) const { return object + " in " + file_name; }

  template <class T>
  std::unique_ptr<AppendableDataset<T>> create_value(hid_t group, const std::string& path,
                                                     std::vector<hsize_t> row_shape, hsize_t chunk_rows,
                                                     const char* unit, const std::string& description, bool vector) {
    const std::string object = where(path + "/value");
    auto value = std::make_unique<AppendableDataset<T>>(group, "value", std::move(row_shape), chunk_rows, object);
    if (unit != nullptr) write_unit_attribute(value->id(), unit, object);
    write_string_attribute(value->id(), "description", description, object);
    if (vector) write_components_attribute(value->id(), 3, object);
    return value;
  }

  // Hard links `group`/step and `group`/time to position's.
  void link_series(hid_t group, const std::string& path) {
    const std::string object = where(path);
    h5_check(H5Lcreate_hard(file, "/particles/all/position/step", group, "step", H5P_DEFAULT, H5P_DEFAULT),
             "H5Lcreate_hard", object + "/step");
    h5_check(H5Lcreate_hard(file, "/particles/all/position/time", group, "time", H5P_DEFAULT, H5P_DEFAULT),
             "H5Lcreate_hard", object + "/time");
  }

  template <class T>
  std::unique_ptr<AppendableDataset<T>> create_element(hid_t all, const std::string& name,
                                                       std::vector<hsize_t> row_shape, const char* unit,
                                                       const std::string& description, bool vector = false) {
    const std::string path = std::string(group_path) + "/" + name;
    const H5Group g = create_group(all, name, where(path));
    link_series(g.get(), path);
    return create_value<T>(g.get(), path, std::move(row_shape), value_chunk_rows, unit, description, vector);
  }

  // /particles/all with every element, 0 rows.
  void create_particles() {
    const auto rows = static_cast<hsize_t>(n);
    const H5Group particles = create_group(file, particles_path, where(particles_path));
    const H5Group all = create_group(particles.get(), "all", where(group_path));
    {
      const std::string path = std::string(group_path) + "/position";
      const H5Group g = create_group(all.get(), "position", where(path));
      created.step = std::make_unique<AppendableDataset<std::int64_t>>(g.get(), "step", std::vector<hsize_t>{},
                                                                       series_chunk_rows, where(path + "/step"));
      write_string_attribute(created.step->id(), "description",
                             "time-step index of each snapshot from the start of the run", where(path + "/step"));
      created.time = std::make_unique<AppendableDataset<double>>(g.get(), "time", std::vector<hsize_t>{},
                                                                 series_chunk_rows, where(path + "/time"));
      write_unit_attribute(created.time->id(), "tau", where(path + "/time"));
      write_string_attribute(created.time->id(), "description", "the run's time of each snapshot",
                             where(path + "/time"));
      created.position = create_value<double>(g.get(), path, {rows, 3}, value_chunk_rows, "d",
                                              "grain centres (x, y wrapped into [0, L))", true);
    }
    {
      const std::string path = std::string(group_path) + "/box";
      const H5Group box = create_group(all.get(), "box", where(path));
      write_int32_attribute(box.get(), "dimension", {3}, true, where(path));
      write_ascii_attribute(box.get(), "boundary", {"periodic", "periodic", "none"}, false, where(path));
      const std::string edges_path = path + "/edges";
      const H5Group g = create_group(box.get(), "edges", where(edges_path));
      link_series(g.get(), edges_path);
      created.edges = create_value<double>(g.get(), edges_path, {3}, series_chunk_rows, "d",
                                           "L, L, z_top - z_bottom (the wall grain-centre gap; z is "
                                           "not periodic, so this is a placeholder for H5MD)",
                                           true);
    }
    created.velocity = create_element<double>(all.get(), "velocity", {rows, 3}, "d tau-1", "grain velocities", true);
    created.omega =
        create_element<double>(all.get(), "omega", {rows, 3}, "tau-1", "angular velocities (0 for wall grains)", true);
    created.radius = create_element<double>(all.get(), "radius", {rows}, "d", "grain radii");
    created.id = create_element<std::int32_t>(all.get(), "id", {rows}, nullptr,
                                              "permanent grain ids, increasing along each row");
    created.species = create_element<std::int32_t>(all.get(), "species", {rows}, nullptr,
                                                   "grain type: 0 bottom wall, 1 top wall, 2 free");
  }

  void fill_rows(const std::vector<HostGrain>& grains, const std::vector<int>& ids) {
    const std::size_t count = grains.size();
    std::vector<std::size_t> order(count);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&ids](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
    for (std::size_t k = 1; k < count; ++k)
      if (ids[order[k]] == ids[order[k - 1]])
        throw std::invalid_argument("particle snapshot for " + file_name + ": id " + std::to_string(ids[order[k]]) +
                                    " appears twice");
    position_row.resize(3 * count);
    velocity_row.resize(3 * count);
    omega_row.resize(3 * count);
    radius_row.resize(count);
    id_row.resize(count);
    species_row.resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      const HostGrain& g = grains[order[k]];
      for (std::size_t a = 0; a < 3; ++a) {
        position_row[3 * k + a] = g.position[a];
        velocity_row[3 * k + a] = g.velocity[a];
        omega_row[3 * k + a] = g.omega[a];
      }
      radius_row[k] = g.radius;
      id_row[k] = static_cast<std::int32_t>(ids[order[k]]);
      species_row[k] = static_cast<std::int32_t>(g.type);
    }
  }

  template <class Dataset, class T>
  static void write_row(Dataset& dataset, const T* row) {
    dataset.push(row);
    dataset.write_buffered();
  }

  // Values first, step and time last: a partial write never has more steps than values.
  template <class Set>
  void write_snapshot(Set& d, std::int64_t step, double time, const double* box) {
    write_row(*d.position, position_row.data());
    write_row(*d.velocity, velocity_row.data());
    write_row(*d.omega, omega_row.data());
    write_row(*d.radius, radius_row.data());
    write_row(*d.id, id_row.data());
    write_row(*d.species, species_row.data());
    write_row(*d.edges, box);
    d.time->push(time);
    d.time->write_buffered();
    d.step->push(step);
    d.step->write_buffered();
  }

  // Reopens every element of /particles/all with `keep` snapshots of `grains` grains.
  void reopen(std::int64_t keep, int grains) {
    using io::ReopenedDataset;
    const auto N = static_cast<unsigned long long>(grains);
    const std::string all = group_path;
    auto reopen_one = [&](auto& member, const std::string& path, const std::vector<unsigned long long>& shape) {
      using D = typename std::decay_t<decltype(member)>::element_type;
      member = std::make_unique<D>(file, all + path, shape, keep, where(all + path));
    };
    SnapshotDatasets<ReopenedDataset>& d = resumed;
    reopen_one(d.step, "/position/step", {});
    reopen_one(d.time, "/position/time", {});
    reopen_one(d.position, "/position/value", {N, 3});
    reopen_one(d.velocity, "/velocity/value", {N, 3});
    reopen_one(d.omega, "/omega/value", {N, 3});
    reopen_one(d.radius, "/radius/value", {N});
    reopen_one(d.id, "/id/value", {N});
    reopen_one(d.species, "/species/value", {N});
    reopen_one(d.edges, "/box/edges/value", {3});
    n = grains;
    times = d.time->read_all();
    const std::vector<std::int64_t> steps = d.step->read_all();
    last_step = steps.empty() ? 0 : steps.back();
  }
};

ParticleSnapshotWriter::ParticleSnapshotWriter(std::int64_t file_id, const std::string& author)
    : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  const hid_t file = static_cast<hid_t>(file_id);
  if (H5Iget_type(file) != H5I_FILE)
    throw std::invalid_argument("ParticleSnapshotWriter: " + std::to_string(file_id) +
                                " is not an open HDF5 file identifier");
  impl_->file = file;
  impl_->file_name = hdf5_file_name(file);
  if (link_exists(file, particles_path, impl_->where(particles_path)))
    throw std::runtime_error("cannot write H5MD particle snapshots: " + impl_->where(particles_path) +
                             " already exists");
  // run.h5 has its /h5md from the start (RunFile); a file of another writer gets it here.
  if (!link_exists(file, "/h5md", impl_->where("/h5md"))) write_h5md_metadata(file_id, author);
}

ParticleSnapshotWriter::ParticleSnapshotWriter(std::int64_t file_id, std::int64_t keep_snapshots, int grain_count)
    : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  const hid_t file = static_cast<hid_t>(file_id);
  if (H5Iget_type(file) != H5I_FILE)
    throw std::invalid_argument("ParticleSnapshotWriter: " + std::to_string(file_id) +
                                " is not an open HDF5 file identifier");
  if (keep_snapshots < 0 || grain_count < 1)
    throw std::invalid_argument("ParticleSnapshotWriter: resumed with " + std::to_string(keep_snapshots) +
                                " snapshots of " + std::to_string(grain_count) + " grains");
  impl_->file = file;
  impl_->file_name = hdf5_file_name(file);
  if (!link_exists(file, "/h5md", impl_->where("/h5md")))
    throw std::runtime_error("cannot continue the particle snapshots: " + impl_->where("/h5md") + " is missing");
  const bool particles = link_exists(file, particles_path, impl_->where(particles_path));
  if (particles) {
    impl_->reopen(keep_snapshots, grain_count);
  } else if (keep_snapshots > 0) {
    throw std::runtime_error("cannot continue the particle snapshots: " + impl_->where(particles_path) +
                             " is missing, but " + std::to_string(keep_snapshots) + " snapshots were expected");
  }
}

ParticleSnapshotWriter::~ParticleSnapshotWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    std::cerr << "tremor: error closing the particle snapshots of " << impl_->file_name << ": " << e.what() << '\n';
  } catch (...) {
    std::cerr << "tremor: unknown error closing the particle snapshots of " << impl_->file_name << '\n';
  }
}

void ParticleSnapshotWriter::append(std::int64_t step, double time, double L, double z_bottom, double z_top,
                                    const std::vector<HostGrain>& grains, const std::vector<int>& ids) {
  Impl& m = *impl_;
  const std::string what = "particle snapshot (step " + std::to_string(step) + ") for " + m.file_name;
  if (!m.open) throw std::logic_error(what + ": the writer is closed");
  if (m.failed)
    throw std::logic_error(what +
                           ": an earlier snapshot failed to write, the file may be "
                           "inconsistent");
  if (grains.size() != ids.size())
    throw std::invalid_argument(what + ": " + std::to_string(grains.size()) + " grains but " +
                                std::to_string(ids.size()) + " ids");
  if (grains.empty()) throw std::invalid_argument(what + ": no grains");
  if (!std::isfinite(time)) throw std::invalid_argument(what + ": time is not finite");
  if (grains.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw std::invalid_argument(what + ": too many grains");
  const int count = static_cast<int>(grains.size());
  if (!m.times.empty()) {
    if (count != m.n)
      throw std::invalid_argument(what + ": " + std::to_string(count) + " grains, but earlier snapshots have " +
                                  std::to_string(m.n) + " (every snapshot must have the same grains)");
    if (step <= m.last_step)
      throw std::invalid_argument(what + ": step is not after the previous snapshot's step " +
                                  std::to_string(m.last_step));
    if (!(time >= m.times.back())) throw std::invalid_argument(what + ": time is before the previous snapshot's time");
  }
  m.fill_rows(grains, ids);
  const double box[3] = {L, L, z_top - z_bottom};

  try {
    // Room for the whole snapshot first, so that a full disk leaves no element a row ahead.
    if (h5::SpaceGuard* guard = h5::space_guard_of(m.file))
      guard->reserve(static_cast<std::uint64_t>(count) * 16 * sizeof(double) + 4096);
    if (m.resumed.valid()) {
      m.write_snapshot(m.resumed, step, time, box);
    } else {
      if (!m.created.valid()) {
        m.n = count;
        m.create_particles();
      }
      m.write_snapshot(m.created, step, time, box);
    }
  } catch (const h5::SpaceError& e) {
    m.failed = true;
    throw std::runtime_error("cannot write run file '" + m.file_name + "': " + e.what());
  } catch (...) {
    m.failed = true;
    throw;
  }
  m.last_step = step;
  m.times.push_back(time);
}

void ParticleSnapshotWriter::flush() {
  if (!impl_->open) return;
  h5_check(H5Fflush(impl_->file, H5F_SCOPE_GLOBAL), "H5Fflush", impl_->file_name);
  if (h5::SpaceGuard* guard = h5::space_guard_of(impl_->file)) guard->flushed();
}

void ParticleSnapshotWriter::close() {
  Impl& m = *impl_;
  if (!m.open) return;
  m.open = false;
  m.created.reset();
  m.resumed.reset();
}

std::int64_t ParticleSnapshotWriter::snapshots() const { return static_cast<std::int64_t>(impl_->times.size()); }

int ParticleSnapshotWriter::grain_count() const { return impl_->n; }

const std::vector<double>& ParticleSnapshotWriter::times() const { return impl_->times; }

const std::string& ParticleSnapshotWriter::file_name() const { return impl_->file_name; }

// ---------------------------------------------------------------------------------------
// XDMF sidecar

namespace {

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// The shortest of 15, 16 or 17 significant digits that reads back as `value`.
std::string format_double(double value) {
  std::string text;
  for (int digits = 15; digits <= 17; ++digits) {
    std::ostringstream out;
    out.imbue(std::locale::classic());
    out.precision(digits);
    out << value;
    text = out.str();
    std::istringstream in(text);
    in.imbue(std::locale::classic());
    double back = 0;
    in >> back;
    if (back == value) break;
  }
  return text;
}

struct XdmfField {
  const char* name;     // XDMF attribute name
  const char* element;  // H5MD element under /particles/all
  const char* attribute_type;
  int components;  // 3 or 1
  bool integer;
};

constexpr XdmfField xdmf_fields[] = {
    {"velocity", "velocity", "Vector", 3, false}, {"omega", "omega", "Vector", 3, false},
    {"radius", "radius", "Scalar", 1, false},     {"id", "id", "Scalar", 1, true},
    {"type", "species", "Scalar", 1, true},
};

// Snapshot k of /particles/all/<element>/value ([S][N] or [S][N][3]) as a hyperslab.
void write_hyperslab(std::ostream& out, const std::string& indent, const std::string& h5, const char* element, int k,
                     int snapshots, int N, int components, bool integer) {
  const bool vector = components > 1;
  const std::string shape = std::to_string(N) + (vector ? " 3" : "");
  const std::string rank = vector ? "3" : "2";
  const std::string start = std::to_string(k) + (vector ? " 0 0" : " 0");
  const std::string stride = vector ? "1 1 1" : "1 1";
  const std::string count = "1 " + shape;
  const std::string type = integer ? R"(NumberType="Int" Precision="4")" : R"(NumberType="Float" Precision="8")";
  out << indent << R"(<DataItem ItemType="HyperSlab" Type="HyperSlab" Dimensions=")" << shape << R"(">)" << '\n'
      << indent << R"(  <DataItem Dimensions="3 )" << rank << R"(" NumberType="Int" Format="XML">)" << start << "  "
      << stride << "  " << count << "</DataItem>\n"
      << indent << R"(  <DataItem Dimensions=")" << snapshots << ' ' << shape << "\" " << type << R"( Format="HDF">)"
      << h5 << ":/particles/all/" << element << "/value</DataItem>\n"
      << indent << "</DataItem>\n";
}

}  // namespace

void write_xdmf(const std::string& xdmf_path, const std::string& h5_file_name_relative, int snapshots, int N,
                const std::vector<double>& times) {
  const std::string what = "XDMF file '" + xdmf_path + "'";
  if (snapshots < 0) throw std::invalid_argument(what + ": negative snapshot count " + std::to_string(snapshots));
  if (snapshots > 0 && N < 1) throw std::invalid_argument(what + ": " + std::to_string(N) + " grains per snapshot");
  if (times.size() != static_cast<std::size_t>(snapshots))
    throw std::invalid_argument(what + ": " + std::to_string(times.size()) + " times for " + std::to_string(snapshots) +
                                " snapshots");
  for (double t : times)
    if (!std::isfinite(t)) throw std::invalid_argument(what + ": a snapshot time is not finite");
  const std::string& h5_name = h5_file_name_relative;
  if (h5_name.empty() || std::filesystem::path(h5_name).is_absolute() || h5_name.find(':') != std::string::npos ||
      h5_name.find('\0') != std::string::npos)
    throw std::invalid_argument(what + ": the HDF5 file name '" + h5_name +
                                "' must be a non-empty relative path without ':'");
  const std::string h5 = xml_escape(h5_name);

  std::ostringstream out;
  out.imbue(std::locale::classic());
  out << R"(<?xml version="1.0" encoding="UTF-8"?>)" << '\n'
      << R"(<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>)" << '\n'
      << R"(<Xdmf Version="2.0">)" << '\n'
      << "  <Domain>\n"
      << R"(    <Grid Name="particles" GridType="Collection" CollectionType="Temporal">)" << '\n';
  for (int k = 0; k < snapshots; ++k) {
    const std::string in = "        ";
    out << R"(      <Grid Name="snapshot_)" << k << R"(" GridType="Uniform">)" << '\n'
        << in << R"(<Time Value=")" << format_double(times[static_cast<std::size_t>(k)]) << R"("/>)" << '\n'
        << in << R"(<Topology TopologyType="Polyvertex" NumberOfElements=")" << N << R"(" NodesPerElement="1"/>)"
        << '\n'
        << in << R"(<Geometry GeometryType="XYZ">)" << '\n';
    write_hyperslab(out, in + "  ", h5, "position", k, snapshots, N, 3, false);
    out << in << "</Geometry>\n";
    for (const XdmfField& f : xdmf_fields) {
      out << in << R"(<Attribute Name=")" << f.name << R"(" AttributeType=")" << f.attribute_type
          << R"(" Center="Node">)" << '\n';
      write_hyperslab(out, in + "  ", h5, f.element, k, snapshots, N, f.components, f.integer);
      out << in << "</Attribute>\n";
    }
    out << "      </Grid>\n";
  }
  out << "    </Grid>\n"
      << "  </Domain>\n"
      << "</Xdmf>\n";

  const std::string tmp = xdmf_path + ".tmp";
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    if (!file) throw std::runtime_error("cannot create " + what + " (" + tmp + ")");
    file << out.str();
    file.close();
    if (!file) throw std::runtime_error("cannot write " + what + " (" + tmp + ")");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, xdmf_path, ec);
  if (ec) {
    const std::string reason = ec.message();
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot rename " + tmp + " to " + what + ": " + reason);
  }
}

}  // namespace tremor
