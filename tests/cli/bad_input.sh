#!/usr/bin/env bash
# Bad input to `ntsu simulate` and the other commands (validate, compare, plot, calibrate, doe, fit,
# optimize, cone): every case must exit non-zero with an "ntsu: error:" message that names the file
# and the key or option, states the allowed range or values, and leaves no output directory or file
# behind (see expect_bad_input, expect_refused and expect_refused_out in common.sh).
#
# usage: bash bad_input.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

ALL_LAWS=(linear-damped hunt-crossley lankarani-nikravesh flores)
REF_TABLE=$SRC/field_data/reference/doe_results_calibration.csv
DEM_TARGET=$SRC/field_data/dem/targets/loam_ci018.csv

# bad_table NAME SED_SCRIPT: writes $W/NAME, the reference table edited by sed, and sets TABLE to its
# path (aborts the case if the edit changed nothing).
DEM_TABLE=$SRC/tests/cli/dem_results_fixture.csv
bad_table() {
  TABLE=$W/$1
  sed -e "$2" "$REF_TABLE" >"$TABLE" || exit 1
  if cmp -s "$REF_TABLE" "$TABLE"; then
    echo "test setup error: the edit of $1 changed nothing" >&2
    exit 1
  fi
}

# expect_refused_calibrate CHECK ARGS...: `ntsu calibrate --target ... ARGS` with the study's bed must
# be refused (expect_refused) writing neither the card nor the report: with --out a new card and
# --report a new directory, then with --out an existing card and --report an existing directory.
expect_refused_calibrate() {
  local check=$1
  shift
  echo "# user card, must survive" >"$W/existing.toml"
  mkdir -p "$W/existing_report"
  echo "user notes, must survive" >"$W/existing_report/notes.txt"
  expect_refused "$check" calibrate --target "$DEM_TARGET" "$@" --out "$W/new.toml" --report "$W/new_report"
  [ ! -e "$W/new.toml" ] && [ ! -e "$W/new_report" ] || fail "the refused run created its card or report"
  expect_refused "$check" calibrate --target "$DEM_TARGET" "$@" --out "$W/existing.toml" --report "$W/existing_report"
}

