// ntsu validate --against dem: the surrogate against the full DEM mode, run for run.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <system_error>

#include "ntsu/doe/design.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/run/dem_run.hpp"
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

/// The DEM-mode options a user may give validate (--design runs the DEM mode with them).
const std::vector<std::string>& dem_side_option_names() {
  static const std::vector<std::string> names{"--bed", "--patch-length", "--patch-width", "--patch-depth",
                                              "--coupling-interval", "--dem-step", "--threads"};
  return names;
}

/// `given` without `names`.
std::vector<std::string> without(const std::vector<std::string>& given, const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const std::string& g : given)
    if (std::find(names.begin(), names.end(), g) == names.end()) out.push_back(g);
  return out;
}

/// One --bed: the bed file and the cone-index level it stands for.
struct LevelBed {
  double level_MPa = 0.0;
  fs::path file;
  std::string set, sha256;
};

constexpr const char* kStudySets[] = {"scaled_1", "calibrated", "scaled_2"};

/// The study's set whose bed stands for `level_MPa`, or "".
std::string set_of_level(double level_MPa) {
  for (const char* set : kStudySets)
    if (std::abs(field_data::set_bond_scale(set).target_MPa - level_MPa) <= 1e-9) return set;
  return {};
}

/// Each --bed [LEVEL=]FILE read (a missing, damaged or foreign file throws, naming it) with its level.
std::vector<LevelBed> resolve_beds(const std::vector<std::string>& specs) {
  std::vector<LevelBed> beds;
  std::vector<std::string> problems;
  for (const std::string& spec : specs) {
    std::optional<double> level;
    std::string file = spec;
    if (const auto eq = spec.find('='); eq != std::string::npos) {
      if (const auto v = field_data::parse_number(spec.substr(0, eq))) {
        level = *v;
        file = spec.substr(eq + 1);
      }
    }
    if (file.empty()) {
      problems.push_back(fmt::format("--bed {}: no bed file after the level", spec));
      continue;
    }
    if (level) {
      if (const std::string p = cone_index_problem(*level, "bed " + spec + ": level"); !p.empty()) {
        problems.push_back("--" + p);
        continue;
      }
    }
    const field_data::BedFile bed = field_data::read_bed_file(file);
    LevelBed b{0.0, file, bed.bed.set, bed.sha256};
    const bool study_set = std::find_if(std::begin(kStudySets), std::end(kStudySets),
                                        [&](const char* x) { return b.set == x; }) != std::end(kStudySets);
    if (study_set) {
      b.level_MPa = field_data::set_bond_scale(b.set).target_MPa;
      if (level && std::abs(*level - b.level_MPa) > 1e-9)
        problems.push_back(fmt::format("--bed {}: a bed of set {} stands for {} MPa, not {} MPa", spec, b.set,
                                       b.level_MPa, *level));
    } else if (level) {
      b.level_MPa = *level;
    } else {
      problems.push_back(fmt::format("--bed {}: a bed of {} stands for no level of the study's sets; give the "
                                     "cone index it stands for as --bed LEVEL={} (MPa)",
                                     spec, b.set, spec));
      continue;
    }
    for (const LevelBed& other : beds)
      if (std::abs(other.level_MPa - b.level_MPa) <= 1e-9)
        problems.push_back(fmt::format("--bed {}: {} already stands for {} MPa: one bed per level", spec,
                                       other.file.string(), b.level_MPa));
    beds.push_back(std::move(b));
  }
  if (!problems.empty()) throw InputError(fmt::format("{}", fmt::join(problems, "\n")));
  return beds;
}

/// The DEM side of validate --design, checked: each bed's share of the design (the runs at its
/// level, the cone index dropped: a bed is one soil) and the options of its DEM sweep.
struct DemSide {
  Design design;                         ///< the whole design (the surrogate side's runs)
  std::vector<LevelBed> beds;            ///< in the order of their first run in the design
  std::vector<DoeOptions> sweeps;        ///< one per bed
  std::size_t velocity = 0, ssc = 0, cone_index = 0;  ///< factor indices in design
};

