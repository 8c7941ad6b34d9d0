#include "ntsu/rsm/rsm.hpp"

#include "ntsu/join.hpp"
#include "ntsu/field_data/files.hpp"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_vector.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>

namespace ntsu::studies {

namespace {

// Relative residual norm below which a model column counts as a combination of the columns
// before it (aliased), and the leverage gap below which a run counts as h_ii = 1.
constexpr double kAliasTolerance = 1e-8;
constexpr double kLeverageOneTolerance = 1e-10;

// ---- GSL owners ---------------------------------------------------------------------------

struct MatrixFree {
  void operator()(gsl_matrix* m) const { gsl_matrix_free(m); }
};
struct VectorFree {
  void operator()(gsl_vector* v) const { gsl_vector_free(v); }
};
using Matrix = std::unique_ptr<gsl_matrix, MatrixFree>;
using Vector = std::unique_ptr<gsl_vector, VectorFree>;

Matrix make_matrix(std::size_t rows, std::size_t cols) {
  return Matrix(gsl_matrix_calloc(rows, cols));
}
Vector make_vector(std::size_t n) { return Vector(gsl_vector_calloc(n)); }

void check(int status, const char* what) {
  if (status != 0) throw RsmError(fmt::format("GSL {} failed: {}", what, gsl_strerror(status)));
}

// ---- small helpers ------------------------------------------------------------------------

std::optional<double> ratio(double num, double den) {
  if (den == 0.0 || !std::isfinite(num / den)) return std::nullopt;
  return num / den;
}

double term_value(const ModelTerm& t, const std::vector<double>& x) {
  switch (t.kind) {
    case TermKind::intercept:
      return 1.0;
    case TermKind::linear:
      return x[t.i];
    case TermKind::interaction:
      return x[t.i] * x[t.j];
    case TermKind::square:
      return x[t.i] * x[t.i];
  }
  return 0.0;
}

bool term_contains(const ModelTerm& t, std::size_t factor) {
  switch (t.kind) {
    case TermKind::intercept:
      return false;
    case TermKind::linear:
    case TermKind::square:
      return t.i == factor;
    case TermKind::interaction:
      return t.i == factor || t.j == factor;
  }
  return false;
}

/// Index in the full quadratic_terms(k) list of the term of that kind and factors.
std::size_t term_index(std::size_t k, TermKind kind, std::size_t i, std::size_t j) {
  switch (kind) {
    case TermKind::intercept:
      return 0;
    case TermKind::linear:
      return 1 + i;
    case TermKind::interaction: {
      std::size_t index = 1 + k;
      for (std::size_t a = 0; a < i; ++a) index += k - 1 - a;
      return index + (j - i - 1);
    }
    case TermKind::square:
      return 1 + k + k * (k - 1) / 2 + i;
  }
  return 0;
}

AnovaRow make_row(std::string source, double ss, std::size_t df, std::optional<double> mse,
                  std::size_t df_error) {
  AnovaRow row;
  row.source = std::move(source);
  row.sum_of_squares = ss;
  row.df = df;
  if (df > 0) row.mean_square = ss / static_cast<double>(df);
  if (row.mean_square && mse) {
    row.F = ratio(*row.mean_square, *mse);
    if (row.F) {
      row.p = gsl_cdf_fdist_Q(*row.F, static_cast<double>(df), static_cast<double>(df_error));
    }
  }
  return row;
}

/// One response on coded factors.
struct FitInput {
  std::string response;
  std::vector<std::string> factor_names;
  std::vector<FactorCoding> coding;
  std::vector<std::vector<double>> natural;  ///< [run][factor]
  std::vector<std::vector<double>> coded;    ///< [run][factor]
  std::vector<double> y;
  /// Per run: the number of observations its y is the mean of (1 unless replicated), and their
  /// sum of squares about it, (R - 1) s^2 (0 unless replicated).
  std::vector<double> weight, within_ss;
};

ResponseSurface fit_response(const FitInput& in) {
  const std::size_t n = in.y.size();
  const std::size_t k = in.factor_names.size();
  // A run that is the mean of w observations: the fit on the observations is the least squares
  // of the runs weighted by w (rows scaled by sqrt(w)); the observations' scatter about their
  // mean, within_ss, adds to every sum of squares about a fitted or group value.
  std::size_t obs = 0;
  std::vector<double> sqrt_w(n);
  for (std::size_t r = 0; r < n; ++r) {
    obs += static_cast<std::size_t>(in.weight[r]);
    sqrt_w[r] = std::sqrt(in.weight[r]);
  }
  ResponseSurface s;
  s.response = in.response;
  s.runs = n;
  s.observations = obs;
  s.terms = quadratic_terms(k);
  const std::size_t p_full = s.terms.size();

  // -- aliased terms: Gram-Schmidt in model order (twice, for orthogonality in floating point)
  std::vector<std::vector<double>> basis;
  for (std::size_t t = 0; t < p_full; ++t) {
    std::vector<double> col(n);
    for (std::size_t r = 0; r < n; ++r) col[r] = term_value(s.terms[t], in.coded[r]) * sqrt_w[r];
    const double norm0 = std::sqrt(std::inner_product(col.begin(), col.end(), col.begin(), 0.0));
    std::vector<double> v = col;
    for (int pass = 0; pass < 2; ++pass) {
      for (const auto& q : basis) {
        const double d = std::inner_product(q.begin(), q.end(), v.begin(), 0.0);
        for (std::size_t r = 0; r < n; ++r) v[r] -= d * q[r];
      }
    }
    const double norm = std::sqrt(std::inner_product(v.begin(), v.end(), v.begin(), 0.0));
    if (norm0 == 0.0 || norm <= kAliasTolerance * norm0) {
      s.aliased_terms.push_back(s.terms[t].label);
      continue;
    }
    for (double& e : v) e /= norm;
    basis.push_back(std::move(v));
    s.kept_terms.push_back(t);
  }
  const std::size_t p = s.kept_terms.size();
  if (obs < p + 2) {
    throw RsmError(fmt::format(
        "response '{}': {} {} for {} model terms ({} estimable{}): {} residual degrees of "
        "freedom, at least 2 are needed (more runs or fewer factors)",
        in.response, obs, obs == n ? "runs" : "observations", p_full, p,
        s.aliased_terms.empty() ? "" : fmt::format(", {} aliased", s.aliased_terms.size()),
        obs >= p ? obs - p : 0));
  }
  const std::size_t df_error = obs - p;

  // -- least squares on the kept terms: X = QR
  Matrix X = make_matrix(n, p);
  Vector y = make_vector(n);
  for (std::size_t r = 0; r < n; ++r) {
    gsl_vector_set(y.get(), r, in.y[r] * sqrt_w[r]);
    for (std::size_t c = 0; c < p; ++c) {
      gsl_matrix_set(X.get(), r, c, term_value(s.terms[s.kept_terms[c]], in.coded[r]) * sqrt_w[r]);
    }
  }
  Vector tau = make_vector(p);
  check(gsl_linalg_QR_decomp(X.get(), tau.get()), "QR_decomp");
  Vector b = make_vector(p);
  Vector res = make_vector(n);
  check(gsl_linalg_QR_lssolve(X.get(), tau.get(), y.get(), b.get(), res.get()), "QR_lssolve");
  Matrix Q = make_matrix(n, n);
  Matrix R = make_matrix(n, p);
  check(gsl_linalg_QR_unpack(X.get(), tau.get(), Q.get(), R.get()), "QR_unpack");
  Matrix Rinv = make_matrix(p, p);
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t c = a; c < p; ++c)
      gsl_matrix_set(Rinv.get(), a, c, gsl_matrix_get(R.get(), a, c));
  }
  check(gsl_linalg_tri_upper_invert(Rinv.get()), "tri_upper_invert");
  // diag of (X^T X)^-1 = R^-1 R^-T
  std::vector<double> cjj(p, 0.0);
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t c = a; c < p; ++c) cjj[a] += std::pow(gsl_matrix_get(Rinv.get(), a, c), 2);
  }

  // -- residuals, leverage, sums of squares
  double ysum = 0.0;
  for (std::size_t r = 0; r < n; ++r) ysum += in.weight[r] * in.y[r];
  const double ybar = ysum / static_cast<double>(obs);
  s.fitted.resize(n);
  s.residuals.resize(n);
  s.leverage.resize(n);
  double sse = 0.0, ssm = 0.0, sst = 0.0;
  for (std::size_t r = 0; r < n; ++r) {
    double f = 0.0;
    for (std::size_t c = 0; c < p; ++c) {
      f += term_value(s.terms[s.kept_terms[c]], in.coded[r]) * gsl_vector_get(b.get(), c);
    }
    s.fitted[r] = f;
    s.residuals[r] = in.y[r] - f;
    double h = 0.0;
    for (std::size_t c = 0; c < p; ++c) h += std::pow(gsl_matrix_get(Q.get(), r, c), 2);
    s.leverage[r] = h / in.weight[r];  // of each of the run's observations
    sse += in.weight[r] * s.residuals[r] * s.residuals[r] + in.within_ss[r];
    ssm += in.weight[r] * (f - ybar) * (f - ybar);
    sst += in.weight[r] * (in.y[r] - ybar) * (in.y[r] - ybar) + in.within_ss[r];
  }
  const double mse_value = sse / static_cast<double>(df_error);
  const std::optional<double> mse =
      mse_value > 0.0 ? std::optional<double>(mse_value) : std::nullopt;

  // -- coefficients and the partial (type III) SS of each term
  for (std::size_t c = 0; c < p; ++c) {
    Coefficient coef;
    coef.term = s.terms[s.kept_terms[c]].label;
    coef.estimate = gsl_vector_get(b.get(), c);
    if (mse) {
      coef.standard_error = std::sqrt(*mse * cjj[c]);
      coef.t = ratio(coef.estimate, *coef.standard_error);
      if (coef.t) {
        coef.p = 2.0 * gsl_cdf_tdist_Q(std::fabs(*coef.t), static_cast<double>(df_error));
      }
    }
    s.coefficients.push_back(coef);
    if (c > 0) {
      s.term_rows.push_back(
          make_row(coef.term, coef.estimate * coef.estimate / cjj[c], 1, mse, df_error));
    }
  }
  s.model = make_row("Model", ssm, p - 1, mse, df_error);
  s.residual = make_row("Residual", sse, df_error, std::nullopt, df_error);
  s.total = make_row("Cor total", sst, obs - 1, std::nullopt, df_error);

  // -- pure error and lack of fit from groups of identical factor settings
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t c) { return in.natural[a] < in.natural[c]; });
  double ss_pe = 0.0;
  std::size_t groups = 0;
  for (std::size_t g = 0; g < n;) {
    std::size_t e = g + 1;
    while (e < n && in.natural[order[e]] == in.natural[order[g]]) ++e;
    double mean = 0.0, count = 0.0;
    for (std::size_t a = g; a < e; ++a) {
      mean += in.weight[order[a]] * in.y[order[a]];
      count += in.weight[order[a]];
    }
    mean /= count;
    for (std::size_t a = g; a < e; ++a) {
      ss_pe += in.weight[order[a]] * std::pow(in.y[order[a]] - mean, 2) + in.within_ss[order[a]];
    }
    ++groups;
    g = e;
  }
  const std::size_t df_pe = obs - groups;
  const std::size_t df_lof = groups - p;  // p <= rank <= distinct settings
  if (df_pe > 0) {
    s.pure_error = make_row("Pure error", ss_pe, df_pe, std::nullopt, df_pe);
    if (df_lof > 0) {
      const double ss_lof = std::max(0.0, sse - ss_pe);
      const std::optional<double> ms_pe =
          ss_pe > 0.0 ? std::optional<double>(ss_pe / static_cast<double>(df_pe)) : std::nullopt;
      s.lack_of_fit = make_row("Lack of fit", ss_lof, df_lof, ms_pe, df_pe);
    }
  }

  // -- fit statistics
  FitStatistics& fit = s.fit;
  fit.mean = ybar;
  if (sst > 0.0) {
    fit.r_squared = 1.0 - sse / sst;
    fit.adjusted_r_squared =
        1.0 - (sse / static_cast<double>(df_error)) / (sst / static_cast<double>(obs - 1));
  }
  double press = 0.0;
  for (std::size_t r = 0; r < n; ++r) {
    const double gap = 1.0 - s.leverage[r];
    if (gap < kLeverageOneTolerance) {
      fit.leverage_one_runs.push_back(r);
      continue;
    }
    press += in.weight[r] * std::pow(s.residuals[r] / gap, 2) + in.within_ss[r] / (gap * gap);
  }
  if (fit.leverage_one_runs.empty()) {
    fit.press = press;
    if (sst > 0.0) fit.predicted_r_squared = 1.0 - press / sst;
  }
  fit.std_dev = std::sqrt(mse_value);
  if (ybar != 0.0) fit.cv_percent = 100.0 * *fit.std_dev / std::fabs(ybar);

  // -- coefficients in natural units: x_i = a_i X_i + d_i, a_i = 1/h_i, d_i = -c_i/h_i
  std::vector<double> full(p_full, 0.0);
  for (std::size_t c = 0; c < p; ++c) full[s.kept_terms[c]] = s.coefficients[c].estimate;
  std::vector<double> actual(p_full, 0.0);
  std::vector<double> a(k), d(k);
  for (std::size_t f = 0; f < k; ++f) {
    a[f] = 1.0 / in.coding[f].half_range;
    d[f] = -in.coding[f].centre / in.coding[f].half_range;
  }
  for (std::size_t t = 0; t < p_full; ++t) {
    const ModelTerm& m = s.terms[t];
    const double v = full[t];
    if (v == 0.0) continue;
    switch (m.kind) {
      case TermKind::intercept:
        actual[0] += v;
        break;
      case TermKind::linear:
        actual[term_index(k, TermKind::linear, m.i, 0)] += v * a[m.i];
        actual[0] += v * d[m.i];
        break;
      case TermKind::square:
        actual[t] += v * a[m.i] * a[m.i];
        actual[term_index(k, TermKind::linear, m.i, 0)] += 2.0 * v * a[m.i] * d[m.i];
        actual[0] += v * d[m.i] * d[m.i];
        break;
      case TermKind::interaction:
        actual[t] += v * a[m.i] * a[m.j];
        actual[term_index(k, TermKind::linear, m.i, 0)] += v * a[m.i] * d[m.j];
        actual[term_index(k, TermKind::linear, m.j, 0)] += v * d[m.i] * a[m.j];
        actual[0] += v * d[m.i] * d[m.j];
        break;
    }
  }
  for (std::size_t t = 0; t < p_full; ++t) {
    const bool kept = std::find(s.kept_terms.begin(), s.kept_terms.end(), t) != s.kept_terms.end();
    if (!kept && actual[t] == 0.0) continue;
    const ModelTerm& m = s.terms[t];
    std::string label;
    switch (m.kind) {
      case TermKind::intercept:
        label = "Intercept";
        break;
      case TermKind::linear:
        label = in.factor_names[m.i];
        break;
      case TermKind::interaction:
        label = in.factor_names[m.i] + "*" + in.factor_names[m.j];
        break;
      case TermKind::square:
        label = in.factor_names[m.i] + "^2";
        break;
    }
    s.actual_coefficients.push_back({label, actual[t]});
  }

  // -- main effects
  for (std::size_t f = 0; f < k; ++f) {
    MainEffect me;
    me.factor = in.factor_names[f];
    std::vector<double> x(k, 0.0);
    x[f] = -1.0;
    me.predicted_minus = s.predict_coded(x);
    x[f] = 0.0;
    me.predicted_centre = s.predict_coded(x);
    x[f] = 1.0;
    me.predicted_plus = s.predict_coded(x);
    std::vector<std::size_t> idx(n);
    std::iota(idx.begin(), idx.end(), std::size_t{0});
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t u, std::size_t w) {
      return in.natural[u][f] < in.natural[w][f];
    });
    for (std::size_t g = 0; g < n;) {
      std::size_t e = g + 1;
      while (e < n && in.natural[idx[e]][f] == in.natural[idx[g]][f]) ++e;
      LevelMean lm;
      lm.level = in.natural[idx[g]][f];
      lm.coded = in.coded[idx[g]][f];
      double count = 0.0;
      for (std::size_t u = g; u < e; ++u) {
        lm.mean += in.weight[idx[u]] * in.y[idx[u]];
        count += in.weight[idx[u]];
      }
      lm.runs = static_cast<std::size_t>(count);
      lm.mean /= count;
      me.level_means.push_back(lm);
      g = e;
    }
    s.main_effects.push_back(std::move(me));
  }

  // -- ranking: sum of the partial SS of the kept terms containing the factor
  double influence_sum = 0.0;
  for (std::size_t f = 0; f < k; ++f) {
    FactorInfluence fi;
    fi.factor = in.factor_names[f];
    fi.letter = factor_letter(f);
    for (std::size_t c = 1; c < p; ++c) {
      if (term_contains(s.terms[s.kept_terms[c]], f))
        fi.partial_ss += s.term_rows[c - 1].sum_of_squares;
    }
    const MainEffect& me = s.main_effects[f];
    fi.main_effect_range = std::max({me.predicted_minus, me.predicted_centre, me.predicted_plus}) -
                           std::min({me.predicted_minus, me.predicted_centre, me.predicted_plus});
    influence_sum += fi.partial_ss;
    s.ranking.push_back(fi);
  }
  for (FactorInfluence& fi : s.ranking)
    fi.share_percent = ratio(100.0 * fi.partial_ss, influence_sum);
  std::stable_sort(s.ranking.begin(), s.ranking.end(),
                   [](const FactorInfluence& u, const FactorInfluence& w) {
                     return u.partial_ss > w.partial_ss;
                   });
  return s;
}


