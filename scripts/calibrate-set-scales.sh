#!/usr/bin/env bash
# Issue 11, item 0: the bond scale of each of the study's three soil sets, so that each set's bed
# reproduces its own cone-index level (scaled_1 0.12, calibrated 0.18, scaled_2 0.25 MPa; the
# study gives one figure per soil, read here as the mean over the 0-100 mm of travel:
# field_data/dem/targets/level_ci0*.csv). `ntsu calibrate --target` searches each set's scale in
# the study's own cone test (300 x 300 mm bin, 15,523 particles, to 100 mm), on the same packing
# for the three sets (seed 1, --seeds 1 by default: common random numbers, so that the sets'
# scales relative to each other do not carry the packing-to-packing spread).
# Writes field_data/dem/runs/scale_SET/ (calibration.json, profiles.csv) and scale_SET.txt; the
# scales then go into field_data/dem/bond_scales.toml, which names the reports, and a test checks
# the two agree. The initial guesses come from the cone index growing about as the square root of
# the scale (the sets' 0-100 mm means at a common scale, field_data/dem/runs/loam_ci0*), so that
# each search needs two or three cone tests of about 5 minutes on 2 free cores.
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
runs=field_data/dem/runs
mkdir -p "$runs"
for spec in "calibrated level_ci018 1" "scaled_1 level_ci012 0.80" "scaled_2 level_ci025 0.91"; do
  read -r set name guess <<<"$spec"
  [ -n "${ONLY:-}" ] && [ "$ONLY" != "$set" ] && continue
  [ -f "$runs/scale_$set/calibration.json" ] && [ "${FORCE:-0}" != 1 ] && { echo "$set: done ($runs/scale_$set)"; continue; }
  "$ntsu" calibrate --set "$set" --bond-scale "${guess}" --target "field_data/dem/targets/$name.csv" \
    --seeds "${SEEDS:-1}" --threads "${THREADS:-0}" --tolerance 0.03 --max-evaluations 6 \
    --report "$runs/scale_$set" | tee "$runs/scale_$set.txt"
done
