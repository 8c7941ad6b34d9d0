// Field records (ntsu field) and validation (ntsu validate): recovery of known sines from a
// synthetic acceleration record, recovery of a simulation's own metrics from its displacement
// turned into acceleration, every input error (with nothing written), and the Fig. 8 comparison.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field/field.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/run/run.hpp"

namespace fs = std::filesystem;
using namespace ntsu;
using studies::FieldError;
using studies::FieldOptions;

namespace {

constexpr double kPi = std::numbers::pi;

/// A fresh, empty directory for one test.
fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("ntsu-test-field-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

struct Sine {
  double amplitude_m, frequency_Hz, phase_rad;
};

/// 1 kHz record, 20 s: displacement sines (given as acceleration), white noise, an offset
/// (gravity) and a slow drift (a ramp and a 0.1 Hz wave).
std::string synthetic_csv(const std::vector<Sine>& sines, int channels, double scale = 1.0,
                          std::size_t samples = 20000) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::ostringstream s;
  s.precision(12);
  s << "# synthetic accelerometer record\ntime_s";
  for (int c = 0; c < channels; ++c) s << ",acc" << c;
  s << '\n';
  for (std::size_t i = 0; i < samples; ++i) {
    const double t = static_cast<double>(i) / 1000.0;
    s << t;
    for (int c = 0; c < channels; ++c) {
      double a = 9.80665 + 0.02 * t + 0.05 * std::sin(2 * kPi * 0.1 * t) + noise(rng);
      for (const Sine& w : sines) {
        const double om = 2 * kPi * w.frequency_Hz;
        a -= om * om * w.amplitude_m * std::sin(om * t + w.phase_rad + 0.3 * c);
      }
      s << ',' << a / scale;
    }
    s << '\n';
  }
  return s.str();
}

/// Amplitude (mm) of the spectrum bin nearest f.
double bin_at(const studies::FieldResult& r, std::size_t channel, double f) {
  std::size_t best = 0;
  for (std::size_t k = 0; k < r.spectrum_frequency_Hz.size(); ++k) {
    if (std::abs(r.spectrum_frequency_Hz[k] - f) < std::abs(r.spectrum_frequency_Hz[best] - f)) best = k;
  }
  return r.spectrum_mm[channel][best];
}

// Bin-centred frequencies of the 12 s window (resolution 1/12 Hz), 2-10 Hz.
const std::vector<Sine> kSines{{0.004, 2.25, 0.1}, {0.006, 5.5, 1.0}, {0.002, 8.25, 2.0}};

}  // namespace

TEST(Field, SyntheticRecordGivesAmplitudesWithin3PercentAndFrequenciesWithinOneBin) {
  const fs::path d = scratch("synthetic");
  write_text(d / "rec.csv", synthetic_csv(kSines, 2));
  FieldOptions o;
  o.input = d / "rec.csv";
  o.window_s = {{4.0, 16.0}};
  o.out_dir = d / "out";
  const std::string report = studies::run_field(o);
  EXPECT_NE(report.find("mean"), std::string::npos);

  const studies::FieldResult r = studies::process_field(o);
  ASSERT_EQ(r.channels.size(), 2u);
  EXPECT_DOUBLE_EQ(r.sample_rate_Hz, 1000.0);
  EXPECT_NEAR(r.window_length_s, 12.0, 1e-9);
  EXPECT_NEAR(r.frequency_resolution_Hz, 1.0 / 12.0, 1e-12);
  double worst = 0.0;
  for (std::size_t c = 0; c <= 2; ++c) {  // both channels and the mean
    for (const Sine& w : kSines) {
      // The mean of two channels 0.3 rad apart has amplitude A cos(0.15).
      const double expect = 1e3 * w.amplitude_m * (c == 2 ? std::cos(0.15) : 1.0);
      const double got = bin_at(r, c, w.frequency_Hz);
      EXPECT_NEAR(got, expect, 0.03 * expect) << "channel " << c << " f " << w.frequency_Hz;
      worst = std::max(worst, std::abs(got / expect - 1.0));
    }
    EXPECT_NEAR(r.metrics[c].main_frequency_Hz, 5.5, r.frequency_resolution_Hz);
    EXPECT_NEAR(r.metrics[c].main_frequency_interp_Hz, 5.5, r.frequency_resolution_Hz);
    EXPECT_NEAR(r.metrics[c].max_amplitude_mm, 6.0 * (c == 2 ? std::cos(0.15) : 1.0), 0.18);
  }
  std::cout << "largest relative amplitude error: " << worst << "\n";
  // RMS acceleration: the sines' (A w^2 / sqrt 2 each) plus the noise below 50 Hz.
  double ms = 0.0;
  for (const Sine& w : kSines) ms += 0.5 * std::pow(w.amplitude_m * std::pow(2 * kPi * w.frequency_Hz, 2), 2);
  EXPECT_NEAR(r.metrics[0].frame_acceleration_rms_m_per_s2, std::sqrt(ms), 0.03 * std::sqrt(ms));

  // Outputs: field.json with the inputs and the metrics of ntsu simulate's names.
  std::ifstream in(o.out_dir / "field.json");
  const studies::Json j = studies::Json::parse(in);
  EXPECT_EQ(j["command"], "field");
  EXPECT_EQ(j["ntsu_version"], studies::ntsu_version());
  EXPECT_NEAR(j["max_amplitude_mm"].get<double>(), r.mean().max_amplitude_mm, 1e-12);
  EXPECT_EQ(j["channels"].size(), 3u);
  EXPECT_FALSE(j["window"]["detected"].get<bool>());
  EXPECT_TRUE(fs::exists(o.out_dir / "displacement.csv"));
  EXPECT_TRUE(fs::exists(o.out_dir / "spectrum.csv"));
  fs::remove_all(d);
}

