"""The sign study of docs/parameters.md ("Sign"): clouds made here with numpy
(uniformly random on the surface, optional Gaussian noise), converted with
each --sign, then judged against the analytic SDF of the eps-model:

- components, area, volume and Euler characteristic of `cloudsdf mesh`
  (Open3D), against 4 pi (r + eps)^2 and 4/3 pi (r + eps)^3 for the sphere;
- band voxels farther than two voxels from the eps-model's surface: share
  with the right sign, inside and outside apart (pyopenvdb);
- DeepSDF samples (`cloudsdf sample`) within 0.1 of the surface: share
  within one voxel of the eps-model's value (numpy);
- convert's wall time.

usage: sign_study.py CLOUDSDF WORKDIR [--quick] [--json OUT] [--signs hpr,solid]
       sign_study.py CLOUDSDF WORKDIR --meshes OBJ... [--per-area N...] [--queries N] [--seed S]
Needs Debian's python3-numpy, python3-openvdb, python3-open3d.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

try:
    import open3d as o3d
    import pyopenvdb as vdb
except ImportError as e:  # pragma: no cover
    print(f"missing: {e}", file=sys.stderr)
    sys.exit(77)


def sphere(n, rng):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def torus(n, rng, R=0.6, r=0.2):
    out = []
    while sum(len(o) for o in out) < n:  # area element (R + r cos t): rejection
        t = rng.uniform(0, 2 * math.pi, 2 * n)
        keep = rng.uniform(0, R + r, 2 * n) < R + r * np.cos(t)
        t = t[keep]
        p = rng.uniform(0, 2 * math.pi, len(t))
        out.append(np.stack([(R + r * np.cos(t)) * np.cos(p), (R + r * np.cos(t)) * np.sin(p),
                             r * np.sin(t)], axis=1))
    return np.concatenate(out)[:n]


def sdf_sphere(x):
    return np.linalg.norm(x, axis=1) - 1.0


def sdf_torus(x, R=0.6, r=0.2):
    q = np.linalg.norm(x[:, :2], axis=1) - R
    return np.sqrt(q * q + x[:, 2] ** 2) - r


SHAPES = {"sphere": (sphere, sdf_sphere), "torus": (torus, sdf_torus)}


def write_ply(path, pts):
    with open(path, "wb") as f:
        f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n".encode())
        f.write(pts.astype("<f4").tobytes())


def mesh_stats(path):
    """components, Euler characteristic, area, enclosed volume of a mesh"""
    m = o3d.io.read_triangle_mesh(path)
    v = np.asarray(m.vertices)
    t = np.asarray(m.triangles)
    # merge coincident vertices (a mesh may split them)
    v, inv = np.unique(np.round(v, 9), axis=0, return_inverse=True)
    t = inv.reshape(-1)[t]
    nv = int(t.max()) + 1 if len(t) else 0
    label = np.arange(nv)
    while True:  # min-label propagation with pointer jumping
        m3 = label[t].min(axis=1)
        new = label.copy()
        np.minimum.at(new, t.reshape(-1), np.repeat(m3, 3))
        new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    used = np.unique(t)
    roots, sizes = np.unique(label[t[:, 0]], return_counts=True)
    comps = len(roots)
    if os.environ.get("SIGN_STUDY_VERBOSE"):
        print("component triangles:", sorted(sizes.tolist())[-10:], file=sys.stderr)
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    edges = len(np.unique(e, axis=0))
    euler = len(used) - edges + len(t)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cr = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cr, axis=1).sum()
    volume = abs(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    return comps, int(euler), float(area), float(volume)


def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def measure(exe, work, shape, n, noise, sign, seed=1):
    rng = np.random.default_rng(seed)
    make, truth = SHAPES[shape]
    pts = make(n, rng)
    if noise > 0:
        pts = pts + rng.normal(scale=noise, size=pts.shape)
    tag = f"{shape}_{n}_{noise}_{sign}"
    cloud = os.path.join(work, f"{shape}_{n}_{noise}.ply")
    write_ply(cloud, pts)
    vol = os.path.join(work, tag + ".vdb")
    t0 = time.perf_counter()
    run([exe, "convert", cloud, "-o", vol, "--sign", sign, "-q"])
    seconds = time.perf_counter() - t0
    grid = vdb.read(vol, "sdf")
    meta = grid.metadata
    eps, voxel = meta["eps"], meta["voxel_size"]
    offset, scale = np.array(meta["offset"]), meta["scale"]

    # eps-model truth in normalized units: f* = scale * sdf(x / scale - offset) - eps
    def model(xn):
        return scale * truth(xn / scale - offset) - eps

    # band voxels
    lo, hi = grid.evalActiveVoxelBoundingBox()
    dims = tuple(int(h - l + 1) for l, h in zip(lo, hi))
    arr = np.zeros(dims, dtype=np.float32)
    grid.copyToArray(arr, ijk=lo)
    mask = np.zeros(dims, dtype=bool)
    active = grid.copy()
    idx = np.argwhere(np.abs(arr) < meta["band"] - 1e-6)
    ijk = idx + np.array(lo)
    centres = (ijk + 0.5) * voxel
    f = arr[tuple(idx.T)]
    t = model(centres)
    far = np.abs(t) > 2 * voxel
    inside, outside = far & (t < 0), far & (t > 0)
    acc_in = float(np.mean(f[inside] < 0)) if inside.any() else float("nan")
    acc_out = float(np.mean(f[outside] > 0)) if outside.any() else float("nan")
    acc_all = float(np.mean((f[far] < 0) == (t[far] < 0)))

    # mesh
    mesh_path = os.path.join(work, tag + ".ply")
    run([exe, "mesh", vol, "-o", mesh_path, "--normalized", "-q"])
    comps, euler, area, volume = mesh_stats(mesh_path)

    # DeepSDF samples
    npz = os.path.join(work, tag + ".npz")
    run([exe, "sample", vol, "-o", npz, "--seed", "1", "-q"])
    s = np.load(npz)
    allv = np.concatenate([s["pos"], s["neg"]])
    tv = model(allv[:, :3])
    near = np.abs(tv + eps) < 0.1  # within 0.1 of the surface
    good = np.abs(allv[near, 3] - tv[near]) <= voxel
    near_under = near & (tv + eps < 0) & (tv + eps > -0.03)
    good_under = np.abs(allv[near_under, 3] - tv[near_under]) <= voxel

    row = dict(shape=shape, points=n, noise=noise, sign=sign, components=comps,
               euler=euler, area=area, volume=volume,
               sign_all=acc_all, sign_inside=acc_in, sign_outside=acc_out,
               samples_within_voxel=float(np.mean(good)),
               samples_under_within_voxel=float(np.mean(good_under)) if near_under.any() else float("nan"),
               seconds=seconds, radius=scale, eps=eps)
    if shape == "sphere":
        r = scale + eps
        row["area_error"] = area / (4 * math.pi * r * r) - 1
        row["volume_error"] = volume / (4 / 3 * math.pi * r ** 3) - 1
    for p in (vol, mesh_path, npz):
        os.remove(p)
    return row


def read_obj(path):
    """vertices and triangles of an OBJ (polygons fanned; texture and normal
    indices dropped), read here so that no mesh library's OBJ quirks matter"""
    v, t = [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append([float(c) for c in w[1:4]])
        elif w[0] == "f":
            idx = [int(c.split("/")[0]) for c in w[1:]]
            idx = [i - 1 if i > 0 else len(v) + i for i in idx]
            t += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
    return np.array(v), np.array(t)


def sample_mesh(path, per_area, rng):
    """uniformly random points on a mesh, per_area points per unit area of
    the mesh normalized to the unit sphere (bounding-box centre, farthest
    vertex at 1), in the mesh's own units; and the mesh for its true SDF"""
    v, t = read_obj(path)
    centre = (v.min(0) + v.max(0)) / 2
    radius = np.linalg.norm(v - centre, axis=1).max()
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = int(round(per_area * areas.sum() / radius ** 2))
    tri = rng.choice(len(t), size=n, p=areas / areas.sum())
    r1, r2 = rng.uniform(size=n), rng.uniform(size=n)
    s1 = np.sqrt(r1)
    pts = (1 - s1)[:, None] * a[tri] + (s1 * (1 - r2))[:, None] * b[tri] + (s1 * r2)[:, None] * c[tri]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(t.astype(np.uint32)))
    return pts, (scene, v, t)