// ---- report formatting --------------------------------------------------------------------

std::string num(std::optional<double> v, const char* spec = "{:.6g}") {
  if (!v) return "-";
  return fmt::format(fmt::runtime(spec), *v);
}

std::string pval(std::optional<double> v) {
  if (!v) return "-";
  if (*v < 1e-4) return "< 0.0001";
  return fmt::format("{:.4f}", *v);
}

template <typename... T>
void put(std::string& out, fmt::format_string<T...> format, T&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<T>(args)...);
}

void anova_line(std::string& out, const AnovaRow& r) {
  fmt::format_to(std::back_inserter(out), "  {:<12} {:>14} {:>4} {:>14} {:>11} {:>9}\n", r.source,
                 num(r.sum_of_squares), r.df, num(r.mean_square), num(r.F, "{:.4g}"), pval(r.p));
}

nlohmann::ordered_json opt(std::optional<double> v) {
  return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

std::vector<std::size_t> one_based(std::vector<std::size_t> rows) {
  for (std::size_t& r : rows) ++r;
  return rows;
}

nlohmann::ordered_json row_json(const AnovaRow& r) {
  nlohmann::ordered_json j;
  j["source"] = r.source;
  j["sum_of_squares"] = r.sum_of_squares;
  j["df"] = r.df;
  j["mean_square"] = opt(r.mean_square);
  j["F"] = opt(r.F);
  j["p"] = opt(r.p);
  return j;
}

}  // namespace

