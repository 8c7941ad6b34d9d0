// ntsu doe: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/fit/fit.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_doe(CLI::App& app) {
  static studies::DoeOptions doe;
  static bool doe_no_rsm = false;
  auto* doe_cmd = app.add_subcommand(
      "doe", "Runs a design of experiments in parallel (default: the study's 19-run test) and writes "
             "DIR/results.csv, DIR/results.json, DIR/runs/ (one file per run: a rerun resumes) and the "
             "response surfaces DIR/rsm.txt, DIR/rsm.json. Under `mpirun -n N` the runs are spread over the "
             "N ranks (rank 0 writes every file)");
  add_run_options(*doe_cmd, doe.base);
  add_dem_mode_options(*doe_cmd, doe.base.dem, false);
  doe.base.dem_mode_allowed = true;
  doe_cmd->add_option("--design", doe.design, "paper, box-behnken, full-factorial, lhs, or a CSV of runs")
      ->type_name("NAME|FILE.csv")
      ->capture_default_str();
  doe_cmd->add_option("--factors", doe.factors_file, "Factors (TOML); default: the study's Table 5 levels")
      ->type_name("FILE.toml");
  doe_cmd->add_option("--samples", doe.samples, "lhs: number of runs")->capture_default_str();
  doe_cmd->add_option("--centre-points", doe.centre_points, "box-behnken: centre runs")->capture_default_str();
  doe_cmd->add_option("--jobs", doe.jobs, "Threads (0: all cores); results do not depend on it")
      ->capture_default_str();
  doe_cmd->add_flag("--seed-per-run", doe.seed_per_run, "Run seed = --seed + test - 1 (default: one seed for all)");
  doe_cmd->add_option("--replicates", doe.replicates,
                      "Run each design row on R seeds (surrogate only): results.csv gives each metric's mean over "
                      "them, a replicates column and <metric>_sd, _ci95_low, _ci95_high; the response surfaces use "
                      "them as pure error")
      ->type_name("R")
      ->capture_default_str();
  doe_cmd->add_flag("--no-rsm", doe_no_rsm, "Skip the response surfaces of the results");
  doe_cmd->add_option("--out", doe.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {doe_cmd, [=]() -> int {
    record_given(*doe_cmd, doe.base);
    const studies::DoeReport rep = studies::run_doe(doe);
    if (rep.rank != 0) return 0;  // an mpirun worker: rank 0 reports and writes
    std::cout << rep.summary_text;
    if (!doe_no_rsm && !rep.interrupted) {
      std::cout << studies::doe_response_surfaces(rep, doe.out_dir);
    }
    if (rep.interrupted) return static_cast<int>(ExitCode::interrupted);
    return 0;
  }};
}

}  // namespace ntsu::cli
