#pragma once
/// A run in the full DEM mode (`ntsu simulate --soil-model dem`, MODEL.md section 8): the run
/// pipeline of run.hpp on a DemSoil built from a bed file, with a progress bar, VTK snapshots,
/// checkpoints (periodic, and on Ctrl-C / SIGTERM) and --resume, which continues bit-identically.
///
/// Files in DIR: the surrogate run's timeseries.csv, events.csv and summary.json (same keys, same
/// metrics function), summary.json adding a "dem" object (particle counts, particle-steps per
/// second, coupling interval, DEM step, patch, the bed file's checksum); vtk/ with --vtk-every;
/// checkpoint.bin and checkpoint.json while the run is unfinished.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/run/dem_options.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/run/resolve.hpp"
#include "ntsu/run/run.hpp"

namespace ntsu::studies {

struct DemRunReport {
  RunResult result;
  Json dem;               ///< the summary's "dem" object
  Json inputs;            ///< the run's provenance (the base run's, with the bed's)
  bool interrupted = false;
  double wall_time_s = 0.0;
  std::string text;       ///< what the command prints
};

/// Runs (or resumes) one DEM-mode run of `in` (resolved with soil_model "dem"); writes DIR's
/// files when write_files. Throws InputError on bad input before any work or write.
/// Particle-steps per second of the bare engine on the particles a run of `in` starts with (the
/// run's engine, its bodies lifted clear of the bed, every particle free), over `steps` steps.
[[nodiscard]] double bare_engine_particle_steps_per_s(const RunBase& in, const DemModeOptions& o,
                                                      std::uint64_t steps);

/// The checks run_dem makes before any work, for each of `runs` on the one bed of `o` (read
/// once): a sweep's runs checked before the first starts. Throws InputError.
void check_dem_runs(const std::vector<RunBase>& runs, const DemModeOptions& o);

[[nodiscard]] DemRunReport run_dem(const RunBase& in, const DemModeOptions& o, const std::filesystem::path& out_dir,
                                   bool write_files);

}  // namespace ntsu::studies
