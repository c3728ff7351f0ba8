"""pytest for the Python module `cloudsdf` (docs/python.md), against the CLI.

Run by ctest (python.module: tests/python/run_pytest.sh sets PYTHONPATH to
the built module and CLOUDSDF_CLI to build/cloudsdf).
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import cloudsdf

CLI = os.environ.get("CLOUDSDF_CLI", "cloudsdf")
SETTINGS = dict(resolution=48, views=16)
CLI_SETTINGS = ["--resolution", "48", "--views", "16"]


def cli(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def fibonacci_sphere(n, radius, centre=(0.0, 0.0, 0.0)):
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z * z)
    phi = np.pi * (3 - np.sqrt(5)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1) * radius + np.asarray(centre)


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    """A synthetic sphere (CLI synth), its CLI volume, and the module's."""
    d = tmp_path_factory.mktemp("sphere")
    ply = d / "sphere.ply"
    cli("synth", "sphere", "-q", "--density", "1000", "-o", ply)
    vdb = d / "sphere.vdb"
    cli("convert", ply, "-q", *CLI_SETTINGS, "-o", vdb)
    return dict(dir=d, ply=str(ply), vdb=str(vdb))


def test_query_matches_the_analytic_sdf():
    centre, radius = np.array([0.3, -0.2, 0.1]), 0.8
    v = cloudsdf.convert(fibonacci_sphere(6000, radius, centre), resolution=64, views=16)
    # normalized = (x + offset) * scale: the sphere's centre and radius there
    c = (centre + np.array(v.offset)) * v.scale
    rn = radius * v.scale
    rng = np.random.default_rng(0)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x = c + d * rng.uniform(rn - 0.08, rn + 0.08, size=(2000, 1))
    got = v.query(x)
    want = np.linalg.norm(x - c, axis=1) - rn - v.eps
    assert got.shape == (2000,) and got.dtype == np.float32
    err = np.abs(got - want)
    print(f"|query - analytic|: max {err.max():.4f}, mean {err.mean():.4f}, voxel {v.voxel_size:.4f}")
    assert err.max() < v.voxel_size
    # the centre is deep inside: -band; far away: +band
    far = v.query(np.array([[5.0, 0, 0], c]))
    assert far[0] == pytest.approx(v.band) and far[1] == pytest.approx(-v.band)


def test_convert_of_a_path_writes_the_clis_bytes(sphere):
    v = cloudsdf.convert(sphere["ply"], **SETTINGS)
    out = sphere["dir"] / "module.vdb"
    v.write(str(out))
    assert v.path == str(out)
    assert out.read_bytes() == open(sphere["vdb"], "rb").read()


def test_paths_may_be_pathlib_paths(sphere, tmp_path):
    import pathlib
    v = cloudsdf.read(pathlib.Path(sphere["vdb"]))
    assert v.path == sphere["vdb"]
    v.write(tmp_path / "copy.vdb")
    assert (tmp_path / "copy.vdb").read_bytes() == open(sphere["vdb"], "rb").read()
    assert cloudsdf.read_cloud(pathlib.Path(sphere["ply"])).shape[1] == 3
    assert cloudsdf.convert(pathlib.Path(sphere["ply"]), **SETTINGS).active_voxels == v.active_voxels


def test_convert_of_an_array_equals_the_cli():
    pts = fibonacci_sphere(3000, 0.5)
    a = cloudsdf.convert(pts, **SETTINGS)
    b = cloudsdf.convert(pts.astype(np.float32).tolist(), **SETTINGS)  # lists and float32 too
    assert a.active_voxels == b.active_voxels > 0
    assert a.info()["points_in"] == 3000


