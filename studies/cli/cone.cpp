// ntsu cone: its options and what it runs.
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "ntsu/dem_studies/cone.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_cone(CLI::App& app) {
  static studies::ConeOptions cone;
  auto* cone_cmd = app.add_subcommand(
      "cone", "Virtual cone-penetrometer test in the mini-DEM (MODEL.md section 7): packs and settles the "
              "bed, bonds it, pushes the 60 deg, 12.83 mm cone at 30 mm/s to 100 mm; writes DIR/cone_index.csv "
              "and DIR/summary.json; Ctrl-C leaves a checkpoint that --resume continues");
  add_dem_inputs(*cone_cmd, cone.dem);
  auto* cone_params = cone_cmd->get_option("--params");
  cone_params->excludes(cone_cmd->get_option("--set"));
  cone_cmd->get_option("--particles")->excludes(cone_cmd->get_option("--bed-height"));
  cone_cmd->add_option("--seed", cone.seed, "Packing seed (radii and positions)")->capture_default_str()->check(non_negative_integer());
  cone_cmd->add_option("--vtk-every", cone.vtk_every, "Write VTK snapshots into DIR/vtk every N steps (0: none)")
      ->capture_default_str();
  cone_cmd->add_option("--out", cone.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  cone_cmd->add_flag("--resume", cone.resume, "Continue the checkpoint saved in DIR");
  cone_cmd->add_option("--checkpoint-every", cone.checkpoint_every_s, "Save a checkpoint every S seconds of wall time")
      ->type_name("S")
      ->capture_default_str();
  static bool no_progress = false;
  cone_cmd->add_flag("--no-progress", no_progress, "No progress bar");
  cone_cmd->add_option("--stop-after-steps", cone.stop_after_steps, "Stop (as Ctrl-C would) after N steps")
      ->group("");  // for tests
  return {cone_cmd, [=]() -> int {
    if (!(std::isfinite(cone.checkpoint_every_s) && cone.checkpoint_every_s > 0.0))
      throw InputError("--checkpoint-every: must be > 0 s (got " + std::to_string(cone.checkpoint_every_s) + ")");
    cone.progress = !no_progress;
    const studies::ConeReport rep = studies::run_cone(cone);
    std::cout << rep.summary_text;
    if (rep.interrupted) return static_cast<int>(ExitCode::interrupted);
    return 0;
  }};
}

}  // namespace ntsu::cli
