// The sweep behind `ntsu doe`: identical tables whatever the job count, resuming an interrupted
// sweep, bad input refused before anything is written, failing runs recorded in their rows.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/doe/sweep.hpp"

using namespace ntsu;
using namespace ntsu::studies;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

/// A fresh, empty scratch directory per test, removed when the test ends (passed or not).
struct Scratch {
  explicit Scratch(const std::string& name)
      : path(fs::temp_directory_path() / fmt::format("ntsu-test-sweep-{}-{}", ::getpid(), name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  fs::path path;
};

/// Short runs keep the suite fast: 1.2 s simulated, metrics from 0.4 s.
DoeOptions quick(const fs::path& out, int jobs) {
  DoeOptions o;
  o.base.settings.duration_s = 1.2;
  o.base.settings.settle_s = 0.4;
  o.jobs = jobs;
  o.out_dir = out;
  o.progress = false;
  o.handle_signals = false;
  return o;
}

/// Data lines of results.csv (header first), without the '#' lines.
std::vector<std::string> table_lines(const fs::path& csv) {
  std::vector<std::string> out;
  std::stringstream ss(slurp(csv));
  std::string line;
  while (std::getline(ss, line)) {
    if (!line.empty() && line[0] != '#') out.push_back(line);
  }
  return out;
}

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      out.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  out.push_back(cell);
  return out;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  EXPECT_NE(it, header.end()) << name;
  return static_cast<std::size_t>(it - header.begin());
}

}  // namespace

TEST(Sweep, ParallelAndSerialGiveByteIdenticalTables) {
  const Scratch scratch("parallel");
  const fs::path& dir = scratch.path;
  const DoeReport serial = run_doe(quick(dir / "serial", 1));
  const DoeReport parallel = run_doe(quick(dir / "parallel", 2));
  EXPECT_EQ(serial.jobs, 1);
  EXPECT_EQ(parallel.jobs, 2);
  ASSERT_EQ(serial.rows.size(), 19u);
  EXPECT_EQ(serial.failed, 0u);
  EXPECT_EQ(serial.computed, 19u);
  EXPECT_FALSE(serial.interrupted);
  EXPECT_EQ(slurp(dir / "serial/results.csv"), slurp(dir / "parallel/results.csv"));
  EXPECT_EQ(slurp(dir / "serial/results.json"), slurp(dir / "parallel/results.json"));
  for (int t : {1, 11, 19}) {
    const std::string name = fmt::format("runs/run_{}.json", t);
    EXPECT_EQ(slurp(dir / "serial" / name), slurp(dir / "parallel" / name)) << name;
  }

  // The table: test, factors, the three responses first, every other metric, seed, status, error.
  const auto lines = table_lines(dir / "serial/results.csv");
  ASSERT_EQ(lines.size(), 20u);
  const auto header = cells(lines[0]);
  const std::vector<std::string> head{"test", "working_velocity_m_per_s", "spring_stiffness_N_per_mm", "cone_index_MPa",
                                      "seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm", "main_frequency_Hz"};
  EXPECT_TRUE(std::equal(head.begin(), head.end(), header.begin()));
  EXPECT_EQ(header, results_columns(serial.design));
  EXPECT_EQ(header.size(), 4u + 22u + 4u);
  const std::vector<std::string> tail{"seed", "status", "error", "source"};
  EXPECT_TRUE(std::equal(tail.begin(), tail.end(), header.end() - 4));
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto c = cells(lines[i]);
    ASSERT_EQ(c.size(), header.size()) << lines[i];
    EXPECT_EQ(c[0], std::to_string(i));
    EXPECT_EQ(c[column(header, "status")], "ok");
    EXPECT_EQ(c[column(header, "seed")], "1");
    const double y1 = std::stod(c[column(header, "seeding_intensity_mm")]);
    EXPECT_GT(y1, 5.0);
    EXPECT_LT(y1, 100.0);
  }
  // Common random numbers: the five centre points (1, 2, 6, 7, 8) are identical runs.
  EXPECT_EQ(serial.rows[0].metrics.dump(), serial.rows[7].metrics.dump());
  // Provenance: version, source of each row and the test-11 note.
  const std::string csv = slurp(dir / "serial/results.csv");
  EXPECT_TRUE(csv.starts_with("# ntsu " + ntsu_version() + " doe; design paper; 19 runs"));
  EXPECT_NE(csv.find("# note: test 11: printed in the study with 0.15 MPa"), std::string::npos);
  EXPECT_NE(cells(lines[3]).back(), "");
  EXPECT_EQ(cells(lines[3]).back(), "Table 6");
  EXPECT_EQ(cells(lines[5]).back(), "inferred (Box-Behnken edge)");
  const auto json = Json::parse(slurp(dir / "serial/results.json"));
  EXPECT_EQ(json["ntsu_version"], ntsu_version());
  EXPECT_EQ(json["rows"].size(), 19u);
  EXPECT_EQ(json["rows"][10]["test"], 11);
  EXPECT_NE(json["rows"][10]["note"].get<std::string>().find("0.15 MPa"), std::string::npos);
  EXPECT_EQ(json["inputs"]["seed"], 1);
  EXPECT_EQ(json["inputs"]["settings"]["duration_s"], 1.2);
  EXPECT_NE(serial.summary_text.find("19 runs"), std::string::npos) << serial.summary_text;
  // The run record holds the run's complete inputs.
  const auto rec = Json::parse(slurp(dir / "serial/runs/run_3.json"));
  EXPECT_EQ(rec["status"], "ok");
  EXPECT_EQ(rec["inputs"]["settings"]["velocity_m_per_s"], 2.5);
  EXPECT_EQ(rec["inputs"]["unit"]["spring.stiffness_N_per_mm"], 6.0);
  EXPECT_NEAR(rec["inputs"]["soil"]["cone_index.ci_MPa"][0].get<double>(),
              field_data::builtin_soil_for_cone_index(0.12).cone_index.values_Pa()[0] * 1e-6, 1e-12);
}

