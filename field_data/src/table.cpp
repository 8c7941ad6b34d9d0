#include "ntsu/field_data/table.hpp"

#include "ntsu/field_data/files.hpp"

#include <limits>
#include <fmt/format.h>

#include <functional>

#include <charconv>
#include <cmath>
#include <system_error>

namespace ntsu::field_data {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

/// Splits one line into cells (quotes removed). Throws on an unterminated quote or text after a
/// closing quote.
/// The cells of one line; `where` gives "file:line" for a message (built only for one).
std::vector<std::string> split_cells(std::string_view line, const std::function<std::string()>& where,
                                     std::size_t expected) {
  std::vector<std::string> cells;
  cells.reserve(expected);  // the header's column count: one allocation for a row that matches it
  std::size_t i = 0;
  for (;;) {
    // Skip blanks before the cell so that ` "a"` is a quoted cell.
    std::size_t j = i;
    while (j < line.size() && (line[j] == ' ' || line[j] == '\t')) ++j;
    std::string cell;
    if (j < line.size() && line[j] == '"') {
      std::size_t k = j + 1;
      bool closed = false;
      while (k < line.size()) {
        if (line[k] == '"') {
          if (k + 1 < line.size() && line[k + 1] == '"') {
            cell += '"';
            k += 2;
            continue;
          }
          closed = true;
          ++k;
          break;
        }
        cell += line[k++];
      }
      if (!closed) {
        throw TableError(fmt::format("{}: cell {}: unterminated quote", where(), cells.size() + 1));
      }
      while (k < line.size() && (line[k] == ' ' || line[k] == '\t')) ++k;
      if (k < line.size() && line[k] != ',') {
        throw TableError(
            fmt::format("{}: cell {}: text after the closing quote", where(), cells.size() + 1));
      }
      i = k;
    } else {
      std::size_t k = line.find(',', i);
      if (k == std::string_view::npos) k = line.size();
      cell = std::string(trim(line.substr(i, k - i)));
      i = k;
    }
    cells.push_back(std::move(cell));
    if (i >= line.size()) break;
    ++i;  // past the comma; a trailing comma gives a last, empty cell
    if (i == line.size()) {
      cells.emplace_back();
      break;
    }
  }
  return cells;
}

}  // namespace

std::string csv_cell(std::string_view s) {
  std::string t;
  for (char c : s) {
    if (c == '\n') {
      t += "; ";
    } else if (c != '\r') {
      t += c;
    }
  }
  if (t.find_first_of(",\"") == std::string::npos && (t.empty() || (t.front() != ' ' && t.back() != ' '))) {
    return t;
  }
  std::string q = "\"";
  for (char c : t) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::optional<double> parse_number(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return std::nullopt;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

Table Table::read_csv(const std::filesystem::path& file, RaggedRows ragged) {
  std::string text;
  try {
    text = read_text_file(file, "CSV file");
  } catch (const InputError& e) {
    throw TableError(e.what());
  }
  return parse_csv(text, file.string(), ragged);
}

Table Table::parse_csv(std::string_view text, std::string source, RaggedRows ragged) {
  Table t;
  t.source_ = std::move(source);
  bool have_header = false;
  std::string columns;  // the header's column list, for the messages of ragged rows
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    // One line, without its LF and a trailing CR.
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

    if (!line.empty() && line.front() == '#') {
      line.remove_prefix(1);
      if (!line.empty() && line.front() == ' ') line.remove_prefix(1);
      t.comments_.emplace_back(line);
      continue;
    }
    if (trim(line).empty()) continue;

    const auto where = [&] { return fmt::format("{}:{}", t.source_, line_no); };
    std::vector<std::string> cells = split_cells(line, where, have_header ? t.columns_.size() : 8);
    if (!have_header) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        if (cells[c].empty()) {
          throw TableError(fmt::format("{}: header cell {} is empty", where(), c + 1));
        }
        for (std::size_t d = 0; d < c; ++d) {
          if (cells[d] == cells[c]) {
            throw TableError(
                fmt::format("{}: column '{}' appears twice in the header", where(), cells[c]));
          }
        }
      }
      t.columns_ = std::move(cells);
      t.header_line_ = line_no;
      have_header = true;
      continue;
    }
    if (cells.size() != t.columns_.size()) {
      if (columns.empty()) columns = t.column_list();  // once per table, for every ragged row
      std::string message = fmt::format("{}: {} cells, the header has {} columns ({})", where(),
                                        cells.size(), t.columns_.size(), columns);
      if (ragged == RaggedRows::refuse) throw TableError(message);
      t.ragged_.push_back({line_no, std::move(message)});
      continue;
    }
    t.cells_.push_back(std::move(cells));
    t.lines_.push_back(line_no);
  }
  if (!have_header) throw TableError(fmt::format("{}: empty table: no header line", t.source_));
  if (t.cells_.empty() && t.ragged_.empty()) {
    throw TableError(
        fmt::format("{}: empty table: a header ({}) but no data rows", t.source_, t.column_list()));
  }
  return t;
}

bool Table::has_column(std::string_view column) const {
  for (const std::string& c : columns_) {
    if (c == column) return true;
  }
  return false;
}

std::string Table::column_list() const {
  std::string out;
  for (std::size_t c = 0; c < columns_.size(); ++c) out += (c ? ", " : "") + columns_[c];
  return out;
}

std::size_t Table::column_index(std::string_view column) const {
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    if (columns_[c] == column) return c;
  }
  throw TableError(fmt::format("{}: no column '{}' (columns: {})", source_, column, column_list()));
}

std::vector<double> Table::numeric(std::string_view column) const { return numbers(column, false); }

std::vector<double> Table::numeric_or_empty(std::string_view column) const { return numbers(column, true); }

std::vector<double> Table::numbers(std::string_view column, bool empty_is_nan) const {
  const std::size_t c = column_index(column);
  std::vector<double> values(cells_.size());
  for (std::size_t r = 0; r < cells_.size(); ++r) {
    const std::string& cell = cells_[r][c];
    if (cell.empty() && empty_is_nan) {
      values[r] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (cell.empty()) {
      throw TableError(fmt::format("{}:{}: column '{}': empty cell, a number is needed", source_,
                                   lines_[r], column));
    }
    const std::optional<double> v = parse_number(cell);
    if (!v) {
      throw TableError(fmt::format("{}:{}: column '{}': '{}' is not a number", source_, lines_[r],
                                   column, cell));
    }
    values[r] = *v;
  }
  return values;
}

std::vector<std::string> Table::text(std::string_view column) const {
  const std::size_t c = column_index(column);
  std::vector<std::string> values;
  values.reserve(cells_.size());
  for (const auto& row : cells_) values.push_back(row[c]);
  return values;
}

}  // namespace ntsu::field_data
