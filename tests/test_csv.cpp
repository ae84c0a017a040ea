// The CSV of every index file (src/files/csv.hpp), as RFC 4180 lays it out: hostile fields
// round trip exactly, CRLF and LF files read the same, and a malformed file is refused naming
// the file and the line.
#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/files/csv.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using tremor::files::csv_field;
using tremor::files::csv_record;
using tremor::files::CsvRecord;
using tremor::files::parse_csv;
using tremor::files::parse_csv_table;
using tremor::files::read_csv_table;
using tremor::testing::TempDir;

std::vector<std::vector<std::string>> fields_of(const std::vector<CsvRecord>& records) {
  std::vector<std::vector<std::string>> out;
  for (const CsvRecord& r : records) out.push_back(r.fields);
  return out;
}

// The message of the std::runtime_error that `f` throws ("" if none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Csv, HostileFieldsRoundTripExactly) {
  const std::vector<std::vector<std::string>> records = {
      {"point", "dir", "status", "name"},
      {"0", "p0", "done", "a, b"},                        // a comma
      {"1", "p1", "done", "say \"hi\""},                  // quotes
      {"2", "p2", "done", "two\nlines"},                  // a line feed
      {"3", "p3", "done", "crlf\r\ninside"},              // a CRLF inside a field
      {"4", "p4", "done", ""},                            // empty
      {"5", "p5", "done", "  leading spaces"},            // spaces at either end
      {"6", "p6", "done", "trailing\t"},                  //
      {"7", "", "", "\""},                                // a lone quote; empty fields before it
      {"8", "p8", "done", ",\"\n,\"\"\r,"},               // all of them at once
      {"9", "p9", "done", "tiny \"two\", \u00e9t\u00e9"}  // UTF-8 passes through
  };
  std::string text;
  for (const auto& r : records) text += csv_record(r);
  EXPECT_EQ(csv_field("a, b"), "\"a, b\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("  leading spaces"), "\"  leading spaces\"");
  EXPECT_EQ(csv_field("plain"), "plain");
  EXPECT_EQ(csv_field(""), "");
  const std::vector<CsvRecord> parsed = parse_csv(text, "index.csv");
  EXPECT_EQ(fields_of(parsed), records);
  // Each record's first line, counting the line breaks inside quotes.
  ASSERT_EQ(parsed.size(), records.size());
  EXPECT_EQ(parsed[3].line, 4u);
  EXPECT_EQ(parsed[4].line, 6u);
  EXPECT_EQ(parsed[5].line, 8u);
  // Through a file, as a table.
  TempDir tmp("tremor_test_csv");
  const std::string path = tmp.file("index.csv");
  std::ofstream(path, std::ios::binary) << text;
  const tremor::files::CsvTable table = read_csv_table(path);
  EXPECT_EQ(table.header, records[0]);
  ASSERT_EQ(table.rows.size(), records.size() - 1);
  for (std::size_t k = 0; k < table.rows.size(); ++k) EXPECT_EQ(table.rows[k].fields, records[k + 1]) << k;
}

TEST(Csv, CrlfAndLfFilesReadTheSame) {
  const std::string lf = "point,dir,status,name\n0,p0,done,\"a,\nb\"\n\n1,p1,done,c\n";
  const std::string crlf = "point,dir,status,name\r\n0,p0,done,\"a,\nb\"\r\n\r\n1,p1,done,c\r\n";
  const std::string no_last_break = "point,dir,status,name\r\n0,p0,done,\"a,\nb\"\r\n\r\n1,p1,done,c";
  const std::vector<std::vector<std::string>> expected = {
      {"point", "dir", "status", "name"}, {"0", "p0", "done", "a,\nb"}, {"1", "p1", "done", "c"}};
  EXPECT_EQ(fields_of(parse_csv(lf, "lf.csv")), expected);  // the blank line is no record
  EXPECT_EQ(fields_of(parse_csv(crlf, "crlf.csv")), expected);
  EXPECT_EQ(fields_of(parse_csv(no_last_break, "x.csv")), expected);
  EXPECT_EQ(parse_csv(crlf, "crlf.csv")[2].line, 5u);
  // A record of one empty quoted field is a record; a trailing comma ends with an empty field.
  EXPECT_EQ(fields_of(parse_csv("\"\"\na,\n", "x.csv")), (std::vector<std::vector<std::string>>{{""}, {"a", ""}}));
  EXPECT_TRUE(parse_csv("", "x.csv").empty());
}

TEST(Csv, MalformedFilesAreRefusedNamingTheFileAndLine) {
  EXPECT_EQ(error_of([] { parse_csv("point,dir,status,name\n0,p0,done,\"open\n1,p1,done,x\n", "c/index.csv"); }),
            "c/index.csv:2: unterminated quoted field (no closing double quote before the end of the file)");
  EXPECT_EQ(error_of([] { parse_csv("a,b\n\"x\"y,z\n", "c/index.csv"); }),
            "c/index.csv:2: 'y' after the closing quote of a field (a quoted field ends at a comma or a line break)");
  EXPECT_EQ(error_of([] { parse_csv_table("point,dir,status,name\n0,p0,done,\"a\nb\"\n1,p1,done,a,b\n", "i.csv"); }),
            "i.csv:4: 5 fields, the header has 4");
  EXPECT_EQ(error_of([] { parse_csv_table("point,dir,status\n0,p0\n", "i.csv"); }),
            "i.csv:2: 2 fields, the header has 3");
  EXPECT_EQ(error_of([] { parse_csv_table("\n\n", "i.csv"); }), "i.csv: empty file (expected a header line)");
  TempDir tmp("tremor_test_csv");
  const std::string missing = tmp.file("none.csv");
  EXPECT_NE(error_of([&] { read_csv_table(missing); }).find("cannot open '" + missing + "'"), std::string::npos);
}

}  // namespace
