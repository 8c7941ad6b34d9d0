#!/usr/bin/env bash
# The full DEM mode at the study's centre point (1.94 m/s, SSC 6 N/mm, calibrated bed, 2.5 s), beside
# the surrogate's run of the same settings: the README's DEM-mode comparison. Resumable: run it
# again after an interruption (Ctrl-C, SIGTERM or a kill) and it continues the bed or the run from
# its last checkpoint.
#
#   scripts/dem-centre-point.sh                 # OUT=dem-centre, THREADS=2, NTSU=build/studies/ntsu
#   OUT=/data/dem THREADS=2 scripts/dem-centre-point.sh
#
# Writes OUT/calibrated.bed (the study's 3000 x 600 x 210 mm bin, about 30 MB), OUT/dem/ and
# OUT/surrogate/ (timeseries.csv, events.csv, summary.json each).
set -euo pipefail
NTSU=${NTSU:-build/studies/ntsu}
OUT=${OUT:-dem-centre}
THREADS=${THREADS:-2}
BED=${BED:-$OUT/calibrated.bed}
# the engine's threads sleep while they wait, so that other work on the machine does not starve them
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$OUT"
if [ ! -s "$BED" ]; then
  resume=()
  [ -e "$BED.checkpoint.bin" ] && resume=(--resume)
  "$NTSU" bed --set calibrated --threads "$THREADS" --out "$BED" "${resume[@]}"
fi
resume=()
[ -e "$OUT/dem/checkpoint.bin" ] && resume=(--resume)
"$NTSU" simulate --soil-model dem --bed "$BED" --set calibrated --threads "$THREADS" --out "$OUT/dem" "${resume[@]}"
"$NTSU" simulate --out "$OUT/surrogate"
