// ntsu plot: every kind of DIR (run, sweep, cone test, field record) drawn from a small fixture
// into valid PNG and SVG files; a missing gnuplot and an empty DIR give clear errors and write
// nothing.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <utility>
#include <vector>
#include <unistd.h>

#include "ntsu/errors.hpp"
#include "ntsu/run/commands.hpp"
#include "ntsu/plot/plot.hpp"
#include "ntsu/doe/sweep.hpp"

namespace fs = std::filesystem;
using namespace ntsu::studies;

namespace {

fs::path scratch() { return fs::temp_directory_path() / ("ntsu-test-plot-" + std::to_string(::getpid())); }

/// Removes the scratch directory after the tests (NTSU_KEEP_PLOTS=1 keeps it for viewing).
struct Scratch : ::testing::Environment {
  void TearDown() override {
    if (!std::getenv("NTSU_KEEP_PLOTS")) {
      std::error_code ec;
      fs::remove_all(scratch(), ec);
    }
  }
};
[[maybe_unused]] ::testing::Environment* const scratch_env = ::testing::AddGlobalTestEnvironment(new Scratch);

fs::path fresh_dir(const std::string& name) {
  const fs::path d = scratch() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write(const fs::path& f, const std::string& text) {
  std::ofstream out(f, std::ios::binary);
  out << text;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (std::uint32_t(static_cast<unsigned char>(s[at])) << 24) | (std::uint32_t(static_cast<unsigned char>(s[at + 1])) << 16) |
         (std::uint32_t(static_cast<unsigned char>(s[at + 2])) << 8) | std::uint32_t(static_cast<unsigned char>(s[at + 3]));
}

/// Every plot as a valid PNG (signature, IHDR of a plausible size) and an SVG containing `title`.
void expect_plots(const PlotReport& r, const fs::path& out, const std::set<std::string>& names,
                  const std::map<std::string, std::string>& titles) {
  std::set<std::string> got;
  for (const auto& f : r.files) {
    ASSERT_EQ(f.parent_path(), out) << f;
    ASSERT_TRUE(fs::is_regular_file(f)) << f;
    ASSERT_GT(fs::file_size(f), 200u) << f;
    const std::string bytes = slurp(f);
    const std::string stem = f.stem().string();
    got.insert(stem);
    if (f.extension() == ".png") {
      ASSERT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << f;
      ASSERT_EQ(bytes.substr(12, 4), "IHDR") << f;
      const auto w = be32(bytes, 16), h = be32(bytes, 20);
      EXPECT_GE(w, 300u) << f;
      EXPECT_LE(w, 4000u) << f;
      EXPECT_GE(h, 300u) << f;
      EXPECT_LE(h, 4000u) << f;
    } else {
      ASSERT_EQ(f.extension(), ".svg") << f;
      const auto open = bytes.find("<svg");
      const auto close = bytes.rfind("</svg>");
      ASSERT_NE(open, std::string::npos) << f;
      ASSERT_NE(close, std::string::npos) << f;
      EXPECT_LT(open, close) << f;
      const auto t = titles.find(stem);
      if (t != titles.end()) {
        EXPECT_NE(bytes.find(t->second), std::string::npos) << f << " lacks '" << t->second << "'";
      }
    }
  }
  for (const auto& n : names) EXPECT_TRUE(got.count(n)) << "no plot " << n;
  EXPECT_EQ(r.files.size(), 2 * got.size());
  // no temporaries left
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_FALSE(e.path().filename().string().starts_with(".ntsu-plot")) << e.path();
  }
}

PlotOptions opts(const fs::path& dir, const fs::path& out = {}, const std::string& gnuplot = {}) {
  PlotOptions o;
  o.dir = dir;
  o.out_dir = out;
  o.gnuplot = gnuplot;
  return o;
}

}  // namespace

