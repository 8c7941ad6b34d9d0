// ntsu validate: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "exit_codes.hpp"
#include "ntsu/field/field.hpp"
#include "ntsu/fit/fit.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_validate(CLI::App& app) {
  static studies::ValidateOptions val;
  static studies::DemValidationOptions dem;
  static std::string against = "field";
  auto* val_cmd = app.add_subcommand(
      "validate", "Field against simulation per speed, like the study's Fig. 8: maximum amplitude and main "
                  "frequency measured and simulated, the error, both in the study's band; without --field "
                  "the study's own validation figures (field_data/reference/field_test.toml). With --against dem: "
                  "the surrogate against the full DEM mode's runs, read (--results) or run on a design (--design, "
                  "one --bed per cone-index level; resumable), run for run and metric by metric");
  val_cmd->add_option("--against", against, "What the simulations are checked against: field (records or the study's "
                                            "figures) or dem (a table of DEM-mode runs, --results)")
      ->check(CLI::IsMember({"field", "dem"}))
      ->capture_default_str();
  val_cmd->add_option("--field", val.field, "field.json of ntsu field, or a record CSV (repeatable)")->type_name("FILE");
  val_cmd->add_option("--sim", val.sim_dirs, "Output directory of ntsu simulate (repeatable; --against field)")->type_name("DIR");
  val_cmd->add_option("--results", dem.results,
                      "--against dem: the DEM mode's runs (CSV: test, working_velocity_m_per_s, "
                      "spring_stiffness_N_per_mm, cone_index_MPa and metric columns, e.g. "
                      "field_data/reference/dem_mode_results.csv)")
      ->type_name("DEM_RESULTS.csv");
  val_cmd->add_option("--design", dem.design,
                      "--against dem: run the DEM mode on this design's runs first (paper or FILE.csv of runs with "
                      "the study's three factors), each on the bed of its cone index (--bed), in DIR/dem/; the same "
                      "command resumes them after an interruption")
      ->type_name("paper|FILE.csv");
  val_cmd->add_option("--bed", dem.beds,
                      "--against dem --design: a bed (`ntsu bed`) and the cone index it stands for, one per level of "
                      "the design: a bed of the study's sets stands for its set's level (scaled_1 0.12, calibrated "
                      "0.18, scaled_2 0.25 MPa); a bed made with --params needs LEVEL= (MPa). Repeatable")
      ->type_name("[LEVEL=]FILE");
  val_cmd->add_option("--jobs", dem.jobs, "--against dem: threads of the surrogate runs (0: all cores)")->capture_default_str();
  val_cmd->add_option("--replicates", dem.replicates,
                      "--against dem: seeds per surrogate run (1-1000); its metrics are the means over seeds --seed .. "
                      "--seed + R - 1 (the DEM runs are one bed each)")
      ->type_name("R")
      ->capture_default_str();
  add_run_options(*val_cmd, dem.base);
  add_dem_mode_options(*val_cmd, dem.base.dem, false, false);
  val_cmd->add_flag("!--no-progress", dem.progress, "--against dem --design: no progress bar");
  val_cmd->add_option("--out", val.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {val_cmd, [=]() -> int {
    record_given(*val_cmd, dem.base);
    const auto given = [&](const char* name) { return val_cmd->count(name) > 0; };
    if (against == "dem") {
      for (const char* o : {"--field", "--sim"}) {
        if (given(o))
          throw InputError(std::string(o) + ": is for --against field; --against dem reads the DEM runs from --results "
                           "or runs them (--design)");
      }
      if (given("--bed") && !given("--design"))
        throw InputError("--bed: is for --against dem --design (the beds of the DEM runs it makes); --results holds "
                         "runs already made");
      if (given("--no-progress") && !given("--design"))
        throw InputError("--no-progress: is for --against dem --design (the DEM runs' progress bar)");
      dem.out_dir = val.out_dir;
      const studies::DemValidationReport rep = studies::run_validate_against_dem(dem);
      std::cout << rep.text;
      return rep.interrupted ? static_cast<int>(ExitCode::interrupted) : 0;
    }
    for (const std::string& o : dem.base.given) {
      if (o == "--against" || o == "--field" || o == "--sim" || o == "--out") continue;
      throw InputError(o + ": is for --against dem; --against field compares the runs of --sim with the field");
    }
    if (val.sim_dirs.empty()) throw InputError("--sim: required: the output directory of an ntsu simulate run");
    std::cout << studies::run_validate(val);
    return 0;
  }};
}

}  // namespace ntsu::cli
