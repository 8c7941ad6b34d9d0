# Everything a user runs, one folder (and one library) per idea. Each target links only what it
# uses, so the dependency direction reads off this file:
#
#   support (signals, progress, jobs, checkpoints) <- field_data's files
#   run     (settings, pipeline, metrics, outputs)   <- support
#   rsm     (response surfaces, ANOVA)               <- field_data's table
#   doe     (designs, sweep)                         <- run, rsm
#   fit     (fit, compare, optimize, validate --against dem) <- run, doe, plot
#   dem     (cone, calibrate, bed)                   <- run, support
#   field   (accelerometer records, validate)        <- run
#   plot    (gnuplot)                                <- run, rsm
#   bench   (kernel and study benchmarks)            <- run, doe, dem
#   cli     (the ntsu executable, one file per command)
find_package(Threads REQUIRED)

function(ntsu_studies_library name)
  add_library(ntsu_${name} ${ARGN})
  add_library(ntsu::${name} ALIAS ntsu_${name})
  target_include_directories(ntsu_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/${name}/include)
  target_link_libraries(ntsu_${name} PRIVATE fmt::fmt ntsu_warnings)
  target_compile_definitions(ntsu_${name} PRIVATE NTSU_VERSION="${PROJECT_VERSION}")
endfunction()

ntsu_studies_library(support support/src/interrupt.cpp support/src/progress.cpp support/src/jobs.cpp support/src/checkpoint.cpp)
target_link_libraries(ntsu_support PUBLIC Threads::Threads nlohmann_json::nlohmann_json PRIVATE TBB::tbb ntsu::files ntsu::field_data)

ntsu_studies_library(run run/src/metrics.cpp run/src/channels.cpp run/src/resolve.cpp run/src/run.cpp run/src/outputs.cpp run/src/commands.cpp
                     run/src/dem_run.cpp)
target_link_libraries(ntsu_run PUBLIC ntsu::model ntsu::solvers ntsu::soil_surrogate ntsu::field_data
                                      ntsu::support nlohmann_json::nlohmann_json)

ntsu_studies_library(rsm rsm/src/rsm.cpp)
target_link_libraries(ntsu_rsm PUBLIC ntsu::table nlohmann_json::nlohmann_json PRIVATE GSL::gsl)

ntsu_studies_library(doe doe/src/design.cpp doe/src/sweep.cpp)
target_link_libraries(ntsu_doe PUBLIC ntsu::run ntsu::rsm PRIVATE tomlplusplus::tomlplusplus)

ntsu_studies_library(fit fit/src/fit.cpp fit/src/validate_dem.cpp)
target_link_libraries(ntsu_fit PUBLIC ntsu::run ntsu::doe ntsu::plot PRIVATE GSL::gsl)

ntsu_studies_library(dem dem/src/cone.cpp dem/src/bed.cpp)
target_link_libraries(ntsu_dem PUBLIC ntsu::run)

ntsu_studies_library(field field/src/field.cpp)
target_link_libraries(ntsu_field PUBLIC ntsu::run PRIVATE tomlplusplus::tomlplusplus GSL::gsl)

ntsu_studies_library(plot plot/src/plot.cpp)
target_link_libraries(ntsu_plot PUBLIC ntsu::run ntsu::rsm)

ntsu_studies_library(bench bench/src/bench.cpp)
target_link_libraries(ntsu_bench PUBLIC ntsu::run ntsu::doe)

# Everything above, for the tests and the executable.
add_library(ntsu_studies INTERFACE)
add_library(ntsu::studies ALIAS ntsu_studies)
target_link_libraries(ntsu_studies INTERFACE ntsu::support ntsu::run ntsu::rsm ntsu::doe ntsu::fit ntsu::dem
                                             ntsu::field ntsu::plot ntsu::bench)

# The thin command-line front end; kept at build/studies/ntsu.
add_executable(ntsu cli/main.cpp cli/exit_codes.cpp cli/options.cpp
  cli/simulate.cpp cli/bench.cpp cli/doe.cpp cli/rsm.cpp cli/fit.cpp cli/compare.cpp cli/optimize.cpp
  cli/field.cpp cli/validate.cpp cli/plot.cpp cli/cone.cpp cli/bed.cpp cli/calibrate.cpp)
target_link_libraries(ntsu PRIVATE ntsu::studies CLI11::CLI11 GSL::gsl ntsu_warnings)
target_compile_definitions(ntsu PRIVATE NTSU_VERSION="${PROJECT_VERSION}")
set_target_properties(ntsu PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