def test_sample_equals_the_clis_npz(sphere, tmp_path):
    npz = tmp_path / "s.npz"
    cli("sample", sphere["vdb"], "-q", "--count", "30000", "--seed", "7", "-o", npz)
    ref = np.load(npz)
    for v in (cloudsdf.read(sphere["vdb"]), cloudsdf.convert(sphere["ply"], **SETTINGS)):
        pos, neg = v.sample(30000, seed=7)
        assert pos.dtype == np.float32 and pos.shape[1] == 4
        assert np.array_equal(pos, ref["pos"]) and np.array_equal(neg, ref["neg"])
        assert len(pos) + len(neg) == 30000
    other, _ = v.sample(30000, seed=8)
    assert not np.array_equal(other, ref["pos"][: len(other)])
    # a rotated copy, as --rotations writes it
    cli("sample", sphere["vdb"], "-q", "--count", "5000", "--seed", "1", "--rotations", "3", "-o", tmp_path / "r.npz")
    ref1 = np.load(tmp_path / "r_rot01.npz")
    pos1, neg1 = v.sample(5000, seed=1, rotation=1, rotations=3)
    assert np.array_equal(pos1, ref1["pos"]) and np.array_equal(neg1, ref1["neg"])


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and w[0] == "v":
                verts.append([float(t) for t in w[1:4]])
            elif w and w[0] == "f":
                faces.append([int(t.split("/")[0]) - 1 for t in w[1:4]])
    return np.array(verts), np.array(faces)


def test_mesh_equals_the_clis(sphere, tmp_path):
    v = cloudsdf.read(sphere["vdb"])
    for normalized in (False, True):
        obj = tmp_path / f"m{int(normalized)}.obj"
        cli("mesh", sphere["vdb"], "-q", "-o", obj, *(["--normalized"] if normalized else []))
        rv, rf = read_obj(obj)
        verts, faces = v.mesh(normalized=normalized)
        assert verts.shape == rv.shape and faces.shape == rf.shape and faces.dtype == np.int32
        assert np.array_equal(faces, rf)
        assert np.abs(verts - rv).max() < 1e-5 * max(1.0, np.abs(rv).max())
    # the sphere of radius 0.8 in cloud units
    verts, _ = v.mesh()
    r = np.linalg.norm(verts - verts.mean(axis=0), axis=1)
    assert abs(np.median(r) - (0.8 + v.eps / v.scale)) < 2 * v.voxel_size / v.scale


def test_area_and_info_equal_the_clis(sphere):
    ref = json.loads(cli("area", sphere["vdb"], "-q", "--json"))
    got = cloudsdf.read(sphere["vdb"]).area()
    assert got["input"] == ref["input"] == sphere["vdb"]
    for d in (ref, got):
        d.pop("seconds")
    assert got == ref
    assert got["total_area"] > 0 and got["component_count"] == 1
    # in memory, before any file: the same numbers (the points as the file keeps them)
    mem = cloudsdf.convert(sphere["ply"], **SETTINGS).area()
    mem.pop("seconds")
    mem["input"] = ref["input"]
    assert mem == ref
    medial = cloudsdf.read(sphere["vdb"]).area(leaf_method="medial")
    assert medial["leaf_method"] == "medial"
    info = json.loads(cli("info", sphere["vdb"], "--json"))
    assert cloudsdf.read(sphere["vdb"]).info() == info
    assert info["cloud_points_stored"] == info["points_in"] > 0


def test_grid_is_a_pyopenvdb_floatgrid(sphere):
    vdb = pytest.importorskip("pyopenvdb")
    v = cloudsdf.read(sphere["vdb"])
    g = v.grid
    assert isinstance(g, vdb.FloatGrid) and g.name == "sdf"
    assert g.activeVoxelCount() == v.active_voxels
    assert g.gridClass == vdb.GridClass.LEVEL_SET
    assert g.metadata["eps"] == pytest.approx(v.eps)
    acc = g.getConstAccessor()
    i = v.resolution // 2  # voxel (i, 0, 0) centre at x = (i + 0.5) * voxel
    x = (i + 0.5) * v.voxel_size
    assert acc.getValue((i, 0, 0)) == pytest.approx(float(v.query(np.array([[x, 0.5 * v.voxel_size, 0.5 * v.voxel_size]]))[0]), abs=1e-6)


def trilinear(grid, xyz):
    """pyopenvdb has no sampler: OpenVDB's BoxSampler by hand, world -> index by
    the grid's own transform (so nothing of cloudsdf is trusted)."""
    acc = grid.getConstAccessor()
    out = []
    for p in xyz:
        ijk = np.asarray(grid.transform.worldToIndex(tuple(map(float, p))))
        i0 = np.floor(ijk).astype(int)
        t = ijk - i0
        v = 0.0
        for c in range(8):
            o = np.array([c & 1, c >> 1 & 1, c >> 2 & 1])
            w = np.prod(np.where(o == 1, t, 1 - t))
            v += w * acc.getValue(tuple(int(k) for k in i0 + o))
        out.append(v)
    return np.array(out)