// ---- public -------------------------------------------------------------------------------

std::string factor_letter(std::size_t index) {
  if (index >= 26)
    throw RsmError(fmt::format("at most 26 factors (letters A-Z), not {}", index + 1));
  return std::string(1, static_cast<char>('A' + index));
}

std::vector<ModelTerm> quadratic_terms(std::size_t k) {
  std::vector<ModelTerm> terms;
  terms.push_back({"Intercept", TermKind::intercept, 0, 0});
  for (std::size_t i = 0; i < k; ++i) terms.push_back({factor_letter(i), TermKind::linear, i, 0});
  for (std::size_t i = 0; i < k; ++i) {
    for (std::size_t j = i + 1; j < k; ++j) {
      terms.push_back({factor_letter(i) + factor_letter(j), TermKind::interaction, i, j});
    }
  }
  for (std::size_t i = 0; i < k; ++i) {
    terms.push_back({factor_letter(i) + "^2", TermKind::square, i, 0});
  }
  return terms;
}

double ResponseSurface::predict_coded(const std::vector<double>& x) const {
  double y = 0.0;
  for (std::size_t c = 0; c < kept_terms.size(); ++c) {
    y += coefficients[c].estimate * term_value(terms[kept_terms[c]], x);
  }
  return y;
}

std::vector<std::string> RsmSpec::validate(const Table& table) const {
  std::vector<std::string> problems;
  const std::string& src = table.source();
  if (factors.empty()) problems.push_back(fmt::format("{}: no factors given", src));
  if (responses.empty()) problems.push_back(fmt::format("{}: no responses given", src));
  if (factors.size() > 26) {
    problems.push_back(fmt::format("{}: {} factors, at most 26", src, factors.size()));
  }
  auto check_names = [&](const std::vector<std::string>& names, const char* what) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (!table.has_column(names[i])) {
        problems.push_back(fmt::format("{}: unknown {} '{}' (columns: {})", src, what, names[i],
                                       table.column_list()));
      }
      for (std::size_t j = 0; j < i; ++j) {
        if (names[j] == names[i]) {
          problems.push_back(fmt::format("{}: {} '{}' is given twice", src, what, names[i]));
        }
      }
    }
  };
  check_names(factors, "factor");
  check_names(responses, "response");
  for (const std::string& r : responses) {
    if (std::find(factors.begin(), factors.end(), r) != factors.end()) {
      problems.push_back(fmt::format("{}: '{}' is both a factor and a response", src, r));
    }
  }
  for (const FactorCoding& c : coding) {
    if (std::find(factors.begin(), factors.end(), c.name) == factors.end()) {
      problems.push_back(
          fmt::format("{}: coding given for '{}', which is not a factor", src, c.name));
    }
    if (!std::isfinite(c.centre) || !std::isfinite(c.half_range) || c.half_range <= 0.0) {
      problems.push_back(fmt::format(
          "{}: coding of '{}': centre {} and half range {} (must be finite, half range > 0)", src,
          c.name, c.centre, c.half_range));
    }
  }
  return problems;
}

