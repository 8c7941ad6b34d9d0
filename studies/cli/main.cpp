/// ntsu: the command-line front end. Parsing only; every subcommand is a call into the libraries.

#include <CLI/CLI.hpp>
#include <gsl/gsl_errno.h>

#include <cstdio>
#include <iostream>

#include "exit_codes.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/model/contact_law.hpp"
#include "ntsu/solvers/integrator.hpp"
#include "ntsu/fit/fit.hpp"
#include "ntsu/bench/bench.hpp"
#include "ntsu/run/commands.hpp"
#include "ntsu/dem_studies/cone.hpp"
#include "ntsu/field/field.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/plot/plot.hpp"
#include "ntsu/rsm/rsm.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/field_data/table.hpp"

namespace {


/// Options shared by simulate and bench.
void add_run_options(CLI::App& cmd, ntsu::studies::SimulateOptions& o) {
  auto& s = o.settings;
  cmd.add_option("--unit", o.unit_card, "Unit card (TOML); default: the built-in reference unit")
      ->type_name("FILE");
  auto* soil = cmd.add_option("--soil", o.soil_card, "Soil card (TOML)")->type_name("FILE");
  cmd.add_option("--cone-index", o.cone_index_MPa,
                 "Cone index (MPa) of the built-in loam: 0.12, 0.18 or 0.25 use the shipped cards, "
                 "other values scale the nearest; default 0.18")
      ->type_name("MPA")
      ->excludes(soil);
  auto* v = cmd.add_option("--velocity", s.velocity_m_per_s, "Working velocity (m/s), 0.1-10")
                ->type_name("M_PER_S")
                ->capture_default_str();
  cmd.add_option("--velocity-kmh", o.velocity_kmh, "Working velocity (km/h), 0.36-36")
      ->type_name("KMH")
      ->excludes(v);
  cmd.add_option("--ssc", s.ssc_N_per_mm,
                 "Downforce-spring stiffness coefficient SSC (N/mm), 0-1000; default: unit card (6)")
      ->type_name("N_PER_MM");
  cmd.add_option("--duration", s.duration_s, "Simulated time (s)")->type_name("S")->capture_default_str();
  cmd.add_option("--settle", s.settle_s, "Start of the stable phase for the metrics (s), < duration")
      ->type_name("S")
      ->capture_default_str();
  cmd.add_option("--seed", s.seed, "Seed of the roughness and heterogeneity fields, >= 0")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::TypeValidator<std::uint64_t>("a non-negative integer") &
              CLI::Validator(
                  [](std::string& text) {
                    return text.find('-') == std::string::npos
                               ? std::string()
                               : "must be an integer >= 0 (got " + text + ")";
                  },
                  "", "non-negative"));
  cmd.add_option("--roughness", s.roughness, "ISO 8608 roughness class A-H, or none")
      ->type_name("CLASS|none")
      ->capture_default_str();
  cmd.add_option("--heterogeneity", s.heterogeneity,
                 "Lognormal cone-index heterogeneity along the travel (true/false)")
      ->type_name("BOOL")
      ->capture_default_str();
  cmd.add_option("--integrator", s.integrator, "cvode (BDF, default) or gsl (RK8PD cross-check)")
      ->type_name("NAME")
      ->capture_default_str();
  cmd.add_option("--contact-law", s.contact_law,
                 "Arm-handle contact law: linear-damped, hunt-crossley, lankarani-nikravesh, flores; "
                 "default: unit card (linear-damped)")
      ->type_name("NAME");
  cmd.add_option("--sample-rate", s.sample_rate_Hz, "Output sample rate (Hz)")
      ->type_name("HZ")
      ->capture_default_str();
  cmd.add_option("--rtol", s.relative_tolerance, "Relative tolerance of the integrator")
      ->capture_default_str();
  cmd.add_option("--max-step", s.max_step_s, "Largest integrator step (s)")
      ->type_name("S")
      ->capture_default_str();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ntsu;
  gsl_set_error_handler_off();  // GSL reports through return codes, which the libraries check
  CLI::App app{"ntsu: vibration of a no-till planter row unit (planar multibody model, CVODE "
               "events, reduced soil law). Units are in the option help."};
  app.set_version_flag("--version", "ntsu " + studies::ntsu_version());
  app.require_subcommand(1);

