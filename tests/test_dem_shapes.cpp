// Analytic rigid shapes for the mini-DEM (dem/shapes.hpp): poses and motions, the exact sphere
// contacts of a disc and a cylinder against hand-computed values, the double-disc opener and wheel
// pair helpers, and Hertz impacts on flat faces against the analytic contact duration.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/dem/params.hpp"
#include "ntsu/soil_surrogate/dem/shapes.hpp"

namespace dem = ntsu::soil_surrogate::dem;
using dem::Vec3;
using namespace ntsu::soil_surrogate::dem::shapes;

namespace {

constexpr double kTol = 1e-12;

void expect_vec(Vec3 got, Vec3 want, double tol, const std::string& what) {
  EXPECT_NEAR(got.x, want.x, tol) << what;
  EXPECT_NEAR(got.y, want.y, tol) << what;
  EXPECT_NEAR(got.z, want.z, tol) << what;
}

/// Identity, a translation, and two general rotations with translations.
std::vector<Pose> test_poses() {
  return {Pose{},
          Pose{{0.3, -0.2, 0.11}, Rotation{}},
          Pose{{-0.05, 0.4, 0.02}, Rotation::axis_angle({1.0, 2.0, 3.0}, 0.7)},
          Pose{{1.0, 0.0, -0.3}, Rotation::axis_angle({-1.0, 0.5, 0.2}, 2.5)}};
}

/// Places a sphere at body_centre (body frame) for each pose and checks the world contact against
/// the body-frame values, transformed.
template <class Shape>
void expect_contact(const Shape& shape, Vec3 body_centre, double r, double overlap, Vec3 body_normal,
                    Vec3 body_point, Feature feature, const std::string& what) {
  int k = 0;
  for (const Pose& pose : test_poses()) {
    const std::string tag = what + ", pose " + std::to_string(k++);
    const auto c = contact(shape, pose, pose.to_world(body_centre), r);
    ASSERT_TRUE(c.has_value()) << tag;
    EXPECT_NEAR(c->overlap_m, overlap, kTol) << tag;
    expect_vec(c->normal, pose.rotation.apply(body_normal), kTol, tag + " normal");
    expect_vec(c->point, pose.to_world(body_point), kTol, tag + " point");
    EXPECT_EQ(c->feature, feature) << tag << ": got " << feature_name(c->feature);
    EXPECT_NEAR(norm(c->normal), 1.0, kTol) << tag;
  }
}

template <class Shape>
void expect_no_contact(const Shape& shape, Vec3 body_centre, double r, const std::string& what) {
  int k = 0;
  for (const Pose& pose : test_poses())
    EXPECT_FALSE(contact(shape, pose, pose.to_world(body_centre), r).has_value()) << what << ", pose " << k++;
}

constexpr double kR = 0.005;  // sphere radius
constexpr double kD = 4e-4;   // overlap used in the hand cases
constexpr double kGap = 1e-9; // just outside

}  // namespace

// ---- poses and motion ------------------------------------------------------------------------

TEST(DemShapesPose, RotationsAreOrthonormalAndCompose) {
  const Rotation a = Rotation::axis_angle({1.0, 2.0, 3.0}, 0.7);
  const Rotation b = Rotation::axis_angle({0.0, -1.0, 0.4}, -1.9);
  for (const Rotation& r : {a, b, a * b}) {
    EXPECT_NEAR(dot(r.ex, r.ex), 1.0, kTol);
    EXPECT_NEAR(dot(r.ex, r.ey), 0.0, kTol);
    EXPECT_NEAR(dot(r.ey, r.ez), 0.0, kTol);
    expect_vec(cross(r.ex, r.ey), r.ez, kTol, "right-handed");
  }
  const Vec3 v{0.3, -0.7, 1.1};
  expect_vec((a * b).apply(v), a.apply(b.apply(v)), kTol, "composition");
  expect_vec(a.apply_inverse(a.apply(v)), v, kTol, "inverse");
  // a quarter turn about x takes z to -y (right-handed)
  expect_vec(Rotation::axis_angle({2.0, 0.0, 0.0}, std::numbers::pi / 2).apply({0, 0, 1}), {0, -1, 0}, kTol, "x");
  EXPECT_THROW((void)Rotation::from_axes({1, 0, 0}, {0, 1, 0}, {0, 0, -1}), ntsu::InputError);
  EXPECT_NO_THROW((void)Rotation::from_axes(a.ex, a.ey, a.ez));
  const Pose p{{1.0, 2.0, 3.0}, a};
  expect_vec(p.to_body(p.to_world(v)), v, kTol, "pose round trip");
  const Pose child{{0.1, 0.0, 0.0}, b};
  expect_vec(p.compose(child).to_world(v), p.to_world(child.to_world(v)), kTol, "pose composition");
}