RsmStudy fit_rsm(const Table& table, const RsmSpec& spec) {
  if (const auto problems = spec.validate(table); !problems.empty()) {
    throw RsmError(join(problems, "\n"));
  }
  // Every column's cells, every bad cell reported at once.
  std::vector<std::string> cell_problems;
  auto column = [&](const std::string& name) {
    try {
      return table.numeric(name);
    } catch (const TableError& e) {
      cell_problems.emplace_back(e.what());
      return std::vector<double>{};
    }
  };
  std::vector<std::vector<double>> fcols, rcols;
  for (const auto& f : spec.factors) fcols.push_back(column(f));
  for (const auto& r : spec.responses) rcols.push_back(column(r));
  if (!cell_problems.empty()) throw TableError(join(cell_problems, "\n"));

  // Replicated runs: a row that is the mean of R observations with sample sd s.
  const bool replicated = spec.use_replicates && table.has_column(kReplicatesColumn) &&
                          std::find(spec.factors.begin(), spec.factors.end(), kReplicatesColumn) == spec.factors.end() &&
                          std::find(spec.responses.begin(), spec.responses.end(), kReplicatesColumn) == spec.responses.end();
  std::vector<double> weight(table.rows(), 1.0);
  std::vector<std::vector<double>> within(spec.responses.size(), std::vector<double>(table.rows(), 0.0));
  if (replicated) {
    std::vector<std::string> problems;
    weight = table.numeric(kReplicatesColumn);
    for (std::size_t r = 0; r < weight.size(); ++r) {
      if (!(weight[r] >= 1.0 && weight[r] <= 1e9 && weight[r] == std::floor(weight[r]))) {
        problems.push_back(fmt::format("{}:{}: column '{}': {} is not a replicate count (an integer >= 1)",
                                       table.source(), table.line_of(r), kReplicatesColumn, weight[r]));
      }
    }
    for (std::size_t q = 0; q < spec.responses.size(); ++q) {
      const std::string sd_column = spec.responses[q] + "_sd";
      if (!table.has_column(sd_column)) {
        problems.push_back(fmt::format("{}: the table has a '{}' column (rows are means of replicates), but "
                                       "response '{}' has no standard deviation column '{}'",
                                       table.source(), kReplicatesColumn, spec.responses[q], sd_column));
        continue;
      }
      const std::vector<double> sd = table.numeric_or_empty(sd_column);
      for (std::size_t r = 0; r < sd.size() && r < weight.size(); ++r) {
        if (std::isnan(sd[r]) && weight[r] == 1.0) continue;  // one observation: no spread
        if (!(sd[r] >= 0.0)) {
          problems.push_back(fmt::format("{}:{}: column '{}': {} (must be a standard deviation >= 0; empty only "
                                         "for one replicate)",
                                         table.source(), table.line_of(r), sd_column,
                                         std::isnan(sd[r]) ? std::string("empty") : fmt::format("{}", sd[r])));
          continue;
        }
        within[q][r] = (weight[r] - 1.0) * sd[r] * sd[r];
      }
    }
    if (!problems.empty()) throw RsmError(join(problems, "\n"));
  }

  RsmStudy study;
  study.source = table.source();
  study.runs = table.rows();
  study.replicated = replicated;
  study.observations = static_cast<std::size_t>(std::accumulate(weight.begin(), weight.end(), 0.0));
  study.factors = spec.factors;
  study.responses = spec.responses;
  const std::size_t n = table.rows();
  const std::size_t k = spec.factors.size();

  // Coding: given, or the data's min/max.
  std::vector<std::string> problems;
  for (std::size_t f = 0; f < k; ++f) {
    FactorCoding c;
    c.name = spec.factors[f];
    const auto [lo, hi] = std::minmax_element(fcols[f].begin(), fcols[f].end());
    c.min = *lo;
    c.max = *hi;
    c.centre = 0.5 * (c.max + c.min);
    c.half_range = 0.5 * (c.max - c.min);
    const auto given = std::find_if(spec.coding.begin(), spec.coding.end(),
                                    [&](const FactorCoding& g) { return g.name == c.name; });
    if (given != spec.coding.end()) {
      c.centre = given->centre;
      c.half_range = given->half_range;
    } else if (!(c.half_range > 0.0)) {
      problems.push_back(fmt::format(
          "{}: factor '{}' has the same value ({}) in all {} runs: it cannot be coded or fitted",
          table.source(), c.name, c.min, n));
    }
    study.coding.push_back(c);
  }
  if (!problems.empty()) throw RsmError(join(problems, "\n"));

  FitInput in;
  in.factor_names = spec.factors;
  in.coding = study.coding;
  in.natural.assign(n, std::vector<double>(k));
  in.coded.assign(n, std::vector<double>(k));
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t f = 0; f < k; ++f) {
      in.natural[r][f] = fcols[f][r];
      in.coded[r][f] = (fcols[f][r] - study.coding[f].centre) / study.coding[f].half_range;
    }
  }
  in.weight = weight;
  for (std::size_t q = 0; q < spec.responses.size(); ++q) {
    in.response = spec.responses[q];
    in.y = rcols[q];
    in.within_ss = within[q];
    try {
      study.surfaces.push_back(fit_response(in));
    } catch (const RsmError& e) {
      problems.push_back(fmt::format("{}: {}", table.source(), e.what()));
    }
  }
  if (!problems.empty()) throw RsmError(join(problems, "\n"));
  return study;
}

