// Mini-DEM engine: contact laws against analytic results, bonds, walls and penetrometer, packing,
// determinism and checkpoints, parameter checks, and the calibration loop on a known answer.

#include "dem_test_support.hpp"
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/cards.hpp"
#include "ntsu/field_data/cone_target.hpp"
#include "ntsu/field_data/dem_params.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/soil_surrogate/dem/bed.hpp"
#include <nlohmann/json.hpp>
#include "ntsu/soil_surrogate/dem/bond_calibration.hpp"
#include "ntsu/soil_surrogate/dem/contact_law.hpp"
#include "ntsu/soil_surrogate/dem/cone_test.hpp"

namespace dem = ntsu::soil_surrogate::dem;
using dem::Vec3;

namespace {

constexpr double kR = 0.005;

dem::DemParams free_params() { return ntsu::test::free_dem_params(); }
dem::Box free_box() { return ntsu::test::free_dem_box(0.05); }

double hertz_e_star(const dem::Material& a, const dem::Material& b) {
  return 1.0 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_Pa() +
                (1 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_Pa());
}

struct Collision {
  double duration_s = 0.0;
  double restitution = 0.0;
};

/// Two equal spheres approaching head-on at relative speed v; contact duration and restitution.
Collision head_on(const dem::DemParams& p, double v) {
  dem::Engine e(p, free_box(), 1);
  const double gap = 1e-5;
  e.add_particle({-(kR + gap), 0, 0}, kR);
  e.add_particle({kR + gap, 0, 0}, kR);
  e.set_velocity(0, {0.5 * v, 0, 0});
  e.set_velocity(1, {-0.5 * v, 0, 0});
  Collision c;
  bool touched = false;
  double t_on = 0.0;
  double prev_overlap = -1.0, prev_t = 0.0;
  for (int n = 0; n < 2000000; ++n) {
    e.step();
    const double overlap = 2 * kR - (e.positions()[1].x - e.positions()[0].x);
    if (!touched && overlap > 0) {
      touched = true;
      t_on = prev_t + (e.time_s() - prev_t) * (-prev_overlap) / (overlap - prev_overlap);
    } else if (touched && overlap <= 0) {
      const double t_off = prev_t + (e.time_s() - prev_t) * prev_overlap / (prev_overlap - overlap);
      c.duration_s = t_off - t_on;
      c.restitution = (e.velocities()[1].x - e.velocities()[0].x) / v;
      return c;
    }
    prev_overlap = overlap;
    prev_t = e.time_s();
  }
  ADD_FAILURE() << "the spheres never separated";
  return c;
}

/// A small settled bed (80 x 80 mm bin) for the tests that need one.
dem::ConeTestSetup small_setup(std::uint64_t particles = 700, std::uint64_t seed = 1) {
  dem::ConeTestSetup s;
  s.box.x_min_m = s.box.y_min_m = -0.035;
  s.box.x_max_m = s.box.y_max_m = 0.035;
  s.box.z_max_m = 0.4;
  s.particles = particles;
  s.seed = seed;
  s.max_depth_m = 0.02;
  s.cone_speed_m_per_s = 0.3;  // ten times the study's, to keep the tests short
  return s;
}

}  // namespace

TEST(DemContact, HertzContactDurationMatchesAnalyticValue) {
  dem::DemParams p = free_params();
  p.soil_soil = {1.0, 0.0, 0.0};
  p.time_step_s = 1e-6;
  const double v = 1.0;
  const Collision c = head_on(p, v);
  // t_c = 2.9432 delta_max / v with delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)
  const double m = p.soil.density_kg_per_m3 * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
  const double m_eff = 0.5 * m, r_eff = 0.5 * kR, e_star = hertz_e_star(p.soil, p.soil);
  const double delta_max = std::pow(15.0 * m_eff * v * v / (16.0 * e_star * std::sqrt(r_eff)), 0.4);
  const double t_c = 2.9432 * delta_max / v;
  EXPECT_NEAR(c.duration_s / t_c, 1.0, 0.02) << "measured " << c.duration_s << " s, analytic " << t_c << " s";
  EXPECT_NEAR(c.restitution, 1.0, 1e-3);  // undamped: elastic
}

TEST(DemContact, RestitutionMatchesInput) {
  for (double e : {0.1, 0.5, 0.9}) {
    dem::DemParams p = free_params();
    p.soil_soil = {e, 0.0, 0.0};
    p.time_step_s = 1e-6;
    for (double v : {0.2, 2.0}) {  // velocity independent (Hertz-Tsuji damping)
      const Collision c = head_on(p, v);
      EXPECT_NEAR(c.restitution / e, 1.0, 0.02) << "e = " << e << ", v = " << v << ": got " << c.restitution;
    }
  }
  // At the study's step of 5e-5 s a collision at 1 m/s lasts about 33 steps; the explicit
  // half-step damping then restitutes about 6.5% less than e = 0.1 (measured 0.0934). Pinned here so
  // that a change of the integrator shows.
  dem::DemParams p = free_params();
  p.soil_soil = {0.1, 0.0, 0.0};
  EXPECT_NEAR(head_on(p, 1.0).restitution / 0.1, 0.935, 0.01);
}

TEST(DemContact, DampingRatioInvertsTheRestitution) {
  for (double e : {0.05, 0.1, 0.3, 0.5, 0.8, 0.99}) {
    EXPECT_NEAR(dem::hertz_restitution(dem::hertz_damping_ratio(e)), e, 1e-6);
  }
  EXPECT_EQ(dem::hertz_damping_ratio(1.0), 0.0);
  EXPECT_GT(dem::hertz_damping_ratio(0.1), dem::hertz_damping_ratio(0.5));
}

