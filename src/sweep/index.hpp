#pragma once
// CAMPAIGN_DIR/index.csv of `tremor sweep` (docs/sweep.md): a header line
// `point,dir,status,<key1>,<key2>,...`, then one row per point; `dir` relative to the
// campaign directory, `status` one of pending|running|done|failed, the key columns the
// varied scene keys (--set spelling) with the values the point runs with, in TOML syntax.
// The CSV is RFC 4180's, written and read by src/files/csv.hpp (fields holding a comma, a
// double quote or a line break are quoted).
#include <cstddef>
#include <string>
#include <vector>

namespace tremor::sweep {

enum class PointStatus { pending, running, done, failed };
const char* status_name(PointStatus status);
// Throws std::runtime_error for a word that is not a status.
PointStatus parse_status(const std::string& word);

struct IndexRow {
  std::size_t point = 0;
  std::string dir;
  PointStatus status = PointStatus::pending;
  std::vector<std::string> values;  // one per key
  bool operator==(const IndexRow& o) const {
    return point == o.point && dir == o.dir && status == o.status && values == o.values;
  }
};

struct Index {
  std::vector<std::string> keys;
  std::vector<IndexRow> rows;
  bool operator==(const Index& o) const { return keys == o.keys && rows == o.rows; }
};

std::string format_index_csv(const Index& index);
// Throws std::runtime_error naming `source` and the line for a malformed file.
Index parse_index_csv(const std::string& text, const std::string& source);

// Writes `path` atomically through `tmp_path` (renamed over it), so that a reader sees the
// old file or the new one, never a part: every writer of the same path needs its own
// `tmp_path`. Throws std::runtime_error naming the file.
void write_index_file(const std::string& path, const std::string& tmp_path, const Index& index);
Index read_index_file(const std::string& path);

}  // namespace tremor::sweep
