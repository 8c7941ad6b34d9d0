#!/usr/bin/env bash
# ---------------------------------------------------------------------------
# bench-dem-vs-liggghts.sh: ntsu's DEM engine against LIGGGHTS-PUBLIC 3.8.0 on
# the same unbonded cone-penetration bed, in one invocation on this machine.
#
#   scripts/bench-dem-vs-liggghts.sh [--quick]
#
# Both engines run the bed of shared/peers/liggghts (see scripts/liggghts/,
# whose decks mirror the peer decks): NPART spheres, r = 5 mm uniform on
# [0.95, 1.05] r, density 1898 kg/m3, Hertz + tangential history + epsd2
# rolling friction, 5 steel walls of a 0.3 x 0.3 x 0.6 m box, dt = 5e-5 s.
#   settling    : all particles inserted at once, NSETTLE steps timed
#   penetration : 60-deg 12.83 mm cone on a shaft at 0.03 m/s, starting 5 mm
#                 above the settled surface, NPEN steps timed
# The engines take turns, REPEATS rounds of (LIGGGHTS settling, LIGGGHTS
# penetration, ntsu settling and penetration on each thread count), so that
# the machine's drift falls on both alike. LIGGGHTS runs serially (and on 2
# MPI ranks with LIGGGHTS_NP2=1); ntsu runs `ntsu bench --dem ... --threads
# 1,2`. Every round's LIGGGHTS penetration starts from the bed the first round
# settled and brought to rest (later rounds time their settling only). The
# script prints a markdown table of particle-steps per second (LIGGGHTS:
# atoms * steps / "Loop time"): per phase, engine and thread count the best
# and the median over the rounds, the ratios of the bests and of the medians
# to LIGGGHTS serial, and ntsu's 1 -> 2 thread speed-up of the bests.
#
# Environment (defaults in brackets; --quick changes the marked ones):
#   NPART        particles                                   [15500]
#   NSETTLE      LIGGGHTS settling steps, timed              [30000; --quick 4000]
#   NPEN         penetration steps, timed (both engines)     [10000; --quick 2000]
#   NTSU_SETTLE  ntsu settling steps, timed                  [NSETTLE]
#   NTSU_THREADS ntsu thread counts                          [1,2]
#   REPEATS      rounds of both engines, interleaved, >= 1   [3]
#   NTSU         ntsu binary                                 [<repo>/build/studies/ntsu]
#   LIGGGHTS_NP2 1: also run LIGGGHTS with mpirun -np 2      [0]
#   OUT          output folder (relative to the cwd)         [bench-dem]
#   LOAD_MAX     wait for a 1-min load average below this    [0.5]
#   LOAD_WAIT    ... for at most this many seconds           [60]
#
# Output: OUT/bench_dem.json (every timed run with its round, the summary per
# phase, engine and thread count, date, versions, CPU, nproc and the load
# average before each timed run), OUT/liggghts_*_rN.log (raw LIGGGHTS logs),
# OUT/liggghts_cone_force_*.txt, OUT/ntsu_rN.log, OUT/ntsu_bench_rN.json.
#
# Exit status: 0 both engines ran; 1 usage error or a LIGGGHTS run failed;
# 3 the ntsu side failed or is missing (e.g. `bench --dem` not built yet);
# 4 LIGGGHTS is not installed (only the ntsu side ran).
#
# If the timed settling is short (the --quick default), the bed is still falling
# when the timer stops: both engines then let it come to rest untimed before
# the penetration (LIGGGHTS: run on until the mean kinetic energy per particle
# is below 5e-10 J, i.e. about 1 mm/s; see scripts/liggghts/in.settle).
# The two engines start settling from different fills (LIGGGHTS: random
# insert/pack in z = 0.001-0.55 m, at rest; ntsu: a jittered lattice with small
# random velocities), so a short settling figure compares different states; the
# default 30000 steps (1.5 s) take both beds from the fill to rest.
# ---------------------------------------------------------------------------
set -euo pipefail

usage() { sed -n '2,/^# ----/{s/^# \{0,1\}//;/^----/d;p}' "${BASH_SOURCE[0]}"; }

# --- command line --------------------------------------------------------
QUICK=0
for arg in "$@"; do
  case $arg in
    --quick) QUICK=1 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "error: unknown argument '$arg' (usage: $0 [--quick])" >&2; exit 1 ;;
  esac
done

# --- locations and parameters --------------------------------------------
SCRIPT_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO_ROOT=$(cd "$SCRIPT_DIR/.." && pwd)
DECKS=$SCRIPT_DIR/liggghts

