#include "ntsu/field_data/reference_data.hpp"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <toml++/toml.h>

#include <cmath>
#include <optional>
#include <utility>

#include "ntsu/field_data/files.hpp"

namespace ntsu::field_data {
namespace {

std::string read_bytes(const std::filesystem::path& file) {
  try {
    return read_text_file(file, "reference file");
  } catch (const InputError& e) {
    throw ReferenceDataError(e.what());
  }
}

/// The file's text after its checksum was verified, and for a CSV (columns in the manifest) its
/// table, whose header was verified too.
struct Verified {
  std::string text;
  std::optional<Table> table;
};

Verified verify(const ReferenceManifest& m, std::string_view name) {
  const ManifestEntry& e = m.entry(name);
  const std::filesystem::path file = m.dir / e.name;
  Verified v{read_bytes(file), std::nullopt};
  const std::string sum = sha256_hex(v.text);
  if (sum != e.sha256) {
    throw ReferenceDataError(file.string() + ": checksum mismatch: SHA-256 " + sum + ", manifest says " + e.sha256 +
                             " (the file was changed or corrupted; scripts/update-manifest.sh after an intended change)");
  }
  if (!e.columns.empty()) {
    try {
      v.table = Table::parse_csv(v.text, file.string());
    } catch (const TableError& err) {
      throw ReferenceDataError(err.what());
    }
    if (v.table->columns() != e.columns) {
      std::string expected;
      for (const auto& c : e.columns) expected += (expected.empty() ? "" : ", ") + c;
      throw ReferenceDataError(file.string() + ": columns '" + v.table->column_list() + "' differ from the manifest's (" +
                               expected + ")");
    }
  }
  return v;
}

/// A column of a verified table as numbers; a bad cell is a ReferenceDataError naming file, line
/// and column.
std::vector<double> numbers(const Table& t, std::string_view column) {
  try {
    return t.numeric(column);
  } catch (const TableError& e) {
    throw ReferenceDataError(e.what());
  }
}

/// A column of whole numbers (levels, test numbers) as ints; a cell that is not a whole number in
/// [-1e9, 1e9] is a ReferenceDataError naming file, line and column (cast, it overflowed the int).
std::vector<int> whole_numbers(const Table& t, std::string_view column) {
  const std::vector<double> v = numbers(t, column);
  std::vector<int> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!(std::floor(v[i]) == v[i] && std::abs(v[i]) <= 1e9)) {
      throw ReferenceDataError(fmt::format("{}:{}: column '{}': must be a whole number (got {})", t.source(),
                                           t.line_of(i), column, v[i]));
    }
    out.push_back(static_cast<int>(v[i]));
  }
  return out;
}

}  // namespace

const ManifestEntry& ReferenceManifest::entry(std::string_view name) const {
  for (const auto& f : files) {
    if (f.name == name) return f;
  }
  throw ReferenceDataError((dir / "manifest.toml").string() + ": no entry for '" + std::string(name) + "'");
}

std::filesystem::path default_reference_dir() { return std::filesystem::path(NTSU_SOURCE_DIR) / "field_data" / "reference"; }

ReferenceManifest load_reference_manifest(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "manifest.toml";
  const std::string text = read_bytes(file);
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& e) {
    throw ReferenceDataError(file.string() + ":" + std::to_string(e.source().begin.line) + ": not valid TOML: " +
                             std::string(e.description()));
  }
  ReferenceManifest m;
  m.dir = dir;
  m.citation = root["study"]["citation"].value_or(std::string());
  const toml::array* files = root["file"].as_array();
  if (!files) throw ReferenceDataError(file.string() + ": no [[file]] entries");
  for (const auto& node : *files) {
    const toml::table* t = node.as_table();
    if (!t) continue;
    ManifestEntry e;
    e.name = (*t)["name"].value_or(std::string());
    e.source = (*t)["source"].value_or(std::string());
    e.description = (*t)["description"].value_or(std::string());
    e.sha256 = (*t)["sha256"].value_or(std::string());
    if (const toml::array* cols = (*t)["columns"].as_array()) {
      for (const auto& c : *cols) e.columns.push_back(c.value_or(std::string()));
    }
    if (const toml::array* means = (*t)["column_meanings"].as_array()) {
      for (const auto& c : *means) e.column_meanings.push_back(c.value_or(std::string()));
    }
    if (e.column_meanings.size() != e.columns.size()) {
      throw ReferenceDataError(file.string() + ":" + std::to_string(t->source().begin.line) + ": " + e.name + ": " +
                               std::to_string(e.columns.size()) + " columns but " +
                               std::to_string(e.column_meanings.size()) + " column_meanings");
    }
    if (e.name.empty() || e.sha256.size() != 64) {
      throw ReferenceDataError(file.string() + ":" + std::to_string(t->source().begin.line) +
                               ": a [[file]] needs a name and a 64-digit sha256");
    }
    m.files.push_back(std::move(e));
  }
  return m;
}

