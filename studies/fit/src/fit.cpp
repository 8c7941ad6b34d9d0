#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/fit/fit.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gsl/gsl_blas.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <optional>
#include <tuple>
#include <limits>
#include <map>
#include <stdexcept>
#include <thread>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/parameter_keys.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/progress.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/rsm/rsm.hpp"
#include "ntsu/doe/sweep.hpp"
#include "ntsu/field_data/table.hpp"

namespace ntsu::studies {
namespace {

bool is_unit_key(const std::string& key) {
  const auto& k = field_data::unit_parameter_keys();
  return std::find(k.begin(), k.end(), key) != k.end();
}
bool is_soil_key(const std::string& key) {
  const auto& k = field_data::soil_parameter_keys();
  return std::find(k.begin(), k.end(), key) != k.end();
}

/// A fit's runs: where no card is given, the uncalibrated built-in cards (the reference unit and
/// the DEM-made soils), never the defaults that an earlier fit made, so that the fitted cards are a
/// function of their inputs alone.
SimulateOptions fit_start(const SimulateOptions& o) {
  SimulateOptions s = o;
  s.cards = field_data::CardSet::uncalibrated;
  return s;
}

/// The resolved base of the runs; one run per reference row with parameters applied.
struct RunFactory {
  RunBase base;

  explicit RunFactory(const SimulateOptions& o) : base(resolve_run_base(o)) {}

  [[nodiscard]] soil_surrogate::SoilCard soil_for(double ci_MPa) const { return base.soil_for(ci_MPa); }

