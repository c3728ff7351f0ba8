// Meshes of the zero level set (closed, outward, in cloud units), mesh files
// through OpenMesh (read back by OpenMesh and by Debian's python3-open3d),
// and the `mesh` subcommand's failures.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/synth.h>
#include <cloudsdf/volume.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <openvdb/tools/VolumeToMesh.h>

#include <cmath>
#include <map>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

struct Topology {
    bool addedAll = true;        // OpenMesh accepted every face (manifold, consistent)
    std::size_t boundaryEdges = 0;
    std::size_t edges = 0;
    int euler = 0;               // V - E + F
};

// Topology as OpenMesh sees it: a face OpenMesh cannot attach means a
// non-manifold or inconsistently oriented neighbourhood.
Topology topology(const TriangleMesh& mesh) {
    OpenMesh::TriMesh_ArrayKernelT<> om;
    std::vector<OpenMesh::VertexHandle> vh;
    for (const Vec3& v : mesh.vertices) vh.push_back(om.add_vertex({float(v[0]), float(v[1]), float(v[2])}));
    Topology t;
    for (const auto& f : mesh.triangles)
        t.addedAll &= om.add_face(vh[f[0]], vh[f[1]], vh[f[2]]).is_valid();
    for (const auto& e : om.edges()) t.boundaryEdges += om.is_boundary(e);
    t.edges = om.n_edges();
    t.euler = int(om.n_vertices()) - int(om.n_edges()) + int(om.n_faces());
    return t;
}

SdfVolume sphereVolume(double r, double eps, int resolution, const Normalization& norm = {}) {
    VolumeSettings vs;
    vs.resolution = resolution;
    return distanceVolume(*makeSphere(r), eps, vs, norm);
}

}  // namespace

TEST(MeshExtract, OpenVdbWindingIsInwardForLevelSets) {
    // What extractMesh corrects: OpenVDB 10's raw polygons of a level set
    // (inside negative) enclose a negative signed volume.
    const SdfVolume v = sphereVolume(0.5, 0.02, 64);
    std::vector<openvdb::Vec3s> pts;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*v.grid, pts, quads, 0.0);
    ASSERT_FALSE(quads.empty());
    double vol = 0;
    for (const auto& q : quads)
        for (int k : {1, 2}) {
            const openvdb::Vec3d a = pts[q[0]], b = pts[q[k]], c = pts[q[k + 1]];
            vol += a.dot(b.cross(c)) / 6.0;
        }
    EXPECT_LT(vol, 0.0);
}

TEST(MeshExtract, SphereIsClosedAndOutward) {
    const double r = 0.5, eps = 0.02;
    const SdfVolume v = sphereVolume(r, eps, 128);
    MeshSettings ms;
    ms.normalized = true;
    const TriangleMesh mesh = extractMesh(v, ms);
    const Topology t = topology(mesh);
    EXPECT_TRUE(t.addedAll);
    EXPECT_EQ(t.boundaryEdges, 0u);
    EXPECT_EQ(t.euler, 2);  // a sphere
    const double R = r + eps;
    EXPECT_NEAR(meshVolume(mesh), 4.0 / 3.0 * M_PI * R * R * R, 0.01 * 4.0 / 3.0 * M_PI * R * R * R);
    int inward = 0;
    for (const auto& f : mesh.triangles) {
        const Vec3 a = mesh.vertices[f[0]], b = mesh.vertices[f[1]], c = mesh.vertices[f[2]];
        inward += (b - a).cross(c - a).dot((a + b + c) / 3.0) <= 0;
    }
    EXPECT_EQ(inward, 0);
    for (const Vec3& p : mesh.vertices) EXPECT_NEAR(p.norm(), R, 0.25 * v.info.voxelSize());
}

TEST(MeshExtract, TorusAndBoxAreClosedWithTheRightGenus) {
    VolumeSettings vs;
    vs.resolution = 128;
    const TriangleMesh torus = extractMesh(distanceVolume(*makeTorus(0.6, 0.2), 0.02, vs));
    const Topology tt = topology(torus);
    EXPECT_TRUE(tt.addedAll);
    EXPECT_EQ(tt.boundaryEdges, 0u);
    EXPECT_EQ(tt.euler, 0);  // genus 1
    EXPECT_GT(meshVolume(torus), 0);
    const TriangleMesh box = extractMesh(distanceVolume(*makeBox(), 0.02, vs));
    const Topology tb = topology(box);
    EXPECT_TRUE(tb.addedAll);
    EXPECT_EQ(tb.boundaryEdges, 0u);
    EXPECT_EQ(tb.euler, 2);
}

TEST(MeshExtract, ThinDiskAndPlantAreClosedAndOutward) {
    VolumeSettings vs;
    vs.resolution = 256;
    for (const auto& shape : {makeDisk(0.6), makePlant()}) {
        const SdfVolume v = distanceVolume(*shape, 0.02, vs);
        const TriangleMesh mesh = extractMesh(v);
        const Topology t = topology(mesh);
        EXPECT_TRUE(t.addedAll) << shape->truth().shape;
        EXPECT_EQ(t.boundaryEdges, 0u) << shape->truth().shape;
        EXPECT_GT(meshVolume(mesh), 0) << shape->truth().shape;
    }
}

