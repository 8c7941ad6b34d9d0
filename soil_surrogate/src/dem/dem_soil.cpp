#include "ntsu/soil_surrogate/dem/dem_soil.hpp"
#include "ntsu/join.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <istream>
#include <limits>
#include <numbers>
#include <ostream>
#include <sstream>

#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/dem/shapes.hpp"

#include "binary_io.hpp"
#include "text.hpp"

namespace ntsu::soil_surrogate::dem {
namespace {

using namespace shapes;  // NOLINT: the shapes' vector algebra
using model::BodyState;
using model::SoilBody;

const auto num = detail::message_number;
using detail::read_pod;
using detail::read_vec;
using detail::write_pod;
using detail::write_vec;

constexpr std::uint64_t kSoilMagic = 0x6e7473752d736f6cULL;  // "ntsu-sol"
constexpr std::uint32_t kSoilVersion = 2;  // 2: the moving-particle counters
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::uint32_t kGone = std::numeric_limits<std::uint32_t>::max();

std::size_t index(SoilBody b) { return static_cast<std::size_t>(b); }

/// Lowest point of a rounded disc at a pose (its axis is the pose's z).
Vec3 disc_lowest_point(const Disc& d, const Pose& pose) {
  const Vec3 a = pose.rotation.ez;
  const Vec3 down{0.0, 0.0, -1.0};
  Vec3 in_plane = down - dot(down, a) * a;
  const double len = norm(in_plane);
  in_plane = len > 1e-12 ? (1.0 / len) * in_plane : Vec3{1.0, 0.0, 0.0};
  return pose.position + d.core_radius_m() * in_plane + Vec3{0.0, 0.0, -d.half_thickness_m};
}

/// The extent of the bodies along x about their reference points, from the states.
struct Extent {
  double front = -std::numeric_limits<double>::infinity();
  double rear = std::numeric_limits<double>::infinity();
};

/// How far the bodies reach across the travel from the unit's mid-plane (m): the gauge wheels'
/// outer faces, or the press wheel's or the opener's if wider.
double bodies_half_span_m(const model::UnitParams& unit) {
  const double gauge = unit.dem.gauge_wheel_lateral_offset_m + 0.25 * unit.gauge_wheel.width_m;
  const double press = unit.press_wheel.enabled ? 0.5 * unit.press_wheel.width_m : 0.0;
  const double opener = unit.frame.opener_disc_radius_m *
                        std::sin(0.5 * unit.dem.opener_included_angle_deg * std::numbers::pi / 180.0) +
                        unit.dem.opener_disc_thickness_m;
  return std::max({gauge, press, opener});
}

}  // namespace

StepLimit dem_step_limit(const DemParams& p) {
  const double rayleigh = kMaxRayleighFraction * rayleigh_time_step_s(p);
  const double bond = kMaxBondFraction * bond_time_step_s(p);
  if (bond < rayleigh) return {bond, "half the bond period limit"};
  return {rayleigh, "0.4 of the Rayleigh time step"};
}

std::vector<std::string> validate(const DemSoilSettings& s, const Bed& bed, const model::UnitParams& unit,
                                  const model::BodyStates& at_start) {
  std::vector<std::string> out;
  const StepLimit limit = dem_step_limit(bed.params);
  if (!(std::isfinite(s.dem_step_s) && s.dem_step_s > 0.0 && s.dem_step_s <= limit.step_s))
    out.push_back("--dem-step: must be in (0, " + num(limit.step_s) + "] s, the engine's stability limit for this bed (" +
                  limit.reason + ") (got " + num(s.dem_step_s) + ")");
  if (!(std::isfinite(s.coupling_interval_s) && s.coupling_interval_s > 0.0 && s.coupling_interval_s <= 0.05)) {
    out.push_back("--coupling-interval: must be in (0, 0.05] s (got " + num(s.coupling_interval_s) + ")");
  } else if (out.empty()) {
    const double n = s.coupling_interval_s / s.dem_step_s;
    if (n < 1.0 - 1e-9 || std::abs(n - std::round(n)) > 1e-6 * n)
      out.push_back("--coupling-interval: must be a whole multiple (>= 1) of the DEM step " + num(s.dem_step_s) +
                    " s (got " + num(s.coupling_interval_s) + " s, " + num(n) + " steps)");
  }
  if (s.threads < 1) out.push_back("--threads: must be >= 1 (got " + std::to_string(s.threads) + ")");
  // the bodies' extent at the start, as the soil will see it
  double front = -1e9, rear = 1e9;
  const std::array<double, model::kSoilBodies> radius{unit.frame.opener_disc_radius_m, unit.gauge_wheel.radius_m,
                                                      unit.press_wheel.radius_m};
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    if (b == index(SoilBody::press_wheel) && !unit.press_wheel.enabled) continue;
    front = std::max(front, at_start[b].x_m + radius[b]);
    rear = std::min(rear, at_start[b].x_m - radius[b]);
  }
  const double extent = front - rear;
  const double bed_length = bed.setup.length_m;
  if (s.patch_length_m) {
    const double lp = *s.patch_length_m;
    if (!std::isfinite(lp) || lp < 0.0) {
      out.push_back("--patch-length: must be 0 (the whole bed) or > 0 m (got " + num(lp) + ")");
    } else if (lp > 0.0 && lp < extent + 0.1) {
      out.push_back("--patch-length: must be at least the bodies' extent plus 0.1 m, " + num(extent + 0.1) +
                    " m, or 0 for the whole bed (got " + num(lp) + ")");
    } else if (lp > bed_length) {
      out.push_back("--patch-length: longer than the bed (" + num(bed_length) + " m) (got " + num(lp) + ")");
    } else if (lp == 0.0) {
      const double travel = s.velocity_m_per_s * s.duration_s;
      const double needed = extent + 0.1 + travel;
      if (needed > bed_length)
        out.push_back("--patch-length 0: the whole bed is " + num(bed_length) + " m long, but the run needs " +
                      num(needed) + " m (the bodies' " + num(extent) + " m, 0.1 m of margins and " + num(travel) +
                      " m of travel); shorten --duration to at most " +
                      num(std::max(0.0, (bed_length - extent - 0.1) / s.velocity_m_per_s)) +
                      " s, or use the moving patch");
    }
  } else if (extent + 0.2 > bed_length) {
    out.push_back("--bed: the bed (" + num(bed_length) + " m) is shorter than the default patch (" +
                  num(extent + 0.2) + " m)");
  }
  // the moving core: at least the bodies' band plus 0.05 m a side, and 0.05 m below the set depth
  const bool whole = s.patch_length_m && *s.patch_length_m == 0.0;
  const double span = 2.0 * bodies_half_span_m(unit);
  if (s.patch_width_m) {
    const double w = *s.patch_width_m;
    if (whole)
      out.push_back("--patch-width: not with --patch-length 0, which moves the whole bed");
    else if (!(std::isfinite(w) && w >= span + 0.1))
      out.push_back("--patch-width: must be at least the bodies' width plus 0.05 m a side, " + num(span + 0.1) +
                    " m (got " + num(w) + ")");
  }
  if (s.patch_depth_m) {
    const double d = *s.patch_depth_m;
    const double least = unit.handle.set_depth_m + 0.05;
    if (whole)
      out.push_back("--patch-depth: not with --patch-length 0, which moves the whole bed");
    else if (!(std::isfinite(d) && d >= least))
      out.push_back("--patch-depth: must be at least the set depth plus 0.05 m, " + num(least) + " m (got " + num(d) +
                    ")");
  }
  return out;
}


