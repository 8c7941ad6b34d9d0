#!/usr/bin/env python3
"""Write the cone penetrometer of the ntsu-vs-LIGGGHTS DEM benchmark as ASCII STL.

Mirrors shared/peers/liggghts/make_cone_stl.py (same geometry) with the study's
parameters: a 60-deg (30-deg half-angle) cone of base diameter 12.83 mm on a
shaft of the same diameter, in metres, apex at the origin, axis +z.

  cone_tip.stl    lateral surface of the cone (N_SEG facets); the base ring is
                  at z = h = r_b / tan(30 deg) = 11.111 mm
  cone_shaft.stl  cylinder from z = h to z = h + SHAFT_LENGTH, closed on top

Two meshes so that LIGGGHTS reports the tip force apart from the shaft force.
Usage: make_cone_stl.py [OUTDIR]   (default: current directory). No PyPI needed.
"""
import math
import os
import sys

BASE_DIAMETER = 12.83e-3   # m
HALF_ANGLE_DEG = 30.0      # 60 deg included angle
SHAFT_LENGTH = 0.25        # m: sticks out of the bed over the whole push
N_SEG = 48                 # facets around the circumference
SHAFT_DZ = 5.0e-3          # axial facet length of the shaft (keeps facet angles sane)

R_B = 0.5 * BASE_DIAMETER
H_CONE = R_B / math.tan(math.radians(HALF_ANGLE_DEG))


def ring(r, z):
    """N_SEG points on a circle of radius r at height z."""
    return [(r * math.cos(2 * math.pi * i / N_SEG), r * math.sin(2 * math.pi * i / N_SEG), z)
            for i in range(N_SEG)]


def facet(a, b, c):
    """Triangle (normal, a, b, c) with the right-hand normal of a -> b -> c."""
    u = [b[k] - a[k] for k in range(3)]
    v = [c[k] - a[k] for k in range(3)]
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    ln = math.sqrt(sum(x * x for x in n))
    return (tuple(x / ln for x in n), a, b, c)


def cone_facets():
    base = ring(R_B, H_CONE)
    out = [facet((0.0, 0.0, 0.0), base[(i + 1) % N_SEG], base[i]) for i in range(N_SEG)]
    for n, _, b, c in out:   # outward normals: away from the axis and downward
        assert n[0] * (b[0] + c[0]) + n[1] * (b[1] + c[1]) > 0 and n[2] < 0
    return out


def shaft_facets():
    nz = int(round(SHAFT_LENGTH / SHAFT_DZ))
    rings = [ring(R_B, H_CONE + k * SHAFT_LENGTH / nz) for k in range(nz + 1)]
    out = []
    for lo, hi in zip(rings, rings[1:]):
        for i in range(N_SEG):
            j = (i + 1) % N_SEG
            out.append(facet(lo[i], lo[j], hi[j]))
            out.append(facet(lo[i], hi[j], hi[i]))
    top = rings[-1]
    centre = (0.0, 0.0, H_CONE + SHAFT_LENGTH)
    out += [facet(centre, top[i], top[(i + 1) % N_SEG]) for i in range(N_SEG)]
    return out


def write_stl(path, name, facets):
    with open(path, "w") as f:
        f.write("solid %s\n" % name)
        for n, a, b, c in facets:
            f.write("  facet normal %.9e %.9e %.9e\n    outer loop\n" % n)
            for v in (a, b, c):
                f.write("      vertex %.9e %.9e %.9e\n" % v)
            f.write("    endloop\n  endfacet\n")
        f.write("endsolid %s\n" % name)


def main():
    outdir = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(outdir, exist_ok=True)
    tip, shaft = cone_facets(), shaft_facets()
    write_stl(os.path.join(outdir, "cone_tip.stl"), "cone_tip", tip)
    write_stl(os.path.join(outdir, "cone_shaft.stl"), "cone_shaft", shaft)
    print("cone: base diameter %.2f mm, included angle %.0f deg, height %.3f mm, %d facets; "
          "shaft: %.0f mm, %d facets"
          % (BASE_DIAMETER * 1e3, 2 * HALF_ANGLE_DEG, H_CONE * 1e3, len(tip),
             SHAFT_LENGTH * 1e3, len(shaft)))


if __name__ == "__main__":
    main()
