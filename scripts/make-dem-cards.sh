#!/usr/bin/env bash
# Regenerates the shipped soil cards field_data/soils/loam_ci0{12,18,25}.toml with the mini-DEM
# (MODEL.md section 7), following the study's procedure:
#   1. the calibrated set (Table 2) is calibrated by `ntsu calibrate`: the bond scale whose mean
#      cone-index profile over 3 packings matches the field's 0.18 MPa;
#   2. the two scaled sets (Table 3) are run at that same engine scale, as the study made its
#      softer and stiffer soils by scaling the bond parameters; their targets (0.12 and 0.25 MPa, the
#      levels the study says they gave) are only compared with, not fitted.
# Each card keeps the force-law coefficients of field_data/calibrated/ (fitted by `ntsu fit` on the
# reference runs) and takes the DEM's profile shape and between-packing variation. The reports go to
# field_data/dem/runs/. Deterministic (same inputs, same cards); about half an hour on 2 cores.
#
# The bin is 150 x 150 mm with the peer engines' 154 mm bed (about 3,900 particles) rather than the
# study's 300 x 300 mm (15,523 particles): a quarter of the cost per packing, so that three packings
# per evaluation fit in the time. `ntsu cone` runs the full bin.
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
common=(--seeds 3 --bin 150,150,600 --bed-height 154 --threads "${THREADS:-0}")
mkdir -p field_data/dem/runs

"$ntsu" calibrate --set calibrated --target field_data/dem/targets/loam_ci018.csv "${common[@]}" \
  --tolerance 0.03 --max-evaluations 6 \
  --base-card field_data/calibrated/loam_ci018.toml --name loam_ci018 \
  --out field_data/soils/loam_ci018.toml --report field_data/dem/runs/loam_ci018 | tee field_data/dem/runs/loam_ci018.txt
scale=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["best_scale"])' field_data/dem/runs/loam_ci018/calibration.json)

for pair in "scaled_1 loam_ci012" "scaled_2 loam_ci025"; do
  set -- $pair
  "$ntsu" calibrate --set "$1" --scale "$scale" --target "field_data/dem/targets/$2.csv" "${common[@]}" \
    --base-card "field_data/calibrated/$2.toml" --name "$2" \
    --out "field_data/soils/$2.toml" --report "field_data/dem/runs/$2" | tee "field_data/dem/runs/$2.txt"
done