TEST(Field, UnitGAndRateWithoutTimeColumnGiveTheSameResult) {
  const fs::path d = scratch("unit-g");
  // The same record in g, without its time column, at --rate 1000.
  std::string text = synthetic_csv(kSines, 1, 9.80665, 8000);
  std::istringstream lines(text);
  std::string line, stripped;
  while (std::getline(lines, line)) {
    if (line[0] == '#') continue;
    stripped += line.substr(line.find(',') + 1) + "\n";
  }
  write_text(d / "g.csv", stripped);
  write_text(d / "ms2.csv", synthetic_csv(kSines, 1, 1.0, 8000));
  FieldOptions a;
  a.input = d / "ms2.csv";
  a.window_s = {{1.0, 7.0}};
  FieldOptions b = a;
  b.input = d / "g.csv";
  b.unit = "g";
  b.rate_Hz = 1000.0;
  const auto ra = studies::process_field(a), rb = studies::process_field(b);
  EXPECT_NEAR(ra.mean().max_amplitude_mm, rb.mean().max_amplitude_mm, 1e-6);
  EXPECT_EQ(ra.mean().main_frequency_Hz, rb.mean().main_frequency_Hz);
  EXPECT_EQ(rb.rate_source, "rate given");
  fs::remove_all(d);
}

TEST(Field, DetectsTheStablePhaseAfterAQuietStart) {
  const fs::path d = scratch("detect");
  // 3 s standing still (noise only), then 9 s running.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::ostringstream s;
  s << "time_s,acc\n";
  for (int i = 0; i < 12000; ++i) {
    const double t = i / 1000.0, om = 2 * kPi * 6.0;
    s << t << ',' << 9.81 + noise(rng) - (t >= 3.0 ? om * om * 0.005 * std::sin(om * t) : 0.0) << '\n';
  }
  write_text(d / "rec.csv", s.str());
  FieldOptions o;
  o.input = d / "rec.csv";
  const auto r = studies::process_field(o);
  EXPECT_TRUE(r.window_detected);
  EXPECT_GE(r.window_start_s, 3.0 - 0.3);
  EXPECT_LE(r.window_start_s, 3.5);
  EXPECT_GE(r.window_end_s, 11.0);
  EXPECT_NEAR(r.mean().main_frequency_Hz, 6.0, r.frequency_resolution_Hz);
  EXPECT_NEAR(r.mean().max_amplitude_interp_mm, 5.0, 0.15);
  fs::remove_all(d);
}