DemSide prepare_dem_side(const DemValidationOptions& o) {
  DemSide side;
  const std::string& name = *o.design;
  const bool csv = name.size() > 4 && name.compare(name.size() - 4, 4, ".csv") == 0;
  if (name != "paper" && !csv)
    throw InputError(fmt::format("--design {}: validate --against dem runs paper or a CSV of runs (FILE.csv)", name));
  if (o.beds.empty())
    throw InputError("--bed: --design runs the DEM mode on each run's bed: give one --bed [LEVEL=]FILE per cone-index "
                     "level of the design (make them with `ntsu bed --set NAME --out FILE`)");
  DesignSpec spec;
  spec.design = name;
  side.design = make_design(spec, default_factors(), false);
  const Design& d = side.design;
  auto factor_index = [&](FactorTarget t) {
    for (std::size_t k = 0; k < d.factors.size(); ++k)
      if (d.factors[k].target == t) return k;
    throw InputError(fmt::format("--design {}: has no {} factor", name,
                                 t == FactorTarget::velocity ? "velocity" : t == FactorTarget::ssc ? "SSC" : "cone-index"));
  };
  side.velocity = factor_index(FactorTarget::velocity);
  side.ssc = factor_index(FactorTarget::ssc);
  side.cone_index = factor_index(FactorTarget::cone_index);
  for (const Factor& f : d.factors)
    if (f.target != FactorTarget::velocity && f.target != FactorTarget::ssc && f.target != FactorTarget::cone_index)
      throw InputError(fmt::format("--design {}: factor '{}': validate --against dem runs the study's three factors only",
                                   name, f.name));

  const std::vector<LevelBed> given = resolve_beds(o.beds);
  // each run on the bed of its level
  std::vector<std::string> problems;
  std::vector<std::vector<std::size_t>> runs_of(given.size());
  std::vector<std::size_t> order;  // beds by first use
  for (std::size_t r = 0; r < d.rows.size(); ++r) {
    const double ci = std::get<double>(d.rows[r].values[side.cone_index]);
    std::size_t b = 0;
    while (b < given.size() && std::abs(given[b].level_MPa - ci) > 1e-9) ++b;
    if (b == given.size()) {
      const std::string set = set_of_level(ci);
      problems.push_back(fmt::format("--design {}: test {}: no --bed stands for its cone index {} MPa{}", name,
                                     d.rows[r].test, ci,
                                     set.empty() ? std::string()
                                                 : fmt::format(" (make one with `ntsu bed --set {} --out FILE`)", set)));
      continue;
    }
    if (runs_of[b].empty()) order.push_back(b);
    runs_of[b].push_back(r);
  }
  for (std::size_t b = 0; b < given.size(); ++b)
    if (runs_of[b].empty())
      problems.push_back(fmt::format("--bed {}: no run of the design is at its level {} MPa", given[b].file.string(),
                                     given[b].level_MPa));
  if (!problems.empty()) throw InputError(fmt::format("{}", fmt::join(problems, "\n")));

  // the DEM side's base: the surrogate's settings in the DEM mode (its soil options are the surrogate's)
  SimulateOptions dem_base = o.base;
  dem_base.settings.soil_model = "dem";
  dem_base.dem_mode_allowed = true;
  dem_base.given = without(o.base.given, {"--soil", "--cone-index", "--roughness", "--heterogeneity", "--jobs", "--bed"});
  const RunBase base = resolve_run_base(dem_base);
  for (std::size_t b : order) {
    Design part;
    part.name = fmt::format("{} (its runs at {} MPa)", d.name, given[b].level_MPa);
    for (std::size_t k = 0; k < d.factors.size(); ++k)
      if (k != side.cone_index) part.factors.push_back(d.factors[k]);
    std::vector<RunBase> runs;
    for (std::size_t r : runs_of[b]) {
      DesignRow row = d.rows[r];
      row.values.erase(row.values.begin() + static_cast<std::ptrdiff_t>(side.cone_index));
      const RunInputs in = apply_factors(base, base.settings, part.factors, row.values);
      runs.push_back(RunBase{in.unit, std::nullopt, in.soil, in.settings, base.json});
      part.rows.push_back(std::move(row));
    }
    DoeOptions sweep;
    sweep.given_design = std::move(part);
    sweep.base = dem_base;
    sweep.base.dem.bed_file = given[b].file;
    sweep.base.dem.set.reset();
    sweep.jobs = 1;
    sweep.out_dir = o.out_dir / "dem" / fmt::format("ci_{}", given[b].level_MPa);
    sweep.progress = o.progress;
    sweep.handle_signals = o.handle_signals;
    check_dem_runs(runs, sweep.base.dem);  // every run's DEM inputs on its bed, before any runs
    side.beds.push_back(given[b]);
    side.sweeps.push_back(std::move(sweep));
  }
  return side;
}

