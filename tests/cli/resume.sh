#!/usr/bin/env bash
# Resuming from damaged files: a corrupt or truncated resume file is detected and redone or refused,
# never trusted.
#   doe_*   ntsu doe's DIR/runs/run_<n>.json: a damaged record is recomputed (1 computed, 18 reused)
#           and results.csv is byte-identical to the first run's
#   cone_*  ntsu cone's DIR/checkpoint.bin / checkpoint.json: --resume refuses a damaged checkpoint
#           (exit 2, the file named) and changes nothing in the directory
#
# usage: bash resume.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

RUN_TIMEOUT=110

# the study's 19-run design, short runs (well under a second in all)
DOE=(doe --duration 1.2 --settle 0.4 --jobs 2)
VICTIM=5   # test 5: not a replicate of another run

# doe_damaged MUTATION...: runs the design into $W/doe, keeps its results.csv and run_$VICTIM.json,
# damages run_$VICTIM.json with MUTATION (a command run in $W), reruns: exactly that run is
# recomputed, its record is rewritten as it was, and results.csv is byte-identical to the first one.
doe_damaged() {
  run first "${DOE[@]}" --out "$W/doe"
  expect_rc 0
  grep -q "(19 computed, 0 reused" "$OUT_FILE" || fail "the first run did not compute the 19 runs"
  local rec=$W/doe/runs/run_$VICTIM.json
  [ -s "$rec" ] || { fail "no $rec"; return; }
  cp "$W/doe/results.csv" "$L/first_results.csv"
  cp "$rec" "$L/first_run.json"
  "$@" || { echo "test setup error: the damage '$*' failed" >&2; exit 1; }
  if cmp -s "$rec" "$L/first_run.json"; then
    echo "test setup error: the damage '$*' changed nothing" >&2
    exit 1
  fi
  run again "${DOE[@]}" --out "$W/doe"
  expect_rc 0
  grep -qF "(1 computed, 18 reused" "$OUT_FILE" ||
    fail "the damaged record was not (only) recomputed: $(head -n 1 "$OUT_FILE")"
  cmp -s "$L/first_results.csv" "$W/doe/results.csv" ||
    { fail "results.csv differs from the first run's:"; diff "$L/first_results.csv" "$W/doe/results.csv" | head -n 6 >&2; }
  cmp -s "$L/first_run.json" "$rec" || fail "run_$VICTIM.json was not rewritten as the first run wrote it"
}

# json_edit PYTHON: edits run_$VICTIM.json in place; PYTHON acts on the parsed record d.
json_edit() {
  python3 - "$W/doe/runs/run_$VICTIM.json" "$1" <<'PY'
import json, sys
path, code = sys.argv[1], sys.argv[2]
d = json.load(open(path))
exec(code)
with open(path, "w") as f:
    json.dump(d, f, indent=2)
PY
}
truncate_half() { local s; s=$(stat -c %s "$1"); truncate -s $((s / 2)) "$1"; }

# a small bed: 500 particles in a 70 x 70 mm bin, the cone to 20 mm (a few seconds)
SMALL=(--bin 70,70,400 --particles 500 --max-depth 20)