  studies::SimulateOptions sim;
  auto* simulate = app.add_subcommand(
      "simulate",
      "One run from a unit card and a soil card: writes DIR/timeseries.csv, DIR/events.csv and "
      "DIR/summary.json. Without options: the study's centre point (1.94 m/s, 6 N/mm, 0.18 MPa, "
      "2.5 s, settle 1.0 s)");
  add_run_options(*simulate, sim);
  simulate->add_option("--out", sim.out_dir, "Output directory (created if needed)")
      ->type_name("DIR")
      ->capture_default_str();

  studies::BenchOptions bench;
  auto* bench_cmd = app.add_subcommand(
      "bench", "Times the run (default: the centre point): simulated seconds per wall second");
  add_run_options(*bench_cmd, bench.run);
  bench_cmd->add_option("--repeats", bench.repeats, "Timed runs")->capture_default_str()
      ->check(CLI::Range(1, 100000));
  bench_cmd->add_flag("--studies", bench.studies,
                      "Also time the paper design with 1 and 2 jobs and an LHS sweep (--lhs-samples)");
  bench_cmd->add_option("--lhs-samples", bench.lhs_samples, "Runs of the LHS sweep")->capture_default_str()
      ->check(CLI::Range(2, 100000));

  studies::DemBenchOptions dem_bench;
  bool bench_dem = false;
  bench_cmd->add_flag("--dem", bench_dem,
                      "Time the mini-DEM engine instead (unbonded study bed): settling and penetration, "
                      "particle-steps per second per thread count");
  bench_cmd->add_option("--particles", dem_bench.particles, "DEM: particles in the 300 x 300 x 600 mm bin")
      ->capture_default_str()->check(CLI::Range(100, 10000000));
  bench_cmd->add_option("--settle-steps", dem_bench.settle_steps, "DEM: timed settling steps")->capture_default_str();
  bench_cmd->add_option("--pen-steps", dem_bench.penetration_steps, "DEM: timed penetration steps")->capture_default_str();
  bench_cmd->add_option("--threads", dem_bench.threads, "DEM: thread counts, comma-separated")->delimiter(',');
  bench_cmd->add_option("--json", dem_bench.json, "DEM: also write the figures to this JSON file")->type_name("FILE");

  // options shared by cone and calibrate
  const auto add_dem_inputs = [](CLI::App& cmd, studies::DemInputOptions& d) {
    cmd.add_option("--set", d.set, "The study's parameter set: calibrated (Table 2), scaled_1, scaled_2 (Table 3)")
        ->capture_default_str()
        ->check(CLI::IsMember({"calibrated", "scaled_1", "scaled_2"}));
    cmd.add_option("--params", d.params_file, "DEM parameter file (TOML; template field_data/dem/study_calibrated.toml)")
        ->type_name("FILE.toml");
    cmd.add_option("--bond-scale", d.bond_scale, "Multiply the four bond parameters by this")->type_name("S");
    cmd.add_option("--particles", d.particles, "Particles (default 15523, the study's count)")->type_name("N");
    cmd.add_option("--bed-height", d.bed_height_mm, "Particles for this settled bed height instead")->type_name("MM");
    cmd.add_option("--bin", d.bin_mm, "Bin LENGTH,WIDTH,HEIGHT in mm (default 300,300,600)")->delimiter(',')->expected(3);
    cmd.add_option("--max-depth", d.max_depth_mm, "Push the cone to this depth (default 100 mm)")->type_name("MM");
    cmd.add_option("--threads", d.threads, "Threads (0: every core; results do not depend on it)")->capture_default_str();
  };

