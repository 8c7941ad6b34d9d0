#!/usr/bin/env bash
# Bad input to `ntsu simulate`: every case must exit non-zero with an "ntsu: error:" message that
# names the file and the key or option, states the allowed range or values, and leaves no output
# directory or file behind (see expect_bad_input in common.sh).
#
# usage: bash bad_input.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

ALL_LAWS=(linear-damped hunt-crossley lankarani-nikravesh flores)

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

  *)
    echo "unknown case '$CASE'" >&2
    exit 2
    ;;
esac

finish
