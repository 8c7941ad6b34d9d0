// Response surfaces and ANOVA: identity fits of known quadratics, a published worked example,
// lack of fit / pure error, PRESS and partial SS against refits computed here, the reference
// table's aliased design, and bad input.

#include <gsl/gsl_cdf.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "ntsu/rsm/rsm.hpp"
#include "ntsu/field_data/table.hpp"

namespace {

namespace fs = std::filesystem;
using namespace ntsu::studies;

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "in: " << (haystack)

// ---- helpers ------------------------------------------------------------------------------

/// A CSV text from named columns (full precision).
std::string csv(const std::vector<std::string>& names,
                const std::vector<std::vector<double>>& rows) {
  std::ostringstream out;
  out << std::setprecision(17);
  for (std::size_t c = 0; c < names.size(); ++c) out << (c ? "," : "") << names[c];
  out << '\n';
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < r.size(); ++c) out << (c ? "," : "") << r[c];
    out << '\n';
  }
  return out.str();
}

const Coefficient& coef(const ResponseSurface& s, const std::string& term) {
  for (const Coefficient& c : s.coefficients) {
    if (c.term == term) return c;
  }
  throw std::runtime_error("no coefficient " + term);
}
const AnovaRow& term_row(const ResponseSurface& s, const std::string& term) {
  for (const AnovaRow& r : s.term_rows) {
    if (r.source == term) return r;
  }
  throw std::runtime_error("no ANOVA row " + term);
}
double actual(const ResponseSurface& s, const std::string& term) {
  for (const ActualCoefficient& a : s.actual_coefficients) {
    if (a.term == term) return a.value;
  }
  throw std::runtime_error("no actual coefficient " + term);
}

/// |value - printed| <= half a unit of the printed value's last digit ("28.25" -> 0.005).
void expect_printed(double value, const std::string& printed, const std::string& what) {
  const auto dot = printed.find('.');
  const int decimals = dot == std::string::npos ? 0 : static_cast<int>(printed.size() - dot - 1);
  const double tol = 0.5 * std::pow(10.0, -decimals) * (1.0 + 1e-9);
  EXPECT_NEAR(value, std::stod(printed), tol) << what << " printed as " << printed;
}

/// Independent least squares for the tests: normal equations by Gaussian elimination with
/// partial pivoting on an explicit model matrix (rows = runs). Returns the coefficients.
std::vector<double> lstsq(const std::vector<std::vector<double>>& X, const std::vector<double>& y) {
  const std::size_t n = X.size(), p = X[0].size();
  std::vector<std::vector<double>> A(p, std::vector<double>(p + 1, 0.0));
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t a = 0; a < p; ++a) {
      for (std::size_t b = 0; b < p; ++b) A[a][b] += X[r][a] * X[r][b];
      A[a][p] += X[r][a] * y[r];
    }
  }
  for (std::size_t c = 0; c < p; ++c) {
    std::size_t piv = c;
    for (std::size_t r = c + 1; r < p; ++r) {
      if (std::fabs(A[r][c]) > std::fabs(A[piv][c])) piv = r;
    }
    std::swap(A[c], A[piv]);
    for (std::size_t r = 0; r < p; ++r) {
      if (r == c) continue;
      const double f = A[r][c] / A[c][c];
      for (std::size_t k = c; k <= p; ++k) A[r][k] -= f * A[c][k];
    }
  }
  std::vector<double> b(p);
  for (std::size_t c = 0; c < p; ++c) b[c] = A[c][p] / A[c][c];
  return b;
}

double sse_of(const std::vector<std::vector<double>>& X, const std::vector<double>& y) {
  const auto b = lstsq(X, y);
  double sse = 0.0;
  for (std::size_t r = 0; r < X.size(); ++r) {
    double f = 0.0;
    for (std::size_t c = 0; c < b.size(); ++c) f += X[r][c] * b[c];
    sse += (y[r] - f) * (y[r] - f);
  }
  return sse;
}

/// Row of the two-factor full quadratic, model order 1, A, B, AB, A^2, B^2.
std::vector<double> quad2(double a, double b) { return {1.0, a, b, a * b, a * a, b * b}; }

/// A fresh, absent directory under the system temp dir.
fs::path scratch_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("ntsu_test_rsm_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

fs::path write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
  return file;
}

// ---- identity fits ------------------------------------------------------------------------

// y = 12 - 3 xA + 2 xB + 0.5 xC + 1.25 xA xB - 0.75 xA xC + 0.4 xB xC + 2.5 xA^2 - 1.5 xB^2
//     + 0.8 xC^2 in coded factors; no noise.
const std::map<std::string, double> kTruth = {
    {"Intercept", 12.0}, {"A", -3.0}, {"B", 2.0},   {"C", 0.5},    {"AB", 1.25},
    {"AC", -0.75},       {"BC", 0.4}, {"A^2", 2.5}, {"B^2", -1.5}, {"C^2", 0.8}};

double truth(double a, double b, double c) {
  return kTruth.at("Intercept") + kTruth.at("A") * a + kTruth.at("B") * b + kTruth.at("C") * c +
         kTruth.at("AB") * a * b + kTruth.at("AC") * a * c + kTruth.at("BC") * b * c +
         kTruth.at("A^2") * a * a + kTruth.at("B^2") * b * b + kTruth.at("C^2") * c * c;
}

// Natural levels of the three factors at coded -1, 0, +1 (the study's Table 5 levels).
constexpr std::array<std::array<double, 3>, 3> kLevels = {
    {{1.39, 1.945, 2.5}, {2.0, 6.0, 10.0}, {0.12, 0.185, 0.25}}};

