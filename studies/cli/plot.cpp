// ntsu plot: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/plot/plot.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_plot(CLI::App& app) {
  static studies::PlotOptions plot;
  auto* plot_cmd = app.add_subcommand(
      "plot", "Draws what a run, a sweep, a cone test or a field record left in DIR (gnuplot; PNG and "
              "SVG into DIR/plots)");
  plot_cmd->add_option("dir", plot.dir, "Output directory of ntsu simulate, doe, cone or field")->required();
  plot_cmd->add_option("--out", plot.out_dir, "Where the plots go (default DIR/plots)")->type_name("DIR");
  plot_cmd->add_option("--reference", plot.reference,
                       "Reference table for a sweep (default field_data/reference/doe_results_calibration.csv)")
      ->type_name("TABLE.csv");
  plot_cmd->add_option("--gnuplot", plot.gnuplot, "gnuplot program (default $NTSU_GNUPLOT or gnuplot on PATH)");
  return {plot_cmd, [=]() -> int {
    std::cout << studies::run_plot(plot).summary_text;
    return 0;
  }};
}

}  // namespace ntsu::cli
