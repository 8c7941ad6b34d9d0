#include "ntsu/errors.hpp"
#include "ntsu/join.hpp"
#include "ntsu/soil_surrogate/dem/cone_test.hpp"

#include "text.hpp"

#include "binary_io.hpp"

#include <algorithm>
#include <cmath>
#include <istream>
#include <limits>
#include <map>
#include <numbers>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace ntsu::soil_surrogate::dem {
namespace {

/// splitmix64: a portable stream of 64-bit numbers from a seed.
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
};

const auto num = detail::message_number;

double mean_particle_volume(const DemParams& p) {
  // radius uniform on [a, b] r0: E[r^3] = r0^3 (b^4 - a^4) / (4 (b - a))
  const double a = p.radius_spread_min_factor, b = p.radius_spread_max_factor;
  const double r0 = p.particle_radius_m;
  const double m3 = b > a ? (b * b * b * b - a * a * a * a) / (4.0 * (b - a)) : a * a * a;
  return 4.0 / 3.0 * std::numbers::pi * r0 * r0 * r0 * m3;
}

using detail::read_pod;
using detail::write_pod;
constexpr std::uint64_t kTestMagic = 0x6e7473752d636f6eULL;  // "ntsu-con"
constexpr std::uint32_t kTestVersion = 1;

}  // namespace

std::uint64_t particles_for_bed_height(const DemParams& p, const Box& box, double bed_height_m) {
  const double area = (box.x_max_m - box.x_min_m) * (box.y_max_m - box.y_min_m);
  return static_cast<std::uint64_t>(std::llround(kSettledSolidFraction * area * bed_height_m / mean_particle_volume(p)));
}

// ---- the fill lattice and the settling criterion (shared with the bed) -----------------------

std::uint64_t FillLattice::per_layer() const { return static_cast<std::uint64_t>(nx) * static_cast<std::uint64_t>(ny); }

std::uint64_t FillLattice::layers(std::uint64_t particles) const { return (particles + per_layer() - 1) / per_layer(); }

double FillLattice::height_m(std::uint64_t particles) const {
  return margin_m + static_cast<double>(layers(particles)) * spacing_m;
}

FillLattice fill_lattice(const DemParams& p, const Box& b) {
  FillLattice l;
  const double rmax = p.max_radius_m();
  l.spacing_m = 2.2 * rmax;
  l.jitter_m = 0.45 * (l.spacing_m - 2.0 * rmax);
  l.margin_m = rmax + l.jitter_m + 1e-6;
  l.nx = std::max(1, static_cast<int>(std::floor((b.x_max_m - b.x_min_m - 2.0 * l.margin_m) / l.spacing_m)) + 1);
  l.ny = std::max(1, static_cast<int>(std::floor((b.y_max_m - b.y_min_m - 2.0 * l.margin_m) / l.spacing_m)) + 1);
  // centred in the bin
  l.x0_m = 0.5 * (b.x_min_m + b.x_max_m) - 0.5 * (l.nx - 1) * l.spacing_m;
  l.y0_m = 0.5 * (b.y_min_m + b.y_max_m) - 0.5 * (l.ny - 1) * l.spacing_m;
  l.z0_m = b.z_min_m + l.margin_m;
  return l;
}