TEST(Sweep, InterruptedSweepResumesToTheSameTableWithoutRerunningFinishedRuns) {
  const Scratch scratch("resume");
  const fs::path& dir = scratch.path;
  DoeOptions whole = quick(dir / "whole", 2);
  whole.design = "box-behnken";
  (void)run_doe(whole);

  DoeOptions part = quick(dir / "resumed", 2);
  part.design = "box-behnken";
  part.stop_after_runs = 6;
  const DoeReport first = run_doe(part);
  EXPECT_TRUE(first.interrupted);
  EXPECT_EQ(first.computed, 6u);
  EXPECT_EQ(first.not_run, 9u);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "resumed/runs")) {
    EXPECT_FALSE(e.path().filename().string().starts_with(".")) << "no temporary file left";
    EXPECT_TRUE(Json::accept(slurp(e.path()))) << e.path();
    ++files;
  }
  EXPECT_EQ(files, 6u);
  EXPECT_NE(slurp(dir / "resumed/results.csv").find("not run"), std::string::npos);
  EXPECT_NE(first.summary_text.find("resume"), std::string::npos);

  // Resume: the six finished runs are taken from their files, the rest computed.
  std::map<std::string, fs::file_time_type> stamp;
  for (const auto& e : fs::directory_iterator(dir / "resumed/runs")) stamp[e.path().string()] = e.last_write_time();
  part.stop_after_runs.reset();
  part.jobs = 1;
  const DoeReport second = run_doe(part);
  EXPECT_FALSE(second.interrupted);
  EXPECT_EQ(second.reused, 6u);
  EXPECT_EQ(second.computed, 9u);
  for (const auto& [path, t] : stamp) EXPECT_EQ(fs::last_write_time(path), t) << path << " was rewritten";
  EXPECT_EQ(slurp(dir / "whole/results.csv"), slurp(dir / "resumed/results.csv"));
  EXPECT_EQ(slurp(dir / "whole/results.json"), slurp(dir / "resumed/results.json"));

  // Deleting run files reruns exactly those; changed inputs rerun everything.
  fs::remove(dir / "resumed/runs/run_2.json");
  fs::remove(dir / "resumed/runs/run_13.json");
  const DoeReport third = run_doe(part);
  EXPECT_EQ(third.computed, 2u);
  EXPECT_EQ(third.reused, 13u);
  EXPECT_EQ(slurp(dir / "whole/results.csv"), slurp(dir / "resumed/results.csv"));
  part.base.settings.seed = 2;
  const DoeReport fourth = run_doe(part);
  EXPECT_EQ(fourth.computed, 15u);
  EXPECT_EQ(fourth.reused, 0u);
  EXPECT_NE(slurp(dir / "whole/results.csv"), slurp(dir / "resumed/results.csv"));

  // A stop request before the start runs nothing and still leaves a valid table.
  const std::atomic<bool> stop{true};
  DoeOptions stopped = quick(dir / "stopped", 2);
  stopped.stop = &stop;
  const DoeReport none = run_doe(stopped);
  EXPECT_TRUE(none.interrupted);
  EXPECT_EQ(none.not_run, 19u);
  EXPECT_EQ(table_lines(dir / "stopped/results.csv").size(), 20u);
}

