// Morris elementary effects (issue 13) against models whose effects are known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "ntsu/errors.hpp"
#include "ntsu/sensitivity/morris.hpp"

using namespace ntsu::studies;

namespace {

std::vector<MorrisFactor> cube(std::size_t k, double lo, double hi) {
  std::vector<MorrisFactor> f;
  for (std::size_t i = 0; i < k; ++i) f.push_back({"x" + std::to_string(i + 1), lo, hi});
  return f;
}

}  // namespace

TEST(Morris, TrajectoriesStepOneFactorAtATimeByDeltaOnTheGrid) {
  MorrisOptions o;
  o.trajectories = 30;
  o.levels = 6;
  const MorrisDesign d = morris_design(cube(5, 0, 1), o);
  EXPECT_DOUBLE_EQ(d.delta, 6.0 / 10.0);
  ASSERT_EQ(d.trajectories.size(), 30u);
  std::set<double> seen;
  for (const MorrisTrajectory& t : d.trajectories) {
    ASSERT_EQ(t.points.size(), 6u);
    EXPECT_EQ(std::set<std::size_t>(t.order.begin(), t.order.end()).size(), 5u);  // each factor once
    for (std::size_t s = 0; s < t.points.size(); ++s) {
      for (double u : t.points[s]) {
        EXPECT_GE(u, 0.0);
        EXPECT_LE(u, 1.0);
        EXPECT_NEAR(u * 5.0, std::round(u * 5.0), 1e-12);  // a level of the 6-level grid
        seen.insert(u);
      }
      if (s == 0) continue;
      for (std::size_t j = 0; j < 5; ++j) {
        const double step = t.points[s][j] - t.points[s - 1][j];
        if (j == t.order[s - 1]) EXPECT_NEAR(std::abs(step), d.delta, 1e-12);
        else EXPECT_EQ(step, 0.0);
      }
    }
  }
  EXPECT_EQ(seen.size(), 6u);  // every level is visited
  // the seed fixes the design; another seed gives another
  const MorrisDesign again = morris_design(cube(5, 0, 1), o);
  EXPECT_EQ(again.trajectories[7].points, d.trajectories[7].points);
  // std::mt19937_64's sequence is fixed by the standard and the draws are portable: the first
  // trajectory of seed 1 is pinned (levels 0..5), the same with every compiler and library
  EXPECT_EQ(d.trajectories[0].points[0], (std::vector<double>{1.0, 0.6, 0.0, 1.0, 0.4}));
  EXPECT_EQ(d.trajectories[0].order, (std::vector<std::size_t>{0, 4, 2, 3, 1}));
  o.seed = 2;
  EXPECT_NE(morris_design(cube(5, 0, 1), o).trajectories[0].points, d.trajectories[0].points);
}

TEST(Morris, LinearModelEffectsAreTheCoefficientTimesTheRangeWithSigmaZero) {
  const std::vector<double> c{1.0, -2.0, 0.5, 3.0, 0.0};
  const std::vector<MorrisFactor> f{{"a", 0.0, 1.0}, {"b", 10.0, 10.5}, {"c", -2.0, 2.0}, {"d", 1.0, 1.25}, {"e", 0, 7}};
  const MorrisModel m = [&](const std::vector<double>& x) {
    double y = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) y += c[i] * x[i];
    return std::vector<double>{y, 2.0 * y + 5.0};
  };
  for (int levels : {2, 4, 8}) {
    MorrisOptions o;
    o.trajectories = 12;
    o.levels = levels;
    o.bootstrap = 50;
    const MorrisResult r = morris_effects(f, {"y", "z"}, m, o);
    EXPECT_EQ(r.evaluations, 12u * 6u);
    EXPECT_EQ(r.failed_evaluations, 0u);
    for (std::size_t q = 0; q < 2; ++q) {
      for (std::size_t i = 0; i < c.size(); ++i) {
        const MorrisEffect& e = r.effects[q].factors[i];
        const double ee = (q == 0 ? 1.0 : 2.0) * c[i] * (f[i].high - f[i].low);
        const double tol = 1e-9 * (1.0 + std::abs(f[i].low) + std::abs(f[i].high));
        EXPECT_NEAR(e.mu, ee, tol) << "levels " << levels << " factor " << i;
        EXPECT_NEAR(e.mu_star, std::abs(ee), tol);
        EXPECT_NEAR(e.sigma, 0.0, tol);
        EXPECT_NEAR(e.mu_star_ci_low, std::abs(ee), tol);
        EXPECT_NEAR(e.mu_star_ci_high, std::abs(ee), tol);
        EXPECT_EQ(e.effects, 12u);
        EXPECT_EQ(e.left_out, 0u);
      }
    }
  }
}

