#pragma once
// CSV as RFC 4180 lays it out, for every index file (CAMPAIGN_DIR/index.csv of `tremor sweep`,
// its shards' index.shard-I-of-N.csv, and what collapse and validate-model read of them):
// fields separated by commas, records by line breaks; a field holding a comma, a double quote
// or a line break is enclosed in double quotes, with each quote inside doubled. The one reader
// and writer, so that a name written by one tool is read back the same by every other (and by
// Python's csv module, which tremor_io uses).
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace tremor::files {

// One field as written: quoted when it holds a comma, a double quote, a line break, or a space
// or tab at either end (kept exactly, also by readers that trim unquoted fields); else as it is.
std::string csv_field(std::string_view text);
// A record: its fields, each by csv_field, separated by commas and ended by a line feed.
std::string csv_record(const std::vector<std::string>& fields);

struct CsvRecord {
  std::size_t line = 0;  // the line it starts on, from 1
  std::vector<std::string> fields;
};

// The records of `text`. A record ends at CRLF, LF or CR outside quotes; a quoted field may hold
// commas, doubled quotes and line breaks (kept as written). A line with nothing on it is no
// record; a quote inside an unquoted field is a character of it (as Python's csv reads it).
// Throws std::runtime_error "SOURCE:LINE: ..." for an unterminated quoted field or for text
// after a field's closing quote.
std::vector<CsvRecord> parse_csv(std::string_view text, const std::string& source);

// A header record and the rows under it, each row with as many fields as the header.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<CsvRecord> rows;
};
// parse_csv with the first record as the header. Throws std::runtime_error naming `source`
// for an empty text, and "SOURCE:LINE: N fields, the header has M" for a row that does not fit.
CsvTable parse_csv_table(std::string_view text, const std::string& source);
// The same from the file `path` (named in every error, also when it cannot be read).
CsvTable read_csv_table(const std::string& path);

}  // namespace tremor::files
