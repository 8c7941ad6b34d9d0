#!/usr/bin/env bash
# ntsu calibrate --forces (issue 11, item 1): the surrogate's force laws from tool tests in a
# coarse test bed (12 mm particles: tests/cli/dem_coarse.toml, --dem-step 1e-4): the report and
# the fitted card, a card that runs, the tests kept and reused (a deleted or torn record is redone
# and the table comes out byte-identical), bad input refused before any work.
#
# usage: bash dem_forces.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

RUN_TIMEOUT=200
COARSE=$HERE/dem_coarse.toml
make_bed() {
  run make_bed bed --params "$COARSE" --length 0.8 --width 0.3 --height 0.06 --seed 3 --threads 2 --no-progress --out bed.bed
  expect_rc 0
  [ -s bed.bed ] || { fail "no bed file"; finish; }
}
FORCES=(calibrate --forces --bed bed.bed --base-card "$REF_SOIL" --depths 10,25 --speeds 1.39,2.5 --sinkages 5,10
        --dem-step 1e-4 --threads 2)
# csv_value FILE TEST COLUMN: the value of COLUMN in TEST's row of forces.csv
csv_value() {
  awk -F, -v t="$2" -v c="$3" '/^#/ { next } !h { for (i = 1; i <= NF; i++) col[$i] = i; h = 1; next }
                                $1 == t { print $(col[c]) }' "$1"
}

case "$CASE" in
  fit)
    make_bed
    run fit "${FORCES[@]}" --report rep --out fitted.toml
    expect_rc 0
    for f in rep/forces.csv rep/force_fit.json rep/loading_pass.csv fitted.toml; do [ -s "$f" ] || fail "$f missing"; done
    # 4 opener and 4 wheel tests in the table, plus the pass and 9 records
    [ "$(grep -vc '^#' rep/forces.csv)" -eq 9 ] || fail "forces.csv does not hold a header and 8 tests"
    [ "$(ls rep/tests | wc -l)" -eq 9 ] || fail "rep/tests does not hold 9 records"
    # the opener's force rises with depth at both speeds; the wheels' with sinkage
    for v in 1.39 2.5; do
      a=$(csv_value rep/forces.csv "opener_d10_v$v" vertical_N); b=$(csv_value rep/forces.csv "opener_d25_v$v" vertical_N)
      awk -v a="$a" -v b="$b" 'BEGIN { exit !(a > 0 && b > a) }' || fail "opener at $v m/s: $a N at 10 mm, $b N at 25 mm"
    done
    a=$(csv_value rep/forces.csv gauge_wheels_z5_v2.5 vertical_N); b=$(csv_value rep/forces.csv gauge_wheels_z10_v2.5 vertical_N)
    awk -v a="$a" -v b="$b" 'BEGIN { exit !(a > 0 && b > a) }' || fail "gauge wheels: $a N at 5 mm, $b N at 10 mm"
    # the card holds the fitted coefficients and runs
    want=$(python3 -c 'import json,sys; f=json.load(open(sys.argv[1]))["fits"][0]; print([c["value"] for c in f["coefficients"] if c["key"]=="opener.bearing_coefficient"][0])' rep/force_fit.json)
    got=$(grep -m1 '^bearing_coefficient' fitted.toml | sed 's/.*= *//')
    awk -v a="$want" -v b="$got" 'BEGIN { exit !(a == b && a > 0) }' || fail "card bearing coefficient $got, fit $want"
    grep -q 'calibrate --forces' fitted.toml || fail "the card does not record its provenance"
    # its heterogeneity is the opener tests' fluctuation: sum sd F / sum F^2 over forces.csv's opener rows
    python3 - rep/forces.csv rep/force_fit.json fitted.toml "$REF_SOIL" <<'PY' || fail "the card's heterogeneity is not the opener tests' fluctuation"
import csv, json, re, sys
rows = [r for r in csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#")) if r["part"] == "opener"]
want = sum(float(r["vertical_sd_N"]) * float(r["vertical_N"]) for r in rows) / sum(float(r["vertical_N"]) ** 2 for r in rows)
fit = json.load(open(sys.argv[2]))["fluctuation"]
card = float(re.search(r"^coefficient_of_variation = (\S+)", open(sys.argv[3]).read(), re.M).group(1))
base = float(re.search(r"^coefficient_of_variation = (\S+)", open(sys.argv[4]).read(), re.M).group(1))
ok = fit["opener_tests"] == len(rows) == 4 and card == fit["coefficient_of_variation"] and abs(card - want) <= 1e-4 * want
ok = ok and card != base and fit["base_coefficient_of_variation"] == base
print(f"cv card {card} fit {fit['coefficient_of_variation']} from the table {want} base {base}")
sys.exit(0 if ok else 1)
PY
    grep -q 'bed_sha256' rep/force_fit.json || grep -q '"sha256"' rep/force_fit.json || fail "force_fit.json lacks the bed's checksum"
    run sim simulate --soil fitted.toml "${SHORT[@]}" --out s
    expect_rc 0
    # the loading pass went down and came up
    grep -q ',loading,' rep/loading_pass.csv && grep -q ',unloading,' rep/loading_pass.csv || fail "the pass lacks a phase"
    ;;

  resume)
    make_bed
    run first "${FORCES[@]}" --report rep --no-loading-pass
    expect_rc 0
    cp rep/forces.csv first.csv
    rm rep/tests/opener_d25_v2.5.json
    head -c 100 rep/tests/gauge_wheels_z5_v2.5.json >torn && mv torn rep/tests/gauge_wheels_z5_v2.5.json
    run again "${FORCES[@]}" --report rep --no-loading-pass
    expect_rc 0
    grep -q '2 run now, 6 reused' "$OUT_FILE" || fail "the rerun did not redo exactly the 2 missing or torn tests: $(head -n 1 "$OUT_FILE")"
    cmp -s first.csv rep/forces.csv || fail "forces.csv after the rerun differs from the first run's"
    # other inputs: nothing reused
    run other "${FORCES[@]}" --report rep --no-loading-pass --travel 0.15
    expect_rc 0
    grep -q '8 run now, 0 reused' "$OUT_FILE" || fail "tests of other inputs were reused: $(head -n 1 "$OUT_FILE")"
    ;;

  bad_input)
    make_bed
    c_bed() { err_has "--bed" "ntsu bed"; }
    expect_refused c_bed calibrate --forces --report rep
    c_rep() { err_has "--report"; }
    expect_refused c_rep calibrate --forces --bed bed.bed
    c_target() { err_has "--target" "not accepted with --forces"; }
    expect_refused c_target "${FORCES[@]}" --report rep --target x.csv
    c_deep() { err_has "--depths" "20 mm"; }
    expect_refused c_deep "${FORCES[@]}" --report rep --depths 10,45
    c_speed() { err_has "--speeds" "(0, 10]"; }
    expect_refused c_speed "${FORCES[@]}" --report rep --speeds -1
    c_step() { err_has "--dem-step"; }
    expect_refused c_step calibrate --forces --bed bed.bed --base-card "$REF_SOIL" --report rep --depths 10 --dem-step 0.01
    c_only() { err_has "--depths" "only with --forces"; }
    expect_refused c_only calibrate --target x.csv --depths 10
    c_set() { err_has "bed.bed" "scaled_1"; }
    expect_refused c_set "${FORCES[@]}" --report rep --set scaled_1
    c_card() { err_has "--base-card"; }
    expect_refused c_card calibrate --forces --bed bed.bed --report rep --dem-step 1e-4
    ;;
  *) fail "unknown case" ;;
esac
finish
