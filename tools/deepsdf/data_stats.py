#!/usr/bin/env python3
"""Facts about a DeepSDF data directory (`cloudsdf preprocess` output or
DeepSDF's own), per shape, as JSON: the share of SdfSamples at exactly the
band limit (|sdf| equal to its largest value), beyond the unit sphere, beyond
the cube [-1,1]^3 (what DeepSDF's uniform samples and its create_mesh grid
cover), the largest |sdf|, and for SurfaceSamples: how far they lie from the
unit sphere once normalized with NormalizationParameters, (x + offset) * scale,
and whether they look normalized already (all within radius 1.1 while the
normalization is not the identity).

    /usr/bin/python3 tools/deepsdf/data_stats.py DATA_DIR
"""
import glob
import json
import os
import sys

import numpy as np


def ply_points(path):
    with open(path, "rb") as f:
        header, n, props, binary = [], 0, [], False
        while True:
            line = f.readline().decode("ascii").strip()
            header.append(line)
            if line.startswith("format"):
                binary = "binary_little_endian" in line
            elif line.startswith("element vertex"):
                n = int(line.split()[2])
            elif line.startswith("property") and n and len(props) < 64:
                props.append(line.split()[1])
            elif line == "end_header":
                break
        if binary:
            types = {"float": "<f4", "double": "<f8", "float32": "<f4", "float64": "<f8"}
            dt = np.dtype([("p%d" % i, types[t]) for i, t in enumerate(props)])
            rows = np.frombuffer(f.read(n * dt.itemsize), dtype=dt, count=n)
            return np.stack([rows["p0"], rows["p1"], rows["p2"]], axis=1).astype(np.float64)
        return np.loadtxt(f, max_rows=n)[:, :3]


def main():
    data = sys.argv[1]
    out = {}
    for npz in sorted(glob.glob(os.path.join(data, "SdfSamples", "*", "*", "*.npz"))):
        rel = os.path.relpath(npz, os.path.join(data, "SdfSamples"))[:-4]
        with np.load(npz) as f:
            s = np.concatenate([f["pos"], f["neg"]])
        a = np.abs(s[:, 3])
        r = np.linalg.norm(s[:, :3], axis=1)
        e = {"samples": int(len(s)),
             "at_max_abs_sdf": float(np.mean(a == a.max())),
             "max_abs_sdf": float(a.max()),
             "beyond_clamp_0.1": float(np.mean(a > 0.1)),
             "beyond_unit_sphere": float(np.mean(r > 1)),
             "outside_cube": float(np.mean(np.abs(s[:, :3]).max(axis=1) > 1))}
        norm = os.path.join(data, "NormalizationParameters", rel + ".npz")
        ply = os.path.join(data, "SurfaceSamples", rel + ".ply")
        if os.path.exists(norm) and os.path.exists(ply):
            with np.load(norm) as f:
                offset, scale = f["offset"], float(f["scale"][0])
            p = ply_points(ply)
            n = (p + offset) * scale
            e["surface_radius_max_normalized"] = float(np.linalg.norm(n, axis=1).max())
            e["surface_outside_cube"] = float(np.mean(np.abs(n).max(axis=1) > 1))
            e["surface_radius_max_as_stored"] = float(np.linalg.norm(p, axis=1).max())
            e["scale"] = scale
        out[rel] = e
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
