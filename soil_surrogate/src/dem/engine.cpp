#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/soil_surrogate/dem/engine.hpp"
#include "ntsu/soil_surrogate/dem/contact_law.hpp"

#include "binary_io.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <istream>
#include <limits>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include <omp.h>

namespace ntsu::soil_surrogate::dem {
namespace {

// ---- the contact law and, through it, the shapes' vector operators (one definition for the
// engine, the law and the shapes); norm is the one the law does not bring
using namespace contact;
using shapes::norm;

using shapes::effective_modulus;
using shapes::effective_shear_modulus;

using detail::read_pod;
using detail::read_n;
using detail::read_vec;
using detail::write_pod;
using detail::write_vec;

double sphere_mass(double density, double r) { return density * 4.0 / 3.0 * std::numbers::pi * r * r * r; }

constexpr std::uint64_t kStateMagic = 0x6e7473752d64656dULL;  // "ntsu-dem"
constexpr std::uint32_t kStateVersion = 6;  // 2: rigid bodies, fixed particles; 3: wedge parts; 4: per-particle skins;
                                            // 5: the rolling model; 6: the pairs of two fixed particles listed
constexpr int kWalls = 5;

/// A bond as a checkpoint stores it (the engine's layout until the bonds shrank to 72 bytes; the
/// format is unchanged): the disc radius and a whole byte for the broken flag, 7 bytes of padding
/// written as zeros.
struct StoredBond {
  std::uint32_t i, j;
  double radius_m, fn, mn;
  Vec3 ft, mt;
  bool broken;
};
static_assert(sizeof(StoredBond) == 88, "the checkpoint's bond record");
/// The pair and bond passes prefetch the second particles' data from this many particles on: the
/// positions, velocities and spins alone are then 4.7 MB, several times a core's 1 MiB second-level
/// cache here. A small bed's data stay in that cache, where a prefetch can only cost; whether it
/// does was not resolved (the bare engine's 15,500-particle settling, 1.1 MB, read 4.06 s without
/// and 4.38 s with as means of 5 alternated runs, but the same code read 3.49-6.06 s that hour).
constexpr std::size_t kPrefetchParticles = 65536;
/// Bond::j holds 31 bits (add_particle keeps every index below 2^31).
constexpr std::uint32_t kBondIndexMask = 0x7fffffffu;

/// Effective radius of a sphere of radius r on a body feature: the flats (and a sharp rim, whose
/// edge radius is zero) take the sphere's own; a curved surface of radius Rc gives r Rc / (r + Rc)
/// (the cylinder's mantle, Rc = R, is flat along its axis; the disc's rim, a half torus, is taken
/// with its tube radius h, its sharper curvature).
double body_effective_radius(const BodyPart& part, shapes::Feature feature, double r) {
  switch (feature) {
    case shapes::Feature::curved: {
      const double rc = part.kind == BodyPart::Kind::wedge ? part.wedge.radius_m : part.cylinder.radius_m;
      return r * rc / (r + rc);
    }
    case shapes::Feature::rim:
      if (part.kind == BodyPart::Kind::disc) return r * part.disc.half_thickness_m / (r + part.disc.half_thickness_m);
      return r;
    case shapes::Feature::face:
    case shapes::Feature::end_face: return r;
  }
  return r;
}

bool finite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

/// Problems with a pose: non-finite values, or a rotation that is not orthonormal and right-handed
/// within 1e-6 (poses composed over many steps drift by round-off only).
void check_pose(const shapes::Pose& pose, const std::string& what, std::vector<std::string>& out) {
  const shapes::Rotation& q = pose.rotation;
  if (!finite(pose.position) || !finite(q.ex) || !finite(q.ey) || !finite(q.ez)) {
    out.push_back(what + ": not finite");
    return;
  }
  constexpr double tol = 1e-6;
  const bool unit = std::abs(dot(q.ex, q.ex) - 1.0) < tol && std::abs(dot(q.ey, q.ey) - 1.0) < tol &&
                    std::abs(dot(q.ez, q.ez) - 1.0) < tol;
  const bool ortho = std::abs(dot(q.ex, q.ey)) < tol && std::abs(dot(q.ey, q.ez)) < tol && std::abs(dot(q.ez, q.ex)) < tol;
  const bool right = norm(cross(q.ex, q.ey) - q.ez) < tol;
  if (!(unit && ortho && right)) out.push_back(what + ": rotation is not orthonormal and right-handed");
}

void throw_problems(const std::string& head, const std::vector<std::string>& problems) {
  if (!problems.empty()) throw InputError(join_problems(head, problems));
}

/// Copies the per-particle blocks of `stride` entries of the particles kept (map[i] != npos).
template <class T>
void compact(std::vector<T>& v, std::size_t stride, const std::vector<std::uint32_t>& map) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < map.size(); ++i) {
    if (map[i] == UINT32_MAX) continue;
    for (std::size_t k = 0; k < stride; ++k) v[out++] = v[i * stride + k];
  }
  v.resize(out);
}

}  // namespace

double Penetrometer::cone_height_m() const {
  return base_radius_m / std::tan(0.5 * included_angle_deg * std::numbers::pi / 180.0);
}
double Penetrometer::base_area_m2() const { return std::numbers::pi * base_radius_m * base_radius_m; }

Engine::Engine(const DemParams& params, const Box& box, int threads) : params_(params), box_(box) {
  const auto problems = params.validate();
  if (!problems.empty()) throw InputError(join_problems("invalid DEM parameters:", problems));
  if (!(box.x_max_m > box.x_min_m && box.y_max_m > box.y_min_m && box.z_max_m > box.z_min_m))
    throw InputError("DEM box: every max must exceed its min");
  // (a box read from a damaged checkpoint: its cell counts below must fit an int)
  for (const double length : {box.x_max_m - box.x_min_m, box.y_max_m - box.y_min_m, box.z_max_m - box.z_min_m}) {
    if (!(length <= 1e4)) throw InputError("DEM box: every side must be finite and at most 10 km");
  }
  set_threads(threads);
  e_ss_ = effective_modulus(params.soil, params.soil);
  g_ss_ = effective_shear_modulus(params.soil, params.soil);
  e_sw_ = effective_modulus(params.soil, params.steel);
  g_sw_ = effective_shear_modulus(params.soil, params.steel);
  gamma_ss_ = hertz_damping_ratio(params.soil_soil.restitution);
  gamma_sw_ = hertz_damping_ratio(params.soil_steel.restitution);
  skin_m_ = 0.2 * params.particle_radius_m;
  // a cell holds every partner within the largest contact (bond) range plus the skin
  const double reach = 2.0 * params.contact_radius_m * params.radius_spread_max_factor;
  cell_m_ = reach + skin_m_;
  nx_ = std::max(1, static_cast<int>((box.x_max_m - box.x_min_m) / cell_m_));
  ny_ = std::max(1, static_cast<int>((box.y_max_m - box.y_min_m) / cell_m_));
  nz_ = std::max(1, static_cast<int>((box.z_max_m - box.z_min_m) / cell_m_));
}

void Engine::set_threads(int threads) {
  if (threads < 1) throw InputError("threads must be >= 1");
  threads_ = threads;
}

std::uint32_t Engine::add_particle(const Vec3& position_m, double radius_m) {
  if (!(radius_m > 0.0)) throw InputError("particle radius must be > 0");
  if (radius_.size() >= (std::size_t{1} << 31)) throw InputError("the engine holds at most 2^31 particles");
  const double m = sphere_mass(params_.soil.density_kg_per_m3, radius_m);
  x_.push_back(position_m);
  v_.emplace_back();
  w_.emplace_back();
  f_.emplace_back();
  t_.emplace_back();
  radius_.push_back(radius_m);
  mass_.push_back(m);
  inv_mass_.push_back(1.0 / m);
  inv_inertia_.push_back(1.0 / (0.4 * m * radius_m * radius_m));
  kinematic_.push_back(kFree);
  max_radius_m_ = std::max(max_radius_m_, radius_m);
  for (int k = 0; k < kWalls; ++k) {
    wall_slip_.emplace_back();
    wall_roll_.emplace_back();
  }
  cone_slip_.emplace_back();
  cone_roll_.emplace_back();
  cone_f_.emplace_back();
  cone_part_.push_back(0);
  body_slip_.resize(body_slip_.size() + parts_.size());
  body_roll_.resize(body_roll_.size() + parts_.size());
  body_touch_.resize(body_touch_.size() + parts_.size(), 0);
  body_near_.push_back(0);
  body_out_.resize(body_out_.size() + bodies_.size());
  // until the next evaluation it feels its weight only (the first half kick of the next step)
  if (forces_ready_) f_.back().z = -m * params_.gravity_m_per_s2;
  // the lists must be rebuilt; extended by an empty row, they still carry the pairs' histories
  lists_valid_ = false;
  if (pair_begin_.size() == radius_.size()) pair_begin_.push_back(pair_begin_.back());
  if (!bonds_.empty()) {  // the bond CSR covers every particle
    bond_begin_.push_back(bond_begin_.back());
  }
  return static_cast<std::uint32_t>(radius_.size() - 1);
}

