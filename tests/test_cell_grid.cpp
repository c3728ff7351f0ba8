// The short-reach point search of the leaf area and the sheet normals
// (src/detail/cell_grid.h) against brute force: the same points, the same squared
// distances, for reaches from a fraction of a cell to the whole cloud, for
// queries inside and far outside it, and for degenerate clouds.
#include "detail/cell_grid.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

using namespace cloudsdf;
using namespace cloudsdf::detail;

namespace {

CellGrid::Neighbours bruteWithin(const std::vector<Vec3>& points, const Vec3& x, double radius) {
    CellGrid::Neighbours out;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (const double d2 = (points[i] - x).squaredNorm(); d2 < radius * radius) out.emplace_back(std::uint32_t(i), d2);
    return out;
}

void expectSameSet(CellGrid::Neighbours got, CellGrid::Neighbours want, const char* what) {
    std::sort(got.begin(), got.end());
    std::sort(want.begin(), want.end());
    ASSERT_EQ(got.size(), want.size()) << what;
    for (std::size_t k = 0; k < got.size(); ++k) {
        EXPECT_EQ(got[k].first, want[k].first) << what;
        EXPECT_EQ(got[k].second, want[k].second) << what;  // the same double arithmetic
    }
}

}  // namespace

TEST(CellGrid, WithinAndAnyWithinMatchBruteForce) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Vec3> points;
    for (int i = 0; i < 4000; ++i) points.emplace_back(u(rng), u(rng), 0.05 * u(rng));  // a noisy sheet
    for (int i = 0; i < 50; ++i) points.emplace_back(5 + u(rng), u(rng), u(rng));      // a far clump
    const double cell = 0.05;
    const CellGrid grid(points, cell);
    CellGrid::Neighbours got;
    int nonEmpty = 0;
    for (int q = 0; q < 300; ++q) {
        // queries on the sheet, beside it, and far away (the clump, nothing)
        const Vec3 x = q % 3 == 0 ? Vec3(u(rng), u(rng), 0.0)
                     : q % 3 == 1 ? Vec3(u(rng), u(rng), 0.3 * u(rng))
                                  : Vec3(8 * u(rng), 3 * u(rng), 3 * u(rng));
        for (double radius : {0.01, cell, 0.13, 1.0, 20.0}) {
            const auto want = bruteWithin(points, x, radius);
            grid.within(x, radius, got);
            expectSameSet(got, want, "within");
            EXPECT_EQ(grid.anyWithin(x, radius), !want.empty()) << radius;
            nonEmpty += !want.empty();
        }
    }
    EXPECT_GT(nonEmpty, 500);  // the queries did find points
}

TEST(CellGrid, DegenerateClouds) {
    CellGrid::Neighbours got;
    const CellGrid empty({}, 0.1);
    empty.within(Vec3::Zero(), 1.0, got);
    EXPECT_TRUE(got.empty());
    EXPECT_FALSE(empty.anyWithin(Vec3::Zero(), 1.0));

    // one point repeated: a zero-size bounding box
    const std::vector<Vec3> same(10, Vec3(0.5, 0.5, 0.5));
    const CellGrid single(same, 0.1);
    single.within(Vec3(0.5, 0.5, 0.55), 0.1, got);
    EXPECT_EQ(got.size(), 10u);
    EXPECT_FALSE(single.anyWithin(Vec3(0.5, 0.5, 0.7), 0.1));

    // a cell far finer than the cloud's extent allows is coarsened, not wrapped
    std::vector<Vec3> line;
    for (int i = 0; i <= 1000; ++i) line.emplace_back(1e3 * i, 0.0, 0.0);
    const CellGrid fine(line, 1e-9);
    fine.within(Vec3(5e5, 0, 0), 1500.0, got);
    expectSameSet(got, bruteWithin(line, Vec3(5e5, 0, 0), 1500.0), "fine cells");
    EXPECT_EQ(got.size(), 3u);
}
