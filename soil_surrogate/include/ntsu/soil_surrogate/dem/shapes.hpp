#pragma once
/// Analytic rigid shapes for the mini-DEM (MODEL.md section 8), kept apart the way LIGGGHTS keeps
/// them apart: the shape (here), its motion (Pose and Motion, here, prescribed or integrated by the
/// caller) and the contact law (the engine's Hertz-Mindlin). No meshes: every contact is the exact
/// closest point of a sphere centre to the solid.
///
/// Axes are the DEM engine's: x forward (travel), y lateral, z up; the travel plane is x-z.
///
/// Shapes in their body frame, axis along body z:
///   Disc      a flat disc of outer radius R and half-thickness h, rounded: the points within h of
///             the mathematical disc of radius R - h in the body x-y plane (a "coin" whose edge is a
///             half torus). Features: `face` (the flat faces z = +-h), `rim` (the rounded edge).
///   Cylinder  radius R, half-width w, flat end faces z = +-w and sharp rims. Features: `curved`
///             (rho = R), `end_face` (z = +-w), `rim` (the edge circles, closest point on an edge).
///   Wedge     the intersection of two half-spaces n_k . p <= d_k and the cylinder rho <= R about
///             body z: the closed V between an opener's discs. Features: `face` (a plane),
///             `curved` (the cylinder). Its distance is the largest of the three signed distances:
///             exact inside and over the faces, a lower bound (at most sqrt 2 short) beside an edge.
///
/// Operators on Vec3 live in this nested namespace (`using namespace ...::dem::shapes`), so that
/// they never meet other files' local ones; the engine uses these same ones.

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>

#include "ntsu/soil_surrogate/dem/params.hpp"
#include "ntsu/soil_surrogate/dem/vec3.hpp"

