#!/usr/bin/env bash
# Positive command-line cases: help and version, the files of `ntsu simulate`, determinism,
# a reported solver failure, and user files in the output directory.
#
# usage: bash outputs.sh PATH_TO_NTSU CASE

source "$(dirname "${BASH_SOURCE[0]}")/common.sh" "$@"

command -v python3 >/dev/null || { echo "FAIL: python3 is needed" >&2; exit 1; }

# The project version from the top-level CMakeLists.txt: project(ntsu VERSION x.y.z ...).
project_version() {
  sed -nE 's/^project\(ntsu VERSION ([0-9]+\.[0-9]+\.[0-9]+).*/\1/p' "$SRC/CMakeLists.txt" | head -n 1
}

# check_run_outputs DIR DURATION: the three files and their content.
check_run_outputs() {
  local dir=$1 duration=$2 f
  for f in timeseries.csv events.csv summary.json; do
    [ -s "$dir/$f" ] || fail "$dir/$f missing or empty"
  done
  [ -s "$dir/summary.json" ] && [ -s "$dir/timeseries.csv" ] || return
  python3 - "$dir" "$duration" "$(project_version)" <<'EOF' || fail "output content checks failed"
import json, re, sys
d, duration, version = sys.argv[1], float(sys.argv[2]), sys.argv[3]
bad = []
s = json.load(open(f"{d}/summary.json"))
need = ["seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm", "main_frequency_Hz",
        "impacts", "impact_rate_per_s", "peak_contact_force_N", "time_on_stop_fraction",
        "frame_acceleration_rms_m_per_s2", "window_length_s", "frequency_resolution_Hz",
        "ntsu_version", "seed", "inputs"]
for k in need:
    if k not in s:
        bad.append(f"summary.json lacks key {k}")
for k in need[:11]:
    if k in s and not isinstance(s[k], (int, float)):
        bad.append(f"summary.json {k} is not a number: {s[k]!r}")
if s.get("ntsu_version") != version:
    bad.append(f"summary.json ntsu_version {s.get('ntsu_version')!r} != project version {version}")
if not isinstance(s.get("inputs"), dict) or s["inputs"].get("duration_s") != duration:
    bad.append(f"summary.json inputs do not record duration_s = {duration}")

for name in ("timeseries.csv", "events.csv"):
    lines = open(f"{d}/{name}").read().splitlines()
    prov = []
    while lines and lines[0].startswith("#"):
        prov.append(lines.pop(0))
    text = "\n".join(prov)
    if not prov:
        bad.append(f"{name}: no '#' provenance lines at the top")
    if f"ntsu {version}" not in text:
        bad.append(f"{name}: provenance does not record the version ntsu {version}")
    if not re.search(r"\bseed\b\D*" + str(s.get("seed")) + r"\b", text):
        bad.append(f"{name}: provenance does not record the seed {s.get('seed')}")
    m = re.search(r"inputs:\s*(\{.*\})", text)
    if not m:
        bad.append(f"{name}: provenance does not record the inputs")
    elif json.loads(m.group(1)) != s.get("inputs"):
        bad.append(f"{name}: provenance inputs differ from summary.json inputs")
    if name == "timeseries.csv":
        header = lines[0].split(",")
        unit = re.compile(r"_(s|ms|m|mm|deg|rad|N|Nm|m_per_s|m_per_s2|Hz|Pa|MPa|kg)$")
        for c in header:
            if not unit.search(c):
                bad.append(f"timeseries.csv column {c!r} has no unit suffix")
        rows = lines[1:]
        expect = round(duration * 1000) + 1
        if len(rows) != expect:
            bad.append(f"timeseries.csv has {len(rows)} data rows, expected {expect}")
        for i, r in enumerate(rows):
            if len(r.split(",")) != len(header):
                bad.append(f"timeseries.csv row {i} has {len(r.split(','))} fields, header {len(header)}")
                break
        if rows and abs(float(rows[-1].split(",")[0]) - duration) > 1e-9:
            bad.append(f"timeseries.csv last time {rows[-1].split(',')[0]} != duration {duration}")
for b in bad:
    print("   ", b, file=sys.stderr)
sys.exit(1 if bad else 0)
EOF
}

case "$CASE" in

  help)
    run help --help
    expect_rc 0
    grep -q "simulate" "$OUT_FILE" || fail "ntsu --help does not list the simulate subcommand"
    grep -q "bench" "$OUT_FILE" || fail "ntsu --help does not list the bench subcommand"
    grep -q -- "--version" "$OUT_FILE" || fail "ntsu --help does not list --version"
    ;;

  version)
    run version --version
    expect_rc 0
    v=$(project_version)
    [ -n "$v" ] || fail "cannot read the project version from $SRC/CMakeLists.txt"
    grep -qxE 'ntsu [0-9]+\.[0-9]+\.[0-9]+' "$OUT_FILE" || fail "--version prints '$(cat "$OUT_FILE")'"
    [ "$(cat "$OUT_FILE")" = "ntsu $v" ] || fail "--version prints '$(cat "$OUT_FILE")', project version is $v"
    ;;

  simulate_help)
    run simulate_help simulate --help
    expect_rc 0
    # Every option, and the unit of each dimensional one, within that option's help entry.
    python3 - "$OUT_FILE" <<'EOF' || fail "simulate --help is incomplete"
