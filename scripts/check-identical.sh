#!/usr/bin/env bash
# Checks that the default outputs of `ntsu simulate`, `ntsu doe` and `ntsu cone` are byte-identical
# between two builds (before and after a refactor), apart from version, provenance and wall-clock
# fields.
#
# usage: scripts/check-identical.sh (--baseline DIR | --old NTSU) [--new NTSU] [--skip-cone] [--keep]
#                                   [--lines N]
#   --baseline DIR  outputs of the old build, made as below: DIR/sim, DIR/doe, DIR/cone
#   --old NTSU      run this (old) executable to make the baseline (in a temporary directory)
#   --new NTSU      the executable to check (default: build/studies/ntsu of this repository)
#   --skip-cone     leave out ntsu cone (the default cone test takes 6-15 minutes)
#   --keep          keep the temporary directory (it is kept anyway when something differs)
#   --lines N       show at most N lines of each unified diff (default 40)
#
# Each build runs, in a fresh directory:
#   ntsu simulate --out sim;  ntsu doe --out doe;  ntsu cone --out cone
# Every file under sim/, doe/ (runs/*.json included) and cone/ is compared after normalizing only:
#   - the version: JSON key "ntsu_version" (at any depth), and "ntsu X.Y.Z" in '#' comment lines of
#     the CSV files and in the text reports;
#   - the provenance: the "inputs" block of a JSON file (at any depth: the unit, soil and settings of
#     the run, with their card provenance), top-level "settings", "unit" and "soil" blocks, and the
#     "# inputs: {...}" comment line of the CSV files;
#   - the wall-clock and performance fields: the "performance" block (threads, wall time, particle
#     steps per second, ...) and the keys "wall_time_s" and "particle_steps_per_s" at any depth.
# Everything else must be byte-identical: normalized values are cut out of the raw text in place, so
# the layout and the number formatting of the rest are compared as written. Other comment lines (e.g.
# '# seeding:', '# factors:', '# note:') are compared as they are.
#
# Prints "identical" (noting the provenance fields that differed and were ignored) or a unified diff
# per file. Exit status: 0 all identical, 1 some file differs or is missing, 2 bad usage, 3 a run
# failed.

set -u
export LC_ALL=C

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/.." && pwd)

usage() {
  sed -n '/^# usage:/,/^#   --lines/p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
}
die_usage() {
  echo "check-identical: error: $*" >&2
  usage
  exit 2
}

BASELINE=
OLD=
NEW=$REPO/build/studies/ntsu
SKIP_CONE=0
KEEP=0
LINES=40
while [ $# -gt 0 ]; do
  case "$1" in
    --baseline) [ $# -ge 2 ] || die_usage "--baseline needs a directory"; BASELINE=$2; shift 2 ;;
    --old) [ $# -ge 2 ] || die_usage "--old needs an executable"; OLD=$2; shift 2 ;;
    --new) [ $# -ge 2 ] || die_usage "--new needs an executable"; NEW=$2; shift 2 ;;
    --skip-cone) SKIP_CONE=1; shift ;;
    --keep) KEEP=1; shift ;;
    --lines) [ $# -ge 2 ] || die_usage "--lines needs a number"; LINES=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) die_usage "unknown argument '$1'" ;;
  esac
done

# Everything is checked before anything runs.
[ -n "$BASELINE" ] || [ -n "$OLD" ] || die_usage "give --baseline DIR or --old NTSU"
[ -n "$BASELINE" ] && [ -n "$OLD" ] && die_usage "give either --baseline or --old, not both"
[[ "$LINES" =~ ^[1-9][0-9]*$ ]] || die_usage "--lines must be a positive integer (got '$LINES')"
check_exe() {
  [ -f "$2" ] && [ -x "$2" ] || die_usage "$1 '$2' is not an executable file"
}
check_exe --new "$NEW"
NEW=$(cd "$(dirname "$NEW")" && pwd)/$(basename "$NEW")
if [ -n "$OLD" ]; then
  check_exe --old "$OLD"
  OLD=$(cd "$(dirname "$OLD")" && pwd)/$(basename "$OLD")
fi
COMMANDS=(sim doe)
[ "$SKIP_CONE" -eq 1 ] || COMMANDS+=(cone)
if [ -n "$BASELINE" ]; then
  [ -d "$BASELINE" ] || die_usage "--baseline '$BASELINE' is not a directory"
  BASELINE=$(cd "$BASELINE" && pwd)
  for c in "${COMMANDS[@]}"; do
    hint=
    [ "$c" = cone ] && hint=" (--skip-cone leaves out the cone test)"
    [ -d "$BASELINE/$c" ] || die_usage "--baseline '$BASELINE' has no $c/ directory$hint"
  done
fi
command -v python3 >/dev/null || { echo "check-identical: error: python3 not found" >&2; exit 2; }

TMP=$(mktemp -d "${TMPDIR:-/tmp}/check-identical.XXXXXX") || exit 2
cleanup() {
  if [ "$KEEP" -eq 1 ]; then echo "outputs kept in $TMP"; else rm -rf "$TMP"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# produce NTSU DIR: runs the three commands in DIR the way the baseline was made.
produce() {
  local ntsu=$1 dir=$2 c rc
  mkdir -p "$dir"
  for c in "${COMMANDS[@]}"; do
    local args
    case "$c" in
      sim) args=(simulate --out sim) ;;
      doe) args=(doe --out doe) ;;
      cone) args=(cone --out cone) ;;
    esac
    echo "running: (cd $dir && $ntsu ${args[*]})"
    local t0=$SECONDS
    (cd "$dir" && "$ntsu" "${args[@]}") >"$dir/$c.stdout" 2>"$dir/$c.stderr"
    rc=$?
    if [ "$rc" -ne 0 ]; then
      echo "check-identical: error: '$ntsu ${args[*]}' exited $rc:" >&2
      tail -n 20 "$dir/$c.stderr" >&2
      KEEP=1
      exit 3
    fi
    echo "  done in $((SECONDS - t0)) s"
  done
}