  /// One run; seed_offset is added to the settings' seed (a replicate's field).
  [[nodiscard]] RunMetrics run(double v, double ssc, double ci, const std::vector<std::string>& keys,
                               const std::vector<double>& values, std::uint64_t seed_offset = 0) const {
    model::UnitParams u = base.unit;
    soil_surrogate::SoilCard s = soil_for(ci);
    for (std::size_t j = 0; j < keys.size(); ++j) {
      if (is_unit_key(keys[j])) field_data::set_unit_parameter(u, keys[j], values[j]);
      else field_data::set_soil_parameter(s, keys[j], values[j]);
    }
    RunSettings st = base.settings;
    st.velocity_m_per_s = v;
    st.ssc_N_per_mm = ssc;
    st.seed += seed_offset;
    return simulate(u, s, st, Keep::metrics).metrics;
  }
};

/// A run's three responses, in kResponses' order: seeding intensity, vertical force, amplitude.
using Responses = std::array<double, 3>;

Responses responses_of(const RunMetrics& m) {
  return {m.seeding_intensity_mm, m.vertical_force_N, m.max_amplitude_mm};
}

/// Each run's responses at the parameter values: with replicates R > 1, the mean over the seeds
/// seed, seed + 1, ..., seed + R - 1, the same for every run (common random numbers, as `ntsu doe
/// --replicates`), summed in seed order whatever the thread count. ok[i] is 0 where a replicate of
/// run i failed (an invalid parameter value); its responses are then NaN.
std::vector<Responses> predict(const RunFactory& f, const std::vector<ReferenceRun>& runs, const FitOptions& o,
                               const std::vector<double>& values, std::vector<int>& ok) {
  const std::size_t m = runs.size(), reps = static_cast<std::size_t>(o.replicates);
  std::vector<Responses> each(m * reps);
  std::vector<int> each_ok(m * reps, 1);
  parallel_for(m * reps, o.jobs, [&](std::size_t j) {
    const ReferenceRun& ref = runs[j / reps];
    try {
      each[j] = responses_of(
          f.run(ref.velocity_m_per_s, ref.ssc_N_per_mm, ref.cone_index_MPa, o.parameters, values, j % reps));
    } catch (const std::exception&) {
      each_ok[j] = 0;
    }
  });
  std::vector<Responses> out(m);
  ok.assign(m, 1);
  for (std::size_t i = 0; i < m; ++i) {
    Responses sum{0.0, 0.0, 0.0};
    for (std::size_t k = 0; k < reps; ++k) {
      ok[i] &= each_ok[i * reps + k];
      for (std::size_t r = 0; r < 3; ++r) sum[r] += each[i * reps + k][r];
    }
    for (std::size_t r = 0; r < 3; ++r) out[i][r] = ok[i] ? sum[r] / static_cast<double>(reps) : NAN;
  }
  return out;
}

double get_parameter(const RunFactory& f, const std::string& key) {
  if (is_unit_key(key)) return field_data::get_unit_parameter(f.base.unit, key);
  return field_data::get_soil_parameter(f.soil_for(0.18), key);
}

/// What a calibrated card says on a fitted key's line, before the start card's comment.
std::string fitted_note(const FittedParameter& p) {
  return fmt::format("fitted by ntsu fit{}; start card {:.6g}", p.identified ? "" : ", not identified: no run responds to it",
                     p.initial);
}

/// A TOML basic string.
std::string toml_quote(const std::string& v) {
  std::string out = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

}  // namespace

std::vector<ReferenceRun> read_reference_runs(const std::filesystem::path& file) {
  const Table t = Table::read_csv(file);
  const auto test = t.numeric("test");
  const auto v = t.numeric("working_velocity_m_per_s");
  const auto ssc = t.numeric("spring_stiffness_N_per_mm");
  const auto ci = t.numeric("cone_index_MPa");
  const auto y1 = t.numeric("seeding_intensity_mm");
  const auto y2 = t.numeric("vertical_force_N");
  const bool has_y3 = t.has_column("max_amplitude_mm");
  const auto y3 = has_y3 ? t.numeric("max_amplitude_mm") : std::vector<double>(test.size(), NAN);
  std::vector<ReferenceRun> runs(test.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i] = {static_cast<int>(std::lround(test[i])), v[i], ssc[i], ci[i], y1[i], y2[i], y3[i]};
  }
  return runs;
}

double replicate_sd(const std::vector<ReferenceRun>& runs, double ReferenceRun::*response) {
  std::map<std::tuple<double, double, double>, std::vector<double>> groups;
  for (const auto& r : runs) groups[{r.velocity_m_per_s, r.ssc_N_per_mm, r.cone_index_MPa}].push_back(r.*response);
  double ss = 0.0;
  long df = 0;
  for (const auto& [k, ys] : groups) {
    if (ys.size() < 2) continue;
    double m = 0.0;
    for (double y : ys) m += y;
    m /= static_cast<double>(ys.size());
    for (double y : ys) ss += (y - m) * (y - m);
    df += static_cast<long>(ys.size()) - 1;
  }
  return df > 0 ? std::sqrt(ss / static_cast<double>(df)) : NAN;
}

namespace {

/// The responses a fit can match: the reference's column and the run's metric.
struct ResponseDef {
  const char* name;
  double ReferenceRun::*reference;
  std::size_t simulated;  ///< its index in Responses
  const char* unit;
  double fallback_scale;  ///< when the reference has no replicated runs
};
constexpr std::array<ResponseDef, 3> kResponses{{
    {"seeding_intensity_mm", &ReferenceRun::seeding_intensity_mm, 0, "mm", 1.0},
    {"vertical_force_N", &ReferenceRun::vertical_force_N, 1, "N", 10.0},
    {"max_amplitude_mm", &ReferenceRun::max_amplitude_mm, 2, "mm", 1.0},
}};

const ResponseDef& response_def(const std::string& name) {
  for (const auto& r : kResponses)
    if (name == r.name) return r;
  throw InputError("responses: unknown response '" + name +
                   "'; allowed: seeding_intensity_mm, vertical_force_N, max_amplitude_mm");
}

/// The fitted responses, checked: known, each once, and present in every reference run.
std::vector<const ResponseDef*> fitted_responses(const std::vector<ReferenceRun>& runs, const FitOptions& o) {
  if (o.responses.empty()) throw InputError("responses: give at least one response to fit");
  std::vector<const ResponseDef*> out;
  for (const auto& name : o.responses) {
    const ResponseDef& r = response_def(name);
    if (std::find(out.begin(), out.end(), &r) != out.end())
      throw InputError("responses: '" + name + "' is listed twice");
    for (const auto& run : runs)
      if (!std::isfinite(run.*r.reference))
        throw InputError(fmt::format("responses: {} has no {} value for test {} (fit it only where every run has one)",
                                     o.reference.string(), name, run.test));
    out.push_back(&r);
  }
  return out;
}

}  // namespace

FitResult fit_reference(const std::vector<ReferenceRun>& runs, const FitOptions& o) {
  if (o.parameters.empty()) throw InputError("parameters: give at least one card key to fit");
  for (const auto& k : o.parameters) {
    if (!is_unit_key(k) && !is_soil_key(k)) {
      std::string allowed;
      for (const auto& s : field_data::soil_parameter_keys()) allowed += " " + s;
      throw InputError("parameters: unknown card key '" + k +
                                  "'; soil-card keys:" + allowed + "; or any numeric unit-card key such as frame.mass_kg");
    }
  }
  const std::vector<const ResponseDef*> fitted_defs = fitted_responses(runs, o);
  const std::size_t nr = fitted_defs.size();
  const std::size_t n = nr * runs.size(), p = o.parameters.size();
  if (n <= p) {
    throw InputError(fmt::format("reference: {} runs give {} residuals, not more than the {} parameters",
                                            runs.size(), n, p));
  }
  const RunFactory factory(fit_start(o.base));
  FitResult result;
  for (const ResponseDef* r : fitted_defs) {
    const double s = replicate_sd(runs, r->reference);
    result.responses.emplace_back(r->name);
    result.scales.push_back(s > 0.0 ? s : r->fallback_scale);
  }

  std::vector<double> x0(p);
  for (std::size_t j = 0; j < p; ++j) {
    x0[j] = get_parameter(factory, o.parameters[j]);
    if (!(std::abs(x0[j]) > 0.0)) x0[j] = 1e-3;  // scaled coordinates need a nonzero start
  }

  // Residuals in scaled coordinates z_j = p_j / p0_j (all of order one for the trust region).
  struct Ctx {
    const std::vector<ReferenceRun>* runs;
    const FitOptions* o;
    const RunFactory* f;
    const std::vector<double>* x0;
    const std::vector<const ResponseDef*>* defs;
    FitResult* res;
  } ctx{&runs, &o, &factory, &x0, &fitted_defs, &result};
  auto residuals = [](const gsl_vector* z, void* data, gsl_vector* r) -> int {
    auto* c = static_cast<Ctx*>(data);
    const std::size_t m = c->runs->size();
    std::vector<double> values(c->x0->size());
    for (std::size_t j = 0; j < values.size(); ++j) values[j] = gsl_vector_get(z, j) * (*c->x0)[j];
    std::vector<int> ok;  // 0: an invalid parameter value; a large residual steers the fit away
    const std::vector<Responses> predicted = predict(*c->f, *c->runs, *c->o, values, ok);
    const std::size_t nresp = c->defs->size();
    for (std::size_t i = 0; i < m; ++i) {
      const ReferenceRun& ref = (*c->runs)[i];
      for (std::size_t k = 0; k < nresp; ++k) {
        const ResponseDef& d = *(*c->defs)[k];
        const double res = ok[i] ? (predicted[i][d.simulated] - ref.*d.reference) / c->res->scales[k] : 1e3;
        gsl_vector_set(r, nresp * i + k, res);
      }
    }
    ++c->res->evaluations;
    if (c->o->on_evaluation) c->o->on_evaluation();
    return GSL_SUCCESS;
  };

  gsl_multifit_nlinear_fdf fdf{};
  fdf.f = residuals;
  fdf.df = nullptr;  // finite differences
  fdf.n = n;
  fdf.p = p;
  fdf.params = &ctx;
  gsl_multifit_nlinear_parameters params = gsl_multifit_nlinear_default_parameters();
  params.h_df = 1e-3;  // relative finite-difference step: above the runs' numerical noise
  gsl_multifit_nlinear_workspace* w = gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &params, n, p);
  gsl_vector* z = gsl_vector_alloc(p);
  gsl_vector_set_all(z, 1.0);
  gsl_multifit_nlinear_init(z, &fdf, w);
  gsl_vector* f0 = gsl_multifit_nlinear_residual(w);
  gsl_blas_ddot(f0, f0, &result.chi2_initial);
  int info = 0;
  const int status = gsl_multifit_nlinear_driver(static_cast<std::size_t>(o.max_iterations), 1e-6, 1e-8, 1e-8,
                                                 nullptr, nullptr, &info, w);
  result.iterations = static_cast<int>(gsl_multifit_nlinear_niter(w));
  result.stop_reason = status != GSL_SUCCESS ? std::string("GSL: ") + gsl_strerror(status)
                       : info == 1         ? "small step"
                       : info == 2         ? "small gradient"
                                           : "converged";
  gsl_vector* f = gsl_multifit_nlinear_residual(w);
  gsl_blas_ddot(f, f, &result.chi2);
  gsl_matrix* J = gsl_multifit_nlinear_jac(w);
  gsl_matrix* cov = gsl_matrix_alloc(p, p);
  gsl_multifit_nlinear_covar(J, 0.0, cov);
  const double dof = static_cast<double>(n - p);
  const double s2 = result.chi2 / dof;
  const double t = gsl_cdf_tdist_Pinv(0.975, dof);
  const gsl_vector* zfit = gsl_multifit_nlinear_position(w);
  std::vector<double> values(p);
  // a parameter no run responds to (a zero Jacobian column: a slack spring, say) is not identified;
  // the covariance leaves it out and would report a zero-width interval
  double largest_column = 0.0;
  std::vector<double> column(p, 0.0);
  for (std::size_t j = 0; j < p; ++j) {
    for (std::size_t i = 0; i < n; ++i) column[j] += gsl_matrix_get(J, i, j) * gsl_matrix_get(J, i, j);
    column[j] = std::sqrt(column[j]);
    largest_column = std::max(largest_column, column[j]);
  }
  for (std::size_t j = 0; j < p; ++j) {
    FittedParameter fp;
    fp.key = o.parameters[j];
    fp.initial = x0[j];
    fp.value = gsl_vector_get(zfit, j) * x0[j];
    fp.identified = column[j] > 1e-12 * largest_column;
    fp.std_error = fp.identified ? std::sqrt(s2 * gsl_matrix_get(cov, j, j)) * std::abs(x0[j])
                                 : std::numeric_limits<double>::quiet_NaN();
    fp.ci95_low = fp.value - t * fp.std_error;
    fp.ci95_high = fp.value + t * fp.std_error;
    values[j] = fp.value;
    result.parameters.push_back(fp);
  }
  gsl_matrix_free(cov);
  gsl_vector_free(z);
  gsl_multifit_nlinear_free(w);

