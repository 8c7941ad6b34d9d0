// ntsu validate --against dem: the surrogate against the full DEM mode, run for run.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <system_error>

#include "ntsu/doe/design.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/fit/fit.hpp"
#include "ntsu/plot/plot.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;
namespace {

/// Issue 11's goals for the surrogate against the DEM mode, per run.
struct Goal {
  const char* metric;
  double tolerance;
  const char* unit;
};
constexpr Goal kGoals[] = {{"seeding_intensity_mm", 3.0, "mm"},
                           {"vertical_force_N", 30.0, "N"},
                           {"max_amplitude_mm", 2.0, "mm"}};

/// The DEM table's factor columns, in the default design's names (doe_levels.csv).
constexpr const char* kFactorColumns[] = {"working_velocity_m_per_s", "spring_stiffness_N_per_mm", "cone_index_MPa"};

std::string number_cell(double x) { return std::isfinite(x) ? fmt::format("{}", x) : std::string(); }

}  // namespace

std::string run_validate_against_dem(const DemValidationOptions& o) {
  // Every input checked before anything is written.
  const std::string from_table = "validate --against dem takes each run's {} from the DEM table (--results)";
  refuse_options(o.base, {{"--velocity", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--velocity-kmh", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--ssc", fmt::format(fmt::runtime(from_table), "SSC")},
                          {"--cone-index", fmt::format(fmt::runtime(from_table), "cone index") +
                                               " (--soil chooses the card it scales)"}});
  if (o.base.settings.soil_model != "surrogate")
    throw InputError("--soil-model: validate --against dem runs the surrogate beside the DEM table's runs; "
                     "the DEM side is --results (allowed: surrogate)");
  if (o.jobs < 0 || o.jobs > 4096) throw InputError(fmt::format("--jobs: must be in [0, 4096], 0 = all cores (got {})", o.jobs));
  const RunBase base = resolve_run_base(o.base);
  const Table dem = Table::read_csv(o.results);
  for (const char* c : {"test", kFactorColumns[0], kFactorColumns[1], kFactorColumns[2]}) {
    if (!dem.has_column(c))
      throw InputError(fmt::format("{}: no column '{}' (a DEM table needs test, {}, {}, {} and metric columns; "
                                   "columns: {})",
                                   o.results.string(), c, kFactorColumns[0], kFactorColumns[1], kFactorColumns[2],
                                   dem.column_list()));
  }
  std::vector<std::string> metrics;
  for (const std::string& m : metric_names())
    if (dem.has_column(m)) metrics.push_back(m);
  if (metrics.empty())
    throw InputError(fmt::format("{}: no metric column (such as seeding_intensity_mm); columns: {}", o.results.string(),
                                 dem.column_list()));
  for (const std::string& m : metrics) (void)dem.numeric_or_empty(m);  // a bad cell is named now
  const std::vector<double> test = dem.numeric("test");
  std::vector<std::vector<double>> factor(3);
  for (std::size_t f = 0; f < 3; ++f) factor[f] = dem.numeric(kFactorColumns[f]);
  const std::vector<std::string> status =
      dem.has_column("status") ? dem.text("status") : std::vector<std::string>(dem.rows(), "ok");
  // the surrogate's settings must be the DEM runs' own where the table records them
  const std::pair<const char*, double> recorded[] = {{"duration_s", base.settings.duration_s},
                                                     {"settle_s", base.settings.settle_s}};
  std::vector<std::vector<double>> recorded_values;  // parsed once; empty when the table lacks it
  for (const auto& [column, value] : recorded)
    recorded_values.push_back(dem.has_column(column) ? dem.numeric(column) : std::vector<double>{});
  std::vector<std::string> problems;
  const std::vector<Factor> factors = default_factors();
  std::map<long, std::size_t> seen;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < dem.rows(); ++i) {
    const std::string at = fmt::format("{}:{}", o.results.string(), dem.line_of(i));
    if (!(test[i] >= 1 && test[i] <= 1e9 && std::floor(test[i]) == test[i])) {
      problems.push_back(fmt::format("{}: column 'test': must be a positive integer (got {})", at, test[i]));
      continue;
    }
    if (!seen.emplace(std::lround(test[i]), i).second)
      problems.push_back(fmt::format("{}: column 'test': test {} appears twice", at, test[i]));
    for (std::size_t f = 0; f < 3; ++f) {
      const auto it = std::find_if(factors.begin(), factors.end(), [&](const Factor& x) { return x.name == kFactorColumns[f]; });
      if (it == factors.end()) throw std::logic_error("default_factors() lacks " + std::string(kFactorColumns[f]));
      if (const std::string m = check_level(*it, Level{factor[f][i]}); !m.empty())
        problems.push_back(fmt::format("{}: column '{}': {}", at, kFactorColumns[f], m));
    }
    if (const std::string m = cone_index_problem(factor[2][i], "cone_index_MPa"); !m.empty())
      problems.push_back(fmt::format("{}: {}", at, m));
    for (std::size_t c = 0; c < std::size(recorded); ++c) {
      const auto& [column, value] = recorded[c];
      if (recorded_values[c].empty()) continue;
      const double v = recorded_values[c][i];
      if (std::abs(v - value) > 1e-9 * std::max(1.0, std::abs(value)))
        problems.push_back(fmt::format("{}: column '{}': the DEM run's {} s is not the surrogate's {} s (give --{} {})",
                                       at, column, v, value, column == std::string("duration_s") ? "duration" : "settle", v));
    }
    if (status[i] == "ok") used.push_back(i);
  }
  if (!problems.empty()) throw InputError(fmt::format("{}", fmt::join(problems, "\n")));
  if (used.empty()) throw InputError(o.results.string() + ": no run with status ok");
  check_output_directory(o.out_dir);

  // The DEM runs used (ok rows; test, factors, metrics) and the surrogate's design of the same runs.
  std::string dem_csv = fmt::format("# ntsu {} validate --against dem: the ok runs of {}\ntest", ntsu_version(),
                                    o.results.string());
  std::string design_csv = "test";
  for (const char* c : kFactorColumns) {
    dem_csv += std::string(",") + c;
    design_csv += std::string(",") + c;
  }
  for (const std::string& m : metrics) dem_csv += "," + m;
  dem_csv += "\n";
  design_csv += "\n";
  std::vector<std::vector<double>> metric_values;
  for (const std::string& m : metrics) metric_values.push_back(dem.numeric_or_empty(m));
  for (std::size_t i : used) {
    std::string row = fmt::format("{}", std::lround(test[i]));
    for (std::size_t f = 0; f < 3; ++f) row += "," + number_cell(factor[f][i]);
    design_csv += row + "\n";
    for (const auto& v : metric_values) row += "," + number_cell(v[i]);
    dem_csv += row + "\n";
  }

  std::error_code ec;
  const bool existed = fs::exists(o.out_dir, ec);
  fs::create_directories(o.out_dir, ec);
  if (ec) throw OutputError("output directory " + o.out_dir.string() + ": " + ec.message());
  const fs::path dem_file = o.out_dir / "dem_runs.csv", design_file = o.out_dir / "design.csv";
  DoeReport sweep;
  try {
    write_files_atomically(o.out_dir, {{"dem_runs.csv", dem_csv}, {"design.csv", design_csv}});
    DoeOptions d;
    d.design = design_file.string();
    d.base = o.base;
    d.out_dir = o.out_dir / "surrogate";
    d.jobs = o.jobs;
    d.progress = false;
    d.handle_signals = false;
    sweep = run_doe(d);
  } catch (...) {
    // nothing is left of a validation that could not run its surrogate side
    if (!existed) fs::remove_all(o.out_dir, ec);
    throw;
  }

  // The one comparison, DEM as the reference.
  const Table dem_runs = Table::read_csv(dem_file);
  const Table sur = Table::read_csv(sweep.results_csv);
  const TableComparison c = compare_tables(dem_runs, sur, ComparisonSides{"dem", "surrogate", 1});

  std::string txt = fmt::format("ntsu {} validate --against dem: the surrogate beside the DEM mode's runs of {}\n",
                                ntsu_version(), o.results.string());
  if (used.size() < dem.rows())
    txt += fmt::format("{} of {} DEM runs have status ok and are compared\n", used.size(), dem.rows());
  if (sweep.failed > 0) txt += fmt::format("{} surrogate runs failed (see {})\n", sweep.failed, sweep.results_csv.string());
  txt += c.text;
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "validate";
  j["against"] = "dem";
  j["dem_results"] = o.results.string();
  j["inputs"] = base.json;
  j["seed"] = base.settings.seed;
  for (const auto& [k, v] : c.json.items()) j[k] = v;

  // per run and metric: both values, their difference, the goal
  std::string long_csv = fmt::format("# ntsu {} validate --against dem; DEM table {}; surrogate {}; seed {}\n",
                                     ntsu_version(), o.results.string(), sweep.results_csv.string(),
                                     base.settings.seed);
  long_csv += "test,metric,dem,surrogate,difference,goal,within_goal\n";
  txt += "\ngoals (issue 11, per run: |surrogate - DEM| within the tolerance; every main effect's sign agrees):\n";
  for (const ResponseComparison& r : c.responses) {
    const auto g = std::find_if(std::begin(kGoals), std::end(kGoals), [&](const Goal& x) { return r.name == x.metric; });
    const bool has_goal = g != std::end(kGoals);
    std::size_t within = 0;
    for (std::size_t k = 0; k < r.n; ++k) {
      const double d = r.results[k] - r.reference[k];
      const bool in = has_goal && std::abs(d) <= g->tolerance;
      within += in ? 1 : 0;
      long_csv += fmt::format("{},{},{},{},{},{},{}\n", r.tests[k], r.name, r.reference[k], r.results[k], d,
                              has_goal ? fmt::format("{}", g->tolerance) : "",
                              has_goal ? (in ? "yes" : "no") : "");
    }
    if (!has_goal) continue;
    const std::size_t signs = static_cast<std::size_t>(
        std::count_if(r.main_effects.begin(), r.main_effects.end(), [](const EffectSign& e) { return e.sign_agrees; }));
    const bool met = within == r.n && signs == r.main_effects.size();
    txt += fmt::format("  {:<22} within {:g} {}: {} of {} runs (largest |difference| {:.4g}); main-effect signs agree: "
                       "{} of {}: {}\n",
                       r.name, g->tolerance, g->unit, within, r.n, r.max_abs_difference, signs, r.main_effects.size(),
                       met ? "met" : "MISSED");
    j["goals"][r.name] = {{"tolerance", g->tolerance},     {"runs", r.n},
                          {"within", within},              {"max_abs_difference", r.max_abs_difference},
                          {"main_effects", r.main_effects.size()}, {"signs_agree", signs},
                          {"met", met}};
  }

  write_files_atomically(o.out_dir, {{"validation_dem.txt", txt},
                                     {"validation_dem.json", j.dump(2) + "\n"},
                                     {"validation_dem.csv", long_csv}});
  txt += fmt::format("wrote {}: validation_dem.txt, .json, .csv, dem_runs.csv, design.csv, surrogate/\n",
                     o.out_dir.string());

  // the 1:1 and main-effect plots (ntsu plot's sweep plots, the DEM runs as the reference)
  PlotOptions p;
  p.dir = o.out_dir / "surrogate";
  p.out_dir = o.out_dir / "plots";
  p.reference = dem_file;
  try {
    const PlotReport pr = run_plot(p);
    txt += fmt::format("plots ({} files, surrogate as 'simulated', DEM as 'reference') in {}\n", pr.files.size(),
                       p.out_dir.string());
  } catch (const GnuplotNotFound& e) {
    txt += fmt::format("no plots: {}; draw them later with `ntsu plot {} --reference {}`\n", e.what(),
                       p.dir.string(), dem_file.string());
  }
  return txt;
}

}  // namespace ntsu::studies
