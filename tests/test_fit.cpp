// ntsu fit / compare / optimize (issue 3): the calibration loop on a problem with a known answer.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/fit/fit.hpp"
#include <nlohmann/json.hpp>

using namespace ntsu;
namespace fs = std::filesystem;

namespace {

studies::SimulateOptions short_runs() {
  studies::SimulateOptions o;
  o.settings.duration_s = 1.6;
  o.settings.settle_s = 0.8;
  return o;
}

/// A reference table made by the simulator itself with known soil coefficients: each run's
/// responses on seed 1, or their means over seeds 1..replicates.
std::vector<studies::ReferenceRun> synthetic_reference(double bearing, double speed, int replicates = 1) {
  const studies::SimulateOptions base = short_runs();
  std::vector<studies::ReferenceRun> runs;
  int test = 1;
  for (double v : {1.39, 2.5}) {
    for (double ci : {0.12, 0.18, 0.25}) {
      // on the cards a fit starts from (the uncalibrated set), with the coefficients given
      auto soil = field_data::builtin_soil_for_cone_index(ci, field_data::CardSet::uncalibrated);
      field_data::set_soil_parameter(soil, "opener.bearing_coefficient", bearing);
      field_data::set_soil_parameter(soil, "opener.speed_coefficient_s2_per_m2", speed);
      studies::RunSettings st = base.settings;
      st.velocity_m_per_s = v;
      st.ssc_N_per_mm = 6.0;
      studies::ReferenceRun run{test++, v, 6.0, ci, 0.0, 0.0, 0.0};
      for (int k = 0; k < replicates; ++k) {
        st.seed = base.settings.seed + static_cast<std::uint64_t>(k);
        const auto m = studies::simulate(field_data::builtin_unit(field_data::CardSet::uncalibrated), soil, st).metrics;
        run.seeding_intensity_mm += m.seeding_intensity_mm / replicates;
        run.vertical_force_N += m.vertical_force_N / replicates;
        run.max_amplitude_mm += m.max_amplitude_mm / replicates;
      }
      runs.push_back(run);
    }
  }
  return runs;
}

}  // namespace

TEST(Fit, RecoversTheParametersThatMadeTheReference) {
  const double bearing = 2.45, speed = 0.05;  // the first-estimate cards have 2.1 and 0.02
  const auto ref = synthetic_reference(bearing, speed);
  studies::FitOptions o;
  o.parameters = {"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2"};
  o.base = short_runs();
  o.jobs = 2;
  const studies::FitResult r = studies::fit_reference(ref, o);
  ASSERT_EQ(r.parameters.size(), 2u);
  EXPECT_NEAR(r.parameters[0].value, bearing, 0.05 * bearing);
  EXPECT_NEAR(r.parameters[1].value, speed, 0.05 * speed);
  EXPECT_LT(r.chi2, 1e-3 * r.chi2_initial);
  EXPECT_LE(r.parameters[0].ci95_low, r.parameters[0].value);
  EXPECT_GE(r.parameters[0].ci95_high, r.parameters[0].value);
  for (const auto& run : r.runs) {
    EXPECT_NEAR(run.seeding_intensity_mm, run.reference.seeding_intensity_mm, 0.2);
  }
}

TEST(Fit, CrossValidationPredictsHeldOutRunsOfAReferenceTheModelMade) {
  // Every fold's fit recovers the coefficients that made the table, so the runs it did not see
  // are predicted as well as the fitted ones are reproduced.
  const auto ref = synthetic_reference(2.45, 0.05);
  studies::FitOptions o;
  o.parameters = {"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2"};
  o.base = short_runs();
  o.jobs = 2;
  const studies::CrossValidation cv = studies::cross_validate(ref, o, 3);
  EXPECT_EQ(cv.scheme, "3-fold");
  EXPECT_EQ(cv.failed_fits, 0u);
  ASSERT_EQ(cv.errors.size(), 3u);
  EXPECT_EQ(cv.errors[0].response, "seeding_intensity_mm");
  EXPECT_EQ(cv.errors[0].n, ref.size());
  EXPECT_LT(cv.errors[0].mae, 0.2);
  EXPECT_LT(cv.errors[1].mae, 2.0) << "vertical force, N";
  for (std::size_t i = 0; i < ref.size(); ++i) {
    EXPECT_NEAR(cv.predictions[i][0], ref[i].seeding_intensity_mm, 0.3) << "test " << ref[i].test;
  }
  // Folds that leave too few runs to fit, or more folds than runs, are refused.
  EXPECT_THROW((void)studies::cross_validate(ref, o, 1), ntsu::InputError);
  EXPECT_THROW((void)studies::cross_validate(ref, o, 7), ntsu::InputError);
  o.parameters = {"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2", "frame.mass_kg",
                  "opener.damping_N_s_per_m", "wheel.bearing_coefficient", "wheel.damping_N_s_per_m"};
  EXPECT_THROW((void)studies::cross_validate(ref, o, 2), ntsu::InputError);
}

