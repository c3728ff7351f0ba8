// Stage 7: the zero level set as a triangle mesh (OpenVDB volumeToMesh), and
// mesh files: read by our own readers (src/mesh_read.cpp), written through
// OpenMesh's writers.
//
// Orientation. For a grid of class GRID_LEVEL_SET (inside negative)
// OpenVDB 10's volumeToMesh emits polygons whose vertex order is clockwise
// seen from outside: the raw quads of a level-set sphere enclose a negative
// signed volume (tests/test_mesh.cpp, MeshExtract.OpenVdbWindingIsInwardFor-
// LevelSets, checks exactly that). extractMesh therefore reverses every
// polygon, so that TriangleMesh is counter-clockwise seen from outside with
// outward normals (MeshExtract.SphereIsClosedAndOutward: positive volume,
// every face normal pointing away from the centre). Should a future OpenVDB
// change its winding, the first test fails instead of meshes silently
// turning inside out.
#include "cloudsdf/mesh.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/volume.h"
#include "detail/mesh_read.h"
#include "detail/read_bytes.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <unordered_map>

namespace cloudsdf {

namespace {

// OpenVDB 10 winding for level sets, as measured (see the file comment).
constexpr bool kOpenVdbWindingIsInward = true;

struct DoubleTraits : public OpenMesh::DefaultTraits {
    typedef OpenMesh::Vec3d Point;
    typedef OpenMesh::Vec3d Normal;
};
using ReadMeshT = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;
using WriteMeshT = OpenMesh::TriMesh_ArrayKernelT<>;

// The library never prints: OpenMesh's readers and writers report to
// omerr()/omlog()/omout(), which are switched off once, for the process.
void silenceOpenMesh() {
    static std::once_flag once;
    std::call_once(once, [] {
        omerr().disable();
        omlog().disable();
        omout().disable();
    });
}

std::string lowerExtension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

bool isMeshExtension(const std::string& ext) {
    return ext == ".ply" || ext == ".obj" || ext == ".off" || ext == ".stl";
}

struct PositionHash {
    std::size_t operator()(const Vec3& p) const {
        std::size_t h = 1469598103934665603ull;
        for (int i = 0; i < 3; ++i) {
            double v = p[i] == 0.0 ? 0.0 : p[i];  // +0 and -0 are one position
            std::uint64_t bits;
            std::memcpy(&bits, &v, sizeof bits);
            h = (h ^ bits) * 1099511628211ull;
        }
        return h;
    }
};
struct PositionEqual {
    bool operator()(const Vec3& a, const Vec3& b) const {
        return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
    }
};

// Split a quad into two triangles along its shorter diagonal (better shaped
// triangles; either split keeps the mesh closed).
void splitQuad(const std::vector<Vec3>& v, const std::array<int, 4>& q,
               std::vector<std::array<int, 3>>& out) {
    const double d02 = (v[q[0]] - v[q[2]]).squaredNorm();
    const double d13 = (v[q[1]] - v[q[3]]).squaredNorm();
    if (d02 <= d13) {
        out.push_back({q[0], q[1], q[2]});
        out.push_back({q[0], q[2], q[3]});
    } else {
        out.push_back({q[0], q[1], q[3]});
        out.push_back({q[1], q[2], q[3]});
    }
}

bool degenerate(const std::array<int, 3>& t) {
    return t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
}

TriangleMesh mergeIdenticalVertices(const TriangleMesh& mesh);

}  // namespace

TriangleMesh meshLevelSet(const openvdb::FloatGrid& grid, double iso, double adaptivity) {
    if (!(adaptivity >= 0.0 && adaptivity <= 1.0))
        throw ValueError("mesh adaptivity must be in [0, 1], got " + std::to_string(adaptivity));
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(grid, points, tris, quads, iso, adaptivity,
                                 /*relaxDisorientedTriangles=*/true);
    TriangleMesh mesh;
    mesh.vertices.reserve(points.size());
    for (const auto& p : points) mesh.vertices.emplace_back(p[0], p[1], p[2]);
    mesh.triangles.reserve(tris.size() + 2 * quads.size());
    for (const auto& t : tris) {
        std::array<int, 3> tri{int(t[0]), int(t[1]), int(t[2])};
        if (kOpenVdbWindingIsInward) std::swap(tri[1], tri[2]);
        if (!degenerate(tri)) mesh.triangles.push_back(tri);
    }
    for (const auto& q : quads) {
        std::array<int, 4> quad{int(q[0]), int(q[1]), int(q[2]), int(q[3])};
        if (kOpenVdbWindingIsInward) std::swap(quad[1], quad[3]);
        const std::size_t first = mesh.triangles.size();
        splitQuad(mesh.vertices, quad, mesh.triangles);
        // adaptive meshing may collapse a quad edge
        mesh.triangles.erase(std::remove_if(mesh.triangles.begin() + first,
                                            mesh.triangles.end(), degenerate),
                             mesh.triangles.end());
    }
    return mesh;
}

TriangleMesh extractMesh(const SdfVolume& volume, const MeshSettings& settings) {
    if (!volume.grid) throw InputError("volume has no \"sdf\" grid");
    const double band = volume.info.band() > 0 ? volume.info.band()
                                             : double(volume.grid->background());
    if (!std::isfinite(settings.iso) || std::abs(settings.iso) >= band)
        throw ValueError("iso value " + std::to_string(settings.iso) +
                         " lies outside the narrow band (+-" + std::to_string(band) + ")");
    const double scale = volume.info.scale;
    const Vec3 offset = volume.info.offset;
    if (!settings.normalized && !(scale > 0 && std::isfinite(scale)))
        throw InputError("volume metadata has an invalid scale " + std::to_string(scale));

    TriangleMesh mesh = meshLevelSet(*volume.grid, settings.iso, settings.adaptivity);
    if (mesh.triangles.empty())
        throw InputError("the volume has no surface at iso " + std::to_string(settings.iso) +
                         " (every value lies on one side of it)");
    if (!settings.normalized)
        for (Vec3& v : mesh.vertices) v = Vec3(v / scale - offset);  // cloud units
    return mesh;
}

namespace {
TriangleMesh mergeIdenticalVertices(const TriangleMesh& mesh) {
    TriangleMesh out;
    std::unordered_map<Vec3, int, PositionHash, PositionEqual> index;
    index.reserve(mesh.vertices.size());
    std::vector<int> remap(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        auto [it, inserted] = index.emplace(mesh.vertices[i], int(out.vertices.size()));
        if (inserted) out.vertices.push_back(mesh.vertices[i]);
        remap[i] = it->second;
    }
    out.triangles.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        std::array<int, 3> r{remap[t[0]], remap[t[1]], remap[t[2]]};
        if (!degenerate(r)) out.triangles.push_back(r);
    }
    return out;
}
}  // namespace

