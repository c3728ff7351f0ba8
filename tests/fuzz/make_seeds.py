#!/usr/bin/env python3
"""Writes the fuzzers' seed corpus: small valid files of every variant each
reader takes, one directory per harness (tests/fuzz/README.md). Made here,
not committed; the .vdb seed comes from the CLI (tools/sanitize.sh).

    python3 tests/fuzz/make_seeds.py OUT_DIR
"""
import os
import struct
import sys

out = sys.argv[1]
POINTS = [(0.1, -2.5, 3.0), (1 / 3, 1e-7, -12.5), (0.0, 0.0, 0.0), (42.125, -7.75, 1.0)]
TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_F = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def put(harness, name, data):
    d = os.path.join(out, harness)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


# --- PLY clouds: ascii, both byte orders, float and double, a list element
def ply_cloud(fmt, typ):
    head = (f"ply\nformat {fmt} 1.0\ncomment seed\nelement camera 1\nproperty list uchar int ids\n"
            f"element vertex {len(POINTS)}\nproperty {typ} x\nproperty {typ} y\nproperty uchar red\n"
            f"property {typ} z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    if fmt == "ascii":
        body = "2 7 8\n" + "".join(f"{x} {y} 200 {z}\n" for x, y, z in POINTS) + "3 0 1 2\n"
        return head + body
    e = "<" if fmt == "binary_little_endian" else ">"
    c = "f" if typ == "float" else "d"
    b = struct.pack(e + "Bii", 2, 7, 8)
    for x, y, z in POINTS:
        b += struct.pack(e + c + c + "B" + c, x, y, 200, z)
    b += struct.pack(e + "Biii", 3, 0, 1, 2)
    return head.encode() + b


put("fuzz_cloud_ply", "ascii.ply", ply_cloud("ascii", "double"))
put("fuzz_cloud_ply", "le_float.ply", ply_cloud("binary_little_endian", "float"))
put("fuzz_cloud_ply", "be_double.ply", ply_cloud("binary_big_endian", "double"))

# --- PCD: ascii, binary, binary_compressed (LZF literal runs only)
def pcd_head(fields, sizes, types, data, n=len(POINTS)):
    return (f"# .PCD v0.7\nVERSION 0.7\nFIELDS {fields}\nSIZE {sizes}\nTYPE {types}\n"
            f"COUNT {' '.join('1' for _ in fields.split())}\nWIDTH {n}\nHEIGHT 1\n"
            f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n")


put("fuzz_cloud_pcd", "ascii.pcd", pcd_head("x y z rgb", "4 4 4 4", "F F F U", "ascii") +
    "".join(f"{x} {y} {z} 4278190080\n" for x, y, z in POINTS))
put("fuzz_cloud_pcd", "binary.pcd", pcd_head("i x y z", "4 8 8 8", "F F F F", "binary").encode() +
    b"".join(struct.pack("<fddd", 0.5, *p) for p in POINTS))
raw = b"".join(struct.pack("<f", p[a]) for a in range(3) for p in POINTS)
raw += b"".join(struct.pack("<H", 1) for _ in POINTS)
lzf = b"".join(bytes([len(raw[i:i + 32]) - 1]) + raw[i:i + 32] for i in range(0, len(raw), 32))
put("fuzz_cloud_pcd", "compressed.pcd", pcd_head("x y z label", "4 4 4 2", "F F F U", "binary_compressed").encode() +
    struct.pack("<II", len(lzf), len(raw)) + lzf)

# --- text clouds
put("fuzz_cloud_xyz", "plain.xyz", "# comment\n" + "".join(f"{x} {y} {z}\n" for x, y, z in POINTS))
put("fuzz_cloud_xyz", "header.xyz", "x,y,z,r\n" + "".join(f"{x}, {y},{z},1\n" for x, y, z in POINTS))
put("fuzz_cloud_xyz", "six.xyz", "".join(f"{x}\t{y}\t{z} 0 0 1\n" for x, y, z in POINTS))

# --- meshes: a tetrahedron in every format
put("fuzz_mesh_obj", "tet.obj", "# tet\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in TET_V) +
    "vt 0 0\nvn 0 0 1\nf 1/1 3/1 2/1\nf 1//1 2//1 4//1\nf -4 -1 -2\nf 2 3 4\n")
put("fuzz_mesh_off", "tet.off", "OFF\n# c\n4 4 6\n" + "".join(f"{x} {y} {z}\n" for x, y, z in TET_V) +
    "".join(f"3 {a} {b} {c}\n" for a, b, c in TET_F))
put("fuzz_mesh_off", "quad.off", "COFF 4 1 0\n0 0 0 1 1 1\n1 0 0 1 1 1\n1 1 0 1 1 1\n0 1 0 1 1 1\n4 0 1 2 3 255 0 0\n")
mesh_head = ("element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 4\nproperty list uchar int vertex_indices\nend_header\n")
put("fuzz_mesh_ply", "ascii.ply", "ply\nformat ascii 1.0\n" + mesh_head +
    "".join(f"{x} {y} {z}\n" for x, y, z in TET_V) + "".join(f"3 {a} {b} {c}\n" for a, b, c in TET_F))
put("fuzz_mesh_ply", "binary.ply", ("ply\nformat binary_little_endian 1.0\n" + mesh_head).encode() +
    b"".join(struct.pack("<fff", *v) for v in TET_V) + b"".join(struct.pack("<Biii", 3, *f) for f in TET_F))
stl = b" " * 80 + struct.pack("<I", len(TET_F))
for f in TET_F:
    stl += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *TET_V[k]) for k in f) + b"\0\0"
put("fuzz_mesh_stl", "binary.stl", stl)
put("fuzz_mesh_stl", "ascii.stl", "solid t\n" + "".join(
    "facet normal 0 0 0\nouter loop\n" + "".join("vertex %g %g %g\n" % TET_V[k] for k in f) + "endloop\nendfacet\n"
    for f in TET_F) + "endsolid t\n")
