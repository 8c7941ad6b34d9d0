// The runtime reduced soil law (MODEL.md section 5).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ntsu/field_data/cards.hpp"
#include "ntsu/soil_surrogate/surrogate_soil.hpp"

using namespace ntsu;
using soil_surrogate::ConeIndexProfile;

TEST(ConeIndexProfile, PointValuesAndDepthMeansOfALinearProfile) {
  // CI(z) = 0.1 MPa + 2 MPa/m z over 0..0.1 m, constant beyond
  const ConeIndexProfile p({0.0, 0.05, 0.1}, {0.1e6, 0.2e6, 0.3e6});
  EXPECT_DOUBLE_EQ(p.at(0.025), 0.15e6);
  EXPECT_DOUBLE_EQ(p.at(0.2), 0.3e6);
  EXPECT_NEAR(p.mean_to(0.03), 0.1e6 + 2e6 * 0.03 / 2, 1e-6);
  EXPECT_NEAR(p.mean_to(0.1), 0.2e6, 1e-6);
  // beyond the end: (0.2 MPa * 0.1 + 0.3 MPa * 0.1) / 0.2
  EXPECT_NEAR(p.mean_to(0.2), 0.25e6, 1e-6);
  EXPECT_DOUBLE_EQ(p.mean_to(0.0), 0.1e6);
  EXPECT_TRUE(p.validate().empty());
  EXPECT_FALSE(ConeIndexProfile({0.0, 0.05}, {0.1e6, 0.1e6}).validate().empty());  // < 100 mm
  EXPECT_FALSE(ConeIndexProfile({0.0, 0.1}, {0.0, 0.1e6}).validate().empty());    // CI <= 0
}

TEST(ConeIndexProfile, OneSearchGivesTheSameValuesAsTheTwoCalls) {
  // at_and_mean_to (the wheels' Newton solve) against at() and mean_to(), and at() against a plain
  // binary-search interpolation, bit for bit: on evenly spaced depths (the cards', mm / 1000, whose
  // index is guessed from the spacing), on uneven ones and on two points, at nodes, between them,
  // at 0, above and below the profile.
  std::vector<double> card_depths, card_values;
  for (int i = 0; i <= 10; ++i) {
    card_depths.push_back(10.0 * i / 1000.0);
    card_values.push_back(0.06e6 + 0.02e6 * i + (i % 3) * 0.011e6);
  }
  const std::vector<ConeIndexProfile> profiles{ConeIndexProfile(card_depths, card_values),
                                               ConeIndexProfile({0.0, 0.003, 0.02, 0.021, 0.1}, {0.05e6, 0.3e6, 0.6e6, 0.2e6, 0.4e6}),
                                               ConeIndexProfile({0.0, 0.1}, {0.1e6, 0.3e6})};
  for (const ConeIndexProfile& p : profiles) {
    const auto& d = p.depths_m();
    const auto& v = p.values_Pa();
    std::vector<double> zs{-0.01, 0.0, 0.1, 0.15, 1e-12};
    for (double x : d) zs.insert(zs.end(), {x, std::nextafter(x, -1.0), std::nextafter(x, 1.0)});
    for (int i = 1; i < 1000; ++i) zs.push_back(0.11 * i / 1000.0);
    for (double z : zs) {
      double ci = 0.0, mean = 0.0;
      p.at_and_mean_to(z, ci, mean);
      EXPECT_EQ(ci, p.at(z)) << "z = " << z;
      EXPECT_EQ(mean, p.mean_to(z)) << "z = " << z;
      if (z > d.front() && z < d.back()) {
        const std::size_t i = static_cast<std::size_t>(std::upper_bound(d.begin(), d.end(), z) - d.begin());
        const double s = (z - d[i - 1]) / (d[i] - d[i - 1]);
        EXPECT_EQ(p.at(z), v[i - 1] + s * (v[i] - v[i - 1])) << "z = " << z;
      }
    }
  }
}

namespace {
soil_surrogate::SurrogateSoil flat(const soil_surrogate::SoilCard& card) {
  soil_surrogate::TerrainSettings f;
  f.heterogeneity = false;
  return {card, f, {}, 0.0};  // the law itself: reaction() and the fields, no bodies
}
soil_surrogate::SoilContactQuery opener(double d, double rate, double v) {
  soil_surrogate::SoilContactQuery q;
  q.part = soil_surrogate::SoilPart::opener;
  q.depth_m = d;
  q.depth_rate_m_per_s = rate;
  q.forward_speed_m_per_s = v;
  q.radius_m = 0.1905;
  q.width_m = 0.02;
  return q;
}
}  // namespace

