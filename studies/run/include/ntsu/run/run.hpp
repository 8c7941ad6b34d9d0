#pragma once
/// One run of the row unit over the soil surrogate: settings, time series, event log, metrics.
/// simulate() is a pure function of its inputs (thread-safe; a sweep calls it from many threads).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ntsu/model/row_unit.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"
#include "ntsu/solvers/integrator.hpp"
#include "ntsu/run/metrics.hpp"

namespace ntsu::studies {

struct RunSettings {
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

/// Sampled outputs (SI units).
struct TimeSeries {
  std::vector<double> time_s, frame_y_m, frame_acceleration_m_per_s2, link_angle_rad,
      arm_angle_rad, press_arm_angle_rad, gauge_wheel_bottom_y_m, opener_bottom_y_m,
      furrow_depth_m, seeding_intensity_m, handle_force_N, opener_vertical_N, opener_draft_N,
      gauge_wheel_vertical_N, press_wheel_vertical_N, total_vertical_N, total_horizontal_N,
      spring_force_N;
  void reserve(std::size_t n);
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

struct RunResult {
  TimeSeries series;
  std::vector<EventRecord> events;
  RunMetrics metrics;
  solvers::IntegratorStatistics solver;
  model::UnitParams unit;  ///< as run (SSC and contact law applied)
};

/// Unit parameters with the run's overrides (SSC, contact law) applied.
[[nodiscard]] model::UnitParams apply_overrides(const model::UnitParams& unit,
                                                const RunSettings& settings);

/// Throws std::invalid_argument for invalid settings, solvers::SolverError on solver failure.
[[nodiscard]] RunResult simulate(const model::UnitParams& unit, const soil_surrogate::SoilCard& soil,
                                 const RunSettings& settings);

}  // namespace ntsu::studies
