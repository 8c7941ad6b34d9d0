#!/usr/bin/env bash
# Issue 11, items 0 and 5: the bond scale of each of the study's three soil sets with the rolling
# friction as a constant torque (`rolling_model = "constant_torque"`, EDEM's standard rolling
# friction) instead of the EPSD2 spring, so that each set's cone test reads its level again
# (scaled_1 0.12, calibrated 0.18, scaled_2 0.25 MPa, the mean over 0-100 mm). The same search as
# scripts/calibrate-set-scales.sh (the study's 300 x 300 mm bin, 15,523 particles, seed 1, to
# 100 mm, tolerance 0.03), on parameter files made here from field_data/dem/study_calibrated.toml
# with each set's Table 3 bonds (field_data/reference/dem_scaled_params.csv) and the constant
# torque: field_data/dem/runs/cdt/params_SET.toml.
#
# Writes field_data/dem/runs/cdt/scale_SET/ (calibration.json, profiles.csv, and cone_tests/, the
# records of the finished cone tests) and scale_SET.txt. A cone test takes 4-8 min on 2 cores, a
# set two to four of them. Interrupted (Ctrl-C, SIGTERM, a lost session), the same command
# continues from the records and the checkpoint of the test under way. The initial guesses: the
# constant-torque soil's cone index grew as about the 0.63 power of the scale between scales 1
# and 2.4 in the calibrated set (0.115 and 0.199 MPa, scripts/dem-opener-probes.sh, probes cdt and
# cdt24), and each set's Table 3 bonds stand to the calibrated set's as in their row.
#
#   scripts/calibrate-cdt-scales.sh        NTSU=path/to/ntsu THREADS=N ONLY=SET
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
runs=field_data/dem/runs/cdt
mkdir -p "$runs"
table=field_data/reference/dem_scaled_params.csv
for spec in "calibrated level_ci018 2.04" "scaled_1 level_ci012 1.82" "scaled_2 level_ci025 1.80"; do
  read -r set name guess <<<"$spec"
  [ -n "${ONLY:-}" ] && [ "$ONLY" != "$set" ] && continue
  row=$(grep "^$set," "$table") || { echo "calibrate-cdt-scales.sh: $table has no row $set" >&2; exit 1; }
  IFS=, read -r _ kn kt sc tc _ <<<"$row"
  params=$runs/params_$set.toml
  {
    echo "# made by scripts/calibrate-cdt-scales.sh: field_data/dem/study_calibrated.toml with the $set set's"
    echo "# bonds (Table 3, $table) and the rolling friction as a constant torque"
    sed -e "s/^normal_stiffness_per_area_N_per_m3 = .*/normal_stiffness_per_area_N_per_m3 = $kn/" \
        -e "s/^shear_stiffness_per_area_N_per_m3 = .*/shear_stiffness_per_area_N_per_m3 = $kt/" \
        -e "s/^critical_normal_stress_Pa = .*/critical_normal_stress_Pa = $sc/" \
        -e "s/^critical_shear_stress_Pa = .*/critical_shear_stress_Pa = $tc/" \
        -e 's/^gravity_m_per_s2 = 9.81.*/&\nrolling_model = "constant_torque"/' \
        field_data/dem/study_calibrated.toml
  } >"$params.tmp"
  for want in "^normal_stiffness_per_area_N_per_m3 = $kn\$" "^critical_shear_stress_Pa = $tc\$" '^rolling_model = "constant_torque"$'; do
    grep -q "$want" "$params.tmp" || { echo "calibrate-cdt-scales.sh: study_calibrated.toml no longer has the line edited ($want)" >&2; exit 1; }
  done
  mv "$params.tmp" "$params"
  [ -f "$runs/scale_$set/calibration.json" ] && [ "${FORCE:-0}" != 1 ] && { echo "$set: done ($runs/scale_$set)"; continue; }
  "$ntsu" calibrate --params "$params" --bond-scale "$guess" --target "field_data/dem/targets/$name.csv" \
    --seeds "${SEEDS:-1}" --threads "${THREADS:-0}" --tolerance 0.03 --max-evaluations 6 \
    --report "$runs/scale_$set" | tee "$runs/scale_$set.txt"
done