void expect_recovers_truth(const std::vector<std::array<int, 3>>& design) {
  std::vector<std::vector<double>> rows;
  for (const auto& d : design) {
    const double A = kLevels[0][d[0] + 1], B = kLevels[1][d[1] + 1], C = kLevels[2][d[2] + 1];
    // y from the coded values the way the library codes them (min/max of the data).
    const double a = (A - 0.5 * (2.5 + 1.39)) / (0.5 * (2.5 - 1.39));
    const double b = (B - 6.0) / 4.0;
    const double c = (C - 0.5 * (0.25 + 0.12)) / (0.5 * (0.25 - 0.12));
    rows.push_back({A, B, C, truth(a, b, c)});
  }
  const Table t = Table::parse_csv(csv({"v", "k", "ci", "y"}, rows), "identity.csv");
  const RsmStudy st = fit_rsm(t, {{"v", "k", "ci"}, {"y"}, {}});
  ASSERT_EQ(st.surfaces.size(), 1u);
  const ResponseSurface& s = st.surfaces[0];
  EXPECT_TRUE(s.aliased_terms.empty());
  ASSERT_EQ(s.coefficients.size(), 10u);
  for (const Coefficient& c : s.coefficients) {
    EXPECT_NEAR(c.estimate, kTruth.at(c.term), 1e-9) << c.term;
  }
  ASSERT_TRUE(s.fit.r_squared.has_value());
  EXPECT_NEAR(*s.fit.r_squared, 1.0, 1e-12);
  EXPECT_NEAR(s.residual.sum_of_squares, 0.0, 1e-18 * s.total.sum_of_squares + 1e-20);
  EXPECT_NEAR(s.model.sum_of_squares, s.total.sum_of_squares, 1e-9 * s.total.sum_of_squares);
  EXPECT_EQ(s.model.df, 9u);
  // The model predicts the truth anywhere, e.g. at the main-effect points.
  EXPECT_NEAR(s.main_effects[0].predicted_plus, truth(1, 0, 0), 1e-9);
  EXPECT_NEAR(s.main_effects[2].predicted_minus, truth(0, 0, -1), 1e-9);
  EXPECT_NEAR(s.predict_coded({0.3, -0.2, 0.7}), truth(0.3, -0.2, 0.7), 1e-9);
}

TEST(RsmIdentity, RecoversAKnownQuadraticOnA3cubedFactorial) {
  std::vector<std::array<int, 3>> design;
  for (int a = -1; a <= 1; ++a) {
    for (int b = -1; b <= 1; ++b) {
      for (int c = -1; c <= 1; ++c) design.push_back({a, b, c});
    }
  }
  expect_recovers_truth(design);
}

TEST(RsmIdentity, RecoversAKnownQuadraticOnABoxBehnkenDesign) {
  // 12 edge midpoints and 3 centre points.
  std::vector<std::array<int, 3>> design;
  for (int u : {-1, 1}) {
    for (int w : {-1, 1}) {
      design.push_back({u, w, 0});
      design.push_back({u, 0, w});
      design.push_back({0, u, w});
    }
  }
  for (int i = 0; i < 3; ++i) design.push_back({0, 0, 0});
  ASSERT_EQ(design.size(), 15u);
  expect_recovers_truth(design);
}

TEST(RsmIdentity, RecoversKnownNaturalUnitCoefficients) {
  // y = 3 + 0.5 X + 2 Z - 0.01 X Z + 0.002 X^2 - 0.3 Z^2 in natural units, on a 4 x 4 grid.
  std::vector<std::vector<double>> rows;
  for (double X : {10.0, 20.0, 35.0, 50.0}) {
    for (double Z : {-1.0, 0.5, 2.0, 4.0}) {
      rows.push_back({X, Z, 3 + 0.5 * X + 2 * Z - 0.01 * X * Z + 0.002 * X * X - 0.3 * Z * Z});
    }
  }
  const Table t = Table::parse_csv(csv({"X", "Z", "y"}, rows), "natural.csv");
  const ResponseSurface s = fit_rsm(t, {{"X", "Z"}, {"y"}, {}}).surfaces.at(0);
  EXPECT_NEAR(actual(s, "Intercept"), 3.0, 1e-9);
  EXPECT_NEAR(actual(s, "X"), 0.5, 1e-9);
  EXPECT_NEAR(actual(s, "Z"), 2.0, 1e-9);
  EXPECT_NEAR(actual(s, "X*Z"), -0.01, 1e-9);
  EXPECT_NEAR(actual(s, "X^2"), 0.002, 1e-9);
  EXPECT_NEAR(actual(s, "Z^2"), -0.3, 1e-9);
}

// ---- a published worked example -----------------------------------------------------------

// D. C. Montgomery, "Design and Analysis of Experiments": the chemical-process central composite
// design (time in min, temperature in deg F; 4 factorial, 4 axial, 5 centre runs), yield response,
// full quadratic fitted with Design-Expert in the book. Cited and tabulated by ReliaSoft's
// ReliaWiki page "Central Composite Response Surface Method" (reliawiki.org), "Data is from
// Example 11-1 on page 431 in the book Design and Analysis of Experiments by Douglas C.
// Montgomery, John Wiley & Sons, 2001" (5th ed.), which gives the 13 runs and, "from the book",
// the ANOVA table (partial SS) and the final equation in actual factors asserted below, and the
// maximum yield 80.21 at time 87 min, temperature 176.5. The same data with the coding
// x1 = (time - 85)/5, x2 = (temp - 175)/5 is used from the 8th edition (2013) in R. Rech's rsm
// script (DoEOpt06).
//
// The table prints the axial runs rounded (92.07, 77.93, 182.07, 167.93; coded +-1.414); the
// printed analysis is that of the rotatable design with alpha = sqrt(2) exactly, i.e. 85 +- 5
// sqrt(2) and 175 +- 5 sqrt(2): with the rounded values F_model is 79.67 and F_LOF 1.79 instead
// of the printed 79.85 and 1.78. The test therefore uses the exact axial points.
Table montgomery_ccd() {
  const double r = 5.0 * std::sqrt(2.0);
  const std::vector<std::vector<double>> rows = {
      {80, 170, 76.5},    {80, 180, 77.0},     {90, 170, 78.0},     {90, 180, 79.5},
      {85, 175, 79.9},    {85, 175, 80.3},     {85, 175, 80.0},     {85, 175, 79.7},
      {85, 175, 79.8},    {85 + r, 175, 78.4}, {85 - r, 175, 75.6}, {85, 175 + r, 78.5},
      {85, 175 - r, 77.0}};
  return Table::parse_csv(csv({"time", "temp", "yield"}, rows), "montgomery_ccd.csv");
}

