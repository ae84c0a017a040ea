#pragma once
// checkpoint.h5: the full state of a run in its shear phase, written by `tremor run` every
// output.checkpoint_every shear steps and read by `tremor run --resume DIR`. Layout in
// docs/output.md ("Checkpoints: checkpoint.h5"):
//   /            attributes format = "tremor-checkpoint", format_version = 1, tremor_version,
//                backend, threads, kernels, shear_steps_done, shear_steps_total, preparation_steps,
//                simulation_step, neighbor_rebuilds, shear_start_gap
//   /config/toml          the resolved scene (string dataset)
//   /run_file             attributes thermo_rows, observable_samples, snapshots, contact_frames: the rows of
//                         run.h5's appendable datasets when the checkpoint was written
//   /run_file/snapshot_step [S], snapshot_time [S]   the snapshot writer's steps and times
//   /layers               attributes z0, layer_thickness, layer_offset, k_min, layers, area (/observables)
//   /packing/...          grains, walls and contact history in the packing.h5 layout
//
// Also here: ReopenedDataset / ReopenedTable, the appendable datasets of an existing file
// (run.h5 on a resume), truncated to the checkpoint's rows and then appended to like
// h5::AppendableDataset / RecordTable. The run.h5 writers use them.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "kernels/sample/sample_data.hpp"
#include "src/io/packing_file.hpp"

namespace tremor {

struct CheckpointData {
  std::string config_toml;             // to_toml() of the run's resolved configuration
  std::int64_t shear_steps_done = 0;   // shear steps taken when the checkpoint was written
  std::int64_t shear_steps_total = 0;  // config.derived.shear_steps
  std::int64_t preparation_steps = 0;  // steps of the compression (0 for prepare.mode = "file")
  double shear_start_gap = 0;          // z_top - z_bottom when the shear started (check.gap_min/max)
  std::int64_t simulation_step = 0;    // time-step index of /thermo/step (preparation + shear)
  std::int64_t neighbor_rebuilds = 0;  // neighbour-list rebuilds so far (/thermo/rebuilds)
  std::string backend;                 // Kokkos execution space of the run, e.g. "OpenMP"
  std::int64_t threads = 0;            // its concurrency
  std::string kernels = "host";        // its kernel set, "host" or "portable" (--kernels)
  // Rows of run.h5 when the checkpoint was written (after a flush).
  std::int64_t thermo_rows = 0;              // /thermo
  std::int64_t observable_samples = 0;       // /observables
  std::int64_t snapshots = 0;                // /particles/all (0: none, or output.snapshot_every = 0)
  std::int64_t contact_frames = 0;           // /connectivity/contacts and /contacts (output.contacts_every)
  std::vector<std::int64_t> snapshot_steps;  // of each snapshot (snapshots entries)
  std::vector<double> snapshot_times;
  LayerGeometry geometry{0, 1, 0, 0, 1, 1};  // the layers of /observables (z0, h, offset, k_min, layers, area)
  PackingData packing;                       // grains, forces, walls, contact history
  std::string tremor_version;                // of the program that wrote the file; set on reading
  // The run's identity (format_version 3): its id, shared with its run.h5, packing.h5 and
  // final.h5, and the SHA-256 of config_toml (checked on reading). Empty in a version-2 file.
  std::string run_id;
  std::string scene_hash;
  std::int64_t format_version = 3;  // set on reading: 2 = written without checksums or identity
};

// The SHA-256 of a resolved scene's text (to_toml), as 64 hex digits: a run's scene_hash.
std::string scene_hash_of(const std::string& config_toml);
// A new run's id: 128 random bits as 32 hex digits.
std::string new_run_id();

// Writes `path` atomically (path + ".tmp", then renamed over `path`). Throws
// std::runtime_error naming the file if the data are inconsistent or writing fails.
void write_checkpoint(const std::string& path, const CheckpointData& checkpoint);

// Reads and validates a checkpoint. Throws std::runtime_error naming the file and the
// problem: missing, not HDF5, truncated or damaged, wrong format or version, a missing or
// inconsistent object (counts, snapshot steps and times, layers, the packing).
CheckpointData read_checkpoint(const std::string& path);

// The thread count the checkpoint's run used (its root attribute `threads`), read without
// the rest of the file; throws as read_checkpoint does.
std::int64_t read_checkpoint_threads(const std::string& path);

namespace io {

// Helpers for reading existing files (a checkpoint, a run.h5 to resume). `file` is an open
// HDF5 file (an hid_t), `object` the absolute path of the attribute's owner ("/" for the
// root). They throw std::runtime_error naming the object (the caller names the file) if it
// is missing or of another type or shape.
std::int64_t read_int_attribute(std::int64_t file, const std::string& object, const std::string& name);
double read_double_attribute(std::int64_t file, const std::string& object, const std::string& name);
std::string read_string_attribute(std::int64_t file, const std::string& object, const std::string& name);
std::string read_string_dataset(std::int64_t file, const std::string& path);  // scalar, variable-length
// Opens an existing HDF5 file read-only or read-write and returns its hid_t (the caller
// closes it with H5Fclose). Throws std::runtime_error ("no such file", "not an HDF5 file",
// "cannot be opened (damaged or truncated HDF5 file?): ...") for the caller to name the file.
std::int64_t open_existing_file(const std::string& path, bool writable);

// An existing chunked dataset [n, row_shape...] (n unlimited) reopened to be continued:
// the constructor opens `path` (absolute) in the open file `file` (an hid_t), checks the
// element class of T and the row shape, and shortens the dataset to `keep_rows` rows
// (H5Dset_extent), dropping every later row. Throws std::runtime_error naming `object` if
// the dataset is missing or different, or has fewer than keep_rows rows. Then push() and
// write_buffered() as AppendableDataset. Instantiated for int32, int64 and double.
template <class T>
class ReopenedDataset {
 public:
  using Extents = std::vector<unsigned long long>;  // hsize_t
  ReopenedDataset(std::int64_t file, const std::string& path, const Extents& row_shape, std::int64_t keep_rows,
                  std::string object);
  ~ReopenedDataset();
  ReopenedDataset(const ReopenedDataset&) = delete;
  ReopenedDataset& operator=(const ReopenedDataset&) = delete;

