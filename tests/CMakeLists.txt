find_package(GTest REQUIRED)
# Sanitized builds run 2-3x slower: scripts/sanitize.sh scales every test's timeout by 4.
set(NTSU_TEST_TIMEOUT_SCALE 1 CACHE STRING "Factor on every test's timeout (sanitized builds)")
math(EXPR NTSU_GTEST_TIMEOUT "300 * ${NTSU_TEST_TIMEOUT_SCALE}")

# Unit and physics tests: one executable per area, sources listed explicitly.
function(ntsu_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ntsu::studies GSL::gsl GTest::gtest GTest::gtest_main fmt::fmt
                                        ntsu_warnings)
  target_compile_definitions(${name} PRIVATE NTSU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # OpenMP threads sleep while they wait: on a shared or small machine spinning DEM threads starve
  # each other (10-50x slower)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${NTSU_GTEST_TIMEOUT} ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endfunction()

include(GoogleTest)
ntsu_test(test_model test_contact_law.cpp test_kinematics.cpp test_energy.cpp test_reductions.cpp
          test_impacts.cpp)
ntsu_test(test_soil test_soil_surrogate.cpp test_terrain.cpp test_law_fit.cpp)
ntsu_test(test_run test_metrics.cpp test_simulate.cpp test_seam.cpp test_cards.cpp test_fit.cpp
          test_reference_data.cpp)
ntsu_test(test_doe test_design.cpp test_sweep.cpp)
ntsu_test(test_field test_field.cpp)
ntsu_test(test_plot test_plot.cpp)
ntsu_test(test_dem test_dem.cpp)
ntsu_test(test_dem_shapes test_dem_shapes.cpp)
ntsu_test(test_dem_bodies test_dem_bodies.cpp)
ntsu_test(test_dem_bed test_dem_bed.cpp)
ntsu_test(test_io test_io.cpp)
ntsu_test(test_sensitivity test_sensitivity.cpp test_morris.cpp)

# Tables, response surfaces and ANOVA (no simulation)
add_executable(test_rsm test_table.cpp test_rsm.cpp)
target_link_libraries(test_rsm PRIVATE ntsu::rsm GSL::gsl fmt::fmt GTest::gtest GTest::gtest_main ntsu_warnings)
target_compile_definitions(test_rsm PRIVATE NTSU_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_rsm DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${NTSU_GTEST_TIMEOUT})

# Command-line tests (bad input, outputs, help) run the built ntsu executable.
include(cli/cli_tests.cmake)

# The Python module (issue 14): pytest on the built package, against the built command line.
if(TARGET ntsu_python)
  add_test(NAME python.pytest
           COMMAND ${NTSU_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.pytest PROPERTIES TIMEOUT 300 LABELS python
                       ENVIRONMENT "PYTHONPATH=${NTSU_PYTHON_DIR};NTSU_EXE=$<TARGET_FILE:ntsu>;OMP_WAIT_POLICY=PASSIVE")
endif()

# The scaled timeouts of every test added above (the gtest cases get theirs at discovery).
if(NOT NTSU_TEST_TIMEOUT_SCALE EQUAL 1)
  get_property(ntsu_all_tests DIRECTORY PROPERTY TESTS)
  foreach(t IN LISTS ntsu_all_tests)
    get_test_property(${t} TIMEOUT old_timeout)
    if(old_timeout)
      math(EXPR new_timeout "${old_timeout} * ${NTSU_TEST_TIMEOUT_SCALE}")
      set_tests_properties(${t} PROPERTIES TIMEOUT ${new_timeout})
    endif()
    get_test_property(${t} ENVIRONMENT old_env)
    if(NOT old_env)
      set(old_env "")
    endif()
    set_tests_properties(${t} PROPERTIES ENVIRONMENT "${old_env};NTSU_TIMEOUT_SCALE=${NTSU_TEST_TIMEOUT_SCALE}")
  endforeach()
endif()
