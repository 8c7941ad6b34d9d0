#pragma once
/// The engine's contact law (MODEL.md section 8): Hertz-Mindlin without slip, with restitution
/// damping, a Coulomb limit and rolling friction (EPSD2, or a constant torque), and the soil-soil
/// pair contact built on it.
///
/// The pair contact comes twice: `pair_contact` for one pair, and `lanes2::pair_contacts` and
/// `lanes4::pair_contacts` for two or four pairs at once in the lanes of an SSE2 or AVX register
/// (pair_lanes.inc). These do, lane by lane, the same IEEE operations in the same order as the
/// first (its branches become lane selects), so all give bit-identical results. The engine's pair
/// pass uses them because the square roots and divisions of one contact depend on each other,
/// and the contacts in one register take the time of one. tests/test_dem.cpp checks the identity
/// on random and edge-case contacts.

#include <cmath>

#include "ntsu/soil_surrogate/dem/params.hpp"
#include "ntsu/soil_surrogate/dem/shapes.hpp"
#include "ntsu/soil_surrogate/dem/vec3.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#define NTSU_DEM_PAIR_LANES 1
#else
#define NTSU_DEM_PAIR_LANES 0
#endif
// the AVX lanes need GCC's target pragma (clang builds, such as the fuzzers, use the SSE2 ones)
#if NTSU_DEM_PAIR_LANES && defined(__GNUC__) && !defined(__clang__)
#define NTSU_DEM_PAIR_LANES_AVX 1
#else
#define NTSU_DEM_PAIR_LANES_AVX 0
#endif