TEST(DemContact, WallRestitutionUsesTheSoilSteelValue) {
  dem::DemParams p = free_params();
  p.soil_steel = {0.5, 0.0, 0.0};
  p.time_step_s = 1e-6;
  dem::Box b;  // the floor at z = 0
  dem::Engine e(p, b, 1);
  e.add_particle({0, 0, kR + 1e-5}, kR);
  e.set_velocity(0, {0, 0, -1.0});
  for (int n = 0; n < 20000 && !(e.velocities()[0].z > 0 && e.positions()[0].z > kR); ++n) e.step();
  EXPECT_NEAR(e.velocities()[0].z, 0.5, 0.01);
}

TEST(DemContact, TangentialForceIsCappedAtMuTimesNormal) {
  dem::DemParams p = free_params();
  p.soil_soil = {0.5, 0.268, 0.0};
  dem::Engine e(p, free_box(), 1);
  e.add_particle({0, 0, 2 * kR - 1e-6}, kR);
  e.add_particle({0, 0, 0}, kR);
  // pressed together with little sideways motion (sticking), then moved sideways fast (sliding)
  e.set_kinematic(0, {0.0002, 0, -0.002});
  e.set_kinematic(1, {0, 0, 0});
  double max_ratio = 0.0, first_ratio = -1.0;
  for (int n = 0; n < 400; ++n) {
    if (n == 200) {
      first_ratio = max_ratio;
      e.set_kinematic(0, {0.02, 0, -0.0002});
    }
    e.step();
    const auto c = e.contacts();
    ASSERT_EQ(c.size(), 1u);
    const double ratio = c[0].tangential_force_N / c[0].normal_force_N;
    EXPECT_LE(c[0].tangential_force_N, 0.268 * c[0].normal_force_N * (1 + 1e-12));
    max_ratio = std::max(max_ratio, ratio);
  }
  EXPECT_LT(first_ratio, 0.268 * 0.9);     // sticking at first
  EXPECT_NEAR(max_ratio, 0.268, 1e-9);     // and then sliding at the Coulomb limit
}

TEST(DemContact, RollingTorqueIsCappedAtMuRTimesRTimesNormal) {
  dem::DemParams p = free_params();
  p.soil_soil = {0.5, 0.268, 0.2};
  dem::Engine e(p, free_box(), 1);
  e.add_particle({0, 0, 2 * kR - 2e-6}, kR);
  e.add_particle({0, 0, 0}, kR);
  e.set_kinematic(0, {0, 0, -0.001});
  e.set_kinematic(1, {0, 0, 0});
  e.set_angular_velocity(0, {0, 5.0, 0});
  e.set_kinematic(0, {0, 0, -0.001});  // keeps the prescribed velocity; spin set by hand below
  double max_ratio = 0.0;
  for (int n = 0; n < 300; ++n) {
    e.set_angular_velocity(0, {0, 5.0, 0});
    e.step();
    const auto c = e.contacts();
    ASSERT_EQ(c.size(), 1u);
    const double limit = 0.2 * (0.5 * kR) * c[0].normal_force_N;
    EXPECT_LE(c[0].rolling_torque_N_m, limit * (1 + 1e-12));
    max_ratio = std::max(max_ratio, c[0].rolling_torque_N_m / limit);
  }
  EXPECT_NEAR(max_ratio, 1.0, 1e-9);
}

