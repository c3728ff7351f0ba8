#!/usr/bin/env python3
"""Independent reader: Debian's python3-open3d opens a mesh written by
`cloudsdf mesh` and checks that it is watertight, edge-manifold, consistently
oriented, and has the expected vertex and triangle counts.

usage: check_mesh_open3d.py MESH [VERTICES TRIANGLES]
Prints "watertight True|False", the counts, area and volume; exit 1 on a
failed check."""
import sys

import open3d as o3d


def main():
    path = sys.argv[1]
    mesh = o3d.io.read_triangle_mesh(path)
    nv, nf = len(mesh.vertices), len(mesh.triangles)
    watertight = mesh.is_watertight()
    manifold = mesh.is_edge_manifold(allow_boundary_edges=False)
    oriented = mesh.is_orientable()
    print(f"vertices {nv} triangles {nf}")
    print(f"watertight {watertight} edge_manifold {manifold} orientable {oriented}")
    print(f"area {mesh.get_surface_area():.9g}")
    ok = nf > 0 and watertight and manifold and oriented
    if ok:
        print(f"volume {mesh.get_volume():.9g}")
    if len(sys.argv) >= 4:
        ev, ef = int(sys.argv[2]), int(sys.argv[3])
        if (nv, nf) != (ev, ef):
            print(f"expected vertices {ev} triangles {ef}")
            ok = False
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
