// ntsu bed: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/dem_studies/bed.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_bed(CLI::App& app) {
  static studies::BedOptions bed;
  static std::optional<std::filesystem::path> check;
  static bool no_progress = false;
  auto* cmd = app.add_subcommand(
      "bed", "Prepares the co-simulation's particle bed (MODEL.md section 8): fills the bin on a jittered lattice, "
             "settles it unbonded with the calibrated set's contact parameters (the three sets share one packing), "
             "bonds it with the set's bond parameters and writes the bed file FILE; Ctrl-C leaves a checkpoint "
             "that --resume continues");
  cmd->add_option("--set", bed.set, "The study's parameter set: calibrated (default, Table 2), scaled_1, scaled_2 (Table 3)")
      ->check(CLI::IsMember({"calibrated", "scaled_1", "scaled_2"}));
  cmd->add_option("--params", bed.params_file, "DEM parameter file instead of --set (TOML; template "
                                               "field_data/dem/study_calibrated.toml; its [test] section is not used)")
      ->type_name("FILE.toml");
  auto* length = cmd->add_option("--length", bed.length_m, "Bin length along the travel, x (default 3.0 m)")->type_name("M");
  auto* width = cmd->add_option("--width", bed.width_m, "Bin width, y (default 0.6 m)")->type_name("M");
  auto* height = cmd->add_option("--height", bed.height_m, "Settled bed height; sets the particle count (default 0.21 m)")
                     ->type_name("M");
  auto* seed = cmd->add_option("--seed", bed.seed, "Packing seed (radii and positions)")->capture_default_str()->check(non_negative_integer());
  cmd->add_option("--threads", bed.threads, "Threads (0: every core; results do not depend on it)")->capture_default_str();
  auto* out = cmd->add_option("--out", bed.out, "The bed file to write")->type_name("FILE");
  auto* resume = cmd->add_flag("--resume", bed.resume, "Continue the checkpoint FILE.checkpoint.bin beside --out FILE");
  cmd->add_flag("--no-progress", no_progress, "No progress bar");
  auto* every = cmd->add_option("--checkpoint-every", bed.checkpoint_every_s, "Save a checkpoint every S seconds of wall time")
                    ->type_name("S")->capture_default_str();
  auto* stop = cmd->add_option("--stop-after-steps", bed.stop_after_steps, "Stop (as Ctrl-C would) after N steps")
                   ->group("");  // for tests
  cmd->add_option("--check", check, "Verify a bed file (checksums; with --set or --params, its parameters) and print its header")
      ->type_name("FILE")
      ->group("");
  return {cmd, [=]() -> int {
    if (check) {
      for (const CLI::Option* o : {length, width, height, seed, out, resume, every, stop})
        if (o->count() > 0)
          throw InputError("--check verifies a bed file and takes no other options than --set or --params (got " +
                           o->get_name() + ")");
      std::cout << studies::check_bed(*check, bed.set, bed.params_file);
      return 0;
    }
    bed.progress = !no_progress;
    const studies::BedReport rep = studies::run_bed(bed);
    std::cout << rep.text;
    return rep.interrupted ? static_cast<int>(ExitCode::interrupted) : 0;
  }};
}

}  // namespace ntsu::cli