TEST(SoilLaw, OpenerBearingAndDraftFollowTheLaw) {
  const auto card = field_data::builtin_soil_for_cone_index(0.18);
  const auto soil = flat(card);
  const double d = 0.037, v = 1.94;
  const auto r = soil.reaction(opener(d, 0.0, v));
  const auto& o = card.opener;
  const double l = std::sqrt(2 * 0.1905 * d - d * d);
  const double ci_bar = card.cone_index.mean_to(d);  // the mean cone index over 0..d
  EXPECT_NEAR(r.vertical_N, o.bearing_coefficient * 0.02 * ci_bar * l * (1 + o.speed_coefficient_s2_per_m2 * v * v), 1e-9);
  EXPECT_NEAR(r.horizontal_N, o.draft_coefficient * 0.02 * ci_bar * d * (1 + o.draft_speed_coefficient_s2_per_m2 * v * v), 1e-9);
  // damping adds c_v d'; the soil never pulls
  EXPECT_NEAR(soil.reaction(opener(d, 0.1, v)).vertical_N - r.vertical_N, o.damping_N_s_per_m * 0.1, 1e-9);
  EXPECT_EQ(soil.reaction(opener(d, -1e3, v)).vertical_N, 0.0);
}

TEST(SoilLaw, StaticOpenerDepthsOrderedByConeIndex) {
  // Depth at which the opener alone carries 820 N (the ~1000 N unit less its wheels), steady,
  // on a flat homogeneous soil. Softer soil: deeper; at 0.12 MPa beyond 50 mm (the study's runs at
  // that level reach 52.9 and 55.6 mm of seeding intensity).
  auto depth_for = [](double ci, double load) {
    const auto soil = flat(field_data::builtin_soil_for_cone_index(ci));
    double lo = 0.0, hi = 0.19;
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (lo + hi);
      (soil.reaction(opener(mid, 0.0, 1.94)).vertical_N > load ? hi : lo) = mid;
    }
    return lo;
  };
  const double d12 = depth_for(0.12, 820.0), d18 = depth_for(0.18, 820.0), d25 = depth_for(0.25, 820.0);
  EXPECT_GT(d12, 0.050);
  EXPECT_GT(d12, d18);
  EXPECT_GT(d18, d25);
  // each depth carries the load by the law F = N_v w CIbar(d) l(d) (1 + beta_v v^2)
  auto l = [](double d) { return std::sqrt(2 * 0.1905 * d - d * d); };
  for (auto [ci, d] : {std::pair{0.12, d12}, std::pair{0.18, d18}, std::pair{0.25, d25}}) {
    const auto card = field_data::builtin_soil_for_cone_index(ci);
    const auto& o = card.opener;
    EXPECT_NEAR(o.bearing_coefficient * 0.02 * card.cone_index.mean_to(d) * l(d) * (1 + o.speed_coefficient_s2_per_m2 * 1.94 * 1.94),
                820.0, 1e-6);
  }
}

TEST(SoilLaw, WheelSoilInSeriesWithTheTyre) {
  const auto card = field_data::builtin_soil_for_cone_index(0.18);
  const auto soil = flat(card);
  soil_surrogate::SoilContactQuery q;
  q.part = soil_surrogate::SoilPart::gauge_wheel;
  q.radius_m = 0.203;
  q.width_m = 0.228;
  q.depth_m = 0.004;
  q.tyre_stiffness_N_per_m = 0.0;  // rigid tyre: the bare bearing law
  const double rigid = soil.reaction(q).vertical_N;
  EXPECT_NEAR(rigid, soil.wheel_bearing_force(0.004, 0.203, 0.228, 1.0), 1e-9);
  q.tyre_stiffness_N_per_m = 2e5;
  const double series = soil.reaction(q).vertical_N;
  EXPECT_LT(series, rigid);
  EXPECT_LT(series, 2e5 * 0.004);
  // consistency: the tyre deflection F/k_t and the soil sinkage z_s add up to z
  const double zs = 0.004 - series / 2e5;
  EXPECT_NEAR(soil.wheel_bearing_force(zs, 0.203, 0.228, 1.0), series, 1e-6 * series);
  // a very stiff tyre tends to the rigid wheel
  q.tyre_stiffness_N_per_m = 1e9;
  EXPECT_NEAR(soil.reaction(q).vertical_N, rigid, 2e-3 * rigid);
  // rolling resistance from the sinkage: F tan(alpha/2)
  q.tyre_stiffness_N_per_m = 0.0;
  const auto r = soil.reaction(q);
  EXPECT_NEAR(r.horizontal_N, r.vertical_N * std::sqrt(0.004 / (2 * 0.203 - 0.004)), 1e-9);
}

