// ntsu sensitivity: its options and what it runs.
#include <iostream>
#include <vector>

#include "commands.hpp"
#include "ntsu/sensitivity/study.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_sensitivity(CLI::App& app) {
  static studies::SensitivityOptions sen;
  static std::size_t samples = 1024;
  static bool first_and_total_only = false;
  static int bootstrap = 0;
  auto* cmd = app.add_subcommand(
      "sensitivity", "Global sensitivity of every metric to the factors over their ranges: Sobol first-order, "
                     "total and second-order indices (Saltelli sampling on a randomized Sobol sequence) with "
                     "bootstrap confidence intervals and a convergence table; or, with --method morris, Morris "
                     "screening (mu*, mu, sigma of the elementary effects) for many factors at few runs");
  add_run_options(*cmd, sen.base);
  cmd->add_option("--factors", sen.factors_file,
                  "Factors (TOML, as ntsu doe's; the outer levels or low/high are the range); default: the "
                  "study's three over Table 5's ranges")
      ->type_name("FILE.toml");
  cmd->add_option("--method", sen.method, "sobol (indices) or morris (screening)")->capture_default_str();
  // sobol only
  auto* samples_opt =
      cmd->add_option("--samples", samples, "sobol: N, a power of 2 (>= 16): N (2k + 2) runs, N (k + 2) with --no-second-order")
          ->capture_default_str();
  auto* second_opt =
      cmd->add_flag("--no-second-order", first_and_total_only, "sobol: first-order and total indices only (fewer runs)");
  auto* sobol_seed_opt =
      cmd->add_option("--sobol-seed", sen.sobol.seed, "sobol: seed of the sequence's randomization and of the bootstrap")
          ->capture_default_str()
          ->check(non_negative_integer());
  // morris only
  auto* trajectories_opt =
      cmd->add_option("--trajectories", sen.morris.trajectories, "morris: r trajectories (>= 2): r (k + 1) runs")
          ->capture_default_str()
          ->check(non_negative_integer());
  auto* levels_opt = cmd->add_option("--levels", sen.morris.levels, "morris: p grid levels per factor (even, >= 2)")
                         ->capture_default_str();
  auto* candidates_opt =
      cmd->add_option("--candidates", sen.morris.candidates,
                      "morris: draw M > r trajectories and keep the r most spread out (Campolongo 2007); 0: r random ones")
          ->capture_default_str()
          ->check(non_negative_integer());
  auto* morris_seed_opt =
      cmd->add_option("--morris-seed", sen.morris.seed, "morris: seed of the trajectories and of the bootstrap")
          ->capture_default_str()
          ->check(non_negative_integer());
  auto* bootstrap_opt = cmd->add_option("--bootstrap", bootstrap,
                                        "Bootstrap resamples for the 95% intervals (0: none); default 100 with sobol, "
                                        "1000 with morris (of the r elementary effects: cheap)");
  cmd->add_option("--jobs", sen.sobol.jobs, "Threads (0: all cores); results do not depend on it")->capture_default_str();
  cmd->add_option("--out", sen.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {cmd, [=]() -> int {
    record_given(*cmd, sen.base);
    const bool morris = sen.method == "morris";
    for (const CLI::Option* opt : morris ? std::vector<const CLI::Option*>{samples_opt, second_opt, sobol_seed_opt}
                                         : std::vector<const CLI::Option*>{trajectories_opt, levels_opt, candidates_opt,
                                                                           morris_seed_opt})
      if (opt->count() > 0)
        throw InputError(opt->get_name() + ": is for --method " + (morris ? "sobol" : "morris") + "; --method " +
                         sen.method + " does not use it");
    sen.sobol.samples = samples;
    sen.sobol.second_order = !first_and_total_only;
    if (bootstrap_opt->count() > 0) sen.sobol.bootstrap = sen.morris.bootstrap = bootstrap;
    if (sen.sobol.jobs < 0 || sen.sobol.jobs > 4096)
      throw InputError("--jobs: must be in [0, 4096], 0 = all cores (got " + std::to_string(sen.sobol.jobs) + ")");
    sen.morris.jobs = sen.sobol.jobs;
    std::cout << studies::run_sensitivity(sen);
    return 0;
  }};
}

}  // namespace ntsu::cli
