# Fuzz targets (issue 15): one per loader, fuzz_<name>.cpp defining LLVMFuzzerTestOneInput over the
# project's real parsing and validation code (README.md here).
#
#   ordinary build  fuzz_replay_<name>: the target with replay_main.cpp, which feeds it every file of
#                   corpus/<name>/ and regressions/<name>/ (test fuzz.replay.<name>, label fuzz)
#   -DNTSU_FUZZ=ON  fuzz_<name>: the target linked with libFuzzer (clang; scripts/fuzz.sh), and the same
#                   tests through it (-runs=0 runs each input once)
set(NTSU_FUZZ_TARGETS
    unit_card soil_card dem_params factors
    design_csv doe_levels published_runs field_test reference_manifest accelerometer cone_target
    run_record checkpoint_record dem_checkpoint bed_file
    CACHE INTERNAL "The fuzz targets (tests/fuzz/fuzz_<name>.cpp)")

foreach(name IN LISTS NTSU_FUZZ_TARGETS)
  if(NTSU_FUZZ)
    set(exe fuzz_${name})
    add_executable(${exe} fuzz_${name}.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
    set(run_once -runs=0)
  else()
    set(exe fuzz_replay_${name})
    add_executable(${exe} fuzz_${name}.cpp replay_main.cpp)
    set(run_once)
  endif()
  # ntsu::doe brings every loader: field_data, support (checkpoints), soil_surrogate (DEM states), run
  target_link_libraries(${exe} PRIVATE ntsu::doe ntsu_warnings)
  add_test(NAME fuzz.replay.${name}
           COMMAND ${exe} ${run_once} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz.replay.${name} PROPERTIES LABELS fuzz TIMEOUT 120 ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
endforeach()
