// `tremor export`: H5MD snapshots (or final.h5) to extended XYZ and LAMMPS dump text files
// (docs/export.md).
#include "src/io/export.hpp"

#include <fmt/format.h>
#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <regex>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "src/config/config.hpp"
#include "src/files/atomic_write.hpp"
#include "src/h5/handle.hpp"
#include "src/h5/reader.hpp"
#include "src/io/contact_snapshots.hpp"

namespace tremor::io {
namespace {

namespace fs = std::filesystem;
using h5::h5_check;
using h5::h5_take;
using h5::H5Dataspace;
using h5::H5Reader;

constexpr const char* kParticles = "/particles/all";

bool is_file(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

// The extents of a dataset, refused unless its rank is `rank`.
std::vector<hsize_t> extents(const H5Reader& r, const std::string& path, int rank) {
  const h5::H5Dataset dataset = r.open_dataset(path);
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", r.where(path));
  const int found = H5Sget_simple_extent_ndims(space.get());
  if (found < 0) h5::throw_hdf5_error("H5Sget_simple_extent_ndims", r.where(path));
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(found, 0)));
  if (found > 0)
    h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "H5Sget_simple_extent_dims", r.where(path));
  if (found != rank)
    r.fail(fmt::format("dataset {} has shape {}, expected rank {}", path, H5Reader::shape_text(dims), rank));
  return dims;
}

// Row `row` of a dataset [S][...] (every trailing element of that row), converted to `T`.
template <class T>
std::vector<T> read_row(const H5Reader& r, const std::string& path, std::size_t row, hid_t memory_type) {
  const h5::H5Dataset dataset = r.open_dataset(path);
  const auto type = h5_take<h5::H5Datatype>(H5Dget_type(dataset.get()), "H5Dget_type", r.where(path));
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) r.fail(fmt::format("dataset {} is not numeric", path));
  // The storage must hold what the extent claims (a damaged file could claim more).
  static_cast<void>(h5::checked_element_count(dataset.get(), r.where(path)));
  const auto space = h5_take<H5Dataspace>(H5Dget_space(dataset.get()), "H5Dget_space", r.where(path));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1) r.fail(fmt::format("dataset {} is not an array of snapshots", path));
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  h5_check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "H5Sget_simple_extent_dims", r.where(path));
  if (row >= dims[0]) r.fail(fmt::format("dataset {} has {} rows, not row {}", path, dims[0], row));
  std::vector<hsize_t> start(dims.size(), 0), count = dims;
  start[0] = row;
  count[0] = 1;
  std::size_t elements = 1;
  for (std::size_t k = 1; k < dims.size(); ++k) elements *= static_cast<std::size_t>(dims[k]);
  h5_check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
           "H5Sselect_hyperslab", r.where(path));
  const hsize_t memory_extent = elements;
  const auto memory =
      h5_take<H5Dataspace>(H5Screate_simple(1, &memory_extent, nullptr), "H5Screate_simple", r.where(path));
  std::vector<T> out(elements);
  if (elements > 0)
    h5_check(H5Dread(dataset.get(), memory_type, memory.get(), space.get(), H5P_DEFAULT, out.data()), "H5Dread",
             r.where(path));
  return out;
}

void require_finite(const H5Reader& r, const std::string& path, const std::vector<double>& values) {
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k]))
      r.fail(fmt::format("dataset {} has the non-finite value {} at element {}", path, values[k], k));
}

// Checks what every frame needs, whatever its source; `where` names the file.
void check_frame(const ExportFrame& f, const std::string& where) {
  const std::size_t n = f.size();
  if (n == 0) throw std::runtime_error(fmt::format("{}: the snapshot has no grains", where));
  if (f.type.size() != n || f.radius.size() != n || f.position.size() != 3 * n || f.velocity.size() != 3 * n ||
      f.omega.size() != 3 * n)
    throw std::runtime_error(fmt::format("{}: the grain datasets differ in length", where));
  if (!(std::isfinite(f.L) && f.L > 0))
    throw std::runtime_error(fmt::format("{}: the cell side L = {} is not positive", where, f.L));
  if (!std::isfinite(f.time)) throw std::runtime_error(fmt::format("{}: the time {} is not finite", where, f.time));
  for (std::size_t i = 0; i < n; ++i) {
    if (f.type[i] < 0 || f.type[i] > 2)
      throw std::runtime_error(fmt::format("{}: grain id {} has the type {} (0 bottom wall, 1 top wall, 2 free)", where,
                                           f.id[i], f.type[i]));
    if (!(f.radius[i] > 0))
      throw std::runtime_error(fmt::format("{}: grain id {} has the radius {}", where, f.id[i], f.radius[i]));
  }
}

