/// GSL gsl_odeiv2 (explicit embedded Runge-Kutta Prince-Dormand 8(9), adaptive) behind the
/// Integrator interface: the cross-check of CVODE. GSL has no root finding, so roots are found
/// here: a sign change of g over an accepted step is located on the cubic Hermite interpolant of
/// the step by the Illinois method, and the state at the root is recomputed by one direct
/// Runge-Kutta step from the start of the step.

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "solver_backends.hpp"

namespace ntsu::solvers::detail {
namespace {

class GslIntegrator final : public Integrator {
 public:
  GslIntegrator(const OdeSystem& system, const IntegratorSettings& settings)
      : system_(system), settings_(settings), n_(system.dimension), y_(n_), y0_(n_), f_(n_),
        f0_(n_), g_(system.root_count), g0_(system.root_count), gtmp_(system.root_count),
        ytmp_(n_), scale_(n_), quiet_(system.root_count, false) {
    sys_ = {&GslIntegrator::rhs, nullptr, n_, this};
    stepper_ = gsl_odeiv2_step_alloc(gsl_odeiv2_step_rk8pd, n_);
    root_stepper_ = gsl_odeiv2_step_alloc(gsl_odeiv2_step_rk8pd, n_);
    const auto& a = settings_.absolute_tolerance;
    for (std::size_t i = 0; i < n_; ++i) scale_[i] = a.size() == n_ ? a[i] / a.at(0) : 1.0;
    control_ = gsl_odeiv2_control_scaled_new(a.at(0), settings_.relative_tolerance, 1.0, 0.0,
                                             scale_.data(), n_);
    evolve_ = gsl_odeiv2_evolve_alloc(n_);
    if (!stepper_ || !root_stepper_ || !control_ || !evolve_) {
      throw SolverError("gsl", "allocation failed", 0.0, {});
    }
  }
  ~GslIntegrator() override {
    gsl_odeiv2_evolve_free(evolve_);
    gsl_odeiv2_control_free(control_);
    gsl_odeiv2_step_free(root_stepper_);
    gsl_odeiv2_step_free(stepper_);
  }
  GslIntegrator(const GslIntegrator&) = delete;
  GslIntegrator& operator=(const GslIntegrator&) = delete;

  std::string_view name() const override { return "gsl"; }

  void initialize(double t0, std::span<const double> y0) override {
    at_initialize_ = {h_, true, statistics()};  // what a restart repeats this call from
    std::copy(y0.begin(), y0.end(), y_.begin());
    t_ = t0;
    t_prev_ = t0;
    y0_ = y_;
    gsl_odeiv2_step_reset(stepper_);
    gsl_odeiv2_evolve_reset(evolve_);
    if (h_ <= 0.0) h_ = settings_.max_step_s > 0.0 ? std::min(1e-4, settings_.max_step_s) : 1e-4;
    eval_rhs(t_, y_, f_);
    f0_ = f_;
    eval_roots(t_, y_, g_);
    // A root function that starts at (or within noise of) zero is quiet for the first step.
    for (std::size_t i = 0; i < g_.size(); ++i) quiet_[i] = std::abs(g_[i]) < kRootNoise;
  }

  StepResult step(double t_end) override {
    t_prev_ = t_;
    y0_ = y_;
    f0_ = f_;
    g0_ = g_;
    double t = t_;
    double h = std::min(h_, t_end - t_);
    if (settings_.max_step_s > 0.0) h = std::min(h, settings_.max_step_s);
    const int status = gsl_odeiv2_evolve_apply(evolve_, control_, stepper_, &sys_, &t, t_end, &h,
                                               y_.data());
    if (status != GSL_SUCCESS || !all_finite(y_)) {
      throw SolverError("gsl",
                        std::string("gsl_odeiv2_evolve_apply: ") + gsl_strerror(status) +
                            (status == GSL_ERANGE ? " (the right-hand side is not finite at any step size)" : ""),
                        t_prev_, y0_);
    }
    ++steps_;  // the run's step budget is enforced by the driver
    h_ = h;
    t_ = t;
    eval_rhs(t_, y_, f_);
    eval_roots(t_, y_, g_);

    StepResult r;
    r.t = t_;
    r.status = t_ >= t_end ? StepStatus::end : StepStatus::step;
    // Earliest sign change among the root functions.
    double t_root = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < g_.size(); ++i) {
      if (quiet_[i]) continue;
      if (crosses(g0_[i], g_[i])) t_root = std::min(t_root, locate(i));
    }
    for (std::size_t i = 0; i < g_.size(); ++i) quiet_[i] = false;
    if (std::isfinite(t_root)) {
      // State at the root by one direct step from the start of the step.
      gsl_odeiv2_step_reset(root_stepper_);
      ytmp_ = y0_;
      std::vector<double> err(n_);
      gsl_odeiv2_step_apply(root_stepper_, t_prev_, t_root - t_prev_, ytmp_.data(), err.data(),
                            f0_.data(), nullptr, &sys_);
      eval_roots(t_root, ytmp_, gtmp_);
      r.status = StepStatus::root;
      r.root_directions.assign(g_.size(), 0);
      for (std::size_t i = 0; i < g_.size(); ++i) {
        if (crosses(g0_[i], g_[i]) && (crosses(g0_[i], gtmp_[i]) || std::abs(gtmp_[i]) < kRootNoise)) {
          r.root_directions[i] = g_[i] > g0_[i] ? 1 : -1;
        }
      }
      t_ = t_root;
      y_ = ytmp_;
      eval_rhs(t_, y_, f_);
      g_ = gtmp_;
      r.t = t_;
    }
    return r;
  }

