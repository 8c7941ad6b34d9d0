// ntsu field: its options and what it runs.
#include <iostream>

#include "commands.hpp"
#include "ntsu/field/field.hpp"

namespace ntsu::cli {

// The options live as long as the program: each command is registered once, by main().
Command add_field(CLI::App& app) {
  static studies::FieldOptions field;
  static std::string field_window;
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
  return {field_cmd, [=]() -> int {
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
    return 0;
  }};
}

}  // namespace ntsu::cli