void Engine::set_kinematic(std::uint32_t i, const Vec3& velocity) {
  if (kinematic_.at(i) == kFixed) moving_bonds_valid_ = false;  // no longer fixed: its bonds count again
  kinematic_[i] = kPrescribed;
  v_[i] = velocity;
  w_[i] = Vec3{};  // kinematic particles keep their mass for the contact laws
}
void Engine::set_velocity(std::uint32_t i, const Vec3& velocity) {
  if (kinematic_.at(i) == kFixed) throw std::logic_error("Engine: particle " + std::to_string(i) + " is fixed");
  v_[i] = velocity;
}
void Engine::set_angular_velocity(std::uint32_t i, const Vec3& omega) {
  if (kinematic_.at(i) == kFixed) throw std::logic_error("Engine: particle " + std::to_string(i) + " is fixed");
  w_[i] = omega;
}

void Engine::set_fixed(std::uint32_t i, bool fixed) {
  // at rest either way: a fixed particle has zero velocity and spin, and is freed from rest
  const bool was_fixed = kinematic_.at(i) == kFixed;
  kinematic_[i] = fixed ? kFixed : kFree;
  v_[i] = Vec3{};
  w_[i] = Vec3{};
  if (was_fixed == fixed) return;
  // the bond of two fixed particles is not visited: the moving bonds change. Their pair stays
  // listed (and is passed over while both are fixed), so the neighbour lists hold as they are.
  moving_bonds_valid_ = false;
  if (!fixed) {
    // its last force lacked the pairs with fixed neighbours; freed at rest in a bed at rest, its
    // first half kick is unforced (the next evaluation has every pair)
    f_[i] = Vec3{};
    t_[i] = Vec3{};
  }
}

// ---- rigid bodies --------------------------------------------------------------------------

std::size_t Engine::add_body(const RigidBody& body, const shapes::Pose& pose, const shapes::Motion& motion) {
  std::vector<std::string> problems;
  if (body.parts.empty()) problems.emplace_back("a body needs at least one part");
  const auto positive = [&](double v, const std::string& what) {
    if (!(v > 0.0) || !std::isfinite(v)) problems.push_back(what + ": must be > 0 (got " + std::to_string(v) + ")");
  };
  for (std::size_t k = 0; k < body.parts.size(); ++k) {
    const BodyPart& part = body.parts[k];
    const std::string tag = "part " + std::to_string(k);
    if (part.kind == BodyPart::Kind::disc) {
      positive(part.disc.radius_m, tag + " disc radius_m");
      positive(part.disc.half_thickness_m, tag + " disc half_thickness_m");
      if (!(part.disc.half_thickness_m < part.disc.radius_m))
        problems.push_back(tag + " disc: half_thickness_m must be below radius_m");
    } else if (part.kind == BodyPart::Kind::cylinder) {
      positive(part.cylinder.radius_m, tag + " cylinder radius_m");
      positive(part.cylinder.half_width_m, tag + " cylinder half_width_m");
    } else if (part.kind == BodyPart::Kind::wedge) {
      positive(part.wedge.radius_m, tag + " wedge radius_m");
      positive(part.wedge.half_width_m, tag + " wedge half_width_m");
      for (const Vec3& n : part.wedge.normal)
        if (!finite(n) || std::abs(dot(n, n) - 1.0) > 1e-9) problems.push_back(tag + " wedge normal: must be a unit vector");
      for (double d : part.wedge.offset_m)
        if (!std::isfinite(d)) problems.push_back(tag + " wedge offset_m: not finite");
    } else {
      problems.push_back(tag + ": unknown kind");
    }
    check_pose(part.local, tag + " local pose", problems);
  }
  const Material& m = body.material;
  positive(m.shear_modulus_Pa, "material shear_modulus_Pa");
  if (!(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5))
    problems.push_back("material poisson_ratio: must lie in (-1, 0.5) (got " + std::to_string(m.poisson_ratio) + ")");
  const Interaction& in = body.interaction;
  if (!(in.restitution > 0.0 && in.restitution <= 1.0))
    problems.push_back("interaction restitution: must lie in (0, 1] (got " + std::to_string(in.restitution) + ")");
  if (!(in.static_friction >= 0.0) || !std::isfinite(in.static_friction))
    problems.push_back("interaction static_friction: must be >= 0 (got " + std::to_string(in.static_friction) + ")");
  if (!(in.rolling_friction >= 0.0) || !std::isfinite(in.rolling_friction))
    problems.push_back("interaction rolling_friction: must be >= 0 (got " + std::to_string(in.rolling_friction) + ")");
  check_pose(pose, "pose", problems);
  if (!finite(motion.velocity_m_per_s) || !finite(motion.angular_velocity_rad_per_s)) problems.emplace_back("motion: not finite");
  throw_problems("DEM body " + std::to_string(bodies_.size()) + ":", problems);

  const std::size_t old_parts = parts_.size(), old_bodies = bodies_.size();
  append_body(body, pose, motion);
  restride_body_arrays(old_parts, old_bodies);
  return bodies_.size() - 1;
}

void Engine::append_body(const RigidBody& body, const shapes::Pose& pose, const shapes::Motion& motion) {
  bodies_.push_back(body);
  body_pose_.push_back(pose);
  body_motion_.push_back(motion);
  body_state_set_.push_back(0);
  body_force_.emplace_back();
  for (const BodyPart& part : body.parts) parts_.push_back(part);
  part_begin_.push_back(static_cast<std::uint32_t>(parts_.size()));
  body_law_.push_back({effective_modulus(params_.soil, body.material), effective_shear_modulus(params_.soil, body.material),
                       hertz_damping_ratio(body.interaction.restitution)});
}

void Engine::restride_body_arrays(std::size_t old_parts, std::size_t old_bodies) {
  // the new parts (and body) come last: each particle's block grows at its end, with no history
  const std::size_t n = radius_.size(), np = parts_.size(), nb = bodies_.size();
  std::vector<Vec3> slip(n * np), roll(n * np);
  std::vector<std::uint8_t> touch(n * np, 0);
  std::vector<SideOut> out(n * nb);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t p = 0; p < old_parts; ++p) {
      slip[i * np + p] = body_slip_[i * old_parts + p];
      roll[i * np + p] = body_roll_[i * old_parts + p];
      touch[i * np + p] = body_touch_[i * old_parts + p];
    }
    for (std::size_t b = 0; b < old_bodies; ++b) out[i * nb + b] = body_out_[i * old_bodies + b];
  }
  body_slip_ = std::move(slip);
  body_roll_ = std::move(roll);
  body_touch_ = std::move(touch);
  body_out_ = std::move(out);
  body_near_.resize(n, 0);
}

void Engine::set_body_state(std::size_t b, const shapes::Pose& pose, const shapes::Motion& motion) {
  if (b >= bodies_.size()) throw InputError("DEM body " + std::to_string(b) + " does not exist");
  std::vector<std::string> problems;
  check_pose(pose, "pose", problems);
  if (!finite(motion.velocity_m_per_s) || !finite(motion.angular_velocity_rad_per_s)) problems.emplace_back("motion: not finite");
  throw_problems("DEM body " + std::to_string(b) + " state:", problems);
  body_pose_[b] = pose;
  body_motion_[b] = motion;
  body_state_set_[b] = 1;
}

Vec3 Engine::body_force_on_particle(std::size_t b, std::uint32_t i) const {
  if (b >= bodies_.size() || i >= radius_.size()) throw std::out_of_range("Engine::body_force_on_particle");
  return body_out_[i * bodies_.size() + b].f;
}
Vec3 Engine::body_torque_on_particle(std::size_t b, std::uint32_t i) const {
  if (b >= bodies_.size() || i >= radius_.size()) throw std::out_of_range("Engine::body_torque_on_particle");
  return body_out_[i * bodies_.size() + b].t;
}

void Engine::prepare_body_frames() {
  // world poses and bounding boxes of the parts, and a box around each body's parts
  part_frame_.resize(parts_.size());
  body_frame_.resize(bodies_.size());
  const double inf = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    BodyFrame& bf = body_frame_[b];
    bf.lo = {inf, inf, inf};
    bf.hi = {-inf, -inf, -inf};
    for (std::uint32_t p = part_begin_[b]; p < part_begin_[b + 1]; ++p) {
      const BodyPart& part = parts_[p];
      PartFrame& pf = part_frame_[p];
      pf.pose = body_pose_[b].compose(part.local);
      const bool disc = part.kind == BodyPart::Kind::disc;
      const bool wedge = part.kind == BodyPart::Kind::wedge;  // bounded as a cylinder
      pf.half_z = disc ? part.disc.half_thickness_m : wedge ? part.wedge.half_width_m : part.cylinder.half_width_m;
      pf.radial = disc ? part.disc.radius_m : wedge ? part.wedge.radius_m : part.cylinder.radius_m;
      // extent along a world axis e of a solid with unit axis a: a cylinder's is
      // R sqrt(1 - (a.e)^2) + w |a.e|; a rounded disc's (its core disc grown by h) is
      // (R - h) sqrt(1 - (a.e)^2) + h
      const Vec3 a = pf.pose.rotation.ez;
      const auto extent = [&](double ak) {
        const double s = std::sqrt(std::max(0.0, 1.0 - ak * ak));
        return (disc ? (pf.radial - pf.half_z) * s + pf.half_z : pf.radial * s + pf.half_z * std::abs(ak)) +
               max_radius_m_;
      };
      const Vec3 c = pf.pose.position;
      const Vec3 ext{extent(a.x), extent(a.y), extent(a.z)};
      pf.lo = c - ext;
      pf.hi = c + ext;
      bf.lo = {std::min(bf.lo.x, pf.lo.x), std::min(bf.lo.y, pf.lo.y), std::min(bf.lo.z, pf.lo.z)};
      bf.hi = {std::max(bf.hi.x, pf.hi.x), std::max(bf.hi.y, pf.hi.y), std::max(bf.hi.z, pf.hi.z)};
    }
  }
}