// The engine's pair pass computes two or four contacts at once in SSE2 or AVX lanes
// (contact_law.hpp); each lane must give pair_contact's result bit for bit, whatever the other
// lanes do: sticking, sliding, capped by the damping, separating (the normal force clipped at
// zero), with or without rolling friction (EPSD2 or the constant torque), fresh or loaded histories,
// and signed zeros.
TEST(DemContact, LanedPairContactsAreBitIdenticalToTheScalarOne) {
#if NTSU_DEM_PAIR_LANES
  namespace contact = dem::contact;
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto vec = [&](double scale) { return Vec3{scale * u(rng), scale * u(rng), scale * u(rng)}; };
  const auto same = [](Vec3 a, Vec3 b) {
    return std::bit_cast<std::uint64_t>(a.x) == std::bit_cast<std::uint64_t>(b.x) &&
           std::bit_cast<std::uint64_t>(a.y) == std::bit_cast<std::uint64_t>(b.y) &&
           std::bit_cast<std::uint64_t>(a.z) == std::bit_cast<std::uint64_t>(b.z);
  };
  struct Case {
    contact::PairInput in;
    Vec3 slip, roll;
  };
  // a contact of one of several kinds, chosen by k
  const auto make_case = [&](int k) {
    Case c{};
    c.in.ri = kR * (1.0 + 0.05 * u(rng));
    c.in.rj = kR * (1.0 + 0.05 * u(rng));
    c.in.rsum = c.in.ri + c.in.rj;
    const double overlap = c.in.rsum * (k % 7 == 0 ? 1e-9 : 0.02 * std::abs(u(rng)));
    const Vec3 dir = dem::shapes::normalized(vec(1.0));
    const double dist = c.in.rsum - overlap;
    c.in.d = Vec3{dist * dir.x, dist * dir.y, dist * dir.z};
    c.in.dist2 = dem::shapes::dot(c.in.d, c.in.d);
    const double m = 2650.0 * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
    c.in.inv_mi = 1.0 / (m * (1.0 + 0.1 * u(rng)));
    c.in.inv_mj = 1.0 / (m * (1.0 + 0.1 * u(rng)));
    const double speed = k % 5 == 0 ? 0.0 : (k % 3 == 0 ? 3.0 : 0.05);  // still, fast or slow
    c.in.vi = vec(speed);
    c.in.vj = vec(speed);
    c.in.wi = vec(speed / kR);
    c.in.wj = vec(speed / kR);
    if (k % 11 == 0) c.in.vi = Vec3{-0.0, 0.0, -0.0};  // signed zeros
    // the histories: none, small (sticking) or large (sliding, rolling at its limit)
    const double hist = k % 4 == 0 ? 0.0 : (k % 4 == 1 ? 1e-7 : 1e-3);
    c.slip = vec(hist);
    c.roll = vec(hist * 1e-3);
    return c;
  };
  using dem::RollingModel;
  for (const auto& [mu_r, rolling] : {std::pair{0.0, RollingModel::epsd2}, std::pair{0.2, RollingModel::epsd2},
                                      std::pair{0.2, RollingModel::constant_torque}}) {
    const contact::ContactConstants law =
        contact::make_constants(1e8, 3.8e7, 0.3, dem::Interaction{0.5, 0.268, mu_r}, rolling);
    const double dt = 5e-5;
    int tested = 0, clipped = 0, at_limit = 0, below = 0;
    for (int round = 0; round < 3000; ++round) {
      constexpr int kMaxLanes = 4;
      std::vector<Case> cases;
      for (int l = 0; l < kMaxLanes; ++l) cases.push_back(make_case(round * kMaxLanes + l));
      // the scalar results
      std::vector<contact::PairOutput> want(kMaxLanes);
      std::vector<Vec3> want_slip(kMaxLanes), want_roll(kMaxLanes);
      for (int l = 0; l < kMaxLanes; ++l) {
        want_slip[l] = cases[l].slip;
        want_roll[l] = cases[l].roll;
        want[l] = contact::pair_contact(law, dt, cases[l].in, want_slip[l], want_roll[l]);
        // which regime it is in: the normal force clipped at zero, the tangential force at the
        // Coulomb limit, or below it
        const Vec3 f = want[l].f_i;
        const double dist = std::sqrt(cases[l].in.dist2);
        const Vec3 n{cases[l].in.d.x / dist, cases[l].in.d.y / dist, cases[l].in.d.z / dist};
        const double fn = dem::shapes::dot(f, n);
        const Vec3 ft{f.x - fn * n.x, f.y - fn * n.y, f.z - fn * n.z};
        const double ftm = std::sqrt(dem::shapes::dot(ft, ft));
        if (std::abs(fn) <= 1e-9 * ftm || (fn == 0.0 && ftm == 0.0))
          ++clipped;
        else if (std::abs(ftm - 0.268 * fn) <= 1e-9 * fn)
          ++at_limit;
        else if (ftm < 0.268 * fn)
          ++below;
      }
      const auto check = [&](auto run_lanes, int lanes) {
        for (int first = 0; first + lanes <= kMaxLanes; first += lanes) {
          struct Pairs {
            Case* c;
            contact::PairOutput* out;
            Vec3 d(int l) const { return c[l].in.d; }
            double dist2(int l) const { return c[l].in.dist2; }
            double rsum(int l) const { return c[l].in.rsum; }
            double ri(int l) const { return c[l].in.ri; }
            double rj(int l) const { return c[l].in.rj; }
            double inv_mi(int l) const { return c[l].in.inv_mi; }
            double inv_mj(int l) const { return c[l].in.inv_mj; }
            Vec3 vi(int l) const { return c[l].in.vi; }
            Vec3 vj(int l) const { return c[l].in.vj; }
            Vec3 wi(int l) const { return c[l].in.wi; }
            Vec3 wj(int l) const { return c[l].in.wj; }
            Vec3& slip(int l) const { return c[l].slip; }
            Vec3& roll(int l) const { return c[l].roll; }
            Vec3& f_i(int l) const { return out[l].f_i; }
            Vec3& t_i(int l) const { return out[l].t_i; }
            Vec3& f_j(int l) const { return out[l].f_j; }
            Vec3& t_j(int l) const { return out[l].t_j; }
          };
          std::vector<Case> mine(cases.begin() + first, cases.begin() + first + lanes);
          std::vector<contact::PairOutput> got(static_cast<std::size_t>(lanes));
          Pairs pairs{mine.data(), got.data()};
          run_lanes(pairs);
          for (int l = 0; l < lanes; ++l) {
            const int w = first + l;
            const bool ok = same(got[l].f_i, want[w].f_i) && same(got[l].t_i, want[w].t_i) &&
                            same(got[l].f_j, want[w].f_j) && same(got[l].t_j, want[w].t_j) &&
                            same(mine[l].slip, want_slip[w]) && same(mine[l].roll, want_roll[w]);
            ASSERT_TRUE(ok) << lanes << " lanes, round " << round << ", lane " << l << ", mu_r " << mu_r << ", "
                            << dem::rolling_model_name(rolling);
            ++tested;
          }
        }
      };
      check([&](auto& pairs) { contact::lanes2::pair_contacts(law, dt, pairs); }, 2);
#if NTSU_DEM_PAIR_LANES_AVX
      if (contact::has_avx()) check([&](auto& pairs) { contact::lanes4::pair_contacts(law, dt, pairs); }, 4);
#endif
    }
    EXPECT_GE(tested, 3000 * 4);
    // every regime was met, so each lane select was taken both ways
    EXPECT_GT(clipped, 100);
    EXPECT_GT(at_limit, 100);
    EXPECT_GT(below, 100);
  }
#else
  GTEST_SKIP() << "no SSE2 lanes on this processor: the engine uses the scalar contact only";
#endif
}

