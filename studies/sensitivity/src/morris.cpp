// Morris elementary effects (morris.hpp).
#include "ntsu/sensitivity/morris.hpp"
#include "ntsu/join.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "ntsu/errors.hpp"
#include "ntsu/soil_surrogate/terrain.hpp"
#include "ntsu/support/jobs.hpp"
#include "ntsu/support/random.hpp"

namespace ntsu::studies {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMaxDistanceTerms = 2e10;  // coordinate terms of the distance matrix: about 4 s on 2 cores

/// The coordinate terms of the distances among n trajectories of k factors.
double distance_terms(std::size_t n, std::size_t k) {
  const double nd = static_cast<double>(n), kd = static_cast<double>(k);
  return nd * (nd - 1.0) / 2.0 * (kd + 1.0) * (kd + 1.0) * kd;
}

void throw_problems(const std::vector<MorrisFactor>& factors, const MorrisOptions& o) {
  const auto p = morris_problems(factors, o);
  if (!p.empty()) throw InputError(join_lines(p));
}

/// One random trajectory: levels as integers (exact grid values), a direction per factor, an order.
MorrisTrajectory draw_trajectory(std::mt19937_64& rng, std::size_t k, int levels) {
  const auto half = static_cast<std::uint64_t>(levels / 2);  // the jump, in levels; also the lower half's size
  const double top = static_cast<double>(levels - 1);
  std::vector<std::uint64_t> level(k);
  std::vector<bool> up(k);
  for (std::size_t j = 0; j < k; ++j) {
    level[j] = uniform_below(rng, half);
    up[j] = (rng() >> 63) != 0;
    if (!up[j]) level[j] += half;  // a factor going down starts Delta above its base
  }
  MorrisTrajectory t;
  t.order.resize(k);
  std::iota(t.order.begin(), t.order.end(), std::size_t{0});
  for (std::size_t i = k; i-- > 1;) std::swap(t.order[i], t.order[uniform_below(rng, i + 1)]);  // Fisher-Yates
  const auto unit = [&] {
    std::vector<double> x(k);
    for (std::size_t j = 0; j < k; ++j) x[j] = static_cast<double>(level[j]) / top;
    return x;
  };
  t.points.push_back(unit());
  for (std::size_t j : t.order) {
    level[j] = up[j] ? level[j] + half : level[j] - half;
    t.points.push_back(unit());
  }
  return t;
}

double spread_of(const std::vector<std::size_t>& set, const std::vector<double>& dist, std::size_t m) {
  double s = 0.0;
  for (std::size_t a = 0; a < set.size(); ++a)
    for (std::size_t b = a + 1; b < set.size(); ++b) s += dist[set[a] * m + set[b]] * dist[set[a] * m + set[b]];
  return std::sqrt(s);
}

/// Campolongo's selection, greedily (see morris.hpp): r of the candidates, in ascending order.
std::vector<std::size_t> select_spread(const std::vector<MorrisTrajectory>& cand, std::size_t r, int jobs,
                                       std::vector<double>& dist) {
  const std::size_t m = cand.size();
  dist.assign(m * m, 0.0);
  parallel_for(m, jobs, [&](std::size_t a) {
    for (std::size_t b = a + 1; b < m; ++b) dist[a * m + b] = dist[b * m + a] = trajectory_distance(cand[a], cand[b]);
  });
  std::size_t first = 0, second = 1;
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a + 1; b < m; ++b)
      if (dist[a * m + b] > dist[first * m + second]) first = a, second = b;
  std::vector<std::size_t> chosen{first, second};
  std::vector<char> in(m, 0);
  in[first] = in[second] = 1;
  std::vector<double> gain(m, 0.0);  // squared distance to those chosen
  for (std::size_t c = 0; c < m; ++c)
    gain[c] = dist[c * m + first] * dist[c * m + first] + dist[c * m + second] * dist[c * m + second];
  while (chosen.size() < r) {
    std::size_t best = m;
    for (std::size_t c = 0; c < m; ++c)
      if (!in[c] && (best == m || gain[c] > gain[best])) best = c;
    chosen.push_back(best);
    in[best] = 1;
    for (std::size_t c = 0; c < m; ++c) gain[c] += dist[c * m + best] * dist[c * m + best];
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

}  // namespace

std::vector<std::string> morris_problems(const std::vector<MorrisFactor>& factors, const MorrisOptions& o) {
  std::vector<std::string> p;
  if (o.levels < 2 || o.levels > 1000 || o.levels % 2 != 0)
    p.push_back(fmt::format("levels: p must be even, in [2, 1000] (got {}; e.g. 4)", o.levels));
  if (o.trajectories < 2 || o.trajectories > 100000)
    p.push_back(fmt::format("trajectories: r must be in [2, 100000] (got {}; e.g. 20)", o.trajectories));
  if (o.candidates != 0 && (o.candidates <= o.trajectories || o.candidates > 10000))
    p.push_back(fmt::format("candidates: 0 (no optimization) or more than the {} trajectories, at most 10000 (got {})",
                            o.trajectories, o.candidates));
  if (o.candidates > o.trajectories && o.candidates <= 10000 && distance_terms(o.candidates, factors.size()) > kMaxDistanceTerms) {
    std::size_t most = o.trajectories + 1;
    while (distance_terms(most + 1, factors.size()) <= kMaxDistanceTerms) ++most;
    p.push_back(fmt::format("candidates: {} candidates of {} factors take {:.2g} distance terms, more than {:.0e}; "
                            "at most {} candidates for {} factors",
                            o.candidates, factors.size(), distance_terms(o.candidates, factors.size()),
                            kMaxDistanceTerms, most, factors.size()));
  }
  if (factors.size() < 2) p.push_back(fmt::format("factors: at least 2 are needed (got {})", factors.size()));
  if (factors.size() > 10000) p.push_back(fmt::format("factors: at most 10000 (got {})", factors.size()));
  for (const MorrisFactor& f : factors) {
    if (!(std::isfinite(f.low) && std::isfinite(f.high) && f.low < f.high))
      p.push_back(fmt::format("factor '{}': its range needs low < high, both finite (got low {}, high {})", f.name,
                              f.low, f.high));
  }
  if (o.bootstrap < 0 || o.bootstrap > 100000)
    p.push_back(fmt::format("bootstrap: must be >= 0, at most 100000 (got {})", o.bootstrap));
  return p;
}

double trajectory_distance(const MorrisTrajectory& a, const MorrisTrajectory& b) {
  double d = 0.0;
  for (const auto& x : a.points) {
    for (const auto& y : b.points) {
      double s = 0.0;
      for (std::size_t j = 0; j < x.size(); ++j) s += (x[j] - y[j]) * (x[j] - y[j]);
      d += std::sqrt(s);
    }
  }
  return d;
}

MorrisDesign morris_design(const std::vector<MorrisFactor>& factors, const MorrisOptions& o) {
  throw_problems(factors, o);
  const std::size_t k = factors.size();
  MorrisDesign d;
  d.delta = static_cast<double>(o.levels) / (2.0 * static_cast<double>(o.levels - 1));
  std::mt19937_64 rng(o.seed);
  const std::size_t drawn = o.candidates > 0 ? o.candidates : o.trajectories;
  std::vector<MorrisTrajectory> all;
  all.reserve(drawn);
  for (std::size_t t = 0; t < drawn; ++t) all.push_back(draw_trajectory(rng, k, o.levels));
  std::vector<double> dist;
  if (o.candidates > 0) {
    d.chosen = select_spread(all, o.trajectories, o.jobs, dist);
    for (std::size_t c : d.chosen) d.trajectories.push_back(all[c]);
    d.spread = spread_of(d.chosen, dist, all.size());
  } else if (distance_terms(o.trajectories, k) > kMaxDistanceTerms) {
    d.trajectories = std::move(all);
    d.spread = kNaN;  // not computed: too many trajectories and factors
  } else {
    d.trajectories = std::move(all);
    std::vector<std::size_t> every(d.trajectories.size());
    std::iota(every.begin(), every.end(), std::size_t{0});
    const std::size_t r = d.trajectories.size();
    dist.assign(r * r, 0.0);
    parallel_for(r, o.jobs, [&](std::size_t a) {
      for (std::size_t b = a + 1; b < r; ++b) dist[a * r + b] = trajectory_distance(d.trajectories[a], d.trajectories[b]);
    });
    d.spread = spread_of(every, dist, r);
  }
  return d;
}

MorrisResult morris_effects(const std::vector<MorrisFactor>& factors, const std::vector<std::string>& responses,
                            const MorrisModel& model, const MorrisOptions& o) {
  throw_problems(factors, o);
  if (responses.empty()) throw InputError("responses: at least one is needed");
  const std::size_t k = factors.size(), nr = responses.size();
  MorrisResult res;
  res.factors = factors;
  res.responses = responses;
  res.options = o;
  res.design = morris_design(factors, o);
  const std::size_t r = res.design.trajectories.size(), np = k + 1;

  // every point, scaled to the ranges; row t (k + 1) + s
  std::vector<std::vector<double>> x;
  x.reserve(r * np);
  for (const MorrisTrajectory& t : res.design.trajectories) {
    for (const auto& u : t.points) {
      std::vector<double> v(k);
      for (std::size_t j = 0; j < k; ++j) v[j] = factors[j].low + u[j] * (factors[j].high - factors[j].low);
      x.push_back(std::move(v));
    }
  }
  const ModelValues values = evaluate_model(model, x, nr, o.jobs);
  const std::vector<std::vector<double>>& y = values.y;
  res.evaluations = x.size();
  res.failed_evaluations = values.failed;

  // ee[q][j]: factor j's finite elementary effects on response q, in trajectory order
  std::vector<std::vector<std::vector<double>>> ee(nr, std::vector<std::vector<double>>(k));
  res.effects.resize(nr);
  for (std::size_t q = 0; q < nr; ++q) {
    res.effects[q].response = responses[q];
    res.effects[q].factors.resize(k);
    for (std::size_t t = 0; t < r; ++t) {
      const MorrisTrajectory& tr = res.design.trajectories[t];
      for (std::size_t s = 1; s < np; ++s) {
        const std::size_t j = tr.order[s - 1];
        const double e = (y[t * np + s][q] - y[t * np + s - 1][q]) / (tr.points[s][j] - tr.points[s - 1][j]);
        if (std::isfinite(e)) ee[q][j].push_back(e);
        else ++res.effects[q].factors[j].left_out;
      }
    }
  }
  // the measures and the bootstrap, per (response, factor), each from its own stream
  parallel_for(nr * k, o.jobs, [&](std::size_t c) {
    const std::size_t q = c / k, j = c % k;
    const std::vector<double>& e = ee[q][j];
    MorrisEffect& m = res.effects[q].factors[j];
    m.effects = e.size();
    const double n = static_cast<double>(e.size());
    if (e.empty()) {
      m.mu = m.mu_star = m.sigma = m.mu_star_ci_low = m.mu_star_ci_high = kNaN;
      return;
    }
    const auto abs_mean = [&](const std::vector<std::size_t>* pick) {
      double s = 0.0;
      for (std::size_t i = 0; i < e.size(); ++i) s += std::abs(e[pick ? (*pick)[i] : i]);
      return s / n;
    };
    m.mu = std::accumulate(e.begin(), e.end(), 0.0) / n;
    m.mu_star = abs_mean(nullptr);
    double ss = 0.0;
    for (double v : e) ss += (v - m.mu) * (v - m.mu);
    m.sigma = e.size() >= 2 ? std::sqrt(ss / (n - 1.0)) : kNaN;
    m.mu_star_ci_low = m.mu_star_ci_high = m.mu_star;
    if (o.bootstrap == 0) return;
    std::mt19937_64 g(soil_surrogate::derive_seed(o.seed, 1 + c));
    std::vector<double> boot(static_cast<std::size_t>(o.bootstrap));
    std::vector<std::size_t> pick(e.size());
    for (double& b : boot) {
      for (auto& i : pick) i = static_cast<std::size_t>(uniform_below(g, e.size()));
      b = abs_mean(&pick);
    }
    std::tie(m.mu_star_ci_low, m.mu_star_ci_high) = percentile_interval(std::move(boot));
  });
  return res;
}

}  // namespace ntsu::studies
