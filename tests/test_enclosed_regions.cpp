// The solid sign's enclosed regions (src/detail/enclosed_regions.h) against
// a flood fill over the whole voxel box: a hollow ball's cavity is enclosed
// and its outside is not, and a random field's thousands of small regions,
// many crossing leaf faces or meeting a missing leaf's empty cell, come out
// the same as the flood's in a 1- and a 2-thread arena.
#include "detail/enclosed_regions.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

using namespace cloudsdf::detail;

namespace {

struct Init {
    Init() { openvdb::initialize(); }
} init;

constexpr int kSide = 48;  // voxels along each edge of the box: 6 leaves

/// A box of kSide^3 voxels at the origin, f from `value`, without the
/// leaves `missing` names (leaf coordinates): empty lattice cells inside the
/// box, open space as between a band's leaves.
openvdb::FloatGrid::Ptr boxGrid(const std::function<float(int, int, int)>& value,
                                const std::function<bool(int, int, int)>& missing = nullptr) {
    auto grid = openvdb::FloatGrid::create(-1.0f);
    auto acc = grid->getAccessor();
    for (int x = 0; x < kSide; ++x)
        for (int y = 0; y < kSide; ++y)
            for (int z = 0; z < kSide; ++z)
                if (!missing || !missing(x / 8, y / 8, z / 8)) acc.setValue(openvdb::Coord(x, y, z), value(x, y, z));
    return grid;
}

std::vector<Leaf*> sortedLeaves(openvdb::FloatGrid& grid) {
    std::vector<Leaf*> leaves;
    grid.tree().getNodes(leaves);
    std::sort(leaves.begin(), leaves.end(), [](const Leaf* a, const Leaf* b) { return a->origin() < b->origin(); });
    return leaves;
}

/// Open voxels (f > 0) a 6-connected flood from outside the box cannot reach.
std::vector<char> floodEnclosed(const openvdb::FloatGrid& grid) {
    const int m = kSide + 2;  // one voxel of margin, open, all round
    auto at = [m](int x, int y, int z) { return (std::size_t(x) * m + y) * m + z; };
    std::vector<char> open(std::size_t(m) * m * m, 1), reached(open.size(), 0);
    auto acc = grid.getConstAccessor();
    for (int x = 0; x < kSide; ++x)
        for (int y = 0; y < kSide; ++y)
            for (int z = 0; z < kSide; ++z) {
                const openvdb::Coord ijk(x, y, z);
                open[at(x + 1, y + 1, z + 1)] = !acc.probeConstLeaf(ijk) || acc.getValue(ijk) > 0;  // no leaf: open
            }
    std::vector<std::array<int, 3>> stack{{0, 0, 0}};
    reached[at(0, 0, 0)] = 1;
    while (!stack.empty()) {
        const auto c = stack.back();
        stack.pop_back();
        const int nb[6][3] = {{c[0] - 1, c[1], c[2]}, {c[0] + 1, c[1], c[2]}, {c[0], c[1] - 1, c[2]},
                              {c[0], c[1] + 1, c[2]}, {c[0], c[1], c[2] - 1}, {c[0], c[1], c[2] + 1}};
        for (const auto& q : nb) {
            if (q[0] < 0 || q[0] >= m || q[1] < 0 || q[1] >= m || q[2] < 0 || q[2] >= m) continue;
            const std::size_t i = at(q[0], q[1], q[2]);
            if (open[i] && !reached[i]) {
                reached[i] = 1;
                stack.push_back({q[0], q[1], q[2]});
            }
        }
    }
    std::vector<char> enclosed(std::size_t(kSide) * kSide * kSide, 0);
    for (int x = 0; x < kSide; ++x)
        for (int y = 0; y < kSide; ++y)
            for (int z = 0; z < kSide; ++z) {
                const std::size_t i = at(x + 1, y + 1, z + 1);
                enclosed[(std::size_t(x) * kSide + y) * kSide + z] = open[i] && !reached[i];
            }
    return enclosed;
}

/// Regions' answer per voxel of the box (in the flood's layout), computed
/// in an arena of `threads`.
std::vector<char> regionsEnclosed(openvdb::FloatGrid& grid, int threads) {
    std::vector<char> enclosed(std::size_t(kSide) * kSide * kSide, 0);
    tbb::task_arena(threads).execute([&] {
        const std::vector<Leaf*> leaves = sortedLeaves(grid);
        std::uint32_t emptyCount = 0;
        const Lattice lattice(leaves, emptyCount);
        const Regions regions(leaves, lattice, emptyCount, 0.0f, nullptr);
        for (std::size_t n = 0; n < leaves.size(); ++n)
            for (int i = 0; i < 512; ++i) {
                if (!regions.open(n, i)) continue;
                const openvdb::Coord c = leaves[n]->offsetToGlobalCoord(i);
                enclosed[(std::size_t(c.x()) * kSide + c.y()) * kSide + c.z()] = regions.enclosed(n, i);
            }
    });
    return enclosed;
}

std::size_t count(const std::vector<char>& v) { return std::size_t(std::count(v.begin(), v.end(), 1)); }

}  // namespace

