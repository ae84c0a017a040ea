#pragma once
// run.h5 writer (HDF5 C API). Layout in docs/output.md:
//   /h5md                H5MD 1.1 metadata (author, creator, the units module)
//   /parameters          resolved scene TOML as a string dataset `toml`, plus attributes
//   /thermo/<column>     1-D appendable datasets, one entry per thermo sample
//   /samples             layer measurements of the shear phase (create_observables())
// Root attributes: tremor_version, kokkos_version, backend (execution space name), threads,
// and from the start of the shear on, shear_start_step and shear_start_time.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "src/observables/records.hpp"

namespace tremor {

class ObservablesWriter;  // src/io/observables_file.hpp
struct ObservablesHeader;

// The format_version of the run files this Tremor writes (docs/output.md); the readers
// (tremor analyze, export, python/tremor_io) also read every earlier one.
inline constexpr std::int64_t run_file_format_version = 2;

// One step counter and one clock for the whole run: the step index counts from the run's
// first step (the first of the preparation), the time from that step's start, through the
// preparation and the shear alike. The shear starts at this step and time (root attributes
// shear_start_step, shear_start_time of run.h5); the drive clock of the walls (the phase of
// the vibration, WallState::time) is the run time minus shear_start_time.
struct ShearStart {
  std::int64_t step = 0;
  double time = 0;
};

struct RunFileInfo {
  std::string parameters_toml;  // resolved configuration text
  std::string tremor_version;
  std::string kokkos_version;  // e.g. "3.4.1"
  std::string backend;         // e.g. "OpenMP"
  int threads = 1;
  std::string kernels = "host";  // the kernel set, "host" or "portable" (--kernels)
  std::string run_id;            // the run's identity (root attributes run_id, scene_hash)
  std::string scene_hash;
  std::string author;  // /h5md/author (output.author); empty: the login name
};

// How a resumed run (`tremor run --resume DIR`, docs/output.md) continues an existing file.
struct RunFileResume {
  std::int64_t thermo_rows = 0;  // /thermo rows to keep (the checkpoint's); later rows are dropped
  std::string parameters_toml;   // the checkpoint's configuration: must equal /parameters/toml
  std::string run_id;            // the checkpoint's run_id: must equal the file's (empty: a version-2 checkpoint)
  std::int64_t step = 0;         // the checkpoint's simulation step: the kept rows must end at or before it
};

// The run_id root attribute of the run file `path` ("" for a file written without one).
// Throws std::runtime_error naming the file if it is missing or cannot be read.
std::string read_run_id(const std::string& path);

// Once, first thing in `main`: HDF5 runs no exit-time close of files left open (after an I/O
// error a file whose close failed stays in HDF5's tables, and closing it again at exit
// crashed), and a file-size limit (`ulimit -f`) makes writes fail with EFBIG instead of
// killing the process with SIGXFSZ, so that it is reported like a full disk.
void prepare_process_for_file_errors();

class RunFile {
 public:
  // Creates (truncates) the file and writes /parameters, the root attributes and the H5MD
  // metadata /h5md (src/io/h5md.hpp).
  // Throws std::runtime_error with the path on failure.
  RunFile(const std::string& path, const RunFileInfo& info);
  // Reopens the existing file read-write to continue it: checks format "tremor-run",
  // format_version run_file_format_version and /parameters/toml, reads the shear start, and
  // shortens every /thermo dataset to
  // resume.thermo_rows rows. Throws std::runtime_error naming the file if it is missing,
  // damaged or truncated, has fewer rows, or belongs to another configuration.
  RunFile(const std::string& path, const RunFileResume& resume);
  ~RunFile();
  RunFile(const RunFile&) = delete;
  RunFile& operator=(const RunFile&) = delete;

  // Buffers the record; the buffer is written to the file when full or on flush().
  void append_thermo(const ThermoRecord& record);
  // Writes buffered records (thermo and observables) and flushes the file to disk: a
  // reader then sees them all.
  void flush();
  std::int64_t thermo_count() const;  // records appended so far (written or buffered)
  const std::string& path() const;

  // Writes the root attributes shear_start_step and shear_start_time (once, when the shear
  // starts). std::logic_error for a second call or a reopened file.
  void record_shear_start(const ShearStart& start);
  // The shear start written or, for a reopened file, read (nullopt before the shear).
  std::optional<ShearStart> shear_start() const;

  // Appends a warning to /warnings (src/io/run_warnings.hpp) at once, with the run's step
  // (-1 before the first).
  void append_warning(std::int64_t step, const std::string& message);

  // The open HDF5 file (an hid_t), for writers of further groups.
  std::int64_t file_id() const;
  // Creates /observables (src/io/observables_file.hpp) and returns its writer, owned by
  // this file: flush() writes its buffered samples, and it is closed before the file.
  // Once per file (std::logic_error on a second call).
  ObservablesWriter& create_observables(const ObservablesHeader& header);
  // For a reopened file: reopens /observables, checks its attributes against `header` and
  // shortens it to `samples` samples; otherwise as create_observables().
  ObservablesWriter& resume_observables(const ObservablesHeader& header, std::int64_t samples);
  // The writer of create_observables() or resume_observables(), or nullptr before it.
  ObservablesWriter* observables();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tremor
