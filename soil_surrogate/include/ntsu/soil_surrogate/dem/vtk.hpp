#pragma once
/// ParaView-readable snapshots (legacy VTK polydata, ASCII): the particles as vertices with their
/// radius, velocity and bond count, and the penetrometer as a triangulated surface of revolution.

#include <string>

#include "ntsu/soil_surrogate/dem/engine.hpp"

namespace ntsu::soil_surrogate::dem {

[[nodiscard]] std::string particles_vtk(const Engine& engine, const std::string& title);
/// Empty when the engine has no penetrometer.
[[nodiscard]] std::string penetrometer_vtk(const Engine& engine, const std::string& title);

}  // namespace ntsu::soil_surrogate::dem