void fill_jittered_lattice(Engine& engine, const FillLattice& lat, std::uint64_t particles, std::uint64_t seed) {
  const DemParams& params = engine.params();
  SplitMix rng{seed};
  const double spacing = lat.spacing_m, jitter = lat.jitter_m;
  const std::uint64_t layers = lat.layers(particles);
  std::uint64_t made = 0;
  for (std::uint64_t l = 0; l < layers && made < particles; ++l) {
    // alternate layers are shifted by half a spacing, so that no columns stand on each other
    const double shift = (l % 2) ? 0.5 * spacing : 0.0;
    for (int iy = 0; iy < lat.ny && made < particles; ++iy)
      for (int ix = 0; ix < lat.nx && made < particles; ++ix) {
        const double r = params.particle_radius_m * rng.uniform(params.radius_spread_min_factor, params.radius_spread_max_factor);
        Vec3 p{lat.x0_m + ix * spacing + rng.uniform(-jitter, jitter), lat.y0_m + iy * spacing + rng.uniform(-jitter, jitter),
               lat.z0_m + static_cast<double>(l) * spacing + rng.uniform(-jitter, jitter)};
        if (shift > 0.0 && ix + 1 < lat.nx && iy + 1 < lat.ny) {
          p.x += shift;
          p.y += shift;
        }
        const std::uint32_t i = engine.add_particle(p, r);
        engine.set_velocity(i, Vec3{rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05)});
        ++made;
      }
  }
}

RestCheck bed_at_rest(const Engine& engine, double energy_fraction) {
  double weight = 0.0;
  for (std::uint32_t i = 0; i < engine.particle_count(); ++i) weight += engine.mass_kg(i);
  weight *= engine.params().gravity_m_per_s2;
  const double height = std::max(engine.top_m() - engine.box().z_min_m, engine.params().particle_radius_m);
  RestCheck c;
  c.kinetic_energy_J = engine.kinetic_energy_J();
  c.at_rest = c.kinetic_energy_J < energy_fraction * std::max(weight, 1e-30) * height;
  return c;
}

std::vector<std::string> ConeTestSetup::validate(const DemParams& p) const {
  std::vector<std::string> out;
  const auto require = [&](bool ok, const std::string& key, const std::string& rule, double got) {
    if (!ok) out.push_back(key + ": " + rule + " (got " + num(got) + ")");
  };
  const double lx = box.x_max_m - box.x_min_m, ly = box.y_max_m - box.y_min_m, lz = box.z_max_m - box.z_min_m;
  require(lx > 0.0 && ly > 0.0 && lz > 0.0, "test.bin", "every dimension must be > 0", std::min({lx, ly, lz}));
  require(particles >= 1, "test.particles", "must be >= 1", static_cast<double>(particles));
  if (lx > 0.0 && ly > 0.0 && lz > 0.0 && p.particle_radius_m > 0.0) {
    // the bin holds at most kMaxSolidFraction of its volume, and the settled bed must leave room for
    // the cone's travel above the floor
    const double most = kMaxSolidFraction * lx * ly * lz / mean_particle_volume(p);
    require(static_cast<double>(particles) <= most, "test.particles",
            "more particles than fit in the " + num(lx * 1e3) + " x " + num(ly * 1e3) + " x " + num(lz * 1e3) +
                " mm bin (at most " + num(std::floor(most)) + " at a solid fraction of " + num(kMaxSolidFraction) + ")",
            static_cast<double>(particles));
    const double bed = static_cast<double>(particles) * mean_particle_volume(p) / (kSettledSolidFraction * lx * ly);
    const double cone_h = 0.5 * cone_base_diameter_m / std::tan(0.5 * cone_included_angle_deg * std::numbers::pi / 180.0);
    require(bed >= max_depth_m + cone_h + 4.0 * p.particle_radius_m, "test.particles",
            "too few for the test: the settled bed (about " + num(bed * 1e3) + " mm) must be deeper than the cone's travel " +
                num((max_depth_m + cone_h) * 1e3) + " mm plus two particle diameters",
            static_cast<double>(particles));
    require(std::min(lx, ly) >= 4.0 * cone_base_diameter_m, "test.bin",
            "narrower than four cone diameters (" + num(4e3 * cone_base_diameter_m) + " mm)", std::min(lx, ly) * 1e3);
  }
  require(settle_min_s >= 0.0 && settle_max_s >= settle_min_s && settle_max_s > 0.0, "test.settle_max_s",
          "must be > 0 and >= test.settle_min_s", settle_max_s);
  require(settle_energy_fraction > 0.0, "test.settle_energy_fraction", "must be > 0", settle_energy_fraction);
  require(cone_included_angle_deg > 0.0 && cone_included_angle_deg < 180.0, "test.cone_included_angle_deg",
          "must lie in (0, 180)", cone_included_angle_deg);
  require(cone_base_diameter_m > 0.0, "test.cone_base_diameter_mm", "must be > 0", cone_base_diameter_m * 1e3);
  require(cone_speed_m_per_s > 0.0, "test.cone_speed_mm_per_s", "must be > 0", cone_speed_m_per_s * 1e3);
  require(max_depth_m > 0.0, "test.max_depth_mm", "must be > 0", max_depth_m * 1e3);
  require(start_gap_m >= 0.0, "test.start_gap_mm", "must be >= 0", start_gap_m * 1e3);
  require(record_interval_m > 0.0, "test.record_interval_mm", "must be > 0", record_interval_m * 1e3);
  require(smoothing_window_m >= record_interval_m, "test.smoothing_window_mm", "must be >= test.record_interval_mm",
          smoothing_window_m * 1e3);
  require(cone_speed_m_per_s * p.time_step_s <= 0.05 * p.min_radius_m(), "test.cone_speed_mm_per_s",
          "too fast for the time step: the cone may move at most 5% of the smallest radius per step",
          cone_speed_m_per_s * 1e3);
  return out;
}