if ((QUICK)); then def_settle=4000 def_pen=2000; else def_settle=30000 def_pen=10000; fi
NPART=${NPART:-15500}
NSETTLE=${NSETTLE:-$def_settle}
NPEN=${NPEN:-$def_pen}
NTSU_SETTLE=${NTSU_SETTLE:-$NSETTLE}
NTSU_THREADS=${NTSU_THREADS:-1,2}
NTSU=${NTSU:-$REPO_ROOT/build/studies/ntsu}
LIGGGHTS_NP2=${LIGGGHTS_NP2:-0}
LOAD_MAX=${LOAD_MAX:-0.5}
LOAD_WAIT=${LOAD_WAIT:-60}
REPEATS=${REPEATS:-3}

for v in NPART NSETTLE NPEN NTSU_SETTLE LOAD_WAIT REPEATS; do
  [[ ${!v} =~ ^[0-9]+$ ]] || { echo "error: $v must be a non-negative integer (got '${!v}')" >&2; exit 1; }
done
for v in NPART NSETTLE NPEN REPEATS; do
  ((${!v} > 0)) || { echo "error: $v must be positive" >&2; exit 1; }
done

mkdir -p "${OUT:-bench-dem}"
OUT_DIR=$(cd "${OUT:-bench-dem}" && pwd)

# scratch folder for the LIGGGHTS run (decks, meshes, restart, dumps)
WORK=$(mktemp -d "${TMPDIR:-/tmp}/bench-dem.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# one line per timed run, tab-separated, read by the report at the end:
# round phase engine procs steps particles wall_s load_before quiet log
RUNS=$WORK/runs.tsv
: >"$RUNS"

log() { printf '[%s] %s\n' "$(date +%H:%M:%S)" "$*"; }

# --- quiet machine -------------------------------------------------------
# Wait up to LOAD_WAIT s for the 1-minute load average to drop below LOAD_MAX.
# Sets LOAD_BEFORE (the last load read) and QUIET (true/false).
load1() { cut -d' ' -f1 /proc/loadavg; }
below() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(a < b) }'; }
wait_quiet() {
  local what=$1 waited=0
  LOAD_BEFORE=$(load1)
  while ! below "$LOAD_BEFORE" "$LOAD_MAX" && ((waited < LOAD_WAIT)); do
    ((waited == 0)) && log "load average $LOAD_BEFORE >= $LOAD_MAX: waiting up to ${LOAD_WAIT} s before $what"
    sleep 5
    waited=$((waited + 5))
    LOAD_BEFORE=$(load1)
  done
  if below "$LOAD_BEFORE" "$LOAD_MAX"; then
    QUIET=true
    log "load average $LOAD_BEFORE (waited ${waited} s); timing $what"
  else
    QUIET=false
    log "WARNING: load average still $LOAD_BEFORE after ${LOAD_WAIT} s: $what is timed on a busy machine"
  fi
}

# --- LIGGGHTS ------------------------------------------------------------
# "Loop time of T on P procs for S steps with N atoms" of the run between the
# BENCH-TIMED-BEGIN and BENCH-TIMED-END markers of a log: prints "T P S N".
parse_loop() {
  sed -n '/^BENCH-TIMED-BEGIN/,/^BENCH-TIMED-END/p' "$1" |
    awk '/^Loop time of/ { t = $4; p = $6; s = $9; n = $12 } END { if (t != "") print t, p, s, n }'
}

# run_liggghts ROUND NAME PHASE NP DECK [-var ...]: one timed LIGGGHTS run in
# WORK, log to OUT_DIR/liggghts_NAME_rROUND.log, result appended to RUNS.
run_liggghts() {
  local round=$1 name=$2 phase=$3 np=$4 deck=$5
  shift 5
  local logf=$OUT_DIR/liggghts_${name}_r$round.log screen=$OUT_DIR/liggghts_${name}_r$round.screen
  local -a cmd=(liggghts)
  ((np > 1)) && cmd=(mpirun --allow-run-as-root -np "$np" --bind-to core liggghts)
  wait_quiet "LIGGGHTS $name ($np proc, round $round)"
  if ! (cd "$WORK" && "${cmd[@]}" -in "$deck" -log "$logf" "$@" >"$screen" 2>&1); then
    echo "error: LIGGGHTS $name failed; the end of its output ($screen):" >&2
    tail -n 15 "$screen" >&2
    return 1
  fi
  local t p s n
  read -r t p s n <<<"$(parse_loop "$logf")" || true
  if [[ -z ${n:-} ]]; then
    echo "error: no 'Loop time' line between the BENCH-TIMED markers of $logf" >&2
    return 1
  fi
  log "LIGGGHTS $name, round $round: Loop time $t s on $p procs for $s steps with $n atoms"
  ((n == NPART)) || echo "warning: LIGGGHTS $name ran with $n atoms, not NPART=$NPART (insertion fell short?)" >&2
  printf '%s\t%s\tLIGGGHTS\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' \
    "$round" "$phase" "$p" "$s" "$n" "$t" "$LOAD_BEFORE" "$QUIET" "$(basename "$logf")" >>"$RUNS"
}

