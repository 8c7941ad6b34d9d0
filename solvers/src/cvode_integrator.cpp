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

#include <array>
#include <utility>
#include <cmath>
#include <string>
#include <vector>

#include "solver_backends.hpp"

namespace ntsu::solvers::detail {
namespace {

/// Debian 12's SUNDIALS 6.4.1 is built without optimization (its vector and matrix kernels keep
/// every loop variable on the stack: `objdump -d libsundials_cvode.so.6.4.1`), and for the
/// unit's 6 states those kernels were a fifth of a surrogate run. CVODE reaches them only through
/// each vector's and matrix's table of operations, which SUNDIALS lets an application fill, so the
/// hot ones are compiled here. Each does the same floating-point operations, in the same order and
/// with the same special cases, as the serial vector's and the dense matrix's own (a case that
/// rounds differently, such as a (x + y) for a x + b y with a = b, is kept as such), so every
/// result is bit for bit that of Debian's kernels.
namespace serial {

inline double* data(N_Vector v) { return NV_DATA_S(v); }
inline sunindextype length(N_Vector v) { return NV_LENGTH_S(v); }

/// A vector's length: K when the kernels are compiled for vectors of K entries (K > 0; the
/// compiler then unrolls their loops), else read from the vector.
template <sunindextype K>
inline sunindextype size(N_Vector v) {
  if constexpr (K > 0) {
    return K;
  } else {
    return length(v);
  }
}

/// y += a x, with a = 1 and a = -1 as an addition and a subtraction.
template <sunindextype K>
void axpy(double a, const double* x, double* y, sunindextype n) {
  if constexpr (K > 0) n = K;
  if (a == 1.0) {
    for (sunindextype i = 0; i < n; ++i) y[i] += x[i];
  } else if (a == -1.0) {
    for (sunindextype i = 0; i < n; ++i) y[i] -= x[i];
  } else {
    for (sunindextype i = 0; i < n; ++i) y[i] += a * x[i];
  }
}

template <sunindextype K>
void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const sunindextype n = size<K>(x);
  double* xd = data(x);
  double* yd = data(y);
  double* zd = data(z);
  if (b == 1.0 && z == y) return axpy<K>(a, xd, yd, n);
  if (a == 1.0 && z == x) return axpy<K>(b, yd, xd, n);
  if (a == 1.0 && b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
  } else if (a == 1.0 && b == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] - yd[i];
  } else if (a == -1.0 && b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = yd[i] - xd[i];
  } else if (a == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] + xd[i];
  } else if (b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + yd[i];
  } else if (a == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] - xd[i];
  } else if (b == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] - yd[i];
  } else if (a == b) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
  } else if (a == -b) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

template <sunindextype K>
void scale(realtype c, N_Vector x, N_Vector z) {
  // z = x, z = -x and x *= c: the same values as c x for c = 1 and -1
  const sunindextype n = size<K>(x);
  const double* xd = data(x);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

template <sunindextype K>
void constant(realtype c, N_Vector z) {
  const sunindextype n = size<K>(z);
  double* zd = data(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

template <sunindextype K>
void product(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = size<K>(x);
  for (sunindextype i = 0; i < n; ++i) data(z)[i] = data(x)[i] * data(y)[i];
}

template <sunindextype K>
void quotient(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = size<K>(x);
  for (sunindextype i = 0; i < n; ++i) data(z)[i] = data(x)[i] / data(y)[i];
}

template <sunindextype K>
void absolute(N_Vector x, N_Vector z) {
  const sunindextype n = size<K>(x);
  for (sunindextype i = 0; i < n; ++i) data(z)[i] = std::abs(data(x)[i]);
}

template <sunindextype K>
void inverse(N_Vector x, N_Vector z) {
  const sunindextype n = size<K>(x);
  for (sunindextype i = 0; i < n; ++i) data(z)[i] = 1.0 / data(x)[i];
}

template <sunindextype K>
void add_constant(N_Vector x, realtype b, N_Vector z) {
  const sunindextype n = size<K>(x);
  for (sunindextype i = 0; i < n; ++i) data(z)[i] = data(x)[i] + b;
}

template <sunindextype K>
realtype max_norm(N_Vector x) {
  const sunindextype n = size<K>(x);
  double m = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    if (std::abs(data(x)[i]) > m) m = std::abs(data(x)[i]);
  }
  return m;
}

template <sunindextype K>
realtype weighted_square_sum(N_Vector x, N_Vector w) {
  const sunindextype n = size<K>(x);
  const double* xd = data(x);
  const double* wd = data(w);
  double sum = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    const double p = xd[i] * wd[i];
    sum += p * p;
  }
  return sum;
}

template <sunindextype K>
realtype weighted_rms_norm(N_Vector x, N_Vector w) {
  return std::sqrt(weighted_square_sum<K>(x, w) / static_cast<double>(size<K>(x)));
}

/// z = sum c_i X_i, as SUNDIALS computes it for a vector without this operation: z = c_0 X_0, then
/// z += c_i X_i for i = 1, 2, ... in turn.
template <sunindextype K>
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  scale<K>(c[0], X[0], z);
  for (int i = 1; i < nvec; ++i) linear_sum<K>(c[i], X[i], 1.0, z, z);
  return 0;
}

