#include "ntsu/errors.hpp"
#include "ntsu/run/commands.hpp"

#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <unistd.h>
#include <cmath>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"
#include "ntsu/run/outputs.hpp"

namespace ntsu::studies {
namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

/// The run settings with the options given in the field's units applied.
RunSettings effective_settings(const SimulateOptions& o) {
  RunSettings s = o.settings;
  if (o.velocity_kmh) {
    if (!(std::isfinite(*o.velocity_kmh) && *o.velocity_kmh >= 0.36 && *o.velocity_kmh <= 36.0)) {
      throw InputError(
          fmt::format("velocity-kmh: must be in [0.36, 36] km/h (0.1-10 m/s) (got {})", *o.velocity_kmh));
    }
    s.velocity_m_per_s = *o.velocity_kmh / 3.6;
  }
  return s;
}

ResolvedInputs load_inputs(const SimulateOptions& o) {
  if (o.soil_card && o.cone_index_MPa) {
    throw InputError("soil: give either --soil FILE or --cone-index MPA, not both");
  }
  if (o.cone_index_MPa && !(std::isfinite(*o.cone_index_MPa) && *o.cone_index_MPa > 0.0 &&
                            *o.cone_index_MPa <= 5.0)) {
    throw InputError(fmt::format("cone-index: must be in (0, 5] MPa (got {})",
                                            *o.cone_index_MPa));
  }
  ResolvedInputs in;
  in.unit = o.unit_card ? field_data::load_unit_card(*o.unit_card) : field_data::builtin_unit();
  const double ci = o.cone_index_MPa.value_or(0.18);
  in.soil = o.soil_card ? field_data::load_soil_card(*o.soil_card)
                        : field_data::builtin_soil_for_cone_index(ci);
  Json j;
  j["unit_card"] = o.unit_card ? o.unit_card->string() : "built-in field_data/units/reference_unit.toml";
  j["unit_name"] = in.unit.name;
  j["soil_card"] = o.soil_card ? o.soil_card->string() : "built-in " + in.soil.name;
  j["soil_name"] = in.soil.name;
  j["soil_status"] = in.soil.status;
  j["cone_index_MPa"] = in.soil.cone_index.mean_0_100mm() / 1e6;
  const RunSettings settings = effective_settings(o);
  const model::UnitParams run_unit = apply_overrides(in.unit, settings);
  j["ssc_N_per_mm"] = run_unit.spring.stiffness_N_per_m / 1000.0;
  j["contact_law"] = std::string(model::contact_law_name(run_unit.handle.contact.law));
  j["set_depth_mm"] = run_unit.handle.set_depth_m * 1e3;
  const Json settings_j = settings_json(settings);
  for (const auto& [k, v] : settings_j.items()) {
    if (!j.contains(k)) j[k] = v;
  }
  in.json = j;
  return in;
}

namespace {

std::string human_summary(const RunResult& r, const Json& inputs, double wall) {
  const RunMetrics& m = r.metrics;
  return fmt::format(
      "ntsu {} simulate: {:.3g} m/s, SSC {:.3g} N/mm, CI {:.3g} MPa ({}), seed {}, {} s ({} "
      "integrator)\n"
      "  seeding intensity   {:8.2f} mm   (furrow depth {:.2f} mm, cv {:.3f})\n"
      "  vertical force      {:8.1f} N    (std {:.1f} N; opener {:.1f}, gauge wheels {:.1f}, press {:.1f})\n"
      "  max amplitude       {:8.3f} mm   at {:.3f} Hz (window {:.3f} s, resolution {:.3f} Hz)\n"
      "  interpolated peak   {:8.3f} mm   at {:.3f} Hz (Hann)\n"
      "  impacts             {:8d}      ({:.2f}/s, peak {:.1f} N, on stop {:.1f}% of the window)\n"
      "  frame accel RMS     {:8.3f} m/s^2\n"
      "  {} events, {} steps, {} rhs evaluations, wall {:.2f} ms\n",
      ntsu_version(), inputs.value("velocity_m_per_s", 0.0), inputs.value("ssc_N_per_mm", 0.0),
      inputs.value("cone_index_MPa", 0.0), inputs.value("soil_status", std::string()),
      inputs.value("seed", std::uint64_t{0}), inputs.value("duration_s", 0.0),
      inputs.value("integrator", std::string()), m.seeding_intensity_mm, m.furrow_depth_mm,
      m.furrow_depth_cv, m.vertical_force_N, m.vertical_force_std_N, m.opener_vertical_force_N,
      m.gauge_wheel_force_N, m.press_wheel_force_N, m.max_amplitude_mm, m.main_frequency_Hz,
      m.window_length_s, m.frequency_resolution_Hz, m.max_amplitude_interp_mm,
      m.main_frequency_interp_Hz, m.impacts, m.impact_rate_per_s, m.peak_contact_force_N,
      100.0 * m.time_on_stop_fraction, m.frame_acceleration_rms_m_per_s2, r.events.size(),
      r.solver.steps, r.solver.rhs_evaluations, 1e3 * wall);
}

}  // namespace

SimulateReport run_simulate(const SimulateOptions& o) {
  const ResolvedInputs in = load_inputs(o);
  const RunSettings settings = effective_settings(o);
  // Validate everything before any file is touched.
  std::vector<std::string> problems = settings.validate();
  if (problems.empty()) {
    for (auto& p : apply_overrides(in.unit, settings).validate()) problems.push_back(p);
  }
  if (!problems.empty()) {
    std::string s;
    for (const auto& p : problems) s += (s.empty() ? "" : "\n") + p;
    throw InputError(s);
  }
  if (o.write_files) check_output_directory(o.out_dir);

  SimulateReport rep;
  const auto t0 = Clock::now();
  rep.result = simulate(in.unit, in.soil, settings);
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (o.write_files) write_run_outputs(o.out_dir, rep.result, in.json, settings.seed);
  rep.summary_text = human_summary(rep.result, in.json, rep.wall_time_s);
  if (o.write_files) rep.summary_text += "  wrote " + o.out_dir.string() + "/{timeseries.csv,events.csv,summary.json}\n";
  return rep;
}

}  // namespace ntsu::studies
