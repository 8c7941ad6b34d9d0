#include "ntsu/support/mpi.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/support/interrupt.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/progress.hpp"
#include "ntsu/field_data/bed_file.hpp"
#include "ntsu/run/dem_run.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <functional>
#include <chrono>
#include <cmath>
#include <functional>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/field_data/table.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;

RunInputs apply_factors(const RunBase& b, const RunSettings& settings, const std::vector<Factor>& factors,
                        const std::vector<Level>& values) {
  RunInputs in{b.unit, b.soil, settings};
  std::optional<double> ci;
  auto number = [&](std::size_t j) { return std::get<double>(values[j]); };
  for (std::size_t j = 0; j < factors.size(); ++j) {
    const Factor& f = factors[j];
    switch (f.target) {
      case FactorTarget::velocity: in.settings.velocity_m_per_s = number(j); break;
      case FactorTarget::ssc: in.settings.ssc_N_per_mm = number(j); break;
      case FactorTarget::cone_index: ci = number(j); break;
      case FactorTarget::seed: in.settings.seed = static_cast<std::uint64_t>(number(j)); break;
      case FactorTarget::roughness_class: in.settings.roughness = std::get<std::string>(values[j]); break;
      case FactorTarget::contact_law: in.settings.contact_law = std::get<std::string>(values[j]); break;
      case FactorTarget::unit_parameter: field_data::set_unit_parameter(in.unit, f.parameter_key, number(j)); break;
      case FactorTarget::soil_parameter: break;  // after the soil is chosen
    }
  }
  if (ci) {
    check_cone_index(*ci, "cone_index_MPa");
    in.soil = b.soil_for(*ci);
  }
  for (std::size_t j = 0; j < factors.size(); ++j) {
    const Factor& f = factors[j];
    if (f.target == FactorTarget::soil_parameter) field_data::set_soil_parameter(in.soil, f.parameter_key, number(j));
  }
  return in;
}

