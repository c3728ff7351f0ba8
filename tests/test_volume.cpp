// The SDF volume against analytic SDFs (sphere, torus, thin disk), and the
// .vdb file read back by OpenVDB and by Debian's python3-openvdb.
#include "support.h"

#include <cloudsdf/cloud_sdf.h>
#include <cloudsdf/error.h>
#include <cloudsdf/views.h>
#include <cloudsdf/volume.h>

#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <regex>
#include <set>
#include <tuple>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

// Largest distance from a point of the unit sphere to its nearest sample: the
// covering radius h. For x at distance t from the sphere, t <= dist(x) <=
// sqrt(t^2 + h^2) <= t + h, so |f - (t - eps)| <= h where the sign is right.
double coveringRadius(const PointCloud& samples, const PointCloud& probes) {
    const PlaneDistance d(samples);
    double h = 0;
    for (const Vec3& p : probes) h = std::max(h, d.pointDistance(p));
    return h;
}

ConvertSettings settingsAt(int resolution, bool filter = false) {
    ConvertSettings s;
    s.volume.resolution = resolution;
    s.sdf.filter = filter;
    return s;
}

float valueAt(const SdfVolume& v, const Vec3& x) {
    return openvdb::tools::BoxSampler::sample(v.grid->tree(), v.grid->worldToIndex(openvdb::Vec3d(x.x(), x.y(), x.z())));
}

}  // namespace

TEST(Volume, UnitSphereSignsAndValuesMatchTheAnalyticSdf) {
    // A sphere of radius 3 centred at (5, -2, 1) in cloud units: the volume
    // must undo that and see the unit sphere.
    PointCloud cloud;
    for (const Vec3& p : fibonacciSphere(20000, 3.0)) cloud.push_back(p + Vec3(5, -2, 1));
    const SdfVolume v = convertCloud(cloud, settingsAt(128));
    // (the Fibonacci poles sit 1/N short of the sphere's: bbox centre and
    // radius are off by about 3/N)
    EXPECT_NEAR(v.info.scale, 1.0 / 3.0, 1e-4);
    EXPECT_NEAR((v.info.offset - Vec3(-5, 2, -1)).norm(), 0, 1e-3);
    const double eps = v.info.eps(), voxel = v.info.voxelSize();
    const double h = coveringRadius(v.surfacePoints, fibonacciSphere(50000, 1.0));
    EXPECT_LT(h, 0.02);

    auto acc = v.grid->getConstAccessor();
    int checked = 0, wrongSign = 0, badValue = 0;
    const int n = v.info.resolution();
    for (int i = -n / 2; i < n / 2; ++i)
        for (int j = -n / 2; j < n / 2; ++j)
            for (int k = -n / 2; k < n / 2; ++k) {
                const openvdb::Coord ijk(i, j, k);
                const openvdb::Vec3d w = v.grid->indexToWorld(ijk);
                const double truth = w.length() - 1.0 - eps;
                const float f = acc.getValue(ijk);
                if (std::abs(truth) <= 2 * voxel) continue;
                ++checked;
                wrongSign += (f < 0) != (truth < 0);
                if (acc.isValueOn(ijk)) badValue += std::abs(f - truth) > h + 1e-5;
                else badValue += std::abs(f) < v.info.band() - 1e-5;  // inactive: clamped to the band
            }
    EXPECT_GT(checked, n * n * n / 2);
    EXPECT_EQ(wrongSign, 0);
    EXPECT_EQ(badValue, 0);
}

// buildVolume sweeps the views a few at a time, freeing each sign hull once
// its voxels are asked (visibility.h); CloudSdf::sign keeps all k hulls and
// asks them voxel by voxel. Both must give every voxel the same f, to the
// bit: a closed random sphere (hidden voxels inside) and an open disk (every
// voxel seen, the sweep stops early).
TEST(Volume, TheViewSweepGivesEveryVoxelTheValueOfEqOne) {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> u(-1, 1);
    PointCloud sphere, disk;
    while (sphere.size() < 3000) sphere.push_back(Vec3(g(rng), g(rng), g(rng)).normalized());
    while (disk.size() < 3000) {
        const Vec3 p(u(rng), u(rng), 0);
        if (p.norm() <= 1) disk.push_back(p);
    }
    for (const PointCloud* cloud : {&sphere, &disk}) {
        SdfSettings s;
        s.filter = false;
        s.sign = SignMode::Hpr;  // eq. (2) alone: the solid sign corrects it afterwards
        const CloudSdf sdf(*cloud, s);
        VolumeSettings vs;
        vs.resolution = 48;
        const SdfVolume v = buildVolume(sdf, vs);
        std::size_t checked = 0, hidden = 0, differ = 0;
        const float band = v.grid->background();
        for (auto it = v.grid->cbeginValueOn(); it; ++it) {
            const openvdb::Vec3d w = v.grid->indexToWorld(it.getCoord());
            const double f = sdf(Vec3(w.x(), w.y(), w.z()));
            ++checked;
            hidden += sdf.sign(Vec3(w.x(), w.y(), w.z())) < 0;
            differ += !(std::abs(f) < band) || float(f) != *it;
        }
        EXPECT_GT(checked, 10000u);
        EXPECT_EQ(differ, 0u) << (cloud == &sphere ? "sphere" : "disk");
        if (cloud == &sphere) EXPECT_GT(hidden, checked / 10);  // the inside is hidden
    }
}

