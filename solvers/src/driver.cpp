#include "ntsu/solvers/driver.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace ntsu::solvers {

DriveResult drive(Integrator& integrator, double t0, std::span<const double> y0, double t_end,
                  double sample_period, IntegrationObserver& observer, long max_steps,
                  double exchange_period, const DriveCursor* resume) {
  DriveResult result;
  const std::size_t n = y0.size();
  std::vector<double> y(y0.begin(), y0.end());
  std::vector<double> ys(n);

  // Sample k is at t0 + k * period; computed from k (no accumulated round-off).
  const long last_sample = static_cast<long>(std::floor((t_end - t0) / sample_period + 1e-9));
  long k = 0;
  auto sample_time = [&](long i) { return t0 + static_cast<double>(i) * sample_period; };
  // Exchange point j is at t0 + j * exchange_period, likewise from j.
  const bool exchanging = exchange_period > 0.0;
  long j = 1;
  auto exchange_time = [&](long i) { return t0 + static_cast<double>(i) * exchange_period; };
  long steps = 0;

  if (resume) {
    y = resume->y;
    integrator.initialize(resume->t, y);
    k = resume->next_sample;
    j = resume->next_exchange;
    steps = resume->steps;
    result.samples = resume->samples;
    result.roots = resume->roots;
    result.exchanges = resume->exchanges;
  } else {
    integrator.initialize(t0, y);
    if (observer.wants_sample(t0)) observer.on_sample(t0, y);
    ++k;
    ++result.samples;
  }

  while (true) {
    if (max_steps > 0 && ++steps > max_steps) {
      const auto state = integrator.state();
      throw SolverError(std::string(integrator.name()),
                        "gave up after " + std::to_string(max_steps) +
                            " steps before reaching t_end = " + std::to_string(t_end) +
                            " s (the system is too stiff or discontinuous for the tolerances)",
                        integrator.time(), std::vector<double>(state.begin(), state.end()));
    }
    const double stop = exchanging ? std::min(t_end, exchange_time(j)) : t_end;
    const StepResult r = integrator.step(stop);
    const double t = r.t;
    while (k <= last_sample && sample_time(k) <= t) {
      if (observer.wants_sample(sample_time(k))) {
        integrator.interpolate(sample_time(k), ys);
        observer.on_sample(sample_time(k), ys);
      }
      ++k;
      ++result.samples;
    }
    const auto state = integrator.state();
    observer.on_step(t, state, integrator);
    bool reinitialize = false;
    if (r.status == StepStatus::root) {
      ++result.roots;
      y.assign(state.begin(), state.end());
      reinitialize = observer.on_root(t, y, r.root_directions);
    }
    bool exchanged = false;
    if (exchanging && t >= exchange_time(j)) {
      if (!reinitialize) y.assign(state.begin(), state.end());
      reinitialize = observer.on_exchange(t, y) || reinitialize;
      ++result.exchanges;
      ++j;
      exchanged = true;
    }
    if (reinitialize) integrator.initialize(t, y);
    if (t >= t_end || (!exchanging && r.status == StepStatus::end)) break;
    // A drive can stop (and be resumed) where the integrator has just been re-initialized: the
    // cursor and the integrator's restart data then say everything about the state.
    if (exchanged && reinitialize) {
      DriveCursor c;
      c.t = t;
      c.y = y;
      c.next_sample = k;
      c.next_exchange = j;
      c.steps = steps;
      c.samples = result.samples;
      c.roots = result.roots;
      c.exchanges = result.exchanges;
      if (observer.stop_after_exchange(c)) {
        result.stopped = true;
        break;
      }
    }
  }
  return result;
}

}  // namespace ntsu::solvers