void Engine::sum_body_forces() {
  // the particles' loads on each body, in particle order (bit-identical whatever the threads)
  const std::size_t n = radius_.size(), nb = bodies_.size(), np = parts_.size();
  for (auto& f : body_force_) f = BodyForce{};
  if (nb == 0) return;
  for (std::size_t i = 0; i < n; ++i) {
    if (!body_near_[i]) continue;
    for (std::size_t b = 0; b < nb; ++b) {
      std::uint32_t touching = 0;
      for (std::uint32_t p = part_begin_[b]; p < part_begin_[b + 1]; ++p) touching += body_touch_[i * np + p];
      if (touching == 0) continue;
      const SideOut& o = body_out_[i * nb + b];
      BodyForce& total = body_force_[b];
      // reaction of the force at the contact point and of the rolling torque:
      // (c - x_b) x f + m_r = (x_i - x_b) x f + t_i, t_i the torque on the particle about its centre
      total.force_N -= o.f;
      total.moment_N_m -= cross(x_[i] - body_pose_[b].position, o.f) + o.t;
      total.contacts += touching;
    }
  }
}

void Engine::set_penetrometer(const std::optional<Penetrometer>& p) {
  cone_ = p;
  std::fill(cone_slip_.begin(), cone_slip_.end(), Vec3{});
  std::fill(cone_roll_.begin(), cone_roll_.end(), Vec3{});
}

void Engine::set_bond_params(const BondParams& bond) {
  if (!bonds_.empty()) throw std::logic_error("Engine: bond parameters cannot change once bonds exist");
  DemParams p = params_;
  p.bond = bond;
  const auto problems = p.validate();
  if (!problems.empty()) throw InputError(join_problems("invalid DEM parameters:", problems));
  params_ = p;
}

std::size_t Engine::active_bonds() const {
  return static_cast<std::size_t>(
      std::count_if(bonds_.begin(), bonds_.end(), [](const Bond& b) { return !b.broken; }));
}

// ---- neighbour lists -----------------------------------------------------------------------

std::array<int, 3> Engine::cell_coords(const Vec3& p) const {
  // particles outside the grid (above the bin's top, say) fall into its boundary cells
  const auto clampi = [](double v, int hi) { return std::clamp(static_cast<int>(std::floor(v)), 0, hi - 1); };
  return {clampi((p.x - box_.x_min_m) / cell_m_, nx_), clampi((p.y - box_.y_min_m) / cell_m_, ny_),
          clampi((p.z - box_.z_min_m) / cell_m_, nz_)};
}

void Engine::rebuild_neighbours() {
  const std::size_t n = radius_.size();
  const int ncell = nx_ * ny_ * nz_;
  const auto cell_of = [&](const Vec3& p) {
    const auto [cx, cy, cz] = cell_coords(p);
    return (cz * ny_ + cy) * nx_ + cx;
  };

  const int nt = threads_;
  // counting sort of the particles into cells (in index order within a cell)
  std::vector<int>& cell = scratch_cell_;
  cell.resize(n);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) cell[i] = cell_of(x_[i]);
  cell_begin_.assign(static_cast<std::size_t>(ncell) + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++cell_begin_[static_cast<std::size_t>(cell[i]) + 1];
  for (int c = 0; c < ncell; ++c) cell_begin_[c + 1] += cell_begin_[c];
  cell_items_.resize(n);
  {
    std::vector<std::uint32_t>& fill = scratch_fill_;
    fill.assign(cell_begin_.begin(), cell_begin_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) cell_items_[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
  }

  // Each particle's half skin: the base skin / 2, widened for a fast particle to cover about
  // kSkinSteps steps at its present speed. A pair of particles whose half skins are both within
  // h_near is within one cell of each other (r_i + r_j + h_i + h_j <= cell) while it can touch; a
  // fast particle, whose half skin goes beyond h_near, has its partners searched two cells out,
  // which holds a half skin up to h_far = cell - r_max (the reach is then at most two cells). So
  // the few fast particles (bonded soil springing back behind the discs at 10-16 m/s, 0.5-0.8 mm
  // a step) get their kSkinSteps steps and no longer force a rebuild every second or third step.
  // Which pairs are listed beyond the touching ones, and when the lists are rebuilt, change no
  // force: a listed pair that does not touch contributes nothing and has no history.
  // 32 steps rather than 8: in the running unit the rebuilds were set off by soil that the discs
  // were speeding up (1.3-2.9 m/s when it left a skin made for 0.5-1.9 m/s), every 7 steps. Soil
  // above about 0.3 m/s gets more than the base skin: 13,000-20,000 of the 151,000 moving particles
  // there, 380-2,600 of them searched two cells out; the pair pass did not slow down measurably.
  constexpr double kSkinSteps = 32.0;
  const double h_base = 0.5 * skin_m_;
  const double h_near = std::max(h_base, 0.5 * (cell_m_ - 2.0 * max_radius_m_));
  const double h_far = std::max(h_near, cell_m_ - max_radius_m_);
  const double step_reach = kSkinSteps * params_.time_step_s;
  half_skin_.resize(n);
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t i = 0; i < n; ++i) half_skin_[i] = std::clamp(step_reach * norm(v_[i]), h_base, h_far);
  const auto fast = [&](std::size_t i) { return half_skin_[i] > h_near; };

  // candidate partners j within r_i + r_j + h_i + h_j, those with `keep(j)`; `span` cells out
  const auto for_partners = [&](std::size_t i, int span, auto&& keep, auto&& visit) {
    const Vec3 p = x_[i];
    const int c = cell[i];
    const int cx = c % nx_, cy = (c / nx_) % ny_, cz = c / (nx_ * ny_);
    for (int dz = -span; dz <= span; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= nz_) continue;
      for (int dy = -span; dy <= span; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= ny_) continue;
        for (int dx = -span; dx <= span; ++dx) {
          const int x = cx + dx;
          if (x < 0 || x >= nx_) continue;
          const int cc = (z * ny_ + y) * nx_ + x;
          for (std::uint32_t k = cell_begin_[cc]; k < cell_begin_[cc + 1]; ++k) {
            const std::uint32_t j = cell_items_[k];
            if (!keep(j)) continue;
            const Vec3 d = p - x_[j];
            const double reach = radius_[i] + radius_[j] + half_skin_[i] + half_skin_[j];
            if (dot(d, d) < reach * reach) visit(j);
          }
        }
      }
    }
  };
  // the pairs (j, f), j < f, of each fast particle f with the partners that its own two-cell
  // search finds below it: a row j searches one cell out and may not reach f (sorted; few)
  std::vector<std::pair<std::uint32_t, std::uint32_t>>& below_fast = scratch_below_fast_;
  below_fast.clear();
  for (std::size_t f = 0; f < n; ++f) {
    if (!fast(f)) continue;
    for_partners(f, 2, [&](std::uint32_t j) { return j < f; },
                 [&](std::uint32_t j) { below_fast.emplace_back(j, static_cast<std::uint32_t>(f)); });
  }
  std::sort(below_fast.begin(), below_fast.end());

  // one search: each thread lists the partners of a contiguous range of particles (each row
  // sorted by j), then the rows are laid end to end in particle order (the same list whatever
  // the thread count)
  std::vector<std::uint32_t>& count = scratch_count_;
  count.assign(n + 1, 0);
  std::vector<std::vector<std::uint32_t>>& chunk = scratch_rows_;
  chunk.resize(static_cast<std::size_t>(std::max(1, nt)));
  for (auto& rows : chunk) rows.clear();  // their capacity is kept
  std::vector<std::size_t> chunk_begin(chunk.size() + 1, n);
#pragma omp parallel num_threads(nt)
  {
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t parts = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t lo = n * t / parts, hi = n * (t + 1) / parts;
    chunk_begin[t] = lo;  // threads beyond the team keep n and an empty chunk
    std::vector<std::uint32_t>& rows = chunk[t];
    rows.reserve(pair_j_.size() / parts + 1024);  // about the last list's share
    auto extra = std::lower_bound(below_fast.begin(), below_fast.end(),
                                  std::pair<std::uint32_t, std::uint32_t>(static_cast<std::uint32_t>(lo), 0));
    for (std::size_t i = lo; i < hi; ++i) {
      const std::size_t first = rows.size();
      for_partners(i, fast(i) ? 2 : 1, [&](std::uint32_t j) { return j > i; },
                   [&](std::uint32_t j) { rows.push_back(j); });
      bool merged = false;
      for (; extra != below_fast.end() && extra->first == i; ++extra, merged = true) rows.push_back(extra->second);
      const auto row = rows.begin() + static_cast<std::ptrdiff_t>(first);
      std::sort(row, rows.end());
      if (merged) rows.erase(std::unique(row, rows.end()), rows.end());  // a fast partner found from both sides
      count[i + 1] = static_cast<std::uint32_t>(rows.size() - first);
    }
  }
  for (std::size_t i = 0; i < n; ++i) count[i + 1] += count[i];

  std::vector<std::uint32_t>& new_j = scratch_j_;
  std::vector<Vec3>&new_slip = scratch_slip_, &new_roll = scratch_roll_;
  new_j.resize(count[n]);  // every element is written below
  new_slip.resize(count[n]);
  new_roll.resize(count[n]);
