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
#   sensitivity (Sobol indices, Morris screening)    <- run, doe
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

ntsu_studies_library(support support/src/interrupt.cpp support/src/progress.cpp support/src/jobs.cpp support/src/checkpoint.cpp
                     support/src/mpi.cpp support/src/process.cpp)
target_link_libraries(ntsu_support PUBLIC Threads::Threads nlohmann_json::nlohmann_json PRIVATE TBB::tbb ntsu::files ntsu::field_data)
if(NTSU_MPI)  # the MPI layer (support/mpi.hpp); without it one rank
  target_link_libraries(ntsu_support PRIVATE MPI::MPI_C)
  target_compile_definitions(ntsu_support PRIVATE NTSU_HAVE_MPI=1)
endif()

ntsu_studies_library(run run/src/metrics.cpp run/src/channels.cpp run/src/resolve.cpp run/src/run.cpp run/src/outputs.cpp run/src/commands.cpp
                     run/src/dem_run.cpp)
target_link_libraries(ntsu_run PUBLIC ntsu::model ntsu::solvers ntsu::soil_surrogate ntsu::field_data
                                      ntsu::support nlohmann_json::nlohmann_json PRIVATE GSL::gsl)

ntsu_studies_library(rsm rsm/src/rsm.cpp)
target_link_libraries(ntsu_rsm PUBLIC ntsu::table nlohmann_json::nlohmann_json PRIVATE GSL::gsl)

ntsu_studies_library(doe doe/src/design.cpp doe/src/sweep.cpp)
target_link_libraries(ntsu_doe PUBLIC ntsu::run ntsu::rsm PRIVATE tomlplusplus::tomlplusplus)

ntsu_studies_library(fit fit/src/fit.cpp fit/src/validate_dem.cpp)
target_link_libraries(ntsu_fit PUBLIC ntsu::run ntsu::doe ntsu::plot PRIVATE GSL::gsl)

ntsu_studies_library(dem dem/src/cone.cpp dem/src/bed.cpp dem/src/force_calibration.cpp)
target_link_libraries(ntsu_dem PUBLIC ntsu::run)

ntsu_studies_library(field field/src/field.cpp)
target_link_libraries(ntsu_field PUBLIC ntsu::run PRIVATE tomlplusplus::tomlplusplus GSL::gsl)

ntsu_studies_library(plot plot/src/plot.cpp)
target_link_libraries(ntsu_plot PUBLIC ntsu::run ntsu::rsm PRIVATE GSL::gsl)

ntsu_studies_library(sensitivity sensitivity/src/sobol.cpp sensitivity/src/morris.cpp sensitivity/src/study.cpp)
target_link_libraries(ntsu_sensitivity PUBLIC ntsu::run ntsu::doe PRIVATE GSL::gsl)

ntsu_studies_library(bench bench/src/bench.cpp)
target_link_libraries(ntsu_bench PUBLIC ntsu::run ntsu::doe ntsu::sensitivity)

# Everything above, for the tests and the executable.
add_library(ntsu_studies INTERFACE)
add_library(ntsu::studies ALIAS ntsu_studies)
target_link_libraries(ntsu_studies INTERFACE ntsu::support ntsu::run ntsu::rsm ntsu::doe ntsu::fit ntsu::dem ntsu::sensitivity
                                             ntsu::field ntsu::plot ntsu::bench)

# The thin command-line front end; kept at build/studies/ntsu.
add_executable(ntsu cli/main.cpp cli/exit_codes.cpp cli/options.cpp
  cli/simulate.cpp cli/bench.cpp cli/doe.cpp cli/rsm.cpp cli/fit.cpp cli/compare.cpp cli/optimize.cpp
  cli/field.cpp cli/validate.cpp cli/plot.cpp cli/cone.cpp cli/bed.cpp cli/calibrate.cpp cli/sensitivity.cpp)
target_link_libraries(ntsu PRIVATE ntsu::studies CLI11::CLI11 GSL::gsl ntsu_warnings)
target_compile_definitions(ntsu PRIVATE NTSU_VERSION="${PROJECT_VERSION}")
set_target_properties(ntsu PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
if(NTSU_LTO_ACTIVE)
  target_link_options(ntsu PRIVATE -flto=auto)  # the fat objects' IR (top-level CMakeLists.txt)
endif()

# The Python module `ntsu` (issue 14): pybind11 and numpy from Debian, for Debian's python3. The build
# leaves the package importable with PYTHONPATH=build/python; `cmake --install` puts it into
# site-packages.
option(NTSU_BUILD_PYTHON "Build the Python module ntsu (pybind11, numpy)" ON)
if(NTSU_BUILD_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)  # Debian's, with the python3-* packages of install-deps.sh
  endif()
  find_package(Python3 3.11 COMPONENTS Interpreter Development.Module NumPy)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG)
  if(Python3_FOUND AND Python3_NumPy_FOUND AND pybind11_FOUND)
    set(NTSU_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "where the built Python package lies")
    set(NTSU_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "the interpreter the module is built for")
    pybind11_add_module(ntsu_python MODULE NO_EXTRAS python/core.cpp)  # no LTO: a quick link
    target_link_libraries(ntsu_python PRIVATE ntsu::studies fmt::fmt)
    set_target_properties(ntsu_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${NTSU_PYTHON_DIR}/ntsu)
    set(ntsu_python_files ${CMAKE_CURRENT_SOURCE_DIR}/python/ntsu/__init__.py
                          ${CMAKE_CURRENT_SOURCE_DIR}/python/ntsu/__init__.pyi
                          ${CMAKE_CURRENT_SOURCE_DIR}/python/ntsu/py.typed)
    add_custom_command(TARGET ntsu_python POST_BUILD
                       COMMAND ${CMAKE_COMMAND} -E copy_if_different ${ntsu_python_files} ${NTSU_PYTHON_DIR}/ntsu/)
    add_custom_target(ntsu_python_files ALL
                      COMMAND ${CMAKE_COMMAND} -E make_directory ${NTSU_PYTHON_DIR}/ntsu
                      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${ntsu_python_files} ${NTSU_PYTHON_DIR}/ntsu/
                      DEPENDS ${ntsu_python_files})
    install(TARGETS ntsu_python LIBRARY DESTINATION ${Python3_SITEARCH}/ntsu)
    install(FILES ${ntsu_python_files} DESTINATION ${Python3_SITEARCH}/ntsu)
  else()
    message(WARNING "ntsu: the Python module is not built (needs pybind11-dev, python3-dev, python3-numpy: "
                    "scripts/install-deps.sh installs them)")
  endif()
endif()
