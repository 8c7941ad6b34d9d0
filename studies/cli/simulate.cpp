// ntsu simulate: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/run/commands.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_simulate(CLI::App& app) {
  static studies::SimulateOptions sim;
  auto* simulate = app.add_subcommand(
      "simulate",
      "One run from a unit card and a soil card: writes DIR/timeseries.csv, DIR/events.csv and "
      "DIR/summary.json. Without options: the study's centre point (1.94 m/s, 6 N/mm, 0.18 MPa, "
      "2.5 s, settle 1.0 s)");
  add_run_options(*simulate, sim);
  add_dem_mode_options(*simulate, sim.dem, true);
  sim.dem_mode_allowed = true;
  simulate->add_option("--replicates", sim.replicates,
                       "Also run the settings on the next R - 1 seeds: summary.json's \"replicates\" gives each "
                       "metric's mean, sd and 95% interval (the files are the first seed's run)")
      ->type_name("R")
      ->capture_default_str();
  simulate->add_option("--out", sim.out_dir, "Output directory (created if needed)")
      ->type_name("DIR")
      ->capture_default_str();
  return {simulate, [=]() -> int {
    record_given(*simulate, sim);
    const studies::SimulateReport rep = studies::run_simulate(sim);
    std::cout << rep.summary_text;
    return rep.interrupted ? static_cast<int>(ExitCode::interrupted) : 0;
  }};
}

}  // namespace ntsu::cli