# cone_damaged MUTATION...: interrupts a cone test (the test hook --stop-after-steps, as in dem.sh's
# cone_resume) so that it leaves a checkpoint in $W/cp, damages it with MUTATION, then --resume must
# exit 2 naming the damaged file ($DAMAGED), print nothing, and leave the directory as it was. The
# resumed run also has --stop-after-steps, so that a damaged checkpoint wrongly accepted ends soon
# (exit 130) rather than running the test to its end.
cone_damaged() {
  run part cone "${SMALL[@]}" --threads 2 --out "$W/cp" --stop-after-steps 2000
  expect_rc 130
  [ -s "$W/cp/checkpoint.bin" ] && [ -s "$W/cp/checkpoint.json" ] || { fail "no checkpoint after an interruption"; return; }
  cp "$W/cp/$DAMAGED" "$L/undamaged"
  "$@" || { echo "test setup error: the damage '$*' failed" >&2; exit 1; }
  if cmp -s "$W/cp/$DAMAGED" "$L/undamaged"; then
    echo "test setup error: the damage '$*' changed nothing" >&2
    exit 1
  fi
  local before
  before=$(snapshot)
  run resumed cone "${SMALL[@]}" --threads 2 --out "$W/cp" --resume --stop-after-steps 1000
  expect_rc 2; err_is_error; out_empty
  err_has "cp/$DAMAGED"
  [ ! -e "$W/cp/cone_index.csv" ] && [ ! -e "$W/cp/summary.json" ] || fail "the refused resume wrote results"
  local after
  after=$(snapshot)
  if [ "$before" != "$after" ]; then
    fail "the refused resume changed the work tree:"
    diff <(echo "$before") <(echo "$after") >&2
  fi
}
# flip_bytes FILE OFFSET...: inverts 8 bytes at each OFFSET (the file keeps its size)
flip_bytes() {
  python3 - "$@" <<'PY'
import sys
path, offsets = sys.argv[1], [int(x) for x in sys.argv[2:]]
with open(path, "r+b") as f:
    for off in offsets:
        f.seek(off)
        b = f.read(8)
        f.seek(off)
        f.write(bytes(x ^ 0xFF for x in b))
PY
}
# offsets at 1/4, 1/2 and 3/4 and near the end of the file
flip_checkpoint() {
  local f=$W/cp/checkpoint.bin s
  s=$(stat -c %s "$f")
  flip_bytes "$f" $((s / 4)) $((s / 2)) $((3 * s / 4)) $((s - 400))
}

case "$CASE" in
  # (a) ntsu doe: one damaged run record
  doe_run_truncated)
    doe_damaged truncate_half "$W/doe/runs/run_$VICTIM.json"
    ;;
  doe_run_empty)
    doe_damaged truncate -s 0 "$W/doe/runs/run_$VICTIM.json"
    ;;
  doe_run_other_inputs)  # valid JSON, but recorded for another duration
    doe_damaged json_edit 'd["inputs"]["settings"]["duration_s"] = 2.0'
    ;;
  doe_run_other_test)  # another run's (valid) record in its place
    doe_damaged cp "$W/doe/runs/run_3.json" "$W/doe/runs/run_$VICTIM.json"
    ;;
  doe_run_no_metrics)
    doe_damaged json_edit 'del d["metrics"]'
    ;;
  doe_run_metric_missing)  # one response missing from the metrics
    doe_damaged json_edit 'del d["metrics"]["vertical_force_N"]'
    ;;
  doe_run_metric_not_number)
    doe_damaged json_edit 'd["metrics"]["vertical_force_N"] = "x"'
    ;;
  doe_run_metrics_null)
    doe_damaged json_edit 'd["metrics"] = None'
    ;;

  # (b) ntsu cone --resume: a damaged checkpoint
  cone_checkpoint_truncated)
    DAMAGED=checkpoint.bin
    cone_damaged truncate_half "$W/cp/checkpoint.bin"
    ;;
  cone_checkpoint_short)  # 8 bytes missing
    DAMAGED=checkpoint.bin
    cone_damaged bash -c 's=$(stat -c %s "$0"); truncate -s $((s - 8)) "$0"' "$W/cp/checkpoint.bin"
    ;;
  cone_checkpoint_corrupt)  # same size, some bytes changed
    DAMAGED=checkpoint.bin
    cone_damaged flip_checkpoint
    ;;
  cone_checkpoint_trailing)  # bytes appended after the state
    DAMAGED=checkpoint.bin
    cone_damaged bash -c 'printf "trailing garbage" >>"$0"' "$W/cp/checkpoint.bin"
    ;;
  cone_checkpoint_json_truncated)  # the record of the inputs is damaged
    DAMAGED=checkpoint.json
    cone_damaged truncate -s 100 "$W/cp/checkpoint.json"
    ;;

  *)
    echo "unknown case '$CASE'" >&2
    exit 2
    ;;
esac
finish