// The constant rolling torque (EDEM's standard rolling friction, LIGGGHTS' cdt): mu_r R* F_n against
// the relative rolling velocity whatever its size, none without rolling or twist only, and no
// history; EPSD2 on the same contact starts from zero and builds up over steps.
TEST(DemContact, TheConstantRollingTorqueIsMuRRStarFnAgainstTheRelativeRolling) {
  namespace contact = dem::contact;
  using dem::RollingModel;
  const double mu_r = 0.3, r_eff = 2.5e-3, m_eff = 1e-3, dt = 5e-5, overlap = 1e-5;
  const Vec3 n{0.0, 0.0, 1.0};
  const auto law = [&](RollingModel m) { return contact::make_constants(1e8, 3.8e7, 0.3, dem::Interaction{0.5, 0.268, mu_r}, m); };
  for (const double w : {1e-6, 1.0, 100.0}) {
    const Vec3 wrel{0.6 * w, -0.8 * w, 7.0};  // the twist (along n) does not count
    Vec3 slip{}, roll{};
    const contact::ContactForce cf =
        contact::hertz_mindlin(law(RollingModel::constant_torque), n, overlap, Vec3{}, wrel, r_eff, m_eff, dt, slip, roll);
    const double want = mu_r * r_eff * cf.normal;
    EXPECT_GT(cf.normal, 0.0);
    EXPECT_NEAR(cf.rolling.x, -0.6 * want, 1e-12 * want) << w;
    EXPECT_NEAR(cf.rolling.y, 0.8 * want, 1e-12 * want) << w;
    EXPECT_EQ(cf.rolling.z, 0.0);
    EXPECT_EQ(roll.x, 0.0);  // no history
    EXPECT_EQ(roll.y, 0.0);
    // EPSD2 from rest: a spring, far below the limit after one step at small rates
    Vec3 slip2{}, roll2{};
    const contact::ContactForce e =
        contact::hertz_mindlin(law(RollingModel::epsd2), n, overlap, Vec3{}, wrel, r_eff, m_eff, dt, slip2, roll2);
    if (w == 1e-6) {
      EXPECT_LT(std::sqrt(dem::shapes::dot(e.rolling, e.rolling)), 1e-3 * want);
    }
  }
  Vec3 slip{}, roll{};
  const contact::ContactForce twist = contact::hertz_mindlin(law(RollingModel::constant_torque), n, overlap, Vec3{},
                                                             Vec3{0.0, 0.0, 5.0}, r_eff, m_eff, dt, slip, roll);
  EXPECT_EQ(twist.rolling.x, 0.0);
  EXPECT_EQ(twist.rolling.y, 0.0);
  EXPECT_EQ(twist.rolling.z, 0.0);
}

namespace {
dem::DemParams bond_params() {
  dem::DemParams p = free_params();
  p.soil_soil = {0.5, 0.268, 0.0};
  p.bond = {1e9, 1e9, 1e5, 1e5, 1.0, 1.0};
  p.time_step_s = 1e-5;  // the stiff test bond needs a smaller step than 5e-5 s
  return p;
}
}  // namespace

TEST(DemNeighbours, AFastParticleIsListedTwoCellsOutSoItNeitherMissesAContactNorForcesRebuilds) {
  // A particle at 15 m/s (as bonded soil springs back behind the discs) towards one at rest, 5 mm
  // apart: its half skin at the first rebuild is 32 steps of travel, capped at the two cells' 9.3 mm
  // (8 steps, 6 mm, before), so the pair is listed
  // although the two sit two cells apart (the cells are 14.3 mm in this 100 mm box: 2 x 6.3 mm of
  // contact reach plus the 1 mm skin). The lists must then hold until the spheres touch, and the
  // contact must be there at the first step they overlap. Before the two-cell search a half skin
  // was capped at 1.55 mm, and the approach took four rebuilds.
  for (bool fast_first : {false, true}) {
    dem::DemParams p = free_params();
    p.soil_soil = {0.5, 0.0, 0.0};
    dem::Engine e(p, free_box(), 1);
    const double cell = 0.1 / 7.0;
    const Vec3 rest{-0.05 + 3.0 * cell - 0.0005, 0, 0}, fast{rest.x + 2 * kR + 0.005, 0, 0};
    const std::uint32_t f = fast_first ? e.add_particle(fast, kR) : 1;
    const std::uint32_t r = e.add_particle(rest, kR);
    if (!fast_first) {
      ASSERT_EQ(e.add_particle(fast, kR), f);
    }
    e.set_velocity(f, {-15.0, 0, 0});
    std::uint64_t rebuilds_before_contact = 0;
    bool touched = false;
    for (int n = 0; n < 40; ++n) {
      e.step();
      const double overlap = 2 * kR - (e.positions()[f].x - e.positions()[r].x);
      if (overlap > 0 && !touched) {
        touched = true;
        rebuilds_before_contact = e.counters().neighbour_rebuilds;
      }
      ASSERT_EQ(e.contacts().size(), overlap > 0 ? 1u : 0u) << "step " << n << ", overlap " << overlap;
    }
    EXPECT_TRUE(touched);
    EXPECT_LT(e.velocities()[f].x, 0.0);  // the collision passed momentum on: they separate
    EXPECT_GT(e.velocities()[f].x, e.velocities()[r].x);
    EXPECT_EQ(rebuilds_before_contact, 1u) << (fast_first ? "fast particle first" : "fast particle second");
  }
}

