#pragma once
/// The runtime reduced soil law (no particles): a soil card, a surface roughness profile and a
/// heterogeneity field, behind model::SoilEnvironment. Read-only once built; one per run.

#include <cstdint>
#include <optional>

#include "ntsu/model/soil_interface.hpp"
#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/soil_surrogate/soil_card.hpp"

namespace ntsu::soil_surrogate {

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
  SurrogateSoil(const SoilCard& card, const TerrainSettings& fields);

  [[nodiscard]] double surface_height_m(double x_m) const override;
  [[nodiscard]] double surface_slope(double x_m) const override;
  void surface(double x_m, double& height_m, double& slope) const override;
  [[nodiscard]] model::SoilReaction reaction(const model::SoilContactQuery& q) const override;

  /// Lognormal multiplier H(x) of the cone index (1 without heterogeneity).
  [[nodiscard]] double heterogeneity(double x_m) const;
  [[nodiscard]] const SoilCard& card() const { return card_; }
  [[nodiscard]] const PeriodicProfile& roughness_profile() const { return roughness_; }

  /// Soil part of a wheel's series spring: F(z_s) without heterogeneity and tyre (for tests).
  [[nodiscard]] double wheel_bearing_force(double sinkage_m, double radius_m, double width_m,
                                           double multiplier) const;

 private:
  SoilCard card_;
  PeriodicProfile roughness_;
  PeriodicProfile log_field_;  ///< the Gaussian g(x)
  double sigma_ = 0.0;
};

}  // namespace ntsu::soil_surrogate