if [ -n "$OLD" ]; then
  produce "$OLD" "$TMP/old"
  BASELINE=$TMP/old
fi
produce "$NEW" "$TMP/new"

python3 - "$BASELINE" "$TMP/new" "$LINES" "${COMMANDS[@]}" <<'PY'
import difflib
import json
import os
import re
import sys

old_root, new_root, max_lines = sys.argv[1], sys.argv[2], int(sys.argv[3])
commands = sys.argv[4:]

VERSION_RE = re.compile(r"\bntsu v?[0-9]+\.[0-9]+(\.[0-9]+)?([-+~][0-9A-Za-z.+~-]*)?")
# JSON keys whose values are normalized: anywhere, or only as direct children of the root
ANYWHERE = {
    "ntsu_version": "<version>",
    "inputs": "<provenance>",
    "performance": "<performance>",
    "wall_time_s": "<wall-clock>",
    "particle_steps_per_s": "<wall-clock>",
}
AT_ROOT = {"settings": "<provenance>", "unit": "<provenance>", "soil": "<provenance>"}

decoder = json.JSONDecoder()
WS = " \t\n\r"


def skip_ws(s, i):
    while i < len(s) and s[i] in WS:
        i += 1
    return i


def json_spans(s):
    """Spans (start, end, path, placeholder) of the values to normalize in the JSON text s.
    Raises ValueError if s is not one JSON document."""
    spans = []

    def value(i, path, depth):
        i = skip_ws(s, i)
        if i >= len(s):
            raise ValueError("unexpected end of JSON")
        c = s[i]
        if c == "{":
            i = skip_ws(s, i + 1)
            if i < len(s) and s[i] == "}":
                return i + 1
            while True:
                i = skip_ws(s, i)
                if i >= len(s) or s[i] != '"':
                    raise ValueError(f"expected a key at offset {i}")
                key, i = json.decoder.scanstring(s, i + 1)
                i = skip_ws(s, i)
                if i >= len(s) or s[i] != ":":
                    raise ValueError(f"expected ':' at offset {i}")
                start = skip_ws(s, i + 1)
                end = value(start, path + "/" + key, depth + 1)
                ph = ANYWHERE.get(key) or (AT_ROOT.get(key) if depth == 0 else None)
                if ph:
                    # the outermost normalized span wins (inner spans are dropped below)
                    spans.append((start, end, path + "/" + key, ph))
                i = skip_ws(s, end)
                if i < len(s) and s[i] == ",":
                    i += 1
                    continue
                if i < len(s) and s[i] == "}":
                    return i + 1
                raise ValueError(f"expected ',' or '}}' at offset {i}")
        if c == "[":
            i = skip_ws(s, i + 1)
            if i < len(s) and s[i] == "]":
                return i + 1
            n = 0
            while True:
                i = value(i, f"{path}[{n}]", depth + 1)
                n += 1
                i = skip_ws(s, i)
                if i < len(s) and s[i] == ",":
                    i += 1
                    continue
                if i < len(s) and s[i] == "]":
                    return i + 1
                raise ValueError(f"expected ',' or ']' at offset {i}")
        _, end = decoder.raw_decode(s, i)  # a scalar
        return end

    end = value(0, "", 0)
    if skip_ws(s, end) != len(s):
        raise ValueError(f"extra data after the JSON document at offset {end}")
    spans.sort()
    outer = []
    for sp in spans:
        if outer and sp[0] < outer[-1][1]:
            continue  # inside a span already normalized
        outer.append(sp)
    return outer


