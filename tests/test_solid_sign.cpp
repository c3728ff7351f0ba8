// The solid sign (solid_sign.h) on clouds made the way the world makes them:
// uniformly random samples of a sphere, a torus and a disk, with and without
// Gaussian noise, judged against the analytic SDF of the eps-model. The
// paper's sign (--sign hpr) fails the same checks on the sparse sphere.
#include "random_clouds.h"
#include "support.h"

#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/mesh_sdf.h>
#include <cloudsdf/sample.h>
#include <cloudsdf/solid_sign.h>
#include <cloudsdf/volume.h>

#include <openvdb/tools/Interpolation.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>

using namespace cloudsdf;
using cloudsdf::test::randomSphere;
using cloudsdf::test::randomTorus;

namespace {

constexpr double kPi = 3.14159265358979323846;

PointCloud randomDisk(int n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    PointCloud out;
    while (int(out.size()) < n) {
        const double rho = std::sqrt(u(rng)), phi = 2 * kPi * u(rng);
        out.emplace_back(rho * std::cos(phi), rho * std::sin(phi), 0.0);
    }
    return out;
}

SdfVolume convert(const PointCloud& cloud, SignMode sign, int resolution = 128) {
    ConvertSettings s;
    s.sdf.sign = sign;
    s.volume.resolution = resolution;
    return convertCloud(cloud, s);
}

// V - E + F of an indexed mesh (2 for a sphere, 0 for a torus)
int eulerCharacteristic(const TriangleMesh& m) {
    std::set<std::pair<int, int>> edges;
    std::set<int> used;
    for (const auto& t : m.triangles)
        for (int i = 0; i < 3; ++i) {
            const int a = t[i], b = t[(i + 1) % 3];
            edges.insert({std::min(a, b), std::max(a, b)});
            used.insert(a);
        }
    return int(used.size()) - int(edges.size()) + int(m.triangles.size());
}

struct SphereCheck {
    int components = 0;
    double areaError = 0, volumeError = 0;
    double signAccuracy = 0;    // band voxels > 2 voxels from the eps-model's surface
    double samplesWithinVoxel = 0;  // DeepSDF samples within 0.1 of the surface
};

// The volume of a unit sphere's cloud against the eps-model: the sphere of
// radius scale (normalized) around offset * scale, grown by eps.
SphereCheck checkSphere(const SdfVolume& v) {
    SphereCheck c;
    const double eps = v.info.eps(), voxel = v.info.voxelSize(), r = v.info.scale;
    const Vec3 centre = v.info.offset * v.info.scale;
    auto truth = [&](const Vec3& x) { return (x - centre).norm() - r - eps; };

    const TriangleMesh mesh = extractMesh(v, MeshSettings{0.0, 0.0, true});
    std::vector<int> label;
    c.components = meshComponents(mesh, label);
    const AreaMeasure m = measureMesh(mesh);
    c.areaError = m.total.area / (4 * kPi * (r + eps) * (r + eps)) - 1;
    c.volumeError = meshVolume(mesh) / (4.0 / 3.0 * kPi * std::pow(r + eps, 3)) - 1;

    std::size_t far = 0, right = 0;
    for (auto it = v.grid->cbeginValueOn(); it; ++it) {
        const openvdb::Vec3d w = v.grid->indexToWorld(it.getCoord());
        const double t = truth(Vec3(w.x(), w.y(), w.z()));
        if (std::abs(t) <= 2 * voxel) continue;
        ++far;
        right += (*it < 0) == (t < 0);
    }
    c.signAccuracy = double(right) / double(far);

    SdfSampler sampler(v);
    SampleSettings ss;
    ss.count = 100000;
    ss.seed = 3;
    const SdfSamples s = sampler.sample(ss);
    std::size_t near = 0, good = 0;
    for (const std::vector<float>* part : {&s.pos, &s.neg})
        for (std::size_t i = 0; i + 3 < part->size(); i += 4) {
            const Vec3 x((*part)[i], (*part)[i + 1], (*part)[i + 2]);
            const double t = truth(x);
            if (std::abs(t + eps) >= 0.1) continue;
            ++near;
            good += std::abs((*part)[i + 3] - t) <= voxel;
        }
    c.samplesWithinVoxel = double(good) / double(near);
    return c;
}

}  // namespace