namespace ntsu::soil_surrogate::dem::shapes {

// ---- vector algebra ------------------------------------------------------------------------
[[nodiscard]] inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
[[nodiscard]] inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
[[nodiscard]] inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
[[nodiscard]] inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
[[nodiscard]] inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
[[nodiscard]] inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline Vec3& operator-=(Vec3& a, Vec3 b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
[[nodiscard]] inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
/// a / |a|; throws InputError for a zero vector.
[[nodiscard]] Vec3 normalized(Vec3 a);

/// An orthonormal, right-handed rotation stored by its columns: the body's x, y, z axes in world
/// coordinates.
struct Rotation {
  Vec3 ex{1.0, 0.0, 0.0}, ey{0.0, 1.0, 0.0}, ez{0.0, 0.0, 1.0};

  /// Body -> world for a direction.
  [[nodiscard]] Vec3 apply(Vec3 body) const { return body.x * ex + body.y * ey + body.z * ez; }
  /// World -> body for a direction (the transpose).
  [[nodiscard]] Vec3 apply_inverse(Vec3 world) const { return {dot(ex, world), dot(ey, world), dot(ez, world)}; }

  /// Right-handed rotation by angle_rad about the (not necessarily unit, non-zero) axis.
  [[nodiscard]] static Rotation axis_angle(Vec3 axis, double angle_rad);
  /// The rotation whose columns are the given axes; throws InputError unless they are orthonormal
  /// and right-handed within 1e-9.
  [[nodiscard]] static Rotation from_axes(Vec3 ex, Vec3 ey, Vec3 ez);
};
/// Composition: (a * b).apply(v) == a.apply(b.apply(v)).
[[nodiscard]] Rotation operator*(const Rotation& a, const Rotation& b);

/// Where a body is: the world position of its body-frame origin and its orientation.
struct Pose {
  Vec3 position{};
  Rotation rotation{};

  [[nodiscard]] Vec3 to_world(Vec3 body_point) const { return position + rotation.apply(body_point); }
  [[nodiscard]] Vec3 to_body(Vec3 world_point) const { return rotation.apply_inverse(world_point - position); }
  /// The world pose of a child given in this pose's frame (e.g. a disc in the opener's frame).
  [[nodiscard]] Pose compose(const Pose& child) const {
    return {to_world(child.position), rotation * child.rotation};
  }
};

/// Rigid-body velocity state, in world coordinates, about the pose's position (the body origin).
struct Motion {
  Vec3 velocity_m_per_s{};
  Vec3 angular_velocity_rad_per_s{};

  /// Velocity of the body point at world_point: v + w x (p - origin).
  [[nodiscard]] Vec3 point_velocity(const Pose& pose, Vec3 world_point) const {
    return velocity_m_per_s + cross(angular_velocity_rad_per_s, world_point - pose.position);
  }
};

/// The pose after dt at constant motion: the origin moves by v dt, the orientation turns by the
/// exact rotation of angle |w| dt about w (left-multiplied, w being in world coordinates).
[[nodiscard]] Pose advance(const Pose& pose, const Motion& motion, double dt_s);

enum class Feature : std::uint8_t { face, rim, curved, end_face };
[[nodiscard]] const char* feature_name(Feature f);

/// A sphere touching a shape, in world coordinates.
struct ShapeContact {
  double overlap_m = 0.0;  ///< > 0
  Vec3 normal{};           ///< unit, from the body towards the sphere (the force on the sphere is +)
  Vec3 point{};            ///< on the body's surface, where the normal through the centre leaves it
  Feature feature = Feature::face;
};

struct Disc {
  double radius_m = 0.2;          ///< outer radius (rim included)
  double half_thickness_m = 0.002;  ///< < radius_m
  [[nodiscard]] double core_radius_m() const { return radius_m - half_thickness_m; }
};

struct Cylinder {
  double radius_m = 0.15;
  double half_width_m = 0.025;
};

/// The V between the discs of a double-disc opener, closed (real openers fill it with the seed
/// boot and keep it clear with inner scrapers): soil that enters it would be carried by the turning
/// discs into their meeting point and crushed there.
struct Wedge {
  std::array<Vec3, 2> normal{Vec3{0.0, 1.0, 0.0}, Vec3{0.0, -1.0, 0.0}};  ///< unit, outward, body frame
  std::array<double, 2> offset_m{0.01, 0.01};  ///< inside: normal[k] . p <= offset_m[k]
  double radius_m = 0.15;      ///< the bounding cylinder about body z through the body origin
  double half_width_m = 0.05;  ///< |z| <= half_width_m over the whole solid (to cull far spheres)
};

/// The contact of a sphere (centre in world coordinates, radius) with the shape at pose, or none
/// when the overlap is not positive. All throw InputError for a non-positive dimension (and for a
/// disc half-thickness not below its radius).
[[nodiscard]] std::optional<ShapeContact> contact(const Disc& disc, const Pose& pose, Vec3 centre_m,
                                                  double sphere_radius_m);
[[nodiscard]] std::optional<ShapeContact> contact(const Cylinder& cylinder, const Pose& pose, Vec3 centre_m,
                                                  double sphere_radius_m);
[[nodiscard]] std::optional<ShapeContact> contact(const Wedge& wedge, const Pose& pose, Vec3 centre_m,
                                                  double sphere_radius_m);

/// Double-disc opener in the opener's body frame (engine axes: x forward, z up, y lateral). Each
/// disc starts in the travel plane (its axis along y) with the point of its edge at meeting_angle_rad
/// forward of its lowest point on meeting_point; it is then turned by half the included angle about
/// the edge tangent at that point, one disc each way, so that the two meet there only and open
/// backwards and upwards. poses[0] is the left disc (centre at +y), poses[1] the right. `boot` closes
/// the V between their inner faces, within a cylinder of radius R - 2h about the lateral axis through
/// the middle of the two centres (at boot_pose, body z along -y), 2h inside the rims.
struct DoubleDisc {
  Disc disc;
  std::array<Pose, 2> poses;
  Vec3 meeting_point{};
  Wedge boot;
  Pose boot_pose;
};
[[nodiscard]] DoubleDisc double_disc_opener(double radius_m, double half_thickness_m, double included_angle_rad,
                                            Vec3 meeting_point = {}, double meeting_angle_rad = std::numbers::pi / 4.0);

/// Two equal wheels on one lateral axle through axle_centre (axes along y), their mid-planes at
/// +-lateral_offset_m from it; poses[0] at +y, poses[1] at -y.
struct WheelPair {
  Cylinder wheel;
  std::array<Pose, 2> poses;
};
[[nodiscard]] WheelPair wheel_pair(double radius_m, double half_width_m, double lateral_offset_m,
                                   Vec3 axle_centre = {});

// ---- the contact law ------------------------------------------------------------------------
// The one definition of the Hertz moduli and spring: the engine's Hertz-Mindlin (engine.cpp) is
// built on these.

/// E* = 1 / ((1 - nu_a^2) / E_a + (1 - nu_b^2) / E_b).
[[nodiscard]] double effective_modulus(const Material& a, const Material& b);
/// G* = 1 / ((2 - nu_a) / G_a + (2 - nu_b) / G_b) (Mindlin's tangential stiffness 8 G* sqrt(R* d)).
[[nodiscard]] double effective_shear_modulus(const Material& a, const Material& b);
/// Hertz normal stiffness S_n = dF_n/dd = 2 E* sqrt(R* d) (N/m; d > 0).
[[nodiscard]] inline double hertz_normal_stiffness_N_per_m(double e_star_Pa, double r_eff_m, double overlap_m) {
  return 2.0 * e_star_Pa * std::sqrt(r_eff_m * overlap_m);
}
/// Elastic Hertz normal force 4/3 E* sqrt(R*) d^1.5 = (2/3) S_n d (0 for d <= 0): the spring of the
/// engine's Hertz-Mindlin, without damping.
[[nodiscard]] inline double hertz_normal_force_N(double e_star_Pa, double r_eff_m, double overlap_m) {
  if (!(overlap_m > 0.0)) return 0.0;
  return (2.0 / 3.0) * hertz_normal_stiffness_N_per_m(e_star_Pa, r_eff_m, overlap_m) * overlap_m;
}
/// Duration of an elastic Hertz impact at normal speed v: 2.9432 d_max / v with
/// d_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), i.e. 2.868 (m*^2 / (R* E*^2 v))^(1/5).
[[nodiscard]] double hertz_contact_duration_s(double e_star_Pa, double r_eff_m, double m_eff_kg,
                                              double speed_m_per_s);

}  // namespace ntsu::soil_surrogate::dem::shapes
