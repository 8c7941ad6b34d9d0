// ntsu cone: its options and what it runs.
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
  cone_cmd->add_option("--stop-after-steps", cone.stop_after_steps, "Stop (as Ctrl-C would) after N steps")
      ->group("");  // for tests
  return {cone_cmd, [=]() -> int {
    const studies::ConeReport rep = studies::run_cone(cone);
    std::cout << rep.summary_text;
    if (rep.interrupted) return static_cast<int>(ExitCode::interrupted);
    return 0;
  }};
}

}  // namespace ntsu::cli
