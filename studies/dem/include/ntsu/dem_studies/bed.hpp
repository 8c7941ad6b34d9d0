#pragma once
/// `ntsu bed`: prepares the co-simulation's particle bed (MODEL.md section 8) and saves it to a bed
/// file (field_data/bed_file.hpp) that every run on that soil reuses.
///
/// The three study sets share one packing, as the study's three bins came from one DEM project: the
/// bed is settled unbonded with the calibrated set's contact parameters (with --params FILE: that
/// file's), then bonded with the set's bond parameters. The same seed and size give the same
/// particles for every set.
///
/// Files: --out FILE (written atomically when the bed is done); while unfinished, FILE.checkpoint.bin
/// and FILE.checkpoint.json beside it (periodically, and on Ctrl-C / SIGTERM); --resume continues them
/// bit-identically and refuses other inputs or a damaged checkpoint (exit 2, the file named).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "ntsu/soil_surrogate/dem/bed.hpp"

namespace ntsu::studies {

/// The parameters of a bed for a set (or a parameter file): what it is packed with and what it is
/// bonded with.
struct BedParams {
  std::string set;                         ///< "calibrated" | "scaled_1" | "scaled_2" | "file:<file name>"
  soil_surrogate::dem::DemParams packing;  ///< the contact parameters the packing settles with
  soil_surrogate::dem::DemParams params;   ///< the set's (contact and bond)
};
/// The study's set (default calibrated) or a parameter file; InputError when both are given, for an
/// unknown set, or a bad file (CardError, every problem with its line).
[[nodiscard]] BedParams resolve_bed_params(const std::optional<std::string>& set,
                                           const std::optional<std::filesystem::path>& params_file);

struct BedOptions {
  std::optional<std::string> set;                    ///< calibrated (default) | scaled_1 | scaled_2
  std::optional<std::filesystem::path> params_file;  ///< instead of set
  std::optional<double> length_m, width_m, height_m;  ///< default the study's 3 x 0.6 x 0.21 m
  std::uint64_t seed = 1;
  int threads = 0;  ///< 0: every core (results do not depend on it)
  std::optional<std::filesystem::path> out;  ///< the bed file (required)
  bool resume = false;
  double checkpoint_every_s = 60.0;  ///< wall time between checkpoints
  bool progress = true;              ///< progress bar on a terminal
  bool handle_signals = true;
  std::optional<std::uint64_t> stop_after_steps;  ///< acts as an interruption (tests)
};

struct BedReport {
  std::string text;
  bool interrupted = false;
};

/// Every option is checked before any work (InputError, OutputError for an unwritable directory).
[[nodiscard]] BedReport run_bed(const BedOptions& o);

/// `ntsu bed --check FILE`: reads and verifies a bed file (checksums, sizes) and, when a set or a
/// parameter file is given, that the bed was made with its parameters. Returns a summary and the header.
[[nodiscard]] std::string check_bed(const std::filesystem::path& file, const std::optional<std::string>& set,
                                    const std::optional<std::filesystem::path>& params_file);

}  // namespace ntsu::studies
