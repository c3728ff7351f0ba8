// The blend's k nearest from a cube's gathered points (src/detail/
// cube_neighbours.h) against the k-d tree: where it answers, the same
// indices and squared distances, bit for bit, nearest first; it answers
// nearly every voxel near the surface; and equal distances (repeated
// points) go to the tree.
#include "detail/cube_neighbours.h"

#include "random_clouds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace cloudsdf;
using cloudsdf::test::randomSphere;

namespace {

struct Tally {
    int asked = 0, answered = 0;
};

// Cubes of four voxels a side centred near the sphere's surface; every row
// of four along z asked at once, its answers checked against the tree.
Tally checkRows(const PointCloud& points, std::size_t k, double gather, std::uint64_t seed) {
    const PlaneDistance plane(points);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> depth(-0.03, 0.03);
    const double voxel = 2.0 / 256;
    Tally t;
    for (int c = 0; c < 300; ++c) {
        const Vec3 direction = Vec3(normal(rng), normal(rng), normal(rng)).normalized();
        const Vec3 centre = direction * (1.0 + depth(rng));
        detail::CubeNeighbours cube;
        cube.gather(plane, centre, 1.5 * std::sqrt(3.0) * voxel + gather);
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                Vec3 row[4];
                double guess2[4];
                for (int r = 0; r < 4; ++r) {
                    row[r] = centre + voxel * Vec3(i - 1.5, j - 1.5, r - 1.5);
                    guess2[r] = (r % 2 ? 1e-5 : 1e-3);  // small and large guesses: a second scan, a wide first
                }
                std::uint32_t index[4][detail::CubeNeighbours::kMaxK];
                double d2[4][detail::CubeNeighbours::kMaxK];
                const unsigned want = 0xf;
                const unsigned done = cube.nearestAlongZ(row, want, k, guess2, index, d2);
                for (int r = 0; r < 4; ++r) {
                    ++t.asked;
                    if (!(done >> r & 1)) continue;
                    ++t.answered;
                    std::uint32_t ti[32];
                    double td[32];
                    EXPECT_EQ(plane.nearest(row[r], k, ti, td), k);
                    for (std::size_t m = 0; m < k; ++m) {
                        EXPECT_EQ(index[r][m], ti[m]) << c << " " << r << " " << m;
                        EXPECT_EQ(d2[r][m], td[m]) << c << " " << r << " " << m;
                    }
                }
            }
    }
    return t;
}

}  // namespace

TEST(CubeNeighbours, RowsGetTheTreesNearestPoints) {
    const PointCloud sphere = randomSphere(100000, 0.0, 21);
    // the volume's gather: about 4 spacings (h = 0.011 here) beyond the cube
    for (const std::size_t k : {std::size_t(6), std::size_t(12)}) {
        const Tally t = checkRows(sphere, k, 0.045, 5);
        EXPECT_GT(t.answered, 0.9 * t.asked) << k;
    }
}

TEST(CubeNeighbours, AGatherTooSmallIsLeftToTheTree) {
    const PointCloud sphere = randomSphere(100000, 0.0, 22);
    const Tally t = checkRows(sphere, 6, 0.0, 6);  // the cube's own half diagonal only
    EXPECT_LT(t.answered, t.asked);
}

TEST(CubeNeighbours, EqualDistancesGoToTheTree) {
    PointCloud points = randomSphere(20000, 0.0, 23);
    const std::size_t n = points.size();
    for (std::size_t i = 0; i < n; ++i) points.push_back(points[i]);  // every point twice
    const Tally t = checkRows(points, 6, 0.045, 7);
    EXPECT_EQ(t.answered, 0);  // the k + 1 nearest always hold a pair
}
