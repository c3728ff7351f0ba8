#!/usr/bin/env python3
"""Loads a DeepSDF NormalizationParameters .npz as DeepSDF does (np.load) and
prints {keys, offset, scale, dtypes, shapes, rotation (if present)}."""
import json
import sys

import numpy as np

with np.load(sys.argv[1]) as f:
    out = {"keys": sorted(f.files)}
    for k in f.files:
        a = f[k]
        out[k] = {"dtype": str(a.dtype), "shape": list(a.shape), "values": a.ravel().tolist()}
print(json.dumps(out))