void expect_montgomery_anova(const ResponseSurface& s) {
  // ANOVA, partial sum of squares, as printed (ReliaWiki's transcription of the book's table).
  expect_printed(s.model.sum_of_squares, "28.25", "Model SS");
  EXPECT_EQ(s.model.df, 5u);
  expect_printed(*s.model.mean_square, "5.65", "Model MS");
  expect_printed(*s.model.F, "79.85", "Model F");
  EXPECT_LT(*s.model.p, 1e-4);  // "< 0.0001"
  const std::vector<std::tuple<std::string, std::string, std::string, std::string>> terms = {
      {"A", "7.92", "111.93", "<0.0001"},
      {"B", "2.12", "30.01", "0.0009"},
      {"A^2", "13.18", "186.22", "<0.0001"},
      {"B^2", "6.97", "98.56", "<0.0001"},
      {"AB", "0.25", "3.53", "0.1022"}};
  for (const auto& [term, ss, F, p] : terms) {
    const AnovaRow& r = term_row(s, term);
    expect_printed(r.sum_of_squares, ss, term + " SS");
    EXPECT_EQ(r.df, 1u);
    expect_printed(*r.mean_square, ss, term + " MS");
    expect_printed(*r.F, F, term + " F");
    if (p == "<0.0001") {
      EXPECT_LT(*r.p, 1e-4) << term;
    } else {
      expect_printed(*r.p, p, term + " p");
    }
  }
  expect_printed(s.residual.sum_of_squares, "0.5", "Residual SS");
  EXPECT_EQ(s.residual.df, 7u);
  expect_printed(*s.residual.mean_square, "0.071", "Residual MS");
  ASSERT_TRUE(s.lack_of_fit.has_value());
  expect_printed(s.lack_of_fit->sum_of_squares, "0.28", "Lack of fit SS");
  EXPECT_EQ(s.lack_of_fit->df, 3u);
  expect_printed(*s.lack_of_fit->mean_square, "0.094", "Lack of fit MS");
  expect_printed(*s.lack_of_fit->F, "1.78", "Lack of fit F");
  expect_printed(*s.lack_of_fit->p, "0.2897", "Lack of fit p");
  ASSERT_TRUE(s.pure_error.has_value());
  expect_printed(s.pure_error->sum_of_squares, "0.21", "Pure error SS");
  EXPECT_EQ(s.pure_error->df, 4u);
  expect_printed(*s.pure_error->mean_square, "0.053", "Pure error MS");
  expect_printed(s.total.sum_of_squares, "28.74", "Total SS");
  EXPECT_EQ(s.total.df, 12u);
  // Not printed on the page: R^2 must lie in the interval that the printed (rounded) Model and
  // Total SS allow, [28.245/28.745, 28.255/28.735].
  EXPECT_GT(*s.fit.r_squared, 28.245 / 28.745);
  EXPECT_LT(*s.fit.r_squared, 28.255 / 28.735);
}