TEST(MeshExtract, AdaptiveMeshIsSmallerAndStillClosed) {
    const SdfVolume v = sphereVolume(0.5, 0.02, 128);
    MeshSettings exact, adaptive;
    adaptive.adaptivity = 0.5;
    const TriangleMesh a = extractMesh(v, exact), b = extractMesh(v, adaptive);
    EXPECT_LT(b.triangles.size(), a.triangles.size() / 2);
    const Topology t = topology(b);
    EXPECT_EQ(t.boundaryEdges, 0u);
    EXPECT_GT(meshVolume(b), 0);
    // adaptive polygons cut across the curvature: 1.8% less area at 0.5
    EXPECT_NEAR(meshArea(b), meshArea(a), 0.03 * meshArea(a));
}

TEST(MeshExtract, UndoesTheNormalizationUnlessAskedNotTo) {
    Normalization norm;
    norm.offset = Vec3(-1, 1, 2);  // the cloud's origin sits at (-0.25, 0.25, 0.5) normalized
    norm.scale = 0.25;             // cloud radius 2 -> normalized 0.5
    const SdfVolume v = sphereVolume(2.0, 0.02, 96, norm);
    const TriangleMesh cloud = extractMesh(v);
    MeshSettings ms;
    ms.normalized = true;
    const TriangleMesh normalized = extractMesh(v, ms);
    ASSERT_EQ(cloud.vertices.size(), normalized.vertices.size());
    for (std::size_t i = 0; i < cloud.vertices.size(); ++i)
        EXPECT_NEAR((cloud.vertices[i] - norm.undo(normalized.vertices[i])).norm(), 0, 1e-9);
    Vec3 centre = Vec3::Zero(), normalizedCentre = Vec3::Zero();
    for (const Vec3& p : cloud.vertices) centre += p;
    for (const Vec3& p : normalized.vertices) normalizedCentre += p;
    centre /= double(cloud.vertices.size());
    normalizedCentre /= double(cloud.vertices.size());
    EXPECT_NEAR(centre.norm(), 0, 0.01);
    EXPECT_NEAR((normalizedCentre - Vec3(-0.25, 0.25, 0.5)).norm(), 0, 0.005);
    EXPECT_NEAR(meshArea(cloud), meshArea(normalized) / (0.25 * 0.25), 1e-6 * meshArea(cloud));
}

TEST(MeshExtract, NoSurfaceOrBadSettingsAreErrors) {
    SdfVolume v = sphereVolume(0.5, 0.02, 32);
    MeshSettings ms;
    ms.adaptivity = 1.5;
    EXPECT_THROW(extractMesh(v, ms), ValueError);
    ms.adaptivity = 0;
    ms.iso = 10.0;
    EXPECT_THROW(extractMesh(v, ms), ValueError);
    SdfVolume empty = v;
    empty.grid = openvdb::FloatGrid::create(float(v.info.band()));
    empty.grid->setTransform(v.grid->transform().copy());
    empty.grid->setGridClass(openvdb::GRID_LEVEL_SET);
    EXPECT_THROW(extractMesh(empty), InputError);
    // all positive but with active voxels
    empty.grid->tree().setValueOn(openvdb::Coord(0, 0, 0), 0.05f);
    EXPECT_THROW(extractMesh(empty), InputError);
    SdfVolume none;
    EXPECT_THROW(extractMesh(none), InputError);
}

TEST(MeshFiles, RoundTripEveryFormat) {
    ScratchDir dir;
    const TriangleMesh mesh = extractMesh(sphereVolume(0.5, 0.02, 48));
    for (const std::string ext : {"ply", "obj", "off", "stl", "PLY"}) {
        const std::string path = dir.file("sphere." + ext);
        writeMesh(path, mesh);
        const TriangleMesh back = readMesh(path);
        EXPECT_EQ(back.vertices.size(), mesh.vertices.size()) << ext;
        EXPECT_EQ(back.triangles.size(), mesh.triangles.size()) << ext;
        EXPECT_NEAR(meshArea(back), meshArea(mesh), 1e-5 * meshArea(mesh)) << ext;
        EXPECT_NEAR(meshVolume(back), meshVolume(mesh), 1e-5 * meshVolume(mesh)) << ext;
        const Topology t = topology(back);
        EXPECT_EQ(t.boundaryEdges, 0u) << ext;
    }
    // nothing but the five files: no temporaries left behind
    EXPECT_EQ(listDir(dir.path()).size(), 5u);
}

TEST(MeshFiles, UnknownExtensionAndEmptyMeshWriteNothing) {
    ScratchDir dir;
    const TriangleMesh mesh = extractMesh(sphereVolume(0.5, 0.02, 32));
    EXPECT_THROW(writeMesh(dir.file("m.xyz"), mesh), ValueError);
    EXPECT_THROW(writeMesh(dir.file("m"), mesh), ValueError);
    EXPECT_THROW(writeMesh(dir.file("m.ply"), TriangleMesh{}), ValueError);
    EXPECT_THROW(writeMesh(dir.file("no/such/dir/m.ply"), mesh), IoError);
    EXPECT_TRUE(listDir(dir.path()).empty());
}

