// /observables writer; the layout is documented in src/observables/layout.hpp and
// docs/output.md.
#include "src/io/observables_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/record_table.hpp"
#include "src/h5/scalar.hpp"
#include "src/io/checkpoint.hpp"
#include "src/observables/layout.hpp"

namespace tremor {

static_assert(std::is_same_v<hid_t, std::int64_t>, "ObservablesWriter passes HDF5 identifiers as int64");

namespace {

using namespace h5;
namespace obs = observables;

// Rows (samples) per chunk and per write: at most 256, and chunks of at most 1 MiB for the
// largest quantity ([K][9] doubles), HDF5's default chunk cache.
hsize_t rows_per_write(int layers) {
  const auto per_row = static_cast<hsize_t>(layers) * 9 * sizeof(double);
  return std::clamp<hsize_t>((hsize_t{1} << 20) / per_row, 1, 256);
}

// The columns of /observables, added to `top`, `walls`, `layers` and `bulk`: RecordTables
// (a new file) or io::ReopenedTables (a resumed one).
template <class Table>
void add_columns(Table& top, Table& walls, Table& layers, Table& bulk, int K) {
  using R = SampleRecord;
  using I64 = std::int64_t;
  const auto k = static_cast<hsize_t>(K);
  top.template add_column<double>("time", {}, "tau", "time since the start of the run",
                                  [](const R& r) { return r.time; });
  top.template add_column<I64>("step", {}, "1", "time-step index from the start of the run",
                               [](const R& r) { return r.step; });
  top.template add_column<double>("strain", {}, "1", "shear strain of the shear phase",
                                  [](const R& r) { return r.strain; });
  walls.template add_column<double>("z_top", {}, "d", "top-wall grain-centre height",
                                    [](const R& r) { return r.z_top; });
  walls.template add_column<double>("z_bottom", {}, "d", "bottom-wall grain-centre height",
                                    [](const R& r) { return r.z_bottom; });
  walls.template add_column<double>(
      "force_top", {3}, "kn d",
      "total contact force (x, y, z) of the grains on the top wall, "
      "external load excluded",
      [](const R& r) { return r.force_top; }, 3);
  walls.template add_column<double>(
      "force_bottom", {3}, "kn d", "total contact force (x, y, z) of the grains on the bottom wall",
      [](const R& r) { return r.force_bottom; }, 3);
  for (std::size_t q = 0; q < LayerProfile::quantity_count; ++q) {
    const obs::Quantity& quantity = obs::quantities[q];
    const auto c = static_cast<hsize_t>(quantity.components);
    std::vector<hsize_t> layer_shape{k}, bulk_shape;
    if (c > 1) {
      layer_shape.push_back(c);
      bulk_shape.push_back(c);
    }
    const std::size_t bulk_offset = static_cast<std::size_t>(K) * static_cast<std::size_t>(c);
    const std::size_t components = c > 1 ? static_cast<std::size_t>(c) : 0;
    layers.template add_column<double>(
        quantity.name, layer_shape, quantity.unit, quantity.description,
        [q](const R& r) { return r.profile.values(q).data(); }, components);
    bulk.template add_column<double>(
        quantity.name, bulk_shape, quantity.unit, std::string(quantity.description) + ", whole system",
        [q, bulk_offset](const R& r) { return r.profile.values(q).data() + bulk_offset; }, components);
  }
}

template <class Table>
struct Tables {
  std::unique_ptr<Table> top, walls, layers, bulk;
  hid_t file = -1;  // the file they are in
  std::size_t rows_per_write = 1;
  bool valid() const { return top != nullptr; }
  // After create/reopen: the tables are written together (write_buffered), never one alone.
  void write_together(hid_t in_file, std::size_t rows) {
    file = in_file;
    rows_per_write = rows;
    for (Table* t : {top.get(), walls.get(), layers.get(), bulk.get()}) t->set_auto_write(false);
  }
  void append(const SampleRecord& r) {
    top->append(r);
    walls->append(r);
    layers->append(r);
    bulk->append(r);
    if (top->buffered_rows() >= rows_per_write) write_buffered();
  }
  // The four tables together or not at all (a sample is a row of each): room for all first.
  void write_buffered() {
    h5::prepay_space(file,
                     top->pending_bytes() + walls->pending_bytes() + layers->pending_bytes() + bulk->pending_bytes());
    top->write_buffered();
    walls->write_buffered();
    layers->write_buffered();
    bulk->write_buffered();
  }
  void close() {
    bulk->close();
    layers->close();
    walls->close();
    top->close();
  }
};

}  // namespace

struct ObservablesWriter::Impl {
  std::string file_name;
  ObservablesHeader header;
  Tables<RecordTable<SampleRecord>> created;        // a new file
  Tables<io::ReopenedTable<SampleRecord>> resumed;  // a reopened one
  bool open = false;