import re, sys
text = open(sys.argv[1]).read()
entries, cur = {}, None
for line in text.splitlines():
    m = re.match(r"^\s{1,4}(-\w,)?(--[\w-]+)", line)
    if m:
        cur = m.group(2)
        entries[cur] = line
    elif cur and line.startswith("      "):
        entries[cur] += " " + line.strip()
    else:
        cur = None
units = {
    "--unit": None, "--soil": None, "--cone-index": "MPa", "--velocity": "m/s",
    "--velocity-kmh": "km/h", "--ssc": "N/mm", "--duration": "(s)", "--settle": "(s)",
    "--seed": None, "--roughness": None, "--integrator": None, "--contact-law": None,
    "--out": None, "--heterogeneity": None, "--sample-rate": "Hz", "--max-step": "(s)",
    "--rtol": None,
}
bad = []
for opt, unit in units.items():
    if opt not in entries:
        bad.append(f"option {opt} not in simulate --help")
    elif unit and unit not in entries[opt]:
        bad.append(f"help of {opt} does not give its unit {unit}: {entries[opt]!r}")
for name in ["cvode", "gsl", "linear-damped", "hunt-crossley", "lankarani-nikravesh", "flores"]:
    if name not in text:
        bad.append(f"simulate --help does not name {name}")
for b in bad:
    print("   ", b, file=sys.stderr)
sys.exit(1 if bad else 0)
EOF
    ;;

  simulate_outputs)
    run sim simulate --out "$W/out" --duration 1.5 --settle 0.5
    expect_rc 0
    grep -q "wrote" "$OUT_FILE" || fail "stdout does not report the written files"
    check_run_outputs "$W/out" 1.5
    listing=$(cd "$W/out" 2>/dev/null && ls -A | tr '\n' ' ')
    [ "$listing" = "events.csv summary.json timeseries.csv " ] ||
      fail "output directory holds '$listing' (temporary or probe files left?)"
    [ "$(cd "$W" && ls -A | tr '\n' ' ')" = "out " ] || fail "the run wrote outside --out"
    ;;

  out_created)
    # --out is created with its missing parents.
    run sim simulate --out "$W/a/b/c" "${SHORT[@]}"
    expect_rc 0
    for f in timeseries.csv events.csv summary.json; do
      [ -s "$W/a/b/c/$f" ] || fail "$W/a/b/c/$f missing"
    done
    ;;

  velocity_kmh)
    run sim simulate --out "$W/out" --velocity-kmh 7.2 "${SHORT[@]}"
    expect_rc 0
    python3 -c 'import json,sys; v=json.load(open(sys.argv[1]))["inputs"]["velocity_m_per_s"]; sys.exit(0 if abs(v-2.0)<1e-9 else 1)' \
      "$W/out/summary.json" || fail "--velocity-kmh 7.2 is not recorded as 2 m/s"
    ;;

  determinism)
    args=(--duration 1.5 --settle 0.5)
    run first simulate --out "$W/run1" "${args[@]}"
    expect_rc 0
    run second simulate --out "$W/run2" "${args[@]}"
    expect_rc 0
    run seed2 simulate --out "$W/seed2" "${args[@]}" --seed 2
    expect_rc 0
    for f in summary.json timeseries.csv events.csv; do
      cmp -s "$W/run1/$f" "$W/run2/$f" || fail "$f differs between two identical runs"
    done
    cmp -s "$W/run1/summary.json" "$W/seed2/summary.json" && fail "--seed 2 gives the same summary.json"
    # Not only the recorded seed: the metrics themselves must change with the fields.
    python3 - "$W/run1/summary.json" "$W/seed2/summary.json" <<'EOF' || fail "--seed 2 leaves every metric unchanged"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
keys = ["seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm", "frame_acceleration_rms_m_per_s2"]
sys.exit(0 if any(a[k] != b[k] for k in keys) else 1)
EOF
    ;;

  replicates)
    # --replicates 4: the files are seed 1's run; summary.json's statistics are those of the runs
    # on seeds 1-4 made one by one
    args=(--duration 1.5 --settle 0.5)
    run rep simulate --out "$W/rep" "${args[@]}" --replicates 4
    expect_rc 0
    for s in 1 2 3 4; do
      run "seed$s" simulate --out "$W/seed$s" "${args[@]}" --seed "$s"
      expect_rc 0
    done
    cmp -s "$W/rep/timeseries.csv" "$W/seed1/timeseries.csv" || fail "the replicated run's time series is not seed 1's"
    python3 - "$W" <<'EOF' || fail "replicate statistics differ from the four runs"
