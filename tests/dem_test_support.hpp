#pragma once
// Helpers shared by the mini-DEM tests (test_dem.cpp, test_dem_bodies.cpp).

#include "ntsu/soil_surrogate/dem/engine.hpp"

namespace ntsu::test {

/// Free space, no gravity, no bonds: the study's soil otherwise.
inline soil_surrogate::dem::DemParams free_dem_params() {
  soil_surrogate::dem::DemParams p;
  p.gravity_m_per_s2 = 0.0;
  p.bond.normal_stiffness_per_area_N_per_m3 = p.bond.shear_stiffness_per_area_N_per_m3 = 0.0;
  return p;
}

/// A wall-less cube of half-side `half_m` about the origin (it only sizes the cell grid).
inline soil_surrogate::dem::Box free_dem_box(double half_m) {
  soil_surrogate::dem::Box b;
  b.walls = false;
  b.x_min_m = b.y_min_m = b.z_min_m = -half_m;
  b.x_max_m = b.y_max_m = b.z_max_m = half_m;
  return b;
}

}  // namespace ntsu::test
