#pragma once
/// The subcommands as library calls; the CLI (studies/cli/main.cpp) only parses into these.

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "ntsu/run/run.hpp"

namespace ntsu::studies {

using Json = nlohmann::ordered_json;

struct SimulateOptions {
  std::optional<std::filesystem::path> unit_card;  ///< default: the built-in reference unit
  std::optional<std::filesystem::path> soil_card;  ///< exclusive with cone_index_MPa
  std::optional<double> cone_index_MPa;            ///< built-in card of the nearest level, scaled
  std::optional<double> velocity_kmh;              ///< overrides settings.velocity_m_per_s
  RunSettings settings{};
  std::filesystem::path out_dir = "ntsu-out";
  bool write_files = true;
};

/// The cards of a run and its provenance record.
struct ResolvedInputs {
  model::UnitParams unit;
  soil_surrogate::SoilCard soil;
  Json json;
};

/// The run settings with the options given in the field's units applied.
[[nodiscard]] RunSettings effective_settings(const SimulateOptions& o);
/// Loads the cards named by the options (or the built-in ones) and records them.
[[nodiscard]] ResolvedInputs load_inputs(const SimulateOptions& o);

struct SimulateReport {
  RunResult result;
  std::string summary_text;  ///< short human summary
  double wall_time_s = 0.0;
};

/// Loads the cards, validates everything, checks the output directory, runs, writes the outputs.
/// Throws field_data::CardError, std::invalid_argument, solvers::SolverError, OutputError.
[[nodiscard]] SimulateReport run_simulate(const SimulateOptions& options);


}  // namespace ntsu::studies
