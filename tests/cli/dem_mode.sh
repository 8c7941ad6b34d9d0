#!/usr/bin/env bash
# ntsu simulate --soil-model dem (the full DEM mode) on a coarse test bed (12 mm particles, a few
# thousand of them: tests/cli/dem_coarse.toml): its outputs against a surrogate run's, determinism,
# a checkpoint resumed bit-identically, bad input refused before any work (exit 2, nothing
# written), the moving patch against the whole bed, the coupling interval halved, and doe.
#
# usage: bash dem_mode.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

RUN_TIMEOUT=280
COARSE=$HERE/dem_coarse.toml

# coarse_bed FILE LENGTH: a coarse bed of LENGTH m (0.4 m wide, 60 mm deep) into FILE
coarse_bed() {
  run make_bed bed --params "$COARSE" --length "$2" --width 0.4 --height 0.06 --seed 3 --threads 2 \
    --no-progress --out "$1"
  expect_rc 0
  [ -s "$1" ] || { fail "no bed file $1"; finish; }
}
# a short DEM run on the coarse bed: the unit drops in and works for a while
DEM=(--soil-model dem --dem-step 1e-4 --threads 2 --no-progress)
DEM_DEFAULT_STEP=(--soil-model dem --threads 2 --no-progress)
DEM_SWEEP=(--soil-model dem --dem-step 1e-4 --threads 2)

# summary_core FILE: summary.json without its wall-clock lines (what a resumed run may change)
summary_core() { grep -vE '"(wall_time_s|peak_memory_MiB|particle_steps_per_s|moving_particle_steps_per_s|particle_steps_this_session|resumed)"' "$1"; }
# sha256_of_bed FILE: the payload checksum a bed file's header records
sha256_of_bed() { head -n 1 "$1" | grep -oE '"payload_sha256":"[0-9a-f]+"' | sed 's/.*:"//; s/"//'; }
# json_number FILE KEY: the first number after "KEY":
json_number() { grep -oE "\"$2\": *-?[0-9.eE+-]+" "$1" | head -n 1 | sed 's/.*: *//'; }