#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t t = 0; t < chunk.size(); ++t) {
    if (chunk_begin[t] < n && !chunk[t].empty())
      std::copy(chunk[t].begin(), chunk[t].end(), new_j.begin() + count[chunk_begin[t]]);
  }
  const bool have_old = !pair_begin_.empty() && pair_begin_.size() == n + 1;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    // carry the history of pairs that were already listed (both lists sorted by j); a new pair
    // starts with none
    std::uint32_t o = have_old ? pair_begin_[i] : 0;
    const std::uint32_t o_end = have_old ? pair_begin_[i + 1] : 0;
    for (std::uint32_t q = count[i]; q < count[i + 1]; ++q) {
      while (o < o_end && pair_j_[o] < new_j[q]) ++o;
      const bool kept = o < o_end && pair_j_[o] == new_j[q];
      new_slip[q] = kept ? pair_slip_[o] : Vec3{};
      new_roll[q] = kept ? pair_roll_[o] : Vec3{};
    }
  }
  // the new lists in place, the old ones kept as the next rebuild's scratch
  pair_begin_.swap(count);
  pair_j_.swap(new_j);
  pair_slip_.swap(new_slip);
  pair_roll_.swap(new_roll);
  index_reverse_pairs();
  x_at_rebuild_ = x_;
  lists_valid_ = true;
  ++counters_.neighbour_rebuilds;
}

void Engine::index_reverse_pairs() {
  const std::size_t n = radius_.size();
  const std::size_t m = pair_j_.size();
  pair_out_.resize(m);
  pair_touch_.resize(m);
  rev_out_.resize(m);
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t k = 0; k < m; ++k) {
    pair_out_[k] = SideOut{};
    rev_out_[k] = SideOut{};
    pair_touch_[k] = 1;  // every output is recomputed in the next pass
  }
  rev_begin_.assign(n + 1, 0);
  for (std::uint32_t j : pair_j_) ++rev_begin_[j + 1];
  for (std::size_t i = 0; i < n; ++i) rev_begin_[i + 1] += rev_begin_[i];
  pair_rev_slot_.resize(m);
  std::vector<std::uint32_t>& fill = scratch_fill_;
  fill.assign(rev_begin_.begin(), rev_begin_.end() - 1);
  for (std::uint32_t k = 0; k < m; ++k) pair_rev_slot_[k] = fill[pair_j_[k]]++;
}

void Engine::index_bonds() {
  const std::size_t n = radius_.size();
  bond_begin_.assign(n + 1, 0);
  for (const auto& b : bonds_) {
    ++bond_begin_[b.i + 1];
    ++bond_begin_[b.j + 1];
  }
  for (std::size_t i = 0; i < n; ++i) bond_begin_[i + 1] += bond_begin_[i];
  bond_slot_.resize(2 * bonds_.size());
  std::vector<std::uint32_t> fill(bond_begin_.begin(), bond_begin_.end() - 1);
  for (std::uint32_t k = 0; k < bonds_.size(); ++k) {
    bond_slot_[2 * k] = fill[bonds_[k].i]++;
    bond_slot_[2 * k + 1] = fill[bonds_[k].j]++;
  }
  bond_out_.assign(2 * bonds_.size(), SideOut{});
  moving_bonds_valid_ = false;
}

std::size_t Engine::form_bonds() {
  const std::size_t n = radius_.size();
  // pairs already bonded (intact or broken) never bond again
  std::vector<std::pair<std::uint32_t, std::uint32_t>> existing;
  existing.reserve(bonds_.size());
  for (const auto& b : bonds_) existing.emplace_back(b.i, b.j);
  std::sort(existing.begin(), existing.end());

  // a fresh grid with the bond range: centre distance below the sum of the contact radii
  const double factor = params_.contact_radius_m / params_.particle_radius_m;
  std::size_t formed = 0;
  rebuild_neighbours();  // the grid; the pair list covers r_i + r_j + skin only
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 p = x_[i];
    const auto [cx, cy, cz] = cell_coords(p);
    std::vector<std::uint32_t> partners;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy, z = cz + dz;
          if (x < 0 || y < 0 || z < 0 || x >= nx_ || y >= ny_ || z >= nz_) continue;
          const int cc = (z * ny_ + y) * nx_ + x;
          for (std::uint32_t k = cell_begin_[cc]; k < cell_begin_[cc + 1]; ++k) {
            const std::uint32_t j = cell_items_[k];
            if (j <= i) continue;
            const double reach = factor * (radius_[i] + radius_[j]);
            const Vec3 d = p - x_[j];
            if (dot(d, d) < reach * reach) partners.push_back(j);
          }
        }
    std::sort(partners.begin(), partners.end());
    for (std::uint32_t j : partners) {
      if (std::binary_search(existing.begin(), existing.end(), std::make_pair(static_cast<std::uint32_t>(i), j)))
        continue;
      Bond b;
      b.i = static_cast<std::uint32_t>(i);
      b.j = j & kBondIndexMask;
      bonds_.push_back(b);
      ++formed;
    }
  }
  std::sort(bonds_.begin(), bonds_.end(), [](const Bond& a, const Bond& b) {
    return a.i != b.i ? a.i < b.i : a.j < b.j;
  });
  index_bonds();
  counters_.bonds_formed += formed;
  return formed;
}

