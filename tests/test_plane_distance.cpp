// PlaneDistance: the local-plane dist(x) that removes eq. (3)'s sparse-
// sampling overestimate, against planes and spheres with known distances.
#include "random_clouds.h"
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/plane_distance.h>

#include <cmath>
#include <random>

using namespace cloudsdf;
using cloudsdf::test::randomSphere;
using cloudsdf::test::randomTorus;

namespace {
PointCloud jitteredGrid(int n, double spacing, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> j(-0.3, 0.3);
    PointCloud p;
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            // Drawn in a fixed order: the order in which function arguments
            // are evaluated is unspecified (GCC went right to left, clang
            // left to right, so the two built different clouds).
            const double dy = j(rng), dx = j(rng);
            p.emplace_back((i + dx) * spacing, (k + dy) * spacing, 0.0);
        }
    return p;
}
PointCloud sphere(int count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    PointCloud p;
    for (int i = 0; i < count; ++i) {
        const double z = g(rng), y = g(rng), x = g(rng);  // a fixed order (see jitteredGrid)
        p.push_back(Vec3(x, y, z).normalized());
    }
    return p;
}
// uniformly random on the faces of the cube [-1,1]^3: flat faces, 12 creases
PointCloud cubeSurface(int count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::uniform_int_distribution<int> face(0, 5);
    PointCloud p;
    for (int i = 0; i < count; ++i) {
        const int f = face(rng);
        const double a = u(rng), b = u(rng);
        Vec3 x;
        x[f / 2] = f % 2 ? 1.0 : -1.0;
        x[(f / 2 + 1) % 3] = a;
        x[(f / 2 + 2) % 3] = b;
        p.push_back(x);
    }
    return p;
}
}  // namespace

TEST(PlaneDistance, FlatSheetIsExactNearTheSurface) {
    const double s = 0.05;
    const PointCloud p = jitteredGrid(40, s, 1);
    const PlaneDistance d(p);
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> u(0.5, 1.5);
    for (int i = 0; i < 1000; ++i) {
        const double height = (i % 4) * 0.01;  // 0 .. 0.03, below the blend start
        const Vec3 x(u(rng), u(rng), height);
        ASSERT_NEAR(d(x), height, 1e-9) << x.transpose();
        ASSERT_LE(d(x), d.pointDistance(x) + 1e-15);
    }
    // far away: eq. (3)
    const Vec3 far(1.0, 1.0, 0.5);
    EXPECT_DOUBLE_EQ(d(far), d.pointDistance(far));
    // beyond the sheet's edge it may undercut eq. (3) by at most cover * h,
    // h the spacing estimated at the nearest point (larger at an edge than
    // the grid's s: 1.3 s was a guess that held for one jitter pattern only)
    const Vec3 beyond(-0.12, 1.0, 0.0);
    std::size_t nearest = 0;
    for (std::size_t i = 1; i < d.points().size(); ++i)
        if ((d.points()[i] - beyond).norm() < (d.points()[nearest] - beyond).norm()) nearest = i;
    const double h = d.spacing()[nearest];
    EXPECT_GE(d(beyond), d.pointDistance(beyond) - d.settings().cover * h - 1e-12);
}

TEST(PlaneDistance, SphereErrorFarBelowPointDistance) {
    const PointCloud p = sphere(2000, 5);  // ~160 points per unit area
    const PlaneDistance d(p);
    double plane = 0, point = 0;
    const PointCloud q = sphere(5000, 9);
    for (const Vec3& x : q) {
        plane += d(x);
        point += d.pointDistance(x);
    }
    plane /= q.size();
    point /= q.size();
    // eq. (3): ~0.5 / sqrt(density) = 0.04; planes: a small fraction of it
    EXPECT_GT(point, 0.03);
    EXPECT_LT(plane, 0.25 * point);
    // normals are radial
    for (std::size_t i = 0; i < p.size(); i += 50) EXPECT_GT(std::abs(d.normals()[i].dot(p[i])), 0.98);
    // the local spacing is about 1 / sqrt(density)
    const double h = 1.0 / std::sqrt(2000 / (4 * M_PI));
    double mean = 0;
    for (double v : d.spacing()) mean += v;
    EXPECT_NEAR(mean / d.spacing().size(), h, 0.25 * h);
}