TEST(DemShapesPose, MotionGivesBodyPointVelocitiesAndAdvances) {
  const Pose pose{{1.0, 0.0, 0.0}, Rotation{}};
  const Motion m{{0.0, 0.0, 1.0}, {0.0, 0.0, 2.0}};
  expect_vec(m.point_velocity(pose, {1.0, 1.0, 0.0}), {-2.0, 0.0, 1.0}, kTol, "v + w x r");
  // a wheel of radius 0.2 rolling forward at 1.5 m/s (axis y): the point under the axle is at rest
  const Pose wheel{{0.0, 0.0, 0.2}, Rotation{}};
  const Motion roll{{1.5, 0.0, 0.0}, {0.0, 1.5 / 0.2, 0.0}};
  expect_vec(roll.point_velocity(wheel, {0.0, 0.0, 0.0}), {0.0, 0.0, 0.0}, kTol, "rolling contact point");
  expect_vec(roll.point_velocity(wheel, {0.0, 0.0, 0.4}), {3.0, 0.0, 0.0}, kTol, "top of the wheel");
  // a quarter turn about z in one second moves the body x axis to y
  const Pose later = advance(pose, Motion{{0.5, 0.0, 0.0}, {0.0, 0.0, std::numbers::pi / 2}}, 1.0);
  expect_vec(later.position, {1.5, 0.0, 0.0}, kTol, "advanced position");
  expect_vec(later.rotation.ex, {0.0, 1.0, 0.0}, kTol, "advanced rotation");
}

// ---- disc ----------------------------------------------------------------------------------

TEST(DemShapesDisc, FaceContact) {
  const Disc disc{0.2, 0.002};
  const double h = disc.half_thickness_m;
  // over either face, anywhere within the core radius
  expect_contact(disc, {0.05, -0.03, h + kR - kD}, kR, kD, {0, 0, 1}, {0.05, -0.03, h}, Feature::face, "top face");
  expect_contact(disc, {-0.1, 0.12, -(h + kR - kD)}, kR, kD, {0, 0, -1}, {-0.1, 0.12, -h}, Feature::face,
                 "bottom face");
  // centre inside the slab (deep overlap): still pushed out of the nearer face
  expect_contact(disc, {0.0, 0.01, 0.5 * h}, kR, kR + 0.5 * h, {0, 0, 1}, {0.0, 0.01, h}, Feature::face,
                 "centre inside");
  expect_no_contact(disc, {0.05, -0.03, h + kR + kGap}, kR, "just above the face");
  expect_no_contact(disc, {0.05, -0.03, -(h + kR + kGap)}, kR, "just below the face");
}

TEST(DemShapesDisc, RimContact) {
  const Disc disc{0.2, 0.002};
  const double h = disc.half_thickness_m, core = disc.core_radius_m();
  // in the mid-plane, radially outside: the normal is radial, the point on the outer radius
  const double b = 0.8;
  const Vec3 er{std::cos(b), std::sin(b), 0.0};
  expect_contact(disc, (disc.radius_m + kR - kD) * er, kR, kD, er, disc.radius_m * er, Feature::rim, "mid-plane");
  // off the plane, 40 deg up from the core edge: the half-torus normal
  const double g = 40.0 * std::numbers::pi / 180.0;
  const Vec3 n = std::cos(g) * er + Vec3{0.0, 0.0, std::sin(g)};
  expect_contact(disc, core * er + (h + kR - kD) * n, kR, kD, n, core * er + h * n, Feature::rim, "40 deg up");
  expect_no_contact(disc, (disc.radius_m + kR + kGap) * er, kR, "just outside the rim");
  expect_no_contact(disc, core * er + (h + kR + kGap) * n, kR, "just outside the rounded rim");
}

TEST(DemShapesDisc, HandComputedWorldValues) {
  // a disc at (1, 2, 3), turned a quarter about x: its axis (body z) along world -y
  const Disc disc{0.2, 0.002};
  const Pose pose{{1.0, 2.0, 3.0}, Rotation::axis_angle({1.0, 0.0, 0.0}, std::numbers::pi / 2)};
  const auto c = contact(disc, pose, {1.01, 2.0 - (0.002 + kR - kD), 3.0}, kR);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->overlap_m, kD, kTol);
  expect_vec(c->normal, {0.0, -1.0, 0.0}, kTol, "normal");
  expect_vec(c->point, {1.01, 1.998, 3.0}, kTol, "point");
  EXPECT_EQ(c->feature, Feature::face);
}

