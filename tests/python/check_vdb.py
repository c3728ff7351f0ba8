"""Independent reader: Debian's python3-openvdb opens a cloudsdf volume.

usage: check_vdb.py FILE I J K
prints: active_voxels value_at_ijk eps resolution
exit 77 when pyopenvdb is missing (the test skips).
"""
import sys

try:
    import pyopenvdb as vdb
except ImportError as e:  # pragma: no cover
    print(f"pyopenvdb missing: {e}", file=sys.stderr)
    sys.exit(77)

path, i, j, k = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
grid = vdb.read(path, "sdf")
meta = grid.metadata
for key in ("offset", "scale", "eps", "views", "resolution", "voxel_size", "band",
            "points_in", "points_filtered", "surface_points", "hpr_radius_sign",
            "hpr_radius_surface", "source", "cloudsdf_version"):
    if key not in meta:
        print(f"missing metadata {key}", file=sys.stderr)
        sys.exit(1)
if grid.gridClass != vdb.GridClass.LEVEL_SET:
    print(f"grid class {grid.gridClass}", file=sys.stderr)
    sys.exit(1)
acc = grid.getConstAccessor()
print(grid.activeVoxelCount(), repr(acc.getValue((i, j, k))), repr(meta["eps"]), meta["resolution"])
