#pragma once
/// The mini-DEM engine: spheres in a box with planar walls and an analytic rigid penetrometer (cone
/// on a shaft), Hertz-Mindlin contacts with rolling friction, parallel bonds (see params.hpp for the
/// laws). Velocity-Verlet at a fixed step; Verlet neighbour lists from a cell grid, rebuilt when a
/// particle has moved half the skin; OpenMP threads.
///
/// Deterministic whatever the thread count: every pair writes its own force, torque and history,
/// and each particle sums the pairs it belongs to in a fixed order.

#include <array>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <vector>

#include "ntsu/soil_surrogate/dem/params.hpp"

namespace ntsu::soil_surrogate::dem {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

/// The bin: walls on x_min, x_max, y_min, y_max and z_min (the top is open); `walls` false gives
/// free space (the bounds then only size the cell grid).
struct Box {
  double x_min_m = -0.15, x_max_m = 0.15;
  double y_min_m = -0.15, y_max_m = 0.15;
  double z_min_m = 0.0, z_max_m = 0.6;
  bool walls = true;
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

  /// Adds a sphere at rest (before the first step or between steps); returns its index.
  std::uint32_t add_particle(const Vec3& position_m, double radius_m);
  /// Moves particle i at a prescribed velocity (no forces act on it; for tests and grips).
  void set_kinematic(std::uint32_t i, const Vec3& velocity_m_per_s);
  void set_velocity(std::uint32_t i, const Vec3& velocity_m_per_s);
  void set_angular_velocity(std::uint32_t i, const Vec3& omega_rad_per_s);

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

  [[nodiscard]] std::vector<ContactReport> contacts() const;
  [[nodiscard]] std::vector<BondReport> bonds() const;

  /// Writes and reads the whole state (particles, histories, bonds, counters) in a binary format;
  /// a restored engine continues bit-identically. load throws std::runtime_error on a bad stream.
  void save(std::ostream& out) const;
  [[nodiscard]] static Engine load(std::istream& in, int threads);

 private:
  /// Force and torque of one pair (or bond) on one of its particles, stored where that particle
  /// gathers it: its own pairs in pair order, the pairs in which it is second in a reverse slot.
  struct SideOut {
    Vec3 f, t;
  };
  struct Bond {
    std::uint32_t i = 0, j = 0;
    double radius_m = 0.0;
    double fn = 0.0, mn = 0.0;
    Vec3 ft{}, mt{};
    bool broken = false;
  };

  [[nodiscard]] std::array<int, 3> cell_coords(const Vec3& p) const;
  void rebuild_neighbours();
  void index_reverse_pairs();
  void index_bonds();
  void compute_forces();
  void pair_forces();
  void bond_forces();
  void particle_forces_and_kick();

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
  std::vector<Vec3> x_at_rebuild_;
  bool lists_valid_ = false;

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

  // bonds, CSR of (bond, side) per particle
  std::vector<Bond> bonds_;
  std::vector<std::uint32_t> bond_begin_, bond_slot_;  ///< CSR per particle; slot of 2 * bond + side
  std::vector<SideOut> bond_out_;                      ///< by slot

  // cell grid
  double cell_m_ = 0.0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::uint32_t> cell_begin_, cell_items_;
};

}  // namespace ntsu::soil_surrogate::dem
