#!/usr/bin/env bash
# ---------------------------------------------------------------------------
# cross-code-cone.sh: cone index of ntsu's DEM engine against LIGGGHTS-PUBLIC
# 3.8.0 on the UNBONDED peer bed, averaged over K packings (seeds) per engine.
#
#   scripts/cross-code-cone.sh [--report-only]
#
# Per packing k = 1..K (LIGGGHTS first, then ntsu, so that both sides grow
# together and partial results stay usable):
#   LIGGGHTS : scripts/liggghts/in.settle (insert/pack + settle to rest) with
#              seeds seed_ins/seed_pdd (k = 1: the decks' defaults, the peer
#              baseline's seeds; k > 1: the next primes after default + 1000 (k-1)),
#              bed_surface.py, then in.penetrate for a travel that takes the cone
#              base to MAX_DEPTH + 3 mm below the surface
#   ntsu     : NTSU cone --params PARAMS --seed (SEED0 + k - 1) --threads 1
#              --max-depth MAX_DEPTH --particles NPART
# Both beds: NPART spheres, r = 5 mm uniform on [0.95, 1.05] r, Hertz + history
# + epsd2-type rolling friction, 0.3 x 0.3 x 0.6 m steel box, 60 deg / 12.83 mm
# cone + shaft at 30 mm/s from 5 mm above the surface, dt = 5e-5 s.
#
# One convention for both engines (scripts/liggghts/cross_code.py):
#   surface  : mean over the 1 cm x 1 cm columns (outer 1 cm left out) of the
#              highest particle top max(z + r), on the settled bed
#   depth    : of the cone BASE below that surface (0 = cone just submerged;
#              ntsu's own convention; the peer LIGGGHTS tables use the APEX)
#   CI       : vertical force on the cone (tip only, not the shaft) / base area
#              pi (12.83 mm / 2)^2, window mean over +-2.5 mm of depth
# The report also gives LIGGGHTS with the apex datum, for the datum's effect.
#
# Environment (defaults in brackets):
#   K          packings per engine                                 [5]
#   MAX_DEPTH  deepest cone-base depth [mm]                        [60]
#   OUT        output folder (relative to the cwd)                 [crosscode]
#   NTSU       ntsu binary                                         [<repo>/build/studies/ntsu]
#   PARAMS     ntsu DEM parameter file                             [<repo>/field_data/dem/peer_unbonded.toml]
#   NPART      particles, both engines                             [15523, ntsu's default]
#   SEED0      ntsu seed of packing 1                              [1]
#   ENGINES    which engines to run: "liggghts ntsu", "ntsu", ...  [liggghts ntsu]
#   NICE       niceness of every run                               [10]
#   LIG_NSETTLE LIGGGHTS settling steps before the run-on to rest  [16000 (0.8 s; the
#              peer baseline used 30000, but its bed is at rest after about 0.75 s)]
# Every run is single-threaded (ntsu --threads 1, LIGGGHTS serial, and
# OMP_WAIT_POLICY=passive), one process at a time.
#
# Resumable: a packing whose results exist is skipped (ntsu: DIR/summary.json;
# LIGGGHTS: DIR/DONE); an interrupted ntsu run continues from its checkpoint
# (--resume), an interrupted LIGGGHTS run restarts its unfinished phase.
# The report is rewritten after every packing; --report-only only rewrites it.
#
# Output: OUT/cross_code.csv (per depth: mean, std and count per engine, their
# ratio and Welch t), OUT/cross_code.md (table, settled-bed facts per packing,
# provenance), OUT/packings.csv, OUT/ntsu/seedN/ (cone_index.csv, summary.json,
# run.log, time.txt), OUT/liggghts/packK/ (settle.log, pen.log, cone_force.txt,
# bed.txt, settled.dump.gz, time_*.txt), OUT/runs.log (commands and wall times).
#
# Exit status: 0 all K packings of every engine asked for exist; 1 usage or
# set-up error; 2 a run failed (the report still covers what finished).
# ---------------------------------------------------------------------------
set -euo pipefail

usage() { sed -n '2,/^# ----/{s/^# \{0,1\}//;/^----/d;p}' "${BASH_SOURCE[0]}"; }

REPORT_ONLY=0
for arg in "$@"; do
  case $arg in
    --report-only) REPORT_ONLY=1 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "error: unknown argument '$arg' (usage: $0 [--report-only])" >&2; exit 1 ;;
  esac
done

SCRIPT_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO_ROOT=$(cd "$SCRIPT_DIR/.." && pwd)
DECKS=$SCRIPT_DIR/liggghts

K=${K:-5}
MAX_DEPTH=${MAX_DEPTH:-60}
NTSU=${NTSU:-$REPO_ROOT/build/studies/ntsu}
PARAMS=${PARAMS:-$REPO_ROOT/field_data/dem/peer_unbonded.toml}
NPART=${NPART:-15523}
SEED0=${SEED0:-1}
ENGINES=${ENGINES:-liggghts ntsu}
NICE=${NICE:-10}
LIG_NSETTLE=${LIG_NSETTLE:-16000}
export OMP_WAIT_POLICY=passive OMP_NUM_THREADS=1
# Open MPI (LIGGGHTS is an MPI program, run here as a singleton) refuses root without these
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

