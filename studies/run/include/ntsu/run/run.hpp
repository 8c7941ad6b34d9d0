#pragma once
/// One run of the row unit: settings, time series, event log, metrics, and the pipeline that makes
/// them: build (model, soil, integrator) -> drive -> metrics. The inputs are resolved before
/// (resolve.hpp) and the outputs written after (outputs.hpp).
///
/// The soil is chosen by name (RunSettings::soil_model) and plugged in at the seam
/// (model/soil_interface.hpp): an instantaneous soil answers the equations directly; a stateful
/// soil is advanced once per coupling interval along the integrated trajectory and its loads are
/// held over the next interval. Every soil model's time series goes through the same
/// compute_metrics(), so all modes give the same keys computed the same way.
///
/// simulate() is a pure function of its inputs (thread-safe; a sweep calls it from many threads).

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/model/row_unit.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"
#include "ntsu/solvers/integrator.hpp"
#include "ntsu/run/metrics.hpp"

namespace ntsu::studies {

/// The soil models a run can use, by name: "surrogate" (default), "dem" (the full DEM mode).
[[nodiscard]] const std::vector<std::string>& soil_model_names();

struct RunSettings {
  std::string soil_model = "surrogate";     ///< one of soil_model_names() (dem: run through dem_run.hpp)
  double velocity_m_per_s = 1.94;           ///< working velocity, 0.1-10 m/s
  std::optional<double> ssc_N_per_mm;       ///< downforce-spring stiffness; unit card's if unset
  std::optional<std::string> contact_law;   ///< handle contact law; unit card's if unset
  double duration_s = 2.5;
  double settle_s = 1.0;                    ///< metrics from settle_s to duration_s
  std::uint64_t seed = 1;
  std::string roughness = "B";              ///< ISO 8608 class A-H, or "none"
  bool heterogeneity = true;
  std::string integrator = "cvode";
  double sample_rate_Hz = 1000.0;
  double relative_tolerance = 1e-5;   ///< metrics agree with 1e-8 to 4 digits
  double max_step_s = 5e-3;
  double drop_clearance_m = 0.02;           ///< lowest part above the surface at t = 0
  long max_steps = 500'000;                 ///< step budget of the integrator for the run
  model::ModelSwitches switches{};
  std::optional<std::array<double, model::kStateSize>> initial_state;  ///< default: hanging

