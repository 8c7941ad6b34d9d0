#!/usr/bin/env bash
# MPI-distributed sweeps (issue 13): `mpirun --oversubscribe -n N ntsu doe` against `ntsu doe --jobs 1`.
#   same_rows     -n 2 and -n 3: results.csv byte-identical to --jobs 1's; every runs/run_<n>.json and
#                 results.json the same but for "rank" (in [0, N)) and results.json's "ranks" (N)
#   resume        an MPI sweep whose ranks get SIGTERM writes results.csv with 'not run' rows; one
#                 stopped by SIGTERM to mpirun keeps its finished runs; the rerun under mpirun
#                 computes only the rest and gives the --jobs 1 results.csv
#   handshake     ranks given different inputs (mpirun's MPMD form "A : B") or claiming another
#                 ntsu version (the test hook NTSU_TEST_MPI_VERSION): exit 2, one message, nothing written
#   rank_failure  a rank that fails (the test hook NTSU_TEST_MPI_FAIL_AFTER) has its run's row
#                 failed and the rest finish on the other ranks; a rerun completes the table
#   sensitivity   `mpirun -n 2 ntsu sensitivity`: sensitivity.csv as one rank's, .json but for wall_time_s
#   other_commands  `mpirun -n 2 ntsu simulate` and `mpirun -n 2 ntsu sensitivity --method morris` are
#                 refused (exit 2, nothing written)
# Skipped (exit 77) when ntsu is built without MPI (NTSU_MPI_BUILT=OFF from CMake).
#
# usage: bash mpi.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

if [ "${NTSU_MPI_BUILT:-OFF}" != "ON" ]; then
  echo "case $CASE: skipped: ntsu is built without MPI (NTSU_MPI=OFF: install libopenmpi-dev and reconfigure)"
  exit 77
fi
command -v mpirun >/dev/null || { echo "case $CASE: skipped: mpirun not found (openmpi-bin)"; exit 77; }

RUN_TIMEOUT=120
# as root (CI containers) OpenMPI needs both variables; --oversubscribe: more ranks than cores
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl_vader_single_copy_mechanism=none   # containers without ptrace rights
# Under ASan (scripts/sanitize.sh): OpenMPI's own allocations at MPI_Init are not freed at
# MPI_Finalize; scripts/lsan.supp names its libraries, and full stack unwinding lets LeakSanitizer
# see them past the plugins that OpenMPI has unloaded by then (ntsu's own leaks are still reported)
[ -n "${ASAN_OPTIONS:-}" ] && export ASAN_OPTIONS="$ASAN_OPTIONS:fast_unwind_on_malloc=0"
DOE=(doe --duration 1.2 --settle 0.4 --no-rsm)

# mpi NAME ARGS...: `mpirun --oversubscribe ARGS` in $W, through common.sh's run (RC, OUT_FILE, ERR_FILE)
mpi() {
  local name=$1
  shift
  NTSU=mpirun run "$name" --oversubscribe "$@"
}

reference() {
  run ref "${DOE[@]}" --jobs 1 --out "$W/ref"
  expect_rc 0
}

# same_as_reference DIR N: results.csv and the run records as --jobs 1's; results.json too but for
# "ranks" == N and the rows' "rank" (computed rows: an integer in [0, N))
same_as_reference() {
  local dir=$1 n=$2 f
  cmp -s "$W/ref/results.csv" "$dir/results.csv" ||
    { fail "$dir/results.csv differs from --jobs 1's:"; diff "$W/ref/results.csv" "$dir/results.csv" | head -n 6 >&2; }
  for f in "$W/ref/runs"/run_*.json; do  # the records: all but their "rank"
    cmp -s <(grep -v '"rank":' "$f") <(grep -v '"rank":' "$dir/runs/$(basename "$f")") ||
      fail "$dir/runs/$(basename "$f") differs from --jobs 1's beyond \"rank\""
  done
  python3 - "$W/ref/results.json" "$dir/results.json" "$n" <<'PY' || fail "$dir/results.json: see above"
import json, sys
a, b, n = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), int(sys.argv[3])
ok = True
if b.get("ranks") != n or a.get("ranks") != 1:
    print(f"ranks: {a.get('ranks')} (--jobs 1), {b.get('ranks')} (expected {n})", file=sys.stderr); ok = False
for r in b["rows"]:
    if r["status"] == "ok" and r.get("source") and not (isinstance(r.get("rank"), int) and 0 <= r["rank"] < n):
        print(f"test {r['test']}: rank {r.get('rank')!r} not in [0, {n})", file=sys.stderr); ok = False
for d in (a, b):
    d.pop("ranks", None)
    for r in d["rows"]:
        r.pop("rank", None)
if a != b:
    print("results.json differs beyond ranks/rank", file=sys.stderr); ok = False
