#include "ntsu/soil_surrogate/dem/shapes.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "ntsu/errors.hpp"

namespace ntsu::soil_surrogate::dem::shapes {
namespace {

constexpr double kTiny = 1e-15;  // m: below this a distance counts as zero (normal undefined)

void require_positive(double v, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v)) throw InputError(std::string(what) + " must be > 0 (got " + std::to_string(v) + ")");
}

/// The world contact from one found in the body frame.
ShapeContact to_world(const Pose& pose, double overlap, Vec3 n_body, Vec3 p_body, Feature f) {
  return {overlap, pose.rotation.apply(n_body), pose.to_world(p_body), f};
}

}  // namespace

Vec3 normalized(Vec3 a) {
  const double n = norm(a);
  if (!(n > 0.0)) throw InputError("cannot normalise a zero vector");
  return (1.0 / n) * a;
}

Rotation Rotation::axis_angle(Vec3 axis, double angle_rad) {
  const Vec3 k = normalized(axis);
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  // Rodrigues: R v = v cos + (k x v) sin + k (k . v)(1 - cos), applied to the unit vectors
  auto turn = [&](Vec3 v) { return c * v + s * cross(k, v) + ((1.0 - c) * dot(k, v)) * k; };
  return {turn({1.0, 0.0, 0.0}), turn({0.0, 1.0, 0.0}), turn({0.0, 0.0, 1.0})};
}

Rotation Rotation::from_axes(Vec3 ex, Vec3 ey, Vec3 ez) {
  constexpr double tol = 1e-9;
  const bool unit = std::abs(dot(ex, ex) - 1.0) < tol && std::abs(dot(ey, ey) - 1.0) < tol &&
                    std::abs(dot(ez, ez) - 1.0) < tol;
  const bool ortho = std::abs(dot(ex, ey)) < tol && std::abs(dot(ey, ez)) < tol && std::abs(dot(ez, ex)) < tol;
  const bool right = norm(cross(ex, ey) - ez) < tol;
  if (!(unit && ortho && right)) throw InputError("rotation axes must be orthonormal and right-handed");
  return {ex, ey, ez};
}

Rotation operator*(const Rotation& a, const Rotation& b) { return {a.apply(b.ex), a.apply(b.ey), a.apply(b.ez)}; }

Pose advance(const Pose& pose, const Motion& motion, double dt_s) {
  Pose out = pose;
  out.position = pose.position + dt_s * motion.velocity_m_per_s;
  const double w = norm(motion.angular_velocity_rad_per_s);
  if (w > 0.0) out.rotation = Rotation::axis_angle(motion.angular_velocity_rad_per_s, w * dt_s) * pose.rotation;
  return out;
}

const char* feature_name(Feature f) {
  switch (f) {
    case Feature::face: return "face";
    case Feature::rim: return "rim";
    case Feature::curved: return "curved";
    case Feature::end_face: return "end_face";
  }
  return "?";
}

std::optional<ShapeContact> contact(const Disc& disc, const Pose& pose, Vec3 centre_m, double sphere_radius_m) {
  require_positive(disc.radius_m, "disc radius");
  require_positive(disc.half_thickness_m, "disc half-thickness");
  require_positive(sphere_radius_m, "sphere radius");
  if (!(disc.half_thickness_m < disc.radius_m)) throw InputError("disc half-thickness must be below its radius");
  const double h = disc.half_thickness_m, core = disc.core_radius_m();
  const Vec3 c = pose.to_body(centre_m);
  const double rho = std::hypot(c.x, c.y);
  // nearest point of the core disc (radius R - h, zero thickness); the solid is all within h of it
  const bool on_face = rho <= core;
  const Vec3 q = on_face ? Vec3{c.x, c.y, 0.0} : Vec3{core * c.x / rho, core * c.y / rho, 0.0};
  const Vec3 d = c - q;
  const double dist = norm(d);
  const double overlap = sphere_radius_m + h - dist;
  if (!(overlap > 0.0)) return std::nullopt;
  const Vec3 n = dist > kTiny ? (1.0 / dist) * d : Vec3{0.0, 0.0, 1.0};  // centre on the mid-plane: +z
  return to_world(pose, overlap, n, q + h * n, on_face ? Feature::face : Feature::rim);
}