# One round of LIGGGHTS: settling (serial, then optionally 2 ranks), then the
# penetration (serial, then optionally 2 ranks) from the bed that the first
# round settled and brought to rest (its surface found once, in round 1).
liggghts_round() {
  local round=$1 rest=0
  if ((round == 1)); then
    cp "$DECKS"/in.common "$DECKS"/in.settle "$DECKS"/in.penetrate "$WORK"/ || return 1
    python3 "$DECKS/make_cone_stl.py" "$WORK" >"$OUT_DIR/cone_mesh.txt" || return 1
    rest=1
  fi
  # round 1 writes settled_serial.*, the bed every penetration starts from
  local tag=serial
  ((round == 1)) || tag=serial_r$round
  run_liggghts "$round" settle_serial settling 1 in.settle \
    -var tag "$tag" -var npart "$NPART" -var nsettle "$NSETTLE" -var rest "$rest" || return 1
  ((round == 1)) && { grep -h '^BENCH-REST' "$OUT_DIR/liggghts_settle_serial_r1.log" | sed 's/^/    /' || true; }
  if ((LIGGGHTS_NP2)); then
    run_liggghts "$round" settle_np2 settling 2 in.settle \
      -var tag "np2_r$round" -var npart "$NPART" -var nsettle "$NSETTLE" -var rest 0 || return 1
  fi

  if ((round == 1)); then
    local zsurf="" count=""
    read -r zsurf count <<<"$(python3 "$DECKS/bed_surface.py" "$WORK/settled_serial.dump")" || true
    [[ -n $zsurf ]] || { echo "error: no bed surface from $WORK/settled_serial.dump" >&2; return 1; }
    log "settled bed: $count particles, surface z = $zsurf m; the cone apex starts 5 mm above it"
    ZSURF=$zsurf
  fi

  local -a pen=(-var restart_in settled_serial.restart -var zsurf "$ZSURF" -var npen "$NPEN")
  run_liggghts "$round" pen_serial penetration 1 in.penetrate -var tag serial "${pen[@]}" || return 1
  cp "$WORK/cone_force_serial.txt" "$OUT_DIR/liggghts_cone_force_serial_r$round.txt"
  if ((LIGGGHTS_NP2)); then
    run_liggghts "$round" pen_np2 penetration 2 in.penetrate -var tag np2 "${pen[@]}" || return 1
    cp "$WORK/cone_force_np2.txt" "$OUT_DIR/liggghts_cone_force_np2_r$round.txt"
  fi
}

# --- ntsu ----------------------------------------------------------------
# One round of `ntsu bench --dem` (both phases, each thread count): its rows
# appended to RUNS. Sets NTSU_STATUS ("ok" or why not).
ntsu_round() {
  local round=$1
  if [[ ! -x $NTSU ]]; then
    NTSU_STATUS="ntsu binary not found at $NTSU (build it, or set NTSU=...)"
    return 1
  fi
  local json=$OUT_DIR/ntsu_bench_r$round.json logf=$OUT_DIR/ntsu_r$round.log
  local -a cmd=("$NTSU" bench --dem --particles "$NPART" --settle-steps "$NTSU_SETTLE"
    --pen-steps "$NPEN" --threads "$NTSU_THREADS" --json "$json")
  rm -f "$json"
  wait_quiet "ntsu bench --dem (threads $NTSU_THREADS, round $round)"
  log "running: ${cmd[*]}"
  local rc=0
  "${cmd[@]}" 2>&1 | tee "$logf" || rc=${PIPESTATUS[0]}
  if ((rc != 0)); then
    # ntsu's own error message, on one line (it may continue on indented lines)
    local why
    why=$(awk '/error/ { e = 1 } e && (/error/ || /^[[:space:]]/) { sub(/^[[:space:]]+/, ""); printf "%s ", $0 }' \
      "$logf" | cut -c1-400)
    if grep -qiE 'arguments? (was|were) not expected' "$logf"; then
      NTSU_STATUS="this ntsu build has no 'bench --dem' yet (CLI error, exit $rc; see $logf)"
    elif grep -q -- "--help' for more" "$logf" || grep -q "^Run '.*--help'" "$logf"; then
      NTSU_STATUS="ntsu rejected the command line (exit $rc): ${why:-see $logf}"
    else
      NTSU_STATUS="ntsu bench --dem failed (exit $rc): ${why:-see $logf}"
    fi
    return 1
  fi
  if [[ ! -s $json ]]; then
    NTSU_STATUS="ntsu bench --dem exited 0 but wrote no $json"
    return 1
  fi
  python3 - "$json" "$round" "$LOAD_BEFORE" "$QUIET" "$(basename "$logf")" >>"$RUNS" <<'PY' || {
import json, sys
path, rnd, load, quiet, logname = sys.argv[1:]
nj = json.load(open(path))
for ph in nj.get("phases", []):
    wall = ph.get("wall_s")
    if not wall:
        continue
    print("\t".join(str(x) for x in (rnd, ph["phase"], "ntsu", int(ph["threads"]), int(ph["steps"]),
                                      int(nj.get("particles", 0)), wall, load, quiet, logname)))
PY
    NTSU_STATUS="could not read $json"
    return 1
  }
  NTSU_VERSION_JSON=$json
  NTSU_STATUS=ok
}

