#!/usr/bin/env bash
# Command-line tests of the study commands (rsm, fit, compare, optimize, doe).
# Usage: bash studies.sh PATH_TO_NTSU CASE
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

REF_TABLE=$SRC/field_data/reference/doe_results_calibration.csv
FACTORS=working_velocity_m_per_s,spring_stiffness_N_per_mm,cone_index_MPa

case "$CASE" in
  rsm_reference)
    run rsm rsm --input "$REF_TABLE" --factors "$FACTORS" --responses seeding_intensity_mm,vertical_force_N --out "$W/rsm"
    expect_rc 0
    [ -s "$W/rsm/rsm.txt" ] && [ -s "$W/rsm/rsm.json" ] || fail "rsm.txt / rsm.json not written"
    grep -q "aliased" "$W/rsm/rsm.txt" || fail "the sparse reference design should report aliased terms"
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert "ntsu" in json.dumps(d)' "$W/rsm/rsm.json" ||
      fail "rsm.json does not record the version"
    ;;
  rsm_unknown_factor)
    run rsm rsm --input "$REF_TABLE" --factors velocity,cone_index_MPa --responses seeding_intensity_mm --out "$W/rsm"
    expect_rc 2; err_is_error; err_has "velocity" "working_velocity_m_per_s"
    [ ! -e "$W/rsm" ] || fail "output directory created by a failing run"
    ;;
  rsm_non_numeric)
    sed 's/36.44/thirty-six/' "$REF_TABLE" >"$W/bad.csv"
    run rsm rsm --input "$W/bad.csv" --factors "$FACTORS" --responses seeding_intensity_mm --out "$W/rsm"
    expect_rc 2; err_is_error; err_has "bad.csv:2" "seeding_intensity_mm" "thirty-six"
    [ ! -e "$W/rsm" ] || fail "output directory created by a failing run"
    ;;
  fit_unknown_key)
    run fit fit --reference "$REF_TABLE" --parameters opener.colour --out "$W/fit"
    expect_rc 2; err_is_error; err_has "opener.colour" "opener.bearing_coefficient"
    [ ! -e "$W/fit" ] || fail "output directory created by a failing run"
    ;;
  fit_missing_column)
    cut -d, -f1-4 "$REF_TABLE" >"$W/short.csv"
    run fit fit --reference "$W/short.csv" --out "$W/fit"
    expect_rc 2; err_is_error; err_has "short.csv" "seeding_intensity_mm"
    [ ! -e "$W/fit" ] || fail "output directory created by a failing run"
    ;;
  # a small fit on 2-seed means: the seeds named in fit.txt, fit.json and the cards' provenance;
  # the progress bar drawn on a terminal (script(1) gives one) and not with --no-progress
  fit_replicates_small)
    head -4 "$REF_TABLE" >"$W/three.csv"
    FIT=(fit --reference "$W/three.csv" --parameters opener.bearing_coefficient --replicates 2 --cv none
         --max-iterations 2 --duration 1.2 --settle 0.6)
    run fit "${FIT[@]}" --no-progress --out "$W/fit"
    expect_rc 0
    grep -q "each run's responses are its means over 2 seeds, 1-2" "$W/fit/fit.txt" || fail "fit.txt does not name the seeds"
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["replicates"] == 2 and d["seeds"] == [1, 2], d' \
      "$W/fit/fit.json" || fail "fit.json does not record the replicates and seeds"
    grep -q "each the mean over seeds 1-2" "$W/fit/loam_ci018.toml" || fail "the card's provenance does not name the seeds"
    [ ! -s "$ERR_FILE" ] || fail "--no-progress (or no terminal) still wrote to stderr"
    if command -v script >/dev/null; then
      script -qec "$(printf '%q ' "$NTSU" "${FIT[@]}" --out "$W/fit_tty")" /dev/null >"$L/tty.out" 2>&1 || fail "the fit on a terminal failed"
      tr '\r' '\n' <"$L/tty.out" | grep -q "ntsu fit \[=*\] 100%" || fail "no progress bar on a terminal"
      script -qec "$(printf '%q ' "$NTSU" "${FIT[@]}" --no-progress --out "$W/fit_tty2")" /dev/null >"$L/tty2.out" 2>&1 ||
        fail "the fit with --no-progress on a terminal failed"
      ! grep -q "ntsu fit \[" "$L/tty2.out" || fail "--no-progress drew a bar"
    fi
    ;;
  compare_self)
    run cmp compare --reference "$REF_TABLE" --results "$REF_TABLE" --out "$W/cmp"
    expect_rc 0
    grep -q "seeding_intensity_mm: MAE 0, bias +0, correlation 1.000" "$OUT_FILE" || fail "self-comparison is not exact"
    [ -s "$W/cmp/compare.json" ] || fail "compare.json not written"
    ;;
  validate_dem_fixture)
    # the surrogate beside a (made-up) DEM table: one row per run and metric, the goals, the plots
    run val validate --against dem --results "$SRC/tests/cli/dem_results_fixture.csv" --jobs 2 --out "$W/val"
    expect_rc 0
    for f in validation_dem.txt validation_dem.json validation_dem.csv dem_runs.csv design.csv surrogate/results.csv; do
      [ -s "$W/val/$f" ] || fail "$f not written"
    done
    grep -q "3 of 4 DEM runs have status ok" "$OUT_FILE" || fail "the failed DEM run is not reported"
    # 3 runs x 3 metrics with values on both sides + furrow depth on 2 runs (test 9 has none)
    [ "$(grep -c '^[0-9]' "$W/val/validation_dem.csv")" -eq 11 ] || fail "expected 11 run-metric rows"
    grep -q '^9,seeding_intensity_mm,20,' "$W/val/validation_dem.csv" || fail "test 9's DEM value is not in its row"
    python3 - "$W/val/validation_dem.json" <<'PY' || fail "validation_dem.json: statistics do not match its rows"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["against"] == "dem" and "ntsu_version" in j and "seed" in j