DemSoil::DemSoil(const Bed& bed, const model::UnitParams& unit, const DemSoilSettings& settings)
    : bed_(bed), settings_(settings), unit_(unit) {
  surface_m_ = bed.surface_m;
  make_surface_profile();
}

void DemSoil::start(const model::BodyStates& at_start) {
  const Bed& bed = bed_;
  const model::UnitParams& unit = unit_;
  const DemSoilSettings& settings = settings_;
  if (auto p = validate(settings, bed, unit, at_start); !p.empty())
    throw InputError(join_problems("invalid DEM-mode settings:", p));
  steps_per_interval_ =
      static_cast<std::size_t>(std::llround(settings.coupling_interval_s / settings.dem_step_s));
  driven_ = unit.dem.rolling == "driven";
  buffer_m_ = 2.0 * bed.params.contact_radius_m * bed.params.radius_spread_max_factor + 0.005;

  present_ = {true, true, unit.press_wheel.enabled};
  DemParams params = bed.params;
  params.time_step_s = settings.dem_step_s;

  // the bodies' extent about their reference points, and where the unit starts over the bed
  double front = -1e9, rear = 1e9;
  const std::array<double, model::kSoilBodies> radius{unit.frame.opener_disc_radius_m, unit.gauge_wheel.radius_m,
                                                      unit.press_wheel.radius_m};
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    extent_front_[b] = radius[b];
    extent_rear_[b] = -radius[b];
    if (!present_[b]) continue;
    front = std::max(front, at_start[b].x_m + radius[b]);
    rear = std::min(rear, at_start[b].x_m - radius[b]);
  }
  const double extent = front - rear;
  const double travel = settings.velocity_m_per_s * settings.duration_s;
  whole_bed_ = settings.patch_length_m && *settings.patch_length_m == 0.0;
  Box box;
  box.y_min_m = -0.5 * bed.setup.width_m;
  box.y_max_m = 0.5 * bed.setup.width_m;
  box.z_min_m = 0.0;
  box.z_max_m = std::max(bed.setup.height_m, surface_m_) + 0.45;
  box.walls = true;
  // the moving core: the bed's whole cross-section unless asked for less
  half_width_m_ = 0.5 * bed.setup.width_m;
  core_floor_m_ = -std::numeric_limits<double>::infinity();
  if (settings.patch_width_m) half_width_m_ = std::min(half_width_m_, 0.5 * *settings.patch_width_m);
  if (settings.patch_depth_m) core_floor_m_ = surface_m_ - *settings.patch_depth_m;
  if (whole_bed_) {
    patch_length_m_ = 0.0;
    x_offset_m_ = -rear + 0.05;
    box.x_min_m = 0.0;
    box.x_max_m = bed.setup.length_m;
    box.x_walls = true;
  } else {
    patch_length_m_ = settings.patch_length_m ? *settings.patch_length_m : extent + 0.2;
    ahead_m_ = behind_m_ = 0.5 * (patch_length_m_ - extent);
    x_offset_m_ = -rear + behind_m_ + buffer_m_;
    box.x_min_m = -0.05;
    box.x_max_m = x_offset_m_ + front + travel + ahead_m_ + buffer_m_ + 2.0 * slab_m_ + 0.3;
    box.x_walls = false;
  }
  engine_.emplace(params, box, settings.threads);
  build_bodies(unit);
  spin_rad_per_s_.assign(slots_.size(), 0.0);

  // the bed's bonds by their higher end, to bond soil as it is placed
  const std::size_t n = bed.positions.size();
  bonds_below_begin_.assign(n + 1, 0);
  for (const auto& b : bed.bonds) ++bonds_below_begin_[b[1] + 1];
  for (std::size_t i = 0; i < n; ++i) bonds_below_begin_[i + 1] += bonds_below_begin_[i];
  bonds_below_.resize(bed.bonds.size());
  {
    std::vector<std::uint32_t> fill(bonds_below_begin_.begin(), bonds_below_begin_.end() - 1);
    for (const auto& b : bed.bonds) bonds_below_[fill[b[1]]++] = b[0];
  }

  if (whole_bed_) {
    place_until(std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < engine_->particle_count(); ++i) {
      engine_->set_fixed(static_cast<std::uint32_t>(i), false);
      zone_[i] = 1;
    }
  } else {
    update_patch(at_start);
  }
}

