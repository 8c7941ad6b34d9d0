#!/usr/bin/env bash
# Regenerates field_data/calibrated/: the soil cards and unit card fitted by `ntsu fit` on the
# project's copy of the reference calibration table (12 of the study's 19 runs; the other seven
# are withheld to check predictions and are never used here). Deterministic: same inputs, same cards.
#
# Each run's simulated responses are its means over 10 seeds (--replicates 10): one seed is one
# draw of the roughness and cone-index heterogeneity fields, and a fit to one draw absorbs it (the
# amplitude spreads by about 3 mm, one sd, from seed to seed). The amplitude is fitted too, with
# the heterogeneity's coefficient of variation, which sets most of it; the study gives no
# measurement of that field along its bin. About 3 minutes on 2 cores, the cross-validation
# included.
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
"$ntsu" fit --reference field_data/reference/doe_results_calibration.csv \
  --parameters opener.bearing_coefficient,opener.speed_coefficient_s2_per_m2,frame.mass_kg,spring.free_length_m,heterogeneity.coefficient_of_variation \
  --responses seeding_intensity_mm,vertical_force_N,max_amplitude_mm \
  --replicates 10 \
  --out field_data/calibrated
