// Rigid bodies of analytic shapes in the mini-DEM engine (dem/engine.hpp, MODEL.md section 8): the
// Hertz force and contact time on every shape feature against the analytic values, action and
// reaction between a body and a bed (force and moment), the load of a bed carried by a body and the
// resistance to a plate pushed into a bed, determinism across threads, checkpoints and the
// trajectory contract, and the moving-patch primitives (fixed particles, removal, added bonds and
// particles, open x ends).

#include "dem_test_support.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/dem/engine.hpp"
#include "ntsu/soil_surrogate/dem/shapes.hpp"

namespace dem = ntsu::soil_surrogate::dem;
using dem::Vec3;
using namespace ntsu::soil_surrogate::dem::shapes;

namespace {

constexpr double kR = 0.005;
const dem::Material kSteel{7850.0, 7.78e10, 0.3};
const dem::Material kRubber{1150.0, 1.7e6, 0.45};  // a tyre rubber: E about 5 MPa

dem::DemParams free_params() { return ntsu::test::free_dem_params(); }
dem::Box free_box() { return ntsu::test::free_dem_box(0.3); }

dem::BodyPart disc_part(double radius, double half_thickness, const Pose& local = {}) {
  dem::BodyPart p;
  p.kind = dem::BodyPart::Kind::disc;
  p.disc = {radius, half_thickness};
  p.local = local;
  return p;
}
dem::BodyPart cylinder_part(double radius, double half_width, const Pose& local = {}) {
  dem::BodyPart p;
  p.kind = dem::BodyPart::Kind::cylinder;
  p.cylinder = {radius, half_width};
  p.local = local;
  return p;
}

/// The part's pose in the world.
Pose part_pose(const dem::Engine& e, std::size_t b, std::size_t p) {
  return e.body_pose(b).compose(e.body(b).parts[p].local);
}

dem::BodyPart wedge_part(const Wedge& wedge, const Pose& local = {}) {
  dem::BodyPart p;
  p.kind = dem::BodyPart::Kind::wedge;
  p.wedge = wedge;
  p.local = local;
  return p;
}
/// A wedge whose faces lean 0.1 rad off the x-y plane, 10 mm either side of it at the axis.
Wedge test_wedge(double radius) {
  Wedge w;
  w.normal = {Vec3{std::sin(0.1), 0.0, std::cos(0.1)}, Vec3{std::sin(0.1), 0.0, -std::cos(0.1)}};
  w.offset_m = {0.01 * std::cos(0.1), 0.01 * std::cos(0.1)};
  w.radius_m = radius;
  w.half_width_m = 0.01 + radius * std::tan(0.1);
  return w;
}

std::optional<ShapeContact> part_contact(const dem::BodyPart& part, const Pose& pose, Vec3 x, double r) {
  switch (part.kind) {
    case dem::BodyPart::Kind::disc: return contact(part.disc, pose, x, r);
    case dem::BodyPart::Kind::cylinder: return contact(part.cylinder, pose, x, r);
    case dem::BodyPart::Kind::wedge: return contact(part.wedge, pose, x, r);
  }
  return std::nullopt;
}

double sphere_mass(double r, const dem::DemParams& p) {
  return p.soil.density_kg_per_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// ---- one sphere on each shape feature --------------------------------------------------------

/// A feature of a part: the touch point and the outward normal there, in the part's frame, and the
/// effective radius that the contact law must use.
struct FeatureCase {
  std::string name;
  dem::BodyPart part;
  Vec3 point, normal;
  Feature feature;
  double r_eff;
};

std::vector<FeatureCase> feature_cases() {
  const double R_d = 0.2, h = 0.002, R_c = 0.15, w = 0.025;
  const Pose local{{0.01, -0.02, 0.03}, Rotation::axis_angle({0.3, -1.0, 0.4}, 0.9)};  // part in the body
  const double phi = 0.3;
  const Vec3 radial{std::cos(phi), std::sin(phi), 0.0};
  const double s = 1.0 / std::sqrt(2.0);
  return {
      {"disc face", disc_part(R_d, h, local), {0.05, 0.02, h}, {0, 0, 1}, Feature::face, kR},
      {"disc rim", disc_part(R_d, h, local), R_d * radial, radial, Feature::rim, kR * h / (kR + h)},
      {"cylinder curved surface", cylinder_part(R_c, w, local), R_c * radial + Vec3{0, 0, 0.01}, radial,
       Feature::curved, kR * R_c / (kR + R_c)},
      {"cylinder end face", cylinder_part(R_c, w, local), {0.03, -0.04, -w}, {0, 0, -1}, Feature::end_face, kR},
      {"cylinder rim", cylinder_part(R_c, w, local), {R_c, 0, w}, {s, 0, s}, Feature::rim, kR},
      {"wedge face", wedge_part(test_wedge(R_c), local), {-0.02, 0.03, 0.01 - (-0.02) * std::tan(0.1)},
       {std::sin(0.1), 0.0, std::cos(0.1)}, Feature::face, kR},
      {"wedge curved surface", wedge_part(test_wedge(R_c), local), {0.0, R_c, 0.002}, {0, 1, 0}, Feature::curved,
       kR * R_c / (kR + R_c)},
  };
}

const Pose kBodyPose{{0.02, 0.01, -0.03}, Rotation::axis_angle({1.0, 2.0, 3.0}, 0.7)};

dem::RigidBody elastic_body(const dem::BodyPart& part, const dem::Material& m) {
  dem::RigidBody b;
  b.parts = {part};
  b.material = m;
  b.interaction = {1.0, 0.0, 0.0};  // no damping, no friction: the pure Hertz spring
  return b;
}

}  // namespace

TEST(DemBodyContact, SphereHeldOnEachFeatureFeelsTheHertzForce) {
  const dem::DemParams p = free_params();
  const double d = 1e-4;
  for (const auto& m : {kSteel, kRubber}) {
    for (const FeatureCase& fc : feature_cases()) {
      const std::string tag = fc.name + (m.shear_modulus_Pa > 1e9 ? ", steel" : ", rubber");
      dem::Engine e(p, free_box(), 1);
      const Pose world = kBodyPose.compose(fc.part.local);
      const Vec3 n = world.rotation.apply(fc.normal);
      const Vec3 centre = world.to_world(fc.point + (kR - d) * fc.normal);
      e.add_particle(centre, kR);
      e.set_fixed(0, true);
      e.add_body(elastic_body(fc.part, m), kBodyPose);
      const auto c = part_contact(fc.part, world, centre, kR);
      ASSERT_TRUE(c.has_value()) << tag;
      ASSERT_EQ(c->feature, fc.feature) << tag << ": " << feature_name(c->feature);
      e.step();
      // 4/3 E* sqrt(R*) d^1.5 along the feature's normal, E* of soil against the body's material
      const double e_star = effective_modulus(p.soil, m);
      const double want = 4.0 / 3.0 * e_star * std::sqrt(fc.r_eff) * std::pow(d, 1.5);
      const Vec3 f = e.body_force_on_particle(0, 0);
      EXPECT_NEAR(norm(f) / want, 1.0, 1e-9) << tag;
      EXPECT_NEAR(dot(f, n) / norm(f), 1.0, 1e-12) << tag;
      // the reaction on the body, and the moment of the force at the contact point
      const dem::BodyForce& bf = e.body_force(0);
      EXPECT_EQ(bf.contacts, 1u) << tag;
      EXPECT_EQ(bf.force_N.x, -f.x);
      EXPECT_EQ(bf.force_N.z, -f.z);
      const Vec3 m_want = cross(c->point - kBodyPose.position, -1.0 * f);
      EXPECT_LE(norm(bf.moment_N_m - m_want), 1e-12 * norm(m_want) + 1e-18) << tag;
      EXPECT_EQ(e.positions()[0].x, centre.x);  // fixed: it stays put
    }
  }
}

TEST(DemShapes, OpenerBootClosesTheVBetweenTheDiscsAndNothingElse) {
  const double R = 0.19, h = 0.002, r = kR;
  const DoubleDisc dd = double_disc_opener(R, h, 11.0 * std::numbers::pi / 180.0);
  const Vec3 mid = 0.5 * (dd.poses[0].position + dd.poses[1].position);
  for (std::size_t k = 0; k < 2; ++k) {
    const Pose& disc = dd.poses[k];
    Vec3 into = disc.rotation.ez;  // from disc k into the V
    if (dot(into, mid - disc.position) < 0.0) into = -1.0 * into;
    // the inner face, half way out behind the centre: a sphere 3 mm into the V is 3 mm + r inside
    // the boot, pushed back towards disc k
    const Vec3 on_face = disc.position + h * into - (0.5 * R) * disc.rotation.ex;
    const auto in_v = contact(dd.boot, dd.boot_pose, on_face + 0.003 * into, r);
    ASSERT_TRUE(in_v.has_value()) << k;
    EXPECT_NEAR(in_v->overlap_m, r + 0.003, 1e-12) << k;
    EXPECT_NEAR(dot(in_v->normal, into), -1.0, 1e-12) << k;
    EXPECT_EQ(in_v->feature, Feature::face);
    // a sphere on the disc's outer face touches the disc only: the disc's thickness lies between
    const Vec3 outside = disc.position - (h + 0.9 * r) * into - (0.5 * R) * disc.rotation.ex;
    EXPECT_TRUE(contact(dd.disc, disc, outside, r).has_value()) << k;
    EXPECT_FALSE(contact(dd.boot, dd.boot_pose, outside, r).has_value()) << k;
  }
  // ahead of the meeting point and under the rims the boot is not there
  const Vec3 ahead = dd.meeting_point + (r + 0.001) * Vec3{std::sin(std::numbers::pi / 4.0), 0.0, -std::cos(std::numbers::pi / 4.0)};
  EXPECT_FALSE(contact(dd.boot, dd.boot_pose, ahead, r).has_value());
  const Vec3 below = dd.poses[0].position - (R + 0.5 * r) * dd.poses[0].rotation.ey;  // under its rim
  EXPECT_TRUE(contact(dd.disc, dd.poses[0], below, r).has_value());
  EXPECT_FALSE(contact(dd.boot, dd.boot_pose, below, r).has_value());
  // the culling bound holds: no point of the boot lies beyond its half-width
  for (double a = 0.0; a < 2.0 * std::numbers::pi; a += 0.1)
    for (double z : {-0.2, -0.1, -0.05, 0.05, 0.1, 0.2}) {
      const Vec3 body{dd.boot.radius_m * std::cos(a), dd.boot.radius_m * std::sin(a), z};
      if (std::abs(z) <= dd.boot.half_width_m) continue;
      const bool inside = dot(dd.boot.normal[0], body) <= dd.boot.offset_m[0] && dot(dd.boot.normal[1], body) <= dd.boot.offset_m[1];
      EXPECT_FALSE(inside) << a << " " << z;
    }
}

namespace {

struct Bounce {
  double duration_s = 0.0;
  double rebound_speed = 0.0;  ///< along the normal, after the contact
};

/// The sphere starts just outside the feature and moves along -n at speed v (or stays at rest and
/// the body comes at it with speed v); the contact starts and ends where the overlap along the
/// normal line crosses zero (linear within the step).
Bounce bounce(const FeatureCase& fc, const dem::Material& m, double restitution, double v, bool body_moves) {
  dem::DemParams p = free_params();
  p.time_step_s = 2e-6;
  dem::Engine e(p, free_box(), 1);
  const Pose world = kBodyPose.compose(fc.part.local);
  const Vec3 n = world.rotation.apply(fc.normal);
  const Vec3 touch = world.to_world(fc.point);
  const double gap = 2e-6;
  e.add_particle(touch + (kR + gap) * n, kR);
  dem::RigidBody body = elastic_body(fc.part, m);
  body.interaction.restitution = restitution;
  Motion motion;
  if (body_moves)
    motion.velocity_m_per_s = v * n;
  else
    e.set_velocity(0, -v * n);
  e.add_body(body, kBodyPose, motion);
  // overlap of the sphere with the feature's tangent plane, which moves with the body
  const auto overlap = [&]() {
    const Vec3 moved = touch + (e.body_pose(0).position - kBodyPose.position);
    return kR - dot(e.positions()[0] - moved, n);
  };
  Bounce out;
  bool touched = false;
  double t_on = 0.0, prev = overlap(), prev_t = 0.0;
  for (int k = 0; k < 200000; ++k) {
    e.step();
    const double s = overlap();
    if (!touched && s > 0.0) {
      touched = true;
      t_on = prev_t + (e.time_s() - prev_t) * (-prev) / (s - prev);
    } else if (touched && s <= 0.0) {
      out.duration_s = prev_t + (e.time_s() - prev_t) * prev / (prev - s) - t_on;
      out.rebound_speed = dot(e.velocities()[0], n) - (body_moves ? v : 0.0);
      return out;
    }
    prev = s;
    prev_t = e.time_s();
  }
  ADD_FAILURE() << fc.name << ": the sphere never left";
  return out;
}

}  // namespace

TEST(DemBodyContact, SphereBouncesOffEachFeatureInTheHertzTime) {
  const dem::DemParams p = free_params();
  const double v = 0.5;
  const double m = sphere_mass(kR, p);
  for (const FeatureCase& fc : feature_cases()) {
    for (bool body_moves : {false, true}) {
      const std::string tag = fc.name + (body_moves ? ", the body moving" : ", the sphere moving");
      const Bounce b = bounce(fc, kSteel, 1.0, v, body_moves);
      const double t_c = hertz_contact_duration_s(effective_modulus(p.soil, kSteel), fc.r_eff, m, v);
      EXPECT_NEAR(b.duration_s / t_c, 1.0, 0.02) << tag << ": " << b.duration_s << " s, Hertz " << t_c << " s";
      // elastic: it leaves with its approach speed relative to the body
      EXPECT_NEAR(b.rebound_speed / v, 1.0, 1e-3) << tag;
    }
  }
  // a damped contact restitutes the body's value (rubber, on the curved surface of a tyre)
  const FeatureCase tyre = feature_cases()[2];
  const Bounce b = bounce(tyre, kRubber, 0.5, v, false);
  EXPECT_NEAR(b.rebound_speed / v, 0.5, 0.01);
}

TEST(DemBodyContact, BadBodiesAndStatesAreRefused) {
  dem::Engine e(free_params(), free_box(), 1);
  dem::RigidBody empty;
  EXPECT_THROW(e.add_body(empty), ntsu::InputError);
  dem::RigidBody b;
  b.parts = {disc_part(0.1, 0.1)};  // half-thickness not below the radius
  EXPECT_THROW(e.add_body(b), ntsu::InputError);
  b.parts = {cylinder_part(0.0, 0.02)};
  EXPECT_THROW(e.add_body(b), ntsu::InputError);
  b.parts = {cylinder_part(0.1, 0.02)};
  b.interaction.restitution = 0.0;
  EXPECT_THROW(e.add_body(b), ntsu::InputError);
  b.interaction.restitution = 0.5;
  Pose skew;
  skew.rotation.ex = {1.0, 0.1, 0.0};
  EXPECT_THROW(e.add_body(b, skew), ntsu::InputError);
  EXPECT_EQ(e.body_count(), 0u);
  EXPECT_EQ(e.add_body(b), 0u);
  EXPECT_THROW(e.set_body_state(0, skew, {}), ntsu::InputError);
  EXPECT_THROW(e.set_body_state(1, {}, {}), ntsu::InputError);
  try {
    dem::RigidBody two;
    two.parts = {disc_part(0.1, 0.002), disc_part(0.1, 0.2)};
    e.add_body(two);
    FAIL() << "accepted a disc thicker than its radius";
  } catch (const ntsu::InputError& err) {
    EXPECT_NE(std::string(err.what()).find("part 1 disc"), std::string::npos) << err.what();
  }
}

// ---- beds ------------------------------------------------------------------------------------

namespace {

struct Rng {
  std::uint64_t s;
  double uniform(double lo, double hi) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(s >> 11) * 0x1.0p-53;
  }
};

/// The 70 x 70 mm bin of the small beds.
dem::Box small_bin() {
  dem::Box b;
  b.x_min_m = b.y_min_m = -0.035;
  b.x_max_m = b.y_max_m = 0.035;
  b.z_max_m = 0.3;
  return b;
}

/// Particles of radius U(0.95, 1.05) kR on a jittered lattice over the bin's floor from z0 up;
/// `between(k)` runs before the k-th.
template <class Between>
void fill(dem::Engine& e, int count, double z0, std::uint64_t seed, Between&& between) {
  const dem::Box& b = e.box();
  const double rmax = 1.05 * kR, spacing = 2.2 * rmax;
  const int nx = static_cast<int>((b.x_max_m - b.x_min_m - 2 * rmax) / spacing) + 1;
  const int ny = static_cast<int>((b.y_max_m - b.y_min_m - 2 * rmax) / spacing) + 1;
  Rng rng{seed};
  for (int k = 0; k < count; ++k) {
    between(k);
    const int ix = k % nx, iy = (k / nx) % ny, iz = k / (nx * ny);
    const Vec3 x{b.x_min_m + rmax + ix * spacing + rng.uniform(-0.1, 0.1) * kR,
                 b.y_min_m + rmax + iy * spacing + rng.uniform(-0.1, 0.1) * kR, z0 + rmax + iz * spacing};
    e.add_particle(x, kR * rng.uniform(0.95, 1.05));
  }
}

constexpr int kBedParticles = 400;

/// A settled, unbonded bed of 400 particles (about 72 mm deep) and, interleaved in index order, a
/// cluster of 27 fixed particles far above it (touching each other, never the bed): the removal
/// test takes the cluster out again. Settled once for all the tests.
struct ClusterBed {
  dem::Engine engine;
  std::vector<std::uint8_t> bed;  ///< 1 for the bed's particles, 0 for the cluster's
};

const ClusterBed& cluster_bed() {
  static const ClusterBed cb = [] {
    dem::DemParams p;
    dem::Engine e(p, small_bin(), 1);
    std::vector<std::uint8_t> bed;
    std::vector<Vec3> cluster;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) cluster.push_back({(i - 1) * 1.96 * kR, (j - 1) * 1.96 * kR, 0.24 + k * 1.96 * kR});
    std::size_t next = 0;
    fill(e, kBedParticles, 0.0, 11, [&](int k) {
      if (k % 15 == 7 && next < cluster.size()) {
        e.set_fixed(e.add_particle(cluster[next++], kR), true);
        bed.push_back(0);
      }
      bed.push_back(1);
    });
    while (next < cluster.size()) {
      e.set_fixed(e.add_particle(cluster[next++], kR), true);
      bed.push_back(0);
    }
    e.step(10000);  // 0.5 s: dropped from at most 130 mm, the bed is at rest
    return ClusterBed{std::move(e), std::move(bed)};
  }();
  return cb;
}