TEST(DemBond, StretchedBondHasStiffnessSnAAndBreaksAtCriticalStress) {
  const dem::DemParams p = bond_params();
  dem::Engine e(p, free_box(), 1);
  const double d0 = 2 * kR + 5e-4;  // 0.5 mm apart: no contact, but within the contact radii (12 mm)
  e.add_particle({0, 0, 0}, kR);
  e.add_particle({d0, 0, 0}, kR);
  ASSERT_EQ(e.form_bonds(), 1u);
  const double v = 1e-3;
  e.set_kinematic(0, {0, 0, 0});
  e.set_kinematic(1, {v, 0, 0});
  const double area = std::numbers::pi * kR * kR;
  double break_stretch = -1.0, last_force = 0.0, last_stretch = 0.0;
  for (int n = 0; n < 20000 && break_stretch < 0; ++n) {
    e.step();
    const auto b = e.bonds();
    const double stretch = e.positions()[1].x - e.positions()[0].x - d0;
    if (b[0].broken) {
      break_stretch = stretch;
    } else {
      last_force = b[0].normal_force_N;
      last_stretch = stretch;
    }
  }
  ASSERT_GT(break_stretch, 0.0) << "the bond never broke";
  // elastic stiffness: tension per stretch = S_n A
  EXPECT_NEAR(-last_force / last_stretch / (p.bond.normal_stiffness_per_area_N_per_m3 * area), 1.0, 0.01);
  // breaks when the normal stress reaches sigma_c: stretch = sigma_c / S_n
  EXPECT_NEAR(break_stretch / (p.bond.critical_normal_stress_Pa / p.bond.normal_stiffness_per_area_N_per_m3), 1.0, 0.01);
  EXPECT_EQ(e.counters().bonds_broken, 1u);

  // pushed back to where it formed: the bond stays broken and never re-forms
  e.set_kinematic(1, {-v, 0, 0});
  for (int n = 0; n < 12000; ++n) e.step();
  EXPECT_LT(e.positions()[1].x - e.positions()[0].x, d0);
  EXPECT_EQ(e.active_bonds(), 0u);
  EXPECT_EQ(e.form_bonds(), 0u);
  EXPECT_TRUE(e.bonds()[0].broken);
}

TEST(DemBond, ShearedBondBreaksAtCriticalShearStress) {
  const dem::DemParams p = bond_params();
  dem::Engine e(p, free_box(), 1);
  const double d0 = 2 * kR + 5e-4;
  e.add_particle({0, 0, 0}, kR);
  e.add_particle({d0, 0, 0}, kR);
  ASSERT_EQ(e.form_bonds(), 1u);
  const double v = 1e-4;
  e.set_kinematic(0, {0, 0, 0});
  e.set_kinematic(1, {0, v, 0});  // sideways: pure shear (no spin)
  double break_slide = -1.0;
  for (int n = 0; n < 200000 && break_slide < 0; ++n) {
    e.step();
    if (e.bonds()[0].broken) break_slide = e.positions()[1].y;
  }
  ASSERT_GT(break_slide, 0.0);
  EXPECT_NEAR(break_slide / (p.bond.critical_shear_stress_Pa / p.bond.shear_stiffness_per_area_N_per_m3), 1.0, 0.01);
}

TEST(DemPenetrometer, ReadsZeroInAir) {
  dem::DemParams p = free_params();
  dem::Engine e(p, dem::Box{}, 1);
  e.add_particle({0.1, 0.1, kR}, kR);  // far from the axis
  dem::Penetrometer cone;
  cone.apex_z_m = 0.05;
  e.set_penetrometer(cone);
  for (int n = 0; n < 2000; ++n) {
    e.step();
    const auto& f = e.penetrometer_force();
    ASSERT_EQ(f.tip_N.z, 0.0);
    ASSERT_EQ(f.shaft_N.x, 0.0);
    ASSERT_EQ(f.tip_contacts + f.shaft_contacts, 0);
  }
}

TEST(DemPenetrometer, TipAndShaftContactsFollowHertz) {
  dem::DemParams p = free_params();
  p.soil_steel = {1.0, 0.0, 0.0};  // no damping, no friction: the pure Hertz force
  dem::Engine e(p, free_box(), 1);
  const double overlap = 1e-4;
  e.add_particle({0, 0, -kR + overlap}, kR);  // under the apex
  e.add_particle({0.0065 + kR - overlap, 0, 0.03}, kR);  // beside the shaft (base radius 6.415 mm)
  e.set_kinematic(0, {});
  e.set_kinematic(1, {});
  dem::Penetrometer cone;
  cone.apex_z_m = 0.0;
  cone.base_radius_m = 0.0065;
  cone.velocity_z_m_per_s = 0.0;
  e.set_penetrometer(cone);
  e.step();
  const double e_star = hertz_e_star(p.soil, p.steel);
  const double f_hertz = 4.0 / 3.0 * e_star * std::sqrt(kR) * std::pow(overlap, 1.5);
  const auto& f = e.penetrometer_force();
  EXPECT_EQ(f.tip_contacts, 1);
  EXPECT_EQ(f.shaft_contacts, 1);
  EXPECT_NEAR(f.tip_N.z / f_hertz, 1.0, 1e-9);  // the apex pushed up
  EXPECT_NEAR(f.shaft_N.x / -f_hertz, 1.0, 1e-9);  // the shaft pushed away from the particle
  EXPECT_NEAR(f.shaft_N.z, 0.0, 1e-12);
}