std::string sha256_hex(std::string_view bytes) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), md, &len, EVP_sha256(), nullptr) != 1) {
    throw ReferenceDataError("SHA-256 failed (OpenSSL EVP_Digest)");
  }
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < len; ++i) {
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

std::string read_verified(const ReferenceManifest& m, std::string_view name) { return verify(m, name).text; }

Table read_verified_table(const ReferenceManifest& m, std::string_view name) {
  Verified v = verify(m, name);
  if (!v.table) {
    throw ReferenceDataError((m.dir / m.entry(name).name).string() + ": not a table (the manifest lists no columns for it)");
  }
  return std::move(*v.table);
}

std::vector<std::string> verify_all(const ReferenceManifest& m) {
  std::vector<std::string> problems;
  for (const auto& f : m.files) {
    try {
      (void)read_verified(m, f.name);
    } catch (const ReferenceDataError& e) {
      problems.emplace_back(e.what());
    }
  }
  return problems;
}

std::vector<DoeLevel> load_doe_levels(const ReferenceManifest& m) {
  const Table t = read_verified_table(m, "doe_levels.csv");
  const auto level = whole_numbers(t, "level");
  const auto v = numbers(t, "working_velocity_m_per_s");
  const auto ssc = numbers(t, "spring_stiffness_N_per_mm"), ci = numbers(t, "cone_index_MPa");
  std::vector<DoeLevel> out;
  for (std::size_t i = 0; i < t.rows(); ++i) out.push_back({level[i], v[i], ssc[i], ci[i]});
  return out;
}

std::vector<PublishedRun> load_published_runs(const ReferenceManifest& m) {
  const Table t = read_verified_table(m, "doe_results_calibration.csv");
  const auto test = whole_numbers(t, "test");
  const auto v = numbers(t, "working_velocity_m_per_s");
  const auto ssc = numbers(t, "spring_stiffness_N_per_mm"), ci = numbers(t, "cone_index_MPa");
  const auto si = numbers(t, "seeding_intensity_mm"), f = numbers(t, "vertical_force_N");
  const auto a = numbers(t, "max_amplitude_mm");
  std::vector<PublishedRun> out;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    out.push_back({test[i], v[i], ssc[i], ci[i], si[i], f[i], a[i]});
  }
  return out;
}

FieldTest load_field_test(const ReferenceManifest& m) {
  const ManifestEntry& e = m.entry("field_test.toml");
  const std::string text = read_verified(m, e.name);
  toml::table t;
  try {
    t = toml::parse(text, e.name);
  } catch (const toml::parse_error& err) {
    throw ReferenceDataError(e.name + ":" + std::to_string(err.source().begin.line) + ": not valid TOML: " +
                             std::string(err.description()));
  }
  FieldTest f;
  f.sample_rate_Hz = t["record"]["sample_rate_Hz"].value_or(0.0);
  // a whole number: toml++ converts a float to int unchecked (3.3e87 was undefined behaviour)
  if (const toml::node* ch = t["record"]["channels"].node()) {
    const auto* n = ch->as_integer();
    if (!n || n->get() < 1 || n->get() > 1000) {
      throw ReferenceDataError(e.name + ": record.channels: must be a whole number in [1, 1000]");
    }
    f.channels = static_cast<int>(n->get());
  }
  f.lowpass_Hz = t["record"]["lowpass_Hz"].value_or(0.0);
  f.band_low_Hz = t["record"]["frequency_band_Hz"][0].value_or(0.0);
  f.band_high_Hz = t["record"]["frequency_band_Hz"][1].value_or(0.0);
  if (const toml::array* speeds = t["speed"].as_array()) {
    std::size_t i = 0;
    for (const auto& s : *speeds) {
      ++i;
      // an entry that is not a table, or lacks a key, is refused (it was dereferenced as null)
      const auto number = [&](const char* key) {
        const toml::node* n = s.is_table() ? s.as_table()->get(key) : nullptr;
        if (!n || !n->value<double>()) {
          throw ReferenceDataError(e.name + ": [[speed]] " + std::to_string(i) + ": " + key +
                                   ": missing or not a number");
        }
        return *n->value<double>();
      };
      f.speeds.push_back({number("velocity_kmh"), number("velocity_m_per_s"), number("amplitude_error_mm")});
    }
  }
  if (!(f.sample_rate_Hz > 0.0) || f.speeds.empty()) {
    throw ReferenceDataError(e.name + ": record.sample_rate_Hz and [[speed]] entries are required");
  }
  return f;
}

}  // namespace ntsu::field_data
