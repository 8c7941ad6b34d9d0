# Command-line tests: each case runs the built ntsu executable from a bash script in a fresh
# temporary directory. Included from tests/CMakeLists.txt (the target ntsu exists there).
#   ctest -R cli            all of them
#   ctest -L cli_bad_input  bad input only
#   ctest -L cli_resume     resuming from damaged run records and checkpoints

find_program(NTSU_BASH bash REQUIRED)

set(NTSU_CLI_BAD_INPUT_CASES
    unparsable_toml
    unknown_key
    missing_key
    negative_mass
    zero_mass
    nan_value
    cone_index_zero
    cone_index_negative
    soil_cone_index_zero
    velocity_low
    velocity_high
    velocity_kmh_high
    duration_equals_settle
    duration_below_settle
    contact_law_option
    contact_law_card
    integrator_unknown
    unit_card_missing
    soil_card_is_directory
    out_parent_is_file
    out_is_file
    roughness_unknown
    ssc_negative
    option_not_a_number
    option_unknown
    soil_and_cone_index
    seed_negative
    sample_rate_low
    sample_rate_high
    rtol_high
    max_step_high
    heterogeneity_not_bool
    duration_nan
    duration_inf
    ssc_high
    cone_index_high
    validate_field_missing
    validate_sim_missing
    validate_record_bad_cell
    validate_field_json_bad
    compare_reference_missing
    compare_reference_bad_cell
    compare_results_bad_cell
    validate_dem_missing_column
    validate_dem_bad_cell
    validate_dem_duration
    validate_dem_options
    sensitivity_samples
    sensitivity_factors
    sensitivity_bootstrap
    sensitivity_morris_levels
    sensitivity_morris_trajectories
    sensitivity_morris_factors
    sensitivity_morris_bootstrap
    sensitivity_method_options
    replicates_zero
    plot_reference_missing
    plot_reference_bad_cell
    plot_reference_missing_run_dir
    calibrate_tolerance_low
    calibrate_tolerance_high
    calibrate_base_card_missing
    calibrate_base_card_bad_value
    calibrate_base_card_unknown_key
    calibrate_seeds_negative
    doe_jobs_negative
    doe_jobs_high
    doe_samples_zero
    option_hint_names_command
    fit_max_step
    optimize_rtol
    fit_velocity
    fit_responses
    fit_replicates
    cone_seed_negative)

set(NTSU_CLI_OUTPUT_CASES
    help
    version
    simulate_help
    simulate_outputs
    out_created
    velocity_kmh
    determinism
    solver_failure
    replicates
    user_files_survive
    bench_long)

foreach(case IN LISTS NTSU_CLI_BAD_INPUT_CASES)
  add_test(NAME cli.bad_input.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/bad_input.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.bad_input.${case} PROPERTIES TIMEOUT 60 LABELS "cli;cli_bad_input")
endforeach()

foreach(case IN LISTS NTSU_CLI_OUTPUT_CASES)
  add_test(NAME cli.outputs.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/outputs.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.outputs.${case} PROPERTIES TIMEOUT 60 LABELS "cli;cli_outputs")
endforeach()

# Study commands (rsm, fit, compare, optimize, doe).
set(NTSU_CLI_STUDY_CASES
    rsm_reference
    rsm_unknown_factor
    rsm_non_numeric
    fit_unknown_key
    fit_missing_column
    fit_replicates_small
    compare_self
    validate_dem_fixture
    validate_dem_replicates
    dem_table_keep
    sensitivity_small
    sensitivity_morris_small
    optimize_inverted_bounds
    optimize_small
    doe_paper
    doe_replicates
    doe_replicates_refused
    doe_unknown_design
    doe_bad_factors
    plot_run
    plot_without_gnuplot
    field_validate
    field_bad_window)
foreach(case IN LISTS NTSU_CLI_STUDY_CASES)
  add_test(NAME cli.studies.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/studies.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.studies.${case} PROPERTIES TIMEOUT 60 LABELS "cli;cli_studies")
endforeach()

# The mini-DEM commands (cone, calibrate).
set(NTSU_CLI_DEM_CASES
    params_negative_modulus
    params_poisson
    params_friction
    params_time_step
    params_unknown_key
    params_too_many_particles
    bond_scale_unstable
    cone_outputs
    cone_resume
    cone_sigint
    calibrate_card
    calibrate_resume
    calibrate_bad_target)
foreach(case IN LISTS NTSU_CLI_DEM_CASES)
  add_test(NAME cli.dem.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/dem.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.dem.${case} PROPERTIES TIMEOUT 120 LABELS "cli;cli_dem")
endforeach()

