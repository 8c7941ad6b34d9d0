#pragma once
/// The reference study's tables as typed records, read through field_data/reference/manifest.toml:
/// every file is checked against its SHA-256 and its column names (units in the names) before it
/// is parsed, so a corrupted or edited copy is refused with a message naming the file.

#include "ntsu/errors.hpp"
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/field_data/table.hpp"

namespace ntsu::field_data {

class ReferenceDataError : public InputError {
 public:
  using InputError::InputError;
};

struct ManifestEntry {
  std::string name;         ///< file name in the reference directory
  std::string source;       ///< table of the study, e.g. "Table 5"
  std::string description;
  std::string sha256;       ///< lower-case hex
  std::vector<std::string> columns;  ///< CSV header, units in the names (empty for text files)
  std::vector<std::string> column_meanings;  ///< what each column holds, one per column
};

struct ReferenceManifest {
  std::filesystem::path dir;
  std::string citation;
  std::vector<ManifestEntry> files;
  [[nodiscard]] const ManifestEntry& entry(std::string_view name) const;
};

/// The repository's field_data/reference.
[[nodiscard]] std::filesystem::path default_reference_dir();
[[nodiscard]] ReferenceManifest load_reference_manifest(const std::filesystem::path& dir = default_reference_dir());

/// SHA-256 of bytes, lower-case hex (OpenSSL).
[[nodiscard]] std::string sha256_hex(std::string_view bytes);

/// The text of a manifest file after its checksum and (for CSV) its header were verified.
[[nodiscard]] std::string read_verified(const ReferenceManifest& manifest, std::string_view name);
/// The table of a manifest CSV after its checksum and its header were verified (the source in
/// messages is the file's path).
[[nodiscard]] Table read_verified_table(const ReferenceManifest& manifest, std::string_view name);
/// Every problem of every file of the manifest (checksums, headers); empty when all match.
[[nodiscard]] std::vector<std::string> verify_all(const ReferenceManifest& manifest);

struct DoeLevel {  ///< Table 5
  int level = 0;
  double velocity_m_per_s = 0.0, ssc_N_per_mm = 0.0, cone_index_MPa = 0.0;
};
struct PublishedRun {  ///< Table 6, the published runs
  int test = 0;
  double velocity_m_per_s = 0.0, ssc_N_per_mm = 0.0, cone_index_MPa = 0.0;
  double seeding_intensity_mm = 0.0, vertical_force_N = 0.0, max_amplitude_mm = 0.0;
};
struct FieldSpeed {
  double velocity_kmh = 0.0, velocity_m_per_s = 0.0, amplitude_error_mm = 0.0;
};
struct FieldTest {  ///< the field test's settings and validation figures
  double sample_rate_Hz = 0.0;
  int channels = 0;
  double lowpass_Hz = 0.0;
  double band_low_Hz = 0.0, band_high_Hz = 0.0;
  std::vector<FieldSpeed> speeds;
};

[[nodiscard]] std::vector<DoeLevel> load_doe_levels(const ReferenceManifest& manifest);
[[nodiscard]] std::vector<PublishedRun> load_published_runs(const ReferenceManifest& manifest);
[[nodiscard]] FieldTest load_field_test(const ReferenceManifest& manifest);

}  // namespace ntsu::field_data