struct SphereCase {
    int points;
    double noise;
    double areaTolerance;
};

class RandomSphere : public ::testing::TestWithParam<SphereCase> {};

TEST_P(RandomSphere, IsOneSolidComponentWithTheRightValuesUnderTheSurface) {
    const auto [points, noise, areaTolerance] = GetParam();
    const SdfVolume v = convert(randomSphere(points, noise, 11), SignMode::Solid);
    EXPECT_EQ(v.info.settings.sdf.sign, SignMode::Solid);
    const SphereCheck c = checkSphere(v);
    EXPECT_EQ(c.components, 1);
    EXPECT_LT(std::abs(c.areaError), areaTolerance);
    EXPECT_LT(std::abs(c.volumeError), 0.01);
    EXPECT_GE(c.signAccuracy, 0.999);
    EXPECT_GE(c.samplesWithinVoxel, 0.99);
}

INSTANTIATE_TEST_SUITE_P(SolidSign, RandomSphere,
                         // the 1% on every one (the noisy ones since the
                         // planes adapt to noise: docs/parameters.md, "Noise")
                         // 60,000: dense enough that the sign hulls take one point in 14
                         // (4-voxel cubes at 128^3: VolumeSettings::signHullCell)
                         ::testing::Values(SphereCase{5000, 0.0, 0.01}, SphereCase{5000, 0.003, 0.01},
                                           SphereCase{20000, 0.0, 0.01}, SphereCase{20000, 0.003, 0.01},
                                           SphereCase{60000, 0.0, 0.01}));

TEST(SolidSign, ThePapersSignLeaksOnTheSameSparseSphere) {
    // what the checks above guard against: inner bubbles, a hollow shell
    const SdfVolume v = convert(randomSphere(5000, 0.0, 11), SignMode::Hpr);
    EXPECT_EQ(v.info.settings.sdf.sign, SignMode::Hpr);
    const SphereCheck c = checkSphere(v);
    EXPECT_GT(c.components, 10);
    EXPECT_LT(c.signAccuracy, 0.99);
    EXPECT_LT(c.samplesWithinVoxel, 0.9);
}

TEST(SolidSign, RandomTorusIsOneComponentOfGenusOne) {
    const SdfVolume v = convert(randomTorus(30000, 0.6, 0.2, 5), SignMode::Solid);
    const TriangleMesh mesh = extractMesh(v, MeshSettings{0.0, 0.0, true});
    std::vector<int> label;
    EXPECT_EQ(meshComponents(mesh, label), 1);
    EXPECT_EQ(eulerCharacteristic(mesh), 0);
    EXPECT_GT(meshVolume(mesh), 0);
}

TEST(SolidSign, AnOpenSheetIsClosedByEpsExactlyAsBefore) {
    // A disk has no inside: the solid sign must leave every voxel as HPR has it.
    const PointCloud disk = randomDisk(20000, 2);
    const SdfVolume a = convert(disk, SignMode::Hpr), b = convert(disk, SignMode::Solid);
    EXPECT_EQ(b.info.signEnclosedVoxels, 0u);
    EXPECT_EQ(b.info.signWallVoxelsChanged, 0u);
    EXPECT_EQ(b.info.signWindingVoxelsChanged, 0u);
    ASSERT_EQ(a.grid->activeVoxelCount(), b.grid->activeVoxelCount());
    auto acc = b.grid->getConstAccessor();
    std::size_t differ = 0;
    for (auto it = a.grid->cbeginValueOn(); it; ++it) differ += acc.getValue(it.getCoord()) != *it;
    EXPECT_EQ(differ, 0u);
}

