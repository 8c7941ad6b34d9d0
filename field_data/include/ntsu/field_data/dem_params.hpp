#pragma once
/// Mini-DEM parameter files (TOML, field_data/dem/study_calibrated.toml is the template): strict
/// reading like the cards, every problem reported at once as "file:line: key: rule (got x)".

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/soil_surrogate/dem/cone_test.hpp"

namespace ntsu::field_data {

struct DemParamsFile {
  soil_surrogate::dem::DemParams params;
  /// The optional [test] section.
  std::optional<std::uint64_t> particles;
  std::optional<soil_surrogate::dem::Box> bin;
};

/// Throws CardError (cards.hpp) naming the file, line and key of every problem. The particle
/// count of a [test] section is checked against its bin (or the study's bin).
[[nodiscard]] DemParamsFile load_dem_params(const std::filesystem::path& file);
[[nodiscard]] DemParamsFile parse_dem_params(std::string_view text, const std::string& source);

/// The parameters as a file in the template's format (parse_dem_params reads it back exactly).
[[nodiscard]] std::string format_dem_params(const soil_surrogate::dem::DemParams& p, const std::string& header_comment);

/// The study's three sets by name ("calibrated", "scaled_1", "scaled_2"), from the project's copy
/// of Tables 2 and 3 (field_data/reference/dem_soil_params.csv, dem_scaled_params.csv).
/// These are the tables' values, at bond scale 1.
[[nodiscard]] soil_surrogate::dem::DemParams study_dem_params(const std::string& set);

/// ntsu's bond scale for one of the study's sets (issue 11, item 0): the multiple of the set's
/// Table 2 or 3 bond parameters at which its cone test reads its cone-index level, found by
/// `ntsu calibrate --target` (scripts/calibrate-set-scales.sh) and kept, with where it came from,
/// in field_data/dem/bond_scales.toml (embedded in the library at build time).
struct SetBondScale {
  std::string set;
  double scale = 1.0;
  double target_MPa = 0.0;  ///< the set's cone-index level (the study's DOE level)
  double level = 0.0;       ///< the calibration's level L against the target at this scale
  std::string target;       ///< the target profile it was calibrated on
  std::string report;       ///< the calibration report (calibration.json, profiles.csv)
};
[[nodiscard]] SetBondScale set_bond_scale(const std::string& set);
/// The scales file read from text (the strict card rules; CardError naming the line of every problem).
[[nodiscard]] std::vector<SetBondScale> parse_set_bond_scales(std::string_view text, const std::string& source);

/// A set as every command with `--set` uses it (cone, calibrate, bed, the DEM mode):
/// study_dem_params(set) bonded at its calibrated scale, set_bond_scale(set).scale.
[[nodiscard]] soil_surrogate::dem::DemParams soil_set_params(const std::string& set);

}  // namespace ntsu::field_data
