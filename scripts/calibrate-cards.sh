#!/usr/bin/env bash
# Regenerates field_data/calibrated/: the soil cards and unit card fitted by `ntsu fit` on the
# project's copy of the reference calibration table (12 of the study's 19 runs; the other seven
# are withheld to check predictions and are never used here). Deterministic: same inputs, same cards.
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
"$ntsu" fit --reference field_data/reference/doe_results_calibration.csv \
  --parameters opener.bearing_coefficient,opener.speed_coefficient_s2_per_m2,frame.mass_kg,spring.free_length_m \
  --out field_data/calibrated
