#!/usr/bin/env bash
# ---------------------------------------------------------------------------
# dem-opener-probes.sh: issue 11's physics review, first probes. ntsu's bonded DEM soils match the
# study's cone index, yet their rolling opener carries about a quarter of the force that the
# study's runs imply. This script tests three candidates with the opener's tool test (`ntsu
# calibrate --forces`, 25 and 40 mm at 1.94 m/s, no wheels) in the tool-test bed of the calibrated
# set (0.8 x 0.4 x 0.12 m, seed 1, as scripts/dem-force-laws.sh makes it):
#   base      the reference unit, the calibrated set;
#   thick8    discs 8 mm thick instead of 4 (unit card opener_disc_thickness_m);
#   angle20   discs 20 deg apart instead of 11 (opener_included_angle_deg);
#   weakbond  bonds that break: critical stresses 3e3 Pa instead of 3e5 (a bed and a cone test of
#             its own, since the cone index changes with them);
#   disc12    bond discs as wide as the contact radius (disc_radius_factor 1.2 instead of 1.0: the
#             study gives no value; 6 mm / 5 mm), a bed and a cone test of its own as weakbond's;
#   cdt       rolling friction as a constant torque mu_r R* F_n against the relative rolling (EDEM's
#             standard rolling friction) instead of the EPSD2 spring: [simulation] rolling_model =
#             "constant_torque", a bed and a cone test of its own as weakbond's;
#   cdt24     the same with the bonds 2.4 times as stiff and strong (bond scale 2.4: the cone index
#             grows about as the square root of the scale, and cdt's is 0.64 times the base's).
#   cdt_scaled_1, cdt_calibrated, cdt_scaled_2
#             the three sets with the constant torque, each at the bond scale at which its cone
#             test reads its level (scripts/calibrate-cdt-scales.sh, whose reports give the scale
#             and the cone index: field_data/dem/runs/cdt/scale_SET), a bed of its own each.
# The variant files are made from the shipped ones with sed, into OUT. Each tool test is a record
# that a rerun reuses. About 15 min on 2 cores for the first four; base and disc12 alone, 7 min.
#
#   scripts/dem-opener-probes.sh [OUT]     (default OUT: dem-opener-probes)
#   NTSU=path/to/ntsu THREADS=N PROBES="base thick8 angle20 weakbond disc12 cdt cdt24 cdt_scaled_1
#   cdt_calibrated cdt_scaled_2" (the default: all)
# ---------------------------------------------------------------------------
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
NTSU=${NTSU:-$ROOT/build/studies/ntsu}
OUT=${1:-dem-opener-probes}
THREADS=${THREADS:-2}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$OUT"
UNIT=$ROOT/field_data/units/reference_unit.toml
PARAMS=$ROOT/field_data/dem/study_calibrated.toml

# variant FILE FROM SED_EXPRESSION EXPECTED: FROM edited by sed into FILE, which must then hold EXPECTED
variant() {
  sed "$3" "$2" > "$1"
  grep -q "$4" "$1" || { echo "dem-opener-probes.sh: $2 no longer has the line the probe edits ($4)" >&2; exit 1; }
}
variant "$OUT/thick8.toml" "$UNIT" 's/^opener_disc_thickness_m = 0.004/opener_disc_thickness_m = 0.008/' \
  '^opener_disc_thickness_m = 0.008'
variant "$OUT/angle20.toml" "$UNIT" 's/^opener_included_angle_deg = 11.0/opener_included_angle_deg = 20.0/' \
  '^opener_included_angle_deg = 20.0'
variant "$OUT/weakbond.toml" "$PARAMS" \
  's/^critical_normal_stress_Pa = 3e5/critical_normal_stress_Pa = 3e3/; s/^critical_shear_stress_Pa = 3e5/critical_shear_stress_Pa = 3e3/' \
  '^critical_shear_stress_Pa = 3e3'

variant "$OUT/disc12.toml" "$PARAMS" 's/^disc_radius_factor = 1.0 /disc_radius_factor = 1.2 /' \
  '^disc_radius_factor = 1.2 '
variant "$OUT/cdt.toml" "$PARAMS" 's/^gravity_m_per_s2 = 9.81/&\nrolling_model = "constant_torque"/' \
  '^rolling_model = "constant_torque"'
variant "$OUT/cdt24.toml" "$OUT/cdt.toml" 's/^scale = 1.0 /scale = 2.4 /' '^scale = 2.4 '
PROBES=${PROBES:-base thick8 angle20 weakbond disc12 cdt cdt24 cdt_scaled_1 cdt_calibrated cdt_scaled_2}
for v in $PROBES; do
  case $v in base|thick8|angle20|weakbond|disc12|cdt|cdt24|cdt_scaled_1|cdt_calibrated|cdt_scaled_2) ;; *) echo "dem-opener-probes.sh: unknown probe $v" >&2; exit 2 ;; esac
