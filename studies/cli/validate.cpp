// ntsu validate: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/field/field.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_validate(CLI::App& app) {
  static studies::ValidateOptions val;
  auto* val_cmd = app.add_subcommand(
      "validate", "Field against simulation per speed, like the study's Fig. 8: maximum amplitude and main "
                  "frequency measured and simulated, the error, both in the study's band; without --field "
                  "the study's own validation figures (field_data/reference/field_test.toml)");
  val_cmd->add_option("--field", val.field, "field.json of ntsu field, or a record CSV (repeatable)")->type_name("FILE");
  val_cmd->add_option("--sim", val.sim_dirs, "Output directory of ntsu simulate (repeatable)")->type_name("DIR")->required();
  val_cmd->add_option("--out", val.out_dir, "Output directory")->type_name("DIR")->capture_default_str();
  return {val_cmd, [=]() -> int {
    std::cout << studies::run_validate(val);
    return 0;
  }};
}

}  // namespace ntsu::cli
