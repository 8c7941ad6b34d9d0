#include "ntsu/field_data/bed_file.hpp"

#include <fmt/format.h>

#include <bit>
#include <cstdint>
#include <cstring>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/reference_data.hpp"

namespace ntsu::field_data {
namespace fs = std::filesystem;
namespace dem = soil_surrogate::dem;
using OrderedJson = nlohmann::ordered_json;

namespace {

constexpr const char* kFormat = "ntsu-bed";
constexpr std::size_t kParticleBytes = 4 * sizeof(double);
constexpr std::size_t kBondBytes = 2 * sizeof(std::uint32_t);

// ---- little-endian payload ---------------------------------------------------------------

template <class U>
void put_le(std::string& out, U v) {
  for (std::size_t k = 0; k < sizeof(U); ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}
template <class U>
U get_le(const char* p) {
  U v = 0;
  for (std::size_t k = 0; k < sizeof(U); ++k) v |= static_cast<U>(static_cast<unsigned char>(p[k])) << (8 * k);
  return v;
}
void put_double(std::string& out, double v) { put_le(out, std::bit_cast<std::uint64_t>(v)); }
double get_double(const char* p) { return std::bit_cast<double>(get_le<std::uint64_t>(p)); }

std::string payload_bytes(const dem::Bed& bed) {
  std::string out;
  out.reserve(bed.positions.size() * kParticleBytes + bed.bonds.size() * kBondBytes);
  for (std::size_t i = 0; i < bed.positions.size(); ++i) {
    put_double(out, bed.positions[i].x);
    put_double(out, bed.positions[i].y);
    put_double(out, bed.positions[i].z);
    put_double(out, bed.radii[i]);
  }
  for (const auto& b : bed.bonds) {
    put_le(out, b[0]);
    put_le(out, b[1]);
  }
  return out;
}

nlohmann::json setup_json(const dem::BedSetup& s) {
  return {{"length_m", s.length_m},         {"width_m", s.width_m},           {"height_m", s.height_m},
          {"seed", s.seed},                 {"settle_min_s", s.settle_min_s}, {"settle_max_s", s.settle_max_s},
          {"settle_energy_fraction", s.settle_energy_fraction}};
}

/// The checksum of a header: SHA-256 of its compact, key-sorted JSON without header_sha256.
std::string header_checksum(nlohmann::json header) {
  header.erase("header_sha256");
  return sha256_hex(header.dump());
}

}  // namespace

// ---- parameters as JSON ------------------------------------------------------------------

nlohmann::json dem_params_json(const dem::DemParams& p) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, value] : dem::param_values(p)) {
    const auto dot = key.find('.');
    j[key.substr(0, dot)][key.substr(dot + 1)] = value;
  }
  // the rolling law only when it is not the default: a bed of EPSD2 has the header it always had
  if (p.rolling_model != dem::RollingModel::epsd2) j["simulation"]["rolling_model"] = dem::rolling_model_name(p.rolling_model);
  return j;
}

dem::DemParams dem_params_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw InputError(source + ": params: not a JSON object");
  dem::DemParams p;
  std::size_t found = 0;
  for (const auto& [key, unused] : dem::param_values(p)) {
    const auto dot = key.find('.');
    const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
    if (!j.contains(section) || !j[section].is_object() || !j[section].contains(name))
      throw InputError(source + ": params." + key + ": missing");
    const auto& v = j[section][name];
    if (!v.is_number()) throw InputError(source + ": params." + key + ": not a number (got " + v.dump() + ")");
    dem::set_param_value(p, key, v.get<double>());
    ++found;
  }
  if (j.contains("simulation") && j["simulation"].is_object() && j["simulation"].contains("rolling_model")) {
    const auto& v = j["simulation"]["rolling_model"];
    const auto m = v.is_string() ? dem::parse_rolling_model(v.get<std::string>()) : std::nullopt;
    if (!m)
      throw InputError(source + ": params.simulation.rolling_model: " + dem::kRollingModelRule + " (got " + v.dump() + ")");
    p.rolling_model = *m;
    ++found;
  }
  std::size_t given = 0;
  for (const auto& [section, keys] : j.items()) given += keys.is_object() ? keys.size() : 1;
  if (given != found) {
    for (const auto& [section, keys] : j.items()) {
      if (!keys.is_object()) throw InputError(source + ": params." + section + ": unknown key");
      for (const auto& [name, v] : keys.items()) {
        dem::DemParams probe;
        if (!dem::set_param_value(probe, section + "." + name, 0.0))
          throw InputError(source + ": params." + section + "." + name + ": unknown key");
      }
    }
  }
  return p;
}