done
want() { [[ " $PROBES " == *" $1 "* ]]; }

BED=(--length 0.8 --width 0.4 --height 0.12 --seed 1 --threads "$THREADS" --no-progress)
TESTS=(--depths 25,40 --speeds 1.94 --no-wheels --no-loading-pass --threads "$THREADS")
# a probe of the unit card: the calibrated set's bed, the variant unit
unit_probe() {  # NAME UNIT_FILE
  "$NTSU" calibrate --forces --set calibrated --bed "$OUT/calibrated.bed" --unit "$2" "${TESTS[@]}" \
    --report "$OUT/$1" --out "$OUT/$1/card.toml" > "$OUT/$1.txt"
}
# a probe of the soil's parameters: a bed, the tool tests and a cone test of its own
params_probe() {  # NAME PARAMS_FILE
  [ -s "$OUT/$1.bed" ] || "$NTSU" bed --params "$2" "${BED[@]}" --out "$OUT/$1.bed"
  "$NTSU" calibrate --forces --bed "$OUT/$1.bed" --base-card "$ROOT/field_data/soils/loam_ci018.toml" "${TESTS[@]}" \
    --report "$OUT/$1" --out "$OUT/$1/card.toml" > "$OUT/$1.txt"
  [ -s "$OUT/cone_$1/summary.json" ] ||
    "$NTSU" cone --params "$2" --threads "$THREADS" --no-progress --out "$OUT/cone_$1" > "$OUT/cone_$1.txt"
}
if want base || want thick8 || want angle20; then
  [ -s "$OUT/calibrated.bed" ] || "$NTSU" bed --set calibrated "${BED[@]}" --out "$OUT/calibrated.bed"
fi
if want base; then
  "$NTSU" calibrate --forces --set calibrated --bed "$OUT/calibrated.bed" "${TESTS[@]}" \
    --report "$OUT/base" --out "$OUT/base/card.toml" > "$OUT/base.txt"
fi
want thick8 && unit_probe thick8 "$OUT/thick8.toml"
want angle20 && unit_probe angle20 "$OUT/angle20.toml"
want weakbond && params_probe weakbond "$OUT/weakbond.toml"
want disc12 && params_probe disc12 "$OUT/disc12.toml"
want cdt && params_probe cdt "$OUT/cdt.toml"
want cdt24 && params_probe cdt24 "$OUT/cdt24.toml"
# the constant-torque sets at their calibrated scales: a bed and the tool tests (the cone test is the calibration's)
for set in scaled_1 calibrated scaled_2; do
  want "cdt_$set" || continue
  report=$ROOT/field_data/dem/runs/cdt/scale_$set/calibration.json
  [ -s "$report" ] || { echo "dem-opener-probes.sh: no $report (scripts/calibrate-cdt-scales.sh first)" >&2; exit 1; }
  read -r scale level mean < <(python3 -c 'import json, sys
j = json.load(open(sys.argv[1])); b = [e for e in j["evaluations"] if e["scale"] == j["best_scale"]][0]
print(repr(j["best_scale"]), b["level"], sum(b["seed_mean_0_100mm_MPa"]) / len(b["seed_mean_0_100mm_MPa"]))' "$report")
  variant "$OUT/cdt_$set.toml" "$ROOT/field_data/dem/runs/cdt/params_$set.toml" "s/^scale = 1.0 /scale = $scale /" "^scale = $scale "
  [ -s "$OUT/cdt_$set.bed" ] || "$NTSU" bed --params "$OUT/cdt_$set.toml" "${BED[@]}" --out "$OUT/cdt_$set.bed"
  "$NTSU" calibrate --forces --bed "$OUT/cdt_$set.bed" --base-card "$ROOT/field_data/soils/loam_ci018.toml" "${TESTS[@]}" \
    --report "$OUT/cdt_$set" --out "$OUT/cdt_$set/card.toml" > "$OUT/cdt_$set.txt"
  printf '  mean 0-100 mm %.4f MPa at bond scale %s (level %.4f; %s)\n' "$mean" "$scale" "$level" "$report" > "$OUT/cone_cdt_$set.txt"
done

echo "opener at 1.94 m/s (vertical +- sd / draft, N); the calibrated set's cone index is in field_data/dem/runs/scale_calibrated"
for v in $PROBES; do
  printf '%-9s' "$v"
  grep -E '^  opener_d(25|40)_' "$OUT/$v.txt" | awk '{printf "  %s %s +- %s / %s", $1, $2, $4, $5}'
  echo
  [ -s "$OUT/cone_$v.txt" ] && grep -E "mean 0-100 mm" "$OUT/cone_$v.txt" | head -n 1
done
true