for v in K NPART SEED0 NICE LIG_NSETTLE; do
  [[ ${!v} =~ ^[0-9]+$ ]] || { echo "error: $v must be a non-negative integer (got '${!v}')" >&2; exit 1; }
done
((K > 0)) || { echo "error: K must be positive" >&2; exit 1; }
[[ $MAX_DEPTH =~ ^[0-9]+([.][0-9]+)?$ ]] && awk -v d="$MAX_DEPTH" 'BEGIN { exit !(d > 0 && d <= 200) }' ||
  { echo "error: MAX_DEPTH must be a depth in mm in (0, 200] (got '$MAX_DEPTH')" >&2; exit 1; }
for e in $ENGINES; do
  [[ $e == ntsu || $e == liggghts ]] || { echo "error: ENGINES: unknown engine '$e' (ntsu, liggghts)" >&2; exit 1; }
done
want() { [[ " $ENGINES " == *" $1 "* ]]; }
[[ -f $PARAMS ]] || { echo "error: PARAMS file not found: $PARAMS" >&2; exit 1; }
if want ntsu && ((!REPORT_ONLY)); then
  [[ -x $NTSU ]] || { echo "error: ntsu binary not found at $NTSU (build it, or set NTSU=...)" >&2; exit 1; }
fi
if want liggghts && ((!REPORT_ONLY)) && ! command -v liggghts >/dev/null 2>&1; then
  echo "error: LIGGGHTS is not on PATH: install it with  apt-get install -y liggghts  (Debian 12)," \
    "or run ENGINES=ntsu" >&2
  exit 1
fi
command -v python3 >/dev/null 2>&1 || { echo "error: python3 is needed for the report" >&2; exit 1; }

mkdir -p "${OUT:-crosscode}"
OUT_DIR=$(cd "${OUT:-crosscode}" && pwd)
mkdir -p "$OUT_DIR/ntsu" "$OUT_DIR/liggghts"
RUNLOG=$OUT_DIR/runs.log
trap 'exit 130' INT
trap 'exit 143' TERM

