#include "ntsu/run/channels.hpp"

#include <array>
#include <numbers>

#include "ntsu/errors.hpp"
#include "ntsu/run/run.hpp"

namespace ntsu::studies {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr auto kOpener = static_cast<std::size_t>(model::SoilBody::opener);
constexpr auto kGauge = static_cast<std::size_t>(model::SoilBody::gauge_wheels);
constexpr auto kPress = static_cast<std::size_t>(model::SoilBody::press_wheel);

using O = model::Observation;
using T = TimeSeries;

const std::array<Channel, 17> kChannels{{
    {"frame_y_mm", "mm", "frame vertical position y", 1e3, &T::frame_y_m, [](const O& o) { return o.frame_com_y_m; }},
    {"frame_vertical_acceleration_m_per_s2", "m/s^2", "frame vertical acceleration", 1.0,
     &T::frame_acceleration_m_per_s2, [](const O& o) { return o.frame_vertical_acceleration_m_per_s2; }},
    {"link_angle_deg", "deg", "link angle", kRadToDeg, &T::link_angle_rad, [](const O& o) { return o.link_angle_rad; }},
    {"arm_angle_deg", "deg", "support arm angle", kRadToDeg, &T::arm_angle_rad,
     [](const O& o) { return o.arm_angle_rad; }},
    {"press_arm_angle_deg", "deg", "press-wheel arm angle", kRadToDeg, &T::press_arm_angle_rad,
     [](const O& o) { return o.press_arm_angle_rad; }},
    {"gauge_wheel_bottom_y_mm", "mm", "gauge-wheel bottom", 1e3, &T::gauge_wheel_bottom_y_m,
     [](const O& o) { return o.gauge_wheel_bottom_y_m; }},
    {"opener_bottom_y_mm", "mm", "opener bottom", 1e3, &T::opener_bottom_y_m,
     [](const O& o) { return o.opener_bottom_y_m; }},
    {"furrow_depth_mm", "mm", "furrow depth", 1e3, &T::furrow_depth_m, [](const O& o) { return o.furrow_depth_m; }},
    {"seeding_intensity_mm", "mm", "seeding intensity", 1e3, &T::seeding_intensity_m,
     [](const O& o) { return o.seeding_intensity_m; }},
    {"handle_contact_force_N", "N", "handle contact force", 1.0, &T::handle_force_N,
     [](const O& o) { return o.handle_force_N; }},
    {"opener_vertical_force_N", "N", "opener vertical force", 1.0, &T::opener_vertical_N,
     [](const O& o) { return o.soil_loads[kOpener].vertical_N(); }},
    {"opener_draft_force_N", "N", "opener draft", 1.0, &T::opener_draft_N,
     [](const O& o) { return o.soil_loads[kOpener].draft_N(); }},
    {"gauge_wheel_vertical_force_N", "N", "gauge-wheel vertical force", 1.0, &T::gauge_wheel_vertical_N,
     [](const O& o) { return o.soil_loads[kGauge].vertical_N(); }},
    {"press_wheel_vertical_force_N", "N", "press-wheel vertical force", 1.0, &T::press_wheel_vertical_N,
     [](const O& o) { return o.soil_loads[kPress].vertical_N(); }},
    {"total_vertical_soil_force_N", "N", "total vertical soil force", 1.0, &T::total_vertical_N,
     [](const O& o) { return o.total_vertical_soil_force_N; }},
    {"total_horizontal_soil_force_N", "N", "total horizontal soil force", 1.0, &T::total_horizontal_N,
     [](const O& o) { return o.total_horizontal_soil_force_N; }},
    {"downforce_spring_force_N", "N", "downforce spring force", 1.0, &T::spring_force_N,
     [](const O& o) { return o.spring_force_N; }},
}};

}  // namespace

std::span<const Channel> channels() { return kChannels; }

const Channel* find_channel(std::string_view column) {
  for (const Channel& c : kChannels)
    if (c.column == column) return &c;
  return nullptr;
}

const Channel& channel_of(std::vector<double> TimeSeries::*series) {
  for (const Channel& c : kChannels)
    if (c.series == series) return c;
  throw InputError("channel_of: a TimeSeries member without a channel");
}

std::string axis_label(const Channel& c) { return std::string(c.description) + " [" + std::string(c.unit) + "]"; }

}  // namespace ntsu::studies
