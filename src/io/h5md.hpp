#pragma once
// The H5MD 1.1 metadata of run.h5 (docs/output.md, "H5MD"): /h5md with the specification's
// version, the author, the creator (Tremor and its version) and the units module, whose
// `system` names Tremor's simulation units (src/h5/units.hpp).
#include <cstdint>
#include <string>

namespace tremor {

// The author's name Tremor writes when output.author is empty: the login name (LOGNAME or
// USER, else the name of the user id), "unknown" if there is none.
std::string login_name();

// Creates /h5md in the open, writable HDF5 file `file_id` (an hid_t): version = [1, 1],
// author/name (`author`, or login_name() when empty), creator/name = "tremor",
// creator/version, and modules/units with version = [1, 0] and system = "tremor"; every string
// fixed-length ASCII (author: UTF-8 where it is not ASCII). Throws std::runtime_error naming
// the object on an HDF5 failure, or if /h5md exists.
void write_h5md_metadata(std::int64_t file_id, const std::string& author);

}  // namespace tremor
