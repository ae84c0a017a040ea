// index.csv of `tremor sweep`: its columns on the CSV of src/files/csv.hpp, and atomic writes.
#include "src/sweep/index.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "src/files/atomic_write.hpp"
#include "src/files/csv.hpp"

namespace tremor::sweep {
namespace {

constexpr const char* kFixedColumns[] = {"point", "dir", "status"};

}  // namespace

const char* status_name(PointStatus status) {
  switch (status) {
    case PointStatus::pending:
      return "pending";
    case PointStatus::running:
      return "running";
    case PointStatus::done:
      return "done";
    case PointStatus::failed:
      return "failed";
  }
  return "?";
}

PointStatus parse_status(const std::string& word) {
  for (PointStatus s : {PointStatus::pending, PointStatus::running, PointStatus::done, PointStatus::failed})
    if (word == status_name(s)) return s;
  throw std::runtime_error(fmt::format("unknown status '{}' (expected pending, running, done or failed)", word));
}

std::string format_index_csv(const Index& index) {
  std::vector<std::string> fields(std::begin(kFixedColumns), std::end(kFixedColumns));
  fields.insert(fields.end(), index.keys.begin(), index.keys.end());
  std::string out = files::csv_record(fields);
  for (const IndexRow& row : index.rows) {
    if (row.values.size() != index.keys.size())
      throw std::runtime_error(fmt::format("index row of point {} has {} values for {} keys", row.point,
                                           row.values.size(), index.keys.size()));
    fields = {std::to_string(row.point), row.dir, status_name(row.status)};
    fields.insert(fields.end(), row.values.begin(), row.values.end());
    out += files::csv_record(fields);
  }
  return out;
}

Index parse_index_csv(const std::string& text, const std::string& source) {
  const files::CsvTable table = files::parse_csv_table(text, source);
  const std::vector<std::string>& header = table.header;
  if (header.size() < 3 || header[0] != kFixedColumns[0] || header[1] != kFixedColumns[1] ||
      header[2] != kFixedColumns[2])
    throw std::runtime_error(fmt::format("{}:1: the header must start with point,dir,status", source));
  Index index;
  index.keys.assign(header.begin() + 3, header.end());
  for (const files::CsvRecord& record : table.rows) {
    const std::vector<std::string>& f = record.fields;
    const std::size_t line = record.line;
    IndexRow row;
    // Digits only: std::stoull alone would take " 7", "+7" and "-1" (as 2^64 - 1).
    std::size_t used = 0;
    unsigned long long point = 0;
    if (!f[0].empty() && f[0].find_first_not_of("0123456789") == std::string::npos) {
      try {
        point = std::stoull(f[0], &used);
      } catch (const std::exception&) {
        used = 0;
      }
    }
    if (used == 0 || used != f[0].size())
      throw std::runtime_error(fmt::format("{}:{}: point '{}' is not a number", source, line, f[0]));
    row.point = static_cast<std::size_t>(point);
    row.dir = f[1];
    try {
      row.status = parse_status(f[2]);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(fmt::format("{}:{}: {}", source, line, e.what()));
    }
    row.values.assign(f.begin() + 3, f.end());
    index.rows.push_back(std::move(row));
  }
  return index;
}

void write_index_file(const std::string& path, const std::string& tmp_path, const Index& index) {
  const std::string text = format_index_csv(index);
  files::write_atomically(path, tmp_path, "index", [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot create '{}': {}", tmp, std::strerror(errno)));
    out << text;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", tmp));
  });
}

Index read_index_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot open index file '{}': {}", path, std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_index_csv(text.str(), path);
}

}  // namespace tremor::sweep
