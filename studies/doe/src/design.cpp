#include "ntsu/doe/design.hpp"

#include "ntsu/join.hpp"
#include "ntsu/field_data/cards.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/field_data/table.hpp"
#include "ntsu/model/contact_law.hpp"
#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/random.hpp"

namespace ntsu::studies {
namespace {

// field_data/reference/doe_design_paper.csv and doe_levels.csv, built in from the files themselves
// (field_data/CMakeLists.txt embeds them like the cards).
const std::string_view kPaperDesignCsv = field_data::builtin_paper_design_csv();
const std::string_view kDoeLevelsCsv = field_data::builtin_doe_levels_csv();

/// The reference tables' factor columns and the keys they stand for.
constexpr std::array<std::pair<const char*, const char*>, 3> kTable5Columns{{
    {"working_velocity_m_per_s", "velocity_m_per_s"},
    {"spring_stiffness_N_per_mm", "ssc_N_per_mm"},
    {"cone_index_MPa", "cone_index_MPa"},
}};

struct RunKey {
  const char* key;
  FactorTarget target;
};
constexpr std::array<RunKey, 6> kRunKeys{{
    {"velocity_m_per_s", FactorTarget::velocity},
    {"ssc_N_per_mm", FactorTarget::ssc},
    {"cone_index_MPa", FactorTarget::cone_index},
    {"seed", FactorTarget::seed},
    {"roughness_class", FactorTarget::roughness_class},
    {"contact_law", FactorTarget::contact_law},
}};

constexpr const char* kNominalConeIndexKey = "soil.nominal_cone_index_MPa";
constexpr double kMaxExactInteger = 9007199254740992.0;  // 2^53
constexpr std::size_t kMaxRuns = 1'000'000;

bool contains(const std::vector<std::string>& v, std::string_view s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

/// Names a factor may not take: the results table's fixed columns.
const std::vector<std::string>& reserved_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n{"test", "seed", "status", "error", "source"};
    const Json all = metrics_json(RunMetrics{});
    for (const auto& [k, v] : all.items()) n.push_back(k);
    return n;
  }();
  return names;
}

using field_data::parse_number;
using field_data::Table;

/// A table of the design's inputs; a problem of its format (header, quoting, empty) as a
/// DesignError naming the file and line.
Table parse_table(std::string_view text, const std::string& source, field_data::RaggedRows ragged) {
  try {
    return Table::parse_csv(text, source, ragged);
  } catch (const field_data::TableError& e) {
    throw DesignError({e.what()});
  }
}

/// A whole input file; a problem reading it as a DesignError naming the file.
std::string read_input_file(const std::filesystem::path& file, const char* what) {
  try {
    return field_data::read_text_file(file, what);
  } catch (const InputError& e) {
    throw DesignError({e.what()});
  }
}

/// Levels -1, 0, +1 of a factor for the coded designs; error text when it has none.
std::variant<std::array<Level, 3>, std::string> coded_levels(const Factor& f) {
  if (f.levels.size() == 3) return std::array<Level, 3>{f.levels[0], f.levels[1], f.levels[2]};
  std::optional<double> lo = f.low, hi = f.high;
  if (!(lo && hi) && f.levels.size() == 2 && std::holds_alternative<double>(f.levels[0]) &&
      std::holds_alternative<double>(f.levels[1])) {
    lo = std::get<double>(f.levels[0]);
    hi = std::get<double>(f.levels[1]);
  }
  if (lo && hi) return std::array<Level, 3>{*lo, 0.5 * (*lo + *hi), *hi};
  return fmt::format("factor '{}': needs 3 levels (low, centre, high) or low and high for a coded "
                     "design (has {} levels)",
                     f.name, f.levels.size());
}

/// Checks every factor and the list (names and settings unique); throws DesignError.
void validate_factor_list(const std::vector<Factor>& factors) {
  std::vector<std::string> p;
  if (factors.empty()) p.push_back("factors: none given");
  std::map<std::string, std::string> by_setting;
  std::set<std::string> names;
  for (const Factor& f : factors) {
    for (const auto& m : f.validate()) p.push_back("factor '" + f.name + "'." + m);
    if (!names.insert(f.name).second) p.push_back("factor '" + f.name + "'.name: used twice");
    if (auto r = resolve_factor_key(f.key)) {
      const std::string setting = fmt::format("{}:{}", static_cast<int>(r->first), r->second);
      if (auto [it, fresh] = by_setting.emplace(setting, f.name); !fresh) {
        p.push_back(fmt::format("factor '{}'.key: sets the same parameter as factor '{}' ({})", f.name,
                                it->second, f.key));
      }
    }
  }
  if (!p.empty()) throw DesignError(p);
}

std::string check_target_level(FactorTarget target, const Level& level);  // below, beside check_level

/// Each factor's target (none for a key that resolves to nothing), for checking many levels.
std::vector<std::optional<FactorTarget>> factor_targets(const std::vector<Factor>& factors) {
  std::vector<std::optional<FactorTarget>> targets;
  for (const Factor& f : factors) {
    const auto r = resolve_factor_key(f.key);
    targets.push_back(r ? std::optional(r->first) : std::nullopt);
  }
  return targets;
}

/// Every value of every row a valid level of its factor; throws DesignError.
void check_rows(const Design& d) {
  std::vector<std::string> p;
  const auto targets = factor_targets(d.factors);
  for (const DesignRow& r : d.rows) {
    for (std::size_t j = 0; j < d.factors.size(); ++j) {
      const std::string m = targets[j] ? check_target_level(*targets[j], r.values[j]) : "";
      if (!m.empty()) {
        p.push_back(fmt::format("design {}: test {}: factor '{}' ({}): {}", d.name, r.test,
                                d.factors[j].name, d.factors[j].key, m));
      }
    }
  }
  if (!p.empty()) throw DesignError(p);
}

/// Column name -> its three Table 5 levels (-1, 0, +1).
std::map<std::string, std::array<double, 3>> table5_levels() {
  const Table t = Table::parse_csv(kDoeLevelsCsv, "field_data/reference/doe_levels.csv (built in)");
  if (t.rows() != 3 || t.columns().empty() || t.columns()[0] != "level") {
    throw std::logic_error("built-in doe_levels.csv: expected a level column and 3 levels");
  }
  std::map<std::string, std::array<double, 3>> out;
  for (std::size_t c = 1; c < t.columns().size(); ++c) {
    const std::vector<double> v = t.numeric(t.columns()[c]);
    out[t.columns()[c]] = {v[0], v[1], v[2]};
  }
  return out;
}

}  // namespace