  std::int64_t id() const { return dataset_; }
  void push(T value) { buffer_.push_back(value); }
  void push(const T* row) { buffer_.insert(buffer_.end(), row, row + row_size_); }
  std::size_t buffered_rows() const { return buffer_.size() / row_size_; }
  std::int64_t written_rows() const { return written_; }
  // Extends the dataset by the buffered rows and writes them; the buffer is then empty.
  void write_buffered();
  // The bytes on disk write_buffered() may allocate (src/h5/space.hpp).
  std::uint64_t pending_bytes() const;
  // Reads rows [0, written_rows()) (row-major), e.g. the snapshot times to continue from.
  std::vector<T> read_all() const;

 private:
  std::int64_t dataset_ = -1;
  Extents row_shape_;
  std::string object_;
  std::size_t row_size_ = 1;
  std::int64_t written_ = 0;
  std::uint64_t chunk_rows_ = 1;
  std::vector<T> buffer_;
};

// Prepays room in the file of `object` (an hid_t) for writes that must all happen or none.
void prepay_file_space(std::int64_t object, std::uint64_t bytes);

// The reopened counterpart of h5::RecordTable: the group `path` of a file, each
// column reopened (and shortened to keep_rows rows) by add_column, which takes the same
// arguments as RecordTable::add_column (unit, description, components are already in the file).
template <class Record>
class ReopenedTable {
 public:
  using Extents = std::vector<unsigned long long>;
  ReopenedTable(std::int64_t file, std::string path, std::int64_t keep_rows, std::size_t rows_per_write,
                std::string file_name)
      : file_(file),
        path_(std::move(path)),
        file_name_(std::move(file_name)),
        keep_rows_(keep_rows),
        rows_per_write_(rows_per_write),
        rows_(keep_rows) {}

  template <class T, class Get>
  void add_column(const std::string& name, const Extents& row_shape, const std::string& /*unit*/,
                  const std::string& /*description*/, Get get, std::size_t /*components*/ = 0) {
    const std::string path = path_ + "/" + name;
    auto dataset = std::make_shared<ReopenedDataset<T>>(file_, path, row_shape, keep_rows_, path + " in " + file_name_);
    ReopenedDataset<T>* target = dataset.get();
    columns_.push_back({[target, get](const Record& r) { target->push(get(r)); },
                        [target] { target->write_buffered(); }, [target] { return target->pending_bytes(); },
                        std::move(dataset)});
  }

  void append(const Record& record) {
    for (auto& column : columns_) column.push(record);
    ++rows_;
    if (++buffered_ >= rows_per_write_ && auto_write_) write_buffered();
  }
  // Every column or none: the room for all of them is reserved first.
  void write_buffered() {
    prepay_file_space(file_, pending_bytes());
    for (auto& column : columns_) column.write();
    buffered_ = 0;
  }
  std::uint64_t pending_bytes() const {
    std::uint64_t bytes = 0;
    for (const auto& column : columns_) bytes += column.pending();
    return bytes;
  }
  std::size_t buffered_rows() const { return buffered_; }
  void set_auto_write(bool on) { auto_write_ = on; }
  std::int64_t rows() const { return rows_; }  // kept + appended
  // Closes the datasets (after write_buffered(); buffered rows are dropped).
  void close() { columns_.clear(); }

 private:
  struct Column {
    std::function<void(const Record&)> push;
    std::function<void()> write;
    std::function<std::uint64_t()> pending;
    std::shared_ptr<void> dataset;  // owns the ReopenedDataset<T>
  };
  std::int64_t file_;
  std::string path_;
  std::string file_name_;
  std::int64_t keep_rows_;
  std::size_t rows_per_write_;
  std::size_t buffered_ = 0;
  std::int64_t rows_;
  std::vector<Column> columns_;
  bool auto_write_ = true;
};

}  // namespace io
}  // namespace tremor
