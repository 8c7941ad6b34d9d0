#!/usr/bin/env bash
# ntsu bed: a tiny bed through the command line, its bed file and --check, interruption and --resume
# (a byte-identical bed file), the three sets' shared packing, bad options refused before any work
# (exit 2, nothing written), damaged or foreign bed files and checkpoints refused naming the file.
#
# usage: bash bed.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

# DEM runs take seconds, and longer when ctest runs cases side by side (its limit is 120 s)
RUN_TIMEOUT=110

TEMPLATE=$SRC/field_data/dem/study_calibrated.toml
# a tiny bed: 100 x 60 x 30 mm, about 200 particles (a second on one thread; two threads on so few
# particles are slow on a busy machine)
TINY_ANY=(bed --length 0.1 --width 0.06 --height 0.03 --no-progress)
TINY=("${TINY_ANY[@]}" --threads 1)

# flip_bytes FILE OFFSET...: inverts one byte at each OFFSET (the file keeps its size)
flip_bytes() {
  python3 - "$@" <<'PY'
import sys
path, offsets = sys.argv[1], [int(x) for x in sys.argv[2:]]
with open(path, "r+b") as f:
    for off in offsets:
        f.seek(off)
        b = f.read(1)
        f.seek(off)
        f.write(bytes([b[0] ^ 0xFF]))
PY
}
header_size() { head -n 1 "$1" | wc -c; }
payload() { tail -n +2 "$1"; }

# checked_bed FILE: a tiny bed into FILE (the case fails if it cannot be made)
tiny_bed() {
  run make "${TINY[@]}" --out "$1"
  expect_rc 0
  [ -s "$1" ] || { fail "no bed file $1"; finish; }
}

# refused_check FILE STRING...: `ntsu bed --check FILE` exits 2 naming FILE and every STRING
refused_check() {
  local file=$1
  shift
  check() { err_has "$@"; }
  local before
  before=$(snapshot)
  run check bed --check "$file"
  expect_rc 2; err_is_error; out_empty; err_has "$file" "$@"
  [ "$before" = "$(snapshot)" ] || fail "the refused check changed the work tree"
}