  std::string where(const std::string& object) const { return object + " in " + file_name; }

  void create(hid_t file) {
    const int K = header.geometry.layers;
    const hsize_t rows = rows_per_write(K);
    using R = SampleRecord;
    Tables<RecordTable<R>>& t = created;
    t.top = std::make_unique<RecordTable<R>>(file, obs::group, rows, file_name);
    const hid_t g = t.top->group();
    const std::string name = where(obs::group);
    const LayerGeometry& geo = header.geometry;
    write_int_attribute(g, "every", header.every, name);
    write_double_attribute(g, "layer_thickness", geo.h, name);
    write_double_attribute(g, "z0", geo.z0, name);
    write_double_attribute(g, "layer_offset", geo.offset, name);
    write_int_attribute(g, "k_min", geo.k_min, name);
    write_int_attribute(g, "layers", geo.layers, name);
    write_double_attribute(g, "area", geo.area, name);
    // Bulk stresses are divided by L^2 (z_top - z_bottom), the wall-grain-centre span
    // (src/observables/layer_profile.hpp, BulkVolumes); files without it used the gap volume.
    write_int_attribute(g, "bulk_stress_span", 1, name);
    t.walls = std::make_unique<RecordTable<R>>(file, obs::walls_group, rows, file_name);
    t.layers = std::make_unique<RecordTable<R>>(file, obs::layers_group, rows, file_name);
    {
      const std::string object = where(std::string(obs::layers_group) + "/z");
      AppendableDataset<double> z(t.layers->group(), "z", {}, static_cast<hsize_t>(K), object);
      write_unit_attribute(z.id(), "d", object);
      write_string_attribute(z.id(), "description", "layer centres, relative to z0 (the mean bottom-wall surface)",
                             object);
      for (int i = 0; i < K; ++i) z.push(geo.centre(i));
      z.write_buffered();
    }
    t.bulk = std::make_unique<RecordTable<R>>(file, obs::bulk_group, rows, file_name);
    add_columns(*t.top, *t.walls, *t.layers, *t.bulk, K);
    t.write_together(file, rows);
    link_walls(file);
    open = true;
  }

  // The wall series under the top-level /walls of the output layout, without a second copy:
  // /observables/walls gets hard links to the sample time, step and strain, and /walls is a
  // second name of that group. Appends reach every name (one dataset).
  void link_walls(hid_t file) const {
    for (const char* series : {"time", "step", "strain"}) {
      const std::string from = std::string(obs::group) + "/" + series;
      const std::string to = std::string(obs::walls_group) + "/" + series;
      h5_check(H5Lcreate_hard(file, from.c_str(), file, to.c_str(), H5P_DEFAULT, H5P_DEFAULT), "H5Lcreate_hard",
               where(to));
    }
    h5_check(H5Lcreate_hard(file, obs::walls_group, file, obs::walls_alias, H5P_DEFAULT, H5P_DEFAULT), "H5Lcreate_hard",
             where(obs::walls_alias));
  }

  // Reopens /observables of a resumed file: the attributes must be those of `header`.
  void reopen(hid_t file, std::int64_t keep) {
    const LayerGeometry& geo = header.geometry;
    const std::string g = obs::group;
    const auto differs = [&](const char* attribute, auto in_file, auto expected) {
      if (!(in_file == expected))
        throw std::runtime_error("attribute '" + std::string(attribute) + "' of " + where(g) + " is " +
                                 std::to_string(in_file) + ", the resumed run has " + std::to_string(expected));
    };
    differs("every", io::read_int_attribute(file, g, "every"), header.every);
    differs("layer_thickness", io::read_double_attribute(file, g, "layer_thickness"), geo.h);
    differs("z0", io::read_double_attribute(file, g, "z0"), geo.z0);
    differs("layer_offset", io::read_double_attribute(file, g, "layer_offset"), geo.offset);
    differs("k_min", io::read_int_attribute(file, g, "k_min"), std::int64_t{geo.k_min});
    differs("layers", io::read_int_attribute(file, g, "layers"), std::int64_t{geo.layers});
    differs("area", io::read_double_attribute(file, g, "area"), geo.area);
    const std::size_t rows = rows_per_write(geo.layers);
    using T = io::ReopenedTable<SampleRecord>;
    Tables<T>& t = resumed;
    t.top = std::make_unique<T>(file, obs::group, keep, rows, file_name);
    t.walls = std::make_unique<T>(file, obs::walls_group, keep, rows, file_name);
    t.layers = std::make_unique<T>(file, obs::layers_group, keep, rows, file_name);
    t.bulk = std::make_unique<T>(file, obs::bulk_group, keep, rows, file_name);
    add_columns(*t.top, *t.walls, *t.layers, *t.bulk, geo.layers);
    t.write_together(file, rows);
    open = true;
  }