// ---- bodies ------------------------------------------------------------------------------------

void DemSoil::build_bodies(const model::UnitParams& unit) {
  const DemParams& p = engine_->params();
  RigidBody steel;
  steel.material = p.steel;
  steel.interaction = p.soil_steel;
  RigidBody tyre = steel;
  if (unit.dem.wheel_material == "rubber") {
    tyre.material = settings_.rubber;
    tyre.interaction = settings_.soil_rubber;
  }

  // the opener: two discs meeting at the front bottom, the origin at their lowest point
  const double half_t = 0.5 * unit.dem.opener_disc_thickness_m;
  const DoubleDisc dd =
      double_disc_opener(unit.frame.opener_disc_radius_m, half_t, unit.dem.opener_included_angle_deg * kDeg);
  Vec3 lowest = disc_lowest_point(dd.disc, dd.poses[0]);
  const Vec3 other = disc_lowest_point(dd.disc, dd.poses[1]);
  if (other.z < lowest.z) lowest = other;
  lowest.y = 0.0;  // on the mid-plane (the discs are mirror images)
  double front = -1e9, rear = 1e9;
  for (int d = 0; d < 2; ++d) {
    RigidBody body = steel;
    BodyPart part;
    part.kind = BodyPart::Kind::disc;
    part.disc = dd.disc;
    part.local = dd.poses[d];
    part.local.position = part.local.position - lowest;
    body.parts.push_back(part);
    BodySlot slot;
    slot.engine_body = engine_->add_body(body);
    slot.seam_body = SoilBody::opener;
    slot.centre_from_origin = part.local.position;
    slot.spin_axis = part.local.rotation.ez;
    if (slot.spin_axis.y < 0.0) slot.spin_axis = -slot.spin_axis;
    slot.radius_m = dd.disc.radius_m;
    slot.spin_inertia_kg_m2 = unit.dem.opener_disc_spin_inertia_kg_m2;
    slots_.push_back(slot);
    front = std::max(front, part.local.position.x + dd.disc.radius_m);
    rear = std::min(rear, part.local.position.x - dd.disc.radius_m);
  }
  extent_front_[index(SoilBody::opener)] = front;
  extent_rear_[index(SoilBody::opener)] = rear;

  // the gauge wheels: two cylinders on one axle, the origin at the axle centre
  {
    const double r = unit.gauge_wheel.radius_m;
    const WheelPair wp = wheel_pair(r, 0.25 * unit.gauge_wheel.width_m, unit.dem.gauge_wheel_lateral_offset_m);
    RigidBody body = tyre;
    for (const Pose& pose : wp.poses) {
      BodyPart part;
      part.kind = BodyPart::Kind::cylinder;
      part.cylinder = wp.wheel;
      part.local = pose;
      body.parts.push_back(part);
    }
    BodySlot slot;
    slot.engine_body = engine_->add_body(body);
    slot.seam_body = SoilBody::gauge_wheels;
    slot.radius_m = r;
    slot.spin_inertia_kg_m2 = unit.gauge_wheel.spin_inertia_kg_m2;
    slots_.push_back(slot);
  }
  // the press wheel
  if (unit.press_wheel.enabled) {
    const double r = unit.press_wheel.radius_m;
    const WheelPair wp = wheel_pair(r, 0.5 * unit.press_wheel.width_m, 0.0);
    RigidBody body = tyre;
    BodyPart part;
    part.kind = BodyPart::Kind::cylinder;
    part.cylinder = wp.wheel;
    part.local = wp.poses[0];
    body.parts.push_back(part);
    BodySlot slot;
    slot.engine_body = engine_->add_body(body);
    slot.seam_body = SoilBody::press_wheel;
    slot.radius_m = r;
    slot.spin_inertia_kg_m2 = unit.dem.press_wheel_spin_inertia_kg_m2;
    slots_.push_back(slot);
  }
  // the opener's boot: the V between the discs closed, fixed to the frame (it does not turn)
  {
    RigidBody body = steel;
    BodyPart part;
    part.kind = BodyPart::Kind::wedge;
    part.wedge = dd.boot;
    part.local = dd.boot_pose;
    part.local.position = part.local.position - lowest;
    body.parts.push_back(part);
    BodySlot slot;
    slot.engine_body = engine_->add_body(body);
    slot.seam_body = SoilBody::opener;
    slot.spins = false;
    slots_.push_back(slot);
  }
}