namespace {
std::atomic<int> g_test_sigint_count{0};
void count_sigint(int) { g_test_sigint_count.fetch_add(1); }
}  // namespace

TEST(Sweep, SigintStopsDispatchingAndHandlersAreRestored) {
  const Scratch scratch("signal");
  const fs::path& dir = scratch.path;
  // A handler of the test's own, so a signal that arrives after the sweep is harmless.
  struct sigaction mine {}, old {};
  mine.sa_handler = count_sigint;
  sigemptyset(&mine.sa_mask);
  ASSERT_EQ(::sigaction(SIGINT, &mine, &old), 0);

  DoeOptions o = quick(dir / "out", 2);
  o.design = "lhs";
  o.samples = 400;
  o.handle_signals = true;
  std::thread sender([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < deadline) {
      std::error_code ec;
      if (fs::exists(dir / "out/runs/run_3.json", ec)) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ::kill(::getpid(), SIGINT);
  });
  const DoeReport r = run_doe(o);
  sender.join();
  struct sigaction now {};
  ::sigaction(SIGINT, nullptr, &now);
  EXPECT_EQ(now.sa_handler, &count_sigint) << "the sweep restores the previous handler";
  ::sigaction(SIGINT, &old, nullptr);
  if (!r.interrupted) GTEST_SKIP() << "the sweep finished before the signal arrived";
  EXPECT_EQ(g_test_sigint_count.load(), 0) << "the sweep's handler took the signal";
  EXPECT_GT(r.not_run, 0u);
  EXPECT_GE(r.computed, 3u);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir / "out/runs")) {
    EXPECT_EQ(Json::parse(slurp(e.path()))["status"], "ok");
    ++files;
  }
  EXPECT_EQ(files, r.computed);
}

