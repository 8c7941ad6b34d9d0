// The soil seam (model/soil_interface.hpp) and the run pipeline's coupling of a stateful soil.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/run/run.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"

using namespace ntsu;

namespace {

/// A stateful soil that records every query it gets. Its loads are the surrogate's at the end of
/// each interval, so the runs it takes part in are physical; its own state is the time it has
/// reached, which only moves forward.
class RecordingSoil final : public model::StatefulSoil {
 public:
  RecordingSoil(const soil_surrogate::SurrogateSoil& law, double interval, std::size_t points)
      : law_(law), interval_(interval), points_(points) {}

  struct Advance {
    double t0, t1;
    std::vector<model::BodyStates> path;
  };
  std::vector<Advance> advances;
  mutable long terrain_queries = 0;
  bool went_backwards = false;

  double surface_height_m(double x) const override {
    ++terrain_queries;
    return law_.surface_height_m(x);
  }
  double surface_slope(double x) const override {
    ++terrain_queries;
    return law_.surface_slope(x);
  }
  double highest_surface_m() const override { return law_.highest_surface_m(); }
  double coupling_interval_s() const override { return interval_; }
  std::size_t path_points() const override { return points_; }

  model::BodyLoads advance(double t0, double t1, std::span<const model::BodyStates> path) override {
    if (t0 != reached_ || !(t1 > t0)) went_backwards = true;
    reached_ = t1;
    advances.push_back({t0, t1, {path.begin(), path.end()}});
    return law_.loads(t1, path.back());
  }

 private:
  const soil_surrogate::SurrogateSoil& law_;
  double interval_;
  std::size_t points_;
  double reached_ = 0.0;
};

struct Fixture {
  model::UnitParams unit = studies::apply_overrides(field_data::builtin_unit(), studies::RunSettings{});
  soil_surrogate::SoilCard card = field_data::builtin_soil_for_cone_index(0.18);
  studies::RunSettings settings;
  soil_surrogate::SurrogateSoil law;

  explicit Fixture(double duration)
      : settings([&] {
          studies::RunSettings s;
          s.duration_s = duration;
          s.settle_s = 0.5 * duration;
          return s;
        }()),
        law(card, studies::terrain_settings(settings), model::soil_body_geometry(unit), settings.velocity_m_per_s) {}

  studies::RunResult run_stateful(RecordingSoil& soil) const {
    return studies::simulate_on(unit, {"recording", nullptr, &soil}, settings);
  }
  studies::RunResult run_instantaneous() const { return studies::simulate_on(unit, {"surrogate", &law, nullptr}, settings); }
};

}  // namespace

TEST(Seam, StatefulSoilIsAdvancedOnlyForwardOncePerCouplingInterval) {
  const Fixture f(0.5);
  const double dt_c = 1e-3;
  RecordingSoil soil(f.law, dt_c, 4);
  const studies::RunResult r = f.run_stateful(soil);

  const auto intervals = static_cast<std::size_t>(std::llround(f.settings.duration_s / dt_c));
  ASSERT_EQ(soil.advances.size(), intervals);
  EXPECT_EQ(r.exchanges, static_cast<long>(intervals));
  EXPECT_FALSE(soil.went_backwards);
  for (std::size_t k = 0; k < soil.advances.size(); ++k) {
    const auto& a = soil.advances[k];
    EXPECT_DOUBLE_EQ(a.t0, static_cast<double>(k) * dt_c) << "interval " << k;
    EXPECT_NEAR(a.t1 - a.t0, dt_c, 1e-12) << "interval " << k;
    ASSERT_EQ(a.path.size(), 4u) << "interval " << k;
  }
  // The integrator made many more right-hand-side evaluations (trial states, Jacobian columns)
  // than there were exchanges; none of them reached the soil's advance().
  EXPECT_GT(r.solver.rhs_evaluations, 2 * static_cast<long>(intervals));
  EXPECT_EQ(r.soil_model, "recording");
}

TEST(Seam, ThePathIsTheIntegratedTrajectoryAndSamplesAreRecordedOnce) {
  const Fixture f(0.3);
  // One path point per interval, at its end: the exchange point, which is also a sample time
  // (1 ms interval, 1 kHz samples).
  RecordingSoil soil(f.law, 1e-3, 1);
  const studies::RunResult r = f.run_stateful(soil);
  const auto& s = r.series;
  ASSERT_EQ(s.size(), static_cast<std::size_t>(std::llround(f.settings.duration_s * f.settings.sample_rate_Hz)) + 1);
  for (std::size_t i = 1; i < s.size(); ++i) ASSERT_GT(s.time_s[i], s.time_s[i - 1]) << "sample " << i;
  constexpr auto opener = static_cast<std::size_t>(model::SoilBody::opener);
  for (std::size_t k = 0; k < soil.advances.size(); ++k) {
    const auto& a = soil.advances[k];
    ASSERT_DOUBLE_EQ(s.time_s[k + 1], a.t1);
    // The opener's reference point is its lowest point: the same state as the sample's.
    EXPECT_DOUBLE_EQ(a.path.back()[opener].y_m, s.opener_bottom_y_m[k + 1]) << "t = " << a.t1;
  }
}