TEST(Fit, ReplicatesFitEachRunsMeanOverTheSeeds) {
  // A table of 3-seed means: the fit with replicates = 3 reproduces every run's responses as the
  // mean of seeds 1, 2 and 3 at the fitted values (simulated here one by one), recovers the
  // coefficients that made it, and gives the same bits on 1 and 2 threads.
  const double bearing = 2.45, speed = 0.05;
  const auto ref = synthetic_reference(bearing, speed, 3);
  studies::FitOptions o;
  o.parameters = {"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2"};
  o.base = short_runs();
  o.replicates = 3;
  o.jobs = 2;
  const studies::FitResult r = studies::fit_reference(ref, o);
  ASSERT_EQ(r.parameters.size(), 2u);
  EXPECT_NEAR(r.parameters[0].value, bearing, 0.02 * bearing);
  EXPECT_NEAR(r.parameters[1].value, speed, 0.05 * speed);
  ASSERT_EQ(r.runs.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    auto soil = field_data::builtin_soil_for_cone_index(ref[i].cone_index_MPa, field_data::CardSet::uncalibrated);
    field_data::set_soil_parameter(soil, "opener.bearing_coefficient", r.parameters[0].value);
    field_data::set_soil_parameter(soil, "opener.speed_coefficient_s2_per_m2", r.parameters[1].value);
    studies::RunSettings st = o.base.settings;
    st.velocity_m_per_s = ref[i].velocity_m_per_s;
    st.ssc_N_per_mm = ref[i].ssc_N_per_mm;
    double seeding = 0.0, amplitude = 0.0;
    std::vector<double> amplitudes;
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      st.seed = seed;
      const auto m = studies::simulate(field_data::builtin_unit(field_data::CardSet::uncalibrated), soil, st).metrics;
      seeding += m.seeding_intensity_mm;
      amplitude += m.max_amplitude_mm;
      amplitudes.push_back(m.max_amplitude_mm);
    }
    EXPECT_NEAR(r.runs[i].seeding_intensity_mm, seeding / 3.0, 1e-12 * seeding) << "test " << ref[i].test;
    EXPECT_NEAR(r.runs[i].max_amplitude_mm, amplitude / 3.0, 1e-12 * amplitude) << "test " << ref[i].test;
    if (i == 0) {
      EXPECT_NE(amplitudes[0], amplitudes[1]) << "the seeds must differ, or the mean tests nothing";
    }
  }
  o.jobs = 1;
  const studies::FitResult serial = studies::fit_reference(ref, o);
  for (std::size_t j = 0; j < 2; ++j) EXPECT_EQ(serial.parameters[j].value, r.parameters[j].value);
}