std::string level_text(const Level& level) {
  if (const auto* s = std::get_if<std::string>(&level)) return *s;
  return fmt::format("{}", std::get<double>(level));
}

DesignError::DesignError(std::vector<std::string> problems)
    : InputError(join_lines(problems)), problems_(std::move(problems)) {}

std::optional<std::pair<FactorTarget, std::string>> resolve_factor_key(std::string_view key) {
  for (const RunKey& r : kRunKeys) {
    if (key == r.key) return std::pair{r.target, std::string()};
  }
  // The card's SSC is what --ssc overrides: one setting, two spellings.
  if (key == "spring.stiffness_N_per_mm" || key == "unit.spring.stiffness_N_per_mm") {
    return std::pair{FactorTarget::ssc, std::string()};
  }
  const auto& unit_keys = field_data::unit_parameter_keys();
  const auto& soil_keys = field_data::soil_parameter_keys();
  if (contains(unit_keys, key)) return std::pair{FactorTarget::unit_parameter, std::string(key)};
  if (key.starts_with("unit.") && contains(unit_keys, key.substr(5))) {
    return std::pair{FactorTarget::unit_parameter, std::string(key.substr(5))};
  }
  std::string_view soil_key = key;
  if (!contains(soil_keys, soil_key) && key.starts_with("soil.")) soil_key = key.substr(5);
  // The nominal cone index only labels a card; the soil's cone index is the cone_index_MPa factor.
  if (contains(soil_keys, soil_key) && soil_key != kNominalConeIndexKey) {
    return std::pair{FactorTarget::soil_parameter, std::string(soil_key)};
  }
  return std::nullopt;
}

const std::string& allowed_factor_keys() {
  // The key lists are fixed at build time: built once, for every message that names them.
  static const std::string keys = [] {
    std::string s = "run settings: ";
    for (std::size_t i = 0; i < kRunKeys.size(); ++i) s += (i ? ", " : "") + std::string(kRunKeys[i].key);
    s += "; unit card (as unit.<key> or <key>): ";
    bool first = true;
    for (const auto& k : field_data::unit_parameter_keys()) {
      s += (first ? "" : ", ") + k;
      first = false;
    }
    s += "; soil card (as soil.<key> or <key>): ";
    first = true;
    for (const auto& k : field_data::soil_parameter_keys()) {
      if (k == kNominalConeIndexKey) continue;
      s += (first ? "" : ", ") + k;
      first = false;
    }
    return s;
  }();
  return keys;
}