for m in ("seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"):
    runs = [r for r in j["runs"] if r.get(m) is not None and r.get(m + "_dem") is not None]
    mae = sum(abs(r[m] - r[m + "_dem"]) for r in runs) / len(runs)
    assert abs(mae - j["responses"][m]["mae"]) < 1e-9 * max(1, mae), (m, mae)
    g = j["goals"][m]
    tol = {"seeding_intensity_mm": 3, "vertical_force_N": 30, "max_amplitude_mm": 2}[m]
    assert g["tolerance"] == tol and g["within"] == sum(abs(r[m] - r[m + "_dem"]) <= tol for r in runs)
    assert g["met"] == (g["within"] == len(runs) and g["signs_agree"] == g["main_effects"])
PY
    if command -v gnuplot >/dev/null; then
      [ -s "$W/val/plots/simulated_vs_reference_vertical_force_N.png" ] || fail "no 1:1 plot"
      [ -s "$W/val/plots/main_effects_seeding_intensity_mm.svg" ] || fail "no main-effect plot"
    fi
    ;;
  # --replicates 3: each surrogate value is the mean of seeds 1-3, each simulated here alone
  validate_dem_replicates)
    run val validate --against dem --results "$SRC/tests/cli/dem_results_fixture.csv" --replicates 3 --jobs 2 --out "$W/val"
    expect_rc 0
    grep -q "means over seeds 1-3 (--replicates 3)" "$OUT_FILE" || fail "the report does not name the seeds"
    head -1 "$W/val/validation_dem.csv" | grep -q "means over seeds 1-3" || fail "validation_dem.csv does not name the seeds"
    for seed in 1 2 3; do
      run "s$seed" simulate --velocity 1.94 --ssc 6 --cone-index 0.18 --seed "$seed" --out "$W/s$seed"
      expect_rc 0
    done
    python3 - "$W" <<'PY' || fail "the surrogate's values are not the 3-seed means"
import csv, json, sys
w = sys.argv[1]
j = json.load(open(f"{w}/val/validation_dem.json"))
assert j["replicates"] == 3 and j["seeds"] == [1, 3], (j["replicates"], j["seeds"])
rows = {(r["test"], r["metric"]): r for r in csv.DictReader(l for l in open(f"{w}/val/validation_dem.csv") if not l.startswith("#"))}
singles = [json.load(open(f"{w}/s{k}/summary.json")) for k in (1, 2, 3)]
for m in ("seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"):
    mean = sum(s[m] for s in singles) / 3
    got = float(rows[("1", m)]["surrogate"])
    assert abs(got - mean) <= 1e-9 * abs(mean), (m, got, mean)
