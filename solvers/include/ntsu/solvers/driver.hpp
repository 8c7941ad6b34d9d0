#pragma once
/// Integration loop with fixed-rate output and event handling, for any OdeSystem.
///
/// Samples are taken at t0 + k * sample_period from the integrator's dense output; every accepted
/// step is reported with the integrator, whose dense output covers that step (so peaks between
/// samples are seen, and states at any time of the step can be read); at a root the observer may
/// change the state and the integrator is re-initialized there.
///
/// Exchange points (co-simulation): with exchange_period > 0 the integration also stops exactly at
/// t0 + k * exchange_period (CVODE's stop time), and the observer's on_exchange may change what the
/// right-hand side sees (held soil loads) and ask for a re-initialization there. A sample that
/// falls on an exchange point is recorded once, before the exchange.

#include <span>
#include <vector>

#include "ntsu/solvers/integrator.hpp"

namespace ntsu::solvers {

/// Where a drive stands after an exchange point: what a checkpoint needs to continue it.
struct DriveCursor {
  double t = 0.0;
  std::vector<double> y;
  long next_sample = 0;    ///< index k of the next sample, at t0 + k * sample_period
  long next_exchange = 0;  ///< index j of the next exchange point
  long steps = 0;          ///< internal steps so far (against max_steps)
  long samples = 0, roots = 0, exchanges = 0;
};

class IntegrationObserver {
 public:
  virtual ~IntegrationObserver() = default;
  virtual void on_sample(double t, std::span<const double> y) = 0;
  /// Whether the sample at t is wanted: an unwanted one is neither interpolated nor passed on
  /// (it still counts in DriveResult::samples and the cursor).
  [[nodiscard]] virtual bool wants_sample(double /*t*/) const { return true; }
  virtual void on_step(double /*t*/, std::span<const double> /*y*/, const Integrator& /*dense*/) {}
  /// Called at a root with the crossing directions; may modify y. Return true to re-initialize.
  virtual bool on_root(double t, std::span<double> y, std::span<const int> directions) = 0;
  /// Called at every exchange point (only with exchange_period > 0), after the step's samples and
  /// roots. Return true to re-initialize the integrator at (t, y).
  virtual bool on_exchange(double /*t*/, std::span<double> /*y*/) { return false; }
  /// Called after each exchange point has been handled (and the integrator re-initialized there
  /// if asked): return true to stop the drive here (it returns with `stopped` set).
  virtual bool stop_after_exchange(const DriveCursor& /*cursor*/) { return false; }
};

struct DriveResult {
  long samples = 0;
  long roots = 0;
  long exchanges = 0;
  bool stopped = false;  ///< by stop_after_exchange, before t_end
};

/// Integrates from (t0, y0) to t_end. Throws SolverError on failure, and when more than
/// max_steps internal steps are needed (0: no limit): a stalled, too stiff or discontinuous system.
/// With `resume`, continues a drive that stopped at that cursor (same t0, t_end, periods): the
/// integrator (restored by the caller) restarts at the cursor and no sample is repeated.
DriveResult drive(Integrator& integrator, double t0, std::span<const double> y0, double t_end,
                  double sample_period, IntegrationObserver& observer, long max_steps = 0,
                  double exchange_period = 0.0, const DriveCursor* resume = nullptr);

}  // namespace ntsu::solvers