namespace {

using Clock = std::chrono::steady_clock;

/// What every run starts from (read-only while the sweep runs): the resolved base runs.
struct Base : RunBase {
  bool seed_per_run = false;
  std::uint64_t replicates = 1;        ///< seeds per design row
  DemModeOptions dem;                  ///< the DEM mode's options (soil_model "dem")
  Json dem_json;                       ///< what of them decides a run's result
  std::function<bool()> stop_requested;  ///< the sweep's stop, for a DEM run in progress
  std::function<void(const RunSettings&)> before_run;  ///< DoeOptions::before_run
};


Json unit_json(const model::UnitParams& u) {
  Json j;
  j["name"] = u.name;
  j["handle.contact_law"] = std::string(model::contact_law_name(u.handle.contact.law));
  j["gauge_wheel.lump_spin_inertia"] = u.gauge_wheel.lump_spin_inertia;
  j["press_wheel.enabled"] = u.press_wheel.enabled;
  for (const auto& k : field_data::unit_parameter_keys()) j[k] = field_data::get_unit_parameter(u, k);
  return j;
}

Json soil_json(const soil_surrogate::SoilCard& c) {
  Json j;
  j["name"] = c.name;
  j["status"] = c.status;
  Json depth = Json::array(), ci = Json::array();
  for (double d : c.cone_index.depths_m()) depth.push_back(1e3 * d);
  for (double v : c.cone_index.values_Pa()) ci.push_back(v / 1e6);
  j["cone_index.depth_mm"] = depth;
  j["cone_index.ci_MPa"] = ci;
  for (const auto& k : field_data::soil_parameter_keys()) j[k] = field_data::get_soil_parameter(c, k);
  return j;
}

Json level_json(const Level& l) {
  if (const auto* s = std::get_if<std::string>(&l)) return Json(*s);
  return Json(std::get<double>(l));
}

Json factors_json(const Design& d) {
  Json a = Json::array();
  for (const Factor& f : d.factors) {
    Json j;
    j["name"] = f.name;
    j["key"] = f.key;
    Json levels = Json::array();
    for (const Level& l : f.levels) levels.push_back(level_json(l));
    j["levels"] = levels;
    if (f.low) j["low"] = *f.low;
    if (f.high) j["high"] = *f.high;
    a.push_back(j);
  }
  return a;
}

Json row_factors_json(const Design& d, const std::vector<Level>& values) {
  Json j = Json::object();
  for (std::size_t k = 0; k < d.factors.size(); ++k) j[d.factors[k].name] = level_json(values[k]);
  return j;
}

/// Replicate k (0-based) of a row: the row's seed + k (sweep.hpp gives the rule).
RunInputs resolve_run(const Base& b, const Design& d, const DesignRow& row, std::uint64_t k) {
  RunSettings settings = b.settings;
  if (b.seed_per_run) settings.seed = b.settings.seed + static_cast<std::uint64_t>(row.test - 1) * b.replicates;
  RunInputs in = apply_factors(b, settings, d.factors, row.values);
  in.settings.seed += k;
  return in;
}

/// The record of replicate k (0-based) of a test: replicate 1 keeps the name of an unreplicated run.
std::string record_name(int test, std::uint64_t k) {
  return k == 0 ? fmt::format("run_{}.json", test) : fmt::format("run_{}_rep{}.json", test, k + 1);
}

/// The complete inputs of a run: what decides its result (compared when resuming).
Json run_inputs_json(const Design& d, const DesignRow& row, const RunInputs* in) {
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["test"] = row.test;
  j["factors"] = row_factors_json(d, row.values);
  if (in) {
    j["seed"] = in->settings.seed;
    j["settings"] = settings_json(in->settings);
    j["unit"] = unit_json(apply_overrides(in->unit, in->settings));
    j["soil"] = soil_json(in->soil);
  }
  return j;
}

/// The text of a run record; nullopt when there is none or it cannot be read (it is rerun).
std::optional<std::string> read_record(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  try {
    return field_data::read_text_file(file, "run record");
  } catch (const std::exception&) {
    return std::nullopt;  // an unreadable file is rerun and replaced
  }
}

/// A table cell: shortest round-trip numbers ("6", "0.12", "1e-05"), quoted text where needed.
std::string json_cell(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return field_data::csv_cell(v.get<std::string>());
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  return v.dump();
}


std::string seeding_text(const Design& d, const Base& b) {
  for (const Factor& f : d.factors) {
    if (f.target == FactorTarget::seed) {
      if (b.replicates > 1)
        return fmt::format("seed is a factor (column '{}'): replicate k = 1..{} of a row uses its row's seed + k - 1",
                           f.name, b.replicates);
      return fmt::format("seed is a factor (column '{}'): each run uses its row's seed", f.name);
    }
  }
  if (b.replicates > 1) {
    if (b.seed_per_run) {
      return fmt::format("replicate k = 1..{0} of a test uses seed {1} + (test - 1) * {0} + k - 1 (seed per run): no two "
                         "runs share a field",
                         b.replicates, b.settings.seed);
    }
    return fmt::format("replicate k = 1..{} of every test uses seed {} + k - 1 (common random numbers): every "
                       "test crosses the same {} roughness and heterogeneity fields",
                       b.replicates, b.settings.seed, b.replicates);
  }
  if (b.seed_per_run) {
    return fmt::format("run seed = {} + test - 1 (seed per run): replicated points differ by their fields",
                       b.settings.seed);
  }
  return fmt::format("every run uses seed {} (common random numbers): all runs cross the same roughness and "
                     "heterogeneity field, so replicated points give identical results",
                     b.settings.seed);
}

std::string results_csv_text(const Design& d, const Base& b, const std::vector<DoeRow>& rows,
                             const Json& summary) {
  std::string out = fmt::format("# ntsu {} doe; design {}; {} runs; {}\n", ntsu_version(), d.name, rows.size(),
                                summary.dump());
  out += "# seeding: " + seeding_text(d, b) + "\n";
  out += "# inputs: " + b.json.dump() + "\n";
  out += "# factors: " + factors_json(d).dump() + "\n";
  for (const auto& n : d.notes) out += "# note: " + n + "\n";
  const auto cols = results_columns(d, static_cast<int>(b.replicates));
  for (std::size_t i = 0; i < cols.size(); ++i) out += (i ? "," : "") + cols[i];
  out += '\n';
  for (const DoeRow& r : rows) {
    out += std::to_string(r.test);
    for (const Level& v : r.values) out += "," + json_cell(level_json(v));
    for (const auto& m : metric_names()) {
      out += ",";
      if (r.metrics.is_object() && r.metrics.contains(m)) out += json_cell(r.metrics[m]);
    }
    out += fmt::format(",{},{},{},{}", r.seed, r.status, field_data::csv_cell(r.error), field_data::csv_cell(r.source));
    if (b.replicates > 1) {
      out += fmt::format(",{}", r.replicates_ok);
      for (const auto& m : metric_names()) {
        const bool known = r.statistics.is_object() && !r.statistics[m]["ci95"].is_null();
        if (known) {
          out += "," + json_cell(r.statistics[m]["std"]) + "," + json_cell(r.statistics[m]["ci95"][0]) + "," +
                 json_cell(r.statistics[m]["ci95"][1]);
        } else {
          out += ",,,";
        }
      }
    }
    out += '\n';
  }
  return out;
}

std::string results_json_text(const Design& d, const Base& b, const std::vector<DoeRow>& rows,
                              const Json& summary, int ranks) {
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "doe";
  Json design;
  design["name"] = d.name;
  design["runs"] = d.rows.size();
  if (d.name == "box-behnken") design["centre_points"] = d.centre_points;
  if (d.name == "lhs") {
    design["samples"] = d.samples;
    design["seed"] = d.seed.value_or(0);
  }
  j["design"] = design;
  j["inputs"] = b.json;
  j["seeding"] = seeding_text(d, b);
  j["factors"] = factors_json(d);
  j["notes"] = d.notes;
  j["summary"] = summary;
  j["ranks"] = ranks;  // the rank count of the job (1 without mpirun); with "rank", what mpirun changes
  Json a = Json::array();
  for (const DoeRow& r : rows) {
    Json row;
    row["test"] = r.test;
    row["factors"] = row_factors_json(d, r.values);
    row["source"] = r.source;
    if (!r.note.empty()) row["note"] = r.note;
    row["seed"] = r.seed;
    row["status"] = r.status;
    row["error"] = r.error;
    row["metrics"] = r.metrics;
    row["rank"] = r.rank ? Json(*r.rank) : Json();  // from its record; null: not run (or a record without it)
    if (b.replicates > 1) {
      row["replicates"] = r.replicates_ok;
      row["seeds"] = r.seeds;
      row["statistics"] = r.statistics;
      row["replicate_runs"] = r.replicate_runs;
    }
    a.push_back(row);
  }
  j["rows"] = a;
  return j.dump(2) + "\n";
}

/// Cards and settings of the base run, resolved and checked; throws for bad input.
Base load_base(const DoeOptions& o) {
  if (o.jobs < 0 || o.jobs > 4096) throw InputError(fmt::format("jobs: must be in [0, 4096], 0 = all cores (got {})", o.jobs));
  Base b;
  static_cast<RunBase&>(b) = resolve_run_base(o.base);
  b.seed_per_run = o.seed_per_run;
  if (o.replicates < 1 || o.replicates > 100000)
    throw InputError(fmt::format("--replicates: must be in [1, 100000] (got {})", o.replicates));
  if (b.settings.soil_model == "dem" && o.replicates > 1)
    throw InputError("--replicates: the DEM mode's soil is its bed, one realization; replicates are the surrogate's "
                     "random fields on other seeds");
  b.replicates = static_cast<std::uint64_t>(o.replicates);
  const SimulateOptions& s = o.base;
  if (b.settings.soil_model == "dem") {
    b.dem = s.dem;
    if (std::find(s.given.begin(), s.given.end(), "--jobs") != s.given.end() && o.jobs != 1)
      throw InputError("--jobs: the DEM mode runs one run at a time, each on every DEM thread (use --threads)");
    if (!s.dem.bed_file)
      throw InputError("--bed: the DEM mode needs a prepared bed; make one with `ntsu bed --out FILE` and pass --bed FILE");
    const field_data::BedFile bed = field_data::read_bed_file(*s.dem.bed_file);
    b.dem_json = {{"bed_file", s.dem.bed_file->string()}, {"bed_sha256", bed.sha256},
                  {"coupling_interval_s", s.dem.coupling_interval_s}, {"dem_step_s", s.dem.dem_step_s},
                  {"patch_length_m", s.dem.patch_length_m ? Json(*s.dem.patch_length_m) : Json("default")},
                  {"patch_width_m", s.dem.patch_width_m ? Json(*s.dem.patch_width_m) : Json("default")},
                  {"patch_depth_m", s.dem.patch_depth_m ? Json(*s.dem.patch_depth_m) : Json("default")},
                  {"threads", resolve_jobs(s.dem.threads)}};
  }
  Json j;
  j["unit_card"] = s.unit_card ? s.unit_card->string()
                               : "built-in " + std::string(field_data::builtin_unit_card_file(s.cards));
  j["soil_card"] = s.soil_card ? s.soil_card->string()
                               : "built-in loam card of the nearest level, scaled to each run's cone index";
  j["cone_index_MPa"] = b.soil.cone_index.mean_0_100mm() / 1e6;
  j["seed"] = b.settings.seed;
  j["seed_per_run"] = b.seed_per_run;
  if (b.replicates > 1) j["replicates"] = b.replicates;
  j["settings"] = settings_json(b.settings);
  j["unit"] = unit_json(apply_overrides(b.unit, b.settings));
  j["soil"] = soil_json(b.soil);
  b.json = j;
  return b;
}

/// The base options that the design's factors set for every run: given anyway, they are refused.
void refuse_factor_options(const DoeOptions& o, const Design& d) {
  std::vector<std::pair<std::string, std::string>> cannot;
  for (const Factor& f : d.factors) {
    const std::string why = "the design's factor '" + f.name + "' sets it for every run";
    switch (f.target) {
      case FactorTarget::velocity:
        cannot.emplace_back("--velocity", why);
        cannot.emplace_back("--velocity-kmh", why);
        break;
      case FactorTarget::ssc: cannot.emplace_back("--ssc", why); break;
      case FactorTarget::cone_index: cannot.emplace_back("--cone-index", why + " (--soil chooses the card it scales)"); break;
      case FactorTarget::seed: cannot.emplace_back("--seed", why); break;
      case FactorTarget::roughness_class: cannot.emplace_back("--roughness", why); break;
      case FactorTarget::contact_law: cannot.emplace_back("--contact-law", why); break;
      default: break;
    }
  }
  refuse_options(o.base, cannot);
}

/// A record's metrics are trusted only when every metric is there as a number (a torn or edited
/// file is rerun and replaced).
bool complete_metrics(const Json& rec) {
  if (!rec.contains("metrics") || !rec["metrics"].is_object()) return false;
  const Json& m = rec["metrics"];
  for (const auto& name : metric_names()) {
    if (!m.contains(name) || !m[name].is_number()) return false;
  }
  return true;
}

struct Outcome {
  std::string status = "not run";
  std::string error;
  Json metrics;  // null unless ok
  std::uint64_t seed = 0;
  bool reused = false;
  bool computed = false;
  std::optional<int> rank;  ///< the rank that computed it now (results.json)
  // a row's replicates combined (combine_replicates)
  std::size_t replicates_ok = 0;
  std::vector<std::uint64_t> seeds;
  Json statistics;
  Json replicate_runs = Json::array();
};
/// The runs of each row's replicates (runs[row * reps + k]) as one outcome per row: status ok
/// (all ok), partial (some failed), failed (none ok) or not run (any not run: no statistics); the
/// metrics are the means of the ok ones, statistics their replicate_statistics. `seed_of(t)` gives
/// the seed of a run that was not run (row_seed: it does not throw).
std::vector<Outcome> combine_replicates(const std::vector<Outcome>& runs, std::size_t reps,
                                        const std::function<std::uint64_t(std::size_t)>& seed_of) {
  std::vector<Outcome> rows(runs.size() / reps);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    Outcome& row = rows[i];
    std::vector<Json> ok;
    std::size_t not_run = 0, reused = 0;
    for (std::size_t k = 0; k < reps; ++k) {
      const std::size_t t = i * reps + k;
      const Outcome& r = runs[t];
      std::uint64_t seed = r.seed;
      if (r.status == "not run") {
        ++not_run;
        seed = seed_of(t);
      }
      row.seeds.push_back(seed);
      row.replicate_runs.push_back({{"replicate", k + 1}, {"seed", seed}, {"status", r.status}, {"error", r.error},
                                    {"rank", r.rank ? Json(*r.rank) : Json()}});
      if (r.status == "ok") ok.push_back(r.metrics);
      if (r.status == "failed") {
        row.error += fmt::format("{}replicate {} (seed {}): {}", row.error.empty() ? "" : "; ", k + 1, seed, r.error);
      }
      reused += r.reused ? 1 : 0;
    }
    row.seed = row.seeds.front();
    row.rank = runs[i * reps].rank;  // replicate 1's, as its seed; each replicate's is in replicate_runs
    row.replicates_ok = ok.size();
    row.reused = reused == reps;
    if (not_run > 0) {
      row.status = "not run";
      continue;
    }
    row.status = ok.size() == reps ? "ok" : ok.empty() ? "failed" : "partial";
    if (ok.empty()) continue;
    Json stats = replicate_statistics(ok);
    row.statistics = stats["metrics"];
    row.metrics = Json::object();
    for (const auto& m : metric_names()) row.metrics[m] = row.statistics[m]["mean"];
  }
  return rows;
}