TEST(RsmPublished, MontgomeryCentralCompositeDesignYield) {
  const Table t = montgomery_ccd();
  // The book's coding (factorial points at +-1, axial at +-1.414).
  const RsmStudy book =
      fit_rsm(t, {{"time", "temp"}, {"yield"}, {{"time", 85, 5}, {"temp", 175, 5}}});
  const ResponseSurface& s = book.surfaces.at(0);
  EXPECT_TRUE(s.aliased_terms.empty());
  expect_montgomery_anova(s);

  // Final equation in terms of actual factors, as printed:
  // Yield = -1430.52285 + 7.80749 time + 13.27053 temp - 0.05505 time^2 - 0.04005 temp^2
  //         + 0.01 time temp
  expect_printed(actual(s, "Intercept"), "-1430.52285", "actual intercept");
  expect_printed(actual(s, "time"), "7.80749", "actual time");
  expect_printed(actual(s, "temp"), "13.27053", "actual temp");
  expect_printed(actual(s, "time^2"), "-0.05505", "actual time^2");
  expect_printed(actual(s, "temp^2"), "-0.04005", "actual temp^2");
  expect_printed(actual(s, "time*temp"), "0.01", "actual time*temp");
  // In the book's coding the coded coefficients follow from those: b_AB = 0.01 * 5 * 5 = 0.25,
  // b_A^2 = -0.05505 * 25 = -1.376, b_B^2 = -0.04005 * 25 = -1.001 (printed digits times 25).
  EXPECT_NEAR(coef(s, "AB").estimate, 0.25, 25 * 0.005);
  EXPECT_NEAR(coef(s, "A^2").estimate, -0.05505 * 25, 25 * 0.000005);
  EXPECT_NEAR(coef(s, "B^2").estimate, -0.04005 * 25, 25 * 0.000005);

  // The maximum: 80.21 at time = 87 min, temperature = 176.5 (stationary point of the fit).
  const double b1 = actual(s, "time"), b2 = actual(s, "temp"), b12 = actual(s, "time*temp");
  const double b11 = actual(s, "time^2"), b22 = actual(s, "temp^2"), b0 = actual(s, "Intercept");
  // grad = 0: [2 b11, b12; b12, 2 b22] (time, temp) = -(b1, b2)
  const double det = 4 * b11 * b22 - b12 * b12;
  const double time = (-b1 * 2 * b22 + b2 * b12) / det;
  const double temp = (-b2 * 2 * b11 + b1 * b12) / det;
  const double ymax =
      b0 + b1 * time + b2 * temp + b12 * time * temp + b11 * time * time + b22 * temp * temp;
  expect_printed(time, "87", "time at the maximum");
  expect_printed(temp, "176.5", "temperature at the maximum");
  expect_printed(ymax, "80.21", "maximum yield");

  // The ANOVA does not depend on the coding: the default (data min/max, axial points at +-1)
  // gives the same table; the coded coefficients scale by the half-range ratio sqrt(2).
  const ResponseSurface d = fit_rsm(t, {{"time", "temp"}, {"yield"}, {}}).surfaces.at(0);
  expect_montgomery_anova(d);
  EXPECT_NEAR(d.model.sum_of_squares, s.model.sum_of_squares, 1e-10);
  EXPECT_NEAR(coef(d, "A").estimate, std::sqrt(2.0) * coef(s, "A").estimate, 1e-10);
  EXPECT_NEAR(coef(d, "A^2").estimate, 2.0 * coef(s, "A^2").estimate, 1e-10);
  EXPECT_NEAR(actual(d, "time^2"), actual(s, "time^2"), 1e-12);
  EXPECT_NEAR(*d.fit.predicted_r_squared, *s.fit.predicted_r_squared, 1e-12);

  // Ranking: time (A) carries most of the model; main effects at the book's coded +-1.
  EXPECT_EQ(s.ranking.at(0).factor, "time");
  EXPECT_NEAR(s.main_effects[0].predicted_centre, coef(s, "Intercept").estimate, 1e-12);
  EXPECT_NEAR(s.main_effects[0].predicted_plus - s.main_effects[0].predicted_minus,
              2 * coef(s, "A").estimate, 1e-12);
}

// ---- lack of fit, pure error, PRESS and partial SS against computations here --------------

struct Replicated {
  std::vector<std::vector<double>> natural;  // time-like X1 in 100..200, X2 in 1..3
  std::vector<std::vector<double>> coded;
  std::vector<double> y;
};

// A 3 x 3 grid, corners and centre replicated (16 runs, 9 settings), with a cubic term the
// quadratic cannot follow (lack of fit) and fixed pseudo-noise (pure error).
Replicated replicated_design() {
  const std::vector<double> noise = {0.13, -0.07, 0.21, -0.18, 0.05,  0.11, -0.02, -0.15,
                                     0.09, -0.11, 0.17, 0.02,  -0.06, 0.08, -0.2,  0.14};
  std::vector<std::array<int, 2>> pts;
  for (int a = -1; a <= 1; ++a) {
    for (int b = -1; b <= 1; ++b) pts.push_back({a, b});
  }
  for (int a : {-1, 1}) {
    for (int b : {-1, 1}) pts.push_back({a, b});
  }
  for (int i = 0; i < 3; ++i) pts.push_back({0, 0});
  Replicated d;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double a = pts[i][0], b = pts[i][1];
    d.natural.push_back({150 + 50 * a, 2 + b});
    d.coded.push_back({a, b});
    d.y.push_back(10 + 2 * a - 3 * b + 1.5 * a * b - 2 * a * a + b * b + 0.9 * a * a * b +
                  noise[i]);
  }
  return d;
}

ResponseSurface fit_replicated(const Replicated& d) {
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i < d.y.size(); ++i)
    rows.push_back({d.natural[i][0], d.natural[i][1], d.y[i]});
  return fit_rsm(Table::parse_csv(csv({"X1", "X2", "y"}, rows), "replicated.csv"),
                 {{"X1", "X2"}, {"y"}, {}})
      .surfaces.at(0);
}

TEST(RsmAnova, LackOfFitAndPureErrorEqualAHandComputation) {
  const Replicated d = replicated_design();
  const ResponseSurface s = fit_replicated(d);
  const std::size_t n = d.y.size();

  // Pure error by hand: the groups are the 9 grid settings.
  std::map<std::vector<double>, std::vector<double>> groups;
  for (std::size_t i = 0; i < n; ++i) groups[d.natural[i]].push_back(d.y[i]);
  ASSERT_EQ(groups.size(), 9u);
  double ss_pe = 0.0;
  for (const auto& [setting, ys] : groups) {
    double m = 0.0;
    for (double v : ys) m += v;
    m /= static_cast<double>(ys.size());
    for (double v : ys) ss_pe += (v - m) * (v - m);
  }
  const double df_pe = static_cast<double>(n - groups.size());  // 16 - 9 = 7
  // Residual SS by an independent least-squares fit.
  std::vector<std::vector<double>> X;
  for (const auto& c : d.coded) X.push_back(quad2(c[0], c[1]));
  const double sse = sse_of(X, d.y);
  const double ss_lof = sse - ss_pe;
  const double df_lof = static_cast<double>(groups.size() - 6);  // 3
  const double F = (ss_lof / df_lof) / (ss_pe / df_pe);
  const double p = gsl_cdf_fdist_Q(F, df_lof, df_pe);

  EXPECT_NEAR(s.residual.sum_of_squares, sse, 1e-10 * sse);
  EXPECT_EQ(s.residual.df, 10u);
  ASSERT_TRUE(s.pure_error && s.lack_of_fit);
  EXPECT_NEAR(s.pure_error->sum_of_squares, ss_pe, 1e-12);
  EXPECT_EQ(s.pure_error->df, 7u);
  EXPECT_NEAR(s.lack_of_fit->sum_of_squares, ss_lof, 1e-10 * ss_lof);
  EXPECT_EQ(s.lack_of_fit->df, 3u);
  EXPECT_NEAR(*s.lack_of_fit->F, F, 1e-8 * F);
  EXPECT_NEAR(*s.lack_of_fit->p, p, 1e-9);
  EXPECT_GT(F, 5.0);  // the cubic term shows as lack of fit
  // Model + residual = corrected total.
  EXPECT_NEAR(s.model.sum_of_squares + s.residual.sum_of_squares, s.total.sum_of_squares,
              1e-10 * s.total.sum_of_squares);
}

