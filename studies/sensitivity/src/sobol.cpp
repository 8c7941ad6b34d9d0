// Sobol indices by Saltelli sampling (sobol.hpp).
#include "ntsu/sensitivity/sobol.hpp"
#include "ntsu/join.hpp"

#include <fmt/format.h>
#include <gsl/gsl_qrng.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "ntsu/errors.hpp"
#include "ntsu/support/jobs.hpp"

namespace ntsu::studies {
namespace {

constexpr int kSobolBits = 30;            // GSL's Sobol points are multiples of 2^-30
constexpr std::size_t kMaxDimensions = 40;  // GSL's Sobol sequence

bool power_of_two(std::size_t n) { return n > 0 && (n & (n - 1)) == 0; }

/// Per-row values of one response: f(A), f(B), f(AB_i), f(BA_i).
struct Blocks {
  std::vector<double> a, b;
  std::vector<std::vector<double>> ab, ba;
};

struct Estimate {
  std::vector<double> first, total;
  std::vector<std::vector<double>> second;
  double mean = 0.0, variance = 0.0;
};

/// The estimators over the given rows, on f - f0 (f0 the mean over A and B): the indices do not
/// change with a constant added to f, and centring keeps a large mean from swamping the products.
Estimate estimate(const Blocks& f, const std::vector<std::size_t>& rows, bool second_order) {
  const std::size_t k = f.ab.size();
  const double n = static_cast<double>(rows.size());
  Estimate e;
  double sum = 0.0;
  for (std::size_t r : rows) sum += f.a[r] + f.b[r];
  e.mean = sum / (2.0 * n);
  double ss = 0.0;
  for (std::size_t r : rows) ss += (f.a[r] - e.mean) * (f.a[r] - e.mean) + (f.b[r] - e.mean) * (f.b[r] - e.mean);
  e.variance = ss / (2.0 * n);
  const double v = e.variance > 0.0 ? e.variance : std::numeric_limits<double>::quiet_NaN();
  e.first.assign(k, 0.0);
  e.total.assign(k, 0.0);
  for (std::size_t i = 0; i < k; ++i) {
    double s1 = 0.0, st = 0.0;
    for (std::size_t r : rows) {
      s1 += (f.b[r] - e.mean) * (f.ab[i][r] - f.a[r]);
      st += (f.a[r] - f.ab[i][r]) * (f.a[r] - f.ab[i][r]);
    }
    e.first[i] = s1 / n / v;
    e.total[i] = st / (2.0 * n) / v;
  }
  if (second_order) {
    e.second.assign(k, std::vector<double>(k, 0.0));
    for (std::size_t i = 0; i < k; ++i) {
      for (std::size_t j = i + 1; j < k; ++j) {
        double s = 0.0;
        for (std::size_t r : rows)
          s += (f.ba[i][r] - e.mean) * (f.ab[j][r] - e.mean) - (f.a[r] - e.mean) * (f.b[r] - e.mean);
        e.second[i][j] = s / n / v - e.first[i] - e.first[j];
      }
    }
  }
  return e;
}

}  // namespace

std::pair<double, double> percentile_interval(std::vector<double> x) {
  std::erase_if(x, [](double v) { return !std::isfinite(v); });
  if (x.empty()) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  std::sort(x.begin(), x.end());
  const auto q = [&](double p) {
    const double pos = p * static_cast<double>(x.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, x.size() - 1);
    return x[lo] + (pos - static_cast<double>(lo)) * (x[hi] - x[lo]);
  };
  return {q(0.025), q(0.975)};
}

ModelValues evaluate_model(const SobolModel& model, const std::vector<std::vector<double>>& points,
                           std::size_t responses, int jobs) {
  ModelValues v;
  v.y.resize(points.size());
  std::vector<char> failed(points.size(), 0);
  parallel_for(points.size(), jobs, [&](std::size_t i) {
    try {
      v.y[i] = model(points[i]);
    } catch (const std::exception&) {  // a point where the model fails: NaN there, the others go on
      failed[i] = 1;
      v.y[i].assign(responses, std::numeric_limits<double>::quiet_NaN());
    }
    if (v.y[i].size() != responses) throw std::logic_error("evaluate_model: the model gave the wrong number of responses");
  });
  v.failed = static_cast<std::size_t>(std::count(failed.begin(), failed.end(), 1));
  return v;
}

std::vector<std::string> sobol_problems(const std::vector<SobolFactor>& factors, const SobolOptions& o) {
  std::vector<std::string> p;
  if (!power_of_two(o.samples) || o.samples < 16)
    p.push_back(fmt::format("samples: N must be a power of 2, at least 16 (got {}; e.g. {})", o.samples,
                            o.samples < 16 ? 16 : std::size_t{1} << static_cast<int>(std::round(std::log2(static_cast<double>(o.samples))))));
  if (factors.size() < 2) p.push_back(fmt::format("factors: at least 2 are needed (got {})", factors.size()));
  if (2 * factors.size() > kMaxDimensions)
    p.push_back(fmt::format("factors: at most {} (the Sobol sequence has {} dimensions; got {})", kMaxDimensions / 2,
                            kMaxDimensions, factors.size()));
  for (const SobolFactor& f : factors) {
    if (!(std::isfinite(f.low) && std::isfinite(f.high) && f.low < f.high))
      p.push_back(fmt::format("factor '{}': its range needs low < high, both finite (got low {}, high {})", f.name,
                              f.low, f.high));
  }
  if (o.bootstrap < 0) p.push_back(fmt::format("bootstrap: must be >= 0 (got {})", o.bootstrap));
  if (o.bootstrap > 100000) p.push_back(fmt::format("bootstrap: at most 100000 (got {})", o.bootstrap));
  return p;
}

std::vector<std::vector<double>> saltelli_sample(const std::vector<SobolFactor>& factors, const SobolOptions& o) {
  const std::size_t k = factors.size(), n = o.samples, dim = 2 * k;
  std::unique_ptr<gsl_qrng, decltype(&gsl_qrng_free)> q(gsl_qrng_alloc(gsl_qrng_sobol, static_cast<unsigned>(dim)),
                                                        &gsl_qrng_free);
  if (!q) throw std::runtime_error("gsl_qrng_alloc(sobol) failed");
  // the digital shift: one 30-bit mask per dimension
  std::mt19937_64 rng(o.seed);
  std::vector<std::uint32_t> mask(dim);
  for (auto& m : mask) m = static_cast<std::uint32_t>(rng() & ((1u << kSobolBits) - 1u));
  const double scale = std::ldexp(1.0, kSobolBits);
  std::vector<std::vector<double>> a(n, std::vector<double>(k)), b = a;
  std::vector<double> u(dim);
  for (std::size_t r = 0; r < n; ++r) {
    gsl_qrng_get(q.get(), u.data());
    for (std::size_t d = 0; d < dim; ++d) {
      const auto bits = static_cast<std::uint32_t>(u[d] * scale) ^ mask[d];
      const double x = (static_cast<double>(bits) + 0.5) / scale;  // cell centre: never 0 or 1
      const SobolFactor& f = factors[d % k];
      (d < k ? a : b)[r][d % k] = f.low + x * (f.high - f.low);
    }
  }
  std::vector<std::vector<double>> rows = a;
  rows.insert(rows.end(), b.begin(), b.end());
  for (std::size_t i = 0; i < k; ++i) {
    for (std::size_t r = 0; r < n; ++r) {
      rows.push_back(a[r]);
      rows.back()[i] = b[r][i];
    }
  }
  if (o.second_order) {
    for (std::size_t i = 0; i < k; ++i) {
      for (std::size_t r = 0; r < n; ++r) {
        rows.push_back(b[r]);
        rows.back()[i] = a[r][i];
      }
    }
  }
  return rows;
}

SobolResult sobol_indices(const std::vector<SobolFactor>& factors, const std::vector<std::string>& responses,
                          const SobolModel& model, const SobolOptions& o) {
  if (const auto p = sobol_problems(factors, o); !p.empty()) throw InputError(join_lines(p));
  if (responses.empty()) throw InputError("responses: at least one is needed");
  const std::size_t k = factors.size(), n = o.samples, nr = responses.size();
  const std::vector<std::vector<double>> x = saltelli_sample(factors, o);
  const ModelValues values = evaluate_model(model, x, nr, o.jobs);
  const std::vector<std::vector<double>>& y = values.y;

  SobolResult res;
  res.factors = factors;
  res.responses = responses;
  res.options = o;
  res.evaluations = x.size();
  res.failed_evaluations = values.failed;
  for (std::size_t q = 0; q < nr; ++q) {
    Blocks f;
    const auto block = [&](std::size_t first) {
      std::vector<double> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = y[first + r][q];
      return v;
    };
    f.a = block(0);
    f.b = block(n);
    for (std::size_t i = 0; i < k; ++i) f.ab.push_back(block((2 + i) * n));
    if (o.second_order)
      for (std::size_t i = 0; i < k; ++i) f.ba.push_back(block((2 + k + i) * n));
    std::vector<std::size_t> rows;
    for (std::size_t r = 0; r < n; ++r) {
      bool ok = std::isfinite(f.a[r]) && std::isfinite(f.b[r]);
      for (const auto& c : f.ab) ok = ok && std::isfinite(c[r]);
      for (const auto& c : f.ba) ok = ok && std::isfinite(c[r]);
      if (ok) rows.push_back(r);
    }
    SobolResponse out;
    out.response = responses[q];
    out.rows_used = rows.size();
    if (rows.size() < 2) {
      res.indices.push_back(out);
      continue;
    }
    const Estimate e = estimate(f, rows, o.second_order);
    out.mean = e.mean;
    out.variance = e.variance;
    // bootstrap: resamples of the rows, each from its own stream of the seed (deterministic)
    std::vector<Estimate> boot(static_cast<std::size_t>(o.bootstrap));
    parallel_for(boot.size(), o.jobs, [&](std::size_t b) {
      std::mt19937_64 g(o.seed * 0x9E3779B97F4A7C15ull + 1000003ull * (q + 1) + b);
      std::uniform_int_distribution<std::size_t> pick(0, rows.size() - 1);
      std::vector<std::size_t> rs(rows.size());
      for (auto& r : rs) r = rows[pick(g)];
      boot[b] = estimate(f, rs, o.second_order);
    });
    const auto with_ci = [&](double value, auto&& of) {
      SobolIndex s{value, value, value};
      if (boot.empty()) return s;
      std::vector<double> v;
      for (const Estimate& be : boot) v.push_back(of(be));
      std::tie(s.ci_low, s.ci_high) = percentile_interval(std::move(v));
      return s;
    };
    for (std::size_t i = 0; i < k; ++i) {
      out.first.push_back(with_ci(e.first[i], [&](const Estimate& be) { return be.first[i]; }));
      out.total.push_back(with_ci(e.total[i], [&](const Estimate& be) { return be.total[i]; }));
    }
    if (o.second_order) {
      out.second.assign(k, std::vector<SobolIndex>(k));
      for (std::size_t i = 0; i < k; ++i)
        for (std::size_t j = i + 1; j < k; ++j)
          out.second[i][j] = with_ci(e.second[i][j], [&](const Estimate& be) { return be.second[i][j]; });
    }
    // convergence: the same estimators on the first n rows of the sequence
    for (std::size_t m = n / 8; m <= n; m *= 2) {
      if (m < 16) continue;
      std::vector<std::size_t> prefix;
      for (std::size_t r : rows)
        if (r < m) prefix.push_back(r);
      if (prefix.size() < 2) continue;
      const Estimate c = estimate(f, prefix, false);
      out.convergence.push_back({m, c.first, c.total});
    }
    res.indices.push_back(std::move(out));
  }
  return res;
}

}  // namespace ntsu::studies
