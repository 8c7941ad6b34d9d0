#include "ntsu/model/row_unit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace ntsu::model {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Jac = Eigen::Matrix<double, 2, 3>;
using AngJac = Eigen::RowVector3d;

/// A material point: position r(q), Jacobian J = dr/dq and convective acceleration
/// (dJ/dt) q', so that v = J q' + v_toolbar and a = J q'' + conv.
struct PointKin {
  Vec2 r = Vec2::Zero();
  Jac J = Jac::Zero();
  Vec2 conv = Vec2::Zero();
};

/// Body kinematics of the unit at one state. Unit vector along a trailing member at angle a below
/// the horizontal: e(a) = (-cos a, -sin a), de/da = (sin a, -cos a), d2e/da2 = -e.
class Kinematics {
 public:
  Kinematics(const RowUnit& m, double t, std::span<const double> y) : m_(m) {
    for (std::size_t i = 0; i < kCoordinates; ++i) {
      q_[i] = y[i];
      qd_[i] = y[kCoordinates + i];
      ::sincos(q_[i], &sin_[i], &cos_[i]);  // glibc: bit for bit std::sin and std::cos
    }
    toolbar_ = Vec2(m.toolbar_x0_m + m.forward_speed_m_per_s * t,
                    m.params.linkage.toolbar_pivot_height_m);
    rear_pivot_ = link_point(m.params.linkage.link_length_m);
  }

  [[nodiscard]] const Vec2& toolbar() const { return toolbar_; }
  [[nodiscard]] double q(std::size_t i) const { return q_[i]; }
  [[nodiscard]] double qd(std::size_t i) const { return qd_[i]; }
  [[nodiscard]] double cos_q(std::size_t i) const { return cos_[i]; }
  [[nodiscard]] double sin_q(std::size_t i) const { return sin_[i]; }
  [[nodiscard]] Vec3 qdot() const { return {qd_[0], qd_[1], qd_[2]}; }

  /// Point at distance s along the links from the toolbar pivot.
  [[nodiscard]] PointKin link_point(double s) const { return trailing(toolbar_, s, kLink, {}); }

  /// Point rigid with the (translating) frame, offset u from the rear link pivot P.
  [[nodiscard]] PointKin frame_point(const Point2& u) const {
    PointKin p = rear_pivot_;
    p.r += Vec2(u.x_m, u.y_m);
    return p;
  }

  /// Point at distance s along an arm pivoted on the frame at u, rotating with coordinate c.
  [[nodiscard]] PointKin arm_point(const Point2& u, double s, Coordinate c) const {
    const PointKin pivot = frame_point(u);
    return trailing(pivot.r, s, c, pivot);
  }

  /// Velocity of a point including the toolbar's forward motion.
  [[nodiscard]] Vec2 velocity(const PointKin& p) const {
    return p.J * qdot() + Vec2(m_.forward_speed_m_per_s, 0.0);
  }

 private:
  [[nodiscard]] PointKin trailing(const Vec2& origin, double s, Coordinate c,
                                  const PointKin& base) const {
    const double ca = cos_[c];
    const double sa = sin_[c];
    PointKin p = base;
    p.r = origin + s * Vec2(-ca, -sa);
    p.J.col(c) += s * Vec2(sa, -ca);
    p.conv += s * Vec2(ca, sa) * qd_[c] * qd_[c];
    return p;
  }

  const RowUnit& m_;
  std::array<double, kCoordinates> q_{};
  std::array<double, kCoordinates> qd_{};
  std::array<double, kCoordinates> cos_{};
  std::array<double, kCoordinates> sin_{};
  Vec2 toolbar_;
  PointKin rear_pivot_;  ///< the rear link pivot P, which every frame point is offset from
};

struct Body {
  double mass_kg;
  double inertia_kg_m2;  ///< about its centroid, for rotation with coordinate `rotates_with`
  PointKin centroid;
  int rotates_with;      ///< coordinate index or -1 (translating body)
};

