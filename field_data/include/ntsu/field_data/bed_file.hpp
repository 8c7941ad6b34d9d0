#pragma once
/// Bed files (`ntsu bed`, MODEL.md section 8): a settled, bonded particle bed that every
/// co-simulation run on that soil reuses.
///
/// Layout: one line of JSON (the header), '\n', then the binary payload.
///   header   {"format": "ntsu-bed", "version": 1, "set", "params" (every parameter by section, SI
///            units: soil_surrogate/dem/bed.hpp param_values), "setup" (length_m, width_m,
///            height_m, seed, settle_min_s, settle_max_s, settle_energy_fraction), "bin_m",
///            "particles", "bonds", "surface_m", "settle_time_s", "settled_to_rest",
///            "ntsu_version", "provenance" (what made it: command, inputs, seed), "payload"
///            (its layout), "payload_bytes", "payload_sha256", "header_sha256"}
///            header_sha256 is the SHA-256 of the header without that key, written as compact JSON
///            with sorted keys (nlohmann::json's dump()): a damaged header is refused as well.
///   payload  little-endian, no padding: per particle (sorted by x) x_m, y_m, z_m, radius_m as
///            IEEE-754 float64; then per bond i, j as uint32 (i < j, sorted).
/// Doubles are written and read bit for bit (the header's numbers are shortest round-trip decimals),
/// so a bed read back is exactly the bed written.

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "ntsu/soil_surrogate/dem/bed.hpp"

namespace ntsu::field_data {

inline constexpr int kBedFileVersion = 1;

/// The parameters as the header records them: {"particles": {"radius_m": ...}, "soil": {...}, ...}.
[[nodiscard]] nlohmann::json dem_params_json(const soil_surrogate::dem::DemParams& p);
/// Reads them back; InputError naming `source` for a missing, unknown or non-numeric key.
[[nodiscard]] soil_surrogate::dem::DemParams dem_params_from_json(const nlohmann::json& j, const std::string& source);

/// Writes the bed atomically (field_data's one atomic writer): a one-line JSON header (format "ntsu-bed", version, set,
/// params (as JSON), setup, particle and bond counts, surface, ntsu version, "payload_sha256"), then the binary payload.
void write_bed_file(const std::filesystem::path& file, const soil_surrogate::dem::Bed& bed, const nlohmann::json& provenance);

struct BedFile {
  soil_surrogate::dem::Bed bed;
  std::string sha256;     ///< of the payload (the bed's checksum, reported by runs)
  nlohmann::json header;
};

/// InputError naming the file: missing, not a bed file, other version, damaged (checksum), truncated.
[[nodiscard]] BedFile read_bed_file(const std::filesystem::path& file);

/// InputError naming the file and every differing parameter key when the bed's parameters are not `expected`
/// (a run asking for set `expected_set` on a bed of another set).
void check_bed_params(const BedFile& bed, const soil_surrogate::dem::DemParams& expected, const std::string& expected_set,
                      const std::filesystem::path& file);

}  // namespace ntsu::field_data
