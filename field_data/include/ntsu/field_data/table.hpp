#pragma once
/// A CSV table as ntsu writes and reads it (results.csv, the reference tables in field_data/).
///
/// Format: lines whose first character is '#' are comments (provenance) and are kept apart; blank
/// lines are skipped; the first other line is the header; cells are separated by commas; a cell may
/// be quoted "..." (a doubled "" inside quotes is one quote character; a quoted cell cannot span
/// lines); spaces and tabs around an unquoted cell are dropped; a trailing CR (CRLF files) is
/// tolerated. Every row must have as many cells as the header.
///
/// Every error is a TableError whose message names the source (file name or the name given to
/// parse_csv), the 1-based line number where one applies, and the column:
///   "runs.csv:7: column 'cone_index_MPa': 'abc' is not a number"
///   "runs.csv: no column 'x' (columns: test, working_velocity_m_per_s, ...)"

#include "ntsu/errors.hpp"
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::field_data {

class TableError : public InputError {
 public:
  using InputError::InputError;
};

class Table {
 public:
  /// Reads and parses a file; the source name in messages is the path as given.
  [[nodiscard]] static Table read_csv(const std::filesystem::path& file);
  /// Parses text; `source` names it in messages.
  [[nodiscard]] static Table parse_csv(std::string_view text, std::string source);

  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] const std::vector<std::string>& columns() const { return columns_; }
  /// The '#' lines, without the '#' and one following space, in file order.
  [[nodiscard]] const std::vector<std::string>& comments() const { return comments_; }
  [[nodiscard]] bool has_column(std::string_view column) const;
  [[nodiscard]] std::size_t rows() const { return cells_.size(); }
  /// 1-based line number in the source of data row `row` (0-based).
  [[nodiscard]] std::size_t line_of(std::size_t row) const { return lines_.at(row); }

  /// Every cell of a column as a finite double (the whole cell must parse: "1.5e3", "-2", not
  /// "1.5 mm", "", "nan" or "inf"). Throws TableError naming source:line, column and cell.
  [[nodiscard]] std::vector<double> numeric(std::string_view column) const;
  /// Every cell of a column as written (quotes removed).
  [[nodiscard]] std::vector<std::string> text(std::string_view column) const;

  /// "a, b, c": the column names for messages.
  [[nodiscard]] std::string column_list() const;

 private:
  [[nodiscard]] std::size_t index_of(std::string_view column) const;

  std::string source_;
  std::vector<std::string> columns_;
  std::vector<std::string> comments_;
  std::vector<std::vector<std::string>> cells_;  ///< [row][column]
  std::vector<std::size_t> lines_;               ///< source line of each row
};

}  // namespace ntsu::field_data
