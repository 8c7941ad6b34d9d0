#!/usr/bin/env python3
"""Report of scripts/cross-code-cone.sh: ntsu vs LIGGGHTS cone index over several packings.

Usage: cross_code.py OUT_DIR   (provenance from the environment the shell script exports)

Reads OUT_DIR/ntsu/seed*/{cone_index.csv,summary.json} and OUT_DIR/liggghts/pack*/{DONE,
cone_force.txt,bed.txt,settled.dump.gz,settle.log,time_*.txt}. Writes OUT_DIR/cross_code.csv,
OUT_DIR/packings.csv and OUT_DIR/cross_code.md. Pure Python (no numpy).

One convention for both engines:
  depth = z_surf - (apex z + cone height): the cone BASE below the surface (0 = just submerged)
  CI    = vertical force on the cone tip / (pi 6.415^2 mm^2), window mean over +-2.5 mm
  z_surf: mean over 1 cm columns (outer 1 cm left out) of max(z + r) of the settled bed
"""
import glob
import gzip
import json
import math
import os
import re
import sys

BASE_D = 12.83e-3
AREA = math.pi * (0.5 * BASE_D) ** 2            # 1.2928e-4 m^2
H_CONE = 0.5 * BASE_D / math.tan(math.radians(30.0))   # 11.111 mm
HALF_WIN_MM = 2.5
R0 = 5e-3
MEAN_R3 = (1.05 ** 4 - 0.95 ** 4) / (4 * 0.10)  # E[(r/r0)^3] for r uniform on [0.95, 1.05] r0
BOX_AREA = 0.3 * 0.3


def window_mean(depths, ci, d):
    vals = [c for x, c in zip(depths, ci) if d - HALF_WIN_MM - 1e-9 <= x <= d + HALF_WIN_MM + 1e-9]
    return sum(vals) / len(vals) if vals else None


def mean_std(v):
    v = [x for x in v if x is not None]
    if not v:
        return None, None, 0
    m = sum(v) / len(v)
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else None
    return m, s, len(v)


def gnu_wall(path):
    try:
        for ln in open(path):
            if "Elapsed (wall clock)" in ln:
                s = 0.0
                for part in ln.split(": ", 1)[1].strip().split(":"):
                    s = s * 60 + float(part)
                return s
    except OSError:
        pass
    return None


def ntsu_packings(out):
    res = []
    for d in sorted(glob.glob(os.path.join(out, "ntsu", "seed*")), key=lambda p: int(re.sub(r"\D", "", os.path.basename(p)) or 0)):
        sj = os.path.join(d, "summary.json")
        if not os.path.exists(sj):
            continue
        s = json.load(open(sj))
        depth, ci, shaft = [], [], []
        for ln in open(os.path.join(d, "cone_index.csv")):
            if ln.startswith("#") or ln.startswith("depth"):
                continue
            p = ln.strip().split(",")
            depth.append(float(p[0]))
            ci.append(float(p[1]))
            shaft.append(float(p[4]))
        n = s.get("particles")
        h = s.get("bed_height_mm")
        walls = [gnu_wall(f) for f in sorted(glob.glob(os.path.join(d, "time*.txt")))]
        res.append(dict(engine="ntsu", id="seed%s" % s.get("seed"), seed=str(s.get("seed")), depth=depth, ci=ci,
                        shaft=shaft, particles=n, z_surf_mm=h,
                        phi=n * 4.0 / 3.0 * math.pi * R0 ** 3 * MEAN_R3 / (BOX_AREA * h * 1e-3) if n and h else None,
                        settle_s=s.get("settle_time_s"), ke_J=s.get("settled_kinetic_energy_J"),
                        at_rest=s.get("settled_to_rest"), wall_s=sum(w for w in walls if w) or None))
    return res


