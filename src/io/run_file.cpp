// run.h5 writer; the layout is documented in docs/output.md.
#include "src/io/run_file.hpp"

#include <hdf5.h>

#include <csignal>
#include <cstdint>
#include <exception>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "src/h5/handle.hpp"
#include "src/h5/record_table.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/space.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/h5md.hpp"
#include "src/io/observables_file.hpp"
#include "src/io/run_warnings.hpp"

namespace tremor {

namespace {

using namespace h5;

constexpr const char* run_format = "tremor-run";
constexpr std::int64_t run_format_version = run_file_format_version;
constexpr hsize_t thermo_rows_per_write = 1024;  // also the chunk size in rows

// Units are simulation units in the H5MD units module's notation (src/h5/units.hpp): lengths in
// d, forces in "kn d", energies in "kn d+2", time in tau = sqrt(rho d^3 / kn); "1" is
// dimensionless.
// Table: RecordTable (a new file) or io::ReopenedTable (a resumed one).
template <class Table>
void add_thermo_columns(Table& t) {
  using R = ThermoRecord;
  using I64 = std::int64_t;
  t.template add_column<I64>("step", {}, "1", "time-step index from the start of the run",
                             [](const R& r) { return r.step; });
  t.template add_column<double>("time", {}, "tau", "time since the start of the run",
                                [](const R& r) { return r.time; });
  t.template add_column<double>("strain", {}, "1", "shear strain of the shear phase",
                                [](const R& r) { return r.strain; });
  t.template add_column<double>("z_top", {}, "d", "top-wall grain-centre height", [](const R& r) { return r.z_top; });
  t.template add_column<double>("z_bottom", {}, "d", "bottom-wall grain-centre height",
                                [](const R& r) { return r.z_bottom; });
  t.template add_column<double>(
      "force_top", {3}, "kn d",
      "total contact force (x, y, z) of the grains on the top wall, "
      "external load excluded",
      [](const R& r) { return r.force_top; }, 3);
  t.template add_column<double>(
      "force_bottom", {3}, "kn d", "total contact force (x, y, z) of the grains on the bottom wall",
      [](const R& r) { return r.force_bottom; }, 3);
  t.template add_column<double>("mu_wall", {}, "1", "-F_x / F_z on the top wall, instantaneous",
                                [](const R& r) { return r.mu_wall; });
  t.template add_column<double>("ke_translational", {}, "kn d+2", "translational kinetic energy of the free grains",
                                [](const R& r) { return r.ke_translational; });
  t.template add_column<double>("ke_rotational", {}, "kn d+2", "rotational kinetic energy of the free grains",
                                [](const R& r) { return r.ke_rotational; });
  t.template add_column<I64>("contacts", {}, "1", "touching pairs (overlap > 0), wall contacts included",
                             [](const R& r) { return r.contacts; });
  t.template add_column<double>("max_overlap", {}, "1", "maximum overlap / mean diameter of the pair",
                                [](const R& r) { return r.max_overlap; });
  t.template add_column<I64>("rebuilds", {}, "1", "neighbour-list rebuilds so far",
                             [](const R& r) { return r.rebuilds; });
  t.template add_column<std::int32_t>("phase", {}, "1", "0 = preparation, 1 = shear",
                                      [](const R& r) { return static_cast<std::int32_t>(r.phase); });
}

}  // namespace

void prepare_process_for_file_errors() {
  static_cast<void>(H5dont_atexit());
  std::signal(SIGXFSZ, SIG_IGN);
}

struct RunFile::Impl {
  std::string path;
  H5File file;
  std::unique_ptr<RecordTable<ThermoRecord>> thermo;                // a new file
  std::unique_ptr<io::ReopenedTable<ThermoRecord>> thermo_resumed;  // a reopened one
  std::unique_ptr<ObservablesWriter> observables;                   // closed before the file
  std::unique_ptr<io::WarningsTable> warnings;                      // /warnings
  std::unique_ptr<SpaceGuard> space;  // room on disk before every write (src/h5/space.hpp)
  bool space_failed = false;          // a write found no room: reported when it happened
  std::optional<ShearStart> shear_start;

  std::string where(const std::string& object) const { return object + " in " + path; }