# ntsu bed (the co-simulation's particle bed): label cli_dem, names cli.dem.bed.*.
set(NTSU_CLI_BED_CASES
    outputs
    resume
    sets_share_packing
    bad_options
    corrupt
    other_set
    checkpoint_damaged
    sigterm)
foreach(case IN LISTS NTSU_CLI_BED_CASES)
  add_test(NAME cli.dem.bed.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/bed.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.dem.bed.${case} PROPERTIES TIMEOUT 120 LABELS "cli;cli_dem")
endforeach()

# Resuming from damaged files (doe's run records, cone's checkpoint): redone or refused, never trusted.
set(NTSU_CLI_RESUME_CASES
    doe_run_truncated
    doe_run_empty
    doe_run_other_inputs
    doe_run_other_test
    doe_run_no_metrics
    doe_run_metric_missing
    doe_run_metric_not_number
    doe_run_metrics_null
    cone_checkpoint_truncated
    cone_checkpoint_short
    cone_checkpoint_corrupt
    cone_checkpoint_trailing
    cone_checkpoint_json_truncated)
foreach(case IN LISTS NTSU_CLI_RESUME_CASES)
  add_test(NAME cli.resume.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/resume.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.resume.${case} PROPERTIES TIMEOUT 120 LABELS "cli;cli_resume")
endforeach()

# ntsu simulate --soil-model dem (the full DEM mode) on a coarse test bed: label cli_dem, names
# cli.dem.mode.*.
set(NTSU_CLI_DEM_MODE_CASES
    outputs
    deterministic_resume
    bad_input
    patch_vs_whole
    core_vs_full
    coupling_halved
    bench_quick
    doe
    validate_design)
foreach(case IN LISTS NTSU_CLI_DEM_MODE_CASES)
  add_test(NAME cli.dem.mode.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/dem_mode.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.dem.mode.${case} PROPERTIES TIMEOUT 300 LABELS "cli;cli_dem")
endforeach()

# SIGKILL at seeded random moments, then resume (issue 15): the short version of
# scripts/sigkill-resume.sh (3 kills each of a 200-run LHS, a small cone test, a coarse bed and a
# DEM-mode run on it; the script's default is 20).
add_test(NAME cli.resume.sigkill COMMAND ${NTSU_BASH} ${PROJECT_SOURCE_DIR}/scripts/sigkill-resume.sh 3 1)
set_tests_properties(cli.resume.sigkill PROPERTIES TIMEOUT 240 LABELS "cli;cli_resume"
                     ENVIRONMENT "NTSU=$<TARGET_FILE:ntsu>;OMP_WAIT_POLICY=PASSIVE")

# Faults (issue 15): full disks and read-only output directories (tmpfs mounts: root; skipped,
# exit 77, where they cannot be mounted) end with exit 4 and nothing half-written; numeric faults
# end with exit 0, 2 or 3 (time and state), never a hang, within the run's step budget.
#   ctest -L cli_faults
set(NTSU_CLI_FAULT_CASES
    numeric_stiffness_refused
    numeric_stiffness_max
    numeric_damping_budget
    numeric_zero_mass
    numeric_tiny_mass
    numeric_cone_index_jump
    numeric_doe_failed_runs
    disk_full_simulate
    disk_full_doe
    disk_full_doe_dem
    disk_full_cone
    read_only_simulate
    read_only_doe
    read_only_cone)
foreach(case IN LISTS NTSU_CLI_FAULT_CASES)
  add_test(NAME cli.faults.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/faults.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.faults.${case} PROPERTIES TIMEOUT 240 SKIP_RETURN_CODE 77 LABELS "cli;cli_faults")
endforeach()

# MPI-distributed sweeps (issue 13): mpirun --oversubscribe -n 2 / -n 3 against --jobs 1; skipped
# (exit 77) when ntsu is built without MPI.
#   ctest -L cli_mpi
set(NTSU_CLI_MPI_CASES
    same_rows
    resume
    handshake
    rank_failure
    sensitivity
    other_commands)
foreach(case IN LISTS NTSU_CLI_MPI_CASES)
  add_test(NAME cli.mpi.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/mpi.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.mpi.${case} PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 LABELS "cli;cli_mpi"
                       ENVIRONMENT "NTSU_MPI_BUILT=$<IF:$<BOOL:${NTSU_MPI}>,ON,OFF>")
endforeach()

# ntsu calibrate --forces on a coarse bed (issue 11, item 1): cli.dem.forces.*.
foreach(case IN ITEMS fit resume bad_input)
  add_test(NAME cli.dem.forces.${case}
           COMMAND ${NTSU_BASH} ${CMAKE_CURRENT_LIST_DIR}/dem_forces.sh $<TARGET_FILE:ntsu> ${case})
  set_tests_properties(cli.dem.forces.${case} PROPERTIES TIMEOUT 300 LABELS "cli;cli_dem")
endforeach()
