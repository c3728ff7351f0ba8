#!/usr/bin/python3
"""Compare the grids of the .vdb files two folders hold under the same names
(e.g. two OUTPUT_HASHES_KEEP folders of tools/output_hashes.sh): for each
grid, the active voxels' coordinates and values, and the metadata keys and
values that differ. Reads with Debian's pyopenvdb, independently of cloudsdf.

    tools/compare_volumes.py before/ after/
"""
import os
import sys

import numpy as np
import pyopenvdb as vdb


def active(grid):
    coords, values = [], []
    for item in grid.citerOnValues():
        if item.count != 1:
            raise SystemExit(f"{grid.name}: an active tile")
        coords.append(item.min)
        values.append(item.value)
    return np.array(coords), np.array(values)


def grids(path):
    """Every grid pyopenvdb reads; only `sdf` from a file with point data
    grids (`convert --point-data-grids`), which pyopenvdb cannot read."""
    try:
        return {g.name: g for g in vdb.readAll(path)[0]}
    except TypeError:
        return {"sdf": vdb.read(path, "sdf")}


def main(a, b):
    same = True
    names = sorted(f for f in os.listdir(a) if f.endswith(".vdb") and os.path.exists(os.path.join(b, f)))
    for name in names:
        ga, gb = grids(os.path.join(a, name)), grids(os.path.join(b, name))
        for grid in sorted(set(ga) | set(gb)):
            if grid not in ga or grid not in gb:
                print(f"{name}: grid {grid} only in {'the first' if grid in ga else 'the second'}")
                same = False
                continue
            (ca, va), (cb, vb) = active(ga[grid]), active(gb[grid])
            values = ca.shape == cb.shape and np.array_equal(ca, cb) and np.array_equal(va, vb)
            ma, mb = ga[grid].metadata, gb[grid].metadata
            changed = sorted(k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k))
            print(f"{name} {grid}: {len(va)} active voxels, values {'identical' if values else 'DIFFER'}"
                  + (f"; metadata differs in {', '.join(changed)}" if changed else ""))
            same &= values
    return 0 if same else 1


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