def test_cloud_frame_round_trip(tmp_path):
    """--frame cloud: pyopenvdb alone reads f(p) ~ -eps in cloud units at the
    cloud's points; our reader gives the normalized volume back; mesh and area
    equal those of the default (normalized) file."""
    vdb = pytest.importorskip("pyopenvdb")
    pts = fibonacci_sphere(8000, 23.0, centre=(310.0, -42.0, 7.5))  # not unit-sized, far off
    np.savetxt(tmp_path / "s.xyz", pts)
    cli("convert", tmp_path / "s.xyz", "-q", *CLI_SETTINGS, "--frame", "cloud", "-o", tmp_path / "c.vdb")
    cli("convert", tmp_path / "s.xyz", "-q", *CLI_SETTINGS, "-o", tmp_path / "n.vdb")
    grids, _ = vdb.readAll(str(tmp_path / "c.vdb"))  # every grid still one pyopenvdb reads
    assert [x.name for x in grids] == ["sdf", "source_points", "surface_points"]
    g = vdb.read(str(tmp_path / "c.vdb"), "sdf")
    assert g.metadata["frame"] == "cloud"
    scale = g.metadata["scale"]
    eps, voxel = g.metadata["eps"] / scale, g.metadata["voxel_size"] / scale  # cloud units
    f = trilinear(g, pts[::40])
    print(f"cloud frame: |f + eps| max {np.abs(f + eps).max():.4f}, eps {eps:.4f}, voxel {voxel:.4f} (cloud units)")
    assert np.abs(f + eps).max() < voxel
    # the module's reader, and the module's writer
    c, n = cloudsdf.read(tmp_path / "c.vdb"), cloudsdf.read(tmp_path / "n.vdb")
    assert c.frame == "cloud" and n.frame == "normalized"
    assert c.info()["frame"] == "cloud"
    q = np.random.default_rng(0).uniform(-1, 1, (2000, 3))
    np.testing.assert_allclose(c.query(q), n.query(q), atol=1e-6)
    vc, fc = c.mesh()
    vn, fn = n.mesh()
    assert np.array_equal(fc, fn)
    np.testing.assert_allclose(vc, vn, rtol=0, atol=1e-5 * voxel)
    ac, an = c.area(), n.area()
    assert ac["total_area"] == pytest.approx(an["total_area"], rel=1e-6)
    assert ac["volume"] == pytest.approx(an["volume"], rel=1e-6)
    # the CLI's mesh and area of both files agree too
    cli("mesh", tmp_path / "c.vdb", "-o", tmp_path / "c.obj")
    cli("mesh", tmp_path / "n.vdb", "-o", tmp_path / "n.obj")
    (oc, tc), (on, tn) = read_obj(tmp_path / "c.obj"), read_obj(tmp_path / "n.obj")
    assert np.array_equal(tc, tn)
    np.testing.assert_allclose(oc, on, rtol=0, atol=1e-4 * voxel + 1e-5 * np.abs(on).max())
    jc = json.loads(cli("area", tmp_path / "c.vdb", "--json"))
    jn = json.loads(cli("area", tmp_path / "n.vdb", "--json"))
    assert jc["total_area"] == pytest.approx(jn["total_area"], rel=1e-6)
    # convert(frame=) and write(frame=) write the CLI's files
    m = cloudsdf.convert(str(tmp_path / "s.xyz"), frame="cloud", **SETTINGS)
    assert m.frame == "cloud"
    m.write(tmp_path / "m.vdb")
    assert (tmp_path / "m.vdb").read_bytes() == (tmp_path / "c.vdb").read_bytes()
    n.write(tmp_path / "n2.vdb", frame="cloud")
    assert vdb.read(str(tmp_path / "n2.vdb"), "sdf").metadata["frame"] == "cloud"
    assert m.grid.metadata["frame"] == "cloud"
    with pytest.raises(ValueError, match="frame"):
        n.write(tmp_path / "x.vdb", frame="sideways")
    with pytest.raises(ValueError, match="frame"):
        cloudsdf.convert(pts, frame="world")
    assert not (tmp_path / "x.vdb").exists()