TriangleMesh readMesh(const std::string& path) {
    const std::string ext = lowerExtension(path);
    if (!isMeshExtension(ext))
        throw ValueError(path + ": unknown mesh extension \"" + ext +
                         "\" (expected .ply, .obj, .off or .stl)");
    // Our own readers, not OpenMesh's (src/mesh_read.cpp, docs/hardening.md).
    const std::string data = detail::readWholeFile(path);
    const TriangleMesh raw = detail::readMeshBytes(path, data, ext);
    // OBJ files split vertices at texture seams, STL stores each triangle's
    // own corners: one position, one vertex.
    TriangleMesh mesh = mergeIdenticalVertices(raw);
    if (mesh.triangles.empty()) throw InputError(path + ": the mesh has no faces");
    return mesh;
}

void writeMesh(const std::string& path, const TriangleMesh& mesh) {
    const std::string ext = lowerExtension(path);
    if (!isMeshExtension(ext))
        throw ValueError(path + ": unknown mesh extension \"" + ext +
                         "\" (expected .ply, .obj, .off or .stl)");
    if (mesh.triangles.empty()) throw ValueError(path + ": the mesh has no triangles to write");
    const int nv = int(mesh.vertices.size());
    for (const auto& t : mesh.triangles)
        for (int i : t)
            if (i < 0 || i >= nv) throw ValueError(path + ": triangle index out of range");

    silenceOpenMesh();
    WriteMeshT om;
    std::vector<WriteMeshT::VertexHandle> handles(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Vec3& p = mesh.vertices[i];
        handles[i] = om.add_vertex(WriteMeshT::Point(float(p[0]), float(p[1]), float(p[2])));
    }
    for (const auto& t : mesh.triangles) {
        if (degenerate(t)) continue;
        auto fh = om.add_face(handles[t[0]], handles[t[1]], handles[t[2]]);
        if (!fh.is_valid()) {
            // A non-manifold configuration OpenMesh's halfedges cannot hold:
            // keep the face on its own copies of the vertices (same positions,
            // so readMesh joins it back).
            WriteMeshT::VertexHandle c[3];
            for (int k = 0; k < 3; ++k) c[k] = om.add_vertex(om.point(handles[t[k]]));
            om.add_face(c[0], c[1], c[2]);
        }
    }
    OpenMesh::IO::Options options;
    if (ext == ".ply" || ext == ".stl") options += OpenMesh::IO::Options::Binary;
    AtomicFile out(path);
    if (!OpenMesh::IO::write_mesh(om, out.tempPath(), options))
        throw IoError(path + ": cannot write the mesh");
    out.commit();
}

}  // namespace cloudsdf
