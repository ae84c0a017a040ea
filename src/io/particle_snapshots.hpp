#pragma once
// Particle snapshots in H5MD 1.1 (the H5MD specification) inside an open HDF5 file
// (usually run.h5), plus an XDMF sidecar that lets ParaView read them. Layout in
// docs/output.md, "Particle snapshots (H5MD) and the XDMF sidecar":
//   /h5md                         attribute version = [1, 1]; author, creator groups
//   /particles/all/box            attributes dimension = 3, boundary = periodic periodic none
//   /particles/all/box/edges      time-dependent [S][3]: L, L, z_top - z_bottom
//   /particles/all/<element>      time-dependent step [S], time [S], value [S][N](3) for
//                                 position, velocity, omega, radius, id, species
// Every element's step and time are hard links to position/step and position/time. Rows are
// sorted by permanent id, so row i is the same grain in every snapshot.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "src/scene/scene.hpp"

namespace tremor {

class ParticleSnapshotWriter {
 public:
  // Writes particle snapshots into the open, writable HDF5 file `file_id` (an hid_t, e.g.
  // RunFile::file_id(), whose /h5md RunFile wrote); the file must outlive the writer. A file
  // without /h5md gets it (write_h5md_metadata, src/io/h5md.hpp: `author`, empty for the
  // login name). /particles/all is created by the first append(), when N is known. Throws
  // std::runtime_error naming the object on an HDF5 failure, or if the file already has
  // /particles.
  explicit ParticleSnapshotWriter(std::int64_t file_id, const std::string& author = {});
  // Continues the snapshots of an existing file (a resumed run): reopens every element of
  // /particles/all, checks that it holds `grain_count` grains per snapshot, and shortens it
  // to `keep_snapshots` snapshots (later ones are dropped); times() and the last step are
  // then those of the file. /h5md must exist; /particles may be missing only if
  // keep_snapshots is 0. Throws std::runtime_error naming the object on a missing or
  // different dataset, or one with fewer snapshots.
  ParticleSnapshotWriter(std::int64_t file_id, std::int64_t keep_snapshots, int grain_count);
  ~ParticleSnapshotWriter();  // close(); errors are reported on std::cerr
  ParticleSnapshotWriter(const ParticleSnapshotWriter&) = delete;
  ParticleSnapshotWriter& operator=(const ParticleSnapshotWriter&) = delete;

  // Writes one snapshot at once (datasets extended by one row): `grains[i]` has permanent id
  // `ids[i]`; any order, rows are written sorted by id. L is the periodic side in x and y,
  // z_bottom and z_top the wall grain-centre heights (edges = L, L, z_top - z_bottom).
  // Throws std::invalid_argument, leaving the file unchanged, if grains and ids differ in
  // size, there are no grains, an id repeats, N differs from the first snapshot's N, or step
  // is not greater than the last step or time smaller than the last time (H5MD requires
  // increasing step and time: pass the total simulated time, not a time that restarts).
  // Throws std::logic_error after close() or after an HDF5 failure in an earlier append.
  void append(std::int64_t step, double time, double L, double z_bottom, double z_top,
              const std::vector<HostGrain>& grains, const std::vector<int>& ids);

  // Flushes the whole file to disk (H5Fflush): after it, a copy of the file holds every
  // snapshot appended so far. Snapshot data is never buffered by the writer itself.
  void flush();
  // Closes the writer's datasets and groups (call before the file is closed; later calls do
  // nothing). Does not flush.
  void close();

  std::int64_t snapshots() const;            // written so far (S)
  int grain_count() const;                   // N, 0 before the first snapshot
  const std::vector<double>& times() const;  // time of each snapshot, for write_xdmf()
  const std::string& file_name() const;      // the HDF5 file's name, as HDF5 reports it

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes the XDMF (version 2, also read by Xdmf3) sidecar `xdmf_path` for the snapshots of a
// ParticleSnapshotWriter: a temporal collection of `snapshots` uniform grids, each N points
// (Polyvertex) at time times[k], geometry and attributes velocity, omega (vectors), radius,
// id, type (scalars) read as hyperslab k of /particles/all/<element>/value in
// `h5_file_name_relative`, a path relative to the directory of `xdmf_path` (e.g. "run.h5").
// The file is written to `xdmf_path`.tmp and then renamed. Throws std::invalid_argument for
// negative snapshots, N < 1 with snapshots > 0, times.size() != snapshots, a non-finite
// time, or an empty, absolute or ':'-containing h5 file name; std::runtime_error with the
// path if the file cannot be written.
void write_xdmf(const std::string& xdmf_path, const std::string& h5_file_name_relative, int snapshots, int N,
                const std::vector<double>& times);

}  // namespace tremor
