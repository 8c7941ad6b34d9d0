// ntsu compare: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/fit/fit.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_compare(CLI::App& app) {
  static studies::CompareOptions cmp;
  auto* cmp_cmd = app.add_subcommand(
      "compare", "Per-run and per-response differences between a results table and a reference "
                 "table (MAE, bias, correlation, main-effect signs)");
  cmp_cmd->add_option("--reference", cmp.reference, "Reference table (CSV)")->type_name("TABLE.csv")->required();
  cmp_cmd->add_option("--results", cmp.results, "Results table (CSV, e.g. DIR/results.csv of ntsu doe)")
      ->type_name("RESULTS.csv")
      ->required();
  cmp_cmd->add_option("--out", cmp.out_dir, "Also write DIR/compare.txt and DIR/compare.json")->type_name("DIR");
  return {cmp_cmd, [=]() -> int {
    std::cout << studies::run_compare(cmp);
    return 0;
  }};
}

}  // namespace ntsu::cli