TEST(RsmAnova, PressEqualsLeaveOneOutRefits) {
  const Replicated d = replicated_design();
  const ResponseSurface s = fit_replicated(d);
  const std::size_t n = d.y.size();
  double press = 0.0;
  for (std::size_t out = 0; out < n; ++out) {
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    for (std::size_t i = 0; i < n; ++i) {
      if (i == out) continue;
      X.push_back(quad2(d.coded[i][0], d.coded[i][1]));
      y.push_back(d.y[i]);
    }
    const auto b = lstsq(X, y);
    const auto row = quad2(d.coded[out][0], d.coded[out][1]);
    double pred = 0.0;
    for (std::size_t c = 0; c < b.size(); ++c) pred += row[c] * b[c];
    press += (d.y[out] - pred) * (d.y[out] - pred);
  }
  ASSERT_TRUE(s.fit.press && s.fit.predicted_r_squared);
  EXPECT_NEAR(*s.fit.press, press, 1e-9 * press);
  EXPECT_NEAR(*s.fit.predicted_r_squared, 1.0 - press / s.total.sum_of_squares, 1e-12);
  EXPECT_TRUE(s.fit.leverage_one_runs.empty());
}

TEST(RsmAnova, PartialSumsOfSquaresAreTheExtraSumOfDroppingTheTerm) {
  const Replicated d = replicated_design();
  const ResponseSurface s = fit_replicated(d);
  std::vector<std::vector<double>> X;
  for (const auto& c : d.coded) X.push_back(quad2(c[0], c[1]));
  const double sse_full = sse_of(X, d.y);
  const std::vector<std::string> labels = {"Intercept", "A", "B", "AB", "A^2", "B^2"};
  for (std::size_t drop = 1; drop < labels.size(); ++drop) {
    std::vector<std::vector<double>> Xr;
    for (const auto& row : X) {
      std::vector<double> r;
      for (std::size_t c = 0; c < row.size(); ++c) {
        if (c != drop) r.push_back(row[c]);
      }
      Xr.push_back(r);
    }
    const double extra = sse_of(Xr, d.y) - sse_full;
    const AnovaRow& row = term_row(s, labels[drop]);
    EXPECT_NEAR(row.sum_of_squares, extra, 1e-9 * extra + 1e-12) << labels[drop];
    // F = t^2, and the p values of the two tests agree.
    const Coefficient& c = coef(s, labels[drop]);
    EXPECT_NEAR(*row.F, *c.t * *c.t, 1e-9 * *row.F);
    EXPECT_NEAR(*row.p, *c.p, 1e-9);
  }
}

// ---- the reference calibration table ------------------------------------------------------

const char* const kReference = NTSU_SOURCE_DIR "/field_data/reference/doe_results_calibration.csv";
const std::vector<std::string> kFactors = {"working_velocity_m_per_s", "spring_stiffness_N_per_mm",
                                           "cone_index_MPa"};
const std::vector<std::string> kResponses = {"seeding_intensity_mm", "vertical_force_N",
                                             "max_amplitude_mm"};

TEST(RsmReference, CalibrationTableFitsWithAliasedTermsReported) {
  const RsmStudy st = fit_rsm(Table::read_csv(kReference), {kFactors, kResponses, {}});
  ASSERT_EQ(st.surfaces.size(), 3u);
  EXPECT_EQ(st.runs, 12u);
  for (const ResponseSurface& s : st.surfaces) {
    // 12 runs at 8 distinct settings: 8 estimable terms, the last two squares aliased.
    EXPECT_EQ(s.aliased_terms, (std::vector<std::string>{"B^2", "C^2"})) << s.response;
    EXPECT_EQ(s.coefficients.size(), 8u);
    EXPECT_EQ(s.residual.df, 4u);
    ASSERT_TRUE(s.pure_error.has_value());
    EXPECT_EQ(s.pure_error->df, 4u);  // the five centre runs
    EXPECT_FALSE(s.lack_of_fit.has_value());
    EXPECT_NEAR(s.residual.sum_of_squares, s.pure_error->sum_of_squares,
                1e-9 * s.total.sum_of_squares);
    // The seven runs alone at their settings have leverage 1: PRESS is undefined, not a number.
    EXPECT_EQ(s.fit.leverage_one_runs.size(), 7u);
    EXPECT_FALSE(s.fit.press.has_value());
    EXPECT_FALSE(s.fit.predicted_r_squared.has_value());
    EXPECT_TRUE(std::isfinite(*s.fit.r_squared));
    EXPECT_EQ(s.ranking.size(), 3u);
    for (const Coefficient& c : s.coefficients) EXPECT_TRUE(std::isfinite(c.estimate));
  }
  // Seeding intensity falls with cone index (the study's main finding); it ranks first.
  const ResponseSurface& y1 = st.surfaces[0];
  EXPECT_EQ(y1.ranking[0].factor, "cone_index_MPa");
  EXPECT_LT(y1.main_effects[2].predicted_plus, y1.main_effects[2].predicted_minus);
  const std::string text = rsm_text(st);
  EXPECT_CONTAINS(text, "aliased (not estimable from this design, dropped): B^2, C^2");
  EXPECT_CONTAINS(text, "PRESS and predicted R^2 are not defined");
}