TEST(Morris, InteractionAndCurvatureGiveTheEffectsOfTheirFormulas) {
  // y = x1 x2 + x3^2 + 4 x4 on [0, 1]^4: EE1 = x2, EE2 = x1 (at the step), EE3 = 2 min(x3) + Delta,
  // EE4 = 4; so sigma1, sigma2, sigma3 > 0 and sigma4 = 0
  const MorrisModel m = [](const std::vector<double>& x) {
    return std::vector<double>{x[0] * x[1] + x[2] * x[2] + 4.0 * x[3]};
  };
  MorrisOptions o;
  o.trajectories = 40;
  o.levels = 4;
  o.bootstrap = 200;
  const MorrisResult r = morris_effects(cube(4, 0, 1), {"y"}, m, o);
  // the expected effects, from the same trajectories
  std::vector<std::vector<double>> ee(4);
  for (const MorrisTrajectory& t : r.design.trajectories) {
    for (std::size_t s = 1; s < t.points.size(); ++s) {
      const std::size_t j = t.order[s - 1];
      const auto& x = t.points[s - 1];
      if (j == 0) ee[0].push_back(x[1]);
      if (j == 1) ee[1].push_back(x[0]);
      if (j == 2) ee[2].push_back(2.0 * std::min(x[2], t.points[s][2]) + r.design.delta);
      if (j == 3) ee[3].push_back(4.0);
    }
  }
  for (std::size_t j = 0; j < 4; ++j) {
    double mu = 0.0, ss = 0.0;
    for (double v : ee[j]) mu += v / 40.0;
    for (double v : ee[j]) ss += (v - mu) * (v - mu);
    const MorrisEffect& e = r.effects[0].factors[j];
    EXPECT_NEAR(e.mu, mu, 1e-12) << j;
    EXPECT_NEAR(e.mu_star, mu, 1e-12) << j;  // all effects >= 0
    EXPECT_NEAR(e.sigma, std::sqrt(ss / 39.0), 1e-12) << j;
    EXPECT_LE(e.mu_star_ci_low, e.mu_star);
    EXPECT_GE(e.mu_star_ci_high, e.mu_star);
  }
  for (std::size_t j = 0; j < 3; ++j) EXPECT_GT(r.effects[0].factors[j].sigma, 0.1) << j;
  EXPECT_LT(r.effects[0].factors[3].sigma, 1e-12);
  EXPECT_LT(r.effects[0].factors[0].mu_star_ci_low, r.effects[0].factors[0].mu_star_ci_high);
}

TEST(Morris, SobolGFunctionRankingAndIshigamiInteraction) {
  // Sobol's g-function (Saltelli et al. 2008): a = 0, 1, 4.5, 9, 99, ...: importance falls with a
  const std::vector<double> a{0, 1, 4.5, 9, 99, 99, 99, 99};
  const MorrisModel g = [&](const std::vector<double>& x) {
    double y = 1.0;
    for (std::size_t i = 0; i < x.size(); ++i) y *= (std::abs(4.0 * x[i] - 2.0) + a[i]) / (1.0 + a[i]);
    return std::vector<double>{y};
  };
  MorrisOptions o;
  o.trajectories = 40;
  o.candidates = 200;
  const MorrisResult r = morris_effects(cube(8, 0, 1), {"g"}, g, o);
  const auto& e = r.effects[0].factors;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_GT(e[i].mu_star, e[i + 1].mu_star) << i;
  for (std::size_t i = 4; i < 8; ++i) EXPECT_LT(e[i].mu_star_ci_high, e[3].mu_star_ci_low) << i;
  EXPECT_GT(e[1].mu_star_ci_low, e[2].mu_star_ci_high);

  // Ishigami: x3 acts only with x1 (b x3^4 sin x1): its mean effect cancels, sigma > mu*; every
  // effect of x1 is positive on the 4-level grid (mu = mu*)
  const double pi = std::numbers::pi;
  const MorrisModel ish = [](const std::vector<double>& x) {
    return std::vector<double>{std::sin(x[0]) + 7.0 * std::pow(std::sin(x[1]), 2) +
                               0.1 * std::pow(x[2], 4) * std::sin(x[0])};
  };
  MorrisOptions oi;
  oi.trajectories = 50;
  const MorrisResult ri = morris_effects(cube(3, -pi, pi), {"y"}, ish, oi);
  const auto& x = ri.effects[0].factors;
  EXPECT_DOUBLE_EQ(x[0].mu, x[0].mu_star);
  EXPECT_LT(std::abs(x[2].mu), 0.5 * x[2].mu_star);
  EXPECT_GT(x[2].sigma, x[2].mu_star);
}

