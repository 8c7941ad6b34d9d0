#pragma once
/// The mini-DEM commands: `ntsu cone` (one virtual cone-penetrometer test, resumable), `ntsu
/// calibrate` (the bond scale that reproduces a target cone-index profile, and a soil card for the
/// surrogate) and `ntsu bench --dem` (engine throughput in particle-steps per second).
///
/// Files of ntsu cone in DIR:
///   cone_index.csv   depth_mm, ci_MPa (raw: force averaged over 0.15 mm of travel / base area),
///                    ci_smoothed_MPa (mean over +-2.5 mm), tip_force_N, shaft_force_N
///   summary.json     ci_0mm_MPa ... ci_100mm_MPa, mean, bed, particles, bonds, timing, inputs
///   vtk/             particles_<step>.vtk, penetrometer_<step>.vtk (with --vtk-every)
///   checkpoint.bin   while unfinished (periodically, and on Ctrl-C / SIGTERM); --resume continues
///   checkpoint.json  beside it: the inputs and the SHA-256 of checkpoint.bin; --resume refuses other
///                    inputs and a damaged checkpoint (exit 2, the file named)

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ntsu/soil_surrogate/dem/bond_calibration.hpp"

namespace ntsu::studies {

/// Where the DEM parameters and the bed come from (shared by cone and calibrate).
struct DemInputOptions {
  std::string set = "calibrated";  ///< the study's set: calibrated | scaled_1 | scaled_2
  std::optional<std::filesystem::path> params_file;  ///< instead of --set
  std::optional<double> bond_scale;                   ///< overrides [bond] scale
  std::optional<std::uint64_t> particles;
  std::optional<double> bed_height_mm;
  std::optional<std::vector<double>> bin_mm;  ///< length, width, height
  std::optional<double> max_depth_mm;
  int threads = 0;  ///< 0: every core
};

/// The DEM's thread count: 0 means every core; InputError below 0.
[[nodiscard]] int resolve_dem_threads(int threads);

struct ConeOptions {
  DemInputOptions dem;
  std::uint64_t seed = 1;
  std::uint64_t vtk_every = 0;  ///< steps between VTK snapshots (0: none)
  std::filesystem::path out_dir = "ntsu-cone";
  bool resume = false;
  double checkpoint_every_s = 60.0;  ///< wall time between checkpoints
  bool progress = true;              ///< progress bar on a terminal
  bool handle_signals = true;
  std::optional<std::uint64_t> stop_after_steps;  ///< acts as an interruption (tests)
};

struct ConeReport {
  std::string summary_text;
  bool interrupted = false;
  soil_surrogate::dem::ConeIndexCurve curve;
};

/// Throws std::invalid_argument / field_data::CardError on bad input, OutputError on an unwritable
/// directory.
[[nodiscard]] ConeReport run_cone(const ConeOptions& o);

struct CalibrateOptions {
  DemInputOptions dem;
  std::filesystem::path target;       ///< CSV with depth_mm and ci_MPa columns (field_data/cone_target.hpp)
  std::uint64_t seeds = 3;            ///< packings 1..N
  std::uint64_t first_seed = 1;
  std::optional<std::filesystem::path> out_card;  ///< the soil card to write
  std::optional<std::filesystem::path> base_card;  ///< force-law coefficients (default: built in)
  std::string card_name;              ///< default: the output file's stem
  std::optional<std::filesystem::path> report_dir;  ///< calibration.json and profiles.csv
  soil_surrogate::dem::CalibrationSettings search{};
  /// Evaluate dem.bond_scale only (no search): how far that scale lands from the target.
  bool fixed_scale = false;
  /// Scale the card's profile so that its mean over the test depth equals the target's (the DEM
  /// gives the shape; the factor is recorded in the card).
  bool normalize_profile = false;
  bool progress = true;
  bool handle_signals = true;
  double checkpoint_every_s = 60.0;  ///< wall time between checkpoints of the cone test under way
  std::optional<std::uint64_t> stop_after_steps;  ///< DEM steps, then acts as an interruption (tests)
};

struct CalibrateReport {
  std::string text;
  bool interrupted = false;
};

/// With report_dir, every finished cone test (one scale, one packing) is kept as a record in
/// report_dir/cone_tests/, and the test under way as a checkpoint there (every checkpoint_every_s,
/// and on Ctrl-C / SIGTERM): the same command run again reuses the records, continues the
/// checkpoint, and so makes the same search and the same files as an uninterrupted run. A record
/// is keyed by the DEM parameters (at its scale) and the test set-up (at its seed), not by the
/// target or the search, so another target's search reuses the scales it shares.
[[nodiscard]] CalibrateReport run_calibrate(const CalibrateOptions& o);

struct DemBenchOptions {
  std::uint64_t particles = 15500;
  std::uint64_t settle_steps = 4000;
  std::uint64_t penetration_steps = 4000;
  std::vector<int> threads{1, 2};
  std::optional<std::filesystem::path> json;
};

[[nodiscard]] std::string run_dem_bench(const DemBenchOptions& o);

}  // namespace ntsu::studies
