#pragma once
/// Equations of motion of the planar row unit in minimal coordinates (MODEL.md sections 2-4).
///
///   q = (phi, theta, psi): link angle, gauge-wheel arm angle, press-wheel arm angle (rad),
///   state y = (q, q'), dimension 6.
///   M(q) q'' + c(q, q') = Q(q, q', t)
/// M = sum_i m_i J_i^T J_i + I_i Jw_i^T Jw_i over the bodies (links, frame, arm, gauge wheels,
/// press wheel), c = sum_i m_i J_i^T (dJ_i/dt q'), both evaluated in closed form from coefficients
/// summed over the bodies once per model (InertiaCoefficients), and Q collects gravity,
/// the downforce and press-arm springs, pivot damping, the handle and lower-stop contacts and the
/// soil reactions, each mapped through the Jacobian of its point of application.
///
/// The physics is a plain function of (time, state, parameters): no solver types here.

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

#include "ntsu/model/soil_interface.hpp"
#include "ntsu/model/unit_params.hpp"

namespace ntsu::model {

inline constexpr std::size_t kCoordinates = 3;
inline constexpr std::size_t kStateSize = 2 * kCoordinates;
enum Coordinate : std::size_t { kLink = 0, kArm = 1, kPressArm = 2 };

/// Switches for verification runs; the defaults are the full model.
struct ModelSwitches {
  bool soil = true;      ///< soil reactions
  bool contact = true;   ///< handle and lower-stop contacts
  bool damping = true;   ///< pivot damping
  std::array<bool, kCoordinates> locked{false, false, false};  ///< hold a coordinate fixed
};

/// Discrete state of a run, changed only at events: the latched approach velocities (m/s).
struct ContactLatch {
  double handle_v0_m_per_s = 0.0;
  double lower_stop_v0_m_per_s = 0.0;
};

/// The unit's inertia in closed form. Every body point is the toolbar pivot plus sum_c s_c e(q_c)
/// plus a constant, e(q) = (-cos q, -sin q), so with A_ab = sum_i m_i s_ia s_ib, D_a the centroidal
/// inertias of the bodies that rotate with coordinate a, and B_a = sum_i m_i s_ia:
///   M_ab = A_ab cos(q_a - q_b) + D_a [a = b],
///   c_a  = sum_b A_ab q_b'^2 sin(q_a - q_b),
///   Q_a  = g B_a cos q_a (gravity).
/// The right-hand side uses this form; mass_matrix() and energy() assemble the bodies one by one,
/// which the tests hold it to.
struct InertiaCoefficients {
  std::array<std::array<double, kCoordinates>, kCoordinates> A{};  ///< kg m^2
  std::array<double, kCoordinates> D{};                            ///< kg m^2
  std::array<double, kCoordinates> B{};                            ///< kg m
};

/// Read-only model of one run: parameters, derived geometry, switches and the working velocity.
/// Each run builds its own (a sweep builds one per run, from that run's cards and settings).
struct RowUnit {
  UnitParams params;
  UnitGeometry geometry;
  SoilBodies soil_bodies;  ///< the soil-engaging bodies as the soil sees them
  ModelSwitches switches;
  double forward_speed_m_per_s = 1.94;
  double toolbar_x0_m = 0.0;
  InertiaCoefficients inertia;  ///< from params at construction

