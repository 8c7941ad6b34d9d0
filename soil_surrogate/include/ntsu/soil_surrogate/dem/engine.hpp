#pragma once
/// The mini-DEM engine: spheres in a box with planar walls, an analytic rigid penetrometer (cone
/// on a shaft) and rigid bodies made of analytic shapes (discs, cylinders; shapes.hpp) that the
/// caller moves, Hertz-Mindlin contacts with rolling friction, parallel bonds (see params.hpp for
/// the laws). Velocity-Verlet at a fixed step; Verlet neighbour lists from a cell grid, rebuilt when
/// a particle has moved its own half skin (about 32 steps of its speed at the last rebuild; a fast
/// particle's partners are searched two cells out); OpenMP threads.
///
/// Deterministic whatever the thread count: every pair writes its own force, torque and history,
/// and each particle sums the pairs it belongs to in a fixed order; the loads on the penetrometer
/// and on the bodies are summed over the particles in index order.
///
/// Rigid bodies (MODEL.md section 8), kept apart the LIGGGHTS way: the shape (shapes::Disc,
/// shapes::Cylinder, exact closest-point contact), the motion (prescribed by the caller,
/// set_body_state, or advanced at constant shapes::Motion) and the contact law (the engine's
/// Hertz-Mindlin with the body's material and interaction). Each particle x body part has its own
/// contact history, reset when that contact ends. Effective radius R* per feature: r on a flat face
/// (disc face, cylinder end face) and on a sharp cylinder rim, r R / (r + R) on a cylinder's curved
/// surface, r h / (r + h) on a disc's rounded rim (h its half-thickness); m* = the particle's mass
/// (the body is infinitely heavy).

#include <array>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <utility>
#include <vector>

#include "ntsu/soil_surrogate/dem/params.hpp"
#include "ntsu/soil_surrogate/dem/shapes.hpp"
#include "ntsu/soil_surrogate/dem/vec3.hpp"

