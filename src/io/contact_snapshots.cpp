// Per-contact frames in run.h5; the layout is documented in src/io/contact_snapshots.hpp and
// docs/output.md ("Contacts").
#include "src/io/contact_snapshots.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "src/h5/handle.hpp"
#include "src/h5/reader.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/h5/units.hpp"

namespace tremor {

namespace {

using namespace h5;

constexpr const char* kPairs = "/connectivity/contacts";
constexpr const char* kContacts = "/contacts";
constexpr hsize_t kSeriesChunk = 256;    // rows of step, time, count per chunk
constexpr hsize_t kContactChunk = 1024;  // contacts per chunk of a frame's row

// The per-contact elements below /contacts: name, components (0: scalar), unit, description.
struct Element {
  const char* name;
  hsize_t components;
  const char* unit;
  const char* description;
};
constexpr Element kElements[] = {
    {"force_normal", 3, "kn d", "normal part (F . n) n of the force F on the first grain from the second"},
    {"force_tangential", 3, "kn d", "tangential part F - (F . n) n of that force"},
    {"branch", 3, "d", "branch vector x_first - x_second (minimum image), n = branch / |branch|"},
    {"overlap", 0, "d", "R_first + R_second - |branch|"},
};
constexpr std::size_t kElementCount = sizeof kElements / sizeof kElements[0];

H5Group create_group(hid_t parent, const char* name, const std::string& object) {
  return h5_take<H5Group>(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", object);
}

bool exists(hid_t file, const char* path, const std::string& object) {
  const htri_t found = H5Lexists(file, path, H5P_DEFAULT);
  h5_check(found, "H5Lexists", object);
  return found > 0;
}

// A chunked, checksummed dataset [0][0](...) (frames; then contacts when `per_contact`),
// unlimited in its first one or two extents, with a fill value.
H5Dataset create_dataset(hid_t group, const char* name, hid_t file_type, hid_t memory_type, const void* fill,
                         bool per_contact, hsize_t components, const std::string& object) {
  std::vector<hsize_t> dims{0}, max_dims{H5S_UNLIMITED}, chunk{per_contact ? 1 : kSeriesChunk};
  if (per_contact) {
    dims.push_back(0);
    max_dims.push_back(H5S_UNLIMITED);
    chunk.push_back(kContactChunk);
  }
  if (components > 0) {
    dims.push_back(components);
    max_dims.push_back(components);
    chunk.push_back(components);
  }
  const auto rank = static_cast<int>(dims.size());
  const auto space =
      h5_take<H5Dataspace>(H5Screate_simple(rank, dims.data(), max_dims.data()), "H5Screate_simple", object);
  const auto create = h5_take<H5PropertyList>(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", object);
  h5_check(H5Pset_chunk(create.get(), rank, chunk.data()), "H5Pset_chunk", object);
  h5_check(H5Pset_fletcher32(create.get()), "H5Pset_fletcher32", object);
  if (fill != nullptr) h5_check(H5Pset_fill_value(create.get(), memory_type, fill), "H5Pset_fill_value", object);
  return h5_take<H5Dataset>(H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, create.get(), H5P_DEFAULT),
                            "H5Dcreate2", object);
}

std::vector<hsize_t> extents(hid_t dataset, const std::string& object) {
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", object);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw_hdf5_error("H5Sget_simple_extent_ndims", object);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0)
    h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "H5Sget_simple_extent_dims", object);
  return dims;
}

// Writes `values` into rows [row, row + 1) of `dataset` and its first `count` contacts
// (per_contact), or element `row` (a series).
void write_block(hid_t dataset, hid_t memory_type, const void* values, hsize_t row, hsize_t count, bool per_contact,
                 hsize_t components, const std::string& object) {
  std::vector<hsize_t> start{row}, block{1};
  if (per_contact) {
    start.push_back(0);
    block.push_back(count);
  }
  if (components > 0) {
    start.push_back(0);
    block.push_back(components);
  }
  if (per_contact && count == 0) return;
  const auto file_space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", object);
  h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, block.data(), nullptr),
           "H5Sselect_hyperslab", object);
  const auto memory = h5_take<H5Dataspace>(H5Screate_simple(static_cast<int>(block.size()), block.data(), nullptr),
                                           "H5Screate_simple", object);
  h5_check(H5Dwrite(dataset, memory_type, memory.get(), file_space.get(), H5P_DEFAULT, values), "H5Dwrite", object);
}