/// The bed alone (the cluster removed).
const dem::Engine& settled_bed() {
  static const dem::Engine bed = [] {
    dem::Engine e = cluster_bed().engine;
    (void)e.remove_particles(cluster_bed().bed);
    return e;
  }();
  return bed;
}

/// Highest particle top of the bed within `radius` of the vertical through (x, y) (the far cluster
/// above it left out).
double local_top(const dem::Engine& e, double x, double y, double radius) {
  double top = 0.0;
  for (std::size_t i = 0; i < e.particle_count(); ++i) {
    const Vec3 q = e.positions()[i];
    if (std::hypot(q.x - x, q.y - y) < radius && q.z < 0.2) top = std::max(top, q.z + e.radii()[i]);
  }
  return top;
}

/// Action and reaction: the body's forces on the particles sum to minus its load, and their
/// moments about its reference point (with the torques on the particles) to minus its moment.
void expect_action_reaction(const dem::Engine& e, std::size_t b, const std::string& tag) {
  const Vec3 xb = e.body_pose(b).position;
  Vec3 f_sum{}, m_sum{};
  double m_scale = 0.0;
  std::uint32_t touching = 0;
  for (std::uint32_t i = 0; i < e.particle_count(); ++i) {
    const Vec3 f = e.body_force_on_particle(b, i);
    const Vec3 m = cross(e.positions()[i] - xb, f) + e.body_torque_on_particle(b, i);
    f_sum += f;
    m_sum += m;
    m_scale += norm(m);
    touching += norm(f) > 0.0 ? 1u : 0u;
  }
  const dem::BodyForce& bf = e.body_force(b);
  EXPECT_GE(bf.contacts, touching) << tag;
  EXPECT_LE(norm(f_sum + bf.force_N), 1e-9 * norm(bf.force_N)) << tag;
  EXPECT_LE(norm(m_sum + bf.moment_N_m), 1e-9 * m_scale) << tag;
}

