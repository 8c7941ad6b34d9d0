#include "ntsu/errors.hpp"
#include "ntsu/run/run.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"
#include "ntsu/solvers/driver.hpp"

namespace ntsu::studies {
namespace {

using model::EventKind;
using model::kEventCount;

void check(std::vector<std::string>& p, bool ok, const std::string& message) {
  if (!ok) p.push_back(message);
}

std::string fmt_range(const char* key, const char* range, double got) {
  std::ostringstream m;
  m << key << ": must be " << range << " (got " << got << ")";
  return m.str();
}

/// Collects samples, the event log and per-episode peaks while the driver integrates.
class RunObserver final : public solvers::IntegrationObserver {
 public:
  RunObserver(const model::RowUnit& m, const model::SoilEnvironment& soil, model::ContactLatch& latch,
              RunResult& out, double settle_s)
      : m_(m), soil_(soil), latch_(latch), out_(out), settle_(settle_s) {}

  void start(double t0, std::span<const double> y) {
    std::array<double, kEventCount> g{};
    model::event_functions(m_, soil_, t0, y, g);
    for (std::size_t i = 0; i < kEventCount; ++i) in_contact_[i] = g[i] < 0.0;
    if (in_contact_[0]) on_stop_since_ = t0;
  }

  void on_sample(double t, std::span<const double> y) override {
    const model::Observation o = model::observe(m_, soil_, latch_, t, y);
    TimeSeries& s = out_.series;
    s.time_s.push_back(t);
    s.frame_y_m.push_back(o.frame_com_y_m);
    s.frame_acceleration_m_per_s2.push_back(o.frame_vertical_acceleration_m_per_s2);
    s.link_angle_rad.push_back(o.link_angle_rad);
    s.arm_angle_rad.push_back(o.arm_angle_rad);
    s.press_arm_angle_rad.push_back(o.press_arm_angle_rad);
    s.gauge_wheel_bottom_y_m.push_back(o.gauge_wheel_bottom_y_m);
    s.opener_bottom_y_m.push_back(o.opener_bottom_y_m);
    s.furrow_depth_m.push_back(o.furrow_depth_m);
    s.seeding_intensity_m.push_back(o.seeding_intensity_m);
    s.handle_force_N.push_back(o.handle_force_N);
    s.opener_vertical_N.push_back(o.opener.vertical_N);
    s.opener_draft_N.push_back(o.opener.horizontal_N);
    s.gauge_wheel_vertical_N.push_back(o.gauge_wheel.vertical_N);
    s.press_wheel_vertical_N.push_back(o.press_wheel.vertical_N);
    s.total_vertical_N.push_back(o.total_vertical_soil_force_N);
    s.total_horizontal_N.push_back(o.total_horizontal_soil_force_N);
    s.spring_force_N.push_back(o.spring_force_N);
    const double soil_peaks[3] = {o.gauge_wheel.vertical_N, o.opener.vertical_N, o.press_wheel.vertical_N};
    for (std::size_t i = 0; i < 3; ++i) peak_[2 + i] = std::max(peak_[2 + i], soil_peaks[i]);
  }

  void on_step(double t, std::span<const double> y) override {
    const model::StopForces f = model::stop_forces(m_, latch_, y);
    peak_[0] = std::max(peak_[0], f.handle_N);
    peak_[1] = std::max(peak_[1], f.lower_stop_N);
    if (t >= settle_) peak_handle_in_window_ = std::max(peak_handle_in_window_, f.handle_N);
  }

  bool on_root(double t, std::span<double> y, std::span<const int> directions) override {
    const auto& specs = model::event_specs();
    for (std::size_t i = 0; i < kEventCount; ++i) {
      if (directions[i] == 0) continue;
      const bool onset = directions[i] < 0;
      if (onset == in_contact_[i]) continue;  // no change of regime
      in_contact_[i] = onset;
      EventRecord e;
      e.time_s = t;
      e.kind = specs[i].kind;
      e.onset = onset;
      e.link_angle_rad = y[model::kLink];
      e.arm_angle_rad = y[model::kArm];
      if (onset) {
        e.approach_velocity_m_per_s = model::approach_velocity(m_, soil_, e.kind, t, y);
        if (specs[i].latches_approach_velocity) model::latch_onset(latch_, e.kind, e.approach_velocity_m_per_s);
        peak_[i] = 0.0;
        if (e.kind == EventKind::handle_stop) on_stop_since_ = t;
      } else {
        e.peak_force_N = peak_[i];
        if (e.kind == EventKind::handle_stop) close_stop_interval(t);
      }
      out_.events.push_back(e);
    }
    return true;
  }