namespace ntsu::soil_surrogate::dem::contact {

using shapes::cross;
using shapes::dot;
using shapes::operator+;
using shapes::operator-;
using shapes::operator*;
using shapes::operator+=;
using shapes::operator-=;

/// Removes the component of a along the unit normal n (the history vector turns with the contact
/// plane; over one step the turn is tiny, so the length change is of second order).
inline Vec3 turn_into_plane(Vec3 a, Vec3 n) { return a - dot(a, n) * n; }

/// Material constants of one kind of contact.
struct ContactConstants {
  double e_star, g_star, gamma, mu, mu_r;
  double st_per_sn, sqrt_st_per_sn;  ///< tangential over normal stiffness, and its root
  bool constant_rolling;             ///< RollingModel::constant_torque instead of EPSD2
};

inline ContactConstants make_constants(double e_star, double g_star, double gamma, const Interaction& i,
                                       RollingModel rolling = RollingModel::epsd2) {
  const double st_per_sn = 4.0 * g_star / e_star;  // 8 G* sqrt(R d) / (2 E* sqrt(R d))
  return {e_star,    g_star, gamma, i.static_friction, i.rolling_friction, st_per_sn, std::sqrt(st_per_sn),
          rolling == RollingModel::constant_torque};
}

/// Result of one Hertz-Mindlin contact on the first body.
struct ContactForce {
  Vec3 force;       ///< on the first body
  Vec3 tangential;  ///< its tangential part
  Vec3 rolling;     ///< rolling torque on the first body
  double normal;
};

/// Hertz-Mindlin (no slip) with restitution damping, Coulomb limit and rolling friction: EPSD2, or
/// with c.constant_rolling a constant torque mu_r R* F_n against the relative rolling velocity.
/// n points from the second body to the first, vc is the velocity of the first body's contact
/// point relative to the second's, wrel the relative angular velocity; slip and roll are the
/// contact's history, updated here (roll only by EPSD2: the constant torque has none).
inline ContactForce hertz_mindlin(const ContactConstants& c, Vec3 n, double overlap, Vec3 vc, Vec3 wrel,
                                  double r_eff, double m_eff, double dt, Vec3& slip, Vec3& roll) {
  ContactForce out{};
  const double sn = shapes::hertz_normal_stiffness_N_per_m(c.e_star, r_eff, overlap);
  const double st = c.st_per_sn * sn;
  const double damp_n = c.gamma * std::sqrt(m_eff * sn);
  const double vn = dot(vc, n);
  const Vec3 vt = vc - vn * n;
  double fn = (2.0 / 3.0) * sn * overlap - damp_n * vn;
  if (fn < 0.0) fn = 0.0;
  out.normal = fn;

  // tangential spring, turned with the contact plane, capped at mu F_n
  slip = turn_into_plane(slip, n) + dt * vt;
  const double limit = c.mu * fn;
  Vec3 ft = -st * slip;
  const double ft2 = dot(ft, ft);
  if (ft2 > limit * limit) {
    const double s = limit / std::sqrt(ft2);
    slip = s * slip;
    ft = s * ft;
  } else {
    ft -= (c.sqrt_st_per_sn * damp_n) * vt;
    const double mag2 = dot(ft, ft);
    if (mag2 > limit * limit) ft = (limit / std::sqrt(mag2)) * ft;
  }
  out.tangential = ft;
  out.force = fn * n + ft;

  if (c.mu_r > 0.0 && c.constant_rolling) {
    // rolling resistance: a constant torque against the relative rolling (twist removed); none
    // while the two do not roll on each other
    const Vec3 wr = wrel - dot(wrel, n) * n;
    const double w2 = dot(wr, wr);
    if (w2 > 0.0) out.rolling = (-(c.mu_r * r_eff * fn) / std::sqrt(w2)) * wr;
  } else if (c.mu_r > 0.0) {
    // rolling resistance: elastic-plastic spring on the relative rolling (twist removed)
    const Vec3 wr = wrel - dot(wrel, n) * n;
    const double kr = 2.25 * sn * c.mu_r * c.mu_r * r_eff * r_eff;
    roll = turn_into_plane(roll, n) - (kr * dt) * wr;
    const double rlimit = c.mu_r * r_eff * fn;
    const double rm2 = dot(roll, roll);
    if (rm2 > rlimit * rlimit) roll = (rlimit / std::sqrt(rm2)) * roll;
    out.rolling = roll;
  }
  return out;
}

/// One touching soil-soil pair: d = x_i - x_j with dist2 = |d|^2 < rsum^2 = (r_i + r_j)^2.
struct PairInput {
  Vec3 d;
  double dist2, rsum, ri, rj, inv_mi, inv_mj;
  Vec3 vi, vj, wi, wj;
};
/// Force and torque of a pair on each of its particles.
struct PairOutput {
  Vec3 f_i, t_i, f_j, t_j;
};

/// The contact of one touching pair; slip and roll are its history, updated here.
inline PairOutput pair_contact(const ContactConstants& c, double dt, const PairInput& p, Vec3& slip, Vec3& roll) {
  const double dist = std::sqrt(p.dist2);
  const Vec3 nrm = (1.0 / dist) * p.d;
  const double overlap = p.rsum - dist;
  const double ai = p.ri - 0.5 * overlap, aj = p.rj - 0.5 * overlap;
  const Vec3 vc = p.vi - p.vj - cross(ai * p.wi + aj * p.wj, nrm);
  const double r_eff = p.ri * p.rj / p.rsum;
  const double m_eff = 1.0 / (p.inv_mi + p.inv_mj);
  const ContactForce cf = hertz_mindlin(c, nrm, overlap, vc, p.wi - p.wj, r_eff, m_eff, dt, slip, roll);
  const Vec3 nxt = cross(nrm, cf.tangential);
  return {cf.force, -ai * nxt + cf.rolling, -cf.force, -aj * nxt - cf.rolling};
}

#if NTSU_DEM_PAIR_LANES
/// Two pairs at once in SSE2 registers (every x86-64 processor has them).
namespace lanes2 {
constexpr int kLanes = 2;
using D = __m128d;
inline D splat(double a) { return _mm_set1_pd(a); }
template <class F>
inline D gather(F&& lane) {
  return _mm_set_pd(lane(1), lane(0));
}
template <class G>
inline void scatter(D a, G&& lane) {
  lane(0, _mm_cvtsd_f64(a));
  lane(1, _mm_cvtsd_f64(_mm_unpackhi_pd(a, a)));
}
inline D sqrt(D a) { return _mm_sqrt_pd(a); }
inline D xor_bits(D a, D b) { return _mm_xor_pd(a, b); }
inline D and_bits(D a, D b) { return _mm_and_pd(a, b); }
inline D andnot_bits(D a, D b) { return _mm_andnot_pd(a, b); }  // ~a & b
inline D or_bits(D a, D b) { return _mm_or_pd(a, b); }
inline D less(D a, D b) { return _mm_cmplt_pd(a, b); }
inline D greater(D a, D b) { return _mm_cmpgt_pd(a, b); }
inline bool any(D mask) { return _mm_movemask_pd(mask) != 0; }
#include "ntsu/soil_surrogate/dem/pair_lanes.inc"
}  // namespace lanes2

#if NTSU_DEM_PAIR_LANES_AVX
/// Four pairs at once in AVX registers: compiled for AVX here only, and called only where the
/// processor has it (see has_avx).
#pragma GCC push_options
#pragma GCC target("avx")
namespace lanes4 {
constexpr int kLanes = 4;
using D = __m256d;
inline D splat(double a) { return _mm256_set1_pd(a); }
template <class F>
inline D gather(F&& lane) {
  return _mm256_set_pd(lane(3), lane(2), lane(1), lane(0));
}
template <class G>
inline void scatter(D a, G&& lane) {
  const __m128d lo = _mm256_castpd256_pd128(a), hi = _mm256_extractf128_pd(a, 1);
  lane(0, _mm_cvtsd_f64(lo));
  lane(1, _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)));
  lane(2, _mm_cvtsd_f64(hi));
  lane(3, _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi)));
}
inline D sqrt(D a) { return _mm256_sqrt_pd(a); }
inline D xor_bits(D a, D b) { return _mm256_xor_pd(a, b); }
inline D and_bits(D a, D b) { return _mm256_and_pd(a, b); }
inline D andnot_bits(D a, D b) { return _mm256_andnot_pd(a, b); }
inline D or_bits(D a, D b) { return _mm256_or_pd(a, b); }
inline D less(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
inline D greater(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
inline bool any(D mask) { return _mm256_movemask_pd(mask) != 0; }
#include "ntsu/soil_surrogate/dem/pair_lanes.inc"
}  // namespace lanes4
#pragma GCC pop_options
#endif

/// Whether this processor (and its operating system) runs AVX: lanes4 may be called.
inline bool has_avx() {
#if NTSU_DEM_PAIR_LANES_AVX
  static const bool avx = __builtin_cpu_supports("avx");
  return avx;
#else
  return false;
#endif
}
#endif

}  // namespace ntsu::soil_surrogate::dem::contact