def winding_number(q, v, t, chunk=2000):
    """generalized winding number of a triangle mesh at points q (van
    Oosterom-Strackee solid angles): 1 inside a closed mesh, 0 outside"""
    a0, b0, c0 = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    out = np.empty(len(q))
    for s in range(0, len(q), chunk):
        x = q[s:s + chunk, None, :]
        a, b, c = a0 - x, b0 - x, c0 - x
        la, lb, lc = (np.linalg.norm(u, axis=2) for u in (a, b, c))
        det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la
               + np.einsum("ijk,ijk->ij", c, a) * lb)
        out[s:s + chunk] = np.arctan2(det, den).sum(axis=1) / (2 * math.pi)
    return out


def measure_mesh(exe, work, path, per_area, signs, seed=1, queries=8000):
    rng = np.random.default_rng(seed)
    pts, (scene, mv, mt) = sample_mesh(path, per_area, rng)
    name = os.path.splitext(os.path.basename(path))[0]
    cloud = os.path.join(work, f"{name}_{per_area}.ply")
    write_ply(cloud, pts)
    q = rng.uniform(-1, 1, size=(queries, 3))
    rows, truth = [], None
    for sign in signs:
        vol = os.path.join(work, f"{name}_{per_area}_{sign}.vdb")
        t0 = time.perf_counter()
        run([exe, "convert", cloud, "-o", vol, "--sign", sign, "--eps", "0", "--no-filter", "-q"])
        seconds = time.perf_counter() - t0
        grid = vdb.read(vol, "sdf")
        meta = grid.metadata
        voxel, offset, scale = meta["voxel_size"], np.array(meta["offset"]), meta["scale"]
        if truth is None:  # true SDF, normalized units: Open3D's distance, the winding number's sign
            x = q / scale - offset
            t = scale * scene.compute_distance(o3d.core.Tensor(x.astype(np.float32))).numpy()
            truth = np.where(np.abs(winding_number(x.astype(np.float32), mv.astype(np.float32), mt)) > 0.5, -t, t)
        keep = np.abs(truth) > 0.02
        acc = grid.getConstAccessor()
        f = np.array([acc.getValue(tuple(int(c) for c in np.floor(p / voxel))) for p in q[keep]])
        t = truth[keep]
        os.remove(vol)
        rows.append(dict(shape=name, per_area=per_area, points=len(pts), sign=sign,
                         sign_inside=float(np.mean(f[t < 0] < 0)), sign_outside=float(np.mean(f[t > 0] > 0)),
                         inside_points=int((t < 0).sum()), seconds=seconds))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("work")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    ap.add_argument("--signs", default="hpr,solid")
    ap.add_argument("--meshes", nargs="*", help="closed meshes: sample at --per-area, eps 0")
    ap.add_argument("--per-area", type=int, nargs="+", default=[300, 1000],
                    help="points per unit area of the normalized mesh {300 1000}")
    ap.add_argument("--queries", type=int, default=8000, help="random points of the cube judged {8000}")
    ap.add_argument("--seed", type=int, default=1, help="seed of the cloud and the queries {1}")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    if a.meshes:
        rows = []
        print(f"{'mesh':>8} {'/area':>6} {'points':>7} {'sign':>6} {'inside':>8} {'outside':>8} {'s':>6}")
        for path in a.meshes:
            for per_area in a.per_area:
                for r in measure_mesh(a.exe, a.work, path, per_area, a.signs.split(","), a.seed, a.queries):
                    rows.append(r)
                    print(f"{r['shape']:>8} {per_area:>6} {r['points']:>7} {r['sign']:>6} {r['sign_inside']:>8.4f} "
                          f"{r['sign_outside']:>8.4f} {r['seconds']:>6.1f}", flush=True)
        if a.json:
            with open(a.json, "w") as f:
                json.dump(rows, f, indent=1)
        return
    cases = [("sphere", 5000, 0.0), ("sphere", 5000, 0.003), ("sphere", 20000, 0.0),
             ("sphere", 20000, 0.003), ("sphere", 100000, 0.0), ("torus", 30000, 0.0),
             ("torus", 30000, 0.003)]
    if a.quick:
        cases = cases[:1]
    rows = []
    hdr = ("shape", "points", "noise", "sign", "comp", "euler", "area_err", "vol_err", "in", "out",
           "samples", "under", "s")
    print(" ".join(f"{h:>8}" for h in hdr))
    for shape, n, noise in cases:
        for sign in a.signs.split(","):
            r = measure(a.exe, a.work, shape, n, noise, sign)
            rows.append(r)
            print(f"{shape:>8} {n:>8} {noise:>8} {sign:>8} {r['components']:>8} {r['euler']:>8} "
                  f"{r.get('area_error', float('nan')):>8.4f} {r.get('volume_error', float('nan')):>8.4f} "
                  f"{r['sign_inside']:>8.5f} {r['sign_outside']:>8.5f} {r['samples_within_voxel']:>8.4f} "
                  f"{r['samples_under_within_voxel']:>8.4f} {r['seconds']:>8.2f}", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
