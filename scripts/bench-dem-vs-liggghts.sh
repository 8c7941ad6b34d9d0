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
# LIGGGHTS runs serially (and on 2 MPI ranks with LIGGGHTS_NP2=1); ntsu runs
# `ntsu bench --dem ... --threads 1,2`. The script prints a markdown table of
# particle-steps per second (LIGGGHTS: atoms * steps / "Loop time") with the
# ratio to LIGGGHTS serial of the same phase, and ntsu's 1 -> 2 thread speed-up.
#
# Environment (defaults in brackets; --quick changes the marked ones):
#   NPART        particles                                   [15500]
#   NSETTLE      LIGGGHTS settling steps, timed              [30000; --quick 4000]
#   NPEN         penetration steps, timed (both engines)     [10000; --quick 2000]
#   NTSU_SETTLE  ntsu settling steps, timed                  [NSETTLE]
#   NTSU_THREADS ntsu thread counts                          [1,2]
#   NTSU         ntsu binary                                 [<repo>/build/studies/ntsu]
#   LIGGGHTS_NP2 1: also run LIGGGHTS with mpirun -np 2      [0]
#   OUT          output folder (relative to the cwd)         [bench-dem]
#   LOAD_MAX     wait for a 1-min load average below this    [0.5]
#   LOAD_WAIT    ... for at most this many seconds           [60]
#
# Output: OUT/bench_dem.json (all numbers plus date, versions, CPU, nproc and
# the load average before each timed run), OUT/liggghts_*.log (raw LIGGGHTS
# logs), OUT/liggghts_cone_force_*.txt, OUT/ntsu.log, OUT/ntsu_bench.json.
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

for v in NPART NSETTLE NPEN NTSU_SETTLE LOAD_WAIT; do
  [[ ${!v} =~ ^[0-9]+$ ]] || { echo "error: $v must be a non-negative integer (got '${!v}')" >&2; exit 1; }
done
for v in NPART NSETTLE NPEN; do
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
# phase engine procs steps particles wall_s load_before quiet log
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

# run_liggghts NAME PHASE NP DECK [-var ...]: one timed LIGGGHTS run in WORK,
# log to OUT_DIR/liggghts_NAME.log, result appended to RUNS.
run_liggghts() {
  local name=$1 phase=$2 np=$3 deck=$4
  shift 4
  local logf=$OUT_DIR/liggghts_$name.log screen=$OUT_DIR/liggghts_$name.screen
  local -a cmd=(liggghts)
  ((np > 1)) && cmd=(mpirun --allow-run-as-root -np "$np" --bind-to core liggghts)
  wait_quiet "LIGGGHTS $name ($np proc)"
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
  log "LIGGGHTS $name: Loop time $t s on $p procs for $s steps with $n atoms"
  ((n == NPART)) || echo "warning: LIGGGHTS $name ran with $n atoms, not NPART=$NPART (insertion fell short?)" >&2
  printf '%s\tLIGGGHTS\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' \
    "$phase" "$p" "$s" "$n" "$t" "$LOAD_BEFORE" "$QUIET" "$(basename "$logf")" >>"$RUNS"
}