std::size_t Engine::add_bonds(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs) {
  const std::size_t n = radius_.size();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> fresh;
  fresh.reserve(pairs.size());
  for (auto [i, j] : pairs) {
    if (i >= n || j >= n || i == j)
      throw InputError("add_bonds: no pair (" + std::to_string(i) + ", " + std::to_string(j) + ") among " +
                       std::to_string(n) + " particles");
    fresh.emplace_back(std::min(i, j), std::max(i, j));
  }
  std::sort(fresh.begin(), fresh.end());
  // bonds_ is kept sorted by (i, j) (form_bonds, here, remove_particles and load keep the order)
  const auto before = [](const Bond& b, const std::pair<std::uint32_t, std::uint32_t>& q) {
    return b.i != q.first ? b.i < q.first : b.j < q.second;
  };
  for (std::size_t k = 0; k < fresh.size(); ++k) {
    const bool twice = k > 0 && fresh[k] == fresh[k - 1];
    const auto at = std::lower_bound(bonds_.begin(), bonds_.end(), fresh[k], before);
    const bool bonded = at != bonds_.end() && at->i == fresh[k].first && at->j == fresh[k].second;
    if (twice || bonded)
      throw std::logic_error("add_bonds: the pair (" + std::to_string(fresh[k].first) + ", " +
                             std::to_string(fresh[k].second) + ") is " + (twice ? "listed twice" : "already bonded"));
  }
  // at zero force now: the bond's forces and moments grow from here (incremental law)
  const std::size_t old_count = bonds_.size();
  for (auto [i, j] : fresh) {
    Bond b;
    b.i = i;
    b.j = j & kBondIndexMask;
    bonds_.push_back(b);
  }
  std::inplace_merge(bonds_.begin(), bonds_.begin() + static_cast<std::ptrdiff_t>(old_count), bonds_.end(),
                     [](const Bond& a, const Bond& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  index_bonds();
  counters_.bonds_formed += fresh.size();
  return fresh.size();
}

std::vector<std::uint32_t> Engine::remove_particles(const std::vector<std::uint8_t>& keep) {
  const std::size_t n = radius_.size();
  if (keep.size() != n)
    throw InputError("remove_particles: keep has " + std::to_string(keep.size()) + " entries for " +
                     std::to_string(n) + " particles");
  std::vector<std::uint32_t> map(n, UINT32_MAX);
  std::uint32_t kept = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) map[i] = kept++;

  // the pair lists: the kept pairs in the same order (the map is monotone, so rows stay sorted by
  // j), with their histories; lists that were valid stay valid (x_at_rebuild_ goes along)
  if (pair_begin_.size() == n + 1) {
    std::vector<std::uint32_t> begin(1, 0), pj;
    std::vector<Vec3> slip, roll;
    pj.reserve(pair_j_.size());
    slip.reserve(pair_j_.size());
    roll.reserve(pair_j_.size());
    for (std::size_t i = 0; i < n; ++i) {
      if (!keep[i]) continue;
      for (std::uint32_t k = pair_begin_[i]; k < pair_begin_[i + 1]; ++k) {
        if (!keep[pair_j_[k]]) continue;
        pj.push_back(map[pair_j_[k]]);
        slip.push_back(pair_slip_[k]);
        roll.push_back(pair_roll_[k]);
      }
      begin.push_back(static_cast<std::uint32_t>(pj.size()));
    }
    pair_begin_ = std::move(begin);
    pair_j_ = std::move(pj);
    pair_slip_ = std::move(slip);
    pair_roll_ = std::move(roll);
  } else {
    pair_begin_.clear();
    pair_j_.clear();
    pair_slip_.clear();
    pair_roll_.clear();
    lists_valid_ = false;
  }

  // the per-particle state and histories
  const bool rebuilt_here = x_at_rebuild_.size() == n;
  compact(x_, 1, map);
  compact(v_, 1, map);
  compact(w_, 1, map);
  compact(f_, 1, map);
  compact(t_, 1, map);
  compact(radius_, 1, map);
  compact(mass_, 1, map);
  compact(inv_mass_, 1, map);
  compact(inv_inertia_, 1, map);
  compact(kinematic_, 1, map);
  if (rebuilt_here) {
    compact(x_at_rebuild_, 1, map);
    compact(half_skin_, 1, map);
  }
  compact(wall_slip_, kWalls, map);
  compact(wall_roll_, kWalls, map);
  compact(cone_slip_, 1, map);
  compact(cone_roll_, 1, map);
  compact(cone_f_, 1, map);
  compact(cone_part_, 1, map);
  compact(body_slip_, parts_.size(), map);
  compact(body_roll_, parts_.size(), map);
  compact(body_touch_, parts_.size(), map);
  compact(body_near_, 1, map);
  compact(body_out_, bodies_.size(), map);
  max_radius_m_ = radius_.empty() ? 0.0 : *std::max_element(radius_.begin(), radius_.end());
  if (pair_begin_.size() == static_cast<std::size_t>(kept) + 1) index_reverse_pairs();

  // bonds between kept particles, renumbered (still sorted by (i, j))
  std::vector<Bond> bonds;
  bonds.reserve(bonds_.size());
  for (Bond b : bonds_) {
    if (!keep[b.i] || !keep[b.j]) continue;
    b.i = map[b.i];
    b.j = map[b.j] & kBondIndexMask;
    bonds.push_back(b);
  }
  bonds_ = std::move(bonds);
  index_bonds();
  return map;
}

// ---- forces --------------------------------------------------------------------------------

void Engine::pair_forces() {
  const std::size_t n = radius_.size();
  const ContactConstants c = make_constants(e_ss_, g_ss_, gamma_ss_, params_.soil_soil, params_.rolling_model);
  const double dt = params_.time_step_s;
  const int nt = threads_;
  const auto input = [&](std::uint32_t i, std::uint32_t j, Vec3 d, double dist2, double rsum) {
    return contact::PairInput{d,        dist2,          rsum,  radius_[i], radius_[j], inv_mass_[i],
                              inv_mass_[j], v_[i], v_[j], w_[i], w_[j]};
  };
  const auto store = [&](std::uint32_t k, const contact::PairOutput& o) {
    pair_out_[k] = SideOut{o.f_i, o.t_i};
    rev_out_[pair_rev_slot_[k]] = SideOut{o.f_j, o.t_j};
  };
  // The second particle of the pair 16 ahead in the list, and its reverse slot, are fetched
  // into the cache while this one is computed: the lists are in the order of the first particle,
  // the second's data lie scattered (measured on the running unit: the pair pass's share of a
  // step 0.36 against 0.38-0.40 without; 32 ahead gained no more). A prefetch changes no result.
  // Only where the particles outgrow the caches (see kPrefetchParticles).
  constexpr std::size_t kPairPrefetch = 16;
  const std::size_t listed = n >= kPrefetchParticles ? pair_j_.size() : 0;
#pragma omp parallel num_threads(nt)
  {
#if NTSU_DEM_PAIR_LANES
    // The touching pairs of a thread's particles are queued and computed four (AVX) or two (SSE2)
    // at a time (see contact_law.hpp); each pair writes only its own history and outputs, so the
    // order is free.
    constexpr int kQueue = 32;
    struct Queued {
      std::uint32_t k, i, j;
      Vec3 d;
      double dist2, rsum;
    };
    std::array<Queued, kQueue> queue;
    int queued = 0;
    [[maybe_unused]] const bool avx = contact::has_avx();
    // the lanes' view of queue[first ...]: inputs from the particles, history and outputs in place
    struct Lanes {
      Engine& e;
      const Queued* q;
      Vec3 d(int l) const { return q[l].d; }
      double dist2(int l) const { return q[l].dist2; }
      double rsum(int l) const { return q[l].rsum; }
      double ri(int l) const { return e.radius_[q[l].i]; }
      double rj(int l) const { return e.radius_[q[l].j]; }
      double inv_mi(int l) const { return e.inv_mass_[q[l].i]; }
      double inv_mj(int l) const { return e.inv_mass_[q[l].j]; }
      Vec3 vi(int l) const { return e.v_[q[l].i]; }
      Vec3 vj(int l) const { return e.v_[q[l].j]; }
      Vec3 wi(int l) const { return e.w_[q[l].i]; }
      Vec3 wj(int l) const { return e.w_[q[l].j]; }
      Vec3& slip(int l) const { return e.pair_slip_[q[l].k]; }
      Vec3& roll(int l) const { return e.pair_roll_[q[l].k]; }
      Vec3& f_i(int l) const { return e.pair_out_[q[l].k].f; }
      Vec3& t_i(int l) const { return e.pair_out_[q[l].k].t; }
      Vec3& f_j(int l) const { return e.rev_out_[e.pair_rev_slot_[q[l].k]].f; }
      Vec3& t_j(int l) const { return e.rev_out_[e.pair_rev_slot_[q[l].k]].t; }
    };
    const auto flush = [&] {
      int q = 0;
#if NTSU_DEM_PAIR_LANES_AVX
      if (avx) {
        for (; q + 4 <= queued; q += 4) {
          Lanes lanes{*this, &queue[q]};
          contact::lanes4::pair_contacts(c, dt, lanes);
        }
      }
#endif
      for (; q + 2 <= queued; q += 2) {
        Lanes lanes{*this, &queue[q]};
        contact::lanes2::pair_contacts(c, dt, lanes);
      }
      if (q < queued) {
        const Queued& a = queue[q];
        store(a.k, contact::pair_contact(c, dt, input(a.i, a.j, a.d, a.dist2, a.rsum), pair_slip_[a.k],
                                         pair_roll_[a.k]));
      }
      queued = 0;
    };
#endif
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 xi = x_[i];
      const double ri = radius_[i];
      // two fixed particles cannot move each other: their pair is passed over as if apart (a
      // moving patch fixes and frees particles without a rebuild, and holds many such pairs)
      const bool fixed_i = kinematic_[i] == kFixed;
      for (std::uint32_t k = pair_begin_[i]; k < pair_begin_[i + 1]; ++k) {
        if (k + kPairPrefetch < listed) {  // see kPairPrefetch
          const std::uint32_t jp = pair_j_[k + kPairPrefetch];
          __builtin_prefetch(&x_[jp]);
          __builtin_prefetch(&v_[jp]);
          __builtin_prefetch(&w_[jp]);
          __builtin_prefetch(&rev_out_[pair_rev_slot_[k + kPairPrefetch]], 1);
        }
        const std::uint32_t j = pair_j_[k];
        const Vec3 d = xi - x_[j];
        const double rsum = ri + radius_[j];
        const double dist2 = dot(d, d);
        const bool touching = !(dist2 >= rsum * rsum) && !(fixed_i && kinematic_[j] == kFixed);
        const bool ended = pair_touch_[k] && !touching;
        pair_touch_[k] = touching;
        if (ended) {  // the contact just ended: forget its history
          pair_slip_[k] = Vec3{};
          pair_roll_[k] = Vec3{};
          pair_out_[k] = SideOut{};
          rev_out_[pair_rev_slot_[k]] = SideOut{};
        }
#if NTSU_DEM_PAIR_LANES
        // queued without a branch on touching (about as often taken as not): the slot is taken
        // only when it is
        queue[queued] = Queued{k, static_cast<std::uint32_t>(i), j, d, dist2, rsum};
        queued += touching;
        if (queued == kQueue) flush();
#else
        if (!touching) continue;
        store(k, contact::pair_contact(c, dt, input(static_cast<std::uint32_t>(i), j, d, dist2, rsum),
                                       pair_slip_[k], pair_roll_[k]));
#endif
      }
    }
#if NTSU_DEM_PAIR_LANES
    flush();
#endif
  }
}