void DemSoil::set_bodies(const model::BodyStates& states) {
  for (std::size_t k = 0; k < slots_.size(); ++k) {
    const BodySlot& slot = slots_[k];
    const BodyState& s = states[index(slot.seam_body)];
    Pose pose;
    pose.position = {s.x_m + x_offset_m_, 0.0, s.y_m + surface_m_};
    // a model angle about z (counter-clockwise seen from the left) is one about -y here
    if (s.angle_rad != 0.0) pose.rotation = Rotation::axis_angle({0.0, -1.0, 0.0}, s.angle_rad);
    const Vec3 axis = pose.rotation.apply(slot.spin_axis);
    // rolling: the seam's spin is -v/r about z, i.e. +v/r in the rolling sense here
    const double spin = !slot.spins ? 0.0 : driven_ ? spin_rad_per_s_[k] : -s.angular_velocity_rad_per_s;
    Motion motion;
    motion.angular_velocity_rad_per_s = spin * axis;
    // the origin's velocity as a point of the spinning body: v_centre + w x (origin - centre)
    const Vec3 centre_offset = pose.rotation.apply(slot.centre_from_origin);
    motion.velocity_m_per_s = Vec3{s.vx_m_per_s, 0.0, s.vy_m_per_s} + cross(motion.angular_velocity_rad_per_s, -centre_offset);
    engine_->set_body_state(slot.engine_body, pose, motion);
  }
}