/// Runs the DEM side's sweeps (resuming what an earlier command finished) and writes their table,
/// DIR/dem/dem_results.csv, in the layout --results reads. nullopt when interrupted.
std::optional<fs::path> run_dem_side(const DemValidationOptions& o, const DemSide& side, const RunBase& base,
                                     std::string& text) {
  const Design& d = side.design;
  std::map<int, std::pair<std::size_t, const DoeRow*>> by_test;  // bed, row
  std::vector<DoeReport> reports;
  reports.reserve(side.sweeps.size());
  std::size_t runs = 0, done = 0;
  for (std::size_t b = 0; b < side.sweeps.size(); ++b) {
    reports.push_back(run_doe(side.sweeps[b]));
    const DoeReport& r = reports.back();
    text += fmt::format("DEM mode, {} run(s) on {} ({} MPa): {} computed now, {} reused, {} failed{} ({})\n",
                        r.rows.size(), side.beds[b].file.string(), side.beds[b].level_MPa, r.computed, r.reused,
                        r.failed, r.interrupted ? fmt::format(", {} not run", r.not_run) : std::string(),
                        r.results_csv.string());
    runs += r.rows.size();
    done += r.rows.size() - r.not_run;
    if (r.interrupted) {
      text += fmt::format("interrupted: {} of {} DEM runs of the design are finished; the same command resumes "
                          "them (each run from its checkpoint)\n",
                          done, d.rows.size());
      return std::nullopt;
    }
    for (const DoeRow& row : r.rows) by_test[row.test] = {b, &row};
  }

  std::string csv = fmt::format("# ntsu {} validate --against dem: the DEM mode's runs of design {}\n", ntsu_version(),
                                d.name);
  for (std::size_t b = 0; b < side.beds.size(); ++b)
    csv += fmt::format("# {} MPa: bed {} (set {}, SHA-256 {}); runs, errors and provenance in {}\n",
                       side.beds[b].level_MPa, side.beds[b].file.string(), side.beds[b].set, side.beds[b].sha256,
                       reports[b].results_csv.string());
  csv += "test";
  for (const char* c : kFactorColumns) csv += std::string(",") + c;
  csv += ",duration_s,settle_s";
  for (const std::string& m : metric_names()) csv += "," + m;
  csv += ",bed_set,bed_sha256,status\n";
  for (const DesignRow& dr : d.rows) {
    const auto& [b, row] = by_test.at(dr.test);
    csv += fmt::format("{},{},{},{},{},{}", dr.test, number_cell(std::get<double>(dr.values[side.velocity])),
                       number_cell(std::get<double>(dr.values[side.ssc])),
                       number_cell(std::get<double>(dr.values[side.cone_index])), number_cell(base.settings.duration_s),
                       number_cell(base.settings.settle_s));
    for (const std::string& m : metric_names()) {
      csv += ",";
      if (row->metrics.is_object() && row->metrics.contains(m) && row->metrics[m].is_number())
        csv += number_cell(row->metrics[m].get<double>());
    }
    csv += fmt::format(",{},{},{}\n", field_data::csv_cell(side.beds[b].set), side.beds[b].sha256,
                       field_data::csv_cell(row->status));
  }
  write_files_atomically(o.out_dir / "dem", {{"dem_results.csv", csv}});
  return o.out_dir / "dem" / "dem_results.csv";
}

}  // namespace

