#include "ntsu/soil_surrogate/dem/vtk.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace ntsu::soil_surrogate::dem {

std::string particles_vtk(const Engine& e, const std::string& title) {
  std::ostringstream o;
  o.precision(9);
  const std::size_t n = e.particle_count();
  o << "# vtk DataFile Version 3.0\n" << title << "\nASCII\nDATASET POLYDATA\nPOINTS " << n << " double\n";
  for (const auto& p : e.positions()) o << p.x << ' ' << p.y << ' ' << p.z << '\n';
  o << "VERTICES " << n << ' ' << 2 * n << '\n';
  for (std::size_t i = 0; i < n; ++i) o << "1 " << i << '\n';
  std::vector<int> bonds(n, 0);
  for (const auto& b : e.bonds())
    if (!b.broken) {
      ++bonds[b.i];
      ++bonds[b.j];
    }
  o << "POINT_DATA " << n << "\nSCALARS radius double 1\nLOOKUP_TABLE default\n";
  for (double r : e.radii()) o << r << '\n';
  o << "SCALARS bonds int 1\nLOOKUP_TABLE default\n";
  for (int b : bonds) o << b << '\n';
  o << "VECTORS velocity double\n";
  for (const auto& v : e.velocities()) o << v.x << ' ' << v.y << ' ' << v.z << '\n';
  return o.str();
}

std::string penetrometer_vtk(const Engine& e, const std::string& title) {
  if (!e.penetrometer()) return {};
  const Penetrometer& c = *e.penetrometer();
  constexpr int kSides = 32;
  const double h = c.cone_height_m();
  // rings: apex (a point), base, shaft top
  std::ostringstream o;
  o.precision(9);
  o << "# vtk DataFile Version 3.0\n" << title << "\nASCII\nDATASET POLYDATA\nPOINTS " << 1 + 2 * kSides << " double\n";
  o << c.axis_x_m << ' ' << c.axis_y_m << ' ' << c.apex_z_m << '\n';
  for (double z : {c.apex_z_m + h, c.apex_z_m + h + c.shaft_length_m})
    for (int k = 0; k < kSides; ++k) {
      const double a = 2.0 * std::numbers::pi * k / kSides;
      o << c.axis_x_m + c.base_radius_m * std::cos(a) << ' ' << c.axis_y_m + c.base_radius_m * std::sin(a) << ' ' << z << '\n';
    }
  o << "POLYGONS " << 3 * kSides << ' ' << 3 * kSides * 4 << '\n';
  for (int k = 0; k < kSides; ++k) o << "3 0 " << 1 + k << ' ' << 1 + (k + 1) % kSides << '\n';  // cone
  for (int k = 0; k < kSides; ++k) {  // shaft, two triangles per side
    const int a = 1 + k, b = 1 + (k + 1) % kSides;
    o << "3 " << a << ' ' << b << ' ' << b + kSides << '\n' << "3 " << a << ' ' << b + kSides << ' ' << a + kSides << '\n';
  }
  return o.str();
}

}  // namespace ntsu::soil_surrogate::dem