std::string rsm_text(const RsmStudy& study) {
  std::string out;
  put(out, "ntsu rsm: full quadratic response surfaces, least squares in coded factors\n");
  put(out, "input: {} ({} runs)\n", study.source, study.runs);
  if (study.replicated) {
    put(out,
        "replicates: each run is the mean of its replicates (counts in column '{}', standard deviations in "
        "<response>_sd), {} observations in all:\n  the fit weights each mean by its count, and pure error "
        "includes the replicates' scatter\n",
        kReplicatesColumn, study.observations);
  }
  put(out, "\n");
  put(out, "Factors, coded x = (X - centre) / half range:\n");
  for (std::size_t f = 0; f < study.coding.size(); ++f) {
    const FactorCoding& c = study.coding[f];
    put(out, "  {} = {}: centre {:.6g}, half range {:.6g} (data {:.6g} .. {:.6g})\n",
        factor_letter(f), c.name, c.centre, c.half_range, c.min, c.max);
  }
  for (const ResponseSurface& s : study.surfaces) {
    put(out, "\n==== Response {} ====\n", s.response);
    put(out, "Model: full quadratic, {} terms", s.terms.size());
    if (s.aliased_terms.empty()) {
      put(out, ", all estimable\n");
    } else {
      put(out, "; aliased (not estimable from this design, dropped): {}; {} terms fitted\n",
          join(s.aliased_terms, ", "), s.coefficients.size());
    }

    put(out, "\nCoefficients (coded factors)\n");
    put(out, "  {:<10} {:>14} {:>12} {:>10} {:>9}\n", "Term", "Estimate", "Std error", "t", "p");
    for (const Coefficient& c : s.coefficients) {
      put(out, "  {:<10} {:>14} {:>12} {:>10} {:>9}\n", c.term, num(c.estimate),
          num(c.standard_error), num(c.t, "{:.4g}"), pval(c.p));
    }

    put(out, "\nANOVA (partial sums of squares, type III)\n");
    put(out, "  {:<12} {:>14} {:>4} {:>14} {:>11} {:>9}\n", "Source", "Sum of sq.", "df",
        "Mean sq.", "F", "p");
    anova_line(out, s.model);
    for (const AnovaRow& r : s.term_rows) anova_line(out, r);
    anova_line(out, s.residual);
    if (s.lack_of_fit) anova_line(out, *s.lack_of_fit);
    if (s.pure_error) anova_line(out, *s.pure_error);
    anova_line(out, s.total);
    if (!s.pure_error) {
      put(out, "  (no replicated settings: no pure error, no lack-of-fit test)\n");
    } else if (!s.lack_of_fit) {
      put(out, "  (lack of fit has 0 df: the model has a term per distinct setting)\n");
    }

    const FitStatistics& f = s.fit;
    put(out, "\nFit statistics\n");
    put(out, "  Std. dev.  {:>12}    R^2            {:>10}\n", num(f.std_dev),
        num(f.r_squared, "{:.4f}"));
    put(out, "  Mean       {:>12}    Adjusted R^2   {:>10}\n", num(f.mean),
        num(f.adjusted_r_squared, "{:.4f}"));
    put(out, "  C.V. %     {:>12}    Predicted R^2  {:>10}\n", num(f.cv_percent, "{:.4g}"),
        num(f.predicted_r_squared, "{:.4f}"));
    put(out, "  PRESS      {:>12}\n", num(f.press));
    if (!f.leverage_one_runs.empty()) {
      std::vector<std::string> rows;
      for (std::size_t r : f.leverage_one_runs) rows.push_back(std::to_string(r + 1));
      put(out,
          "  data row(s) {} have leverage 1 (the model interpolates them):\n"
          "  PRESS and predicted R^2 are not defined\n",
          join(rows, ", "));
    }

    put(out, "\nFinal equation in actual factors\n  {} =\n", s.response);
    for (const ActualCoefficient& a : s.actual_coefficients) {
      if (a.term == "Intercept") {
        put(out, "    {:+.8g}\n", a.value);
      } else {
        put(out, "    {:+.8g} * {}\n", a.value, a.term);
      }
    }

    put(out,
        "\nMain effects (model at coded -1, 0, +1, other factors at 0; data means per level)\n");
    for (const MainEffect& me : s.main_effects) {
      put(out, "  {}: {:.6g}, {:.6g}, {:.6g};  data:", me.factor, me.predicted_minus,
          me.predicted_centre, me.predicted_plus);
      for (const LevelMean& lm : me.level_means) {
        put(out, " {:.6g} -> {:.6g} ({} run{})", lm.level, lm.mean, lm.runs,
            lm.runs == 1 ? "" : "s");
      }
      put(out, "\n");
    }

    put(out, "\nRanking of factors (sum of the partial SS of every term containing the factor)\n");
    for (std::size_t r = 0; r < s.ranking.size(); ++r) {
      const FactorInfluence& fi = s.ranking[r];
      put(out, "  {}. {} ({}): {:.6g} ({}%); main-effect range {:.6g}\n", r + 1, fi.factor,
          fi.letter, fi.partial_ss, num(fi.share_percent, "{:.1f}"), fi.main_effect_range);
    }
  }
  return out;
}