// ---- construction: particles on a jittered lattice -------------------------------------------

ConeTest::ConeTest(Engine engine, const ConeTestSetup& setup) : engine_(std::move(engine)), setup_(setup) {}

ConeTest::ConeTest(const DemParams& params, const ConeTestSetup& setup, int threads)
    : engine_(params, setup.box, threads), setup_(setup) {
  std::vector<std::string> problems = setup.validate(params);
  if (!problems.empty()) throw InputError(join_problems("invalid cone-test set-up:", problems));
  const FillLattice lattice = fill_lattice(params, setup.box);
  if (lattice.z0_m + static_cast<double>(lattice.layers(setup.particles)) * lattice.spacing_m > setup.box.z_max_m)
    throw InputError("test.particles: the generated lattice (" + std::to_string(lattice.layers(setup.particles)) +
                                " layers) does not fit under the bin's top; use a taller bin or fewer particles");
  fill_jittered_lattice(engine_, lattice, setup.particles, setup.seed);
}

ConeTest::ConeTest(const ConeTest& settled, const BondParams& bond) : engine_(settled.engine_), setup_(settled.setup_) {
  if (settled.phase_ == ConePhase::settling)
    throw std::logic_error("ConeTest: the bed to start from has not settled yet");
  if (settled.engine_.counters().bonds_formed > 0 || !settled.samples_.empty() || settled.acc_steps_ > 0)
    throw std::logic_error("ConeTest: the bed to start from is already bonded or penetrated");
  engine_.set_penetrometer(std::nullopt);
  engine_.set_bond_params(bond);
  bed_surface_m_ = settled.bed_surface_m_;
  settle_time_s_ = settled.settle_time_s_;
  settled_ke_J_ = settled.settled_ke_J_;
  settled_to_rest_ = settled.settled_to_rest_;
  phase_ = ConePhase::settling;  // finish_settling bonds and places the cone
  finish_settling();
}

double cone_base_area_m2(const ConeTestSetup& setup) {
  const double r = 0.5 * setup.cone_base_diameter_m;
  return std::numbers::pi * r * r;
}

double ConeTest::cone_base_area_m2() const { return dem::cone_base_area_m2(setup_); }

double ConeTest::current_depth_m() const {
  const auto& c = *engine_.penetrometer();
  return bed_surface_m_ - (c.apex_z_m + c.cone_height_m());
}