namespace {

/// check_level() for a factor whose key resolves to `target`.
std::string check_target_level(FactorTarget target, const Level& level) {
  if (target == FactorTarget::roughness_class) {
    const auto* s = std::get_if<std::string>(&level);
    if (!s || !(*s == "none" || soil_surrogate::iso8608_class_psd(*s))) {
      return "must be an ISO 8608 roughness class A, B, C, D, E, F, G, H or none (got " +
             (s ? "'" + *s + "'" : level_text(level)) + ")";
    }
    return "";
  }
  if (target == FactorTarget::contact_law) {
    const auto* s = std::get_if<std::string>(&level);
    if (!s || !model::contact_law_from_name(*s)) {
      return "must be a contact law: " + model::contact_law_name_list() + " (got " +
             (s ? "'" + *s + "'" : level_text(level)) + ")";
    }
    return "";
  }
  const auto* v = std::get_if<double>(&level);
  if (!v) return "must be a number (got '" + std::get<std::string>(level) + "')";
  if (!std::isfinite(*v)) return fmt::format("must be a finite number (got {})", *v);
  if (target == FactorTarget::seed && !(*v >= 0.0 && *v <= kMaxExactInteger && std::floor(*v) == *v)) {
    return fmt::format("a seed must be an integer in [0, 2^53] (got {})", *v);
  }
  return "";
}

}  // namespace

std::string check_level(const Factor& f, const Level& level) {
  const auto r = resolve_factor_key(f.key);
  return r ? check_target_level(r->first, level) : "";
}

std::vector<std::string> Factor::validate() const {
  std::vector<std::string> p;
  const bool name_ok = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
  if (!name_ok) p.push_back("name: '" + name + "' must be non-empty, of letters, digits, _ . - only");
  if (contains(reserved_names(), name)) {
    p.push_back("name: '" + name + "' is a fixed column of the results table; choose another name");
  }
  const auto r = resolve_factor_key(key);
  if (!r) {
    if (key == kNominalConeIndexKey || key == "nominal_cone_index_MPa") {
      p.push_back("key: '" + key + "' only labels the soil card; vary the soil's cone index with key cone_index_MPa");
    } else {
      p.push_back("key: unknown factor key '" + key + "'; allowed: " + allowed_factor_keys());
    }
    return p;
  }
  const bool text = r->first == FactorTarget::roughness_class || r->first == FactorTarget::contact_law;
  if (levels.empty() && !low && !high) p.push_back("levels: none given (give levels = [...], or low and high)");
  for (std::size_t i = 0; i < levels.size(); ++i) {
    const std::string m = check_level(*this, levels[i]);
    if (!m.empty()) p.push_back(fmt::format("levels: level {} {}", i + 1, m));
  }
  if (low.has_value() != high.has_value()) {
    p.push_back(std::string(low ? "high" : "low") + ": low and high go together (only " +
                (low ? "low" : "high") + " given)");
  }
  if (text && (low || high)) p.push_back("low: a factor with text levels takes levels only, not low/high");
  if (low && !std::isfinite(*low)) p.push_back(fmt::format("low: must be a finite number (got {})", *low));
  if (high && !std::isfinite(*high)) p.push_back(fmt::format("high: must be a finite number (got {})", *high));
  if (low && high && std::isfinite(*low) && std::isfinite(*high) && !(*low < *high)) {
    p.push_back(fmt::format("low: must be < high (got low = {}, high = {})", *low, *high));
  }
  return p;
}

Factor make_factor(std::string name, std::string key, std::vector<Level> levels,
                   std::optional<double> low, std::optional<double> high) {
  Factor f;
  f.name = std::move(name);
  f.key = std::move(key);
  f.levels = std::move(levels);
  f.low = low;
  f.high = high;
  const auto r = resolve_factor_key(f.key);
  if (!r) {
    std::vector<std::string> p;
    for (const auto& m : f.validate()) {
      if (m.starts_with("key:")) p.push_back("factor '" + f.name + "'." + m);
    }
    throw DesignError(p);
  }
  f.target = r->first;
  f.parameter_key = r->second;
  return f;
}

std::vector<Factor> default_factors() {
  std::vector<Factor> out;
  const auto levels = table5_levels();
  for (const auto& [column, key] : kTable5Columns) {
    const auto& v = levels.at(column);
    out.push_back(make_factor(column, key, {v[0], v[1], v[2]}, v[0], v[2]));
  }
  return out;
}

