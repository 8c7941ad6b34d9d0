#!/usr/bin/env bash
# SIGKILL at seeded random moments, then resume, until done: the final outputs must be byte-identical
# to an uninterrupted run's (issue 15). A power cut or the OOM killer sends no signal that ntsu could
# handle, so this is the test of the atomic, fsync'd writes and of the checks on every resumed file.
#
#   scripts/sigkill-resume.sh [KILLS] [SEED]        # default 20 kills, seed 1; NTSU=build/studies/ntsu
#   WHAT="doe cone" scripts/sigkill-resume.sh 5 7    # which commands (default: doe cone bed dem)
#
#   doe:  a 200-run LHS (--duration 2.5, 2 jobs): results.csv, results.json's rows and runs/ compared
#   cone: a small bonded bed (500 particles, 20 mm), --checkpoint-every 0.2 s: cone_index.csv and
#         summary.json's curve compared
#   bed:  `ntsu bed` of a coarse 1.1 m bed (tests/cli/dem_coarse.toml), --checkpoint-every 0.2 s:
#         the bed file compared byte for byte
#   dem:  a DEM-mode run (`simulate --soil-model dem`, 0.5 s on that bed, 2 threads), --checkpoint-every
#         0.2 s: timeseries.csv, events.csv and summary.json (less its wall-clock keys) compared
# A kill lands at a uniform random moment within the first half of the uninterrupted run's wall time
# after each start. A resumed run is shorter, so a kill may find it finished: that is counted, and
# the next start begins afresh and takes the next moment, until KILLS kills have landed in a run. Exit 1 on the
# first difference (the kill moments are printed, so a failure can be replayed with the same seed).
set -uo pipefail
cd "$(dirname "$0")/.."
NTSU=${NTSU:-build/studies/ntsu}
KILLS=${1:-20}
SEED=${2:-1}
WHAT=${WHAT:-"doe cone bed dem"}
W=$(mktemp -d "${TMPDIR:-/tmp}/ntsu-sigkill.XXXXXX")
trap 'rm -rf "$W"' EXIT
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}

DOE=(doe --design lhs --samples 200 --duration 2.5 --jobs 2 --no-rsm)
CONE=(cone --bin 70,70,400 --particles 500 --max-depth 20 --threads 1 --checkpoint-every 0.2 --no-progress)
BED=(bed --params tests/cli/dem_coarse.toml --length 1.1 --width 0.4 --height 0.06 --seed 3 --threads 2
     --checkpoint-every 0.2 --no-progress)
DEM=(simulate --soil-model dem --bed "$W/dem.bed" --dem-step 1e-4 --duration 0.5 --settle 0.1 --threads 2
     --checkpoint-every 0.2 --no-progress)

# delays KILLS SECONDS: KILLS seeded uniform moments in (0, SECONDS)
delays() { python3 -c "import random,sys; r=random.Random($SEED); print(' '.join('%.3f' % (r.uniform(0.02, 0.5) * $2) for _ in range($1)))"; }

# the data of a doe directory, without the provenance lines (their wall time and reuse counts differ)
doe_data() {
  grep -v '^#' "$1/results.csv"
  python3 -c "import json,sys; print(json.dumps(json.load(open(sys.argv[1]))['rows'], sort_keys=True))" "$1/results.json"
  python3 - "$1/runs" <<'PY'
import json, os, sys
for f in sorted(os.listdir(sys.argv[1])):
    if f.startswith("."):
        continue  # a killed writer's temporary file: never read, never a final name
    d = json.load(open(os.path.join(sys.argv[1], f)))
    d.pop("wall_time_s", None)
    print(f, json.dumps(d, sort_keys=True))
PY
}
cone_data() {
  grep -v '^#' "$1/cone_index.csv"
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(json.dumps({k: v for k, v in d.items() if k.startswith('ci_') or k in ('mean_0_100mm_MPa', 'particles', 'bonds')}, sort_keys=True))" "$1/summary.json"
}

