// Options and validators shared by several commands.
#include "commands.hpp"

#include "ntsu/dem_studies/cone.hpp"
#include "ntsu/model/contact_law.hpp"

#include <string>

namespace ntsu::cli {

/// For unsigned options: "-1" would wrap around; refuse it naming what was given.
CLI::Validator non_negative_integer() {
  return CLI::TypeValidator<std::uint64_t>("a non-negative integer") &
         CLI::Validator(
             [](std::string& text) {
               return text.find('-') == std::string::npos ? std::string() : "must be an integer >= 0 (got " + text + ")";
             },
             "", "non-negative");
}

/// For integer options with a range: the range and what was given, before any wrap-around.
CLI::Validator integer_in(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) {
        long long v = 0;
        std::size_t used = 0;
        try {
          v = std::stoll(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used != text.size() || v < lo || v > hi)
          return "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " + text + ")";
        return std::string();
      },
      "N", "integer range");
}

/// For bool options: the words CLI11 accepts, named in the error.
CLI::Validator boolean_word() {
  return CLI::Validator(
      [](std::string& text) {
        static const char* ok[] = {"true", "false", "1", "0", "yes", "no", "on", "off"};
        for (const char* w : ok)
          if (text == w) return std::string();
        return "must be true or false (got '" + text + "')";
      },
      "BOOL", "boolean");
}

/// Options shared by simulate and bench.
void add_run_options(CLI::App& cmd, ntsu::studies::SimulateOptions& o) {
  auto& s = o.settings;
  cmd.add_option("--soil-model", s.soil_model, "Soil model: surrogate (reduced law, default) or dem (full DEM mode)")
      ->type_name("NAME")
      ->capture_default_str();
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
      ->check(non_negative_integer());
  cmd.add_option("--roughness", s.roughness, "ISO 8608 roughness class A-H, or none")
      ->type_name("CLASS|none")
      ->capture_default_str();
  cmd.add_option("--heterogeneity", s.heterogeneity,
                 "Lognormal cone-index heterogeneity along the travel (true/false)")
      ->check(boolean_word())
      ->type_name("BOOL")
      ->capture_default_str();
  cmd.add_option("--integrator", s.integrator, "cvode (BDF, default) or gsl (RK8PD cross-check)")
      ->type_name("NAME")
      ->capture_default_str();
  cmd.add_option("--contact-law", s.contact_law,
                 "Arm-handle contact law: " + ntsu::model::contact_law_name_list() + "; default: unit card (" +
                     std::string(ntsu::model::contact_law_name(ntsu::model::ContactLaw::linear_damped)) + ")")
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

void add_dem_mode_options(CLI::App& cmd, ntsu::studies::DemModeOptions& d, bool single_run, bool bed) {
  const std::string group = "Full DEM mode (--soil-model dem)";
  if (bed) {
    cmd.add_option("--bed", d.bed_file, "Bed file made by `ntsu bed` (the DEM mode's soil)")
        ->type_name("FILE")
        ->group(group);
    cmd.add_option("--set", d.set, "Require the bed to be of this parameter set: calibrated, scaled_1, scaled_2")
        ->type_name("NAME")
        ->group(group);
  }
  cmd.add_option("--patch-length", d.patch_length_m,
                 "Moving patch length (m): at least the bodies' extent + 0.1 m, at most the bed; 0: the whole bed; "
                 "default: the bodies' extent + 0.2 m")
      ->type_name("M")
      ->group(group);
  cmd.add_option("--patch-width", d.patch_width_m,
                 "Width of the patch's moving core across the travel (m), centred on the unit; beyond it the soil "
                 "stays fixed; at least the bodies' width + 0.1 m; default: the bed's whole width")
      ->type_name("M")
      ->group(group);
  cmd.add_option("--patch-depth", d.patch_depth_m,
                 "Depth of the patch's moving core below the surface (m); below it the soil stays fixed; at least "
                 "the set depth + 0.05 m; default: the bed's whole height")
      ->type_name("M")
      ->group(group);
  cmd.add_option("--coupling-interval", d.coupling_interval_s,
                 "Exchange interval of the serial staggered coupling (s), a whole multiple of --dem-step")
      ->type_name("S")
      ->capture_default_str()
      ->group(group);
  cmd.add_option("--dem-step", d.dem_step_s, "DEM time step (s), at most the engine's stability limit")
      ->type_name("S")
      ->capture_default_str()
      ->group(group);
  cmd.add_option("--threads", d.threads, "DEM threads (0: every core; results are bit-identical for a given count)")
      ->capture_default_str()
      ->group(group);
  if (!single_run) return;
  cmd.add_option("--vtk-every", d.vtk_every_s, "VTK snapshots of particles and bodies every S simulated seconds (0: none)")
      ->type_name("S")
      ->capture_default_str()
      ->group(group);
  cmd.add_flag("--resume", d.resume, "Continue the unfinished run checkpointed in --out")->group(group);
  cmd.add_option("--checkpoint-every", d.checkpoint_every_s, "Wall time between checkpoints (s)")
      ->type_name("S")
      ->capture_default_str()
      ->group(group);
  cmd.add_flag("!--no-progress", d.progress, "No progress bar")->group(group);
  cmd.add_option("--stop-after-intervals", d.stop_after_intervals, "Stop (as if interrupted) after N intervals")
      ->group("");
}

/// The run options the user gave on `cmd`, for the commands to refuse those they cannot honour.
void record_given(const CLI::App& cmd, ntsu::studies::SimulateOptions& o) {
  for (const CLI::Option* opt : cmd.get_options()) {
    if (opt->count() > 0 && !opt->get_lnames().empty()) o.given.push_back("--" + opt->get_lnames().front());
  }
}

/// Options shared by cone and calibrate.
void add_dem_inputs(CLI::App& cmd, studies::DemInputOptions& d) {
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
}

}  // namespace ntsu::cli
