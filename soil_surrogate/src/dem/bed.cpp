#include "ntsu/soil_surrogate/dem/bed.hpp"

#include <algorithm>
#include <cmath>
#include <istream>
#include <numeric>
#include <ostream>
#include <stdexcept>

#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"

#include "binary_io.hpp"
#include "text.hpp"

namespace ntsu::soil_surrogate::dem {
namespace {

const auto num = detail::message_number;
using detail::read_pod;
using detail::write_pod;

constexpr std::uint64_t kBuilderMagic = 0x6e7473752d626564ULL;  // "ntsu-bed"
constexpr std::uint32_t kBuilderVersion = 1;
constexpr std::uint64_t kCheckEvery = 200;  ///< steps between settling checks (as the cone test)

/// Every parameter by key, in one table: a getter returning a reference into the struct.
struct ParamEntry {
  const char* key;
  double& (*ref)(DemParams&);
  bool bond;
};
#define NTSU_PARAM(key, member, bond) ParamEntry{key, [](DemParams& p) -> double& { return p.member; }, bond}
const ParamEntry kParams[] = {
    NTSU_PARAM("particles.radius_m", particle_radius_m, false),
    NTSU_PARAM("particles.contact_radius_m", contact_radius_m, false),
    NTSU_PARAM("particles.radius_spread_min_factor", radius_spread_min_factor, false),
    NTSU_PARAM("particles.radius_spread_max_factor", radius_spread_max_factor, false),
    NTSU_PARAM("soil.density_kg_per_m3", soil.density_kg_per_m3, false),
    NTSU_PARAM("soil.shear_modulus_Pa", soil.shear_modulus_Pa, false),
    NTSU_PARAM("soil.poisson_ratio", soil.poisson_ratio, false),
    NTSU_PARAM("steel.density_kg_per_m3", steel.density_kg_per_m3, false),
    NTSU_PARAM("steel.shear_modulus_Pa", steel.shear_modulus_Pa, false),
    NTSU_PARAM("steel.poisson_ratio", steel.poisson_ratio, false),
    NTSU_PARAM("soil_soil.restitution", soil_soil.restitution, false),
    NTSU_PARAM("soil_soil.static_friction", soil_soil.static_friction, false),
    NTSU_PARAM("soil_soil.rolling_friction", soil_soil.rolling_friction, false),
    NTSU_PARAM("soil_steel.restitution", soil_steel.restitution, false),
    NTSU_PARAM("soil_steel.static_friction", soil_steel.static_friction, false),
    NTSU_PARAM("soil_steel.rolling_friction", soil_steel.rolling_friction, false),
    NTSU_PARAM("bond.normal_stiffness_per_area_N_per_m3", bond.normal_stiffness_per_area_N_per_m3, true),
    NTSU_PARAM("bond.shear_stiffness_per_area_N_per_m3", bond.shear_stiffness_per_area_N_per_m3, true),
    NTSU_PARAM("bond.critical_normal_stress_Pa", bond.critical_normal_stress_Pa, true),
    NTSU_PARAM("bond.critical_shear_stress_Pa", bond.critical_shear_stress_Pa, true),
    NTSU_PARAM("bond.disc_radius_factor", bond.disc_radius_factor, true),
    NTSU_PARAM("bond.scale", bond.scale, true),
    NTSU_PARAM("simulation.time_step_s", time_step_s, false),
    NTSU_PARAM("simulation.gravity_m_per_s2", gravity_m_per_s2, false),
};
#undef NTSU_PARAM

std::vector<std::string> differing(const DemParams& a, const DemParams& b, bool with_bond) {
  DemParams x = a, y = b;
  std::vector<std::string> out;
  for (const auto& e : kParams)
    if ((with_bond || !e.bond) && !(e.ref(x) == e.ref(y))) out.emplace_back(e.key);
  if (a.rolling_model != b.rolling_model) out.emplace_back("simulation.rolling_model");
  return out;
}

}  // namespace

// ---- parameters by key -------------------------------------------------------------------

std::vector<std::pair<std::string, double>> param_values(const DemParams& p) {
  DemParams c = p;
  std::vector<std::pair<std::string, double>> out;
  for (const auto& e : kParams) out.emplace_back(e.key, e.ref(c));
  return out;
}

bool set_param_value(DemParams& p, const std::string& key, double value) {
  for (const auto& e : kParams)
    if (key == e.key) {
      e.ref(p) = value;
      return true;
    }
  return false;
}

std::vector<std::string> differing_param_keys(const DemParams& a, const DemParams& b) { return differing(a, b, true); }
std::vector<std::string> differing_contact_keys(const DemParams& a, const DemParams& b) { return differing(a, b, false); }

// ---- set-up ------------------------------------------------------------------------------

std::vector<std::string> BedSetup::validate(const DemParams& p) const {
  std::vector<std::string> out;
  const auto require = [&](bool ok, const std::string& key, const std::string& rule, double got) {
    if (!ok) out.push_back(key + ": " + rule + " (got " + num(got) + ")");
  };
  // every size positive, finite and at most 100 m; a bed some particles across and deep
  const double d = 2.0 * p.max_radius_m();
  const bool sized = p.particle_radius_m > 0.0 && std::isfinite(p.particle_radius_m) && d > 0.0;
  for (auto [key, v, diameters] : {std::tuple{"length", length_m, 4.0}, std::tuple{"width", width_m, 4.0},
                                   std::tuple{"height", height_m, 2.0}}) {
    if (!(v > 0.0 && v <= 100.0)) {
      require(false, key, "must be in (0, 100] m", v);
      continue;
    }
    if (sized)
      require(v >= diameters * d, key,
              "too small for the particles: at least " + num(diameters) + " particle diameters (" + num(diameters * d) + " m)", v);
  }
  require(settle_min_s >= 0.0 && std::isfinite(settle_min_s), "settle_min_s", "must be >= 0", settle_min_s);
  require(settle_max_s > 0.0 && settle_max_s >= settle_min_s && std::isfinite(settle_max_s), "settle_max_s",
          "must be > 0 and >= settle_min_s", settle_max_s);
  require(settle_energy_fraction > 0.0 && std::isfinite(settle_energy_fraction), "settle_energy_fraction", "must be > 0",
          settle_energy_fraction);
  if (out.empty() && sized) {
    const std::uint64_t n = particles(p);
    require(n >= 1, "height", "too low: the bed would hold no particle", height_m);
    require(n <= kMaxBedParticles, "length",
            "the " + num(length_m) + " x " + num(width_m) + " x " + num(height_m) + " m bed would hold " +
                num(static_cast<double>(n)) + " particles, more than the " + num(static_cast<double>(kMaxBedParticles)) +
                " a bed may hold",
            length_m);
  }
  return out;
}

Box BedSetup::bin(const DemParams& p) const {
  Box b;
  b.x_min_m = 0.0;
  b.x_max_m = length_m;
  b.y_min_m = -0.5 * width_m;
  b.y_max_m = 0.5 * width_m;
  b.z_min_m = 0.0;
  b.z_max_m = height_m;  // placeholder for the particle count; the lattice sets the top
  b.walls = true;
  b.z_max_m = fill_lattice(p, b).height_m(particles(p));
  return b;
}

std::uint64_t BedSetup::particles(const DemParams& p) const {
  Box b;
  b.x_min_m = 0.0;
  b.x_max_m = length_m;
  b.y_min_m = -0.5 * width_m;
  b.y_max_m = 0.5 * width_m;
  return particles_for_bed_height(p, b, height_m);
}

// ---- builder -----------------------------------------------------------------------------

namespace {

/// The engine for a packing, refusing invalid parameters or set-up with every problem listed.
Engine packing_engine(const DemParams& packing, const BedSetup& setup, int threads) {
  if (const auto problems = packing.validate(); !problems.empty())
    throw InputError(join_problems("invalid DEM parameters for the bed's packing:", problems));
  if (const auto problems = setup.validate(packing); !problems.empty())
    throw InputError(join_problems("invalid bed set-up:", problems));
  if (threads < 1) throw InputError("threads: must be >= 1 (got " + std::to_string(threads) + ")");
  return Engine(packing, setup.bin(packing), threads);
}

}  // namespace

BedBuilder::BedBuilder(Engine engine, const BedSetup& setup) : engine_(std::move(engine)), setup_(setup) {}

BedBuilder::BedBuilder(const DemParams& packing, const BedSetup& setup, int threads)
    : engine_(packing_engine(packing, setup, threads)), setup_(setup) {
  const Box& b = engine_.box();
  fill_jittered_lattice(engine_, fill_lattice(packing, b), setup.particles(packing), setup.seed);
}

std::uint64_t BedBuilder::advance(std::uint64_t max_steps) {
  const double dt = engine_.params().time_step_s;
  std::uint64_t done = 0;
  while (done < max_steps && !settled_) {
    // steps in chunks ending on multiples of kCheckEvery, where settling is checked
    const std::uint64_t chunk = std::min(kCheckEvery - engine_.counters().steps % kCheckEvery, max_steps - done);
    engine_.step(chunk);
    done += chunk;
    settle_time_s_ = engine_.time_s();
    if (engine_.counters().steps % kCheckEvery != 0) continue;
    const RestCheck rest = bed_at_rest(engine_, setup_.settle_energy_fraction);
    if ((settle_time_s_ >= setup_.settle_min_s - 0.5 * dt && rest.at_rest) || settle_time_s_ >= setup_.settle_max_s - 0.5 * dt) {
      settled_ = true;
      settled_to_rest_ = rest.at_rest;
    }
  }
  return done;
}

bool BedBuilder::settled() const { return settled_; }

double BedBuilder::progress() const {
  if (settled_) return 1.0;
  const double settle_steps = setup_.settle_max_s / engine_.params().time_step_s;
  return std::clamp(static_cast<double>(engine_.counters().steps) / settle_steps, 0.0, 1.0);
}

const Engine& BedBuilder::engine() const { return engine_; }

Bed BedBuilder::finish(const std::string& set, const DemParams& set_params) const {
  if (!settled_) throw std::logic_error("BedBuilder::finish: the bed has not settled yet");
  if (const auto keys = differing_contact_keys(engine_.params(), set_params); !keys.empty()) {
    std::string list;
    for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
    throw InputError("set " + set + ": its contact parameters differ from the packing's in " + list +
                     "; only the bond parameters may differ between the sets of one bed");
  }
  if (const auto problems = set_params.validate(); !problems.empty())
    throw InputError(join_problems("invalid DEM parameters (set " + set + "):", problems));

  // bond a copy of the settled packing (the study's order: bonds after packing, at zero force)
  Engine e = engine_;
  e.set_bond_params(set_params.bond);
  const BondParams& bp = set_params.bond;
  if (bp.normal_stiffness_per_area_N_per_m3 > 0.0 || bp.shear_stiffness_per_area_N_per_m3 > 0.0) e.form_bonds();

  // sorted by x, ties by the earlier index
  const auto& x = e.positions();
  const auto& r = e.radii();
  std::vector<std::uint32_t> order(x.size());
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return x[a].x < x[b].x; });
  std::vector<std::uint32_t> rank(x.size());
  for (std::uint32_t k = 0; k < order.size(); ++k) rank[order[k]] = k;

  Bed bed;
  bed.set = set;
  bed.params = set_params;
  bed.setup = setup_;
  bed.positions.reserve(x.size());
  bed.radii.reserve(x.size());
  for (std::uint32_t i : order) {
    bed.positions.push_back(x[i]);
    bed.radii.push_back(r[i]);
  }
  for (const auto& b : e.bonds()) {
    if (b.broken) continue;
    const std::uint32_t i = rank[b.i], j = rank[b.j];
    bed.bonds.push_back({std::min(i, j), std::max(i, j)});
  }
  std::sort(bed.bonds.begin(), bed.bonds.end());
  bed.surface_m = bed_surface_height_m(e);
  bed.settle_time_s = settle_time_s_;
  bed.settled_to_rest = settled_to_rest_;
  return bed;
}

