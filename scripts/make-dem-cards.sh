#!/usr/bin/env bash
# Regenerates the shipped soil cards field_data/soils/loam_ci0{12,18,25}.toml with the mini-DEM
# (MODEL.md section 7), following the study's procedure:
#   1. `ntsu calibrate` finds the engine's bond scale at which the study's calibrated set (Table 2)
#      gives, as a mean over 3 packings, the field's 0.18 MPa (report: field_data/dem/runs/search_ci018);
#   2. the three sets (Table 2 and the two of Table 3) are run at that same scale, as the study made
#      its softer and stiffer soils by scaling the bond parameters. Each card takes the DEM's mean
#      profile shape, scaled to its level's 0-100 mm mean (the factor, i.e. how far the set lands
#      from the level the study says it gave, is in the card and in field_data/dem/runs/), and the
#      between-packing variation as its heterogeneity; it keeps the force-law coefficients of
#      field_data/calibrated/ (fitted by `ntsu fit` on the reference runs).
# Deterministic (same inputs, same cards); about 25 minutes on 2 cores.
#
# The bin is 150 x 150 mm with the peer engines' 154 mm bed (about 3,900 particles) rather than the
# study's 300 x 300 mm (15,523 particles): a quarter of the cost per packing, so that three packings
# per evaluation fit in the time. `ntsu cone` runs the full bin.
set -euo pipefail
cd "$(dirname "$0")/.."
ntsu=${NTSU:-build/studies/ntsu}
common=(--seeds 3 --bin 150,150,600 --bed-height 154 --threads "${THREADS:-0}")
runs=field_data/dem/runs
mkdir -p "$runs"

if [ "${SKIP_SEARCH:-0}" != 1 ]; then
  "$ntsu" calibrate --set calibrated --target field_data/dem/targets/loam_ci018.csv "${common[@]}" \
    --tolerance 0.03 --max-evaluations 6 --report "$runs/search_ci018" | tee "$runs/search_ci018.txt"
fi
scale=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["best_scale"])' "$runs/search_ci018/calibration.json")

for triple in "scaled_1 loam_ci012" "calibrated loam_ci018" "scaled_2 loam_ci025"; do
  read -r set name <<<"$triple"
  "$ntsu" calibrate --set "$set" --scale "$scale" --normalize --target "field_data/dem/targets/$name.csv" "${common[@]}" \
    --base-card "field_data/calibrated/$name.toml" --name "$name" \
    --out "field_data/soils/$name.toml" --report "$runs/$name" | tee "$runs/$name.txt"
done

# The force-law coefficients fitted by `ntsu fit` on the 12 reference runs, refitted with the new
# profiles: fit once, write the fitted opener coefficients into the shipped cards, then fit again
# from them so that field_data/calibrated/ is exactly what the fit gives from the shipped cards.
cmake --build build --target ntsu >/dev/null  # the new cards are built into the binary
scripts/calibrate-cards.sh >/dev/null
python3 - <<'PY'
import json, re
vals = {p["key"]: p["value"] for p in json.load(open("field_data/calibrated/fit.json"))["parameters"]}
def short(v):
    for d in (15, 16, 17):
        t = f"{v:.{d}g}"
        if float(t) == v:
            return t
for level in ("012", "018", "025"):
    path = f"field_data/soils/loam_ci{level}.toml"
    text = open(path).read()
    for key in ("bearing_coefficient", "speed_coefficient_s2_per_m2"):
        m = re.compile(r"^" + key + r" = .*$", re.M).search(text, text.index("[opener]"))
        text = text[:m.start()] + f"{key} = {short(vals['opener.' + key])}" + text[m.end():]
    text = text.replace(
        f"correlation length and force-law coefficients from field_data/calibrated/loam_ci{level}.toml (loam_ci{level})",
        f"correlation length from field_data/calibrated/loam_ci{level}.toml; force-law coefficients opener.bearing_coefficient "
        "and opener.speed_coefficient_s2_per_m2 refitted by scripts/calibrate-cards.sh (ntsu fit on the 12 reference runs) "
        "with this profile, see field_data/calibrated/fit.txt")
    open(path, "w").write(text)
PY
cmake --build build --target ntsu >/dev/null
scripts/calibrate-cards.sh