std::string file_name_of(hid_t file) {
  const ssize_t length = H5Fget_name(file, nullptr, 0);
  if (length < 0) throw_hdf5_error("H5Fget_name", "an HDF5 file");
  std::string name(static_cast<std::size_t>(length) + 1, '\0');
  if (H5Fget_name(file, name.data(), name.size()) < 0) throw_hdf5_error("H5Fget_name", "an HDF5 file");
  name.resize(static_cast<std::size_t>(length));
  return name;
}

}  // namespace

struct ContactSnapshotWriter::Impl {
  hid_t file = H5I_INVALID_HID;  // borrowed
  std::string file_name;
  H5Dataset step, time, pairs, count;
  H5Dataset values[kElementCount];
  hsize_t frames = 0;
  hsize_t width = 0;  // the contact extent M: the largest frame's count
  std::int64_t last_step = 0;
  double last_time = 0;
  bool failed = false;

  std::string where(const std::string& object) const { return object + " in " + file_name; }

  // Every per-contact dataset to [rows][width](...).
  void set_value_extents(hsize_t rows) {
    const std::string pair_name = where(std::string(kPairs) + "/value");
    std::vector<hsize_t> e{rows, width, 2};
    h5_check(H5Dset_extent(pairs.get(), e.data()), "H5Dset_extent", pair_name);
    for (std::size_t k = 0; k < kElementCount; ++k) {
      std::vector<hsize_t> d{rows, width};
      if (kElements[k].components > 0) d.push_back(kElements[k].components);
      h5_check(H5Dset_extent(values[k].get(), d.data()), "H5Dset_extent",
               where(std::string(kContacts) + "/" + kElements[k].name + "/value"));
    }
  }
  // A series (step, time, count) to `rows` rows.
  void set_series_extent(const H5Dataset& series, hsize_t rows) {
    h5_check(H5Dset_extent(series.get(), &rows), "H5Dset_extent", where(kContacts));
  }
};

