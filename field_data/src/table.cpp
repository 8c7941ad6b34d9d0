#include "ntsu/field_data/table.hpp"

#include "ntsu/field_data/files.hpp"

#include <limits>
#include <fmt/compile.h>
#include <fmt/format.h>

#include <functional>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <system_error>

namespace ntsu::field_data {

namespace {

/// format_g10's exact path: x = m 2^e, and n = round(x 10^k), k = 9 - X, is m 5^k shifted right
/// by -(e + k) bits and rounded by the bits shifted out, in 128-bit integers; X, the decimal
/// exponent of the rounded x, is guessed from the binary exponent and corrected when n falls
/// outside [10^9, 10^10). nullptr: not done here (zero, a number outside the range, a tie).
__extension__ using U128 = unsigned __int128;  // GCC and clang

char* format_g10_exact(double x, char* out) {
  constexpr int kDigits = 10;
  const auto bits = std::bit_cast<std::uint64_t>(x);
  const int biased = static_cast<int>((bits >> 52) & 0x7ff);
  const double ax = std::fabs(x);
  if (!(ax >= 1e-5 && ax < 1e10)) return nullptr;  // also zero, subnormals, inf and NaN
  const std::uint64_t m = (bits & ((std::uint64_t{1} << 52) - 1)) | (std::uint64_t{1} << 52);
  const int e = biased - 1075;
  static constexpr std::uint64_t kPow5[] = {1ull, 5ull, 25ull, 125ull, 625ull, 3125ull, 15625ull,
                                            78125ull, 390625ull, 1953125ull, 9765625ull,
                                            48828125ull, 244140625ull, 1220703125ull, 6103515625ull,
                                            30517578125ull, 152587890625ull};
  static constexpr double kPow10[] = {1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1e0, 1e1, 1e2, 1e3,
                                      1e4,  1e5,  1e6,  1e7,  1e8,  1e9, 1e10, 1e11};
  int X = ((biased - 1023) * 78913) >> 18;  // floor(log10 2^E), 78913 / 2^18 ~ log10 2
  if (ax >= kPow10[X + 6]) ++X;
  std::uint64_t n = 0;
  for (int attempt = 0; attempt < 3; ++attempt) {
    const int k = kDigits - 1 - X;
    const int shift = -(e + k);
    if (k < 0 || k > 16 || shift <= 0 || shift >= 120) return nullptr;
    const auto product = static_cast<U128>(m) * kPow5[k];
    const U128 q = product >> shift;
    const U128 rest = product - (q << shift);
    const U128 half = static_cast<U128>(1) << (shift - 1);
    if (rest == half) return nullptr;
    n = static_cast<std::uint64_t>(q) + (rest > half ? 1 : 0);
    if (n >= 10000000000ull) {
      ++X;
    } else if (n < 1000000000ull) {
      --X;
    } else {
      break;
    }
  }
  if (n < 1000000000ull || n >= 10000000000ull || X < -4 || X >= kDigits) return nullptr;
  static constexpr char kPairs[] =
      "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
      "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
      "8081828384858687888990919293949596979899";
  char d[kDigits];
  for (int i = kDigits - 2; i >= 0; i -= 2) {
    const auto r = static_cast<unsigned>(n % 100);
    n /= 100;
    d[i] = kPairs[2 * r];
    d[i + 1] = kPairs[2 * r + 1];
  }
  int last = kDigits - 1;
  while (last > 0 && d[last] == '0') --last;
  char* p = out;
  if (x < 0.0) *p++ = '-';
  if (X >= 0) {
    for (int i = 0; i <= X; ++i) *p++ = d[i];
    if (last > X) {
      *p++ = '.';
      for (int i = X + 1; i <= last; ++i) *p++ = d[i];
    }
  } else {
    *p++ = '0';
    *p++ = '.';
    for (int i = 0; i < -X - 1; ++i) *p++ = '0';
    for (int i = 0; i <= last; ++i) *p++ = d[i];
  }
  return p;
}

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

char* format_g10(double x, char* out) {
  if (char* end = format_g10_exact(x, out)) return end;
  return fmt::format_to(out, FMT_COMPILE("{:.10g}"), x);
}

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