def liggghts_packings(out):
    res = []
    for d in sorted(glob.glob(os.path.join(out, "liggghts", "pack*")), key=lambda p: int(re.sub(r"\D", "", os.path.basename(p)) or 0)):
        if not os.path.exists(os.path.join(d, "DONE")):
            continue
        zsurf, count = open(os.path.join(d, "bed.txt")).read().split()
        zsurf = float(zsurf)
        seeds = dict(ln.split() for ln in open(os.path.join(d, "seeds.txt")) if ln.strip())
        depth, depth_apex, ci, shaft = [], [], [], []
        for ln in open(os.path.join(d, "cone_force.txt")):
            if ln.startswith("#") or not ln.strip():
                continue
            p = [float(v) for v in ln.split()]   # step fx fy fz sfx sfy sfz z_apex
            depth_apex.append((zsurf - p[7]) * 1e3)
            depth.append((zsurf - p[7] - H_CONE) * 1e3)
            ci.append(p[3] / AREA * 1e-6)
            shaft.append(p[6])
        # settled bed from the dump: exact solid volume; solid fraction of the core slab
        vs, n, core_v = 0.0, 0, 0.0
        lo, hi = 0.02, zsurf - 0.02
        with gzip.open(os.path.join(d, "settled.dump.gz"), "rt") as f:
            cols = None
            for ln in f:
                if cols is None:
                    if ln.startswith("ITEM: ATOMS"):
                        cols = {c: k for k, c in enumerate(ln.split()[2:])}
                    continue
                p = ln.split()
                r, z = float(p[cols["radius"]]), float(p[cols["z"]])
                v = 4.0 / 3.0 * math.pi * r ** 3
                vs += v
                n += 1
                if lo <= z <= hi:
                    core_v += v
        rest = ""
        ke = None
        steps = None
        try:
            txt = open(os.path.join(d, "settle.log")).read()
            m = re.findall(r"BENCH-REST step (\d+) mean KE per particle ([0-9.eE+-]+) J", txt)
            if m:
                steps, ke = int(m[-1][0]), float(m[-1][1]) * n
        except OSError:
            pass
        walls = [gnu_wall(os.path.join(d, f)) for f in ("time_settle.txt", "time_pen.txt")]
        res.append(dict(engine="liggghts", id=os.path.basename(d), seed="ins %s / pdd %s" % (seeds.get("seed_ins"), seeds.get("seed_pdd")),
                        depth=depth, depth_apex=depth_apex, ci=ci, shaft=shaft, particles=n, z_surf_mm=zsurf * 1e3,
                        phi=n * 4.0 / 3.0 * math.pi * R0 ** 3 * MEAN_R3 / (BOX_AREA * zsurf),
                        phi_exact=vs / (BOX_AREA * zsurf), phi_core=core_v / (BOX_AREA * (hi - lo)),
                        settle_s=steps * 5e-5 if steps else None, ke_J=ke, at_rest=None,
                        wall_s=sum(w for w in walls if w) or None))
    return res


def fmt(x, spec="%.4f"):
    return "n/a" if x is None else spec % x


