// ntsu rsm: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/rsm/rsm.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_rsm(CLI::App& app) {
  static studies::RsmOptions rsm;
  rsm.out_dir = "ntsu-rsm";
  auto* rsm_cmd = app.add_subcommand(
      "rsm", "Full quadratic response surface per response in coded factors (least squares), "
             "coefficients with t and p, ANOVA with lack of fit, R^2, adjusted and predicted R^2, "
             "main effects and factor ranking; writes DIR/rsm.txt and DIR/rsm.json");
  rsm_cmd->add_option("--input", rsm.input, "Table (CSV) with the named columns")->type_name("TABLE.csv")->required();
  rsm_cmd->add_option("--factors", rsm.factors, "Factor columns, comma-separated")->delimiter(',')->required();
  rsm_cmd->add_option("--responses", rsm.responses, "Response columns, comma-separated")->delimiter(',')->required();
  rsm_cmd->add_option("--out", rsm.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {rsm_cmd, [=]() -> int {
    rsm.version = "ntsu " + studies::ntsu_version();
    std::cout << studies::run_rsm(rsm);
    return 0;
  }};
}

}  // namespace ntsu::cli