TEST(RsmReference, RunRsmWritesTextAndJsonRecordingInputsAndVersion) {
  const fs::path out = scratch_dir("run");
  const std::string text = run_rsm({kReference, kFactors, kResponses, out, "9.9.9-test", {}});
  ASSERT_TRUE(fs::exists(out / "rsm.txt"));
  ASSERT_TRUE(fs::exists(out / "rsm.json"));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 2u);  // no temporary left behind
  std::stringstream txt;
  txt << std::ifstream(out / "rsm.txt").rdbuf();
  EXPECT_EQ(txt.str(), text);
  const auto j = nlohmann::json::parse(std::ifstream(out / "rsm.json"));
  EXPECT_EQ(j["ntsu_version"], "9.9.9-test");
  EXPECT_EQ(j["command"], "rsm");
  EXPECT_EQ(j["input"], kReference);
  EXPECT_EQ(j["factors"][2]["name"], "cone_index_MPa");
  EXPECT_EQ(j["responses"], kResponses);
  ASSERT_EQ(j["surfaces"].size(), 3u);
  EXPECT_EQ(j["surfaces"][1]["aliased_terms"][0], "B^2");
  EXPECT_TRUE(j["surfaces"][1]["fit"]["press"].is_null());
  EXPECT_EQ(j["surfaces"][1]["fit"]["leverage_one_data_rows"].size(), 7u);
  EXPECT_TRUE(j["surfaces"][1]["anova"]["lack_of_fit"].is_null());
  EXPECT_DOUBLE_EQ(j["surfaces"][0]["anova"]["total"]["sum_of_squares"].get<double>(),
                   fit_rsm(Table::read_csv(kReference), {kFactors, kResponses, {}})
                       .surfaces[0]
                       .total.sum_of_squares);
  fs::remove_all(out);
}

// ---- bad input ----------------------------------------------------------------------------

// Runs run_rsm on `csv_text` and returns the error message; checks nothing was written.
template <typename Error>
std::string bad_run(const std::string& name, const std::string& csv_text,
                    const std::vector<std::string>& factors,
                    const std::vector<std::string>& responses) {
  const fs::path dir = scratch_dir(name);
  const fs::path input = write_text(dir / "in" / (name + ".csv"), csv_text);
  const fs::path out = dir / "out";
  std::string message;
  try {
    (void)run_rsm({input, factors, responses, out, "ntsu", {}});
  } catch (const Error& e) {
    message = e.what();
  }
  EXPECT_FALSE(fs::exists(out)) << name << ": output directory was created";
  fs::remove_all(dir);
  EXPECT_FALSE(message.empty()) << name << ": no error of the expected type";
  return message;
}

const std::string kGood = csv({"a", "b", "y"}, {{1, 1, 3},
                                                {1, 2, 4},
                                                {1, 3, 6},
                                                {2, 1, 3},
                                                {2, 2, 5},
                                                {2, 3, 7},
                                                {3, 1, 4},
                                                {3, 2, 6},
                                                {3, 3, 9},
                                                {2, 2, 5.5}});

TEST(RsmBadInput, UnknownFactorAndResponseNamesListTheColumns) {
  const std::string e = bad_run<RsmError>("unknown", kGood, {"a", "velocity"}, {"y", "depth"});
  EXPECT_CONTAINS(e, "unknown factor 'velocity' (columns: a, b, y)");
  EXPECT_CONTAINS(e, "unknown response 'depth' (columns: a, b, y)");  // both at once
  EXPECT_CONTAINS(e, "unknown.csv");
}

TEST(RsmBadInput, MissingResponseColumn) {
  const std::string e =
      bad_run<RsmError>("missing", csv({"a", "b"}, {{1, 2}}), {"a", "b"}, {"seeding_intensity_mm"});
  EXPECT_CONTAINS(e, "unknown response 'seeding_intensity_mm' (columns: a, b)");
}

TEST(RsmBadInput, NonNumericCellNamesFileLineAndColumn) {
  std::string text = kGood;
  text.replace(text.find("2,2,5\n"), 6, "2,x2,5\n");
  const std::string e = bad_run<TableError>("nonnumeric", text, {"a", "b"}, {"y"});
  EXPECT_CONTAINS(e, "nonnumeric.csv:6: column 'b': 'x2' is not a number");
  const std::string e2 = bad_run<TableError>(
      "emptycell", csv({"a", "b", "y"}, {{1, 2, 3}}) + "4,,6\n", {"a", "b"}, {"y"});
  EXPECT_CONTAINS(e2, "emptycell.csv:3: column 'b': empty cell");
}

TEST(RsmBadInput, FewerRunsThanModelTermsNamesResponseAndCounts) {
  // Six distinct runs for the ten-term quadratic in three factors: nothing left to estimate error.
  const std::string text =
      csv({"a", "b", "c", "y"},
          {{1, 1, 1, 1}, {2, 1, 3, 2}, {3, 2, 1, 4}, {1, 3, 2, 3}, {2, 2, 2, 5}, {3, 3, 3, 2}});
  const std::string e = bad_run<RsmError>("fewruns", text, {"a", "b", "c"}, {"y"});
  EXPECT_CONTAINS(e, "response 'y': 6 runs for 10 model terms (6 estimable, 4 aliased)");
  EXPECT_CONTAINS(e, "0 residual degrees of freedom, at least 2 are needed");
}

