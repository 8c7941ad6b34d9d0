#!/usr/bin/env python3
"""heterogeneity-probe.py: issue 11's physics review of the maximum amplitude.

Compares the opener's force fluctuation in the DEM tool tests (field_data/dem/forces/*/forces.csv:
the opener at constant depth and speed, each row's sd over its 1 ms means) with the heterogeneity
field of the shipped cards, and runs the surrogate on the 12 published runs with the cards' cv
replaced by another value (nothing refitted), against the published maximum amplitude.

    scripts/heterogeneity-probe.py [--cv 0.07] [--seeds 1,2,3] [--ntsu build/studies/ntsu]

Each surrogate run takes milliseconds; the cards are edited copies in a temporary folder.
"""
import argparse
import csv
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent
LEVELS = {0.12: ("loam_ci012", "scaled_1"), 0.18: ("loam_ci018", "calibrated"), 0.25: ("loam_ci025", "scaled_2")}


def rows_of(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def card_cv(text):
    try:
        return float(tomllib.loads(text)["heterogeneity"]["coefficient_of_variation"])
    except (KeyError, tomllib.TOMLDecodeError) as e:
        raise SystemExit("heterogeneity-probe.py: a card without heterogeneity.coefficient_of_variation (%s)" % e)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cv", type=float, default=0.07, help="the cv put in all three cards (default 0.07)")
    ap.add_argument("--seeds", default="1", help="seeds averaged per run, comma-separated (default 1)")
    ap.add_argument("--ntsu", default=str(ROOT / "build/studies/ntsu"))
    a = ap.parse_args()
    if not 0.0 <= a.cv <= 2.0:
        sys.exit("heterogeneity-probe.py: --cv must lie in [0, 2] (got %g)" % a.cv)
    try:
        seeds = [int(s) for s in a.seeds.split(",")]
    except ValueError:
        sys.exit("heterogeneity-probe.py: --seeds must be integers separated by commas (got %s)" % a.seeds)

    print("DEM tool tests: the opener's vertical force cv (sd / mean) at constant depth, by depth")
    for level, (card, soil_set) in sorted(LEVELS.items()):
        cvs = {}
        for r in rows_of(ROOT / "field_data/dem/forces" / soil_set / "forces.csv"):
            if r["part"] == "opener":
                cvs.setdefault(int(float(r["depth_mm"])), []).append(float(r["vertical_sd_N"]) / float(r["vertical_N"]))
        text = (ROOT / "field_data/calibrated" / (card + ".toml")).read_text()
        line = ", ".join("%d mm %.3f-%.3f" % (d, min(v), max(v)) for d, v in sorted(cvs.items()))
        print("  %s (%.2f MPa): %s; the shipped card's field: cv %.3f" % (soil_set, level, line, card_cv(text)))

    runs = rows_of(ROOT / "field_data/reference/doe_results_calibration.csv")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        cards = {}
        for level, (card, _) in LEVELS.items():
            text = (ROOT / "field_data/calibrated" / (card + ".toml")).read_text().splitlines()
            text = ["coefficient_of_variation = %r" % a.cv if l.startswith("coefficient_of_variation") else l for l in text]
            cards[level] = tmp / (card + ".toml")
            cards[level].write_text("\n".join(text) + "\n")
        print("\nsurrogate, maximum amplitude (mm), mean over seeds %s: shipped cv | cv %g | published" % (a.seeds, a.cv))
        err = {"card": [], "probe": []}
        for r in runs:
            got = {}
            for which in ("card", "probe"):
                amps = []
                for s in seeds:
                    cmd = [a.ntsu, "simulate", "--velocity", r["working_velocity_m_per_s"], "--ssc",
                           r["spring_stiffness_N_per_mm"], "--seed", str(s), "--out", str(tmp / "run")]
                    level = float(r["cone_index_MPa"])
                    cmd += ["--cone-index", r["cone_index_MPa"]] if which == "card" else ["--soil", str(cards[level])]
                    subprocess.run(cmd, check=True, capture_output=True)
                    m = json.loads((tmp / "run/summary.json").read_text())
                    amps.append(m.get("metrics", m)["max_amplitude_mm"])
                got[which] = statistics.mean(amps)
                err[which].append(abs(got[which] - float(r["max_amplitude_mm"])))
            print("  test %-3s %s m/s %s N/mm %s MPa: %6.2f | %6.2f | %s" % (
                r["test"], r["working_velocity_m_per_s"], r["spring_stiffness_N_per_mm"], r["cone_index_MPa"],
                got["card"], got["probe"], r["max_amplitude_mm"]))
        print("  MAE against the published amplitudes: shipped %.2f mm, cv %g: %.2f mm" % (
            statistics.mean(err["card"]), a.cv, statistics.mean(err["probe"])))


if __name__ == "__main__":
    main()