ContactSnapshotWriter::ContactSnapshotWriter(std::int64_t file_id) : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  Impl& m = *impl_;
  m.file = static_cast<hid_t>(file_id);
  m.file_name = file_name_of(m.file);
  if (!exists(m.file, "/particles", m.where("/particles")) ||
      !exists(m.file, "/particles/all", m.where("/particles/all")))
    throw std::runtime_error("cannot write contacts into " + m.file_name +
                             ": it has no /particles/all (the contacts go "
                             "with the particle snapshots)");
  for (const char* path : {"/connectivity", kContacts})
    if (exists(m.file, path, m.where(path)))
      throw std::runtime_error("cannot write contacts: " + m.where(path) + " already exists");

  // The pair list: an H5MD connectivity element of the particles in /particles/all.
  const H5Group connectivity = create_group(m.file, "/connectivity", m.where("/connectivity"));
  const H5Group pair_group = create_group(connectivity.get(), "contacts", m.where(kPairs));
  {
    const std::string what = m.where(std::string(kPairs) + "@particles_group");
    hobj_ref_t reference;
    h5_check(H5Rcreate(&reference, m.file, "/particles/all", H5R_OBJECT, -1), "H5Rcreate", what);
    const auto space = scalar_space(what);
    auto attr = h5_take<H5Attribute>(
        H5Acreate2(pair_group.get(), "particles_group", H5T_STD_REF_OBJ, space.get(), H5P_DEFAULT, H5P_DEFAULT),
        "H5Acreate2", what);
    h5_check(H5Awrite(attr.get(), H5T_STD_REF_OBJ, &reference), "H5Awrite", what);
  }
  const std::string step_name = m.where(std::string(kPairs) + "/step");
  const std::string time_name = m.where(std::string(kPairs) + "/time");
  m.step = create_dataset(pair_group.get(), "step", H5T_STD_I64LE, H5T_NATIVE_INT64, nullptr, false, 0, step_name);
  write_string_attribute(m.step.get(), "description", "time-step index of each frame from the start of the run",
                         step_name);
  m.time = create_dataset(pair_group.get(), "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, nullptr, false, 0, time_name);
  write_unit_attribute(m.time.get(), "tau", time_name);
  write_string_attribute(m.time.get(), "description", "the run's time of each frame", time_name);
  {
    const std::string name = m.where(std::string(kPairs) + "/value");
    const std::int32_t fill = -1;
    m.pairs = create_dataset(pair_group.get(), "value", H5T_STD_I32LE, H5T_NATIVE_INT32, &fill, true, 2, name);
    write_string_attribute(m.pairs.get(), "description",
                           "permanent ids (the id element of /particles/all) of the touching pairs, lower first; -1 "
                           "past the frame's count",
                           name);
  }

  const H5Group contacts = create_group(m.file, kContacts, m.where(kContacts));
  auto element_group = [&](const char* name) {
    const std::string path = std::string(kContacts) + "/" + name;
    H5Group g = create_group(contacts.get(), name, m.where(path));
    h5_check(H5Lcreate_hard(m.file, (std::string(kPairs) + "/step").c_str(), g.get(), "step", H5P_DEFAULT, H5P_DEFAULT),
             "H5Lcreate_hard", m.where(path + "/step"));
    h5_check(H5Lcreate_hard(m.file, (std::string(kPairs) + "/time").c_str(), g.get(), "time", H5P_DEFAULT, H5P_DEFAULT),
             "H5Lcreate_hard", m.where(path + "/time"));
    return g;
  };
  {
    const H5Group g = element_group("count");
    const std::string name = m.where(std::string(kContacts) + "/count/value");
    m.count = create_dataset(g.get(), "value", H5T_STD_I64LE, H5T_NATIVE_INT64, nullptr, false, 0, name);
    write_unit_attribute(m.count.get(), "1", name);
    write_string_attribute(m.count.get(), "description", "touching pairs in the frame: the rows of its values", name);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < kElementCount; ++k) {
    const Element& e = kElements[k];
    const H5Group g = element_group(e.name);
    const std::string name = m.where(std::string(kContacts) + "/" + e.name + "/value");
    m.values[k] = create_dataset(g.get(), "value", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &nan, true, e.components, name);
    write_unit_attribute(m.values[k].get(), e.unit, name);
    write_string_attribute(m.values[k].get(), "description",
                           std::string(e.description) + "; NaN past the frame's count", name);
    if (e.components > 0) write_components_attribute(m.values[k].get(), e.components, name);
  }
}