// The step of final.h5 and what its walls' (drive) clock lacks of the run's time, from
// run.h5 next to it: the scene's shear steps after the shear start (run.h5 root attributes;
// a file of format 1, without them, counted the snapshots from the shear start, as here).
struct FinalClock {
  std::int64_t step = 0;
  double time_offset = 0;
};
std::optional<FinalClock> final_clock(const fs::path& final_path) {
  const fs::path run = final_path.parent_path() / "run.h5";
  if (!is_file(run)) return std::nullopt;
  H5Reader r;
  r.file_name = run.string();
  h5::open_hdf5_file(r, r.file_name);
  const Config config =
      parse_stored_config(r.read_string_dataset("/parameters/toml"), r.file_name + ":/parameters/toml");
  FinalClock clock;
  clock.step = config.derived.shear_steps;
  const std::optional<double> start_step = r.numeric_attribute("/", "shear_start_step");
  const std::optional<double> start_time = r.numeric_attribute("/", "shear_start_time");
  if (start_step && start_time) {
    clock.step += static_cast<std::int64_t>(*start_step);
    clock.time_offset = *start_time;
  }
  return clock;
}

bool has_snapshots(const H5Reader& r) { return r.exists(std::string(kParticles) + "/position/value"); }

}  // namespace

ExportFormat parse_export_format(const std::string& word) {
  if (word == "extxyz") return ExportFormat::extxyz;
  if (word == "lammps-dump") return ExportFormat::lammps_dump;
  throw ConfigError(fmt::format("--format {}: must be extxyz or lammps-dump", word));
}

const char* export_format_name(ExportFormat format) {
  return format == ExportFormat::extxyz ? "extxyz" : "lammps-dump";
}

std::vector<std::size_t> select_frames(const std::string& selection, std::size_t count) {
  const auto n = static_cast<long long>(count);
  long long start = 0, stop = n, step = 1;
  std::smatch m;
  const std::regex one(R"(\s*(-?[0-9]+)\s*)");
  const std::regex slice(R"(\s*(-?[0-9]*)\s*:\s*(-?[0-9]*)\s*(?::\s*([0-9]*)\s*)?)");
  const auto number = [&](const std::string& text) {
    try {
      return std::stoll(text);
    } catch (const std::exception&) {
      throw ConfigError(fmt::format("--frames {}: {} is out of range", selection, text));
    }
  };
  // Python's rule for slice bounds: negative counts from the end, then clamped to [0, n].
  const auto bound = [&](long long k) { return std::clamp(k < 0 ? k + n : k, 0LL, n); };
  if (selection == "all") {
  } else if (selection == "last") {
    start = n - 1;
  } else if (std::regex_match(selection, m, one)) {
    const long long k = number(m[1].str());
    const long long index = k < 0 ? k + n : k;
    if (index < 0 || index >= n)
      throw ConfigError(fmt::format("--frames {}: out of range: there {} {} snapshot{}{}", selection,
                                    count == 1 ? "is" : "are", count, count == 1 ? "" : "s",
                                    count == 0 ? std::string() : fmt::format(" (0 to {})", n - 1)));
    start = index;
    stop = index + 1;
  } else if (std::regex_match(selection, m, slice)) {
    if (m[1].length() > 0) start = bound(number(m[1].str()));
    if (m[2].length() > 0) stop = bound(number(m[2].str()));
    if (m[3].matched && m[3].length() > 0) step = number(m[3].str());
    if (step < 1) throw ConfigError(fmt::format("--frames {}: the step K of N:M:K must be >= 1", selection));
  } else {
    throw ConfigError(
        fmt::format("--frames {}: expected all, last, N or N:M:K (a Python slice of the snapshots)", selection));
  }
  std::vector<std::size_t> frames;
  for (long long k = std::max(start, 0LL); k < stop; k += step) frames.push_back(static_cast<std::size_t>(k));
  if (frames.empty())
    throw ConfigError(
        fmt::format("--frames {}: selects none of the {} snapshot{}", selection, count, count == 1 ? "" : "s"));
  return frames;
}