TEST(Fit, ResponsesChooseTheObjectiveAndAreChecked) {
  // Seeding intensity alone still pins the coefficients that made the table.
  const double bearing = 2.45;
  auto ref = synthetic_reference(bearing, 0.05);
  studies::FitOptions o;
  o.parameters = {"opener.bearing_coefficient", "opener.speed_coefficient_s2_per_m2"};
  o.base = short_runs();
  o.jobs = 2;
  o.responses = {"seeding_intensity_mm"};
  const studies::FitResult r = studies::fit_reference(ref, o);
  ASSERT_EQ(r.responses, std::vector<std::string>{"seeding_intensity_mm"});
  ASSERT_EQ(r.scales.size(), 1u);
  EXPECT_EQ(r.scales[0], 1.0);  // no replicated runs in this table: the fallback scale
  EXPECT_NEAR(r.parameters[0].value, bearing, 0.05 * bearing);
  const auto refused = [&](std::vector<std::string> responses, const std::string& needle) {
    o.responses = std::move(responses);
    try {
      (void)studies::fit_reference(ref, o);
      ADD_FAILURE() << "accepted; wanted an error with " << needle;
    } catch (const ntsu::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused({"furrow_colour"}, "allowed: seeding_intensity_mm, vertical_force_N, max_amplitude_mm");
  refused({"vertical_force_N", "vertical_force_N"}, "listed twice");
  refused({}, "at least one response");
  ref[2].max_amplitude_mm = NAN;  // a table without that response for one run
  refused({"max_amplitude_mm"}, "no max_amplitude_mm value for test 3");
}

TEST(Fit, ReplicateScaleIsThePureErrorStandardDeviation) {
  std::vector<studies::ReferenceRun> runs{{1, 1.94, 6, 0.18, 36.0, 1000, 0}, {2, 1.94, 6, 0.18, 38.0, 1004, 0},
                                          {3, 2.5, 6, 0.18, 30.0, 990, 0}};
  EXPECT_NEAR(studies::replicate_sd(runs, &studies::ReferenceRun::seeding_intensity_mm), std::sqrt(2.0), 1e-12);
  runs.pop_back();
  runs.pop_back();
  EXPECT_TRUE(std::isnan(studies::replicate_sd(runs, &studies::ReferenceRun::seeding_intensity_mm)));
}

TEST(Fit, UnknownParameterKeyIsRefusedNamingIt) {
  studies::FitOptions o;
  o.parameters = {"opener.colour"};
  try {
    (void)studies::fit_reference(synthetic_reference(2.1, 0.02), o);
    FAIL();
  } catch (const ntsu::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("opener.colour"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("opener.bearing_coefficient"), std::string::npos);
  }
}

TEST(Compare, AgainstItselfAndAgainstAShiftedCopy) {
  const fs::path dir = fs::temp_directory_path() / ("ntsu-compare-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path reference = NTSU_SOURCE_DIR "/field_data/reference/doe_results_calibration.csv";
  const std::string self = studies::run_compare({reference, reference, {}});
  EXPECT_NE(self.find("seeding_intensity_mm: MAE 0, bias +0, correlation 1.000 (n = 12)"), std::string::npos) << self;
  EXPECT_EQ(self.find("DIFFERS"), std::string::npos);
  // shifted copy: +2 mm on every seeding intensity -> MAE 2, bias +2, same main effects
  std::ifstream in(reference);
  std::ofstream out(dir / "shifted.csv");
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    cells[4] = std::to_string(std::stod(cells[4]) + 2.0);
    for (std::size_t i = 0; i < cells.size(); ++i) out << (i ? "," : "") << cells[i];
    out << "\n";
  }
  out.close();
  const std::string shifted = studies::run_compare({reference, dir / "shifted.csv", dir / "out"});
  EXPECT_NE(shifted.find("seeding_intensity_mm: MAE 2, bias +2, correlation 1.000"), std::string::npos) << shifted;
  EXPECT_TRUE(fs::exists(dir / "out" / "compare.json"));
  fs::remove_all(dir);
}

TEST(Optimize, FindsTheLeastAmplitudeFeasiblePointAndRefusesInvertedBounds) {
  studies::OptimizeOptions o;
  o.cone_index_MPa = 0.18;
  o.min_depth_mm = 38.0;
  o.grid = 3;
  o.refinements = 1;
  o.base = short_runs();
  o.jobs = 2;
  const std::string txt = studies::run_optimize(o);
  EXPECT_NE(txt.find("optimum: velocity"), std::string::npos) << txt;
  EXPECT_NE(txt.find("18 runs"), std::string::npos) << txt;
  o.velocity_min_m_per_s = 2.5;
  o.velocity_max_m_per_s = 1.39;
  try {
    (void)studies::run_optimize(o);
    FAIL();
  } catch (const ntsu::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bounds: velocity low 2.5 must be below high 1.39"), std::string::npos);
  }
}

TEST(Fit, ShippedCalibratedCardsAreWhatTheFitGives) {
  // field_data/calibrated/ is regenerated only by scripts/calibrate-cards.sh; this checks it is
  // current: the same fit (deterministic) gives the shipped values.
  std::ifstream in(NTSU_SOURCE_DIR "/field_data/calibrated/fit.json");
  ASSERT_TRUE(in.good());
  const auto shipped = nlohmann::json::parse(in);
  // the fit scripts/calibrate-cards.sh ran, as its fit.json records it
  studies::FitOptions o;
  o.parameters.clear();
  for (const auto& p : shipped["parameters"]) o.parameters.push_back(p["key"]);
  o.responses = shipped["responses"].get<std::vector<std::string>>();
  o.replicates = shipped["replicates"];
  o.base.settings.seed = shipped["seed"];
  ASSERT_EQ(o.replicates, 10) << "the shipped cards are fitted to 10-seed means (scripts/calibrate-cards.sh)";
  o.jobs = 2;
  const auto r = studies::fit_reference(
      studies::read_reference_runs(NTSU_SOURCE_DIR "/field_data/reference/doe_results_calibration.csv"), o);
  ASSERT_EQ(shipped["parameters"].size(), r.parameters.size());
  for (std::size_t j = 0; j < r.parameters.size(); ++j) {
    EXPECT_EQ(shipped["parameters"][j]["key"], r.parameters[j].key);
    const double v = shipped["parameters"][j]["value"];
    EXPECT_NEAR(r.parameters[j].value, v, 1e-9 * std::abs(v)) << r.parameters[j].key;
  }
  for (const char* file : {"loam_ci012.toml", "loam_ci018.toml", "loam_ci025.toml"}) {
    const auto card = field_data::load_soil_card(fs::path(NTSU_SOURCE_DIR "/field_data/calibrated") / file);
    EXPECT_EQ(card.status, "calibrated") << file;
    for (const auto& p : r.parameters) {
      const auto& soil_keys = field_data::soil_parameter_keys();
      if (std::find(soil_keys.begin(), soil_keys.end(), p.key) == soil_keys.end()) continue;  // a unit key
      EXPECT_NEAR(field_data::get_soil_parameter(card, p.key), p.value, 1e-8 * std::abs(p.value)) << file << " " << p.key;
    }
  }
}

TEST(Fit, AParameterNoRunRespondsToIsReportedNotIdentified) {
  // A downforce spring slack in every run (free length 0.10 m): no run responds to its free
  // length, so the fit cannot tell its value; it must say so instead of a zero-width interval.
  const auto ref = synthetic_reference(2.45, 0.05);
  studies::FitOptions o;
  o.parameters = {"opener.bearing_coefficient", "spring.free_length_m"};
  o.base = short_runs();
  o.base.unit_card_text = studies::SimulateOptions::CardText{
      "slack_spring.toml", field_data::set_card_value(field_data::builtin_unit_card_text(field_data::CardSet::uncalibrated),
                                                      "spring.free_length_m", 0.10)};
  o.jobs = 2;
  const studies::FitResult r = studies::fit_reference(ref, o);
  ASSERT_EQ(r.parameters.size(), 2u);
  EXPECT_TRUE(r.parameters[0].identified);
  EXPECT_GT(r.parameters[0].std_error, 0.0);
  EXPECT_FALSE(r.parameters[1].identified);
  EXPECT_DOUBLE_EQ(r.parameters[1].value, 0.10);  // never moved: no gradient
  EXPECT_TRUE(std::isnan(r.parameters[1].std_error));
  EXPECT_TRUE(std::isnan(r.parameters[1].ci95_low) && std::isnan(r.parameters[1].ci95_high));
}

TEST(Fit, TheDefaultCardsMeetTheGoalsOnThePublishedRunsAsTenSeedMeans) {
  // The built-in defaults (field_data/calibrated/) on the 12 published runs, at the runs' full
  // length, against issue 11's goals: seeding intensity within 3 mm, vertical force within 20 N
  // and maximum amplitude within 3 mm (MAE). The cards were fitted to each run's mean over seeds
  // 1-10 (scripts/calibrate-cards.sh), so this takes the same means: one seed is one draw of the
  // random fields (seed 1 alone misses the seeding goal, README). These runs are the ones the cards
  // were fitted on, so this is the fit's own error, not a prediction (README, validation: the
  // cross-validated figures); it fails when the defaults stop being the fitted cards or the model
  // moves away from them.
  const auto runs =
      studies::read_reference_runs(NTSU_SOURCE_DIR "/field_data/reference/doe_results_calibration.csv");
  ASSERT_EQ(runs.size(), 12u);
  constexpr int seeds = 10;
  double seeding = 0.0, force = 0.0, amplitude = 0.0;
  for (const auto& ref : runs) {
    studies::RunSettings st;
    st.velocity_m_per_s = ref.velocity_m_per_s;
    st.ssc_N_per_mm = ref.ssc_N_per_mm;
    double y1 = 0.0, y2 = 0.0, y3 = 0.0;
    for (int k = 0; k < seeds; ++k) {
      st.seed = 1 + static_cast<std::uint64_t>(k);
      const auto m = studies::simulate(field_data::builtin_unit(),
                                       field_data::builtin_soil_for_cone_index(ref.cone_index_MPa), st, studies::Keep::metrics)
                         .metrics;
      y1 += m.seeding_intensity_mm / seeds;
      y2 += m.vertical_force_N / seeds;
      y3 += m.max_amplitude_mm / seeds;
    }
    seeding += std::abs(y1 - ref.seeding_intensity_mm) / 12.0;
    force += std::abs(y2 - ref.vertical_force_N) / 12.0;
    amplitude += std::abs(y3 - ref.max_amplitude_mm) / 12.0;
  }
  EXPECT_LE(seeding, 3.0);
  EXPECT_LE(force, 20.0);
  EXPECT_LE(amplitude, 3.0);
}

TEST(ValidateAgainstDem, RecoversKnownOffsetsFromATableTheSurrogateMade) {
  // A "DEM" table made by the surrogate itself, offset by known amounts per metric: the validation
  // must find exactly those differences, and judge the goals by them (3 mm, 30 N, 2 mm per run).
  const fs::path dir = fs::temp_directory_path() / ("ntsu-validate-dem-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const studies::SimulateOptions base = short_runs();
  const double d_seeding = 2.5, d_force = -40.0, d_amplitude = 1.0;  // within, beyond, within
  std::ofstream t(dir / "dem.csv");
  t << "test,working_velocity_m_per_s,spring_stiffness_N_per_mm,cone_index_MPa,seeding_intensity_mm,"
       "vertical_force_N,max_amplitude_mm,duration_s,settle_s\n";
  int test = 1;
  for (double v : {1.39, 2.5}) {
    for (double ci : {0.12, 0.25}) {
      studies::RunSettings st = base.settings;
      st.velocity_m_per_s = v;
      st.ssc_N_per_mm = 6.0;
      const auto m = studies::simulate(field_data::builtin_unit(), field_data::builtin_soil_for_cone_index(ci), st).metrics;
      // the surrogate is off by +d from the DEM
      t << fmt::format("{},{},6,{},{},{},{},{},{}\n", test++, v, ci, m.seeding_intensity_mm - d_seeding,
                       m.vertical_force_N - d_force, m.max_amplitude_mm - d_amplitude, st.duration_s, st.settle_s);
    }
  }
  t.close();
  studies::DemValidationOptions o;
  o.results = dir / "dem.csv";
  o.base = base;
  o.out_dir = dir / "out";
  o.jobs = 2;
  const std::string txt = studies::run_validate_against_dem(o).text;
  std::ifstream in(dir / "out" / "validation_dem.json");
  const auto j = nlohmann::json::parse(in);
  const std::pair<const char*, double> expected[] = {
      {"seeding_intensity_mm", d_seeding}, {"vertical_force_N", d_force}, {"max_amplitude_mm", d_amplitude}};
  for (const auto& [metric, d] : expected) {
    const auto& r = j["responses"][metric];
    EXPECT_EQ(r["n"].get<int>(), 4) << metric;
    EXPECT_NEAR(r["bias"].get<double>(), d, 1e-9 * std::abs(d)) << metric << "\n" << txt;
    EXPECT_NEAR(r["mae"].get<double>(), std::abs(d), 1e-9 * std::abs(d)) << metric;
    EXPECT_NEAR(r["correlation"].get<double>(), 1.0, 1e-12) << metric;
    for (const auto& [factor, e] : r["main_effects"].items()) EXPECT_TRUE(e["sign_agrees"].get<bool>()) << metric << " " << factor;
  }
  EXPECT_TRUE(j["goals"]["seeding_intensity_mm"]["met"].get<bool>());
  EXPECT_FALSE(j["goals"]["vertical_force_N"]["met"].get<bool>());
  EXPECT_EQ(j["goals"]["vertical_force_N"]["within"].get<int>(), 0);
  EXPECT_TRUE(j["goals"]["max_amplitude_mm"]["met"].get<bool>());
  EXPECT_NE(txt.find("vertical_force_N       within 30 N: 0 of 4 runs"), std::string::npos) << txt;

  // the same table against a surrogate of another duration is refused, and nothing is written
  studies::DemValidationOptions other = o;
  other.base.settings.duration_s = 2.0;
  other.out_dir = dir / "refused";
  EXPECT_THROW((void)studies::run_validate_against_dem(other), ntsu::InputError);
  EXPECT_FALSE(fs::exists(dir / "refused"));
  fs::remove_all(dir);
}
