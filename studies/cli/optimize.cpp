// ntsu optimize: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/fit/fit.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_optimize(CLI::App& app) {
  static studies::OptimizeOptions opt;
  auto* opt_cmd = app.add_subcommand(
      "optimize", "Finds the working velocity and SSC within bounds that minimize max_amplitude_mm "
                  "while keeping furrow_depth_mm at least the target (refined grid on the simulator)");
  add_run_options(*opt_cmd, opt.base);
  opt_cmd->remove_option(opt_cmd->get_option("--cone-index"));
  opt_cmd->add_option("--cone-index", opt.cone_index_MPa, "Cone index (MPa)")->type_name("MPA")->required();
  opt_cmd->add_option("--min-depth", opt.min_depth_mm, "Furrow depth to keep (mm)")->type_name("MM")->capture_default_str();
  static std::vector<double> vbounds, sbounds;
  opt_cmd->add_option("--velocity-bounds", vbounds, "Velocity range LOW,HIGH (m/s); default 1.39,2.5")
      ->delimiter(',')
      ->expected(2);
  opt_cmd->add_option("--ssc-bounds", sbounds, "SSC range LOW,HIGH (N/mm); default 2,10")->delimiter(',')->expected(2);
  opt_cmd->add_option("--grid", opt.grid, "Points per axis per refinement")->capture_default_str();
  opt_cmd->add_option("--refinements", opt.refinements, "Refinement levels")->capture_default_str();
  opt_cmd->add_option("--out", opt.out_dir, "Also write DIR/optimize.txt and DIR/optimize.json")->type_name("DIR");
  opt_cmd->add_option("--jobs", opt.jobs, "Threads (0: all cores)")->capture_default_str();
  return {opt_cmd, [=]() -> int {
    record_given(*opt_cmd, opt.base);
    if (vbounds.size() == 2) {
      opt.velocity_min_m_per_s = vbounds[0];
      opt.velocity_max_m_per_s = vbounds[1];
    }
    if (sbounds.size() == 2) {
      opt.ssc_min_N_per_mm = sbounds[0];
      opt.ssc_max_N_per_mm = sbounds[1];
    }
    std::cout << studies::run_optimize(opt);
    return 0;
  }};
}

}  // namespace ntsu::cli