double ExportFrame::z_low() const {
  double z = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < size(); ++i) z = std::min(z, position[3 * i + 2] - radius[i]);
  return z;
}

double ExportFrame::z_high() const {
  double z = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < size(); ++i) z = std::max(z, position[3 * i + 2] + radius[i]);
  return z;
}

ExportSource find_export_source(const std::string& run_dir) {
  h5::disable_hdf5_error_printing();
  const fs::path given(run_dir);
  std::error_code ec;
  ExportSource source;
  fs::path run, final_file;
  if (fs::is_directory(given, ec)) {
    run = given / "run.h5";
    final_file = given / "final.h5";
  } else if (is_file(given) && given.filename() == "final.h5") {
    final_file = given;
  } else if (is_file(given)) {
    run = given;
    final_file = given.parent_path() / "final.h5";
  } else {
    throw std::runtime_error(fmt::format("{}: no such run directory or file", run_dir));
  }
  if (!run.empty() && is_file(run)) {
    H5Reader r;
    r.file_name = run.string();
    h5::open_hdf5_file(r, r.file_name);
    if (has_snapshots(r)) {
      const std::string position = std::string(kParticles) + "/position/value";
      const std::vector<hsize_t> dims = extents(r, position, 3);
      if (dims[2] != 3)
        r.fail(fmt::format("dataset {} has shape {}, expected [S][N][3]", position, H5Reader::shape_text(dims)));
      source.path = r.file_name;
      source.snapshots = true;
      source.frames = static_cast<std::size_t>(dims[0]);
      source.grains = static_cast<std::size_t>(dims[1]);
      if (source.frames > 0) return source;
      source.note = fmt::format("{} has no snapshots yet", r.file_name);
    } else {
      source.note = fmt::format("{} has no particle snapshots (output.snapshot_every = 0)", r.file_name);
    }
  }
  if (!is_file(final_file)) {
    if (!source.note.empty())
      throw std::runtime_error(
          fmt::format("{}, and there is no {} (the run has not finished)", source.note, final_file.string()));
    throw std::runtime_error(fmt::format("{}: neither {} with snapshots nor {} found", run_dir,
                                         run.empty() ? std::string("run.h5") : run.string(), final_file.string()));
  }
  H5Reader r;
  r.file_name = final_file.string();
  h5::open_hdf5_file(r, r.file_name);
  const std::optional<std::string> format = r.root_string_attribute("format");
  if (format != "tremor-packing")
    r.fail(fmt::format("root attribute format is {}, expected \"tremor-packing\"",
                       format ? "\"" + *format + "\"" : "missing"));
  source.path = r.file_name;
  source.snapshots = false;
  source.frames = 1;
  source.grains = static_cast<std::size_t>(extents(r, "/grains/id", 1)[0]);
  source.note = source.note.empty() ? std::string() : source.note + "; using the final state " + r.file_name;
  return source;
}