  void write_header(const RunFileInfo& info) {
    const hid_t root = file.get();
    const std::string root_name = where("/");
    write_string_attribute(root, "format", run_format, root_name);
    write_int_attribute(root, "format_version", run_format_version, root_name);
    write_string_attribute(root, "tremor_version", info.tremor_version, root_name);
    write_string_attribute(root, "kokkos_version", info.kokkos_version, root_name);
    write_string_attribute(root, "backend", info.backend, root_name);
    write_int_attribute(root, "threads", info.threads, root_name);
    write_string_attribute(root, "run_id", info.run_id, root_name);
    write_string_attribute(root, "scene_hash", info.scene_hash, root_name);

    const auto parameters = h5_take<H5Group>(H5Gcreate2(root, "/parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                                             "H5Gcreate2", where("/parameters"));
    write_string_dataset(parameters.get(), "toml", info.parameters_toml, where("/parameters/toml"));
    // How the run ran, beside what it ran: the kernel set (kernels/kernel_set.hpp).
    write_string_attribute(parameters.get(), "kernels", info.kernels, where("/parameters"));
    write_h5md_metadata(root, info.author);
  }

  void write_thermo() {
    if (thermo) thermo->write_buffered();
    if (thermo_resumed) thermo_resumed->write_buffered();
  }

  void flush() {
    try {
      write_thermo();
      if (observables) observables->flush();
    } catch (const SpaceError& e) {
      space_failed = true;
      throw std::runtime_error("cannot write run file '" + path + "': " + e.what());
    }
    h5_check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "H5Fflush", path);
    if (space) space->flushed();
  }

  // Closes every dataset and the file even when the last rows cannot be written (a full
  // disk: they are dropped, and what HDF5 already holds fits the room reserved), then
  // reports the first failure.
  void close() {
    std::exception_ptr error;
    try {
      flush();
    } catch (...) {
      error = std::current_exception();
    }
    try {
      if (observables) observables->close();
    } catch (...) {
      if (!error) error = std::current_exception();
    }
    if (thermo) thermo->close();
    if (thermo_resumed) thermo_resumed->close();
    if (warnings) warnings->close();
    space.reset();
    const herr_t closed = close_trimmed(file, path);
    if (error) std::rethrow_exception(error);
    h5_check(closed, "H5Fclose", path);
  }
};

RunFile::RunFile(const std::string& path, const RunFileInfo& info) : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  impl_->path = path;
  impl_->file = h5_take<H5File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate",
                                "run file '" + path + "'");
  impl_->space = std::make_unique<SpaceGuard>(impl_->file.get(), path);
  try {
    impl_->space->reserve(info.parameters_toml.size());
    impl_->write_header(info);
    impl_->thermo =
        std::make_unique<RecordTable<ThermoRecord>>(impl_->file.get(), "/thermo", thermo_rows_per_write, path);
    add_thermo_columns(*impl_->thermo);
    impl_->warnings = std::make_unique<io::WarningsTable>(impl_->file.get(), path, false);
  } catch (const SpaceError& e) {
    throw std::runtime_error("cannot write run file '" + path + "': " + e.what());
  }
}

RunFile::RunFile(const std::string& path, const RunFileResume& resume) : impl_(std::make_unique<Impl>()) {
  disable_hdf5_error_printing();
  impl_->path = path;
  try {
    impl_->file = H5File(io::open_existing_file(path, true));
    const hid_t file = impl_->file.get();
    impl_->space = std::make_unique<SpaceGuard>(file, path);
    impl_->space->reserve(0);  // a SpaceError is named with the file below
    const std::string format = io::read_string_attribute(file, "/", "format");
    if (format != run_format)
      throw std::runtime_error("format attribute is \"" + format + "\", expected \"" + run_format +
                               "\" (not a run file)");
    const std::int64_t version = io::read_int_attribute(file, "/", "format_version");
    if (version < run_format_version)
      throw std::runtime_error("format_version " + std::to_string(version) +
                               " was written by an earlier Tremor, in a layout this one does not continue (docs/"
                               "output.md, \"Older files\"); finish the run with that Tremor, or run its scene again "
                               "with --overwrite");
    if (version != run_format_version)
      throw std::runtime_error("format_version " + std::to_string(version) + " is not supported (this Tremor writes " +
                               std::to_string(run_format_version) + ")");
    // A checkpoint exists only in the shear phase, which wrote the shear start.
    ShearStart shear_start;
    shear_start.step = io::read_int_attribute(file, "/", "shear_start_step");
    shear_start.time = io::read_double_attribute(file, "/", "shear_start_time");
    impl_->shear_start = shear_start;
    if (io::read_string_dataset(file, "/parameters/toml") != resume.parameters_toml)
      throw std::runtime_error(
          "/parameters/toml differs from the checkpoint's configuration (the file belongs to "
          "another run)");
    if (!resume.run_id.empty()) {
      const htri_t has_id = H5Aexists(file, "run_id");
      const std::string id = has_id > 0 ? io::read_string_attribute(file, "/", "run_id") : std::string("none");
      if (id != resume.run_id)
        throw std::runtime_error("it belongs to run " + id + ", the checkpoint to run " + resume.run_id +
                                 " (a file of another run was copied in?)");
    }
    // The rows kept must be those written before the checkpoint's step.
    if (resume.thermo_rows > 0) {
      const auto steps = h5_take<H5Dataset>(H5Dopen2(file, "/thermo/step", H5P_DEFAULT), "H5Dopen2", "/thermo/step");
      const auto space = h5_take<H5Dataspace>(H5Dget_space(steps.get()), "H5Dget_space", "/thermo/step");
      hsize_t rows = 0;
      h5_check(H5Sget_simple_extent_dims(space.get(), &rows, nullptr), "H5Sget_simple_extent_dims", "/thermo/step");
      if (rows >= static_cast<hsize_t>(resume.thermo_rows)) {
        const hsize_t start = static_cast<hsize_t>(resume.thermo_rows) - 1, count = 1;
        auto file_space = h5_take<H5Dataspace>(H5Dget_space(steps.get()), "H5Dget_space", "/thermo/step");
        h5_check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, &start, nullptr, &count, nullptr),
                 "H5Sselect_hyperslab", "/thermo/step");
        const auto memory =
            h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", "/thermo/step");
        std::int64_t last = 0;
        h5_check(H5Dread(steps.get(), H5T_NATIVE_INT64, memory.get(), file_space.get(), H5P_DEFAULT, &last), "H5Dread",
                 "/thermo/step");
        if (last > resume.step)
          throw std::runtime_error("/thermo/step of row " + std::to_string(start) + " is " + std::to_string(last) +
                                   ", after the checkpoint's step " + std::to_string(resume.step) +
                                   " (the rows are not those of this checkpoint)");
      }
    }
    impl_->thermo_resumed = std::make_unique<io::ReopenedTable<ThermoRecord>>(file, "/thermo", resume.thermo_rows,
                                                                              thermo_rows_per_write, path);
    add_thermo_columns(*impl_->thermo_resumed);
    impl_->warnings = std::make_unique<io::WarningsTable>(file, path, true);
  } catch (const std::exception& e) {
    impl_->warnings.reset();
    impl_->thermo_resumed.reset();
    impl_->file.reset();
    throw std::runtime_error("run file '" + path + "': " + e.what());
  }
}

