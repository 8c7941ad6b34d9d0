#pragma once
/// The target cone-index profile of `ntsu calibrate`: a CSV (read with field_data::Table) with the
/// columns depth_mm and ci_MPa (others are ignored; '#' lines are comments); depth_mm in
/// [0, 1000] and increasing, ci_MPa in (0, 20]. Every error is an InputError naming the file and
/// the line ("target.csv:3: ci_MPa must be in (0, 20] (got -1)").

#include <filesystem>
#include <string>
#include <string_view>

#include "ntsu/soil_surrogate/dem/bond_calibration.hpp"

namespace ntsu::field_data {

[[nodiscard]] soil_surrogate::dem::CalibrationTarget load_cone_target(const std::filesystem::path& file);
[[nodiscard]] soil_surrogate::dem::CalibrationTarget parse_cone_target(std::string_view text,
                                                                       const std::string& source);

}  // namespace ntsu::field_data