namespace {

/// What to add to "must be a number" for an integer that has no exact double.
std::string beyond_2_53(const toml::node& n) {
  return n.is_integer() ? fmt::format(" (got {}: an integer must be within +-2^53)", *n.value_exact<std::int64_t>()) : "";
}

}  // namespace

std::vector<Factor> parse_factors(std::string_view text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw DesignError({fmt::format("{}:{}:{}: not valid TOML: {}", source, e.source().begin.line,
                                   e.source().begin.column, e.description())});
  }
  std::vector<std::string> p;
  auto at = [&](const toml::node* n) {
    return n && n->source().begin.line > 0 ? fmt::format("{}:{}", source, n->source().begin.line)
                                           : source;
  };
  for (const auto& [k, node] : root) {
    if (k.str() != "factor") {
      p.push_back(at(&node) + ": " + std::string(k.str()) +
                  ": unknown top-level key; a factors file holds [[factor]] tables only");
    }
  }
  const toml::array* tables = root["factor"].as_array();
  if (!tables && root.contains("factor")) {
    p.push_back(at(root.get("factor")) + ": factor: must be [[factor]] tables");
  } else if (!tables || tables->empty()) {
    p.push_back(source + ": no [[factor]] tables (each needs key and levels, or low and high)");
  }
  std::vector<Factor> factors;
  std::vector<std::map<std::string, const toml::node*>> where;  // field -> node, per factor
  if (tables) {
    std::size_t i = 0;
    for (const toml::node& entry : *tables) {
      ++i;
      const std::string id = fmt::format("factor[{}]", i);
      const toml::table* t = entry.as_table();
      if (!t) {
        p.push_back(at(&entry) + ": " + id + ": must be a table ([[factor]])");
        continue;
      }
      Factor f;
      std::map<std::string, const toml::node*> w{{"", t}};
      bool readable = true;
      for (const auto& [k, node] : *t) {
        const std::string field(k.str());
        w[field] = &node;
        if (field == "name" || field == "key") {
          if (auto s = node.value<std::string>()) {
            (field == "name" ? f.name : f.key) = *s;
          } else {
            p.push_back(at(&node) + ": " + id + "." + field + ": must be a string");
            readable = false;
          }
        } else if (field == "low" || field == "high") {
          // toml++ gives no double for an integer beyond 2^53 (it would not be exact)
          if (const auto v = node.is_number() ? node.value<double>() : std::nullopt) {
            (field == "low" ? f.low : f.high) = *v;
          } else {
            p.push_back(at(&node) + ": " + id + "." + field + ": must be a number" + beyond_2_53(node));
            readable = false;
          }
        } else if (field == "levels") {
          const toml::array* a = node.as_array();
          if (!a) {
            p.push_back(at(&node) + ": " + id + ".levels: must be an array, e.g. levels = [1.39, 1.94, 2.5]");
            readable = false;
          } else if (a->empty()) {
            p.push_back(at(&node) + ": " + id + ".levels: is empty");
            readable = false;
          } else {
            for (const toml::node& e : *a) {
              if (const auto v = e.is_number() ? e.value<double>() : std::nullopt) {
                f.levels.emplace_back(*v);
              } else if (auto s = e.value<std::string>()) {
                f.levels.emplace_back(*s);
              } else {
                p.push_back(at(&e) + ": " + id + ".levels: every level must be a number or a string" + beyond_2_53(e));
                readable = false;
              }
            }
          }
        } else {
          p.push_back(at(&node) + ": " + id + "." + field +
                      ": unknown key; allowed: name, key, levels, low, high");
        }
      }
      if (f.key.empty() && !w.contains("key")) {
        p.push_back(at(t) + ": " + id + ".key: missing (the setting this factor varies)");
        continue;
      }
      if (f.name.empty() && !w.contains("name")) f.name = f.key;
      if (!readable) continue;
      for (const auto& m : f.validate()) {
        const std::string field = m.substr(0, m.find(':'));
        const toml::node* n = w.contains(field) ? w[field] : t;
        p.push_back(at(n) + ": " + id + "." + m);
      }
      if (auto r = resolve_factor_key(f.key)) {
        f.target = r->first;
        f.parameter_key = r->second;
      }
      factors.push_back(f);
      where.push_back(w);
    }
  }
  // Across factors: names and settings unique.
  for (std::size_t a = 0; a < factors.size(); ++a) {
    for (std::size_t b = 0; b < a; ++b) {
      if (factors[a].name == factors[b].name) {
        p.push_back(fmt::format("{}: factor '{}'.name: used twice (also at {})", at(where[a].at("")),
                                factors[a].name, at(where[b].at(""))));
      }
      const auto ra = resolve_factor_key(factors[a].key), rb = resolve_factor_key(factors[b].key);
      if (ra && rb && *ra == *rb) {
        p.push_back(fmt::format("{}: factor '{}'.key: sets the same parameter as factor '{}' ({})",
                                at(where[a].contains("key") ? where[a].at("key") : where[a].at("")),
                                factors[a].name, factors[b].name, factors[a].key));
      }
    }
  }
  if (!p.empty()) throw DesignError(p);
  return factors;
}