TEST(DemShapesDisc, RejectsBadDimensions) {
  EXPECT_THROW((void)contact(Disc{0.2, 0.2}, Pose{}, {0, 0, 0}, kR), ntsu::InputError);
  EXPECT_THROW((void)contact(Disc{0.2, 0.0}, Pose{}, {0, 0, 0}, kR), ntsu::InputError);
  EXPECT_THROW((void)contact(Cylinder{0.2, -1.0}, Pose{}, {0, 0, 0}, kR), ntsu::InputError);
  EXPECT_THROW((void)contact(Cylinder{0.2, 0.02}, Pose{}, {0, 0, 0}, 0.0), ntsu::InputError);
}

// ---- cylinder ------------------------------------------------------------------------------

TEST(DemShapesCylinder, CurvedSurfaceContact) {
  const Cylinder cyl{0.15, 0.025};
  const double b = -2.2;
  const Vec3 er{std::cos(b), std::sin(b), 0.0};
  const Vec3 z{0.0, 0.0, 0.01};
  expect_contact(cyl, (cyl.radius_m + kR - kD) * er + z, kR, kD, er, cyl.radius_m * er + z, Feature::curved,
                 "curved");
  // centre just inside the curved surface, far from the end faces
  expect_contact(cyl, (cyl.radius_m - 0.001) * er, kR, kR + 0.001, er, cyl.radius_m * er, Feature::curved,
                 "centre inside");
  expect_no_contact(cyl, (cyl.radius_m + kR + kGap) * er + z, kR, "just outside the curved surface");
}

TEST(DemShapesCylinder, EndFaceAndRimContact) {
  const Cylinder cyl{0.15, 0.025};
  const double w = cyl.half_width_m;
  expect_contact(cyl, {0.04, -0.1, w + kR - kD}, kR, kD, {0, 0, 1}, {0.04, -0.1, w}, Feature::end_face, "+z face");
  expect_contact(cyl, {-0.12, 0.02, -(w + kR - kD)}, kR, kD, {0, 0, -1}, {-0.12, 0.02, -w}, Feature::end_face,
                 "-z face");
  expect_contact(cyl, {0.01, 0.0, -(w - 0.002)}, kR, kR + 0.002, {0, 0, -1}, {0.01, 0.0, -w}, Feature::end_face,
                 "centre inside near the -z face");
  expect_no_contact(cyl, {0.04, -0.1, w + kR + kGap}, kR, "just outside the end face");
  // beyond the edge circle at 30 deg from the end face
  const double b = 0.3, g = 30.0 * std::numbers::pi / 180.0;
  const Vec3 er{std::cos(b), std::sin(b), 0.0};
  const Vec3 edge = cyl.radius_m * er + Vec3{0.0, 0.0, w};
  const Vec3 n = std::cos(g) * er + Vec3{0.0, 0.0, std::sin(g)};
  expect_contact(cyl, edge + (kR - kD) * n, kR, kD, n, edge, Feature::rim, "rim");
  expect_no_contact(cyl, edge + (kR + kGap) * n, kR, "just outside the rim");
}

// ---- helpers -------------------------------------------------------------------------------

