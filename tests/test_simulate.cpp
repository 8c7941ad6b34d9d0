// Whole runs of the row unit over the soil surrogate (studies::simulate).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/run/run.hpp"

using namespace ntsu;
using studies::RunSettings;

namespace {
studies::RunResult run(const RunSettings& s, double ci = 0.18) {
  return studies::simulate(field_data::builtin_unit(), field_data::builtin_soil_for_cone_index(ci), s);
}
void expect_rel(double a, double b, double rel, const char* what) {
  EXPECT_NEAR(a, b, rel * std::abs(b)) << what;
}
}  // namespace

TEST(Simulate, CvodeAndGslAgreeOnTheCentrePoint) {
  RunSettings s;
  const auto a = run(s);
  s.integrator = "gsl";
  const auto b = run(s);
  expect_rel(b.metrics.seeding_intensity_mm, a.metrics.seeding_intensity_mm, 0.01, "seeding");
  expect_rel(b.metrics.vertical_force_N, a.metrics.vertical_force_N, 0.01, "vertical force");
  expect_rel(b.metrics.max_amplitude_mm, a.metrics.max_amplitude_mm, 0.01, "amplitude");
  expect_rel(b.metrics.main_frequency_Hz, a.metrics.main_frequency_Hz, 0.01, "frequency");
  expect_rel(b.metrics.frame_acceleration_rms_m_per_s2, a.metrics.frame_acceleration_rms_m_per_s2, 0.01, "acc rms");
}

TEST(Simulate, DefaultToleranceIsConverged) {
  RunSettings s;
  const auto a = run(s);
  s.relative_tolerance = 1e-9;
  const auto b = run(s);
  expect_rel(a.metrics.seeding_intensity_mm, b.metrics.seeding_intensity_mm, 0.002, "seeding");
  expect_rel(a.metrics.vertical_force_N, b.metrics.vertical_force_N, 0.002, "vertical force");
  expect_rel(a.metrics.max_amplitude_mm, b.metrics.max_amplitude_mm, 0.002, "amplitude");
}

TEST(Simulate, EquilibriumVerticalForceIsCarriedWeightPlusSpring) {
  // No roughness, no heterogeneity: the unit comes to rest; the soil then carries the weight on
  // the linkage plus the spring. Static balance of the link coordinate phi:
  //   sum F_v = W_carried + F_s dl/dphi / (L cos phi) - sum F_h tan phi
  for (double ssc : {2.0, 10.0}) {
    RunSettings s;
    s.roughness = "none";
    s.heterogeneity = false;
    s.ssc_N_per_mm = ssc;
    s.duration_s = 4.0;
    s.settle_s = 3.0;
    model::UnitParams unit = field_data::builtin_unit();
    unit.spring.free_length_m = model::derive_geometry(unit).spring_working_length_m + 0.02;  // preloaded, so it counts
    const auto r = studies::simulate(unit, field_data::builtin_soil_for_cone_index(0.18), s);
    const auto& ts = r.series;
    const std::size_t i = ts.size() - 1;
    const double phi = ts.link_angle_rad[i];
    const auto& sp = unit.spring;
    const double a = sp.link_attachment_from_pivot_m, bx = sp.bracket_from_toolbar_pivot.x_m,
                 by = sp.bracket_from_toolbar_pivot.y_m, L = unit.linkage.link_length_m;
    // l^2 = (bx + a cos phi)^2 + (by + a sin phi)^2
    const double l = std::hypot(bx + a * std::cos(phi), by + a * std::sin(phi));
    const double dl = (-(bx + a * std::cos(phi)) * a * std::sin(phi) + (by + a * std::sin(phi)) * a * std::cos(phi)) / l;
    const double spring_vertical = ts.spring_force_N[i] * dl / (L * std::cos(phi));
    const double expected = model::carried_weight_N(unit) + spring_vertical -
                            ts.total_horizontal_N[i] * std::tan(phi);
    EXPECT_LT(r.metrics.vertical_force_std_N, 0.5) << "not at rest, ssc " << ssc;
    EXPECT_NEAR(r.metrics.vertical_force_N, expected, 0.005 * expected) << "ssc " << ssc;
    EXPECT_GT(std::abs(spring_vertical), 20.0) << "the spring should carry load here";
  }
}

/// A run's metrics as the means over seeds 1-10: the default cards are fitted to such means
/// (scripts/calibrate-cards.sh), and one seed is one draw of the random fields.
struct MeanMetrics {
  double seeding_intensity_mm = 0.0, furrow_depth_mm = 0.0, vertical_force_N = 0.0, main_frequency_Hz = 0.0;
};
MeanMetrics ten_seed_mean(RunSettings s, double ci) {
  MeanMetrics out;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    s.seed = seed;
    const auto m = run(s, ci).metrics;
    out.seeding_intensity_mm += m.seeding_intensity_mm / 10.0;
    out.furrow_depth_mm += m.furrow_depth_mm / 10.0;
    out.vertical_force_N += m.vertical_force_N / 10.0;
    out.main_frequency_Hz += m.main_frequency_Hz / 10.0;
  }
  return out;
}

