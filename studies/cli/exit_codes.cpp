#include "exit_codes.hpp"

#include <iostream>
#include <stdexcept>

#include "ntsu/errors.hpp"
#include "ntsu/solvers/integrator.hpp"
#include "ntsu/support/mpi.hpp"

namespace ntsu::cli {

int run_guarded(const std::function<int()>& command) noexcept {
  auto report = [](const char* kind, const char* what, ExitCode code) {
    try {
      std::cerr << "ntsu: " << kind << ": " << what << "\n";
    } catch (...) {
    }
    return static_cast<int>(code);
  };
  try {
    return command();
  } catch (const studies::mpi::PeerError& e) {
    return static_cast<int>(e.exit_code());  // another rank's error: rank 0 prints it for the job
  } catch (const solvers::SolverError& e) {
    return report("solver failure", e.what(), e.exit_code());
  } catch (const Error& e) {
    return report("error", e.what(), e.exit_code());
  } catch (const std::invalid_argument& e) {
    return report("error", e.what(), ExitCode::bad_input);
  } catch (const std::bad_alloc&) {
    return report("error", "out of memory", ExitCode::internal_error);
  } catch (const std::exception& e) {
    return report("internal error", e.what(), ExitCode::internal_error);
  } catch (...) {
    return report("internal error", "unknown exception", ExitCode::internal_error);
  }
}

}  // namespace ntsu::cli
