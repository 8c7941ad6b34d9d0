/// CVODE (BDF, Newton, dense linear solver) behind the Integrator interface.
/// One RAII owner of the SUNDIALS context, vectors, matrix, linear solver and CVODE memory;
/// every return code goes through check().

#include <cstdlib>
#include <memory>
#include <optional>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <string>
#include <vector>

#include "solver_backends.hpp"

namespace ntsu::solvers::detail {
namespace {

class CvodeIntegrator final : public Integrator {
 public:
  CvodeIntegrator(const OdeSystem& system, const IntegratorSettings& settings)
      : system_(system), settings_(settings), roots_found_(system.root_count, 0) {
    const auto n = static_cast<sunindextype>(system_.dimension);
    check(SUNContext_Create(nullptr, &ctx_), "SUNContext_Create");
    y_ = N_VNew_Serial(n, ctx_);
    tmp_ = N_VNew_Serial(n, ctx_);
    abstol_ = N_VNew_Serial(n, ctx_);
    if (!y_ || !tmp_ || !abstol_) fail("N_VNew_Serial returned null");
    for (sunindextype i = 0; i < n; ++i) {
      const auto& a = settings_.absolute_tolerance;
      NV_Ith_S(abstol_, i) = a.size() == system_.dimension ? a[static_cast<std::size_t>(i)] : a.at(0);
      NV_Ith_S(y_, i) = 0.0;
    }
    mem_ = CVodeCreate(CV_BDF, ctx_);
    if (!mem_) fail("CVodeCreate returned null");
    check(CVodeSetErrHandlerFn(mem_, &CvodeIntegrator::error_handler, this), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, &CvodeIntegrator::rhs, 0.0, y_), "CVodeInit");
    check(CVodeSetUserData(mem_, this), "CVodeSetUserData");
    check(CVodeSVtolerances(mem_, settings_.relative_tolerance, abstol_), "CVodeSVtolerances");
    A_ = SUNDenseMatrix(n, n, ctx_);
    ls_ = SUNLinSol_Dense(y_, A_, ctx_);
    if (!A_ || !ls_) fail("SUNDenseMatrix/SUNLinSol_Dense returned null");
    check(CVodeSetLinearSolver(mem_, ls_, A_), "CVodeSetLinearSolver");
    check(CVodeSetMaxNumSteps(mem_, settings_.max_steps), "CVodeSetMaxNumSteps");
    if (settings_.max_step_s > 0.0) check(CVodeSetMaxStep(mem_, settings_.max_step_s), "CVodeSetMaxStep");
    if (system_.root_count > 0) {
      check(CVodeRootInit(mem_, static_cast<int>(system_.root_count), &CvodeIntegrator::roots),
            "CVodeRootInit");
      check(CVodeSetNoInactiveRootWarn(mem_), "CVodeSetNoInactiveRootWarn");
    }
  }

