#!/usr/bin/env python3
"""The Python module's overhead over the C++ run (issue 14), in one command: the best time of the
default 2.5 s centre-point run from `ntsu bench` (C++, its own repeats) against the best time of
ntsu.simulate() with and without the time series, interleaved with fresh bench calls so that the
machine's drift hits both sides alike.

    PYTHONPATH=build/python python3 scripts/bench-python.py [--ntsu build/studies/ntsu] [--rounds 5]
"""
import argparse
import re
import subprocess
import time

import ntsu


def cpp_best_ms(exe, repeats):
    out = subprocess.run([exe, "bench", "--repeats", str(repeats)], check=True, capture_output=True, text=True).stdout
    return float(re.search(r"cvode: best ([0-9.]+) ms", out).group(1))


def py_best_ms(repeats, timeseries):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        ntsu.simulate(timeseries=timeseries)
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ntsu", default="build/studies/ntsu")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=20, help="runs per side and round")
    a = ap.parse_args()
    cpp = no_series = series = float("inf")
    for _ in range(a.rounds):
        cpp = min(cpp, cpp_best_ms(a.ntsu, a.repeats))
        no_series = min(no_series, py_best_ms(a.repeats, False))
        series = min(series, py_best_ms(a.repeats, True))
    print(f"ntsu {ntsu.__version__}: best of {a.rounds} x {a.repeats} runs (2.5 s centre point)")
    print(f"  C++ (ntsu bench)                 {cpp:8.3f} ms")
    print(f"  Python, timeseries=False         {no_series:8.3f} ms  ({100 * (no_series / cpp - 1):+.1f} %, goal <= +5 %)")
    print(f"  Python, timeseries=True          {series:8.3f} ms  ({100 * (series / cpp - 1):+.1f} %, goal <= +20 %)")


if __name__ == "__main__":
    main()