/// A row's resolved inputs: the complete inputs of its record, or the error resolving them.
struct Resolved {
  std::optional<RunInputs> in;
  Json inputs;
  std::string error;
};

Resolved resolve_row(const Base& b, const Design& d, const DesignRow& row, std::uint64_t replicate) {
  Resolved r;
  try {
    r.in = resolve_run(b, d, row, replicate);
    r.inputs = run_inputs_json(d, row, &*r.in);
    if (!b.dem_json.is_null()) r.inputs["dem"] = b.dem_json;
  } catch (const std::exception& e) {
    r.error = e.what();
    r.inputs = run_inputs_json(d, row, nullptr);
  }
  return r;
}

/// The seed of a row, known without running it (the base seed when its inputs do not resolve).
std::uint64_t row_seed(const Base& b, const Design& d, const DesignRow& row, std::uint64_t replicate) {
  try {
    return resolve_run(b, d, row, replicate).settings.seed;
  } catch (const std::exception&) {
    return b.settings.seed;
  }
}

/// Rank 0, before any run is handed out: a row whose record holds these inputs and status ok is
/// reused; any other stays "not run" until it is computed.
Outcome reuse_check(const Base& b, const Design& d, const DesignRow& row, std::uint64_t replicate,
                    const fs::path& record_file) {
  Outcome out;
  const Resolved r = resolve_row(b, d, row, replicate);
  out.seed = r.in ? r.in->settings.seed : b.settings.seed;
  if (!r.in) return out;
  if (const auto text = read_record(record_file)) {
    if (auto metrics = reusable_run_metrics(*text, r.inputs)) {
      out.status = "ok";
      out.metrics = std::move(*metrics);
      out.reused = true;
      const Json rec = Json::parse(*text);  // valid: reusable_run_metrics parsed it
      if (rec.contains("rank") && rec["rank"].is_number_integer()) out.rank = rec["rank"].get<int>();
    }
  }
  return out;
}

