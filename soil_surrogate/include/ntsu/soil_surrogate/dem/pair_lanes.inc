// The soil-soil pair contact of contact_law.hpp for kLanes pairs at once, one in each lane of the
// register type D. Included (only) by contact_law.hpp inside a namespace that defines kLanes, D and
// splat, gather, scatter, sqrt, the bit operations, less, greater and any; there it may be compiled
// for another instruction set (AVX).
//
// Each lane does the same IEEE operations in the same order as pair_contact and hertz_mindlin:
// products and sums associate as they are written there, negation flips the sign bit (as the
// scalar's does, signed zeros included), and a branch becomes a select between both results (a
// result that no lane takes is not computed). So every lane's result is bit-identical to
// pair_contact's for its pair.

struct V {
  D x, y, z;
};
inline V operator+(const V& a, const V& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V operator-(const V& a, const V& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V operator*(D s, const V& a) { return {s * a.x, s * a.y, s * a.z}; }
inline D neg(D a) { return xor_bits(a, splat(-0.0)); }
inline D dot(const V& a, const V& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V cross(const V& a, const V& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V turn_into_plane(const V& a, const V& n) { return a - dot(a, n) * n; }
/// Lane by lane mask ? a : b (a mask lane is all ones or all zeros, as the comparisons give).
inline D select(D mask, D a, D b) { return or_bits(and_bits(mask, a), andnot_bits(mask, b)); }
inline V select(D mask, const V& a, const V& b) {
  return {select(mask, a.x, b.x), select(mask, a.y, b.y), select(mask, a.z, b.z)};
}
template <class F>
inline V gather_vec(F&& lane) {
  return {gather([&](int l) { return lane(l).x; }), gather([&](int l) { return lane(l).y; }),
          gather([&](int l) { return lane(l).z; })};
}
template <class G>
inline void scatter_vec(const V& a, G&& lane) {
  scatter(a.x, [&](int l, double v) { lane(l).x = v; });
  scatter(a.y, [&](int l, double v) { lane(l).y = v; });
  scatter(a.z, [&](int l, double v) { lane(l).z = v; });
}

/// kLanes touching pairs, lane l exactly as pair_contact(c, dt, input l, slip, roll). `pairs` gives
/// each lane's inputs (d, dist2, rsum, ri, rj, inv_mi, inv_mj, vi, vj, wi, wj: as in PairInput),
/// its history (slip, roll: references, updated) and where its results go (f_i, t_i, f_j, t_j:
/// references). The lanes may not share a history, except that a lane may repeat another's
/// inputs, history and destinations (the same values are then written twice).
template <class Pairs>
inline void pair_contacts(const ContactConstants& c, double dt, Pairs& pairs) {
#define NTSU_LANES_D(name) gather([&](int l) { return pairs.name(l); })
#define NTSU_LANES_V(name) gather_vec([&](int l) { return pairs.name(l); })
  const D one = splat(1.0), half = splat(0.5), zero = splat(0.0);

  const V d = NTSU_LANES_V(d);
  const D dist = sqrt(NTSU_LANES_D(dist2));
  const V nrm = (one / dist) * d;
  const D rsum = NTSU_LANES_D(rsum), ri = NTSU_LANES_D(ri), rj = NTSU_LANES_D(rj);
  const D overlap = rsum - dist;
  const D ai = ri - half * overlap, aj = rj - half * overlap;
  const V wi = NTSU_LANES_V(wi), wj = NTSU_LANES_V(wj);
  const V vc = NTSU_LANES_V(vi) - NTSU_LANES_V(vj) - cross(ai * wi + aj * wj, nrm);
  const D r_eff = ri * rj / rsum;
  const D m_eff = one / (NTSU_LANES_D(inv_mi) + NTSU_LANES_D(inv_mj));
  const V wrel = wi - wj;

  // hertz_mindlin, lane by lane
  const D sn = splat(2.0 * c.e_star) * sqrt(r_eff * overlap);
  const D st = splat(c.st_per_sn) * sn;
  const D damp_n = splat(c.gamma) * sqrt(m_eff * sn);
  const D vn = dot(vc, nrm);
  const V vt = vc - vn * nrm;
  D fn = splat(2.0 / 3.0) * sn * overlap - damp_n * vn;
  fn = andnot_bits(less(fn, zero), fn);  // fn < 0 -> +0

  V slip = turn_into_plane(NTSU_LANES_V(slip), nrm) + splat(dt) * vt;
  const D limit = splat(c.mu) * fn;
  const D limit2 = limit * limit;
  const V ft_spring = neg(st) * slip;
  const D ft2 = dot(ft_spring, ft_spring);
  const D sliding = greater(ft2, limit2);
  V ft_slide = ft_spring;
  if (any(sliding)) {
    const D s = limit / sqrt(ft2);
    slip = select(sliding, s * slip, slip);
    ft_slide = s * ft_spring;
  }
  V ft_stick = ft_spring - (splat(c.sqrt_st_per_sn) * damp_n) * vt;
  const D mag2 = dot(ft_stick, ft_stick);
  const D capped = andnot_bits(sliding, greater(mag2, limit2));
  if (any(capped)) ft_stick = select(capped, (limit / sqrt(mag2)) * ft_stick, ft_stick);
  const V ft = select(sliding, ft_slide, ft_stick);
  const V force = fn * nrm + ft;

  V rolling{zero, zero, zero};
  if (c.mu_r > 0.0 && c.constant_rolling) {
    const V wr = wrel - dot(wrel, nrm) * nrm;
    const D w2 = dot(wr, wr);
    const D turning = greater(w2, zero);
    if (any(turning)) {
      const D s = neg(splat(c.mu_r) * r_eff * fn) / sqrt(w2);
      rolling = select(turning, s * wr, rolling);
    }
  } else if (c.mu_r > 0.0) {
    const V wr = wrel - dot(wrel, nrm) * nrm;
    const D mu_r = splat(c.mu_r);
    const D kr = splat(2.25) * sn * mu_r * mu_r * r_eff * r_eff;
    V roll = turn_into_plane(NTSU_LANES_V(roll), nrm) - (kr * splat(dt)) * wr;
    const D rlimit = mu_r * r_eff * fn;
    const D rm2 = dot(roll, roll);
    const D over = greater(rm2, rlimit * rlimit);
    if (any(over)) roll = select(over, (rlimit / sqrt(rm2)) * roll, roll);
    scatter_vec(roll, [&](int l) -> Vec3& { return pairs.roll(l); });
    rolling = roll;
  }
  scatter_vec(slip, [&](int l) -> Vec3& { return pairs.slip(l); });

  const V nxt = cross(nrm, ft);
  scatter_vec(force, [&](int l) -> Vec3& { return pairs.f_i(l); });
  scatter_vec(neg(ai) * nxt + rolling, [&](int l) -> Vec3& { return pairs.t_i(l); });
  scatter_vec(V{neg(force.x), neg(force.y), neg(force.z)}, [&](int l) -> Vec3& { return pairs.f_j(l); });
  scatter_vec(neg(aj) * nxt - rolling, [&](int l) -> Vec3& { return pairs.t_j(l); });
#undef NTSU_LANES_D
#undef NTSU_LANES_V
}
