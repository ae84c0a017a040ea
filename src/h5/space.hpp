#pragma once
// Room on disk reserved before HDF5 writes, so that a full disk (ENOSPC) or a file-size limit
// (EFBIG, `ulimit -f`) is met by a plain posix_fallocate of Tremor's, never inside HDF5: a
// write that fails inside HDF5 can leave the file's metadata half written (and a failed
// H5Fclose leaves a file that the library's exit-time close then crashes on).
//
// A SpaceGuard belongs to one open file. Every appendable dataset write asks it first for the
// bytes it may allocate (space_guard_of(dataset).reserve(n)); the guard keeps the file
// allocated up to HDF5's end of allocated space plus everything asked since the last flush
// plus a margin for metadata. A reservation that fails throws SpaceError and puts the guard
// in the failed state: later requests fail at once, so nothing more is handed to HDF5, and
// what it already holds still fits the room reserved, so the file can be closed cleanly with
// every row written before.
#include <hdf5.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

namespace tremor::h5 {

class SpaceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SpaceGuard;

// The guards of the open files, by the file's descriptor (file writes run on one thread).
inline std::vector<std::pair<int, SpaceGuard*>>& space_guards() {
  static std::vector<std::pair<int, SpaceGuard*>> guards;
  return guards;
}

// The POSIX descriptor under an HDF5 file opened with the default (sec2) driver, or -1.
inline int h5_file_descriptor(hid_t file) {
  void* handle = nullptr;
  if (H5Fget_vfd_handle(file, H5P_DEFAULT, &handle) < 0 || handle == nullptr) return -1;
  return *static_cast<int*>(handle);
}

class SpaceGuard {
 public:
  // Slack for metadata (chunk index nodes, object headers) per flush interval and per request.
  static constexpr std::uint64_t kFlushSlack = 256u << 10, kRequestSlack = 16u << 10;

  SpaceGuard(hid_t file, std::string file_name)
      : file_(file), fd_(h5_file_descriptor(file)), name_(std::move(file_name)) {
    if (fd_ >= 0) space_guards().emplace_back(fd_, this);
    flushed();
  }
  ~SpaceGuard() {
    auto& g = space_guards();
    g.erase(std::remove_if(g.begin(), g.end(), [&](const auto& e) { return e.second == this; }), g.end());
  }
  SpaceGuard(const SpaceGuard&) = delete;
  SpaceGuard& operator=(const SpaceGuard&) = delete;

  bool failed() const { return !failure_.empty(); }

  // Room for `bytes` more (raw data, new chunks) before they are handed to HDF5.
  void reserve(std::uint64_t bytes) {
    if (failed()) throw SpaceError(failure_);
    if (bytes <= prepaid_) {  // within a group's reservation (prepay)
      prepaid_ -= bytes;
      return;
    }
    bytes -= prepaid_;
    prepaid_ = 0;
    grow(bytes);
  }
  // Room for a group of writes that must all happen or none (the columns of one table): the
  // datasets' own requests are then taken from it.
  void prepay(std::uint64_t bytes) {
    if (failed()) throw SpaceError(failure_);
    if (bytes <= prepaid_) return;  // within an enclosing group's reservation
    grow(bytes - prepaid_);
    prepaid_ = bytes;
  }

 private:
  void grow(std::uint64_t bytes) {
    if (fd_ < 0) return;
    pending_ += bytes + kRequestSlack;
    haddr_t eoa = 0;
    if (H5Fget_eoa(file_, &eoa) < 0) return;  // cannot tell: HDF5 reports any failure itself
    const std::uint64_t need = static_cast<std::uint64_t>(eoa) + pending_ + kFlushSlack;
    if (need <= reserved_) return;
    // Grow in steps of an eighth, so that steady appends do not call fallocate every time.
    const std::uint64_t target = need + std::max<std::uint64_t>(need / 8, 256u << 10);
    const int error = ::posix_fallocate(fd_, static_cast<off_t>(reserved_), static_cast<off_t>(target - reserved_));
    if (error != 0) {
      // What was reserved before still holds everything HDF5 has been given.
      failure_ = fmt::format(
          "no room on disk for {} more bytes ({}, errno {}); the file holds everything written "
          "before",
          target - reserved_, std::strerror(error), error);
      throw SpaceError(failure_);
    }
    reserved_ = target;
  }