void ConeTest::finish_settling() {
  // the study's order: bonds after packing, then the cone just above the surface
  const auto& p = engine_.params();
  if (p.bond.normal_stiffness_per_area_N_per_m3 > 0.0 || p.bond.shear_stiffness_per_area_N_per_m3 > 0.0)
    engine_.form_bonds();
  Penetrometer cone;
  cone.axis_x_m = 0.5 * (setup_.box.x_min_m + setup_.box.x_max_m);
  cone.axis_y_m = 0.5 * (setup_.box.y_min_m + setup_.box.y_max_m);
  cone.included_angle_deg = setup_.cone_included_angle_deg;
  cone.base_radius_m = 0.5 * setup_.cone_base_diameter_m;
  cone.shaft_length_m = setup_.shaft_length_m;
  cone.velocity_z_m_per_s = -setup_.cone_speed_m_per_s;
  cone.apex_z_m = bed_surface_m_ + setup_.start_gap_m;
  engine_.set_penetrometer(cone);
  phase_ = ConePhase::penetrating;
}

std::uint64_t ConeTest::advance(std::uint64_t max_steps) {
  const double dt = engine_.params().time_step_s;
  std::uint64_t done = 0;
  const std::uint64_t check_every = 200;
  while (done < max_steps && phase_ != ConePhase::done) {
    if (phase_ == ConePhase::settling) {
      const std::uint64_t chunk = std::min(check_every - engine_.counters().steps % check_every, max_steps - done);
      engine_.step(chunk);
      done += chunk;
      settle_time_s_ = engine_.time_s();
      if (engine_.counters().steps % check_every != 0) continue;
      const RestCheck rest = bed_at_rest(engine_, setup_.settle_energy_fraction);
      const bool at_rest = rest.at_rest;
      const double ke = rest.kinetic_energy_J;
      if ((settle_time_s_ >= setup_.settle_min_s - 0.5 * dt && at_rest) || settle_time_s_ >= setup_.settle_max_s - 0.5 * dt) {
        settled_to_rest_ = at_rest;
        settled_ke_J_ = ke;
        bed_surface_m_ = bed_surface_height_m(engine_);
        finish_settling();
        return done;  // the bed is ready: a caller may reuse it before any penetration
      }
      continue;
    }
    // penetration: one step at a time, the force averaged into samples
    const std::uint64_t per_sample = std::max<std::uint64_t>(
        1, static_cast<std::uint64_t>(std::llround(setup_.record_interval_m / (setup_.cone_speed_m_per_s * dt))));
    engine_.step(1);
    ++done;
    const auto& f = engine_.penetrometer_force();
    acc_tip_ += f.tip_N.z;
    acc_shaft_ += f.shaft_N.z;
    acc_depth_ += current_depth_m();
    ++acc_steps_;
    if (acc_steps_ == per_sample) {
      const double k = static_cast<double>(acc_steps_);
      samples_.push_back({acc_depth_ / k, acc_tip_ / k, acc_shaft_ / k});
      acc_steps_ = 0;
      acc_tip_ = acc_shaft_ = acc_depth_ = 0.0;
    }
    if (current_depth_m() >= setup_.max_depth_m + 0.5 * setup_.smoothing_window_m) phase_ = ConePhase::done;
  }
  return done;
}

void ConeTest::settle() {
  while (phase_ == ConePhase::settling) advance(1000);
}

double ConeTest::progress() const {
  const double dt = engine_.params().time_step_s;
  const double settle_steps = setup_.settle_max_s / dt;
  const double cone_h = 0.5 * setup_.cone_base_diameter_m /
                        std::tan(0.5 * setup_.cone_included_angle_deg * std::numbers::pi / 180.0);
  const double travel = setup_.start_gap_m + cone_h + setup_.max_depth_m + 0.5 * setup_.smoothing_window_m;
  const double pen_steps = travel / (setup_.cone_speed_m_per_s * dt);
  if (phase_ == ConePhase::done) return 1.0;
  if (phase_ == ConePhase::settling)
    return std::min(1.0, static_cast<double>(engine_.counters().steps) / (settle_steps + pen_steps));
  const double pen_done = (bed_surface_m_ + setup_.start_gap_m - engine_.penetrometer()->apex_z_m) / travel;
  return std::clamp((settle_steps + pen_done * pen_steps) / (settle_steps + pen_steps), 0.0, 1.0);
}