# --- run everything --------------------------------------------------------
log "ntsu DEM vs LIGGGHTS: NPART=$NPART NSETTLE=$NSETTLE NPEN=$NPEN NTSU_SETTLE=$NTSU_SETTLE (quick=$QUICK); output in $OUT_DIR"
if ((NSETTLE < 20000 || NTSU_SETTLE < 20000)); then
  log "note: fewer than 20000 settling steps (1 s) time mostly the free fall of the inserted cloud, not a settling bed"
fi
DATE=$(date -Is)
CPU_MODEL=$(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//' || true)
NPROC=$(nproc)

LIG_STATUS=ok LIG_BANNER="" ZSURF=""
if ! command -v liggghts >/dev/null 2>&1; then
  LIG_STATUS="not installed"
  echo "LIGGGHTS is not on PATH: install it with  apt-get install -y liggghts  (Debian/Ubuntu;" \
    "pulls in openmpi-bin). Running only the ntsu side." >&2
else
  # (in WORK with -log none: LIGGGHTS would otherwise leave log.liggghts in the cwd)
  LIG_BANNER=$(cd "$WORK" || exit; liggghts -log none -h </dev/null 2>/dev/null | grep -m1 '^LIGGGHTS') || true
  log "$LIG_BANNER"
  if ((LIGGGHTS_NP2)) && ! command -v mpirun >/dev/null 2>&1; then
    echo "warning: LIGGGHTS_NP2=1 but mpirun is not on PATH (apt-get install -y openmpi-bin): serial only" >&2
    LIGGGHTS_NP2=0
  fi
fi

# The rounds: LIGGGHTS, ntsu, LIGGGHTS, ntsu, ... An engine that fails is
# not run again; the other goes on.
NTSU_STATUS=""
for ((round = 1; round <= REPEATS; round++)); do
  log "round $round of $REPEATS"
  if [[ $LIG_STATUS == ok ]]; then
    liggghts_round "$round" || LIG_STATUS="failed in round $round (see the logs in $OUT_DIR)"
  fi
  if [[ -z $NTSU_STATUS || $NTSU_STATUS == ok ]]; then
    ntsu_round "$round" || echo "ntsu side: $NTSU_STATUS" >&2
  fi
done

# --- report: markdown table on stdout, JSON file -------------------------
NTSU_VERSION_JSON=${NTSU_VERSION_JSON:-}
export DATE CPU_MODEL NPROC LIG_BANNER LIG_STATUS NTSU_STATUS NTSU_VERSION_JSON ZSURF
export NPART NSETTLE NPEN NTSU_SETTLE NTSU QUICK OUT_DIR RUNS REPEATS
python3 - <<'PY'
import json, os, statistics

env = os.environ
out_dir = env["OUT_DIR"]
runs = []
with open(env["RUNS"]) as f:
    for line in f:
        rnd, phase, engine, procs, steps, n, wall, load, quiet, logname = line.rstrip("\n").split("\t")
        steps, n, wall = int(steps), int(n), float(wall)
        runs.append(dict(round=int(rnd), phase=phase, engine=engine, threads=int(procs), steps=steps,
                         particles=n, wall_s=wall,
                         particle_steps_per_s=n * steps / wall if wall > 0 else None,
                         load_before=float(load) if load else None, quiet=quiet == "true", log=logname))

ntsu_version = None
if env["NTSU_VERSION_JSON"]:
    with open(env["NTSU_VERSION_JSON"]) as f:
        ntsu_version = json.load(f).get("ntsu_version")

# one row per phase, engine and thread count: best and median over the rounds
order = {"settling": 0, "penetration": 1}
groups = {}
for r in runs:
    if r["particle_steps_per_s"]:
        groups.setdefault((r["phase"], r["engine"], r["threads"]), []).append(r)
rows = []
for (phase, engine, threads), rs in groups.items():
    rates = [r["particle_steps_per_s"] for r in rs]
    rows.append(dict(phase=phase, engine=engine, threads=threads, runs=len(rs),
                     steps=rs[0]["steps"], particles=rs[0]["particles"],
                     best=max(rates), median=statistics.median(rates), worst=min(rates),
                     busy_runs=sum(not r["quiet"] for r in rs)))
rows.sort(key=lambda r: (order.get(r["phase"], 9), r["engine"] != "LIGGGHTS", r["threads"]))
ref = {r["phase"]: r for r in rows if r["engine"] == "LIGGGHTS" and r["threads"] == 1}
for r in rows:
    base = ref.get(r["phase"])
    r["best_over_liggghts_serial_best"] = r["best"] / base["best"] if base else None
    r["median_over_liggghts_serial_median"] = r["median"] / base["median"] if base else None

def speedup(engine):
    res = {}
    for phase in order:
        by_t = {r["threads"]: r["best"] for r in rows if r["engine"] == engine and r["phase"] == phase}
        if by_t.get(1) and by_t.get(2):
            res[phase] = by_t[2] / by_t[1]
    return res

def fmt(x, spec):
    return "n/a" if x is None else format(x, spec)

print()
print("Particle-steps per second over %s interleaved rounds (best, median):" % env["REPEATS"])
print()
print("| phase | engine | threads/procs | steps | particles | runs | best | median | best / LIGGGHTS serial best | median / LIGGGHTS serial median |")
print("|---|---|---|---|---|---|---|---|---|---|")
if not rows:
    print("| (no timed run finished) | | | | | | | | | |")
for r in rows:
    runs_txt = "%d" % r["runs"] + (" (%d busy)" % r["busy_runs"] if r["busy_runs"] else "")
    print("| %s | %s | %d | %d | %d | %s | %s | %s | %s | %s |" % (
        r["phase"], r["engine"], r["threads"], r["steps"], r["particles"], runs_txt,
        fmt(r["best"], ".3e"), fmt(r["median"], ".3e"),
        fmt(r["best_over_liggghts_serial_best"], ".3g"),
        fmt(r["median_over_liggghts_serial_median"], ".3g")))
print()
su_ntsu, su_lig = speedup("ntsu"), speedup("LIGGGHTS")
for phase in order:
    line = "ntsu 1 -> 2 thread speed-up (bests), %s: %s" % (phase, fmt(su_ntsu.get(phase), ".2f"))
    if phase in su_lig:
        line += " (LIGGGHTS 1 -> 2 procs: %.2f)" % su_lig[phase]
    print(line)
if env["LIG_STATUS"] != "ok":
    print("LIGGGHTS: " + env["LIG_STATUS"])
if env["NTSU_STATUS"] != "ok":
    print("ntsu: " + env["NTSU_STATUS"])

report = dict(
    date=env["DATE"], cpu_model=env["CPU_MODEL"], nproc=int(env["NPROC"]),
    liggghts_version=env["LIG_BANNER"] or None, liggghts_status=env["LIG_STATUS"],
    ntsu_version=ntsu_version, ntsu_binary=env["NTSU"], ntsu_status=env["NTSU_STATUS"],
    parameters=dict(particles=int(env["NPART"]), liggghts_settle_steps=int(env["NSETTLE"]),
                    ntsu_settle_steps=int(env["NTSU_SETTLE"]), pen_steps=int(env["NPEN"]),
                    repeats=int(env["REPEATS"]), dt_s=5e-5, quick=env["QUICK"] == "1"),
    liggghts_bed_surface_m=float(env["ZSURF"]) if env["ZSURF"] else None,
    summary=rows, runs=runs, ntsu_speedup_1_to_2_best=su_ntsu, liggghts_speedup_1_to_2_best=su_lig)
path = os.path.join(out_dir, "bench_dem.json")
tmp = path + ".tmp"
with open(tmp, "w") as f:
    json.dump(report, f, indent=2)
    f.write("\n")
os.replace(tmp, path)
print("\nwrote %s" % path)
PY

# --- exit status -----------------------------------------------------------
[[ $NTSU_STATUS == ok ]] || exit 3
[[ $LIG_STATUS == "not installed" ]] && exit 4
[[ $LIG_STATUS == ok ]] || exit 1
exit 0
