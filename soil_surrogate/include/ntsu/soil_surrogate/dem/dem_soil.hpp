#pragma once
/// The full DEM mode's soil (MODEL.md section 8): the row unit's soil-engaging bodies as rigid
/// shapes in a bonded particle bed, advanced by the run pipeline once per coupling interval along
/// the trajectory the multibody side has just integrated (serial staggered coupling).
///
/// The seam's planar frame (x forward, y up, moments about z = x cross y) is mapped to the engine's
/// (x forward, y lateral to the left, z up) here and nowhere else:
///   engine x = model x + x_offset,  engine y = 0 on the unit's mid-plane,  engine z = model y + surface,
///   a model moment about z is minus the engine's moment about y.
/// `surface` is the prepared bed's mean surface height: the model's nominal surface y = 0.
///
/// Bodies in the engine: the opener's two discs (one body each, so that each spins about its own
/// tilted axle; both with their origin at the opener bottom, the seam's reference point), the
/// gauge-wheel pair (two cylinders on one axle) and the press wheel. Rolling is prescribed (the
/// seam's -v/r) or driven by the particle torques (the unit card's [dem] rolling key).
///
/// Moving patch (the default): only the particles in a window around the unit move. Ahead of it a
/// fixed buffer of undisturbed soil, placed from the bed file (tiled along x when the run travels
/// past the bed's end), stands in for the rest of the bin; behind it a fixed buffer holds the
/// disturbed soil, and soil beyond that is retired. Placing soil adds the bed's bonds between the
/// placed particles and their fixed neighbours. `patch_length_m == 0` runs the whole bed instead
/// (the run must then fit in it; the bin's end walls stand).

#include <algorithm>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <unordered_map>
#include <array>
#include <span>
#include <vector>

#include "ntsu/model/soil_interface.hpp"
#include "ntsu/model/unit_params.hpp"
#include "ntsu/soil_surrogate/dem/bed.hpp"
#include "ntsu/soil_surrogate/dem/engine.hpp"

namespace ntsu::soil_surrogate::dem {

struct DemSoilSettings {
  double coupling_interval_s = 1e-3;  ///< the study's RecurDyn step
  double dem_step_s = 5e-5;           ///< 20 DEM steps per interval
  /// Window length along x (m); unset: the bodies' extent plus 0.10 m ahead and 0.10 m behind;
  /// 0: the whole bed.
  std::optional<double> patch_length_m;
  /// The window's moving core across the travel and in depth (opt-in): within it the particles
  /// move, beyond it they stay fixed (far soil that the bodies barely move). Width (m) of the moving
  /// band, centred on the unit's mid-plane, and depth (m) of the moving layer below the bed's
  /// surface; unset, or the bed's width or height (or more): all of it (the default, since a
  /// narrower core changes the loads measurably; see the README). Not with patch_length_m == 0.
  std::optional<double> patch_width_m;
  std::optional<double> patch_depth_m;
  int threads = 1;
  double velocity_m_per_s = 1.94;  ///< of the run (sizes the grid and checks that a whole-bed run fits)
  double duration_s = 2.5;
  /// The wheels' tyres, when the unit card makes them rubber (Table 4 of the study).
  Material rubber{1130.0, 7.966e5, 0.475};
  Interaction soil_rubber{0.55, 0.88, 0.18};
};

/// The largest DEM step the engine accepts for these parameters (s), and why ("Rayleigh" or "bond").
struct StepLimit {
  double step_s = 0.0;
  std::string reason;
};
[[nodiscard]] StepLimit dem_step_limit(const DemParams& params);

/// Every problem of the settings for this bed and unit, naming the option (--dem-step,
/// --coupling-interval, --patch-length, --threads) and its allowed range.
[[nodiscard]] std::vector<std::string> validate(const DemSoilSettings& s, const Bed& bed,
                                                const model::UnitParams& unit, const model::BodyStates& at_start);

/// Counters of a DEM-mode run (for the summary and the benchmark).
struct DemSoilCounters {
  std::uint64_t dem_steps = 0;
  std::uint64_t particle_steps = 0;     ///< sum over steps of the particles in the engine
  std::uint64_t particles_placed = 0;   ///< from the bed, over the run
  std::uint64_t particles_retired = 0;
  std::uint64_t max_particles = 0;      ///< most in the engine at once
  std::uint64_t moving_particle_steps = 0;  ///< the same sum over the free (moving) particles only
  std::uint64_t max_moving_particles = 0;   ///< most free at once
  std::uint64_t bonds_broken = 0;
};

class DemSoil final : public model::StatefulSoil {
 public:
  /// `bed` must outlive the soil. The terrain is known at once (highest_surface_m() places the
  /// dropped unit); start() then places the unit, given its bodies at t = 0, over the bed's start
  /// and fills the patch. Throws InputError listing validate()'s problems.
  DemSoil(const Bed& bed, const model::UnitParams& unit, const DemSoilSettings& settings);
  void start(const model::BodyStates& at_start);

