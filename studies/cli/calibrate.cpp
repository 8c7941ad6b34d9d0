// ntsu calibrate: its options and what it runs.
#include <cmath>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "ntsu/dem_studies/cone.hpp"
#include "ntsu/dem_studies/force_calibration.hpp"
#include "ntsu/errors.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_calibrate(CLI::App& app) {
  static studies::CalibrateOptions cal;
  static std::optional<double> cal_fixed_scale;
  static bool forces = false;
  static studies::ForceCalibrationOptions fc;
  static bool no_wheels = false, no_loading_pass = false;
  auto* cal_cmd = app.add_subcommand(
      "calibrate", "Finds the bond-parameter scale (stiffnesses and strengths together, Table 3) whose mean "
                   "cone-index profile over N packings matches a target profile; reports the fit, the spread "
                   "over seeds and the evaluations; writes a soil card for the surrogate");
  add_dem_inputs(*cal_cmd, cal.dem);
  cal_cmd->get_option("--params")->excludes(cal_cmd->get_option("--set"));
  cal_cmd->get_option("--particles")->excludes(cal_cmd->get_option("--bed-height"));
  cal_cmd->add_option("--target", cal.target, "Target profile (CSV with depth_mm and ci_MPa); the bond-scale search")
      ->type_name("PROFILE.csv");
  cal_cmd->add_option("--seeds", cal.seeds, "Packings (seeds 1..N) averaged per evaluation")->capture_default_str()->check(integer_in(1, 100));
  cal_cmd->add_option("--out", cal.out_card, "Soil card to write")->type_name("soil.toml");
  cal_cmd->add_option("--name", cal.card_name, "Name of the soil in the card (default: the file's stem)");
  cal_cmd->add_option("--base-card", cal.base_card, "Soil card whose force-law coefficients the new card keeps "
                                                   "(default: the built-in 0.18 MPa card)")->type_name("FILE.toml");
  cal_cmd->add_option("--report", cal.report_dir, "Also write DIR/calibration.json and DIR/profiles.csv; the bond-scale "
                      "search keeps each finished cone test in DIR/cone_tests, and the same command continues an "
                      "interrupted search from them")->type_name("DIR");
  cal_cmd->add_option("--tolerance", cal.search.tolerance, "Converged when the level is within this of the target")
      ->capture_default_str()->check(CLI::Range(1e-4, 0.5));
  cal_cmd->add_option("--max-evaluations", cal.search.max_evaluations, "Most scales tried")->capture_default_str()
      ->check(CLI::Range(1, 100));
  cal_cmd->add_option("--scale", cal_fixed_scale, "Evaluate this scale only (no search): how far it lands from the target")
      ->type_name("S");
  cal_cmd->add_option("--checkpoint-every", cal.checkpoint_every_s,
                      "With --report: save the cone test under way every S seconds of wall time")
      ->type_name("S")
      ->capture_default_str();
  cal_cmd->add_option("--stop-after-steps", cal.stop_after_steps, "Stop (as Ctrl-C would) after N DEM steps")
      ->group("");  // for tests
  cal_cmd->add_flag("--normalize", cal.normalize_profile,
                    "Scale the card's profile to the target's mean (the DEM gives its shape; the factor is recorded)");
  // --forces: the force laws from tool tests in a prepared bed (issue 11, item 1)
  const std::string fg = "Force laws (--forces)";
  cal_cmd->add_flag("--forces", forces, "Fit the surrogate's force laws to tool tests in a prepared bed instead of the "
                                        "bond scale to a cone-index profile")->group(fg);
  cal_cmd->add_option("--bed", fc.bed_file, "The bed the tool tests run in (ntsu bed --out FILE)")->type_name("FILE")->group(fg);
  cal_cmd->add_option("--depths", fc.depths_mm, "Opener depths below the mean surface (mm)")->delimiter(',')->type_name("MM,...")
      ->capture_default_str()->group(fg);
  cal_cmd->add_option("--speeds", fc.speeds_m_per_s, "Speeds (m/s)")->delimiter(',')->type_name("M_PER_S,...")->capture_default_str()->group(fg);
  cal_cmd->add_option("--sinkages", fc.sinkages_mm, "Wheel sinkages (mm), at the middle speed")->delimiter(',')->type_name("MM,...")
      ->capture_default_str()->group(fg);
  cal_cmd->add_flag("--no-wheels", no_wheels, "No gauge- and press-wheel tests")->group(fg);
  cal_cmd->add_flag("--no-loading-pass", no_loading_pass, "No loading and unloading pass of the opener")->group(fg);
  cal_cmd->add_option("--settle-travel", fc.settle_m, "Travel at depth before the loads count (m)")->capture_default_str()->group(fg);
  cal_cmd->add_option("--travel", fc.travel_m, "Travel over which the loads are averaged (m)")->capture_default_str()->group(fg);
  cal_cmd->add_option("--coupling-interval", fc.coupling_interval_s, "Interval the loads are averaged over (s)")->capture_default_str()->group(fg);
  cal_cmd->add_option("--dem-step", fc.dem_step_s, "DEM time step (s)")->capture_default_str()->group(fg);
  cal_cmd->add_option("--unit", fc.unit_card, "Unit card (default: the built-in reference unit)")->type_name("FILE.toml")->group(fg);
  return {cal_cmd, [=]() -> int {
    if (forces) {
      // the cone test's own options mean nothing here
      for (const char* opt : {"--target", "--seeds", "--checkpoint-every", "--stop-after-steps", "--name", "--tolerance", "--max-evaluations", "--scale", "--normalize", "--params",
                              "--bond-scale", "--particles", "--bed-height", "--bin", "--max-depth"})
        if (cal_cmd->count(opt) > 0)
          throw ntsu::InputError(std::string(opt) + ": not accepted with --forces (it belongs to the bond-scale search)");
      if (cal_cmd->count("--set") > 0) fc.set = cal.dem.set;
      fc.threads = cal.dem.threads;
      fc.out_card = cal.out_card;
      fc.base_card = cal.base_card;
      if (cal.report_dir) fc.report_dir = *cal.report_dir;
      fc.wheels = !no_wheels;
      fc.loading_pass = !no_loading_pass;
      const studies::ForceCalibrationReport rep = studies::run_force_calibration(fc);
      std::cout << rep.text;
      if (!rep.card_problem.empty()) return static_cast<int>(ntsu::ExitCode::compute_failure);
      return rep.interrupted ? static_cast<int>(ntsu::ExitCode::interrupted) : 0;
    }
    for (const char* opt : {"--bed", "--depths", "--speeds", "--sinkages", "--no-wheels", "--no-loading-pass", "--settle-travel",
                            "--travel", "--coupling-interval", "--dem-step", "--unit"})
      if (cal_cmd->count(opt) > 0) throw ntsu::InputError(std::string(opt) + ": only with --forces");
    if (cal_cmd->count("--target") == 0) throw ntsu::InputError("--target: required (or --forces for the force laws)");
    if (cal_fixed_scale) {
      if (!(*cal_fixed_scale > 0.0)) throw ntsu::InputError("--scale: must be > 0");
      cal.dem.bond_scale = *cal_fixed_scale;
      cal.search.max_evaluations = 1;
      cal.fixed_scale = true;
    }
    if (cal_cmd->count("--checkpoint-every") > 0 && !cal.report_dir)
      throw ntsu::InputError("--checkpoint-every: needs --report DIR, where the checkpoint is kept");
    if (!(std::isfinite(cal.checkpoint_every_s) && cal.checkpoint_every_s > 0.0))
      throw ntsu::InputError("--checkpoint-every: must be > 0 s (got " + std::to_string(cal.checkpoint_every_s) + ")");
    const studies::CalibrateReport rep = studies::run_calibrate(cal);
    std::cout << rep.text;
    return rep.interrupted ? static_cast<int>(ntsu::ExitCode::interrupted) : 0;
  }};
}

}  // namespace ntsu::cli