# Settling (serial, then optionally 2 ranks), the bed surface, penetration
# from the serially settled bed (serial, then optionally 2 ranks).
liggghts_side() {
  cp "$DECKS"/in.common "$DECKS"/in.settle "$DECKS"/in.penetrate "$WORK"/ || return 1
  python3 "$DECKS/make_cone_stl.py" "$WORK" >"$OUT_DIR/cone_mesh.txt" || return 1

  run_liggghts settle_serial settling 1 in.settle \
    -var tag serial -var npart "$NPART" -var nsettle "$NSETTLE" -var rest 1 || return 1
  grep -h '^BENCH-REST' "$OUT_DIR/liggghts_settle_serial.log" | sed 's/^/    /' || true
  if ((LIGGGHTS_NP2)); then
    run_liggghts settle_np2 settling 2 in.settle \
      -var tag np2 -var npart "$NPART" -var nsettle "$NSETTLE" -var rest 0 || return 1
  fi

  local zsurf="" count=""
  read -r zsurf count <<<"$(python3 "$DECKS/bed_surface.py" "$WORK/settled_serial.dump")" || true
  [[ -n $zsurf ]] || { echo "error: no bed surface from $WORK/settled_serial.dump" >&2; return 1; }
  log "settled bed: $count particles, surface z = $zsurf m; the cone apex starts 5 mm above it"
  ZSURF=$zsurf

  local -a pen=(-var restart_in settled_serial.restart -var zsurf "$zsurf" -var npen "$NPEN")
  run_liggghts pen_serial penetration 1 in.penetrate -var tag serial "${pen[@]}" || return 1
  cp "$WORK/cone_force_serial.txt" "$OUT_DIR/liggghts_cone_force_serial.txt"
  if ((LIGGGHTS_NP2)); then
    run_liggghts pen_np2 penetration 2 in.penetrate -var tag np2 "${pen[@]}" || return 1
    cp "$WORK/cone_force_np2.txt" "$OUT_DIR/liggghts_cone_force_np2.txt"
  fi
}