  // The runs at the fitted values (the workspace's last evaluation may be a trial point).
  std::vector<int> ok;
  const std::vector<Responses> fitted = predict(factory, runs, o, values, ok);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (!ok[i]) throw std::runtime_error(fmt::format("fit: test {} fails at the fitted parameters", runs[i].test));
    result.runs.push_back({runs[i], fitted[i][0], fitted[i][1], fitted[i][2]});
  }
  return result;
}

CrossValidation cross_validate(const std::vector<ReferenceRun>& runs, const FitOptions& o, int folds) {
  const std::size_t n = runs.size();
  if (folds < 2 || static_cast<std::size_t>(folds) > n) {
    throw InputError(fmt::format("cv: {} folds for {} runs; allowed 2 to {}", folds, n, n));
  }
  const std::size_t smallest_train = n - (n + static_cast<std::size_t>(folds) - 1) / static_cast<std::size_t>(folds);
  const std::size_t nr = std::max<std::size_t>(1, o.responses.size());
  if (nr * smallest_train <= o.parameters.size()) {
    throw InputError(fmt::format("cv: {} folds leave {} runs to fit ({} residuals), not more than the {} parameters",
                                 folds, smallest_train, nr * smallest_train, o.parameters.size()));
  }
  CrossValidation cv;
  cv.folds = folds;
  cv.scheme = static_cast<std::size_t>(folds) == n ? "leave-one-out" : fmt::format("{}-fold", folds);
  cv.predictions.assign(n, {NAN, NAN, NAN});
  const RunFactory factory(fit_start(o.base));
  for (int f = 0; f < folds; ++f) {
    std::vector<ReferenceRun> train;
    std::vector<std::size_t> held;
    for (std::size_t i = 0; i < n; ++i) {
      if (static_cast<int>(i % static_cast<std::size_t>(folds)) == f) held.push_back(i);
      else train.push_back(runs[i]);
    }
    try {
      const FitResult r = fit_reference(train, o);
      std::vector<double> values;
      for (const auto& p : r.parameters) values.push_back(p.value);
      std::vector<ReferenceRun> held_runs;
      for (std::size_t i : held) held_runs.push_back(runs[i]);
      std::vector<int> ok;
      const std::vector<Responses> predicted = predict(factory, held_runs, o, values, ok);
      for (std::size_t h = 0; h < held.size(); ++h) {
        if (!ok[h]) throw std::runtime_error("a held-out run fails at the fold's parameters");
        cv.predictions[held[h]] = predicted[h];
      }
    } catch (const std::exception&) {
      ++cv.failed_fits;  // its runs stay NaN and are not counted
    }
  }
  const char* names[3] = {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"};
  double ReferenceRun::*refs[3] = {&ReferenceRun::seeding_intensity_mm, &ReferenceRun::vertical_force_N,
                                   &ReferenceRun::max_amplitude_mm};
  for (std::size_t k = 0; k < 3; ++k) {
    PredictionError e;
    e.response = names[k];
    double sa = 0.0, s2 = 0.0, sb = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double ref = runs[i].*refs[k], pred = cv.predictions[i][k];
      if (!std::isfinite(ref) || !std::isfinite(pred)) continue;
      ++e.n;
      sa += std::abs(pred - ref);
      s2 += (pred - ref) * (pred - ref);
      sb += pred - ref;
    }
    if (e.n > 0) {
      const double m = static_cast<double>(e.n);
      e.mae = sa / m;
      e.rmse = std::sqrt(s2 / m);
      e.bias = sb / m;
    }
    cv.errors.push_back(e);
  }
  return cv;
}