ContactSnapshotWriter::ContactSnapshotWriter(std::int64_t file_id, std::int64_t keep_frames)
    : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  Impl& m = *impl_;
  m.file = static_cast<hid_t>(file_id);
  m.file_name = file_name_of(m.file);
  auto open = [&](const std::string& path) {
    if (!exists(m.file, kContacts, m.where(kContacts)) || !exists(m.file, "/connectivity", m.where("/connectivity")) ||
        !exists(m.file, path.c_str(), m.where(path)))
      throw std::runtime_error("cannot continue the contacts: " + m.where(path) + " is missing");
    return h5_take<H5Dataset>(H5Dopen2(m.file, path.c_str(), H5P_DEFAULT), "H5Dopen2", m.where(path));
  };
  m.step = open(std::string(kPairs) + "/step");
  m.time = open(std::string(kPairs) + "/time");
  m.pairs = open(std::string(kPairs) + "/value");
  m.count = open(std::string(kContacts) + "/count/value");
  for (std::size_t k = 0; k < kElementCount; ++k)
    m.values[k] = open(std::string(kContacts) + "/" + kElements[k].name + "/value");
  const std::vector<hsize_t> pair_dims = extents(m.pairs.get(), m.where(std::string(kPairs) + "/value"));
  if (pair_dims.size() != 3 || pair_dims[2] != 2)
    throw std::runtime_error(m.where(std::string(kPairs) + "/value") + " is not [F][M][2]");
  const auto keep = static_cast<hsize_t>(keep_frames);
  for (H5Dataset* d : {&m.step, &m.time, &m.count, &m.pairs}) {
    const std::vector<hsize_t> dims = extents(d->get(), m.where(kContacts));
    if (dims.empty() || dims[0] < keep)
      throw std::runtime_error(
          fmt::format("cannot continue the contacts of {}: {} frames were written, the checkpoint "
                      "recorded {}",
                      m.file_name, dims.empty() ? 0 : dims[0], keep));
  }
  m.frames = keep;
  // The width of the kept frames alone: the frames dropped may have been wider, and the run
  // resumed must end with the extents of the run uninterrupted (bit for bit).
  m.width = 0;
  if (keep > 0) {
    std::vector<std::int64_t> counts(static_cast<std::size_t>(keep));
    const hsize_t start = 0;
    const std::string name = m.where(std::string(kContacts) + "/count/value");
    const auto space = h5_take<H5Dataspace>(H5Dget_space(m.count.get()), "H5Dget_space", name);
    h5_check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, &start, nullptr, &keep, nullptr), "H5Sselect_hyperslab",
             name);
    const auto memory = h5_take<H5Dataspace>(H5Screate_simple(1, &keep, nullptr), "H5Screate_simple", name);
    h5_check(H5Dread(m.count.get(), H5T_NATIVE_INT64, memory.get(), space.get(), H5P_DEFAULT, counts.data()), "H5Dread",
             name);
    for (const std::int64_t n : counts) {
      if (n < 0 || static_cast<hsize_t>(n) > pair_dims[1])
        throw std::runtime_error(
            fmt::format("cannot continue the contacts: {} holds the count {}, the frames hold {} "
                        "rows",
                        name, n, pair_dims[1]));
      m.width = std::max(m.width, static_cast<hsize_t>(n));
    }
  }
  m.set_value_extents(keep);
  for (const H5Dataset* d : {&m.step, &m.time, &m.count}) m.set_series_extent(*d, keep);
  if (keep > 0) {
    const hsize_t row = keep - 1, one = 1;
    for (auto [dataset, type, target] : {std::tuple<hid_t, hid_t, void*>{m.step.get(), H5T_NATIVE_INT64, &m.last_step},
                                         {m.time.get(), H5T_NATIVE_DOUBLE, &m.last_time}}) {
      const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset), "H5Dget_space", m.where(kPairs));
      h5_check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, &row, nullptr, &one, nullptr), "H5Sselect_hyperslab",
               m.where(kPairs));
      const auto memory = h5_take<H5Dataspace>(H5Screate_simple(1, &one, nullptr), "H5Screate_simple", m.where(kPairs));
      h5_check(H5Dread(dataset, type, memory.get(), space.get(), H5P_DEFAULT, target), "H5Dread", m.where(kPairs));
    }
  }
}

ContactSnapshotWriter::~ContactSnapshotWriter() = default;

