#!/usr/bin/env bash
# SIGKILL at seeded random moments, then resume, until done: the final outputs must be byte-identical
# to an uninterrupted run's (issue 15). A power cut or the OOM killer sends no signal that ntsu could
# handle, so this is the test of the atomic, fsync'd writes and of the checks on every resumed file.
#
#   scripts/sigkill-resume.sh [KILLS] [SEED]        # default 20 kills, seed 1; NTSU=build/studies/ntsu
#   WHAT="doe cone" scripts/sigkill-resume.sh 5 7    # which commands (default both)
#
#   doe:  a 200-run LHS (--duration 2.5, 2 jobs): results.csv, results.json's rows and runs/ compared
#   cone: a small bonded bed (500 particles, 20 mm), --checkpoint-every 0.2 s: cone_index.csv and
#         summary.json's curve compared
# A kill lands at a uniform random moment within the first half of the uninterrupted run's wall time
# after each start (a resumed run is shorter, so later kills may find it finished: counted). Exit 1 on the
# first difference (the kill moments are printed, so a failure can be replayed with the same seed).
set -uo pipefail
cd "$(dirname "$0")/.."
NTSU=${NTSU:-build/studies/ntsu}
KILLS=${1:-20}
SEED=${2:-1}
WHAT=${WHAT:-"doe cone"}
W=$(mktemp -d "${TMPDIR:-/tmp}/ntsu-sigkill.XXXXXX")
trap 'rm -rf "$W"' EXIT
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}

DOE=(doe --design lhs --samples 200 --duration 2.5 --jobs 2 --no-rsm)
CONE=(cone --bin 70,70,400 --particles 500 --max-depth 20 --threads 1 --checkpoint-every 0.2 --no-progress)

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

failures=0
for what in $WHAT; do
  case $what in
    doe) cmd=("${DOE[@]}"); data=doe_data; resume=() ;;
    cone) cmd=("${CONE[@]}"); data=cone_data; resume=(--resume) ;;
    *) echo "sigkill-resume.sh: unknown command '$what' (allowed: doe cone)" >&2; exit 2 ;;
  esac
  t0=$(date +%s.%N)
  "$NTSU" "${cmd[@]}" --out "$W/$what-ref" >/dev/null 2>&1 || { echo "$what: the uninterrupted run failed" >&2; exit 1; }
  wall=$(python3 -c "print($(date +%s.%N) - $t0)")
  ds=$(delays "$KILLS" "$wall")
  echo "$what: uninterrupted run ${wall%.*}.$(cut -c1-2 <<<"${wall#*.}") s; $KILLS kills at (s): $ds"
  out=$W/$what
  killed=0
  for d in $ds; do
    extra=()
    [ "$what" = cone ] && [ -e "$out/checkpoint.bin" ] && extra=("${resume[@]}")
    "$NTSU" "${cmd[@]}" --out "$out" "${extra[@]}" >/dev/null 2>>"$W/$what.err" &
    pid=$!
    sleep "$d"
    if kill -KILL "$pid" 2>/dev/null; then killed=$((killed + 1)); fi
    wait "$pid" 2>/dev/null
    # a run that finished before its kill is complete: start the next from scratch
    if [ "$what" = cone ] && [ -s "$out/cone_index.csv" ] && [ ! -e "$out/checkpoint.bin" ]; then rm -rf "$out"; fi
  done
  extra=()
  [ "$what" = cone ] && [ -e "$out/checkpoint.bin" ] && extra=("${resume[@]}")
  if ! "$NTSU" "${cmd[@]}" --out "$out" "${extra[@]}" >"$W/$what.final" 2>&1; then
    echo "$what: the final resume failed:" >&2; cat "$W/$what.final" >&2; failures=$((failures + 1)); continue
  fi
  left=$(find "$out" -name '.*.tmp-*' | wc -l)
  if cmp -s <($data "$W/$what-ref") <($data "$out"); then
    echo "$what: $killed of $KILLS kills landed mid-run; resumed to identical output ($left temporary files of killed writers left behind)"
  else
    echo "$what: DIFFERENT output after $killed kills:" >&2
    diff <($data "$W/$what-ref") <($data "$out") | head -20 >&2
    failures=$((failures + 1))
  fi
done
exit $((failures > 0))
