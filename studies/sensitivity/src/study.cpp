// ntsu sensitivity (study.hpp).
#include "ntsu/sensitivity/study.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>

#include "ntsu/doe/design.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/mpi.hpp"

namespace ntsu::studies {
namespace {

std::string num(double x) { return std::isfinite(x) ? fmt::format("{}", x) : std::string(); }
Json jnum(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

}  // namespace

std::string run_sensitivity(const SensitivityOptions& o) {
  if (o.method != "sobol")
    throw InputError("--method: '" + o.method + "' is not available; allowed: sobol (Morris screening is not built yet)");
  if (o.base.settings.soil_model != "surrogate")
    throw InputError("--soil-model: a sensitivity study takes thousands of runs: surrogate only");
  const RunBase base = resolve_run_base(o.base);
  const std::vector<Factor> factors = o.factors_file ? load_factors(*o.factors_file) : default_factors();
  std::vector<SobolFactor> ranges;
  std::vector<std::string> problems;
  for (const Factor& f : factors) {
    if (f.text_levels() || f.target == FactorTarget::seed) {
      problems.push_back("factor '" + f.name + "': has no numeric range (a Sobol study varies numbers; " +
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
  for (auto& p : sobol_problems(ranges, o.sobol)) problems.push_back(std::move(p));
  if (!problems.empty()) {
    std::string m;
    for (const auto& p : problems) m += (m.empty() ? "" : "\n") + p;
    throw InputError(m);
  }
  const mpi::World world = mpi::world();
  if (world.rank == 0) check_output_directory(o.out_dir);  // only rank 0 writes

  const std::vector<std::string>& responses = metric_names();
  const auto model = [&](const std::vector<double>& x) {
    std::vector<Level> values(x.begin(), x.end());
    const RunInputs in = apply_factors(base, base.settings, factors, values);
    const Json m = metrics_json(simulate(in.unit, in.soil, in.settings).metrics);
    std::vector<double> y;
    for (const std::string& r : responses) y.push_back(m[r].get<double>());
    return y;
  };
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
  write_files_atomically(o.out_dir, {{"sensitivity.csv", csv},
                                     {"sensitivity.json", j.dump(2) + "\n"},
                                     {"sensitivity.txt", txt}});
  txt += "wrote " + (o.out_dir / "sensitivity.csv").string() + ", sensitivity.json, sensitivity.txt\n";
  return txt;
}

}  // namespace ntsu::studies