// A closed mesh sampled sparsely at random (300 points per unit area of the
// normalized mesh, eps 0): the inside right at points farther than 0.02 from
// the surface, true sign from the mesh's winding number (docs/parameters.md,
// "Sign": 99.5% asked; HPR alone gets 82-84%).
double insideAccuracy(const std::string& meshPath, SignMode sign, double& outside) {
    const TriangleMesh mesh = normalizeMesh(readMesh(meshPath));
    const PointCloud cloud = sampleSurfaceDensity(mesh, 300, 7);
    ConvertSettings s;
    s.sdf.sign = sign;
    s.sdf.eps = 0;
    s.sdf.filter = false;
    s.volume.resolution = 128;
    const SdfVolume v = convertCloud(cloud, s);
    const MeshSdf truth(mesh);
    auto acc = v.grid->getConstAccessor();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    std::size_t in = 0, inRight = 0, out = 0, outRight = 0;
    for (int i = 0; i < 40000; ++i) {
        const Vec3 q(u(rng), u(rng), u(rng));  // normalized units
        const double t = truth(q / v.info.scale - v.info.offset) * v.info.scale;
        if (std::abs(t) <= 0.02) continue;
        const float f = acc.getValue(v.grid->transform().worldToIndexCellCentered(openvdb::Vec3d(q.x(), q.y(), q.z())));
        if (t < 0) { ++in; inRight += f < 0; }
        else { ++out; outRight += f > 0; }
    }
    outside = double(outRight) / double(out);
    return double(inRight) / double(in);
}

TEST(SolidSign, SparseRandomMeshSamplesAreSolidInside) {
    for (const char* name : {"meshes/spot.obj", "meshes/fandisk.obj"}) {
        CLOUDSDF_REQUIRE_SHARED(path, name);
        double outside = 0;
        EXPECT_GE(insideAccuracy(path, SignMode::Solid, outside), 0.995) << name;
        EXPECT_GE(outside, 0.999) << name;
        EXPECT_LT(insideAccuracy(path, SignMode::Hpr, outside), 0.95) << name << ": the paper's sign leaks";
    }
}

TEST(SolidSign, OlderVolumesReadAsHpr) {
    SdfVolume v = convert(randomSphere(2000, 0.0, 1), SignMode::Solid, 32);
    v.grid->removeMeta("sign");
    EXPECT_EQ(readInfo(*v.grid).settings.sdf.sign, SignMode::Hpr);
}

TEST(SolidSign, BandNearestFindsEachRecordedVoxelsPoint) {
    // The distance pass records a leaf's voxels in offset order; at() must
    // find each one's point by its rank among the recorded bits, across the
    // mask's 64-bit words, and nothing for a voxel not recorded.
    BandNearest::Leaf leaf;
    const int offsets[] = {0, 5, 63, 64, 65, 200, 448, 511};
    std::uint32_t next = 100;
    for (int o : offsets) {
        leaf.recorded.setOn(openvdb::Index(o));
        leaf.nearest.push_back(next++);
    }
    next = 100;
    for (int o : offsets) EXPECT_EQ(leaf.at(o), next++) << "offset " << o;
    for (int o : {1, 62, 66, 199, 201, 510})
        EXPECT_EQ(leaf.at(o), std::numeric_limits<std::uint32_t>::max()) << "offset " << o;
    // and the k nearest kept per voxel (k = 3 here), by the same rank
    for (int o : offsets) {
        leaf.searched.setOn(openvdb::Index(o));
        for (std::uint32_t i = 0; i < 3; ++i) leaf.neighbours.push_back(std::uint32_t(o) * 10 + i);
    }
    for (int o : offsets) {
        const std::uint32_t* k = leaf.neighboursAt(o, 3);
        ASSERT_NE(k, nullptr) << "offset " << o;
        for (std::uint32_t i = 0; i < 3; ++i) EXPECT_EQ(k[i], std::uint32_t(o) * 10 + i) << "offset " << o;
    }
    for (int o : {1, 62, 66, 199, 201, 510}) EXPECT_EQ(leaf.neighboursAt(o, 3), nullptr) << "offset " << o;
}