/// The bodies of the unit at one state (MODEL.md section 2).
std::array<Body, 5> bodies(const RowUnit& m, const Kinematics& k, std::size_t& count) {
  const UnitParams& p = m.params;
  const double L = p.linkage.link_length_m;
  const double L0 = p.arm.length_m;
  std::array<Body, 5> b{};
  count = 0;
  b[count++] = {p.linkage.links_mass_kg, p.linkage.links_mass_kg * L * L / 12.0,
                k.link_point(0.5 * L), kLink};
  b[count++] = {p.frame.mass_kg, 0.0, k.frame_point(p.frame.com_from_link_pivot), -1};
  b[count++] = {p.arm.mass_kg, p.arm.centroidal_inertia_kg_m2,
                k.arm_point(p.frame.arm_pivot_from_link_pivot, 0.5 * L0, kArm), kArm};
  b[count++] = {p.gauge_wheel.mass_kg,
                p.gauge_wheel.lump_spin_inertia ? p.gauge_wheel.spin_inertia_kg_m2 : 0.0,
                k.arm_point(p.frame.arm_pivot_from_link_pivot, L0, kArm), kArm};
  if (p.press_wheel.enabled) {
    b[count++] = {p.press_wheel.mass_kg, 0.0,
                  k.arm_point(p.frame.press_pivot_from_link_pivot, p.press_wheel.arm_length_m,
                              kPressArm),
                  kPressArm};
  }
  return b;
}

AngJac angular_jacobian(int coordinate) {
  AngJac j = AngJac::Zero();
  if (coordinate >= 0) j(coordinate) = 1.0;
  return j;
}

Mat3 assemble_mass(const std::array<Body, 5>& b, std::size_t count, Vec3* convective_force) {
  Mat3 M = Mat3::Zero();
  Vec3 c = Vec3::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Jac& J = b[i].centroid.J;
    const AngJac Jw = angular_jacobian(b[i].rotates_with);
    M.noalias() += b[i].mass_kg * J.transpose() * J + b[i].inertia_kg_m2 * Jw.transpose() * Jw;
    c.noalias() += b[i].mass_kg * J.transpose() * b[i].centroid.conv;
  }
  if (convective_force) *convective_force = c;
  return M;
}

/// Downforce spring: length l, dl/dq and compressive force F = k max(0, l_0 - l) (a compression
/// spring: it pushes, never pulls).
struct SpringState {
  double length_m;
  Eigen::RowVector3d dlength_dq;
  double force_N;
};
SpringState downforce_spring(const RowUnit& m, const Kinematics& k) {
  const SpringParams& s = m.params.spring;
  const PointKin S = k.link_point(s.link_attachment_from_pivot_m);
  const Vec2 B = k.toolbar() + Vec2(s.bracket_from_toolbar_pivot.x_m, s.bracket_from_toolbar_pivot.y_m);
  const Vec2 d = S.r - B;
  const double l = d.norm();
  SpringState st;
  st.length_m = l;
  st.dlength_dq = (d / l).transpose() * S.J;
  st.force_N = s.stiffness_N_per_m * std::max(0.0, s.free_length_m - l);
  return st;
}

/// Reference points of the soil-engaging bodies (BodyState's points): the opener's lowest point,
/// the gauge-wheel axle, the press-wheel axle (the press-arm pivot when there is no press wheel).
std::array<PointKin, kSoilBodies> soil_body_points(const RowUnit& m, const Kinematics& k) {
  const UnitParams& p = m.params;
  return {k.frame_point(p.frame.opener_bottom_from_link_pivot),
          k.arm_point(p.frame.arm_pivot_from_link_pivot, p.arm.length_m, kArm),
          p.press_wheel.enabled
              ? k.arm_point(p.frame.press_pivot_from_link_pivot, p.press_wheel.arm_length_m, kPressArm)
              : k.frame_point(p.frame.press_pivot_from_link_pivot)};
}