std::optional<ShapeContact> contact(const Cylinder& cyl, const Pose& pose, Vec3 centre_m, double sphere_radius_m) {
  require_positive(cyl.radius_m, "cylinder radius");
  require_positive(cyl.half_width_m, "cylinder half-width");
  require_positive(sphere_radius_m, "sphere radius");
  const double R = cyl.radius_m, w = cyl.half_width_m;
  const Vec3 c = pose.to_body(centre_m);
  const double rho = std::hypot(c.x, c.y);
  const Vec3 er = rho > kTiny ? Vec3{c.x / rho, c.y / rho, 0.0} : Vec3{1.0, 0.0, 0.0};
  const double az = std::abs(c.z);
  const double sz = c.z >= 0.0 ? 1.0 : -1.0;
  const Vec3 ez{0.0, 0.0, 1.0};

  double dist = 0.0;  // signed distance of the centre to the surface (negative inside)
  Vec3 n{}, q{};
  Feature f = Feature::curved;
  if (rho > R && az > w) {  // nearest point on an edge circle
    q = R * er + (sz * w) * ez;
    const Vec3 d = c - q;
    dist = norm(d);
    n = (1.0 / dist) * d;  // dist > 0 here
    f = Feature::rim;
  } else if (rho > R || (az <= w && R - rho < w - az)) {  // curved surface, outside or nearest inside
    q = R * er + c.z * ez;
    n = er;
    dist = rho - R;
    f = Feature::curved;
  } else {  // end face, outside or nearest inside
    q = Vec3{c.x, c.y, sz * w};
    n = sz * ez;
    dist = az - w;
    f = Feature::end_face;
  }
  const double overlap = sphere_radius_m - dist;
  if (!(overlap > 0.0)) return std::nullopt;
  return to_world(pose, overlap, n, q, f);
}

std::optional<ShapeContact> contact(const Wedge& wedge, const Pose& pose, Vec3 centre_m, double sphere_radius_m) {
  require_positive(wedge.radius_m, "wedge radius");
  require_positive(wedge.half_width_m, "wedge half-width");
  require_positive(sphere_radius_m, "sphere radius");
  const Vec3 c = pose.to_body(centre_m);
  // the largest of the signed distances to the two planes and to the cylinder
  const double rho = std::hypot(c.x, c.y);
  double dist = rho - wedge.radius_m;
  Vec3 n = rho > kTiny ? Vec3{c.x / rho, c.y / rho, 0.0} : Vec3{1.0, 0.0, 0.0};
  Feature f = Feature::curved;
  for (std::size_t k = 0; k < 2; ++k) {
    const double s = dot(wedge.normal[k], c) - wedge.offset_m[k];
    if (s > dist) {
      dist = s;
      n = wedge.normal[k];
      f = Feature::face;
    }
  }
  const double overlap = sphere_radius_m - dist;
  if (!(overlap > 0.0)) return std::nullopt;
  return to_world(pose, overlap, n, c - dist * n, f);
}