def test_margin_scales_the_normalization():
    pts = fibonacci_sphere(3000, 5.0, centre=(1.0, 2.0, 3.0))
    a = cloudsdf.convert(pts, **SETTINGS)
    b = cloudsdf.convert(pts, margin=1.03, **SETTINGS)
    assert b.scale == pytest.approx(a.scale / 1.03, rel=1e-12)
    assert b.info()["margin"] == 1.03 and a.info()["margin"] == 1.0
    with pytest.raises(ValueError, match="margin"):
        cloudsdf.convert(pts, margin=0.5)


def test_adapt_to_noise_is_the_clis_no_noise_adapt():
    rng = np.random.default_rng(5)
    v = rng.normal(size=(5000, 3))
    pts = v / np.linalg.norm(v, axis=1, keepdims=True) + rng.normal(scale=0.003, size=(5000, 3))
    adapted = cloudsdf.convert(pts, resolution=64).info()
    fixed = cloudsdf.convert(pts, resolution=64, adapt_to_noise=False).info()
    assert adapted["plane_adapt_to_noise"] and adapted["plane_widening"] == 2.0
    assert adapted["plane_noise"] > 0.035
    assert not fixed["plane_adapt_to_noise"] and fixed["plane_widening"] == 1.0


def test_sign_hull_cell_is_the_clis_option_and_is_recorded():
    rng = np.random.default_rng(6)
    v = rng.normal(size=(30000, 3))
    pts = v / np.linalg.norm(v, axis=1, keepdims=True)
    subset = cloudsdf.convert(pts, resolution=64)
    exact = cloudsdf.convert(pts, resolution=64, sign_hull_cell=0)
    assert subset.info()["sign_hull_cell"] == 4.0  # the default with the solid sign
    assert exact.info()["sign_hull_cell"] == 0.0
    assert cloudsdf.convert(pts, resolution=64, sign="hpr").info()["sign_hull_cell"] == 0.0
    # the same solid model: every voxel centre farther than two voxels from
    # the sphere has the same sign either way
    x = rng.uniform(-1, 1, size=(20000, 3))
    far = np.abs(np.linalg.norm(x, axis=1) - subset.info()["scale"]) > 4 / 64
    a, b = subset.query(x[far]), exact.query(x[far])
    assert np.array_equal(a < 0, b < 0)
    with pytest.raises(ValueError, match="sign hull cell"):
        cloudsdf.convert(pts, resolution=64, sign_hull_cell=0.05)


def test_surface_hull_cell_is_the_clis_option_and_is_recorded():
    rng = np.random.default_rng(7)
    v = rng.normal(size=(30000, 3))
    pts = v / np.linalg.norm(v, axis=1, keepdims=True)  # about 9 points per 2-voxel cube at 64^3
    cubes = cloudsdf.convert(pts, resolution=64)
    exact = cloudsdf.convert(pts, resolution=64, surface_hull_cell=0)
    assert cubes.info()["surface_hull_cell"] == 2.0  # the default with the solid sign, taken
    assert exact.info()["surface_hull_cell"] == 0.0
    assert cloudsdf.convert(pts, resolution=64, sign="hpr").info()["surface_hull_cell"] == 0.0
    # noise puts a cube's points under its front: the cubes are not taken
    noisy = pts + rng.normal(scale=0.01, size=pts.shape)
    assert cloudsdf.convert(noisy, resolution=64).info()["surface_hull_cell"] == 0.0
    x = rng.uniform(-1, 1, size=(20000, 3))
    a, b = cubes.query(x), exact.query(x)
    assert np.max(np.abs(a - b)) < 0.5 / 64
    with pytest.raises(ValueError, match="surface hull cell"):
        cloudsdf.convert(pts, resolution=64, surface_hull_cell=0.05)