BodyStates body_states(const RowUnit& m, const Kinematics& k,
                       const std::array<PointKin, kSoilBodies>& points) {
  BodyStates states{};
  for (std::size_t b = 0; b < kSoilBodies; ++b) {
    const Vec2 v = k.velocity(points[b]);
    BodyState& st = states[b];
    st.x_m = points[b].r.x();
    st.y_m = points[b].r.y();
    st.vx_m_per_s = v.x();
    st.vy_m_per_s = v.y();
    const double r = m.soil_bodies[b].radius_m;
    st.angular_velocity_rad_per_s = r > 0.0 ? -v.x() / r : 0.0;  // rolling without slip
  }
  return states;
}

PointKin gauge_wheel_bottom(const RowUnit& m, const Kinematics& k) {
  PointKin p = k.arm_point(m.params.frame.arm_pivot_from_link_pivot, m.params.arm.length_m, kArm);
  p.r.y() -= m.params.gauge_wheel.radius_m;
  return p;
}

PointKin press_wheel_bottom(const RowUnit& m, const Kinematics& k) {
  const PressWheelParams& pw = m.params.press_wheel;
  PointKin p = k.arm_point(m.params.frame.press_pivot_from_link_pivot, pw.arm_length_m, kPressArm);
  p.r.y() -= pw.radius_m;
  return p;
}

/// Handle and lower-stop penetrations (m) and their rates (m/s).
struct StopState {
  double handle_delta, handle_rate, lower_delta, lower_rate;
};
StopState stops(const RowUnit& m, const Kinematics& k) {
  const double L1 = m.params.arm.stop_lever_m;
  return {L1 * (m.geometry.stop_angle_rad - k.q(kArm)), -L1 * k.qd(kArm),
          L1 * (k.q(kArm) - m.geometry.lower_stop_angle_rad), L1 * k.qd(kArm)};
}

