#pragma once
/// The mini-DEM's 3-vector (engine axes: x forward, y lateral, z up; SI units). Its algebra lives in
/// shapes.hpp (namespace dem::shapes), shared by the engine and the analytic shapes.

namespace ntsu::soil_surrogate::dem {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

}  // namespace ntsu::soil_surrogate::dem