TEST(SoilLaw, WheelSeriesSolveOnAGradedProfile) {
  // Non-uniform CI (Newton path) and uniform CI (closed form) both satisfy the series condition.
  auto card = field_data::builtin_soil_for_cone_index(0.18);
  for (bool graded : {true, false}) {
    if (graded) card.cone_index = ConeIndexProfile({0.0, 0.02, 0.1}, {0.05e6, 0.3e6, 0.6e6});
    const auto soil = flat(card);
    soil_surrogate::SoilContactQuery q;
    q.part = soil_surrogate::SoilPart::gauge_wheel;
    q.radius_m = 0.203;
    q.width_m = 0.228;
    q.tyre_stiffness_N_per_m = 2e5;
    for (double z : {1e-4, 2e-3, 8e-3, 3e-2}) {
      q.depth_m = z;
      const double f = soil.reaction(q).vertical_N;
      const double zs = z - f / 2e5;
      ASSERT_GT(zs, 0.0);
      EXPECT_NEAR(soil.wheel_bearing_force(zs, 0.203, 0.228, 1.0), f, 1e-6 * f) << "graded " << graded << " z " << z;
    }
  }
}

TEST(SoilLaw, WheelSeriesSolveMeetsItsTolerance) {
  // The Newton solve's z_s against a bisection of the series condition to the last bit, on a
  // graded profile and on the shipped cards (whose profiles have kinks between their points):
  // within the 2e-9 relative that the solve promises, over the wheels' range of depths.
  std::vector<ConeIndexProfile> profiles{ConeIndexProfile({0.0, 0.02, 0.1}, {0.05e6, 0.3e6, 0.6e6})};
  for (double ci : {0.12, 0.18, 0.25}) profiles.push_back(field_data::builtin_soil_for_cone_index(ci).cone_index);
  auto card = field_data::builtin_soil_for_cone_index(0.18);
  int checked = 0;
  for (const auto& profile : profiles) {
    card.cone_index = profile;
    if (profile.is_uniform()) continue;  // the closed form
    const auto soil = flat(card);
    for (double kt : {5e4, 2e5, 1e6}) {
      soil_surrogate::SoilContactQuery q;
      q.part = soil_surrogate::SoilPart::press_wheel;
      q.radius_m = 0.165;
      q.width_m = 0.05;
      q.tyre_stiffness_N_per_m = kt;
      for (double z = 2e-5; z < 0.06; z *= 1.07) {
        q.depth_m = z;
        const double f = soil.reaction(q).vertical_N;
        double lo = 0.0, hi = std::min(z, q.radius_m);
        for (int i = 0; i < 200 && std::nextafter(lo, hi) < hi; ++i) {
          const double mid = 0.5 * (lo + hi);
          (soil.wheel_bearing_force(mid, q.radius_m, q.width_m, 1.0) > kt * (z - mid) ? hi : lo) = mid;
        }
        const double zs = z - f / kt;
        EXPECT_NEAR(zs, lo, 4e-9 * lo + 1e-18) << "z " << z << " kt " << kt;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 300);
}

TEST(SoilLaw, HeterogeneityMultiplierHasTheCardStatistics) {
  auto card = field_data::builtin_soil_for_cone_index(0.18);
  card.heterogeneity.coefficient_of_variation = 0.2;
  card.heterogeneity.correlation_length_m = 0.2;
  soil_surrogate::TerrainSettings f;
  f.length_m = 2000.0;  // many correlation lengths
  f.seed = 3;
  const soil_surrogate::SurrogateSoil soil(card, f, {}, 0.0);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double h = soil.heterogeneity(0.01 * i);
    ASSERT_GT(h, 0.0);
    s += h;
    s2 += h * h;
  }
  const double mean = s / n, cv = std::sqrt(s2 / n - mean * mean) / mean;
  EXPECT_NEAR(mean, 1.0, 0.01);
  EXPECT_NEAR(cv, 0.2, 0.02);
  // reproducible from the seed
  const soil_surrogate::SurrogateSoil again(card, f, {}, 0.0);
  EXPECT_EQ(again.heterogeneity(12.345), soil.heterogeneity(12.345));
  f.seed = 4;
  const soil_surrogate::SurrogateSoil other(card, f, {}, 0.0);
  EXPECT_NE(other.heterogeneity(12.345), soil.heterogeneity(12.345));
}