case "$CASE" in
  outputs)
    coarse_bed bed.bed 1.1
    run dem simulate "${DEM[@]}" --bed bed.bed --duration 0.3 --settle 0.1 --out d
    expect_rc 0
    run sur simulate --duration 0.3 --settle 0.1 --out s
    expect_rc 0
    for f in timeseries.csv events.csv summary.json; do [ -s "d/$f" ] || fail "d/$f missing"; done
    # the same columns and metric keys as a surrogate run
    [ "$(grep -v '^#' d/timeseries.csv | head -n 1)" = "$(grep -v '^#' s/timeseries.csv | head -n 1)" ] ||
      fail "timeseries.csv columns differ from a surrogate run's"
    keys() { grep -oE '^  "[a-z_0-9]+"' "$1" | sort; }
    missing=$(comm -23 <(keys s/summary.json) <(keys d/summary.json))
    [ -z "$missing" ] || fail "summary.json of the DEM run lacks: $missing"
    grep -q '"soil_model": "dem"' d/summary.json || fail "soil_model is not dem"
    sha=$(head -n 1 bed.bed | grep -oE '"payload_sha256":"[0-9a-f]+"' | sed 's/.*:"//; s/"//')
    grep -q "\"bed_sha256\": \"$sha\"" d/summary.json || fail "the summary does not record the bed's checksum $sha"
    for k in particles_max particle_steps_per_s coupling_interval_s dem_step_s; do
      grep -q "\"$k\"" d/summary.json || fail "summary.json lacks $k"
    done
    # the unit landed: the soil carried it over the metrics window
    v=$(json_number d/summary.json vertical_force_N)
    awk -v v="$v" 'BEGIN { exit !(v > 300) }' || fail "mean vertical soil force $v N: the unit did not land on the bed"
    grep -qE '^[^#].*gauge_wheel_touches_soil' d/events.csv || fail "no gauge-wheel touch-down event"
    ;;

  deterministic_resume)
    coarse_bed bed.bed 1.1
    run full simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out a
    expect_rc 0
    run again simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out b
    expect_rc 0
    cmp -s a/timeseries.csv b/timeseries.csv || fail "two identical runs differ (timeseries.csv)"
    # interrupted after 120 intervals (0.12 s: the wheels are in the soil), then resumed
    run part simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out c --stop-after-intervals 120
    expect_rc 130
    [ -s c/checkpoint.bin ] && [ -s c/checkpoint.json ] || fail "no checkpoint after the interruption"
    [ ! -e c/summary.json ] || fail "an interrupted run wrote summary.json"
    run refused simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out c
    expect_rc 2; err_has "--resume"
    run other simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out c --resume --ssc 8
    expect_rc 2; err_has "other inputs"
    run resumed simulate "${DEM[@]}" --bed bed.bed --duration 0.25 --settle 0.1 --out c --resume
    expect_rc 0
    cmp -s a/timeseries.csv c/timeseries.csv || fail "the resumed run's timeseries.csv differs from the uninterrupted run's"
    cmp -s a/events.csv c/events.csv || fail "the resumed run's events.csv differs"
    diff <(summary_core a/summary.json) <(summary_core c/summary.json) >&2 || fail "the resumed run's summary differs"
    [ ! -e c/checkpoint.bin ] || fail "the checkpoint of a finished run was left behind"
    ;;

  bad_input)
    coarse_bed bed.bed 1.1
    cp bed.bed damaged.bed
    size=$(stat -c %s damaged.bed)
    printf '\x55' | dd of=damaged.bed bs=1 seek=$((size - 100)) conv=notrunc status=none
    has() { err_has "$@"; }
    c_set() { has "scaled_1" "bed.bed"; }
    expect_bad_input 2 c_set "${DEM[@]}" --bed bed.bed --set scaled_1
    c_step() { has "--dem-step" "stability limit"; }
    expect_bad_input 2 c_step "${DEM_DEFAULT_STEP[@]}" --bed bed.bed --dem-step 0.01
    c_patch() { has "--patch-length" "longer than the bed"; }
    expect_bad_input 2 c_patch "${DEM[@]}" --bed bed.bed --patch-length 1.5
    c_whole() { has "--patch-length 0" "shorten --duration"; }
    expect_bad_input 2 c_whole "${DEM[@]}" --bed bed.bed --patch-length 0
    c_narrow() { has "--patch-width" "bodies' width"; }
    expect_bad_input 2 c_narrow "${DEM[@]}" --bed bed.bed --patch-width 0.2
    c_shallow() { has "--patch-depth" "set depth"; }
    expect_bad_input 2 c_shallow "${DEM[@]}" --bed bed.bed --patch-depth 0.08
    c_core_whole() { has "--patch-width" "whole bed"; }
    expect_bad_input 2 c_core_whole "${DEM[@]}" --bed bed.bed --patch-length 0 --patch-width 0.5 --duration 0.05 --settle 0.01
    c_zero() { has "--coupling-interval"; }
    expect_bad_input 2 c_zero "${DEM[@]}" --bed bed.bed --coupling-interval 0
    expect_bad_input 2 c_zero "${DEM[@]}" --bed bed.bed --coupling-interval -0.001
    expect_bad_input 2 c_zero "${DEM[@]}" --bed bed.bed --coupling-interval 0.00015
    c_missing() { has "no-such.bed"; }
    expect_bad_input 2 c_missing "${DEM[@]}" --bed no-such.bed
    c_damaged() { has "damaged.bed"; }
    expect_bad_input 2 c_damaged "${DEM[@]}" --bed damaged.bed
    c_nobed() { has "--bed" "ntsu bed"; }
    expect_bad_input 2 c_nobed "${DEM[@]}"
    c_ci() { has "--cone-index" "bed"; }
    expect_bad_input 2 c_ci "${DEM[@]}" --bed bed.bed --cone-index 0.2
    c_sur() { has "--bed" "--soil-model dem"; }
    expect_bad_input 2 c_sur --bed bed.bed
    ;;

  patch_vs_whole)
    # The moving patch against the whole bed on the same 0.35 s run (0.68 m of travel on a 2 m
    # bed). Tolerance: the mean vertical soil force over the last 0.15 s agrees within 10 %. Why:
    # the patch's fixed buffers stand in for the soil beyond it, and a particle at the patch's
    # front is freed from rest where the whole bed's particle has felt the approaching wheels for
    # a few centimetres; with 24 mm particles that is two particle diameters of a 1.0 m window.
    # The unit is the reference unit (the unit of the DEM reference table and of the DEM-mode
    # validation): 588 N against 548 N (7 %). At 0.35 s the unit is still landing, and the
    # difference depends on that transient: the calibrated default unit (lighter, its spring
    # slack) gives 793 N against 670 N (18 %) on the same bed (README, the DEM mode).
    coarse_bed bed.bed 2.0
    run patch simulate "${DEM[@]}" --unit "$REF_UNIT" --bed bed.bed --duration 0.35 --settle 0.2 --out p
    expect_rc 0
    run whole simulate "${DEM[@]}" --unit "$REF_UNIT" --bed bed.bed --duration 0.35 --settle 0.2 --patch-length 0 --out w
    expect_rc 0
    a=$(json_number p/summary.json vertical_force_N)
    b=$(json_number w/summary.json vertical_force_N)
    echo "vertical force: patch $a N, whole bed $b N" >&2
    awk -v a="$a" -v b="$b" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 300 && d <= 0.10 * b) }' ||
      fail "patch $a N and whole bed $b N differ by more than 10 %"
    ;;

  core_vs_full)
    # The patch's moving core (beside the bodies' band and below their reach the soil stays fixed)
    # against the patch's whole cross-section, on the same 0.35 s run in a bed 0.6 m wide and
    # 150 mm deep: a 0.4 m band (0.1 m of fixed soil a side) and a 0.11 m layer (the bottom 40 mm
    # fixed). Tolerance: the mean vertical soil force over the last 0.15 s agrees within 10 %, as
    # the patch against the whole bed: the fixed soil stands where the whole bed's soil would
    # barely move, four 24 mm particles from the wheels and two below the opener.
    run make_bed bed --params "$COARSE" --length 1.1 --width 0.6 --height 0.15 --seed 3 --threads 2 \
      --no-progress --out bed.bed
    expect_rc 0
    run core simulate "${DEM[@]}" --bed bed.bed --duration 0.35 --settle 0.2 --patch-width 0.4 --patch-depth 0.11 --out c
    expect_rc 0
    run full simulate "${DEM[@]}" --bed bed.bed --duration 0.35 --settle 0.2 --patch-width 0.6 --patch-depth 0.15 --out f
    expect_rc 0
    grep -q '"patch_width_m": 0.4' c/summary.json || fail "the summary does not record the core's width"
    a=$(json_number c/summary.json vertical_force_N)
    b=$(json_number f/summary.json vertical_force_N)
    echo "vertical force: core $a N, full cross-section $b N" >&2
    awk -v a="$a" -v b="$b" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 300 && d <= 0.10 * b) }' ||
      fail "core $a N and full cross-section $b N differ by more than 10 %"
    ;;

  coupling_halved)
    # Halving the coupling interval (1 ms -> 0.5 ms, with the DEM step 1e-4 s: 10 -> 5 steps per
    # exchange) changes the mean vertical soil force by less than 5 % and the furrow depth by less
    # than 2 mm: the held load lags the bodies by at most one interval (1 ms, 2 mm of travel).
    coarse_bed bed.bed 1.1
    run c1 simulate "${DEM[@]}" --bed bed.bed --duration 0.3 --settle 0.15 --out c1
    expect_rc 0
    run c2 simulate "${DEM[@]}" --bed bed.bed --duration 0.3 --settle 0.15 --coupling-interval 0.0005 --out c2
    expect_rc 0
    a=$(json_number c1/summary.json vertical_force_N)
    b=$(json_number c2/summary.json vertical_force_N)
    fa=$(json_number c1/summary.json furrow_depth_mm)
    fb=$(json_number c2/summary.json furrow_depth_mm)
    echo "vertical force: 1 ms $a N, 0.5 ms $b N; furrow depth $fa mm, $fb mm" >&2
    awk -v a="$a" -v b="$b" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(b > 300 && d <= 0.05 * b) }' ||
      fail "vertical force $a N (1 ms) and $b N (0.5 ms) differ by more than 5 %"
    awk -v a="$fa" -v b="$fb" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= 2.0) }' ||
      fail "furrow depth $fa mm (1 ms) and $fb mm (0.5 ms) differ by more than 2 mm"
    ;;

  # the quick variant of the benchmark that `ntsu bench --help` names runs and reports its ratios
  bench_quick)
    coarse_bed bed.bed 1.1
    run bench bench --dem-mode --bed bed.bed --duration 0.05 --settle 0.02 --threads 2 --json b.json
    expect_rc 0
    [ -s b.json ] || fail "no b.json"
    for k in dem_mode_over_bare_engine_particle_steps dem_mode_over_surrogate_time peak_memory_MiB particles_max; do
      grep -q "\"$k\"" b.json || fail "b.json lacks $k"
    done
    ;;
  doe)
    coarse_bed bed.bed 1.1
    cat >design.csv <<'EOF'