void Engine::bond_forces() {
  if (bonds_.empty()) return;
  const double dt = params_.time_step_s;
  const double s = params_.bond.scale;
  const double kn = s * params_.bond.normal_stiffness_per_area_N_per_m3;
  const double kt = s * params_.bond.shear_stiffness_per_area_N_per_m3;
  const double sig_c = s * params_.bond.critical_normal_stress_Pa;
  const double tau_c = s * params_.bond.critical_shear_stress_Pa;
  const int nt = threads_;
  if (!moving_bonds_valid_) {
    // a bond between two fixed particles neither changes nor moves anything: it keeps its state
    // and its output, and is not visited (a moving patch holds many such bonds)
    moving_bonds_.clear();
    for (std::uint32_t k = 0; k < bonds_.size(); ++k) {
      const Bond& b = bonds_[k];
      if (!b.broken && !(kinematic_[b.i] == kFixed && kinematic_[b.j] == kFixed)) moving_bonds_.push_back(k);
    }
    moving_bonds_valid_ = true;
  }
  const std::size_t nb = moving_bonds_.size();
  // As in the pair pass: the second particle of the bond 16 ahead, and its side's slot, are
  // fetched while this bond is computed (the bond pass's share of a step 0.32 against 0.38
  // without; 12 and 24 ahead gained less).
  constexpr std::size_t kBondPrefetch = 16;
  const std::size_t fetched = radius_.size() >= kPrefetchParticles ? nb : 0;
  std::uint64_t broken_now = 0;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(+ : broken_now)
  for (std::size_t q = 0; q < nb; ++q) {
    if (q + kBondPrefetch < fetched) {
      // the second particle of a bond a few ahead, and where its side goes: neither is in order
      const std::uint32_t kp = moving_bonds_[q + kBondPrefetch];
      const std::uint32_t jp = bonds_[kp].j;
      __builtin_prefetch(&x_[jp]);
      __builtin_prefetch(&v_[jp]);
      __builtin_prefetch(&w_[jp]);
      __builtin_prefetch(&bond_out_[bond_slot_[2 * kp + 1]], 1);
    }
    const std::uint32_t k = moving_bonds_[q];
    Bond& b = bonds_[k];
    if (b.broken) continue;
    const Vec3 d = x_[b.i] - x_[b.j];
    const double dist = norm(d);
    const Vec3 nrm = (1.0 / dist) * d;
    const double ai = radius_[b.i], aj = radius_[b.j];
    const Vec3 vc = v_[b.i] - v_[b.j] - cross(ai * w_[b.i] + aj * w_[b.j], nrm);
    const double vn = dot(vc, nrm);
    const Vec3 vt = vc - vn * nrm;
    const Vec3 wrel = w_[b.i] - w_[b.j];
    const double wn = dot(wrel, nrm);
    const Vec3 wt = wrel - wn * nrm;
    const double rb = bond_radius_m(b.i, b.j);
    const double area = std::numbers::pi * rb * rb;
    const double j_polar = 0.5 * std::numbers::pi * rb * rb * rb * rb;
    // incremental forces and moments, the stored vectors turned with the bond axis
    b.fn -= kn * area * vn * dt;
    b.ft = turn_into_plane(b.ft, nrm) - (kt * area * dt) * vt;
    b.mn -= kt * j_polar * wn * dt;
    b.mt = turn_into_plane(b.mt, nrm) - (kn * 0.5 * j_polar * dt) * wt;
    // the largest normal and shear stresses on the bond disc; the lengths are bounded above by
    // their L1 norms first, so that the square roots are only taken near failure
    const double inv_a = 1.0 / area, lever = rb / j_polar;
    const auto l1 = [](Vec3 a) { return std::abs(a.x) + std::abs(a.y) + std::abs(a.z); };
    bool fails = false;
    if (-b.fn * inv_a + 2.0 * l1(b.mt) * lever > sig_c)
      fails = -b.fn * inv_a + 2.0 * norm(b.mt) * lever > sig_c;
    if (!fails && l1(b.ft) * inv_a + std::abs(b.mn) * lever > tau_c)
      fails = norm(b.ft) * inv_a + std::abs(b.mn) * lever > tau_c;
    if (fails) {
      b.broken = true;
      b.fn = b.mn = 0.0;
      b.ft = b.mt = Vec3{};
      bond_out_[bond_slot_[2 * k]] = SideOut{};
      bond_out_[bond_slot_[2 * k + 1]] = SideOut{};
      ++broken_now;
      continue;
    }
    const Vec3 nxt = cross(nrm, b.ft);
    const Vec3 moment = b.mt + b.mn * nrm;
    const Vec3 force = b.fn * nrm + b.ft;
    bond_out_[bond_slot_[2 * k]] = SideOut{force, -ai * nxt + moment};
    bond_out_[bond_slot_[2 * k + 1]] = SideOut{-force, -aj * nxt - moment};
  }
  counters_.bonds_broken += broken_now;
}

void Engine::particle_forces_and_kick() {
  const std::size_t n = radius_.size();
  const double dt = params_.time_step_s;
  const double g = params_.gravity_m_per_s2;
  const ContactConstants cw = make_constants(e_sw_, g_sw_, gamma_sw_, params_.soil_steel, params_.rolling_model);
  // walls: a point on the plane and the normal into the bin
  const Vec3 wall_point[kWalls] = {{box_.x_min_m, 0, 0}, {box_.x_max_m, 0, 0}, {0, box_.y_min_m, 0},
                                   {0, box_.y_max_m, 0}, {0, 0, box_.z_min_m}};
  const Vec3 wall_normal[kWalls] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  const bool walls = box_.walls;
  const int first_wall = box_.x_walls ? 0 : 2;  // walls 0 and 1 are x_min and x_max
  const bool have_cone = cone_.has_value();
  Penetrometer cone = have_cone ? *cone_ : Penetrometer{};
  const double cone_h = cone.cone_height_m();
  const double tan_a = std::tan(0.5 * cone.included_angle_deg * std::numbers::pi / 180.0);
  const double seg_len = std::hypot(cone.base_radius_m, cone_h);
  const double ux = cone.base_radius_m / seg_len, uz = cone_h / seg_len;  // cone face direction (rho, zeta)
  const Vec3 cone_vel{0.0, 0.0, cone.velocity_z_m_per_s};
  const bool bonded = !bonds_.empty();
  const int nt = threads_;
  // the bodies' contact constants
  const std::size_t nb = bodies_.size(), np = parts_.size();
  std::vector<ContactConstants> body_law(nb);
  for (std::size_t b = 0; b < nb; ++b)
    body_law[b] = make_constants(body_law_[b].e_star, body_law_[b].g_star, body_law_[b].gamma, bodies_[b].interaction,
                                 params_.rolling_model);

#pragma omp parallel for num_threads(nt) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    // gather the pair and bond forces in a fixed order (a fixed particle's are not needed: it
    // does not move, and its pairs with other fixed ones are not computed)
    Vec3 f{}, t{};
    const bool fixed = kinematic_[i] == kFixed;
    if (!fixed) {
      for (std::uint32_t k = pair_begin_[i]; k < pair_begin_[i + 1]; ++k) {
        f += pair_out_[k].f;
        t += pair_out_[k].t;
      }
      for (std::uint32_t q = rev_begin_[i]; q < rev_begin_[i + 1]; ++q) {
        f += rev_out_[q].f;
        t += rev_out_[q].t;
      }
      if (bonded) {
        for (std::uint32_t q = bond_begin_[i]; q < bond_begin_[i + 1]; ++q) {
          f += bond_out_[q].f;
          t += bond_out_[q].t;
        }
      }
    }
    const Vec3 xi = x_[i], vi = v_[i], wi = w_[i];
    const double ri = radius_[i], mi = mass_[i];

    // planar walls (a fixed particle at rest keeps its wall histories)
    if (walls && !fixed) {
      for (int k = first_wall; k < kWalls; ++k) {
        const double gap = dot(xi - wall_point[k], wall_normal[k]);
        Vec3& slip = wall_slip_[kWalls * i + k];
        Vec3& roll = wall_roll_[kWalls * i + k];
        if (gap >= ri) {
          slip = roll = Vec3{};
          continue;
        }
        const Vec3 nrm = wall_normal[k];
        const double overlap = ri - gap;
        const double a = ri - overlap;
        const Vec3 vc = vi - cross(a * wi, nrm);
        const ContactForce cf = hertz_mindlin(cw, nrm, overlap, vc, wi, ri, mi, dt, slip, roll);
        f += cf.force;
        t += -a * cross(nrm, cf.tangential) + cf.rolling;
      }
    }

    // the penetrometer: nearest point of the (rho, zeta) profile apex -> base edge -> shaft top
    cone_part_[i] = 0;
    cone_f_[i] = Vec3{};
    if (have_cone) {
      const double dx = xi.x - cone.axis_x_m, dy = xi.y - cone.axis_y_m;
      const double rho = std::sqrt(dx * dx + dy * dy);
      const double zeta = xi.z - cone.apex_z_m;
      const double top = cone_h + cone.shaft_length_m;
      Vec3& slip = cone_slip_[i];
      Vec3& roll = cone_roll_[i];
      bool touching = false;
      if (rho < cone.base_radius_m + ri && zeta > -ri && zeta < top + ri) {
        // nearest point on the cone face segment
        const double s_face = std::clamp(rho * ux + zeta * uz, 0.0, seg_len);
        const double pr1 = s_face * ux, pz1 = s_face * uz;
        const double d1 = std::hypot(rho - pr1, zeta - pz1);
        // nearest point on the shaft
        const double pz2 = std::clamp(zeta, cone_h, top);
        const double d2 = std::hypot(rho - cone.base_radius_m, zeta - pz2);
        const bool tip = d1 <= d2;
        const double pr = tip ? pr1 : cone.base_radius_m, pz = tip ? pz1 : pz2;
        const double dist = tip ? d1 : d2;
        const bool inside = zeta >= 0.0 && zeta <= top && rho < (zeta < cone_h ? zeta * tan_a : cone.base_radius_m);
        const double overlap = inside ? ri + dist : ri - dist;
        if (overlap > 0.0) {
          touching = true;
          // the normal in the (rho, zeta) plane, then in space
          double nr, nz;
          if (dist > 1e-12) {
            nr = (rho - pr) / dist;
            nz = (zeta - pz) / dist;
            if (inside) {
              nr = -nr;
              nz = -nz;
            }
          } else {  // on the surface: its outward normal
            nr = tip ? uz : 1.0;
            nz = tip ? -ux : 0.0;
          }
          const double ex = rho > 1e-12 ? dx / rho : 1.0, ey = rho > 1e-12 ? dy / rho : 0.0;
          const Vec3 nrm{nr * ex, nr * ey, nz};
          const double a = ri - overlap;
          const Vec3 vc = vi - cross(a * wi, nrm) - cone_vel;
          const ContactForce cf = hertz_mindlin(cw, nrm, overlap, vc, wi, ri, mi, dt, slip, roll);
          f += cf.force;
          t += -a * cross(nrm, cf.tangential) + cf.rolling;
          cone_f_[i] = cf.force;
          cone_part_[i] = tip ? 1 : 2;
        }
      }
      if (!touching) slip = roll = Vec3{};
    }

    // rigid bodies: culled by a box around each body, then around each part, then by the part's
    // slab and radius in its own frame; only then the exact closest-point contact
    if (nb != 0) {
      const auto inside = [&](Vec3 lo, Vec3 hi) {
        return xi.x > lo.x && xi.x < hi.x && xi.y > lo.y && xi.y < hi.y && xi.z > lo.z && xi.z < hi.z;
      };
      bool near = body_near_[i] != 0;  // touched something last time: its histories may need a reset
      for (std::size_t b = 0; b < nb && !near; ++b) near = inside(body_frame_[b].lo, body_frame_[b].hi);
      if (near) {
        bool touching = false;
        for (std::size_t b = 0; b < nb; ++b) {
          const bool in_body = inside(body_frame_[b].lo, body_frame_[b].hi);
          const shapes::Pose& pose = body_pose_[b];
          const shapes::Motion& motion = body_motion_[b];
          SideOut out{};
          for (std::uint32_t p = part_begin_[b]; p < part_begin_[b + 1]; ++p) {
            const std::size_t k = i * np + p;
            const BodyPart& part = parts_[p];
            const PartFrame& pf = part_frame_[p];
            std::optional<shapes::ShapeContact> c;
            if (in_body && inside(pf.lo, pf.hi)) {
              const Vec3 local = pf.pose.rotation.apply_inverse(xi - pf.pose.position);
              const double reach = pf.radial + ri;
              if (std::abs(local.z) < pf.half_z + ri && local.x * local.x + local.y * local.y < reach * reach)
                switch (part.kind) {
                  case BodyPart::Kind::disc: c = shapes::contact(part.disc, pf.pose, xi, ri); break;
                  case BodyPart::Kind::cylinder: c = shapes::contact(part.cylinder, pf.pose, xi, ri); break;
                  case BodyPart::Kind::wedge: c = shapes::contact(part.wedge, pf.pose, xi, ri); break;
                }
            }
            Vec3& slip = body_slip_[k];
            Vec3& roll = body_roll_[k];
            if (!c) {
              if (body_touch_[k]) {  // the contact just ended: forget its history
                body_touch_[k] = 0;
                slip = roll = Vec3{};
              }
              continue;
            }
            body_touch_[k] = 1;
            touching = true;
            // the particle's surface point against the body's point there; rolling against the
            // body's spin
            const Vec3 nrm = c->normal;
            const double a = ri - c->overlap_m;
            const Vec3 vc = vi - cross(a * wi, nrm) - motion.point_velocity(pose, c->point);
            const Vec3 wrel = wi - motion.angular_velocity_rad_per_s;
            const double r_eff = body_effective_radius(part, c->feature, ri);
            const ContactForce cf =
                hertz_mindlin(body_law[b], nrm, c->overlap_m, vc, wrel, r_eff, mi, dt, slip, roll);
            out.f += cf.force;
            out.t += -a * cross(nrm, cf.tangential) + cf.rolling;
          }
          body_out_[i * nb + b] = out;
          f += out.f;
          t += out.t;
        }
        body_near_[i] = touching ? 1 : 0;
      }
    }

    f.z -= mi * g;
    f_[i] = f;
    t_[i] = t;
    // second half kick
    if (!kinematic_[i]) {
      v_[i] += (0.5 * dt * inv_mass_[i]) * f;
      w_[i] += (0.5 * dt * inv_inertia_[i]) * t;
    }
  }

  // the penetrometer's force, summed in particle order
  PenetrometerForce total{};
  if (have_cone) {
    for (std::size_t i = 0; i < n; ++i) {
      if (cone_part_[i] == 1) {
        total.tip_N -= cone_f_[i];
        ++total.tip_contacts;
      } else if (cone_part_[i] == 2) {
        total.shaft_N -= cone_f_[i];
        ++total.shaft_contacts;
      }
    }
  }
  cone_force_ = total;
  sum_body_forces();
}