/// The double-disc opener (two 60 mm discs, 20 deg apart) as one body, its meeting point the
/// reference, `gap` above the bed's surface, moving down and forward and turning about the axle.
struct OpenerRun {
  std::size_t body = 0;
  Motion motion;
};
OpenerRun add_opener(dem::Engine& e, double gap = 0.005) {
  const DoubleDisc dd = double_disc_opener(0.06, 0.0015, 20.0 * std::numbers::pi / 180.0);
  dem::RigidBody opener;
  for (const Pose& pose : dd.poses) opener.parts.push_back(disc_part(dd.disc.radius_m, dd.disc.half_thickness_m, pose));
  const double top = local_top(e, 0.0, 0.0, 0.02);
  OpenerRun r;
  r.motion.velocity_m_per_s = {0.1, 0.0, -0.4};
  r.motion.angular_velocity_rad_per_s = {0.0, 1.5, 0.0};
  r.body = e.add_body(opener, Pose{{-0.01, 0.0, top + gap}, Rotation{}}, r.motion);
  return r;
}

}  // namespace

TEST(DemBodyBed, ForcesOnTheParticlesBalanceTheBodysLoad) {
  // the opener: two parts, friction and rolling friction, moving and turning
  {
    dem::Engine e = settled_bed();
    const OpenerRun r = add_opener(e);
    std::uint32_t most = 0;
    for (int k = 0; k < 8; ++k) {
      e.step(150);
      most = std::max(most, e.body_force(r.body).contacts);
      expect_action_reaction(e, r.body, "opener after " + std::to_string(150 * (k + 1)) + " steps");
    }
    EXPECT_GT(most, 5u);
  }
  // a wheel rolling into the bed without rolling friction: the moment is that of the forces at the
  // contact points
  {
    dem::Engine e = settled_bed();
    dem::RigidBody wheel;
    wheel.parts = {cylinder_part(0.04, 0.01)};
    wheel.material = kRubber;
    wheel.interaction.rolling_friction = 0.0;
    const double top = local_top(e, 0.0, 0.0, 0.02);
    const Pose axle{{-0.01, 0.0, top + 0.04 + 0.003}, Rotation::axis_angle({1.0, 0.0, 0.0}, std::numbers::pi / 2)};
    Motion rolling;
    rolling.velocity_m_per_s = {0.1, 0.0, -0.2};
    rolling.angular_velocity_rad_per_s = {0.0, 0.1 / 0.04, 0.0};  // rolling forward, about +y
    e.add_body(wheel, axle, rolling);
    std::uint32_t most = 0;
    for (int k = 0; k < 6; ++k) {
      e.step(200);
      expect_action_reaction(e, 0, "wheel");
      const Pose pose = part_pose(e, 0, 0);
      Vec3 m_sum{};
      double scale = 0.0;
      for (std::uint32_t i = 0; i < e.particle_count(); ++i) {
        const Vec3 f = e.body_force_on_particle(0, i);
        if (norm(f) == 0.0) continue;
        const auto c = contact(e.body(0).parts[0].cylinder, pose, e.positions()[i], e.radii()[i]);
        ASSERT_TRUE(c.has_value());
        const Vec3 m = cross(c->point - e.body_pose(0).position, -1.0 * f);
        m_sum += m;
        scale += norm(m);
      }
      most = std::max(most, e.body_force(0).contacts);
      EXPECT_LE(norm(m_sum - e.body_force(0).moment_N_m), 1e-9 * scale);
    }
    EXPECT_GT(most, 5u);
  }
}