// The sweep holds a batch of sign hulls, never all k: a noise-free sheet
// whose k hulls exceed the budget (VisibilityModel.ANoiseFreeSheetOverThe-
// MemoryBudgetFailsClearly) still converts under it.
TEST(Volume, ANoiseFreeSheetConvertsWithTheHullsOfOneBatchAtATime) {
    PointCloud disk;
    for (const Vec3& p : fibonacciSphere(10000, 1.0))
        if (p.z() > 0) disk.emplace_back(p.x(), p.y(), 0.0);
    ConvertSettings s = settingsAt(48);
    s.sdf.visibility.memoryBudget = 4e6;  // bytes; one hull of this disk holds about 1.5 MB, k = 50 of them 75 MB
    const SdfVolume v = convertCloud(disk, s);
    EXPECT_GT(v.grid->activeVoxelCount(), 1000u);
    // an open sheet: every voxel seen, the whole band positive outside the eps slab
    EXPECT_NEAR(valueAt(v, Vec3(0, 0, 0.1)), 0.1 - v.info.eps(), v.info.voxelSize());
}

TEST(Volume, TorusHoleIsOutside) {
    PointCloud cloud;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, 2 * M_PI);
    const double R = 0.7, r = 0.3;  // fits the unit sphere: R + r = 1
    for (int i = 0; i < 30000; ++i) {
        const double a = u(rng), b = u(rng);
        cloud.emplace_back((R + r * std::cos(b)) * std::cos(a), (R + r * std::cos(b)) * std::sin(a), r * std::sin(b));
    }
    const SdfVolume v = convertCloud(cloud, settingsAt(128));
    EXPECT_NEAR(v.info.scale, 1.0, 0.01);
    // hole centre, and a point in the hole's plane between hole and tube
    const float band = float(v.info.band());
    EXPECT_FLOAT_EQ(valueAt(v, Vec3(0, 0, 0)), band);  // 0.4 from the tube: beyond the band
    EXPECT_GT(valueAt(v, Vec3(0.3, 0.1, 0)), 0.05f);
    // inside the tube, 0.3 deep: the band's inside value
    EXPECT_FLOAT_EQ(valueAt(v, Vec3(0.7, 0, 0)), -band);
    EXPECT_FLOAT_EQ(valueAt(v, Vec3(-0.5, -0.5, 0)), -band);
    // far outside: positive
    EXPECT_GT(valueAt(v, Vec3(0, 0, 0.9)), 0.0f);
}

TEST(Volume, ThinDiskZeroLevelSetSitsEpsFromTheDiskOnBothSides) {
    // A sheet with no interior: eps closes it into a slab of thickness 2 eps.
    PointCloud disk;
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-1, 1);
    while (disk.size() < 60000) {
        const Vec3 p(u(rng), u(rng), 0);
        if (p.norm() <= 1) disk.push_back(p);
    }
    const SdfVolume v = convertCloud(disk, settingsAt(256));
    const double eps = v.info.eps();
    for (const Vec3 xy : {Vec3(0, 0, 0), Vec3(0.3, 0.2, 0), Vec3(-0.5, 0.4, 0), Vec3(0.1, -0.7, 0)}) {
        for (double side : {1.0, -1.0}) {
            // zero crossing along the normal, by bisection on the trilinear field
            double lo = 0, hi = 0.1;
            ASSERT_LT(valueAt(v, xy), 0) << xy.transpose();
            ASSERT_GT(valueAt(v, xy + Vec3(0, 0, side * hi)), 0) << xy.transpose();
            for (int it = 0; it < 40; ++it) {
                const double mid = 0.5 * (lo + hi);
                (valueAt(v, xy + Vec3(0, 0, side * mid)) < 0 ? lo : hi) = mid;
            }
            // 60,000 points on pi: spacing ~0.007; dist from the slab centre
            // exceeds |z| by at most the in-plane gap, so the crossing lies
            // within [sqrt(eps^2 - gap^2), eps], plus interpolation error.
            EXPECT_NEAR(lo, eps, 0.0035) << "at " << xy.transpose() << " side " << side;
        }
    }
}