void Engine::compute_forces() {
  const std::size_t n = radius_.size();
  if (!lists_valid_ || x_at_rebuild_.size() != n || half_skin_.size() != n) {
    rebuild_neighbours();
  } else {
    // valid while every particle is within its own half skin of where the lists were made: a pair
    // then came closer by at most h_i + h_j, the margin it was listed with
    int moved_out = 0;
    const int nt = threads_;
#pragma omp parallel for num_threads(nt) schedule(static) reduction(max : moved_out)
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = x_[i] - x_at_rebuild_[i];
      if (dot(d, d) > half_skin_[i] * half_skin_[i]) moved_out = 1;
    }
    if (moved_out) rebuild_neighbours();
  }
  pair_forces();
  bond_forces();
  prepare_body_frames();
  particle_forces_and_kick();
  forces_ready_ = true;
}

void Engine::step(std::uint64_t nsteps) {
  const std::size_t n = radius_.size();
  const double dt = params_.time_step_s;
  if (!forces_ready_) {
    // forces of the current state, so the first half kick uses them (no kick applied)
    std::vector<Vec3> v0 = v_, w0 = w_;
    compute_forces();
    v_ = std::move(v0);
    w_ = std::move(w0);
  }
  const int nt = threads_;
  for (std::uint64_t s = 0; s < nsteps; ++s) {
#pragma omp parallel for num_threads(nt) schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!kinematic_[i]) {
        v_[i] += (0.5 * dt * inv_mass_[i]) * f_[i];
        w_[i] += (0.5 * dt * inv_inertia_[i]) * t_[i];
      }
      x_[i] += dt * v_[i];
    }
    if (cone_) cone_->apex_z_m += dt * cone_->velocity_z_m_per_s;
    // bodies: where the caller put them for this step's end, else moved on at their motion
    for (std::size_t b = 0; b < bodies_.size(); ++b) {
      if (body_state_set_[b])
        body_state_set_[b] = 0;
      else
        body_pose_[b] = shapes::advance(body_pose_[b], body_motion_[b], dt);
    }
    time_s_ += dt;
    compute_forces();
    ++counters_.steps;
  }
}

// ---- diagnostics ---------------------------------------------------------------------------

double Engine::kinetic_energy_J() const {
  double e = 0.0;
  for (std::size_t i = 0; i < radius_.size(); ++i) {
    if (kinematic_[i]) continue;
    e += 0.5 * mass_[i] * dot(v_[i], v_[i]) + 0.5 * 0.4 * mass_[i] * radius_[i] * radius_[i] * dot(w_[i], w_[i]);
  }
  return e;
}

double Engine::top_m() const {
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < radius_.size(); ++i) top = std::max(top, x_[i].z + radius_[i]);
  return top;
}

std::vector<ContactReport> Engine::contacts() const {
  std::vector<ContactReport> out;
  for (std::size_t i = 0; i + 1 < pair_begin_.size(); ++i)
    for (std::uint32_t k = pair_begin_[i]; k < pair_begin_[i + 1]; ++k) {
      const std::uint32_t j = pair_j_[k];
      if (kinematic_[i] == kFixed && kinematic_[j] == kFixed) continue;  // passed over, as in pair_forces
      const Vec3 d = x_[i] - x_[j];
      const double overlap = radius_[i] + radius_[j] - norm(d);
      if (overlap <= 0.0) continue;
      const Vec3 nrm = (1.0 / norm(d)) * d;
      const Vec3 f = pair_out_[k].f;
      const double fn = dot(f, nrm);
      ContactReport r;
      r.i = static_cast<std::uint32_t>(i);
      r.j = j;
      r.overlap_m = overlap;
      r.normal_force_N = fn;
      r.tangential_force_N = norm(f - fn * nrm);
      r.rolling_torque_N_m = norm(pair_roll_[k]);
      out.push_back(r);
    }
  return out;
}

std::vector<BondReport> Engine::bonds() const {
  std::vector<BondReport> out;
  out.reserve(bonds_.size());
  for (const auto& b : bonds_)
  {
    const double rb = bond_radius_m(b.i, b.j);
    out.push_back({b.i, b.j, b.broken != 0, b.fn, norm(b.ft), std::numbers::pi * rb * rb});
  }
  return out;
}

// ---- checkpoint ----------------------------------------------------------------------------