test,velocity_m_per_s,ssc_N_per_mm
1,1.5,6
2,1.94,6
EOF
    cat >factors.toml <<'EOF'
[[factor]]
name = "velocity_m_per_s"
key = "velocity_m_per_s"
levels = [1.5, 1.94, 2.4]
[[factor]]
name = "ssc_N_per_mm"
key = "ssc_N_per_mm"
levels = [2.0, 6.0, 10.0]
EOF
    run doe doe "${DEM_SWEEP[@]}" --bed bed.bed --duration 0.2 --settle 0.1 --design design.csv --factors factors.toml --out o
    expect_rc 0
    [ -s o/results.csv ] || fail "no results.csv"
    [ "$(grep -c ',ok,' o/results.csv)" -eq 2 ] || fail "results.csv does not hold two ok runs"
    run jobs doe "${DEM_SWEEP[@]}" --bed bed.bed --duration 0.2 --settle 0.1 --design design.csv --factors factors.toml --jobs 2 --out o2
    expect_rc 2; err_has "--jobs"
    ;;

  validate_design)
    # ntsu validate --against dem --design: the DEM mode run on a design's runs (each on the bed of
    # its cone index), their table, the surrogate beside it; bad input refused before any run (exit 2,
    # nothing written); a rerun reuses the finished runs; an interrupted one resumes to the same table.
    coarse_bed bed.bed 1.1
    cat >design.csv <<'EOF2'