TEST(RsmBadInput, ConstantFactorAndConflictingNames) {
  const std::string constant = csv({"a", "b", "y"}, {{1, 5, 1}, {2, 5, 2}, {3, 5, 3}, {4, 5, 4}});
  EXPECT_CONTAINS(bad_run<RsmError>("constant", constant, {"a", "b"}, {"y"}),
                  "factor 'b' has the same value (5) in all 4 runs");
  const std::string e = bad_run<RsmError>("conflict", kGood, {"a", "a", "y"}, {"y"});
  EXPECT_CONTAINS(e, "factor 'a' is given twice");
  EXPECT_CONTAINS(e, "'y' is both a factor and a response");
  EXPECT_CONTAINS(bad_run<RsmError>("none", kGood, {}, {"y"}), "no factors given");
}

TEST(RsmBadInput, UnreadableInputWritesNothing) {
  const std::string e = bad_run<TableError>("unreadable", "", {"a"}, {"y"});
  EXPECT_CONTAINS(e, "empty table");
  const fs::path out = scratch_dir("unreadable_out");
  EXPECT_THROW((void)run_rsm({"/nonexistent-ntsu/in.csv", {"a"}, {"y"}, out, "ntsu", {}}),
               TableError);
  EXPECT_FALSE(fs::exists(out));
}

TEST(RsmBadInput, OtherFilesInAnExistingOutputDirectoryAreLeftAlone) {
  const fs::path dir = scratch_dir("existing");
  write_text(dir / "keep.txt", "keep");
  const fs::path input = write_text(dir / "in.csv", "a,y\n1,x\n");
  EXPECT_THROW((void)run_rsm({input, {"a"}, {"y"}, dir, "ntsu", {}}), TableError);
  EXPECT_FALSE(fs::exists(dir / "rsm.txt"));
  EXPECT_FALSE(fs::exists(dir / "rsm.json"));
  EXPECT_TRUE(fs::exists(dir / "keep.txt"));
  fs::remove_all(dir);
}

}  // namespace

// ---- replicated rows (means of replicates, ntsu doe --replicates) ---------------------------

namespace replicates {

/// Observations at known settings: a quadratic in two factors on a 3 x 3 grid, the centre setting
/// in three rows (so rows with identical settings group too), each row with 1 to 4 observations
/// of noise (a fixed sequence) and a cubic term that shows as lack of fit.
struct Observations {
  std::vector<std::vector<double>> setting;  ///< per row: X1, X2
  std::vector<std::vector<double>> y;        ///< per row: its observations
};

Observations observations() {
  Observations o;
  const int counts[] = {3, 1, 2, 4, 2, 3, 1, 2, 3, 2, 4};
  std::size_t row = 0;
  double phase = 0.0;
  auto add = [&](double x1, double x2) {
    o.setting.push_back({x1, x2});
    std::vector<double> ys;
    for (int j = 0; j < counts[row]; ++j) {
      phase += 1.0;
      const double c1 = (x1 - 20.0) / 10.0, c2 = (x2 - 3.0) / 2.0;
      ys.push_back(5.0 + 1.5 * c1 - 0.8 * c2 + 0.6 * c1 * c2 + 1.2 * c1 * c1 - 0.4 * c2 * c2 + 0.5 * c1 * c1 * c1 +
                   0.3 * std::sin(17.3 * phase + 1.1));
    }
    o.y.push_back(ys);
    ++row;
  };
  for (double x1 : {10.0, 20.0, 30.0}) {
    for (double x2 : {1.0, 3.0, 5.0}) add(x1, x2);
  }
  add(20.0, 3.0);
  add(20.0, 3.0);
  return o;
}

/// One row per observation: the existing identical-settings path.
Table individual(const Observations& o) {
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i < o.y.size(); ++i) {
    for (double v : o.y[i]) rows.push_back({o.setting[i][0], o.setting[i][1], v});
  }
  return Table::parse_csv(csv({"X1", "X2", "y"}, rows), "individual.csv");
}

/// One row per setting row: mean, sample sd (empty for one observation) and count.
Table collapsed(const Observations& o) {
  std::ostringstream out;
  out << std::setprecision(17) << "X1,X2,y,replicates,y_sd\n";
  for (std::size_t i = 0; i < o.y.size(); ++i) {
    const double n = static_cast<double>(o.y[i].size());
    double m = 0.0, ss = 0.0;
    for (double v : o.y[i]) m += v;
    m /= n;
    for (double v : o.y[i]) ss += (v - m) * (v - m);
    out << o.setting[i][0] << "," << o.setting[i][1] << "," << m << "," << o.y[i].size() << ",";
    if (o.y[i].size() > 1) out << std::sqrt(ss / (n - 1.0));
    out << "\n";
  }
  return Table::parse_csv(out.str(), "collapsed.csv");
}

void expect_close(std::optional<double> a, std::optional<double> b, const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (a) {
    EXPECT_NEAR(*a, *b, 1e-9 * std::max({1.0, std::fabs(*a), std::fabs(*b)})) << what;
  }
}

void expect_same_row(const AnovaRow& a, const AnovaRow& b) {
  EXPECT_EQ(a.source, b.source);
  expect_close(a.sum_of_squares, b.sum_of_squares, a.source + " SS");
  EXPECT_EQ(a.df, b.df) << a.source;
  expect_close(a.mean_square, b.mean_square, a.source + " MS");
  expect_close(a.F, b.F, a.source + " F");
  expect_close(a.p, b.p, a.source + " p");
}

}  // namespace replicates

