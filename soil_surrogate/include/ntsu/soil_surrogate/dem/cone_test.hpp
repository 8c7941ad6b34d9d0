#pragma once
/// The virtual cone-penetrometer test (MODEL.md section 7, ASAE S313.3 cone): spheres generated on a
/// jittered lattice in the bin and settled under gravity, bonded, then a 60 deg, 12.83 mm cone on a
/// shaft pushed down at 30 mm/s. CI = vertical force on the cone / base area; depth 0 when the base
/// reaches the bed surface (the cone just submerged).
///
/// The test is a resumable state machine (settling -> penetrating -> done) so that a long run can be
/// stopped at any step boundary, saved, and continued bit-identically.

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "ntsu/soil_surrogate/dem/engine.hpp"

namespace ntsu::soil_surrogate::dem {

struct ConeTestSetup {
  Box box{};                           ///< the study's 300 x 300 x 600 mm bin
  std::uint64_t particles = 15523;     ///< the study's count
  std::uint64_t seed = 1;              ///< radii and lattice jitter
  double settle_min_s = 0.2;           ///< settle at least this long,
  double settle_max_s = 1.5;           ///< and at most this long,
  double settle_energy_fraction = 1e-6;  ///< until KE < fraction x (total weight x bed height)
  double cone_included_angle_deg = 60.0;
  double cone_base_diameter_m = 0.01283;
  double shaft_length_m = 0.25;
  double cone_speed_m_per_s = 0.03;
  double start_gap_m = 0.005;          ///< apex above the bed surface at the start
  double max_depth_m = 0.100;
  double record_interval_m = 0.00015;  ///< force averaged over this much travel per sample
  double smoothing_window_m = 0.005;   ///< the smoothed curve: mean over +- half this window

  /// Problems as "key: rule (got value)"; includes "particles: more than fit" for the bin.
  [[nodiscard]] std::vector<std::string> validate(const DemParams& p) const;
};

/// Particle count that fills `box` to `bed_height_m` at a solid fraction of 0.59 (what a settled
/// bed of these spheres reaches).
[[nodiscard]] std::uint64_t particles_for_bed_height(const DemParams& p, const Box& box, double bed_height_m);
/// Solid fraction assumed for a settled bed, and the most that any packing of spheres allows.
inline constexpr double kSettledSolidFraction = 0.59;
inline constexpr double kMaxSolidFraction = 0.64;

/// The jittered lattice on which the cone test and the bed (bed.hpp) generate their particles:
/// sites 2.2 r_max apart, layer after layer from the floor of the bin, centred in x and y, odd layers
/// shifted by half a spacing (but the last row and column), each centre jittered by up to 0.45 of
/// the gap between neighbours.
struct FillLattice {
  double spacing_m = 0.0, jitter_m = 0.0, margin_m = 0.0;
  int nx = 1, ny = 1;
  double x0_m = 0.0, y0_m = 0.0;  ///< the first site
  double z0_m = 0.0;              ///< the first layer: floor + margin
  [[nodiscard]] std::uint64_t per_layer() const;
  [[nodiscard]] std::uint64_t layers(std::uint64_t particles) const;
  /// Height of the lattice of `particles` above the floor, margin + layers x spacing (m): a bin
  /// this tall holds it.
  [[nodiscard]] double height_m(std::uint64_t particles) const;
};
[[nodiscard]] FillLattice fill_lattice(const DemParams& p, const Box& box);
/// Adds `particles` spheres at rest on the lattice, each with radius r0 x U(spread), its jitter and
/// a random velocity of up to 0.05 m/s per component, all drawn from `seed` (splitmix64).
void fill_jittered_lattice(Engine& engine, const FillLattice& lattice, std::uint64_t particles, std::uint64_t seed);

/// The settling criterion: kinetic energy below `energy_fraction` x (total weight x bed height,
/// the highest particle top above the floor but at least one radius).
struct RestCheck {
  bool at_rest = false;
  double kinetic_energy_J = 0.0;
};
[[nodiscard]] RestCheck bed_at_rest(const Engine& engine, double energy_fraction);

/// One recorded sample of the penetration.
struct ConeSample {
  double depth_m = 0.0;        ///< of the cone base below the surface (negative above it)
  double tip_force_N = 0.0;    ///< upward force on the cone, mean over the sample
  double shaft_force_N = 0.0;  ///< upward force on the shaft
};

enum class ConePhase : std::uint8_t { settling = 0, penetrating = 1, done = 2 };

class ConeTest {
 public:
  /// Generates the particles (throws std::invalid_argument on invalid parameters or set-up).
  ConeTest(const DemParams& params, const ConeTestSetup& setup, int threads);
  /// Starts from the settled, unbonded, not yet penetrated bed of another test (calibration reuses
  /// one packing for many bond parameters): bonds them with `bond` and places the cone afresh.
  ConeTest(const ConeTest& settled, const BondParams& bond);