case "$CASE" in
  outputs)
    tiny_bed b.bed
    for s in "set calibrated" "particles" "bonds" "surface" "rest after" "particle-steps/s" "wrote b.bed" "sha256"; do
      grep -qF "$s" "$OUT_FILE" || fail "the report lacks '$s'"
    done
    [ "$(head -c 22 b.bed)" = '{"format":"ntsu-bed","' ] || fail "the bed file does not start with its header"
    [ ! -e b.bed.checkpoint.bin ] && [ ! -e b.bed.checkpoint.json ] || fail "the checkpoint of a finished bed was left behind"
    run check bed --check b.bed
    expect_rc 0
    grep -qF "checksums verified" "$OUT_FILE" || fail "--check does not say it verified the file"
    for k in '"format": "ntsu-bed"' '"payload_sha256"' '"provenance"' '"ntsu_version"' '"params"' '"seed": 1'; do
      grep -qF "$k" "$OUT_FILE" || fail "--check's header lacks $k"
    done
    run same bed --check b.bed --set calibrated
    expect_rc 0
    run file bed --check b.bed --params "$TEMPLATE"
    expect_rc 0
    ;;
  resume)
    run whole "${TINY[@]}" --out whole.bed
    expect_rc 0
    run part "${TINY_ANY[@]}" --threads 2 --out part.bed --stop-after-steps 1500
    expect_rc 130
    [ -s part.bed.checkpoint.bin ] && [ -s part.bed.checkpoint.json ] || fail "no checkpoint beside part.bed after an interruption"
    [ ! -e part.bed ] || fail "an interrupted run wrote the bed file"
    grep -q -- "--resume" "$OUT_FILE" || fail "the interruption message does not mention --resume"
    run again "${TINY[@]}" --out part.bed
    expect_rc 2; err_has "--resume" "part.bed.checkpoint.bin"
    run other "${TINY[@]}" --out part.bed --resume --seed 2
    expect_rc 2; err_has "other inputs"
    run other_set "${TINY[@]}" --out part.bed --resume --set scaled_1
    expect_rc 2; err_has "other inputs"
    run more "${TINY[@]}" --out part.bed --resume --stop-after-steps 1000
    expect_rc 130
    run resumed "${TINY[@]}" --out part.bed --resume
    expect_rc 0
    cmp -s whole.bed part.bed || fail "the resumed bed file differs from the uninterrupted one"
    [ ! -e part.bed.checkpoint.bin ] && [ ! -e part.bed.checkpoint.json ] || fail "the checkpoint was left behind"
    run none "${TINY[@]}" --out fresh.bed --resume
    expect_rc 2; err_has "no checkpoint"
    [ ! -e fresh.bed ] || fail "a refused resume wrote a bed"
    ;;
  sets_share_packing)
    run cal "${TINY[@]}" --set calibrated --out cal.bed
    expect_rc 0
    run s2 "${TINY[@]}" --set scaled_2 --out s2.bed
    expect_rc 0
    cmp -s <(payload cal.bed) <(payload s2.bed) || fail "the sets' particles and bonds differ"
    cmp -s cal.bed s2.bed && fail "the two sets' bed files are identical (their parameters should differ)"
    head -n 1 s2.bed | grep -qF '"normal_stiffness_per_area_N_per_m3":1700000.0' || fail "scaled_2's bond stiffness is not in its header"
    # bonded at the set's own calibrated scale (field_data/dem/bond_scales.toml), which the header records with its source
    want=$(awk '/^\[scaled_2\]/ { s = 1 } s && /^scale = / { print $3; exit }' "$SRC/field_data/dem/bond_scales.toml")
    got=$(head -n 1 s2.bed | grep -oE '"bond":\{[^}]*"scale":[0-9.eE+-]+' | sed 's/.*"scale"://')
    awk -v a="$want" -v b="$got" 'BEGIN { exit !(a != "" && a + 0 == b + 0 && a + 0 != 1) }' ||
      fail "scaled_2's bed is bonded at scale '$got', its calibrated scale is '$want'"
    head -n 1 s2.bed | grep -qF '"report":"field_data/dem/runs/scale_scaled_2"' || fail "the header does not say where the scale came from"
    run s2b "${TINY[@]}" --set scaled_2 --out s2b.bed --seed 2
    expect_rc 0
    cmp -s <(payload s2.bed) <(payload s2b.bed) && fail "another seed gave the same particles"
    ;;
  bad_options)
    mkdir -p adir
    params_file() { edited_card "$TEMPLATE" "$@"; }
    params_file neg.toml '/^\[soil\]$/,/^\[/{s/^shear_modulus_Pa = .*/shear_modulus_Pa = -7.9e5/}'
    refuse() {  # refuse STRING... -- ARGS...: exit 2, every STRING in the message, nothing written
      local want=()
      while [ "$1" != "--" ]; do want+=("$1"); shift; done
      shift
      WANT=("${want[@]}")
      check() { err_has "${WANT[@]}"; }
      expect_refused check "$@"
      [ ! -e new.bed ] && [ ! -e new.bed.checkpoint.bin ] || fail "a refused run wrote into the work tree"
    }
    refuse "--length" "must be in (0, 100] m" "got 0" -- bed --length 0 --out new.bed
    refuse "--width" "must be in (0, 100] m" "got -0.5" -- bed --width -0.5 --out new.bed
    refuse "--length" "(0, 100] m" -- bed --length 200 --out new.bed
    refuse "--height" "too small for the particles" -- bed --height 0.005 --out new.bed
    refuse "--length" "too small for the particles" -- bed --length 0.02 --out new.bed
    refuse "--length" "more than" -- bed --length 100 --width 100 --height 10 --out new.bed
    refuse "either --set or --params" -- bed --set scaled_1 --params "$TEMPLATE" --out new.bed
    refuse "--set" "loam" -- bed --set loam --out new.bed
    refuse "threads" "got -1" -- bed --threads -1 --out new.bed
    refuse "--checkpoint-every" "> 0" -- bed --checkpoint-every 0 --out new.bed
    refuse "--out" "required" -- bed --length 0.1
    refuse "adir" "is a directory" -- bed --out adir
    refuse "neg.toml" "soil.shear_modulus_Pa" -- bed --params neg.toml --out new.bed
    refuse "--seed" -- bed --seed -1 --out new.bed
    refuse "--check" "takes no other options" "--out" -- bed --check x.bed --out new.bed
    ;;
  corrupt)
    tiny_bed good.bed
    h=$(header_size good.bed)
    s=$(stat -c %s good.bed)
    cp good.bed flipped.bed; flip_bytes flipped.bed $((h + 100))
    refused_check flipped.bed "damaged" "SHA-256"
    cp good.bed bond.bed; flip_bytes bond.bed $((s - 3))
    refused_check bond.bed "damaged"
    cp good.bed header.bed; flip_bytes header.bed 200
    refused_check header.bed "damaged"
    head -c $((s - 8)) good.bed >short.bed
    refused_check short.bed "truncated"
    head -c $((h + (s - h) / 2)) good.bed >half.bed
    refused_check half.bed "truncated"
    printf 'depth_mm,ci_MPa\n0,0.1\n' >table.csv
    refused_check table.csv "not an ntsu bed file"
    : >empty.bed
    refused_check empty.bed "not an ntsu bed file"
    refused_check missing.bed "cannot open"
    ;;
  other_set)
    tiny_bed cal.bed
    before=$(snapshot)
    run other bed --check cal.bed --set scaled_1
    expect_rc 2; err_is_error; out_empty
    err_has "cal.bed" "set calibrated" "scaled_1" "bond.normal_stiffness_per_area_N_per_m3" "bond.critical_shear_stress_Pa"
    [ "$before" = "$(snapshot)" ] || fail "the refused check changed the work tree"
    ;;
  checkpoint_damaged)
    for damaged in checkpoint.bin checkpoint.json; do
      rm -f cp.bed*
      run part "${TINY[@]}" --out cp.bed --stop-after-steps 1000
      expect_rc 130
      [ -s "cp.bed.$damaged" ] || { fail "no cp.bed.$damaged after an interruption"; continue; }
      if [ "$damaged" = checkpoint.bin ]; then
        flip_bytes "cp.bed.$damaged" $(( $(stat -c %s "cp.bed.$damaged") / 2 ))
      else
        truncate -s 50 "cp.bed.$damaged"
      fi
      before=$(snapshot)
      run resumed "${TINY[@]}" --out cp.bed --resume --stop-after-steps 500
      expect_rc 2; err_is_error; out_empty; err_has "cp.bed.$damaged"
      [ ! -e cp.bed ] || fail "the refused resume wrote the bed"
      [ "$before" = "$(snapshot)" ] || fail "the refused resume changed the work tree"
    done
    ;;
  sigterm)
    # about 2,700 particles: several seconds on one thread, so that the signal comes while it settles
    "$NTSU" bed --length 0.3 --width 0.15 --height 0.05 --threads 1 --no-progress --out sig.bed >"$L/sig.out" 2>"$L/sig.err" &
    pid=$!
    sleep 1.5
    kill -TERM "$pid"
    wait "$pid"
    rc=$?
    [ "$rc" -eq 130 ] || fail "SIGTERM: expected exit 130, got $rc"
    [ -s sig.bed.checkpoint.bin ] || fail "SIGTERM left no checkpoint"
    [ ! -e sig.bed ] || fail "an interrupted run wrote the bed file"
    run resumed bed --length 0.3 --width 0.15 --height 0.05 --threads 1 --no-progress --out sig.bed --resume
    expect_rc 0
    [ -s sig.bed ] || fail "the resumed run wrote no bed file"
    ;;
  *)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
finish