assert singles[0]["max_amplitude_mm"] != singles[1]["max_amplitude_mm"], "the seeds must differ"
PY
    run bad validate --against dem --results "$SRC/tests/cli/dem_results_fixture.csv" --replicates 0 --out "$W/bad"
    expect_rc 2; err_is_error; err_has "replicates" "[1, 1000]" "got 0"
    [ ! -e "$W/bad" ] || fail "output directory created by a refused run"
    ;;
  dem_table_keep)
    # scripts/dem_mode_table.py: a table grows run by run (--keep an earlier one, whose run
    # directories may be gone); validate --against dem reads what it wrote
    python3 - "$SRC/field_data/reference/dem_mode_results.csv" "$W" <<'PY' || fail "could not make the run summaries"
import json, sys
lines = open(sys.argv[1]).read().splitlines()
note = [l for l in lines if l.startswith("# test 1:")][0]
rows = [l.split(",") for l in lines if not l.startswith("#")]
head, vals = rows[0], rows[1]
for test, v, ssc in ((19, 1.39, 6.0), (17, 2.5, 2.0)):
    inp = json.loads(note.split("inputs ", 1)[1])
    inp.update(velocity_m_per_s=v, ssc_N_per_mm=ssc)
    s = {"soil_model": "dem", "ntsu_version": "0.1.0", "inputs": inp}
    for m in head[head.index("settle_s") + 1:head.index("bed_set")]:
        x = vals[head.index(m)]
        s[m] = float(x) * (1.0 + 0.01 * test) if "." in x or "e" in x else int(x)
    s["events"] = []
    s["dem"] = {"particles_max": 1000, "dem_steps": 50000}
    import os
    os.makedirs(f"{sys.argv[2]}/test-{test}", exist_ok=True)
    json.dump(s, open(f"{sys.argv[2]}/test-{test}/summary.json", "w"))
PY
    TABLE=$SRC/scripts/dem_mode_table.py
    python3 "$TABLE" --out "$W/a.csv" 19="$W/test-19" >/dev/null || fail "one run: no table"
    python3 "$TABLE" --keep "$W/a.csv" --out "$W/b.csv" 17="$W/test-17" >/dev/null || fail "--keep: no table"
    [ "$(grep -c '^[0-9]' "$W/b.csv")" -eq 2 ] || fail "--keep: expected the kept row and the new one"
    [ "$(grep '^19,' "$W/b.csv")" = "$(grep '^19,' "$W/a.csv")" ] || fail "--keep changed the kept row"
    grep -q '^# test 19: ' "$W/b.csv" || fail "--keep lost the kept row's note"
    [ "$(grep '^[0-9]' "$W/b.csv" | cut -d, -f1 | tr '\n' ' ')" = "17 19 " ] || fail "rows not in test order"
    # a run given again replaces its kept row
    python3 "$TABLE" --keep "$W/b.csv" --out "$W/c.csv" 17="$W/test-19" >/dev/null || fail "--keep and a rerun"
    [ "$(grep -c '^17,1.39,' "$W/c.csv")" -eq 1 ] || fail "the rerun did not replace test 17's row"
    # a table of another layout is refused, and nothing is written
    sed '/^test,/s/,status$/,state/' "$W/b.csv" >"$W/other.csv"
    if python3 "$TABLE" --keep "$W/other.csv" --out "$W/d.csv" 19="$W/test-19" 2>"$W/err"; then fail "another layout was kept"; fi
    grep -q "columns differ" "$W/err" || fail "the refusal does not say why"
    [ ! -e "$W/d.csv" ] || fail "a refused table was written"
    run val validate --against dem --results "$W/b.csv" --out "$W/val"
    expect_rc 0
    grep -q "^2 runs matched by test number" "$OUT_FILE" || fail "validate did not read both rows"
    ;;
  sensitivity_small)
    # Sobol indices of every metric over the study's three factors; the same files on 1 and 2 threads
    run sen1 sensitivity --samples 32 --bootstrap 20 --duration 1.2 --settle 0.4 --jobs 1 --out "$W/s1"
    expect_rc 0
    run sen2 sensitivity --samples 32 --bootstrap 20 --duration 1.2 --settle 0.4 --jobs 2 --out "$W/s2"
    expect_rc 0
    for f in sensitivity.csv sensitivity.json sensitivity.txt; do [ -s "$W/s1/$f" ] || fail "$f not written"; done
    cmp -s "$W/s1/sensitivity.csv" "$W/s2/sensitivity.csv" || fail "sensitivity.csv differs between 1 and 2 threads"
    grep -q '^seeding_intensity_mm,ST,cone_index_MPa,' "$W/s1/sensitivity.csv" || fail "no total index row"
    grep -q '^vertical_force_N,S2,working_velocity_m_per_s\*spring_stiffness_N_per_mm,' "$W/s1/sensitivity.csv" ||
      fail "no second-order row"
    python3 - "$W/s1/sensitivity.json" <<'PY' || fail "sensitivity.json"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["evaluations"] == 32 * 8 and j["samples"] == 32 and "ntsu_version" in j and "inputs" in j
