#!/usr/bin/env bash
# The DEM-mode reference table (issue 11): the full DEM mode on runs of the study's design, each at
# full length, then one table of them for `ntsu validate --against dem --results`. Hours per run on
# 2 cores; resumable: run it again after an interruption (Ctrl-C, SIGTERM or a kill) and it goes on
# with the bed or the run it was making, from its last checkpoint, and skips finished runs.
#
#   scripts/dem-reference-table.sh                  # TESTS="1 16 17 19", OUT=dem-table, THREADS=2
#   TESTS="1" OUT=/data/dem scripts/dem-reference-table.sh
#   KEEP=field_data/reference/dem_mode_results.csv TESTS="19 17" scripts/dem-reference-table.sh
#
# KEEP: an earlier table whose rows are kept for the tests not run here (dem_mode_table.py --keep),
# so that the shipped table grows by the new runs.
#
# TESTS are test numbers of field_data/reference/doe_design_paper.csv. The bed of a run's cone-index
# level is its soil set's (0.12 scaled_1, 0.18 calibrated, 0.25 scaled_2): OUT/beds/SET.bed, made
# once (`ntsu bed --set SET`, the study's 3 m bin, about 30 MB). Runs go to OUT/runs/test-N; the table
# to OUT/dem_mode_results.csv (scripts/dem_mode_table.py), rewritten after every finished run.
#
# UNIT: the unit card of every run, default field_data/units/reference_unit.toml, the reference unit
# as assumed (frame 84 kg), which every row of the shipped table was run with; the built-in default
# unit is the calibrated one (field_data/calibrated/unit.toml, the frame mass that ntsu fit found).
# Compare the surrogate with the table on the same unit: `ntsu validate --against dem --results
# TABLE --unit field_data/units/reference_unit.toml`.
set -euo pipefail
cd "$(dirname "$0")/.."
NTSU=${NTSU:-build/studies/ntsu}
OUT=${OUT:-dem-table}
THREADS=${THREADS:-2}
TESTS=${TESTS:-"1 16 17 19"}
UNIT=${UNIT:-field_data/units/reference_unit.toml}
DESIGN=field_data/reference/doe_design_paper.csv
# the engine's threads sleep while they wait, so that other work on the machine does not starve them
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$OUT/beds" "$OUT/runs"
finished=()
for t in $TESTS; do
  row=$(awk -F, -v t="$t" '!/^#/ && $1 == t {print $2, $3, $4}' "$DESIGN")
  [ -n "$row" ] || { echo "dem-reference-table.sh: test $t is not in $DESIGN" >&2; exit 2; }
  read -r v ssc ci <<<"$row"
  case "$ci" in
    0.12) set=scaled_1 ;; 0.18) set=calibrated ;; 0.25) set=scaled_2 ;;
    *) echo "dem-reference-table.sh: test $t: cone index $ci is no level of a soil set" >&2; exit 2 ;;
  esac
  bed=$OUT/beds/$set.bed
  if [ ! -s "$bed" ]; then
    resume=()
    [ -e "$bed.checkpoint.bin" ] && resume=(--resume)
    "$NTSU" bed --set "$set" --threads "$THREADS" --out "$bed" "${resume[@]}"
  fi
  run=$OUT/runs/test-$t
  if [ ! -s "$run/summary.json" ]; then
    resume=()
    [ -e "$run/checkpoint.bin" ] && resume=(--resume)
    "$NTSU" simulate --soil-model dem --bed "$bed" --set "$set" --unit "$UNIT" --velocity "$v" --ssc "$ssc" \
      --threads "$THREADS" --out "$run" "${resume[@]}"
  fi
  finished+=("$t=$run")
  keep=()
  [ -n "${KEEP:-}" ] && keep=(--keep "$KEEP")
  python3 scripts/dem_mode_table.py "${keep[@]}" --out "$OUT/dem_mode_results.csv" "${finished[@]}"
done