void ContactSnapshotWriter::append(std::int64_t step, double time, const ContactFrame& frame) {
  Impl& m = *impl_;
  const std::string what = fmt::format("contact frame (step {}) for {}", step, m.file_name);
  if (!m.step.valid()) throw std::logic_error(what + ": the writer is closed");
  if (m.failed) throw std::logic_error(what + ": an earlier frame failed to write, the file may be inconsistent");
  if (!std::isfinite(time)) throw std::invalid_argument(what + ": time is not finite");
  if (m.frames > 0 && step <= m.last_step)
    throw std::invalid_argument(what + ": step is not after the previous frame's step " + std::to_string(m.last_step));
  if (m.frames > 0 && !(time >= m.last_time))
    throw std::invalid_argument(what + ": time is before the previous frame's");
  const std::size_t n = frame.size();
  if (frame.id_second.size() != n || frame.force_normal.size() != 3 * n || frame.force_tangential.size() != 3 * n ||
      frame.branch.size() != 3 * n || frame.overlap.size() != n)
    throw std::invalid_argument(what + ": the frame's arrays differ in length");
  try {
    const auto count = static_cast<hsize_t>(n);
    const hsize_t width = std::max(m.width, count);
    // Room first, for the frame's chunks (the whole row at the new width) and the series.
    const hsize_t chunks = (width + kContactChunk - 1) / kContactChunk;
    if (SpaceGuard* guard = space_guard_of(m.file))
      guard->reserve(chunks * kContactChunk * (2 * sizeof(std::int32_t) + 10 * sizeof(double)) + 4096);
    m.width = width;
    m.set_value_extents(m.frames + 1);
    std::vector<std::int32_t> pairs(2 * n);
    for (std::size_t c = 0; c < n; ++c) {
      pairs[2 * c] = frame.id_first[c];
      pairs[2 * c + 1] = frame.id_second[c];
    }
    const std::string base = std::string(kContacts) + "/";
    write_block(m.pairs.get(), H5T_NATIVE_INT32, pairs.data(), m.frames, count, true, 2,
                m.where(std::string(kPairs) + "/value"));
    const std::vector<double>* data[kElementCount] = {&frame.force_normal, &frame.force_tangential, &frame.branch,
                                                      &frame.overlap};
    for (std::size_t k = 0; k < kElementCount; ++k)
      write_block(m.values[k].get(), H5T_NATIVE_DOUBLE, data[k]->data(), m.frames, count, true, kElements[k].components,
                  m.where(base + kElements[k].name + "/value"));
    // The count, time and step last: a partial write never has more frames than values.
    const auto stored = static_cast<std::int64_t>(n);
    m.set_series_extent(m.count, m.frames + 1);
    write_block(m.count.get(), H5T_NATIVE_INT64, &stored, m.frames, 1, false, 0, m.where(base + "count/value"));
    m.set_series_extent(m.time, m.frames + 1);
    write_block(m.time.get(), H5T_NATIVE_DOUBLE, &time, m.frames, 1, false, 0, m.where(std::string(kPairs) + "/time"));
    m.set_series_extent(m.step, m.frames + 1);
    write_block(m.step.get(), H5T_NATIVE_INT64, &step, m.frames, 1, false, 0, m.where(std::string(kPairs) + "/step"));
  } catch (const SpaceError& e) {
    m.failed = true;
    throw std::runtime_error("cannot write run file '" + m.file_name + "': " + e.what());
  } catch (...) {
    m.failed = true;
    throw;
  }
  ++m.frames;
  m.last_step = step;
  m.last_time = time;
}

std::int64_t ContactSnapshotWriter::frames() const { return static_cast<std::int64_t>(impl_->frames); }

void ContactSnapshotWriter::close() {
  Impl& m = *impl_;
  m.step.reset();
  m.time.reset();
  m.pairs.reset();
  m.count.reset();
  for (H5Dataset& d : m.values) d.reset();
}

// ---- reading ---------------------------------------------------------------------------