r = {x["response"]: x for x in j["responses"]}
s = r["seeding_intensity_mm"]
# the cone index drives the seeding depth: its total index is the largest of the three
assert max(s["total"], key=lambda f: s["total"][f]["value"]) == "cone_index_MPa", s["total"]
assert [c["samples"] for c in s["convergence"]] == [16, 32]
PY
    if command -v gnuplot >/dev/null; then
      run senplot plot "$W/s1"
      expect_rc 0
      [ -s "$W/s1/plots/sensitivity_seeding_intensity_mm.png" ] || fail "no Sobol bar plot"
    fi
    ;;
  sensitivity_morris_small)
    # Morris screening of four factors, a unit-card key among them: r (k + 1) = 20 runs; the same
    # files on 1 and 2 threads; optimized trajectories from 12 candidates
    printf '[[factor]]\nkey = "velocity_m_per_s"\nlow = 1.39\nhigh = 2.5\n[[factor]]\nkey = "ssc_N_per_mm"\nlow = 2\nhigh = 10\n[[factor]]\nkey = "cone_index_MPa"\nlow = 0.12\nhigh = 0.25\n[[factor]]\nkey = "unit.frame.mass_kg"\nlow = 60\nhigh = 90\n' >"$W/f.toml"
    common=(sensitivity --method morris --factors "$W/f.toml" --trajectories 4 --duration 1.2 --settle 0.4)
    run mor1 "${common[@]}" --jobs 1 --out "$W/m1"
    expect_rc 0
    run mor2 "${common[@]}" --jobs 2 --out "$W/m2"
    expect_rc 0
    for f in sensitivity.csv sensitivity.json sensitivity.txt; do [ -s "$W/m1/$f" ] || fail "$f not written"; done
    cmp -s "$W/m1/sensitivity.csv" "$W/m2/sensitivity.csv" || fail "sensitivity.csv differs between 1 and 2 threads"
    grep -q '^response,factor,mu,mu_star,sigma,mu_star_ci_low,mu_star_ci_high,effects,left_out$' "$W/m1/sensitivity.csv" ||
      fail "no Morris header in sensitivity.csv"
    grep -q 'ranked by mu\*' "$W/m1/sensitivity.txt" || fail "sensitivity.txt does not rank by mu*"
    run mor3 "${common[@]}" --candidates 12 --morris-seed 5 --bootstrap 0 --out "$W/m3"
    expect_rc 0
    python3 - "$W/m1/sensitivity.json" "$W/m3/sensitivity.json" "$W/m1/sensitivity.csv" <<'PY' || fail "sensitivity.json"