DoubleDisc double_disc_opener(double radius_m, double half_thickness_m, double included_angle_rad,
                              Vec3 meeting_point, double meeting_angle_rad) {
  require_positive(radius_m, "opener disc radius");
  require_positive(half_thickness_m, "opener disc half-thickness");
  if (!(half_thickness_m < radius_m)) throw InputError("opener disc half-thickness must be below its radius");
  if (!(included_angle_rad > 0.0 && included_angle_rad < std::numbers::pi))
    throw InputError("opener included angle must be in (0, pi) rad");
  if (!(std::abs(meeting_angle_rad) < 0.5 * std::numbers::pi))
    throw InputError("opener meeting angle must be in (-pi/2, pi/2) rad");
  const double sp = std::sin(meeting_angle_rad), cp = std::cos(meeting_angle_rad);
  const Vec3 to_centre{-sp, 0.0, cp};  // from the meeting point to the untilted disc's centre
  const Vec3 tangent{cp, 0.0, sp};     // the edge tangent at the meeting point
  // untilted: disc axis (body z) along -y, body x forward, body y up
  const Rotation upright{{1.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, {0.0, -1.0, 0.0}};
  DoubleDisc out;
  out.disc = {radius_m, half_thickness_m};
  out.meeting_point = meeting_point;
  const double half = 0.5 * included_angle_rad;
  for (int k = 0; k < 2; ++k) {
    // a turn by +theta about the tangent moves the centre to -y: the left disc turns by -half
    const Rotation tilt = Rotation::axis_angle(tangent, k == 0 ? -half : half);
    out.poses[static_cast<std::size_t>(k)] = {meeting_point + radius_m * tilt.apply(to_centre), tilt * upright};
  }
  // the boot: between the inner faces (each disc's axis, turned towards the mid-plane, points into
  // the V; its inner face lies h along it from the centre)
  const Vec3 mid = 0.5 * (out.poses[0].position + out.poses[1].position);
  out.boot_pose = {mid, upright};
  Wedge& w = out.boot;
  w.radius_m = radius_m - 2.0 * half_thickness_m;
  double widest = 0.0;
  for (std::size_t k = 0; k < 2; ++k) {
    const Pose& disc = out.poses[k];
    Vec3 into = disc.rotation.ez;
    if (dot(into, mid - disc.position) < 0.0) into = -into;
    const Vec3 outward = -into;  // world (opener) frame
    w.normal[k] = upright.apply_inverse(outward);
    w.offset_m[k] = dot(outward, disc.position - mid) - half_thickness_m;
    // over the cylinder, |z| is largest where the plane is farthest from the mid-plane
    const Vec3 nk = w.normal[k];
    const double across = std::hypot(nk.x, nk.y);
    if (std::abs(nk.z) > kTiny) widest = std::max(widest, (std::abs(w.offset_m[k]) + across * w.radius_m) / std::abs(nk.z));
  }
  w.half_width_m = widest;
  return out;
}

WheelPair wheel_pair(double radius_m, double half_width_m, double lateral_offset_m, Vec3 axle_centre) {
  require_positive(radius_m, "wheel radius");
  require_positive(half_width_m, "wheel half-width");
  if (!(lateral_offset_m >= 0.0)) throw InputError("wheel lateral offset must be >= 0");
  // wheel axis (body z) along +y
  const Rotation axle{{1.0, 0.0, 0.0}, {0.0, 0.0, -1.0}, {0.0, 1.0, 0.0}};
  WheelPair out;
  out.wheel = {radius_m, half_width_m};
  out.poses[0] = {axle_centre + Vec3{0.0, lateral_offset_m, 0.0}, axle};
  out.poses[1] = {axle_centre + Vec3{0.0, -lateral_offset_m, 0.0}, axle};
  return out;
}

double effective_modulus(const Material& a, const Material& b) {
  return 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_Pa() +
                (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_Pa());
}

double effective_shear_modulus(const Material& a, const Material& b) {
  return 1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus_Pa + (2.0 - b.poisson_ratio) / b.shear_modulus_Pa);
}

double hertz_contact_duration_s(double e_star_Pa, double r_eff_m, double m_eff_kg, double speed_m_per_s) {
  const double d_max =
      std::pow(15.0 * m_eff_kg * speed_m_per_s * speed_m_per_s / (16.0 * e_star_Pa * std::sqrt(r_eff_m)), 0.4);
  return 2.9432 * d_max / speed_m_per_s;
}

}  // namespace ntsu::soil_surrogate::dem::shapes
