// index.csv of `tremor sweep`: formatting, parsing (RFC 4180 quoting) and atomic writes.
#include "src/sweep/index.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "src/files/atomic_write.hpp"

namespace tremor::sweep {
namespace {

constexpr const char* kFixedColumns[] = {"point", "dir", "status"};

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string out = "\"";
  for (const char ch : text) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

// Splits CSV text into records of fields; `lines` gets each record's first line number.
std::vector<std::vector<std::string>> csv_records(const std::string& text, const std::string& source,
                                                  std::vector<std::size_t>& lines) {
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string field;
  bool quoted = false, in_field = false;
  std::size_t line = 1, record_line = 1;
  auto end_record = [&] {
    record.push_back(field);
    records.push_back(record);
    lines.push_back(record_line);
    record.clear();
    field.clear();
    in_field = false;
  };
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    if (quoted) {
      if (ch == '"' && k + 1 < text.size() && text[k + 1] == '"') {
        field += '"';
        ++k;
      } else if (ch == '"') {
        quoted = false;
      } else {
        if (ch == '\n') ++line;
        field += ch;
      }
      continue;
    }
    if (ch == '"' && field.empty()) {
      quoted = in_field = true;
    } else if (ch == ',') {
      record.push_back(field);
      field.clear();
      in_field = true;
    } else if (ch == '\n' || ch == '\r') {
      if (ch == '\r' && k + 1 < text.size() && text[k + 1] == '\n') ++k;
      end_record();
      record_line = ++line;
    } else {
      field += ch;
      in_field = true;
    }
  }
  if (quoted) throw std::runtime_error(fmt::format("{}:{}: unterminated quoted field", source, record_line));
  if (in_field || !field.empty() || !record.empty()) end_record();
  return records;
}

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
  std::string out = "point,dir,status";
  for (const std::string& key : index.keys) out += "," + csv_field(key);
  out += "\n";
  for (const IndexRow& row : index.rows) {
    if (row.values.size() != index.keys.size())
      throw std::runtime_error(fmt::format("index row of point {} has {} values for {} keys", row.point,
                                           row.values.size(), index.keys.size()));
    out += fmt::format("{},{},{}", row.point, csv_field(row.dir), status_name(row.status));
    for (const std::string& v : row.values) out += "," + csv_field(v);
    out += "\n";
  }
  return out;
}

Index parse_index_csv(const std::string& text, const std::string& source) {
  std::vector<std::size_t> lines;
  const std::vector<std::vector<std::string>> records = csv_records(text, source, lines);
  if (records.empty()) throw std::runtime_error(fmt::format("{}: empty file (expected a header line)", source));
  const std::vector<std::string>& header = records[0];
  if (header.size() < 3 || header[0] != kFixedColumns[0] || header[1] != kFixedColumns[1] ||
      header[2] != kFixedColumns[2])
    throw std::runtime_error(fmt::format("{}:1: the header must start with point,dir,status", source));
  Index index;
  index.keys.assign(header.begin() + 3, header.end());
  for (std::size_t r = 1; r < records.size(); ++r) {
    const std::vector<std::string>& f = records[r];
    if (f.size() == 1 && f[0].empty()) continue;  // blank line
    if (f.size() != header.size())
      throw std::runtime_error(
          fmt::format("{}:{}: {} fields, the header has {}", source, lines[r], f.size(), header.size()));
    IndexRow row;
    std::size_t used = 0;
    unsigned long long point = 0;
    try {
      point = std::stoull(f[0], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != f[0].size())
      throw std::runtime_error(fmt::format("{}:{}: point '{}' is not a number", source, lines[r], f[0]));
    row.point = static_cast<std::size_t>(point);
    row.dir = f[1];
    try {
      row.status = parse_status(f[2]);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(fmt::format("{}:{}: {}", source, lines[r], e.what()));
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