namespace ntsu::soil_surrogate::dem {

/// The bin: walls on x_min, x_max, y_min, y_max and z_min (the top is open); `walls` false gives
/// free space (the bounds then only size the cell grid). Particles outside the bounds (above the
/// top, or beyond x_min / x_max without x walls) fall into the grid's edge cells.
struct Box {
  double x_min_m = -0.15, x_max_m = 0.15;
  double y_min_m = -0.15, y_max_m = 0.15;
  double z_min_m = 0.0, z_max_m = 0.6;
  bool walls = true;
  bool x_walls = true;  ///< false: no walls at x_min and x_max (a moving patch); the others stay (when walls is true)
};

/// One analytic part of a rigid body: a disc, a cylinder or a wedge (the field that `kind` names),
/// placed in the body frame.
struct BodyPart {
  enum class Kind : std::uint8_t { disc, cylinder, wedge };
  Kind kind = Kind::disc;
  shapes::Disc disc{};
  shapes::Cylinder cylinder{};
  shapes::Wedge wedge{};
  shapes::Pose local{};  ///< the part's pose in the body frame
};

/// A rigid body that the caller moves (prescribed motion): its parts and what it is made of.
struct RigidBody {
  std::vector<BodyPart> parts;
  Material material{7850.0, 7.78e10, 0.3};  ///< steel by default; rubber for tyres
  Interaction interaction{0.5, 0.5, 0.4};   ///< soil-body restitution, static and rolling friction
};

/// Force and moment of the particles on one body in the last force evaluation; moment about the
/// body's pose.position (its reference point). Summed in particle order (deterministic).
///   F = -sum_i f_i,   M = -sum_i [(c_i - x_b) x f_i + m_r,i] = -sum_i [(x_i - x_b) x f_i + t_i]
/// with f_i the body's force on particle i at contact point c_i, m_r,i the rolling torque on it and
/// t_i = (c_i - x_i) x f_i + m_r,i the body's torque on it about its centre.
struct BodyForce {
  Vec3 force_N{}, moment_N_m{};
  std::uint32_t contacts = 0;  ///< particle-part contacts
};

/// A rigid penetrometer on the vertical axis through (axis_x, axis_y): a cone of the given
/// included angle with its apex at apex_z and its base of radius base_radius_m, and above the base a
/// shaft of the same radius. It moves vertically at velocity_z_m_per_s.
struct Penetrometer {
  double axis_x_m = 0.0, axis_y_m = 0.0;
  double apex_z_m = 0.2;
  double included_angle_deg = 60.0;
  double base_radius_m = 0.012830 / 2.0;
  double shaft_length_m = 0.25;
  double velocity_z_m_per_s = -0.03;
  [[nodiscard]] double cone_height_m() const;
  [[nodiscard]] double base_area_m2() const;
};

/// Force of the particles on the penetrometer (N), split into the cone (tip) and the shaft.
struct PenetrometerForce {
  Vec3 tip_N{}, shaft_N{};
  int tip_contacts = 0, shaft_contacts = 0;
};

/// One particle-particle contact as seen by the first particle (for tests and diagnostics).
struct ContactReport {
  std::uint32_t i = 0, j = 0;
  double overlap_m = 0.0;
  double normal_force_N = 0.0;      ///< >= 0, pushes the pair apart
  double tangential_force_N = 0.0;  ///< magnitude
  double rolling_torque_N_m = 0.0;  ///< magnitude
};

struct BondReport {
  std::uint32_t i = 0, j = 0;
  bool broken = false;
  double normal_force_N = 0.0;  ///< > 0 compression, < 0 tension
  double shear_force_N = 0.0;
  double area_m2 = 0.0;
};

struct EngineCounters {
  std::uint64_t steps = 0;
  std::uint64_t neighbour_rebuilds = 0;
  std::uint64_t bonds_formed = 0;
  std::uint64_t bonds_broken = 0;
};

class Engine {
 public:
  /// Throws std::invalid_argument listing every problem of params.validate().
  Engine(const DemParams& params, const Box& box, int threads = 1);

  /// Adds a sphere at rest (before the first step or between steps); returns its index. The
  /// contact histories of the other particles are kept. Added between steps, its force until the
  /// next evaluation is its weight.
  std::uint32_t add_particle(const Vec3& position_m, double radius_m);
  /// Moves particle i at a prescribed velocity (no forces act on it; for tests and grips).
  void set_kinematic(std::uint32_t i, const Vec3& velocity_m_per_s);
  /// Sets particle i's velocity (std::logic_error for a fixed particle).
  void set_velocity(std::uint32_t i, const Vec3& velocity_m_per_s);
  void set_angular_velocity(std::uint32_t i, const Vec3& omega_rad_per_s);

  // ---- rigid bodies (prescribed motion)
  /// Adds a body (before the first step or between steps); returns its index. InputError on a bad
  /// part (a non-positive or non-finite dimension, a disc half-thickness not below its radius, a
  /// local rotation that is not orthonormal), a bad material or interaction, or no parts.
  std::size_t add_body(const RigidBody& body, const shapes::Pose& pose = {}, const shapes::Motion& motion = {});
  [[nodiscard]] std::size_t body_count() const { return bodies_.size(); }
  [[nodiscard]] const RigidBody& body(std::size_t b) const { return bodies_.at(b); }
  /// Where body b is and how it moves (velocity of pose.position, angular velocity, world frame).
  /// step() evaluates the forces at the end of each step with the body where it is then: a caller
  /// moving a body along a trajectory sets its state at t + dt before each step(1). Within one
  /// step(n) call the engine advances the pose itself between steps with shapes::advance(pose,
  /// motion, dt); so does a step whose body state was not set since the last step (step(n) is n
  /// times step(1)). InputError for a non-finite state or a rotation that is not orthonormal.
  void set_body_state(std::size_t b, const shapes::Pose& pose, const shapes::Motion& motion);
  [[nodiscard]] const shapes::Pose& body_pose(std::size_t b) const { return body_pose_.at(b); }
  [[nodiscard]] const shapes::Motion& body_motion(std::size_t b) const { return body_motion_.at(b); }
  [[nodiscard]] const BodyForce& body_force(std::size_t b) const { return body_force_.at(b); }
  /// Force of body b on particle i in the last force evaluation (action-reaction tests).
  [[nodiscard]] Vec3 body_force_on_particle(std::size_t b, std::uint32_t i) const;
  /// Torque of body b on particle i about its centre in the last force evaluation (the tangential
  /// force's lever plus the rolling torque).
  [[nodiscard]] Vec3 body_torque_on_particle(std::size_t b, std::uint32_t i) const;