TEST(Simulate, SoilLawBehaviourOnTheDefaultCards) {
  RunSettings s;
  const auto soft = ten_seed_mean(s, 0.12);
  const double set_mm = field_data::builtin_unit().handle.set_depth_m * 1e3;
  // 0.12 MPa: close to the set depth; the study's two runs at this level (Table 6, in
  // doe_results_calibration.csv) have 52.9 and 55.6 mm
  EXPECT_GT(soft.seeding_intensity_mm, 50.0);
  EXPECT_LT(soft.seeding_intensity_mm, set_mm);
  const auto stiff = ten_seed_mean(s, 0.25);
  EXPECT_LT(stiff.seeding_intensity_mm, 0.5 * set_mm);
  const auto centre = ten_seed_mean(s, 0.18);
  EXPECT_GT(centre.vertical_force_N, 900.0);
  EXPECT_LT(centre.vertical_force_N, 1100.0);
  EXPECT_GE(centre.main_frequency_Hz, 1.0);
  EXPECT_LE(centre.main_frequency_Hz, 15.0);
  // MODEL.md's sanity check: a ~1000 N unit works near 37 mm at 0.18 MPa, 17-22 mm at 0.25 MPa.
  // The DEM-made default cards meet the first and miss the second: their graded profile is soft
  // near the surface, so at 0.25 MPa the unit runs deeper (10-seed means: 26.9 mm furrow, 24.3 mm
  // seeding intensity against the study's 17.3 and 21.6 mm; README, limits). Pinned here, so that
  // a change of the cards or the law shows. Means over seeds 1-10, as the cards were fitted: at
  // seed 1 alone the centre point's furrow is 44.1 mm (README, "What it gives").
  EXPECT_NEAR(centre.furrow_depth_mm, 37.0, 6.0);
  EXPECT_GT(stiff.furrow_depth_mm, 15.0);
  EXPECT_LT(stiff.furrow_depth_mm, 30.0);
  // deeper in softer soil
  EXPECT_GT(soft.furrow_depth_mm, centre.furrow_depth_mm);
  EXPECT_GT(centre.furrow_depth_mm, stiff.furrow_depth_mm);
}

TEST(Simulate, DeterministicForASeedAndChangedByAnother) {
  RunSettings s;
  s.seed = 5;
  const auto a = run(s), b = run(s);
  const auto inputs = studies::settings_json(s);
  EXPECT_EQ(studies::run_summary(a, inputs, 5).dump(), studies::run_summary(b, inputs, 5).dump());
  EXPECT_EQ(a.series.frame_y_m, b.series.frame_y_m);
  s.seed = 6;
  const auto c = run(s);
  EXPECT_NE(a.metrics.max_amplitude_mm, c.metrics.max_amplitude_mm);
  EXPECT_NE(a.series.frame_y_m, c.series.frame_y_m);
}

TEST(Simulate, KeepingOnlyTheMetricsWindowGivesTheSameMetricsBitForBit) {
  // Sweeps and studies run with Keep::metrics: the samples before settle are not observed. Nothing
  // else may change: the metrics and the solver's path are identical, and the series is the tail
  // of the whole run's, from the first sample the metrics read.
  for (double ci : {0.12, 0.18, 0.25}) {
    RunSettings s;
    s.velocity_m_per_s = ci == 0.12 ? 2.5 : 1.39;
    s.settle_s = 0.8;
    const auto soil = field_data::builtin_soil_for_cone_index(ci);
    const auto all = studies::simulate(field_data::builtin_unit(), soil, s);
    const auto window = studies::simulate(field_data::builtin_unit(), soil, s, studies::Keep::metrics);
    EXPECT_EQ(studies::metrics_json(window.metrics).dump(), studies::metrics_json(all.metrics).dump()) << ci;
    EXPECT_EQ(window.solver.steps, all.solver.steps);
    EXPECT_EQ(window.solver.rhs_evaluations, all.solver.rhs_evaluations);
    ASSERT_EQ(window.events.size(), all.events.size());
    for (std::size_t i = 0; i < all.events.size(); ++i) EXPECT_EQ(window.events[i].time_s, all.events[i].time_s);
    ASSERT_LT(window.series.size(), all.series.size());
    const std::size_t skipped = all.series.size() - window.series.size();
    EXPECT_GE(all.series.time_s[skipped], s.settle_s - 1e-9);
    EXPECT_LT(all.series.time_s[skipped - 1], s.settle_s - 1e-9);
    for (std::size_t i = 0; i < window.series.size(); ++i)
      ASSERT_EQ(window.series.total_vertical_N[i], all.series.total_vertical_N[skipped + i]) << i;
  }
}

