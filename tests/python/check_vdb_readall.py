"""Debian's python3-openvdb reads a default cloudsdf volume whole.

usage: check_vdb_readall.py FILE INFO_JSON
FILE: a volume from `cloudsdf convert` (default settings); INFO_JSON: its
`cloudsdf info --json`. Checks that readAll() and readAllGridMetadata()
take every grid, that `sdf` comes first (what Blender shows), its class,
metadata and values, and that the point lists decode to the stored counts.
Exit 0 on success, 1 on a failed check, 77 when pyopenvdb is missing (skip).
"""
import json
import sys

try:
    import numpy as np
    import pyopenvdb as vdb
except ImportError as e:  # pragma: no cover
    print(f"pyopenvdb or numpy missing: {e}", file=sys.stderr)
    sys.exit(77)

path, info_path = sys.argv[1], sys.argv[2]
with open(info_path) as f:
    info = json.load(f)
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print(f"FAIL: {what}", file=sys.stderr)


grids, file_meta = vdb.readAll(path)
names = [g.name for g in grids]
print("readAll:", names)
check(names[0] == "sdf", f"first grid is {names[0]}, not sdf")
check(sorted(names) == ["sdf", "source_points", "surface_points"], f"grids {names}")
metas = vdb.readAllGridMetadata(path)
check([g.name for g in metas] == names, "readAllGridMetadata lists the same grids")

sdf = grids[0]
check(isinstance(sdf, vdb.FloatGrid), "sdf is a FloatGrid")
check(sdf.gridClass == vdb.GridClass.LEVEL_SET, f"sdf class {sdf.gridClass}")
meta = sdf.metadata
for key, want in (("eps", info["eps"]), ("resolution", info["resolution"]), ("voxel_size", info["voxel_size"]),
                  ("scale", info["scale"]), ("points_in", info["points_in"])):
    check(key in meta and abs(float(meta[key]) - float(want)) <= 1e-12 * max(1.0, abs(float(want))),
          f"metadata {key} = {meta.get(key)} (info: {want})")
check(sdf.activeVoxelCount() == info["active_voxels"], f"active voxels {sdf.activeVoxelCount()} vs {info['active_voxels']}")
lo, hi = sdf.evalMinMax()
check(abs(lo - info["value_range"][0]) < 1e-6 and abs(hi - info["value_range"][1]) < 1e-6,
      f"value range {lo, hi} vs {info['value_range']}")
check(abs(sdf.background - info["band"]) < 1e-6, f"background {sdf.background} vs band {info['band']}")
# values: the band's interior at the centre of a sphere is -band, outside +band
acc = sdf.getConstAccessor()
check(acc.getValue((0, 0, 0)) < 0, "inside at the origin")
check(acc.getValue((10 * info["resolution"], 0, 0)) == sdf.background, "background far outside")


def decode(grid):
    """A point list back to points (docs/volume-format.md), in numpy."""
    n = int(grid.metadata["point_count"])
    h = float(grid.metadata["cell_size"])
    slots = np.arange(2 * n, dtype=np.int64)
    leaf, s = slots // 512, slots % 512
    ijk = np.stack([8 * (leaf % 1024) + s // 64, 8 * (leaf // 1024 % 1024) + (s // 8) % 8,
                    8 * (leaf // 1048576) + s % 8], axis=1)
    acc = grid.getConstAccessor()
    vals = np.array([acc.getValue(tuple(int(c) for c in p)) for p in ijk], dtype=np.float64)
    return (vals[0::2] + vals[1::2]) * h


for name, key in (("source_points", "cloud_points_stored"), ("surface_points", "surface_points_stored")):
    g = grids[names.index(name)]
    check(isinstance(g, vdb.Vec3SGrid), f"{name} is a Vec3SGrid")
    check(int(g.metadata["point_count"]) == info[key], f"{name}: {g.metadata['point_count']} points vs {info[key]}")
    pts = decode(g)
    r = np.linalg.norm(pts, axis=1)
    print(f"{name}: {len(pts)} points, |p| in [{r.min():.4f}, {r.max():.4f}]")
    # P_s lies in the unit sphere; the cloud too but for the points the
    # outlier filter removed before normalizing (the synthetic noise's)
    limit = 1.0 + 1e-6 if name == "surface_points" else 1.05
    check(len(pts) == info[key] and r.max() <= limit and r.min() > 0.9, f"{name} decodes onto the unit sphere")
sys.exit(1 if failures else 0)