std::vector<Factor> load_factors(const std::filesystem::path& file) {
  return parse_factors(read_input_file(file, "factors file"), file.string());
}

const std::vector<std::string>& design_names() {
  static const std::vector<std::string> names{"paper", "box-behnken", "full-factorial", "lhs"};
  return names;
}

std::string_view builtin_paper_design_text() { return kPaperDesignCsv; }
std::string_view builtin_doe_levels_text() { return kDoeLevelsCsv; }

Design paper_design(const std::vector<Factor>& factors) {
  return paper_design(factors, kPaperDesignCsv, "field_data/reference/doe_design_paper.csv (built in)");
}

Design paper_design(const std::vector<Factor>& factors, std::string_view csv_text,
                    const std::string& source) {
  validate_factor_list(factors);
  std::vector<std::string> p;
  if (factors.size() != 3) {
    p.push_back(fmt::format("design paper: needs 3 factors (velocity, SSC, cone index, in the study's "
                            "order, each with 3 levels); got {}",
                            factors.size()));
  }
  std::vector<std::array<Level, 3>> coded;
  for (const Factor& f : factors) {
    auto c = coded_levels(f);
    if (auto* m = std::get_if<std::string>(&c)) {
      p.push_back("design paper: " + *m);
    } else {
      coded.push_back(std::get<std::array<Level, 3>>(c));
    }
  }
  if (!p.empty()) throw DesignError(p);

  const Table t = parse_table(csv_text, source, field_data::RaggedRows::refuse);
  const std::vector<std::string> header{"test", kTable5Columns[0].first, kTable5Columns[1].first,
                                        kTable5Columns[2].first, "source"};
  if (t.columns() != header) {
    throw DesignError({fmt::format("{}:{}: header must be test,{},{},{},source (got {})", source, t.header_line(),
                                   kTable5Columns[0].first, kTable5Columns[1].first, kTable5Columns[2].first,
                                   t.column_list())});
  }
  const auto levels = table5_levels();
  const std::vector<std::string> tests = t.text("test"), sources = t.text("source");
  std::vector<std::vector<std::string>> settings;
  for (const auto& [column, key] : kTable5Columns) settings.push_back(t.text(column));
  Design d;
  d.name = "paper";
  d.factors = factors;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const std::size_t line = t.line_of(i);
    DesignRow row;
    const auto test = parse_number(tests[i]);
    if (!test || *test < 1 || std::floor(*test) != *test) {
      p.push_back(fmt::format("{}:{}: test: must be a positive integer (got '{}')", source, line, tests[i]));
      continue;
    }
    row.test = static_cast<int>(*test);
    row.source = sources[i];
    for (std::size_t j = 0; j < 3; ++j) {
      const std::string& cell = settings[j][i];
      const auto v = parse_number(cell);
      const auto& lv = levels.at(kTable5Columns[j].first);
      int code = -2;
      for (int c = 0; c < 3 && v; ++c) {
        if (std::abs(*v - lv[static_cast<std::size_t>(c)]) <= 1e-9 * std::max(1.0, std::abs(*v))) code = c;
      }
      if (code < 0) {
        p.push_back(fmt::format("{}:{}: {}: '{}' is not one of the Table 5 levels {}, {}, {}", source, line,
                                kTable5Columns[j].first, cell, lv[0], lv[1], lv[2]));
        continue;
      }
      row.values.push_back(coded[j][static_cast<std::size_t>(code)]);
    }
    if (row.source.find("printed as 0.15 MPa") != std::string::npos) {
      row.note = fmt::format("printed in the study with 0.15 MPa, off the design's levels; run at {} = {} "
                             "(coded -1, the low level)",
                             factors[2].name, level_text(row.values[2]));
    }
    d.rows.push_back(row);
  }
  if (!p.empty()) throw DesignError(p);
  d.notes.push_back(
      "paper: the reference study's 19 runs in Table 6 order (field_data/reference/doe_design_paper.csv): "
      "rows with source 'Table 6' are the published runs of doe_results_calibration.csv; the 'inferred' rows "
      "are ntsu's reconstruction of the withheld runs' settings (Box-Behnken order is a guess)");
  for (const DesignRow& r : d.rows) {
    if (!r.note.empty()) d.notes.push_back(fmt::format("test {}: {}", r.test, r.note));
  }
  check_rows(d);
  return d;
}