TEST(PlaneDistance, ThinPartsDoNotCancel) {
    // Two parallel sheets 0.04 apart, sampled at spacing 0.05: a point
    // midway is 0.02 from each, never ~0.
    PointCloud p = jitteredGrid(30, 0.05, 3);
    const PointCloud top = jitteredGrid(30, 0.05, 4);
    for (Vec3 x : top) p.push_back(x + Vec3(0, 0, 0.04));
    const PlaneDistance d(p);
    const double mid = d(Vec3(0.7, 0.7, 0.02));
    EXPECT_GT(mid, 0.015);
}

TEST(PlaneDistance, ModesAndBadInput) {
    EXPECT_EQ(parseDistanceMode("point"), DistanceMode::Point);
    EXPECT_EQ(parseDistanceMode("plane"), DistanceMode::Plane);
    EXPECT_THROW(parseDistanceMode("planar"), ValueError);
    EXPECT_STREQ(distanceModeName(DistanceMode::Plane), "plane");
    EXPECT_THROW(PlaneDistance(PointCloud{}), InputError);
    PlaneDistanceSettings bad;
    bad.normalNeighbors = 2;
    EXPECT_THROW(PlaneDistance(sphere(10, 1), bad), ValueError);
    bad = {};
    bad.blendEnd = bad.blendStart;
    EXPECT_THROW(PlaneDistance(sphere(10, 1), bad), ValueError);
    // a handful of points still answers, never above eq. (3)
    const PlaneDistance few(sphere(3, 1));
    EXPECT_LE(few(Vec3(0.1, 0.2, 0.3)), few.pointDistance(Vec3(0.1, 0.2, 0.3)) + 1e-15);
    const SurfaceDistance point(sphere(100, 2), DistanceMode::Point);
    const SurfaceDistance plane(sphere(100, 2), DistanceMode::Plane);
    const Vec3 x(0, 0, 1.0);
    EXPECT_LE(plane(x), point(x));
    EXPECT_EQ(point.points().size(), 100u);
}

TEST(PlaneDistance, BoundedSearchGivesTheSameAnswer) {
    // The volume walks voxels carrying an upper bound on the nearest-point
    // distance (last answer + step); any valid bound must change nothing.
    const PointCloud p = sphere(5000, 11);
    const PlaneDistance d(p);
    std::mt19937_64 rng(12);
    std::uniform_real_distribution<double> u(-1.3, 1.3), slack(0.0, 0.2);
    Vec3 last(0, 0, 0);
    double lastNearest = d.pointDistance(last);
    int near = 0;
    for (int i = 0; i < 4000; ++i) {
        // alternate coherent steps and jumps
        const Vec3 x = i % 2 ? Vec3(last + Vec3(0.01, -0.005, 0.003)) : Vec3(u(rng), u(rng), u(rng));
        const double exact = d.pointDistance(x);
        double nearest = lastNearest + (x - last).norm() + (i % 3 == 0 ? 0.0 : slack(rng));
        const double bounded = d(x, nearest);
        ASSERT_EQ(bounded, d(x)) << i;
        ASSERT_EQ(nearest, exact) << i;
        ASSERT_EQ(d.pointDistance(x, exact), exact) << i;  // the tightest bound there is
        near += exact < 0.05;
        last = x;
        lastNearest = exact;
    }
    EXPECT_GT(near, 200);  // both branches of the plane distance were taken
}