TEST(Plot, RunFromSimulate) {
  const fs::path dir = fresh_dir("run");
  SimulateOptions o;
  o.settings.duration_s = 1.5;
  o.settings.settle_s = 0.5;
  o.out_dir = dir;
  (void)run_simulate(o);
  EXPECT_EQ(detect_plot_kind(dir), "run");

  const PlotReport r = run_plot(opts(dir));
  EXPECT_EQ(r.kind, "run");
  expect_plots(r, dir / "plots", {"frame_displacement", "spectrum", "arm_contact"},
               {{"frame_displacement", "Frame vertical displacement"},
                {"spectrum", "Amplitude spectrum of frame displacement"},
                {"arm_contact", "Support arm angle and handle contact force"}});
  // the spectrum's peak label and the stable window are in the SVG text
  EXPECT_NE(slurp(dir / "plots" / "spectrum.svg").find("main peak"), std::string::npos);
  EXPECT_NE(slurp(dir / "plots" / "frame_displacement.svg").find("stable window [0.5, 1.5) s"), std::string::npos);
  EXPECT_NE(r.summary_text.find("run"), std::string::npos);
}

TEST(Plot, SweepFromDoe) {
  const fs::path dir = fresh_dir("doe");
  DoeOptions o;
  o.base.settings.duration_s = 1.2;
  o.base.settings.settle_s = 0.4;
  o.out_dir = dir;
  o.jobs = 2;
  o.progress = false;
  o.handle_signals = false;
  (void)run_doe(o);
  ASSERT_TRUE(fs::exists(dir / "results.csv"));
  const fs::path out = fresh_dir("doe-plots") / "nested";

  const PlotReport r = run_plot(opts(dir, out));
  EXPECT_EQ(r.kind, "sweep");
  const std::vector<std::string> resp = {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"};
  const std::vector<std::string> fac = {"working_velocity_m_per_s", "spring_stiffness_N_per_mm", "cone_index_MPa"};
  std::set<std::string> names;
  std::map<std::string, std::string> titles;
  for (const auto& y : resp) {
    names.insert("main_effects_" + y);
    names.insert("simulated_vs_reference_" + y);
    titles["simulated_vs_reference_" + y] = "simulated against reference (joined by test)";
    titles["main_effects_" + y] = "Main effects on";
    for (std::size_t a = 0; a < fac.size(); ++a) {
      for (std::size_t b = a + 1; b < fac.size(); ++b) {
        names.insert("contour_" + y + "_" + fac[a] + "_" + fac[b]);
        titles["contour_" + y + "_" + fac[a] + "_" + fac[b]] = "response surface over";
      }
    }
  }
  expect_plots(r, out, names, titles);
  EXPECT_EQ(names.size(), 15u);
  // the reference is drawn beside the simulated means
  EXPECT_NE(slurp(out / "main_effects_max_amplitude_mm.svg").find("reference (12 runs)"), std::string::npos);
}

TEST(Plot, ConeTest) {
  const fs::path dir = fresh_dir("cone");
  std::string csv = "# hand-written cone test fixture\ndepth_mm,ci_MPa,ci_smoothed_MPa\n";
  for (int d = 0; d <= 100; d += 2) {
    const double smooth = 0.10 + 0.0012 * d;
    csv += std::to_string(d) + "," + std::to_string(smooth + 0.01 * std::sin(d)) + "," + std::to_string(smooth) + "\n";
  }
  write(dir / "cone_index.csv", csv);
  write(dir / "summary.json", R"({"ci_0mm_MPa": 0.10, "ci_25mm_MPa": 0.13, "ci_50mm_MPa": 0.16,
                                  "ci_75mm_MPa": 0.19, "ci_100mm_MPa": 0.22})");
  EXPECT_EQ(detect_plot_kind(dir), "cone");
  const PlotReport r = run_plot(opts(dir));
  EXPECT_EQ(r.kind, "cone");
  expect_plots(r, dir / "plots", {"cone_index"}, {{"cone_index", "Cone index against depth"}});
  const std::string svg = slurp(dir / "plots" / "cone_index.svg");
  for (const char* level : {"reference 0.12 MPa", "reference 0.18 MPa", "reference 0.25 MPa", "summary readings"}) {
    EXPECT_NE(svg.find(level), std::string::npos) << level;
  }
}