/// Full evaluation at one state: forces, mass matrix and accelerations q'', returned.
/// `full`: also every derived quantity of the observation (depths, bottoms, forces) into *full;
/// the right-hand side needs only the accelerations (and no observation to fill).
Vec3 evaluate(const RowUnit& m, const SoilEnvironment& soil, const ContactLatch& latch, double t,
              std::span<const double> y, Observation* full) {
  const UnitParams& p = m.params;
  const Kinematics k(m, t, y);
  const Vec3 qd = k.qdot();

  // M, c and gravity in closed form (InertiaCoefficients)
  const InertiaCoefficients& in = m.inertia;
  Mat3 M;
  Vec3 conv_force;
  Vec3 Q;
  for (std::size_t a = 0; a < kCoordinates; ++a) {
    double c = 0.0;
    for (std::size_t b = 0; b < kCoordinates; ++b) {
      const double cos_ab = k.cos_q(a) * k.cos_q(b) + k.sin_q(a) * k.sin_q(b);
      const double sin_ab = k.sin_q(a) * k.cos_q(b) - k.cos_q(a) * k.sin_q(b);
      M(a, b) = in.A[a][b] * cos_ab;
      c += in.A[a][b] * k.qd(b) * k.qd(b) * sin_ab;
    }
    M(a, a) += in.D[a];
    conv_force(a) = c;
    Q(a) = p.gravity_m_per_s2 * in.B[a] * k.cos_q(a);
  }

  const SpringState spring = downforce_spring(m, k);
  Q += spring.force_N * spring.dlength_dq.transpose();

  if (p.press_wheel.enabled) {
    const auto& pw = p.press_wheel;
    const double k_rot = pw.spring_stiffness_N_per_m * pw.arm_length_m * pw.arm_length_m;
    Q(kPressArm) += k_rot * (m.geometry.press_free_angle_rad - k.q(kPressArm));
  }

  if (m.switches.damping) {
    Q(kLink) -= p.linkage.pivot_damping_N_m_s_per_rad * qd(kLink);
    Q(kArm) -= p.arm.pivot_damping_N_m_s_per_rad * qd(kArm);
    Q(kPressArm) -= p.press_wheel.pivot_damping_N_m_s_per_rad * qd(kPressArm);
  }

  const StopState st = stops(m, k);
  double handle_force_N = 0.0, lower_stop_force_N = 0.0;
  if (m.switches.contact) {
    const double L1 = p.arm.stop_lever_m;
    handle_force_N =
        contact_force(p.handle.contact, st.handle_delta, st.handle_rate, latch.handle_v0_m_per_s);
    lower_stop_force_N = contact_force(p.handle.contact, st.lower_delta, st.lower_rate,
                                       latch.lower_stop_v0_m_per_s);
    Q(kArm) += (handle_force_N - lower_stop_force_N) * L1;
  }

  // Soil loads through the seam: each body's state out, its load back, the force mapped through
  // the Jacobian of the body's reference point. The moments need no mapping: the frame translates
  // (the linkage takes the opener's moment) and the wheels spin freely on their axles.
  const auto points = soil_body_points(m, k);
  const BodyStates states = body_states(m, k, points);
  std::array<Penetration, kSoilBodies> pen{};  // the observation's, found with the loads
  const bool pen_found = full != nullptr && m.switches.soil;
  const BodyLoads loads = pen_found        ? soil.loads_and_penetrations(t, states, m.soil_bodies, pen)
                          : m.switches.soil ? soil.loads(t, states)
                                            : BodyLoads{};
  for (std::size_t i = 0; i < kSoilBodies; ++i) {
    const Vec2 f(loads[i].fx_N, loads[i].fy_N);
    Q.noalias() += points[i].J.transpose() * f;
  }

  // Locked coordinates: q'' = 0 (row and column replaced by the identity).
  Vec3 rhs = Q - conv_force;
  for (std::size_t i = 0; i < kCoordinates; ++i) {
    const bool locked = m.switches.locked[i] || (i == kPressArm && !p.press_wheel.enabled);
    if (locked) {
      M.row(i).setZero();
      M.col(i).setZero();
      M(i, i) = 1.0;
      rhs(i) = 0.0;
    }
  }
  const Vec3 qdd = M.llt().solve(rhs);
  if (!full) return qdd;
  Observation& o = *full;
  o.handle_penetration_m = st.handle_delta;
  o.handle_force_N = handle_force_N;
  o.lower_stop_force_N = lower_stop_force_N;
  if (!pen_found) {
    for (std::size_t i = 0; i < kSoilBodies; ++i) pen[i] = penetration(soil, states[i], m.soil_bodies[i]);
  }

  // Observation
  const PointKin frame_com = k.frame_point(p.frame.com_from_link_pivot);
  o.toolbar_x_m = k.toolbar().x();
  o.frame_com_y_m = frame_com.r.y();
  o.frame_vertical_acceleration_m_per_s2 = (frame_com.J * qdd + frame_com.conv).y();
  o.link_angle_rad = k.q(kLink);
  o.arm_angle_rad = k.q(kArm);
  o.press_arm_angle_rad = k.q(kPressArm);
  constexpr auto kOpener = static_cast<std::size_t>(SoilBody::opener);
  constexpr auto kGauge = static_cast<std::size_t>(SoilBody::gauge_wheels);
  constexpr auto kPress = static_cast<std::size_t>(SoilBody::press_wheel);
  auto bottom_y = [&](std::size_t i) { return states[i].y_m - m.soil_bodies[i].reference_above_bottom_m; };
  o.opener_bottom_x_m = states[kOpener].x_m;
  o.opener_bottom_y_m = bottom_y(kOpener);
  o.gauge_wheel_bottom_y_m = bottom_y(kGauge);
  o.press_wheel_bottom_y_m = bottom_y(kPress);
  o.furrow_depth_m = pen[kOpener].depth_m;
  o.gauge_wheel_sinkage_m = pen[kGauge].depth_m;
  o.seeding_intensity_m = o.gauge_wheel_bottom_y_m - o.opener_bottom_y_m;
  o.soil_loads = loads;
  o.soil_bodies = states;
  o.total_vertical_soil_force_N =
      loads[kOpener].vertical_N() + loads[kGauge].vertical_N() + loads[kPress].vertical_N();
  o.total_horizontal_soil_force_N =
      loads[kOpener].draft_N() + loads[kGauge].draft_N() + loads[kPress].draft_N();
  o.spring_force_N = spring.force_N;
  for (std::size_t i = 0; i < kCoordinates; ++i) o.acceleration[i] = qdd(i);
  return qdd;
}

}  // namespace