double DemSoil::body_front_m(const model::BodyStates& s) const {
  double f = -std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < model::kSoilBodies; ++b)
    if (present_[b]) f = std::max(f, s[b].x_m + extent_front_[b]);
  return f + x_offset_m_;
}

double DemSoil::body_rear_m(const model::BodyStates& s) const {
  double r = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < model::kSoilBodies; ++b)
    if (present_[b]) r = std::min(r, s[b].x_m + extent_rear_[b]);
  return r + x_offset_m_;
}

// ---- the moving patch ------------------------------------------------------------------------------

void DemSoil::place_until(double x_engine_m) {
  const std::size_t n = bed_.positions.size();
  const double length = bed_.setup.length_m;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> bonds;
  while (true) {
    if (next_index_ >= n) {
      if (whole_bed_) break;
      ++next_tile_;
      next_index_ = 0;
    }
    const Vec3 b = bed_.positions[next_index_];
    const double x = b.x + static_cast<double>(next_tile_) * length;
    if (x >= x_engine_m) break;
    const std::uint32_t e = engine_->add_particle({x, b.y, b.z}, bed_.radii[next_index_]);
    engine_->set_fixed(e, true);
    const std::uint64_t id = next_tile_ * n + next_index_;
    identity_.push_back(id);
    zone_.push_back(0);
    engine_of_[id] = e;
    for (std::uint32_t q = bonds_below_begin_[next_index_]; q < bonds_below_begin_[next_index_ + 1]; ++q) {
      const auto it = engine_of_.find(next_tile_ * n + bonds_below_[q]);
      if (it != engine_of_.end()) bonds.emplace_back(it->second, e);
    }
    ++counters_.particles_placed;
    ++next_index_;
  }
  if (!bonds.empty()) engine_->add_bonds(bonds);
  placed_to_m_ = x_engine_m;
  counters_.max_particles = std::max<std::uint64_t>(counters_.max_particles, engine_->particle_count());
}

void DemSoil::retire_behind(double x_engine_m) {
  const auto& x = engine_->positions();
  std::vector<std::uint8_t> keep(x.size(), 1);
  std::uint64_t gone = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (zone_[i] == 2 && x[i].x < x_engine_m) {
      keep[i] = 0;
      ++gone;
    }
  retired_to_m_ = x_engine_m;
  if (gone == 0) return;
  const std::vector<std::uint32_t> map = engine_->remove_particles(keep);
  std::vector<std::uint64_t> id;
  std::vector<std::uint8_t> zone;
  id.reserve(x.size() - gone);
  zone.reserve(x.size() - gone);
  engine_of_.clear();
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (map[i] == kGone) continue;
    engine_of_[identity_[i]] = map[i];
    id.push_back(identity_[i]);
    zone.push_back(zone_[i]);
  }
  identity_ = std::move(id);
  zone_ = std::move(zone);
  counters_.particles_retired += gone;
}

