#pragma once
/// Mini-DEM parameter files (TOML, field_data/dem/study_calibrated.toml is the template): strict
/// reading like the cards, every problem reported at once as "file:line: key: rule (got x)".

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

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
[[nodiscard]] soil_surrogate::dem::DemParams study_dem_params(const std::string& set);

}  // namespace ntsu::field_data