RowUnit::RowUnit(const UnitParams& unit, const ModelSwitches& sw, double forward_speed)
    : params(unit), geometry(derive_geometry(unit)), soil_bodies(soil_body_geometry(unit)),
      switches(sw), forward_speed_m_per_s(forward_speed) {
  // s_ic from the bodies' Jacobians at q = 0, where column c is s_ic (0, -1).
  const std::array<double, kStateSize> zero{};
  const Kinematics k(*this, 0.0, zero);
  std::size_t n = 0;
  const auto b = bodies(*this, k, n);
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, kCoordinates> s{};
    for (std::size_t c = 0; c < kCoordinates; ++c) s[c] = -b[i].centroid.J(1, static_cast<Eigen::Index>(c));
    for (std::size_t a = 0; a < kCoordinates; ++a) {
      inertia.B[a] += b[i].mass_kg * s[a];
      for (std::size_t c = 0; c < kCoordinates; ++c) inertia.A[a][c] += b[i].mass_kg * s[a] * s[c];
    }
    if (b[i].rotates_with >= 0) inertia.D[static_cast<std::size_t>(b[i].rotates_with)] += b[i].inertia_kg_m2;
  }
}

std::string_view soil_body_name(SoilBody body) {
  switch (body) {
    case SoilBody::opener: return "opener";
    case SoilBody::gauge_wheels: return "gauge_wheels";
    case SoilBody::press_wheel: return "press_wheel";
  }
  return "?";
}

BodyLoads SoilEnvironment::loads_and_penetrations(double t, const BodyStates& states,
                                                  const SoilBodies& geometry,
                                                  std::array<Penetration, kSoilBodies>& penetrations) const {
  const BodyLoads l = loads(t, states);
  for (std::size_t i = 0; i < kSoilBodies; ++i) penetrations[i] = penetration(*this, states[i], geometry[i]);
  return l;
}

Penetration penetration(const Terrain& terrain, const BodyState& st, const SoilBodyGeometry& g) {
  double h = 0.0, dh = 0.0;
  terrain.surface(st.x_m, h, dh);
  return penetration(h, dh, st, g);
}

Penetration penetration(double h, double dh, const BodyState& st, const SoilBodyGeometry& g) {
  Penetration p;
  p.x_m = st.x_m;
  p.depth_m = h - (st.y_m - g.reference_above_bottom_m);
  p.depth_rate_m_per_s = dh * st.vx_m_per_s - st.vy_m_per_s;
  return p;
}

SoilBodies soil_body_geometry(const UnitParams& p) {
  SoilBodies b{};
  b[static_cast<std::size_t>(SoilBody::opener)] = {true, p.frame.opener_disc_radius_m,
                                                    p.frame.opener_bearing_width_m, 0.0, 0.0};
  b[static_cast<std::size_t>(SoilBody::gauge_wheels)] = {
      true, p.gauge_wheel.radius_m, p.gauge_wheel.width_m, p.gauge_wheel.radius_m,
      p.gauge_wheel.tyre_stiffness_N_per_m};
  b[static_cast<std::size_t>(SoilBody::press_wheel)] =
      p.press_wheel.enabled
          ? SoilBodyGeometry{true, p.press_wheel.radius_m, p.press_wheel.width_m,
                             p.press_wheel.radius_m, p.press_wheel.tyre_stiffness_N_per_m}
          : SoilBodyGeometry{false, 0.0, 0.0, 0.0, 0.0};
  return b;
}

BodyStates soil_body_states(const RowUnit& model, double t, std::span<const double> y) {
  const Kinematics k(model, t, y);
  return body_states(model, k, soil_body_points(model, k));
}