void ConeTest::save(std::ostream& out) const {
  write_pod(out, kTestMagic);
  write_pod(out, kTestVersion);
  write_pod(out, setup_);
  write_pod(out, phase_);
  write_pod(out, bed_surface_m_);
  write_pod(out, settle_time_s_);
  write_pod(out, settled_ke_J_);
  const std::uint8_t rest = settled_to_rest_;
  write_pod(out, rest);
  const std::uint64_t ns = samples_.size();
  write_pod(out, ns);
  for (const auto& s : samples_) write_pod(out, s);
  write_pod(out, acc_steps_);
  write_pod(out, acc_tip_);
  write_pod(out, acc_shaft_);
  write_pod(out, acc_depth_);
  engine_.save(out);
  if (!out) throw std::runtime_error("checkpoint: write failed");
}

ConeTest ConeTest::load(std::istream& in, int threads) {
  std::uint64_t magic = 0;
  std::uint32_t version = 0;
  read_pod(in, magic);
  read_pod(in, version);
  if (magic != kTestMagic || version != kTestVersion)
    throw std::runtime_error("checkpoint: not an ntsu cone-test checkpoint (or another version)");
  ConeTestSetup setup;
  read_pod(in, setup);
  ConePhase phase{};
  double surface = 0.0, settle_t = 0.0, ke = 0.0;
  std::uint8_t rest = 0;
  read_pod(in, phase);
  read_pod(in, surface);
  read_pod(in, settle_t);
  read_pod(in, ke);
  read_pod(in, rest);
  std::uint64_t ns = 0;
  read_pod(in, ns);
  if (ns > 100000000ULL) throw std::runtime_error("checkpoint: corrupt cone-test state");
  std::vector<ConeSample> samples;
  detail::read_n(in, samples, ns);  // not allocated before the bytes are there
  std::uint64_t acc_steps = 0;
  double acc_tip = 0.0, acc_shaft = 0.0, acc_depth = 0.0;
  read_pod(in, acc_steps);
  read_pod(in, acc_tip);
  read_pod(in, acc_shaft);
  read_pod(in, acc_depth);
  ConeTest t(Engine::load(in, threads), setup);
  t.phase_ = phase;
  t.bed_surface_m_ = surface;
  t.settle_time_s_ = settle_t;
  t.settled_ke_J_ = ke;
  t.settled_to_rest_ = rest != 0;
  t.samples_ = std::move(samples);
  t.acc_steps_ = acc_steps;
  t.acc_tip_ = acc_tip;
  t.acc_shaft_ = acc_shaft;
  t.acc_depth_ = acc_depth;
  return t;
}

double bed_surface_height_m(const Engine& engine) {
  const Box& b = engine.box();
  const double column = 0.010, edge = 0.010;
  // whole columns across the bin less its edges ((0.3 - 0.02) / 0.01 is 27.999... in floating
  // point: truncated without the tolerance, it dropped the last row and column)
  const auto whole = [&](double span) { return std::max(1, static_cast<int>(std::floor(span / column + 1e-9))); };
  const int nx = whole(b.x_max_m - b.x_min_m - 2.0 * edge);
  const int ny = whole(b.y_max_m - b.y_min_m - 2.0 * edge);
  std::vector<double> top(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny), -std::numeric_limits<double>::infinity());
  const auto& x = engine.positions();
  const auto& r = engine.radii();
  for (std::size_t i = 0; i < x.size(); ++i) {
    const int cx = static_cast<int>(std::floor((x[i].x - b.x_min_m - edge) / column));
    const int cy = static_cast<int>(std::floor((x[i].y - b.y_min_m - edge) / column));
    if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) continue;
    double& t = top[static_cast<std::size_t>(cy) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(cx)];
    t = std::max(t, x[i].z + r[i]);
  }
  double sum = 0.0;
  int n = 0;
  for (double t : top)
    if (std::isfinite(t)) {
      sum += t;
      ++n;
    }
  return n ? sum / n : b.z_min_m;
}

