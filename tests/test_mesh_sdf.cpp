// MeshSdf (exact distance, winding-number sign, topology) and surface
// sampling, against analytic answers: a box (exact SDF), an icosphere (within
// its sagitta of the unit sphere), hand-built open and non-manifold meshes.
#include "mesh_fixtures.h"
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/mesh_sdf.h>

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <random>

using namespace cloudsdf;
using cloudsdf::test::icosphere;

namespace {

// An axis-aligned box [-h, h]^3, 12 outward triangles.
TriangleMesh box(const Vec3& h) {
    TriangleMesh m;
    for (int i = 0; i < 8; ++i)
        m.vertices.emplace_back(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(), i & 4 ? h.z() : -h.z());
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                             {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

double boxSdf(const Vec3& x, const Vec3& h) {
    const Vec3 q = x.cwiseAbs() - h;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Largest gap between the unit sphere and the mesh: 1 - min distance from
// the origin to a triangle (the sagitta).
double sagitta(const TriangleMesh& m) {
    double lo = 1;
    for (const auto& f : m.triangles) {
        const Vec3 &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
        const Vec3 n = (b - a).cross(c - a).normalized();
        lo = std::min(lo, std::abs(n.dot(a)));
    }
    return 1 - lo;
}

}  // namespace

TEST(MeshSdf, BoxIsExact) {
    const Vec3 h(0.5, 0.3, 0.2);
    const MeshSdf sdf(box(h));
    EXPECT_TRUE(sdf.isSigned());
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int i = 0; i < 5000; ++i) {
        const Vec3 x(u(rng), u(rng), u(rng));
        ASSERT_NEAR(sdf(x), boxSdf(x, h), 1e-12) << x.transpose();
    }
    Vec3 closest;
    EXPECT_NEAR(sdf.unsignedDistance(Vec3(2, 0, 0), &closest), 1.5, 1e-12);
    EXPECT_NEAR((closest - Vec3(0.5, 0, 0)).norm(), 0, 1e-12);
}

TEST(MeshSdf, IcosphereMatchesUnitSphere) {
    const TriangleMesh m = icosphere(4);  // 5120 triangles
    const double tol = sagitta(m) + 1e-12;
    ASSERT_LT(tol, 0.002);
    const MeshSdf sdf(m);
    const MeshSdf exact(m, 1e12);  // no far-field approximation: exact sums
    EXPECT_TRUE(sdf.isSigned());
    EXPECT_TRUE(sdf.topology().watertight());
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-2, 2);
    int wrongSign = 0;
    for (int i = 0; i < 20000; ++i) {
        const Vec3 x(u(rng), u(rng), u(rng));
        const double truth = x.norm() - 1;
        const double d = sdf(x);
        ASSERT_NEAR(std::abs(d), std::abs(truth), tol) << x.transpose();
        if (std::abs(truth) > tol) wrongSign += (d < 0) != (truth < 0);
        if (std::abs(truth) > 0.05) {
            // exact sums of solid angles: 0 or 1 to rounding; the first-order
            // far field is within a few percent, far from the 1/2 threshold
            if (i < 4000)
                ASSERT_NEAR(exact.windingNumber(x), truth < 0 ? 1.0 : 0.0, 1e-9) << x.transpose();
            ASSERT_NEAR(sdf.windingNumber(x), truth < 0 ? 1.0 : 0.0, 0.05) << x.transpose();
        }
    }
    EXPECT_EQ(wrongSign, 0);
}

TEST(MeshSdf, InwardFacingMeshHasTheSameInside) {
    TriangleMesh m = icosphere(2);
    for (auto& f : m.triangles) std::swap(f[1], f[2]);
    const MeshSdf sdf(m);
    EXPECT_TRUE(sdf.inside(Vec3(0.1, 0.2, 0.3)));
    EXPECT_FALSE(sdf.inside(Vec3(1.2, 0.2, 0.3)));
    EXPECT_LT(sdf(Vec3::Zero()), 0);
}

TEST(MeshSdf, OpenMeshIsUnsigned) {
    TriangleMesh m = icosphere(2);
    m.triangles.resize(m.triangles.size() - 5);
    const MeshSdf sdf(m);
    EXPECT_FALSE(sdf.isSigned());
    EXPECT_GT(sdf.topology().boundaryEdges, 0u);
    EXPECT_NE(sdf.topology().describe().find("boundary"), std::string::npos);
    EXPECT_GT(sdf(Vec3::Zero()), 0.9);  // unsigned: positive inside too
}

TEST(MeshSdf, TopologyFindsNonManifoldAndFlippedEdges) {
    TriangleMesh fan;
    fan.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1)};
    fan.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};  // three faces on edge 0-1
    EXPECT_EQ(checkTopology(fan).nonManifoldEdges, 1u);
    EXPECT_FALSE(checkTopology(fan).watertight());

    TriangleMesh b = box(Vec3(1, 1, 1));
    EXPECT_TRUE(checkTopology(b).watertight());
    std::swap(b.triangles[0][1], b.triangles[0][2]);
    const MeshTopology t = checkTopology(b);
    EXPECT_EQ(t.inconsistentEdges, 3u);
    EXPECT_FALSE(t.watertight());
}

