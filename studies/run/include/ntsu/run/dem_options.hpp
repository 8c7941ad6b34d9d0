#pragma once
/// The full DEM mode's options (dem_run.hpp runs it), apart so that the resolver can carry them.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace ntsu::studies {

struct DemModeOptions {
  std::optional<std::filesystem::path> bed_file;
  std::optional<std::string> set;          ///< the bed must be of this set
  double coupling_interval_s = 1e-3;
  double dem_step_s = 5e-5;
  std::optional<double> patch_length_m;    ///< 0: the whole bed
  std::optional<double> patch_width_m;     ///< the moving core's width (default: the bed's)
  std::optional<double> patch_depth_m;     ///< the moving core's depth below the surface
  int threads = 0;                         ///< 0: every core
  double vtk_every_s = 0.0;                ///< simulated time between snapshots (0: none)
  bool resume = false;
  double checkpoint_every_s = 120.0;       ///< wall time between checkpoints
  bool progress = true;
  bool handle_signals = true;
  std::optional<long> stop_after_intervals;  ///< acts as an interruption (tests)
  /// A sweep's own stop request (its signal handler), checked at every exchange.
  std::function<bool()> stop_requested;
};

/// The DEM-mode options a user gave, for refusing them in surrogate runs ("--bed", ...).
[[nodiscard]] const std::vector<std::string>& dem_mode_option_names();

}  // namespace ntsu::studies
