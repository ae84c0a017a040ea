#pragma once
// RAII ownership of HDF5 identifiers (hid_t) and checked HDF5 calls. Every failure becomes a
// std::runtime_error naming the HDF5 call, the object and HDF5's innermost error message.
// Call disable_hdf5_error_printing() once before use: errors are reported by exceptions only.
#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace tremor::h5 {

// Owns one identifier and closes it with Close (H5Fclose, H5Dclose, ...).
template <herr_t (*Close)(hid_t)>
class H5Handle {
 public:
  H5Handle() noexcept = default;
  explicit H5Handle(hid_t id) noexcept : id_(id) {}
  ~H5Handle() { reset(); }
  H5Handle(H5Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  H5Handle& operator=(H5Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;

  hid_t get() const noexcept { return id_; }
  bool valid() const noexcept { return id_ >= 0; }
  // Closes the identifier and returns Close's status (negative on failure); for checked closes.
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0) status = Close(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }
  void reset() noexcept { static_cast<void>(close()); }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using H5File = H5Handle<H5Fclose>;
using H5Group = H5Handle<H5Gclose>;
using H5Dataset = H5Handle<H5Dclose>;
using H5Dataspace = H5Handle<H5Sclose>;
using H5Datatype = H5Handle<H5Tclose>;
using H5Attribute = H5Handle<H5Aclose>;
using H5PropertyList = H5Handle<H5Pclose>;

// Errors are reported by exceptions, not printed by HDF5 on stderr (for this thread's
// default error stack, process-wide in a non-threadsafe HDF5 build).
inline void disable_hdf5_error_printing() {
  static_cast<void>(H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr));  // best effort
}

// HDF5's message for the innermost (originating) entry of the current error stack, or "".
inline std::string hdf5_error_message() {
  std::string message;
  auto innermost = [](unsigned n, const H5E_error2_t* error, void* data) -> herr_t {
    if (n == 0 && error->desc != nullptr) *static_cast<std::string*>(data) = error->desc;
    return 0;
  };
  static_cast<void>(H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &message));
  // HDF5's descriptions may hold line breaks (a failed write lists its arguments): keep
  // Tremor's errors on one line.
  for (char& c : message)
    if (c == '\n' || c == '\r') c = ' ';
  return message;
}

[[noreturn]] inline void throw_hdf5_error(const char* call, const std::string& object) {
  std::string message = std::string("HDF5 ") + call + " failed for " + object;
  const std::string detail = hdf5_error_message();
  if (!detail.empty()) message += ": " + detail;
  // A checksum that does not match (a dataset's Fletcher32, or the metadata's): the bytes
  // on disk are not those written.
  if (detail.find("checksum") != std::string::npos || detail.find("Fletcher32") != std::string::npos)
    message = object + " is damaged (its checksum does not match: " + detail + ")";
  static_cast<void>(H5Eclear2(H5E_DEFAULT));
  throw std::runtime_error(message);
}

// Checks an herr_t / htri_t status (negative = failure).
inline void h5_check(herr_t status, const char* call, const std::string& object) {
  if (status < 0) throw_hdf5_error(call, object);
}

// Checks a newly created or opened identifier and takes ownership of it.
template <class Handle>
Handle h5_take(hid_t id, const char* call, const std::string& object) {
  if (id < 0) throw_hdf5_error(call, object);
  return Handle(id);
}

}  // namespace tremor::h5