ExportFrame read_export_frame(const ExportSource& source, std::size_t index) {
  h5::disable_hdf5_error_printing();
  if (index >= source.frames)
    throw std::runtime_error(fmt::format("{}: snapshot {} requested of {}", source.path, index, source.frames));
  H5Reader r;
  r.file_name = source.path;
  h5::open_hdf5_file(r, r.file_name);
  ExportFrame f;
  if (source.snapshots) {
    const std::string p = kParticles;
    const std::size_t n = source.grains;
    // Every element must hold the same snapshots of the same grains as position.
    const auto require_shape = [&](const std::string& name, std::size_t components) {
      const std::string path = p + "/" + name;
      const std::vector<hsize_t> dims = extents(r, path, components == 0 ? 1 : components == 1 ? 2 : 3);
      const bool fits =
          dims[0] == source.frames && (components == 0 || dims[1] == n) && (components <= 1 || dims[2] == components);
      if (!fits)
        r.fail(fmt::format("dataset {} has shape {}, expected [{}]{}{}", path, H5Reader::shape_text(dims),
                           source.frames, components == 0 ? "" : fmt::format("[{}]", n),
                           components > 1 ? fmt::format("[{}]", components) : std::string()));
      return path;
    };
    const std::string step_path = require_shape("position/step", 0);
    const std::string time_path = require_shape("position/time", 0);
    const std::string edges_path = p + "/box/edges/value";
    const std::vector<hsize_t> edges_dims = extents(r, edges_path, 2);
    if (edges_dims[0] != source.frames || edges_dims[1] != 3)
      r.fail(fmt::format("dataset {} has shape {}, expected [{}][3]", edges_path, H5Reader::shape_text(edges_dims),
                         source.frames));
    f.step = read_row<long long>(r, step_path, index, H5T_NATIVE_LLONG).at(0);
    f.time = read_row<double>(r, time_path, index, H5T_NATIVE_DOUBLE).at(0);
    const std::vector<double> edges = read_row<double>(r, edges_path, index, H5T_NATIVE_DOUBLE);
    require_finite(r, edges_path, edges);
    if (edges[0] != edges[1])
      r.fail(
          fmt::format("dataset {} row {}: the periodic sides {} and {} differ", edges_path, index, edges[0], edges[1]));
    f.L = edges[0];
    f.position = read_row<double>(r, require_shape("position/value", 3), index, H5T_NATIVE_DOUBLE);
    f.velocity = read_row<double>(r, require_shape("velocity/value", 3), index, H5T_NATIVE_DOUBLE);
    f.omega = read_row<double>(r, require_shape("omega/value", 3), index, H5T_NATIVE_DOUBLE);
    f.radius = read_row<double>(r, require_shape("radius/value", 1), index, H5T_NATIVE_DOUBLE);
    f.id = read_row<int>(r, require_shape("id/value", 1), index, H5T_NATIVE_INT);
    f.type = read_row<int>(r, require_shape("species/value", 1), index, H5T_NATIVE_INT);
    require_finite(r, p + "/position/value", f.position);
    require_finite(r, p + "/velocity/value", f.velocity);
    require_finite(r, p + "/omega/value", f.omega);
    require_finite(r, p + "/radius/value", f.radius);
    check_frame(f, fmt::format("{}: {} snapshot {} (step {})", source.path, p, index, f.step));
    return f;
  }
  const std::size_t n = source.grains;
  const auto column = [&](const char* name, std::size_t components) {
    const std::string path = std::string("/grains/") + name;
    std::vector<double> values =
        r.read_shaped(path, components == 1 ? std::vector<hsize_t>{n} : std::vector<hsize_t>{n, components},
                      components == 1 ? "[n]" : "[n][3]");
    require_finite(r, path, values);
    return values;
  };
  const auto to_int = [&](const char* name) {
    const std::vector<double> values = column(name, 1);
    std::vector<int> out(values.size());
    for (std::size_t k = 0; k < values.size(); ++k) {
      if (values[k] != std::floor(values[k]) || std::abs(values[k]) > 2e9)
        r.fail(fmt::format("dataset /grains/{} has the non-integer value {} at element {}", name, values[k], k));
      out[k] = static_cast<int>(values[k]);
    }
    return out;
  };
  f.id = to_int("id");
  f.type = to_int("type");
  f.radius = column("radius", 1);
  f.position = column("position", 3);
  f.velocity = column("velocity", 3);
  f.omega = column("omega", 3);
  const std::optional<double> L = r.numeric_attribute("/", "L");
  if (!L) r.fail("missing root attribute L");
  f.L = *L;
  r.require("/walls", "group");
  const std::optional<double> time = r.numeric_attribute("/walls", "time");
  if (!time) r.fail("missing attribute time of /walls");
  const std::optional<FinalClock> clock = final_clock(fs::path(source.path));
  if (!clock)
    throw std::runtime_error(
        fmt::format("{}: the step of the final state comes from the run's run.h5, which is not next "
                    "to it",
                    source.path));
  f.step = clock->step;
  f.time = clock->time_offset + *time;
  check_frame(f, source.path);
  return f;
}

// Numbers are written with fmt's "{}": the shortest text that reads back to the same double.
void append_extxyz_frame(std::string& out, const ExportFrame& f) {
  const double z_low = f.z_low(), z_high = f.z_high();
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{}\n", f.size());
  // The cell's third vector spans the grains in z; Origin (OVITO) puts its corner at z_low.
  fmt::format_to(it,
                 "Lattice=\"{} 0 0 0 {} 0 0 0 {}\" Origin=\"0 0 {}\" pbc=\"T T F\" Step={} Time={} "
                 "Properties=pos:R:3:radius:R:1:type:I:1:id:I:1:velo:R:3:omega:R:3\n",
                 f.L, f.L, z_high - z_low, z_low, f.step, f.time);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double* x = &f.position[3 * i];
    const double* v = &f.velocity[3 * i];
    const double* w = &f.omega[3 * i];
    fmt::format_to(it, "{} {} {} {} {} {} {} {} {} {} {} {}\n", x[0], x[1], x[2], f.radius[i], f.type[i], f.id[i], v[0],
                   v[1], v[2], w[0], w[1], w[2]);
  }
}