TEST(Sweep, BadInputIsRefusedBeforeAnythingIsWritten) {
  const Scratch scratch("bad");
  const fs::path& dir = scratch.path;
  auto refused = [&](DoeOptions o, const std::string& needle) {
    o.out_dir = dir / "out";
    try {
      (void)run_doe(o);
      ADD_FAILURE() << "accepted; expected: " << needle;
    } catch (const ntsu::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out")) << needle;
  };
  const auto factors = [&](const std::string& name, const std::string& text) {
    write(dir / name, text);
    DoeOptions o = quick(dir / "out", 1);
    o.factors_file = dir / name;
    o.design = "full-factorial";
    return o;
  };
  refused(factors("unknown.toml", "[[factor]]\nkey = \"frame.mas_kg\"\nlevels = [80, 90]\n"),
          (dir / "unknown.toml").string() + ":2: factor[1].key: unknown factor key 'frame.mas_kg'; allowed:");
  refused(factors("inverted.toml", "[[factor]]\nkey = \"velocity_m_per_s\"\nlow = 2.5\nhigh = 1.39\n"),
          (dir / "inverted.toml").string() + ":3: factor[1].low: must be < high (got low = 2.5, high = 1.39)");
  refused(factors("text.toml", "[[factor]]\nkey = \"ssc_N_per_mm\"\nlevels = [2, \"six\", 10]\n"),
          (dir / "text.toml").string() + ":3: factor[1].levels: level 2 must be a number (got 'six')");
  refused(factors("empty.toml", "[[factor]]\nkey = \"ssc_N_per_mm\"\nlevels = []\n"), "factor[1].levels: is empty");
  DoeOptions o = quick(dir / "out", 1);
  o.design = "latin-square";
  refused(o, "design: unknown design 'latin-square'");
  o = quick(dir / "out", 1);
  o.design = (dir / "missing.csv").string();
  refused(o, "missing.csv: cannot open");
  o = quick(dir / "out", 1);
  o.base.settings.velocity_m_per_s = 20.0;
  refused(o, "velocity: must be in [0.1, 10] m/s");
  o = quick(dir / "out", 1);
  o.jobs = -2;
  refused(o, "jobs: must be in [0, 4096]");
  o = quick(dir / "out", 1);
  o.base.cone_index_MPa = 0.2;
  o.base.soil_card = dir / "soil.toml";
  refused(o, "either --soil FILE or --cone-index");
  // An output directory that cannot be made.
  write(dir / "file", "x");
  o = quick(dir / "file" / "out", 1);
  EXPECT_THROW((void)run_doe(o), OutputError);
}

TEST(Sweep, AFailingRunIsRecordedInItsRowAndTheOthersFinish) {
  const Scratch scratch("failing");
  const fs::path& dir = scratch.path;
  write(dir / "runs.csv", "test,frame.mass_kg,velocity_m_per_s\n1,84,1.94\n2,-1,1.94\n3,90,1.94\n4,84,25\n");
  DoeOptions o = quick(dir / "out", 2);
  o.design = (dir / "runs.csv").string();
  const DoeReport r = run_doe(o);
  ASSERT_EQ(r.rows.size(), 4u);
  EXPECT_EQ(r.failed, 2u);
  EXPECT_EQ(r.rows[0].status, "ok");
  EXPECT_EQ(r.rows[2].status, "ok");
  EXPECT_EQ(r.rows[1].status, "failed");
  EXPECT_NE(r.rows[1].error.find("frame.mass_kg: must be > 0 (got -1)"), std::string::npos) << r.rows[1].error;
  EXPECT_EQ(r.rows[3].status, "failed");
  EXPECT_NE(r.rows[3].error.find("velocity: must be in [0.1, 10] m/s"), std::string::npos) << r.rows[3].error;
  EXPECT_NE(r.summary_text.find("2 failed"), std::string::npos) << r.summary_text;
  const auto lines = table_lines(dir / "out/results.csv");
  ASSERT_EQ(lines.size(), 5u);
  const auto header = cells(lines[0]);
  const auto failed = cells(lines[2]);
  EXPECT_EQ(failed[column(header, "status")], "failed");
  EXPECT_NE(failed[column(header, "error")].find("frame.mass_kg"), std::string::npos);
  EXPECT_EQ(failed[column(header, "seeding_intensity_mm")], "");
  EXPECT_EQ(cells(lines[3])[column(header, "status")], "ok");
  // A heavier frame runs deeper.
  EXPECT_GT(r.rows[2].metrics["seeding_intensity_mm"].get<double>(), r.rows[0].metrics["seeding_intensity_mm"].get<double>());
  // The failed run's record exists; a rerun retries it (and fails the same way) and reuses the rest.
  EXPECT_EQ(Json::parse(slurp(dir / "out/runs/run_2.json"))["status"], "failed");
  const DoeReport again = run_doe(o);
  EXPECT_EQ(again.reused, 2u);
  EXPECT_EQ(again.computed, 2u);
}

TEST(Sweep, FactorsReachTheRunSeedsAreRecorded) {
  const Scratch scratch("factors");
  const fs::path& dir = scratch.path;
  write(dir / "f.toml", R"([[factor]]
name = "run_seed"
key = "seed"
levels = [3, 4]

[[factor]]
name = "roughness"
key = "roughness_class"
levels = ["A", "D"]

[[factor]]
name = "ci"
key = "cone_index_MPa"
levels = [0.15]

[[factor]]
name = "bearing"
key = "soil.opener.bearing_coefficient"
levels = [2.5]
)");
  DoeOptions o = quick(dir / "out", 2);
  o.design = "full-factorial";
  o.factors_file = dir / "f.toml";
  const DoeReport r = run_doe(o);
  ASSERT_EQ(r.rows.size(), 4u);
  EXPECT_EQ(r.failed, 0u);
  EXPECT_EQ(r.rows[0].seed, 3u);
  EXPECT_EQ(r.rows[3].seed, 4u);
  const auto rec = Json::parse(slurp(dir / "out/runs/run_2.json"));
  EXPECT_EQ(rec["inputs"]["settings"]["roughness"], "D");
  EXPECT_EQ(rec["inputs"]["seed"], 3);
  EXPECT_NEAR(rec["inputs"]["soil"]["cone_index.ci_MPa"][0].get<double>(),
              field_data::builtin_soil_for_cone_index(0.15).cone_index.values_Pa()[0] * 1e-6, 1e-12);
  EXPECT_EQ(rec["inputs"]["soil"]["opener.bearing_coefficient"], 2.5);
  EXPECT_NE(r.rows[0].metrics.dump(), r.rows[1].metrics.dump()) << "roughness A and D differ";
  EXPECT_NE(r.summary_text.find("seed is a factor"), std::string::npos);

  // Seed per run: base + test - 1; replicated centre points then differ.
  DoeOptions p = quick(dir / "per-run", 2);
  p.design = "box-behnken";
  p.seed_per_run = true;
  p.base.settings.seed = 10;
  const DoeReport b = run_doe(p);
  ASSERT_EQ(b.rows.size(), 15u);
  EXPECT_EQ(b.rows[12].seed, 22u);
  EXPECT_NE(b.rows[12].metrics.dump(), b.rows[13].metrics.dump());

  // lhs, seeded from --seed: the same design and table on a rerun elsewhere.
  DoeOptions l = quick(dir / "lhs1", 2);
  l.design = "lhs";
  l.samples = 5;
  (void)run_doe(l);
  l.out_dir = dir / "lhs2";
  l.jobs = 1;
  (void)run_doe(l);
  EXPECT_EQ(slurp(dir / "lhs1/results.csv"), slurp(dir / "lhs2/results.csv"));
}

// ---- replicates -------------------------------------------------------------------------------

namespace {

DoeOptions replicated(const fs::path& dir, const std::string& out, int jobs, int replicates) {
  DoeOptions o = quick(dir / out, jobs);
  o.design = (dir / "runs.csv").string();
  o.replicates = replicates;
  return o;
}

}  // namespace

TEST(SweepReplicates, EachRowRunsOnItsSeedsWhateverTheJobsAndResumesPerReplicate) {
  const Scratch scratch("replicates");
  const fs::path& dir = scratch.path;
  write(dir / "runs.csv", "test,velocity_m_per_s\n1,1.5\n2,1.94\n3,2.4\n");
  const DoeReport a = run_doe(replicated(dir, "a", 1, 3));
  ASSERT_EQ(a.rows.size(), 3u);
  EXPECT_EQ(a.replicates, 3);
  EXPECT_EQ(a.computed, 9u);
  for (const DoeRow& r : a.rows) {
    EXPECT_EQ(r.status, "ok");
    EXPECT_EQ(r.replicates_ok, 3u);
    EXPECT_EQ(r.seeds, (std::vector<std::uint64_t>{1, 2, 3})) << "common random numbers: seed + k - 1";
  }
  // The row's metric is the mean of its replicates' records; the sd and interval are theirs.
  std::vector<double> v;
  for (const char* f : {"run_2.json", "run_2_rep2.json", "run_2_rep3.json"}) {
    const Json rec = Json::parse(slurp(dir / "a/runs" / f));
    EXPECT_EQ(rec["replicate"], v.size() + 1) << f;
    v.push_back(rec["metrics"]["max_amplitude_mm"].get<double>());
  }
  EXPECT_FALSE(v[0] == v[1] && v[1] == v[2]) << "the replicates' fields differ";
  const double mean = (v[0] + v[1] + v[2]) / 3.0;
  const double sd = std::sqrt(((v[0] - mean) * (v[0] - mean) + (v[1] - mean) * (v[1] - mean) +
                               (v[2] - mean) * (v[2] - mean)) / 2.0);
  const DoeRow& row = a.rows[1];
  EXPECT_NEAR(row.metrics["max_amplitude_mm"].get<double>(), mean, 1e-12 * mean);
  EXPECT_NEAR(row.statistics["max_amplitude_mm"]["std"].get<double>(), sd, 1e-12 * mean);
  const double half = 4.302652729911275 * sd / std::sqrt(3.0);  // t(0.975, 2)
  EXPECT_NEAR(row.statistics["max_amplitude_mm"]["ci95"][0].get<double>(), mean - half, 1e-9 * mean);
  // The table: one row per design row, the statistics columns at the end.
  const auto lines = table_lines(dir / "a/results.csv");
  ASSERT_EQ(lines.size(), 4u);
  const auto header = cells(lines[0]);
  EXPECT_EQ(header, results_columns(a.design, 3));
  EXPECT_EQ(header.size(), 2u + 22u + 4u + 1u + 3u * 22u);
  const auto second = cells(lines[2]);
  EXPECT_EQ(second[column(header, "replicates")], "3");
  EXPECT_EQ(second[column(header, "seed")], "1");
  EXPECT_EQ(std::stod(second[column(header, "max_amplitude_mm")]), row.metrics["max_amplitude_mm"].get<double>());
  EXPECT_EQ(std::stod(second[column(header, "max_amplitude_mm_sd")]), row.statistics["max_amplitude_mm"]["std"].get<double>());
  EXPECT_EQ(std::stod(second[column(header, "max_amplitude_mm_ci95_high")]),
            row.statistics["max_amplitude_mm"]["ci95"][1].get<double>());
  const Json results = Json::parse(slurp(dir / "a/results.json"));
  EXPECT_EQ(results["rows"][1]["seeds"], Json::parse("[1,2,3]"));
  EXPECT_EQ(results["rows"][1]["replicates"], 3);
  EXPECT_EQ(results["summary"]["replicate_runs"], 9);

  // Two jobs: byte-identical files.
  (void)run_doe(replicated(dir, "b", 2, 3));
  EXPECT_EQ(slurp(dir / "a/results.csv"), slurp(dir / "b/results.csv"));
  EXPECT_EQ(slurp(dir / "a/results.json"), slurp(dir / "b/results.json"));

  // Interrupted after 4 runs, then resumed: the same files, the 4 replicates reused.
  DoeOptions part = replicated(dir, "c", 2, 3);
  part.stop_after_runs = 4;
  const DoeReport first = run_doe(part);
  EXPECT_TRUE(first.interrupted);
  EXPECT_EQ(first.computed, 4u);
  part.stop_after_runs.reset();
  const DoeReport resumed = run_doe(part);
  EXPECT_FALSE(resumed.interrupted);
  EXPECT_EQ(resumed.reused, 4u);
  EXPECT_EQ(resumed.computed, 5u);
  EXPECT_EQ(slurp(dir / "a/results.csv"), slurp(dir / "c/results.csv"));
  EXPECT_EQ(slurp(dir / "a/results.json"), slurp(dir / "c/results.json"));
  // One replicate's record lost: only it is rerun.
  fs::remove(dir / "c/runs/run_3_rep2.json");
  const DoeReport again = run_doe(part);
  EXPECT_EQ(again.computed, 1u);
  EXPECT_EQ(again.reused, 8u);
  EXPECT_EQ(slurp(dir / "a/results.csv"), slurp(dir / "c/results.csv"));

  // Seed per run: replicate k of test t on seed 1 + (t - 1) R + k - 1; no seed shared.
  DoeOptions spr = replicated(dir, "d", 2, 3);
  spr.seed_per_run = true;
  const DoeReport d = run_doe(spr);
  EXPECT_EQ(d.rows[1].seeds, (std::vector<std::uint64_t>{4, 5, 6}));
  EXPECT_EQ(d.rows[2].seeds, (std::vector<std::uint64_t>{7, 8, 9}));
  // More replicates later: replicate 1 is the unreplicated run's record.
  const DoeReport single = run_doe(replicated(dir, "e", 2, 1));
  EXPECT_EQ(single.computed, 3u);
  EXPECT_EQ(table_lines(dir / "e/results.csv")[0], lines[0].substr(0, lines[0].find(",replicates")));
  const DoeReport grown = run_doe(replicated(dir, "e", 2, 3));
  EXPECT_EQ(grown.reused, 3u);
  EXPECT_EQ(slurp(dir / "a/results.csv"), slurp(dir / "e/results.csv"));
}

TEST(SweepReplicates, AFailingReplicateIsReportedInItsRowAndTheOthersFinish) {
  const Scratch scratch("replicate_fails");
  const fs::path& dir = scratch.path;
  write(dir / "runs.csv", "test,velocity_m_per_s\n1,1.5\n2,1.94\n3,2.4\n");
  DoeOptions o = replicated(dir, "out", 2, 3);
  o.before_run = [](const RunSettings& s) {
    if ((s.velocity_m_per_s == 1.94 && s.seed == 2) || s.velocity_m_per_s == 2.4)
      throw std::runtime_error("solver gave up");
  };
  const DoeReport r = run_doe(o);
  ASSERT_EQ(r.rows.size(), 3u);
  EXPECT_EQ(r.rows[0].status, "ok");
  EXPECT_EQ(r.rows[1].status, "partial");
  EXPECT_EQ(r.rows[1].replicates_ok, 2u);
  EXPECT_EQ(r.rows[1].error, "replicate 2 (seed 2): solver gave up");
  EXPECT_FALSE(r.rows[1].statistics.is_null());
  EXPECT_EQ(r.rows[2].status, "failed");
  EXPECT_EQ(r.rows[2].replicates_ok, 0u);
  EXPECT_TRUE(r.rows[2].metrics.is_null());
  EXPECT_EQ(r.partial, 1u);
  EXPECT_EQ(r.failed, 1u);
  EXPECT_NE(r.summary_text.find("partial: test 2: replicate 2 (seed 2): solver gave up"), std::string::npos)
      << r.summary_text;
  const auto lines = table_lines(dir / "out/results.csv");
  const auto header = cells(lines[0]);
  const auto partial = cells(lines[2]);
  EXPECT_EQ(partial[column(header, "status")], "partial");
  EXPECT_EQ(partial[column(header, "replicates")], "2");
  EXPECT_NE(partial[column(header, "max_amplitude_mm_sd")], "");
  const auto failed = cells(lines[3]);
  EXPECT_EQ(failed[column(header, "replicates")], "0");
  EXPECT_EQ(failed[column(header, "max_amplitude_mm")], "");
  EXPECT_EQ(failed[column(header, "max_amplitude_mm_sd")], "");
}

TEST(SweepReplicates, BadCountsAreRefusedBeforeAnythingIsWritten) {
  const Scratch scratch("replicate_bad");
  const fs::path& dir = scratch.path;
  for (int bad : {0, -1, 100001}) {
    DoeOptions o = quick(dir / "out", 1);
    o.replicates = bad;
    try {
      (void)run_doe(o);
      ADD_FAILURE() << bad << " accepted";
    } catch (const ntsu::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fmt::format("--replicates: must be in [1, 100000] (got {})", bad)),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out"));
  }
}