TEST(MeshSdf, BadMeshesThrow) {
    TriangleMesh empty;
    empty.vertices = {Vec3(0, 0, 0)};
    EXPECT_THROW(MeshSdf{empty}, InputError);
    TriangleMesh bad = box(Vec3(1, 1, 1));
    bad.triangles[3][1] = 99;
    EXPECT_THROW(MeshSdf{bad}, InputError);
    TriangleMesh nan = box(Vec3(1, 1, 1));
    nan.vertices[0].x() = std::nan("");
    EXPECT_THROW(MeshSdf{nan}, InputError);
    EXPECT_THROW(MeshSdf(box(Vec3(1, 1, 1)), 0.5), ValueError);
}

TEST(Sampling, UniformByAreaAndSeeded) {
    // Two triangles of areas 1 and 3.
    TriangleMesh m;
    m.vertices = {Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(0, 1, 0), Vec3(10, 0, 0), Vec3(16, 0, 0), Vec3(10, 1, 0)};
    m.triangles = {{0, 1, 2}, {3, 4, 5}};
    EXPECT_DOUBLE_EQ(meshArea(m), 4.0);
    std::vector<int> faces;
    const PointCloud p = sampleSurfacePoints(m, 40000, 11, &faces);
    ASSERT_EQ(p.size(), 40000u);
    const double second = double(std::count(faces.begin(), faces.end(), 1)) / faces.size();
    EXPECT_NEAR(second, 0.75, 4 * std::sqrt(0.75 * 0.25 / 40000));  // 4 sigma
    // uniform within a triangle: the mean is the centroid
    Vec3 mean = Vec3::Zero();
    int n = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
        if (faces[i] == 0) { mean += p[i]; ++n; }
    mean /= n;
    EXPECT_NEAR(mean.x(), 2.0 / 3, 0.02);
    EXPECT_NEAR(mean.y(), 1.0 / 3, 0.01);
    EXPECT_EQ(sampleSurfacePoints(m, 100, 11), sampleSurfacePoints(m, 100, 11));
    EXPECT_NE(sampleSurfacePoints(m, 100, 11), sampleSurfacePoints(m, 100, 12));
}

TEST(Sampling, DensityGivesCountAndPointsOnTheSurface) {
    const TriangleMesh m = icosphere(3);
    const double area = meshArea(m);
    const PointCloud p = sampleSurfaceDensity(m, 100, 1);
    EXPECT_EQ(p.size(), std::size_t(std::round(100 * area)));
    const MeshSdf sdf(m);
    for (const Vec3& x : p) ASSERT_LT(sdf.unsignedDistance(x), 1e-12);
    EXPECT_THROW(sampleSurfaceDensity(m, 0, 1), ValueError);
    EXPECT_THROW(sampleSurfaceDensity(m, -5, 1), ValueError);
    EXPECT_THROW(sampleSurfaceDensity(m, std::nan(""), 1), ValueError);
    TriangleMesh flat;
    flat.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)};
    flat.triangles = {{0, 1, 2}};
    EXPECT_THROW(sampleSurfaceDensity(flat, 10, 1), InputError);
}

TEST(MeshSdf, SharedSpotAndFandiskAreWatertight) {
    CLOUDSDF_REQUIRE_SHARED(spot, "meshes/spot.obj");
    CLOUDSDF_REQUIRE_SHARED(fandisk, "meshes/fandisk.obj");
    for (const std::string& path : {spot, fandisk}) {
        const TriangleMesh m = readMesh(path);
        const MeshSdf sdf(m);
        EXPECT_TRUE(sdf.isSigned()) << path << ": " << sdf.topology().describe();
    }
}
