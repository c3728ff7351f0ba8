#!/usr/bin/env python3
"""Checks a DeepSDF SdfSamples .npz the way DeepSDF's loader reads it
(np.load(f)["pos"], ["neg"]) and prints one JSON object of facts for the C++
test to judge:
  keys, per array: dtype, shape, min/max of the sdf column,
  count (rows in pos + neg), xyz min/max over both,
  with --sphere r cx cy cz: the largest |sdf - (|x - c| - r)| over samples
  whose analytic distance is inside the band given by --band.
With --compare other.npz: whether the two files' arrays are equal."""
import argparse
import json

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--sphere", nargs=4, type=float)
    ap.add_argument("--band", type=float, default=0.1)
    ap.add_argument("--compare")
    a = ap.parse_args()
    out = {}
    with np.load(a.path) as f:
        out["keys"] = sorted(f.files)
        pos, neg = f["pos"], f["neg"]
    for name, arr in (("pos", pos), ("neg", neg)):
        e = {"dtype": str(arr.dtype), "shape": list(arr.shape),
             "c_contiguous": bool(arr.flags["C_CONTIGUOUS"])}
        if arr.size:
            e["sdf_min"] = float(arr[:, 3].min())
            e["sdf_max"] = float(arr[:, 3].max())
            e["finite"] = bool(np.isfinite(arr).all())
        out[name] = e
    both = np.concatenate([pos, neg]) if pos.size + neg.size else np.zeros((0, 4), np.float32)
    out["count"] = int(both.shape[0])
    out["pos_all_positive"] = bool((pos[:, 3] > 0).all()) if pos.size else True
    out["neg_all_nonpositive"] = bool((neg[:, 3] <= 0).all()) if neg.size else True
    if both.size:
        out["xyz_min"] = both[:, :3].min(axis=0).astype(float).tolist()
        out["xyz_max"] = both[:, :3].max(axis=0).astype(float).tolist()
    if a.sphere:
        r, c = a.sphere[0], np.array(a.sphere[1:], dtype=np.float64)
        d = np.linalg.norm(both[:, :3].astype(np.float64) - c, axis=1) - r
        inside_band = np.abs(d) < a.band
        err = np.abs(both[inside_band, 3] - d[inside_band])
        out["in_band"] = int(inside_band.sum())
        out["max_error"] = float(err.max()) if err.size else 0.0
        out["sign_agrees"] = float(np.mean(np.sign(both[:, 3]) == np.sign(d)))
    if a.compare:
        with np.load(a.compare) as g:
            out["equal"] = bool(np.array_equal(g["pos"], pos) and np.array_equal(g["neg"], neg))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