  void finish(double t_end) {
    if (in_contact_[0]) close_stop_interval(t_end);
  }

  [[nodiscard]] double time_on_stop_in_window() const { return on_stop_time_; }
  [[nodiscard]] double peak_handle_in_window() const { return peak_handle_in_window_; }

 private:
  void close_stop_interval(double t) {
    const double a = std::max(on_stop_since_, settle_);
    if (t > a) on_stop_time_ += t - a;
  }

  const model::RowUnit& m_;
  const model::SoilEnvironment& soil_;
  model::ContactLatch& latch_;
  RunResult& out_;
  double settle_;
  std::array<bool, kEventCount> in_contact_{};
  std::array<double, kEventCount> peak_{};  ///< per open episode, indexed like event_specs()
  double on_stop_since_ = 0.0;
  double on_stop_time_ = 0.0;
  double peak_handle_in_window_ = 0.0;
};

double mean_of(const std::vector<double>& v, std::size_t a, std::size_t b) {
  return std::accumulate(v.begin() + static_cast<long>(a), v.begin() + static_cast<long>(b), 0.0) /
         static_cast<double>(b - a);
}
double std_of(const std::vector<double>& v, std::size_t a, std::size_t b) {
  const double m = mean_of(v, a, b);
  double s = 0.0;
  for (std::size_t i = a; i < b; ++i) s += (v[i] - m) * (v[i] - m);
  return std::sqrt(s / static_cast<double>(b - a));
}

RunMetrics compute_metrics(const RunResult& r, const RunSettings& st, const RunObserver& obs) {
  const TimeSeries& s = r.series;
  // Stable window: samples with settle <= t < duration.
  std::size_t a = 0;
  while (a < s.size() && s.time_s[a] < st.settle_s - 1e-9) ++a;
  std::size_t b = s.size();
  while (b > a && s.time_s[b - 1] > st.duration_s - 0.5 / st.sample_rate_Hz) --b;
  RunMetrics m;
  if (b - a < 4) return m;
  const double window = static_cast<double>(b - a) / st.sample_rate_Hz;

  m.seeding_intensity_mm = 1e3 * mean_of(s.seeding_intensity_m, a, b);
  std::vector<double> depth(s.furrow_depth_m.begin() + static_cast<long>(a),
                            s.furrow_depth_m.begin() + static_cast<long>(b));
  for (double& d : depth) d = std::max(0.0, d);
  m.furrow_depth_mm = 1e3 * mean_of(depth, 0, depth.size());
  m.furrow_depth_cv = m.furrow_depth_mm > 0.0 ? 1e3 * std_of(depth, 0, depth.size()) / m.furrow_depth_mm : 0.0;
  m.vertical_force_N = mean_of(s.total_vertical_N, a, b);
  m.vertical_force_std_N = std_of(s.total_vertical_N, a, b);
  m.draft_force_N = mean_of(s.total_horizontal_N, a, b);
  m.opener_vertical_force_N = mean_of(s.opener_vertical_N, a, b);
  m.gauge_wheel_force_N = mean_of(s.gauge_wheel_vertical_N, a, b);
  m.press_wheel_force_N = mean_of(s.press_wheel_vertical_N, a, b);

  const std::vector<double> y(s.frame_y_m.begin() + static_cast<long>(a),
                              s.frame_y_m.begin() + static_cast<long>(b));
  const Spectrum spec = amplitude_spectrum(y, st.sample_rate_Hz);
  const SpectralPeak p = main_peak(spec);
  m.max_amplitude_mm = 1e3 * p.amplitude;
  m.main_frequency_Hz = p.frequency_Hz;
  const SpectralPeak hp = hann_interpolated_peak(y, st.sample_rate_Hz);
  m.max_amplitude_interp_mm = 1e3 * hp.amplitude;
  m.main_frequency_interp_Hz = hp.frequency_Hz;
  m.window_length_s = window;
  m.frequency_resolution_Hz = spec.resolution_Hz;

  double acc2 = 0.0;
  long gw_in = 0;
  for (std::size_t i = a; i < b; ++i) {
    acc2 += s.frame_acceleration_m_per_s2[i] * s.frame_acceleration_m_per_s2[i];
    gw_in += s.gauge_wheel_vertical_N[i] > 0.0 ? 1 : 0;
  }
  m.frame_acceleration_rms_m_per_s2 = std::sqrt(acc2 / static_cast<double>(b - a));
  m.gauge_wheel_contact_fraction = static_cast<double>(gw_in) / static_cast<double>(b - a);

  for (const EventRecord& e : r.events) {
    if (!e.onset || e.time_s < st.settle_s || e.time_s > st.duration_s) continue;
    if (e.kind == EventKind::handle_stop) ++m.impacts;
    if (e.kind == EventKind::lower_stop) ++m.lower_stop_impacts;
  }
  m.impact_rate_per_s = static_cast<double>(m.impacts) / (st.duration_s - st.settle_s);
  m.peak_contact_force_N = obs.peak_handle_in_window();
  m.time_on_stop_fraction = obs.time_on_stop_in_window() / (st.duration_s - st.settle_s);
  return m;
}

}  // namespace

std::string_view EventRecord::name() const {
  const auto& spec = model::event_specs()[static_cast<std::size_t>(kind)];
  return onset ? spec.onset_name : spec.end_name;
}

void TimeSeries::reserve(std::size_t n) {
  for (auto* v : {&time_s, &frame_y_m, &frame_acceleration_m_per_s2, &link_angle_rad, &arm_angle_rad,
                  &press_arm_angle_rad, &gauge_wheel_bottom_y_m, &opener_bottom_y_m, &furrow_depth_m,
                  &seeding_intensity_m, &handle_force_N, &opener_vertical_N, &opener_draft_N,
                  &gauge_wheel_vertical_N, &press_wheel_vertical_N, &total_vertical_N,
                  &total_horizontal_N, &spring_force_N}) {
    v->reserve(n);
  }
}

std::vector<std::string> RunSettings::validate() const {
  std::vector<std::string> p;
  check(p, std::isfinite(velocity_m_per_s) && velocity_m_per_s >= 0.1 && velocity_m_per_s <= 10.0,
        fmt_range("velocity", "in [0.1, 10] m/s (0.36-36 km/h)", velocity_m_per_s));
  if (ssc_N_per_mm) {
    check(p, std::isfinite(*ssc_N_per_mm) && *ssc_N_per_mm >= 0.0 && *ssc_N_per_mm <= 1000.0,
          fmt_range("ssc", "in [0, 1000] N/mm", *ssc_N_per_mm));
  }
  if (contact_law && !model::contact_law_from_name(*contact_law)) {
    p.push_back("contact-law: unknown contact law '" + *contact_law +
                "'; allowed: linear-damped, hunt-crossley, lankarani-nikravesh, flores");
  }
  check(p, std::isfinite(duration_s) && duration_s > 0.0 && duration_s <= 600.0,
        fmt_range("duration", "in (0, 600] s", duration_s));
  check(p, std::isfinite(settle_s) && settle_s >= 0.0, fmt_range("settle", ">= 0 s", settle_s));
  if (std::isfinite(duration_s) && std::isfinite(settle_s) && settle_s >= 0.0 && duration_s > 0.0) {
    std::ostringstream m;
    m << "duration: must exceed settle by at least 4 samples (duration " << duration_s
      << " s, settle " << settle_s << " s)";
    check(p, duration_s - settle_s >= 4.0 / std::max(sample_rate_Hz, 1.0), m.str());
  }
  check(p, roughness == "none" || soil_surrogate::iso8608_class_psd(roughness).has_value(),
        "roughness: unknown class '" + roughness + "'; allowed: A, B, C, D, E, F, G, H or none");
  const auto& names = solvers::integrator_names();
  check(p, std::find(names.begin(), names.end(), integrator) != names.end(),
        "integrator: unknown integrator '" + integrator + "'; allowed: cvode, gsl");
  check(p, std::isfinite(sample_rate_Hz) && sample_rate_Hz >= 10.0 && sample_rate_Hz <= 1e5,
        fmt_range("sample-rate", "in [10, 100000] Hz", sample_rate_Hz));
  check(p, std::isfinite(relative_tolerance) && relative_tolerance >= 1e-13 && relative_tolerance <= 1e-2,
        fmt_range("rtol", "in [1e-13, 1e-2]", relative_tolerance));
  check(p, std::isfinite(max_step_s) && max_step_s > 0.0 && max_step_s <= 1.0,
        fmt_range("max-step", "in (0, 1] s", max_step_s));
  check(p, std::isfinite(drop_clearance_m) && drop_clearance_m >= 0.0 && drop_clearance_m <= 0.5,
        fmt_range("drop-clearance", "in [0, 0.5] m", drop_clearance_m));
  return p;
}

model::UnitParams apply_overrides(const model::UnitParams& unit, const RunSettings& st) {
  model::UnitParams u = unit;
  if (st.ssc_N_per_mm) u.spring.stiffness_N_per_m = 1000.0 * *st.ssc_N_per_mm;
  if (st.contact_law) {
    if (auto law = model::contact_law_from_name(*st.contact_law)) u.handle.contact.law = *law;
  }
  return u;
}

RunResult simulate(const model::UnitParams& unit_in, const soil_surrogate::SoilCard& card,
                   const RunSettings& st) {
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : "\n") + x;
    return s;
  };
  if (auto p = st.validate(); !p.empty()) throw InputError(join(p));
  RunResult result;
  result.unit = apply_overrides(unit_in, st);
  if (auto p = result.unit.validate(); !p.empty()) throw InputError(join(p));
  if (auto p = card.validate(); !p.empty()) throw InputError(join(p));

  const model::RowUnit m(result.unit, st.switches, st.velocity_m_per_s);

  soil_surrogate::TerrainSettings fields;
  if (st.roughness != "none") {
    soil_surrogate::RoughnessSpec r;
    r.psd_at_n0_m3 = *soil_surrogate::iso8608_class_psd(st.roughness);
    fields.roughness = r;
  }
  fields.heterogeneity = st.heterogeneity;
  fields.seed = st.seed;
  fields.x_start_m = -2.0;
  fields.length_m = st.velocity_m_per_s * st.duration_s + 4.0;
  const soil_surrogate::SurrogateSoil soil(card, fields);

  model::ContactLatch latch;
  solvers::OdeSystem system;
  system.dimension = model::kStateSize;
  system.root_count = kEventCount;
  system.rhs = [&](double t, std::span<const double> y, std::span<double> ydot) {
    model::derivatives(m, soil, latch, t, y, ydot);
  };
  system.roots = [&](double t, std::span<const double> y, std::span<double> g) {
    model::event_functions(m, soil, t, y, g);
  };
  solvers::IntegratorSettings is;
  is.relative_tolerance = st.relative_tolerance;
  const double aq = 1e-2 * st.relative_tolerance, av = st.relative_tolerance;
  is.absolute_tolerance = {aq, aq, aq, av, av, av};
  is.max_step_s = st.max_step_s;
  auto integrator = solvers::make_integrator(st.integrator, system, is);

  std::array<double, model::kStateSize> y0{};
  if (st.initial_state) {
    y0 = *st.initial_state;
  } else {
    double highest = 0.0;
    for (double h : soil.roughness_profile().samples()) highest = std::max(highest, h);
    y0 = model::hanging_initial_state(m, st.drop_clearance_m + highest);
  }

  const auto samples = static_cast<std::size_t>(st.duration_s * st.sample_rate_Hz) + 2;
  result.series.reserve(samples);
  RunObserver observer(m, soil, latch, result, st.settle_s);
  observer.start(0.0, y0);
  solvers::drive(*integrator, 0.0, y0, st.duration_s, 1.0 / st.sample_rate_Hz, observer,
                 st.max_steps);
  observer.finish(st.duration_s);
  result.solver = integrator->statistics();
  result.metrics = compute_metrics(result, st, observer);
  return result;
}

}  // namespace ntsu::studies
