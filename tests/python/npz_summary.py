#!/usr/bin/env python3
"""Independent reader for cloudsdf's .npz files: numpy loads them, zipfile
shows how they were stored. Prints one JSON object:
{"keys": [...], "arrays": {key: {"dtype", "shape", "values" (if small),
"min", "max"}}, "zip": {member: {"compress_type", "date_time"}}}"""
import json
import sys
import zipfile

import numpy as np


def main(path):
    out = {"keys": [], "arrays": {}, "zip": {}}
    with np.load(path) as data:
        out["keys"] = sorted(data.files)
        for key in data.files:
            a = data[key]
            entry = {"dtype": str(a.dtype), "shape": list(a.shape),
                     "fortran": bool(np.isfortran(a)) if a.ndim > 1 else False}
            if a.size <= 100:
                entry["values"] = a.ravel().tolist()
            if a.size > 0:
                entry["min"] = float(a.min())
                entry["max"] = float(a.max())
            out["arrays"][key] = entry
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            out["zip"][info.filename] = {"compress_type": info.compress_type,
                                         "date_time": list(info.date_time),
                                         "extra": len(info.extra)}
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
