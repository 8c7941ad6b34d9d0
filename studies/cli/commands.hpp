#pragma once
/// The commands of the ntsu executable: one file each (cli/<command>.cpp) registers its options on
/// the app and returns what it runs. main() parses, finds the command given, and runs it through
/// run_guarded() (exit_codes.hpp), the one place errors become exit codes.

#include <CLI/CLI.hpp>

#include <functional>

#include "ntsu/errors.hpp"
#include "ntsu/run/resolve.hpp"

namespace ntsu::studies {
struct DemInputOptions;
}

namespace ntsu::cli {

struct Command {
  CLI::App* app;
  std::function<int()> run;  ///< the command's work; its return value is the exit code
};

Command add_simulate(CLI::App& app);
Command add_bench(CLI::App& app);
Command add_cone(CLI::App& app);
Command add_bed(CLI::App& app);
Command add_calibrate(CLI::App& app);
Command add_fit(CLI::App& app);
Command add_compare(CLI::App& app);
Command add_optimize(CLI::App& app);
Command add_doe(CLI::App& app);
Command add_field(CLI::App& app);
Command add_validate(CLI::App& app);
Command add_plot(CLI::App& app);
Command add_rsm(CLI::App& app);
Command add_sensitivity(CLI::App& app);

// ---- shared options (options.cpp) ----
/// The run options of simulate, bench, doe, fit and optimize.
void add_run_options(CLI::App& cmd, studies::SimulateOptions& o);
/// The run options the user gave on `cmd`, for the commands to refuse those they cannot honour.
void record_given(const CLI::App& cmd, studies::SimulateOptions& o);
/// The full DEM mode's options (single_run: also snapshots, resume, checkpoints, progress; bed:
/// also --bed and --set, which validate --against dem gives per cone-index level instead).
void add_dem_mode_options(CLI::App& cmd, studies::DemModeOptions& d, bool single_run, bool bed = true);
/// The DEM inputs of cone and calibrate.
void add_dem_inputs(CLI::App& cmd, studies::DemInputOptions& d);
/// Unsigned options: "-1" would wrap around; refused naming what was given.
CLI::Validator non_negative_integer();
/// Integer options with a range, checked before any conversion.
CLI::Validator integer_in(long long lo, long long hi);
/// Bool options: the words accepted, named in the error.
CLI::Validator boolean_word();

}  // namespace ntsu::cli
