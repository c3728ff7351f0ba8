"""Blender (3.4, Debian's) imports a cloudsdf volume with `sdf` the grid it shows.

usage: blender -b --factory-startup --python-exit-code 1 --python blender_import.py -- FILE [R]
Raises (exit 1) when the import fails, a grid is missing, or the active grid
is not `sdf`; prints the grids Blender sees. Bounds: within the cube
[-1.5, 1.5]^3 (a normalized volume), or with R (a cloud-frame volume of an
object of radius R about the origin) within 1.5 R and beyond 1.5: in the
cloud's place, not the unit sphere.
"""
import sys

import bpy

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.object.volume_import(filepath=path)
ob = bpy.context.active_object
vol = ob.data
assert vol.grids.load(), f"Blender could not load {path}: {vol.grids.error_message}"
grids = [(g.name, g.data_type) for g in vol.grids]
active = vol.grids[vol.grids.active_index]
print(f"blender {bpy.app.version_string}: {path}: grids {grids}, active {active.name}, "
      f"bounds {[tuple(round(c, 3) for c in v) for v in (ob.bound_box[0], ob.bound_box[6])]}")
assert active.name == "sdf" and active.data_type == "FLOAT", f"active grid {active.name}"
assert ("sdf", "FLOAT") in grids
args = sys.argv[sys.argv.index("--") + 2:]
corners = [c for v in (ob.bound_box[0], ob.bound_box[6]) for c in v]
if args:
    r = float(args[0])
    assert all(-1.5 * r < c < 1.5 * r for c in corners), f"bounds beyond 1.5 R = {1.5 * r}"
    assert max(abs(c) for c in corners) > 1.5, "a cloud-frame volume shown in the unit cube"
else:
    assert all(-1.5 < c < 1.5 for c in corners), "bounds beyond the cube"