TEST(EnclosedRegions, AHollowBallsCavityIsEnclosedAndItsOutsideIsNot) {
    const double c = 23.5, inner = 12, outer = 15;  // a shell 3 voxels thick
    auto grid = boxGrid([&](int x, int y, int z) {
        const double r = std::sqrt((x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c));
        return r > inner && r < outer ? -1.0f : 1.0f;
    });
    const std::vector<char> truth = floodEnclosed(*grid), found = regionsEnclosed(*grid, 2);
    std::size_t cavity = 0;
    for (int x = 0; x < kSide; ++x)
        for (int y = 0; y < kSide; ++y)
            for (int z = 0; z < kSide; ++z) {
                const double r = std::sqrt((x - c) * (x - c) + (y - c) * (y - c) + (z - c) * (z - c));
                const bool inCavity = r <= inner;
                cavity += inCavity;
                ASSERT_EQ(found[(std::size_t(x) * kSide + y) * kSide + z], char(inCavity)) << x << " " << y << " " << z;
            }
    EXPECT_GT(cavity, 7000u);  // 4/3 pi 12^3 = 7238
    EXPECT_EQ(found, truth);
}

TEST(EnclosedRegions, ARandomFieldsRegionsAreTheFloodsWhateverTheThreads) {
    // open with probability 0.28, just below the 6-connected percolation
    // threshold (0.3116): thousands of small regions, many crossing a leaf
    // face, some touching the box's outside
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<float> field(std::size_t(kSide) * kSide * kSide);
    for (float& f : field) f = u(rng) < 0.28f ? 1.0f : -1.0f;
    // and 12 of the 216 leaves missing: their cells join what touches them
    std::vector<char> gone(216, 0);
    for (int k = 0; k < 12; ++k) gone[std::uniform_int_distribution<int>(0, 215)(rng)] = 1;
    auto grid = boxGrid([&](int x, int y, int z) { return field[(std::size_t(x) * kSide + y) * kSide + z]; },
                        [&](int i, int j, int k) { return gone[(i * 6 + j) * 6 + k] != 0; });
    std::vector<char> truth = floodEnclosed(*grid);
    for (int x = 0; x < kSide; ++x)  // Regions answers for the leaves' voxels only
        for (int y = 0; y < kSide; ++y)
            for (int z = 0; z < kSide; ++z)
                if (gone[((x / 8) * 6 + y / 8) * 6 + z / 8]) truth[(std::size_t(x) * kSide + y) * kSide + z] = 0;
    const std::vector<char> one = regionsEnclosed(*grid, 1), two = regionsEnclosed(*grid, 2);
    std::printf("[ result ] %zu open voxels, %zu of them enclosed, %d leaves missing\n",
                std::size_t(std::count(field.begin(), field.end(), 1.0f)), count(truth),
                int(std::count(gone.begin(), gone.end(), 1)));
    EXPECT_GT(count(truth), field.size() / 10);
    EXPECT_LT(count(truth), field.size() / 4);
    EXPECT_EQ(one, truth);
    EXPECT_EQ(two, truth);
}
