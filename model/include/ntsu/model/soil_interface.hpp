#pragma once
/// The seam between the row unit and the soil, in the style of Chrono's vehicle co-simulation
/// (WheelState out, TerrainForce back). Each soil-engaging body (opener, gauge wheels, press wheel)
/// sends a plain BodyState and gets a plain BodyLoad back; the equations of motion see only
/// SoilEnvironment and never know which soil model answered.
///
/// Two kinds of soil stand behind the seam:
///   - an instantaneous soil (the surrogate, NoSoil) is a SoilEnvironment: it answers loads()
///     from the state at once, at any time and state the integrator asks about (trial states,
///     finite-difference Jacobian columns, root finding);
///   - a stateful soil (a particle bed) is a StatefulSoil: it has state of its own and can only
///     step forward. The run pipeline advances it once per coupling interval along the trajectory
///     the model has just integrated, and holds the loads it returns over the next interval
///     (serial staggered coupling, MODEL.md section 8). It is never queried at trial states.
///
/// Planar, in the model's frame: x forward, y up; moments are about the lateral axis z = x cross y
/// (positive counter-clockwise seen from the left of the unit, i.e. with x to the right and y up).

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

namespace ntsu::model {

enum class SoilBody : std::size_t { opener = 0, gauge_wheels = 1, press_wheel = 2 };
inline constexpr std::size_t kSoilBodies = 3;
[[nodiscard]] std::string_view soil_body_name(SoilBody body);

/// Kinematic state of one soil-engaging body at its reference point: the opener's lowest point
/// (rigid with the frame), the axle centre of the gauge wheels and of the press wheel.
struct BodyState {
  double x_m = 0.0;
  double y_m = 0.0;
  double angle_rad = 0.0;  ///< orientation of the body's mounting about z (0: the frame translates)
  double vx_m_per_s = 0.0;
  double vy_m_per_s = 0.0;
  double angular_velocity_rad_per_s = 0.0;  ///< spin about z (wheels and discs rolling: -vx / r)
};

/// Soil load on one body: force, and moment about the body's reference point.
struct BodyLoad {
  double fx_N = 0.0;  ///< forward; the draft is -fx_N
  double fy_N = 0.0;  ///< upward; the vertical soil reaction
  double moment_N_m = 0.0;
  [[nodiscard]] double vertical_N() const { return fy_N; }
  [[nodiscard]] double draft_N() const { return -fx_N; }
};

using BodyStates = std::array<BodyState, kSoilBodies>;
using BodyLoads = std::array<BodyLoad, kSoilBodies>;

/// What the soil knows of each body's shape (from the unit card), given when the soil is built.
struct SoilBodyGeometry {
  bool present = false;                    ///< false: the body is not fitted (no press wheel)
  double radius_m = 0.0;                   ///< disc or wheel radius
  double width_m = 0.0;                    ///< bearing width (opener) or wheel width (both wheels)
  double reference_above_bottom_m = 0.0;   ///< reference point above the lowest point (wheels: r)
  double tyre_stiffness_N_per_m = 0.0;     ///< wheel tyre in series with the soil; 0 = rigid
};
using SoilBodies = std::array<SoilBodyGeometry, kSoilBodies>;

/// Surface geometry: height h(x) above the nominal surface y = 0 and its slope, for events, the
/// drop height at t = 0 and the depth outputs.
class Terrain {
 public:
  virtual ~Terrain() = default;
  [[nodiscard]] virtual double surface_height_m(double x_m) const = 0;
  [[nodiscard]] virtual double surface_slope(double x_m) const = 0;
  /// Both at once (one lookup where the implementation can share it).
  virtual void surface(double x_m, double& height_m, double& slope) const {
    height_m = surface_height_m(x_m);
    slope = surface_slope(x_m);
  }
  /// Highest surface point over the run (m above y = 0): where the unit is dropped from.
  [[nodiscard]] virtual double highest_surface_m() const = 0;
};

/// Penetration of a body's lowest point below the local surface (> 0 in soil) and its rate.
struct Penetration {
  double x_m = 0.0;
  double depth_m = 0.0;
  double depth_rate_m_per_s = 0.0;
};
[[nodiscard]] Penetration penetration(const Terrain& terrain, const BodyState& state,
                                      const SoilBodyGeometry& geometry);
/// The same from the surface's height and slope at the body's x, where the caller has them.
[[nodiscard]] Penetration penetration(double surface_height_m, double surface_slope, const BodyState& state,
                                      const SoilBodyGeometry& geometry);

/// What the equations of motion see: the terrain, and a load on every body at (t, states).
class SoilEnvironment : public Terrain {
 public:
  /// Must be a pure function of its arguments (the integrator calls it at trial states).
  [[nodiscard]] virtual BodyLoads loads(double t, const BodyStates& states) const = 0;
  /// loads(), and every body's penetration(*this, states[i], geometry[i]) into `penetrations`: an
  /// observation needs both, and a soil that finds the surface under each body for its loads
  /// anyway returns them from the same pass (the same values). By default, the two apart.
  [[nodiscard]] virtual BodyLoads loads_and_penetrations(
      double t, const BodyStates& states, const SoilBodies& geometry,
      std::array<Penetration, kSoilBodies>& penetrations) const;
};

/// A soil with state of its own, advanced only forward by the run pipeline.
class StatefulSoil : public Terrain {
 public:
  [[nodiscard]] virtual double coupling_interval_s() const = 0;
  /// How many states per interval advance() wants: path[i] is at t0 + (i + 1) (t1 - t0) / n.
  [[nodiscard]] virtual std::size_t path_points() const = 0;
  /// Steps the soil from t0 to t1 with the bodies moving along `path`; returns the loads averaged
  /// over the interval, which the model holds over the next one. Called once per interval, with
  /// t0 equal to the previous call's t1.
  virtual BodyLoads advance(double t0, double t1, std::span<const BodyStates> path) = 0;
};

/// No soil at all (the unit in air): for tests of the unit's mechanics.
class NoSoil final : public SoilEnvironment {
 public:
  [[nodiscard]] double surface_height_m(double) const override { return -1.0e3; }
  [[nodiscard]] double surface_slope(double) const override { return 0.0; }
  [[nodiscard]] double highest_surface_m() const override { return 0.0; }
  [[nodiscard]] BodyLoads loads(double, const BodyStates&) const override { return {}; }
};

}  // namespace ntsu::model
