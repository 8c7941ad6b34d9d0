#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/run/run.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>
#include <utility>
#include <sstream>
#include <stdexcept>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"
#include "ntsu/run/channels.hpp"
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

/// Collects samples, the event log and per-episode peaks while the driver integrates; with a
/// stateful soil it also collects the bodies' path over each coupling interval and, at each
/// exchange point, advances the soil along it and holds the loads it returns.
class RunObserver final : public solvers::IntegrationObserver {
 public:
  RunObserver(const model::RowUnit& m, const model::SoilEnvironment& soil, model::ContactLatch& latch,
              RunResult& out, double settle_s, Keep keep)
      : m_(m), soil_(soil), latch_(latch), out_(out), settle_(settle_s), keep_(keep) {}

  /// Couples a stateful soil whose loads the model reads from `held` (exchange every `interval`).
  void couple(model::StatefulSoil* soil, model::BodyLoads* held, double interval) {
    stateful_ = soil;
    held_ = held;
    interval_ = interval;
    path_.reserve(soil->path_points());
  }

  void start(double t0, std::span<const double> y) {
    std::array<double, kEventCount> g{};
    model::event_functions(m_, soil_, t0, y, g);
    for (std::size_t i = 0; i < kEventCount; ++i) in_contact_[i] = g[i] < 0.0;
    if (in_contact_[0]) on_stop_since_ = t0;
    interval_start_ = t0;
    t_start_ = t0;
  }

  /// Keep::metrics: only the samples of compute_metrics's window.
  [[nodiscard]] bool wants_sample(double t) const override {
    return keep_ == Keep::everything || !before_metrics_window(t, settle_);
  }

  void on_sample(double t, std::span<const double> y) override {
    const model::Observation o = model::observe(m_, soil_, latch_, t, y);
    out_.series.append(t, o);
    if (after_sample) after_sample(out_.series);
    // The soil episodes' peaks, each under its event's index.
    constexpr std::pair<EventKind, model::SoilBody> kSoilEvents[] = {
        {EventKind::gauge_wheel_soil, model::SoilBody::gauge_wheels},
        {EventKind::opener_soil, model::SoilBody::opener},
        {EventKind::press_wheel_soil, model::SoilBody::press_wheel}};
    for (const auto& [event, body] : kSoilEvents) {
      double& peak = peak_[static_cast<std::size_t>(event)];
      peak = std::max(peak, o.soil_loads[static_cast<std::size_t>(body)].vertical_N());
    }
  }

  void on_step(double t, std::span<const double> y, const solvers::Integrator& dense) override {
    const model::StopForces f = model::stop_forces(m_, latch_, y);
    peak_[0] = std::max(peak_[0], f.handle_N);
    peak_[1] = std::max(peak_[1], f.lower_stop_N);
    if (t >= settle_) peak_handle_in_window_ = std::max(peak_handle_in_window_, f.handle_N);
    if (!stateful_) return;
    // The states the soil will move the bodies along: path point i of the interval at
    // t0 + (i + 1) dt_c / n, read from the dense output of the step that covers it.
    const std::size_t n = stateful_->path_points();
    std::array<double, model::kStateSize> yi{};
    while (path_.size() < n) {
      const double ti = path_time(path_.size());
      if (ti > t) break;
      dense.interpolate(ti, yi);
      path_.push_back(model::soil_body_states(m_, ti, yi));
    }
  }

