// ntsu validate: its options and what it runs.
#include <iostream>

#include "commands.hpp"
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
                  "the surrogate against the full DEM mode's runs (--results), run for run and metric by metric");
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
  val_cmd->add_option("--jobs", dem.jobs, "--against dem: threads of the surrogate runs (0: all cores)")->capture_default_str();
  add_run_options(*val_cmd, dem.base);
  val_cmd->add_option("--out", val.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {val_cmd, [=]() -> int {
    record_given(*val_cmd, dem.base);
    const auto given = [&](const char* name) { return val_cmd->count(name) > 0; };
    if (against == "dem") {
      for (const char* o : {"--field", "--sim"}) {
        if (given(o))
          throw InputError(std::string(o) + ": is for --against field; --against dem reads the DEM runs from --results");
      }
      if (!given("--results")) throw InputError("--results: required with --against dem: a table of DEM-mode runs");
      dem.out_dir = val.out_dir;
      std::cout << studies::run_validate_against_dem(dem);
      return 0;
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
