#pragma once
/// Parameters of the planar no-till row unit (MODEL.md section 2 and 9).
///
/// Plain structs with SI units in the names. Geometry is given in the unit's own frame:
/// x forward, y up; frame offsets are measured from the rear pivot P of the parallel links on the
/// frame, toolbar offsets from the toolbar pivot T. Read-only during a run: a sweep shares one
/// UnitParams across threads; every run owns its own state.

#include <string>
#include <vector>

#include "ntsu/model/contact_law.hpp"

namespace ntsu::model {

struct Point2 {
  double x_m = 0.0;
  double y_m = 0.0;
};

/// Parallel four-bar linkage: two equal links of length L_p, trailing from the toolbar pivot T.
/// Link angle phi is measured below the horizontal; phi = 0 is "level", the working height.
struct LinkageParams {
  double link_length_m = 0.40;           ///< L_p
  double links_mass_kg = 6.0;            ///< both links together (uniform rods)
  double toolbar_pivot_height_m = 0.55;  ///< y_T above the nominal soil surface
  double pivot_damping_N_m_s_per_rad = 5.0;
};

/// Downforce (profiling) spring between a toolbar bracket point and a point on the upper link: a
/// compression spring, F = SSC x max(0, free length - length). It pushes the unit down, never pulls
/// it up; a free length above the length at working height is its preload there.
struct SpringParams {
  double stiffness_N_per_m = 6000.0;  ///< SSC; set per run from --ssc (N/mm in the CLI)
  Point2 bracket_from_toolbar_pivot{-0.30, 0.25};
  double link_attachment_from_pivot_m = 0.30;  ///< distance along the link from T
  double free_length_m = 0.25;                 ///< unloaded length (the working length 0.25 m: no preload)
};

/// Frame with opener, hoppers and devices; translates with the link tip P without rotating.
struct FrameParams {
  double mass_kg = 84.0;  ///< m_f
  Point2 com_from_link_pivot{-0.15, -0.20};
  Point2 opener_bottom_from_link_pivot{-0.10, -0.59};
  Point2 arm_pivot_from_link_pivot{-0.05, -0.20};    ///< O
  Point2 press_pivot_from_link_pivot{-0.35, -0.25};  ///< press-wheel arm pivot
  double opener_disc_radius_m = 0.1905;              ///< R_o (15 in discs)
  double opener_bearing_width_m = 0.02;             ///< w_o, effective bearing width of both discs
};

/// Gauge-wheel support arm (GWSA), pivoted on the frame at O, gauge-wheel axle at L0.
/// Arm angle theta is measured below the horizontal, the arm trailing backwards.
struct ArmParams {
  double mass_kg = 4.0;               ///< m1 (both arms), centroid at L0/2
  double length_m = 0.25;             ///< L0
  double stop_lever_m = 0.10;         ///< L1: distance from O to the handle stop
  double centroidal_inertia_kg_m2 = 4.0 * 0.25 * 0.25 / 12.0;  ///< J1 about its centroid
  double lower_stop_travel_deg = 20.0;  ///< hanging limit, measured from the handle stop
  double pivot_damping_N_m_s_per_rad = 1.0;
};

struct GaugeWheelParams {
  double mass_kg = 10.0;                            ///< m2 (the pair)
  double radius_m = 0.203;                          ///< r_gw (16 in wheels)
  double width_m = 0.228;                           ///< b_gw, both wheels (2 x 4.5 in)
  double spin_inertia_kg_m2 = 0.5 * 10.0 * 0.203 * 0.203;  ///< J2
  double tyre_stiffness_N_per_m = 2.0e5;            ///< in series with the soil; 0 = rigid
  /// Study convention: J = J2 + m2 L0^2 + J1 + m1 L0^2/4 about O (wheel spin lumped into the arm).
  bool lump_spin_inertia = true;
};

/// Press (closing) wheel on its own spring-loaded trailing arm behind the opener.
struct PressWheelParams {
  bool enabled = true;
  double mass_kg = 4.0;  ///< whole assembly, lumped at the axle
  double radius_m = 0.15;
  double width_m = 0.05;
  double arm_length_m = 0.30;
  double spring_reference_angle_deg = 30.0;  ///< arm angle at which the spring exerts its preload
  double spring_stiffness_N_per_m = 5000.0;  ///< felt at the wheel
  double spring_preload_N = 80.0;            ///< at spring_reference_angle_deg, felt at the wheel
  double tyre_stiffness_N_per_m = 1.0e5;
  double pivot_damping_N_m_s_per_rad = 1.0;
};

/// Depth-limiting adjusting handle (DLAH): its setting fixes the stop angle theta_s such that,
/// with the arm on the stop, the opener bottom lies set_depth below the gauge-wheel bottom.
struct HandleParams {
  double set_depth_m = 0.060;  ///< d_set
  ContactParams contact{};
};

/// The soil-engaging bodies as rigid shapes for the full DEM mode (MODEL.md section 8); their sizes
/// come from the sections above (disc and wheel radii and widths), these keys add what the planar
/// model does not need.
struct DemBodyParams {
  double opener_included_angle_deg = 11.0;   ///< between the two discs (10-12 deg typical)
  double opener_disc_thickness_m = 0.004;    ///< each disc (a rounded coin in the DEM)
  double gauge_wheel_lateral_offset_m = 0.09;  ///< each wheel's mid-plane from the opener's
  std::string wheel_material = "rubber";     ///< rubber | steel (gauge and press wheels)
  std::string rolling = "prescribed";        ///< prescribed (-v/r) | driven (by the particle torques)
  double opener_disc_spin_inertia_kg_m2 = 0.03;  ///< each disc, about its axle (driven rolling)
  double press_wheel_spin_inertia_kg_m2 = 0.045;  ///< about its axle (driven rolling)
};

struct UnitParams {
  std::string name = "reference_unit";
  double gravity_m_per_s2 = 9.81;
  LinkageParams linkage{};
  SpringParams spring{};
  FrameParams frame{};
  ArmParams arm{};
  GaugeWheelParams gauge_wheel{};
  PressWheelParams press_wheel{};
  HandleParams handle{};
  DemBodyParams dem{};

  /// Every problem found, each naming the key and the allowed range; empty when valid.
  [[nodiscard]] std::vector<std::string> validate() const;
};

/// Quantities derived once from UnitParams (stop angles, spring free length, ...).
struct UnitGeometry {
  double stop_angle_rad = 0.0;         ///< theta_s
  double lower_stop_angle_rad = 0.0;   ///< theta_low
  double spring_working_length_m = 0.0;  ///< downforce-spring length with the links level
  double press_free_angle_rad = 0.0;     ///< angle at which the press-arm spring is relaxed
};

/// Throws std::invalid_argument when the geometry admits no stop angle for the set depth.
[[nodiscard]] UnitGeometry derive_geometry(const UnitParams& unit);

}  // namespace ntsu::model
