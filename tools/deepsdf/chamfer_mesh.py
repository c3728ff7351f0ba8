#!/usr/bin/env python3
"""DeepSDF's Chamfer distance (deep_sdf/metrics/chamfer.py: the mean squared
nearest distance each way, 30,000 points on each surface) of a mesh against
the true mesh a cloud was sampled from: how far a reconstruction, or our own
zero level set, lies from the truth rather than from our SurfaceSamples.

    /usr/bin/python3 tools/deepsdf/chamfer_mesh.py TRUE_MESH MESH NORMALIZATION.npz [--frame normalized|cloud]

MESH in DeepSDF's normalized frame (its reconstructions, `cloudsdf mesh
--normalized`; the default) is mapped by x / scale - offset first; in the
cloud's frame (`cloudsdf mesh`) it is taken as it is. Prints one JSON object:
the Chamfer in cloud units^2 and in normalized units^2 (times scale^2).
Needs python3-open3d and python3-scipy; the sampling is seeded.
"""
import argparse
import json

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree


def surface_points(path, count, seed):
    mesh = o3d.io.read_triangle_mesh(path)
    if len(mesh.triangles) == 0:
        raise SystemExit(f"chamfer_mesh.py: {path}: no triangles")
    o3d.utility.random.seed(seed)
    return np.asarray(mesh.sample_points_uniformly(count).points)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("truth")
    ap.add_argument("mesh")
    ap.add_argument("normalization", help="NormalizationParameters .npz (offset, scale)")
    ap.add_argument("--frame", choices=["normalized", "cloud"], default="normalized")
    ap.add_argument("--points", type=int, default=30000)
    args = ap.parse_args()
    truth = surface_points(args.truth, args.points, 1)
    mesh = surface_points(args.mesh, args.points, 2)
    with np.load(args.normalization) as p:
        offset, scale = p["offset"], float(p["scale"])
    if args.frame == "normalized":
        mesh = mesh / scale - offset
    to_mesh = cKDTree(mesh).query(truth)[0]
    to_truth = cKDTree(truth).query(mesh)[0]
    chamfer = float(np.mean(to_mesh ** 2) + np.mean(to_truth ** 2))
    print(json.dumps({"chamfer": chamfer, "chamfer_normalized": chamfer * scale * scale, "scale": scale}))


if __name__ == "__main__":
    main()
