#!/usr/bin/env python3
"""Leaf area across the paper's z-rotation augmentation (docs/area.md).

Each cloud is rotated about z by 2 pi k / K (k = 0 .. K-1, Open3D for the
PLY round trip), converted with `cloudsdf convert` (defaults) and measured
with `cloudsdf area --json`; prints the mean, min, max, spread and standard
deviation of the leaf area per cloud, as a Markdown table.

usage: rotation_area_study.py CLOUDSDF WORKDIR CLOUD.ply [CLOUD.ply ...]
       [--rotations 32] [--resolution 256]
"""
import argparse
import json
import math
import os
import subprocess

import numpy as np
import open3d as o3d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cloudsdf")
    ap.add_argument("workdir")
    ap.add_argument("clouds", nargs="+")
    ap.add_argument("--rotations", type=int, default=32)
    ap.add_argument("--resolution", type=int, default=256)
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    print("| cloud | mean leaf area | min | max | spread (max - min) / mean | std / mean |")
    print("|---|---|---|---|---|---|")
    for path in a.clouds:
        points = np.asarray(o3d.io.read_point_cloud(path).points)
        areas = []
        for k in range(a.rotations):
            t = 2 * math.pi * k / a.rotations
            rot = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
            ply = os.path.join(a.workdir, "rotated.ply")
            vdb = os.path.join(a.workdir, "rotated.vdb")
            o3d.io.write_point_cloud(ply, o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points @ rot.T)))
            subprocess.run([a.cloudsdf, "convert", ply, "-o", vdb, "--resolution", str(a.resolution), "--quiet"],
                           check=True)
            out = subprocess.run([a.cloudsdf, "area", vdb, "--json", "-q"], check=True, capture_output=True).stdout
            areas.append(json.loads(out)["leaf_area"])
        v = np.array(areas)
        print(f"| {os.path.basename(path)} | {v.mean():.5f} | {v.min():.5f} | {v.max():.5f} | "
              f"{100 * (v.max() - v.min()) / v.mean():.1f}% | {100 * v.std(ddof=1) / v.mean():.2f}% |", flush=True)


if __name__ == "__main__":
    main()
