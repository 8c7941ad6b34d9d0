#pragma once
/// `ntsu calibrate --forces` (issue 11, item 1): the surrogate's force laws taken from virtual tool
/// tests in a prepared particle bed (the design's "surrogate force field calibrated offline from
/// the embedded mini-DEM").
///
/// Each tool test moves one body of the unit (the double-disc opener, the gauge wheels or the press
/// wheel, as the DEM mode builds them from the unit card) through the bed at a prescribed depth and
/// speed, the other bodies held clear above the surface: it enters from just above the surface on a
/// 1:2 slope (at least 50 mm of travel), runs `settle_m` more, then `travel_m` over which the loads of
/// every coupling interval are averaged (mean and standard deviation). A loading pass takes the
/// opener down to the deepest depth and back up at the middle speed and records the force on the way
/// down and on the way up (the unloading branch). The steady points are fitted by
/// soil_surrogate::fit_law (the opener law and the wheel law), and written into the base card.
///
/// Every finished test is kept in REPORT/tests/*.json (atomic, with its inputs): the same command
/// after an interruption or a kill reuses them and runs only the rest.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ntsu::studies {

struct ForceCalibrationOptions {
  std::optional<std::filesystem::path> bed_file;   ///< required: `ntsu bed --out FILE`
  std::optional<std::string> set;                  ///< checked against the bed's parameters
  std::optional<std::filesystem::path> unit_card;  ///< default: the built-in reference unit
  std::optional<std::filesystem::path> base_card;  ///< default: the built-in card of the set's level
  std::vector<double> depths_mm{10, 25, 40, 55, 70};      ///< opener depths below the mean surface
  std::vector<double> speeds_m_per_s{1.39, 1.94, 2.5};   ///< the study's three speeds
  std::vector<double> sinkages_mm{5, 10, 20};             ///< wheel sinkages (at the middle speed)
  bool wheels = true;         ///< run the gauge- and press-wheel tests
  bool loading_pass = true;   ///< run the opener's loading and unloading pass
  double settle_m = 0.05;     ///< travel at depth before the loads count
  double travel_m = 0.2;      ///< travel over which the loads are averaged
  double coupling_interval_s = 1e-3;
  double dem_step_s = 5e-5;
  int threads = 0;
  std::optional<std::filesystem::path> out_card;   ///< the fitted soil card
  std::filesystem::path report_dir;                ///< required: tests/, forces.csv, force_fit.json
  bool progress = true;
  bool handle_signals = true;
};

struct ForceCalibrationReport {
  std::string text;
  bool interrupted = false;  ///< Ctrl-C or SIGTERM: the finished tests stay; rerun to continue
  /// Non-empty: the report was written but the fitted card was not (a coefficient out of the
  /// card's ranges, e.g. a negative rolling resistance): the command exits 3.
  std::string card_problem;
};

/// Checks every option before any work (InputError naming the option and its range; OutputError
/// for an unwritable report directory); runs the tests not already in REPORT/tests/; fits; writes
/// REPORT/forces.csv, REPORT/loading_pass.csv, REPORT/force_fit.json and the card.
[[nodiscard]] ForceCalibrationReport run_force_calibration(const ForceCalibrationOptions& o);

}  // namespace ntsu::studies
