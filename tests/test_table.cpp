// The CSV table reader: comments, quotes, CRLF, and every error naming source, line and column.

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "ntsu/field_data/table.hpp"


namespace {

using ntsu::field_data::Table;
using ntsu::field_data::TableError;

// The message of the TableError thrown by f ("" when none is thrown: the test then fails on it).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const TableError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "in: " << (haystack)

TEST(Table, ParsesCommentsQuotesAndCrlf) {
  const std::string text =
      "# produced by ntsu 0.1.0\r\n"
      "#no space after the hash\r\n"
      "\r\n"
      "test, \"name, with comma\",value\r\n"
      "1,\"a \"\"quoted\"\" word\",1.5\r\n"
      "# a comment between rows\r\n"
      "2 , plain ,-2e-3\r\n"
      "   \r\n"
      "3,\"\",+7";  // no final newline
  const Table t = Table::parse_csv(text, "mem.csv");
  ASSERT_EQ(t.columns().size(), 3u);
  EXPECT_EQ(t.columns()[0], "test");
  EXPECT_EQ(t.columns()[1], "name, with comma");
  EXPECT_EQ(t.columns()[2], "value");
  EXPECT_TRUE(t.has_column("value"));
  EXPECT_FALSE(t.has_column("valu"));
  ASSERT_EQ(t.rows(), 3u);
  ASSERT_EQ(t.comments().size(), 3u);
  EXPECT_EQ(t.comments()[0], "produced by ntsu 0.1.0");
  EXPECT_EQ(t.comments()[1], "no space after the hash");
  EXPECT_EQ(t.comments()[2], "a comment between rows");

  const auto names = t.text("name, with comma");
  EXPECT_EQ(names[0], "a \"quoted\" word");
  EXPECT_EQ(names[1], "plain");
  EXPECT_EQ(names[2], "");
  const auto v = t.numeric("value");
  EXPECT_DOUBLE_EQ(v[0], 1.5);
  EXPECT_DOUBLE_EQ(v[1], -2e-3);
  EXPECT_DOUBLE_EQ(v[2], 7.0);
  EXPECT_EQ(t.numeric("test")[1], 2.0);
  // Line numbers count comment and blank lines.
  EXPECT_EQ(t.line_of(0), 5u);
  EXPECT_EQ(t.line_of(1), 7u);
  EXPECT_EQ(t.line_of(2), 9u);

  // One cell by its column's index: what text() gives, without the column's copy.
  const std::size_t c = t.column_index("name, with comma");
  EXPECT_EQ(c, 1u);
  for (std::size_t r = 0; r < t.rows(); ++r) EXPECT_EQ(t.cell(r, c), names[r]);
  EXPECT_EQ(t.cell(1, t.column_index("value")), "-2e-3");
  EXPECT_CONTAINS(error_of([&] { (void)t.column_index("valu"); }), "no column 'valu'");
  EXPECT_THROW((void)t.cell(3, 0), std::out_of_range);
}

TEST(Table, CsvCellReadsBackAsItsText) {
  using ntsu::field_data::csv_cell;
  const std::vector<std::string> texts{"plain", "", "a,b", "say \"hi\"", " leading", "trailing ", "x\"", "1e-05"};
  std::string csv = "n,text\n";
  for (std::size_t i = 0; i < texts.size(); ++i) csv += std::to_string(i) + "," + csv_cell(texts[i]) + "\n";
  const Table t = Table::parse_csv(csv, "cells.csv");
  ASSERT_EQ(t.rows(), texts.size());
  for (std::size_t i = 0; i < texts.size(); ++i) EXPECT_EQ(t.text("text")[i], texts[i]) << i;
  EXPECT_EQ(csv_cell("plain"), "plain");  // quoted only where it must be
  // a line break cannot stay in a row: it becomes "; " (quoted here, for the trailing blank)
  EXPECT_EQ(csv_cell("line 1\nline 2\r\n"), "\"line 1; line 2; \"");
}

TEST(Table, TrailingCommaIsAnEmptyLastCell) {
  const Table t = Table::parse_csv("a,b,c\n1,2,\n", "t.csv");
  EXPECT_EQ(t.text("c")[0], "");
  EXPECT_CONTAINS(error_of([&] { (void)t.numeric("c"); }), "t.csv:2: column 'c': empty cell");
}

TEST(Table, ReadsTheReferenceTable) {
  const Table t = Table::read_csv(std::string(NTSU_SOURCE_DIR) +
                                  "/field_data/reference/doe_results_calibration.csv");
  EXPECT_EQ(t.rows(), 12u);
  EXPECT_EQ(t.columns().size(), 7u);
  EXPECT_DOUBLE_EQ(t.numeric("cone_index_MPa")[2], 0.12);
  EXPECT_DOUBLE_EQ(t.numeric("vertical_force_N")[11], 1012.74);
}

TEST(Table, ErrorsNameSourceLineAndColumn) {
  const std::string text =
      "# provenance\n"
      "x,y\n"
      "1,2\n"
      "3,abc\n"
      "5,\n"
      "7,1.5 mm\n";
  const Table t = Table::parse_csv(text, "runs.csv");

  // Missing column: names it and lists the available ones.
  const std::string missing = error_of([&] { (void)t.numeric("z"); });
  EXPECT_CONTAINS(missing, "runs.csv");
  EXPECT_CONTAINS(missing, "no column 'z'");
  EXPECT_CONTAINS(missing, "columns: x, y");
  EXPECT_CONTAINS(error_of([&] { (void)t.text("z"); }), "no column 'z'");

  // Non-numeric and empty cells: file:line, column, cell.
  const std::string bad = error_of([&] { (void)t.numeric("y"); });
  EXPECT_CONTAINS(bad, "runs.csv:4: column 'y': 'abc' is not a number");
  const Table t2 = Table::parse_csv("x,y\n1,2\n5,\n", "e.csv");
  EXPECT_CONTAINS(error_of([&] { (void)t2.numeric("y"); }), "e.csv:3: column 'y': empty cell");
  const Table t3 = Table::parse_csv("x,y\n1,1.5 mm\n", "u.csv");
  EXPECT_CONTAINS(error_of([&] { (void)t3.numeric("y"); }), "u.csv:2: column 'y': '1.5 mm'");
  for (const char* cell : {"nan", "inf", "-inf", "1e999", "0x10", "--1"}) {
    const Table tn = Table::parse_csv(std::string("x\n") + cell + "\n", "n.csv");
    EXPECT_CONTAINS(error_of([&] { (void)tn.numeric("x"); }),
                    std::string("n.csv:2: column 'x': '") + cell + "' is not a number");
  }
  // The good column still reads.
  EXPECT_EQ(t.numeric("x").size(), 4u);
}

TEST(Table, WrongCellCountNamesTheLine) {
  const std::string e = error_of([] { (void)Table::parse_csv("# c\na,b\n1,2\n1,2,3\n", "w.csv"); });
  EXPECT_CONTAINS(e, "w.csv:4: 3 cells, the header has 2 columns (a, b)");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b\n1\n", "w.csv"); }),
                  "w.csv:2: 1 cells, the header has 2");
}