sys.exit(0 if ok else 1)
PY
}

case "$CASE" in
  same_rows)
    reference
    for n in 2 3; do
      mpi np$n -n $n "$NTSU" "${DOE[@]}" --jobs 1 --out "$W/np$n"
      expect_rc 0
      grep -q "(19 computed, 0 reused" "$OUT_FILE" || fail "-n $n: not 19 computed runs: $(head -n 1 "$OUT_FILE")"
      grep -q "on $n ranks x 1 thread" "$OUT_FILE" || fail "-n $n: the summary does not name $n ranks"
      [ "$(grep -c '^ntsu ' "$OUT_FILE")" -eq 1 ] || fail "-n $n: more than one rank printed a summary"
      same_as_reference "$W/np$n" $n
    done
    # threads on each rank as well
    mpi np2j2 -n 2 "$NTSU" "${DOE[@]}" --jobs 2 --out "$W/np2j2"
    expect_rc 0
    same_as_reference "$W/np2j2" 2
    ;;
  resume)
    reference
    # a 2400-run LHS on 2 ranks (600 such runs took only 1.5 s on 2 ranks, and could finish before
    # a stop took effect), stopped twice once some runs are recorded.
    # mpirun, given SIGTERM, passes it on to the ranks only after --mca odls_base_sigkill_timeout
    # seconds (default 1) and SIGKILLs them as long again after: under the sanitizers, on a loaded
    # machine, rank 0 may not write results.csv within that second. So the first stop sends SIGTERM
    # to the ranks themselves, as mpirun would, with mpirun's own kill given 3 s; the second is
    # SIGTERM to mpirun with its defaults, where only the records are sure to be kept.
    N_RUNS=2400
    LHS=(doe --design lhs --samples $N_RUNS --duration 1.2 --settle 0.4 --no-rsm --jobs 1)
    run lref "${LHS[@]}" --out "$W/lref"
    expect_rc 0
    # interrupted STOP_TO [MPIRUN_OPTION...]: start the sweep into $W/lhs, wait for 20 more run
    # records, SIGTERM STOP_TO (ranks: mpirun's children; mpirun: mpirun itself); RC is mpirun's exit
    interrupted() {
      local to=$1 before
      shift
      before=$(ls "$W/lhs/runs" 2>/dev/null | wc -l)
      mpirun --oversubscribe "$@" -n 2 "$NTSU" "${LHS[@]}" --out "$W/lhs" >"$L/part.out" 2>"$L/part.err" &
      local pid=$!
      for _ in $(seq 1 600); do
        [ "$(ls "$W/lhs/runs" 2>/dev/null | wc -l)" -ge $((before + 20)) ] && break
        sleep 0.05
      done
      if [ "$to" = ranks ]; then pkill -TERM -P "$pid"; else kill -TERM "$pid"; fi
      wait "$pid"
      RC=$?
      echo "--- mpirun, SIGTERM to $to -> exit $RC" >&2
    }
    interrupted ranks --mca odls_base_sigkill_timeout 3
    [ "$RC" -ne 0 ] || fail "mpirun exited 0 after its ranks were stopped"
    # mpirun may return before its ranks are done: rank 0 writes results.csv last, on its way out
    for _ in $(seq 1 200); do [ -e "$W/lhs/results.csv" ] && break; sleep 0.05; done
    sleep 0.2
    grep -q ',not run,' "$W/lhs/results.csv" 2>/dev/null || fail "the interrupted sweep's results.csv has no 'not run' row"
    grep -q '^ntsu .* not run, wall' "$L/part.out" || fail "rank 0 did not report the stop: $(head -n 1 "$L/part.out")"
    first=$(ls "$W/lhs/runs" 2>/dev/null | grep -c '^run_.*\.json$')
    [ "$first" -ge 20 ] && [ "$first" -lt $N_RUNS ] || fail "after SIGTERM $first run records (expected 20..$((N_RUNS - 1)))"
    interrupted mpirun
    [ "$RC" -ne 0 ] || fail "mpirun exited 0 after SIGTERM"
    sleep 0.5
    kept=$(ls "$W/lhs/runs" 2>/dev/null | grep -c '^run_.*\.json$')
    [ "$kept" -ge $((first + 20)) ] && [ "$kept" -lt $N_RUNS ] ||
      fail "after SIGTERM to mpirun $kept run records (expected $((first + 20))..$((N_RUNS - 1)))"
    # (a rank SIGKILLed by mpirun may leave a writer's temporary: the rerun removes it)
    mpi again -n 2 "$NTSU" "${LHS[@]}" --out "$W/lhs"
    expect_rc 0
    no_temporaries "$W/lhs"
    grep -qE "\(([0-9]+) computed, $kept reused" "$OUT_FILE" ||
      fail "the rerun did not reuse exactly the $kept kept runs: $(head -n 1 "$OUT_FILE")"
    cmp -s "$W/lref/results.csv" "$W/lhs/results.csv" ||
      { fail "the resumed results.csv differs from --jobs 1's"; diff "$W/lref/results.csv" "$W/lhs/results.csv" | head -n 6 >&2; }
    ;;
  handshake)
    before=$(snapshot)
    mpi inputs -n 1 "$NTSU" "${DOE[@]}" --seed 1 --out "$W/hs" : -n 1 "$NTSU" "${DOE[@]}" --seed 2 --out "$W/hs"
    expect_rc 2; err_is_error; out_empty
    err_has "rank 1's inputs differ from rank 0's" "nothing was written"
    [ "$(grep -c '^ntsu: error' "$ERR_FILE")" -eq 1 ] || fail "the refusal was printed more than once"
    mpi version -n 1 "$NTSU" "${DOE[@]}" --out "$W/hs" : -n 1 env NTSU_TEST_MPI_VERSION=9.9.9 "$NTSU" "${DOE[@]}" --out "$W/hs"
    expect_rc 2; err_is_error; out_empty
    err_has "rank 1 runs ntsu 9.9.9, rank 0 ntsu"
    # a rank whose own inputs are bad (a missing unit card on rank 1's host): named by rank 0
    mpi card -n 1 "$NTSU" "${DOE[@]}" --out "$W/hs" : -n 1 "$NTSU" "${DOE[@]}" --unit "$W/no_such.toml" --out "$W/hs"
    expect_rc 2; err_is_error; out_empty
    err_has "rank 1: " "no_such.toml"
    [ "$before" = "$(snapshot)" ] || fail "a refused job changed the work tree"
    ;;
  rank_failure)
    reference
    mpi failing -n 1 "$NTSU" "${DOE[@]}" --jobs 1 --out "$W/rf" : -n 1 env NTSU_TEST_MPI_FAIL_AFTER=2 "$NTSU" "${DOE[@]}" --jobs 1 --out "$W/rf"
    expect_rc 0
    grep -q "18 ok (19 computed, 0 reused" "$OUT_FILE" || fail "not 18 ok of 19: $(head -n 1 "$OUT_FILE")"
    grep -q "failed: test [0-9]*: rank 1: rank 1 failed (the test hook NTSU_TEST_MPI_FAIL_AFTER)" "$OUT_FILE" ||
      fail "the failed row does not name rank 1"
    # every other row is --jobs 1's
    python3 - "$W/ref/results.csv" "$W/rf/results.csv" <<'PY' || fail "the rows besides the failed one differ from --jobs 1's"