  // Terrain: the bed's surface along the unit's mid-plane, relative to its mean (tiled along x).
  [[nodiscard]] double surface_height_m(double x_m) const override;
  [[nodiscard]] double surface_slope(double x_m) const override;
  [[nodiscard]] double highest_surface_m() const override { return highest_m_; }

  [[nodiscard]] double coupling_interval_s() const override { return settings_.coupling_interval_s; }
  [[nodiscard]] std::size_t path_points() const override { return steps_per_interval_; }
  model::BodyLoads advance(double t0, double t1, std::span<const model::BodyStates> path) override;

  [[nodiscard]] const Engine& engine() const { return *engine_; }
  [[nodiscard]] const DemSoilCounters& counters() const { return counters_; }
  [[nodiscard]] bool whole_bed() const { return whole_bed_; }
  [[nodiscard]] double patch_length_m() const { return patch_length_m_; }
  /// The moving core's width and depth below the surface (m; the bed's, for a whole bed).
  [[nodiscard]] double patch_width_m() const { return 2.0 * half_width_m_; }
  [[nodiscard]] double patch_depth_m() const { return std::min(surface_m_ - core_floor_m_, surface_m_); }
  [[nodiscard]] const DemSoilSettings& settings() const { return settings_; }
  /// How many copies of the bed the run has drawn soil from (1: the bed itself).
  [[nodiscard]] std::uint64_t bed_tiles_used() const { return next_tile_ + (next_index_ > 0 ? 1 : 0); }
  /// Engine x of the model's x = 0.
  [[nodiscard]] double x_offset_m() const { return x_offset_m_; }

  /// ParaView snapshot of the bodies (triangulated surfaces), in engine coordinates.
  [[nodiscard]] std::string bodies_vtk(const std::string& title) const;

  /// The soil's whole state (engine, patch, spins, counters); load() continues bit-identically
  /// on the same bed, unit and settings (the caller checks that they are the same).
  void save(std::ostream& out) const;
  void load(std::istream& in);

 private:
  struct BodySlot {
    std::size_t engine_body = 0;   ///< index in the engine
    model::SoilBody seam_body{};   ///< whose load it adds to
    Vec3 centre_from_origin{};     ///< spin centre (disc centre; axle centre for wheels) from the body origin, engine axes
    Vec3 spin_axis{0.0, 1.0, 0.0};  ///< unit, engine axes; the rolling sense is +
    double radius_m = 0.0;         ///< rolling radius
    double spin_inertia_kg_m2 = 0.0;
    bool spins = true;             ///< false: fixed to the frame (the opener's boot)
  };

  void build_bodies(const model::UnitParams& unit);
  void set_bodies(const model::BodyStates& states);
  void update_patch(const model::BodyStates& states);
  void place_until(double x_engine_m);
  void retire_behind(double x_engine_m);
  [[nodiscard]] double body_front_m(const model::BodyStates& s) const;  ///< engine x
  [[nodiscard]] double body_rear_m(const model::BodyStates& s) const;
  void make_surface_profile();
  [[nodiscard]] double profile_at(double x_model_m) const;

  const Bed& bed_;
  DemSoilSettings settings_;
  std::size_t steps_per_interval_ = 20;
  bool whole_bed_ = false;
  bool driven_ = false;
  double patch_length_m_ = 0.0;
  double half_width_m_ = 0.0;     ///< the moving band's half width (engine y)
  double core_floor_m_ = 0.0;     ///< engine z below which particles stay fixed
  std::uint64_t moving_ = 0;      ///< free particles now (zone 1)
  double ahead_m_ = 0.10, behind_m_ = 0.10, buffer_m_ = 0.0, slab_m_ = 0.05;
  double x_offset_m_ = 0.0;    ///< engine x = model x + x_offset
  double surface_m_ = 0.0;     ///< engine z of the model's y = 0
  std::vector<BodySlot> slots_;
  std::array<double, model::kSoilBodies> extent_front_{}, extent_rear_{};  ///< from each reference point, x
  std::array<bool, model::kSoilBodies> present_{};
  std::optional<Engine> engine_;
  model::UnitParams unit_;

  // patch state
  std::vector<std::uint64_t> identity_;   ///< per engine particle: tile * bed size + bed index
  std::vector<std::uint8_t> zone_;        ///< per engine particle: 0 fixed ahead (or beside or below the core), 1 moving, 2 fixed behind
  std::uint64_t next_tile_ = 0, next_index_ = 0;  ///< the next bed particle to place
  double placed_to_m_ = 0.0;              ///< engine x up to which soil has been placed
  std::vector<std::uint32_t> bonds_below_begin_, bonds_below_;  ///< CSR: bed partners i < j of each j
  std::unordered_map<std::uint64_t, std::uint32_t> engine_of_;  ///< identity -> engine index
  double retired_to_m_ = 0.0;             ///< engine x behind which soil has been retired
  std::vector<double> spin_rad_per_s_;    ///< per slot (driven rolling)
  mutable DemSoilCounters counters_{};

  // the surface profile along the mid-plane, one value per bin of the bed (relative to surface_m_)
  double profile_bin_m_ = 0.01;
  std::vector<double> profile_m_;
  double highest_m_ = 0.0;
};

}  // namespace ntsu::soil_surrogate::dem