case "$CASE" in

  # 1. unparsable TOML: the message names the file and the line (file:line[:column]).
  unparsable_toml)
    unit_card unit.toml 's/^\[frame\]$/[frame/'
    line=$(grep -n '^\[frame$' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "not valid TOML"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 2. unknown key
  unknown_key)
    unit_card unit.toml '/^\[frame\]$/a frobnicate = 1'
    check() { err_has "$CARD" "frame.frobnicate" "unknown key"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 3. missing key
  missing_key)
    unit_card unit.toml '/^\[frame\]$/,/^\[/{/^mass_kg *=/d}'
    check() { err_has "$CARD" "frame.mass_kg" "missing key"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 4. negative and zero masses
  negative_mass)
    unit_card unit.toml '/^\[frame\]$/,/^\[/{s/^mass_kg *=.*/mass_kg = -5/}'
    line=$(grep -n '^mass_kg = -5$' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "frame.mass_kg" "> 0" "-5"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;
  zero_mass)
    unit_card unit.toml '/^\[gauge_wheel\]$/,/^\[/{s/^mass_kg *=.*/mass_kg = 0/}'
    check() { err_has "$CARD" "gauge_wheel.mass_kg" "> 0"; err_lacks "frame.mass_kg"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 5. NaN in a card (TOML accepts nan as a float)
  nan_value)
    unit_card unit.toml 's/^link_length_m *=.*/link_length_m = nan/'
    check() { err_has "$CARD" "linkage.link_length_m" "[0.05, 2]"; err_matches '[Nn]a[Nn]|finite'; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 6. cone index <= 0, on the command line and in a soil card
  cone_index_zero)
    check() { err_has "cone-index" "(0, 5] MPa"; }
    expect_bad_input 2 check --cone-index 0 "${SHORT[@]}"
    ;;
  cone_index_negative)
    check() { err_has "cone-index" "(0, 5] MPa" "-0.1"; }
    expect_bad_input 2 check --cone-index -0.1 "${SHORT[@]}"
    ;;
  soil_cone_index_zero)
    soil_card soil.toml 's/^ci_MPa = \[[^,]*,/ci_MPa = [0.0,/'
    check() { err_has "$CARD" "cone_index.ci_MPa" "(0, 20]" "MPa"; }
    expect_bad_input 2 check --soil "$CARD" "${SHORT[@]}"
    ;;

  # 7. velocity outside 0.1-10 m/s
  velocity_low)
    check() { err_has "velocity" "[0.1, 10] m/s" "0.05"; }
    expect_bad_input 2 check --velocity 0.05 "${SHORT[@]}"
    ;;
  velocity_high)
    check() { err_has "velocity" "[0.1, 10] m/s" "12"; }
    expect_bad_input 2 check --velocity 12 "${SHORT[@]}"
    ;;
  velocity_kmh_high)
    check() { err_has "velocity-kmh" "[0.36, 36] km/h" "got 50"; }
    expect_bad_input 2 check --velocity-kmh 50 "${SHORT[@]}"
    ;;

  # 8. duration <= settle
  duration_equals_settle)
    check() { err_has "duration" "settle"; }
    expect_bad_input 2 check --duration 1 --settle 1
    ;;
  duration_below_settle)
    check() { err_has "duration" "settle"; }
    expect_bad_input 2 check --duration 0.5 --settle 1
    ;;

  # 9. unknown contact law, on the command line and in a unit card
  contact_law_option)
    check() { err_has "contact-law" "bogus" "${ALL_LAWS[@]}"; }
    expect_bad_input 2 check --contact-law bogus "${SHORT[@]}"
    ;;
  contact_law_card)
    unit_card unit.toml 's/^contact_law *=.*/contact_law = "bogus"/'
    check() { err_has "$CARD" "handle.contact_law" "bogus" "${ALL_LAWS[@]}"; }
    expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    ;;

  # 10. unknown integrator
  integrator_unknown)
    check() { err_has "integrator" "rk4" "cvode" "gsl"; }
    expect_bad_input 2 check --integrator rk4 "${SHORT[@]}"
    ;;

  # 11. unreadable files: a path that does not exist, a soil card that is a directory
  unit_card_missing)
    check() { err_has "/nonexistent/x.toml"; err_matches 'cannot (open|read)|[Nn]o such file'; }
    expect_bad_input 2 check --unit /nonexistent/x.toml "${SHORT[@]}"
    ;;
  soil_card_is_directory)
    mkdir "$W/soil_dir.toml"
    # The file cannot be read: say so, rather than parse it as an empty card.
    check() {
      err_has "$W/soil_dir.toml"
      err_matches 'directory|cannot (open|read)|read error|not a (regular )?file'
      err_lacks "missing key"
    }
    expect_bad_input 2 check --soil "$W/soil_dir.toml" "${SHORT[@]}"
    ;;

  # 12. output directory that cannot be created: its parent is a regular file (root ignores
  # permission bits). Exit code 4, nothing created, the file untouched.
  out_parent_is_file)
    echo "a regular file" >"$W/plain_file"
    before=$(snapshot)
    run nested simulate "${SHORT[@]}" --out "$W/plain_file/sub/out"
    expect_rc 4; err_is_error; out_empty
    err_has "$W/plain_file/sub/out" "not a directory"
    run child simulate "${SHORT[@]}" --out "$W/plain_file/out"
    expect_rc 4; err_is_error; out_empty
    err_has "$W/plain_file/out"
    [ "$before" = "$(snapshot)" ] || fail "the failing runs changed the work tree"
    [ -f "$W/plain_file" ] && [ "$(cat "$W/plain_file")" = "a regular file" ] ||
      fail "the regular file was changed"
    ;;
  out_is_file)
    echo "a regular file" >"$W/plain_file"
    before=$(snapshot)
    run out_file simulate "${SHORT[@]}" --out "$W/plain_file"
    expect_rc 4; err_is_error; out_empty
    err_has "$W/plain_file" "not a directory"
    [ "$before" = "$(snapshot)" ] || fail "the failing run changed the work tree"
    ;;

  # 13. unknown roughness class
  roughness_unknown)
    check() { err_has "roughness" "'Q'" "A, B, C, D, E, F, G, H" "none"; }
    expect_bad_input 2 check --roughness Q "${SHORT[@]}"
    ;;

  # 14. negative downforce-spring stiffness
  ssc_negative)
    check() { err_has "ssc" "[0, 1000] N/mm" "-1"; }
    expect_bad_input 2 check --ssc -1 "${SHORT[@]}"
    ;;

  # Command-line syntax errors are bad input too: exit code 2 and the "ntsu: error:" format.
  option_not_a_number)
    check() { err_has "--velocity" "fast"; }
    expect_bad_input 2 check --velocity fast "${SHORT[@]}"
    ;;
  option_unknown)
    check() { err_has "--frobnicate"; }
    expect_bad_input 2 check --frobnicate 1 "${SHORT[@]}"
    ;;
  soil_and_cone_index)
    check() { err_has "--soil" "--cone-index"; }
    expect_bad_input 2 check --soil "$REF_SOIL" --cone-index 0.18 "${SHORT[@]}"
    ;;
  # The seed is unsigned: -1 must be refused, not wrapped to 2^64 - 1.
  seed_negative)
    check() { err_has "seed" "-1"; }
    expect_bad_input 2 check --seed -1 "${SHORT[@]}"
    ;;

  # 15. the numerical options of simulate, each outside its range
  sample_rate_low)
    check() { err_has "sample-rate" "[10, 100000] Hz" "got 5"; }
    expect_bad_input 2 check --sample-rate 5 "${SHORT[@]}"
    ;;
  sample_rate_high)
    check() { err_has "sample-rate" "[10, 100000] Hz"; err_matches 'got (1e\+0?6|1000000)'; }
    expect_bad_input 2 check --sample-rate 1e6 "${SHORT[@]}"
    ;;
  rtol_high)
    check() { err_has "rtol" "[1e-13, 1e-2]" "got 0.5"; }
    expect_bad_input 2 check --rtol 0.5 "${SHORT[@]}"
    ;;
  max_step_high)
    check() { err_has "max-step" "(0, 1] s" "got 5"; }
    expect_bad_input 2 check --max-step 5 "${SHORT[@]}"
    ;;
  # a boolean option: the message names the option, the value and the values allowed
  heterogeneity_not_bool)
    check() { err_has "--heterogeneity" "maybe" "true" "false"; }
    expect_bad_input 2 check --heterogeneity maybe "${SHORT[@]}"
    ;;
  duration_nan)
    check() { err_has "duration" "(0, 600] s" "got nan"; }
    expect_bad_input 2 check --duration nan --settle 0.1
    ;;
  duration_inf)
    check() { err_has "duration" "(0, 600] s" "got inf"; }
    expect_bad_input 2 check --duration inf --settle 0.1
    ;;
  ssc_high)
    check() { err_has "ssc" "[0, 1000] N/mm" "1001"; }
    expect_bad_input 2 check --ssc 1001 "${SHORT[@]}"
    ;;
  cone_index_high)
    check() { err_has "cone-index" "(0, 5] MPa" "got 6"; }
    expect_bad_input 2 check --cone-index 6 "${SHORT[@]}"
    ;;

  # 16. validate: a field file or simulation directory that does not exist, a record with a bad
  # cell (file:line and column named), a field.json with a non-numeric metric
  validate_field_missing)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/sim"
    expect_rc 0
    check() { err_has "/nonexistent/field.json"; err_matches 'cannot (be )?(open|read)|[Nn]o such file'; }
    expect_refused_out check validate --field /nonexistent/field.json --sim "$W/sim"
    ;;
  validate_sim_missing)
    check() { err_has "/nonexistent/simdir"; err_matches 'cannot (be )?(open|read)|[Nn]o such file'; }
    expect_refused_out check validate --sim /nonexistent/simdir
    ;;
  validate_record_bad_cell)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/sim"
    expect_rc 0
    # 8 s at 1 kHz; data line 101 (file line 102) is not a number
    awk 'BEGIN { print "time_s,ch1"; for (i = 0; i < 8000; i++) printf "%.3f,%s\n", i / 1000, (i == 100 ? "bogus" : "9.81") }' \
      >"$W/rec.csv"
    check() { err_has "rec.csv:102" "ch1" "bogus"; }
    expect_refused_out check validate --field "$W/rec.csv" --sim "$W/sim"
    ;;
  validate_field_json_bad)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/sim"
    expect_rc 0
    awk 'BEGIN { print "time_s,ch1"; for (i = 0; i < 8000; i++) printf "%.3f,%.6f\n", i / 1000, 9.81 - 2.96 * sin(31.4159265 * i / 1000) }' \
      >"$W/rec.csv"
    run field field --input "$W/rec.csv" --window 1:7 --velocity 1.94 --out "$W/fld"
    expect_rc 0
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); d["max_amplitude_mm"]="x"; json.dump(d, open(sys.argv[2], "w"))' \
      "$W/fld/field.json" "$W/field_bad.json" || exit 1
    check() { err_has "field_bad.json" "max_amplitude_mm"; }
    expect_refused_out check validate --field "$W/field_bad.json" --sim "$W/sim"
    ;;

  # 17. compare and plot --reference: a table that does not exist, a table with a bad cell
  compare_reference_missing)
    check() { err_has "/nonexistent/ref.csv"; err_matches 'cannot (open|read)|[Nn]o such file'; }
    expect_refused_out check compare --reference /nonexistent/ref.csv --results "$REF_TABLE"
    ;;
  compare_reference_bad_cell)
    bad_table bad.csv '4s/^3,2\.50,6,0\.12,/3,2.50,6,abc,/'
    check() { err_has "bad.csv:4" "cone_index_MPa" "abc"; }
    expect_refused_out check compare --reference "$TABLE" --results "$REF_TABLE"
    ;;
  compare_results_bad_cell)
    bad_table res.csv '4s/,55\.60,/,abc,/'
    check() { err_has "res.csv:4" "seeding_intensity_mm" "abc"; }
    expect_refused_out check compare --reference "$REF_TABLE" --results "$TABLE"
    ;;
  # 17b. validate --against dem: a DEM table without a factor column, with a bad cell, with runs of
  # another duration than the surrogate's; options of the other mode
  validate_dem_missing_column)
    cut -d, -f1,2,3,5- "$DEM_TABLE" >"$W/dem.csv"
    check() { err_has "dem.csv" "cone_index_MPa"; }
    expect_refused_out check validate --against dem --results "$W/dem.csv"
    ;;
  validate_dem_bad_cell)
    sed 's/^3,2.50,6,0.12,50.0,/3,2.50,6,0.12,fifty,/' "$DEM_TABLE" >"$W/dem.csv"
    check() { err_has "dem.csv:5" "seeding_intensity_mm" "fifty"; }
    expect_refused_out check validate --against dem --results "$W/dem.csv"
    ;;
  validate_dem_duration)
    sed -e 's/,status$/,status,duration_s/' -e 's/,ok$/,ok,2.5/' -e 's/,failed$/,failed,2.5/' "$DEM_TABLE" >"$W/dem.csv"
    check() { err_has "dem.csv:4" "duration_s" "2.5" "--duration"; }
    expect_refused_out check validate --against dem --results "$W/dem.csv" --duration 1.5 --settle 0.5
    ;;
  validate_dem_options)
    check() { err_has "--sim" "--against field"; }
    expect_refused_out check validate --against dem --results "$DEM_TABLE" --sim "$W"
    check() { err_has "--results" "--against dem"; }
    expect_refused_out check validate --results "$DEM_TABLE" --sim "$W"
    check() { err_has "--velocity" "DEM table"; }
    expect_refused_out check validate --against dem --results "$DEM_TABLE" --velocity 2
    check() { err_has "--results" "required"; }
    expect_refused_out check validate --against dem
    ;;
  # 17c. sensitivity: N not a power of 2, one factor, a factor with equal bounds, a negative bootstrap
  sensitivity_samples)
    check() { err_has "samples" "power of 2" "1000"; }
    expect_refused_out check sensitivity --samples 1000
    ;;
  sensitivity_factors)
    printf '[[factor]]\nkey = "velocity_m_per_s"\nlow = 1.39\nhigh = 2.5\n' >"$W/one.toml"
    check() { err_has "at least 2"; }
    expect_refused_out check sensitivity --factors "$W/one.toml" --samples 16
    printf '[[factor]]\nkey = "velocity_m_per_s"\nlevels = [1.94, 1.94]\n[[factor]]\nkey = "ssc_N_per_mm"\nlow = 2\nhigh = 10\n' >"$W/eq.toml"
    check() { err_has "velocity_m_per_s" "low < high"; }
    expect_refused_out check sensitivity --factors "$W/eq.toml" --samples 16
    ;;
  sensitivity_bootstrap)
    check() { err_has "bootstrap" ">= 0"; }
    expect_refused_out check sensitivity --samples 16 --bootstrap -1
    ;;
  sensitivity_morris_levels)
    for p in 3 0 -2; do
      check() { err_has "levels" "even" "[2, 1000]" "got $p"; }
      expect_refused_out check sensitivity --method morris --levels "$p"
    done
    ;;
  sensitivity_morris_trajectories)
    check() { err_has "trajectories" "[2, 100000]" "got 1"; }
    expect_refused_out check sensitivity --method morris --trajectories 1
    check() { err_has "candidates" "more than the 20 trajectories"; }
    expect_refused_out check sensitivity --method morris --candidates 20
    ;;
  sensitivity_morris_factors)
    printf '[[factor]]\nkey = "frame.mass_kg"\nlow = 60\nhigh = 90\n' >"$W/one.toml"
    check() { err_has "at least 2"; }
    expect_refused_out check sensitivity --method morris --factors "$W/one.toml"
    printf '[[factor]]\nkey = "velocity_m_per_s"\nlevels = [1.94, 1.94]\n[[factor]]\nkey = "ssc_N_per_mm"\nlow = 2\nhigh = 10\n' >"$W/eq.toml"
    check() { err_has "velocity_m_per_s" "low < high"; }
    expect_refused_out check sensitivity --method morris --factors "$W/eq.toml"
    ;;
  sensitivity_morris_bootstrap)
    check() { err_has "bootstrap" ">= 0" "got -1"; }
    expect_refused_out check sensitivity --method morris --bootstrap -1
    ;;
  sensitivity_method_options)
    # an option of the other method is refused, never ignored
    for o in "--samples 64" "--no-second-order" "--sobol-seed 3"; do
      check() { err_has "${o%% *}: is for --method sobol"; }
      # shellcheck disable=SC2086
      expect_refused_out check sensitivity --method morris $o
    done
    for o in "--trajectories 5" "--levels 6" "--candidates 50" "--morris-seed 2"; do
      check() { err_has "${o%% *}: is for --method morris"; }
      # shellcheck disable=SC2086
      expect_refused_out check sensitivity $o
    done
    check() { err_has "--method" "'lhs'" "allowed: sobol, morris"; }
    expect_refused_out check sensitivity --method lhs
    ;;
  replicates_zero)
    check() { err_has "--replicates" "[1, 100000]" "0"; }
    expect_refused_out check simulate --replicates 0
    ;;
  plot_reference_missing)
    run doe doe --duration 1.2 --settle 0.4 --no-rsm --out "$W/doe"
    expect_rc 0
    check() { err_has "/nonexistent/ref.csv"; err_matches 'cannot (open|read)|[Nn]o such file'; }
    expect_refused_out check plot "$W/doe" --reference /nonexistent/ref.csv
    expect_refused check plot "$W/doe" --reference /nonexistent/ref.csv   # default DIR/plots
    ;;
  plot_reference_bad_cell)
    run doe doe --duration 1.2 --settle 0.4 --no-rsm --out "$W/doe"
    expect_rc 0
    bad_table bad.csv '4s/^3,2\.50,6,0\.12,/3,2.50,6,abc,/'
    check() { err_has "bad.csv:4" "cone_index_MPa" "abc"; }
    expect_refused_out check plot "$W/doe" --reference "$TABLE"
    expect_refused check plot "$W/doe" --reference "$TABLE"
    ;;
  # Every option is validated, also where the directory plotted does not use it (a single run).
  plot_reference_missing_run_dir)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/sim"
    expect_rc 0
    check() { err_has "/nonexistent/ref.csv"; err_matches 'cannot (open|read)|[Nn]o such file'; }
    expect_refused check plot "$W/sim" --reference /nonexistent/ref.csv
    ;;

  # 18. calibrate: --tolerance and --base-card are refused before any DEM work (the study's bed, which
  # takes minutes, with a 15 s limit)
  calibrate_tolerance_low)
    RUN_TIMEOUT=15
    check() { err_has "--tolerance"; err_matches '0\.0001' '0\.5'; }
    expect_refused_calibrate check --tolerance 0
    ;;
  calibrate_tolerance_high)
    RUN_TIMEOUT=15
    check() { err_has "--tolerance" "0.6"; err_matches '0\.0001' '0\.5'; }
    expect_refused_calibrate check --tolerance 0.6
    ;;
  calibrate_base_card_missing)
    RUN_TIMEOUT=15
    check() { err_has "/nonexistent/base.toml"; err_matches 'cannot (open|read)|[Nn]o such file'; }
    expect_refused_calibrate check --base-card /nonexistent/base.toml
    ;;
  calibrate_base_card_bad_value)
    RUN_TIMEOUT=15
    soil_card base.toml '/^\[opener\]$/,/^\[/{s/^bearing_coefficient = .*/bearing_coefficient = -3/}'
    line=$(grep -n '^bearing_coefficient = -3$' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "opener.bearing_coefficient" "[0, 1000]" "-3"; }
    expect_refused_calibrate check --base-card "$CARD"
    ;;
  calibrate_base_card_unknown_key)
    RUN_TIMEOUT=15
    soil_card base.toml '/^\[opener\]$/a frobnicate = 1'
    line=$(grep -n '^frobnicate = 1$' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "opener.frobnicate" "unknown key"; }
    expect_refused_calibrate check --base-card "$CARD"
    ;;
  # an unsigned count: -1 is refused as -1, not wrapped to 2^64 - 1
  calibrate_seeds_negative)
    RUN_TIMEOUT=15
    check() { err_has "seeds" "[1, 100]" "-1"; err_lacks "18446744073709551615"; }
    expect_refused_calibrate check --seeds -1
    ;;

  # 19. doe: --jobs and --samples
  doe_jobs_negative)
    check() { err_has "jobs" "[0, 4096]" "got -1"; }
    expect_refused_out check doe --duration 1.2 --settle 0.4 --jobs -1
    ;;
  doe_jobs_high)
    check() { err_has "jobs" "[0, 4096]" "got 5000"; }
    expect_refused_out check doe --duration 1.2 --settle 0.4 --jobs 5000
    ;;
  doe_samples_zero)
    check() { err_has "samples" "[1, 1000000]" "got 0"; }
    expect_refused_out check doe --design lhs --samples 0 --duration 1.2 --settle 0.4
    ;;
  # the hint of a command-line syntax error names the command that was run
  option_hint_names_command)
    check() { err_has "--jobs" "abc"; err_lacks "ntsu simulate --help"; }
    expect_refused_out check doe --jobs abc
    ;;

  # 20. fit and optimize validate the run options before any run (a 20 s limit: the fit takes longer)
  fit_max_step)
    RUN_TIMEOUT=20
    check() { err_has "max-step" "(0, 1] s" "got 5"; err_lacks "terminate called"; }
    expect_refused_out check fit --reference "$REF_TABLE" --max-step 5
    ;;
  optimize_rtol)
    RUN_TIMEOUT=20
    check() { err_has "rtol" "[1e-13, 1e-2]" "got 0.5"; err_lacks "failed:"; }
    expect_refused_out check optimize --cone-index 0.18 --rtol 0.5
    expect_refused check optimize --cone-index 0.18 --rtol 0.5   # without --out
    ;;
  # fit takes each run's velocity from the reference table: --velocity is refused, in range or not
  fit_velocity)
    RUN_TIMEOUT=20
    check() { err_has "--velocity"; err_matches 'reference'; }
    expect_refused_out check fit --reference "$REF_TABLE" --velocity 50
    expect_refused_out check fit --reference "$REF_TABLE" --velocity 2
    ;;

  # a response fit cannot match, before any run
  fit_responses)
    RUN_TIMEOUT=20
    check() { err_has "responses" "furrow_colour" "allowed: seeding_intensity_mm, vertical_force_N, max_amplitude_mm"; }
    expect_refused_out check fit --reference "$REF_TABLE" --responses seeding_intensity_mm,furrow_colour
    ;;

  # replicates out of range, or on runs that no seed changes, before any run
  fit_replicates)
    RUN_TIMEOUT=20
    check() { err_has "replicates" "[1, 1000]" "got 0"; }
    expect_refused_out check fit --reference "$REF_TABLE" --replicates 0
    check() { err_has "replicates" "--roughness none" "--heterogeneity false" "identical"; }
    expect_refused_out check fit --reference "$REF_TABLE" --replicates 3 --roughness none --heterogeneity false
    ;;

  # 21. cone: the seed is unsigned, -1 is refused (a small bed stopped after 1000 steps by the test
  # hook, so that a run that is wrongly accepted ends in a second)
  cone_seed_negative)
    check() { err_has "seed" "-1"; err_lacks "18446744073709551615"; }
    expect_refused_out check cone --bin 70,70,400 --particles 500 --max-depth 20 --stop-after-steps 1000 --seed -1
    ;;

  *)
    echo "unknown case '$CASE'" >&2
    exit 2
    ;;
esac

finish