// A run of the simulator (built-in unit, 0.18 MPa loam, centre-point settings, 5 s, settle 1 s).
// Its frame_y_m series is turned into acceleration by central second differences
// (a_i = (y_{i+1} - 2 y_i + y_{i-1}) fs^2, end samples repeated), written as a record with a time
// column (the whole run, drop from the hanging position included), and processed with the window
// 1.0:5.0 s, exactly the run's stable phase (settle <= t < duration). The simulated frame's main
// frequency lies below the study's 4-10 Hz band (about 1.75 Hz here), so the high-pass cutoff is
// set to 0.5 Hz, below it (gain 0.9999 at 1.75 Hz), instead of the default 1 Hz; the test checks
// that the main frequency is at least twice the cutoff.
TEST(Field, SimulatedDisplacementAsAccelerationGivesBackTheRunsMetrics) {
  constexpr double kHighpass_Hz = 0.5;
  studies::RunSettings st;
  st.duration_s = 5.0;
  st.settle_s = 1.0;
  const auto run = studies::simulate(field_data::builtin_unit(),
                                     field_data::builtin_soil_for_cone_index(0.18), st);
  const auto& y = run.series.frame_y_m;
  const std::size_t n = y.size();
  ASSERT_GT(n, 4000u);
  ASSERT_GE(run.metrics.main_frequency_Hz, 2.0 * kHighpass_Hz);
  const double fs = st.sample_rate_Hz;
  std::vector<double> a(n);
  for (std::size_t i = 1; i + 1 < n; ++i) a[i] = (y[i + 1] - 2 * y[i] + y[i - 1]) * fs * fs;
  a[0] = a[1];
  a[n - 1] = a[n - 2];
  std::ostringstream s;
  s.precision(17);
  s << "time_s,frame\n";
  for (std::size_t i = 0; i < n; ++i) s << run.series.time_s[i] << ',' << a[i] << '\n';
  const fs::path d = scratch("simulated");
  write_text(d / "sim.csv", s.str());

  FieldOptions o;
  o.input = d / "sim.csv";
  o.window_s = {{st.settle_s, st.duration_s}};
  o.highpass_Hz = kHighpass_Hz;
  const auto r = studies::process_field(o);
  EXPECT_NEAR(r.window_length_s, run.metrics.window_length_s, 1e-9);
  EXPECT_NEAR(r.frequency_resolution_Hz, run.metrics.frequency_resolution_Hz, 1e-9);
  EXPECT_NEAR(r.mean().max_amplitude_mm, run.metrics.max_amplitude_mm,
              0.05 * run.metrics.max_amplitude_mm);
  EXPECT_DOUBLE_EQ(r.mean().main_frequency_Hz, run.metrics.main_frequency_Hz);
  std::cout << "simulation: " << run.metrics.max_amplitude_mm << " mm at "
            << run.metrics.main_frequency_Hz << " Hz; field: " << r.mean().max_amplitude_mm
            << " mm at " << r.mean().main_frequency_Hz << " Hz\n";
  fs::remove_all(d);
}

// ---- errors: a FieldError (an InputError) naming file, line, column; nothing written --

namespace {

std::string small_record(std::size_t n, double rate = 1000.0) {
  std::ostringstream s;
  s << "time_s,left,right\n";
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate;
    s << t << ',' << std::sin(2 * kPi * 5 * t) << ',' << std::cos(2 * kPi * 5 * t) << '\n';
  }
  return s.str();
}

/// Runs run_field, expects a FieldError whose message contains every piece, and no output.
void expect_field_error(const FieldOptions& o, const std::vector<std::string>& pieces) {
  try {
    (void)studies::run_field(o);
    ADD_FAILURE() << "no error for " << o.input;
  } catch (const ntsu::InputError& e) {
    EXPECT_NE(dynamic_cast<const FieldError*>(&e), nullptr);
    for (const auto& p : pieces) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " lacks " << p;
    }
  }
  EXPECT_FALSE(fs::exists(o.out_dir)) << o.out_dir << " was created";
}

}  // namespace

