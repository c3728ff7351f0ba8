// The distance pass's cube search (src/detail/box_nearest.h) against brute
// force: the same squared distance, bit for bit, for every query in a cube
// whose nearest point lies within the cap, and "none" exactly where it does
// not; a row of voxels asked at once the same as one by one; and far fewer
// candidates than the points within reach.
#include "detail/box_nearest.h"

#include "random_clouds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace cloudsdf;

namespace {

// |x - p|^2 summed as the k-d tree sums it.
double squared(const Vec3& x, const Vec3& p) {
    const double dx = x.x() - p.x(), dy = x.y() - p.y(), dz = x.z() - p.z();
    double d2 = 0;
    d2 += dx * dx;
    d2 += dy * dy;
    d2 += dz * dz;
    return d2;
}

// The nearest squared distance over every point.
double bruteNearest(const PointCloud& points, const Vec3& x) {
    double best = std::numeric_limits<double>::infinity();
    for (const Vec3& p : points) best = std::min(best, squared(x, p));
    return best;
}

struct Tally {
    int found = 0, beyond = 0, rows = 0;  // rows: nearestAlongZ answers compared
};

// Cubes of half side 3.5 voxels at random places, their eight 1.5-voxel
// children, and the voxel centres of each child plus random points in it:
// every query checked against brute force.
Tally checkCubes(const PointCloud& points, double voxel, double cap, int cubes, std::uint64_t seed) {
    const PlaneDistance cloud(points);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> where(-1.25, 1.25), inside(-1, 1);
    Tally t;
    for (int c = 0; c < cubes; ++c) {
        const Vec3 centre(where(rng), where(rng), where(rng));
        const detail::BoxNearest leaf(cloud, centre, 3.5 * voxel, cap);
        for (int k = 0; k < 8; ++k) {
            const Vec3 offset(k & 4 ? 2 : -2, k & 2 ? 2 : -2, k & 1 ? 2 : -2);
            const Vec3 sub = centre + voxel * offset;
            const detail::BoxNearest cube(leaf, sub, 1.5 * voxel);
            // the rows along z: nearestAlongZ gives nearest()'s answers; a
            // row whose points do not share x and y (the last) takes the
            // per-point path and must agree too
            for (int row = 0; row < 16 + 1; ++row) {
                Vec3 x[4];
                for (int z = 0; z < 4; ++z)
                    x[z] = row < 16 ? Vec3(sub + voxel * Vec3(row / 4 - 1.5, row % 4 - 1.5, z - 1.5))
                                    : Vec3(sub + 1.5 * voxel * Vec3(inside(rng), inside(rng), inside(rng)));
                std::uint32_t index[4] = {};
                double d2[4] = {};
                const unsigned found = cube.nearestAlongZ(x, index, d2);
                for (int z = 0; z < 4; ++z) {
                    std::uint32_t i1 = 0;
                    double e1 = -1;
                    const bool f1 = cube.nearest(x[z], i1, e1);
                    EXPECT_EQ(bool(found & (1u << z)), f1) << "row " << row << " z " << z;
                    if (!f1 || !(found & (1u << z))) continue;
                    EXPECT_EQ(index[z], i1);
                    EXPECT_EQ(d2[z], e1);
                    ++t.rows;
                }
            }
            for (int q = 0; q < 64 + 16; ++q) {
                const Vec3 x = q < 64 ? Vec3(sub + voxel * Vec3(q / 16 - 1.5, (q / 4) % 4 - 1.5, q % 4 - 1.5))
                                      : Vec3(sub + 1.5 * voxel * Vec3(inside(rng), inside(rng), inside(rng)));
                const double truth = bruteNearest(points, x);
                std::uint32_t index = 0;
                double d2 = -1;
                const bool found = cube.nearest(x, index, d2);
                if (truth < cap * cap) {
                    EXPECT_TRUE(found) << "x " << x.transpose() << " truth " << std::sqrt(truth);
                    if (!found) continue;
                    EXPECT_EQ(d2, truth);
                    EXPECT_EQ(squared(x, points[index]), truth);  // the point named is that near
                    ++t.found;
                } else {
                    EXPECT_FALSE(found) << "x " << x.transpose() << " truth " << std::sqrt(truth);
                    ++t.beyond;
                }
            }
        }
    }
    return t;
}

}  // namespace

TEST(BoxNearest, MatchesBruteForceOnRandomSpheresAndTori) {
    const double voxel = 2.0 / 256;
    for (const double noise : {0.0, 0.01}) {
        const PointCloud sphere = test::randomSphere(12000, noise, 7);
        const Tally t = checkCubes(sphere, voxel, 0.16, 40, 1);
        EXPECT_GT(t.found, 500);   // both kinds of answer were asked for
        EXPECT_GT(t.beyond, 500);
        EXPECT_GT(t.rows, 500);
    }
    const Tally t = checkCubes(test::randomTorus(12000, 0.7, 0.2, 3), 2.0 / 64, 0.3, 30, 2);
    EXPECT_GT(t.found, 500);
}

TEST(BoxNearest, AnUnboundedCapFindsEveryNearestPoint) {
    const PointCloud sphere = test::randomSphere(3000, 0.0, 11);
    const Tally t = checkCubes(sphere, 2.0 / 128, 100.0, 40, 4);
    EXPECT_EQ(t.beyond, 0);
    EXPECT_EQ(t.found, 40 * 8 * 80);
}

