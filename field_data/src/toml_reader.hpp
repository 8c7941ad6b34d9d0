#pragma once
/// Strict reading of a TOML card: every key required, unknown keys refused, wrong types named;
/// problems are collected (with file and line) so that the user sees them all at once.

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace ntsu::field_data::detail {

/// The whole file; throws CardError naming the file when it is a directory ("is a directory, not a
/// <what>") or cannot be read.
[[nodiscard]] std::string read_card_file(const std::filesystem::path& file, const std::string& what);
/// Parsed TOML; throws CardError "source:line:column: not valid TOML: ...".
[[nodiscard]] toml::table parse_toml_text(std::string_view text, const std::string& source);
/// A double as a TOML float: the shortest of 15-17 significant digits that reads back exactly.
[[nodiscard]] std::string toml_float(double v);
/// A text as a TOML string, as toml++ writes it; but a text with a line break as an escaped basic
/// string "...\n...": toml++ 3.3 writes it as a multi-line literal '''...''', which cannot hold '''
/// (nor keep a leading line break), so that the card would not read back.
[[nodiscard]] std::string toml_string(const std::string& v);

class TableReader {
 public:
  TableReader(const toml::table& root, std::string source, std::vector<std::string>& problems);

  double number(std::string_view section, std::string_view key);
  bool boolean(std::string_view section, std::string_view key);
  std::string string(std::string_view section, std::string_view key);
  std::vector<double> numbers(std::string_view section, std::string_view key);

  /// Reports keys and sections that were never asked for.
  void report_unknown();
  /// Prefix "file:line: " for a problem that starts with "section.key:" (file only if unknown).
  [[nodiscard]] std::string locate(const std::string& problem) const;

 private:
  const toml::node* find(std::string_view section, std::string_view key, const char* type);
  void add(const toml::node* at, const std::string& message);

  const toml::table& root_;
  std::string source_;
  std::vector<std::string>& problems_;
  std::map<std::string, std::vector<std::string>, std::less<>> used_;  ///< section -> keys
  std::map<std::string, long, std::less<>> lines_;                     ///< "section.key" -> line
};

}  // namespace ntsu::field_data::detail