TEST(FieldErrors, EachNamesFileLineAndColumnAndWritesNothing) {
  const fs::path d = scratch("errors");
  FieldOptions base;
  base.out_dir = d / "out";
  const std::string good = small_record(3000);

  write_text(d / "good.csv", good);
  FieldOptions o = base;
  o.input = d / "good.csv";
  o.columns = {"left", "middle"};
  expect_field_error(o, {"good.csv", "no column 'middle'", "left, right"});

  // Non-numeric cell on file line 101 (header on line 1).
  std::string bad = good;
  std::size_t pos = 0;
  for (int i = 0; i < 100; ++i) pos = bad.find('\n', pos) + 1;
  const std::size_t comma = bad.find(',', bad.find(',', pos) + 1);
  bad.replace(comma + 1, bad.find('\n', comma) - comma - 1, "n/a");
  write_text(d / "cell.csv", bad);
  o = base;
  o.input = d / "cell.csv";
  expect_field_error(o, {"cell.csv:101", "right", "n/a"});

  // Time going back on line 51.
  std::string back = "time_s,left\n";
  for (int i = 0; i < 3000; ++i) back += std::to_string(i == 49 ? 0.040 : i / 1000.0) + ",0.5\n";
  write_text(d / "time.csv", back);
  o = base;
  o.input = d / "time.csv";
  expect_field_error(o, {"time.csv:51", "column 'time_s'", "must increase"});

  o = base;
  o.input = d / "good.csv";
  o.rate_Hz = 500.0;
  expect_field_error(o, {"good.csv", "column 'time_s'", "1000 Hz", "contradicts", "500"});

  o = base;
  o.input = d / "good.csv";
  o.window_s = {{1.0, 4.0}};
  expect_field_error(o, {"good.csv", "window 1:4 s", "outside the record", "0 to 3 s"});

  write_text(d / "short.csv", small_record(40));
  o = base;
  o.input = d / "short.csv";
  expect_field_error(o, {"short.csv", "too short", "40 samples"});

  write_text(d / "brief.csv", small_record(800));  // 0.8 s < 1 / highpass
  o = base;
  o.input = d / "brief.csv";
  expect_field_error(o, {"brief.csv", "too short", "1 / highpass"});

  o = base;
  o.input = d / "good.csv";
  o.window_s = {{1.0, 1.01}};
  expect_field_error(o, {"good.csv", "window too short", "10 samples"});

  o = base;
  o.input = d / "good.csv";
  o.time_column = "t";
  expect_field_error(o, {"good.csv", "no time column 't'", "no sample rate"});

  o = base;
  o.input = d / "good.csv";
  o.unit = "mm/s2";
  expect_field_error(o, {"good.csv", "unit 'mm/s2'"});

  o = base;
  o.input = d / "missing.csv";
  expect_field_error(o, {"missing.csv"});
  fs::remove_all(d);
}

// ---- validate -----------------------------------------------------------------------------

namespace {

fs::path sim_fixture(const fs::path& dir, double velocity, double amplitude_mm, double frequency_Hz) {
  fs::create_directories(dir);
  studies::Json j;
  j["command"] = "simulate";
  j["inputs"] = {{"velocity_m_per_s", velocity}};
  j["max_amplitude_mm"] = amplitude_mm;
  j["main_frequency_Hz"] = frequency_Hz;
  write_text(dir / "summary.json", j.dump(2));
  return dir;
}

}  // namespace

