#include "ntsu/soil_surrogate/surrogate_soil.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace ntsu::soil_surrogate {
namespace {

constexpr std::uint64_t kRoughnessStream = 1;
constexpr std::uint64_t kHeterogeneityStream = 2;

/// Horizontal chord of a circle of radius r cut at depth d below its bottom: sqrt(2 r d - d^2).
double footprint(double r, double d) {
  const double dc = std::min(d, r);
  return std::sqrt(std::max(0.0, 2.0 * r * dc - dc * dc));
}

/// A wheel's soil bearing in series with its tyre, F(z_s) = k_t (z - z_s), solved by Newton in
/// u = sqrt(z_s), where F is smooth (F ~ sqrt(z_s) near the surface), starting from the root of
/// the small-sinkage form F ~ C sqrt(2 r z_s); safeguarded by the bracket [0, sqrt(z)]. The state
/// between steps, so that the two wheels' solves can run side by side (their chains of square
/// roots and divisions then overlap in the processor) with each one's arithmetic unchanged.
struct WheelSinkage {
  double z = 0.0, kt = 0.0, r = 0.0, c0 = 0.0;
  double u = 0.0, lo = 0.0, hi = 0.0;
  double prev_step = 0.0;  ///< the last Newton step (0: none, or a bisection)
  int steps = 0;
  bool done = false;

  WheelSinkage(const ConeIndexProfile& ci, double z_m, double kt_N_per_m, double r_m, double c0_)
      : z(z_m), kt(kt_N_per_m), r(r_m), c0(c0_) {
    const double B = c0 * ci.mean_to(z) * std::sqrt(2.0 * r);
    u = (-B + std::sqrt(B * B + 4.0 * kt * kt * z)) / (2.0 * kt);
    hi = std::sqrt(std::min(z, r));
  }

  void step(const ConeIndexProfile& ci) {
    const double zu = u * u;
    double ci_zu, mean;
    ci.at_and_mean_to(zu, ci_zu, mean);
    const double root = std::sqrt(std::max(2.0 * r - zu, 1e-300));
    const double chord = u * root;  // sqrt(2 r z_s - z_s^2)
    const double phi = c0 * mean * chord - kt * (z - zu);
    if (phi > 0.0) hi = u; else lo = u;
    // d/du: mean'(z_s) 2u chord + mean dchord/du, mean' = (CI(z_s) - mean) / z_s
    const double dmean = zu > 0.0 ? (ci_zu - mean) / zu : 0.0;
    const double dchord = root - zu / root;
    const double dphi = c0 * (dmean * 2.0 * u * chord + mean * dchord) + 2.0 * kt * u;
    const double newton = dphi > 0.0 ? u - phi / dphi : NAN;
    const bool newton_step = newton > lo && newton < hi;
    const double next = newton_step ? newton : 0.5 * (lo + hi);
    const double size = std::abs(next - u);
    // Converged when the step is within the tolerance (z_s to 2e-9 relative), or when two Newton
    // steps in a row shrink quadratically: the error left in `next` is then about the next step,
    // step^3 / previous step^2, here at most 1e-10 relative, and the step that would confirm it
    // is not taken. At most 30 steps.
    const bool converged = size <= 1e-9 * u + 1e-300 ||
                           (newton_step && prev_step > 0.0 && size <= 1e-2 * prev_step &&
                            size * size * size <= 1e-10 * u * prev_step * prev_step);
    prev_step = newton_step ? size : 0.0;
    u = next;
    done = converged || ++steps >= 30;
  }

  [[nodiscard]] double sinkage() const { return u * u; }
};

/// The opener's law (MODEL.md section 5) at depth q.depth_m > 0, cone index multiplied by H.
inline SoilReaction opener_reaction(const OpenerLawParams& o, const ConeIndexProfile& profile,
                                    const SoilContactQuery& q, double H) {
  SoilReaction out;
  const double v2 = q.forward_speed_m_per_s * q.forward_speed_m_per_s;
  const double d = q.depth_m;
  const double ci = profile.mean_to(d) * H;
  const double rd = d / kOpenerReferenceDepth_m;
  const double pv = o.depth_exponent == 0.0 ? 1.0 : std::pow(rd, o.depth_exponent);
  const double ph = o.draft_depth_exponent == 0.0 ? 1.0 : std::pow(rd, o.draft_depth_exponent);
  const double bearing = o.bearing_coefficient * q.width_m * ci * footprint(q.radius_m, d) * pv *
                         (1.0 + o.speed_coefficient_s2_per_m2 * v2);
  out.vertical_N = std::max(0.0, bearing + o.damping_N_s_per_m * q.depth_rate_m_per_s);
  out.horizontal_N = std::max(
      0.0, o.draft_coefficient * q.width_m * ci * d * ph * (1.0 + o.draft_speed_coefficient_s2_per_m2 * v2));
  return out;
}

/// A wheel's reaction from its sinkage z_s and elastic force: damping on the depth rate, and the
/// rolling resistance from the sinkage.
SoilReaction wheel_reaction(const WheelLawParams& w, const SoilContactQuery& q, double zs, double f_el) {
  SoilReaction out;
  out.vertical_N = std::max(0.0, f_el + w.damping_N_s_per_m * q.depth_rate_m_per_s);
  const double zc = std::min(zs, q.radius_m);
  out.horizontal_N = f_el * w.rolling_resistance_factor * std::sqrt(zc / (2.0 * q.radius_m - zc));
  return out;
}

}  // namespace