TEST(DemPacking, SettledBedComesToRest) {
  dem::DemParams p;
  p.bond.normal_stiffness_per_area_N_per_m3 = p.bond.shear_stiffness_per_area_N_per_m3 = 0.0;
  dem::ConeTest t(p, small_setup(), 2);
  t.settle();
  ASSERT_TRUE(t.settled_to_rest());
  double weight = 0.0;
  for (std::uint32_t i = 0; i < t.engine().particle_count(); ++i) weight += t.engine().mass_kg(i) * 9.81;
  // at rest: kinetic energy below 1e-6 of the weight times the bed height
  EXPECT_LT(t.settled_kinetic_energy_J(), 1e-6 * weight * t.bed_surface_m());
  // a random packing of spheres: solid fraction between loose (0.5) and close (0.64)
  const double solid = static_cast<double>(t.engine().particle_count()) * 4.0 / 3.0 * std::numbers::pi * std::pow(kR, 3) /
                       (0.07 * 0.07 * t.bed_surface_m());
  EXPECT_GT(solid, 0.5);
  EXPECT_LT(solid, 0.64);
  for (const auto& x : t.engine().positions()) ASSERT_GT(x.z, 0.0);
}

TEST(DemPacking, ConeTestBondsTheBedAndMeasuresAProfile) {
  dem::DemParams p;
  p.bond.scale = 3.0;
  dem::ConeTest t(p, small_setup(), 2);
  while (t.phase() != dem::ConePhase::done) t.advance(5000);
  EXPECT_GT(t.bonds_formed(), 2 * t.engine().particle_count());
  const auto c = dem::cone_index_curve(t.samples(), t.cone_base_area_m2(), 0.005, 0.02);
  ASSERT_FALSE(c.depth_mm.empty());
  EXPECT_EQ(c.ci_MPa.front(), 0.0);  // the cone starts in air above the bed
  EXPECT_GT(c.depth_mm.back(), 20.0);
  EXPECT_GT(c.mean_0_100mm_MPa, 0.0);
  EXPECT_EQ(c.reading_depth_mm.size(), 1u);  // 0 mm only, for a 20 mm test
}

TEST(DemDeterminism, SameResultWhateverTheThreadCountAndAcrossACheckpoint) {
  dem::DemParams p;
  const auto run = [&](int threads, bool via_checkpoint) {
    dem::ConeTest t(p, small_setup(400, 7), threads);
    t.advance(3000);
    if (via_checkpoint) {
      std::stringstream buf;
      t.save(buf);
      dem::ConeTest r = dem::ConeTest::load(buf, threads);
      r.advance(12000);
      return r.engine().positions();
    }
    t.advance(12000);
    return t.engine().positions();
  };
  const auto a = run(1, false);
  const auto b = run(2, false);
  const auto c = run(2, true);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].x, b[i].x);
    ASSERT_EQ(a[i].z, b[i].z);
    ASSERT_EQ(b[i].x, c[i].x);
    ASSERT_EQ(b[i].z, c[i].z);
  }
}

TEST(DemParams, InvalidValuesAreRefusedNamingTheKey) {
  const auto first = [](dem::DemParams p) {
    const auto v = p.validate();
    return v.empty() ? std::string() : v.front();
  };
  dem::DemParams p;
  EXPECT_TRUE(p.validate().empty());
  p.soil.shear_modulus_Pa = -1.0;
  EXPECT_EQ(first(p).rfind("soil.shear_modulus_Pa: must be > 0", 0), 0u) << first(p);
  p = {};
  p.soil.poisson_ratio = 0.5;
  EXPECT_EQ(first(p).rfind("soil.poisson_ratio: must lie in (-1, 0.5)", 0), 0u);
  p.soil.poisson_ratio = -1.0;
  EXPECT_EQ(first(p).rfind("soil.poisson_ratio", 0), 0u);
  p = {};
  p.soil_soil.static_friction = -0.1;
  EXPECT_EQ(first(p).rfind("soil_soil.static_friction: must be >= 0", 0), 0u);
  p = {};
  p.time_step_s = 1e-3;  // beyond 40% of the Rayleigh step (7.8e-4 s)
  EXPECT_NE(first(p).find("simulation.time_step_s: unstable"), std::string::npos) << first(p);
  p = {};
  p.bond.scale = 1e6;  // bonds so stiff that 5e-5 s is unstable
  EXPECT_NE(first(p).find("unstable with these bonds"), std::string::npos) << first(p);
  EXPECT_THROW(dem::Engine(p, dem::Box{}, 1), ntsu::InputError);

  dem::ConeTestSetup s;
  s.particles = 200000;  // more than a 300 x 300 x 600 mm bin holds
  const auto sv = s.validate(dem::DemParams{});
  ASSERT_FALSE(sv.empty());
  EXPECT_EQ(sv.front().rfind("test.particles: more particles than fit", 0), 0u) << sv.front();
}

TEST(DemParams, ParameterFilesAreCheckedWithFileLineAndKey) {
  const std::string good = ntsu::field_data::format_dem_params(dem::DemParams{}, "test");
  const auto f = ntsu::field_data::parse_dem_params(good, "good.toml");
  EXPECT_EQ(f.params.bond.normal_stiffness_per_area_N_per_m3, 9e5);
  EXPECT_EQ(f.params.soil.poisson_ratio, 0.38);
  std::string bad = good;
  bad.replace(bad.find("poisson_ratio = 0.38"), 20, "poisson_ratio = 0.7");
  try {
    (void)ntsu::field_data::parse_dem_params(bad, "bad.toml");
    FAIL() << "accepted a Poisson ratio of 0.7";
  } catch (const ntsu::field_data::CardError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("soil.poisson_ratio: must lie in (-1, 0.5) (got 0.7)"), std::string::npos) << e.what();
  }
  const std::string crowded = good + "\n[test]\nparticles = 900000\nbin_length_mm = 300\nbin_width_mm = 300\nbin_height_mm = 600\n";
  try {
    (void)ntsu::field_data::parse_dem_params(crowded, "crowded.toml");
    FAIL() << "accepted 900000 particles";
  } catch (const ntsu::field_data::CardError& e) {
    EXPECT_NE(std::string(e.what()).find("test.particles: more particles than fit"), std::string::npos) << e.what();
  }
}