// ---- writing -----------------------------------------------------------------------------

void write_bed_file(const fs::path& file, const dem::Bed& bed, const nlohmann::json& provenance) {
  if (bed.radii.size() != bed.positions.size())
    throw std::invalid_argument("write_bed_file: positions and radii differ in number");
  std::string payload = payload_bytes(bed);
  const dem::Box bin = bed.setup.bin(bed.params);
  OrderedJson h;
  h["format"] = kFormat;
  h["version"] = kBedFileVersion;
  h["set"] = bed.set;
  h["particles"] = bed.positions.size();
  h["bonds"] = bed.bonds.size();
  h["surface_m"] = bed.surface_m;
  h["settle_time_s"] = bed.settle_time_s;
  h["settled_to_rest"] = bed.settled_to_rest;
  h["setup"] = OrderedJson::parse(setup_json(bed.setup).dump());
  h["bin_m"] = {bin.x_min_m, bin.x_max_m, bin.y_min_m, bin.y_max_m, bin.z_min_m, bin.z_max_m};
  h["params"] = OrderedJson::parse(dem_params_json(bed.params).dump());
  h["ntsu_version"] = NTSU_VERSION;
  h["provenance"] = OrderedJson::parse(provenance.dump());
  h["payload"] =
      "little-endian: per particle (sorted by x) x_m, y_m, z_m, radius_m as float64; then per bond i, j as uint32 "
      "(i < j, sorted)";
  h["payload_bytes"] = payload.size();
  h["payload_sha256"] = sha256_hex(payload);
  h["header_sha256"] = header_checksum(nlohmann::json::parse(h.dump()));
  std::string text = h.dump();  // one line: strings have their newlines escaped
  text += '\n';
  text += payload;
  write_file_atomically(file, text);
}

// ---- reading -----------------------------------------------------------------------------