void append_lammps_dump_frame(std::string& out, const ExportFrame& f) {
  auto it = std::back_inserter(out);
  // LAMMPS ids and types start at 1: id + 1, and types 1 bottom wall, 2 top wall, 3 free (as
  // bench/vs_lammps/tremor_to_lammps.py numbers them).
  fmt::format_to(it, "ITEM: TIME\n{}\nITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{}\n", f.time, f.step, f.size());
  fmt::format_to(it, "ITEM: BOX BOUNDS pp pp ff\n0 {}\n0 {}\n{} {}\n", f.L, f.L, f.z_low(), f.z_high());
  out += "ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz\n";
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double* x = &f.position[3 * i];
    const double* v = &f.velocity[3 * i];
    const double* w = &f.omega[3 * i];
    fmt::format_to(it, "{} {} {} {} {} {} {} {} {} {} {} {}\n", static_cast<long long>(f.id[i]) + 1, f.type[i] + 1,
                   f.radius[i], x[0], x[1], x[2], v[0], v[1], v[2], w[0], w[1], w[2]);
  }
}

void append_dump_local_frame(std::string& out, const ContactFrameRead& frame, const ExportFrame& snapshot) {
  auto it = std::back_inserter(out);
  const ContactFrame& c = frame.contacts;
  fmt::format_to(it, "ITEM: TIME\n{}\nITEM: TIMESTEP\n{}\nITEM: NUMBER OF ENTRIES\n{}\n", frame.time, frame.step,
                 c.size());
  fmt::format_to(it, "ITEM: BOX BOUNDS pp pp ff\n0 {}\n0 {}\n{} {}\n", snapshot.L, snapshot.L, snapshot.z_low(),
                 snapshot.z_high());
  out += "ITEM: ENTRIES index id1 id2 fnx fny fnz ftx fty ftz bx by bz overlap\n";
  for (std::size_t k = 0; k < c.size(); ++k) {
    const double* fn = &c.force_normal[3 * k];
    const double* ft = &c.force_tangential[3 * k];
    const double* b = &c.branch[3 * k];
    fmt::format_to(it, "{} {} {} {} {} {} {} {} {} {} {} {} {}\n", k + 1, static_cast<long long>(c.id_first[k]) + 1,
                   static_cast<long long>(c.id_second[k]) + 1, fn[0], fn[1], fn[2], ft[0], ft[1], ft[2], b[0], b[1],
                   b[2], c.overlap[k]);
  }
}

namespace {

// `tremor export --contacts`: every selected contact frame of run.h5, each with the box of the
// snapshot at its step.
ExportSummary export_contacts(const ExportCommand& c) {
  if (!c.format.empty() && c.format != "lammps-dump")
    throw ConfigError(
        fmt::format("--format {}: --contacts writes a LAMMPS dump local file (--format lammps-dump, or "
                    "none)",
                    c.format));
  const ExportSource source = find_export_source(c.run_dir);
  if (!source.snapshots)
    throw std::runtime_error(
        fmt::format("{}: no particle snapshots, hence no contacts (output.contacts_every needs "
                    "output.snapshot_every)",
                    source.path));
  const std::int64_t count = contact_frame_count(source.path);
  if (count == 0)
    throw std::runtime_error(
        fmt::format("{} has no contact frames (output.contacts_every = 0, or none written yet)", source.path));
  const std::vector<std::size_t> frames = select_frames(c.frames, static_cast<std::size_t>(count));
  // The snapshot of each contact frame, by step.
  H5Reader r;
  r.file_name = source.path;
  h5::open_hdf5_file(r, r.file_name);
  const std::vector<double> snapshot_steps =
      r.read_shaped(std::string(kParticles) + "/position/step", {static_cast<hsize_t>(source.frames)}, "[S]");
  ExportSummary summary;
  summary.source = source.path + ":/connectivity/contacts";
  summary.out = !c.file.empty() ? c.file : (fs::path(source.path).parent_path() / "contacts.dump").string();
  files::write_atomically(summary.out, "export", [&](const std::string& tmp) {
    std::FILE* file = std::fopen(tmp.c_str(), "wb");
    if (file == nullptr) throw std::runtime_error(fmt::format("cannot create '{}': {}", tmp, std::strerror(errno)));
    std::string text;
    bool ok = true;
    try {
      for (std::size_t k = 0; k < frames.size() && ok; ++k) {
        const ContactFrameRead frame = read_contact_frame(source.path, static_cast<std::int64_t>(frames[k]));
        const auto at = std::find(snapshot_steps.begin(), snapshot_steps.end(), static_cast<double>(frame.step));
        if (at == snapshot_steps.end())
          throw std::runtime_error(fmt::format("{}: contact frame {} (step {}) has no particle snapshot at its step",
                                               source.path, frames[k], frame.step));
        const ExportFrame snapshot = read_export_frame(source, static_cast<std::size_t>(at - snapshot_steps.begin()));
        if (k == 0) summary.first_step = frame.step;
        summary.last_step = frame.step;
        summary.contacts += frame.contacts.size();
        text.clear();
        append_dump_local_frame(text, frame, snapshot);
        ok = std::fwrite(text.data(), 1, text.size(), file) == text.size();
      }
    } catch (...) {
      std::fclose(file);
      throw;
    }
    const int saved = errno;
    if (std::fclose(file) != 0 || !ok)
      throw std::runtime_error(fmt::format("cannot write '{}': {}", tmp, std::strerror(ok ? errno : saved)));
  });
  summary.frames = frames.size();
  return summary;
}

}  // namespace

