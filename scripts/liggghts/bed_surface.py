#!/usr/bin/env python3
"""Bed surface height of a settled LIGGGHTS dump, for placing the cone.

Mirrors shared/peers/liggghts/bed_surface.py (same definition): z_surf is the
mean, over 1 cm x 1 cm columns (leaving out the outer 1 cm next to the walls),
of the highest particle top max(z + r) in each column.

Usage: bed_surface.py DUMP [HALF_WIDTH=0.15]
Prints "z_surf particles" on one line (z_surf in metres).
"""
import sys


def read_atoms(path):
    """(radius, x, y, z) of every atom in the first snapshot of a 'custom' dump."""
    atoms = []
    with open(path) as f:
        cols = None
        for line in f:
            if cols is None:
                if line.startswith("ITEM: ATOMS"):
                    cols = {c: k for k, c in enumerate(line.split()[2:])}
                continue
            if line.startswith("ITEM:"):
                break
            p = line.split()
            atoms.append(tuple(float(p[cols[c]]) for c in ("radius", "x", "y", "z")))
    return atoms


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    atoms = read_atoms(sys.argv[1])
    half_w = float(sys.argv[2]) if len(sys.argv) > 2 else 0.15
    cell = 0.01
    n = int(round(2 * half_w / cell))
    top = {}
    for r, x, y, z in atoms:
        i = min(n - 1, max(0, int((x + half_w) / cell)))
        j = min(n - 1, max(0, int((y + half_w) / cell)))
        top[(i, j)] = max(top.get((i, j), float("-inf")), z + r)
    inner = [v for (i, j), v in top.items() if 1 <= i < n - 1 and 1 <= j < n - 1]
    if not inner:
        sys.exit("bed_surface.py: no particles away from the walls in %s" % sys.argv[1])
    print("%.6f %d" % (sum(inner) / len(inner), len(atoms)))


if __name__ == "__main__":
    main()