TEST(RsmReplicates, MeansOfReplicatesFitAsTheIndividualObservations) {
  using namespace replicates;
  const Observations o = observations();
  const RsmSpec spec{{"X1", "X2"}, {"y"}, {}};
  const RsmStudy ind = fit_rsm(individual(o), spec);
  const RsmStudy col = fit_rsm(collapsed(o), spec);
  EXPECT_FALSE(ind.replicated);
  ASSERT_TRUE(col.replicated);
  EXPECT_EQ(col.runs, 11u);
  EXPECT_EQ(col.observations, 27u);
  EXPECT_EQ(ind.runs, 27u);
  const ResponseSurface& a = ind.surfaces.at(0);
  const ResponseSurface& b = col.surfaces.at(0);
  EXPECT_EQ(b.observations, 27u);
  ASSERT_EQ(a.coefficients.size(), b.coefficients.size());
  for (std::size_t c = 0; c < a.coefficients.size(); ++c) {
    const std::string& t = a.coefficients[c].term;
    EXPECT_EQ(t, b.coefficients[c].term);
    expect_close(a.coefficients[c].estimate, b.coefficients[c].estimate, t + " estimate");
    expect_close(a.coefficients[c].standard_error, b.coefficients[c].standard_error, t + " se");
    expect_close(a.coefficients[c].t, b.coefficients[c].t, t + " t");
    expect_close(a.coefficients[c].p, b.coefficients[c].p, t + " p");
  }
  for (std::size_t c = 0; c < a.actual_coefficients.size(); ++c)
    expect_close(a.actual_coefficients[c].value, b.actual_coefficients.at(c).value, a.actual_coefficients[c].term);
  expect_same_row(a.model, b.model);
  ASSERT_EQ(a.term_rows.size(), b.term_rows.size());
  for (std::size_t r = 0; r < a.term_rows.size(); ++r) expect_same_row(a.term_rows[r], b.term_rows[r]);
  expect_same_row(a.residual, b.residual);
  ASSERT_TRUE(a.pure_error && b.pure_error && a.lack_of_fit && b.lack_of_fit);
  // 27 observations at 9 distinct settings: pure error 18 df, lack of fit 9 - 6 = 3 df
  EXPECT_EQ(b.pure_error->df, 18u);
  EXPECT_EQ(b.lack_of_fit->df, 3u);
  EXPECT_GT(*b.lack_of_fit->F, 1.0);
  expect_same_row(*a.pure_error, *b.pure_error);
  expect_same_row(*a.lack_of_fit, *b.lack_of_fit);
  expect_same_row(a.total, b.total);
  expect_close(a.fit.r_squared, b.fit.r_squared, "R^2");
  expect_close(a.fit.adjusted_r_squared, b.fit.adjusted_r_squared, "adjusted R^2");
  expect_close(a.fit.predicted_r_squared, b.fit.predicted_r_squared, "predicted R^2");
  expect_close(a.fit.press, b.fit.press, "PRESS");
  expect_close(a.fit.std_dev, b.fit.std_dev, "std dev");
  expect_close(a.fit.mean, b.fit.mean, "mean");
  expect_close(a.fit.cv_percent, b.fit.cv_percent, "C.V.");
  ASSERT_EQ(a.main_effects.size(), b.main_effects.size());
  for (std::size_t f = 0; f < a.main_effects.size(); ++f) {
    expect_close(a.main_effects[f].predicted_plus, b.main_effects[f].predicted_plus, "main effect +1");
    ASSERT_EQ(a.main_effects[f].level_means.size(), b.main_effects[f].level_means.size());
    for (std::size_t l = 0; l < a.main_effects[f].level_means.size(); ++l) {
      expect_close(a.main_effects[f].level_means[l].mean, b.main_effects[f].level_means[l].mean, "level mean");
      EXPECT_EQ(a.main_effects[f].level_means[l].runs, b.main_effects[f].level_means[l].runs);
    }
  }
  for (std::size_t r = 0; r < a.ranking.size(); ++r) {
    EXPECT_EQ(a.ranking[r].factor, b.ranking[r].factor);
    expect_close(a.ranking[r].partial_ss, b.ranking[r].partial_ss, "ranking " + a.ranking[r].factor);
  }
  // The report says so.
  EXPECT_CONTAINS(rsm_text(col), "27 observations");
  const auto j = rsm_json(col, "test");
  EXPECT_EQ(j["replicates"]["observations"], 27);
  EXPECT_EQ(j["surfaces"][0]["observations"], 27);
  EXPECT_FALSE(rsm_json(ind, "test").contains("replicates"));
  // Ignoring the replicates: 11 rows, other pure error.
  RsmSpec plain = spec;
  plain.use_replicates = false;
  const RsmStudy rows_only = fit_rsm(collapsed(o), plain);
  EXPECT_FALSE(rows_only.replicated);
  EXPECT_EQ(rows_only.surfaces.at(0).residual.df, 5u);
}

TEST(RsmReplicates, BadReplicateColumnsAreNamed) {
  const RsmSpec spec{{"X1", "X2"}, {"y"}, {}};
  const std::string head = "X1,X2,y,replicates";
  auto table = [&](const std::string& header, const std::string& body) {
    return Table::parse_csv(header + "\n" + body, "t.csv");
  };
  std::string body;
  for (int i = 0; i < 9; ++i) body += fmt::format("{},{},{},2\n", i % 3, i / 3, i * 0.5 + (i % 2) * i);
  try {
    (void)fit_rsm(table(head, body), spec);
    ADD_FAILURE() << "a missing y_sd column was accepted";
  } catch (const RsmError& e) {
    EXPECT_CONTAINS(e.what(), "'y_sd'");
  }
  std::string bad;
  for (int i = 0; i < 9; ++i)
    bad += fmt::format("{},{},{},{},{}\n", i % 3, i / 3, i * 0.5 + (i % 2) * i, i == 4 ? "2.5" : "2", i == 6 ? "" : "0.1");
  try {
    (void)fit_rsm(table(head + ",y_sd", bad), spec);
    ADD_FAILURE() << "a fractional count and an empty sd of 2 replicates were accepted";
  } catch (const RsmError& e) {
    EXPECT_CONTAINS(e.what(), "t.csv:6: column 'replicates': 2.5");
    EXPECT_CONTAINS(e.what(), "t.csv:8: column 'y_sd': empty");
  }
}