import csv, json, sys
j = json.load(open(sys.argv[1]))
assert j["method"].startswith("morris") and j["evaluations"] == 4 * 5 and j["failed_evaluations"] == 0, j["evaluations"]
assert j["trajectories"] == 4 and j["levels"] == 4 and abs(j["delta"] - 2 / 3) < 1e-12 and j["seed"] == 1
assert "ntsu_version" in j and j["inputs"]["soil_model"] == "surrogate"
r = {x["response"]: x for x in j["responses"]}
# the cone index drives the seeding depth, the frame's mass the vertical force
assert r["seeding_intensity_mm"]["ranking"][0] == "cone_index_MPa", r["seeding_intensity_mm"]["ranking"]
assert r["vertical_force_N"]["ranking"][0] == "unit.frame.mass_kg", r["vertical_force_N"]["ranking"]
e = r["vertical_force_N"]["effects"]["unit.frame.mass_kg"]
assert e["effects"] == 4 and e["mu_star_ci95"][0] <= e["mu_star"] <= e["mu_star_ci95"][1]
rows = [x for x in csv.reader(l for l in open(sys.argv[3]) if not l.startswith("#"))][1:]
assert len(rows) == 4 * len(j["responses"]), len(rows)
o = json.load(open(sys.argv[2]))
assert o["candidates"] == 12 and len(o["chosen_candidates"]) == 4 and o["seed"] == 5 and o["bootstrap"] == 0
PY
    if command -v gnuplot >/dev/null; then
      run morplot plot "$W/m1"
      expect_rc 0
      [ -s "$W/m1/plots/sensitivity_seeding_intensity_mm.png" ] || fail "no mu* bar plot"
      [ -s "$W/m1/plots/morris_vertical_force_N.png" ] || fail "no mu*-sigma plot"
    fi
    ;;
  optimize_inverted_bounds)
    run opt optimize --cone-index 0.18 --velocity-bounds 2.5,1.39 --out "$W/opt"
    expect_rc 2; err_is_error; err_has "velocity low 2.5 must be below high 1.39"
    [ ! -e "$W/opt" ] || fail "output directory created by a failing run"
    ;;
  optimize_small)
    run opt optimize --cone-index 0.18 --min-depth 35 --grid 3 --refinements 0 --duration 1.2 --settle 0.4 --out "$W/opt"
    expect_rc 0
    grep -q "optimum: velocity" "$OUT_FILE" || fail "no optimum reported"
    [ "$(grep -c '^ *[0-9.]* *[0-9.]* *[0-9.]* *[0-9.]* *\(yes\|no\)$' "$W/opt/optimize.txt")" -eq 9 ] ||
      fail "expected the 9 runs of a 3 x 3 grid in optimize.txt"
    ;;
  doe_paper)
    run doe doe --duration 1.2 --settle 0.4 --jobs 2 --out "$W/doe"
    expect_rc 0
    [ "$(grep -vc '^#' "$W/doe/results.csv")" -eq 20 ] || fail "results.csv should hold a header and 19 runs"
    head -n 1 "$W/doe/results.csv" | grep -q '^#' || fail "results.csv lacks its provenance lines"
    grep -v '^#' "$W/doe/results.csv" | head -n 1 | grep -q '^test,working_velocity_m_per_s,spring_stiffness_N_per_mm,cone_index_MPa,seeding_intensity_mm,vertical_force_N,max_amplitude_mm' ||
      fail "results.csv columns are not test, factors, Y1, Y2, Y3, ..."
    grep -q "0.15 MPa" "$W/doe/results.csv" || fail "the test-11 note (printed 0.15 MPa) is missing"
    [ -s "$W/doe/rsm.txt" ] && [ -s "$W/doe/rsm.json" ] || fail "doe did not fit the response surfaces of its results"
    [ "$(ls "$W/doe/runs" | wc -l)" -eq 19 ] || fail "expected one run file per run"
    cp "$W/doe/results.csv" "$W/first.csv"
    run again doe --duration 1.2 --settle 0.4 --jobs 1 --out "$W/doe"
    expect_rc 0
    grep -q "19 reused" "$OUT_FILE" || fail "a rerun into the same directory should reuse the 19 runs"
    cmp -s "$W/first.csv" "$W/doe/results.csv" || fail "the resumed (1-job) table differs from the first (2-job) one"
    ;;
  doe_replicates)
    # 19 rows x 3 seeds: mean columns, a replicates column and sd / 95% interval per metric
    run doe doe --duration 1.2 --settle 0.4 --replicates 3 --jobs 2 --out "$W/rep"
    expect_rc 0
    [ "$(grep -vc '^#' "$W/rep/results.csv")" -eq 20 ] || fail "results.csv should hold a header and 19 rows"
    [ "$(ls "$W/rep/runs" | wc -l)" -eq 57 ] || fail "expected one record per replicate (57)"
    [ -e "$W/rep/runs/run_7_rep3.json" ] || fail "no record runs/run_7_rep3.json"
    header=$(grep -v '^#' "$W/rep/results.csv" | head -n 1)
    echo "$header" | grep -q ',seed,status,error,source,replicates,seeding_intensity_mm_sd,seeding_intensity_mm_ci95_low,seeding_intensity_mm_ci95_high,' ||
      fail "results.csv lacks the replicates, <metric>_sd, _ci95_low, _ci95_high columns: $header"
    col() { echo "$header" | tr ',' '\n' | grep -nx "$1" | cut -d: -f1; }
    # every row: 3 replicates ok, the mean inside its interval, the interval around it
    bad=$(grep -v '^#' "$W/rep/results.csv" | tail -n +2 |
          awk -F, -v r="$(col replicates)" -v s="$(col status)" -v m="$(col max_amplitude_mm)" \
              -v lo="$(col max_amplitude_mm_ci95_low)" -v hi="$(col max_amplitude_mm_ci95_high)" \
              '$r != 3 || $s != "ok" || !($lo < $m && $m < $hi) { print NR }')
    [ -z "$bad" ] || fail "rows without 3 ok replicates or with the mean outside its interval: $bad"
    grep -q '57 observations' "$W/rep/rsm.txt" || fail "doe's rsm.txt does not say it used the 57 observations"
    grep -q 'Pure error' "$W/rep/rsm.txt" || fail "doe's rsm.txt has no pure error from the replicates"
    run rsm rsm --input "$W/rep/results.csv" --factors working_velocity_m_per_s,spring_stiffness_N_per_mm,cone_index_MPa \
      --responses seeding_intensity_mm,vertical_force_N,max_amplitude_mm --out "$W/rsm"
    expect_rc 0
    cmp -s <(sed 1,2d "$W/rep/rsm.txt") <(sed 1,2d "$W/rsm/rsm.txt") ||
      fail "ntsu rsm on the replicated results.csv differs from doe's own response surfaces"
    # --jobs independence, and a resume per replicate: two records lost, one torn
    run one doe --duration 1.2 --settle 0.4 --replicates 3 --jobs 1 --out "$W/rep1"
    expect_rc 0
    cmp -s "$W/rep/results.csv" "$W/rep1/results.csv" || fail "results.csv differs between --jobs 2 and --jobs 1"
    cmp -s "$W/rep/results.json" "$W/rep1/results.json" || fail "results.json differs between --jobs 2 and --jobs 1"
    rm "$W/rep/runs/run_4_rep2.json" "$W/rep/runs/run_19.json"
    head -c 100 "$W/rep/runs/run_12_rep3.json" > "$W/torn" && mv "$W/torn" "$W/rep/runs/run_12_rep3.json"
    run resume doe --duration 1.2 --settle 0.4 --replicates 3 --jobs 2 --out "$W/rep"
    expect_rc 0
    grep -q "3 computed, 54 reused" "$OUT_FILE" || fail "the resume should recompute only the 3 damaged replicates"
    cmp -s "$W/rep/results.csv" "$W/rep1/results.csv" || fail "the resumed table differs"
    # the plots draw the replicates' 95% intervals (where gnuplot is installed)
    if command -v gnuplot >/dev/null; then
      run plot plot "$W/rep"
      expect_rc 0
      for p in main_effects_max_amplitude_mm simulated_vs_reference_max_amplitude_mm; do
        grep -q '95% interval' "$W/rep/plots/$p.svg" || fail "plots/$p.svg draws no 95% interval of the replicates"
      done
    fi
    # --replicates 1 is today's sweep
    run plain doe --duration 1.2 --settle 0.4 --jobs 2 --no-rsm --out "$W/plain"
    run single doe --duration 1.2 --settle 0.4 --jobs 2 --no-rsm --replicates 1 --out "$W/single"
    cmp -s "$W/plain/results.csv" "$W/single/results.csv" || fail "--replicates 1 changed results.csv"
    ;;
  doe_replicates_refused)
    for r in 0 100001 x; do
      run bad doe --replicates "$r" --out "$W/rep"
      expect_rc 2
      err_is_error
      [ "$r" = x ] || err_has "--replicates: must be in [1, 100000] (got $r)"
      [ ! -e "$W/rep" ] || fail "output directory created by a refused --replicates $r"
    done
    run dem doe --soil-model dem --replicates 2 --out "$W/rep"
    expect_rc 2
    err_has "--replicates: the DEM mode's soil is its bed"
    [ ! -e "$W/rep" ] || fail "output directory created by a refused DEM --replicates"
    ;;
  doe_unknown_design)
    run doe doe --design taguchi --out "$W/doe"
    expect_rc 2; err_is_error; err_has "taguchi" "paper" "box-behnken" "full-factorial" "lhs"
    [ ! -e "$W/doe" ] || fail "output directory created by a failing run"
    ;;
  doe_bad_factors)
    printf '[[factor]]\nname = "v"\nkey = "velocity_m_per_s"\nlow = 2.5\nhigh = 1.39\n' >"$W/f.toml"
    run doe doe --design lhs --factors "$W/f.toml" --samples 4 --out "$W/doe"
    expect_rc 2; err_is_error; err_has "f.toml" "low"
    [ ! -e "$W/doe" ] || fail "output directory created by a failing run"
    ;;
  plot_run)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/run"
    expect_rc 0
    run plot plot "$W/run"
    expect_rc 0
    for p in frame_displacement spectrum arm_contact; do
      for ext in png svg; do [ -s "$W/run/plots/$p.$ext" ] || fail "plots/$p.$ext not written"; done
    done
    head -c 8 "$W/run/plots/spectrum.png" | od -An -c | grep -q 'P   N   G' || fail "spectrum.png is not a PNG"
    ;;
  plot_without_gnuplot)
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/run"
    NTSU_GNUPLOT=/nonexistent/gnuplot run plot plot "$W/run"
    expect_rc 2; err_is_error; err_has "gnuplot" "apt-get install gnuplot-nox"
    [ ! -e "$W/run/plots" ] || fail "plots/ created although gnuplot is missing"
    ;;
  field_validate)
    python3 - "$W/rec.csv" <<'PY'