/// Computes one row on any rank: the text of its record (status ok or failed, its complete
/// inputs, metrics and solver counts); nullopt when a DEM run was interrupted (it stays "not run").
/// A DEM run on rank 0 keeps its checkpoint and outputs in runs/run_<test>/ (write_dem_files);
/// on the other ranks it writes nothing. Throws OutputError when the DEM run's files cannot be
/// written.
std::optional<std::string> compute_record(const Base& b, const Design& d, const DesignRow& row,
                                          std::uint64_t replicate, const fs::path& record_file, int rank) {
  const bool write_dem_files = rank == 0;
  const Resolved rs = resolve_row(b, d, row, replicate);
  std::string status = "failed", error = rs.error;
  Json metrics, solver;
  if (rs.in) {
    const RunInputs& in = *rs.in;
    try {
      RunResult r;
      if (b.before_run) b.before_run(in.settings);
      if (in.settings.soil_model == "dem") {
        // the full DEM mode: one run at a time on every DEM thread, resumable inside the run
        // (its checkpoint in runs/run_<test>/, continued by the next doe over the same DIR)
        RunBase rb;
        rb.unit = in.unit;
        rb.soil = in.soil;
        rb.settings = in.settings;
        rb.json = rs.inputs;
        DemModeOptions dm = b.dem;
        const fs::path dir = record_file.parent_path() / record_file.stem();
        std::error_code ec;
        dm.resume = write_dem_files && fs::exists(dir / "checkpoint.bin", ec);
        dm.progress = false;
        dm.handle_signals = false;
        dm.stop_requested = b.stop_requested;
        DemRunReport rep = run_dem(rb, dm, dir, write_dem_files);
        if (rep.interrupted) return std::nullopt;
        r = std::move(rep.result);
      } else {
        r = simulate(in.unit, in.soil, in.settings, Keep::metrics);
      }
      status = "ok";
      metrics = metrics_json(r.metrics);
      solver = {{"steps", r.solver.steps},
                {"rhs_evaluations", r.solver.rhs_evaluations},
                {"root_evaluations", r.solver.root_evaluations},
                {"events", r.events.size()}};
    } catch (const OutputError&) {
      throw;  // the run's own files (DEM mode) cannot be written: the sweep cannot record results
    } catch (const std::exception& e) {
      error = e.what();
    } catch (...) {
      error = "unknown error";
    }
  }
  Json rec;
  rec["ntsu_version"] = ntsu_version();
  rec["command"] = "doe";
  rec["test"] = row.test;
  rec["status"] = status;
  rec["error"] = error;
  rec["seed"] = rs.in ? rs.in->settings.seed : b.settings.seed;
  rec["inputs"] = rs.inputs;
  rec["metrics"] = metrics;
  rec["solver"] = solver;
  if (b.replicates > 1) rec["replicate"] = replicate + 1;
  rec["rank"] = rank;  // the MPI rank that computed it (0 without mpirun)
  return rec.dump(2) + "\n";
}