TEST(MeshFiles, ReadErrors) {
    ScratchDir dir;
    EXPECT_THROW(readMesh(dir.file("missing.ply")), IoError);
    EXPECT_THROW(readMesh(dir.file("mesh.vdb")), ValueError);
    // a PLY point cloud: vertices, no faces
    writeText(dir.file("cloud.ply"),
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
              "0 0 0\n1 0 0\n0 1 0\n");
    EXPECT_THROW(readMesh(dir.file("cloud.ply")), InputError);
    writeText(dir.file("empty.obj"), "# nothing\nv 0 0 0\nv 1 0 0\n");
    EXPECT_THROW(readMesh(dir.file("empty.obj")), InputError);
    writeText(dir.file("garbage.off"), "this is not an OFF file\n");
    EXPECT_THROW(readMesh(dir.file("garbage.off")), InputError);
}

TEST(MeshFiles, SharedMeshesAreClosedOnceSeamsAreMerged) {
    CLOUDSDF_REQUIRE_SHARED(spot, "meshes/spot.obj");
    CLOUDSDF_REQUIRE_SHARED(fandisk, "meshes/fandisk.obj");
    for (const std::string& path : {spot, fandisk}) {
        const TriangleMesh mesh = readMesh(path);
        const Topology t = topology(mesh);
        EXPECT_TRUE(t.addedAll) << path;
        EXPECT_EQ(t.boundaryEdges, 0u) << path;
        EXPECT_EQ(t.euler, 2) << path;  // both are genus 0
        EXPECT_GT(meshVolume(mesh), 0) << path;
    }
    EXPECT_EQ(readMesh(spot).vertices.size(), 2930u);
}

// --- the `mesh` subcommand ---------------------------------------------------

TEST(MeshCli, WritesAClosedMeshThatOpen3dReads) {
    ScratchDir dir;
    Normalization norm;
    norm.scale = 0.5;  // cloud units twice the normalized ones
    writeVolume(dir.file("sphere.vdb"), sphereVolume(1.0, 0.02, 64, norm));
    const RunResult r = runCli("mesh " + dir.file("sphere.vdb") + " -o " + dir.file("sphere.ply"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const TriangleMesh mesh = readMesh(dir.file("sphere.ply"));
    const Topology t = topology(mesh);
    EXPECT_EQ(t.boundaryEdges, 0u);
    const double R = (0.5 + 0.02) / 0.5;  // cloud units
    EXPECT_NEAR(meshVolume(mesh), 4.0 / 3.0 * M_PI * R * R * R, 0.02 * 4.0 / 3.0 * M_PI * R * R * R);

    const RunResult py = runPython("check_mesh_open3d.py",
                                   dir.file("sphere.ply") + " " + std::to_string(mesh.vertices.size()) +
                                       " " + std::to_string(mesh.triangles.size()));
    EXPECT_EQ(py.exitCode, 0) << py.out << py.err;
    EXPECT_NE(py.out.find("watertight True"), std::string::npos) << py.out;

    const RunResult n = runCli("mesh " + dir.file("sphere.vdb") + " -o " + dir.file("n.obj") +
                               " --normalized --adaptivity 0.3 --iso 0.01");
    ASSERT_EQ(n.exitCode, 0) << n.err;
    // adaptive polygons at 64^3 stray up to ~half a voxel (0.031) from the level
    for (const Vec3& p : readMesh(dir.file("n.obj")).vertices) EXPECT_NEAR(p.norm(), 0.53, 0.02);
}

TEST(MeshCli, BadInputFailsAndWritesNothing) {
    ScratchDir dir;
    SdfVolume v = sphereVolume(0.5, 0.02, 32);
    writeVolume(dir.file("sphere.vdb"), v);
    v.grid = openvdb::FloatGrid::create(float(v.info.band()));  // no surface at all
    v.grid->setName("sdf");
    v.grid->setGridClass(openvdb::GRID_LEVEL_SET);
    v.grid->setTransform(openvdb::math::Transform::createLinearTransform(v.info.voxelSize()));
    writeInfo(v.info, *v.grid);
    writeVolume(dir.file("empty.vdb"), v);
    const std::size_t before = listDir(dir.path()).size();

    RunResult r = runCli("mesh " + dir.file("empty.vdb") + " -o " + dir.file("out.ply"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("error:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("no surface"), std::string::npos) << r.err;
    r = runCli("mesh " + dir.file("sphere.vdb") + " -o " + dir.file("out.xyz"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("extension"), std::string::npos) << r.err;
    r = runCli("mesh " + dir.file("missing.vdb") + " -o " + dir.file("out.ply"));
    EXPECT_NE(r.exitCode, 0);
    r = runCli("mesh " + dir.file("sphere.vdb") + " -o " + dir.file("out.ply") + " --adaptivity 2");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(listDir(dir.path()).size(), before);  // no output, no temporaries
}
