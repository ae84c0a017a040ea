#pragma once
// Per-contact frames in run.h5 (output.contacts_every; docs/output.md, "Contacts"), laid out
// as H5MD time-dependent elements with a variable count per frame (the H5MD way: the
// second extent grows to the largest frame, and the rows past a frame's count hold the fill
// value):
//   /connectivity/contacts          +particles_group (object reference to /particles/all)
//        step [F], time [F], value int32 [F][M][2]: the pairs' permanent ids (fill -1)
//   /contacts/count                 step, time (links), value int64 [F]: contacts in the frame
//   /contacts/force_normal          step, time (links), value float64 [F][M][3] (fill NaN)
//   /contacts/force_tangential      likewise
//   /contacts/branch                likewise
//   /contacts/overlap               step, time (links), value float64 [F][M] (fill NaN)
// Row c of every value of frame f is the same contact; rows are sorted by the pair's ids.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kernels/sample/contact_frame.hpp"

namespace tremor {

class ContactSnapshotWriter {
 public:
  // Creates the groups (0 frames) in the open, writable file `file_id` (an hid_t), which must
  // hold /particles/all (the snapshots the contacts go with). Throws std::runtime_error
  // naming the object on an HDF5 failure, or if /contacts or /connectivity exists.
  explicit ContactSnapshotWriter(std::int64_t file_id);
  // Continues the frames of an existing file (a resumed run), shortened to `keep_frames` and
  // to the width of those frames.
  ContactSnapshotWriter(std::int64_t file_id, std::int64_t keep_frames);
  ~ContactSnapshotWriter();
  ContactSnapshotWriter(const ContactSnapshotWriter&) = delete;
  ContactSnapshotWriter& operator=(const ContactSnapshotWriter&) = delete;

  // Writes one frame at once. step must increase and time not decrease (H5MD); throws
  // std::invalid_argument otherwise, std::runtime_error on a failed write (a full disk).
  void append(std::int64_t step, double time, const ContactFrame& frame);
  std::int64_t frames() const;
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One frame read back (tremor export --contacts, tests): the rows of its count.
struct ContactFrameRead {
  std::int64_t step = 0;
  double time = 0;
  ContactFrame contacts;
};
// Frames in the file at `path`, 0 when it has no /connectivity/contacts.
std::int64_t contact_frame_count(const std::string& path);
// Reads frame `index`. Throws std::runtime_error naming the file and dataset on a missing
// dataset, a wrong shape, a count beyond the stored rows, or a fill value inside the count.
ContactFrameRead read_contact_frame(const std::string& path, std::int64_t index);

}  // namespace tremor