  ~CvodeIntegrator() override {
    if (mem_) CVodeFree(&mem_);
    if (ls_) SUNLinSolFree(ls_);
    if (A_) SUNMatDestroy(A_);
    if (abstol_) N_VDestroy(abstol_);
    if (tmp_) N_VDestroy(tmp_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
  }
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  std::string_view name() const override { return "cvode"; }

  void initialize(double t0, std::span<const double> y0) override {
    for (std::size_t i = 0; i < system_.dimension; ++i) NV_Ith_S(y_, i) = y0[i];
    t_ = t0;
    // Restart from an event with a fraction of the last step instead of CVODE's tiny estimate:
    // the state is continuous at an event, only the law changes.
    double h_last = 0.0;
    init_step_ = 0.0;
    if (restored_) {
      accumulated_ = restored_->accumulated;
      init_step_ = restored_->step_s;
      started_ = restored_->started;
      restored_.reset();
    } else {
      accumulated_ = statistics();  // CVodeReInit resets CVODE's counters
      if (started_ && CVodeGetLastStep(mem_, &h_last) == CV_SUCCESS && h_last > 0.0)
        init_step_ = kRestartStepFraction * h_last;
    }
    if (init_step_ > 0.0) check(CVodeSetInitStep(mem_, init_step_), "CVodeSetInitStep");
    started_ = true;
    check(CVodeReInit(mem_, t0, y_), "CVodeReInit");
    stop_time_ = NAN;  // re-arm the stop time after a re-initialization
  }

  StepResult step(double t_end) override {
    if (!(stop_time_ == t_end)) {
      check(CVodeSetStopTime(mem_, t_end), "CVodeSetStopTime");
      stop_time_ = t_end;
    }
    last_error_.clear();
    const int flag = CVode(mem_, t_end, y_, &t_, CV_ONE_STEP);
    StepResult r;
    r.t = t_;
    if (flag == CV_SUCCESS) {
      r.status = StepStatus::step;
    } else if (flag == CV_TSTOP_RETURN) {
      r.status = StepStatus::end;
      stop_time_ = NAN;
    } else if (flag == CV_ROOT_RETURN) {
      r.status = StepStatus::root;
      check(CVodeGetRootInfo(mem_, roots_found_.data()), "CVodeGetRootInfo");
      r.root_directions.assign(roots_found_.begin(), roots_found_.end());
    } else {
      double tcur = t_;
      CVodeGetCurrentTime(mem_, &tcur);
      // CVodeGetReturnFlagName returns a malloc'd string that the caller frees
      std::unique_ptr<char, decltype(&std::free)> flag_name(CVodeGetReturnFlagName(flag), &std::free);
      throw SolverError("cvode", std::string(flag_name ? flag_name.get() : "unknown flag") +
                                     (last_error_.empty() ? "" : " (" + last_error_ + ")"),
                        tcur, current_state());
    }
    return r;
  }

  double time() const override { return t_; }
  std::span<const double> state() const override {
    return {N_VGetArrayPointer(y_), system_.dimension};
  }

  void interpolate(double t, std::span<double> y) const override {
    const int flag = CVodeGetDky(mem_, t, 0, tmp_);
    if (flag != CV_SUCCESS) {
      throw SolverError("cvode", "CVodeGetDky outside the last step", t, current_state());
    }
    for (std::size_t i = 0; i < system_.dimension; ++i) y[i] = NV_Ith_S(tmp_, i);
  }

  RestartData restart_data() const override { return {init_step_, started_, accumulated_}; }
  void restore(const RestartData& data) override { restored_ = data; }

  IntegratorStatistics statistics() const override {
    IntegratorStatistics s = current_counters();
    s.steps += accumulated_.steps;
    s.rhs_evaluations += accumulated_.rhs_evaluations;
    s.root_evaluations += accumulated_.root_evaluations;
    s.jacobian_evaluations += accumulated_.jacobian_evaluations;
    s.error_test_failures += accumulated_.error_test_failures;
    s.nonlinear_failures += accumulated_.nonlinear_failures;
    return s;
  }

 private:
  IntegratorStatistics current_counters() const {
    IntegratorStatistics s;
    CVodeGetNumSteps(mem_, &s.steps);
    CVodeGetNumRhsEvals(mem_, &s.rhs_evaluations);
    CVodeGetNumGEvals(mem_, &s.root_evaluations);
    CVodeGetNumJacEvals(mem_, &s.jacobian_evaluations);
    CVodeGetNumErrTestFails(mem_, &s.error_test_failures);
    CVodeGetNumNonlinSolvConvFails(mem_, &s.nonlinear_failures);
    long ls_rhs = 0;
    CVodeGetNumLinRhsEvals(mem_, &ls_rhs);
    s.rhs_evaluations += ls_rhs;
    return s;
  }

  static int rhs(realtype t, N_Vector y, N_Vector ydot, void* user_data) {
    auto* self = static_cast<CvodeIntegrator*>(user_data);
    const std::size_t n = self->system_.dimension;
    try {
      self->system_.rhs(t, {N_VGetArrayPointer(y), n}, {N_VGetArrayPointer(ydot), n});
    } catch (const std::exception& e) {
      self->last_error_ = e.what();
      return -1;
    }
    const double* f = N_VGetArrayPointer(ydot);
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(f[i])) return 1;  // recoverable: CVODE retries with a smaller step
    }
    return 0;
  }

  static int roots(realtype t, N_Vector y, realtype* g, void* user_data) {
    auto* self = static_cast<CvodeIntegrator*>(user_data);
    try {
      self->system_.roots(t, {N_VGetArrayPointer(y), self->system_.dimension},
                          {g, self->system_.root_count});
    } catch (const std::exception& e) {
      self->last_error_ = e.what();
      return -1;
    }
    return 0;
  }

  static void error_handler(int, const char* module, const char* function, char* msg, void* ud) {
    auto* self = static_cast<CvodeIntegrator*>(ud);
    self->last_error_ = std::string(module) + "/" + function + ": " + msg;
  }

  std::vector<double> current_state() const {
    const double* p = N_VGetArrayPointer(y_);
    return {p, p + system_.dimension};
  }

  void check(int flag, const char* call) const {
    if (flag < 0) {
      throw SolverError("cvode", std::string(call) + " returned " + std::to_string(flag) +
                                     (last_error_.empty() ? "" : " (" + last_error_ + ")"),
                        t_, y_ ? current_state() : std::vector<double>{});
    }
  }
  [[noreturn]] void fail(const char* what) const { throw SolverError("cvode", what, t_, {}); }

  OdeSystem system_;
  IntegratorSettings settings_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  N_Vector tmp_ = nullptr;
  N_Vector abstol_ = nullptr;
  SUNMatrix A_ = nullptr;
  SUNLinearSolver ls_ = nullptr;
  void* mem_ = nullptr;
  double t_ = 0.0;
  double stop_time_ = NAN;
  std::vector<int> roots_found_;
  IntegratorStatistics accumulated_{};
  bool started_ = false;
  double init_step_ = 0.0;               ///< passed to CVodeSetInitStep at the last initialize()
  std::optional<RestartData> restored_;  ///< for the next initialize() (a resumed run)
  static constexpr double kRestartStepFraction = 0.1;
  mutable std::string last_error_;
};

}  // namespace

std::unique_ptr<Integrator> make_cvode(const OdeSystem& system, const IntegratorSettings& settings) {
  return std::make_unique<CvodeIntegrator>(system, settings);
}

}  // namespace ntsu::solvers::detail
