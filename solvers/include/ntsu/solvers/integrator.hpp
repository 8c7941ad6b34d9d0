#pragma once
/// ODE integrators behind one interface, chosen by name (CVODE BDF as default, GSL's explicit
/// Runge-Kutta Prince-Dormand 8(9) as a cross-check), with root finding for events.
///
/// The system is given as plain functions of (t, y): no model types here, no solver types there.

#include "ntsu/errors.hpp"
#include <cstddef>
#include <functional>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace ntsu::solvers {

/// dy/dt = f(t, y) with root functions g(t, y) (a root is a sign change of a component of g).
struct OdeSystem {
  using Function = std::function<void(double t, std::span<const double> y, std::span<double> out)>;
  std::size_t dimension = 0;
  std::size_t root_count = 0;
  Function rhs;
  Function roots;
};

struct IntegratorSettings {
  double relative_tolerance = 1.0e-7;
  /// One absolute tolerance per component, or a single value for all.
  std::vector<double> absolute_tolerance{1.0e-9};
  double max_step_s = 0.0;      ///< 0: no limit
  long max_steps = 2'000'000;   ///< CVODE's mxstep (per internal call); the run's budget is drive()'s
};

enum class StepStatus { step, root, end };

struct StepResult {
  StepStatus status = StepStatus::step;
  double t = 0.0;
  /// For a root: +1 where g_i rose through zero, -1 where it fell, 0 where it did not cross.
  std::vector<int> root_directions;
};

struct IntegratorStatistics {
  long steps = 0;
  long rhs_evaluations = 0;
  long root_evaluations = 0;
  long jacobian_evaluations = 0;
  long error_test_failures = 0;
  long nonlinear_failures = 0;
};

/// The integration failed: where, in what state, and what the integrator said.
class SolverError : public ComputeError {
 public:
  SolverError(const std::string& integrator, const std::string& what, double t,
              std::vector<double> y);
  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] const std::vector<double>& state() const { return y_; }

 private:
  double t_;
  std::vector<double> y_;
};

/// What a checkpoint keeps of an integrator so that, restored into a fresh one before
/// initialize() at the same (t, y), it continues bit-identically: its step-size state and counters.
struct RestartData {
  double step_s = 0.0;  ///< the step the next initialize() starts with (0: the integrator's own choice)
  bool started = false;
  IntegratorStatistics accumulated{};
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  [[nodiscard]] virtual std::string_view name() const = 0;
  /// (Re)start at (t0, y0): at the beginning and after every event that changes the state or law.
  virtual void initialize(double t0, std::span<const double> y0) = 0;
  /// One internal step towards t_end, never past it; stops early at a root.
  virtual StepResult step(double t_end) = 0;
  /// Current time and state (after step(): the step end, or the root).
  [[nodiscard]] virtual double time() const = 0;
  [[nodiscard]] virtual std::span<const double> state() const = 0;
  /// Dense output for t between the previous and the current time.
  virtual void interpolate(double t, std::span<double> y) const = 0;
  [[nodiscard]] virtual IntegratorStatistics statistics() const = 0;
  /// The restart data as of the last initialize() (take it right after one).
  [[nodiscard]] virtual RestartData restart_data() const = 0;
  /// Makes the next initialize() start as the one restart_data() was taken after.
  virtual void restore(const RestartData& data) = 0;
};

/// Names accepted by make_integrator: "cvode", "gsl".
[[nodiscard]] const std::vector<std::string>& integrator_names();

/// Throws std::invalid_argument naming the allowed names when `name` is unknown.
[[nodiscard]] std::unique_ptr<Integrator> make_integrator(std::string_view name,
                                                          const OdeSystem& system,
                                                          const IntegratorSettings& settings);

}  // namespace ntsu::solvers
