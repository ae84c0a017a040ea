#pragma once
// `tremor export RUN_DIR` (docs/export.md): the particle snapshots of a run (the H5MD
// /particles/all of run.h5, or final.h5 when the run stored none) as text files that the
// usual viewers and codes read: extended XYZ (ASE, OVITO) or a LAMMPS dump (LAMMPS
// read_dump and rerun, OVITO). Host code only: HDF5, no Kokkos.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/io/contact_snapshots.hpp"

namespace tremor::io {

enum class ExportFormat { extxyz, lammps_dump };

// "extxyz" or "lammps-dump"; throws ConfigError naming the word otherwise.
ExportFormat parse_export_format(const std::string& word);
const char* export_format_name(ExportFormat format);

// The snapshot indices (ascending, 0-based) that --frames selects of `count` snapshots:
// "all", "last", "N" (one snapshot) or "N:M:K" as a Python slice (start N, stop M exclusive,
// step K >= 1; any part may be left out, negative N and M count from the end). Throws
// ConfigError naming the text for a malformed selection or one that selects nothing.
std::vector<std::size_t> select_frames(const std::string& selection, std::size_t count);

// One snapshot of every grain, rows in file order (by permanent id).
struct ExportFrame {
  std::int64_t step = 0;  // time-step index from the start of the run (format 1: of the shear phase)
  double time = 0;        // time since the start of the run [tau] (format 1: since the shear start)
  double L = 0;           // periodic side in x and y [d]
  std::vector<int> id;    // permanent ids
  std::vector<int> type;  // 0 bottom wall, 1 top wall, 2 free
  std::vector<double> radius;
  std::vector<double> position, velocity, omega;  // [3 N], row-major
  std::size_t size() const { return id.size(); }
  // The box in z of the exported files: from the lowest to the highest sphere surface, so
  // that every grain (wall grains included) lies inside it.
  double z_low() const;
  double z_high() const;
};

// Where the frames come from: RUN_DIR/run.h5's /particles/all, or RUN_DIR/final.h5.
struct ExportSource {
  std::string path;        // the HDF5 file
  bool snapshots = false;  // true: run.h5 snapshots; false: final.h5 (one frame)
  std::size_t frames = 0;  // snapshots available
  std::size_t grains = 0;  // N
  std::string note;        // said to the user (e.g. why final.h5 is used)
};

// Finds the source in `run_dir` (a run directory, or a run.h5 or final.h5 file). Throws
// std::runtime_error naming the files when there is neither, or one is damaged.
ExportSource find_export_source(const std::string& run_dir);
// Reads snapshot `index` (< source.frames). Throws std::runtime_error naming the file and the
// dataset on a missing dataset, a wrong shape or a non-finite value.
ExportFrame read_export_frame(const ExportSource& source, std::size_t index);

// The text of one frame in each format (appended to `out`).
void append_extxyz_frame(std::string& out, const ExportFrame& frame);
void append_lammps_dump_frame(std::string& out, const ExportFrame& frame);

struct ExportCommand {
  std::string run_dir;
  std::string format;          // --format
  std::string frames = "all";  // --frames
  std::string out;             // --out FILE; empty: RUN_DIR/particles.xyz or particles.lammpstrj
  bool contacts = false;       // --contacts: the contact frames as a LAMMPS dump local file
};

// The text of one contact frame (output.contacts_every, src/io/contact_snapshots.hpp) as
// LAMMPS `dump local` writes it (docs/export.md): the box of the snapshot at the same step,
// then one line per contact: index, the two ids (+ 1, as the atom dump numbers them), the
// normal and tangential force on the first from the second, the branch vector and the
// overlap.
void append_dump_local_frame(std::string& out, const ContactFrameRead& contacts, const ExportFrame& snapshot);

struct ExportSummary {
  std::string out;
  std::string source;
  std::size_t frames = 0;
  std::size_t grains = 0;
  std::size_t contacts = 0;  // --contacts: over every frame written
  std::int64_t first_step = 0, last_step = 0;
};

// Writes the file (atomically, through FILE.tmp). Throws ConfigError for a bad --format or
// --frames, std::runtime_error for unreadable input or a failed write (naming the file).
ExportSummary export_run(const ExportCommand& command);
// `tremor export`: prints what it wrote on stderr; returns the exit status.
int export_command(const ExportCommand& command);

}  // namespace tremor::io