TEST(PlaneDistance, MeasuresTheNoiseOfACloudAndNotItsShape) {
    // exact samples: smooth, creased, and too sparse for their shape (a thin
    // torus, R 0.5, r 0.08, whose 400 points leave a spacing about r: its
    // 10-neighbour quadrics alone leave 0.02 of the spacing, which one size
    // of fit would call noise); all measure 0
    for (const PointCloud& exact :
         {randomSphere(5000, 0.0, 21), cubeSurface(6000, 22), randomTorus(400, 0.5, 0.08, 23)}) {
        const PlaneDistance d(exact);
        EXPECT_LT(d.noise(), 0.005) << exact.size();
        EXPECT_EQ(d.widening(), 1.0);
        EXPECT_NEAR(measureNoise(exact), d.noise(), 1e-12);  // the same fits, neighbours from a grid
        EXPECT_LT(measureNoise(exact), kNoiseFreeRatio);
        EXPECT_EQ(d.settings().queryNeighbors, PlaneDistanceSettings{}.queryNeighbors);
        EXPECT_EQ(d.settings().weightWidth, PlaneDistanceSettings{}.weightWidth);
    }
    // Gaussian noise of 6% of the spacing (5,000 points on the unit sphere:
    // spacing 0.05): widened all the way
    const PointCloud noisy = randomSphere(5000, 0.003, 24);
    const PlaneDistance d(noisy);
    EXPECT_GT(d.noise(), 0.035);
    EXPECT_LT(d.noise(), 0.06);
    EXPECT_EQ(d.widening(), 2.0);
    EXPECT_NEAR(measureNoise(noisy), d.noise(), 1e-9 * d.noise());
    EXPECT_EQ(measureNoise(PointCloud{}), 0.0);
    EXPECT_EQ(d.settings().queryNeighbors, 2 * PlaneDistanceSettings{}.queryNeighbors);
    EXPECT_EQ(d.settings().weightWidth, 2 * PlaneDistanceSettings{}.weightWidth);
    PlaneDistanceSettings off;
    off.adaptToNoise = false;
    const PlaneDistance fixed(noisy, off);
    EXPECT_EQ(fixed.noise(), 0.0);
    EXPECT_EQ(fixed.widening(), 1.0);
}

TEST(PlaneDistance, NoisyCloudsAreSmoothedTowardsTheTrueSurface) {
    // On the true unit sphere the right distance is 0: how far from it the
    // planes of a noisy cloud answer, adapted to the noise and not.
    const PointCloud noisy = randomSphere(5000, 0.003, 31);
    PlaneDistanceSettings off;
    off.adaptToNoise = false;
    const PlaneDistance adapted(noisy), fixed(noisy, off);
    std::mt19937_64 rng(33);
    std::normal_distribution<double> g;
    double errAdapted = 0, errFixed = 0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
        const double z = g(rng), y = g(rng), x = g(rng);
        const Vec3 q = Vec3(x, y, z).normalized();
        errAdapted += adapted(q);
        errFixed += fixed(q);
    }
    errAdapted /= n;
    errFixed /= n;
    // measured 0.00109 against 0.00209 (the noise: 0.003)
    EXPECT_LT(errAdapted, 0.7 * errFixed) << errAdapted << " " << errFixed;
    EXPECT_LT(errAdapted, 0.0015);
}

// The solid sign's gate asks each surface point's few nearest points;
// pointNeighbours hands them over from the plane fit's search for more.
// The same indices, in the same order, as a search for exactly k, for every
// point of noisy and repeated clouds; beyond the kept six, and for a cloud
// too small to have searched, it searches.
TEST(PlaneDistance, PointNeighboursAreTheSearchsAnswer) {
    PointCloud repeated = randomTorus(4000, 0.7, 0.25, 9);
    for (std::size_t i = 0; i < 1500; ++i) repeated.push_back(repeated[i * 5]);  // equal distances
    PointCloud noisy = randomSphere(6000, 0.02, 4);
    PointCloud few{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    for (const PointCloud* points : {&repeated, &noisy, &few}) {
        PlaneDistanceSettings settings;
        for (const int neighbours : {10, 3}) {  // 3: the fit searches only 4, fewer than the gate's 6
            settings.normalNeighbors = neighbours;
            const PlaneDistance plane(*points, settings);
            std::size_t compared = 0;
            for (std::size_t i = 0; i < points->size(); ++i)
                for (const std::size_t k : {std::size_t(1), std::size_t(6), std::size_t(8)}) {
                    std::uint32_t a[32], b[32];
                    double d2[32];
                    const std::size_t found = plane.nearest((*points)[i], k, a, d2);
                    ASSERT_EQ(plane.pointNeighbours(i, k, b), found) << i << " " << k;
                    for (std::size_t j = 0; j < found; ++j) ASSERT_EQ(a[j], b[j]) << i << " " << k << " " << j;
                    ++compared;
                }
            EXPECT_EQ(compared, 3 * points->size());
        }
    }
}