/// Rank 0: the outcome of a computed row, read from its record text (whichever rank computed it,
/// so the tables are the same for any rank count).
Outcome outcome_of(const std::string& record_text) {
  const Json rec = Json::parse(record_text);
  Outcome out;
  out.status = rec.at("status").get<std::string>();
  out.error = rec.at("error").get<std::string>();
  out.seed = rec.at("seed").get<std::uint64_t>();
  out.metrics = rec.at("metrics");
  out.computed = true;
  out.rank = rec.at("rank").get<int>();
  return out;
}

/// What the ranks of an mpirun job must agree on (the start handshake): everything that decides
/// the runs and the tables.
std::string handshake_text(const DoeOptions& o, const Base& b, const Design& d) {
  Json j;
  j["inputs"] = b.json;
  j["dem"] = b.dem_json;
  j["design"] = {{"name", d.name}, {"samples", d.samples}, {"centre_points", d.centre_points},
                 {"seed", d.seed ? Json(*d.seed) : Json()}};
  j["factors"] = factors_json(d);
  Json rows = Json::array();
  for (const DesignRow& r : d.rows) rows.push_back({r.test, row_factors_json(d, r.values), r.source});
  j["rows"] = rows;
  j["seed_per_run"] = o.seed_per_run;
  j["replicates"] = b.replicates;
  return j.dump();
}

}  // namespace