void Engine::save(std::ostream& out) const {
  write_pod(out, kStateMagic);
  write_pod(out, kStateVersion);
  write_pod(out, params_);
  write_pod(out, box_);
  write_pod(out, time_s_);
  write_pod(out, counters_);
  const std::uint8_t has_cone = cone_.has_value();
  write_pod(out, has_cone);
  if (cone_) write_pod(out, *cone_);
  write_vec(out, x_);
  write_vec(out, v_);
  write_vec(out, w_);
  write_vec(out, f_);
  write_vec(out, t_);
  write_vec(out, radius_);
  write_vec(out, kinematic_);
  write_vec(out, inv_mass_);
  write_vec(out, inv_inertia_);
  write_vec(out, x_at_rebuild_);
  write_vec(out, half_skin_);
  write_vec(out, pair_begin_);
  write_vec(out, pair_j_);
  write_vec(out, pair_slip_);
  write_vec(out, pair_roll_);
  write_vec(out, wall_slip_);
  write_vec(out, wall_roll_);
  write_vec(out, cone_slip_);
  write_vec(out, cone_roll_);
  {
    // as write_vec would write a vector of StoredBond, 4096 at a time (no second copy of them all)
    const std::uint64_t count = bonds_.size();
    write_pod(out, count);
    std::vector<StoredBond> chunk(4096);
    for (std::size_t first = 0; first < bonds_.size(); first += chunk.size()) {
      const std::size_t m = std::min(chunk.size(), bonds_.size() - first);
      std::memset(static_cast<void*>(chunk.data()), 0, m * sizeof(StoredBond));
      for (std::size_t k = 0; k < m; ++k) {
        const Bond& b = bonds_[first + k];
        StoredBond& o = chunk[k];
        o.i = b.i;
        o.j = b.j;
        o.radius_m = bond_radius_m(b.i, b.j);
        o.fn = b.fn;
        o.mn = b.mn;
        o.ft = b.ft;
        o.mt = b.mt;
        o.broken = b.broken != 0;
      }
      out.write(reinterpret_cast<const char*>(chunk.data()), static_cast<std::streamsize>(m * sizeof(StoredBond)));
    }
  }
  const std::uint8_t valid = lists_valid_;
  write_pod(out, valid);
  write_pod(out, cone_force_);
  const std::uint8_t ready = forces_ready_;
  write_pod(out, ready);
  // bodies: definitions, states, loads, and the per particle x part histories
  const std::uint64_t nb = bodies_.size();
  write_pod(out, nb);
  for (const RigidBody& b : bodies_) {
    write_vec(out, b.parts);
    write_pod(out, b.material);
    write_pod(out, b.interaction);
  }
  write_vec(out, body_pose_);
  write_vec(out, body_motion_);
  write_vec(out, body_state_set_);
  write_vec(out, body_force_);
  write_vec(out, body_slip_);
  write_vec(out, body_roll_);
  write_vec(out, body_touch_);
  write_vec(out, body_near_);
  write_vec(out, body_out_);
  if (!out) throw std::runtime_error("checkpoint: write failed");
}

Engine Engine::load(std::istream& in, int threads) {
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  read_pod(in, magic);
  read_pod(in, version);
  // version 3 (before the per-particle skins) is read too: its lists were made with every half skin
  // at the base value, which is what it then gets
  if (magic != kStateMagic || version < 3 || version > kStateVersion)
    throw std::runtime_error("checkpoint: not an ntsu DEM state (or another version)");
  DemParams params;
  Box box;
  if (version >= 5) {
    read_pod(in, params);
  } else {
    // before version 5 the parameters ended where the rolling model begins (EPSD2, the default)
    static_assert(std::is_standard_layout_v<DemParams>);
    in.read(reinterpret_cast<char*>(&params), static_cast<std::streamsize>(offsetof(DemParams, rolling_model)));
    if (!in) throw std::runtime_error("checkpoint: truncated state");
    params.rolling_model = RollingModel::epsd2;
  }
  read_pod(in, box);
  Engine e(params, box, threads);
  read_pod(in, e.time_s_);
  read_pod(in, e.counters_);
  std::uint8_t has_cone = 0;
  read_pod(in, has_cone);
  if (has_cone) {
    Penetrometer p;
    read_pod(in, p);
    e.cone_ = p;
  }
  read_vec(in, e.x_);
  read_vec(in, e.v_);
  read_vec(in, e.w_);
  read_vec(in, e.f_);
  read_vec(in, e.t_);
  read_vec(in, e.radius_);
  read_vec(in, e.kinematic_);
  read_vec(in, e.inv_mass_);
  read_vec(in, e.inv_inertia_);
  read_vec(in, e.x_at_rebuild_);
  if (version >= 4) {
    read_vec(in, e.half_skin_);
  } else {
    e.half_skin_.assign(e.x_at_rebuild_.size(), 0.5 * e.skin_m_);
  }
  read_vec(in, e.pair_begin_);
  read_vec(in, e.pair_j_);
  read_vec(in, e.pair_slip_);
  read_vec(in, e.pair_roll_);
  read_vec(in, e.wall_slip_);
  read_vec(in, e.wall_roll_);
  read_vec(in, e.cone_slip_);
  read_vec(in, e.cone_roll_);
  // the bonds, 4096 records at a time into the engine's layout: their indices in range (i < j < n),
  // and each disc radius the one made from its two particles' radii
  std::vector<Bond> bonds;
  {
    std::uint64_t count = 0;
    read_pod(in, count);
    std::vector<StoredBond> chunk;
    while (bonds.size() < count) {
      read_n(in, chunk, std::min<std::uint64_t>(4096, count - bonds.size()));
      for (const StoredBond& o : chunk) {
        if (!(o.i < o.j && o.j < e.radius_.size()) || o.radius_m != e.bond_radius_m(o.i, o.j))
          throw std::runtime_error("checkpoint: inconsistent engine state (bonds)");
        Bond b;
        b.i = o.i;
        b.j = o.j & kBondIndexMask;
        b.broken = o.broken ? 1u : 0u;
        b.fn = o.fn;
        b.mn = o.mn;
        b.ft = o.ft;
        b.mt = o.mt;
        bonds.push_back(b);
      }
    }
  }
  std::uint8_t valid = 0;
  read_pod(in, valid);
  read_pod(in, e.cone_force_);
  std::uint8_t ready = 0;
  read_pod(in, ready);
  std::uint64_t nb = 0;
  read_pod(in, nb);
  if (nb > (1u << 20)) throw std::runtime_error("checkpoint: corrupt state");
  for (std::uint64_t b = 0; b < nb; ++b) {
    RigidBody body;
    read_vec(in, body.parts);
    read_pod(in, body.material);
    read_pod(in, body.interaction);
    if (body.parts.empty()) throw std::runtime_error("checkpoint: corrupt state");
    e.append_body(body, {}, {});
  }
  read_vec(in, e.body_pose_);
  read_vec(in, e.body_motion_);
  read_vec(in, e.body_state_set_);
  read_vec(in, e.body_force_);
  read_vec(in, e.body_slip_);
  read_vec(in, e.body_roll_);
  read_vec(in, e.body_touch_);
  read_vec(in, e.body_near_);
  read_vec(in, e.body_out_);
  const std::size_t n = e.radius_.size(), np = e.parts_.size();
  if (e.x_.size() != n || e.v_.size() != n || e.wall_slip_.size() != kWalls * n || e.cone_slip_.size() != n ||
      e.body_pose_.size() != nb || e.body_motion_.size() != nb || e.body_state_set_.size() != nb ||
      e.body_force_.size() != nb || e.body_slip_.size() != n * np || e.body_roll_.size() != n * np ||
      e.body_touch_.size() != n * np || e.body_near_.size() != n || e.body_out_.size() != n * nb ||
      e.w_.size() != n || e.f_.size() != n || e.t_.size() != n || e.kinematic_.size() != n || e.inv_mass_.size() != n ||
      e.inv_inertia_.size() != n || e.wall_roll_.size() != kWalls * n || e.cone_roll_.size() != n)
    throw std::runtime_error("checkpoint: inconsistent engine state");
  // the indices into the particles, before they index anything: the neighbour lists (empty, or a CSR of
  // n + 1 offsets over pair_j_) and the bonds (i < j < n)
  const auto& pb = e.pair_begin_;
  bool lists_ok = pb.empty() ? e.pair_j_.empty() && valid == 0 : pb.size() == n + 1 && pb.front() == 0 && pb.back() == e.pair_j_.size();
  for (std::size_t i = 0; lists_ok && i < n && !pb.empty(); ++i) lists_ok = pb[i] <= pb[i + 1];
  for (std::size_t k = 0; lists_ok && k < e.pair_j_.size(); ++k) lists_ok = e.pair_j_[k] < n;
  if (!lists_ok || e.pair_slip_.size() != e.pair_j_.size() || e.pair_roll_.size() != e.pair_j_.size() ||
      e.half_skin_.size() != e.x_at_rebuild_.size())
    throw std::runtime_error("checkpoint: inconsistent engine state (neighbour lists)");
  e.forces_ready_ = ready != 0;
  e.max_radius_m_ = e.radius_.empty() ? 0.0 : *std::max_element(e.radius_.begin(), e.radius_.end());
  e.mass_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    e.mass_[i] = sphere_mass(params.soil.density_kg_per_m3, e.radius_[i]);
  e.cone_f_.assign(n, Vec3{});
  e.cone_part_.assign(n, 0);
  // rebuild the derived indices (reverse pair index, bond index, grid) exactly as before
  if (!bonds.empty()) {
    const auto formed = e.counters_.bonds_formed;
    e.bonds_ = std::move(bonds);
    e.index_bonds();  // the per-particle index only (form_bonds would look for new pairs)
    e.counters_.bonds_formed = formed;
  }
  e.index_reverse_pairs();
  // before version 6 the lists left out the pairs of two fixed particles, which a particle freed
  // later needs: they are made again at the next step (a rebuild changes no force)
  e.lists_valid_ = valid != 0 && version >= 6;
  return e;
}

}  // namespace ntsu::soil_surrogate::dem