  double time() const override { return t_; }
  std::span<const double> state() const override { return y_; }

  void interpolate(double t, std::span<double> y) const override { hermite(t, y); }

  RestartData restart_data() const override { return at_initialize_; }
  void restore(const RestartData& data) override {
    h_ = data.step_s;
    steps_ = data.accumulated.steps;
    rhs_evals_ = data.accumulated.rhs_evaluations;
    root_evals_ = data.accumulated.root_evaluations;
  }

  IntegratorStatistics statistics() const override {
    IntegratorStatistics s;
    s.steps = steps_;
    s.rhs_evaluations = rhs_evals_;
    s.root_evaluations = root_evals_;
    return s;
  }

 private:
  static constexpr double kRootNoise = 1e-10;

  static bool crosses(double a, double b) { return (a > 0.0 && b <= 0.0) || (a < 0.0 && b >= 0.0); }
  static bool all_finite(const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  }

  static int rhs(double t, const double y[], double dydt[], void* params) {
    auto* self = static_cast<GslIntegrator*>(params);
    ++self->rhs_evals_;
    self->system_.rhs(t, {y, self->n_}, {dydt, self->n_});
    // Not finite: recoverable, as for CVODE (rhs() there returns 1). Any status but GSL_EBADFUNC
    // makes gsl_odeiv2_evolve_apply retry the step with half the step size (an explicit method's
    // trial step beyond its stability limit overflows); below machine precision it gives up.
    for (std::size_t i = 0; i < self->n_; ++i) {
      if (!std::isfinite(dydt[i])) return GSL_ERANGE;
    }
    return GSL_SUCCESS;
  }

  void eval_rhs(double t, const std::vector<double>& y, std::vector<double>& f) {
    ++rhs_evals_;
    system_.rhs(t, y, f);
  }
  void eval_roots(double t, const std::vector<double>& y, std::vector<double>& g) {
    if (g.empty()) return;
    ++root_evals_;
    system_.roots(t, y, g);
  }

  /// Cubic Hermite interpolant of the last step through (t_prev, y0, f0) and (t, y, f).
  void hermite(double t, std::span<double> out) const {
    const double h = t_ - t_prev_;
    if (h <= 0.0) {
      std::copy(y_.begin(), y_.end(), out.begin());
      return;
    }
    const double s = (t - t_prev_) / h;
    const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
    const double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
    for (std::size_t i = 0; i < n_; ++i) {
      out[i] = h00 * y0_[i] + h10 * h * f0_[i] + h01 * y_[i] + h11 * h * f_[i];
    }
  }

  /// Root of g_i on (t_prev, t) by the Illinois method on the interpolated state.
  double locate(std::size_t i) {
    double a = t_prev_, b = t_, ga = g0_[i], gb = g_[i];
    int side = 0;
    std::vector<double> y(n_);
    for (int it = 0; it < 100 && (b - a) > 1e-13 * std::max(1.0, std::abs(b)); ++it) {
      double c = (gb - ga) != 0.0 ? b - gb * (b - a) / (gb - ga) : 0.5 * (a + b);
      if (!(c > a && c < b)) c = 0.5 * (a + b);
      hermite(c, y);
      eval_roots(c, y, gtmp_);
      const double gc = gtmp_[i];
      if (crosses(ga, gc)) {  // root in (a, c]
        b = c;
        gb = gc;
        if (side == -1) ga *= 0.5;
        side = -1;
      } else {
        a = c;
        ga = gc;
        if (side == 1) gb *= 0.5;
        side = 1;
      }
    }
    return b;  // the side past the crossing
  }

  OdeSystem system_;
  IntegratorSettings settings_;
  std::size_t n_;
  gsl_odeiv2_system sys_{};
  gsl_odeiv2_step* stepper_ = nullptr;
  gsl_odeiv2_step* root_stepper_ = nullptr;
  gsl_odeiv2_control* control_ = nullptr;
  gsl_odeiv2_evolve* evolve_ = nullptr;
  double t_ = 0.0, t_prev_ = 0.0, h_ = 0.0;
  std::vector<double> y_, y0_, f_, f0_, g_, g0_, gtmp_, ytmp_, scale_;
  std::vector<bool> quiet_;
  long steps_ = 0, rhs_evals_ = 0, root_evals_ = 0;
  RestartData at_initialize_{};
};

}  // namespace

std::unique_ptr<Integrator> make_gsl(const OdeSystem& system, const IntegratorSettings& settings) {
  return std::make_unique<GslIntegrator>(system, settings);
}

}  // namespace ntsu::solvers::detail