TEST(DemParams, TheRollingModelIsOptionalInAParameterFileAndReadBackAsWritten) {
  namespace fd = ntsu::field_data;
  dem::DemParams p;
  const std::string plain = fd::format_dem_params(p, "test");
  EXPECT_EQ(plain.find("rolling_model"), std::string::npos);  // the default is not written
  EXPECT_EQ(fd::parse_dem_params(plain, "plain.toml").params.rolling_model, dem::RollingModel::epsd2);
  p.rolling_model = dem::RollingModel::constant_torque;
  const std::string cdt = fd::format_dem_params(p, "test");
  EXPECT_NE(cdt.find("rolling_model = \"constant_torque\""), std::string::npos) << cdt;
  EXPECT_EQ(fd::parse_dem_params(cdt, "cdt.toml").params.rolling_model, dem::RollingModel::constant_torque);
  std::string bad = cdt;
  bad.replace(bad.find("constant_torque"), 15, "viscous");
  try {
    (void)fd::parse_dem_params(bad, "bad.toml");
    FAIL() << "accepted rolling_model = \"viscous\"";
  } catch (const fd::CardError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.toml:"), std::string::npos) << m;
    EXPECT_NE(m.find("simulation.rolling_model: must be \"epsd2\" or \"constant_torque\" (got \"viscous\")"), std::string::npos)
        << m;
  }
  std::string number = cdt;
  number.replace(number.find("\"constant_torque\""), 17, "1");
  EXPECT_THROW((void)fd::parse_dem_params(number, "number.toml"), fd::CardError);
}

TEST(DemParams, ACheckpointKeepsTheRollingModel) {
  for (const auto m : {dem::RollingModel::epsd2, dem::RollingModel::constant_torque}) {
    dem::DemParams p = free_params();
    p.rolling_model = m;
    dem::Engine e(p, dem::Box{}, 1);
    (void)e.add_particle({0.0, 0.0, 0.1}, kR);
    e.step(3);
    std::stringstream buf;
    e.save(buf);
    EXPECT_EQ(dem::Engine::load(buf, 1).params().rolling_model, m);
  }
}

TEST(DemParams, StudySetsComeFromTheReferenceTables) {
  const auto cal = ntsu::field_data::study_dem_params("calibrated");
  const dem::DemParams defaults;
  EXPECT_EQ(cal.soil.shear_modulus_Pa, defaults.soil.shear_modulus_Pa);
  EXPECT_EQ(cal.bond.critical_normal_stress_Pa, 3e5);
  EXPECT_EQ(ntsu::field_data::study_dem_params("scaled_1").bond.normal_stiffness_per_area_N_per_m3, 5e5);
  EXPECT_EQ(ntsu::field_data::study_dem_params("scaled_2").bond.critical_shear_stress_Pa, 5e5);
  EXPECT_THROW((void)ntsu::field_data::study_dem_params("softest"), ntsu::InputError);
}

// Issue 11, item 0: each set bonded at its own calibrated scale, and each scale is its report's.
TEST(DemParams, EachSetIsBondedAtItsCalibratedScale) {
  namespace fd = ntsu::field_data;
  for (const char* set : {"calibrated", "scaled_1", "scaled_2"}) {
    SCOPED_TRACE(set);
    const fd::SetBondScale sc = fd::set_bond_scale(set);
    const dem::DemParams p = fd::soil_set_params(set), table = fd::study_dem_params(set);
    EXPECT_EQ(p.bond.scale, sc.scale);
    EXPECT_EQ(table.bond.scale, 1.0);  // the tables' own values stay as published
    EXPECT_EQ(p.bond.normal_stiffness_per_area_N_per_m3, table.bond.normal_stiffness_per_area_N_per_m3);
    EXPECT_TRUE(dem::differing_contact_keys(p, table).empty());
    // the shipped file equals the embedded one
    EXPECT_EQ(fd::parse_set_bond_scales(fd::read_text_file(NTSU_SOURCE_DIR "/field_data/dem/bond_scales.toml"), "f")
                  .at(set == std::string("calibrated") ? 0 : set == std::string("scaled_1") ? 1 : 2).scale,
              sc.scale);
    // the entry is what its calibration report found, and that report is on target
    const auto report = nlohmann::json::parse(
        fd::read_text_file(std::string(NTSU_SOURCE_DIR "/") + sc.report + "/calibration.json"));
    EXPECT_EQ(report.at("best_scale").get<double>(), sc.scale);
    EXPECT_TRUE(report.at("converged").get<bool>());
    EXPECT_EQ(report.at("target").get<std::string>(), sc.target);
    double best_level = 0.0;
    for (const auto& e : report.at("evaluations"))
      if (e.at("scale").get<double>() == sc.scale) best_level = e.at("level").get<double>();
    EXPECT_DOUBLE_EQ(best_level, sc.level);
    EXPECT_LT(std::abs(sc.level - 1.0), 0.03);
    const auto target = fd::load_cone_target(std::string(NTSU_SOURCE_DIR "/") + sc.target);
    for (double ci : target.ci_MPa) EXPECT_EQ(ci, sc.target_MPa);
    EXPECT_EQ(report.at("inputs").at("set").get<std::string>(), set);
  }
  EXPECT_THROW((void)fd::set_bond_scale("softest"), ntsu::InputError);
}

