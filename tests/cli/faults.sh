#!/usr/bin/env bash
# Faults (issue 15, items 4 and 5): every one ends with its documented exit code and nothing
# half-written.
#   disk_full_*   simulate, doe and cone into a tiny tmpfs that fills up: exit 4, the path named,
#                 no partial file under a final name, no temporary left, earlier runs' files
#                 byte-identical; doe keeps the run records it wrote and a rerun resumes from them
#   read_only_*   the same into a read-only mount (as root, chmod would not stop a write)
#   numeric_*     cards that make the solver struggle or fail: exit 0 with valid outputs, 2 (the
#                 card refused, naming the key and range) or 3 (the time and state reported), never
#                 a hang (every run under `timeout`), never 1; the run's step budget (500000
#                 integrator steps) ends a run that cannot progress; both integrators
# The disk cases mount tmpfs file systems (root and mount permission): where that is not possible
# they exit 77, which ctest reports as skipped.
#
# usage: bash faults.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

RUN_TIMEOUT=100

# ---------------------------------------------------------------------------------------------
# tmpfs mounts, unmounted on exit (before common.sh's removal of $T)
MOUNTS=()
cleanup() {
  local m
  for m in "${MOUNTS[@]}"; do
    umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null
  done
  rm -rf "$T"
}
trap cleanup EXIT

skip() {
  echo "SKIP [$CASE]: $*"
  exit 77
}

# mount_tmpfs DIR KIB: a tmpfs of KIB KiB at DIR (skips the case where it cannot be mounted)
mount_tmpfs() {
  mkdir -p "$1"
  [ "$(id -u)" -eq 0 ] || skip "needs root to mount a tmpfs at $1 (running as uid $(id -u))"
  mount -t tmpfs -o "size=${2}k,mode=0755" tmpfs "$1" 2>"$L/mount.err" ||
    skip "cannot mount a tmpfs at $1: $(cat "$L/mount.err")"
  MOUNTS+=("$1")
}
# remount_ro DIR: the tmpfs at DIR read-only from now on
remount_ro() {
  mount -o remount,ro "$1" 2>"$L/mount.err" || skip "cannot remount $1 read-only: $(cat "$L/mount.err")"
  if touch "$1/.probe" 2>/dev/null; then
    rm -f "$1/.probe"
    skip "$1 still takes files after remounting it read-only"
  fi
}
avail_kib() { df --output=avail -k "$1" | tail -n 1 | tr -d ' '; }
# fill_up DIR [KIB]: fills DIR's file system with DIR/filler, then frees KIB KiB of it (default 0)
fill_up() {
  cat /dev/zero >"$1/filler" 2>/dev/null
  [ "$(avail_kib "$1")" -eq 0 ] || { echo "test setup error: $1 is not full after filling it" >&2; exit 1; }
  if [ "${2:-0}" -gt 0 ]; then
    truncate -s "-${2}K" "$1/filler" || exit 1
  fi
}
# hashes DIR: path and md5 of every file under DIR
hashes() { (cd "$1" && find . -type f ! -name filler -exec md5sum {} + | sort -k2); }
# kept_or_valid BEFORE DIR VALIDATOR: every file under DIR is unchanged from the listing BEFORE
# (hashes) or, if new or changed, passes VALIDATOR FILE (complete and valid); anything else is a
# partial file under a final name
kept_or_valid() {
  local before=$1 dir=$2 validator=$3 sum path
  while read -r sum path; do
    if grep -qxF "$sum  $path" <<<"$before"; then continue; fi
    "$validator" "$dir/$path" || fail "$dir/$path is new or changed and not a complete, valid file"
  done < <(hashes "$dir")
  # and everything that was there is still there
  while read -r sum path; do
    [ -e "$dir/$path" ] || fail "$dir/$path (there before the run) is gone"
  done <<<"$before"
}
no_new_files() { return 1; }   # validator: no file may be new or changed
# valid_record FILE: a doe run record, complete: JSON, status ok, every metric a finite number
valid_record() {
  python3 - "$1" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
assert d["status"] == "ok", d["status"]
assert d["metrics"] and all(isinstance(v, (int, float)) and math.isfinite(v) for v in d["metrics"].values())
PY
}
# valid_run DIR DURATION: a complete simulate output: summary.json's metrics finite numbers, the
# time series finite and reaching DURATION, events.csv with its header
valid_run() {
  python3 - "$1" "$2" <<'PY' || fail "$1 is not a complete, valid run"
import json, math, sys
d, duration = sys.argv[1], float(sys.argv[2])
s = json.load(open(d + "/summary.json"))
for k in ("seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm", "main_frequency_Hz", "furrow_depth_mm"):
    assert isinstance(s[k], (int, float)) and math.isfinite(s[k]), (k, s[k])
rows = [l.split(",") for l in open(d + "/timeseries.csv") if not l.startswith("#")]
assert rows[0][0] == "time_s" and len(rows) > 2
for r in rows[1:]:
    assert len(r) == len(rows[0]) and all(math.isfinite(float(x)) for x in r), r
assert abs(float(rows[-1][0]) - duration) < 1e-6, rows[-1][0]
assert any(l.startswith("time_s,event") for l in open(d + "/events.csv"))
PY
}

