#!/usr/bin/env bash
# Issue 11, item 1: the surrogate's force laws from tool tests in each soil set's bed
# (`ntsu calibrate --forces`), the report of each set kept in field_data/dem/forces/SET/ with the
# fitted card beside it (field_data/dem/forces/SET/loam_ci0NN.toml). Resumable: every bed resumes
# from its checkpoint and every finished tool test is kept (field_data/dem/forces/SET/tests/*.json),
# so the same command continues after an interruption or a kill, on this machine or, since the
# beds are deterministic, on another (the beds go to OUT/beds/).
#
#   scripts/dem-force-laws.sh                      # the three sets, OUT=dem-forces, THREADS=2
#   SETS=calibrated SPEEDS=1.94 scripts/dem-force-laws.sh
#
# The tool-test bed is 800 x 400 x 120 mm of the set (seed 1, at the set's calibrated bond scale,
# field_data/dem/bond_scales.toml): wide enough for the gauge wheels' 85 mm to the walls, deep
# enough for 60 mm of soil under the deepest opener test; the moving patch tiles it along the travel.
set -euo pipefail
cd "$(dirname "$0")/.."
NTSU=${NTSU:-build/studies/ntsu}
OUT=${OUT:-dem-forces}
THREADS=${THREADS:-2}
SETS=${SETS:-calibrated scaled_1 scaled_2}
DEPTHS=${DEPTHS:-10,25,40,55,70}
SPEEDS=${SPEEDS:-1.39,1.94,2.5}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$OUT/beds"
for set in $SETS; do
  case $set in
    scaled_1) card=loam_ci012 ;; calibrated) card=loam_ci018 ;; scaled_2) card=loam_ci025 ;;
    *) echo "unknown set $set" >&2; exit 2 ;;
  esac
  bed=$OUT/beds/$set.bed
  if [ ! -s "$bed" ]; then
    resume=()
    [ -e "$bed.checkpoint.bin" ] && resume=(--resume)
    "$NTSU" bed --set "$set" --length 0.8 --width 0.4 --height 0.12 --seed 1 --threads "$THREADS" --out "$bed" "${resume[@]}"
  fi
  "$NTSU" calibrate --forces --set "$set" --bed "$bed" --depths "$DEPTHS" --speeds "$SPEEDS" --threads "$THREADS" \
    --base-card "field_data/soils/$card.toml" --report "field_data/dem/forces/$set" --out "field_data/dem/forces/$set/$card.toml"
done