TEST(DemParams, BondScalesFileIsReadStrictly) {
  namespace fd = ntsu::field_data;
  const std::string good = fd::read_text_file(NTSU_SOURCE_DIR "/field_data/dem/bond_scales.toml");
  std::string bad = good;
  bad.replace(bad.find("[scaled_1]\nscale = "), std::string("[scaled_1]\nscale = ").size(), "[scaled_1]\nscale = -");
  try {
    (void)fd::parse_set_bond_scales(bad, "scales.toml");
    FAIL() << "accepted a negative scale";
  } catch (const fd::CardError& e) {
    EXPECT_NE(std::string(e.what()).find("scales.toml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("scaled_1.scale: must be in (0, 100]"), std::string::npos) << e.what();
  }
  std::string missing = good;
  missing.erase(missing.find("[scaled_2]"));
  EXPECT_THROW((void)fd::parse_set_bond_scales(missing, "scales.toml"), fd::CardError);
  EXPECT_THROW((void)fd::parse_set_bond_scales(good + "\n[scaled_3]\nscale = 1\n", "scales.toml"), fd::CardError);
}

TEST(DemCalibration, TargetProfileIsReadWithFileAndLine) {
  using ntsu::field_data::parse_cone_target;
  const auto t = parse_cone_target("# measured\nsite,depth_mm,ci_MPa\nA,0,0.1\nA, 50 ,\"0.2\"\nA,100,0.3\n", "t.csv");
  EXPECT_EQ(t.depth_mm, (std::vector<double>{0.0, 50.0, 100.0}));
  EXPECT_EQ(t.ci_MPa, (std::vector<double>{0.1, 0.2, 0.3}));
  const auto message = [](const std::string& text) {
    try {
      (void)parse_cone_target(text, "t.csv");
    } catch (const ntsu::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("depth,ci\n0,0.1\n").find("t.csv:1: the header needs the columns depth_mm and ci_MPa"),
            std::string::npos);
  EXPECT_NE(message("depth_mm,ci_MPa\n0,0.1\n25,-1\n").find("t.csv:3: ci_MPa must be in (0, 20] (got -1)"),
            std::string::npos);
  EXPECT_NE(message("depth_mm,ci_MPa\n0,0.1\n2000,1\n").find("t.csv:3: depth_mm must be in [0, 1000]"),
            std::string::npos);
  EXPECT_NE(message("depth_mm,ci_MPa\n10,0.1\n10,1\n").find("t.csv:3: depth_mm must increase (got 10 after 10)"),
            std::string::npos);
  EXPECT_NE(message("depth_mm,ci_MPa\n0,0.1\n5,x\n").find("t.csv:3: column 'ci_MPa': 'x' is not a number"),
            std::string::npos);
  EXPECT_NE(message("depth_mm,ci_MPa\n").find("t.csv: empty table"), std::string::npos);
}

TEST(DemCalibration, RecoversAKnownBondScale) {
  // the target: the module's own mean profile at a known scale, on the same packings
  dem::DemParams p;
  dem::DemParams unbonded = p;
  unbonded.bond.normal_stiffness_per_area_N_per_m3 = unbonded.bond.shear_stiffness_per_area_N_per_m3 = 0.0;
  std::vector<dem::ConeTest> beds;
  for (std::uint64_t seed : {1, 2}) {
    beds.emplace_back(unbonded, small_setup(500, seed), 2);
    beds.back().settle();
  }
  const auto profiles = [&](double scale) {
    std::vector<dem::ConeIndexCurve> out;
    dem::BondParams b = p.bond;
    b.scale = scale;
    for (const auto& bed : beds) {
      dem::ConeTest t(bed, b);
      while (t.phase() != dem::ConePhase::done) t.advance(10000);
      out.push_back(dem::cone_index_curve(t.samples(), t.cone_base_area_m2(), 0.005, 0.02));
    }
    return out;
  };
  const double known = 4.0;
  dem::CalibrationTarget target;
  for (double d : {0.0, 5.0, 10.0, 15.0, 20.0}) target.depth_mm.push_back(d);
  const auto known_curves = profiles(known);
  const auto e = dem::evaluate_against({target.depth_mm, std::vector<double>(5, 1.0)}, known, known_curves);
  target.ci_MPa = e.ci_mean_MPa;
  dem::CalibrationSettings s;
  s.initial_scale = 1.0;
  s.tolerance = 0.005;
  s.max_evaluations = 10;
  const auto r = dem::calibrate_bond_scale(target, profiles, s);
  ASSERT_TRUE(r.converged) << r.evaluations.size() << " evaluations, best level " << r.best_evaluation().level;
  EXPECT_NEAR(r.best_evaluation().scale / known, 1.0, 0.05) << "found " << r.best_evaluation().scale;
  EXPECT_LE(r.evaluations.size(), 8u);
}

TEST(DemCone, BedSurfaceIsTheMeanTopOfEveryWholeColumn) {
  // one particle in each 10 mm column of a 300 x 300 mm bin (10 mm edges left out: 28 x 28
  // columns), tops at 50 mm except along the last column in x, at 80 mm
  const double r = 0.004;
  dem::Engine e(free_params(), ntsu::test::free_dem_box(0.15), 1);
  for (int cx = 0; cx < 28; ++cx)
    for (int cy = 0; cy < 28; ++cy) {
      const double top = cx == 27 ? 0.08 : 0.05;
      e.add_particle({-0.14 + 0.01 * (cx + 0.5), -0.14 + 0.01 * (cy + 0.5), top - r}, r);
    }
  EXPECT_NEAR(dem::bed_surface_height_m(e), (27.0 * 0.05 + 0.08) / 28.0, 1e-12);
}