Design box_behnken_design(const std::vector<Factor>& factors, int centre_points) {
  validate_factor_list(factors);
  std::vector<std::string> p;
  if (factors.size() < 2) {
    p.push_back(fmt::format("design box-behnken: needs at least 2 factors (got {})", factors.size()));
  }
  if (centre_points < 0 || centre_points > 1000) {
    p.push_back(fmt::format("centre-points: must be in [0, 1000] (got {})", centre_points));
  }
  std::vector<std::array<Level, 3>> coded;
  for (const Factor& f : factors) {
    auto c = coded_levels(f);
    if (auto* m = std::get_if<std::string>(&c)) {
      p.push_back("design box-behnken: " + *m);
    } else {
      coded.push_back(std::get<std::array<Level, 3>>(c));
    }
  }
  if (!p.empty()) throw DesignError(p);
  Design d;
  d.name = "box-behnken";
  d.factors = factors;
  d.centre_points = centre_points;
  const std::size_t k = factors.size();
  auto centre = [&] {
    std::vector<Level> v;
    for (std::size_t j = 0; j < k; ++j) v.push_back(coded[j][1]);
    return v;
  };
  int test = 0;
  for (std::size_t a = 0; a < k; ++a) {
    for (std::size_t b = a + 1; b < k; ++b) {
      for (const auto& [ca, cb] : std::array<std::pair<std::size_t, std::size_t>, 4>{{{0, 0}, {2, 0}, {0, 2}, {2, 2}}}) {
        DesignRow r;
        r.test = ++test;
        r.values = centre();
        r.values[a] = coded[a][ca];
        r.values[b] = coded[b][cb];
        r.source = "box-behnken edge";
        d.rows.push_back(r);
      }
    }
  }
  const int edges = test;
  for (int c = 0; c < centre_points; ++c) {
    DesignRow r;
    r.test = ++test;
    r.values = centre();
    r.source = "box-behnken centre";
    d.rows.push_back(r);
  }
  d.notes.push_back(fmt::format("box-behnken: {} factors, 4 C({}, 2) = {} edge runs (each pair at -1/+1, the "
                                "others at 0) and {} centre points",
                                k, k, edges, centre_points));
  check_rows(d);
  return d;
}

Design full_factorial_design(const std::vector<Factor>& factors) {
  validate_factor_list(factors);
  std::vector<std::vector<Level>> levels;
  std::size_t total = 1;
  for (const Factor& f : factors) {
    std::vector<Level> v = f.levels;
    if (v.empty()) v = {*f.low, *f.high};
    total = total > kMaxRuns ? total : total * v.size();
    levels.push_back(std::move(v));
  }
  if (total > kMaxRuns) {
    throw DesignError({fmt::format("design full-factorial: {} or more runs; at most {}", total, kMaxRuns)});
  }
  Design d;
  d.name = "full-factorial";
  d.factors = factors;
  std::vector<std::size_t> index(factors.size(), 0);
  for (std::size_t n = 0; n < total; ++n) {
    DesignRow r;
    r.test = static_cast<int>(n + 1);
    for (std::size_t j = 0; j < factors.size(); ++j) r.values.push_back(levels[j][index[j]]);
    r.source = "full-factorial";
    d.rows.push_back(r);
    // Odometer: the last factor varies fastest.
    for (std::size_t j = factors.size(); j-- > 0;) {
      if (++index[j] < levels[j].size()) break;
      index[j] = 0;
    }
  }
  std::string counts;
  for (const auto& v : levels) counts += (counts.empty() ? "" : " x ") + std::to_string(v.size());
  d.notes.push_back(fmt::format("full-factorial: {} = {} runs, the first factor varying slowest", counts, total));
  check_rows(d);
  return d;
}

