#pragma once
/// The runtime reduced soil law (no particles): a soil card, a surface roughness profile and a
/// heterogeneity field, behind the seam as an instantaneous model::SoilEnvironment. Read-only once
/// built; one per run.

#include <cstdint>
#include <optional>

#include "ntsu/model/soil_interface.hpp"
#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"

namespace ntsu::soil_surrogate {

/// The law's view of one contact (MODEL.md section 5): what reaction() needs.
enum class SoilPart { opener, gauge_wheel, press_wheel };

struct SoilContactQuery {
  SoilPart part = SoilPart::opener;
  double x_m = 0.0;                    ///< absolute position along the bed
  double depth_m = 0.0;                ///< penetration below the local surface (> 0 in soil)
  double depth_rate_m_per_s = 0.0;     ///< d(depth)/dt
  double forward_speed_m_per_s = 0.0;  ///< working velocity v
  double radius_m = 0.0;               ///< disc or wheel radius
  double width_m = 0.0;                ///< bearing width (opener) or wheel width
  double tyre_stiffness_N_per_m = 0.0; ///< wheel tyre in series with the soil; 0 = rigid
};

struct SoilReaction {
  double vertical_N = 0.0;    ///< upward force on the part, >= 0
  double horizontal_N = 0.0;  ///< resistance against the travel direction, >= 0
};

struct TerrainSettings {
  std::optional<RoughnessSpec> roughness;  ///< none: flat surface
  bool heterogeneity = true;               ///< false: H(x) = 1
  double max_wavenumber_cycles_per_m = 5.0;  ///< band limit of both fields (waves >= 0.2 m)
  double grid_spacing_m = 0.02;
  std::uint64_t seed = 1;
  double x_start_m = -2.0;                 ///< grid start (behind the rearmost contact)
  double length_m = 20.0;                  ///< distance the contacts travel, plus margin
};

class SurrogateSoil final : public model::SoilEnvironment {
 public:
  /// `bodies`: the unit's soil-engaging bodies (model::soil_body_geometry); `working_velocity`:
  /// the v of the law's speed terms (the toolbar's speed).
  SurrogateSoil(const SoilCard& card, const TerrainSettings& fields, const model::SoilBodies& bodies,
                double working_velocity_m_per_s);

  [[nodiscard]] double surface_height_m(double x_m) const override;
  [[nodiscard]] double surface_slope(double x_m) const override;
  void surface(double x_m, double& height_m, double& slope) const override;
  [[nodiscard]] double highest_surface_m() const override;
  /// The seam: each present body's penetration into reaction(), the force at its lowest point
  /// (the moment about a wheel's axle is -r times the draft).
  [[nodiscard]] model::BodyLoads loads(double t, const model::BodyStates& states) const override;
  /// loads(), and the penetrations from the surface it finds for them (bodies not in contact, or
  /// not present, too).
  [[nodiscard]] model::BodyLoads loads_and_penetrations(
      double t, const model::BodyStates& states, const model::SoilBodies& geometry,
      std::array<model::Penetration, model::kSoilBodies>& penetrations) const override;

  /// The law for one contact.
  [[nodiscard]] SoilReaction reaction(const SoilContactQuery& q) const;

  /// Lognormal multiplier H(x) of the cone index (1 without heterogeneity).
  [[nodiscard]] double heterogeneity(double x_m) const;
  [[nodiscard]] const SoilCard& card() const { return card_; }
  [[nodiscard]] const PeriodicProfile& roughness_profile() const { return roughness_; }

  /// Soil part of a wheel's series spring: F(z_s) without heterogeneity and tyre (for tests).
  [[nodiscard]] double wheel_bearing_force(double sinkage_m, double radius_m, double width_m,
                                           double multiplier) const;

 private:
  /// reaction() with the heterogeneity at q.x_m given.
  [[nodiscard]] SoilReaction reaction(const SoilContactQuery& q, double heterogeneity) const;
  /// loads() and, when given, the penetrations of `geometry`.
  [[nodiscard]] model::BodyLoads loads(const model::BodyStates& states, const model::SoilBodies* geometry,
                                       model::Penetration* penetrations) const;
  /// A wheel in contact whose sinkage takes the Newton solve (a tyre, a profile not uniform or a
  /// sinkage beyond the radius).
  [[nodiscard]] bool solved_by_newton(const SoilContactQuery& q) const;
  /// H(x) from the Gaussian's value there.
  [[nodiscard]] double multiplier(double g) const;

  SoilCard card_;
  model::SoilBodies bodies_;
  double working_velocity_m_per_s_ = 0.0;
  double highest_surface_m_ = 0.0;
  PeriodicProfile roughness_;
  PeriodicProfile log_field_;  ///< the Gaussian g(x)
  double sigma_ = 0.0;
  bool one_grid_ = false;  ///< roughness and Gaussian sampled alike: one lookup serves both
};

}  // namespace ntsu::soil_surrogate