/// Z_i = a_i x + Y_i, as SUNDIALS computes it for a vector without this operation.
template <sunindextype K>
int scale_add_multi(int nvec, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  for (int i = 0; i < nvec; ++i) linear_sum<K>(a[i], x, 1.0, Y[i], Z[i]);
  return 0;
}

/// Installs the operations above in v's table (N_VClone copies the table, so CVODE's own vectors,
/// cloned from the state, have them too): for the unit's 6 states compiled for that length.
template <sunindextype K>
void install_kernels(N_Vector v) {
  N_Vector_Ops ops = v->ops;
  ops->nvlinearsum = linear_sum<K>;
  ops->nvscale = scale<K>;
  ops->nvconst = constant<K>;
  ops->nvprod = product<K>;
  ops->nvdiv = quotient<K>;
  ops->nvabs = absolute<K>;
  ops->nvinv = inverse<K>;
  ops->nvaddconst = add_constant<K>;
  ops->nvmaxnorm = max_norm<K>;
  ops->nvwrmsnorm = weighted_rms_norm<K>;
  ops->nvwsqrsumlocal = weighted_square_sum<K>;
  ops->nvlinearcombination = linear_combination<K>;
  ops->nvscaleaddmulti = scale_add_multi<K>;
}

void install(N_Vector v) {
  if (length(v) == 6) {
    install_kernels<6>(v);
  } else {
    install_kernels<0>(v);
  }
}

/// The dense matrix's copy and A = c A + I, element by element as SUNDIALS does them.
int matrix_copy(SUNMatrix A, SUNMatrix B) {
  const sunindextype n = SM_LDATA_D(A);
  const double* a = SM_DATA_D(A);
  double* b = SM_DATA_D(B);
  for (sunindextype i = 0; i < n; ++i) b[i] = a[i];
  return 0;
}

int matrix_scale_add_identity(realtype c, SUNMatrix A) {
  const sunindextype rows = SM_ROWS_D(A);
  const sunindextype columns = SM_COLUMNS_D(A);
  for (sunindextype j = 0; j < columns; ++j) {
    double* col = SM_COLUMN_D(A, j);
    for (sunindextype i = 0; i < rows; ++i) {
      col[i] *= c;
      if (i == j) col[i] += 1.0;
    }
  }
  return 0;
}

void install(SUNMatrix A);

/// A clone (CVODE's saved Jacobian is one) gets these operations too.
SUNMatrix matrix_clone(SUNMatrix A) {
  SUNMatrix B = SUNDenseMatrix(SM_ROWS_D(A), SM_COLUMNS_D(A), A->sunctx);
  if (B) install(B);
  return B;
}

void install(SUNMatrix A) {
  A->ops->clone = matrix_clone;
  A->ops->copy = matrix_copy;
  A->ops->scaleaddi = matrix_scale_add_identity;
}

}  // namespace serial