void BedBuilder::save(std::ostream& out) const {
  write_pod(out, kBuilderMagic);
  write_pod(out, kBuilderVersion);
  for (double v : {setup_.length_m, setup_.width_m, setup_.height_m, setup_.settle_min_s, setup_.settle_max_s,
                   setup_.settle_energy_fraction, settle_time_s_})
    write_pod(out, v);
  write_pod(out, setup_.seed);
  const std::uint8_t flags = static_cast<std::uint8_t>((settled_ ? 1 : 0) | (settled_to_rest_ ? 2 : 0));
  write_pod(out, flags);
  engine_.save(out);
  if (!out) throw std::runtime_error("bed checkpoint: write failed");
}

BedBuilder BedBuilder::load(std::istream& in, int threads) {
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  read_pod(in, magic);
  read_pod(in, version);
  if (magic != kBuilderMagic || version != kBuilderVersion)
    throw std::runtime_error("checkpoint: not an ntsu bed checkpoint (or another version)");
  BedSetup s;
  double settle_t = 0.0;
  for (double* v : {&s.length_m, &s.width_m, &s.height_m, &s.settle_min_s, &s.settle_max_s, &s.settle_energy_fraction, &settle_t})
    read_pod(in, *v);
  read_pod(in, s.seed);
  std::uint8_t flags = 0;
  read_pod(in, flags);
  if (flags > 3) throw std::runtime_error("checkpoint: corrupt bed state");
  BedBuilder b(Engine::load(in, threads), s);
  b.settled_ = (flags & 1) != 0;
  b.settled_to_rest_ = (flags & 2) != 0;
  b.settle_time_s_ = settle_t;
  return b;
}

}  // namespace ntsu::soil_surrogate::dem
