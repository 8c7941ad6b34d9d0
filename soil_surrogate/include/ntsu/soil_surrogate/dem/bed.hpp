#pragma once
/// The prepared soil bin of the co-simulation (MODEL.md section 8, "Bed"): the study's 3000 x 600 x
/// 210 mm bin of Table 2 particles, filled on the cone test's jittered lattice (cone_test.hpp),
/// settled under gravity without bonds, then bonded at zero force with a set's bond parameters.
///
/// The study's three soils came from one DEM project: one particle arrangement, only the bond
/// parameters differ. So the packing is settled once with one set of contact parameters (the
/// calibrated set's, or a parameter file's) and `finish` bonds it with any set whose contact
/// parameters are the same: the same seed and dimensions give the same positions for every set, and
/// the same bonds (the engine forms them by distance: pairs closer than their contact radii).
///
/// Particle count: what fills the bin to height_m at the settled solid fraction of 0.59
/// (particles_for_bed_height), about 1.5e5 per metre of the study's bin. The fill lattice is about
/// 1.7 times as tall as the settled bed.
///
/// BedBuilder is resumable like ConeTest's settling phase: stopped at any step boundary, saved and
/// continued bit-identically (the settling is checked every 200 steps, whatever the chunks).

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "ntsu/soil_surrogate/dem/cone_test.hpp"
#include "ntsu/soil_surrogate/dem/engine.hpp"
#include "ntsu/soil_surrogate/dem/params.hpp"

namespace ntsu::soil_surrogate::dem {

struct BedSetup {
  double length_m = 3.0, width_m = 0.6, height_m = 0.21;  ///< the bin; the settled bed fills it to about height_m
  std::uint64_t seed = 1;
  double settle_min_s = 0.2, settle_max_s = 1.5, settle_energy_fraction = 1e-6;  // as ConeTestSetup
  /// Problems as "key: rule (got value)", keys named like the CLI options (length, width, height, ...).
  [[nodiscard]] std::vector<std::string> validate(const DemParams& p) const;
  /// The bin: x in [0, length], y in [-width/2, width/2], z from 0 to the top of the fill lattice.
  [[nodiscard]] Box bin(const DemParams& p) const;
  /// The particles of the bed (particles_for_bed_height of the bin at height_m).
  [[nodiscard]] std::uint64_t particles(const DemParams& p) const;
};

/// At most this many particles in a bed (the engine indexes them with 32 bits; memory grows about
/// 1 kB per particle).
inline constexpr std::uint64_t kMaxBedParticles = 100'000'000;

/// A prepared bed: settled particles at rest, sorted by x (ties by the earlier index), and its bonds.
struct Bed {
  std::string set;       ///< "calibrated" | "scaled_1" | "scaled_2" | "file:<file name>"
  DemParams params;      ///< the set's parameters (contact and bond): what a run on this bed uses
  BedSetup setup;
  std::vector<Vec3> positions;
  std::vector<double> radii;
  std::vector<std::array<std::uint32_t, 2>> bonds;  ///< [i, j] with i < j, sorted; formed at zero force after settling with the set's bond parameters (the engine's form_bonds rule)
  double surface_m = 0.0;      ///< bed_surface_height_m() of the settled bed
  double settle_time_s = 0.0;
  bool settled_to_rest = false;
};

/// Every parameter as (key, value): the parameter file's "section.key" names, but in SI units
/// throughout ("particles.radius_m", "soil.shear_modulus_Pa", "bond.scale", "simulation.time_step_s");
/// the bed file's header records them so.
[[nodiscard]] std::vector<std::pair<std::string, double>> param_values(const DemParams& p);
/// Sets the parameter named `key` (as param_values names it); false for an unknown key.
bool set_param_value(DemParams& p, const std::string& key, double value);

/// The keys (param_values's) in which two parameter sets differ, contact and bond; empty when they
/// are the same.
[[nodiscard]] std::vector<std::string> differing_param_keys(const DemParams& a, const DemParams& b);
/// The same, for everything but the bond parameters: sets that may share one packing differ in none.
[[nodiscard]] std::vector<std::string> differing_contact_keys(const DemParams& a, const DemParams& b);

class BedBuilder {  // resumable, like ConeTest's settling phase
 public:
  BedBuilder(const DemParams& packing, const BedSetup& setup, int threads);  // InputError on invalid
  std::uint64_t advance(std::uint64_t max_steps);  ///< steps run (stops when settled)
  [[nodiscard]] bool settled() const;
  [[nodiscard]] double progress() const;  ///< 0..1 (settling counted at its maximum)
  [[nodiscard]] const Engine& engine() const;
  [[nodiscard]] const BedSetup& setup() const { return setup_; }
  /// The packing's parameters (contact and bond; no bond forms while settling).
  [[nodiscard]] const DemParams& packing_params() const { return engine_.params(); }
  /// The bed bonded with the set's parameters (requires settled()). InputError when the set's
  /// contact parameters differ from the packing's (naming the keys) or its bonds are unstable at the
  /// time step.
  [[nodiscard]] Bed finish(const std::string& set, const DemParams& set_params) const;
  void save(std::ostream& out) const;
  [[nodiscard]] static BedBuilder load(std::istream& in, int threads);

 private:
  BedBuilder(Engine engine, const BedSetup& setup);

  Engine engine_;
  BedSetup setup_;
  bool settled_ = false;
  bool settled_to_rest_ = false;
  double settle_time_s_ = 0.0;
};

}  // namespace ntsu::soil_surrogate::dem
