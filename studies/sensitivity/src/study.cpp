// ntsu sensitivity (study.hpp).
#include "ntsu/sensitivity/study.hpp"
#include "ntsu/join.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numeric>

#include "ntsu/doe/design.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/mpi.hpp"

namespace ntsu::studies {
namespace {

std::string num(double x) { return std::isfinite(x) ? fmt::format("{}", x) : std::string(); }
Json jnum(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

/// The factors' ranges (the outer levels, or low/high); a problem for each factor without one.
std::vector<SobolFactor> numeric_ranges(const std::vector<Factor>& factors, std::vector<std::string>& problems) {
  std::vector<SobolFactor> ranges;
  for (const Factor& f : factors) {
    if (f.text_levels() || f.target == FactorTarget::seed) {
      problems.push_back("factor '" + f.name + "': has no numeric range (a sensitivity study varies numbers; " +
                         "roughness classes, contact laws and seeds are not)");
      continue;
    }
    double lo = f.low.value_or(INFINITY), hi = f.high.value_or(-INFINITY);
    for (const Level& l : f.levels) {
      lo = std::min(lo, std::get<double>(l));
      hi = std::max(hi, std::get<double>(l));
    }
    ranges.push_back({f.name, lo, hi});
  }
  return ranges;
}

/// The model of both methods: the factors' values -> every metric (metric_names()) of one run.
SobolModel metrics_model(const RunBase& base, const std::vector<Factor>& factors) {
  return [&base, &factors](const std::vector<double>& x) {
    std::vector<Level> values(x.begin(), x.end());
    const RunInputs in = apply_factors(base, base.settings, factors, values);
    const Json m = metrics_json(simulate(in.unit, in.soil, in.settings, Keep::metrics).metrics);
    std::vector<double> y;
    for (const std::string& r : metric_names()) y.push_back(m[r].get<double>());
    return y;
  };
}

/// Writes both methods' DIR/sensitivity.csv, .json and .txt at once; the text with where they went.
std::string write_outputs(const std::filesystem::path& dir, const std::string& csv, const Json& j, std::string txt) {
  write_files_atomically(dir, {{"sensitivity.csv", csv}, {"sensitivity.json", j.dump(2) + "\n"}, {"sensitivity.txt", txt}});
  txt += "wrote " + (dir / "sensitivity.csv").string() + ", sensitivity.json, sensitivity.txt\n";
  return txt;
}

std::string run_morris(const SensitivityOptions& o, const RunBase& base, const std::vector<Factor>& factors,
                       const std::vector<SobolFactor>& ranges);

}  // namespace

std::string run_sensitivity(const SensitivityOptions& o) {
  if (o.method != "sobol" && o.method != "morris")
    throw InputError("--method: '" + o.method + "' is not available; allowed: sobol, morris");
  if (o.base.settings.soil_model != "surrogate")
    throw InputError("--soil-model: a sensitivity study takes thousands of runs: surrogate only");
  const RunBase base = resolve_run_base(o.base);
  const std::vector<Factor> factors = o.factors_file ? load_factors(*o.factors_file) : default_factors();
  std::vector<std::string> problems;
  const std::vector<SobolFactor> ranges = numeric_ranges(factors, problems);
  for (auto& p : o.method == "morris" ? morris_problems(ranges, o.morris) : sobol_problems(ranges, o.sobol))
    problems.push_back(std::move(p));
  if (!problems.empty()) throw InputError(join_lines(problems));
  const mpi::World world = mpi::world();
  if (o.method == "morris" && world.size > 1)
    throw InputError(fmt::format("--method morris: Morris screening runs in one process (its r (k + 1) runs are "
                                 "cheap); run it without mpirun (started on {} ranks), or use --method sobol",
                                 world.size));
  if (world.rank == 0) check_output_directory(o.out_dir);  // only rank 0 writes
  if (o.method == "morris") return run_morris(o, base, factors, ranges);

  const std::vector<std::string>& responses = metric_names();
  const SobolModel model = metrics_model(base, factors);
  const auto t0 = std::chrono::steady_clock::now();
  SobolModel evaluate = model;
  std::vector<std::string> distributed;
  std::map<std::vector<double>, std::size_t> point_index;
  if (world.size > 1) {
    // mpirun (issue 13): the ranks agree on the inputs, share the model evaluations (rank 0 hands
    // out the sample points, each comes back as exact hex floats), then rank 0 computes the indices
    Json agreed{{"inputs", base.json}, {"samples", o.sobol.samples}, {"seed", o.sobol.seed},
                {"second_order", o.sobol.second_order}, {"bootstrap", o.sobol.bootstrap}};
    for (const SobolFactor& f : ranges) agreed["factors"].push_back({f.name, f.low, f.high});
    mpi::handshake(agreed.dump(), nullptr);
    const std::vector<std::vector<double>> x = saltelli_sample(ranges, o.sobol);
    distributed.resize(x.size());
    std::vector<std::size_t> tasks(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) tasks[i] = i;
    mpi::MapHooks hooks;
    hooks.compute = [&](std::size_t i) -> std::optional<std::string> {
      try {
        std::string t = "y";
        for (double v : model(x[i])) t += fmt::format(" {:a}", v);
        return t;
      } catch (const std::exception& e) {
        return std::string("e") + e.what();  // a point where the model fails: NaN there, as sobol_indices does
      }
    };
    hooks.accept = [&](std::size_t i, int, const std::string& t) { distributed[i] = t; };
    hooks.rank_failed = [&](std::size_t i, int, const std::string& e) { distributed[i] = "e" + e; };
    mpi::map(tasks, o.sobol.jobs, hooks);
    if (world.rank != 0) return {};  // a worker: rank 0 writes the results
    for (std::size_t i = 0; i < x.size(); ++i) point_index.emplace(x[i], i);
    evaluate = [&](const std::vector<double>& p) {
      const std::string& t = distributed.at(point_index.at(p));
      if (t.empty() || t[0] != 'y') throw ComputeError(t.empty() ? "not evaluated" : t.substr(1));
      std::vector<double> y;
      for (const char* c = t.c_str() + 1; *c != '\0';) {
        char* end = nullptr;
        const double v = std::strtod(c, &end);
        if (end == c) break;
        y.push_back(v);
        c = end;
      }
      return y;
    };
  }
  const SobolResult r = sobol_indices(ranges, responses, evaluate, o.sobol);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const std::size_t k = ranges.size();
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "sensitivity";
  j["method"] = "sobol: Saltelli sampling on a digitally shifted Sobol sequence (GSL); first order Saltelli 2010, "
                "total Jansen 1999, second order Saltelli 2002; bootstrap percentile intervals";
  j["inputs"] = base.json;
  j["seed"] = o.sobol.seed;
  j["samples"] = o.sobol.samples;
  j["bootstrap"] = o.sobol.bootstrap;
  j["second_order"] = o.sobol.second_order;
  j["evaluations"] = r.evaluations;
  j["failed_evaluations"] = r.failed_evaluations;
  j["wall_time_s"] = wall;
  for (const SobolFactor& f : ranges) j["factors"].push_back({{"name", f.name}, {"low", f.low}, {"high", f.high}});
  std::string csv = fmt::format("# ntsu {} sensitivity; sobol, N = {}, bootstrap {}, seed {}; inputs {}\n",
                                ntsu_version(), o.sobol.samples, o.sobol.bootstrap, o.sobol.seed, base.json.dump());
  csv += "response,index,factor,value,ci_low,ci_high\n";
  std::string txt = fmt::format("ntsu {} sensitivity: Sobol indices over {} factors, N = {} ({} runs, {} failed, "
                                "{:.1f} s), {} bootstrap resamples\n",
                                ntsu_version(), k, o.sobol.samples, r.evaluations, r.failed_evaluations, wall,
                                o.sobol.bootstrap);
  for (const SobolFactor& f : ranges) txt += fmt::format("  {}: [{:g}, {:g}]\n", f.name, f.low, f.high);
  for (const SobolResponse& s : r.indices) {
    Json js{{"response", s.response}, {"rows_used", s.rows_used}, {"mean", jnum(s.mean)}, {"variance", jnum(s.variance)}};
    if (s.first.empty()) {
      txt += fmt::format("\n{}: no indices ({} usable rows)\n", s.response, s.rows_used);
      j["responses"].push_back(js);
      continue;
    }
    txt += fmt::format("\n{} (mean {:.4g}, variance {:.4g}{})\n  {:<28} {:>22} {:>22}\n", s.response, s.mean,
                       s.variance, s.variance > 0 ? "" : ": constant, no indices", "factor", "first order S1 [95%]",
                       "total ST [95%]");
    for (std::size_t i = 0; i < k; ++i) {
      const auto& a = s.first[i];
      const auto& b = s.total[i];
      txt += fmt::format("  {:<28} {:>7.3f} [{:6.3f},{:6.3f}] {:>7.3f} [{:6.3f},{:6.3f}]\n", ranges[i].name, a.value,
                         a.ci_low, a.ci_high, b.value, b.ci_low, b.ci_high);
      csv += fmt::format("{},S1,{},{},{},{}\n", s.response, ranges[i].name, num(a.value), num(a.ci_low), num(a.ci_high));
      csv += fmt::format("{},ST,{},{},{},{}\n", s.response, ranges[i].name, num(b.value), num(b.ci_low), num(b.ci_high));
      js["first"][ranges[i].name] = {{"value", jnum(a.value)}, {"ci95", {jnum(a.ci_low), jnum(a.ci_high)}}};
      js["total"][ranges[i].name] = {{"value", jnum(b.value)}, {"ci95", {jnum(b.ci_low), jnum(b.ci_high)}}};
    }
    for (std::size_t a = 0; a < s.second.size(); ++a) {
      for (std::size_t b = a + 1; b < k; ++b) {
        const SobolIndex& x = s.second[a][b];
        const std::string pair = ranges[a].name + "*" + ranges[b].name;
        txt += fmt::format("  S2 {:<25} {:>7.3f} [{:6.3f},{:6.3f}]\n", pair, x.value, x.ci_low, x.ci_high);
        csv += fmt::format("{},S2,{},{},{},{}\n", s.response, pair, num(x.value), num(x.ci_low), num(x.ci_high));
        js["second"][pair] = {{"value", jnum(x.value)}, {"ci95", {jnum(x.ci_low), jnum(x.ci_high)}}};
      }
    }
    for (const SobolConvergence& c : s.convergence) {
      Json jc{{"samples", c.samples}};
      for (std::size_t i = 0; i < k; ++i) {
        jc["first"][ranges[i].name] = jnum(c.first[i]);
        jc["total"][ranges[i].name] = jnum(c.total[i]);
      }
      js["convergence"].push_back(jc);
    }
    if (!s.convergence.empty()) {
      txt += "  convergence (first order / total, by the first n rows):";
      for (const SobolConvergence& c : s.convergence) {
        txt += fmt::format("\n    n = {:>6}:", c.samples);
        for (std::size_t i = 0; i < k; ++i) txt += fmt::format(" {:>7.3f}/{:<7.3f}", c.first[i], c.total[i]);
      }
      txt += "\n";
    }
    j["responses"].push_back(js);
  }
  return write_outputs(o.out_dir, csv, j, txt);
}

namespace {

std::string run_morris(const SensitivityOptions& o, const RunBase& base, const std::vector<Factor>& factors,
                       const std::vector<SobolFactor>& ranges) {
  const MorrisOptions& mo = o.morris;
  const std::vector<std::string>& responses = metric_names();
  const auto t0 = std::chrono::steady_clock::now();
  const MorrisResult r = morris_effects(ranges, responses, metrics_model(base, factors), mo);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const std::size_t k = ranges.size();
  const std::string design =
      mo.candidates > 0 ? fmt::format("{} of {} candidates (Campolongo's spread {:.4g})", mo.trajectories,
                                      mo.candidates, r.design.spread)
                        : fmt::format("{} random trajectories (spread {:.4g})", mo.trajectories, r.design.spread);
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "sensitivity";
  j["method"] = "morris: elementary effects on random one-at-a-time trajectories (Morris 1991), mu* and optimized "
                "trajectories (Campolongo 2007); EE = change across the factor's whole range; bootstrap "
                "percentile intervals of mu*";
  j["inputs"] = base.json;
  j["seed"] = mo.seed;
  j["trajectories"] = mo.trajectories;
  j["levels"] = mo.levels;
  j["delta"] = r.design.delta;
  j["candidates"] = mo.candidates;
  j["chosen_candidates"] = r.design.chosen;
  j["spread"] = jnum(r.design.spread);
  j["bootstrap"] = mo.bootstrap;
  j["evaluations"] = r.evaluations;
  j["failed_evaluations"] = r.failed_evaluations;
  j["wall_time_s"] = wall;
  for (const SobolFactor& f : ranges) j["factors"].push_back({{"name", f.name}, {"low", f.low}, {"high", f.high}});
  std::string csv =
      fmt::format("# ntsu {} sensitivity; morris, r = {}, levels {}, candidates {}, bootstrap {}, seed {}; inputs {}\n",
                  ntsu_version(), mo.trajectories, mo.levels, mo.candidates, mo.bootstrap, mo.seed, base.json.dump());
  csv += "response,factor,mu,mu_star,sigma,mu_star_ci_low,mu_star_ci_high,effects,left_out\n";
  std::string txt = fmt::format(
      "ntsu {} sensitivity: Morris elementary effects over {} factors, {}, p = {} levels (Delta = {:.4g}); {} runs, "
      "{} failed, {:.1f} s; {} bootstrap resamples, seed {}\n",
      ntsu_version(), k, design, mo.levels, r.design.delta, r.evaluations, r.failed_evaluations, wall, mo.bootstrap,
      mo.seed);
  for (const SobolFactor& f : ranges) txt += fmt::format("  {}: [{:g}, {:g}]\n", f.name, f.low, f.high);
  txt += "An elementary effect is the change of the response across the factor's whole range (one step, scaled); "
         "mu* ranks the factors, sigma/mu* near or above 1 marks nonlinearity or interactions.\n";
  std::size_t width = 30;
  for (const SobolFactor& f : ranges) width = std::max(width, f.name.size());
  for (const MorrisResponse& s : r.effects) {
    std::vector<std::size_t> rank(k);
    std::iota(rank.begin(), rank.end(), std::size_t{0});
    const auto key = [&](std::size_t i) {
      const double m = s.factors[i].mu_star;
      return std::isfinite(m) ? m : -1.0;  // factors without effects last
    };
    std::stable_sort(rank.begin(), rank.end(), [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
    Json js{{"response", s.response}};
    txt += fmt::format("\n{}, ranked by mu*\n  {:>4} {:<{}} {:>11} {:>25} {:>11} {:>11} {:>9} {:>8}\n", s.response,
                       "rank", "factor", width, "mu*", "[95% interval]", "mu", "sigma", "sigma/mu*", "effects");
    for (std::size_t n = 0; n < k; ++n) {
      const std::size_t i = rank[n];
      const MorrisEffect& e = s.factors[i];
      const std::string ratio = e.mu_star > 0 ? fmt::format("{:.3g}", e.sigma / e.mu_star) : "-";
      txt += fmt::format("  {:>4} {:<{}} {:>11.4g} [{:>11.4g},{:>11.4g}] {:>11.4g} {:>11.4g} {:>9} {:>5}/{}\n", n + 1,
                         ranges[i].name, width, e.mu_star, e.mu_star_ci_low, e.mu_star_ci_high, e.mu, e.sigma, ratio,
                         e.effects, e.effects + e.left_out);
      js["ranking"].push_back(ranges[i].name);
    }
    for (std::size_t i = 0; i < k; ++i) {
      const MorrisEffect& e = s.factors[i];
      csv += fmt::format("{},{},{},{},{},{},{},{},{}\n", s.response, ranges[i].name, num(e.mu), num(e.mu_star),
                         num(e.sigma), num(e.mu_star_ci_low), num(e.mu_star_ci_high), e.effects, e.left_out);
      js["effects"][ranges[i].name] = {{"mu", jnum(e.mu)},
                                       {"mu_star", jnum(e.mu_star)},
                                       {"sigma", jnum(e.sigma)},
                                       {"mu_star_ci95", {jnum(e.mu_star_ci_low), jnum(e.mu_star_ci_high)}},
                                       {"effects", e.effects},
                                       {"left_out", e.left_out}};
    }
    j["responses"].push_back(js);
  }
  return write_outputs(o.out_dir, csv, j, txt);
}

}  // namespace

}  // namespace ntsu::studies