ExportSummary export_run(const ExportCommand& c) {
  if (c.contacts) return export_contacts(c);
  if (c.format.empty()) throw ConfigError("--format is required: extxyz or lammps-dump (or --contacts)");
  const ExportFormat format = parse_export_format(c.format);
  const ExportSource source = find_export_source(c.run_dir);
  const std::vector<std::size_t> frames = select_frames(c.frames, source.frames);
  ExportSummary summary;
  summary.source = source.snapshots ? source.path + ":" + kParticles : source.path;
  summary.grains = source.grains;
  if (c.file.empty()) {
    std::error_code ec;
    const fs::path dir =
        fs::is_directory(fs::path(c.run_dir), ec) ? fs::path(c.run_dir) : fs::path(source.path).parent_path();
    summary.out = (dir / (format == ExportFormat::extxyz ? "particles.xyz" : "particles.lammpstrj")).string();
  } else {
    summary.out = c.file;
  }
  if (!source.note.empty()) std::fprintf(stderr, "tremor export: note: %s\n", source.note.c_str());
  files::write_atomically(summary.out, "export", [&](const std::string& tmp) {
    std::FILE* file = std::fopen(tmp.c_str(), "wb");
    if (file == nullptr) throw std::runtime_error(fmt::format("cannot create '{}': {}", tmp, std::strerror(errno)));
    std::string text;
    bool ok = true;
    for (std::size_t k = 0; k < frames.size() && ok; ++k) {
      const ExportFrame frame = read_export_frame(source, frames[k]);
      if (k == 0) summary.first_step = frame.step;
      summary.last_step = frame.step;
      text.clear();
      if (format == ExportFormat::extxyz)
        append_extxyz_frame(text, frame);
      else
        append_lammps_dump_frame(text, frame);
      ok = std::fwrite(text.data(), 1, text.size(), file) == text.size();
    }
    const int saved = errno;
    if (std::fclose(file) != 0 || !ok)
      throw std::runtime_error(fmt::format("cannot write '{}': {}", tmp, std::strerror(ok ? errno : saved)));
  });
  summary.frames = frames.size();
  return summary;
}

int export_command(const ExportCommand& c) {
  const ExportSummary s = export_run(c);
  if (c.contacts) {
    std::fprintf(stderr, "%s\n",
                 fmt::format("tremor export: wrote {} ({} frame{}, {} contacts in all, steps {} to {}) from {}", s.out,
                             s.frames, s.frames == 1 ? "" : "s", s.contacts, s.first_step, s.last_step, s.source)
                     .c_str());
    return 0;
  }
  std::fprintf(stderr, "%s\n",
               fmt::format("tremor export: wrote {} ({} frame{} of {} grains, steps {} to {}) from {}", s.out, s.frames,
                           s.frames == 1 ? "" : "s", s.grains, s.first_step, s.last_step, s.source)
                   .c_str());
  return 0;
}

}  // namespace tremor::io
