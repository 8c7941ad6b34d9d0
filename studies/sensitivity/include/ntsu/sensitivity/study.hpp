#pragma once
/// ntsu sensitivity: Sobol indices (or Morris screening) of every metric of the surrogate over the
/// factors' ranges.

#include <filesystem>
#include <optional>
#include <string>

#include "ntsu/run/resolve.hpp"
#include "ntsu/sensitivity/morris.hpp"
#include "ntsu/sensitivity/sobol.hpp"

namespace ntsu::studies {

struct SensitivityOptions {
  /// Factors (the doe's TOML: key, low/high or levels, whose outer values are the range); default
  /// the study's three over Table 5's ranges.
  std::optional<std::filesystem::path> factors_file;
  std::string method = "sobol";  ///< sobol or morris
  SobolOptions sobol{};          ///< with sobol
  MorrisOptions morris{};        ///< with morris
  SimulateOptions base{};  ///< every run's cards and settings
  std::filesystem::path out_dir = "ntsu-sensitivity";
};

/// Checks everything before a run, evaluates, writes DIR/sensitivity.csv (one row per response,
/// index and factor, with its confidence interval), DIR/sensitivity.json (with the convergence
/// table and the provenance) and DIR/sensitivity.txt; returns the text. With morris: the same files,
/// one CSV row per response and factor (mu, mu*, sigma, the interval of mu*), the text ranking the
/// factors by mu*. Bad input: InputError.
[[nodiscard]] std::string run_sensitivity(const SensitivityOptions& options);

}  // namespace ntsu::studies
