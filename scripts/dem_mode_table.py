#!/usr/bin/env python3
"""The DEM-mode reference table: one row per finished `ntsu simulate --soil-model dem` run.

    python3 scripts/dem_mode_table.py [--keep OLD_TABLE] --out dem_mode_results.csv TEST=RUN_DIR [TEST=RUN_DIR ...]

Each RUN_DIR holds the summary.json of a finished DEM-mode run; TEST is its test number in the
study's design (field_data/reference/doe_design_paper.csv). The table is the layout that
`ntsu validate --against dem --results` reads: test, the three factors (the cone index is the level
that the bed's soil set stands for: scaled_1 0.12, calibrated 0.18, scaled_2 0.25 MPa, issue 11),
duration and settle, every metric of summary.json, then the run's provenance (bed set and SHA-256,
particles, DEM steps, ntsu version). Comment lines record the command and each run's inputs.
A run directory without a summary (unfinished) is refused: the table holds finished runs only.
"""
import argparse
import json
import os
import sys

SET_LEVEL_MPa = {"scaled_1": 0.12, "calibrated": 0.18, "scaled_2": 0.25}


def metric_keys(summary):
    """summary.json's metrics: the keys between 'inputs' and 'events', in metrics_json's order
    (studies/run/src/outputs.cpp run_summary)."""
    keys = list(summary.keys())
    return keys[keys.index("inputs") + 1:keys.index("events")]


def cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_table(path):
    """An earlier table: its columns, its rows (cells as written, test as an int) and its "# test N:"
    notes by test."""
    cols, rows, notes = None, [], {}
    try:
        lines = open(path).read().splitlines()
    except OSError as e:
        sys.exit(f"dem_mode_table.py: --keep {path}: {e}")
    for n, line in enumerate(lines, 1):
        if line.startswith("# test "):
            head = line[len("# test "):].split(":", 1)[0]
            if head.isdigit():
                notes.setdefault(int(head), []).append(line)
            continue
        if line.startswith("#") or not line.strip():
            continue
        cells = line.split(",")
        if cols is None:
            cols = cells
            continue
        if len(cells) != len(cols) or not cells[0].isdigit():
            sys.exit(f"dem_mode_table.py: --keep {path}:{n}: {len(cells)} cells, the header has {len(cols)} "
                     f"(or the test is not a number)")
        row = dict(zip(cols, cells))
        row["test"] = int(cells[0])
        rows.append(row)
    if cols is None:
        sys.exit(f"dem_mode_table.py: --keep {path}: no header line")
    return cols, rows, notes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="the table to write (CSV)")
    ap.add_argument("--keep", metavar="TABLE",
                    help="an earlier table of this layout: its rows (and their notes) are kept for the tests "
                         "that no TEST=RUN_DIR gives, so that a table grows run by run after the run "
                         "directories of its first rows are gone")
    ap.add_argument("runs", nargs="+", metavar="TEST=RUN_DIR")
    a = ap.parse_args()
    rows, notes = [], []
    for spec in a.runs:
        test, sep, d = spec.partition("=")
        if not sep or not test.isdigit() or int(test) < 1:
            sys.exit(f"dem_mode_table.py: '{spec}': expected TEST=RUN_DIR with a positive test number")
        f = os.path.join(d, "summary.json")
        try:
            s = json.load(open(f))
        except (OSError, ValueError) as e:
            sys.exit(f"dem_mode_table.py: {f}: {e} (is the run finished?)")
        if s.get("soil_model") != "dem":
            sys.exit(f"dem_mode_table.py: {f}: soil_model is {s.get('soil_model')!r}, not 'dem'")
        inp, dem = s["inputs"], s["dem"]
        st = inp  # the settings are flat in inputs
        bed_set = inp["bed_set"]
        if bed_set not in SET_LEVEL_MPa:
            sys.exit(f"dem_mode_table.py: {f}: bed set {bed_set!r} stands for no cone-index level "
                     f"(allowed: {', '.join(SET_LEVEL_MPa)})")
        row = {"test": int(test), "working_velocity_m_per_s": st["velocity_m_per_s"],
               "spring_stiffness_N_per_mm": st["ssc_N_per_mm"], "cone_index_MPa": SET_LEVEL_MPa[bed_set],
               "duration_s": st["duration_s"], "settle_s": st["settle_s"]}
        for m in metric_keys(s):
            row[m] = s[m]
        row.update({"bed_set": bed_set, "bed_sha256": inp["bed_sha256"], "particles_max": dem.get("particles_max"),
                    "dem_steps": dem.get("dem_steps"), "coupling_interval_s": inp["coupling_interval_s"],
                    "dem_step_s": inp["dem_step_s"], "threads": inp["threads"], "ntsu_version": s["ntsu_version"],
                    "status": "ok"})
        rows.append(row)
        notes.append(f"# test {test}: {f}: inputs {json.dumps(inp, sort_keys=True)}")
    tests = [r["test"] for r in rows]
    if len(set(tests)) != len(tests):
        sys.exit("dem_mode_table.py: a test number appears twice")
    cols = list(rows[0].keys())
    if a.keep:
        kept_cols, kept_rows, kept_notes = read_table(a.keep)
        if kept_cols != cols:
            sys.exit(f"dem_mode_table.py: --keep {a.keep}: its columns differ from the new runs' "
                     f"(a table of another ntsu version?); rebuild it from its run directories")
        for r in kept_rows:
            if r["test"] not in tests:
                rows.append(r)
                notes += kept_notes.get(r["test"], [])
    rows.sort(key=lambda r: r["test"])
    notes.sort(key=lambda n: int(n.split(":", 1)[0].split()[-1]))
    text = ["# The full DEM mode's runs (ntsu simulate --soil-model dem), one row per finished run; made by",
            "# scripts/dem_mode_table.py " + (f"--keep {a.keep} " if a.keep else "") + " ".join(a.runs[:1]) +
            (" ..." if len(a.runs) > 1 else ""),
            "# cone_index_MPa: the level the bed's soil set stands for (scaled_1 0.12, calibrated 0.18, scaled_2 0.25)"]
    text += notes
    text.append(",".join(cols))
    text += [",".join(cell(r[c]) for c in cols) for r in rows]
    tmp = a.out + ".part"
    with open(tmp, "w") as fh:
        fh.write("\n".join(text) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, a.out)
    print(f"wrote {a.out}: {len(rows)} runs")


if __name__ == "__main__":
    main()
