#pragma once
/// A CSV table as ntsu writes and reads it (results.csv, the reference tables in field_data/).
///
/// Format: lines whose first character is '#' are comments (provenance) and are kept apart; blank
/// lines are skipped; the first other line is the header; cells are separated by commas; a cell may
/// be quoted "..." (a doubled "" inside quotes is one quote character; a quoted cell cannot span
/// lines); spaces and tabs around an unquoted cell are dropped; a trailing CR (CRLF files) is
/// tolerated. Every row must have as many cells as the header (or, read with RaggedRows::collect,
/// a row with another count is left out and reported in ragged_rows(), so that a reader can
/// report it beside its own problems).
///
/// Every error is a TableError whose message names the source (file name or the name given to
/// parse_csv), the 1-based line number where one applies, and the column:
///   "runs.csv:7: column 'cone_index_MPa': 'abc' is not a number"
///   "runs.csv: no column 'x' (columns: test, working_velocity_m_per_s, ...)"

#include "ntsu/errors.hpp"
#include <cstddef>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::field_data {

class TableError : public InputError {
 public:
  using InputError::InputError;
};

/// A whole cell as a finite double, by the rule of Table::numeric ("1.5e3", "+2", not "1.5 mm",
/// "", "nan" or "inf"); nullopt otherwise.
[[nodiscard]] std::optional<double> parse_number(std::string_view cell);

/// `text` as one cell of a CSV that Table reads back as that text: line breaks become "; ", and
/// a cell holding a comma or a quote, or starting or ending with a blank, is quoted. The one way
/// every table ntsu writes quotes its text cells.
[[nodiscard]] std::string csv_cell(std::string_view text);

/// x as printf's "%.10g" writes it (ten significant digits, rounded to nearest, trailing zeros
/// dropped), into out, which must hold 24 characters; returns the end. The one way ntsu writes
/// the numbers of its time series. Numbers from 1e-5 to 1e10 in magnitude (the fixed-point
/// form of %.10g) are converted exactly in integer arithmetic, 2-3 times faster than fmt; a tie
/// and every other number go to fmt's "{:.10g}". Byte for byte fmt's text in every case
/// (Table.FormatG10* in tests/test_table.cpp).
char* format_g10(double x, char* out);

/// What parsing does with a data row whose cell count differs from the header's.
enum class RaggedRows {
  refuse,   ///< throw TableError naming the line
  collect,  ///< leave the row out and report it in ragged_rows()
};

/// A data row left out under RaggedRows::collect.
struct RaggedRow {
  std::size_t line = 0;  ///< 1-based line in the source
  std::string message;   ///< "runs.csv:3: 4 cells, the header has 3 columns (a, b, c)"
};

class Table {
 public:
  /// Reads and parses a file; the source name in messages is the path as given.
  [[nodiscard]] static Table read_csv(const std::filesystem::path& file,
                                      RaggedRows ragged = RaggedRows::refuse);
  /// Parses text; `source` names it in messages.
  [[nodiscard]] static Table parse_csv(std::string_view text, std::string source,
                                       RaggedRows ragged = RaggedRows::refuse);

  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] const std::vector<std::string>& columns() const { return columns_; }
  /// The '#' lines, without the '#' and one following space, in file order.
  [[nodiscard]] const std::vector<std::string>& comments() const { return comments_; }
  [[nodiscard]] bool has_column(std::string_view column) const;
  [[nodiscard]] std::size_t rows() const { return cells_.size(); }
  /// 1-based line number of the header in the source.
  [[nodiscard]] std::size_t header_line() const { return header_line_; }
  /// 1-based line number in the source of data row `row` (0-based).
  [[nodiscard]] std::size_t line_of(std::size_t row) const { return lines_.at(row); }
  /// The rows left out for their cell count (RaggedRows::collect only), in line order. A table
  /// with such rows may have no data rows at all.
  [[nodiscard]] const std::vector<RaggedRow>& ragged_rows() const { return ragged_; }

  /// Every cell of a column as a finite double (the whole cell must parse: "1.5e3", "-2", not
  /// "1.5 mm", "", "nan" or "inf"). Throws TableError naming source:line, column and cell.
  [[nodiscard]] std::vector<double> numeric(std::string_view column) const;
  /// As numeric(), but an empty cell (a failed run's metric, a value not measured) is NaN.
  [[nodiscard]] std::vector<double> numeric_or_empty(std::string_view column) const;
  /// Every cell of a column as written (quotes removed).
  [[nodiscard]] std::vector<std::string> text(std::string_view column) const;
  /// The 0-based index of a column; throws TableError naming the source and the columns.
  [[nodiscard]] std::size_t column_index(std::string_view column) const;
  /// One cell as written (quotes removed): data row `row` (0-based), column `column` (column_index).
  [[nodiscard]] const std::string& cell(std::size_t row, std::size_t column) const { return cells_.at(row).at(column); }

  /// "a, b, c": the column names for messages.
  [[nodiscard]] std::string column_list() const;

 private:
  [[nodiscard]] std::vector<double> numbers(std::string_view column, bool empty_is_nan) const;

  std::string source_;
  std::vector<std::string> columns_;
  std::vector<std::string> comments_;
  std::vector<std::vector<std::string>> cells_;  ///< [row][column]
  std::vector<std::size_t> lines_;               ///< source line of each row
  std::size_t header_line_ = 0;
  std::vector<RaggedRow> ragged_;
};

}  // namespace ntsu::field_data