Design latin_hypercube_design(const std::vector<Factor>& factors, int samples, std::uint64_t seed) {
  validate_factor_list(factors);
  std::vector<std::string> p;
  if (samples < 1 || static_cast<std::size_t>(samples) > kMaxRuns) {
    p.push_back(fmt::format("samples: must be in [1, {}] (got {})", kMaxRuns, samples));
  }
  std::vector<std::pair<double, double>> ranges;
  for (const Factor& f : factors) {
    if (f.text_levels()) {
      p.push_back("design lhs: factor '" + f.name + "' (" + f.key +
                  ") has text levels; a Latin hypercube needs numeric ranges (use full-factorial or a CSV)");
      continue;
    }
    if (f.target == FactorTarget::seed) {
      p.push_back("design lhs: factor '" + f.name +
                  "' is the seed, which has no strata; use full-factorial or a CSV design");
      continue;
    }
    if (f.low && f.high) {
      ranges.emplace_back(*f.low, *f.high);
      continue;
    }
    double lo = INFINITY, hi = -INFINITY;
    for (const Level& l : f.levels) {
      lo = std::min(lo, std::get<double>(l));
      hi = std::max(hi, std::get<double>(l));
    }
    if (!(lo < hi)) {
      p.push_back("design lhs: factor '" + f.name + "' needs low and high (or levels spanning a range)");
      continue;
    }
    ranges.emplace_back(lo, hi);
  }
  if (!p.empty()) throw DesignError(p);

  const auto n = static_cast<std::size_t>(samples);
  std::mt19937_64 rng(seed);  // its output sequence is fixed by the standard
  Design d;
  d.name = "lhs";
  d.factors = factors;
  d.samples = samples;
  d.seed = seed;
  d.rows.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    d.rows[i].test = static_cast<int>(i + 1);
    d.rows[i].source = "lhs";
  }
  for (std::size_t j = 0; j < factors.size(); ++j) {
    std::vector<std::size_t> stratum(n);
    for (std::size_t i = 0; i < n; ++i) stratum[i] = i;
    for (std::size_t i = n; i-- > 1;) std::swap(stratum[i], stratum[uniform_below(rng, i + 1)]);  // Fisher-Yates
    const auto [lo, hi] = ranges[j];
    const double width = (hi - lo) / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double a = lo + static_cast<double>(stratum[i]) * width;
      const double b = stratum[i] + 1 == n ? hi : lo + static_cast<double>(stratum[i] + 1) * width;
      double v = a + uniform01(rng) * (b - a);
      if (v >= b) v = std::nextafter(b, a);  // keep it inside its stratum
      d.rows[i].values.emplace_back(v);
    }
  }
  d.notes.push_back(fmt::format("lhs: {} samples, seed {} (std::mt19937_64): each factor's range cut in {} "
                                "equal strata, one sample in each",
                                samples, seed, samples));
  check_rows(d);
  return d;
}

