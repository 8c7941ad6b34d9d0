// Sobol indices (issue 13) against functions whose indices are known analytically.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "ntsu/errors.hpp"
#include "ntsu/sensitivity/sobol.hpp"

using namespace ntsu::studies;

namespace {

constexpr double kPi = std::numbers::pi;

std::vector<SobolFactor> cube(std::size_t k, double lo, double hi) {
  std::vector<SobolFactor> f;
  for (std::size_t i = 0; i < k; ++i) f.push_back({"x" + std::to_string(i + 1), lo, hi});
  return f;
}

}  // namespace

TEST(Sobol, IshigamiIndicesWithinOneHundredthAtTwoToTheFourteen) {
  // f = sin x1 + a sin^2 x2 + b x3^4 sin x1 on [-pi, pi]^3, a = 7, b = 0.1 (Ishigami and Homma 1990)
  const double a = 7.0, b = 0.1;
  const SobolModel f = [&](const std::vector<double>& x) {
    return std::vector<double>{std::sin(x[0]) + a * std::pow(std::sin(x[1]), 2) + b * std::pow(x[2], 4) * std::sin(x[0])};
  };
  const double pi4 = std::pow(kPi, 4), pi8 = std::pow(kPi, 8);
  const double v1 = 0.5 * std::pow(1.0 + b * pi4 / 5.0, 2), v2 = a * a / 8.0, v13 = b * b * pi8 * (1.0 / 18.0 - 1.0 / 50.0);
  const double v = v1 + v2 + v13;
  SobolOptions o;
  o.samples = 1 << 14;
  o.bootstrap = 20;
  o.jobs = 2;
  const SobolResult r = sobol_indices(cube(3, -kPi, kPi), {"y"}, f, o);
  ASSERT_EQ(r.indices.size(), 1u);
  const SobolResponse& s = r.indices[0];
  EXPECT_EQ(r.evaluations, (2u * 3u + 2u) * o.samples);
  EXPECT_NEAR(s.first[0].value, v1 / v, 0.01);
  EXPECT_NEAR(s.first[1].value, v2 / v, 0.01);
  EXPECT_NEAR(s.first[2].value, 0.0, 0.01);
  EXPECT_NEAR(s.total[0].value, (v1 + v13) / v, 0.01);
  EXPECT_NEAR(s.total[1].value, v2 / v, 0.01);
  EXPECT_NEAR(s.total[2].value, v13 / v, 0.01);
  EXPECT_NEAR(s.second[0][2].value, v13 / v, 0.02);  // the only interaction
  EXPECT_NEAR(s.second[0][1].value, 0.0, 0.02);
  EXPECT_NEAR(s.second[1][2].value, 0.0, 0.02);
  EXPECT_NEAR(s.variance, v, 0.02 * v);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_LE(s.first[i].ci_low, s.first[i].value);
    EXPECT_GE(s.first[i].ci_high, s.first[i].value);
  }
  ASSERT_EQ(s.convergence.size(), 4u);
  EXPECT_EQ(s.convergence.back().samples, o.samples);
  EXPECT_DOUBLE_EQ(s.convergence.back().first[1], s.first[1].value);
}

TEST(Sobol, LinearModelIndicesAreTheSquaredNormalizedCoefficients) {
  // y = sum c_i x_i, x_i ~ U(0, w_i): S_i = ST_i = c_i^2 w_i^2 / sum(c_j^2 w_j^2), no interactions
  const std::vector<double> c{1.0, -2.0, 0.5, 3.0};
  const std::vector<double> w{1.0, 0.5, 2.0, 0.25};
  std::vector<SobolFactor> f;
  double total = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    f.push_back({"x" + std::to_string(i), 0.0, w[i]});
    total += c[i] * c[i] * w[i] * w[i];
  }
  const SobolModel m = [&](const std::vector<double>& x) {
    double y = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) y += c[i] * x[i];
    return std::vector<double>{y, 2.0 * y + 5.0};  // an affine copy has the same indices
  };
  SobolOptions o;
  o.samples = 1 << 13;
  o.bootstrap = 0;
  o.second_order = false;
  const SobolResult r = sobol_indices(f, {"y", "z"}, m, o);
  EXPECT_EQ(r.evaluations, (4u + 2u) * o.samples);
  for (const SobolResponse& s : r.indices) {
    for (std::size_t i = 0; i < c.size(); ++i) {
      const double expected = c[i] * c[i] * w[i] * w[i] / total;
      EXPECT_NEAR(s.first[i].value, expected, 0.01) << s.response << " x" << i;
      EXPECT_NEAR(s.total[i].value, expected, 0.01) << s.response << " x" << i;
    }
  }
}

TEST(Sobol, SameResultsWhateverTheThreadCountAndFailedPointsAreLeftOut) {
  const SobolModel m = [](const std::vector<double>& x) {
    if (x[0] > 0.95) throw std::runtime_error("no solution here");
    return std::vector<double>{x[0] * x[1] + x[1]};
  };
  SobolOptions o;
  o.samples = 256;
  o.bootstrap = 10;
  o.jobs = 1;
  const SobolResult one = sobol_indices(cube(2, 0.0, 1.0), {"y"}, m, o);
  o.jobs = 2;
  const SobolResult two = sobol_indices(cube(2, 0.0, 1.0), {"y"}, m, o);
  EXPECT_GT(one.failed_evaluations, 0u);
  EXPECT_LT(one.indices[0].rows_used, o.samples);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(one.indices[0].first[i].value, two.indices[0].first[i].value);
    EXPECT_EQ(one.indices[0].total[i].ci_high, two.indices[0].total[i].ci_high);
  }
}

TEST(Sobol, BadInputIsRefusedNamingTheOption) {
  const SobolModel m = [](const std::vector<double>& x) { return std::vector<double>{x[0]}; };
  const auto message = [&](std::vector<SobolFactor> f, SobolOptions o) {
    try {
      (void)sobol_indices(f, {"y"}, m, o);
    } catch (const ntsu::InputError& e) {
      return std::string(e.what());
    }
    return std::string("not refused");
  };
  SobolOptions o;
  o.samples = 1000;
  EXPECT_NE(message(cube(3, 0, 1), o).find("power of 2"), std::string::npos);
  o.samples = 64;
  EXPECT_NE(message(cube(1, 0, 1), o).find("at least 2"), std::string::npos);
  EXPECT_NE(message({{"a", 1, 1}, {"b", 0, 1}}, o).find("factor 'a'"), std::string::npos);
  o.bootstrap = -1;
  EXPECT_NE(message(cube(2, 0, 1), o).find("bootstrap"), std::string::npos);
}