TEST(Plot, FieldRecord) {
  const fs::path dir = fresh_dir("field");
  std::string disp = "# hand-written field fixture\ntime_s,ch1_mm,ch2_mm,mean_mm,in_window\n";
  for (int i = 0; i < 2000; ++i) {
    const double t = i / 1000.0;
    const double a = 3.0 * std::sin(2 * std::numbers::pi * 4.0 * t), b = 2.0 * std::sin(2 * std::numbers::pi * 6.0 * t);
    disp += std::to_string(t) + "," + std::to_string(a) + "," + std::to_string(b) + "," + std::to_string((a + b) / 2) +
            (t >= 0.5 && t < 1.5 ? ",1\n" : ",0\n");
  }
  write(dir / "displacement.csv", disp);
  std::string sp = "frequency_Hz,ch1_mm,ch2_mm,mean_mm\n";
  for (int k = 1; k <= 50; ++k) {
    sp += std::to_string(k) + "," + (k == 4 ? "3.0" : "0.05") + "," + (k == 6 ? "2.0" : "0.04") + "," +
          (k == 4 ? "1.5" : k == 6 ? "1.0" : "0.04") + "\n";
  }
  write(dir / "spectrum.csv", sp);
  write(dir / "field.json", R"({"window": {"start_s": 0.5, "end_s": 1.5},
    "channels": [{"channel": "ch1", "max_amplitude_mm": 3.0, "main_frequency_Hz": 4.0},
                 {"channel": "ch2", "max_amplitude_mm": 2.0, "main_frequency_Hz": 6.0}]})");
  EXPECT_EQ(detect_plot_kind(dir), "field");
  const PlotReport r = run_plot(opts(dir));
  EXPECT_EQ(r.kind, "field");
  expect_plots(r, dir / "plots", {"field_displacement", "field_spectrum"},
               {{"field_displacement", "Field record: vertical displacement"},
                {"field_spectrum", "Field record: amplitude spectrum"}});
  EXPECT_NE(slurp(dir / "plots" / "field_spectrum.svg").find("ch1: 3.00 mm at 4.00 Hz"), std::string::npos);
}

TEST(Plot, ValidationLikeTheStudysFig8) {
  const fs::path dir = fresh_dir("validation");
  write(dir / "validation.json", R"({"frequency_band_Hz": [4.0, 10.0], "rows": [
    {"velocity_m_per_s": 1.39, "measured_max_amplitude_mm": 8.1, "simulated_max_amplitude_mm": 9.5,
     "study_amplitude_error_mm": 1.42, "measured_main_frequency_Hz": 5.5, "simulated_main_frequency_Hz": 4.7},
    {"velocity_m_per_s": 2.5, "measured_max_amplitude_mm": 3.0, "simulated_max_amplitude_mm": 4.2,
     "study_amplitude_error_mm": 13.2, "measured_main_frequency_Hz": 7.1, "simulated_main_frequency_Hz": 6.0}]})");
  EXPECT_EQ(detect_plot_kind(dir), "validation");
  const PlotReport r = run_plot(opts(dir));
  expect_plots(r, dir / "plots", {"validation_amplitude", "validation_frequency"},
               {{"validation_amplitude", "Maximum amplitude, field against simulation"},
                {"validation_frequency", "Main frequency, field against simulation"}});
  EXPECT_NE(slurp(dir / "plots" / "validation_frequency.svg").find("band 4-10 Hz"), std::string::npos);
}

TEST(Plot, MissingGnuplotIsAClearErrorAndWritesNothing) {
  const fs::path dir = fresh_dir("nognuplot");
  write(dir / "cone_index.csv", "depth_mm,ci_MPa\n0,0.1\n50,0.2\n100,0.3\n");
  auto expect_clear = [&](const PlotOptions& o) {
    try {
      (void)run_plot(o);
      ADD_FAILURE() << "no error";
    } catch (const GnuplotNotFound& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("gnuplot not found"), std::string::npos) << m;
      EXPECT_NE(m.find("apt-get install gnuplot-nox"), std::string::npos) << m;
    }
    EXPECT_FALSE(fs::exists(dir / "plots"));
  };
  expect_clear(opts(dir, {}, "/nonexistent/bin/gnuplot"));
  expect_clear(opts(dir, {}, "ntsu-no-such-gnuplot-program"));
  // the environment override, used when PlotOptions::gnuplot is empty
  const char* old = std::getenv("NTSU_GNUPLOT");
  const std::string saved = old ? old : "";
  ::setenv("NTSU_GNUPLOT", "/nonexistent/gnuplot", 1);
  try {
    (void)run_plot(opts(dir));
    ADD_FAILURE() << "no error";
  } catch (const GnuplotNotFound& e) {
    EXPECT_NE(std::string(e.what()).find("NTSU_GNUPLOT='/nonexistent/gnuplot'"), std::string::npos) << e.what();
  }
  if (old) ::setenv("NTSU_GNUPLOT", saved.c_str(), 1);
  else ::unsetenv("NTSU_GNUPLOT");
  EXPECT_FALSE(fs::exists(dir / "plots"));
}