ConeIndexCurve cone_index_curve(const std::vector<ConeSample>& samples, double base_area_m2, double window_m,
                                double max_depth_m) {
  ConeIndexCurve c;
  const std::size_t n = samples.size();
  c.depth_mm.resize(n);
  c.ci_MPa.resize(n);
  c.ci_smoothed_MPa.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    c.depth_mm[k] = samples[k].depth_m * 1e3;
    c.ci_MPa[k] = samples[k].tip_force_N / base_area_m2 * 1e-6;
  }
  // window mean of the raw CI about a depth (the window clipped at the ends of the record)
  const double half = 0.5 * window_m * 1e3;
  const auto window_mean = [&](double d) {
    const auto lo = std::lower_bound(c.depth_mm.begin(), c.depth_mm.end(), d - half - 1e-9);
    const auto hi = std::upper_bound(c.depth_mm.begin(), c.depth_mm.end(), d + half + 1e-9);
    if (lo >= hi) return std::numeric_limits<double>::quiet_NaN();
    double s = 0.0;
    for (auto it = lo; it != hi; ++it) s += c.ci_MPa[static_cast<std::size_t>(it - c.depth_mm.begin())];
    return s / static_cast<double>(hi - lo);
  };
  for (std::size_t k = 0; k < n; ++k) c.ci_smoothed_MPa[k] = window_mean(c.depth_mm[k]);
  for (double d = 0.0; d <= max_depth_m * 1e3 + 1e-9; d += 25.0) {
    c.reading_depth_mm.push_back(d);
    c.reading_ci_MPa.push_back(window_mean(d));
  }
  // mean over 0..max depth, and the fluctuation about the smoothed curve
  std::vector<double> resid;
  double sum = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (c.depth_mm[k] < 0.0 || c.depth_mm[k] > max_depth_m * 1e3) continue;
    sum += c.ci_MPa[k];
    if (c.ci_smoothed_MPa[k] > 0.0) resid.push_back(c.ci_MPa[k] / c.ci_smoothed_MPa[k] - 1.0);
  }
  const std::size_t m = resid.size();
  if (m == 0) return c;
  std::size_t in_range = 0;
  for (double d : c.depth_mm) in_range += (d >= 0.0 && d <= max_depth_m * 1e3);
  c.mean_0_100mm_MPa = sum / static_cast<double>(in_range);
  double mean = 0.0;
  for (double r : resid) mean += r;
  mean /= static_cast<double>(m);
  double var = 0.0;
  for (double r : resid) var += (r - mean) * (r - mean);
  var /= static_cast<double>(m);
  c.fluctuation_cv = std::sqrt(var);
  if (var > 0.0 && m > 2) {
    const double spacing = (c.depth_mm.back() - c.depth_mm.front()) / static_cast<double>(n - 1);
    for (std::size_t lag = 1; lag < m / 2; ++lag) {
      double acf = 0.0;
      for (std::size_t k = 0; k + lag < m; ++k) acf += (resid[k] - mean) * (resid[k + lag] - mean);
      acf /= static_cast<double>(m - lag) * var;
      if (acf < std::exp(-1.0)) {
        c.fluctuation_correlation_mm = static_cast<double>(lag) * spacing;
        break;
      }
    }
  }
  return c;
}

}  // namespace ntsu::soil_surrogate::dem