bed_data() { cat "$1/bed.bed"; }
# a DEM-mode run's outputs without their wall-clock lines (what a resumed run may change)
dem_data() {
  grep -v '^#' "$1/timeseries.csv"
  grep -v '^#' "$1/events.csv"
  grep -vE '"(wall_time_s|peak_memory_MiB|particle_steps_per_s|moving_particle_steps_per_s|particle_steps_this_session|resumed)"' "$1/summary.json"
}
# out_args WHAT DIR: where the command writes (bed: a file in DIR)
out_args() { if [ "$1" = bed ]; then echo "--out $2/bed.bed"; else echo "--out $2"; fi; }
# checkpoint WHAT DIR: the checkpoint a killed run leaves
checkpoint() { if [ "$1" = bed ]; then echo "$2/bed.bed.checkpoint.bin"; else echo "$2/checkpoint.bin"; fi; }
# finished WHAT DIR: the run completed before its kill (its checkpoint is gone; a sweep wrote its tables)
finished() {
  case $1 in
    doe) [ -s "$2/results.csv" ] && [ -s "$2/results.json" ] ;;
    cone) [ -s "$2/cone_index.csv" ] ;;
    bed) [ -s "$2/bed.bed" ] ;;
    dem) [ -s "$2/summary.json" ] ;;
    *) return 1 ;;
  esac && [ ! -e "$(checkpoint "$1" "$2")" ]
}

failures=0
for what in $WHAT; do
  case $what in
    doe) cmd=("${DOE[@]}"); data=doe_data; resume=() ;;
    cone) cmd=("${CONE[@]}"); data=cone_data; resume=(--resume) ;;
    bed) cmd=("${BED[@]}"); data=bed_data; resume=(--resume) ;;
    dem) cmd=("${DEM[@]}"); data=dem_data; resume=(--resume)
         [ -s "$W/dem.bed" ] || "$NTSU" "${BED[@]}" --out "$W/dem.bed" >/dev/null 2>&1 ||
           { echo "dem: making its bed failed" >&2; exit 1; } ;;
    *) echo "sigkill-resume.sh: unknown command '$what' (allowed: doe cone bed dem)" >&2; exit 2 ;;
  esac
  mkdir -p "$W/$what-ref" "$W/$what"
  t0=$(date +%s.%N)
  # shellcheck disable=SC2046
  "$NTSU" "${cmd[@]}" $(out_args "$what" "$W/$what-ref") >/dev/null 2>&1 || { echo "$what: the uninterrupted run failed" >&2; exit 1; }
  wall=$(python3 -c "print($(date +%s.%N) - $t0)")
  # more moments than kills: a start that finishes before its kill takes the next moment
  ds=$(delays $((4 * KILLS)) "$wall")
  echo "$what: uninterrupted run ${wall%.*}.$(cut -c1-2 <<<"${wall#*.}") s; kill moments (s): $ds"
  out=$W/$what
  killed=0
  starts=0
  for d in $ds; do
    [ "$killed" -ge "$KILLS" ] && break
    starts=$((starts + 1))
    extra=()
    [ -e "$(checkpoint "$what" "$out")" ] && extra=("${resume[@]}")
    # shellcheck disable=SC2046
    "$NTSU" "${cmd[@]}" $(out_args "$what" "$out") "${extra[@]}" >/dev/null 2>>"$W/$what.err" &
    pid=$!
    sleep "$d"
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    [ $? -eq 137 ] && killed=$((killed + 1))  # 128 + SIGKILL: it was still running
    # a run that finished before its kill is complete: start the next from scratch
    if finished "$what" "$out"; then rm -rf "$out"; mkdir -p "$out"; fi
  done
  extra=()
  [ -e "$(checkpoint "$what" "$out")" ] && extra=("${resume[@]}")
  # shellcheck disable=SC2046
  if ! "$NTSU" "${cmd[@]}" $(out_args "$what" "$out") "${extra[@]}" >"$W/$what.final" 2>&1; then
    echo "$what: the final resume failed:" >&2; cat "$W/$what.final" >&2; failures=$((failures + 1)); continue
  fi
  left=$(find "$out" -name '.*.tmp-*' | wc -l)
  if cmp -s <($data "$W/$what-ref") <($data "$out"); then
    echo "$what: $killed kills landed mid-run ($((starts - killed)) of $starts starts finished before their kill); resumed to identical output ($left temporary files of killed writers left behind)"
    [ "$killed" -ge "$KILLS" ] || { echo "$what: only $killed of $KILLS kills landed mid-run" >&2; failures=$((failures + 1)); }
  else
    echo "$what: DIFFERENT output after $killed kills:" >&2
    diff <($data "$W/$what-ref") <($data "$out") | head -20 >&2
    failures=$((failures + 1))
  fi
done
exit $((failures > 0))
