#include "ntsu/errors.hpp"
#include "ntsu/solvers/integrator.hpp"

#include <sstream>

#include "solver_backends.hpp"

namespace ntsu::solvers {
namespace {

std::string describe(const std::string& integrator, const std::string& what, double t,
                     const std::vector<double>& y) {
  std::ostringstream msg;
  msg.precision(10);
  msg << integrator << " failed at t = " << t << " s: " << what << "; state y = [";
  for (std::size_t i = 0; i < y.size(); ++i) msg << (i ? ", " : "") << y[i];
  msg << "]";
  return msg.str();
}

}  // namespace

SolverError::SolverError(const std::string& integrator, const std::string& what, double t,
                         std::vector<double> y)
    : ComputeError(describe(integrator, what, t, y)), t_(t), y_(std::move(y)) {}

const std::vector<std::string>& integrator_names() {
  static const std::vector<std::string> names{"cvode", "gsl"};
  return names;
}

std::unique_ptr<Integrator> make_integrator(std::string_view name, const OdeSystem& system,
                                            const IntegratorSettings& settings) {
  if (name == "cvode") return detail::make_cvode(system, settings);
  if (name == "gsl") return detail::make_gsl(system, settings);
  throw InputError("unknown integrator '" + std::string(name) +
                              "'; allowed: cvode, gsl");
}

}  // namespace ntsu::solvers
