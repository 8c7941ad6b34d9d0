#pragma once
/// The subcommands as library calls; the CLI (studies/cli/main.cpp) only parses into these.

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "ntsu/run/resolve.hpp"

namespace ntsu::studies {

using Json = nlohmann::ordered_json;

struct SimulateReport {
  RunResult result;
  std::string summary_text;  ///< short human summary
  double wall_time_s = 0.0;
  bool interrupted = false;  ///< a DEM-mode run stopped by a signal (its checkpoint saved)
};

/// Loads the cards, validates everything, checks the output directory, runs, writes the outputs.
/// Throws field_data::CardError, std::invalid_argument, solvers::SolverError, OutputError.
[[nodiscard]] SimulateReport run_simulate(const SimulateOptions& options);


}  // namespace ntsu::studies
