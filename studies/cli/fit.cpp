// ntsu fit: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/fit/fit.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_fit(CLI::App& app) {
  static studies::FitOptions fit;
  auto* fit_cmd = app.add_subcommand(
      "fit", "Fits card coefficients by nonlinear least squares (GSL) so that the simulated responses "
             "(--responses; default seeding_intensity_mm and vertical_force_N) match reference runs, "
             "each scaled by the pure-error sd of the reference's replicated runs; writes DIR/fit.txt, "
             "DIR/fit.json and the calibrated cards");
  add_run_options(*fit_cmd, fit.base);
  fit_cmd->add_option("--reference", fit.reference,
                      "Reference table (CSV: test, working_velocity_m_per_s, spring_stiffness_N_per_mm, "
                      "cone_index_MPa, seeding_intensity_mm, vertical_force_N)")
      ->type_name("TABLE.csv")
      ->required();
  fit_cmd->add_option("--parameters", fit.parameters, "Card keys to fit, comma-separated")
      ->delimiter(',')
      ->type_name("KEY,...")
      ->capture_default_str();
  fit_cmd->add_option("--responses", fit.responses,
                      "Responses in the objective, comma-separated: seeding_intensity_mm, vertical_force_N, "
                      "max_amplitude_mm (each scaled by the sd of the reference's replicated runs)")
      ->delimiter(',')
      ->type_name("NAME,...")
      ->capture_default_str();
  fit_cmd->add_option("--out", fit.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  fit_cmd->add_option("--jobs", fit.jobs, "Threads (0: all cores)")->capture_default_str();
  fit_cmd->add_option("--max-iterations", fit.max_iterations, "Trust-region iterations")
      ->capture_default_str();
  fit_cmd->add_option("--replicates", fit.replicates,
                      "Seeds per run (1-1000): each run's simulated responses are their means over seeds "
                      "--seed .. --seed + R - 1 (the same for every run), in the fit and the cross-validation")
      ->type_name("R")
      ->capture_default_str();
  fit_cmd->add_flag("!--no-progress", fit.progress, "No progress bar");
  static std::vector<std::string> cv{"loo", "4"};
  fit_cmd->add_option("--cv", cv,
                      "Cross-validation reported next to the fit: loo (leave-one-out) and/or K (K-fold), "
                      "comma-separated, or none")
      ->delimiter(',')
      ->type_name("loo|K,...|none")
      ->capture_default_str();
  return {fit_cmd, [=]() -> int {
    record_given(*fit_cmd, fit.base);
    // --no-progress is the fit's own (its bar), not the DEM mode's option of that name
    std::erase(fit.base.given, std::string("--no-progress"));
    fit.cross_validation.clear();
    for (const std::string& scheme : cv) {
      if (scheme == "none") continue;
      if (scheme == "loo") {
        fit.cross_validation.push_back(0);
        continue;
      }
      std::size_t used = 0;
      int k = 0;
      try {
        k = std::stoi(scheme, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != scheme.size() || k < 2)
        throw InputError("--cv: '" + scheme + "' is not a scheme; allowed: loo, an integer K >= 2 (K-fold), none");
      fit.cross_validation.push_back(k);
    }
    std::cout << studies::run_fit(fit);
    return 0;
  }};
}

}  // namespace ntsu::cli