TEST(DemBodyBed, DiscUnderTheBedCarriesItsWeight) {
  // A flat disc (face up, wider than the bin) 3 mm above the floor carries a bed settled on it.
  // The walls are frictionless, so they carry no vertical load and the floor is never reached: at
  // rest the disc carries the whole weight, up to the particles' remaining momentum change, which
  // averages out over 50 ms. Bound: 1 %.
  dem::DemParams p;
  p.soil_steel = {0.5, 0.0, 0.0};
  dem::Engine e(p, small_bin(), 1);
  dem::RigidBody floor;
  floor.parts = {disc_part(0.08, 0.002)};
  e.add_body(floor, Pose{{0.0, 0.0, 0.001}, Rotation{}});
  fill(e, 300, 0.003, 5, [](int) {});
  e.step(9000);
  double weight = 0.0;
  for (std::uint32_t i = 0; i < e.particle_count(); ++i) weight += e.mass_kg(i) * p.gravity_m_per_s2;
  double carried = 0.0;
  const int n = 1000;
  for (int k = 0; k < n; ++k) {
    e.step();
    carried += -e.body_force(0).force_N.z / n;  // the particles push the disc down
  }
  EXPECT_NEAR(carried / weight, 1.0, 0.01) << carried << " N of " << weight << " N";
  for (const Vec3& x : e.positions()) ASSERT_GT(x.z, 0.001 + 0.002);  // all on the disc
}