import sys
ref, got = ([l for l in open(f) if not l.startswith("#")] for f in sys.argv[1:3])
failed = [g for r, g in zip(ref, got) if r != g]
sys.exit(0 if len(ref) == len(got) == 20 and len(failed) == 1 and ",failed,rank 1: " in failed[0] else 1)
PY
    mpi rerun -n 2 "$NTSU" "${DOE[@]}" --jobs 1 --out "$W/rf"
    expect_rc 0
    grep -q "(1 computed, 18 reused" "$OUT_FILE" || fail "the rerun did not compute just the failed run: $(head -n 1 "$OUT_FILE")"
    cmp -s "$W/ref/results.csv" "$W/rf/results.csv" || fail "the completed results.csv differs from --jobs 1's"
    ;;
  sensitivity)
    SENS=(sensitivity --samples 16 --duration 1.2 --settle 0.4 --jobs 1)
    run one "${SENS[@]}" --out "$W/s1"
    expect_rc 0
    mpi np2 -n 2 "$NTSU" "${SENS[@]}" --out "$W/s2"
    expect_rc 0
    cmp -s "$W/s1/sensitivity.csv" "$W/s2/sensitivity.csv" || fail "sensitivity.csv differs from one rank's"
    diff <(grep -v wall_time_s "$W/s1/sensitivity.json") <(grep -v wall_time_s "$W/s2/sensitivity.json") >/dev/null ||
      fail "sensitivity.json differs from one rank's beyond wall_time_s"
    ;;
  other_commands)
    before=$(snapshot)
    mpi simulate -n 2 "$NTSU" simulate "${SHORT[@]}" --out "$W/sim"
    expect_rc 2
    err_has "only doe and"
    [ "$before" = "$(snapshot)" ] || fail "a refused simulate changed the work tree"
    mpi morris -n 2 "$NTSU" sensitivity --method morris --trajectories 2 "${SHORT[@]}" --out "$W/morris"
    expect_rc 2
    err_has "Morris screening runs in one process"
    [ "$before" = "$(snapshot)" ] || fail "a refused Morris screening changed the work tree"
    ;;
  *)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
finish