TEST(Plot, FailingGnuplotLeavesNothing) {
  const fs::path dir = fresh_dir("badgnuplot");
  write(dir / "cone_index.csv", "depth_mm,ci_MPa\n0,0.1\n50,0.2\n100,0.3\n");
  EXPECT_THROW((void)run_plot(opts(dir, {}, "/bin/false")), PlotError);
  // gnuplot's failure is a computation failure (exit 3), not bad input
  try {
    (void)run_plot(opts(dir, {}, "/bin/false"));
  } catch (const ntsu::Error& e) {
    EXPECT_EQ(e.exit_code(), ntsu::ExitCode::compute_failure) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "plots"));
}

TEST(Plot, BadContentOfDirIsBadInputNotAGnuplotFailure) {
  // /bin/false as gnuplot: had the content been accepted, the failure would be a PlotError.
  struct Case {
    std::string name;
    std::vector<std::pair<std::string, std::string>> files;
    std::vector<std::string> pieces;  ///< every one in the message
  };
  const std::string ts4 = "time_s,frame_y_mm,arm_angle_deg,handle_contact_force_N\n0,1,2,3\n0.1,1,2,3\n0.2,1,2,3\n0.3,1,2,3\n";
  const std::vector<Case> cases{
      {"nocolumn", {{"cone_index.csv", "depth_mm,ci\n0,0.1\n50,0.2\n"}}, {"cone_index.csv", "no column 'ci_MPa'"}},
      {"cell", {{"cone_index.csv", "depth_mm,ci_MPa\n0,0.1\n50,abc\n"}}, {"cone_index.csv:3", "ci_MPa", "abc"}},
      {"nokey", {{"summary.json", R"({"inputs": {"settle_s": 0.5}})"}, {"timeseries.csv", ts4}},
       {"summary.json", "no key 'inputs.duration_s'"}},
      {"badjson", {{"summary.json", "{not json"}, {"timeseries.csv", ts4}}, {"summary.json", "not valid JSON"}},
      {"few", {{"summary.json", R"({"inputs": {"settle_s": 0, "duration_s": 1}})"},
               {"timeseries.csv", "time_s,frame_y_mm,arm_angle_deg,handle_contact_force_N\n0,1,2,3\n0.1,1,2,3\n"}},
       {"timeseries.csv", "fewer than 4 samples"}},
      {"norows", {{"validation.json", R"({"rows": []})"}}, {"validation.json", "no rows to plot"}},
      {"nook", {{"results.csv", "test,velocity_m_per_s,seeding_intensity_mm,status\n1,1.5,,failed\n"}},
       {"results.csv", "no run with status ok"}},
  };
  for (const Case& c : cases) {
    const fs::path dir = fresh_dir("content-" + c.name);
    for (const auto& [name, text] : c.files) write(dir / name, text);
    try {
      (void)run_plot(opts(dir, {}, "/bin/false"));
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const ntsu::InputError& e) {
      for (const auto& piece : c.pieces) {
        EXPECT_NE(std::string(e.what()).find(piece), std::string::npos) << c.name << ": " << e.what();
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << c.name << ": not an InputError: " << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "plots")) << c.name;
  }
}

TEST(Plot, EmptyDirIsAClearError) {
  const fs::path dir = fresh_dir("empty");
  EXPECT_EQ(detect_plot_kind(dir), "");
  try {
    (void)run_plot(opts(dir));
    ADD_FAILURE() << "no error";
  } catch (const ntsu::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing to plot"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "plots"));
  EXPECT_THROW((void)run_plot(opts(dir / "missing")), ntsu::InputError);
}