TEST(DemBodyBed, PlatePushedIntoTheBedMeetsRisingResistance) {
  // a horizontal plate (30 mm across) pushed down at 0.1 m/s from 3 mm above the surface: the
  // vertical force grows with the overburden, so the mean over 15-20 mm of depth exceeds that over
  // 2-7 mm
  dem::Engine e = settled_bed();
  const double h = 0.002, R = 0.015, v = 0.1;
  const double top = local_top(e, 0.0, 0.0, R);
  dem::RigidBody plate;
  plate.parts = {disc_part(R, h)};
  Motion down;
  down.velocity_m_per_s = {0.0, 0.0, -v};
  e.add_body(plate, Pose{{0.0, 0.0, top + 0.003 + h}, Rotation{}}, down);
  double shallow = 0.0, deep = 0.0;
  int n_shallow = 0, n_deep = 0;
  const double dt = e.params().time_step_s;
  for (int k = 0; k < static_cast<int>(0.023 / v / dt); ++k) {
    e.step();
    const double depth = top - (e.body_pose(0).position.z - h);
    const double fz = e.body_force(0).force_N.z;
    if (depth > 0.002 && depth < 0.007) {
      shallow += fz;
      ++n_shallow;
    } else if (depth > 0.015 && depth < 0.020) {
      deep += fz;
      ++n_deep;
    }
  }
  ASSERT_GT(n_shallow, 0);
  ASSERT_GT(n_deep, 0);
  shallow /= n_shallow;
  deep /= n_deep;
  EXPECT_GT(shallow, 0.0);
  EXPECT_GT(deep, 1.5 * shallow) << "shallow " << shallow << " N, deep " << deep << " N";
  expect_action_reaction(e, 0, "plate");
}

// ---- determinism -----------------------------------------------------------------------------

namespace {

struct Trace {
  std::vector<Vec3> force, moment, positions;
};
void record(const dem::Engine& e, std::size_t b, Trace& t) {
  t.force.push_back(e.body_force(b).force_N);
  t.moment.push_back(e.body_force(b).moment_N_m);
}
void expect_same(const Trace& a, const Trace& b, const std::string& tag) {
  ASSERT_EQ(a.force.size(), b.force.size()) << tag;
  for (std::size_t k = 0; k < a.force.size(); ++k) {
    ASSERT_EQ(a.force[k].x, b.force[k].x) << tag << " step " << k;
    ASSERT_EQ(a.force[k].y, b.force[k].y) << tag << " step " << k;
    ASSERT_EQ(a.force[k].z, b.force[k].z) << tag << " step " << k;
    ASSERT_EQ(a.moment[k].x, b.moment[k].x) << tag << " step " << k;
    ASSERT_EQ(a.moment[k].y, b.moment[k].y) << tag << " step " << k;
    ASSERT_EQ(a.moment[k].z, b.moment[k].z) << tag << " step " << k;
  }
  ASSERT_EQ(a.positions.size(), b.positions.size()) << tag;
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    ASSERT_EQ(a.positions[i].x, b.positions[i].x) << tag << " particle " << i;
    ASSERT_EQ(a.positions[i].z, b.positions[i].z) << tag << " particle " << i;
  }
}