SurrogateSoil::SurrogateSoil(const SoilCard& card, const TerrainSettings& fields,
                             const model::SoilBodies& bodies, double working_velocity_m_per_s)
    : card_(card), bodies_(bodies), working_velocity_m_per_s_(working_velocity_m_per_s) {
  const FieldGrid grid =
      grid_covering(fields.x_start_m, fields.length_m, fields.grid_spacing_m, 1024);
  if (fields.roughness) {
    RoughnessSpec spec = *fields.roughness;
    spec.max_wavenumber_cycles_per_m = fields.max_wavenumber_cycles_per_m;
    roughness_ = synthesize_roughness(spec, grid,
                                      derive_seed(fields.seed, kRoughnessStream));
  }
  for (double h : roughness_.samples()) highest_surface_m_ = std::max(highest_surface_m_, h);
  const double cv = card.heterogeneity.coefficient_of_variation;
  if (fields.heterogeneity && cv > 0.0) {
    sigma_ = std::sqrt(std::log1p(cv * cv));
    log_field_ = synthesize_gaussian_field(card.heterogeneity.correlation_length_m,
                                           fields.max_wavenumber_cycles_per_m, grid,
                                           derive_seed(fields.seed, kHeterogeneityStream));
  }
  one_grid_ = roughness_.empty() || log_field_.empty() || roughness_.same_grid(log_field_);
}

double SurrogateSoil::highest_surface_m() const { return highest_surface_m_; }

model::BodyLoads SurrogateSoil::loads(double /*t*/, const model::BodyStates& states) const {
  return loads(states, nullptr, nullptr);
}

model::BodyLoads SurrogateSoil::loads_and_penetrations(
    double /*t*/, const model::BodyStates& states, const model::SoilBodies& geometry,
    std::array<model::Penetration, model::kSoilBodies>& penetrations) const {
  return loads(states, &geometry, penetrations.data());
}

model::BodyLoads SurrogateSoil::loads(const model::BodyStates& states, const model::SoilBodies* geometry,
                                      model::Penetration* penetrations) const {
  static constexpr SoilPart kParts[model::kSoilBodies] = {SoilPart::opener, SoilPart::gauge_wheel,
                                                          SoilPart::press_wheel};
  std::array<SoilContactQuery, model::kSoilBodies> q{};
  std::array<double, model::kSoilBodies> H{};
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    const model::SoilBodyGeometry& g = bodies_[b];
    if (!g.present && !penetrations) continue;
    const model::BodyState& st = states[b];
    double h = 0.0, dh = 0.0;
    PeriodicProfile::Place place;
    if (one_grid_) {
      place = (roughness_.empty() ? log_field_ : roughness_).place(st.x_m);
      roughness_.evaluate(place, h, dh);
    } else {
      surface(st.x_m, h, dh);
    }
    if (penetrations) penetrations[b] = model::penetration(h, dh, st, (*geometry)[b]);
    if (!g.present) continue;
    const model::Penetration p = model::penetration(h, dh, st, g);
    if (!(p.depth_m > 0.0)) continue;
    q[b].part = kParts[b];
    q[b].x_m = p.x_m;
    q[b].depth_m = p.depth_m;
    q[b].depth_rate_m_per_s = p.depth_rate_m_per_s;
    q[b].forward_speed_m_per_s = working_velocity_m_per_s_;
    q[b].radius_m = g.radius_m;
    q[b].width_m = g.width_m;
    q[b].tyre_stiffness_N_per_m = g.tyre_stiffness_N_per_m;
    H[b] = log_field_.empty() ? 1.0
           : one_grid_        ? multiplier(log_field_.value(place))
                              : heterogeneity(q[b].x_m);
  }
  std::array<SoilReaction, model::kSoilBodies> r{};
  constexpr std::size_t kGauge = 1, kPress = 2;
  const bool pair = solved_by_newton(q[kGauge]) && solved_by_newton(q[kPress]);
  if (!pair) {
    for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
      if (q[b].depth_m > 0.0) r[b] = reaction(q[b], H[b]);
    }
  } else {  // both wheels' Newton solves side by side, and the opener's law beside them
    const ConeIndexProfile& ci = card_.cone_index;
    const double w = card_.wheel.bearing_coefficient;
    WheelSinkage a(ci, q[kGauge].depth_m, q[kGauge].tyre_stiffness_N_per_m, q[kGauge].radius_m,
                   w * q[kGauge].width_m * H[kGauge]);
    WheelSinkage c(ci, q[kPress].depth_m, q[kPress].tyre_stiffness_N_per_m, q[kPress].radius_m,
                   w * q[kPress].width_m * H[kPress]);
    if (q[0].depth_m > 0.0) r[0] = opener_reaction(card_.opener, ci, q[0], H[0]);
    while (!(a.done && c.done)) {
      if (!a.done) a.step(ci);
      if (!c.done) c.step(ci);
    }
    r[kGauge] = wheel_reaction(card_.wheel, q[kGauge], a.sinkage(), a.kt * (a.z - a.sinkage()));
    r[kPress] = wheel_reaction(card_.wheel, q[kPress], c.sinkage(), c.kt * (c.z - c.sinkage()));
  }
  model::BodyLoads out{};
  for (std::size_t b = 0; b < model::kSoilBodies; ++b) {
    const double ref = bodies_[b].reference_above_bottom_m;
    out[b] = {-r[b].horizontal_N, r[b].vertical_N, -ref * r[b].horizontal_N};
  }
  return out;
}

