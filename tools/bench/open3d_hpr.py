#!/usr/bin/python3
"""The peer for cloudsdf-bench: Open3D's hidden point removal over the same
50 views cloudsdf uses (a Fibonacci sphere of radius 2 around the cloud fitted
into the unit sphere), one hull per view, nothing else: no sign, no volume.

    /usr/bin/python3 tools/bench/open3d_hpr.py CLOUD.ply [--views 50] [--gamma 2]

Prints the points read, the union of the visible points and the seconds of
the HPR loop alone (reading and normalizing excluded). Time the whole process
beside `cloudsdf convert` pair by pair (docs/performance.md). Needs Debian's
python3-open3d or pip's open3d."""
import argparse
import math
import sys
import time

import numpy as np

try:
    import open3d as o3d
except ImportError:
    sys.exit("open3d_hpr.py: needs the open3d Python module")


def fibonacci_sphere(count, radius):
    golden = math.pi * (3.0 - math.sqrt(5.0))
    views = []
    for i in range(count):
        z = 1.0 - (2.0 * i + 1.0) / count
        r = math.sqrt(max(0.0, 1.0 - z * z))
        views.append((radius * r * math.cos(golden * i), radius * r * math.sin(golden * i), radius * z))
    return np.array(views)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cloud")
    ap.add_argument("--views", type=int, default=50)
    ap.add_argument("--gamma", type=float, default=2.0, help="HPR radius = 10^gamma * farthest point from the view")
    args = ap.parse_args()
    pcd = o3d.io.read_point_cloud(args.cloud)
    pts = np.asarray(pcd.points)
    if len(pts) < 4:
        sys.exit(f"open3d_hpr.py: {args.cloud}: fewer than 4 points")
    lo, hi = pts.min(0), pts.max(0)
    centre = 0.5 * (lo + hi)
    pts = (pts - centre) / np.linalg.norm(pts - centre, axis=1).max()
    pcd.points = o3d.utility.Vector3dVector(pts)
    t0 = time.perf_counter()
    seen = np.zeros(len(pts), dtype=bool)
    for c in fibonacci_sphere(args.views, 2.0):
        radius = 10.0 ** args.gamma * np.linalg.norm(pts - c, axis=1).max()
        _, idx = pcd.hidden_point_removal(c.tolist(), radius)
        seen[idx] = True
    seconds = time.perf_counter() - t0
    print(f"points {len(pts)}  visible {int(seen.sum())}  hpr_seconds {seconds:.3f}")


if __name__ == "__main__":
    main()
