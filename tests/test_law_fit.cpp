// The force-law fit of `ntsu calibrate --forces` (issue 11, item 1): synthetic laws recovered
// from synthetic tool-test points.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/model/row_unit.hpp"
#include "ntsu/soil_surrogate/law_fit.hpp"

namespace ss = ntsu::soil_surrogate;
namespace fd = ntsu::field_data;

namespace {

struct Synthetic {
  ss::SoilCard truth = fd::builtin_soil_for_cone_index(0.18);
  ntsu::model::SoilBodies bodies = ntsu::model::soil_body_geometry(fd::builtin_unit());
  Synthetic() {
    truth.opener.bearing_coefficient = 2.7;
    truth.opener.speed_coefficient_s2_per_m2 = 0.04;
    truth.opener.draft_coefficient = 1.6;
    truth.opener.draft_speed_coefficient_s2_per_m2 = 0.09;
    truth.opener.depth_exponent = 0.6;
    truth.opener.draft_depth_exponent = 1.2;
    truth.wheel.bearing_coefficient = 0.35;
    truth.wheel.rolling_resistance_factor = 0.8;
  }
  /// Points from the true law, each force multiplied by (1 + noise_k).
  std::vector<ss::ToolPoint> points(double noise) const {
    std::vector<ss::ToolPoint> out;
    int k = 0;
    for (double v : {1.39, 1.94, 2.5})
      for (double d : {0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07}) {
        ss::ToolPoint p{ss::SoilPart::opener, d, v, 0.0, 0.0};
        const ss::SoilReaction r = ss::steady_law(truth, bodies, p);
        const double e = noise * ((k++ % 3) - 1.0);  // -noise, 0, +noise in turn
        p.vertical_N = r.vertical_N * (1.0 + e);
        p.draft_N = r.horizontal_N * (1.0 - e);
        out.push_back(p);
      }
    for (ss::SoilPart part : {ss::SoilPart::gauge_wheel, ss::SoilPart::press_wheel})
      for (double z : {0.005, 0.01, 0.02, 0.03}) {
        ss::ToolPoint p{part, z, 1.94, 0.0, 0.0};
        const ss::SoilReaction r = ss::steady_law(truth, bodies, p);
        const double e = noise * ((k++ % 3) - 1.0);
        p.vertical_N = r.vertical_N * (1.0 + e);
        p.draft_N = r.horizontal_N * (1.0 + e);
        out.push_back(p);
      }
    return out;
  }
};

double value(const ss::LawFit& f, const std::string& key) {
  for (const auto& c : f.coefficients)
    if (c.key == key) return c.value;
  ADD_FAILURE() << "no coefficient " << key;
  return 0.0;
}

}  // namespace

TEST(LawFit, RecoversASyntheticLawExactly) {
  const Synthetic s;
  const ss::SoilCard base = fd::builtin_soil_for_cone_index(0.18);  // other coefficients to start from
  const auto pts = s.points(0.0);
  const ss::LawFit o = ss::fit_law("opener", pts, base, s.bodies);
  const ss::LawFit w = ss::fit_law("wheel", pts, base, s.bodies);
  EXPECT_EQ(o.points.size(), 21u);
  EXPECT_EQ(w.points.size(), 8u);
  EXPECT_NEAR(value(o, "opener.bearing_coefficient"), 2.7, 2.7e-7);
  EXPECT_NEAR(value(o, "opener.speed_coefficient_s2_per_m2"), 0.04, 1e-9);
  EXPECT_NEAR(value(o, "opener.draft_coefficient"), 1.6, 1.6e-7);
  EXPECT_NEAR(value(o, "opener.draft_speed_coefficient_s2_per_m2"), 0.09, 1e-9);
  EXPECT_NEAR(value(o, "opener.depth_exponent"), 0.6, 1e-7);
  EXPECT_NEAR(value(o, "opener.draft_depth_exponent"), 1.2, 1e-7);
  EXPECT_NEAR(value(w, "wheel.bearing_coefficient"), 0.35, 0.35e-9);
  EXPECT_NEAR(value(w, "wheel.rolling_resistance_factor"), 0.8, 0.8e-9);
  EXPECT_LT(o.vertical_rms_N, 1e-6);
  EXPECT_NEAR(o.vertical_depth_exponent_residual, 0.0, 1e-9);
  // the fitted card predicts the points
  const ss::SoilCard fitted = ss::apply_fits(base, {o, w});
  for (const auto& p : pts) EXPECT_NEAR(ss::steady_law(fitted, s.bodies, p).vertical_N, p.vertical_N, 1e-6 * p.vertical_N);
}