double SurrogateSoil::surface_height_m(double x) const { return roughness_.value(x); }
double SurrogateSoil::surface_slope(double x) const { return roughness_.slope(x); }
void SurrogateSoil::surface(double x, double& h, double& dh) const { roughness_.evaluate(x, h, dh); }

double SurrogateSoil::heterogeneity(double x) const {
  if (log_field_.empty()) return 1.0;
  return multiplier(log_field_.value(x));
}

double SurrogateSoil::multiplier(double g) const { return std::exp(sigma_ * g - 0.5 * sigma_ * sigma_); }

double SurrogateSoil::wheel_bearing_force(double z, double r, double b, double multiplier) const {
  if (z <= 0.0) return 0.0;
  return card_.wheel.bearing_coefficient * b * card_.cone_index.mean_to(z) * multiplier *
         footprint(r, z);
}

SoilReaction SurrogateSoil::reaction(const SoilContactQuery& q) const {
  if (q.depth_m <= 0.0) return {};
  return reaction(q, heterogeneity(q.x_m));
}

SoilReaction SurrogateSoil::reaction(const SoilContactQuery& q, double H) const {
  if (q.depth_m <= 0.0) return {};
  if (q.part == SoilPart::opener) return opener_reaction(card_.opener, card_.cone_index, q, H);

  // Wheels: soil bearing in series with the tyre, F(z_s) = k_t (z - z_s). In closed form for a
  // uniform profile; otherwise by Newton (WheelSinkage).
  const double z = q.depth_m;
  const double kt = q.tyre_stiffness_N_per_m;
  const double r = q.radius_m;
  const double c0 = card_.wheel.bearing_coefficient * q.width_m * H;
  double zs = z;
  double f_el = 0.0;
  if (kt > 0.0 && card_.cone_index.is_uniform() && z <= r) {
    // Uniform CI: c sqrt(2 r w - w^2) = k_t (z - w), w = z_s, c = c0 CI, squares to
    // (k_t^2 + c^2) w^2 - 2 (r c^2 + z k_t^2) w + k_t^2 z^2 = 0; the smaller root, in the
    // cancellation-free form (product of the roots over the larger one).
    const double c = c0 * card_.cone_index.at(0.0);
    const double kt2 = kt * kt, c2 = c * c;
    const double b = r * c2 + z * kt2;
    const double disc = std::max(0.0, b * b - (kt2 + c2) * kt2 * z * z);
    zs = kt2 * z * z / (b + std::sqrt(disc));
    f_el = kt * (z - zs);
  } else if (kt > 0.0) {
    WheelSinkage w(card_.cone_index, z, kt, r, c0);
    while (!w.done) w.step(card_.cone_index);
    zs = w.sinkage();
    f_el = kt * (z - zs);
  } else {
    f_el = wheel_bearing_force(z, r, q.width_m, H);  // a rigid wheel (no tyre)
  }
  return wheel_reaction(card_.wheel, q, zs, f_el);
}

bool SurrogateSoil::solved_by_newton(const SoilContactQuery& q) const {
  return q.part != SoilPart::opener && q.depth_m > 0.0 && q.tyre_stiffness_N_per_m > 0.0 &&
         !(card_.cone_index.is_uniform() && q.depth_m <= q.radius_m);
}

}  // namespace ntsu::soil_surrogate