namespace {

// Rows [0, count) of frame `index` of a per-contact dataset, as T.
template <class T>
std::vector<T> read_frame_rows(const H5Reader& r, const std::string& path, hid_t memory_type, hsize_t index,
                               hsize_t count, hsize_t components, hsize_t frames) {
  const H5Dataset dataset = r.open_dataset(path);
  const std::vector<hsize_t> dims = extents(dataset.get(), r.where(path));
  const std::size_t rank = components > 0 ? 3 : 2;
  // More rows than frames: a frame whose step was not written yet (a run stopped mid-write).
  if (dims.size() != rank || dims[0] < frames || (components > 0 && dims[2] != components))
    r.fail(fmt::format("dataset {} has shape {}, expected [{}][M]{}", path, H5Reader::shape_text(dims), frames,
                       components > 0 ? fmt::format("[{}]", components) : std::string()));
  if (count > dims[1])
    r.fail(fmt::format("dataset {} holds {} contacts a frame, frame {} counts {}", path, dims[1], index, count));
  std::vector<T> out(static_cast<std::size_t>(count * std::max<hsize_t>(components, 1)));
  if (count == 0) return out;
  std::vector<hsize_t> start{index, 0}, block{1, count};
  if (components > 0) {
    start.push_back(0);
    block.push_back(components);
  }
  static_cast<void>(checked_element_count(dataset.get(), r.where(path)));
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", r.where(path));
  h5_check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, block.data(), nullptr),
           "H5Sselect_hyperslab", r.where(path));
  const auto memory = h5_take<H5Dataspace>(H5Screate_simple(static_cast<int>(block.size()), block.data(), nullptr),
                                           "H5Screate_simple", r.where(path));
  h5_check(H5Dread(dataset.get(), memory_type, memory.get(), space.get(), H5P_DEFAULT, out.data()), "H5Dread",
           r.where(path));
  return out;
}

}  // namespace

std::int64_t contact_frame_count(const std::string& path) {
  disable_hdf5_error_printing();
  H5Reader r;
  r.file_name = path;
  open_hdf5_file(r, path);
  const std::string step = std::string(kPairs) + "/step";
  if (!r.exists(step)) return 0;
  return static_cast<std::int64_t>(r.read_shaped(step, {0}, "[F]").size());
}

ContactFrameRead read_contact_frame(const std::string& path, std::int64_t index) {
  disable_hdf5_error_printing();
  H5Reader r;
  r.file_name = path;
  open_hdf5_file(r, path);
  const std::string base = kContacts;
  const std::vector<double> steps = r.read_shaped(std::string(kPairs) + "/step", {0}, "[F]");
  const auto frames = static_cast<hsize_t>(steps.size());
  if (index < 0 || static_cast<hsize_t>(index) >= frames)
    r.fail(fmt::format("contact frame {} requested of {}", index, frames));
  const auto row = static_cast<std::size_t>(index);
  const std::vector<double> times = r.read_shaped(std::string(kPairs) + "/time", {frames}, "[F]");
  const std::vector<double> counts = r.read_shaped(base + "/count/value", {frames}, "[F]");
  if (!(counts[row] >= 0) || counts[row] != std::floor(counts[row]))
    r.fail(fmt::format("dataset {}/count/value has the count {} at frame {}", base, counts[row], index));
  ContactFrameRead out;
  out.step = static_cast<std::int64_t>(steps[row]);
  out.time = times[row];
  const auto count = static_cast<hsize_t>(counts[row]);
  const auto at = static_cast<hsize_t>(index);
  const std::vector<std::int32_t> pairs =
      read_frame_rows<std::int32_t>(r, std::string(kPairs) + "/value", H5T_NATIVE_INT32, at, count, 2, frames);
  ContactFrame& f = out.contacts;
  f.id_first.resize(count);
  f.id_second.resize(count);
  for (std::size_t c = 0; c < count; ++c) {
    f.id_first[c] = pairs[2 * c];
    f.id_second[c] = pairs[2 * c + 1];
    if (f.id_first[c] < 0 || f.id_second[c] < 0)
      r.fail(fmt::format("dataset {}/value has the fill value -1 in contact {} of frame {}, within its count {}",
                         kPairs, c, index, count));
  }
  std::vector<double>* data[kElementCount] = {&f.force_normal, &f.force_tangential, &f.branch, &f.overlap};
  for (std::size_t k = 0; k < kElementCount; ++k) {
    const std::string name = base + "/" + kElements[k].name + "/value";
    *data[k] = read_frame_rows<double>(r, name, H5T_NATIVE_DOUBLE, at, count, kElements[k].components, frames);
    r.require_finite(name, *data[k]);
  }
  return out;
}

}  // namespace tremor