/// CVODE's dense direct linear solver for a system of fixed size N, compiled here for the reason
/// above: the Newton matrix I - gamma J is factored in place by Gaussian elimination with partial
/// (row) pivoting, column by column, and solved by forward and back substitution, in the same
/// order of operations as SUNLinSol_Dense (so the same bits), with N known to the compiler. A
/// zero pivot is a recoverable failure (the pivot's column, 1-based), as there.
template <int N>
struct FixedDenseLu {
  std::array<int, N> pivot{};
  int last_flag = 0;

  static FixedDenseLu& of(SUNLinearSolver S) { return *static_cast<FixedDenseLu*>(S->content); }

  /// a: column-major N x N (column j at a + N j), factored in place into L (below the diagonal,
  /// unit diagonal implied) and U.
  int factor(double* a) {
    for (int k = 0; k < N; ++k) {
      double* col_k = a + N * k;
      int l = k;  // the pivot row: the first of the largest magnitude
      for (int i = k + 1; i < N; ++i) {
        if (std::abs(col_k[i]) > std::abs(col_k[l])) l = i;
      }
      pivot[static_cast<std::size_t>(k)] = l;
      if (col_k[l] == 0.0) return k + 1;
      if (l != k) {
        for (int j = 0; j < N; ++j) std::swap(a[N * j + l], a[N * j + k]);
      }
      const double mult = 1.0 / col_k[k];
      for (int i = k + 1; i < N; ++i) col_k[i] *= mult;
      for (int j = k + 1; j < N; ++j) {
        double* col_j = a + N * j;
        const double a_kj = col_j[k];
        if (a_kj != 0.0) {
          for (int i = k + 1; i < N; ++i) col_j[i] -= a_kj * col_k[i];
        }
      }
    }
    return 0;
  }

  void solve(const double* a, double* b) const {
    for (int k = 0; k < N; ++k) {
      const int pk = pivot[static_cast<std::size_t>(k)];
      if (pk != k) std::swap(b[k], b[pk]);
    }
    for (int k = 0; k < N - 1; ++k) {
      const double* col_k = a + N * k;
      for (int i = k + 1; i < N; ++i) b[i] -= col_k[i] * b[k];
    }
    for (int k = N - 1; k > 0; --k) {
      const double* col_k = a + N * k;
      b[k] /= col_k[k];
      for (int i = 0; i < k; ++i) b[i] -= col_k[i] * b[k];
    }
    b[0] /= a[0];
  }

  static SUNLinearSolver make(SUNContext ctx) {
    SUNLinearSolver S = SUNLinSolNewEmpty(ctx);
    if (!S) return nullptr;
    S->content = new FixedDenseLu();
    S->ops->gettype = [](SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; };
    S->ops->getid = [](SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; };
    S->ops->initialize = [](SUNLinearSolver s) {
      of(s).last_flag = 0;
      return 0;
    };
    S->ops->setup = [](SUNLinearSolver s, SUNMatrix A) -> int {
      FixedDenseLu& f = of(s);
      f.last_flag = f.factor(SM_DATA_D(A));
      return f.last_flag > 0 ? SUNLS_LUFACT_FAIL : 0;
    };
    S->ops->solve = [](SUNLinearSolver s, SUNMatrix A, N_Vector x, N_Vector b, realtype) -> int {
      const double* bd = N_VGetArrayPointer(b);
      double* xd = N_VGetArrayPointer(x);
      for (int i = 0; i < N; ++i) xd[i] = bd[i];
      of(s).solve(SM_DATA_D(A), xd);
      return 0;
    };
    S->ops->lastflag = [](SUNLinearSolver s) -> sunindextype { return of(s).last_flag; };
    S->ops->free = [](SUNLinearSolver s) -> int {
      if (!s) return 0;
      delete static_cast<FixedDenseLu*>(s->content);
      s->content = nullptr;
      SUNLinSolFreeEmpty(s);
      return 0;
    };
    return S;
  }
};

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
    for (N_Vector v : {y_, tmp_, abstol_}) serial::install(v);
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
    ls_ = n == 6 ? FixedDenseLu<6>::make(ctx_) : SUNLinSol_Dense(y_, A_, ctx_);
    if (!A_ || !ls_) fail("SUNDenseMatrix/SUNLinSol_Dense returned null");
    serial::install(A_);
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
