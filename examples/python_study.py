#!/usr/bin/env python3
"""The study from Python: the paper design, its response surfaces (the study's Figs. 9-11) and the
DEM cone test, drawn with matplotlib. Run from the repository root after the build:

    PYTHONPATH=build/python python3 examples/python_study.py [--out DIR] [--quick]

It writes DIR/rsm_<response>.png (contours of each response over velocity and SSC, one panel per
cone-index level) and DIR/cone_index.png. --quick makes the cone test a small bed (seconds instead
of minutes)."""
import argparse
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ntsu  # noqa: E402

FACTORS = ["working_velocity_m_per_s", "spring_stiffness_N_per_mm", "cone_index_MPa"]
RESPONSES = {"seeding_intensity_mm": "seeding intensity (mm)", "vertical_force_N": "vertical force (N)",
             "max_amplitude_mm": "maximum amplitude (mm)"}


def predict(surface, study, x):
    """The fitted quadratic at actual factor values x (a dict name -> array), from its coded terms."""
    coded = {}
    for f in study["factors"]:
        coded[f["letter"]] = (x[f["name"]] - f["centre"]) / f["half_range"]
    y = 0.0
    for c in surface["coefficients"]:
        term = c["term"]
        value = np.ones_like(next(iter(coded.values())))
        if term != "Intercept":  # "A", "AB", "A^2": products of coded factors
            for letter, power in re.findall(r"([A-Z])(?:\^(\d))?", term):
                value = value * coded[letter] ** int(power or 1)
        y = y + c["estimate"] * value
    return y


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="ntsu-python-study")
    ap.add_argument("--quick", action="store_true", help="a small cone-test bed")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)

    table = ntsu.doe(design="paper")  # the study's 19 runs on the surrogate
    print(f"ntsu {ntsu.__version__}: {len(table)} runs of the paper design")
    study = ntsu.rsm(table, FACTORS, list(RESPONSES))
    v = np.linspace(1.39, 2.5, 60)
    s = np.linspace(2.0, 10.0, 60)
    V, S = np.meshgrid(v, s)
    for surface in study["surfaces"]:
        name = surface["response"]
        fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
        for ax, ci in zip(axes, (0.12, 0.18, 0.25)):
            Y = predict(surface, study, {FACTORS[0]: V, FACTORS[1]: S, FACTORS[2]: np.full_like(V, ci)})
            cs = ax.contourf(V, S, Y, levels=14, cmap="viridis")
            ax.contour(V, S, Y, levels=14, colors="k", linewidths=0.4)
            ax.set_title(f"cone index {ci} MPa")
            ax.set_xlabel("working velocity (m/s)")
            ax.set_ylabel("SSC (N/mm)")
            fig.colorbar(cs, ax=ax, label=RESPONSES[name])
        r2 = surface["fit"]["r_squared"]
        fig.suptitle(f"{RESPONSES[name]}: response surface of the paper design (R² {r2:.3f})")
        path = os.path.join(a.out, f"rsm_{name}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print("wrote", path)

    small = dict(bin_mm=(150, 150, 400), particles=3895) if a.quick else {}
    curve = ntsu.cone(set="calibrated", threads=2, **small)
    fig, ax = plt.subplots(figsize=(5.5, 6), constrained_layout=True)
    ax.plot(curve["ci_MPa"], curve["depth_mm"], lw=0.6, color="0.6", label="raw")
    ax.plot(curve["ci_smoothed_MPa"], curve["depth_mm"], lw=2, label="smoothed")
    ax.plot(curve["reading_ci_MPa"], curve["reading_depth_mm"], "o", label="readings")
    for level in (0.12, 0.18, 0.25):
        ax.axvline(level, ls="--", lw=0.8, color="k")
    ax.invert_yaxis()
    ax.set_xlabel("cone index (MPa)")
    ax.set_ylabel("depth (mm)")
    ax.set_title(f"DEM cone test, calibrated set (0-100 mm mean {curve['mean_0_100mm_MPa']:.3f} MPa)")
    ax.legend()
    path = os.path.join(a.out, "cone_index.png")
    fig.savefig(path, dpi=110)
    print("wrote", path)


if __name__ == "__main__":
    main()