TEST(LawFit, RecoversASyntheticLawThroughNoise) {
  const Synthetic s;
  const ss::SoilCard base = fd::builtin_soil_for_cone_index(0.18);
  const auto pts = s.points(0.01);  // -1, 0, +1 % on the forces in turn
  const ss::LawFit o = ss::fit_law("opener", pts, base, s.bodies);
  const ss::LawFit w = ss::fit_law("wheel", pts, base, s.bodies);
  // every coefficient within 3 of its standard errors of the truth
  const std::vector<std::pair<std::string, double>> truth = {
      {"opener.bearing_coefficient", 2.7}, {"opener.speed_coefficient_s2_per_m2", 0.04},
      {"opener.draft_coefficient", 1.6},   {"opener.draft_speed_coefficient_s2_per_m2", 0.09},
      {"opener.depth_exponent", 0.6},      {"opener.draft_depth_exponent", 1.2},
      {"wheel.bearing_coefficient", 0.35}, {"wheel.rolling_resistance_factor", 0.8}};
  for (const auto& fit : {o, w})
    for (const auto& c : fit.coefficients) {
      EXPECT_GT(c.standard_error, 0.0) << c.key;
      for (const auto& [key, want] : truth)
        if (key == c.key) {
          EXPECT_NEAR(c.value, want, 3.0 * c.standard_error) << c.key;
        }
    }
  // and the fitted law close to the true one over the tested depths and speeds: within 1 % at the
  // middle speed, and within 1.5 % everywhere (+-1 % noise on 21 points of a law of 6 opener
  // coefficients: the error grows towards the corner of the range, the slowest speed at 10-20 mm)
  const ss::SoilCard fitted = ss::apply_fits(base, {o, w});
  for (const auto& p : s.points(0.0)) {
    const ss::SoilReaction got = ss::steady_law(fitted, s.bodies, p), want = ss::steady_law(s.truth, s.bodies, p);
    const double tol = p.speed_m_per_s == 1.94 ? 0.01 : 0.015;
    EXPECT_NEAR(got.vertical_N, want.vertical_N, tol * want.vertical_N) << p.depth_m << " " << p.speed_m_per_s;
    EXPECT_NEAR(got.horizontal_N, want.horizontal_N, tol * want.horizontal_N) << p.depth_m << " " << p.speed_m_per_s;
  }
  EXPECT_GT(o.vertical_rms_N, 0.0);
}

TEST(LawFit, ADepthExponentTheBaseLacksIsFoundAndShowsInTheDiagnosticUntilThen) {
  const Synthetic s;
  const auto pts = s.points(0.0);  // made with p_v = 0.6
  ss::SoilCard base = s.truth;
  base.opener.depth_exponent = 0.0;
  const ss::LawFit o = ss::fit_law("opener", pts, base, s.bodies);
  EXPECT_NEAR(value(o, "opener.depth_exponent"), 0.6, 1e-7);
  EXPECT_NEAR(o.vertical_depth_exponent_residual, 0.0, 1e-6);
  // with two depths only the exponent is kept from the base, and the diagnostic shows what is missing
  std::vector<ss::ToolPoint> two;
  for (const auto& p : pts)
    if (p.part == ss::SoilPart::opener && (p.depth_m == 0.02 || p.depth_m == 0.06)) two.push_back(p);
  const ss::LawFit k = ss::fit_law("opener", two, base, s.bodies);
  for (const auto& c : k.coefficients)
    if (c.key == "opener.depth_exponent") {
      EXPECT_FALSE(c.fitted);
      EXPECT_EQ(c.value, 0.0);
    }
  EXPECT_NEAR(k.vertical_depth_exponent_residual, 0.6, 0.05);
}