DemValidationReport run_validate_against_dem(const DemValidationOptions& o) {
  // Every input checked before anything is written.
  const std::string from_table = "validate --against dem takes each run's {} from the DEM table (--results) or the design (--design)";
  refuse_options(o.base, {{"--velocity", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--velocity-kmh", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--ssc", fmt::format(fmt::runtime(from_table), "SSC")},
                          {"--cone-index", fmt::format(fmt::runtime(from_table), "cone index") +
                                               " (--soil chooses the card it scales)"}});
  if (o.base.settings.soil_model != "surrogate")
    throw InputError("--soil-model: validate --against dem runs the surrogate beside the DEM table's runs; "
                     "the DEM side is --results (allowed: surrogate)");
  if (o.jobs < 0 || o.jobs > 4096) throw InputError(fmt::format("--jobs: must be in [0, 4096], 0 = all cores (got {})", o.jobs));
  if (auto p = replicates_problem(o.replicates, o.base.settings, "--replicates"); !p.empty()) throw InputError(p);
  if (o.design && !o.results.empty())
    throw InputError("--design: give either --results (a table of DEM-mode runs) or --design (runs of the DEM mode), "
                     "not both");
  if (!o.design && o.results.empty())
    throw InputError("--results: required with --against dem: a table of DEM-mode runs (or --design to run them)");
  if (!o.design) {
    std::vector<std::pair<std::string, std::string>> dem_only;
    for (const std::string& n : dem_side_option_names())
      dem_only.emplace_back(n, "it sets up DEM-mode runs: --results holds runs already made (--design runs them)");
    refuse_options(o.base, dem_only);
  }
  SimulateOptions surrogate = o.base;  // the surrogate side: the DEM side's options are not its own
  surrogate.given = without(without(o.base.given, dem_side_option_names()), {"--no-progress"});
  const RunBase base = resolve_run_base(surrogate);
  DemValidationReport report;
  std::optional<DemSide> side;
  if (o.design) side = prepare_dem_side(o);  // every DEM run checked on its bed before any runs
  fs::path results = o.results;
  if (side) {
    check_output_directory(o.out_dir);
    const std::optional<fs::path> table = run_dem_side(o, *side, base, report.text);
    if (!table) {
      report.interrupted = true;
      return report;
    }
    results = *table;
  }
  const Table dem = Table::read_csv(results);
  for (const char* c : {"test", kFactorColumns[0], kFactorColumns[1], kFactorColumns[2]}) {
    if (!dem.has_column(c))
      throw InputError(fmt::format("{}: no column '{}' (a DEM table needs test, {}, {}, {} and metric columns; "
                                   "columns: {})",
                                   results.string(), c, kFactorColumns[0], kFactorColumns[1], kFactorColumns[2],
                                   dem.column_list()));
  }
  std::vector<std::string> metrics;
  for (const std::string& m : metric_names())
    if (dem.has_column(m)) metrics.push_back(m);
  if (metrics.empty())
    throw InputError(fmt::format("{}: no metric column (such as seeding_intensity_mm); columns: {}", results.string(),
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
    const std::string at = fmt::format("{}:{}", results.string(), dem.line_of(i));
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
  if (used.empty()) throw InputError(results.string() + ": no run with status ok");
  check_output_directory(o.out_dir);

  // The DEM runs used (ok rows; test, factors, metrics) and the surrogate's design of the same runs.
  std::string dem_csv = fmt::format("# ntsu {} validate --against dem: the ok runs of {}\ntest", ntsu_version(),
                                    results.string());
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
    d.base = surrogate;
    d.out_dir = o.out_dir / "surrogate";
    d.jobs = o.jobs;
    d.replicates = o.replicates;
    d.progress = false;
    d.handle_signals = false;
    sweep = run_doe(d);
  } catch (...) {
    // nothing is left of a validation that could not run its surrogate side
    if (!existed && !side) fs::remove_all(o.out_dir, ec);  // (the DEM runs are kept)
    throw;
  }

  // The one comparison, DEM as the reference.
  const Table dem_runs = Table::read_csv(dem_file);
  const Table sur = Table::read_csv(sweep.results_csv);
  const TableComparison c = compare_tables(dem_runs, sur, ComparisonSides{"dem", "surrogate", 1});

  std::string txt = fmt::format("ntsu {} validate --against dem: the surrogate beside the DEM mode's runs of {}\n",
                                ntsu_version(), results.string());
  if (used.size() < dem.rows())
    txt += fmt::format("{} of {} DEM runs have status ok and are compared\n", used.size(), dem.rows());
  if (sweep.failed > 0) txt += fmt::format("{} surrogate runs failed (see {})\n", sweep.failed, sweep.results_csv.string());
  if (sweep.partial > 0)
    txt += fmt::format("{} surrogate runs lost some replicates (see {}): their means are over the others\n",
                       sweep.partial, sweep.results_csv.string());
  if (o.replicates > 1)
    txt += fmt::format("the surrogate's metrics are each run's means over seeds {}-{} (--replicates {})\n",
                       base.settings.seed, base.settings.seed + static_cast<std::uint64_t>(o.replicates) - 1,
                       o.replicates);
  txt += c.text;
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "validate";
  j["against"] = "dem";
  j["dem_results"] = results.string();
  j["inputs"] = base.json;
  j["seed"] = base.settings.seed;
  j["replicates"] = o.replicates;
  j["seeds"] = {base.settings.seed, base.settings.seed + static_cast<std::uint64_t>(o.replicates) - 1};
  for (const auto& [k, v] : c.json.items()) j[k] = v;

  // per run and metric: both values, their difference, the goal
  const std::string seeds =
      o.replicates > 1 ? fmt::format("surrogate metrics the means over seeds {}-{}", base.settings.seed,
                                     base.settings.seed + static_cast<std::uint64_t>(o.replicates) - 1)
                       : fmt::format("seed {}", base.settings.seed);
  std::string long_csv = fmt::format("# ntsu {} validate --against dem; DEM table {}; surrogate {}; {}\n",
                                     ntsu_version(), results.string(), sweep.results_csv.string(), seeds);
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
  report.text += txt;
  return report;
}

}  // namespace ntsu::studies