void derivatives(const RowUnit& model, const SoilEnvironment& soil, const ContactLatch& latch,
                 double t, std::span<const double> y, std::span<double> ydot) {
  const Vec3 qdd = evaluate(model, soil, latch, t, y, nullptr);
  for (std::size_t i = 0; i < kCoordinates; ++i) {
    ydot[i] = y[kCoordinates + i];
    ydot[kCoordinates + i] = qdd(static_cast<Eigen::Index>(i));
  }
}

Observation observe(const RowUnit& model, const SoilEnvironment& soil, const ContactLatch& latch,
                    double t, std::span<const double> y) {
  Observation o;
  (void)evaluate(model, soil, latch, t, y, &o);
  return o;
}

const std::array<EventSpec, kEventCount>& event_specs() {
  static const std::array<EventSpec, kEventCount> specs{{
      {EventKind::handle_stop, "arm_reaches_handle", "arm_leaves_handle", true},
      {EventKind::lower_stop, "arm_reaches_lower_stop", "arm_leaves_lower_stop", true},
      {EventKind::gauge_wheel_soil, "gauge_wheel_touches_soil", "gauge_wheel_leaves_soil", false},
      {EventKind::opener_soil, "opener_enters_soil", "opener_leaves_soil", false},
      {EventKind::press_wheel_soil, "press_wheel_touches_soil", "press_wheel_leaves_soil", false},
  }};
  return specs;
}

void event_functions(const RowUnit& model, const Terrain& soil, double t,
                     std::span<const double> y, std::span<double> g) {
  const Kinematics k(model, t, y);
  const StopState st = stops(model, k);
  g[0] = -st.handle_delta;
  g[1] = -st.lower_delta;
  const PointKin gw = gauge_wheel_bottom(model, k);
  g[2] = gw.r.y() - soil.surface_height_m(gw.r.x());
  const PointKin op = k.frame_point(model.params.frame.opener_bottom_from_link_pivot);
  g[3] = op.r.y() - soil.surface_height_m(op.r.x());
  if (model.params.press_wheel.enabled) {
    const PointKin pw = press_wheel_bottom(model, k);
    g[4] = pw.r.y() - soil.surface_height_m(pw.r.x());
  } else {
    g[4] = 1.0;
  }
}

double approach_velocity(const RowUnit& model, const Terrain& soil, EventKind kind,
                         double t, std::span<const double> y) {
  const Kinematics k(model, t, y);
  auto soil_rate = [&](const PointKin& p) {
    const Vec2 v = k.velocity(p);
    return soil.surface_slope(p.r.x()) * v.x() - v.y();
  };
  double rate = 0.0;
  switch (kind) {
    case EventKind::handle_stop: rate = stops(model, k).handle_rate; break;
    case EventKind::lower_stop: rate = stops(model, k).lower_rate; break;
    case EventKind::gauge_wheel_soil: rate = soil_rate(gauge_wheel_bottom(model, k)); break;
    case EventKind::opener_soil:
      rate = soil_rate(k.frame_point(model.params.frame.opener_bottom_from_link_pivot));
      break;
    case EventKind::press_wheel_soil:
      if (model.params.press_wheel.enabled) rate = soil_rate(press_wheel_bottom(model, k));
      break;
  }
  return std::max(0.0, rate);
}

StopForces stop_forces(const RowUnit& model, const ContactLatch& latch, std::span<const double> y) {
  StopForces f;
  if (!model.switches.contact) return f;
  const double L1 = model.params.arm.stop_lever_m;
  const double theta = y[kArm], rate = y[kCoordinates + kArm];
  const ContactParams& c = model.params.handle.contact;
  f.handle_N = contact_force(c, L1 * (model.geometry.stop_angle_rad - theta), -L1 * rate,
                             latch.handle_v0_m_per_s);
  f.lower_stop_N = contact_force(c, L1 * (theta - model.geometry.lower_stop_angle_rad), L1 * rate,
                                 latch.lower_stop_v0_m_per_s);
  return f;
}