 public:
  // After H5Fflush (which truncates the file to HDF5's end of allocated space): nothing is
  // pending, and the room reserved is what the file now holds.
  void flushed() {
    pending_ = 0;
    prepaid_ = 0;
    struct stat st {};
    reserved_ = fd_ >= 0 && ::fstat(fd_, &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
  }

  const std::string& file_name() const { return name_; }

 private:
  hid_t file_;
  int fd_;
  std::string name_;
  std::uint64_t reserved_ = 0;
  std::uint64_t pending_ = 0;
  std::uint64_t prepaid_ = 0;
  std::string failure_;
};

// Closes `file` (at `path`) and gives back the room reserved beyond what HDF5 allocated:
// HDF5 does not always truncate the file to its end of allocated space on closing.
template <class File>
herr_t close_trimmed(File& file, const std::string& path) {
  haddr_t eoa = 0;
  const bool known = file.valid() && H5Fflush(file.get(), H5F_SCOPE_LOCAL) >= 0 && H5Fget_eoa(file.get(), &eoa) >= 0;
  const herr_t status = file.close();
  struct stat st {};
  if (status >= 0 && known && eoa > 0 && ::stat(path.c_str(), &st) == 0 &&
      static_cast<std::uint64_t>(st.st_size) > static_cast<std::uint64_t>(eoa))
    static_cast<void>(::truncate(path.c_str(), static_cast<off_t>(eoa)));
  return status;
}

// The guard of the file that holds `object` (a dataset id), or nullptr.
inline SpaceGuard* space_guard_of(hid_t object) {
  if (space_guards().empty()) return nullptr;
  const hid_t file = H5Iget_file_id(object);
  if (file < 0) return nullptr;
  const int fd = h5_file_descriptor(file);
  H5Fclose(file);  // the id H5Iget_file_id opened (the file stays open)
  for (const auto& [guard_fd, guard] : space_guards())
    if (guard_fd == fd) return guard;
  return nullptr;
}

// The bytes a write of `rows` more rows of `row_bytes` each may allocate in a chunked dataset
// of `chunk_rows` rows per chunk that has `written` rows: its new chunks in full (and their
// checksums), and the rows themselves for a partly filled chunk that HDF5 may move.
inline std::uint64_t bytes_for_rows(std::uint64_t written, std::uint64_t rows, std::uint64_t chunk_rows,
                                    std::uint64_t row_bytes) {
  if (rows == 0) return 0;
  const std::uint64_t chunks_before = (written + chunk_rows - 1) / chunk_rows;
  const std::uint64_t chunks_after = (written + rows + chunk_rows - 1) / chunk_rows;
  return (chunks_after - chunks_before) * (chunk_rows * row_bytes + 16) + rows * row_bytes;
}

inline void reserve_rows(hid_t dataset, std::uint64_t written, std::uint64_t rows, std::uint64_t chunk_rows,
                         std::uint64_t row_bytes) {
  if (SpaceGuard* guard = space_guard_of(dataset); guard != nullptr && rows > 0)
    guard->reserve(bytes_for_rows(written, rows, chunk_rows, row_bytes));
}

// Prepays the room for writes into the file that holds `object` (SpaceGuard::prepay).
inline void prepay_space(hid_t object, std::uint64_t bytes) {
  if (SpaceGuard* guard = space_guard_of(object); guard != nullptr && bytes > 0) guard->prepay(bytes);
}

}  // namespace tremor::h5