TEST(BoxNearest, KeepsFewCandidatesFarFromTheSurface) {
    // A cube 0.1 above a dense sphere (100,000 points): about 800 points lie
    // within reach of it, and those that can be nearest only about a cube's
    // width round its foot (122 measured; its 4^3 children about 30).
    const PointCloud sphere = test::randomSphere(100000, 0.0, 5);
    const PlaneDistance cloud(sphere);
    const double voxel = 2.0 / 256;
    const detail::BoxNearest leaf(cloud, Vec3(0, 0, 1.1), 3.5 * voxel, 0.16);
    std::vector<std::uint32_t> within;
    cloud.pointsWithin(Vec3(0, 0, 1.1), 0.16 + 3.5 * std::sqrt(3.0) * voxel, within);
    EXPECT_GT(within.size(), 600u);
    EXPECT_GT(leaf.size(), 10u);
    EXPECT_LT(leaf.size(), within.size() / 4);
    const detail::BoxNearest cube(leaf, Vec3(0, 0, 1.1) + 2 * voxel * Vec3(1, 1, 1), 1.5 * voxel);
    EXPECT_LT(cube.size(), leaf.size() / 2) << cube.size();
    // beyond the cap: nothing kept
    EXPECT_TRUE(detail::BoxNearest(cloud, Vec3(0, 0, 1.5), 3.5 * voxel, 0.16).empty());
}

TEST(BoxNearest, TiesAndDuplicatesGiveTheTrueDistance) {
    // a regular grid (many queries equally near two or four points) with
    // every point twice
    PointCloud grid;
    for (int i = -10; i <= 10; ++i)
        for (int j = -10; j <= 10; ++j)
            for (int copy = 0; copy < 2; ++copy) grid.emplace_back(0.05 * i, 0.05 * j, 0.0);
    const Tally t = checkCubes(grid, 2.0 / 128, 0.3, 60, 9);
    EXPECT_GT(t.found, 1000);
}

TEST(BoxNearest, DegenerateClouds) {
    const PointCloud one{Vec3(0.1, 0.2, 0.3)};
    EXPECT_EQ(checkCubes(one, 2.0 / 64, 100.0, 10, 3).found, 10 * 8 * 80);
    PointCloud line;
    for (int i = 0; i < 200; ++i) line.emplace_back(-1 + 0.01 * i, 0.0, 0.0);
    const Tally t = checkCubes(line, 2.0 / 64, 0.5, 30, 6);
    EXPECT_GT(t.found, 200);
}

TEST(PlaneDistance, DistanceFromNearestIsTheDistance) {
    for (const double noise : {0.0, 0.01}) {
        const PlaneDistance dist(test::randomSphere(5000, noise, 2));
        std::mt19937_64 rng(8);
        std::uniform_real_distribution<double> u(-1.2, 1.2);
        for (int q = 0; q < 2000; ++q) {
            const Vec3 x(u(rng), u(rng), u(rng));
            std::uint32_t index = 0;
            dist.pointDistance(x, 0, &index);
            EXPECT_EQ(dist.distanceFromNearest(x, index, squared(x, dist.points()[index])), dist(x));
        }
    }
}

TEST(BoxNearest, AReusedCubeAnswersAsAFreshOne) {
    // The distance pass keeps one leaf and one cube per thread and assigns
    // them leaf after leaf: nothing of the last leaf may survive, also when
    // a leaf beyond the cap (empty) comes between two that are not.
    const PointCloud sphere = test::randomSphere(20000, 0.005, 13);
    const PlaneDistance cloud(sphere);
    const double voxel = 2.0 / 256, cap = 0.16;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> where(-1.3, 1.3);
    detail::BoxNearest leaf, cube;
    int empty = 0, full = 0;
    for (int c = 0; c < 60; ++c) {
        const Vec3 centre = c % 3 == 1 ? Vec3(0, 0, 1.6) : Vec3(where(rng), where(rng), where(rng));
        leaf.assign(cloud, centre, 3.5 * voxel, cap);
        const detail::BoxNearest freshLeaf(cloud, centre, 3.5 * voxel, cap);
        ASSERT_EQ(leaf.size(), freshLeaf.size());
        if (leaf.empty()) {
            ++empty;
            continue;
        }
        ++full;
        for (int k = 0; k < 8; ++k) {
            const Vec3 sub = centre + 2 * voxel * Vec3(k & 4 ? 1 : -1, k & 2 ? 1 : -1, k & 1 ? 1 : -1);
            cube.assign(leaf, sub, 1.5 * voxel);
            const detail::BoxNearest freshCube(freshLeaf, sub, 1.5 * voxel);
            ASSERT_EQ(cube.size(), freshCube.size());
            for (int q = 0; q < 64; ++q) {
                const Vec3 x = sub + voxel * Vec3(q / 16 - 1.5, (q / 4) % 4 - 1.5, q % 4 - 1.5);
                std::uint32_t i0 = 0, i1 = 0;
                double e0 = -1, e1 = -1;
                ASSERT_EQ(cube.nearest(x, i0, e0), freshCube.nearest(x, i1, e1));
                EXPECT_EQ(i0, i1);
                EXPECT_EQ(e0, e1);
            }
        }
    }
    EXPECT_GE(empty, 20);  // the far leaves came between the others
    EXPECT_GT(full, 5);
}
