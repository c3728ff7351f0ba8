#!/usr/bin/env python3
"""Run DeepSDF's own code (facebookresearch/DeepSDF) on CPU over a data
directory that `cloudsdf preprocess` wrote: train_deep_sdf.py for a few
epochs, reconstruct.py on the same split, evaluate.py's Chamfer distance.
Prints one JSON object (loss per epoch, Chamfer per shape).

    /usr/bin/python3 tools/deepsdf/run_deepsdf.py --deepsdf /tmp/DeepSDF \\
        --data data --split split.json --work /tmp/deepsdf-run [--epochs 30]

DeepSDF is not vendored: --deepsdf points at a checkout (or set DEEPSDF_DIR).
It is copied into --work and run unchanged except for what a CPU and
today's libraries need, all applied from outside its files but one:
  - .cuda() on tensors and modules is the identity (no GPU);
  - deep_sdf/mesh.py's `overall_index.long() / N` becomes `// N` (torch >= 1.5
    divides integers to floats there; the one edit to a copied file);
  - skimage.measure.marching_cubes_lewiner (removed in scikit-image 0.19) is
    marching_cubes(method="lewiner");
  - trimesh and plyfile (not packaged by Debian) are small stand-ins below:
    trimesh.load (PLY via Open3D), trimesh.sample.sample_surface (uniform by
    area), plyfile's PlyElement.describe / PlyData.write (binary PLY);
  - reconstruct.py's create_mesh grid N=256 becomes --mesh-n (CPU time), and
    the network is smaller than the paper's (--dims), both recorded in the output;
  - ScenesPerBatch is min(64, shapes in the split): DeepSDF's DataLoader drops
    incomplete batches, so 64 with fewer shapes trains on nothing, silently;
    DataLoaderThreads 0 (a worker process per epoch costs more than the epoch).
Needs python3-torch, python3-scipy, python3-skimage, python3-open3d.
Exit 77 (skip) when DeepSDF or a module is missing.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import textwrap

SHIM_TRIMESH = '''
import numpy as np

class PointCloud:
    def __init__(self, vertices):
        self.vertices = np.asarray(vertices, dtype=np.float64)

class Trimesh(PointCloud):
    def __init__(self, vertices, faces):
        super().__init__(vertices)
        self.faces = np.asarray(faces, dtype=np.int64)

def _faces_in(path):
    with open(path, "rb") as f:
        for line in f:
            line = line.decode("ascii", "replace").strip()
            if line.startswith("element face"):
                return int(line.split()[2])
            if line == "end_header":
                return 0
    return 0

def load(path, **kwargs):
    import open3d as o3d
    if _faces_in(path) > 0:
        m = o3d.io.read_triangle_mesh(str(path))
        return Trimesh(np.asarray(m.vertices), np.asarray(m.triangles))
    return PointCloud(np.asarray(o3d.io.read_point_cloud(str(path)).points))

class sample:
    @staticmethod
    def sample_surface(mesh, count):
        v, f = mesh.vertices, mesh.faces
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        rng = np.random.default_rng(0)
        tri = rng.choice(len(f), size=count, p=area / area.sum())
        r1, r2 = np.sqrt(rng.random(count))[:, None], rng.random(count)[:, None]
        pts = (1 - r1) * a[tri] + r1 * (1 - r2) * b[tri] + r1 * r2 * c[tri]
        return pts, tri
'''

SHIM_PLYFILE = '''
import numpy as np

class PlyElement:
    def __init__(self, data, name):
        self.data, self.name = data, name
    @staticmethod
    def describe(data, name):
        return PlyElement(data, name)

class PlyData:
    def __init__(self, elements):
        self.elements = elements
    def write(self, path):
        verts = next(e.data for e in self.elements if e.name == "vertex")
        faces = next(e.data for e in self.elements if e.name == "face")
        xyz = np.stack([verts["x"], verts["y"], verts["z"]], axis=1).astype("<f4")
        idx = np.asarray(faces["vertex_indices"], dtype="<i4").reshape(-1, 3)
        with open(path, "wb") as f:
            f.write(("ply\\nformat binary_little_endian 1.0\\nelement vertex %d\\n"
                     "property float x\\nproperty float y\\nproperty float z\\n"
                     "element face %d\\nproperty list uchar int vertex_indices\\nend_header\\n"
                     % (len(xyz), len(idx))).encode())
            f.write(xyz.tobytes())
            rows = np.zeros(len(idx), dtype=[("n", "u1"), ("i", "<i4", (3,))])
            rows["n"], rows["i"] = 3, idx
            f.write(rows.tobytes())
'''

RUNNER = '''
import os, runpy, sys
import torch
torch.Tensor.cuda = lambda self, *a, **k: self
torch.nn.Module.cuda = lambda self, *a, **k: self
torch.set_num_threads(int(os.environ.get("DEEPSDF_THREADS", "2")))
import skimage.measure
if not hasattr(skimage.measure, "marching_cubes_lewiner"):
    def _lewiner(volume, level=0.0, spacing=(1.0, 1.0, 1.0), **kw):
        return skimage.measure.marching_cubes(volume, level=level, spacing=spacing, method="lewiner")
    skimage.measure.marching_cubes_lewiner = _lewiner
import deep_sdf.mesh
_create = deep_sdf.mesh.create_mesh
def _create_mesh(decoder, latent, filename, N=256, max_batch=32 ** 3, offset=None, scale=None):
    return _create(decoder, latent, filename, N=int(os.environ.get("DEEPSDF_MESH_N", N)),
                   max_batch=max_batch, offset=offset, scale=scale)
deep_sdf.mesh.create_mesh = _create_mesh
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
'''


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--deepsdf", default=os.environ.get("DEEPSDF_DIR", ""), help="a DeepSDF checkout")
    ap.add_argument("--data", required=True, help="cloudsdf preprocess --data-dir")
    ap.add_argument("--split", required=True, help="the split (train = test here)")
    ap.add_argument("--work", required=True, help="scratch folder (the copy, the experiment)")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--iters", type=int, default=200, help="reconstruct.py iterations (DeepSDF: 800)")
    ap.add_argument("--mesh-n", type=int, default=128, help="reconstruction grid (DeepSDF: 256)")
    ap.add_argument("--dims", default="256x6", help="hidden layers WIDTHxDEPTH (DeepSDF: 512x8)")
    ap.add_argument("--code", type=int, default=64, help="latent size (DeepSDF: 256)")
    ap.add_argument("--samples", type=int, default=8192, help="SamplesPerScene (DeepSDF: 16384)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--also-evaluate", nargs="*", default=[], metavar="DATA",
                    help="other data dirs whose SurfaceSamples and NormalizationParameters the same "
                         "reconstructions are evaluated against (e.g. an older preprocess)")
    a = ap.parse_args()
    if not a.deepsdf or not os.path.isfile(os.path.join(a.deepsdf, "train_deep_sdf.py")):
        print("skip: no DeepSDF checkout (--deepsdf or DEEPSDF_DIR)", file=sys.stderr)
        return 77
    for m in ("torch", "scipy", "skimage", "open3d", "numpy"):
        try:
            __import__(m)
        except ImportError:
            print("skip: python module %s missing" % m, file=sys.stderr)
            return 77

    work = os.path.abspath(a.work)
    code = os.path.join(work, "DeepSDF")
    shims = os.path.join(work, "shims")
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(a.deepsdf, code, ignore=shutil.ignore_patterns(".git"))
    mesh_py = os.path.join(code, "deep_sdf", "mesh.py")
    text = open(mesh_py).read().replace("overall_index.long() / N", "overall_index.long() // N")
    open(mesh_py, "w").write(text)
    os.makedirs(os.path.join(shims, "trimesh"))
    open(os.path.join(shims, "trimesh", "__init__.py"), "w").write(SHIM_TRIMESH)
    open(os.path.join(shims, "plyfile.py"), "w").write(SHIM_PLYFILE)
    open(os.path.join(work, "cpu.py"), "w").write(RUNNER)

    width, depth = (int(t) for t in a.dims.lower().split("x"))
    exp = os.path.join(work, "experiment")
    os.makedirs(exp)
    split = os.path.abspath(a.split)
    # DataLoader(drop_last=True): a batch larger than the split trains on nothing
    shapes = sum(len(v) for d in json.load(open(split)).values() for v in d.values())
    specs = {
        "Description": "cloudsdf tools/deepsdf/run_deepsdf.py (CPU, small)",
        "DataSource": os.path.abspath(a.data),
        "TrainSplit": split, "TestSplit": split,
        "NetworkArch": "deep_sdf_decoder",
        "NetworkSpecs": {"dims": [width] * depth, "dropout": list(range(depth)), "dropout_prob": 0.2,
                         "norm_layers": list(range(depth)), "latent_in": [depth // 2],
                         "xyz_in_all": False, "use_tanh": False, "latent_dropout": False,
                         "weight_norm": True},
        "CodeLength": a.code,
        "NumEpochs": a.epochs, "SnapshotFrequency": a.epochs, "AdditionalSnapshots": [],
        "LearningRateSchedule": [{"Type": "Step", "Initial": 0.0005, "Interval": 500, "Factor": 0.5},
                                 {"Type": "Step", "Initial": 0.001, "Interval": 500, "Factor": 0.5}],
        "SamplesPerScene": a.samples, "ScenesPerBatch": min(64, shapes), "DataLoaderThreads": 0,
        "ClampingDistance": 0.1, "CodeRegularization": True, "CodeRegularizationLambda": 1e-4,
        "CodeBound": 1.0, "LogFrequency": 10,
    }
    json.dump(specs, open(os.path.join(exp, "specs.json"), "w"), indent=2)

    env = dict(os.environ, PYTHONPATH=shims + os.pathsep + code, DEEPSDF_MESH_N=str(a.mesh_n),
               DEEPSDF_THREADS=str(a.threads), PYTHONHASHSEED=str(a.seed))

    def run(*args):
        cmd = [sys.executable, os.path.join(work, "cpu.py"), *args]
        r = subprocess.run(cmd, cwd=code, env=env, capture_output=True, text=True)
        open(os.path.join(work, os.path.basename(args[0]) + ".log"), "a").write(r.stdout + r.stderr)
        if r.returncode != 0:
            sys.stderr.write(r.stderr[-3000:])
            raise SystemExit("DeepSDF's %s failed (log in %s)" % (args[0], work))

    run("train_deep_sdf.py", "-e", exp)
    import torch
    logs = torch.load(os.path.join(exp, "Logs.pth"))
    loss = logs["loss"]
    if not loss:
        raise SystemExit("DeepSDF trained on no batch (ScenesPerBatch above the split's size?)")
    per_epoch = max(1, len(loss) // a.epochs)
    epoch_loss = [float(sum(loss[i:i + per_epoch]) / len(loss[i:i + per_epoch]))
                  for i in range(0, len(loss), per_epoch)]
    run("reconstruct.py", "-e", exp, "-c", "latest", "-d", os.path.abspath(a.data), "-s", split,
        "--iters", str(a.iters))
    # reconstruct.py files its meshes under the checkpoint's epoch number
    run("evaluate.py", "-e", exp, "-c", str(a.epochs), "-d", os.path.abspath(a.data), "-s", split)
    def chamfer_csv():
        values = {}
        path = os.path.join(exp, "Evaluation", str(a.epochs), "chamfer.csv")
        for line in open(path).read().splitlines()[1:]:
            name, value = line.rsplit(",", 1)
            values[name.strip()] = float(value)
        return values

    chamfer = chamfer_csv()
    also = {}
    for other in a.also_evaluate:
        run("evaluate.py", "-e", exp, "-c", str(a.epochs), "-d", os.path.abspath(other), "-s", split)
        also[other] = chamfer_csv()
    print(json.dumps({"epochs": a.epochs, "loss_first_epoch": epoch_loss[0], "loss_last_epoch": epoch_loss[-1],
                      "loss_per_epoch": epoch_loss, "chamfer": chamfer, "chamfer_against": also,
                      "settings": {"dims": a.dims, "code": a.code, "samples": a.samples, "iters": a.iters,
                                   "mesh_n": a.mesh_n}}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