std::optional<Json> reusable_run_metrics(std::string_view record_text, const Json& inputs) {
  Json rec;
  try {
    rec = Json::parse(record_text);
  } catch (const std::exception&) {
    return std::nullopt;  // a damaged file is rerun and replaced
  }
  // value("status", ...) would throw for a record that is not an object or whose status is not text
  if (rec.is_object() && rec.contains("status") && rec["status"] == "ok" && rec.contains("inputs") &&
      complete_metrics(rec) && rec["inputs"].dump() == inputs.dump()) {
    return rec["metrics"];
  }
  return std::nullopt;
}

std::vector<std::string> results_columns(const Design& d, int replicates) {
  std::vector<std::string> c{"test"};
  for (const Factor& f : d.factors) c.push_back(f.name);
  for (const auto& m : metric_names()) c.push_back(m);
  for (const char* s : {"seed", "status", "error", "source"}) c.emplace_back(s);
  if (replicates > 1) {
    c.emplace_back("replicates");
    for (const auto& m : metric_names()) {
      for (const char* s : {"_sd", "_ci95_low", "_ci95_high"}) c.push_back(m + s);
    }
  }
  return c;
}

DoeReport run_doe(const DoeOptions& o) {
  const mpi::World world = mpi::world();  // under mpirun, MPI's start-up (not the sweep's time)
  const auto t0 = Clock::now();
  // Validate everything before anything is written. Under mpirun every rank validates its own
  // inputs and the handshake compares them (and the ntsu versions) before any rank goes on.
  Base base;
  DoeReport rep;
  std::exception_ptr invalid;
  std::string agreed;
  try {
    base = load_base(o);
    if (o.given_design) {
      rep.design = *o.given_design;
    } else {
      const bool factors_given = o.factors_file.has_value();
      const std::vector<Factor> factors = factors_given ? load_factors(*o.factors_file) : default_factors();
      DesignSpec spec;
      spec.design = o.design;
      spec.samples = o.samples;
      spec.centre_points = o.centre_points;
      spec.seed = o.design_seed.value_or(base.settings.seed);
      rep.design = make_design(spec, factors, factors_given);
    }
    refuse_factor_options(o, rep.design);
    if (base.settings.soil_model == "dem") {
      for (const Factor& f : rep.design.factors)
        if (f.target == FactorTarget::cone_index || f.target == FactorTarget::soil_parameter ||
            f.target == FactorTarget::roughness_class)
          throw InputError("factor '" + f.name + "': the DEM mode's soil is its bed (--bed), which a design factor "
                           "cannot change; give a factors file (--factors) without soil factors");
    }
    if (world.rank == 0) check_output_directory(o.out_dir);  // only rank 0 writes
    agreed = handshake_text(o, base, rep.design);
  } catch (...) {
    invalid = std::current_exception();
  }
  mpi::handshake(agreed, invalid);
  const Design& d = rep.design;

  const fs::path runs_dir = o.out_dir / "runs";
  if (world.rank == 0) {
    std::error_code ec;
    fs::create_directories(runs_dir, ec);
    if (ec) throw OutputError("output directory " + runs_dir.string() + ": " + ec.message());
  }

  const std::size_t n = d.rows.size();
  // The runs: design rows x replicates, task t = replicate t % R of row t / R.
  const std::size_t reps = base.replicates;
  const std::size_t tasks = n * reps;
  rep.replicates = static_cast<int>(reps);
  const std::size_t jobs = base.settings.soil_model == "dem"
                               ? 1
                               : std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(resolve_jobs(o.jobs)), tasks));
  rep.jobs = static_cast<int>(jobs);
  rep.rank = world.rank;
  rep.ranks = world.size;

  // The sweep: rank 0 finds the runs already done (their records), then hands out the others one
  // at a time to the ranks' job pools (one rank: its job pool). Each computed run comes back as
  // the text of its record, which rank 0 writes and reads its outcome from; base and design are
  // read-only. A run's failure stays in its row; an output error stops the sweep.
  SignalGuard signals(o.handle_signals);
  std::vector<Outcome> outcomes(tasks);
  std::atomic<std::size_t> done{0}, computing{0};
  std::atomic<bool> hook_stop{false}, any_rank_stopped{false};
  auto own_stop = [&] { return hook_stop.load() || signals.triggered() || (o.stop && o.stop->load()); };
  auto stopping = [&] { return own_stop() || any_rank_stopped.load(); };
  auto may_compute = [&]() -> bool {
    if (stopping()) return false;
    if (o.stop_after_runs && computing.fetch_add(1) >= *o.stop_after_runs) {
      hook_stop.store(true);
      return false;
    }
    return true;
  };
  base.stop_requested = stopping;
  base.before_run = o.before_run;
  auto row_of = [&](std::size_t t) -> const DesignRow& { return d.rows[t / reps]; };
  auto record_file = [&](std::size_t t) { return runs_dir / record_name(row_of(t).test, t % reps); };
  std::vector<std::size_t> pending;
  if (world.rank == 0) {
    parallel_for(tasks, static_cast<int>(jobs),
                 [&](std::size_t t) { outcomes[t] = reuse_check(base, d, row_of(t), t % reps, record_file(t)); });
    for (std::size_t i = 0; i < tasks; ++i) {
      if (outcomes[i].reused) {
        ++done;
      } else {
        pending.push_back(i);
      }
    }
  }
  ProgressBar bar("ntsu doe", o.progress && world.rank == 0);
  mpi::MapHooks hooks;
  hooks.compute = [&](std::size_t i) -> std::optional<std::string> {
    if (!may_compute()) return std::nullopt;
    return compute_record(base, d, row_of(i), i % reps, record_file(i), world.rank);
  };
  // A surrogate run's record is cheaper to recompute than to fsync: it survives a killed process
  // (written atomically), and a power cut may cost it (an empty or missing record is rerun). A DEM
  // run's record stands for minutes of work: synced.
  const field_data::Durability record_durability = base.settings.soil_model == "dem"
                                                        ? field_data::Durability::power_loss
                                                        : field_data::Durability::process_death;
  hooks.accept = [&](std::size_t i, int /*rank: in the record*/, const std::string& text) {
    write_file_atomically(record_file(i), text, record_durability);
    outcomes[i] = outcome_of(text);
    const std::size_t k = done.fetch_add(1) + 1;
    bar.update(static_cast<double>(k) / static_cast<double>(tasks), fmt::format("{}/{} runs", k, tasks));
  };
  hooks.rank_failed = [&](std::size_t i, int rank, const std::string& error) {
    Outcome& oc = outcomes[i];
    oc.status = "failed";
    oc.error = error;
    oc.computed = true;
    oc.rank = rank;
    oc.seed = row_seed(base, d, row_of(i), i % reps);
  };
  hooks.stop = own_stop;
  hooks.stopping = &any_rank_stopped;
  mpi::map(pending, static_cast<int>(jobs), hooks);
  bar.finish();
  if (world.rank != 0) {  // a worker: rank 0 holds the results and writes the tables
    rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return rep;
  }

  for (const Outcome& oc : outcomes) {
    rep.computed += oc.computed ? 1 : 0;
    rep.reused += oc.reused ? 1 : 0;
  }
  std::size_t replicate_runs_ok = 0, replicate_runs_failed = 0;
  if (reps > 1) {
    for (Outcome& oc : outcomes) {
      if (oc.status == "not run") continue;
      replicate_runs_ok += oc.status == "ok" ? 1 : 0;
      replicate_runs_failed += oc.status == "failed" ? 1 : 0;
    }
    outcomes = combine_replicates(outcomes, reps, [&](std::size_t t) { return row_seed(base, d, row_of(t), t % reps); });
  }

  // The table, in design order.
  for (std::size_t i = 0; i < n; ++i) {
    const DesignRow& r = d.rows[i];
    const Outcome& oc = outcomes[i];
    DoeRow row;
    row.test = r.test;
    row.values = r.values;
    row.source = r.source;
    row.note = r.note;
    row.status = oc.status;
    row.error = oc.error;
    row.metrics = oc.metrics;
    row.reused = oc.reused;
    row.rank = oc.rank;
    row.replicates_ok = oc.replicates_ok;
    row.seeds = oc.seeds;
    row.statistics = oc.statistics;
    row.replicate_runs = oc.replicate_runs;
    row.seed = oc.status == "not run" ? row_seed(base, d, r, 0) : oc.seed;  // known without running it
    rep.failed += oc.status == "failed" ? 1 : 0;
    rep.partial += oc.status == "partial" ? 1 : 0;
    rep.not_run += oc.status == "not run" ? 1 : 0;
    rep.rows.push_back(std::move(row));
  }
  rep.interrupted = rep.not_run > 0;
  Json summary;
  summary["runs"] = n;
  summary["ok"] = n - rep.failed - rep.partial - rep.not_run;
  if (reps > 1) summary["partial"] = rep.partial;
  summary["failed"] = rep.failed;
  summary["not_run"] = rep.not_run;
  summary["complete"] = rep.not_run == 0;
  if (reps > 1) {
    summary["replicates"] = reps;
    summary["replicate_runs"] = tasks;
    summary["replicate_runs_ok"] = replicate_runs_ok;
    summary["replicate_runs_failed"] = replicate_runs_failed;
    summary["replicate_runs_not_run"] = tasks - replicate_runs_ok - replicate_runs_failed;
  }
  rep.results_csv = o.out_dir / "results.csv";
  rep.results_json = o.out_dir / "results.json";
  // both or neither: a failed write leaves the earlier pair (or none), never a new csv beside an old json
  write_files_atomically(o.out_dir, {{rep.results_csv.filename().string(), results_csv_text(d, base, rep.rows, summary)},
                                     {rep.results_json.filename().string(), results_json_text(d, base, rep.rows, summary, rep.ranks)}});
  rep.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();

  const std::string on = fmt::format("{}{} thread{}", rep.ranks > 1 ? fmt::format("{} ranks x ", rep.ranks) : std::string(),
                                     jobs, jobs == 1 ? "" : "s");
  std::string text;
  if (reps > 1) {
    text = fmt::format(
        "ntsu {} doe: design {}, {} rows x {} replicates = {} runs on {}: {} ok, {} computed, {} reused "
        "from {}, {} failed; rows: {} ok, {} partial, {} failed{}, wall {:.3f} s\n",
        ntsu_version(), d.name, n, reps, tasks, on, replicate_runs_ok, rep.computed, rep.reused, runs_dir.string(),
        replicate_runs_failed, n - rep.failed - rep.partial - rep.not_run, rep.partial, rep.failed,
        rep.not_run ? fmt::format(", {} not run", rep.not_run) : std::string(), rep.wall_time_s);
  } else {
    text = fmt::format(
        "ntsu {} doe: design {}, {} runs on {}: {} ok ({} computed, {} reused from {}), {} failed{}, wall {:.3f} s\n",
        ntsu_version(), d.name, n, on, n - rep.failed - rep.not_run, rep.computed, rep.reused, runs_dir.string(),
        rep.failed, rep.not_run ? fmt::format(", {} not run", rep.not_run) : std::string(), rep.wall_time_s);
  }
  text += "  seeding: " + seeding_text(d, base) + "\n";
  for (const DoeRow& r : rep.rows) {
    if (r.status == "failed" || r.status == "partial") {
      std::string e = r.error;
      for (char& c : e) c = c == '\n' ? ';' : c;
      text += fmt::format("  {}: test {}: {}\n", r.status, r.test, e);
    }
  }
  if (rep.interrupted) {
    text += fmt::format("  interrupted: {} {} not run; run the same command again to resume (finished runs "
                        "are kept in {})\n",
                        rep.not_run, reps > 1 ? "rows" : "runs", runs_dir.string());
  }
  text += fmt::format("  wrote {}, {}\n", rep.results_csv.string(), rep.results_json.string());
  rep.summary_text = text;
  return rep;
}

}  // namespace ntsu::studies