TEST(Table, RaggedRowsCanBeCollectedForTheReadersOwnReport) {
  const Table t = Table::parse_csv("# c\na,b\n1,2\n1,2,3\n\n4,5\n6\n", "r.csv", ntsu::field_data::RaggedRows::collect);
  EXPECT_EQ(t.header_line(), 2u);
  ASSERT_EQ(t.rows(), 2u);  // the good rows, lines 3 and 6
  EXPECT_EQ(t.line_of(1), 6u);
  EXPECT_EQ(t.numeric("b"), (std::vector<double>{2.0, 5.0}));
  ASSERT_EQ(t.ragged_rows().size(), 2u);
  EXPECT_EQ(t.ragged_rows()[0].line, 4u);
  EXPECT_CONTAINS(t.ragged_rows()[0].message, "r.csv:4: 3 cells, the header has 2 columns (a, b)");
  EXPECT_EQ(t.ragged_rows()[1].line, 7u);
  // Only ragged rows: no data rows, but no "empty table" either: the reader reports them.
  const Table only = Table::parse_csv("a,b\n1\n", "o.csv", ntsu::field_data::RaggedRows::collect);
  EXPECT_EQ(only.rows(), 0u);
  EXPECT_EQ(only.ragged_rows().size(), 1u);
  // Refused by default.
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b\n1,2\n1,2,3\n", "w.csv"); }), "w.csv:3: 3 cells");
}

TEST(Table, ParseNumberIsTheRuleOfNumeric) {
  using ntsu::field_data::parse_number;
  EXPECT_EQ(parse_number("1.5e3"), 1500.0);
  EXPECT_EQ(parse_number("+2"), 2.0);
  EXPECT_EQ(parse_number("-0.25"), -0.25);
  for (const char* bad : {"", "+", "1.5 mm", " 1", "nan", "inf", "1e999", "0x10"}) {
    EXPECT_FALSE(parse_number(bad).has_value()) << bad;
  }
}

TEST(Table, QuoteAndHeaderErrors) {
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b\n1,\"open\n", "q.csv"); }),
                  "q.csv:2: cell 2: unterminated quote");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b\n\"x\"y,1\n", "q.csv"); }),
                  "q.csv:2: cell 1: text after the closing quote");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b,a\n1,2,3\n", "h.csv"); }),
                  "h.csv:1: column 'a' appears twice");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,,c\n1,2,3\n", "h.csv"); }),
                  "h.csv:1: header cell 2 is empty");
}