def test_bad_input_raises_python_exceptions(tmp_path):
    pts = fibonacci_sphere(500, 1.0)
    with pytest.raises(ValueError, match="no points"):
        cloudsdf.convert(np.zeros((0, 3)))
    bad = pts.copy()
    bad[17, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        cloudsdf.convert(bad, **SETTINGS)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        cloudsdf.convert(pts[:, :2])
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        cloudsdf.convert(pts.ravel())
    with pytest.raises(ValueError, match="resolution"):
        cloudsdf.convert(pts, resolution=4)
    with pytest.raises(ValueError, match="sign"):
        cloudsdf.convert(pts, sign="nope")
    with pytest.raises(OSError, match="nonexistent"):
        cloudsdf.read(str(tmp_path / "nonexistent.vdb"))
    with pytest.raises(OSError):
        cloudsdf.convert(str(tmp_path / "nonexistent.ply"))
    junk = tmp_path / "junk.vdb"
    junk.write_bytes(b"not a volume at all" * 10)
    with pytest.raises(ValueError, match="junk.vdb"):
        cloudsdf.read(str(junk))
    v = cloudsdf.convert(pts, **SETTINGS)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        v.query(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="sample count"):
        v.sample(0)
    with pytest.raises(ValueError):
        v.sample(100, rotation=3, rotations=3)
    with pytest.raises(ValueError, match="leaf_method"):
        v.area(leaf_method="nope")
    with pytest.raises(OSError):
        v.write(str(tmp_path / "no" / "such" / "dir" / "x.vdb"))


def test_ctrl_c_interrupts_a_conversion(tmp_path):
    """SIGINT during convert: KeyboardInterrupt soon after, not at the end."""
    script = textwrap.dedent("""
        import sys, time, numpy as np, cloudsdf
        rng = np.random.default_rng(0)
        d = rng.normal(size=(400000, 3)); d /= np.linalg.norm(d, axis=1, keepdims=True)
        print("start", flush=True)
        t = time.time()
        try:
            cloudsdf.convert(d, resolution=1024, views=100)
        except KeyboardInterrupt:
            print(f"interrupted after {time.time() - t:.2f} s", flush=True)
            sys.exit(3)
        print("finished", flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=dict(os.environ))
    try:
        assert p.stdout.readline().strip() == "start"
        time.sleep(2.0)
        sent = time.time()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
        latency = time.time() - sent
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    print(out, err, f"exit {p.returncode} {latency:.2f} s after SIGINT")
    assert p.returncode == 3, (out, err)
    assert "interrupted after" in out
    assert latency < 30


def test_the_gil_is_released_while_working(sphere):
    """Another Python thread runs while a query is in C++."""
    import threading
    v = cloudsdf.read(sphere["vdb"])
    xyz = np.random.default_rng(1).uniform(-1, 1, size=(3_000_000, 3))
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.002)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.05)
    start = len(ticks)
    t0 = time.perf_counter()
    v.query(xyz)
    elapsed = time.perf_counter() - t0
    during = len(ticks) - start
    done.set()
    t.join()
    print(f"query of 3e6 points: {elapsed:.3f} s, {during} ticks meanwhile")
    if elapsed > 0.05:
        assert during >= 3


def test_the_docs_training_loop_runs(tmp_path):
    """docs/python.md's DeepSDF-style loop, on two small synthetic shapes
    (resolution 64, one epoch of the torch part where torch is installed)."""
    import re
    doc = open(os.path.join(os.path.dirname(__file__), "..", "..", "docs", "python.md")).read()
    blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
    assert len(blocks) == 2
    (tmp_path / "scans").mkdir()
    cli("synth", "sphere", "-q", "--density", "1000", "-o", tmp_path / "scans" / "a.ply")
    cli("synth", "torus", "-q", "--density", "1000", "-o", tmp_path / "scans" / "b.ply")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        g = {}
        exec(compile(blocks[0].replace("resolution=256", "resolution=64"), "python.md numpy", "exec"), g)
        assert len(g["volumes"]) == 2 and (tmp_path / "scans" / "b.vdb").exists()
        try:
            import torch  # noqa: F401
        except ImportError:
            return
        exec(compile(blocks[1].replace("range(100)", "range(1)"), "python.md torch", "exec"), g)
        assert float(g["loss"]) < 1.0
    finally:
        os.chdir(cwd)
