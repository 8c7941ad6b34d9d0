/// ntsu: the command-line front end. Parsing only; every subcommand is a call into the libraries.

#include <CLI/CLI.hpp>
#include <gsl/gsl_errno.h>
#include <malloc.h>

#include <iostream>
#include <vector>

#include "commands.hpp"
#include "exit_codes.hpp"
#include "ntsu/errors.hpp"
#include "ntsu/run/outputs.hpp"
#include "ntsu/support/mpi.hpp"

int main(int argc, char** argv) {
  using namespace ntsu;
  gsl_set_error_handler_off();  // GSL reports through return codes, which the libraries check
  // A run allocates its time series and frees them at its end. With glibc's default (128 KiB, or
  // twice the adaptive mmap threshold) the heap's free top was given back to the kernel after
  // every run of a sweep and faulted in again by the next: about 40 page faults and 0.5 ms a
  // surrogate run, 10 % of a 1-job sweep (README, Performance). Memory freed stays in the process
  // up to this much; the kernel gets it back at exit.
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"ntsu: vibration of a no-till planter row unit (planar multibody model, CVODE "
               "events, reduced soil law). Units are in the option help."};
  app.set_version_flag("--version", "ntsu " + studies::ntsu_version());
  app.require_subcommand(1);
  const std::vector<cli::Command> commands{cli::add_simulate(app), cli::add_bench(app), cli::add_cone(app), cli::add_bed(app), cli::add_calibrate(app), cli::add_fit(app), cli::add_compare(app), cli::add_optimize(app), cli::add_doe(app), cli::add_field(app), cli::add_validate(app), cli::add_plot(app), cli::add_rsm(app), cli::add_sensitivity(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version (CallForHelp derives from Success)
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Point at the help of the command that was given (the first argument naming one).
    std::string command = "SUBCOMMAND";
    for (int i = 1; i < argc; ++i) {
      for (const CLI::App* sub : app.get_subcommands({})) {
        if (sub->get_name() == argv[i]) command = argv[i];
      }
      if (command != "SUBCOMMAND") break;
    }
    std::cerr << "ntsu: error: " << e.what() << "\nRun 'ntsu --help' or 'ntsu " << command << " --help'.\n";
    return static_cast<int>(ntsu::ExitCode::bad_input);
  }

  for (const cli::Command& c : commands) {
    if (!c.app->parsed()) continue;
    const std::string name = c.app->get_name();
    if (studies::mpi::launched_size() > 1 && name != "doe" && name != "sensitivity") {
      // N copies of one run would write the same files: refused rather than run N times
      std::cerr << "ntsu: error: mpirun: ntsu " << name << " runs in one process; under mpirun -n N only doe and "
                << "sensitivity spread their runs over the ranks (run it without mpirun, or with -n 1)\n";
      return static_cast<int>(ExitCode::bad_input);
    }
    return cli::run_guarded(c.run);
  }
  return static_cast<int>(ExitCode::bad_input);  // require_subcommand(1) makes this unreachable
}