  studies::ConeOptions cone;
  auto* cone_cmd = app.add_subcommand(
      "cone", "Virtual cone-penetrometer test in the mini-DEM (MODEL.md section 7): packs and settles the "
              "bed, bonds it, pushes the 60 deg, 12.83 mm cone at 30 mm/s to 100 mm; writes DIR/cone_index.csv "
              "and DIR/summary.json; Ctrl-C leaves a checkpoint that --resume continues");
  add_dem_inputs(*cone_cmd, cone.dem);
  auto* cone_params = cone_cmd->get_option("--params");
  cone_params->excludes(cone_cmd->get_option("--set"));
  cone_cmd->get_option("--particles")->excludes(cone_cmd->get_option("--bed-height"));
  cone_cmd->add_option("--seed", cone.seed, "Packing seed (radii and positions)")->capture_default_str();
  cone_cmd->add_option("--vtk-every", cone.vtk_every, "Write VTK snapshots into DIR/vtk every N steps (0: none)")
      ->capture_default_str();
  cone_cmd->add_option("--out", cone.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  cone_cmd->add_flag("--resume", cone.resume, "Continue the checkpoint saved in DIR");
  cone_cmd->add_option("--stop-after-steps", cone.stop_after_steps, "Stop (as Ctrl-C would) after N steps")
      ->group("");  // for tests

  studies::CalibrateOptions cal;
  std::optional<double> cal_fixed_scale;
  auto* cal_cmd = app.add_subcommand(
      "calibrate", "Finds the bond-parameter scale (stiffnesses and strengths together, Table 3) whose mean "
                   "cone-index profile over N packings matches a target profile; reports the fit, the spread "
                   "over seeds and the evaluations; writes a soil card for the surrogate");
  add_dem_inputs(*cal_cmd, cal.dem);
  cal_cmd->get_option("--params")->excludes(cal_cmd->get_option("--set"));
  cal_cmd->get_option("--particles")->excludes(cal_cmd->get_option("--bed-height"));
  cal_cmd->add_option("--target", cal.target, "Target profile (CSV with depth_mm and ci_MPa)")->type_name("PROFILE.csv")->required();
  cal_cmd->add_option("--seeds", cal.seeds, "Packings (seeds 1..N) averaged per evaluation")->capture_default_str();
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

  studies::FitOptions fit;
  auto* fit_cmd = app.add_subcommand(
      "fit", "Fits card coefficients by nonlinear least squares (GSL) so that the simulated "
             "seeding_intensity_mm and vertical_force_N match reference runs; writes DIR/fit.txt, "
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
  fit_cmd->add_option("--out", fit.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  fit_cmd->add_option("--jobs", fit.jobs, "Threads (0: all cores)")->capture_default_str();
  fit_cmd->add_option("--max-iterations", fit.max_iterations, "Trust-region iterations")
      ->capture_default_str();

  studies::CompareOptions cmp;
  auto* cmp_cmd = app.add_subcommand(
      "compare", "Per-run and per-response differences between a results table and a reference "
                 "table (MAE, bias, correlation, main-effect signs)");
  cmp_cmd->add_option("--reference", cmp.reference, "Reference table (CSV)")->type_name("TABLE.csv")->required();
  cmp_cmd->add_option("--results", cmp.results, "Results table (CSV, e.g. DIR/results.csv of ntsu doe)")
      ->type_name("RESULTS.csv")
      ->required();
  cmp_cmd->add_option("--out", cmp.out_dir, "Also write DIR/compare.txt and DIR/compare.json")->type_name("DIR");

  studies::OptimizeOptions opt;
  auto* opt_cmd = app.add_subcommand(
      "optimize", "Finds the working velocity and SSC within bounds that minimize max_amplitude_mm "
                  "while keeping furrow_depth_mm at least the target (refined grid on the simulator)");
  add_run_options(*opt_cmd, opt.base);
  opt_cmd->remove_option(opt_cmd->get_option("--cone-index"));
  opt_cmd->add_option("--cone-index", opt.cone_index_MPa, "Cone index (MPa)")->type_name("MPA")->required();
  opt_cmd->add_option("--min-depth", opt.min_depth_mm, "Furrow depth to keep (mm)")->type_name("MM")->capture_default_str();
  std::vector<double> vbounds, sbounds;
  opt_cmd->add_option("--velocity-bounds", vbounds, "Velocity range LOW,HIGH (m/s); default 1.39,2.5")
      ->delimiter(',')
      ->expected(2);
  opt_cmd->add_option("--ssc-bounds", sbounds, "SSC range LOW,HIGH (N/mm); default 2,10")->delimiter(',')->expected(2);
  opt_cmd->add_option("--grid", opt.grid, "Points per axis per refinement")->capture_default_str();
  opt_cmd->add_option("--refinements", opt.refinements, "Refinement levels")->capture_default_str();
  opt_cmd->add_option("--out", opt.out_dir, "Also write DIR/optimize.txt and DIR/optimize.json")->type_name("DIR");
  opt_cmd->add_option("--jobs", opt.jobs, "Threads (0: all cores)")->capture_default_str();

  studies::DoeOptions doe;
  bool doe_no_rsm = false;
  auto* doe_cmd = app.add_subcommand(
      "doe", "Runs a design of experiments in parallel (default: the study's 19-run test) and writes "
             "DIR/results.csv, DIR/results.json, DIR/runs/ (one file per run: a rerun resumes) and the "
             "response surfaces DIR/rsm.txt, DIR/rsm.json");
  add_run_options(*doe_cmd, doe.base);
  doe_cmd->add_option("--design", doe.design, "paper, box-behnken, full-factorial, lhs, or a CSV of runs")
      ->type_name("NAME|FILE.csv")
      ->capture_default_str();
  doe_cmd->add_option("--factors", doe.factors_file, "Factors (TOML); default: the study's Table 5 levels")
      ->type_name("FILE.toml");
  doe_cmd->add_option("--samples", doe.samples, "lhs: number of runs")->capture_default_str();
  doe_cmd->add_option("--centre-points", doe.centre_points, "box-behnken: centre runs")->capture_default_str();
  doe_cmd->add_option("--jobs", doe.jobs, "Threads (0: all cores); results do not depend on it")
      ->capture_default_str();
  doe_cmd->add_flag("--seed-per-run", doe.seed_per_run, "Run seed = --seed + test - 1 (default: one seed for all)");
  doe_cmd->add_flag("--no-rsm", doe_no_rsm, "Skip the response surfaces of the results");
  doe_cmd->add_option("--out", doe.out_dir, "Output directory")->type_name("DIR")->capture_default_str();

  studies::FieldOptions field;
  std::string field_window;
  auto* field_cmd = app.add_subcommand(
      "field", "Processes accelerometer records into the metrics of ntsu simulate: zero-phase "
               "low-pass, drift-free double integration (high-pass), stable phase, FFT amplitude and "
               "main frequency per channel and mean; writes DIR/field.json, displacement.csv, spectrum.csv");
  field_cmd->add_option("--input", field.input, "Record (CSV): a time column time_s and one column per channel")
      ->type_name("FILE.csv")
      ->required();
  field_cmd->add_option("--rate", field.rate_Hz, "Sample rate (Hz); needed without a time column")->type_name("HZ");
  field_cmd->add_option("--columns", field.columns, "Channels, comma-separated (default: all)")->delimiter(',');
  field_cmd->add_option("--unit", field.unit, "m/s2 or g")->capture_default_str();
  field_cmd->add_option("--lowpass", field.lowpass_Hz, "Low-pass cutoff (Hz)")->type_name("HZ")->capture_default_str();
  field_cmd->add_option("--highpass", field.highpass_Hz,
                        "High-pass cutoff of the integration (Hz): amplitudes x0.5 at it, ~1 from 4x it")
      ->type_name("HZ")
      ->capture_default_str();
  field_cmd->add_option("--window", field_window, "Stable phase START:END (s); default: detected")->type_name("START:END");
  field_cmd->add_option("--velocity", field.velocity_m_per_s, "Working velocity of the record (m/s), for validate")
      ->type_name("M_PER_S");
  field_cmd->add_option("--out", field.out_dir, "Output directory")->type_name("DIR")->capture_default_str();

  studies::ValidateOptions val;
  auto* val_cmd = app.add_subcommand(
      "validate", "Field against simulation per speed, like the study's Fig. 8: maximum amplitude and main "
                  "frequency measured and simulated, the error, both in the study's band; without --field "
                  "the study's own validation figures (field_data/reference/field_test.toml)");
  val_cmd->add_option("--field", val.field, "field.json of ntsu field, or a record CSV (repeatable)")->type_name("FILE");
  val_cmd->add_option("--sim", val.sim_dirs, "Output directory of ntsu simulate (repeatable)")->type_name("DIR")->required();
  val_cmd->add_option("--out", val.out_dir, "Output directory")->type_name("DIR")->capture_default_str();

  studies::PlotOptions plot;
  auto* plot_cmd = app.add_subcommand(
      "plot", "Draws what a run, a sweep, a cone test or a field record left in DIR (gnuplot; PNG and "
              "SVG into DIR/plots)");
  plot_cmd->add_option("dir", plot.dir, "Output directory of ntsu simulate, doe, cone or field")->required();
  plot_cmd->add_option("--out", plot.out_dir, "Where the plots go (default DIR/plots)")->type_name("DIR");
  plot_cmd->add_option("--reference", plot.reference,
                       "Reference table for a sweep (default field_data/reference/doe_results_calibration.csv)")
      ->type_name("TABLE.csv");
  plot_cmd->add_option("--gnuplot", plot.gnuplot, "gnuplot program (default $NTSU_GNUPLOT or gnuplot on PATH)");

  studies::RsmOptions rsm;
  rsm.out_dir = "ntsu-rsm";
  auto* rsm_cmd = app.add_subcommand(
      "rsm", "Full quadratic response surface per response in coded factors (least squares), "
             "coefficients with t and p, ANOVA with lack of fit, R^2, adjusted and predicted R^2, "
             "main effects and factor ranking; writes DIR/rsm.txt and DIR/rsm.json");
  rsm_cmd->add_option("--input", rsm.input, "Table (CSV) with the named columns")->type_name("TABLE.csv")->required();
  rsm_cmd->add_option("--factors", rsm.factors, "Factor columns, comma-separated")->delimiter(',')->required();
  rsm_cmd->add_option("--responses", rsm.responses, "Response columns, comma-separated")->delimiter(',')->required();
  rsm_cmd->add_option("--out", rsm.out_dir, "Output directory")->type_name("DIR")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version (CallForHelp derives from Success)
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ntsu: error: " << e.what() << "\nRun 'ntsu --help' or 'ntsu simulate --help'.\n";
    return static_cast<int>(ntsu::ExitCode::bad_input);
  }

  return cli::run_guarded([&]() -> int {
    if (simulate->parsed()) {
      const studies::SimulateReport rep = studies::run_simulate(sim);
      std::cout << rep.summary_text;
    } else if (bench_cmd->parsed() && bench_dem) {
      std::cout << studies::run_dem_bench(dem_bench);
    } else if (bench_cmd->parsed()) {
      for (const char* dem_opt : {"--particles", "--settle-steps", "--pen-steps", "--threads", "--json"})
        if (bench_cmd->count(dem_opt) > 0)
          throw ntsu::InputError(std::string(dem_opt) + ": a DEM option; add --dem (ntsu bench --dem " + dem_opt + " ...)");
      bench.run.write_files = false;
      std::cout << studies::run_bench(bench);
    } else if (cone_cmd->parsed()) {
      const studies::ConeReport rep = studies::run_cone(cone);
      std::cout << rep.summary_text;
      if (rep.interrupted) return static_cast<int>(ExitCode::interrupted);
    } else if (cal_cmd->parsed()) {
      if (cal_fixed_scale) {
        if (!(*cal_fixed_scale > 0.0)) throw ntsu::InputError("--scale: must be > 0");
        cal.dem.bond_scale = *cal_fixed_scale;
        cal.search.max_evaluations = 1;
        cal.fixed_scale = true;
      }
      std::cout << studies::run_calibrate(cal);
    } else if (doe_cmd->parsed()) {
      const studies::DoeReport rep = studies::run_doe(doe);
      std::cout << rep.summary_text;
      if (!doe_no_rsm && !rep.interrupted) {
        std::cout << studies::doe_response_surfaces(rep, doe.out_dir);
      }
      if (rep.interrupted) return static_cast<int>(ExitCode::interrupted);
    } else if (field_cmd->parsed()) {
      if (!field_window.empty()) {
        const auto colon = field_window.find(':');
        if (colon == std::string::npos) throw ntsu::InputError("window: expected START:END in seconds (got '" + field_window + "')");
        try {
          field.window_s = std::pair{std::stod(field_window.substr(0, colon)), std::stod(field_window.substr(colon + 1))};
        } catch (const std::exception&) {
          throw ntsu::InputError("window: expected START:END in seconds (got '" + field_window + "')");
        }
      }
      std::cout << studies::run_field(field);
    } else if (val_cmd->parsed()) {
      std::cout << studies::run_validate(val);
    } else if (plot_cmd->parsed()) {
      std::cout << studies::run_plot(plot).summary_text;
    } else if (rsm_cmd->parsed()) {
      rsm.version = "ntsu " + studies::ntsu_version();
      std::cout << studies::run_rsm(rsm);
    } else if (fit_cmd->parsed()) {
      std::cout << studies::run_fit(fit);
    } else if (cmp_cmd->parsed()) {
      std::cout << studies::run_compare(cmp);
    } else if (opt_cmd->parsed()) {
      if (vbounds.size() == 2) {
        opt.velocity_min_m_per_s = vbounds[0];
        opt.velocity_max_m_per_s = vbounds[1];
      }
      if (sbounds.size() == 2) {
        opt.ssc_min_N_per_mm = sbounds[0];
        opt.ssc_max_N_per_mm = sbounds[1];
      }
      std::cout << studies::run_optimize(opt);
    }
    return 0;
  });
}