std::string run_fit(const FitOptions& o) {
  // Every option checked before the first run and before anything is written.
  const std::string from_table = "fit takes each run's {} from the reference table";
  refuse_options(o.base, {{"--velocity", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--velocity-kmh", fmt::format(fmt::runtime(from_table), "velocity")},
                          {"--ssc", fmt::format(fmt::runtime(from_table), "SSC")},
                          {"--cone-index", fmt::format(fmt::runtime(from_table), "cone index") +
                                               " (--soil chooses the card it scales)"}});
  std::vector<std::string> problems;
  if (o.jobs < 0 || o.jobs > 4096) problems.push_back(fmt::format("jobs: must be in [0, 4096], 0 = all cores (got {})", o.jobs));
  if (o.max_iterations < 1 || o.max_iterations > 1000)
    problems.push_back(fmt::format("max-iterations: must be in [1, 1000] (got {})", o.max_iterations));
  if (auto p = replicates_problem(o.replicates, o.base.settings, "replicates"); !p.empty()) problems.push_back(p);
  if (!problems.empty()) throw InputError(fmt::format("{}", fmt::join(problems, "\n")));
  (void)resolve_run_base(fit_start(o.base));
  const auto runs = read_reference_runs(o.reference);
  for (int k : o.cross_validation) {
    if (k == 1 || k < 0 || static_cast<std::size_t>(k) > runs.size())
      throw InputError(fmt::format("cv: '{}' folds; allowed loo, or 2 to {} (the runs of {})", k, runs.size(),
                                   o.reference.string()));
  }
  (void)fitted_responses(runs, o);
  check_output_directory(o.out_dir);

  // The bar counts fits: the fit itself, then one per fold of each cross-validation.
  std::size_t fits = 1, fits_done = 0;
  for (int k : o.cross_validation) fits += k == 0 ? runs.size() : static_cast<std::size_t>(k);
  ProgressBar bar("ntsu fit", o.progress);
  long evaluations = 0;
  std::string stage = "the fit";
  FitOptions run_options = o;
  if (bar.enabled()) {
    run_options.on_evaluation = [&] {
      ++evaluations;
      bar.update(static_cast<double>(fits_done) / static_cast<double>(fits),
                 fmt::format("{}, fit {} of {}, {} evaluations of {} runs", stage, fits_done + 1, fits, evaluations,
                             runs.size() * static_cast<std::size_t>(o.replicates)));
    };
  }
  const FitResult r = fit_reference(runs, run_options);
  ++fits_done;
  std::vector<CrossValidation> cvs;
  for (int k : o.cross_validation) {
    const int folds = k == 0 ? static_cast<int>(runs.size()) : k;
    stage = k == 0 ? "leave-one-out" : fmt::format("{}-fold", k);
    cvs.push_back(cross_validate(runs, run_options, folds));
    fits_done += static_cast<std::size_t>(folds);
  }
  bar.update(1.0, fmt::format("{} fits, {} evaluations", fits, evaluations));
  bar.finish();

  std::vector<std::string> terms;
  for (std::size_t k = 0; k < r.responses.size(); ++k)
    terms.push_back(fmt::format("(({} sim - ref) / {:.4g} {})^2", r.responses[k], r.scales[k],
                                response_def(r.responses[k]).unit));
  const std::uint64_t seed = o.base.settings.seed;
  const std::string seeds =
      o.replicates > 1
          ? fmt::format("each run's responses are its means over {} seeds, {}-{} (the same for every run)",
                        o.replicates, seed, seed + static_cast<std::uint64_t>(o.replicates) - 1)
          : fmt::format("each run on seed {} (one draw of the random fields; --replicates R fits the mean over R)",
                        seed);
  std::string txt = fmt::format(
      "ntsu {} fit: {} reference runs from {}\n"
      "{}\n"
      "objective: sum of {} (scales: pure-error sd of the replicated runs)\n"
      "chi2 {:.6g} -> {:.6g} after {} iterations, {} evaluations ({})\n\n"
      "{:<40} {:>12} {:>12} {:>12} {:>26}\n",
      ntsu_version(), runs.size(), o.reference.string(), seeds, fmt::join(terms, " + "), r.chi2_initial, r.chi2,
      r.iterations, r.evaluations, r.stop_reason, "parameter", "initial", "fitted", "std error",
      "95% confidence interval");
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "fit";
  j["reference"] = o.reference.string();
  j["inputs"] = settings_json(o.base.settings);
  j["seed"] = seed;
  j["replicates"] = o.replicates;
  j["seeds"] = {seed, seed + static_cast<std::uint64_t>(o.replicates) - 1};
  j["responses"] = r.responses;
  for (std::size_t k = 0; k < r.responses.size(); ++k) j["objective_scales"][r.responses[k]] = r.scales[k];
  j["chi2_initial"] = r.chi2_initial;
  j["chi2"] = r.chi2;
  j["iterations"] = r.iterations;
  j["evaluations"] = r.evaluations;
  j["stop_reason"] = r.stop_reason;
  for (const auto& p : r.parameters) {
    if (p.identified) {
      txt += fmt::format("{:<40} {:>12.6g} {:>12.6g} {:>12.4g} [{:>11.6g}, {:>11.6g}]\n", p.key, p.initial,
                         p.value, p.std_error, p.ci95_low, p.ci95_high);
    } else {
      txt += fmt::format("{:<40} {:>12.6g} {:>12.6g}   not identified: no run responds to it at the fitted "
                         "point (other values fit as well)\n",
                         p.key, p.initial, p.value);
    }
    j["parameters"].push_back({{"key", p.key}, {"initial", p.initial}, {"value", p.value},
                               {"identified", p.identified},
                               {"std_error", p.identified ? Json(p.std_error) : Json()},
                               {"ci95", p.identified ? Json::array({p.ci95_low, p.ci95_high}) : Json()}});
  }
  txt += fmt::format("\n{:>4} {:>6} {:>5} {:>6} | {:>8} {:>8} {:>7} | {:>8} {:>8} {:>7}\n", "test", "v", "SSC",
                     "CI", "Y1 ref", "Y1 sim", "diff", "Y2 ref", "Y2 sim", "diff");
  for (const auto& run : r.runs) {
    const auto& ref = run.reference;
    txt += fmt::format("{:>4} {:>6.2f} {:>5.0f} {:>6.2f} | {:>8.2f} {:>8.2f} {:>+7.2f} | {:>8.1f} {:>8.1f} {:>+7.1f}\n",
                       ref.test, ref.velocity_m_per_s, ref.ssc_N_per_mm, ref.cone_index_MPa,
                       ref.seeding_intensity_mm, run.seeding_intensity_mm,
                       run.seeding_intensity_mm - ref.seeding_intensity_mm, ref.vertical_force_N,
                       run.vertical_force_N, run.vertical_force_N - ref.vertical_force_N);
    j["runs"].push_back({{"test", ref.test}, {"working_velocity_m_per_s", ref.velocity_m_per_s},
                         {"spring_stiffness_N_per_mm", ref.ssc_N_per_mm}, {"cone_index_MPa", ref.cone_index_MPa},
                         {"seeding_intensity_mm_ref", ref.seeding_intensity_mm},
                         {"seeding_intensity_mm", run.seeding_intensity_mm},
                         {"vertical_force_N_ref", ref.vertical_force_N}, {"vertical_force_N", run.vertical_force_N},
                         {"max_amplitude_mm_ref", ref.max_amplitude_mm}, {"max_amplitude_mm", run.max_amplitude_mm}});
  }

  // Prediction errors on runs the fit did not see.
  for (const CrossValidation& cv : cvs) {
    txt += fmt::format("\ncross-validation, {} ({} refits{}): prediction error on the held-out runs\n", cv.scheme,
                       cv.folds, cv.failed_fits ? fmt::format(", {} failed", cv.failed_fits) : std::string());
    txt += fmt::format("  {:<22} {:>4} {:>10} {:>10} {:>10}\n", "response", "n", "MAE", "RMSE", "bias");
    Json jc;
    jc["scheme"] = cv.scheme;
    jc["folds"] = cv.folds;
    jc["failed_fits"] = cv.failed_fits;
    for (const auto& e : cv.errors) {
      txt += fmt::format("  {:<22} {:>4} {:>10.4g} {:>10.4g} {:>+10.4g}{}\n", e.response, e.n, e.mae, e.rmse, e.bias,
                         std::find(r.responses.begin(), r.responses.end(), e.response) == r.responses.end()
                             ? "  (not fitted)"
                             : "");
      jc["errors"][e.response] = {{"n", e.n}, {"mae", e.mae}, {"rmse", e.rmse}, {"bias", e.bias}};
    }
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const auto& p = cv.predictions[i];
      jc["predictions"].push_back({{"test", runs[i].test},
                                   {"seeding_intensity_mm", std::isfinite(p[0]) ? Json(p[0]) : Json()},
                                   {"vertical_force_N", std::isfinite(p[1]) ? Json(p[1]) : Json()},
                                   {"max_amplitude_mm", std::isfinite(p[2]) ? Json(p[2]) : Json()}});
    }
    j["cross_validation"].push_back(jc);
  }

  // Calibrated cards: the fitted soil keys into each shipped soil card, unit keys into the unit.
  std::vector<std::pair<std::string, std::string>> files{{"fit.txt", txt}, {"fit.json", j.dump(2) + "\n"}};
  std::string provenance = fmt::format(
      "calibrated by ntsu {} fit on {} ({} runs, {}):", ntsu_version(), o.reference.filename().string(), runs.size(),
      o.replicates > 1 ? fmt::format("each the mean over seeds {}-{}", seed, seed + static_cast<std::uint64_t>(o.replicates) - 1)
                       : fmt::format("seed {}", seed));
  for (const auto& p : r.parameters) {
    provenance += p.identified ? fmt::format(" {} = {:.6g} +- {:.3g} (95%);", p.key, p.value, p.ci95_high - p.value)
                               : fmt::format(" {} = {:.6g} (not identified: no run responds to it);", p.key, p.value);
  }
  bool any_soil = false, any_unit = false;
  for (const auto& p : r.parameters) (is_unit_key(p.key) ? any_unit : any_soil) = true;
  if (any_soil && !o.base.soil_card) {
    for (const auto& s : field_data::builtin_soils(field_data::CardSet::uncalibrated)) {
      std::string text(s.text);
      for (const auto& p : r.parameters) {
        if (!is_unit_key(p.key)) text = field_data::set_card_value(text, p.key, p.value, fitted_note(p));
      }
      const auto card = field_data::parse_soil_card(text, std::string(s.file));
      for (const char quote : {'"', '\''}) {  // either TOML string style
        const std::string status_line = "status = " + std::string(1, quote) + card.status + quote;
        const auto at = text.find(status_line);
        if (at != std::string::npos) text.replace(at, status_line.size(), "status = \"calibrated\"");
      }
      const std::string prov_line = "provenance = ";
      const auto pa = text.find(prov_line);
      if (pa != std::string::npos) {
        const auto end = text.find('\n', pa);
        text.replace(pa, end - pa, "provenance = " + std::string(toml_quote(card.provenance + "; " + provenance)));
      }
      text = "# CALIBRATED card written by ntsu fit. The comments below are those of the card it\n"
             "# started from (" + std::string(s.file) + "); the fitted values and their provenance\n"
             "# are in [soil] status and provenance.\n" + text;
      files.emplace_back(std::filesystem::path(s.file).filename().string(), text);
    }
  }
  if (any_unit) {
    std::string text = o.base.unit_card ? field_data::read_text_file(*o.base.unit_card, "unit card")
                                        : std::string(field_data::builtin_unit_card_text(field_data::CardSet::uncalibrated));
    for (const auto& p : r.parameters) {
      if (is_unit_key(p.key)) text = field_data::set_card_value(text, p.key, p.value, fitted_note(p));
    }
    text = "# CALIBRATED unit card written by ntsu fit (" + provenance + ").\n"
           "# The comments below are those of the card it started from.\n" + text;
    files.emplace_back("unit.toml", text);
  }
  write_files_atomically(o.out_dir, files);
  txt += "\nwrote " + o.out_dir.string() + "/{fit.txt,fit.json";
  for (std::size_t i = 2; i < files.size(); ++i) txt += "," + files[i].first;
  txt += "}\n";
  return txt;
}