def normalize_json(s):
    spans = json_spans(s)
    out, ignored, last = [], {}, 0
    for start, end, path, ph in spans:
        out.append(s[last:start])
        out.append('"' + ph + '"')
        ignored[path] = s[start:end]
        last = end
    out.append(s[last:])
    return "".join(out), ignored


def normalize_text(s, is_csv):
    """CSV files: '#' comment lines (version; the '# inputs:' line). Text reports: the version."""
    lines = s.splitlines(keepends=True)
    out, ignored = [], {}
    for n, line in enumerate(lines, 1):
        new = line
        if not is_csv or line.startswith("#"):
            what = "version"
            if is_csv and line.startswith("# inputs:"):
                new = "# inputs: <provenance>" + ("\n" if line.endswith("\n") else "")
                what = "# inputs:"
            else:
                new = VERSION_RE.sub("ntsu <version>", line)
            if new != line:
                ignored[f"line {n} ({what})"] = line
        out.append(new)
    return "".join(out), ignored


def normalize(path, as_text=False):
    """(normalized text or None if not UTF-8, raw bytes, {field: raw text ignored}, kind)"""
    with open(path, "rb") as f:
        raw = f.read()
    try:
        s = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None, raw, {}, "binary"
    if path.endswith(".json") and not as_text:
        try:
            text, ignored = normalize_json(s)
            return text, raw, ignored, "json"
        except ValueError as e:
            return None, raw, {}, f"not valid JSON: {e}"
    text, ignored = normalize_text(s, path.endswith(".csv"))
    return text, raw, ignored, "text"


def files_under(root):
    found = set()
    for d, _, names in os.walk(root):
        for name in names:
            found.add(os.path.relpath(os.path.join(d, name), root))
    return found


total = same = 0
for c in commands:
    old_dir, new_dir = os.path.join(old_root, c), os.path.join(new_root, c)
    old_files, new_files = files_under(old_dir), files_under(new_dir)
    natural = lambda r: (r.count(os.sep), [int(t) if t.isdigit() else t for t in re.split(r"([0-9]+)", r)])
    for rel in sorted(old_files | new_files, key=natural):
        name = f"{c}/{rel}"
        total += 1
        if rel not in new_files:
            print(f"{name}: MISSING in the new outputs")
            continue
        if rel not in old_files:
            print(f"{name}: ONLY in the new outputs (not in the baseline)")
            continue
        o_path, n_path = os.path.join(old_dir, rel), os.path.join(new_dir, rel)
        o_text, o_raw, o_ign, o_kind = normalize(o_path)
        n_text, n_raw, n_ign, n_kind = normalize(n_path)
        notes = [f"{side}: {k}" for side, k in (("baseline", o_kind), ("new", n_kind)) if k.startswith("not valid")]
        if notes:  # a JSON file that does not parse: both compared as text (version lines only)
            o_text, _, o_ign, _ = normalize(o_path, as_text=True)
            n_text, _, n_ign, _ = normalize(n_path, as_text=True)
        if o_raw == n_raw:
            print(f"{name}: identical")
            same += 1
            continue
        if o_text is not None and n_text is not None and o_text == n_text:
            keys = sorted(k for k in set(o_ign) | set(n_ign) if o_ign.get(k) != n_ign.get(k))
            print(f"{name}: identical (ignored differences in: {', '.join(keys)})")
            same += 1
            continue
        if o_text is None or n_text is None:
            print(f"{name}: DIFFERS (binary, {len(o_raw)} vs {len(n_raw)} bytes)")
            continue
        print(f"{name}: DIFFERS{' (' + '; '.join(notes) + ')' if notes else ''}")
        diff = difflib.unified_diff(o_text.splitlines(keepends=True), n_text.splitlines(keepends=True),
                                    fromfile=f"baseline/{name}", tofile=f"new/{name}", n=1)
        shown = 0
        for line in diff:
            if shown >= max_lines:
                print(f"  ... (diff cut at {max_lines} lines)")
                break
            if len(line) > 400:
                line = line[:400] + "...(line cut)\n"
            sys.stdout.write("  " + line if line.endswith("\n") else "  " + line + "\n")
            shown += 1

print(f"{same} of {total} files identical")
sys.exit(0 if same == total else 1)
PY
rc=$?
if [ "$rc" -ne 0 ]; then
  KEEP=1
  echo "check-identical: DIFFERENCES (baseline: $BASELINE, new: $NEW)" >&2
else
  echo "check-identical: all identical (baseline: $BASELINE, new: $NEW)"
fi
exit "$rc"
