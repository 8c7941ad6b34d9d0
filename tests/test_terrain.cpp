// Seeded roughness (ISO 8608) and Gaussian fields, synthesized by FFTW.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "ntsu/soil_surrogate/terrain.hpp"

using namespace ntsu::soil_surrogate;

namespace {
double variance(const std::vector<double>& v) {
  const double m = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size());
}
}  // namespace

TEST(Roughness, Iso8608ClassValues) {
  EXPECT_DOUBLE_EQ(*iso8608_class_psd("A"), 16e-6);
  EXPECT_DOUBLE_EQ(*iso8608_class_psd("B"), 64e-6);
  EXPECT_DOUBLE_EQ(*iso8608_class_psd("c"), 256e-6);
  EXPECT_DOUBLE_EQ(*iso8608_class_psd("D"), 1024e-6);
  EXPECT_FALSE(iso8608_class_psd("I").has_value());
  EXPECT_FALSE(iso8608_class_psd("").has_value());
  EXPECT_FALSE(iso8608_class_psd("AB").has_value());
}

TEST(Roughness, VarianceEqualsTheIntegralOfThePsdOverTheBand) {
  RoughnessSpec spec;  // class B, w = 2, up to 5 cycles/m
  const FieldGrid grid = grid_covering(0.0, 40.0, 0.02);
  const PeriodicProfile h = synthesize_roughness(spec, grid, 42);
  const double L = grid.spacing_m * static_cast<double>(grid.samples), dn = 1.0 / L;
  double expected = 0.0;
  for (std::size_t k = 1; k < grid.samples / 2; ++k) {
    const double n = static_cast<double>(k) * dn;
    if (n > spec.max_wavenumber_cycles_per_m) break;
    expected += spec.psd_at_n0_m3 * std::pow(n / 0.1, -2.0) * dn;
  }
  EXPECT_NEAR(variance(h.samples()), expected, 1e-9 * expected);  // Parseval: exact
  EXPECT_GT(std::sqrt(expected), 1e-3);  // millimetres, as a class-B field should be
}

TEST(Roughness, ReproducibleFromTheSeed) {
  const FieldGrid grid = grid_covering(-2.0, 20.0, 0.02);
  const auto a = synthesize_roughness({}, grid, 7), b = synthesize_roughness({}, grid, 7);
  const auto c = synthesize_roughness({}, grid, 8);
  EXPECT_EQ(a.samples(), b.samples());
  EXPECT_NE(a.samples(), c.samples());
  EXPECT_NE(derive_seed(1, 1), derive_seed(1, 2));
  EXPECT_NE(derive_seed(1, 1), derive_seed(2, 1));
}

TEST(PeriodicProfile, InterpolatesThroughTheSamplesWithAConsistentSlope) {
  std::vector<double> v(64);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::sin(0.3 * static_cast<double>(i)) + 0.1 * static_cast<double>(i % 5);
  const PeriodicProfile p(-1.0, 0.05, v);
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_NEAR(p.value(-1.0 + 0.05 * static_cast<double>(i)), v[i], 1e-12);
  // periodic
  EXPECT_NEAR(p.value(-1.0 + 0.05 * 64 + 0.0123), p.value(-1.0 + 0.0123), 1e-12);
  EXPECT_NEAR(p.value(-1.0 - 0.05 * 64 + 0.0123), p.value(-1.0 + 0.0123), 1e-12);
  for (double x : {0.013, 0.4, 1.234}) {
    const double h = 1e-7;
    EXPECT_NEAR(p.slope(x), (p.value(x + h) - p.value(x - h)) / (2 * h), 1e-5);
  }
}

TEST(PeriodicProfile, OnePlaceServesEveryProfileOnTheGrid) {
  // The soil looks its roughness and its Gaussian up once for both: the values by place are the
  // values by x, bit for bit, here and a period away on either side.
  std::vector<double> a(64), b(64);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = std::sin(0.3 * static_cast<double>(i));
    b[i] = std::cos(0.7 * static_cast<double>(i)) + 0.2 * static_cast<double>(i % 3);
  }
  const PeriodicProfile p(-1.0, 0.05, a), q(-1.0, 0.05, b), other(-1.0, 0.04, b);
  EXPECT_TRUE(p.same_grid(q));
  EXPECT_FALSE(p.same_grid(other));
  for (double x : {-4.2, -1.0, -0.973, 0.0, 0.5, 1.2345, 2.2, 5.0}) {
    const PeriodicProfile::Place at = p.place(x);
    for (const PeriodicProfile* f : {&p, &q}) {
      double v1, s1, v2, s2;
      f->evaluate(x, v1, s1);
      f->evaluate(at, v2, s2);
      EXPECT_EQ(v1, v2) << x;
      EXPECT_EQ(s1, s2) << x;
      EXPECT_EQ(f->value(at), v1) << x;
      EXPECT_EQ(f->value(x), v1) << x;
    }
  }
}

TEST(PeriodicProfile, CurvatureIsContinuousAcrossNodes) {
  // C2: the one-sided second derivatives at a node agree (a C1 cubic would jump there).
  std::vector<double> v(32);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = (i % 3 == 0 ? 1.0 : 0.0) + 0.01 * static_cast<double>(i * i % 7);
  const PeriodicProfile p(0.0, 0.1, v);
  const double h = 1e-4;
  for (double node : {0.3, 1.1, 3.1 /* wraps to the first node */}) {
    const double right = (p.slope(node + h) - p.slope(node)) / h;
    const double left = (p.slope(node) - p.slope(node - h)) / h;
    EXPECT_NEAR(right, left, 1e-2 * (std::abs(right) + 1.0)) << "node " << node;
  }
}

TEST(GaussianField, UnitVarianceAndCorrelationLength) {
  const FieldGrid grid = grid_covering(0.0, 1000.0, 0.02);
  const PeriodicProfile g = synthesize_gaussian_field(0.2, 5.0, grid, 11);
  const auto& s = g.samples();
  EXPECT_NEAR(variance(s), 1.0, 1e-9);
  // correlation at one correlation length: exp(-1) = 0.37 for the unfiltered field; the
  // band limit (waves shorter than 0.2 m removed) raises it a little.
  const std::size_t lag = 10;  // 0.2 m
  double c = 0;
  for (std::size_t i = 0; i < s.size(); ++i) c += s[i] * s[(i + lag) % s.size()];
  c /= static_cast<double>(s.size());
  EXPECT_GT(c, 0.30);
  EXPECT_LT(c, 0.50);
}