TEST(DemShapesOpener, DoubleDiscMeetsAtTheFrontBottomPoint) {
  const double R = 0.19, h = 0.0015, alpha = 11.0 * std::numbers::pi / 180.0, phi = 0.6;
  const Vec3 P{0.1, 0.0, -0.05};
  const DoubleDisc dd = double_disc_opener(R, h, alpha, P, phi);
  EXPECT_EQ(dd.disc.radius_m, R);
  EXPECT_EQ(dd.disc.half_thickness_m, h);
  const Vec3 front_down{std::sin(phi), 0.0, -std::cos(phi)};
  for (int k = 0; k < 2; ++k) {
    const Pose& pose = dd.poses[static_cast<std::size_t>(k)];
    const Vec3 n = pose.rotation.ez;  // the disc's axis
    const Vec3 cp = P - pose.position;
    // P is on the disc's outer edge circle (mid-plane, radius R) ...
    EXPECT_NEAR(norm(cp), R, kTol) << k;
    EXPECT_NEAR(dot(cp, n), 0.0, kTol) << k;
    // ... and is its extreme edge point in the front-bottom direction
    const Vec3 proj = front_down - dot(front_down, n) * n;
    expect_vec(pose.position + (R / norm(proj)) * proj, P, kTol, "extreme edge point");
    // tilted out of the travel plane by half the included angle
    EXPECT_NEAR(std::acos(std::abs(dot(n, {0.0, 1.0, 0.0}))), 0.5 * alpha, 1e-9) << k;
    // the meeting point touches the rim, in the disc's body frame too
    const Vec3 pb = pose.to_body(P);
    EXPECT_NEAR(std::hypot(pb.x, pb.y), R, kTol);
    EXPECT_NEAR(pb.z, 0.0, kTol);
    // a sphere just in front of and below P touches both discs at their rims
    const auto c = contact(dd.disc, pose, P + (0.5 * kR) * front_down, kR);
    ASSERT_TRUE(c.has_value()) << k;
    EXPECT_EQ(c->feature, Feature::rim);
  }
  // the two axes differ by the included angle; left at +y, right at -y, mirror images
  EXPECT_NEAR(std::acos(std::abs(dot(dd.poses[0].rotation.ez, dd.poses[1].rotation.ez))), alpha, 1e-9);
  EXPECT_GT(dd.poses[0].position.y, 0.0);
  EXPECT_NEAR(dd.poses[0].position.y, -dd.poses[1].position.y, kTol);
  EXPECT_NEAR(dd.poses[0].position.x, dd.poses[1].position.x, kTol);
  EXPECT_NEAR(dd.poses[0].position.z, dd.poses[1].position.z, kTol);
  // the centres are R sin(alpha/2) either side of the travel plane
  EXPECT_NEAR(dd.poses[0].position.y, R * std::sin(0.5 * alpha), kTol);
  EXPECT_THROW((void)double_disc_opener(R, h, 0.0), ntsu::InputError);
  EXPECT_THROW((void)double_disc_opener(R, R, alpha), ntsu::InputError);
}

TEST(DemShapesWheels, PairFlanksTheOpener) {
  const WheelPair wp = wheel_pair(0.165, 0.02, 0.06, {-0.05, 0.0, 0.1});
  expect_vec(wp.poses[0].position, {-0.05, 0.06, 0.1}, kTol, "left");
  expect_vec(wp.poses[1].position, {-0.05, -0.06, 0.1}, kTol, "right");
  for (const Pose& p : wp.poses) {
    expect_vec(p.rotation.ez, {0.0, 1.0, 0.0}, kTol, "axle along y");
    // a particle under the wheel: curved-surface contact pushing it straight down
    const Vec3 below = p.position + Vec3{0.0, 0.0, -(0.165 + kR - kD)};
    const auto c = contact(wp.wheel, p, below, kR);
    ASSERT_TRUE(c.has_value());
    EXPECT_EQ(c->feature, Feature::curved);
    EXPECT_NEAR(c->overlap_m, kD, kTol);
    expect_vec(c->normal, {0.0, 0.0, -1.0}, kTol, "down");
    expect_vec(c->point, p.position + Vec3{0.0, 0.0, -0.165}, kTol, "bottom of the wheel");
  }
  // a particle in the travel plane between the wheels touches neither
  EXPECT_FALSE(contact(wp.wheel, wp.poses[0], {-0.05, 0.0, 0.1}, kR).has_value());
  EXPECT_FALSE(contact(wp.wheel, wp.poses[1], {-0.05, 0.0, 0.1}, kR).has_value());
}

// ---- Hertz impacts on flat faces -----------------------------------------------------------

namespace {

struct Impact {
  double duration_s = 0.0;
  double rebound_speed = 0.0;
  double max_normal_drift = 0.0;  ///< largest |n - n0| during contact
};

/// A sphere of radius kR and the soil's density, starting kGapStart outside the body (a fixed,
/// infinitely heavy shape) and moving at speed v along -n0: velocity Verlet with the elastic Hertz
/// force on the normal the shape gives, R* = the sphere's radius (a flat), no gravity. The contact
/// starts and ends where the signed overlap along n0 crosses zero (linear within the step).
constexpr double kGapStart = 2e-6;
Impact impact(const std::function<std::optional<ShapeContact>(Vec3)>& touch, Vec3 start, Vec3 n0, double v,
              double e_star, double mass, double dt) {
  auto force = [&](Vec3 x, Vec3& n) {
    const auto c = touch(x);
    n = c ? c->normal : n0;
    return c ? hertz_normal_force_N(e_star, kR, c->overlap_m) * c->normal : Vec3{};
  };
  auto signed_overlap = [&](Vec3 x) { return dot(start - x, n0) - kGapStart; };
  Impact out;
  Vec3 x = start, vel = -v * n0, n = n0;
  Vec3 f = force(x, n);
  double t = 0.0, t_on = 0.0, prev = signed_overlap(x);
  bool touched = false;
  for (int step = 0; step < 10000000; ++step) {
    vel = vel + (0.5 * dt / mass) * f;
    x = x + dt * vel;
    f = force(x, n);
    vel = vel + (0.5 * dt / mass) * f;
    t += dt;
    const double s = signed_overlap(x);
    if (!touched && s > 0.0) {
      touched = true;
      t_on = t - dt * s / (s - prev);
    } else if (touched && s > 0.0) {
      out.max_normal_drift = std::max(out.max_normal_drift, norm(n - n0));
    } else if (touched) {
      out.duration_s = t - dt * s / (s - prev) - t_on;
      out.rebound_speed = dot(vel, n0);
      return out;
    }
    prev = s;
  }
  ADD_FAILURE() << "the sphere never left the surface";
  return out;
}

double sphere_mass_kg(const dem::DemParams& p) {
  return p.soil.density_kg_per_m3 * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
}

}  // namespace