void latch_onset(ContactLatch& latch, EventKind kind, double v0) {
  if (kind == EventKind::handle_stop) latch.handle_v0_m_per_s = v0;
  if (kind == EventKind::lower_stop) latch.lower_stop_v0_m_per_s = v0;
}

Energy energy(const RowUnit& model, double t, std::span<const double> y) {
  const UnitParams& p = model.params;
  const Kinematics k(model, t, y);
  std::size_t n = 0;
  const auto b = bodies(model, k, n);
  const Mat3 M = assemble_mass(b, n, nullptr);
  const Vec3 qd = k.qdot();
  Energy e;
  e.kinetic_J = 0.5 * qd.dot(M * qd);  // in the toolbar's (inertial) frame
  for (std::size_t i = 0; i < n; ++i) {
    e.potential_J += b[i].mass_kg * p.gravity_m_per_s2 * b[i].centroid.r.y();
  }
  const SpringState s = downforce_spring(model, k);
  const double compression = std::max(0.0, p.spring.free_length_m - s.length_m);
  e.potential_J += 0.5 * p.spring.stiffness_N_per_m * compression * compression;
  if (p.press_wheel.enabled) {
    const auto& pw = p.press_wheel;
    const double d = k.q(kPressArm) - model.geometry.press_free_angle_rad;
    e.potential_J += 0.5 * pw.spring_stiffness_N_per_m * pw.arm_length_m * pw.arm_length_m * d * d;
  }
  if (model.switches.contact) {
    const StopState st = stops(model, k);
    e.potential_J += contact_elastic_energy(p.handle.contact, st.handle_delta) +
                     contact_elastic_energy(p.handle.contact, st.lower_delta);
  }
  return e;
}

std::array<double, kCoordinates * kCoordinates> mass_matrix(const RowUnit& model,
                                                            std::span<const double> q) {
  std::array<double, kStateSize> y{};
  std::copy(q.begin(), q.begin() + kCoordinates, y.begin());
  const Kinematics k(model, 0.0, y);
  std::size_t n = 0;
  const auto b = bodies(model, k, n);
  const Mat3 M = assemble_mass(b, n, nullptr);
  std::array<double, kCoordinates * kCoordinates> out{};
  for (std::size_t i = 0; i < kCoordinates; ++i)
    for (std::size_t j = 0; j < kCoordinates; ++j) out[i * kCoordinates + j] = M(i, j);
  return out;
}

std::array<double, kStateSize> hanging_initial_state(const RowUnit& model,
                                                     double clearance_m) {
  const UnitParams& p = model.params;
  std::array<double, kStateSize> y{};
  y[kArm] = model.geometry.lower_stop_angle_rad - 0.01;
  y[kPressArm] = model.geometry.press_free_angle_rad;
  // Lowest soil-engaging point relative to the link pivot P (the same for every phi).
  const auto& f = p.frame;
  double lowest = f.opener_bottom_from_link_pivot.y_m;
  lowest = std::min(lowest, f.arm_pivot_from_link_pivot.y_m - p.arm.length_m * std::sin(y[kArm]) -
                                p.gauge_wheel.radius_m);
  if (p.press_wheel.enabled) {
    lowest = std::min(lowest, f.press_pivot_from_link_pivot.y_m -
                                  p.press_wheel.arm_length_m * std::sin(y[kPressArm]) -
                                  p.press_wheel.radius_m);
  }
  const double L = p.linkage.link_length_m;
  const double s = (p.linkage.toolbar_pivot_height_m + lowest - clearance_m) / L;
  y[kLink] = std::asin(std::clamp(s, -1.0, 1.0));
  return y;
}

double carried_weight_N(const UnitParams& unit) {
  double mass = unit.frame.mass_kg + unit.arm.mass_kg + unit.gauge_wheel.mass_kg +
                0.5 * unit.linkage.links_mass_kg;
  if (unit.press_wheel.enabled) mass += unit.press_wheel.mass_kg;
  return mass * unit.gravity_m_per_s2;
}

}  // namespace ntsu::model