void DemSoil::update_patch(const model::BodyStates& states) {
  if (whole_bed_) return;
  const double front_edge = body_front_m(states) + ahead_m_;
  const double rear_edge = body_rear_m(states) - behind_m_;
  // undisturbed soil ahead, a slab at a time, fixed until the window reaches it
  if (placed_to_m_ < front_edge + buffer_m_) place_until(front_edge + buffer_m_ + slab_m_);
  // (soil outside the moving core, beside the bodies' band or below their reach, stays fixed
  // while the window passes: fixed, it does not move and its own pairs and bonds cost nothing)
  const auto& x = engine_->positions();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto u = static_cast<std::uint32_t>(i);
    if (zone_[i] == 0 && x[i].x < front_edge && x[i].x >= rear_edge && std::abs(x[i].y) < half_width_m_ &&
        x[i].z >= core_floor_m_) {
      zone_[i] = 1;
      engine_->set_fixed(u, false);
    }
    if (zone_[i] != 2 && x[i].x < rear_edge) {
      if (zone_[i] == 1) engine_->set_fixed(u, true);
      zone_[i] = 2;
    }
  }
  // soil behind the rear buffer leaves the patch, a slab at a time
  if (rear_edge - buffer_m_ > retired_to_m_ + slab_m_) retire_behind(rear_edge - buffer_m_);
  moving_ = static_cast<std::uint64_t>(std::count(zone_.begin(), zone_.end(), std::uint8_t{1}));
}

// ---- coupling --------------------------------------------------------------------------------------

model::BodyLoads DemSoil::advance(double /*t0*/, double /*t1*/, std::span<const model::BodyStates> path) {
  if (path.size() != steps_per_interval_)
    throw ComputeError("DEM soil: expected " + std::to_string(steps_per_interval_) + " path points, got " +
                       std::to_string(path.size()));
  update_patch(path.back());
  const std::uint64_t moving = whole_bed_ ? engine_->particle_count() : moving_;
  counters_.max_moving_particles = std::max(counters_.max_moving_particles, moving);
  std::array<Vec3, model::kSoilBodies> force{}, moment{};
  const double dt = engine_->params().time_step_s;
  const std::uint64_t broken0 = engine_->counters().bonds_broken;
  for (const model::BodyStates& states : path) {
    set_bodies(states);
    engine_->step(1);
    ++counters_.dem_steps;
    counters_.particle_steps += engine_->particle_count();
    counters_.moving_particle_steps += moving;
    for (std::size_t k = 0; k < slots_.size(); ++k) {
      const BodyForce& f = engine_->body_force(slots_[k].engine_body);
      const std::size_t b = index(slots_[k].seam_body);
      force[b] = force[b] + f.force_N;
      moment[b] = moment[b] + f.moment_N_m;
      if (driven_ && slots_[k].spins) {
        // the particles' torque about the spin axle turns the disc or wheel
        const Pose& pose = engine_->body_pose(slots_[k].engine_body);
        const Vec3 c = pose.rotation.apply(slots_[k].centre_from_origin);
        const Vec3 axis = pose.rotation.apply(slots_[k].spin_axis);
        const double torque = dot(f.moment_N_m - cross(c, f.force_N), axis);
        spin_rad_per_s_[k] += dt * torque / slots_[k].spin_inertia_kg_m2;
      }
    }
  }
  counters_.bonds_broken += engine_->counters().bonds_broken - broken0;
  model::BodyLoads loads{};
  const double inv = 1.0 / static_cast<double>(path.size());
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    loads[b].fx_N = inv * force[b].x;
    loads[b].fy_N = inv * force[b].z;
    loads[b].moment_N_m = -inv * moment[b].y;
  }
  return loads;
}

// ---- terrain -----------------------------------------------------------------------------------------