nlohmann::ordered_json rsm_json(const RsmStudy& study, std::string_view version) {
  using Json = nlohmann::ordered_json;
  Json j;
  j["ntsu_version"] = std::string(version);
  j["command"] = "rsm";
  j["input"] = study.source;
  j["runs"] = study.runs;
  if (study.replicated) {
    j["replicates"] = {{"column", kReplicatesColumn},
                       {"sd_columns", "<response>_sd"},
                       {"observations", study.observations},
                       {"used_as", "each run is the mean of its replicates: the fit weights it by their count; "
                                   "pure error includes their scatter"}};
  }
  j["model"] =
      "full quadratic in coded factors x = (X - centre) / half_range; aliased terms dropped; "
      "partial (type III) sums of squares; ranking by the sum of the partial SS of the terms "
      "containing each factor";
  j["factors"] = Json::array();
  for (std::size_t f = 0; f < study.coding.size(); ++f) {
    const FactorCoding& c = study.coding[f];
    j["factors"].push_back({{"letter", factor_letter(f)},
                            {"name", c.name},
                            {"centre", c.centre},
                            {"half_range", c.half_range},
                            {"min", c.min},
                            {"max", c.max}});
  }
  j["responses"] = study.responses;
  j["surfaces"] = Json::array();
  for (const ResponseSurface& s : study.surfaces) {
    Json r;
    r["response"] = s.response;
    r["runs"] = s.runs;
    if (study.replicated) r["observations"] = s.observations;
    r["terms"] = Json::array();
    for (const ModelTerm& t : s.terms) r["terms"].push_back(t.label);
    r["aliased_terms"] = s.aliased_terms;
    r["coefficients"] = Json::array();
    for (const Coefficient& c : s.coefficients) {
      r["coefficients"].push_back({{"term", c.term},
                                   {"estimate", c.estimate},
                                   {"standard_error", opt(c.standard_error)},
                                   {"t", opt(c.t)},
                                   {"p", opt(c.p)}});
    }
    r["actual_coefficients"] = Json::array();
    for (const ActualCoefficient& a : s.actual_coefficients) {
      r["actual_coefficients"].push_back({{"term", a.term}, {"value", a.value}});
    }
    Json anova;
    anova["model"] = row_json(s.model);
    anova["terms"] = Json::array();
    for (const AnovaRow& t : s.term_rows) anova["terms"].push_back(row_json(t));
    anova["residual"] = row_json(s.residual);
    anova["lack_of_fit"] = s.lack_of_fit ? row_json(*s.lack_of_fit) : Json(nullptr);
    anova["pure_error"] = s.pure_error ? row_json(*s.pure_error) : Json(nullptr);
    anova["total"] = row_json(s.total);
    r["anova"] = anova;
    const FitStatistics& f = s.fit;
    r["fit"] = {{"r_squared", opt(f.r_squared)},
                {"adjusted_r_squared", opt(f.adjusted_r_squared)},
                {"predicted_r_squared", opt(f.predicted_r_squared)},
                {"press", opt(f.press)},
                {"std_dev", opt(f.std_dev)},
                {"mean", f.mean},
                {"cv_percent", opt(f.cv_percent)},
                {"leverage_one_data_rows", one_based(f.leverage_one_runs)}};
    r["main_effects"] = Json::array();
    for (const MainEffect& me : s.main_effects) {
      Json m;
      m["factor"] = me.factor;
      m["predicted_coded_minus1"] = me.predicted_minus;
      m["predicted_coded_0"] = me.predicted_centre;
      m["predicted_coded_plus1"] = me.predicted_plus;
      m["level_means"] = Json::array();
      for (const LevelMean& lm : me.level_means) {
        m["level_means"].push_back(
            {{"level", lm.level}, {"coded", lm.coded}, {"mean", lm.mean}, {"runs", lm.runs}});
      }
      r["main_effects"].push_back(m);
    }
    r["ranking"] = Json::array();
    for (const FactorInfluence& fi : s.ranking) {
      r["ranking"].push_back({{"factor", fi.factor},
                              {"letter", fi.letter},
                              {"partial_ss", fi.partial_ss},
                              {"share_percent", opt(fi.share_percent)},
                              {"main_effect_range", fi.main_effect_range}});
    }
    r["runs_detail"] = {{"fitted", s.fitted}, {"residual", s.residuals}, {"leverage", s.leverage}};
    j["surfaces"].push_back(r);
  }
  return j;
}

std::string run_rsm(const RsmOptions& options) {
  // Everything that can fail on the input happens before the directory is touched.
  const Table table = Table::read_csv(options.input);
  const RsmStudy study = fit_rsm(table, {options.factors, options.responses, options.coding});
  const std::string text = rsm_text(study);
  const std::string json = rsm_json(study, options.version).dump(2) + "\n";

  try {
    field_data::write_files_atomically(options.out_dir, {{"rsm.json", json}, {"rsm.txt", text}});
  } catch (const OutputError& e) {
    throw RsmOutputError(e.what());
  }
  return text;
}

}  // namespace ntsu::studies