  bool on_exchange(double t, std::span<double> y) override {
    if (!stateful_) return false;
    // The interval's last path point is the exchange point itself (the driver stops there).
    while (path_.size() < stateful_->path_points()) path_.push_back(model::soil_body_states(m_, t, y));
    // Serial staggered coupling: the model has integrated [t0, t]; the soil now steps along it
    // and its loads hold over the next interval.
    *held_ = stateful_->advance(interval_start_, t, path_);
    path_.clear();
    interval_start_ = t;
    ++interval_index_;
    return true;  // the right-hand side changed: restart the integrator here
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

  /// The observer's own state at an exchange point (the path is empty there).
  struct Saved {
    std::array<bool, kEventCount> in_contact{};
    std::array<double, kEventCount> peak{};
    double on_stop_since = 0.0, on_stop_time = 0.0, peak_handle_in_window = 0.0;
    double interval_start = 0.0, t_start = 0.0;
    long interval_index = 0;
  };
  [[nodiscard]] Saved saved() const {
    return {in_contact_, peak_, on_stop_since_, on_stop_time_, peak_handle_in_window_, interval_start_, t_start_,
            interval_index_};
  }
  void restore(const Saved& s) {
    in_contact_ = s.in_contact;
    peak_ = s.peak;
    on_stop_since_ = s.on_stop_since;
    on_stop_time_ = s.on_stop_time;
    peak_handle_in_window_ = s.peak_handle_in_window;
    interval_start_ = s.interval_start;
    t_start_ = s.t_start;
    interval_index_ = s.interval_index;
  }
  /// Set by the pipeline when a RunControl watches the exchanges.
  std::function<bool(const solvers::DriveCursor&)> on_cursor;
  /// Set by the pipeline when a RunControl watches the samples.
  std::function<void(const TimeSeries&)> after_sample;
  bool stop_after_exchange(const solvers::DriveCursor& c) override { return on_cursor && on_cursor(c); }

  [[nodiscard]] StepStatistics finish(double t_end) {
    if (in_contact_[0]) close_stop_interval(t_end);
    return {peak_handle_in_window_, on_stop_time_};
  }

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
  Keep keep_;
  std::array<bool, kEventCount> in_contact_{};
  std::array<double, kEventCount> peak_{};  ///< per open episode, indexed like event_specs()
  double on_stop_since_ = 0.0;
  double on_stop_time_ = 0.0;
  double peak_handle_in_window_ = 0.0;
  model::StatefulSoil* stateful_ = nullptr;
  model::BodyLoads* held_ = nullptr;
  double interval_ = 0.0;
  double interval_start_ = 0.0;
  long interval_index_ = 0;
  double t_start_ = 0.0;  ///< k: the interval [t0 + k dt_c, t0 + (k + 1) dt_c]
  std::vector<model::BodyStates> path_;

  /// Time of path point i of the current interval, t0 + (k + (i + 1) / n) dt_c, computed from the
  /// indices like the driver's exchange points (the last one is exactly the exchange point).
  [[nodiscard]] double path_time(std::size_t i) const {
    const double n = static_cast<double>(stateful_->path_points());
    const double k = static_cast<double>(interval_index_);
    if (i + 1 == stateful_->path_points()) return t_start_ + (k + 1.0) * interval_;
    return t_start_ + (k + static_cast<double>(i + 1) / n) * interval_;
  }
};

/// What the equations see of a stateful soil: its terrain, and the loads held from the last
/// exchange (whatever the state: the integrator's trial states never reach the soil).
class HeldLoads final : public model::SoilEnvironment {
 public:
  explicit HeldLoads(const model::StatefulSoil& soil) : soil_(soil) {}
  [[nodiscard]] double surface_height_m(double x) const override { return soil_.surface_height_m(x); }
  [[nodiscard]] double surface_slope(double x) const override { return soil_.surface_slope(x); }
  void surface(double x, double& h, double& dh) const override { soil_.surface(x, h, dh); }
  [[nodiscard]] double highest_surface_m() const override { return soil_.highest_surface_m(); }
  [[nodiscard]] model::BodyLoads loads(double, const model::BodyStates&) const override { return held; }
  model::BodyLoads held{};

