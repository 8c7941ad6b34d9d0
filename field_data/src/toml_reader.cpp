#include "toml_reader.hpp"

#include <cstdlib>
#include <sstream>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/files.hpp"

#include <algorithm>
#include <cmath>

namespace ntsu::field_data::detail {

std::string read_card_file(const std::filesystem::path& file, const std::string& what) {
  try {
    return read_text_file(file, what);
  } catch (const InputError& e) {
    throw CardError(file.string(), {e.what()});
  }
}

toml::table parse_toml_text(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream m;
    m << source << ":" << e.source().begin.line << ":" << e.source().begin.column
      << ": not valid TOML: " << e.description();
    throw CardError(source, {m.str()});
  }
}

std::string toml_float(double v) {
  std::string t;
  for (int digits = 15; digits <= 17; ++digits) {
    std::ostringstream s;
    s.precision(digits);
    s << v;
    t = s.str();
    if (std::strtod(t.c_str(), nullptr) == v) break;
  }
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";  // a TOML float, not an integer
  return t;
}

std::string toml_string(const std::string& v) {
  std::ostringstream s;
  s << toml::value<std::string>(v);
  if (s.str().rfind("'''", 0) != 0) return s.str();
  static const char* hex = "0123456789ABCDEF";
  std::string out = "\"";
  for (const char ch : v) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      out += "\\u00";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += ch;
    }
  }
  return out + '"';
}

TableReader::TableReader(const toml::table& root, std::string source,
                         std::vector<std::string>& problems)
    : root_(root), source_(std::move(source)), problems_(problems) {}

void TableReader::add(const toml::node* at, const std::string& message) {
  std::string where = source_;
  if (at && at->source().begin.line > 0) where += ":" + std::to_string(at->source().begin.line);
  problems_.push_back(where + ": " + message);
}

const toml::node* TableReader::find(std::string_view section, std::string_view key,
                                    const char* type) {
  auto used = used_.find(section);  // no string is built for a section already asked for
  if (used == used_.end()) used = used_.emplace(std::string(section), std::vector<std::string>{}).first;
  used->second.emplace_back(key);
  std::string full;
  full.reserve(section.size() + 1 + key.size());
  full.append(section).append(1, '.').append(key);
  const toml::table* table = root_[section].as_table();
  if (!table) {
    add(nullptr, full + ": missing key (section [" + std::string(section) + "] not found); expected " + type);
    return nullptr;
  }
  const toml::node* node = table->get(key);
  if (!node) {
    add(table, full + ": missing key; expected " + type);
    return nullptr;
  }
  lines_.insert_or_assign(std::move(full), static_cast<long>(node->source().begin.line));
  return node;
}

double TableReader::number(std::string_view section, std::string_view key) {
  const toml::node* n = find(section, key, "a number");
  if (!n) return NAN;
  if (auto v = n->value<double>()) return *v;  // integers convert too
  add(n, std::string(section) + "." + std::string(key) + ": must be a number");
  return NAN;
}

bool TableReader::boolean(std::string_view section, std::string_view key) {
  const toml::node* n = find(section, key, "true or false");
  if (!n) return false;
  if (auto v = n->value<bool>()) return *v;
  add(n, std::string(section) + "." + std::string(key) + ": must be true or false");
  return false;
}

std::string TableReader::string(std::string_view section, std::string_view key) {
  const toml::node* n = find(section, key, "a string");
  if (!n) return {};
  if (auto v = n->value<std::string>()) return *v;
  add(n, std::string(section) + "." + std::string(key) + ": must be a string");
  return {};
}

std::vector<double> TableReader::numbers(std::string_view section, std::string_view key) {
  const toml::node* n = find(section, key, "an array of numbers");
  std::vector<double> out;
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a) {
    add(n, std::string(section) + "." + std::string(key) + ": must be an array of numbers");
    return out;
  }
  for (const toml::node& e : *a) {
    if (auto v = e.value<double>()) {
      out.push_back(*v);
    } else {
      add(&e, std::string(section) + "." + std::string(key) + ": every element must be a number");
      out.push_back(NAN);
    }
  }
  return out;
}

void TableReader::report_unknown() {
  for (const auto& [section, node] : root_) {
    const auto used = used_.find(section.str());
    if (used == used_.end()) {
      add(&node, "unknown section or key '" + std::string(section.str()) + "'");
      continue;
    }
    const toml::table* table = node.as_table();
    if (!table) {
      add(&node, "'" + std::string(section.str()) + "' must be a section [" +
                     std::string(section.str()) + "]");
      continue;
    }
    for (const auto& [key, value] : *table) {
      const auto& keys = used->second;
      if (std::find(keys.begin(), keys.end(), key.str()) == keys.end()) {
        add(&value, "unknown key '" + std::string(section.str()) + "." + std::string(key.str()) +
                        "'");
      }
    }
  }
}

std::string TableReader::locate(const std::string& problem) const {
  const auto colon = problem.find(':');
  std::string key = problem.substr(0, colon);
  const auto bracket = key.find('[');
  if (bracket != std::string::npos) key = key.substr(0, bracket);
  const auto it = lines_.find(key);
  if (it != lines_.end() && it->second > 0) {
    return source_ + ":" + std::to_string(it->second) + ": " + problem;
  }
  return source_ + ": " + problem;
}

}  // namespace ntsu::field_data::detail