TableComparison compare_tables(const Table& reference, const Table& results, const ComparisonSides& sides) {
  // the reference's runs and factor settings (every cell a number)
  const std::vector<double> ref_test = reference.numeric("test");
  struct FactorColumn {
    const char* name;    ///< in the text and JSON
    const char* column;  ///< of the reference table
    std::vector<double> values;
  };
  std::vector<FactorColumn> factors = {{"velocity", "working_velocity_m_per_s", {}},
                                       {"ssc", "spring_stiffness_N_per_mm", {}},
                                       {"cone_index", "cone_index_MPa", {}}};
  for (auto& f : factors) f.values = reference.numeric(f.column);
  const std::vector<double> res_test = results.numeric("test");

  // join by test number
  std::map<long, std::size_t> row_of;
  for (std::size_t i = 0; i < res_test.size(); ++i) row_of[std::lround(res_test[i])] = i;
  std::vector<std::size_t> ref_rows, res_rows;
  for (std::size_t i = 0; i < ref_test.size(); ++i) {
    if (auto it = row_of.find(std::lround(ref_test[i])); it != row_of.end()) {
      ref_rows.push_back(i);
      res_rows.push_back(it->second);
    }
  }
  if (ref_rows.size() < sides.min_matched) {
    throw InputError(fmt::format("{}: only {} test numbers of {} appear in it (at least {} needed)", results.source(),
                                 ref_rows.size(), reference.source(), sides.min_matched));
  }

  // responses: every metric that both tables have, in metrics_json's order
  TableComparison out;
  for (const std::string& m : metric_names()) {
    if (!reference.has_column(m) || !results.has_column(m)) continue;
    const std::vector<double> rv = reference.numeric_or_empty(m), sv = results.numeric_or_empty(m);
    ResponseComparison c;
    c.name = m;
    for (std::size_t k = 0; k < ref_rows.size(); ++k) {
      const double a = rv[ref_rows[k]], b = sv[res_rows[k]];
      if (!std::isfinite(a) || !std::isfinite(b)) continue;
      c.tests.push_back(static_cast<int>(std::lround(ref_test[ref_rows[k]])));
      c.reference.push_back(a);
      c.results.push_back(b);
      c.factor_values.push_back({factors[0].values[ref_rows[k]], factors[1].values[ref_rows[k]],
                                 factors[2].values[ref_rows[k]]});
    }
    c.n = c.reference.size();
    if (c.n < sides.min_matched) continue;
    const double ma = mean(c.reference), mb = mean(c.results);
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t k = 0; k < c.n; ++k) {
      const double d = c.results[k] - c.reference[k];
      c.mae += std::abs(d);
      c.bias += d;
      c.max_abs_difference = std::max(c.max_abs_difference, std::abs(d));
      sab += (c.reference[k] - ma) * (c.results[k] - mb);
      saa += (c.reference[k] - ma) * (c.reference[k] - ma);
      sbb += (c.results[k] - mb) * (c.results[k] - mb);
    }
    c.mae /= static_cast<double>(c.n);
    c.bias /= static_cast<double>(c.n);
    c.correlation = saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
    // main effects: mean at the factor's high level minus mean at its low level
    for (std::size_t fi = 0; fi < factors.size(); ++fi) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const auto& x : c.factor_values) {
        lo = std::min(lo, x[fi]);
        hi = std::max(hi, x[fi]);
      }
      if (!(hi > lo)) continue;
      std::vector<double> ref_lo, ref_hi, res_lo, res_hi;
      for (std::size_t k = 0; k < c.n; ++k) {
        if (c.factor_values[k][fi] == lo) {
          ref_lo.push_back(c.reference[k]);
          res_lo.push_back(c.results[k]);
        }
        if (c.factor_values[k][fi] == hi) {
          ref_hi.push_back(c.reference[k]);
          res_hi.push_back(c.results[k]);
        }
      }
      const double er = mean(ref_hi) - mean(ref_lo), es = mean(res_hi) - mean(res_lo);
      c.main_effects.push_back({factors[fi].name, er, es, (er > 0) == (es > 0)});
    }
    out.responses.push_back(std::move(c));
  }

  // the report
  const std::string& rl = sides.reference;
  const std::string& sl = sides.results;
  out.text = fmt::format("{} runs matched by test number ({} vs {})\n", ref_rows.size(), results.source(),
                         reference.source());
  Json& j = out.json;
  j["reference"] = reference.source();
  j["results"] = results.source();
  j["labels"] = {{"reference", rl}, {"results", sl}};
  j["matched_runs"] = ref_rows.size();
  for (const ResponseComparison& c : out.responses) {
    out.text += fmt::format("\n{}: MAE {:.4g}, bias {:+.4g}, correlation {} (n = {})\n", c.name, c.mae, c.bias,
                            std::isfinite(c.correlation) ? fmt::format("{:.3f}", c.correlation) : "-", c.n);
    Json jr{{"mae", c.mae},
            {"bias", c.bias},
            {"max_abs_difference", c.max_abs_difference},
            {"correlation", std::isfinite(c.correlation) ? Json(c.correlation) : Json(nullptr)},
            {"n", c.n}};
    for (const EffectSign& e : c.main_effects) {
      out.text += fmt::format("  main effect of {:<10} (high - low): {} {:+.4g}, {} {:+.4g}: sign {}\n", e.factor, rl,
                              e.reference, sl, e.results, e.sign_agrees ? "agrees" : "DIFFERS");
      jr["main_effects"][e.factor] = {{rl, e.reference}, {sl, e.results}, {"sign_agrees", e.sign_agrees}};
    }
    j["responses"][c.name] = jr;
  }
  // per run: the study's three responses in the text, every compared response in the JSON
  const std::vector<std::string> study = {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"};
  out.text += fmt::format("\n{:>4} {:>6} {:>5} {:>6}", "test", "v", "SSC", "CI");
  for (const std::string& m : study) {
    if (reference.has_column(m) && results.has_column(m)) out.text += fmt::format(" | {:>22}", m + " " + rl.substr(0, 3) + "/" + sl.substr(0, 3));
  }
  out.text += "\n";
  j["runs"] = Json::array();
  // every compared column parsed once (not once per run)
  std::vector<std::pair<std::string, std::pair<std::vector<double>, std::vector<double>>>> columns;
  for (const std::string& m : metric_names()) {
    if (reference.has_column(m) && results.has_column(m))
      columns.push_back({m, {reference.numeric_or_empty(m), results.numeric_or_empty(m)}});
  }
  for (std::size_t k = 0; k < ref_rows.size(); ++k) {
    const std::size_t i = ref_rows[k];
    out.text += fmt::format("{:>4} {:>6.2f} {:>5.0f} {:>6.2f}", std::lround(ref_test[i]), factors[0].values[i],
                            factors[1].values[i], factors[2].values[i]);
    Json row{{"test", std::lround(ref_test[i])}};
    for (const auto& [m, values] : columns) {
      const double a = values.first[i], b = values.second[res_rows[k]];
      const auto cell = [](double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); };
      row[m + "_" + rl] = cell(a);
      row[m] = cell(b);
      if (std::find(study.begin(), study.end(), m) != study.end()) {
        const auto num = [](double x) { return std::isfinite(x) ? fmt::format("{:.4g}", x) : std::string("-"); };
        out.text += fmt::format(" | {:>10} {:>11}", num(a), num(b));
      }
    }
    out.text += "\n";
    j["runs"].push_back(row);
  }
  return out;
}

