#!/usr/bin/env bash
# The surrogate with the DEM-derived soil cards (scripts/dem-force-laws.sh:
# field_data/dem/forces/SET/loam_ci0NN.toml, one per cone-index level) on the study's 12 published
# runs: each level's runs with its own card, through `ntsu validate --against dem --results` (the
# published table read as the runs to compare with), then the per-run values and the MAE and bias
# over all 12 runs. Milliseconds of surrogate time; writes OUT/ (default dem-cards-vs-published).
# CARDS names each level's card, SET and CARD standing for the set and the card's name (default
# field_data/dem/forces/SET/CARD.toml; the constant-torque series: CARDS=field_data/dem/runs/cdt/forces_SET/card.toml).
set -euo pipefail
cd "$(dirname "$0")/.."
NTSU=${NTSU:-build/studies/ntsu}
OUT=${OUT:-dem-cards-vs-published}
REF=field_data/reference/doe_results_calibration.csv
CARDS=${CARDS:-field_data/dem/forces/SET/CARD.toml}
mkdir -p "$OUT"
for spec in "0.12 scaled_1 loam_ci012" "0.18 calibrated loam_ci018" "0.25 scaled_2 loam_ci025"; do
  read -r level set card <<<"$spec"
  cardfile=${CARDS//SET/$set}
  cardfile=${cardfile//CARD/$card}
  [ -s "$cardfile" ] || { echo "no DEM-derived card $cardfile (run scripts/dem-force-laws.sh)" >&2; exit 2; }
  awk -F, -v l="$level" '/^#/ { print; next } !h { print; h = 1; for (i = 1; i <= NF; i++) if ($i == "cone_index_MPa") c = i; next }
                         $c == l' "$REF" >"$OUT/published_$set.csv"
  rm -rf "$OUT/$set"
  "$NTSU" validate --against dem --results "$OUT/published_$set.csv" --soil "$cardfile" --out "$OUT/$set" >"$OUT/$set.txt"
done
python3 - "$OUT" <<'PY'
import csv, sys
out = sys.argv[1]
rows = []
for s in ("scaled_1", "calibrated", "scaled_2"):
    read = lambda f: {r["test"]: r for r in csv.DictReader(l for l in open(f) if not l.startswith("#"))}
    sur, ref = read(f"{out}/{s}/surrogate/results.csv"), read(f"{out}/{s}/dem_runs.csv")
    rows += [(t, s, ref[t], sur[t]) for t in sorted(ref, key=int)]
keys = ("seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm")
print("test set        " + "  ".join(f"{k} (study, surrogate)" for k in keys))
for t, s, r, m in rows:
    print(f"{t:>4} {s:10s} " + "  ".join(f"{float(r[k]):8.2f} {float(m[k]):8.2f}" for k in keys))
for k in keys:
    d = [float(m[k]) - float(r[k]) for _, _, r, m in rows]
    print(f"{k}: MAE {sum(abs(x) for x in d) / len(d):.2f}, bias {sum(d) / len(d):+.2f} (n = {len(d)})")
PY