test,working_velocity_m_per_s,spring_stiffness_N_per_mm,cone_index_MPa
1,1.94,6,0.18
2,1.5,6,0.18
EOF2
    VAL0=(validate --against dem --design design.csv --duration 0.2 --settle 0.1 --threads 2 --no-progress)
    VAL=("${VAL0[@]}" --dem-step 1e-4)
    before=$(snapshot)
    run nobed "${VAL[@]}" --out v
    expect_rc 2; err_has "--bed"
    run nolevel "${VAL[@]}" --bed bed.bed --out v
    expect_rc 2; err_has "--bed bed.bed" "LEVEL="
    run otherlevel "${VAL[@]}" --bed 0.25=bed.bed --out v
    expect_rc 2; err_has "test 1" "0.18 MPa" "ntsu bed --set calibrated" "no run of the design is at its level 0.25 MPa"
    run twice "${VAL[@]}" --bed 0.18=bed.bed --bed 0.18=bed.bed --out v
    expect_rc 2; err_has "one bed per level"
    run step "${VAL0[@]}" --bed 0.18=bed.bed --dem-step 0.01 --out v
    expect_rc 2; err_has "--dem-step" "stability limit"
    run results_and_bed validate --against dem --results design.csv --bed 0.18=bed.bed --out v
    expect_rc 2; err_has "--bed"
    run results_and_patch validate --against dem --results design.csv --patch-length 0.5 --out v
    expect_rc 2; err_has "--patch-length"
    [ "$before" = "$(snapshot)" ] || fail "a refused validate --design wrote into the work tree"

    run val "${VAL[@]}" --bed 0.18=bed.bed --out v
    expect_rc 0
    [ -s v/dem/dem_results.csv ] && [ -s v/validation_dem.json ] && [ -s v/surrogate/results.csv ] ||
      fail "validate --design did not write the DEM table, the validation and the surrogate's sweep"
    [ "$(grep -v '^#' v/dem/dem_results.csv | grep -c ',ok$')" -eq 2 ] || fail "the DEM table does not hold two ok runs"
    grep -q "$(sha256_of_bed bed.bed)" v/dem/dem_results.csv || fail "the DEM table does not record the bed's checksum"
    grep -q '"n": 2' v/validation_dem.json || fail "the validation did not compare the two runs"
    # the DEM runs are the DEM mode's own: the table's metrics are those of ntsu simulate --soil-model dem
    run one simulate "${DEM_SWEEP[@]}" --no-progress --bed bed.bed --duration 0.2 --settle 0.1 --velocity 1.5 --out s2
    expect_rc 0
    v=$(json_number s2/summary.json vertical_force_N)
    grep -v '^#' v/dem/dem_results.csv | awk -F, -v v="$v" '$1 == 2 { found = 1; if ($8 != v) exit 1 } END { exit !found }' ||
      fail "test 2's vertical force in the DEM table is not that of the same simulate run ($v)"
    run again "${VAL[@]}" --bed 0.18=bed.bed --out v
    expect_rc 0
    grep -q "0 computed now, 2 reused" "$OUT_FILE" || fail "a rerun did not reuse the finished DEM runs"
    # interrupted inside test 2 (SIGINT), then resumed by the same command: the same table
    ( "$NTSU" "${VAL[@]}" --bed 0.18=bed.bed --out w >"$L/w.out" 2>"$L/w.err" & pid=$!
      for _ in $(seq 1 600); do [ -e w/dem/ci_0.18/runs/run_1.json ] && break; sleep 0.05; done
      kill -INT "$pid"; wait "$pid"; echo $? >"$L/w.rc" )
    rc=$(cat "$L/w.rc")
    if [ "$rc" -eq 130 ]; then
      [ ! -e w/validation_dem.json ] || fail "an interrupted validate wrote its validation"
      run resumed "${VAL[@]}" --bed 0.18=bed.bed --out w
      expect_rc 0
    else
      [ "$rc" -eq 0 ] || fail "the interrupted validate exited $rc (expected 130, or 0 if it finished first)"
    fi
    diff <(grep -v '^#' v/dem/dem_results.csv) <(grep -v '^#' w/dem/dem_results.csv) >&2 ||
      fail "the resumed DEM table differs from the uninterrupted one"
    ;;

  *)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
finish