TEST(Volume, FileRoundTripKeepsValuesAndMetadata) {
    ScratchDir dir;
    const SdfVolume v = convertCloud(fibonacciSphere(5000, 1.0), settingsAt(64));
    writeVolume(dir.file("s.vdb"), v);
    const SdfVolume back = readVolume(dir.file("s.vdb"), true);
    EXPECT_EQ(back.info.resolution(), 64);
    EXPECT_EQ(back.info.pointsIn, 5000u);
    EXPECT_EQ(back.info.surfacePoints, v.info.surfacePoints);
    EXPECT_EQ(back.surfacePoints.size(), v.surfacePoints.size());
    // the whole cloud too (what `area --leaf-method points` counts), as a set
    ASSERT_EQ(v.cloudPoints.size(), 5000u);
    ASSERT_EQ(back.cloudPoints.size(), v.cloudPoints.size());
    auto byX = [](const Vec3& a, const Vec3& b) { return std::tie(a[0], a[1], a[2]) < std::tie(b[0], b[1], b[2]); };
    PointCloud before = v.cloudPoints, after = back.cloudPoints;
    std::sort(before.begin(), before.end(), byX);
    std::sort(after.begin(), after.end(), byX);
    double worst = 0;
    for (std::size_t i = 0; i < before.size(); ++i) worst = std::max(worst, (before[i] - after[i]).norm());
    EXPECT_LT(worst, 1e-6);
    const SdfVolume plain = readVolume(dir.file("s.vdb"));  // the points only when asked for
    EXPECT_TRUE(plain.cloudPoints.empty());
    EXPECT_TRUE(plain.surfacePoints.empty());
    EXPECT_EQ(plain.info.surfacePoints, v.info.surfacePoints);  // the count is metadata
    EXPECT_DOUBLE_EQ(back.info.eps(), v.info.eps());
    EXPECT_EQ(back.grid->activeVoxelCount(), v.grid->activeVoxelCount());
    auto a = v.grid->getConstAccessor();
    auto b = back.grid->getConstAccessor();
    for (auto it = v.grid->cbeginValueOn(); it; ++it) ASSERT_EQ(b.getValue(it.getCoord()), *it);
    EXPECT_EQ(back.grid->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_NEAR(back.grid->voxelSize()[0], 2.0 / 64, 1e-12);
    (void)a;
    // Same volume, same bytes (the header's UUID is derived from the contents).
    writeVolume(dir.file("t.vdb"), v);
    const std::string bytes = readText(dir.file("s.vdb"));
    EXPECT_EQ(bytes, readText(dir.file("t.vdb")));
    // ... and a volume one value apart another UUID, well formed
    SdfVolume w = v;
    w.grid = v.grid->deepCopy();
    w.grid->tree().setValueOnly(v.grid->cbeginValueOn().getCoord(), *v.grid->cbeginValueOn() + 1e-3f);
    writeVolume(dir.file("u.vdb"), w);
    const std::string other = readText(dir.file("u.vdb"));
    ASSERT_EQ(other.size(), bytes.size());
    const std::string uuid = bytes.substr(21, 36), otherUuid = other.substr(21, 36);
    EXPECT_NE(uuid, otherUuid);
    for (const std::string& u : {uuid, otherUuid})
        EXPECT_TRUE(std::regex_match(u, std::regex("[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}"))) << u;
}

TEST(Volume, PythonOpenVdbReadsTheFile) {
    if (std::string(CLOUDSDF_PYTHON).empty()) GTEST_SKIP() << "no python3";
    ScratchDir dir;
    const SdfVolume v = convertCloud(fibonacciSphere(5000, 1.0), settingsAt(64));
    writeVolume(dir.file("s.vdb"), v);
    const openvdb::Coord probe = v.grid->cbeginValueOn().getCoord();
    const RunResult r = runPython("check_vdb.py", dir.file("s.vdb") + " " + std::to_string(probe.x()) + " " +
                                                      std::to_string(probe.y()) + " " + std::to_string(probe.z()));
    if (r.exitCode == 77) GTEST_SKIP() << r.err;
    ASSERT_EQ(r.exitCode, 0) << r.err;
    // the script prints: active voxel count, probe value, eps, resolution
    std::istringstream in(r.out);
    std::uint64_t active = 0;
    double value = 0, eps = 0;
    int resolution = 0;
    in >> active >> value >> eps >> resolution;
    EXPECT_EQ(active, v.grid->activeVoxelCount());
    EXPECT_FLOAT_EQ(float(value), v.grid->tree().getValue(probe));
    EXPECT_DOUBLE_EQ(eps, v.info.eps());
    EXPECT_EQ(resolution, 64);
}

TEST(Volume, RejectsAbsurdSettings) {
    const PointCloud cloud = fibonacciSphere(500, 1.0);
    EXPECT_THROW(convertCloud(cloud, settingsAt(0)), ValueError);
    EXPECT_THROW(convertCloud(cloud, settingsAt(100000)), ValueError);
    ConvertSettings s = settingsAt(64);
    s.sdf.eps = -0.1;
    EXPECT_THROW(convertCloud(cloud, s), ValueError);
    s = settingsAt(64);
    s.sdf.visibility.views = 0;
    EXPECT_THROW(convertCloud(cloud, s), ValueError);
}

TEST(Volume, DegenerateCloudsFailClearlyOrAreHandled) {
    EXPECT_THROW(convertCloud(PointCloud(10, Vec3(1, 2, 3)), settingsAt(64)), InputError);  // all equal
    EXPECT_THROW(convertCloud(PointCloud{Vec3(1, 2, 3)}, settingsAt(64)), InputError);      // one point
    // Collinear: every view's flipped set is flat, so everything is visible
    // and the model is a tube of radius eps around the segment.
    PointCloud line;
    for (int i = 0; i < 200; ++i) line.emplace_back(i * 0.01, 0, 0);
    const SdfVolume tube = convertCloud(line, settingsAt(128));  // voxel < eps
    EXPECT_LT(valueAt(tube, Vec3(0, 0, 0)), 0);
    EXPECT_GT(valueAt(tube, Vec3(0, 0.2, 0)), 0);
    // Coplanar: a square sheet, closed by eps.
    PointCloud square;
    for (int i = 0; i < 60; ++i)
        for (int j = 0; j < 60; ++j) square.emplace_back(i / 59.0, j / 59.0, 0.0);
    const SdfVolume sheet = convertCloud(square, settingsAt(64));
    EXPECT_LT(valueAt(sheet, Vec3(0, 0, 0)), 0);
    EXPECT_GT(valueAt(sheet, Vec3(0, 0, 0.1)), 0);
}

// bandLeafOrigins against brute force on a random cloud: it must list every
// leaf with a voxel centre within reach of a point (a dilation one leaf
// short fails), and no leaf much farther than reach (whole leaves around
// each point's leaf, not more: a dilation one leaf too wide fails).
TEST(Volume, BandLeavesAreTheLeavesWithinReachOfAPoint) {
    const double voxel = 2.0 / 64;
    auto transform = openvdb::math::Transform::createLinearTransform(voxel);
    transform->postTranslate(openvdb::Vec3d(0.5 * voxel));  // as buildVolume's
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-0.6, 0.6);
    PointCloud points;
    for (int i = 0; i < 40; ++i) points.emplace_back(u(rng), u(rng), u(rng));
    for (const double reach : {0.5 * voxel, 7.9 * voxel, 12.3 * voxel, 24.6 * voxel}) {
        const std::vector<openvdb::Coord> listed = bandLeafOrigins(points, *transform, reach);
        ASSERT_TRUE(std::is_sorted(listed.begin(), listed.end()));
        std::set<openvdb::Coord> want;  // leaves with a centre within reach of a point
        const int r = int(std::ceil(reach / voxel)) + 1;
        for (const Vec3& p : points) {
            const openvdb::Vec3d q = transform->worldToIndex(openvdb::Vec3d(p.x(), p.y(), p.z()));
            const openvdb::Coord c(int(std::floor(q.x())), int(std::floor(q.y())), int(std::floor(q.z())));
            for (int i = -r; i <= r; ++i)
                for (int j = -r; j <= r; ++j)
                    for (int k = -r; k <= r; ++k) {
                        const openvdb::Coord v = c.offsetBy(i, j, k);
                        const openvdb::Vec3d w = transform->indexToWorld(v);
                        if ((Vec3(w.x(), w.y(), w.z()) - p).norm() <= reach)
                            want.insert(openvdb::Coord(v.x() & ~7, v.y() & ~7, v.z() & ~7));
                    }
        }
        for (const openvdb::Coord& o : want)
            EXPECT_TRUE(std::binary_search(listed.begin(), listed.end(), o)) << "missing leaf " << o << " at reach " << reach;
        // and none beyond reach, rounded out to whole leaves in every direction
        for (const openvdb::Coord& o : listed) {
            const openvdb::Vec3d w = transform->indexToWorld(o.asVec3d() + openvdb::Vec3d(3.5));
            double nearest = 1e9;
            for (const Vec3& p : points) nearest = std::min(nearest, (Vec3(w.x(), w.y(), w.z()) - p).norm());
            EXPECT_LE(nearest, std::sqrt(3.0) * (reach + 13.5 * voxel)) << "leaf " << o << " at reach " << reach;
        }
    }
}