std::string run_compare(const CompareOptions& o) {
  const Table ref = Table::read_csv(o.reference);
  const Table res = Table::read_csv(o.results);
  if (!o.out_dir.empty()) check_output_directory(o.out_dir);
  TableComparison c = compare_tables(ref, res, ComparisonSides{"reference", "simulated", 2});
  const std::string txt = fmt::format("ntsu {} compare: ", ntsu_version()) + c.text;
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "compare";
  for (auto& [k, v] : c.json.items()) j[k] = v;
  if (!o.out_dir.empty()) write_files_atomically(o.out_dir, {{"compare.txt", txt}, {"compare.json", j.dump(2) + "\n"}});
  return txt;
}

std::string run_optimize(const OptimizeOptions& o) {
  const std::string searched = "optimize searches the {} within --{}-bounds";
  refuse_options(o.base, {{"--velocity", fmt::format(fmt::runtime(searched), "velocity", "velocity")},
                          {"--velocity-kmh", fmt::format(fmt::runtime(searched), "velocity", "velocity")},
                          {"--ssc", fmt::format(fmt::runtime(searched), "SSC", "ssc")}});
  std::vector<std::string> problems;
  if (o.jobs < 0 || o.jobs > 4096) problems.push_back(fmt::format("jobs: must be in [0, 4096], 0 = all cores (got {})", o.jobs));
  if (o.refinements < 0 || o.refinements > 10)
    problems.push_back(fmt::format("refinements: must be in [0, 10] (got {})", o.refinements));
  if (!(o.velocity_min_m_per_s < o.velocity_max_m_per_s)) {
    problems.push_back(fmt::format("bounds: velocity low {} must be below high {} m/s", o.velocity_min_m_per_s, o.velocity_max_m_per_s));
  }
  if (!(o.ssc_min_N_per_mm < o.ssc_max_N_per_mm)) {
    problems.push_back(fmt::format("bounds: SSC low {} must be below high {} N/mm", o.ssc_min_N_per_mm, o.ssc_max_N_per_mm));
  }
  if (o.velocity_min_m_per_s < 0.1 || o.velocity_max_m_per_s > 10.0) problems.push_back("bounds: velocity must lie in [0.1, 10] m/s");
  if (o.ssc_min_N_per_mm < 0.0 || o.ssc_max_N_per_mm > 1000.0) problems.push_back("bounds: SSC must lie in [0, 1000] N/mm");
  if (o.grid < 3 || o.grid > 50) problems.push_back(fmt::format("grid: must be in [3, 50] (got {})", o.grid));
  if (auto p = cone_index_problem(o.cone_index_MPa, "cone-index"); !p.empty()) problems.push_back(p);
  if (!problems.empty()) throw InputError(join_lines(problems));
  const RunFactory factory(o.base);  // resolves and checks the run options
  if (!o.out_dir.empty()) check_output_directory(o.out_dir);
  struct Point {
    double v, ssc;
    RunMetrics m;
    bool ok;
    std::string error;
  };
  std::vector<Point> all;
  double vlo = o.velocity_min_m_per_s, vhi = o.velocity_max_m_per_s, slo = o.ssc_min_N_per_mm, shi = o.ssc_max_N_per_mm;
  const Point* best = nullptr;
  for (int level = 0; level <= o.refinements; ++level) {
    std::vector<Point> pts;
    for (int a = 0; a < o.grid; ++a) {
      for (int b = 0; b < o.grid; ++b) {
        const double v = vlo + (vhi - vlo) * a / (o.grid - 1), s = slo + (shi - slo) * b / (o.grid - 1);
        pts.push_back({v, s, {}, false, {}});
      }
    }
    parallel_for(pts.size(), o.jobs, [&](std::size_t i) {
      try {
        pts[i].m = factory.run(pts[i].v, pts[i].ssc, o.cone_index_MPa, {}, {});
        pts[i].ok = true;
      } catch (const std::exception& e) {
        pts[i].error = e.what();
      }
    });
    all.insert(all.end(), pts.begin(), pts.end());
    best = nullptr;
    for (std::size_t i = 0; i < all.size(); ++i) {
      const Point& p = all[i];
      if (!p.ok || p.m.furrow_depth_mm < o.min_depth_mm) continue;
      if (!best || p.m.max_amplitude_mm < best->m.max_amplitude_mm) best = &all[i];
    }
    if (!best) break;
    const double dv = (vhi - vlo) / (o.grid - 1), ds = (shi - slo) / (o.grid - 1);
    vlo = std::max(o.velocity_min_m_per_s, best->v - dv);
    vhi = std::min(o.velocity_max_m_per_s, best->v + dv);
    slo = std::max(o.ssc_min_N_per_mm, best->ssc - ds);
    shi = std::min(o.ssc_max_N_per_mm, best->ssc + ds);
  }
  std::string txt = fmt::format(
      "ntsu {} optimize: minimize max_amplitude_mm at CI {:.3g} MPa subject to furrow_depth_mm >= {:.3g}, "
      "velocity {:.3g}-{:.3g} m/s, SSC {:.3g}-{:.3g} N/mm; {} runs ({} x {} grid, {} refinements)\n",
      ntsu_version(), o.cone_index_MPa, o.min_depth_mm, o.velocity_min_m_per_s, o.velocity_max_m_per_s,
      o.ssc_min_N_per_mm, o.ssc_max_N_per_mm, all.size(), o.grid, o.grid, o.refinements);
  Json j;
  j["ntsu_version"] = ntsu_version();
  j["command"] = "optimize";
  j["inputs"] = settings_json(o.base.settings);
  j["seed"] = o.base.settings.seed;
  j["cone_index_MPa"] = o.cone_index_MPa;
  j["min_depth_mm"] = o.min_depth_mm;
  if (best) {
    txt += fmt::format("optimum: velocity {:.4g} m/s, SSC {:.4g} N/mm: max amplitude {:.4g} mm at {:.3g} Hz, "
                       "furrow depth {:.4g} mm, seeding intensity {:.4g} mm\n",
                       best->v, best->ssc, best->m.max_amplitude_mm, best->m.main_frequency_Hz,
                       best->m.furrow_depth_mm, best->m.seeding_intensity_mm);
    j["optimum"] = {{"velocity_m_per_s", best->v}, {"ssc_N_per_mm", best->ssc}, {"metrics", metrics_json(best->m)}};
  } else {
    txt += "no feasible point: no run keeps the furrow depth at the target within the bounds\n";
    j["optimum"] = nullptr;
  }
  txt += fmt::format("\n{:>8} {:>8} {:>10} {:>10} {:>9}\n", "v_m_s", "SSC", "ampl_mm", "depth_mm", "feasible");
  for (const auto& p : all) {
    if (p.ok) {
      txt += fmt::format("{:>8.4g} {:>8.4g} {:>10.4g} {:>10.4g} {:>9}\n", p.v, p.ssc, p.m.max_amplitude_mm,
                         p.m.furrow_depth_mm, p.m.furrow_depth_mm >= o.min_depth_mm ? "yes" : "no");
      j["runs"].push_back({{"velocity_m_per_s", p.v}, {"ssc_N_per_mm", p.ssc}, {"max_amplitude_mm", p.m.max_amplitude_mm},
                           {"furrow_depth_mm", p.m.furrow_depth_mm}, {"status", "ok"}});
    } else {
      txt += fmt::format("{:>8.4g} {:>8.4g} failed: {}\n", p.v, p.ssc, p.error);
      j["runs"].push_back({{"velocity_m_per_s", p.v}, {"ssc_N_per_mm", p.ssc}, {"status", "failed"}, {"error", p.error}});
    }
  }
  if (!o.out_dir.empty()) write_files_atomically(o.out_dir, {{"optimize.txt", txt}, {"optimize.json", j.dump(2) + "\n"}});
  return txt;
}