  RowUnit(const UnitParams& unit, const ModelSwitches& sw, double forward_speed);
};

/// Everything about one state that outputs and metrics need.
struct Observation {
  double toolbar_x_m = 0.0;
  double frame_com_y_m = 0.0;
  double frame_vertical_acceleration_m_per_s2 = 0.0;
  double link_angle_rad = 0.0;
  double arm_angle_rad = 0.0;
  double press_arm_angle_rad = 0.0;
  double opener_bottom_x_m = 0.0;
  double opener_bottom_y_m = 0.0;
  double gauge_wheel_bottom_y_m = 0.0;
  double press_wheel_bottom_y_m = 0.0;
  double furrow_depth_m = 0.0;        ///< opener bottom below the local surface (may be < 0)
  double gauge_wheel_sinkage_m = 0.0;
  double seeding_intensity_m = 0.0;   ///< gauge-wheel bottom minus opener bottom
  double handle_penetration_m = 0.0;
  double handle_force_N = 0.0;
  double lower_stop_force_N = 0.0;
  BodyLoads soil_loads{};             ///< per SoilBody, as the soil answered
  BodyStates soil_bodies{};           ///< the states the soil was given
  double total_vertical_soil_force_N = 0.0;
  double total_horizontal_soil_force_N = 0.0;
  double spring_force_N = 0.0;  ///< downforce spring, positive in compression
  std::array<double, kCoordinates> acceleration{};  ///< q''
};

/// ydot = f(t, y).
void derivatives(const RowUnit& model, const SoilEnvironment& soil, const ContactLatch& latch,
                 double t, std::span<const double> y, std::span<double> ydot);

/// All derived quantities at (t, y), including q''.
[[nodiscard]] Observation observe(const RowUnit& model, const SoilEnvironment& soil,
                                  const ContactLatch& latch, double t, std::span<const double> y);

// ---- events (MODEL.md section 4) -------------------------------------------------------------

enum class EventKind : std::size_t {
  handle_stop = 0,   ///< arm reaches / leaves the depth-limiting handle
  lower_stop,        ///< arm reaches / leaves the lower (hanging) stop
  gauge_wheel_soil,  ///< gauge wheels touch / leave the soil
  opener_soil,       ///< opener enters / leaves the soil
  press_wheel_soil,  ///< press wheel touches / leaves the soil
};
inline constexpr std::size_t kEventCount = 5;

/// An event as data: its root function is positive when apart and crosses zero downward at onset.
struct EventSpec {
  EventKind kind;
  std::string_view onset_name;
  std::string_view end_name;
  bool latches_approach_velocity;  ///< a contact law needs v0 for this episode
};
[[nodiscard]] const std::array<EventSpec, kEventCount>& event_specs();

/// Root functions g_i(t, y), one per EventSpec, negative while in contact.
void event_functions(const RowUnit& model, const Terrain& soil, double t,
                     std::span<const double> y, std::span<double> g);

/// Approach speed (m/s, >= 0) of an event's contact at (t, y): penetration rate at onset.
[[nodiscard]] double approach_velocity(const RowUnit& model, const Terrain& soil,
                                       EventKind kind, double t, std::span<const double> y);

/// Handle and lower-stop contact forces (N) at state y: cheap, for per-step peak tracking.
struct StopForces {
  double handle_N = 0.0;
  double lower_stop_N = 0.0;
};
[[nodiscard]] StopForces stop_forces(const RowUnit& model, const ContactLatch& latch,
                                     std::span<const double> y);

/// Record what a new contact episode needs (v0) at its onset.
void latch_onset(ContactLatch& latch, EventKind kind, double approach_velocity_m_per_s);

// ---- energy and statics (verification) ------------------------------------------------------

struct Energy {
  double kinetic_J = 0.0;
  double potential_J = 0.0;  ///< gravity + springs + elastic contact energy
  [[nodiscard]] double total_J() const { return kinetic_J + potential_J; }
};
[[nodiscard]] Energy energy(const RowUnit& model, double t, std::span<const double> y);

/// Generalized mass matrix M(q), row-major 3x3.
[[nodiscard]] std::array<double, kCoordinates * kCoordinates> mass_matrix(
    const RowUnit& model, std::span<const double> q);

/// Initial state: the unit hanging above the bed, its lowest soil-engaging point (opener, gauge or
/// press wheel) `clearance_m` above the nominal surface,
/// the gauge-wheel arm just above its lower stop, the press arm at its spring's rest angle.
[[nodiscard]] std::array<double, kStateSize> hanging_initial_state(const RowUnit& model,
                                                                   double clearance_m);

/// Geometry of the soil-engaging bodies as the soil sees them (from the unit card).
[[nodiscard]] SoilBodies soil_body_geometry(const UnitParams& unit);

/// States of the soil-engaging bodies at (t, y), as the seam sends them to the soil.
[[nodiscard]] BodyStates soil_body_states(const RowUnit& model, double t, std::span<const double> y);

/// Weight carried by the soil when the unit is at rest (N): frame, arm, gauge wheels, press
/// wheel and half the links, i.e. what a zero-spring, level linkage transmits.
[[nodiscard]] double carried_weight_N(const UnitParams& unit);

}  // namespace ntsu::model