TEST(Validate, AgainstTheStudysFiguresFromFieldData) {
  const fs::path d = scratch("validate-study");
  // A real ntsu simulate output at 1.39 m/s (summary.json as simulate writes it), two fixtures.
  studies::RunSettings st;
  st.velocity_m_per_s = 1.39;
  const auto run = studies::simulate(field_data::builtin_unit(),
                                     field_data::builtin_soil_for_cone_index(0.18), st);
  studies::write_run_outputs(d / "real139", run, studies::settings_json(st), st.seed);
  studies::ValidateOptions o;
  o.sim_dirs = {sim_fixture(d / "v250", 2.50, 20.0, 3.0), d / "real139",
                sim_fixture(d / "v194", 1.94, 8.0, 7.5) / "summary.json"};
  o.out_dir = d / "out";
  const std::string text = studies::run_validate(o);
  EXPECT_NE(text.find("study figures"), std::string::npos);
  const auto v = studies::validate(o);
  EXPECT_EQ(v.mode, "study figures");
  EXPECT_DOUBLE_EQ(v.band_low_Hz, 4.0);
  EXPECT_DOUBLE_EQ(v.band_high_Hz, 10.0);
  ASSERT_EQ(v.rows.size(), 3u);
  const double errors[] = {1.42, 3.49, 13.20};
  const double speeds[] = {1.39, 1.94, 2.50};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(v.rows[i].velocity_m_per_s, speeds[i]);
    ASSERT_TRUE(v.rows[i].study_amplitude_error_mm);
    EXPECT_DOUBLE_EQ(*v.rows[i].study_amplitude_error_mm, errors[i]);
    EXPECT_FALSE(v.rows[i].measured_max_amplitude_mm);
    EXPECT_FALSE(v.rows[i].both_in_band);
  }
  EXPECT_DOUBLE_EQ(v.rows[0].simulated_max_amplitude_mm, run.metrics.max_amplitude_mm);
  EXPECT_DOUBLE_EQ(v.rows[0].simulated_main_frequency_Hz, run.metrics.main_frequency_Hz);
  EXPECT_EQ(v.rows[0].simulated_in_band, run.metrics.main_frequency_Hz >= 4.0 &&
                                             run.metrics.main_frequency_Hz <= 10.0);
  EXPECT_TRUE(v.rows[1].simulated_in_band);   // 7.5 Hz
  EXPECT_FALSE(v.rows[2].simulated_in_band);  // 3 Hz
  std::ifstream in(o.out_dir / "validation.json");
  const auto j = studies::Json::parse(in);
  EXPECT_EQ(j["rows"].size(), 3u);
  EXPECT_TRUE(j["rows"][0]["measured_max_amplitude_mm"].is_null());
  EXPECT_TRUE(fs::exists(o.out_dir / "validation.csv"));

  // A simulation at a speed the study did not test: an error naming it, nothing written.
  studies::ValidateOptions off = o;
  off.sim_dirs = {sim_fixture(d / "v300", 3.0, 5.0, 6.0)};
  off.out_dir = d / "out-off";
  try {
    (void)studies::run_validate(off);
    ADD_FAILURE() << "no error";
  } catch (const FieldError& e) {
    EXPECT_NE(std::string(e.what()).find("v300"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1.39, 1.94, 2.5 m/s"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(off.out_dir));

  // A summary without the metric.
  fs::create_directories(d / "v139");
  write_text(d / "v139" / "summary.json", R"({"inputs": {"velocity_m_per_s": 1.39}})");
  off.sim_dirs = {d / "v139"};
  EXPECT_THROW((void)studies::validate(off), FieldError);
  fs::remove_all(d);
}

TEST(Validate, AgainstAFieldJsonAndAFieldCsv) {
  const fs::path d = scratch("validate-field");
  write_text(d / "rec.csv", synthetic_csv(kSines, 1));
  FieldOptions f;
  f.input = d / "rec.csv";
  f.window_s = {{4.0, 16.0}};
  f.velocity_m_per_s = 1.94;
  f.out_dir = d / "field";
  (void)studies::run_field(f);
  const double measured = studies::process_field(f).mean().max_amplitude_mm;

  studies::ValidateOptions o;
  o.field = {d / "field" / "field.json"};
  o.sim_dirs = {sim_fixture(d / "sim", 1.94, 9.0, 7.0)};
  o.out_dir = d / "out";
  (void)studies::run_validate(o);
  const auto v = studies::validate(o);
  EXPECT_EQ(v.mode, "field records");
  ASSERT_EQ(v.rows.size(), 1u);
  const auto& row = v.rows[0];
  ASSERT_TRUE(row.measured_max_amplitude_mm && row.amplitude_error_mm && row.both_in_band);
  EXPECT_NEAR(*row.measured_max_amplitude_mm, measured, 1e-9);
  EXPECT_NEAR(*row.amplitude_error_mm, std::abs(9.0 - measured), 1e-9);
  EXPECT_NEAR(*row.measured_main_frequency_Hz, 5.5, 1.0 / 12.0);
  EXPECT_TRUE(*row.both_in_band);
  ASSERT_TRUE(row.study_amplitude_error_mm);
  EXPECT_DOUBLE_EQ(*row.study_amplitude_error_mm, 3.49);
  EXPECT_TRUE(fs::exists(o.out_dir / "validation.csv"));

  // A simulation at another speed matches no record.
  o.sim_dirs = {sim_fixture(d / "sim250", 2.5, 9.0, 7.0)};
  EXPECT_THROW((void)studies::validate(o), FieldError);

  // A field CSV processed on the fly (no velocity): paired with the one simulation.
  o.field = {d / "rec.csv"};
  o.sim_dirs = {d / "sim"};
  const auto w = studies::validate(o);
  ASSERT_EQ(w.rows.size(), 1u);
  ASSERT_TRUE(w.rows[0].measured_main_frequency_Hz);
  EXPECT_NEAR(*w.rows[0].measured_main_frequency_Hz, 5.5, 0.2);
  fs::remove_all(d);
}
