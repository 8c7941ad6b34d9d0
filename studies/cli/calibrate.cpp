// ntsu calibrate: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/dem_studies/cone.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_calibrate(CLI::App& app) {
  static studies::CalibrateOptions cal;
  static std::optional<double> cal_fixed_scale;
  auto* cal_cmd = app.add_subcommand(
      "calibrate", "Finds the bond-parameter scale (stiffnesses and strengths together, Table 3) whose mean "
                   "cone-index profile over N packings matches a target profile; reports the fit, the spread "
                   "over seeds and the evaluations; writes a soil card for the surrogate");
  add_dem_inputs(*cal_cmd, cal.dem);
  cal_cmd->get_option("--params")->excludes(cal_cmd->get_option("--set"));
  cal_cmd->get_option("--particles")->excludes(cal_cmd->get_option("--bed-height"));
  cal_cmd->add_option("--target", cal.target, "Target profile (CSV with depth_mm and ci_MPa)")->type_name("PROFILE.csv")->required();
  cal_cmd->add_option("--seeds", cal.seeds, "Packings (seeds 1..N) averaged per evaluation")->capture_default_str()->check(integer_in(1, 100));
  cal_cmd->add_option("--out", cal.out_card, "Soil card to write")->type_name("soil.toml");
  cal_cmd->add_option("--name", cal.card_name, "Name of the soil in the card (default: the file's stem)");
  cal_cmd->add_option("--base-card", cal.base_card, "Soil card whose force-law coefficients the new card keeps "
                                                   "(default: the built-in 0.18 MPa card)")->type_name("FILE.toml");
  cal_cmd->add_option("--report", cal.report_dir, "Also write DIR/calibration.json and DIR/profiles.csv")->type_name("DIR");
  cal_cmd->add_option("--tolerance", cal.search.tolerance, "Converged when the level is within this of the target")
      ->capture_default_str()->check(CLI::Range(1e-4, 0.5));
  cal_cmd->add_option("--max-evaluations", cal.search.max_evaluations, "Most scales tried")->capture_default_str()
      ->check(CLI::Range(1, 100));
  cal_cmd->add_option("--scale", cal_fixed_scale, "Evaluate this scale only (no search): how far it lands from the target")
      ->type_name("S");
  cal_cmd->add_flag("--normalize", cal.normalize_profile,
                    "Scale the card's profile to the target's mean (the DEM gives its shape; the factor is recorded)");
  return {cal_cmd, [=]() -> int {
    if (cal_fixed_scale) {
      if (!(*cal_fixed_scale > 0.0)) throw ntsu::InputError("--scale: must be > 0");
      cal.dem.bond_scale = *cal_fixed_scale;
      cal.search.max_evaluations = 1;
      cal.fixed_scale = true;
    }
    std::cout << studies::run_calibrate(cal);
    return 0;
  }};
}

}  // namespace ntsu::cli
