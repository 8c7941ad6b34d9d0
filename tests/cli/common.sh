# Shared helpers of the ntsu command-line tests; sourced by bad_input.sh and outputs.sh.
#
# Each script is called as: bash SCRIPT PATH_TO_NTSU CASE
# It works in a fresh temporary directory (removed on exit):
#   $T/work  the current directory of every ntsu run, and where the input cards and --out
#            directories of a case live (its listing is compared before and after a failing run)
#   $T/logs  stdout and stderr of the runs (kept outside the compared tree)

set -u
export LC_ALL=C
# OpenMP threads sleep when they wait: ctest runs cases side by side on few cores, where spinning
# threads of one DEM run starve the others (10-50x slower).
export OMP_WAIT_POLICY=PASSIVE

if [ $# -ne 2 ]; then
  echo "usage: bash $0 PATH_TO_NTSU CASE" >&2
  exit 2
fi
NTSU=$1
CASE=$2
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
SRC=$(cd "$HERE/../.." && pwd)                    # repository root
REF_UNIT=$SRC/field_data/units/reference_unit.toml
REF_SOIL=$SRC/field_data/soils/loam_ci018.toml

[ -x "$NTSU" ] || { echo "FAIL: ntsu executable '$NTSU' not found" >&2; exit 1; }
[ -r "$REF_UNIT" ] && [ -r "$REF_SOIL" ] || { echo "FAIL: shipped cards not found under $SRC" >&2; exit 1; }

T=$(mktemp -d "${TMPDIR:-/tmp}/ntsu-cli.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT
W=$T/work
L=$T/logs
mkdir -p "$W" "$L"
cd "$W" || exit 1

FAILURES=0
fail() {
  echo "FAIL [$CASE]: $*" >&2
  FAILURES=$((FAILURES + 1))
}
# Ends the case: exit 0 if no check failed.
finish() {
  if [ "$FAILURES" -ne 0 ]; then
    echo "case $CASE: $FAILURES check(s) failed" >&2
    exit 1
  fi
  echo "case $CASE: ok"
  exit 0
}

# run NAME ARGS...: runs ntsu ARGS in $W; sets RC, OUT_FILE, ERR_FILE. Kills a run after
# $RUN_TIMEOUT s (50 unless the script sets it), times $NTSU_TIMEOUT_SCALE (1; the sanitized
# suite of scripts/sanitize.sh sets 4).
run() {
  local name=$1
  shift
  OUT_FILE=$L/$name.out
  ERR_FILE=$L/$name.err
  timeout "$(( ${RUN_TIMEOUT:-50} * ${NTSU_TIMEOUT_SCALE:-1} ))" "$NTSU" "$@" >"$OUT_FILE" 2>"$ERR_FILE"
  RC=$?
  echo "--- ntsu $* -> exit $RC" >&2
  sed 's/^/    stderr: /' "$ERR_FILE" | head -n 30 >&2
}

expect_rc() {
  [ "$RC" -eq "$1" ] || fail "expected exit code $1, got $RC"
}

# Stderr checks (on the last run).
err_has() {  # fixed strings
  local s
  for s in "$@"; do
    grep -qF -- "$s" "$ERR_FILE" || fail "stderr does not contain '$s'"
  done
}
err_matches() {  # extended regular expressions
  local r
  for r in "$@"; do
    grep -qE -- "$r" "$ERR_FILE" || fail "stderr does not match /$r/"
  done
}
err_lacks() {  # fixed strings that must not appear
  local s
  for s in "$@"; do
    if grep -qF -- "$s" "$ERR_FILE"; then fail "stderr contains '$s'"; fi
  done
}
err_is_error() {  # the program's error format: first line "ntsu: error: ..."
  head -n 1 "$ERR_FILE" | grep -qE '^ntsu: error: .+' ||
    fail "stderr does not start with 'ntsu: error: ' (got: $(head -c 200 "$ERR_FILE"))"
}
out_empty() {
  [ ! -s "$OUT_FILE" ] || fail "stdout is not empty on failure: $(head -c 200 "$OUT_FILE")"
}

# no_temporaries DIR: no writer's temporary (.NAME.tmp-*) or probe left anywhere under DIR
no_temporaries() {
  local left
  left=$(find "$1" \( -name '.*.tmp-*' -o -name '.ntsu-probe-*' \) -print)
  [ -z "$left" ] || fail "temporaries left behind: $left"
}
# Listing of the work tree: type, path, size and content hash of every entry.
snapshot() {
  (cd "$W" && find . -mindepth 1 -printf '%y %p %s\n' | sort &&
     find . -type f -exec md5sum {} + | sort -k2)
}

# expect_bad_input RC CHECK_FUNCTION ARGS...
# Runs `ntsu simulate ARGS` three times: with --out at a path that does not exist, with --out an
# existing directory holding a user file, and without --out (default ntsu-out in the current
# directory). Each run must exit RC with an "ntsu: error:" message that passes CHECK_FUNCTION, print
# nothing on stdout, and leave the work tree exactly as it was: no output directory, no file.
expect_bad_input() {
  local rc=$1 check=$2
  shift 2
  mkdir -p "$W/existing_out"
  echo "user notes, must survive" >"$W/existing_out/notes.txt"
  local before
  before=$(snapshot)

  run fresh simulate "$@" --out "$W/new_out"
  expect_rc "$rc"; err_is_error; out_empty; "$check"
  [ ! -e "$W/new_out" ] || fail "--out $W/new_out was created by a failing run"

  run existing simulate "$@" --out "$W/existing_out"
  expect_rc "$rc"; err_is_error; out_empty; "$check"
  local listing
  listing=$(cd "$W/existing_out" && ls -A)
  [ "$listing" = "notes.txt" ] || fail "existing --out directory holds '$listing', expected only notes.txt"

  run default_out simulate "$@"
  expect_rc "$rc"; err_is_error; out_empty; "$check"
  [ ! -e "$W/ntsu-out" ] || fail "default output directory ntsu-out was created by a failing run"

  local after
  after=$(snapshot)
  if [ "$before" != "$after" ]; then
    fail "the failing runs changed the work tree:"
    diff <(echo "$before") <(echo "$after") >&2
  fi
}

# edited_card SOURCE NAME SED_SCRIPT...: writes $W/NAME, SOURCE edited by sed, and sets CARD to its
# path. Aborts the case if the edit changed nothing (the shipped card no longer has that line).
edited_card() {
  local source=$1 name=$2
  shift 2
  local sed_args=() e
  for e in "$@"; do sed_args+=(-e "$e"); done
  CARD=$W/$name
  sed "${sed_args[@]}" "$source" >"$CARD" || exit 1
  if cmp -s "$source" "$CARD"; then
    echo "test setup error: the edit of $name changed nothing" >&2
    exit 1
  fi
}
unit_card() { edited_card "$REF_UNIT" "$@"; }
soil_card() { edited_card "$REF_SOIL" "$@"; }

# Short runs where the physics does not matter.
SHORT=(--duration 0.3 --settle 0.1)

# expect_refused CHECK ARGS...: `ntsu ARGS` (any command) must exit 2 with an "ntsu: error:" message
# passing CHECK, print nothing on stdout and leave the work tree exactly as it was.
expect_refused() {
  local check=$1
  shift
  local before
  before=$(snapshot)
  run refused "$@"
  expect_rc 2; err_is_error; out_empty; "$check"
  local after
  after=$(snapshot)
  if [ "$before" != "$after" ]; then
    fail "the refused run changed the work tree:"
    diff <(echo "$before") <(echo "$after") >&2
  fi
}

# expect_refused_out CHECK ARGS...: expect_refused twice, for a command with an output directory:
# `ntsu ARGS --out DIR` with DIR a path that does not exist (it must not be created), then with DIR
# an existing directory holding a user file (it must keep exactly that file, unchanged).
expect_refused_out() {
  local check=$1
  shift
  mkdir -p "$W/existing_out"
  echo "user notes, must survive" >"$W/existing_out/notes.txt"
  expect_refused "$check" "$@" --out "$W/new_out"
  [ ! -e "$W/new_out" ] || fail "--out $W/new_out was created by a refused run"
  expect_refused "$check" "$@" --out "$W/existing_out"
  [ "$(cd "$W/existing_out" && ls -A)" = "notes.txt" ] ||
    fail "the existing --out directory holds more than notes.txt after a refused run"
}
