cmake_minimum_required(VERSION 3.25)
project(ntsu VERSION 0.1.0 DESCRIPTION "No-till seeding unit vibration simulator" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# position-independent code everywhere: the libraries also link into the Python module
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NTSU_BUILD_TESTS "Build the test suite" ON)
# Issue 12, the surrogate's speed; every output bit-identical (scripts/check-identical.sh).
# -fno-semantic-interposition: the code is position-independent (above), and without this GCC keeps
# an exported function of a file from being inlined into another of the same file.
# NTSU_LTO: the ntsu executable is linked with link-time optimization (GCC, Release), so that the
# soil law, the profiles and the model inline across their libraries; the objects carry both GCC's
# IR and their code (fat objects), so the tests and the Python module link them as before.
option(NTSU_LTO "Link-time optimization of the ntsu executable (GCC Release builds)" ON)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-fno-semantic-interposition)
endif()
set(NTSU_LTO_ACTIVE OFF)
if(NTSU_LTO AND CMAKE_BUILD_TYPE STREQUAL "Release" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(NTSU_LTO_ACTIVE ON)
  add_compile_options(-flto=auto -ffat-lto-objects)
  add_link_options(-fno-lto)  # GCC would optimize every link that sees the IR; only ntsu's does
endif()
# Issue 15. NTSU_SANITIZE: a comma list for -fsanitize= (e.g. "address,undefined") applied to the
# whole project and suite; build it in its own folder (.ci/run uses build-sanitize/).
# NTSU_FUZZ: libFuzzer targets (tests/fuzz/), clang only; every library is then built with
# fuzzer coverage (scripts/fuzz.sh configures build-fuzz/ this way).
set(NTSU_SANITIZE "" CACHE STRING "Sanitizers for -fsanitize= (empty: none), e.g. address,undefined")
option(NTSU_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(NTSU_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NTSU_FUZZ needs clang (CXX=clang++-14); this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  if(NTSU_SANITIZE STREQUAL "")
    set(NTSU_SANITIZE "address,undefined")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(NOT NTSU_SANITIZE STREQUAL "")
  # Every report fails: UBSan does not recover, so a test that triggers one exits non-zero.
  add_compile_options(-fsanitize=${NTSU_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${NTSU_SANITIZE})
endif()

# ---- dependencies: all from Debian packages ------------------------------------------------
find_package(SUNDIALS 6 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GSL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(TBB REQUIRED)  # oneTBB: the one job pool
# Issue 13: MPI-distributed sweeps (mpirun -n N ntsu doe|sensitivity), OpenMPI from Debian
# (libopenmpi-dev). On when MPI is found; without it ntsu is one rank and never needs mpirun.
find_package(MPI COMPONENTS C QUIET)
option(NTSU_MPI "MPI-distributed sweeps (needs MPI, e.g. libopenmpi-dev)" ${MPI_C_FOUND})
if(NTSU_MPI AND NOT MPI_C_FOUND)
  message(FATAL_ERROR "NTSU_MPI is on but no MPI was found: install libopenmpi-dev (scripts/install-deps.sh) "
                      "or configure with -DNTSU_MPI=OFF")
endif()

# ---- warnings as an INTERFACE target -------------------------------------------------------
add_library(ntsu_warnings INTERFACE)
target_compile_options(ntsu_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                               -Wno-sign-conversion)
# GCC 12 false positives inside libstdc++ and nlohmann headers
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(ntsu_warnings INTERFACE -Wno-restrict -Wno-maybe-uninitialized)
endif()

# Link order shows the dependency direction:
#   model  <-  soil_surrogate  <-  field_data  <-  studies  <-  ntsu (cli)
#   solvers (independent of model: it integrates any ODE given as functions)
add_subdirectory(model)
add_subdirectory(solvers)
add_subdirectory(soil_surrogate)
add_subdirectory(field_data)
add_subdirectory(studies)

if(NTSU_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # Fuzz targets: replayed over their corpora and regressions in every build, fuzzed with NTSU_FUZZ
  add_subdirectory(tests/fuzz)
endif()