/// The opener run: 600 steps (the discs reach the bed after about 250); optionally through a
/// checkpoint after 400 (restored with the other thread count), or with the caller moving the body along its
/// trajectory (set_body_state before each step(1)).
Trace opener_trace(int threads, bool via_checkpoint, bool caller_moves) {
  dem::Engine e = settled_bed();
  e.set_threads(threads);
  const OpenerRun r = add_opener(e, 0.001);
  Trace t;
  Pose pose = e.body_pose(r.body);
  for (int k = 0; k < 300; ++k) {
    if (via_checkpoint && k == 200) {
      std::stringstream buf;
      e.save(buf);
      e = dem::Engine::load(buf, threads == 1 ? 2 : 1);
    }
    if (caller_moves) {
      pose = advance(pose, r.motion, e.params().time_step_s);
      e.set_body_state(r.body, pose, r.motion);
    }
    e.step();
    record(e, r.body, t);
  }
  t.positions = e.positions();
  return t;
}

}  // namespace

TEST(DemBodyDeterminism, BodyLoadsAreBitIdenticalForAnyThreadCountAndAcrossACheckpoint) {
  const Trace one = opener_trace(1, false, false);
  EXPECT_GT(norm(one.force.back()), 0.0);
  EXPECT_GT(norm(one.force[150]), 0.0);
  expect_same(one, opener_trace(2, false, false), "2 threads");
  expect_same(one, opener_trace(1, true, false), "1 thread, then 2 through a checkpoint");
  // a caller setting each step's end state by the same rigid motion gets the same run
  expect_same(one, opener_trace(1, false, true), "moved by the caller");
}

TEST(DemBodyDeterminism, CheckpointKeepsBodiesStatesAndHistories) {
  dem::Engine e = settled_bed();
  const OpenerRun r = add_opener(e);
  e.step(600);
  // a state set but not yet stepped is kept too
  Pose next = advance(e.body_pose(r.body), r.motion, 2.0 * e.params().time_step_s);
  e.set_body_state(r.body, next, r.motion);
  std::stringstream buf;
  e.save(buf);
  dem::Engine back = dem::Engine::load(buf, 1);
  ASSERT_EQ(back.body_count(), 1u);
  EXPECT_EQ(back.body(0).parts.size(), 2u);
  EXPECT_EQ(back.body_pose(0).position.z, e.body_pose(0).position.z);
  EXPECT_EQ(back.body_force(0).force_N.z, e.body_force(0).force_N.z);
  for (int k = 0; k < 300; ++k) {
    e.step();
    back.step();
    ASSERT_EQ(e.body_force(0).force_N.z, back.body_force(0).force_N.z) << k;
    ASSERT_EQ(e.body_force(0).moment_N_m.y, back.body_force(0).moment_N_m.y) << k;
  }
}

// ---- moving-patch primitives -----------------------------------------------------------------

TEST(DemPatch, RemovedParticlesTakeTheirBondsAndHistoriesTheOthersKeepTheirs) {
  // the bed with its far cluster, bonded (the cluster to itself, the bed to itself), the plate
  // pressing into it; then the cluster removed: the rest go on exactly as they would have
  const ClusterBed& cb = cluster_bed();
  dem::Engine a = cb.engine;
  ASSERT_GT(a.form_bonds(), 0u);
  dem::RigidBody plate;
  plate.parts = {disc_part(0.015, 0.002)};
  Motion down;
  down.velocity_m_per_s = {0.02, 0.0, -0.1};
  const double top = local_top(a, 0.0, 0.0, 0.015);
  a.add_body(plate, Pose{{0.0, 0.0, top + 0.003}, Rotation{}}, down);
  a.step(600);
  ASSERT_GT(a.body_force(0).contacts, 5u);

  dem::Engine b = a;
  const std::vector<std::uint32_t> map = b.remove_particles(cb.bed);
  ASSERT_EQ(map.size(), a.particle_count());
  std::size_t kept = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    ASSERT_EQ(map[i] == UINT32_MAX, cb.bed[i] == 0) << i;
    if (map[i] != UINT32_MAX) {
      ASSERT_EQ(map[i], kept++);
    }
  }
  ASSERT_EQ(b.particle_count(), kept);
  // the bonds between kept particles, renumbered, with their state
  std::vector<dem::BondReport> want;
  for (const auto& bond : a.bonds())
    if (cb.bed[bond.i] && cb.bed[bond.j]) {
      dem::BondReport r = bond;
      r.i = map[bond.i];
      r.j = map[bond.j];
      want.push_back(r);
    }
  const auto got = b.bonds();
  ASSERT_EQ(got.size(), want.size());
  ASSERT_LT(got.size(), a.bonds().size());  // the cluster's went with it
  for (std::size_t k = 0; k < got.size(); ++k) {
    ASSERT_EQ(got[k].i, want[k].i);
    ASSERT_EQ(got[k].j, want[k].j);
    ASSERT_EQ(got[k].normal_force_N, want[k].normal_force_N);
    ASSERT_EQ(got[k].shear_force_N, want[k].shear_force_N);
  }
  // the next steps: positions, body load and bonds as without the removal (the cluster touched
  // nothing of the rest), so every history was carried
  for (int k = 0; k < 400; ++k) {
    a.step();
    b.step();
    ASSERT_EQ(a.body_force(0).force_N.z, b.body_force(0).force_N.z) << k;
    ASSERT_EQ(a.body_force(0).moment_N_m.x, b.body_force(0).moment_N_m.x) << k;
  }
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (map[i] == UINT32_MAX) continue;
    ASSERT_EQ(a.positions()[i].x, b.positions()[map[i]].x) << i;
    ASSERT_EQ(a.positions()[i].z, b.positions()[map[i]].z) << i;
    ASSERT_EQ(a.angular_velocities()[i].y, b.angular_velocities()[map[i]].y) << i;
  }
  EXPECT_THROW((void)b.remove_particles(std::vector<std::uint8_t>(3, 1)), ntsu::InputError);
}