TEST(SolidSign, KeptNeighboursGiveTheSameSignAsSearching) {
    // The distance pass keeps the k nearest points its plane blend searched
    // for the voxels in the wall; correction 2 weighs them instead of
    // searching again. Kept or searched, the corrected band must be the same
    // bit for bit: the same points, the same squared distances.
    const PointCloud cloud = randomSphere(1500, 0.0, 7);  // sparse: the wall corrects voxels
    ConvertSettings s;
    s.volume.resolution = 64;
    s.sdf.queryMargin = 0.5;
    s.sdf.sign = SignMode::Hpr;
    const CloudSdf hpr(cloud, s.sdf);
    const SdfVolume band = buildVolume(hpr, s.volume);  // vis(x) only: the input of the correction
    s.sdf.sign = SignMode::Solid;
    const CloudSdf solid(cloud, s.sdf);
    const PlaneDistance& plane = solid.surfaceDistance().plane();
    const auto& xform = band.grid->transform();
    const double eps = solid.settings().eps;
    const double reach = solidNeighboursReach(solidWall(eps, xform.voxelSize()[0], plane.spacing()));

    // what the distance pass keeps, voxel by voxel (volume.cpp, distanceLeaf)
    BandNearest kept;
    kept.neighbourCount = std::size_t(plane.settings().queryNeighbors);
    std::size_t keptVoxels = 0, blendSearches = 0;
    for (auto leaf = band.grid->tree().cbeginLeaf(); leaf; ++leaf) {
        BandNearest::Leaf l;
        l.origin = leaf->origin();
        for (auto v = leaf->cbeginValueAll(); v; ++v) {
            const openvdb::Vec3d w = xform.indexToWorld(v.getCoord());
            const Vec3 x(w.x(), w.y(), w.z());
            std::uint32_t idx[32];
            double d2[32];
            const std::size_t found = plane.nearest(x, kept.neighbourCount, idx, d2);
            // the blend reports the same search where it makes one
            PlaneDistance::Neighbours searched;
            plane.distanceFromNearest(x, idx[0], d2[0], &searched);
            if (searched.count > 0) {
                ++blendSearches;
                ASSERT_EQ(searched.count, found);
                for (std::size_t i = 0; i < found; ++i) ASSERT_EQ(searched.index[i], idx[i]);
            }
            if (std::abs(double(v.getValue()) + eps) >= reach || found != kept.neighbourCount) continue;
            l.searched.setOn(v.pos());
            l.neighbours.insert(l.neighbours.end(), idx, idx + found);
            ++keptVoxels;
        }
        kept.leaves.push_back(std::move(l));
    }
    ASSERT_GT(keptVoxels, 1000u);
    ASSERT_GT(blendSearches, 1000u);
    const double width = band.info.settings.volume.band;

    openvdb::FloatTree searchedTree(band.grid->tree()), keptTree(band.grid->tree());
    const SolidSignStats a = makeClosedPartsSolid(searchedTree, xform, solid, width, nullptr);
    const SolidSignStats b = makeClosedPartsSolid(keptTree, xform, solid, width, &kept);
    ASSERT_GT(a.wallVoxelsChanged, 0u) << "the wall must have work to do, or this compares nothing";
    EXPECT_EQ(a.wallVoxelsChanged, b.wallVoxelsChanged);
    EXPECT_EQ(a.closedPoints, b.closedPoints);
    EXPECT_EQ(a.enclosedVoxels, b.enclosedVoxels);
    EXPECT_TRUE(searchedTree.hasSameTopology(keptTree));
    std::size_t differ = 0;
    for (auto v = searchedTree.cbeginValueAll(); v; ++v)
        if (keptTree.getValue(v.getCoord()) != *v) ++differ;
    EXPECT_EQ(differ, 0u);

    // and the kept points are what it weighs: others give other signs
    BandNearest wrong = kept;
    for (BandNearest::Leaf& l : wrong.leaves)
        for (std::size_t i = 0; i < l.neighbours.size(); ++i)
            l.neighbours[i] = std::uint32_t((l.neighbours[i] * 7919u + 13u) % plane.points().size());
    openvdb::FloatTree wrongTree(band.grid->tree());
    makeClosedPartsSolid(wrongTree, xform, solid, width, &wrong);
    std::size_t moved = 0;
    for (auto v = searchedTree.cbeginValueAll(); v; ++v)
        if (wrongTree.getValue(v.getCoord()) != *v) ++moved;
    EXPECT_GT(moved, 0u);
}