# expect_output_failure PATH: the last run failed to write: exit 4, "ntsu: error:", PATH named,
# nothing on stdout
expect_output_failure() {
  expect_rc 4; err_is_error; out_empty; err_has "$1"
}

SIM_SHORT=(--duration 0.3 --settle 0.1)   # about 55 KB of time series
DOE_SMALL=(doe --design lhs --samples 6 --settle 0.2 --no-rsm)   # and --duration: 0.5 s unless other inputs
DOE_DURATION=(--duration 0.5)
CONE_SMALL=(cone --bin 70,70,400 --particles 500 --max-depth 20 --threads 1 --no-progress)
D=$T/disk

# ---------------------------------------------------------------------------------------------
# numeric faults
UNIT_SECTIONS=(frame arm gauge_wheel press_wheel)

# expect_solver_failure: the last run: exit 3, the solver's message with the time and the state,
# nothing on stdout, no output directory
expect_solver_failure() {
  expect_rc 3; out_empty
  err_matches '^ntsu: solver failure: (cvode|gsl) failed at t = [-+0-9.eE]+ s: ' 'state y = \[[-+0-9.eE, ]+\]'
  [ ! -e "$W/out" ] || fail "the failed run created its output directory"
}
# simulate_both CHECK ARGS...: `ntsu simulate ARGS --out out` with each integrator, CHECK after each
simulate_both() {
  local check=$1 integrator
  shift
  for integrator in cvode gsl; do
    rm -rf "$W/out"
    run "sim_$integrator" simulate "$@" --integrator "$integrator" --out "$W/out"
    "$check"
  done
  rm -rf "$W/out"
}
ok_run() { expect_rc 0; valid_run "$W/out" 2.5; }