  // ---- moving-patch primitives
  /// Fixes particle i at rest (kinematic, zero velocity and spin) or frees it again (at rest). A
  /// fixed particle does not move but exerts forces on the free ones (pairs, bonds) and feels the
  /// bodies'. Nothing is computed between two fixed particles (they cannot move each other: such
  /// pairs are listed but passed over as if apart, with no history; such bonds keep their state),
  /// nor between a fixed particle and the walls. Freed, a particle's first half kick is unforced
  /// (it is freed at rest, as from a bed at rest). The neighbour lists hold across a change of
  /// state: its pairs with fixed particles are listed already.
  void set_fixed(std::uint32_t i, bool fixed);
  [[nodiscard]] bool is_fixed(std::uint32_t i) const { return kinematic_.at(i) == kFixed; }
  /// Removes every particle with keep[i] == 0 (keep.size() == particle_count()), with its bonds and
  /// contact histories; the rest keep their relative order, bonds and histories (pairs, walls,
  /// bodies). Returns old index -> new index (UINT32_MAX for removed ones). The others continue as
  /// they would have with the removed ones there, but for the forces that those exerted.
  std::vector<std::uint32_t> remove_particles(const std::vector<std::uint8_t>& keep);
  /// Bonds the given pairs at zero force now (both must exist, InputError otherwise; a pair already
  /// bonded, intact or broken, or listed twice, is an error: std::logic_error). Disc radius as
  /// form_bonds gives it. Returns the count.
  std::size_t add_bonds(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& pairs);

  void set_penetrometer(const std::optional<Penetrometer>& p);
  [[nodiscard]] const std::optional<Penetrometer>& penetrometer() const { return cone_; }

  /// Replaces the bond parameters before any bond has formed (throws std::invalid_argument when
  /// they are invalid, std::logic_error once bonds exist).
  void set_bond_params(const BondParams& bond);

  /// Bonds every pair whose centre distance is below the sum of their contact radii (at zero force).
  /// Returns the number formed. Broken bonds never re-form.
  std::size_t form_bonds();

  /// Advances n steps of params().time_step_s.
  void step(std::uint64_t n = 1);

  [[nodiscard]] const DemParams& params() const { return params_; }
  [[nodiscard]] const Box& box() const { return box_; }
  [[nodiscard]] int threads() const { return threads_; }
  void set_threads(int threads);
  [[nodiscard]] double time_s() const { return time_s_; }
  [[nodiscard]] const EngineCounters& counters() const { return counters_; }
  [[nodiscard]] std::size_t particle_count() const { return radius_.size(); }
  [[nodiscard]] std::size_t active_bonds() const;

  [[nodiscard]] const std::vector<Vec3>& positions() const { return x_; }
  [[nodiscard]] const std::vector<Vec3>& velocities() const { return v_; }
  [[nodiscard]] const std::vector<Vec3>& angular_velocities() const { return w_; }
  [[nodiscard]] const std::vector<double>& radii() const { return radius_; }
  [[nodiscard]] double mass_kg(std::uint32_t i) const { return mass_[i]; }