namespace {

/// The user's runs from their table; every problem at once, in line order (rows whose cell count
/// differs from the header's, which the table left out, among them).
Design design_from_table(const Table& t, const std::vector<Factor>& factors, bool factors_given) {
  if (factors_given) validate_factor_list(factors);
  const std::string& source = t.source();
  std::vector<std::pair<std::size_t, std::string>> p;  // (line, problem)
  const std::vector<std::string>& header = t.columns();
  const std::size_t header_line = t.header_line();
  const std::string at_header = fmt::format("{}:{}", source, header_line);

  // Columns: factors by name, else factor keys; `test` optional (the table refuses a column
  // named twice).
  std::optional<std::string> test_col;
  std::vector<Factor> used;
  std::vector<std::string> columns;  // the column of each used factor
  bool unknown_column = false;       // the allowed keys are listed once, after the columns
  for (const std::string& h : header) {
    if (h == "test") {
      test_col = h;
      continue;
    }
    const auto it = std::find_if(factors.begin(), factors.end(), [&](const Factor& f) { return f.name == h; });
    if (it != factors.end()) {
      used.push_back(*it);
      used.back().levels.clear();
    } else if (resolve_factor_key(h)) {
      used.push_back(make_factor(h, h));
    } else {
      std::string names;
      for (const Factor& f : factors) names += (names.empty() ? "" : ", ") + f.name;
      p.emplace_back(header_line, at_header + ": column '" + h + "': neither a factor name (" + names +
                                      ") nor a factor key");
      unknown_column = true;
      continue;
    }
    columns.push_back(h);
  }
  if (unknown_column) p.emplace_back(header_line, at_header + ": allowed factor keys: " + allowed_factor_keys());
  if (factors_given) {
    for (const Factor& f : factors) {
      if (!t.has_column(f.name)) p.emplace_back(header_line, at_header + ": factor '" + f.name + "' has no column");
    }
  }
  if (used.empty() && p.empty()) p.emplace_back(header_line, at_header + ": no factor columns");
  const auto throw_problems = [&] {
    for (const auto& r : t.ragged_rows()) p.emplace_back(r.line, r.message);
    std::stable_sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::string> messages;
    for (auto& [line, m] : p) messages.push_back(std::move(m));
    throw DesignError(messages);
  };
  if (!p.empty()) throw_problems();

  // Each column's place in the table and its factor's target, found once for all rows.
  const std::size_t test_index = test_col ? t.column_index(*test_col) : 0;
  std::vector<std::size_t> column_index;
  for (const std::string& c : columns) column_index.push_back(t.column_index(c));
  const auto targets = factor_targets(used);
  Design d;
  d.rows.reserve(t.rows());
  d.name = source;
  std::set<int> seen_tests;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const std::size_t line = t.line_of(i);
    const auto at = [&] { return fmt::format("{}:{}", source, line); };  // for a message only
    DesignRow r;
    r.test = static_cast<int>(i + 1);
    if (test_col) {
      const std::string& test = t.cell(i, test_index);
      const auto n = parse_number(test);
      if (!n || *n < 1 || *n > 1e9 || std::floor(*n) != *n) {
        p.emplace_back(line, at() + ": column 'test': must be a positive integer (got '" + test + "')");
        continue;
      }
      r.test = static_cast<int>(*n);
    }
    if (!seen_tests.insert(r.test).second) {
      p.emplace_back(line, fmt::format("{}: column 'test': test {} appears twice", at(), r.test));
    }
    r.values.reserve(used.size());
    for (std::size_t j = 0; j < used.size(); ++j) {
      const std::string& cell = t.cell(i, column_index[j]);
      Level v;
      if (used[j].text_levels()) {
        v = cell;
      } else if (auto x = parse_number(cell)) {
        v = *x;
      } else {
        p.emplace_back(line, at() + ": column '" + used[j].name + "' (" + used[j].key + "): must be a number (got '" +
                                 cell + "')");
        continue;
      }
      if (const std::string m = targets[j] ? check_target_level(*targets[j], v) : ""; !m.empty()) {
        p.emplace_back(line, at() + ": column '" + used[j].name + "' (" + used[j].key + "): " + m);
        continue;
      }
      r.values.push_back(v);
      if (std::find(used[j].levels.begin(), used[j].levels.end(), v) == used[j].levels.end()) {
        used[j].levels.push_back(v);
      }
    }
    r.source = "user design";
    d.rows.push_back(std::move(r));
  }
  if (d.rows.size() > kMaxRuns) p.emplace_back(header_line, fmt::format("{}: more than {} runs", source, kMaxRuns));
  if (!p.empty() || !t.ragged_rows().empty()) throw_problems();
  d.factors = used;
  validate_factor_list(d.factors);
  d.notes.push_back(fmt::format("user design {}: {} runs", source, d.rows.size()));
  return d;
}

}  // namespace

Design csv_design(std::string_view text, const std::string& source, const std::vector<Factor>& factors,
                  bool factors_given) {
  return design_from_table(parse_table(text, source, field_data::RaggedRows::collect), factors, factors_given);
}

Design load_csv_design(const std::filesystem::path& file, const std::vector<Factor>& factors,
                       bool factors_given) {
  // Read as a whole first, so that an unreadable file says "cannot open design file".
  return csv_design(read_input_file(file, "design file"), file.string(), factors, factors_given);
}

Design make_design(const DesignSpec& spec, const std::vector<Factor>& factors, bool factors_given) {
  const std::string& n = spec.design;
  if (n == "paper") return paper_design(factors);
  if (n == "box-behnken") return box_behnken_design(factors, spec.centre_points);
  if (n == "full-factorial") return full_factorial_design(factors);
  if (n == "lhs") return latin_hypercube_design(factors, spec.samples, spec.seed);
  std::string lower = n;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.ends_with(".csv") || n.find('/') != std::string::npos) {
    return load_csv_design(n, factors, factors_given);
  }
  throw DesignError({"design: unknown design '" + n +
                     "'; allowed: paper, box-behnken, full-factorial, lhs or a FILE.csv of runs"});
}

}  // namespace ntsu::studies