 private:
  const model::StatefulSoil& soil_;
};

// ---- the pipeline's checkpoint (plain bytes: same machine, same build) ----

template <class T>
void put(std::string& out, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
void put_vec(std::string& out, const std::vector<T>& v) {
  put(out, static_cast<std::uint64_t>(v.size()));
  if (!v.empty()) out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
struct Reader {
  std::string_view in;
  std::size_t at = 0;
  template <class T>
  void get(T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (at + sizeof(T) > in.size()) throw InputError("checkpoint: the run's state is truncated");
    std::memcpy(&v, in.data() + at, sizeof(T));
    at += sizeof(T);
  }
  template <class T>
  void get_vec(std::vector<T>& v) {
    std::uint64_t n = 0;
    get(n);
    if (n > (in.size() - at) / sizeof(T)) throw InputError("checkpoint: the run's state is truncated");
    v.resize(n);
    if (n) std::memcpy(v.data(), in.data() + at, n * sizeof(T));
    at += n * sizeof(T);
  }
};
constexpr std::uint64_t kRunStateMagic = 0x6e7473752d72756eULL;  // "ntsu-run"

}  // namespace

std::string_view EventRecord::name() const {
  const auto& spec = model::event_specs()[static_cast<std::size_t>(kind)];
  return onset ? spec.onset_name : spec.end_name;
}

void TimeSeries::reserve(std::size_t n) {
  time_s.reserve(n);
  for (const Channel& c : channels()) (this->*c.series).reserve(n);
}

void TimeSeries::append(double t, const model::Observation& o) {
  time_s.push_back(t);
  for (const Channel& c : channels()) (this->*c.series).push_back(c.observe(o));
}

const std::vector<std::string>& soil_model_names() {
  static const std::vector<std::string> names{"surrogate", "dem"};
  return names;
}

std::vector<std::string> RunSettings::validate() const {
  std::vector<std::string> p;
  if (soil_model != "surrogate" && soil_model != "dem") {
    std::string names;
    for (const auto& n : soil_model_names()) names += (names.empty() ? "" : ", ") + n;
    p.push_back("soil-model: unknown soil model '" + soil_model + "'; allowed: " + names);
  }
  check(p, std::isfinite(velocity_m_per_s) && velocity_m_per_s >= 0.1 && velocity_m_per_s <= 10.0,
        fmt_range("velocity", "in [0.1, 10] m/s (0.36-36 km/h)", velocity_m_per_s));
  if (ssc_N_per_mm) {
    check(p, std::isfinite(*ssc_N_per_mm) && *ssc_N_per_mm >= 0.0 && *ssc_N_per_mm <= 1000.0,
          fmt_range("ssc", "in [0, 1000] N/mm", *ssc_N_per_mm));
  }
  if (contact_law && !model::contact_law_from_name(*contact_law)) {
    p.push_back("contact-law: unknown contact law '" + *contact_law +
                "'; allowed: " + model::contact_law_name_list());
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

soil_surrogate::TerrainSettings terrain_settings(const RunSettings& st) {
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
  return fields;
}

RunResult simulate(const model::UnitParams& unit_in, const soil_surrogate::SoilCard& card,
                   const RunSettings& st, Keep keep, RunControl* control) {
  if (auto p = st.validate(); !p.empty()) throw InputError(join_lines(p));
  const model::UnitParams unit = apply_overrides(unit_in, st);
  if (auto p = unit.validate(); !p.empty()) throw InputError(join_lines(p));
  if (auto p = card.validate(); !p.empty()) throw InputError(join_lines(p));
  if (st.soil_model != "surrogate")
    throw InputError("soil-model: '" + st.soil_model + "' runs need their own inputs (a bed for 'dem'): run them "
                     "through run_dem (ntsu simulate --soil-model dem --bed FILE)");
  // Build the soil by name (validate() admits only the models that exist).
  const soil_surrogate::SurrogateSoil soil(card, terrain_settings(st), model::soil_body_geometry(unit),
                                           st.velocity_m_per_s);
  return simulate_on(unit, {st.soil_model, &soil, nullptr}, st, control, keep);
}

RunResult simulate_on(const model::UnitParams& unit, const SoilSlot& slot, const RunSettings& st,
                      RunControl* control, Keep keep) {
  if ((slot.instantaneous == nullptr) == (slot.stateful == nullptr)) {
    throw InputError("soil: a run needs exactly one soil model, instantaneous or stateful");
  }
  RunResult result;
  result.unit = unit;
  result.soil_model = slot.name;
  const model::RowUnit m(result.unit, st.switches, st.velocity_m_per_s);

  std::optional<HeldLoads> held;
  if (slot.stateful) held.emplace(*slot.stateful);
  const model::SoilEnvironment& soil = slot.stateful ? static_cast<const model::SoilEnvironment&>(*held)
                                                     : *slot.instantaneous;
  double exchange_period = 0.0;
  if (slot.stateful) {
    exchange_period = slot.stateful->coupling_interval_s();
    if (!(std::isfinite(exchange_period) && exchange_period > 0.0)) {
      throw InputError("coupling-interval: must be > 0 s (got " + std::to_string(exchange_period) + ")");
    }
    if (slot.stateful->path_points() < 1) throw InputError("soil: a stateful soil needs at least one path point");
  }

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
    y0 = model::hanging_initial_state(m, st.drop_clearance_m + soil.highest_surface_m());
  }

  const auto samples = static_cast<std::size_t>(st.duration_s * st.sample_rate_Hz) + 2;
  result.series.reserve(samples);
  RunObserver observer(m, soil, latch, result, st.settle_s, keep);
  if (control) observer.after_sample = control->after_sample;
  if (slot.stateful) observer.couple(slot.stateful, &held->held, exchange_period);
  observer.start(0.0, y0);

  std::optional<solvers::DriveCursor> resume;
  if (control && slot.stateful) {
    const auto channels_of = [](TimeSeries& ts) {
      std::vector<std::vector<double>*> v{&ts.time_s};
      for (const Channel& c : channels()) v.push_back(&(ts.*c.series));
      return v;
    };
    if (!control->resume_state.empty()) {
      Reader r{control->resume_state};
      std::uint64_t magic = 0;
      r.get(magic);
      if (magic != kRunStateMagic) throw InputError("checkpoint: not an ntsu run state");
      solvers::DriveCursor c;
      r.get(c.t);
      r.get_vec(c.y);
      r.get(c.next_sample);
      r.get(c.next_exchange);
      r.get(c.steps);
      r.get(c.samples);
      r.get(c.roots);
      r.get(c.exchanges);
      solvers::RestartData restart;
      r.get(restart);
      r.get(latch);
      RunObserver::Saved saved;
      r.get(saved);
      observer.restore(saved);
      r.get(held->held);
      for (auto* v : channels_of(result.series)) r.get_vec(*v);
      r.get_vec(result.events);
      if (r.at != r.in.size() || c.y.size() != model::kStateSize)
        throw InputError("checkpoint: the run's state does not match this build");
      integrator->restore(restart);
      resume = std::move(c);
    }
    observer.on_cursor = [&](const solvers::DriveCursor& c) {
      const auto state = [&] {
        std::string out;
        put(out, kRunStateMagic);
        put(out, c.t);
        put_vec(out, c.y);
        put(out, c.next_sample);
        put(out, c.next_exchange);
        put(out, c.steps);
        put(out, c.samples);
        put(out, c.roots);
        put(out, c.exchanges);
        put(out, integrator->restart_data());
        put(out, latch);
        put(out, observer.saved());
        put(out, held->held);
        for (auto* v : channels_of(result.series)) put_vec(out, *v);
        put_vec(out, result.events);
        return out;
      };
      if (!control->after_exchange(c.t, state)) return false;
      result.stopped = true;
      result.stopped_at_s = c.t;
      return true;
    };
  }
  const solvers::DriveResult drive = solvers::drive(*integrator, 0.0, y0, st.duration_s, 1.0 / st.sample_rate_Hz,
                                                    observer, st.max_steps, exchange_period,
                                                    resume ? &*resume : nullptr);
  result.exchanges = drive.exchanges;
  result.solver = integrator->statistics();
  if (drive.stopped) return result;
  result.step_statistics = observer.finish(st.duration_s);
  result.metrics = compute_metrics(result.series, result.events, result.step_statistics,
                                   {st.settle_s, st.duration_s, st.sample_rate_Hz});
  return result;
}

}  // namespace ntsu::studies