  /// Translational plus rotational kinetic energy (J).
  [[nodiscard]] double kinetic_energy_J() const;
  /// Highest point of any particle, max(z + r) (m).
  [[nodiscard]] double top_m() const;
  /// Force on the penetrometer in the last step.
  [[nodiscard]] const PenetrometerForce& penetrometer_force() const { return cone_force_; }

  /// The touching pairs of particles, but those of two fixed ones (nothing is computed there).
  [[nodiscard]] std::vector<ContactReport> contacts() const;
  [[nodiscard]] std::vector<BondReport> bonds() const;

  /// Writes and reads the whole state (particles, histories, bonds, bodies and their states,
  /// counters) in a binary format; a restored engine continues bit-identically. load throws
  /// std::runtime_error on a bad stream.
  void save(std::ostream& out) const;
  [[nodiscard]] static Engine load(std::istream& in, int threads);

 private:
  /// Force and torque of one pair (or bond) on one of its particles, stored where that particle
  /// gathers it: its own pairs in pair order, the pairs in which it is second in a reverse slot.
  struct SideOut {
    Vec3 f, t;
  };
  /// One parallel bond, 72 bytes: its state is read and written at every step, so it holds no more
  /// than it must. Its disc radius is bond_radius_m (made from the two radii at every use, the
  /// same expression and so the same bits as when it was stored), and whether it has broken is
  /// one bit of the second index.
  struct Bond {
    std::uint32_t i = 0;
    std::uint32_t j : 31 = 0;
    std::uint32_t broken : 1 = 0;
    double fn = 0.0, mn = 0.0;
    Vec3 ft{}, mt{};
  };
  static_assert(sizeof(Bond) == 72, "a bond's state is 72 bytes");
  [[nodiscard]] double bond_radius_m(std::uint32_t i, std::uint32_t j) const {
    return params_.bond.disc_radius_factor * std::min(radius_[i], radius_[j]);
  }

  /// kinematic_ values: free, prescribed velocity (set_kinematic), fixed at rest (set_fixed).
  static constexpr std::uint8_t kFree = 0, kPrescribed = 1, kFixed = 2;

  /// A body part in the world for one force evaluation, with its culling bounds: its axis-aligned
  /// bounding box grown by the largest particle radius (tight for the thin, tilted opener discs).
  struct PartFrame {
    shapes::Pose pose;
    Vec3 lo, hi;
    double half_z = 0.0;  ///< half extent along the part axis (h or w)
    double radial = 0.0;  ///< largest distance from the axis (R)
  };
  /// The box around all of a body's part boxes.
  struct BodyFrame {
    Vec3 lo, hi;
  };
  /// Soil-body moduli and damping ratio of one body (derived from its material and interaction).
  struct BodyLaw {
    double e_star = 0.0, g_star = 0.0, gamma = 0.0;
  };

  [[nodiscard]] std::array<int, 3> cell_coords(const Vec3& p) const;
  void rebuild_neighbours();
  void index_reverse_pairs();
  void index_bonds();
  void compute_forces();
  void pair_forces();
  void bond_forces();
  void particle_forces_and_kick();
  void prepare_body_frames();
  void sum_body_forces();
  void restride_body_arrays(std::size_t old_parts, std::size_t old_bodies);
  void append_body(const RigidBody& body, const shapes::Pose& pose, const shapes::Motion& motion);

  DemParams params_;
  Box box_;
  int threads_ = 1;
  double time_s_ = 0.0;
  EngineCounters counters_{};
  std::optional<Penetrometer> cone_;
  PenetrometerForce cone_force_{};

  // derived constants
  double skin_m_ = 0.0;
  double e_ss_ = 0.0, g_ss_ = 0.0, e_sw_ = 0.0, g_sw_ = 0.0;  ///< E*, G* soil-soil, soil-steel
  double gamma_ss_ = 0.0, gamma_sw_ = 0.0;                    ///< damping ratios

