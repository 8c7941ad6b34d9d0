#include "ntsu/errors.hpp"
#include "ntsu/run/commands.hpp"

#include <fmt/format.h>

#include <chrono>
#include <optional>
#include <filesystem>
#include <unistd.h>
#include <cmath>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"
#include "ntsu/run/dem_run.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/jobs.hpp"

namespace ntsu::studies {
namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

namespace {

std::string human_summary(const RunResult& r, const Json& inputs, double wall) {
  const RunMetrics& m = r.metrics;
  return fmt::format(
      "ntsu {} simulate: {:.3g} m/s, SSC {:.3g} N/mm, {}, seed {}, {} s ({} "
      "integrator)\n"
      "  seeding intensity   {:8.2f} mm   (furrow depth {:.2f} mm, cv {:.3f})\n"
      "  vertical force      {:8.1f} N    (std {:.1f} N; opener {:.1f}, gauge wheels {:.1f}, press {:.1f})\n"
      "  max amplitude       {:8.3f} mm   at {:.3f} Hz (window {:.3f} s, resolution {:.3f} Hz)\n"
      "  interpolated peak   {:8.3f} mm   at {:.3f} Hz (Hann)\n"
      "  impacts             {:8d}      ({:.2f}/s, peak {:.1f} N, on stop {:.1f}% of the window)\n"
      "  frame accel RMS     {:8.3f} m/s^2\n"
      "  {} events, {} steps, {} rhs evaluations, wall {:.2f} ms\n",
      ntsu_version(), inputs.value("velocity_m_per_s", 0.0), inputs.value("ssc_N_per_mm", 0.0),
      inputs.contains("bed_set")
          ? fmt::format("DEM bed of set {}", inputs.value("bed_set", std::string()))
          : fmt::format("CI {:.3g} MPa ({})", inputs.value("cone_index_MPa", 0.0), inputs.value("soil_status", std::string())),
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
  // Resolve and validate everything before any file is touched.
  const RunBase in = resolve_run_base(o);
  const RunSettings& settings = in.settings;
  SimulateReport rep;
  if (o.replicates < 1 || o.replicates > 100000)
    throw InputError(fmt::format("--replicates: must be in [1, 100000] (got {})", o.replicates));
  if (settings.soil_model == "dem" && o.replicates > 1)
    throw InputError("--replicates: the DEM mode's soil is its bed, one realization; replicates are the surrogate's "
                     "random fields on other seeds");
  if (settings.soil_model == "dem") {
    DemRunReport d = run_dem(in, o.dem, o.out_dir, o.write_files);
    rep.result = std::move(d.result);
    rep.wall_time_s = d.wall_time_s;
    rep.interrupted = d.interrupted;
    if (d.interrupted) {
      rep.summary_text = d.text;
      return rep;
    }
    rep.summary_text = human_summary(rep.result, d.inputs, rep.wall_time_s) + d.text;
    if (o.write_files) rep.summary_text += "  wrote " + o.out_dir.string() + "/{timeseries.csv,events.csv,summary.json}\n";
    return rep;
  }
  if (o.write_files) check_output_directory(o.out_dir);

  const auto t0 = Clock::now();
  // timeseries.csv is formatted and written on the other core while the run goes
  std::optional<TimeseriesStream> stream;
  RunControl control;
  if (o.write_files) {
    stream.emplace(o.out_dir, in.json, settings.seed);
    control.after_sample = [&](const TimeSeries& s) { stream->sample(s); };
  }
  rep.result = simulate(in.unit, in.soil, settings, Keep::everything, &control);
  if (stream) stream->finish();
  Json extra = Json::object();
  std::string replicate_text;
  if (o.replicates > 1) {
    // the same settings on the next seeds (the job pool; each result by its index)
    std::vector<RunMetrics> all(static_cast<std::size_t>(o.replicates));
    all[0] = rep.result.metrics;
    parallel_for(all.size() - 1, 0, [&](std::size_t i) {
      RunSettings s = settings;
      s.seed = settings.seed + i + 1;
      all[i + 1] = simulate(in.unit, in.soil, s, Keep::metrics).metrics;
    });
    extra["replicates"] = replicate_statistics(all);
    extra["replicates"]["seeds"] = {settings.seed, settings.seed + all.size() - 1};
    const Json& m = extra["replicates"]["metrics"];
    replicate_text = fmt::format("  {} replicates (seeds {}-{}): mean, sd and 95% interval of the mean\n", all.size(),
                                 settings.seed, settings.seed + all.size() - 1);
    for (const char* k : {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm", "main_frequency_Hz"}) {
      replicate_text += fmt::format("    {:<22} {:10.4g} sd {:8.3g}  [{:.4g}, {:.4g}]\n", k, m[k]["mean"].get<double>(),
                                    m[k]["std"].get<double>(), m[k]["ci95"][0].get<double>(), m[k]["ci95"][1].get<double>());
    }
  }
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (o.write_files) write_run_outputs(o.out_dir, rep.result, in.json, settings.seed, extra, &*stream);
  rep.summary_text = human_summary(rep.result, in.json, rep.wall_time_s) + replicate_text;
  if (o.write_files) rep.summary_text += "  wrote " + o.out_dir.string() + "/{timeseries.csv,events.csv,summary.json}\n";
  return rep;
}

}  // namespace ntsu::studies