import json, math, statistics, sys
w = sys.argv[1]
r = json.load(open(f"{w}/rep/summary.json"))["replicates"]
runs = [json.load(open(f"{w}/seed{s}/summary.json")) for s in (1, 2, 3, 4)]
assert r["count"] == 4 and r["seeds"] == [1, 4]
for k in ("seeding_intensity_mm", "vertical_force_N", "max_amplitude_mm"):
    v = [x[k] for x in runs]
    m = r["metrics"][k]
    assert abs(m["mean"] - sum(v) / 4) <= 1e-12 * abs(m["mean"]), k
    assert abs(m["std"] - statistics.stdev(v)) <= 1e-9 * max(1e-300, m["std"]), k
    half = 3.182446305284263 * statistics.stdev(v) / 2  # t(0.975, 3) sd / sqrt(4)
    assert abs(m["ci95"][1] - m["mean"] - half) <= 1e-9 * max(1.0, half), k
    assert m["min"] == min(v) and m["max"] == max(v), k
EOF
    ;;

  solver_failure)
    # Valid by the validator (pivot damping only needs to be finite and >= 0), but so stiff that
    # CVODE's corrector cannot converge: the run must report the failure, not crash or hang.
    unit_card stiff.toml '/^\[linkage\]$/,/^\[/{s/^pivot_damping_N_m_s_per_rad *=.*/pivot_damping_N_m_s_per_rad = 1e300/}'
    mkdir -p "$W/existing_out"
    echo "user notes" >"$W/existing_out/notes.txt"
    before=$(snapshot)
    run fresh simulate --unit "$CARD" "${SHORT[@]}" --out "$W/new_out"
    expect_rc 3
    err_matches '^ntsu: (error|solver failure): ' 't = [-+0-9.eE]+' 'state'
    out_empty
    [ ! -e "$W/new_out" ] || fail "a failed run created its --out directory"
    run existing simulate --unit "$CARD" "${SHORT[@]}" --out "$W/existing_out"
    expect_rc 3
    err_matches 't = ' 'state'
    [ "$(cd "$W/existing_out" && ls -A)" = "notes.txt" ] || fail "a failed run wrote into --out"
    [ "$before" = "$(snapshot)" ] || fail "the failed runs changed the work tree"
    ;;

  user_files_survive)
    mkdir -p "$W/out"
    echo "field notes 2024, row 7" >"$W/out/notes.txt"
    run bad simulate --out "$W/out" --velocity 12 "${SHORT[@]}"
    expect_rc 2
    [ "$(cd "$W/out" && ls -A)" = "notes.txt" ] || fail "bad-input run changed the --out directory"
    run good simulate --out "$W/out" --duration 0.6 --settle 0.2
    expect_rc 0
    [ "$(cat "$W/out/notes.txt")" = "field notes 2024, row 7" ] || fail "notes.txt changed or removed"
    listing=$(cd "$W/out" && ls -A | tr '\n' ' ')
    [ "$listing" = "events.csv notes.txt summary.json timeseries.csv " ] ||
      fail "output directory holds '$listing'"
    check_run_outputs "$W/out" 0.6
    # A second run replaces the outputs and still keeps the user file.
    run again simulate --out "$W/out" --duration 0.6 --settle 0.2 --seed 3
    expect_rc 0
    [ "$(cat "$W/out/notes.txt")" = "field notes 2024, row 7" ] || fail "notes.txt changed by the rerun"
    python3 -c 'import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))["seed"]==3 else 1)' \
      "$W/out/summary.json" || fail "the rerun did not replace summary.json"
    ;;

  bench_long)
    # ntsu bench times the end-to-end long run (issue 12) and reports it; its files go to a
    # temporary directory that is removed afterwards. Bad values are refused before any work.
    mkdir -p "$W/tmp"
    TMPDIR=$W/tmp run long bench --repeats 1 --long-duration 3
    expect_rc 0
    grep -qE 'long run \(3 s simulated, .* best of 3 [0-9.]+ s -> [0-9]+x real time.*the run [0-9.]+ s' "$OUT_FILE" ||
      fail "bench does not report the long run (got: $(grep long "$OUT_FILE" | head -c 300))"
    [ -z "$(ls -A "$W/tmp")" ] || fail "bench left files in TMPDIR: $(ls -A "$W/tmp")"
    TMPDIR=$W/tmp run none bench --repeats 1 --long-duration 0
    expect_rc 0
    if grep -q 'long run' "$OUT_FILE"; then fail "--long-duration 0 still timed the long run"; fi
    for bad in "--long-duration 0.5" "--long-duration 4000" "--long-duration -1" "--long-duration nan"; do
      # shellcheck disable=SC2086
      run badlong bench --repeats 1 $bad
      expect_rc 2
      err_is_error
      err_has "--long-duration"
      out_empty
    done
    run demlong bench --dem --long-duration 5
    expect_rc 2
    err_has "--long-duration" "not with --dem"
    out_empty
    ;;

  *)
    echo "unknown case '$CASE'" >&2
    exit 2
    ;;
esac

finish