TEST(DemPatch, AddedParticleLeavesTheOthersHistoriesAlone) {
  dem::Engine a = settled_bed();
  dem::RigidBody plate;
  plate.parts = {disc_part(0.015, 0.002)};
  Motion down;
  down.velocity_m_per_s = {0.03, 0.0, -0.1};
  a.add_body(plate, Pose{{0.0, 0.0, local_top(a, 0.0, 0.0, 0.015) + 0.003}, Rotation{}}, down);
  a.step(400);
  dem::Engine b = a;
  const std::uint32_t extra = b.add_particle({0.0, 0.0, 0.25}, kR);  // far above, held there
  b.set_fixed(extra, true);
  for (int k = 0; k < 300; ++k) {
    a.step();
    b.step();
    ASSERT_EQ(a.body_force(0).force_N.z, b.body_force(0).force_N.z) << k;
  }
  for (std::uint32_t i = 0; i < a.particle_count(); ++i) {
    ASSERT_EQ(a.positions()[i].x, b.positions()[i].x) << i;
    ASSERT_EQ(a.positions()[i].z, b.positions()[i].z) << i;
  }
  EXPECT_EQ(b.positions()[extra].z, 0.25);
}

TEST(DemPatch, FixedParticlesStayPutAndStillFeelForces) {
  dem::Engine e = settled_bed();
  // fix the particles under the plate's centre
  std::vector<std::uint32_t> fixed;
  const double top = local_top(e, 0.0, 0.0, 0.015);
  for (std::uint32_t i = 0; i < e.particle_count(); ++i) {
    const Vec3 x = e.positions()[i];
    if (std::hypot(x.x, x.y) < 0.012 && x.z > top - 0.03) {
      e.set_fixed(i, true);
      fixed.push_back(i);
    }
  }
  ASSERT_GT(fixed.size(), 3u);
  std::vector<Vec3> at;
  for (std::uint32_t i : fixed) at.push_back(e.positions()[i]);
  dem::RigidBody plate;
  plate.parts = {disc_part(0.015, 0.002)};
  Motion down;
  down.velocity_m_per_s = {0.0, 0.0, -0.1};
  e.add_body(plate, Pose{{0.0, 0.0, top + 0.003}, Rotation{}}, down);
  double felt = 0.0;
  for (int k = 0; k < 600; ++k) {
    e.step();
    for (std::uint32_t i : fixed) felt = std::max(felt, norm(e.body_force_on_particle(0, i)));
  }
  for (std::size_t k = 0; k < fixed.size(); ++k) {
    EXPECT_TRUE(e.is_fixed(fixed[k]));
    ASSERT_EQ(e.positions()[fixed[k]].x, at[k].x);
    ASSERT_EQ(e.positions()[fixed[k]].z, at[k].z);
    ASSERT_EQ(e.velocities()[fixed[k]].z, 0.0);
  }
  EXPECT_GT(felt, 0.0);  // the plate reached them
  EXPECT_THROW(e.set_velocity(fixed[0], {0, 0, 1}), std::logic_error);
  // freed, a particle pressed by the plate moves again
  for (std::uint32_t i : fixed) e.set_fixed(i, false);
  EXPECT_FALSE(e.is_fixed(fixed[0]));
  e.step(100);
  bool moved = false;
  for (std::size_t k = 0; k < fixed.size(); ++k) moved = moved || e.positions()[fixed[k]].z != at[k].z;
  EXPECT_TRUE(moved);
}

TEST(DemPatch, NothingIsComputedBetweenFixedParticlesAndTheFreeOnesMoveTheSame) {
  // The same bonded bed twice, its lower half held at rest: fixed in one engine, prescribed at zero
  // velocity in the other (where the held particles' pairs and bonds among themselves are all
  // computed). A plate pushed into both: every free particle and the plate's load are
  // bit-identical, since two held particles cannot move each other; only the first engine passes
  // their pairs over.
  dem::Engine a = settled_bed();
  ASSERT_GT(a.form_bonds(), 0u);
  dem::Engine b = a;
  const double top = local_top(a, 0.0, 0.0, 0.015);
  std::vector<std::uint8_t> held(a.particle_count(), 0);
  std::size_t count = 0;
  for (std::uint32_t i = 0; i < a.particle_count(); ++i) {
    if (a.positions()[i].z > 0.5 * top) continue;
    a.set_fixed(i, true);
    b.set_kinematic(i, {0.0, 0.0, 0.0});
    held[i] = 1;
    ++count;
  }
  ASSERT_GT(count, 100u);
  dem::RigidBody plate;
  plate.parts = {disc_part(0.015, 0.002)};
  Motion down;
  down.velocity_m_per_s = {0.0, 0.0, -0.1};
  for (dem::Engine* e : {&a, &b}) e->add_body(plate, Pose{{0.0, 0.0, top + 0.003}, Rotation{}}, down);
  for (int k = 0; k < 400; ++k) {
    a.step();
    b.step();
  }
  for (std::uint32_t i = 0; i < a.particle_count(); ++i) {
    ASSERT_EQ(a.positions()[i].x, b.positions()[i].x) << i;
    ASSERT_EQ(a.positions()[i].y, b.positions()[i].y) << i;
    ASSERT_EQ(a.positions()[i].z, b.positions()[i].z) << i;
    ASSERT_EQ(a.velocities()[i].z, b.velocities()[i].z) << i;
  }
  EXPECT_GT(std::abs(a.body_force(0).force_N.z), 0.0);  // the plate is in the bed
  EXPECT_EQ(a.body_force(0).force_N.z, b.body_force(0).force_N.z);
  EXPECT_EQ(a.body_force(0).moment_N_m.x, b.body_force(0).moment_N_m.x);
  const auto held_pairs = [&](const dem::Engine& e) {
    std::size_t n = 0;
    for (const dem::ContactReport& c : e.contacts()) n += held[c.i] && held[c.j] ? 1 : 0;
    return n;
  };
  EXPECT_EQ(held_pairs(a), 0u);
  EXPECT_GT(held_pairs(b), 0u);
}