TEST(DemShapesHertz, FormulasMatchTheEngineLaw) {
  // 4/3 E* sqrt(R) d^1.5 is (2/3) S_n d with S_n = 2 E* sqrt(R d), the engine's hertz_mindlin spring
  const double e = 2.5e6, r = 0.005, d = 3e-4;
  EXPECT_NEAR(hertz_normal_force_N(e, r, d), (2.0 / 3.0) * (2.0 * e * std::sqrt(r * d)) * d, 1e-12);
  EXPECT_EQ(hertz_normal_force_N(e, r, -1e-6), 0.0);
  // the closed form 2.868 (m*^2 / (R* E*^2 v))^(1/5)
  const double m = 1e-3, v = 0.7;
  EXPECT_NEAR(hertz_contact_duration_s(e, r, m, v) / std::pow(m * m / (r * e * e * v), 0.2), 2.868, 1e-3);
  const dem::DemParams p;
  const double soil_only = 1.0 / ((1 - p.soil.poisson_ratio * p.soil.poisson_ratio) / p.soil.youngs_modulus_Pa());
  EXPECT_NEAR(effective_modulus(p.soil, p.steel) / soil_only, 1.0, 1e-4);  // steel is nearly rigid
}

TEST(DemShapesHertz, ImpactOnDiscFaceLastsTheHertzDuration) {
  const dem::DemParams p;
  const double e_star = effective_modulus(p.soil, p.steel), m = sphere_mass_kg(p), v = 1.0;
  const Disc disc{0.2, 0.002};
  const Pose pose{{0.02, -0.01, 0.05}, Rotation::axis_angle({0.3, 1.0, -0.2}, 0.9)};
  const Vec3 n0 = pose.rotation.ez;
  const Vec3 start = pose.to_world({0.05, -0.03, disc.half_thickness_m + kR + kGapStart});
  const Impact c = impact([&](Vec3 x) { return contact(disc, pose, x, kR); }, start, n0, v, e_star, m, 1e-7);
  const double t_c = hertz_contact_duration_s(e_star, kR, m, v);
  EXPECT_NEAR(c.duration_s / t_c, 1.0, 0.02) << "measured " << c.duration_s << " s, analytic " << t_c << " s";
  EXPECT_NEAR(c.rebound_speed / v, 1.0, 1e-3);  // elastic
  EXPECT_LT(c.max_normal_drift, 1e-9);          // a face: the normal never turns
}

TEST(DemShapesHertz, ImpactOnCylinderEndFaceLastsTheHertzDuration) {
  // the curved surface is left out: a sphere on a cylinder is not a Hertz sphere-on-flat contact
  // (elliptical contact), so only the flat end face has the exact closed form
  const dem::DemParams p;
  const double e_star = effective_modulus(p.soil, p.steel), m = sphere_mass_kg(p), v = 0.5;
  const Cylinder cyl{0.15, 0.025};
  const Pose pose{{-0.3, 0.1, 0.2}, Rotation::axis_angle({-1.0, 0.5, 0.2}, 2.5)};
  const Vec3 n0 = -pose.rotation.ez;  // the -z end face
  const Vec3 start = pose.to_world({0.02, 0.01, -(cyl.half_width_m + kR + kGapStart)});
  const Impact c = impact([&](Vec3 x) { return contact(cyl, pose, x, kR); }, start, n0, v, e_star, m, 1e-7);
  const double t_c = hertz_contact_duration_s(e_star, kR, m, v);
  EXPECT_NEAR(c.duration_s / t_c, 1.0, 0.02) << "measured " << c.duration_s << " s, analytic " << t_c << " s";
  EXPECT_NEAR(c.rebound_speed / v, 1.0, 1e-3);
  EXPECT_LT(c.max_normal_drift, 1e-9);
}