# --- ntsu ----------------------------------------------------------------
# Sets NTSU_STATUS ("ok" or why not) and NTSU_LOAD/NTSU_QUIET.
ntsu_side() {
  NTSU_LOAD="" NTSU_QUIET=""
  if [[ ! -x $NTSU ]]; then
    NTSU_STATUS="ntsu binary not found at $NTSU (build it, or set NTSU=...)"
    return 1
  fi
  local -a cmd=("$NTSU" bench --dem --particles "$NPART" --settle-steps "$NTSU_SETTLE"
    --pen-steps "$NPEN" --threads "$NTSU_THREADS" --json "$OUT_DIR/ntsu_bench.json")
  rm -f "$OUT_DIR/ntsu_bench.json"
  wait_quiet "ntsu bench --dem (threads $NTSU_THREADS)"
  NTSU_LOAD=$LOAD_BEFORE NTSU_QUIET=$QUIET
  log "running: ${cmd[*]}"
  local rc=0
  "${cmd[@]}" 2>&1 | tee "$OUT_DIR/ntsu.log" || rc=${PIPESTATUS[0]}
  if ((rc != 0)); then
    # ntsu's own error message, on one line (it may continue on indented lines)
    local why
    why=$(awk '/error/ { e = 1 } e && (/error/ || /^[[:space:]]/) { sub(/^[[:space:]]+/, ""); printf "%s ", $0 }' \
      "$OUT_DIR/ntsu.log" | cut -c1-400)
    if grep -qiE 'arguments? (was|were) not expected' "$OUT_DIR/ntsu.log"; then
      NTSU_STATUS="this ntsu build has no 'bench --dem' yet (CLI error, exit $rc; see $OUT_DIR/ntsu.log)"
    elif grep -q -- "--help' for more" "$OUT_DIR/ntsu.log" || grep -q "^Run '.*--help'" "$OUT_DIR/ntsu.log"; then
      NTSU_STATUS="ntsu rejected the command line (exit $rc): ${why:-see $OUT_DIR/ntsu.log}"
    else
      NTSU_STATUS="ntsu bench --dem failed (exit $rc): ${why:-see $OUT_DIR/ntsu.log}"
    fi
    return 1
  fi
  if [[ ! -s $OUT_DIR/ntsu_bench.json ]]; then
    NTSU_STATUS="ntsu bench --dem exited 0 but wrote no $OUT_DIR/ntsu_bench.json"
    return 1
  fi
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
  liggghts_side || LIG_STATUS="failed (see the logs in $OUT_DIR)"
fi

NTSU_STATUS=""
ntsu_side || true
[[ $NTSU_STATUS == ok ]] || echo "ntsu side: $NTSU_STATUS" >&2

# --- report: markdown table on stdout, JSON file -------------------------
export DATE CPU_MODEL NPROC LIG_BANNER LIG_STATUS NTSU_STATUS NTSU_LOAD NTSU_QUIET ZSURF
export NPART NSETTLE NPEN NTSU_SETTLE NTSU QUICK OUT_DIR RUNS
python3 - <<'PY'
import json, os

env = os.environ
out_dir = env["OUT_DIR"]
rows = []
with open(env["RUNS"]) as f:
    for line in f:
        phase, engine, procs, steps, n, wall, load, quiet, logname = line.rstrip("\n").split("\t")
        steps, n, wall = int(steps), int(n), float(wall)
        rows.append(dict(phase=phase, engine=engine, threads=int(procs), steps=steps, particles=n,
                         wall_s=wall, particle_steps_per_s=n * steps / wall if wall > 0 else None,
                         load_before=float(load), quiet=quiet == "true", log=logname))

ntsu_version = None
if env["NTSU_STATUS"] == "ok":
    with open(os.path.join(out_dir, "ntsu_bench.json")) as f:
        nj = json.load(f)
    ntsu_version = nj.get("ntsu_version")
    for ph in nj.get("phases", []):
        pss = ph.get("particle_steps_per_s")
        if pss is None and ph.get("wall_s"):
            pss = nj["particles"] * ph["steps"] / ph["wall_s"]
        rows.append(dict(phase=ph["phase"], engine="ntsu", threads=int(ph["threads"]),
                         steps=int(ph["steps"]), particles=int(nj.get("particles", 0)),
                         wall_s=ph.get("wall_s"), particle_steps_per_s=pss,
                         load_before=float(env["NTSU_LOAD"]) if env["NTSU_LOAD"] else None,
                         quiet=env["NTSU_QUIET"] == "true", log="ntsu.log"))

order = {"settling": 0, "penetration": 1}
rows.sort(key=lambda r: (order.get(r["phase"], 9), r["engine"] != "LIGGGHTS", r["threads"]))
ref = {r["phase"]: r["particle_steps_per_s"] for r in rows
       if r["engine"] == "LIGGGHTS" and r["threads"] == 1}
for r in rows:
    base = ref.get(r["phase"])
    r["ratio_to_liggghts_serial"] = (r["particle_steps_per_s"] / base
                                     if base and r["particle_steps_per_s"] else None)

def speedup(engine):
    res = {}
    for phase in order:
        by_t = {r["threads"]: r["particle_steps_per_s"] for r in rows
                if r["engine"] == engine and r["phase"] == phase}
        if by_t.get(1) and by_t.get(2):
            res[phase] = by_t[2] / by_t[1]
    return res

def fmt(x, spec):
    return "n/a" if x is None else format(x, spec)

print()
print("| phase | engine | threads/procs | steps | particles | particle-steps/s | ratio to LIGGGHTS serial | load before |")
print("|---|---|---|---|---|---|---|---|")
if not rows:
    print("| (no timed run finished) | | | | | | | |")
for r in rows:
    load = fmt(r["load_before"], ".2f") + ("" if r["quiet"] else " (busy)")
    print("| %s | %s | %d | %d | %d | %s | %s | %s |" % (
        r["phase"], r["engine"], r["threads"], r["steps"], r["particles"],
        fmt(r["particle_steps_per_s"], ".3e"), fmt(r["ratio_to_liggghts_serial"], ".3g"), load))
print()
su_ntsu, su_lig = speedup("ntsu"), speedup("LIGGGHTS")
for phase in order:
    line = "ntsu 1 -> 2 thread speed-up, %s: %s" % (phase, fmt(su_ntsu.get(phase), ".2f"))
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
                    dt_s=5e-5, quick=env["QUICK"] == "1"),
    liggghts_bed_surface_m=float(env["ZSURF"]) if env["ZSURF"] else None,
    results=rows, ntsu_speedup_1_to_2=su_ntsu, liggghts_speedup_1_to_2=su_lig)
path = os.path.join(out_dir, "bench_dem.json")
with open(path, "w") as f:
    json.dump(report, f, indent=2)
    f.write("\n")
print("\nwrote %s" % path)
PY

# --- exit status -----------------------------------------------------------
[[ $NTSU_STATUS == ok ]] || exit 3
[[ $LIG_STATUS == "not installed" ]] && exit 4
[[ $LIG_STATUS == ok ]] || exit 1
exit 0