  void check(const SampleRecord& r) const {
    const int K = header.geometry.layers;
    if (r.profile.layers != K)
      throw std::invalid_argument("observables: a sample with " + std::to_string(r.profile.layers) +
                                  " layers, the file has " + std::to_string(K) + " (" + file_name + ")");
    for (std::size_t q = 0; q < LayerProfile::quantity_count; ++q) {
      const std::size_t want =
          static_cast<std::size_t>(K + 1) * static_cast<std::size_t>(obs::quantities[q].components);
      if (r.profile.values(q).size() != want)
        throw std::invalid_argument(std::string("observables: quantity ") + obs::quantities[q].name + " has " +
                                    std::to_string(r.profile.values(q).size()) + " values, expected " +
                                    std::to_string(want) + " (" + file_name + ")");
    }
  }

  void flush() {
    if (!open) return;
    if (created.valid()) created.write_buffered();
    if (resumed.valid()) resumed.write_buffered();
  }

  // The datasets are closed even when the buffered samples cannot be written (then dropped).
  void close() {
    if (!open) return;
    std::exception_ptr error;
    try {
      flush();
    } catch (...) {
      error = std::current_exception();
    }
    open = false;
    if (created.valid()) created.close();
    if (resumed.valid()) resumed.close();
    if (error) std::rethrow_exception(error);
  }
};

ObservablesWriter::ObservablesWriter(std::int64_t file_id, const std::string& file_name,
                                     const ObservablesHeader& header)
    : impl_(std::make_unique<Impl>()) {
  if (header.geometry.layers < 1)
    throw std::invalid_argument("observables: the layer geometry has " + std::to_string(header.geometry.layers) +
                                " layers (" + file_name + ")");
  disable_hdf5_error_printing();
  impl_->file_name = file_name;
  impl_->header = header;
  impl_->create(static_cast<hid_t>(file_id));
}

ObservablesWriter::ObservablesWriter(std::int64_t file_id, const std::string& file_name,
                                     const ObservablesHeader& header, std::int64_t keep_samples)
    : impl_(std::make_unique<Impl>()) {
  if (header.geometry.layers < 1)
    throw std::invalid_argument("observables: the layer geometry has " + std::to_string(header.geometry.layers) +
                                " layers (" + file_name + ")");
  disable_hdf5_error_printing();
  impl_->file_name = file_name;
  impl_->header = header;
  impl_->reopen(static_cast<hid_t>(file_id), keep_samples);
}

ObservablesWriter::~ObservablesWriter() {
  try {
    impl_->close();
  } catch (const std::exception& e) {
    std::cerr << "tremor: error closing " << impl_->where(observables::group) << ": " << e.what() << '\n';
  } catch (...) {
    std::cerr << "tremor: unknown error closing " << impl_->where(observables::group) << '\n';
  }
}

void ObservablesWriter::append(const SampleRecord& record) {
  if (!impl_->open) throw std::logic_error("observables: append after close (" + impl_->file_name + ")");
  impl_->check(record);
  try {
    if (impl_->created.valid())
      impl_->created.append(record);
    else
      impl_->resumed.append(record);
  } catch (const h5::SpaceError& e) {
    throw std::runtime_error("cannot write run file '" + impl_->file_name + "': " + e.what());
  }
}

void ObservablesWriter::flush() { impl_->flush(); }

void ObservablesWriter::close() { impl_->close(); }

std::int64_t ObservablesWriter::samples() const {
  if (impl_->created.valid()) return impl_->created.top->rows();
  return impl_->resumed.valid() ? impl_->resumed.top->rows() : 0;
}

const ObservablesHeader& ObservablesWriter::header() const { return impl_->header; }

}  // namespace tremor
