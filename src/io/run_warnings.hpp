#pragma once
// /warnings of run.h5 (docs/output.md): every warning the run gave, with the run's step when
// it was given (-1 before the first step), kept across resumes (a resumed run appends its own).
//   /warnings/step     int64 [n]
//   /warnings/message  variable-length UTF-8 string [n]
#include <cstdint>
#include <memory>
#include <string>

namespace tremor::io {

class WarningsTable {
 public:
  // Creates /warnings with 0 rows in the open file `file` (an hid_t), or, with `reopen`,
  // continues the /warnings of an existing file (created if the file has none). `file_name`
  // names the file in messages. Throws std::runtime_error naming the object.
  WarningsTable(std::int64_t file, const std::string& file_name, bool reopen);
  ~WarningsTable();
  WarningsTable(const WarningsTable&) = delete;
  WarningsTable& operator=(const WarningsTable&) = delete;

  // Appends one row at once (room on disk reserved first: src/h5/space.hpp).
  void append(std::int64_t step, const std::string& message);
  std::int64_t rows() const;
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tremor::io