std::string read_run_id(const std::string& path) {
  disable_hdf5_error_printing();
  try {
    const H5File file(io::open_existing_file(path, false));
    const htri_t has_id = H5Aexists(file.get(), "run_id");
    h5_check(has_id, "H5Aexists", "attribute 'run_id' of /");
    return has_id > 0 ? io::read_string_attribute(file.get(), "/", "run_id") : std::string();
  } catch (const std::exception& e) {
    throw std::runtime_error("run file '" + path + "': " + e.what());
  }
}

RunFile::~RunFile() {
  try {
    if (impl_->file.valid()) impl_->close();
  } catch (const std::exception& e) {
    if (impl_->space_failed || (impl_->space && impl_->space->failed())) return;  // reported by the write that failed
    std::cerr << "tremor: error closing " << impl_->path << ": " << e.what() << '\n';
  } catch (...) {
    std::cerr << "tremor: unknown error closing " << impl_->path << '\n';
  }
}

void RunFile::append_thermo(const ThermoRecord& record) {
  try {
    if (impl_->thermo)
      impl_->thermo->append(record);
    else
      impl_->thermo_resumed->append(record);
  } catch (const SpaceError& e) {
    impl_->space_failed = true;
    throw std::runtime_error("cannot write run file '" + impl_->path + "': " + e.what());
  }
}

void RunFile::flush() { impl_->flush(); }

std::int64_t RunFile::thermo_count() const {
  return impl_->thermo ? impl_->thermo->rows() : impl_->thermo_resumed->rows();
}

const std::string& RunFile::path() const { return impl_->path; }

void RunFile::record_shear_start(const ShearStart& start) {
  if (impl_->shear_start) throw std::logic_error("the shear start of " + impl_->path + " is already recorded");
  const std::string root = impl_->where("/");
  try {
    write_int_attribute(impl_->file.get(), "shear_start_step", start.step, root);
    write_double_attribute(impl_->file.get(), "shear_start_time", start.time, root);
  } catch (const SpaceError& e) {
    impl_->space_failed = true;
    throw std::runtime_error("cannot write run file '" + impl_->path + "': " + e.what());
  }
  impl_->shear_start = start;
}

std::optional<ShearStart> RunFile::shear_start() const { return impl_->shear_start; }

void RunFile::append_warning(std::int64_t step, const std::string& message) {
  try {
    impl_->warnings->append(step, message);
  } catch (const SpaceError& e) {
    impl_->space_failed = true;
    throw std::runtime_error("cannot write run file '" + impl_->path + "': " + e.what());
  }
}

std::int64_t RunFile::file_id() const { return impl_->file.get(); }

ObservablesWriter& RunFile::create_observables(const ObservablesHeader& header) {
  if (impl_->observables) throw std::logic_error("/observables already created in " + impl_->path);
  try {
    impl_->observables = std::make_unique<ObservablesWriter>(impl_->file.get(), impl_->path, header);
  } catch (const SpaceError& e) {
    throw std::runtime_error("cannot write run file '" + impl_->path + "': " + e.what());
  }
  return *impl_->observables;
}

ObservablesWriter& RunFile::resume_observables(const ObservablesHeader& header, std::int64_t samples) {
  if (impl_->observables) throw std::logic_error("/observables already created in " + impl_->path);
  if (!impl_->thermo_resumed) return create_observables(header);
  impl_->observables = std::make_unique<ObservablesWriter>(impl_->file.get(), impl_->path, header, samples);
  return *impl_->observables;
}

ObservablesWriter* RunFile::observables() { return impl_->observables.get(); }

}  // namespace tremor