TEST(Simulate, EventsAreLoggedAndImpactsCounted) {
  RunSettings s;
  const auto r = run(s, 0.12);  // soft soil: the arm works on the handle stop
  int onsets = 0, ends = 0;
  double last = -1.0;
  for (const auto& e : r.events) {
    EXPECT_GE(e.time_s, last);
    last = e.time_s;
    if (e.kind == model::EventKind::handle_stop) (e.onset ? onsets : ends)++;
    if (e.onset) {
      EXPECT_GE(e.approach_velocity_m_per_s, 0.0);
    }
  }
  EXPECT_GE(onsets, 1);
  EXPECT_LE(std::abs(onsets - ends), 1);
  EXPECT_GT(r.metrics.time_on_stop_fraction, 0.0);
  EXPECT_LE(r.metrics.time_on_stop_fraction, 1.0);
  EXPECT_GT(r.metrics.peak_contact_force_N, 0.0);
  // seeding intensity exceeds the set depth only by the stop's compliance while on the stop
  EXPECT_GT(r.metrics.seeding_intensity_mm, 50.0);
}

TEST(Simulate, SolverFailureIsReportedWithTimeAndState) {
  RunSettings s;
  s.max_steps = 3000;  // budget
  model::UnitParams unit = field_data::builtin_unit();
  unit.handle.contact.linear_stiffness_N_per_m = 1e12;  // absurd: a 20 kHz contact on a 1 s run
  unit.handle.contact.linear_damping_N_s_per_m = 0.0;
  try {
    // a soft soil, so that the arm comes down on the stiff stop
    (void)studies::simulate(unit, field_data::builtin_soil_for_cone_index(0.05), s);
    FAIL() << "expected a solver failure";
  } catch (const solvers::SolverError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
    EXPECT_NE(msg.find("state"), std::string::npos) << msg;
    EXPECT_EQ(e.state().size(), model::kStateSize);
    EXPECT_GT(e.time(), 0.0);
    EXPECT_LT(e.time(), s.duration_s);
  }
}

TEST(Simulate, InvalidSettingsAreRefusedNamingTheOption) {
  RunSettings s;
  s.velocity_m_per_s = 20.0;
  s.integrator = "euler";
  const auto p = s.validate();
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NE(p[0].find("velocity"), std::string::npos);
  EXPECT_NE(p[0].find("[0.1, 10]"), std::string::npos);
  EXPECT_NE(p[1].find("cvode, gsl"), std::string::npos);
  EXPECT_THROW((void)run(s), ntsu::InputError);
}

namespace {
std::string file_text(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
}  // namespace

// ntsu simulate writes timeseries.csv while the run goes (TimeseriesStream, on the job pool):
// every file must be byte for byte what write_run_outputs formats from the finished run, and a
// stream abandoned before it finishes (the run failed) must leave nothing behind.
TEST(Simulate, TheTimeSeriesWrittenDuringTheRunIsTheOneWrittenAfterIt) {
  namespace fs = std::filesystem;
  const fs::path d = fs::temp_directory_path() / ("ntsu-test-stream-" + std::to_string(::getpid()));
  fs::remove_all(d);
  RunSettings s;
  s.duration_s = 6.0;  // several blocks of rows, and a last one part full
  const studies::Json inputs = studies::settings_json(s);

  studies::TimeseriesStream stream(d / "during", inputs, s.seed);
  studies::RunControl control;
  long samples = 0;
  control.after_sample = [&](const studies::TimeSeries& series) {
    ++samples;
    stream.sample(series);
  };
  const auto during = studies::simulate(field_data::builtin_unit(), field_data::builtin_soil_for_cone_index(0.18), s,
                                        studies::Keep::everything, &control);
  stream.finish();
  studies::write_run_outputs(d / "during", during, inputs, s.seed, studies::Json::object(), &stream);
  EXPECT_EQ(samples, static_cast<long>(during.series.size()));

  const auto after = run(s);
  studies::write_run_outputs(d / "after", after, inputs, s.seed);
  for (const char* f : {"timeseries.csv", "events.csv", "summary.json"}) {
    const std::string a = file_text(d / "after" / f);
    EXPECT_GT(a.size(), 100u) << f;
    EXPECT_EQ(file_text(d / "during" / f), a) << f;
  }
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(d / "during")) names.insert(e.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"events.csv", "summary.json", "timeseries.csv"}));

  {
    studies::TimeseriesStream abandoned(d / "failed" / "run", inputs, s.seed);
    for (int i = 0; i < 3; ++i) abandoned.sample(after.series);  // a few rows, then the run "fails"
    EXPECT_TRUE(fs::exists(d / "failed" / "run"));
  }
  EXPECT_FALSE(fs::exists(d / "failed")) << "an abandoned stream left its directory or temporary";
  fs::remove_all(d);
}