TEST(Morris, OptimizedTrajectoriesSpreadMoreThanRandomOnes) {
  MorrisOptions o;
  o.trajectories = 10;
  const MorrisDesign random = morris_design(cube(6, 0, 1), o);  // also the first 10 candidates below
  o.candidates = 100;
  const MorrisDesign best = morris_design(cube(6, 0, 1), o);
  ASSERT_EQ(best.chosen.size(), 10u);
  EXPECT_EQ(std::set<std::size_t>(best.chosen.begin(), best.chosen.end()).size(), 10u);
  EXPECT_TRUE(std::is_sorted(best.chosen.begin(), best.chosen.end()));
  EXPECT_LT(best.chosen.back(), 100u);
  EXPECT_GT(best.spread, 1.05 * random.spread);
  double s = 0.0;
  for (std::size_t a = 0; a < 10; ++a)
    for (std::size_t b = a + 1; b < 10; ++b)
      s += std::pow(trajectory_distance(best.trajectories[a], best.trajectories[b]), 2);
  EXPECT_NEAR(best.spread, std::sqrt(s), 1e-9 * best.spread);
}

TEST(Morris, SameResultsWhateverTheThreadCountAndFailedPointsAreLeftOut) {
  const MorrisModel m = [](const std::vector<double>& x) {
    if (x[0] > 0.9) throw std::runtime_error("no solution here");
    return std::vector<double>{x[0] * x[1] + x[2], x[1] > 0.9 ? NAN : x[2]};
  };
  MorrisOptions o;
  o.trajectories = 30;
  o.bootstrap = 100;
  o.jobs = 1;
  const MorrisResult one = morris_effects(cube(3, 0, 1), {"y", "z"}, m, o);
  o.jobs = 2;
  const MorrisResult two = morris_effects(cube(3, 0, 1), {"y", "z"}, m, o);
  EXPECT_GT(one.failed_evaluations, 0u);
  for (std::size_t q = 0; q < 2; ++q) {
    std::size_t left_out = 0;
    for (std::size_t j = 0; j < 3; ++j) {
      const MorrisEffect& a = one.effects[q].factors[j];
      const MorrisEffect& b = two.effects[q].factors[j];
      EXPECT_EQ(a.effects + a.left_out, 30u);
      left_out += a.left_out;
      EXPECT_EQ(a.mu_star, b.mu_star);
      EXPECT_EQ(a.sigma, b.sigma);
      EXPECT_EQ(a.mu_star_ci_low, b.mu_star_ci_low);
      EXPECT_EQ(a.mu_star_ci_high, b.mu_star_ci_high);
    }
    EXPECT_GT(left_out, 0u) << q;
  }
  // z = x3 where it is finite: its effects of x3 that are left are exactly 1
  EXPECT_DOUBLE_EQ(one.effects[1].factors[2].mu, 1.0);
  EXPECT_EQ(one.effects[1].factors[2].sigma, 0.0);
}

TEST(Morris, BadInputIsRefusedNamingTheOption) {
  const MorrisModel m = [](const std::vector<double>& x) { return std::vector<double>{x[0]}; };
  const auto message = [&](std::vector<MorrisFactor> f, MorrisOptions o) {
    try {
      (void)morris_effects(f, {"y"}, m, o);
    } catch (const ntsu::InputError& e) {
      return std::string(e.what());
    }
    return std::string("not refused");
  };
  MorrisOptions o;
  for (int levels : {3, 0, 1, -2}) {
    o.levels = levels;
    EXPECT_NE(message(cube(3, 0, 1), o).find("levels: p must be even"), std::string::npos) << levels;
  }
  o.levels = 4;
  o.trajectories = 1;
  EXPECT_NE(message(cube(3, 0, 1), o).find("trajectories"), std::string::npos);
  o.trajectories = 10;
  o.candidates = 10;
  EXPECT_NE(message(cube(3, 0, 1), o).find("candidates"), std::string::npos);
  o.candidates = 5000;  // 5000^2 51^2 50 / 2 distance terms: too many
  EXPECT_NE(message(cube(50, 0, 1), o).find("at most"), std::string::npos);
  o.candidates = 0;
  EXPECT_NE(message(cube(1, 0, 1), o).find("at least 2"), std::string::npos);
  EXPECT_NE(message({{"a", 1, 1}, {"b", 0, 1}}, o).find("factor 'a'"), std::string::npos);
  o.bootstrap = -1;
  EXPECT_NE(message(cube(2, 0, 1), o).find("bootstrap"), std::string::npos);
}