TEST(Table, EmptyTablesAreErrors) {
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("", "empty.csv"); }),
                  "empty.csv: empty table: no header line");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("# only\n# comments\n\n", "c.csv"); }),
                  "c.csv: empty table: no header line");
  EXPECT_CONTAINS(error_of([] { (void)Table::parse_csv("a,b\r\n# c\r\n", "h.csv"); }),
                  "h.csv: empty table: a header (a, b) but no data rows");
}

TEST(Table, UnreadableFileNamesThePath) {
  const std::filesystem::path missing = "/nonexistent-ntsu-dir/results.csv";
  const std::string e = error_of([&] { (void)Table::read_csv(missing); });
  EXPECT_CONTAINS(e, "/nonexistent-ntsu-dir/results.csv: cannot open CSV file for reading");
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  EXPECT_CONTAINS(error_of([&] { (void)Table::read_csv(dir); }), "is a directory");
}

TEST(Table, ReadCsvUsesThePathAsSource) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / "ntsu_test_table_source.csv";
  {
    std::ofstream out(file);
    out << "a\n1\nx\n";
  }
  const Table t = Table::read_csv(file);
  EXPECT_EQ(t.source(), file.string());
  EXPECT_CONTAINS(error_of([&] { (void)t.numeric("a"); }),
                  file.string() + ":3: column 'a': 'x' is not a number");
  std::filesystem::remove(file);
}

}  // namespace

// format_g10: the time series' number format. Its exact integer path must give fmt's "{:.10g}"
// text byte for byte, and fall back to fmt where it does not apply.
namespace {
std::string g10(double x) {
  char buf[32];
  return {buf, ntsu::field_data::format_g10(x, buf)};
}
std::string fmt_g10(double x) { return fmt::format("{:.10g}", x); }
}  // namespace

TEST(Table, FormatG10WritesPrintfsForm) {
  EXPECT_EQ(g10(0.0), "0");
  EXPECT_EQ(g10(-0.0), "-0");
  EXPECT_EQ(g10(1.0), "1");
  EXPECT_EQ(g10(0.001), "0.001");
  EXPECT_EQ(g10(-2.5), "-2.5");
  EXPECT_EQ(g10(466.1294259), "466.1294259");
  EXPECT_EQ(g10(0.1 + 0.2), "0.3");                // 0.30000000000000004: ten digits
  EXPECT_EQ(g10(9999999999.4), "9999999999");
  EXPECT_EQ(g10(9999999999.6), "1e+10");           // rounds up into the exponent form
  EXPECT_EQ(g10(0.000099999999996), "0.0001");     // rounds up into the fixed form
  EXPECT_EQ(g10(0.00001234), "1.234e-05");
  EXPECT_EQ(g10(123456789012.0), "1.23456789e+11");
  EXPECT_EQ(g10(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(g10(std::numeric_limits<double>::quiet_NaN()), "nan");
  for (double x : {0.0, -0.0, 1.0, 0.001, 466.1294259, 0.00001234, 9999999999.6}) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", x);
    EXPECT_EQ(g10(x), buf) << x;
  }
}

TEST(Table, FormatG10IsFmtsTextOnEveryKindOfNumber) {
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> decade(-9, 13);
  std::vector<double> xs = {1234567890.5, 1234567891.5, 0.5, 2.5e-5, 4.8828125e-4,
                            std::numeric_limits<double>::denorm_min(),
                            std::numeric_limits<double>::min(), std::numeric_limits<double>::max()};
  for (int k = -6; k <= 11; ++k) {  // around every power of ten in and next to the range
    const double p = std::pow(10.0, k);
    double up = p, down = p;
    for (int i = 0; i < 4; ++i) {
      xs.push_back(up);
      xs.push_back(-down);
      up = std::nextafter(up, 1e300);
      down = std::nextafter(down, 0.0);
    }
    xs.push_back(p * (1.0 - 5e-11));  // where ten digits round up to the power
    xs.push_back(p * (1.0 - 4e-11));
  }
  for (int i = 0; i < 400000; ++i) {
    xs.push_back(unit(rng) * std::pow(10.0, decade(rng)));                  // any digits
    xs.push_back(std::round(unit(rng) * 1e7) / 1e3);                        // few digits
    xs.push_back(std::bit_cast<double>(static_cast<std::uint64_t>(rng())));  // any bits
  }
  int mismatches = 0;
  for (double x : xs) {
    if (g10(x) != fmt_g10(x) && ++mismatches <= 10) {
      ADD_FAILURE() << fmt::format("{:.17g}: format_g10 '{}', fmt '{}'", x, g10(x), fmt_g10(x));
    }
  }
  EXPECT_EQ(mismatches, 0) << "of " << xs.size();
}