TEST(Seam, HeldLoadsConvergeToTheInstantaneousSoilAsTheIntervalShrinks) {
  const Fixture f(1.0);
  const studies::RunResult inst = f.run_instantaneous();
  std::vector<double> err_force, err_depth, err_frame;
  for (double dt_c : {2e-3, 5e-4}) {
    RecordingSoil soil(f.law, dt_c, 1);
    const studies::RunResult r = f.run_stateful(soil);
    err_force.push_back(std::abs(r.metrics.vertical_force_N - inst.metrics.vertical_force_N));
    err_depth.push_back(std::abs(r.metrics.seeding_intensity_mm - inst.metrics.seeding_intensity_mm));
    // the frame's trajectory, sample by sample: rms difference from the instantaneous run
    double ss = 0.0;
    for (std::size_t i = 0; i < r.series.size(); ++i) {
      const double d = r.series.frame_y_m[i] - inst.series.frame_y_m[i];
      ss += d * d;
    }
    err_frame.push_back(std::sqrt(ss / static_cast<double>(r.series.size())));
  }
  // The staggered scheme lags the load by one interval: a first-order error. A quarter of the
  // interval gives at most half the trajectory's error (first order: a quarter). The seeding
  // intensity, a mean over the window, is already within 0.02 mm at 2 ms on the default cards, below
  // what the interval decides, so only its size is checked.
  EXPECT_LT(err_frame[1], 0.5 * err_frame[0]);
  EXPECT_LT(err_force[1], err_force[0]);
  EXPECT_LT(err_depth[1], 0.5) << "seeding intensity within 0.5 mm at a 0.5 ms interval";
}

TEST(Seam, InstantaneousSurrogateRunIsTheSameThroughEitherEntry) {
  const Fixture f(0.6);
  const studies::RunResult a = f.run_instantaneous();
  const studies::RunResult b = studies::simulate(field_data::builtin_unit(), f.card, f.settings);
  EXPECT_EQ(a.exchanges, 0);
  ASSERT_EQ(a.series.size(), b.series.size());
  for (std::size_t i = 0; i < a.series.size(); ++i) ASSERT_EQ(a.series.frame_y_m[i], b.series.frame_y_m[i]);
  EXPECT_EQ(a.metrics.vertical_force_N, b.metrics.vertical_force_N);
}

TEST(Seam, SoilModelIsChosenByName) {
  studies::RunSettings s;
  EXPECT_TRUE(s.validate().empty());
  s.soil_model = "dem";
  auto p = s.validate();
  EXPECT_TRUE(p.empty());
  // the DEM mode needs its bed: simulate() (which builds a soil from a card) refuses it by name
  try {
    (void)studies::simulate(field_data::builtin_unit(), field_data::builtin_soil_for_cone_index(0.18), s);
    ADD_FAILURE() << "a DEM-mode run without a bed was accepted";
  } catch (const ntsu::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--bed"), std::string::npos) << e.what();
  }
  s.soil_model = "clay";
  p = s.validate();
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NE(p[0].find("allowed: surrogate, dem"), std::string::npos) << p[0];
  EXPECT_THROW((void)studies::simulate(field_data::builtin_unit(), field_data::builtin_soil_for_cone_index(0.18), s),
               ntsu::InputError);
}

TEST(Seam, SurrogateLoadsActAtEachBodysLowestPoint) {
  const Fixture f(1.0);
  // A state with every body 10 mm into the (rough) surface: the loads are the law's reactions.
  model::BodyStates states{};
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    states[b].x_m = 0.3 * static_cast<double>(b);
    states[b].y_m = f.law.surface_height_m(states[b].x_m) - 0.01 + (b == 1 ? f.unit.gauge_wheel.radius_m : 0.0);
    states[b].vx_m_per_s = 1.94;
  }
  states[2].y_m = f.law.surface_height_m(states[2].x_m) - 0.01 + f.unit.press_wheel.radius_m;
  const model::BodyLoads loads = f.law.loads(0.0, states);
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    EXPECT_GT(loads[b].fy_N, 0.0) << model::soil_body_name(static_cast<model::SoilBody>(b));
    EXPECT_LE(loads[b].fx_N, 0.0) << "draft resists the travel";
  }
  // The moment about a wheel axle is that of the draft acting at the wheel's bottom.
  EXPECT_NEAR(loads[1].moment_N_m, -f.unit.gauge_wheel.radius_m * loads[1].draft_N(), 1e-12);
  EXPECT_EQ(loads[0].moment_N_m, 0.0);
  // Lifted clear of the surface, no body feels anything.
  for (auto& st : states) st.y_m += 1.0;
  for (const auto& l : f.law.loads(0.0, states)) EXPECT_EQ(l.fy_N, 0.0);
}