TEST(LawFit, OneSpeedKeepsTheBaseSpeedCoefficient) {
  const Synthetic s;
  std::vector<ss::ToolPoint> pts;
  for (const auto& p : s.points(0.0))
    if (p.part == ss::SoilPart::opener && p.speed_m_per_s == 1.94) pts.push_back(p);
  ss::SoilCard base = s.truth;
  base.opener.bearing_coefficient = 1.0;
  const ss::LawFit o = ss::fit_law("opener", pts, base, s.bodies);
  EXPECT_NEAR(value(o, "opener.bearing_coefficient"), 2.7, 2.7e-9);
  for (const auto& c : o.coefficients)
    if (c.key == "opener.speed_coefficient_s2_per_m2") {
      EXPECT_FALSE(c.fitted);
      EXPECT_EQ(c.value, 0.04);
    }
}

TEST(LawFit, RefusesWhatItCannotFit) {
  const Synthetic s;
  EXPECT_THROW((void)ss::fit_law("opener", {}, s.truth, s.bodies), ntsu::InputError);
  EXPECT_THROW((void)ss::fit_law("tyre", s.points(0.0), s.truth, s.bodies), ntsu::InputError);
  auto pts = s.points(0.0);
  pts[3].depth_m = -0.01;
  EXPECT_THROW((void)ss::fit_law("opener", pts, s.truth, s.bodies), ntsu::InputError);
  pts = s.points(0.0);
  pts[2].vertical_N = std::nan("");
  EXPECT_THROW((void)ss::fit_law("opener", pts, s.truth, s.bodies), ntsu::InputError);
}

// The heterogeneity from the tests' fluctuation: a synthetic cv recovered, the wheels left out, and
// the deep tests weighted over the shallow ones.
TEST(LawFit, FluctuationRecoversTheOpenersCoefficientOfVariation) {
  const Synthetic s;
  std::vector<ss::ToolPoint> pts = s.points(0.0);
  for (auto& p : pts) p.vertical_sd_N = (p.part == ss::SoilPart::opener ? 0.07 : 0.5) * p.vertical_N;
  const ss::FluctuationFit f = ss::fit_fluctuation(pts);
  EXPECT_EQ(f.tests, 21u);
  EXPECT_NEAR(f.cv, 0.07, 1e-12);
  EXPECT_NEAR(f.rms_N, 0.0, 1e-9);
  EXPECT_NEAR(f.cv_min, 0.07, 1e-12);
  EXPECT_NEAR(f.cv_max, 0.07, 1e-12);

  // a shallow test with a large relative sd moves the fit little: sum sd F / sum F^2
  double sf = 0.0, ff = 0.0;
  for (auto& p : pts) {
    if (p.part != ss::SoilPart::opener) continue;
    if (p.depth_m == 0.01) p.vertical_sd_N = 0.2 * p.vertical_N;
    sf += p.vertical_sd_N * p.vertical_N;
    ff += p.vertical_N * p.vertical_N;
  }
  const ss::FluctuationFit g = ss::fit_fluctuation(pts);
  EXPECT_DOUBLE_EQ(g.cv, sf / ff);
  EXPECT_GT(g.cv, 0.07);
  EXPECT_LT(g.cv, 0.08);
  EXPECT_NEAR(g.cv_max, 0.2, 1e-12);
  EXPECT_GT(g.rms_N, 0.0);

  // no opener test: nothing to fit
  std::vector<ss::ToolPoint> wheels;
  for (const auto& p : pts)
    if (p.part != ss::SoilPart::opener) wheels.push_back(p);
  EXPECT_EQ(ss::fit_fluctuation(wheels).tests, 0u);
}
