// RFC 4180 CSV for the index files (src/files/csv.hpp).
#include "src/files/csv.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

namespace tremor::files {

std::string csv_field(std::string_view text) {
  const bool padded =
      !text.empty() && (text.front() == ' ' || text.front() == '\t' || text.back() == ' ' || text.back() == '\t');
  if (!padded && text.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + "\"";
}

std::string csv_record(const std::vector<std::string>& fields) {
  std::string out;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k > 0) out += ',';
    out += csv_field(fields[k]);
  }
  return out + "\n";
}

std::vector<CsvRecord> parse_csv(std::string_view text, const std::string& source) {
  std::vector<CsvRecord> records;
  CsvRecord record;
  std::string field;
  // `started`: the current record has a character (a blank line has none); `closed`: the
  // current field was quoted and its closing quote read (only a comma or a line break may follow).
  bool quoted = false, started = false, closed = false;
  std::size_t line = 1, quote_line = 1;
  record.line = 1;
  auto end_field = [&] {
    record.fields.push_back(std::move(field));
    field.clear();
    closed = false;
  };
  auto end_record = [&] {
    if (started) {
      end_field();
      records.push_back(std::move(record));
    }
    record = CsvRecord();
    started = closed = false;
  };
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char ch = text[k];
    if (quoted) {
      if (ch == '"' && k + 1 < text.size() && text[k + 1] == '"') {
        field += '"';
        ++k;
      } else if (ch == '"') {
        quoted = false;
        closed = true;
      } else {
        // A CRLF inside quotes is one line break, as outside.
        if (ch == '\n' || (ch == '\r' && (k + 1 == text.size() || text[k + 1] != '\n'))) ++line;
        field += ch;
      }
      continue;
    }
    if (ch == '\n' || ch == '\r') {
      if (ch == '\r' && k + 1 < text.size() && text[k + 1] == '\n') ++k;
      end_record();
      record.line = ++line;
      continue;
    }
    if (ch == ',') {
      end_field();
      started = true;
      continue;
    }
    if (closed)
      throw std::runtime_error(
          fmt::format("{}:{}: '{}' after the closing quote of a field (a quoted field ends "
                      "at a comma or a line break)",
                      source, line, ch));
    if (ch == '"' && field.empty()) {
      quoted = true;
      quote_line = line;
    } else {
      field += ch;
    }
    started = true;
  }
  if (quoted)
    throw std::runtime_error(fmt::format(
        "{}:{}: unterminated quoted field (no closing double quote before the end of the file)", source, quote_line));
  end_record();
  return records;
}

CsvTable parse_csv_table(std::string_view text, const std::string& source) {
  std::vector<CsvRecord> records = parse_csv(text, source);
  if (records.empty()) throw std::runtime_error(fmt::format("{}: empty file (expected a header line)", source));
  CsvTable table;
  table.header = std::move(records.front().fields);
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (records[r].fields.size() != table.header.size())
      throw std::runtime_error(fmt::format("{}:{}: {} fields, the header has {}", source, records[r].line,
                                           records[r].fields.size(), table.header.size()));
    table.rows.push_back(std::move(records[r]));
  }
  return table;
}

CsvTable read_csv_table(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("cannot open '{}': {}", path, std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(fmt::format("cannot read '{}'", path));
  return parse_csv_table(text.str(), path);
}

}  // namespace tremor::files