void DemSoil::make_surface_profile() {
  // per 10 mm along x: the mean over 10 mm lateral columns within 0.1 m of the mid-plane of the
  // highest particle top in each (the bed's own surface, what a profilometer would read)
  const double length = bed_.setup.length_m;
  const double half_band = std::min(0.1, 0.5 * bed_.setup.width_m);
  const auto nx = static_cast<std::size_t>(std::max(1.0, std::ceil(length / profile_bin_m_)));
  const auto ny = static_cast<std::size_t>(std::max(1.0, std::ceil(2.0 * half_band / 0.01)));
  std::vector<double> top(nx * ny, -std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < bed_.positions.size(); ++i) {
    const Vec3 p = bed_.positions[i];
    if (std::abs(p.y) >= half_band) continue;
    const auto ix = std::min(nx - 1, static_cast<std::size_t>(std::max(0.0, p.x / profile_bin_m_)));
    const auto iy = std::min(ny - 1, static_cast<std::size_t>((p.y + half_band) / 0.01));
    double& t = top[ix * ny + iy];
    t = std::max(t, p.z + bed_.radii[i]);
  }
  profile_m_.assign(nx, 0.0);
  double last = 0.0;
  bool any = false;
  for (std::size_t ix = 0; ix < nx; ++ix) {
    double sum = 0.0;
    int count = 0;
    for (std::size_t iy = 0; iy < ny; ++iy) {
      const double t = top[ix * ny + iy];
      if (std::isfinite(t)) {
        sum += t;
        ++count;
      }
    }
    if (count > 0) {
      last = sum / count - surface_m_;
      any = true;
    }
    profile_m_[ix] = last;
  }
  if (any) {  // bins before the first filled one take its value
    std::size_t first = 0;
    while (first < nx && profile_m_[first] == 0.0) ++first;
    for (std::size_t ix = 0; ix < first && first < nx; ++ix) profile_m_[ix] = profile_m_[first];
  }
  highest_m_ = *std::max_element(profile_m_.begin(), profile_m_.end());
}

double DemSoil::profile_at(double x_model_m) const {
  // bin centres at (i + 1/2) bin; linear in between; periodic over the bed (tiles), clamped for a whole bed
  const double length = bed_.setup.length_m;
  double xb = x_model_m + x_offset_m_;
  if (whole_bed_) {
    xb = std::clamp(xb, 0.0, length);
  } else {
    xb = std::fmod(xb, length);
    if (xb < 0.0) xb += length;
  }
  const double u = xb / profile_bin_m_ - 0.5;
  const auto n = static_cast<long>(profile_m_.size());
  const long i0 = static_cast<long>(std::floor(u));
  const double w = u - static_cast<double>(i0);
  const auto at = [&](long i) {
    if (whole_bed_) return profile_m_[static_cast<std::size_t>(std::clamp(i, 0L, n - 1))];
    return profile_m_[static_cast<std::size_t>(((i % n) + n) % n)];
  };
  return (1.0 - w) * at(i0) + w * at(i0 + 1);
}

double DemSoil::surface_height_m(double x_m) const { return profile_at(x_m); }

double DemSoil::surface_slope(double x_m) const {
  const double h = 0.5 * profile_bin_m_;
  return (profile_at(x_m + h) - profile_at(x_m - h)) / (2.0 * h);
}

// ---- snapshots and checkpoints -------------------------------------------------------------------------