std::string doe_response_surfaces(const DoeReport& report, const std::filesystem::path& dir) {
  const char* responses[] = {"seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"};
  std::vector<std::size_t> numeric_factors;
  for (std::size_t f = 0; f < report.design.factors.size(); ++f) {
    if (!report.design.factors[f].text_levels()) numeric_factors.push_back(f);
  }
  if (numeric_factors.empty()) return "response surface: no numeric factor\n";
  // A table of the ok rows only (failed runs have no metrics); with replicates, of the rows with
  // any ok replicate: their means, counts and sds, which fit_rsm uses as pure error.
  const bool replicated = report.replicates > 1;
  std::string csv = "test";
  for (std::size_t f : numeric_factors) csv += "," + report.design.factors[f].name;
  for (const char* r : responses) csv += std::string(",") + r;
  if (replicated) {
    csv += std::string(",") + kReplicatesColumn;
    for (const char* r : responses) csv += std::string(",") + r + "_sd";
  }
  csv += "\n";
  std::size_t ok = 0;
  for (const DoeRow& row : report.rows) {
    if (row.status != "ok" && row.status != "partial") continue;
    ++ok;
    csv += std::to_string(row.test);
    for (std::size_t f : numeric_factors) csv += fmt::format(",{:.17g}", std::get<double>(row.values[f]));
    for (const char* r : responses) csv += fmt::format(",{:.17g}", row.metrics[r].get<double>());
    if (replicated) {
      csv += fmt::format(",{}", row.replicates_ok);
      for (const char* r : responses) {
        const Json& sd = row.statistics[r]["std"];
        csv += sd.is_null() ? std::string(",") : fmt::format(",{:.17g}", sd.get<double>());
      }
    }
    csv += "\n";
  }
  RsmSpec spec;
  for (std::size_t f : numeric_factors) spec.factors.push_back(report.design.factors[f].name);
  spec.responses.assign(std::begin(responses), std::end(responses));
  try {
    const Table table = Table::parse_csv(csv, (dir / "results.csv").string() + fmt::format(" ({} ok runs)", ok));
    const RsmStudy study = fit_rsm(table, spec);
    const std::string txt = rsm_text(study);
    write_files_atomically(dir, {{"rsm.txt", txt}, {"rsm.json", rsm_json(study, "ntsu " + ntsu_version()).dump(2) + "\n"}});
    return txt;
  } catch (const std::exception& e) {
    return std::string("response surface not fitted: ") + e.what() + "\n";
  }
}

}  // namespace ntsu::studies