BedFile read_bed_file(const fs::path& file) {
  const std::string name = file.string();
  const std::string text = read_text_file(file, "bed file");
  const auto eol = text.find('\n');
  if (text.empty() || text[0] != '{' || eol == std::string::npos)
    throw InputError(name + ": not an ntsu bed file (no JSON header line; make one with `ntsu bed`)");
  BedFile out;
  try {
    out.header = nlohmann::json::parse(text.substr(0, eol));
  } catch (const nlohmann::json::exception&) {
    throw InputError(name + ": not an ntsu bed file, or its header is damaged (not JSON)");
  }
  const nlohmann::json& h = out.header;
  if (!h.is_object() || !h.contains("format") || h["format"] != kFormat)
    throw InputError(name + ": not an ntsu bed file (its header names no format \"ntsu-bed\")");
  if (!h.contains("version") || h["version"] != kBedFileVersion)
    throw InputError(fmt::format("{}: bed file version {}; this ntsu ({}) reads version {}: prepare the bed again with `ntsu bed`",
                                 name, h.contains("version") ? h["version"].dump() : "(none)", NTSU_VERSION, kBedFileVersion));
  if (!h.contains("header_sha256") || !h["header_sha256"].is_string() ||
      h["header_sha256"].get<std::string>() != header_checksum(h))
    throw InputError(name + ": damaged: its header's SHA-256 differs from the one it records");

  dem::Bed& bed = out.bed;
  std::uint64_t n = 0, m = 0, bytes = 0;
  std::string payload_sha;
  try {
    bed.set = h.at("set").get<std::string>();
    bed.params = dem_params_from_json(h.at("params"), name);
    const auto& s = h.at("setup");
    bed.setup.length_m = s.at("length_m").get<double>();
    bed.setup.width_m = s.at("width_m").get<double>();
    bed.setup.height_m = s.at("height_m").get<double>();
    bed.setup.seed = s.at("seed").get<std::uint64_t>();
    bed.setup.settle_min_s = s.at("settle_min_s").get<double>();
    bed.setup.settle_max_s = s.at("settle_max_s").get<double>();
    bed.setup.settle_energy_fraction = s.at("settle_energy_fraction").get<double>();
    bed.surface_m = h.at("surface_m").get<double>();
    bed.settle_time_s = h.at("settle_time_s").get<double>();
    bed.settled_to_rest = h.at("settled_to_rest").get<bool>();
    n = h.at("particles").get<std::uint64_t>();
    m = h.at("bonds").get<std::uint64_t>();
    bytes = h.at("payload_bytes").get<std::uint64_t>();
    payload_sha = h.at("payload_sha256").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(name + ": damaged header: " + e.what());
  }
  if (n > dem::kMaxBedParticles || m > 64 * n || bytes != n * kParticleBytes + m * kBondBytes)
    throw InputError(fmt::format("{}: damaged header: {} particles and {} bonds do not make {} payload bytes", name, n, m, bytes));

  const std::string_view payload(text.data() + eol + 1, text.size() - eol - 1);
  if (payload.size() < bytes)
    throw InputError(fmt::format("{}: truncated: {} bytes of particles and bonds, the header announces {}", name,
                                 payload.size(), bytes));
  if (payload.size() > bytes)
    throw InputError(fmt::format("{}: damaged: {} bytes after the particles and bonds", name, payload.size() - bytes));
  out.sha256 = sha256_hex(payload);
  if (out.sha256 != payload_sha)
    throw InputError(fmt::format("{}: damaged: the SHA-256 of its particles and bonds ({}) differs from the header's ({})",
                                 name, out.sha256, payload_sha));

  bed.positions.resize(n);
  bed.radii.resize(n);
  const char* p = payload.data();
  for (std::uint64_t i = 0; i < n; ++i, p += kParticleBytes) {
    bed.positions[i] = {get_double(p), get_double(p + 8), get_double(p + 16)};
    bed.radii[i] = get_double(p + 24);
  }
  bed.bonds.resize(m);
  for (std::uint64_t k = 0; k < m; ++k, p += kBondBytes) {
    bed.bonds[k] = {get_le<std::uint32_t>(p), get_le<std::uint32_t>(p + 4)};
    if (!(bed.bonds[k][0] < bed.bonds[k][1] && bed.bonds[k][1] < n))
      throw InputError(fmt::format("{}: damaged: bond {} joins particles {} and {} of {}", name, k, bed.bonds[k][0],
                                   bed.bonds[k][1], n));
  }
  return out;
}

void check_bed_params(const BedFile& bed, const dem::DemParams& expected, const std::string& expected_set,
                      const fs::path& file) {
  const auto keys = dem::differing_param_keys(bed.bed.params, expected);
  if (keys.empty()) return;
  const auto have = dem::param_values(bed.bed.params), want = dem::param_values(expected);
  std::string list;
  if (bed.bed.params.rolling_model != expected.rolling_model)
    list += fmt::format("\n  simulation.rolling_model: the bed's {}, asked {}", dem::rolling_model_name(bed.bed.params.rolling_model),
                        dem::rolling_model_name(expected.rolling_model));
  for (const auto& k : keys)
    for (std::size_t i = 0; i < have.size(); ++i)
      if (have[i].first == k) list += fmt::format("\n  {}: the bed's {}, asked {}", k, have[i].second, want[i].second);
  throw InputError(fmt::format("{}: the bed was prepared for set {} with other parameters than set {} asks for:{}\n"
                               "prepare a bed for it with `ntsu bed` (the same seed and size give the same particles)",
                               file.string(), bed.bed.set, expected_set, list));
}

}  // namespace ntsu::field_data