std::string DemSoil::bodies_vtk(const std::string& title) const {
  // each part as a closed triangulated surface: rings of points around its axis
  constexpr int kSides = 48;
  std::vector<Vec3> points;
  std::vector<std::array<std::size_t, 3>> tris;
  const auto ring = [&](const Pose& pose, double radius, auto&& z_at) {
    const std::size_t first = points.size();
    for (int k = 0; k < kSides; ++k) {
      const double a = 2.0 * std::numbers::pi * k / kSides;
      const double x = radius * std::cos(a), y = radius * std::sin(a);
      points.push_back(pose.to_world({x, y, z_at(x, y)}));
    }
    return first;
  };
  for (std::size_t b = 0; b < engine_->body_count(); ++b) {
    const Pose& body_pose = engine_->body_pose(b);
    for (const BodyPart& part : engine_->body(b).parts) {
      const Pose pose = body_pose.compose(part.local);
      // a disc or cylinder between z = -h and +h; the wedge between its two planes (pinched to
      // their middle where they cross)
      double r = part.kind == BodyPart::Kind::disc ? part.disc.radius_m : part.cylinder.radius_m;
      const double h = part.kind == BodyPart::Kind::disc ? part.disc.half_thickness_m : part.cylinder.half_width_m;
      std::function<std::array<double, 2>(double, double)> span = [h](double, double) {
        return std::array<double, 2>{-h, h};
      };
      if (part.kind == BodyPart::Kind::wedge) {
        const shapes::Wedge& w = part.wedge;
        r = w.radius_m;
        span = [&w](double x, double y) {
          std::array<double, 2> z{-w.half_width_m, w.half_width_m};  // lower, upper
          for (std::size_t k = 0; k < 2; ++k) {
            const Vec3 n = w.normal[k];
            if (std::abs(n.z) < 1e-12) continue;
            const double zk = (w.offset_m[k] - n.x * x - n.y * y) / n.z;
            if (n.z > 0.0) z[1] = std::min(z[1], zk);
            else z[0] = std::max(z[0], zk);
          }
          if (z[0] > z[1]) z[0] = z[1] = 0.5 * (z[0] + z[1]);
          return z;
        };
      }
      const std::size_t lo = ring(pose, r, [&](double x, double y) { return span(x, y)[0]; });
      const std::size_t hi = ring(pose, r, [&](double x, double y) { return span(x, y)[1]; });
      const std::size_t c_lo = points.size();
      points.push_back(pose.to_world({0.0, 0.0, span(0.0, 0.0)[0]}));
      const std::size_t c_hi = points.size();
      points.push_back(pose.to_world({0.0, 0.0, span(0.0, 0.0)[1]}));
      for (int k = 0; k < kSides; ++k) {
        const std::size_t a = static_cast<std::size_t>(k), bnext = static_cast<std::size_t>((k + 1) % kSides);
        tris.push_back({lo + a, lo + bnext, hi + bnext});
        tris.push_back({lo + a, hi + bnext, hi + a});
        tris.push_back({c_lo, lo + bnext, lo + a});
        tris.push_back({c_hi, hi + a, hi + bnext});
      }
    }
  }
  std::ostringstream o;
  o.precision(9);
  o << "# vtk DataFile Version 3.0\n" << title << "\nASCII\nDATASET POLYDATA\nPOINTS " << points.size() << " double\n";
  for (const Vec3& p : points) o << p.x << ' ' << p.y << ' ' << p.z << '\n';
  o << "POLYGONS " << tris.size() << ' ' << 4 * tris.size() << '\n';
  for (const auto& t : tris) o << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  return o.str();
}

void DemSoil::save(std::ostream& out) const {
  write_pod(out, kSoilMagic);
  write_pod(out, kSoilVersion);
  engine_->save(out);
  write_vec(out, identity_);
  write_vec(out, zone_);
  write_pod(out, next_tile_);
  write_pod(out, next_index_);
  write_pod(out, placed_to_m_);
  write_pod(out, retired_to_m_);
  write_vec(out, spin_rad_per_s_);
  write_pod(out, counters_);
  if (!out) throw OutputError("DEM soil checkpoint: write failed");
}

void DemSoil::load(std::istream& in) {
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  read_pod(in, magic);
  read_pod(in, version);
  if (magic != kSoilMagic || version != kSoilVersion)
    throw InputError("checkpoint: not an ntsu DEM-mode soil state (or another version)");
  Engine e = Engine::load(in, settings_.threads);
  read_vec(in, identity_);
  read_vec(in, zone_);
  read_pod(in, next_tile_);
  read_pod(in, next_index_);
  read_pod(in, placed_to_m_);
  read_pod(in, retired_to_m_);
  read_vec(in, spin_rad_per_s_);
  read_pod(in, counters_);
  if (identity_.size() != e.particle_count() || zone_.size() != e.particle_count() ||
      spin_rad_per_s_.size() != slots_.size() || e.body_count() != engine_->body_count())
    throw InputError("checkpoint: inconsistent DEM-mode soil state");
  engine_.emplace(std::move(e));
  engine_of_.clear();
  for (std::size_t i = 0; i < identity_.size(); ++i) engine_of_[identity_[i]] = static_cast<std::uint32_t>(i);
}

}  // namespace ntsu::soil_surrogate::dem