import math, sys
with open(sys.argv[1], "w") as f:
    f.write("time_s,ch1\n")
    for i in range(8000):
        t = i / 1000
        f.write(f"{t:.3f},{9.81 - (2 * math.pi * 5.0) ** 2 * 0.003 * math.sin(2 * math.pi * 5.0 * t):.6f}\n")
PY
    run field field --input "$W/rec.csv" --window 1:7 --velocity 1.94 --out "$W/fld"
    expect_rc 0
    python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert abs(d["max_amplitude_mm"]-3.0)<0.09, d["max_amplitude_mm"]; assert abs(d["main_frequency_Hz"]-5.0)<0.2' "$W/fld/field.json" ||
      fail "field.json does not give back 3 mm at 5 Hz"
    run sim simulate --duration 1.5 --settle 0.5 --out "$W/sim"
    run val validate --field "$W/fld/field.json" --sim "$W/sim" --out "$W/val"
    expect_rc 0
    [ -s "$W/val/validation.csv" ] && [ -s "$W/val/validation.json" ] || fail "validation files not written"
    ;;
  field_bad_window)
    printf 'time_s,ch1\n0,1\n0.001,2\n0.002,3\n' >"$W/short.csv"
    run field field --input "$W/short.csv" --window 5:9 --out "$W/fld"
    expect_rc 2; err_is_error; err_has "short.csv"
    [ ! -e "$W/fld" ] || fail "output directory created by a failing run"
    ;;
  *)
    echo "unknown case '$CASE'" >&2
    exit 2
    ;;
esac
finish
