#!/usr/bin/env bash
# The mini-DEM commands: bad parameter files and options refused naming the key (exit 2, nothing
# written), ntsu cone's outputs, interruption and --resume (bit-identical to an uninterrupted run),
# ntsu calibrate's card.
#
# usage: bash dem.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

# DEM runs take seconds, and longer when ctest runs cases side by side (its limit is 120 s)
RUN_TIMEOUT=110

TEMPLATE=$SRC/field_data/dem/study_calibrated.toml
# a small bed: 500 particles in a 70 x 70 mm bin, the cone to 20 mm (a few seconds)
SMALL=(--bin 70,70,400 --particles 500 --max-depth 20)

params() { edited_card "$TEMPLATE" "$@"; }

case "$CASE" in
  params_negative_modulus)
    params p.toml '/^\[soil\]$/,/^\[/{s/^shear_modulus_Pa = .*/shear_modulus_Pa = -7.9e5/}'
    line=$(grep -n '^shear_modulus_Pa = -7.9e5' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "soil.shear_modulus_Pa" "must be > 0" "-790000"; }
    expect_refused check cone --params "$CARD" --out out
    ;;
  params_poisson)
    params p.toml '/^\[steel\]/,/^\[/{s/^poisson_ratio = .*/poisson_ratio = 0.5/}'
    check() { err_has "$CARD:" "steel.poisson_ratio" "(-1, 0.5)" "got 0.5"; }
    expect_refused check cone --params "$CARD" --out out
    ;;
  params_friction)
    params p.toml '/^\[soil_soil\]$/,/^\[/{s/^static_friction = .*/static_friction = -0.2/}'
    check() { err_has "$CARD:" "soil_soil.static_friction" ">= 0" "-0.2"; }
    expect_refused check calibrate --params "$CARD" --target "$SRC/field_data/dem/targets/loam_ci018.csv" --out card.toml
    ;;
  params_time_step)
    params p.toml 's/^time_step_s = .*/time_step_s = 1e-3/'
    check() { err_has "$CARD:" "simulation.time_step_s" "unstable" "Rayleigh"; }
    expect_refused check cone --params "$CARD" --out out
    ;;
  params_unknown_key)
    params p.toml '/^\[bond\]/a bond_radius_mm = 5'
    check() { err_has "$CARD" "bond.bond_radius_mm" "unknown key"; }
    expect_refused check cone --params "$CARD" --out out
    ;;
  params_too_many_particles)
    params p.toml 's/^# \[test\]/[test]/' 's/^# particles = 15523/particles = 500000/' \
      's/^# bin_length_mm/bin_length_mm/' 's/^# bin_width_mm/bin_width_mm/' 's/^# bin_height_mm/bin_height_mm/'
    check() { err_has "$CARD" "test.particles" "more particles than fit"; }
    expect_refused check cone --params "$CARD" --out out
    check2() { err_has "--particles" "more particles than fit" "300 x 300 x 600 mm"; }
    expect_refused check2 cone --particles 400000 --out out
    ;;
  bond_scale_unstable)
    check() { err_has "--bond-scale" "unstable with these bonds"; }
    expect_refused check cone --bond-scale 1e6 --out out
    ;;
  cone_outputs)
    run cone cone "${SMALL[@]}" --vtk-every 10000 --out out
    expect_rc 0
    grep -q '^# ntsu .* cone; seed 1$' out/cone_index.csv || fail "cone_index.csv lacks the provenance line"
    grep -q '^# inputs: {.*"bond"' out/cone_index.csv || fail "cone_index.csv lacks the inputs"
    grep -q '^depth_mm,ci_MPa,ci_smoothed_MPa,tip_force_N,shaft_force_N$' out/cone_index.csv || fail "cone_index.csv header"
    for k in ci_0mm_MPa ci_mean_0_20mm_MPa bed_height_mm particles bonds_formed bonds_broken particle_steps_per_s \
             wall_time_s ntsu_version seed; do
      grep -q "\"$k\"" out/summary.json || fail "summary.json lacks $k"
    done
    ls out/vtk/particles_0000000.vtk out/vtk/penetrometer_0020000.vtk >/dev/null || fail "VTK snapshots missing"
    head -n 1 out/vtk/particles_0010000.vtk | grep -q '^# vtk DataFile' || fail "not a VTK file"
    [ ! -e out/checkpoint.bin ] || fail "the checkpoint of a finished run was left behind"
    ;;
  cone_resume)
    run whole cone "${SMALL[@]}" --threads 2 --out whole
    expect_rc 0
    run part cone "${SMALL[@]}" --threads 2 --out part --stop-after-steps 15000
    expect_rc 130
    [ -s part/checkpoint.bin ] || fail "no checkpoint after an interruption"
    [ ! -e part/cone_index.csv ] || fail "an interrupted run wrote cone_index.csv"
    grep -q -- "--resume" "$OUT_FILE" || fail "the interruption message does not mention --resume"
    run again cone "${SMALL[@]}" --out part
    expect_rc 2; err_has "--resume"
    run other cone "${SMALL[@]}" --out part --resume --seed 2
    expect_rc 2; err_has "other inputs"
    run resumed cone "${SMALL[@]}" --out part --resume --threads 1
    expect_rc 0
    cmp -s whole/cone_index.csv part/cone_index.csv || fail "the resumed run differs from the uninterrupted one"
    [ ! -e part/checkpoint.bin ] || fail "the checkpoint was left behind"
    run none cone "${SMALL[@]}" --out fresh --resume
    expect_rc 2; err_has "no checkpoint"
    ;;
  cone_sigint)
    "$NTSU" cone "${SMALL[@]}" --out sig >"$L/sig.out" 2>"$L/sig.err" &
    pid=$!
    sleep 2
    kill -INT "$pid"
    wait "$pid"
    rc=$?
    [ "$rc" -eq 130 ] || fail "Ctrl-C: expected exit 130, got $rc"
    [ -s sig/checkpoint.bin ] || fail "Ctrl-C left no checkpoint"
    run resumed cone "${SMALL[@]}" --out sig --resume
    expect_rc 0
    [ -s sig/cone_index.csv ] || fail "the resumed run wrote no cone_index.csv"
    ;;
  calibrate_card)
    # one packing of 800 particles in a 70 mm bin, to the full 100 mm (a card needs the profile to 100 mm)
    run cal calibrate --bin 70,70,400 --particles 800 --seeds 1 --scale 2 --normalize \
      --target "$SRC/field_data/dem/targets/loam_ci018.csv" --out soil.toml --report rep
    expect_rc 0
    grep -q "status = 'DEM cone test'" soil.toml || fail "the card's status"
    grep -q 'bond scale 2' soil.toml || fail "the card's provenance lacks the scale"
    grep -q 'scaled by' soil.toml || fail "the card's provenance lacks the normalization"
    [ -s rep/calibration.json ] && [ -s rep/profiles.csv ] || fail "no calibration report"
    run sim simulate --soil soil.toml --duration 0.3 --settle 0.1 --out simout
    expect_rc 0
    grep -q '"seeding_intensity_mm"' simout/summary.json || fail "the card does not simulate"
    ;;
  calibrate_resume)
    # the bond-scale search interrupted mid-test and mid-search continues to the same files: one
    # packing, two evaluations (scales 1 and the next one the search picks)
    printf 'depth_mm,ci_MPa\n0,0.1\n10,0.1\n20,0.1\n' >t.csv
    CAL=(calibrate "${SMALL[@]}" --seeds 1 --max-evaluations 2 --target t.csv)
    run whole "${CAL[@]}" --threads 2 --report whole
    expect_rc 0
    [ -s whole/calibration.json ] || fail "no calibration.json"
    run part "${CAL[@]}" --threads 2 --report part --stop-after-steps 25000
    expect_rc 130
    grep -q "continue with the same command" "$OUT_FILE" || fail "the interruption message does not say how to continue"
    [ -s part/cone_tests/running.bin ] || fail "no checkpoint of the cone test under way"
    [ ! -e part/calibration.json ] || fail "an interrupted search wrote its report"
    run rest "${CAL[@]}" --threads 1 --report part
    expect_rc 0
    grep -q "1 continued from its checkpoint" "$OUT_FILE" || fail "the cone test under way was not continued"
    cmp -s whole/calibration.json part/calibration.json || fail "the continued search's calibration.json differs"
    cmp -s whole/profiles.csv part/profiles.csv || fail "the continued search's profiles.csv differs"
    [ ! -e part/cone_tests/running.bin ] || fail "the checkpoint of a finished test was left behind"
    [ "$(ls part/cone_tests/scale_*_seed_1.json | wc -l)" -eq 2 ] || fail "expected a record per scale"
    run again "${CAL[@]}" --report part
    expect_rc 0
    grep -q "2 cone test(s) read from the records" "$OUT_FILE" || fail "a rerun did not reuse both records"
    # a damaged record is run again, not trusted
    echo '{"inputs": 1' >part/cone_tests/scale_1_seed_1.json
    run damaged "${CAL[@]}" --threads 2 --report part
    expect_rc 0
    grep -q "1 cone test(s) read from the records" "$OUT_FILE" || fail "the damaged record was trusted"
    cmp -s whole/calibration.json part/calibration.json || fail "the rerun after a damaged record differs"
    check() { err_has "--checkpoint-every" "--report"; }
    expect_refused check "${CAL[@]}" --checkpoint-every 10
    ;;
  calibrate_bad_target)
    printf 'depth,ci\n0,0.1\n' >bad.csv
    check() { err_has "bad.csv" "depth_mm and ci_MPa"; }
    expect_refused check calibrate --target bad.csv --out card.toml
    printf 'depth_mm,ci_MPa\n0,0.1\n25,-1\n' >neg.csv
    check2() { err_has "neg.csv:3" "ci_MPa must be in (0, 20]"; }
    expect_refused check2 calibrate --target neg.csv --out card.toml
    printf 'depth_mm,ci_MPa\n0,0.1\n20,0.1\n' >shallow.csv
    check3() { err_has "--out" "needs the profile to 100 mm" "--max-depth"; }
    expect_refused check3 calibrate --target shallow.csv --max-depth 20 --particles 500 --bin 70,70,400 --out card.toml
    ;;
  *)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
finish