TEST(DemPatch, FreedParticlesFeelEachOtherAtOnceWithoutARebuild) {
  // A moving patch fixes and frees particles every coupling interval. The pairs of two fixed
  // particles stay listed (passed over while both are fixed), so freeing them needs no new lists:
  // at the first step after, the freed particles press on each other again.
  dem::Engine e = settled_bed();
  std::vector<std::uint8_t> held(e.particle_count(), 0);
  const double top = local_top(e, 0.0, 0.0, 0.015);
  for (std::uint32_t i = 0; i < e.particle_count(); ++i) {
    if (e.positions()[i].z > 0.5 * top) continue;
    e.set_fixed(i, true);
    held[i] = 1;
  }
  const auto held_pairs = [&] {
    std::size_t n = 0;
    for (const dem::ContactReport& c : e.contacts()) n += held[c.i] && held[c.j] && c.normal_force_N > 0.0 ? 1 : 0;
    return n;
  };
  (void)e.add_particle({0.0, 0.0, 0.25}, kR);  // far above: the lists are made again at the next step
  held.push_back(0);
  e.step(20);
  EXPECT_EQ(held_pairs(), 0u);  // nothing is computed between them while they are held
  const std::uint64_t rebuilds = e.counters().neighbour_rebuilds;
  for (std::uint32_t i = 0; i < held.size(); ++i)
    if (held[i]) e.set_fixed(i, false);
  e.step();
  EXPECT_EQ(e.counters().neighbour_rebuilds, rebuilds);  // a bed at rest: its lists hold
  EXPECT_GT(held_pairs(), 100u);  // freed, they press on each other from the first step
}

TEST(DemPatch, AddedBondsHoldAtTheBondStiffnessAndArePairedOnce) {
  dem::DemParams p = free_params();
  p.soil_soil = {0.5, 0.268, 0.0};
  p.bond = {1e9, 1e9, 1e5, 1e5, 1.0, 1.0};
  p.time_step_s = 1e-5;
  dem::Engine e(p, free_box(), 1);
  const double d0 = 2 * kR + 5e-4;
  e.add_particle({0, 0, 0}, kR);
  e.add_particle({d0, 0, 0}, kR);
  e.add_particle({0, 0.05, 0}, kR);
  EXPECT_EQ(e.add_bonds({{1, 0}}), 1u);
  EXPECT_EQ(e.counters().bonds_formed, 1u);
  EXPECT_THROW((void)e.add_bonds({{0, 1}}), std::logic_error);                  // already bonded
  EXPECT_THROW((void)e.add_bonds({{0, 2}, {2, 0}}), std::logic_error);          // listed twice
  EXPECT_THROW((void)e.add_bonds({{0, 3}}), ntsu::InputError);                  // no particle 3
  EXPECT_THROW((void)e.add_bonds({{2, 2}}), ntsu::InputError);
  EXPECT_EQ(e.bonds().size(), 1u);
  EXPECT_EQ(e.bonds()[0].area_m2, std::numbers::pi * kR * kR);
  // stretched: tension per stretch = S_n A
  e.set_kinematic(0, {0, 0, 0});
  e.set_kinematic(1, {1e-3, 0, 0});
  e.step(200);
  const double stretch = e.positions()[1].x - e.positions()[0].x - d0;
  const double area = std::numbers::pi * kR * kR;
  ASSERT_FALSE(e.bonds()[0].broken);
  EXPECT_NEAR(-e.bonds()[0].normal_force_N / stretch / (1e9 * area), 1.0, 0.01);
  // a far pair bonds too (at zero force, whatever the distance), and form_bonds adds no duplicate
  EXPECT_EQ(e.add_bonds({{2, 0}}), 1u);
  EXPECT_EQ(e.form_bonds(), 0u);
  EXPECT_EQ(e.bonds().size(), 2u);
}

TEST(DemPatch, OpenXEndsLetParticlesOut) {
  dem::DemParams p = free_params();
  for (bool x_walls : {true, false}) {
    dem::Box b;
    b.x_min_m = b.y_min_m = -0.05;
    b.x_max_m = b.y_max_m = 0.05;
    b.x_walls = x_walls;
    dem::Engine e(p, b, 1);
    e.add_particle({0.04, 0.0, 0.02}, kR);
    e.add_particle({0.0, 0.04, 0.02}, kR);
    e.set_velocity(0, {1.0, 0, 0});
    e.set_velocity(1, {0, 1.0, 0});
    e.step(1000);  // 50 ms: both would pass their walls by 45 mm
    if (x_walls)
      EXPECT_LT(e.positions()[0].x, 0.05);
    else
      EXPECT_GT(e.positions()[0].x, 0.05 + 0.03);  // out through the open end, and still listed
    EXPECT_LT(e.positions()[1].y, 0.05);           // the y walls stay
  }
}
