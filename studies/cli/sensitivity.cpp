// ntsu sensitivity: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/sensitivity/study.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_sensitivity(CLI::App& app) {
  static studies::SensitivityOptions sen;
  static std::size_t samples = 1024;
  static bool first_and_total_only = false;
  auto* cmd = app.add_subcommand(
      "sensitivity", "Global sensitivity of every metric to the factors over their ranges: Sobol first-order, "
                     "total and second-order indices (Saltelli sampling on a randomized Sobol sequence) with "
                     "bootstrap confidence intervals and a convergence table");
  add_run_options(*cmd, sen.base);
  cmd->add_option("--factors", sen.factors_file,
                  "Factors (TOML, as ntsu doe's; the outer levels or low/high are the range); default: the "
                  "study's three over Table 5's ranges")
      ->type_name("FILE.toml");
  cmd->add_option("--samples", samples, "N, a power of 2 (>= 16): N (2k + 2) runs, N (k + 2) with --no-second-order")
      ->capture_default_str();
  cmd->add_option("--method", sen.method, "sobol")->capture_default_str();
  cmd->add_option("--bootstrap", sen.sobol.bootstrap, "Bootstrap resamples for the 95% intervals (0: none)")
      ->capture_default_str();
  cmd->add_option("--sobol-seed", sen.sobol.seed, "Seed of the sequence's randomization and of the bootstrap")
      ->capture_default_str()
      ->check(non_negative_integer());
  cmd->add_flag("--no-second-order", first_and_total_only, "First-order and total indices only (fewer runs)");
  cmd->add_option("--jobs", sen.sobol.jobs, "Threads (0: all cores); results do not depend on it")->capture_default_str();
  cmd->add_option("--out", sen.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {cmd, [=]() -> int {
    record_given(*cmd, sen.base);
    sen.sobol.samples = samples;
    sen.sobol.second_order = !first_and_total_only;
    if (sen.sobol.jobs < 0 || sen.sobol.jobs > 4096)
      throw InputError("--jobs: must be in [0, 4096], 0 = all cores (got " + std::to_string(sen.sobol.jobs) + ")");
    std::cout << studies::run_sensitivity(sen);
    return 0;
  }};
}

}  // namespace ntsu::cli