log() { printf '[%s] %s\n' "$(date +%H:%M:%S)" "$*" | tee -a "$RUNLOG"; }
# wall seconds from a /usr/bin/time -v file
wall_of() { awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, t, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + t[i]; print s }' "$1" 2>/dev/null || true; }
# the first prime >= n
next_prime() { python3 -c 'import sys
n = int(sys.argv[1])
def p(m):
    if m < 2: return False
    i = 2
    while i * i <= m:
        if m % i == 0: return False
        i += 1
    return True
while not p(n): n += 1
print(n)' "$1"; }

# --- provenance ------------------------------------------------------------
NTSU_SHA=$( [[ -f $NTSU ]] && sha256sum "$NTSU" | cut -c1-16 || echo n/a)
NTSU_VERSION=$( [[ -x $NTSU ]] && "$NTSU" --version 2>/dev/null | head -1 || echo n/a)
LIG_VERSION=$(dpkg-query -W -f='${Version}' liggghts 2>/dev/null || echo n/a)
GIT_REV=$(git -C "$REPO_ROOT" rev-parse --short HEAD 2>/dev/null || echo n/a)
GIT_DIRTY=$(git -C "$REPO_ROOT" status --porcelain 2>/dev/null | grep -c . || true)
COMMAND="K=$K MAX_DEPTH=$MAX_DEPTH OUT=${OUT:-crosscode} NTSU=$NTSU NPART=$NPART SEED0=$SEED0 LIG_NSETTLE=$LIG_NSETTLE ENGINES='$ENGINES' $0 $*"
export K MAX_DEPTH NPART SEED0 PARAMS NTSU NTSU_SHA NTSU_VERSION LIG_VERSION GIT_REV GIT_DIRTY COMMAND OUT_DIR

# --- the report (after every packing) ----------------------------------------
report() {
  python3 "$DECKS/cross_code.py" "$OUT_DIR" || echo "warning: the report failed (see above)" >&2
}

# --- one LIGGGHTS packing ---------------------------------------------------
# geometry of the travel: gap 5 mm + cone height 11.111 mm + MAX_DEPTH + 3 mm
H_CONE=0.0111111
liggghts_packing() {
  local k=$1 dir=$OUT_DIR/liggghts/pack$1
  [[ -f $dir/DONE ]] && { log "LIGGGHTS packing $k: done already ($dir)"; return 0; }
  mkdir -p "$dir"
  local si sp
  if ((k == 1)); then si=122949829 sp=104395301; else
    si=$(next_prime $((122949829 + 1000 * (k - 1))))
    sp=$(next_prime $((104395301 + 1000 * (k - 1))))
  fi
  printf 'seed_ins %s\nseed_pdd %s\n' "$si" "$sp" >"$dir/seeds.txt"
  cp "$DECKS"/in.common "$DECKS"/in.settle "$DECKS"/in.penetrate "$dir"/
  python3 "$DECKS/make_cone_stl.py" "$dir" >/dev/null
  if [[ ! -f $dir/settled.ok ]]; then
    log "LIGGGHTS packing $k: settling (npart $NPART, seed_ins $si, seed_pdd $sp)"
    if ! (cd "$dir" && /usr/bin/time -v -o time_settle.txt nice -n "$NICE" liggghts -in in.settle \
      -var tag p$k -var npart "$NPART" -var seed_ins "$si" -var seed_pdd "$sp" -var nsettle "$LIG_NSETTLE" -var rest 1 \
      -log settle.log >settle.screen 2>&1); then
      echo "error: LIGGGHTS settling of packing $k failed; the end of $dir/settle.screen:" >&2
      tail -n 15 "$dir/settle.screen" >&2
      return 1
    fi
    local n
    n=$(awk '/^Loop time of/ { n = $12 } END { print n }' "$dir/settle.log")
    [[ $n == "$NPART" ]] || echo "warning: LIGGGHTS packing $k has $n atoms, not NPART=$NPART (insertion fell short?)" >&2
    touch "$dir/settled.ok"
    log "LIGGGHTS packing $k: settled in $(wall_of "$dir/time_settle.txt") s wall; $(grep -h '^BENCH-REST' "$dir/settle.log" | tail -1)"
  fi
  local zsurf count
  read -r zsurf count <<<"$(python3 "$DECKS/bed_surface.py" "$dir/settled_p$k.dump")"
  [[ -n ${zsurf:-} ]] || { echo "error: no bed surface from $dir/settled_p$k.dump" >&2; return 1; }
  printf '%s %s\n' "$zsurf" "$count" >"$dir/bed.txt"
  local npen
  npen=$(awk -v d="$MAX_DEPTH" -v h=$H_CONE 'BEGIN { printf "%d", (0.005 + h + (d + 3) * 1e-3) / (0.03 * 5e-5) + 0.999 }')
  log "LIGGGHTS packing $k: surface z = $zsurf m ($count particles); penetrating $npen steps"
  if ! (cd "$dir" && /usr/bin/time -v -o time_pen.txt nice -n "$NICE" liggghts -in in.penetrate \
    -var tag p$k -var restart_in "settled_p$k.restart" -var zsurf "$zsurf" -var npen "$npen" \
    -log pen.log >pen.screen 2>&1); then
    echo "error: LIGGGHTS penetration of packing $k failed; the end of $dir/pen.screen:" >&2
    tail -n 15 "$dir/pen.screen" >&2
    return 1
  fi
  mv "$dir/cone_force_p$k.txt" "$dir/cone_force.txt"
  gzip -f "$dir/settled_p$k.dump"
  mv "$dir/settled_p$k.dump.gz" "$dir/settled.dump.gz"
  rm -f "$dir/settled_p$k.restart" "$dir"/*.stl "$dir"/log.liggghts
  touch "$dir/DONE"
  log "LIGGGHTS packing $k: done; settle $(wall_of "$dir/time_settle.txt") s + penetration $(wall_of "$dir/time_pen.txt") s wall"
}

# --- one ntsu packing -------------------------------------------------------
ntsu_packing() {
  local k=$1 seed=$((SEED0 + $1 - 1))
  local dir=$OUT_DIR/ntsu/seed$seed
  [[ -f $dir/summary.json ]] && { log "ntsu seed $seed: done already ($dir)"; return 0; }
  mkdir -p "$dir"
  local -a cmd=("$NTSU" cone --params "$PARAMS" --particles "$NPART" --seed "$seed" --threads 1
    --max-depth "$MAX_DEPTH" --out "$dir")
  [[ -f $dir/checkpoint.json ]] && cmd+=(--resume)
  log "ntsu seed $seed: ${cmd[*]}"
  local tf=$dir/time.txt
  [[ -f $tf ]] && tf=$dir/time_resumed_$(date +%H%M%S).txt
  if ! /usr/bin/time -v -o "$tf" nice -n "$NICE" "${cmd[@]}" >>"$dir/run.log" 2>&1; then
    echo "error: ntsu seed $seed failed; the end of $dir/run.log:" >&2
    tail -n 15 "$dir/run.log" >&2
    return 1
  fi
  [[ -f $dir/summary.json ]] || { echo "error: ntsu seed $seed wrote no $dir/summary.json" >&2; return 1; }
  log "ntsu seed $seed: done in $(wall_of "$tf") s wall"
}

# --- run -----------------------------------------------------------------------
if ((REPORT_ONLY)); then report; exit 0; fi
log "cross-code cone: K=$K MAX_DEPTH=$MAX_DEPTH mm NPART=$NPART engines '$ENGINES'; output in $OUT_DIR"
log "ntsu $NTSU_VERSION (sha256 $NTSU_SHA, git $GIT_REV, $GIT_DIRTY changed files); LIGGGHTS package $LIG_VERSION"
failed=0
for ((k = 1; k <= K; k++)); do
  if want liggghts; then liggghts_packing "$k" || failed=1; report; fi
  if want ntsu; then ntsu_packing "$k" || failed=1; report; fi
done
((failed)) && exit 2
exit 0