  /// Runs at most max_steps steps (fewer when settling or the test ends). Returns the steps run.
  std::uint64_t advance(std::uint64_t max_steps);
  /// Runs settling to the end (the bed is then ready to be bonded and penetrated).
  void settle();
  [[nodiscard]] ConePhase phase() const { return phase_; }
  /// Fraction of the test's expected steps done (settling counted at its maximum length).
  [[nodiscard]] double progress() const;

  [[nodiscard]] const Engine& engine() const { return engine_; }
  [[nodiscard]] Engine& engine() { return engine_; }
  [[nodiscard]] const ConeTestSetup& setup() const { return setup_; }
  [[nodiscard]] const std::vector<ConeSample>& samples() const { return samples_; }
  [[nodiscard]] double bed_surface_m() const { return bed_surface_m_; }
  [[nodiscard]] double settle_time_s() const { return settle_time_s_; }
  [[nodiscard]] bool settled_to_rest() const { return settled_to_rest_; }
  [[nodiscard]] double settled_kinetic_energy_J() const { return settled_ke_J_; }
  [[nodiscard]] std::uint64_t bonds_formed() const { return engine_.counters().bonds_formed; }
  [[nodiscard]] double cone_base_area_m2() const;

  void save(std::ostream& out) const;
  [[nodiscard]] static ConeTest load(std::istream& in, int threads);

 private:
  ConeTest(Engine engine, const ConeTestSetup& setup);
  void finish_settling();
  double current_depth_m() const;

  Engine engine_;
  ConeTestSetup setup_;
  ConePhase phase_ = ConePhase::settling;
  double bed_surface_m_ = 0.0;
  double settle_time_s_ = 0.0;
  double settled_ke_J_ = 0.0;
  bool settled_to_rest_ = false;
  std::vector<ConeSample> samples_;
  // the sample being accumulated
  std::uint64_t acc_steps_ = 0;
  double acc_tip_ = 0.0, acc_shaft_ = 0.0, acc_depth_ = 0.0;
};

/// Bed surface as the mean over 10 x 10 mm columns (the outer 10 mm left out) of the highest
/// particle top in each (m); the bin floor when empty.
[[nodiscard]] double bed_surface_height_m(const Engine& engine);

/// The cone's base area (m^2), from which its force reads as a cone index.
[[nodiscard]] double cone_base_area_m2(const ConeTestSetup& setup);

/// Cone-index profile from the samples: raw and smoothed CI per sample (MPa), readings at 0, 25,
/// 50, 75, 100 mm from the smoothed curve, and the fluctuation of the raw signal about it.
struct ConeIndexCurve {
  std::vector<double> depth_mm, ci_MPa, ci_smoothed_MPa;
  std::vector<double> reading_depth_mm, reading_ci_MPa;
  double mean_0_100mm_MPa = 0.0;       ///< mean of the smoothed curve over 0..100 mm
  double fluctuation_cv = 0.0;         ///< std of raw / smoothed - 1 over 0..100 mm
  double fluctuation_correlation_mm = 0.0;  ///< depth lag where its autocorrelation falls to 1/e
};
[[nodiscard]] ConeIndexCurve cone_index_curve(const std::vector<ConeSample>& samples, double base_area_m2,
                                              double smoothing_window_m, double max_depth_m);

}  // namespace ntsu::soil_surrogate::dem