def main():
    out = sys.argv[1]
    env = os.environ
    max_depth = float(env.get("MAX_DEPTH", "60"))
    nt = ntsu_packings(out)
    lg = liggghts_packings(out)
    grid = [5.0 * i for i in range(int(max_depth // 5) + 1)]
    rows = []
    for d in grid:
        a = mean_std([window_mean(p["depth"], p["ci"], d) for p in nt])
        b = mean_std([window_mean(p["depth"], p["ci"], d) for p in lg])
        c = mean_std([window_mean(p["depth_apex"], p["ci"], d) for p in lg])   # the peer's apex datum
        sa = mean_std([window_mean(p["depth"], p["shaft"], d) for p in nt])
        sb = mean_std([window_mean(p["depth"], p["shaft"], d) for p in lg])
        ratio = a[0] / b[0] if a[0] is not None and b[0] else None
        t = None
        if a[1] is not None and b[1] is not None:
            se = math.sqrt(a[1] ** 2 / a[2] + b[1] ** 2 / b[2])
            t = (a[0] - b[0]) / se if se > 0 else None
        ratio_apex = a[0] / c[0] if a[0] is not None and c[0] else None
        rows.append(dict(depth=d, a=a, b=b, c=c, sa=sa, sb=sb, ratio=ratio, t=t, ratio_apex=ratio_apex))

    with open(os.path.join(out, "cross_code.csv"), "w") as f:
        f.write("depth_mm,ntsu_mean_MPa,ntsu_std_MPa,ntsu_n,liggghts_mean_MPa,liggghts_std_MPa,liggghts_n,"
                "ratio_ntsu_to_liggghts,welch_t,agree_2se,liggghts_apexdatum_mean_MPa,liggghts_apexdatum_std_MPa,"
                "ratio_ntsu_to_liggghts_apexdatum,ntsu_shaft_N,liggghts_shaft_N\n")
        for r in rows:
            agree = "" if r["t"] is None else ("yes" if abs(r["t"]) < 2.0 else "no")
            vals = [r["depth"], r["a"][0], r["a"][1], r["a"][2], r["b"][0], r["b"][1], r["b"][2], r["ratio"], r["t"],
                    agree, r["c"][0], r["c"][1], r["ratio_apex"], r["sa"][0], r["sb"][0]]
            f.write(",".join("" if v is None else (v if isinstance(v, str) else ("%d" % v if isinstance(v, int) else "%.6g" % v))
                             for v in vals) + "\n")

    with open(os.path.join(out, "packings.csv"), "w") as f:
        f.write("engine,packing,seed,particles,z_surf_mm,solid_fraction_bulk,solid_fraction_core,settle_s,ke_at_rest_J,wall_s\n")
        for p in nt + lg:
            f.write("%s,%s,%s,%s,%.2f,%.4f,%s,%s,%s,%s\n" % (p["engine"], p["id"], p["seed"], p["particles"], p["z_surf_mm"],
                                                         p["phi"], fmt(p.get("phi_core")), fmt(p["settle_s"], "%.3f"),
                                                         fmt(p["ke_J"], "%.3g"), fmt(p["wall_s"], "%.0f")))

    L = []
    L.append("# Cone index: ntsu DEM vs LIGGGHTS-PUBLIC, unbonded peer bed, averaged over packings\n")
    L.append("| provenance | |\n|---|---|")
    L.append("| date | %s |" % __import__("datetime").datetime.now().astimezone().isoformat(timespec="seconds"))
    L.append("| command | `%s` |" % env.get("COMMAND", "n/a"))
    L.append("| ntsu | %s, binary %s (sha256 %s...), git %s (%s files changed in the work tree), params %s |" % (
        env.get("NTSU_VERSION", "n/a"), env.get("NTSU", "n/a"), env.get("NTSU_SHA", "n/a"), env.get("GIT_REV", "n/a"),
        env.get("GIT_DIRTY", "?"), env.get("PARAMS", "n/a")))
    L.append("| LIGGGHTS | Debian package liggghts %s (LIGGGHTS-PUBLIC 3.8.0), serial, decks scripts/liggghts/ |" % env.get("LIG_VERSION", "n/a"))
    L.append("| ntsu seeds | %s |" % (", ".join(p["seed"] for p in nt) or "none finished"))
    L.append("| LIGGGHTS seeds | %s |" % ("; ".join("%s: %s" % (p["id"], p["seed"]) for p in lg) or "none finished"))
    L.append("| packings finished | ntsu %d, LIGGGHTS %d (K = %s asked) |" % (len(nt), len(lg), env.get("K", "?")))
    L.append("")
    L.append("Depth = cone BASE below the bed surface (0 = cone just submerged), the same for both engines; "
             "CI = vertical force on the cone tip / %.4e m^2, window mean over +-%.1f mm; mean +- std over packings. "
             "t = Welch t of the difference (|t| < 2: agree within the packings' spread). The last column is "
             "LIGGGHTS with the peer tables' APEX datum (depth 0 = apex at the surface).\n" % (AREA, HALF_WIN_MM))
    L.append("| depth [mm] | ntsu CI [MPa] (n) | LIGGGHTS CI [MPa] (n) | ntsu / LIGGGHTS | t | agree | LIGGGHTS, apex datum [MPa] | ntsu / LIGGGHTS apex datum |")
    L.append("|---|---|---|---|---|---|---|---|")

    def ms(x):
        return "n/a" if x[0] is None else ("%.4f +- %s (%d)" % (x[0], fmt(x[1]), x[2]))
    for r in rows:
        agree = "" if r["t"] is None else ("yes" if abs(r["t"]) < 2.0 else "**no**")
        L.append("| %g | %s | %s | %s | %s | %s | %s | %s |" % (r["depth"], ms(r["a"]), ms(r["b"]), fmt(r["ratio"], "%.2f"),
                                                               fmt(r["t"], "%+.1f"), agree, ms(r["c"]), fmt(r["ratio_apex"], "%.2f")))
    # 0..MAX_DEPTH mean per packing
    def prof_mean(p, lo, hi):
        v = [c for x, c in zip(p["depth"], p["ci"]) if lo <= x <= hi]
        return sum(v) / len(v) if v else None
    L.append("")
    for lo, hi in ((0.0, 25.0), (25.0, max_depth), (0.0, max_depth)):
        a = mean_std([prof_mean(p, lo, hi) for p in nt])
        b = mean_std([prof_mean(p, lo, hi) for p in lg])
        t = None
        if a[1] is not None and b[1] is not None and (a[1] > 0 or b[1] > 0):
            t = (a[0] - b[0]) / math.sqrt(a[1] ** 2 / a[2] + b[1] ** 2 / b[2])
        L.append("Mean CI over %g..%g mm: ntsu %s MPa, LIGGGHTS %s MPa, ratio %s, t %s." % (
            lo, hi, ms(a), ms(b), fmt(a[0] / b[0] if a[0] is not None and b[0] else None, "%.2f"), fmt(t, "%+.1f")))
    L.append("\n## Settled beds\n")
    L.append("z_surf: the surface the depth is measured from (same definition on both sides). Bulk solid fraction = "
             "N (4/3) pi r0^3 E[(r/r0)^3] / (0.09 m^2 x z_surf), the same formula for both engines; LIGGGHTS core = "
             "solid volume of the particle centres in 20 mm..z_surf-20 mm over the slab volume (from the dump).\n")
    L.append("| engine | packing | seed(s) | particles | z_surf [mm] | solid fraction (bulk) | LIGGGHTS core | settled after [s] | KE at rest [J] | wall [s] |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for p in nt + lg:
        L.append("| %s | %s | %s | %s | %.2f | %.4f | %s | %s | %s | %s |" % (
            p["engine"], p["id"], p["seed"], p["particles"], p["z_surf_mm"], p["phi"], fmt(p.get("phi_core")),
            fmt(p["settle_s"], "%.2f"), fmt(p["ke_J"], "%.2g"), fmt(p["wall_s"], "%.0f")))
    for name, ps in (("ntsu", nt), ("LIGGGHTS", lg)):
        z = mean_std([p["z_surf_mm"] for p in ps])
        f = mean_std([p["phi"] for p in ps])
        if z[0] is not None:
            L.append("\n%s: z_surf %.2f +- %s mm, bulk solid fraction %.4f +- %s (%d packings)" % (
                name, z[0], fmt(z[1], "%.2f"), f[0], fmt(f[1]), z[2]))
    L.append("\nFiles: cross_code.csv (every 5 mm), packings.csv, ntsu/seed*/, liggghts/pack*/, runs.log.")
    open(os.path.join(out, "cross_code.md"), "w").write("\n".join(L) + "\n")
    print("\n".join(L[next(i for i, x in enumerate(L) if x.startswith("| depth [mm]")):]))


if __name__ == "__main__":
    main()