  /// Every problem, naming the option and its allowed range.
  [[nodiscard]] std::vector<std::string> validate() const;
};

/// Sampled outputs (SI units), one vector per channel of channels.hpp.
struct TimeSeries {
  std::vector<double> time_s, frame_y_m, frame_acceleration_m_per_s2, link_angle_rad,
      arm_angle_rad, press_arm_angle_rad, gauge_wheel_bottom_y_m, opener_bottom_y_m,
      furrow_depth_m, seeding_intensity_m, handle_force_N, opener_vertical_N, opener_draft_N,
      gauge_wheel_vertical_N, press_wheel_vertical_N, total_vertical_N, total_horizontal_N,
      spring_force_N;
  void reserve(std::size_t n);
  /// Appends one sample: time and every channel's value at it.
  void append(double t, const model::Observation& o);
  [[nodiscard]] std::size_t size() const { return time_s.size(); }
};

struct EventRecord {
  double time_s = 0.0;
  model::EventKind kind{};
  bool onset = true;
  double approach_velocity_m_per_s = 0.0;  ///< at onset
  double peak_force_N = 0.0;               ///< of the episode, at its end
  double link_angle_rad = 0.0;
  double arm_angle_rad = 0.0;
  [[nodiscard]] std::string_view name() const;
};

/// What only the integrator's every step sees (not the samples): the handle's largest force and
/// the time the arm spends on the handle, both within the metrics window.
struct StepStatistics {
  double peak_handle_force_in_window_N = 0.0;
  double time_on_stop_in_window_s = 0.0;
};

/// The stable phase over which metrics are taken: samples with settle <= t < duration.
struct MetricsWindow {
  double settle_s = 1.0;
  double duration_s = 2.5;
  double sample_rate_Hz = 1000.0;
};

/// Whether a sample at t comes before the metrics window (settle, less a round-off margin): the
/// one definition of its start, for compute_metrics and for runs that keep only the window.
[[nodiscard]] inline bool before_metrics_window(double t, double settle_s) { return t < settle_s - 1e-9; }

/// The one metrics function (MODEL.md section 6) that every soil model's run goes through.
[[nodiscard]] RunMetrics compute_metrics(const TimeSeries& series, const std::vector<EventRecord>& events,
                                         const StepStatistics& steps, const MetricsWindow& window);

struct RunResult {
  TimeSeries series;
  std::vector<EventRecord> events;
  StepStatistics step_statistics;
  RunMetrics metrics;
  solvers::IntegratorStatistics solver;
  model::UnitParams unit;  ///< as run (SSC and contact law applied)
  std::string soil_model;  ///< the soil model's name
  long exchanges = 0;      ///< coupling exchanges (stateful soils; 0 for the surrogate)
  bool stopped = false;    ///< stopped early by RunControl (a checkpoint holds the rest)
  double stopped_at_s = 0.0;
};

/// Checkpoints of a long run with a stateful soil. After each exchange the pipeline calls
/// after_exchange(t, state): `state()` serializes the pipeline's own state (the unit, the
/// integrator's restart data, the series and events so far; not the soil, which the caller saves
/// beside it); returning true stops the run there. A run given `resume_state` (bytes from such a
/// state(), with the soil restored by the caller to the same exchange) continues bit-identically.
/// after_sample(series), any soil model: called after each sample the run keeps, with the series
/// so far (a sample is appended and never changed after).
struct RunControl {
  std::function<bool(double t, const std::function<std::string()>& state)> after_exchange;
  std::string resume_state;
  std::function<void(const TimeSeries& series)> after_sample;
};

/// The soil of a run as the pipeline plugs it in: an instantaneous soil or a stateful one.
struct SoilSlot {
  std::string name;
  const model::SoilEnvironment* instantaneous = nullptr;
  model::StatefulSoil* stateful = nullptr;
};

/// Unit parameters with the run's overrides (SSC, contact law) applied.
[[nodiscard]] model::UnitParams apply_overrides(const model::UnitParams& unit,
                                                const RunSettings& settings);

/// The surrogate of a run: the soil card with the run's roughness and heterogeneity fields.
[[nodiscard]] soil_surrogate::TerrainSettings terrain_settings(const RunSettings& settings);

/// What a run keeps of its samples.
enum class Keep {
  /// every sample from t = 0 (what ntsu simulate writes), and each soil episode's peak force
  everything,
  /// only what the metrics read: the samples of the metrics window (settle <= t), so the samples
  /// before it are not observed; the metrics, the events' times and the solver's statistics are the
  /// same, bit for bit, but a soil episode's peak force counts only the window's samples. For
  /// sweeps and studies, which keep nothing but the metrics.
  metrics,
};

/// A run on the soil model named by settings.soil_model, built from the soil card.
/// Throws InputError for invalid settings, solvers::SolverError on solver failure.
[[nodiscard]] RunResult simulate(const model::UnitParams& unit, const soil_surrogate::SoilCard& soil,
                                 const RunSettings& settings, Keep keep = Keep::everything,
                                 RunControl* control = nullptr);

/// The pipeline's build-drive-metrics on a given soil (the seam's test entry: any soil model).
/// `unit` must already have the run's overrides applied and be valid.
[[nodiscard]] RunResult simulate_on(const model::UnitParams& unit, const SoilSlot& soil,
                                    const RunSettings& settings, RunControl* control = nullptr,
                                    Keep keep = Keep::everything);

}  // namespace ntsu::studies