  // particles
  std::vector<Vec3> x_, v_, w_, f_, t_;
  std::vector<double> radius_, mass_, inv_mass_, inv_inertia_;
  std::vector<std::uint8_t> kinematic_;
  double max_radius_m_ = 0.0;  ///< largest particle radius (culling of the body contacts)
  std::vector<Vec3> x_at_rebuild_;
  /// Per-particle half skin of the pair list (m), set at each rebuild from the particle's speed: a
  /// pair is listed within r_i + r_j + h_i + h_j, and the lists stay valid while every particle has
  /// moved less than its own h_i since (see rebuild_neighbours).
  std::vector<double> half_skin_;
  bool lists_valid_ = false;
  bool forces_ready_ = false;  ///< f_, t_ hold the forces of the current state (the first half kick needs them)

  // Verlet pair list (j > i), CSR by first particle, with per-pair history and output
  std::vector<std::uint32_t> pair_begin_, pair_j_;
  std::vector<Vec3> pair_slip_, pair_roll_;
  std::vector<SideOut> pair_out_;         ///< on the first particle, by pair
  std::vector<std::uint8_t> pair_touch_;  ///< in contact at the last pass (output and history set)
  std::vector<std::uint32_t> rev_begin_, pair_rev_slot_;  ///< CSR of the pairs in which a particle is second
  std::vector<SideOut> rev_out_;          ///< on the second particle, by reverse slot

  // walls (5 per particle) and penetrometer histories, per particle
  std::vector<Vec3> wall_slip_, wall_roll_, cone_slip_, cone_roll_;
  std::vector<Vec3> cone_f_;            ///< force of the penetrometer on each particle
  std::vector<std::uint8_t> cone_part_;  ///< 0 none, 1 tip, 2 shaft

  // rigid bodies: definitions, states, loads; parts numbered across bodies (part_begin_ by body)
  std::vector<RigidBody> bodies_;
  std::vector<shapes::Pose> body_pose_;
  std::vector<shapes::Motion> body_motion_;
  std::vector<std::uint8_t> body_state_set_;  ///< set_body_state since the last step: no advance
  std::vector<BodyForce> body_force_;
  std::vector<std::uint32_t> part_begin_{0};
  std::vector<BodyPart> parts_;                ///< all parts, by body
  std::vector<BodyLaw> body_law_;              ///< per body
  // per particle x part (i * parts + p): history and whether in contact at the last evaluation
  std::vector<Vec3> body_slip_, body_roll_;
  std::vector<std::uint8_t> body_touch_;
  std::vector<std::uint8_t> body_near_;        ///< per particle: touched some part at the last evaluation
  std::vector<SideOut> body_out_;              ///< per particle x body (i * bodies + b): force, torque on it
  std::vector<PartFrame> part_frame_;          ///< scratch of one evaluation
  std::vector<BodyFrame> body_frame_;

  // bonds, CSR of (bond, side) per particle
  std::vector<Bond> bonds_;
  std::vector<std::uint32_t> bond_begin_, bond_slot_;  ///< CSR per particle; slot of 2 * bond + side
  std::vector<SideOut> bond_out_;                      ///< by slot
  /// The intact bonds with a free end, in bond order (the others cannot change); rebuilt when the
  /// bonds or the fixed particles change.
  std::vector<std::uint32_t> moving_bonds_;
  bool moving_bonds_valid_ = false;

  // cell grid
  double cell_m_ = 0.0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::uint32_t> cell_begin_, cell_items_;

  // Scratch of rebuild_neighbours and index_reverse_pairs, kept from one rebuild to the next:
  // lists of tens of megabytes allocated afresh at every rebuild came from mmap and were faulted in
  // page by page each time. Not state (neither saved nor compared).
  std::vector<int> scratch_cell_;
  std::vector<std::uint32_t> scratch_fill_, scratch_count_, scratch_j_;
  std::vector<Vec3> scratch_slip_, scratch_roll_;
  std::vector<std::vector<std::uint32_t>> scratch_rows_;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> scratch_below_fast_;  ///< rebuild: (j, f) of the fast particles f
};

}  // namespace ntsu::soil_surrogate::dem