case "$CASE" in

  # An absurd stiffness (1e15, 1e-12 N/m) is outside every stiffness key's range: refused (exit 2)
  # naming the file, line, key and range, nothing written.
  numeric_stiffness_refused)
    for spec in "handle|linear_stiffness_N_per_m|1e15|[1, 1e+12]|1e+15" \
                "handle|linear_stiffness_N_per_m|1e-12|[1, 1e+12]|1e-12" \
                "handle|hertz_stiffness_N_per_m1_5|1e15|[1, 1e+14]|1e+15" \
                "gauge_wheel|tyre_stiffness_N_per_m|1e15|[0, 1e+09]|1e+15" \
                "press_wheel|tyre_stiffness_N_per_m|1e15|[0, 1e+09]|1e+15" \
                "press_wheel|spring_stiffness_N_per_m|1e-12|[1, 1e+07]|1e-12" \
                "spring|stiffness_N_per_mm|1e15|[0, 10000]|1e+15"; do
      IFS='|' read -r sec key value range shown <<<"$spec"
      unit_card "stiff_${sec}_${key}_$value.toml" "/^\[$sec\]\$/,/^\[/{s/^$key *=.*/$key = $value/}"
      line=$(grep -n "^$key = $value\$" "$CARD" | cut -d: -f1)
      check() { err_has "$CARD:$line" "$sec.$key" "must be in $range" "(got $shown)"; }
      expect_bad_input 2 check --unit "$CARD" "${SHORT[@]}"
    done
    ;;

  # Every stiffness at the top of its range and no contact damping: a valid card, the stiffest the
  # solver gets. Each law and integrator runs to the end (exit 0) in well under the timeout.
  # (--integrator gsl failed at t = 0.011 s with the handle at 1e12 N/m before its non-finite trial
  # steps were retried at a smaller step.)
  numeric_stiffness_max)
    unit_card stiffest.toml \
      '/^\[spring\]$/,/^\[/{s/^stiffness_N_per_mm *=.*/stiffness_N_per_mm = 1e4/}' \
      '/^\[gauge_wheel\]$/,/^\[/{s/^tyre_stiffness_N_per_m *=.*/tyre_stiffness_N_per_m = 1e9/}' \
      '/^\[press_wheel\]$/,/^\[/{s/^tyre_stiffness_N_per_m *=.*/tyre_stiffness_N_per_m = 1e9/; s/^spring_stiffness_N_per_m *=.*/spring_stiffness_N_per_m = 1e7/}' \
      's/^linear_stiffness_N_per_m *=.*/linear_stiffness_N_per_m = 1e12/' \
      's/^hertz_stiffness_N_per_m1_5 *=.*/hertz_stiffness_N_per_m1_5 = 1e14/' \
      's/^linear_damping_N_s_per_m *=.*/linear_damping_N_s_per_m = 0/'
    for law in linear-damped hunt-crossley lankarani-nikravesh flores; do
      simulate_both ok_run --unit "$CARD" --contact-law "$law"
    done
    # the handle alone at 1e12 N/m with the default SSC
    unit_card handle_1e12.toml 's/^linear_stiffness_N_per_m *=.*/linear_stiffness_N_per_m = 1e12/'
    simulate_both ok_run --unit "$CARD"
    ;;

  # A pivot damping of 1e9 N m s/rad (valid: >= 0) is stiff: CVODE (implicit) runs it; GSL's explicit
  # RK8PD would need some 1e10 steps and stops at the run's step budget, exit 3 with the time and
  # state, after a few seconds. 1e300 overflows at t = 0: exit 3 with both.
  numeric_damping_budget)
    unit_card damped_1e9.toml '/^\[linkage\]$/,/^\[/{s/^pivot_damping_N_m_s_per_rad *=.*/pivot_damping_N_m_s_per_rad = 1e9/}'
    rm -rf "$W/out"
    run cvode simulate --unit "$CARD" --out "$W/out"
    ok_run; rm -rf "$W/out"
    run gsl simulate --unit "$CARD" --integrator gsl --out "$W/out"
    expect_solver_failure
    err_has "gave up after 500000 steps before reaching t_end = 2.5"
    unit_card damped_1e300.toml '/^\[linkage\]$/,/^\[/{s/^pivot_damping_N_m_s_per_rad *=.*/pivot_damping_N_m_s_per_rad = 1e300/}'
    before=$(snapshot)
    simulate_both expect_solver_failure --unit "$CARD"
    [ "$before" = "$(snapshot)" ] || fail "the failed runs changed the work tree"
    ;;

  # A zero mass through a card, for every mass key: refused (exit 2) naming the key and "> 0".
  numeric_zero_mass)
    for sec in linkage "${UNIT_SECTIONS[@]}"; do
      key=mass_kg
      [ "$sec" = linkage ] && key=links_mass_kg
      unit_card "zero_$sec.toml" "/^\[$sec\]\$/,/^\[/{s/^$key *=.*/$key = 0/}"
      line=$(grep -n "^$key = 0\$" "$CARD" | cut -d: -f1)
      check() { err_has "$CARD:$line" "$sec.$key" "must be > 0" "(got 0)"; }
      expect_refused check simulate --unit "$CARD" "${SHORT[@]}" --out "$W/new_out"
      [ ! -e "$W/new_out" ] || fail "the refused run created its output directory"
    done
    ;;

  # Masses just above zero (valid: > 0). Frame, arm, gauge wheels and links at 1e-12 kg still run;
  # the press wheel at 1e-12 kg is a 1e10 Hz oscillator: both integrators stop at the step budget
  # (exit 3, time and state); at 1e-300 kg its acceleration overflows at t = 0 (exit 3 at once).
  # A zero arm inertia and a zero wheel spin inertia (valid: >= 0) run.
  numeric_tiny_mass)
    for sec in "${UNIT_SECTIONS[@]}" linkage; do
      [ "$sec" = press_wheel ] && continue
      key=mass_kg
      [ "$sec" = linkage ] && key=links_mass_kg
      unit_card "tiny_$sec.toml" "/^\[$sec\]\$/,/^\[/{s/^$key *=.*/$key = 1e-12/}"
      simulate_both ok_run --unit "$CARD"
    done
    unit_card zero_inertia.toml '/^\[arm\]$/,/^\[/{s/^centroidal_inertia_kg_m2 *=.*/centroidal_inertia_kg_m2 = 0/}' \
      '/^\[gauge_wheel\]$/,/^\[/{s/^spin_inertia_kg_m2 *=.*/spin_inertia_kg_m2 = 0/}'
    simulate_both ok_run --unit "$CARD"
    unit_card tiny_press_wheel.toml '/^\[press_wheel\]$/,/^\[/{s/^mass_kg *=.*/mass_kg = 1e-12/}'
    budget() { expect_solver_failure; err_has "gave up after 500000 steps"; }
    simulate_both budget --unit "$CARD"
    unit_card tinier_press_wheel.toml '/^\[press_wheel\]$/,/^\[/{s/^mass_kg *=.*/mass_kg = 1e-300/}'
    simulate_both expect_solver_failure --unit "$CARD"
    ;;

  # A soil card whose cone index jumps by 10^6 between two depths 1 um apart (inside the card's
  # range, so it reaches the solver): up (1e-5 to 10 MPa at 40 mm), down, and at the surface, at
  # the lowest and highest velocity with rough ground: valid runs (exit 0). A jump beyond the
  # range is refused (exit 2, naming the value's index and the range).
  numeric_cone_index_jump)
    JUMP=$HERE/fault_ci_jump.toml
    for v in 1.94 10; do
      simulate_both ok_run --soil "$JUMP" --velocity "$v" --roughness H
    done
    edited_card "$JUMP" drop.toml 's/^ci_MPa = .*/ci_MPa = [10.0, 10.0, 1e-5, 1e-5]/'
    simulate_both ok_run --soil "$CARD" --velocity 10
    edited_card "$JUMP" surface.toml 's/^depth_mm = .*/depth_mm = [0.0, 0.001, 40.0, 100.0]/' \
      's/^ci_MPa = .*/ci_MPa = [1e-5, 10.0, 10.0, 10.0]/'
    simulate_both ok_run --soil "$CARD"
    edited_card "$JUMP" beyond.toml 's/^ci_MPa = .*/ci_MPa = [0.18, 0.18, 1.8e5, 1.8e5]/'
    line=$(grep -n '^ci_MPa' "$CARD" | cut -d: -f1)
    check() { err_has "$CARD:$line" "cone_index.ci_MPa[2]" "must be in (0, 20] MPa (got 180000)"; }
    expect_bad_input 2 check --soil "$CARD" "${SHORT[@]}"
    ;;

  # doe over a card on which every run fails: the sweep records each failure with its time and
  # state (results.csv complete, status failed), exit 0 as for any sweep with failed runs.
  numeric_doe_failed_runs)
    unit_card tinier_press_wheel.toml '/^\[press_wheel\]$/,/^\[/{s/^mass_kg *=.*/mass_kg = 1e-300/}'
    run doe "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --unit "$CARD" --out "$W/doe"
    expect_rc 0
    [ "$(grep -c 'failed: test [0-9]*: cvode failed at t = .* state y = \[' "$OUT_FILE")" -eq 6 ] ||
      fail "the summary does not list 6 failed runs with their time and state"
    [ "$(grep -v '^#' "$W/doe/results.csv" | grep -c ',failed,')" -eq 6 ] || fail "results.csv does not hold 6 failed rows"
    grep -q '"failed": *6' "$W/doe/results.json" || fail "results.json does not count 6 failed runs"
    ;;

  # ---------------------------------------------------------------------------------------------
  # full disks

  # simulate: an earlier run in the tmpfs, a file the user wrote, then the tmpfs filled up. A rerun
  # into the earlier run's directory and a run into a new directory fail (exit 4, the file named);
  # the earlier files are byte-identical, nothing new, no temporary.
  disk_full_simulate)
    mount_tmpfs "$D" 1024
    echo "user notes, must survive" >"$D/notes.txt"
    run earlier simulate "${SIM_SHORT[@]}" --out "$D/run"
    expect_rc 0
    fill_up "$D" 16   # room for the small files, not for a 2.5 s time series
    before=$(hashes "$D")
    run rerun simulate --out "$D/run"
    expect_output_failure "$D/run/timeseries.csv"; err_has "No space left on device"
    run new simulate --out "$D/new"
    expect_output_failure "$D/new/timeseries.csv"
    kept_or_valid "$before" "$D" no_new_files
    no_temporaries "$D"
    valid_run "$D/run" 0.3
    # with the space back the same command works
    rm -f "$D/filler"
    run again simulate --out "$D/run"
    expect_rc 0; valid_run "$D/run" 2.5; no_temporaries "$D"
    ;;

  # doe: an earlier complete sweep; the tmpfs filled. A sweep into a new directory fails at its
  # first run record (exit 4, the record named); a rerun of the earlier sweep with other inputs
  # fails and leaves the earlier records and results byte-identical. With room for a few records
  # only, the sweep fails part way (2 jobs): the records it wrote are complete and valid, no
  # results.csv; once space is back the same command reuses them and its results equal those of a
  # sweep run elsewhere. With room for every record and results.csv but not results.json, neither
  # results file is written.
  disk_full_doe)
    mount_tmpfs "$D" 512
    run reference "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 1 --out "$W/reference"
    expect_rc 0
    run earlier "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 2 --out "$D/earlier"
    expect_rc 0
    fill_up "$D"
    before=$(hashes "$D")
    run new "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 1 --out "$D/new"
    expect_output_failure "$D/new/runs/run_1.json"; err_has "No space left on device"
    run other "${DOE_SMALL[@]}" --duration 0.6 --jobs 2 --out "$D/earlier"
    expect_output_failure "$D/earlier/runs/run_"
    kept_or_valid "$before" "$D" no_new_files
    no_temporaries "$D"
    cmp -s "$W/reference/results.csv" "$D/earlier/results.csv" || fail "the earlier sweep's results.csv changed"
    # room for about three records (8 KiB each on the tmpfs)
    rm -rf "$D/new"
    fill_up "$D" 24
    before=$(hashes "$D")
    run part "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 2 --out "$D/part"
    expect_output_failure "$D/part/runs/run_"
    kept_or_valid "$before" "$D" valid_record
    no_temporaries "$D"
    [ ! -e "$D/part/results.csv" ] && [ ! -e "$D/part/results.json" ] || fail "a failed sweep wrote its results"
    kept=$(find "$D/part/runs" -name 'run_*.json' | wc -l)
    echo "--- the failed sweep kept $kept run record(s)" >&2
    [ "$kept" -ge 1 ] || fail "no run record was kept (expected the ones that fitted)"
    rm -f "$D/filler"
    run resumed "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 2 --out "$D/part"
    expect_rc 0
    grep -qF "($((6 - kept)) computed, $kept reused" "$OUT_FILE" ||
      fail "the rerun did not reuse the $kept records kept: $(head -n 1 "$OUT_FILE")"
    cmp -s "$W/reference/results.csv" "$D/part/results.csv" || fail "the resumed sweep's results.csv differs from the reference sweep's"
    no_temporaries "$D"
    # room for every record and results.csv but not results.json: neither results file is written
    # (the pair is replaced together), the records are kept, a rerun reuses all six
    pages=$(find "$W/reference/runs" -name 'run_*.json' -printf '%s\n' | awk '{ p += int(($1 + 4095) / 4096) } END { print p }')
    csv_pages=$(( ($(stat -c %s "$W/reference/results.csv") + 4095) / 4096 ))
    fill_up "$D" $(( 4 * (pages + csv_pages) ))
    before=$(hashes "$D")
    run results "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 2 --out "$D/results"
    expect_output_failure "$D/results/results.json"
    [ ! -e "$D/results/results.csv" ] && [ ! -e "$D/results/results.json" ] || fail "one results file was written without the other"
    [ "$(find "$D/results/runs" -name 'run_*.json' | wc -l)" -eq 6 ] || fail "the sweep did not keep its 6 run records"
    kept_or_valid "$before" "$D" valid_record
    no_temporaries "$D"
    rm -f "$D/filler"
    run results_again "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --jobs 2 --out "$D/results"
    expect_rc 0
    grep -qF "(0 computed, 6 reused" "$OUT_FILE" || fail "the rerun did not reuse the 6 records: $(head -n 1 "$OUT_FILE")"
    cmp -s "$W/reference/results.csv" "$D/results/results.csv" || fail "results.csv differs from the reference sweep's"
    ;;

  # doe in the full DEM mode, where each run writes its own files (runs/run_<n>/): a run whose files
  # do not fit stops the sweep with exit 4 naming the file; it is not recorded as a failed run.
  disk_full_doe_dem)
    run make_bed bed --params "$HERE/dem_coarse.toml" --length 1.1 --width 0.4 --height 0.06 --seed 3 \
      --threads 2 --no-progress --out "$W/bed.bed"
    expect_rc 0
    printf 'test,velocity_m_per_s,ssc_N_per_mm\n1,1.5,6\n' >"$W/design.csv"
    printf '[[factor]]\nname = "velocity_m_per_s"\nkey = "velocity_m_per_s"\nlevels = [1.5, 1.94, 2.4]\n[[factor]]\nname = "ssc_N_per_mm"\nkey = "ssc_N_per_mm"\nlevels = [2.0, 6.0, 10.0]\n' >"$W/factors.toml"
    mount_tmpfs "$D" 64
    fill_up "$D" 16   # room for a run record, not for the run's time series
    before=$(hashes "$D")
    run dem doe --soil-model dem --dem-step 1e-4 --threads 2 --bed "$W/bed.bed" --duration 0.15 --settle 0.1 \
      --design "$W/design.csv" --factors "$W/factors.toml" --no-rsm --out "$D/doe"
    expect_output_failure "$D/doe/runs/run_1/"; err_has "No space left on device"
    [ ! -e "$D/doe/runs/run_1.json" ] || fail "the run was recorded: $(grep '"status"' "$D/doe/runs/run_1.json")"
    kept_or_valid "$before" "$D" no_new_files
    no_temporaries "$D"
    ;;

  # cone: an earlier complete test in the tmpfs; the tmpfs filled. A rerun into its directory fails
  # at the end (exit 4, cone_index.csv named) with the earlier files byte-identical; a test into a
  # new directory fails at its first checkpoint, leaving no checkpoint.
  disk_full_cone)
    mount_tmpfs "$D" 64
    run earlier "${CONE_SMALL[@]}" --out "$D/cone"
    expect_rc 0
    fill_up "$D"
    before=$(hashes "$D")
    run rerun "${CONE_SMALL[@]}" --seed 2 --out "$D/cone"
    expect_output_failure "$D/cone/cone_index.csv"; err_has "No space left on device"
    run checkpoint "${CONE_SMALL[@]}" --checkpoint-every 0.2 --out "$D/new"
    expect_output_failure "$D/new/checkpoint."
    kept_or_valid "$before" "$D" no_new_files
    no_temporaries "$D"
    ;;

  # ---------------------------------------------------------------------------------------------
  # read-only output directories: an earlier run's files, then the mount made read-only. Into the
  # earlier directory, a new one, and one below the earlier one: exit 4 at once, the directory and
  # the reason named, nothing written, the earlier files intact.

  read_only_simulate)
    mount_tmpfs "$D" 1024
    run earlier simulate "${SIM_SHORT[@]}" --out "$D/run"
    expect_rc 0
    remount_ro "$D"
    before=$(hashes "$D")
    for out in "$D/run" "$D/new" "$D/run/sub/dir"; do
      run ro simulate "${SIM_SHORT[@]}" --out "$out"
      expect_output_failure "output directory $out: not writable"; err_has "Read-only file system"
    done
    [ "$before" = "$(hashes "$D")" ] || fail "the read-only mount changed"
    [ ! -e "$D/new" ] || fail "$D/new was created"
    valid_run "$D/run" 0.3
    ;;

  read_only_doe)
    mount_tmpfs "$D" 1024
    run earlier "${DOE_SMALL[@]}" "${DOE_DURATION[@]}" --out "$D/doe"
    expect_rc 0
    remount_ro "$D"
    before=$(hashes "$D")
    # the same sweep (every run reusable), another one into the same directory, a new directory
    for args in "--duration 0.5 --out $D/doe" "--duration 0.6 --out $D/doe" "--duration 0.5 --out $D/new"; do
      out=${args##* }
      # shellcheck disable=SC2086
      run ro "${DOE_SMALL[@]}" $args
      expect_output_failure "output directory $out: not writable"; err_has "Read-only file system"
    done
    [ "$before" = "$(hashes "$D")" ] || fail "the read-only mount changed"
    ;;

  read_only_cone)
    mount_tmpfs "$D" 1024
    mkdir -p "$D/cone"
    echo "user notes, must survive" >"$D/cone/notes.txt"
    remount_ro "$D"
    before=$(hashes "$D")
    for out in "$D/cone" "$D/new"; do
      SECONDS=0
      run ro "${CONE_SMALL[@]}" --out "$out"
      expect_output_failure "output directory $out: not writable"; err_has "Read-only file system"
      [ "$SECONDS" -lt $(( 3 * ${NTSU_TIMEOUT_SCALE:-1} )) ] || fail "the refusal took $SECONDS s: the output directory is not checked before the test"
    done
    [ "$before" = "$(hashes "$D")" ] || fail "the read-only mount changed"
    ;;

  *)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
finish
