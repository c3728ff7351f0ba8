// The k-d tree built on every thread (src/detail/kd_tree.h) against
// nanoflann's own serial buildIndex(): the same index order and the same
// tree, node for node (split axis, split values, leaf ranges), on random
// clouds with and without repeated points and on a flat one, in a 1- and a
// 2-thread arena; and a search in it answers as in the serial tree.
#include "detail/kd_tree.h"

#include "random_clouds.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

using namespace cloudsdf;
using cloudsdf::test::randomSphere;
using cloudsdf::test::randomTorus;

// The members compared below are nanoflann 1.4's (Debian 12 ships 1.4.2);
// 1.5 renamed them, and there buildTree is buildIndex() itself.
#if NANOFLANN_VERSION < 0x150

namespace {

struct Adaptor {
    const PointCloud& points;
    std::size_t kdtree_get_point_count() const { return points.size(); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const { return points[i][int(d)]; }
    template <class B> bool kdtree_get_bbox(B&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 3,
                                                 std::uint32_t>;

// Both trees walked together; counts the nodes, fails at the first difference.
void expectSameNodes(const Tree::Node* a, const Tree::Node* b, std::size_t& count) {
    ASSERT_NE(a, nullptr);
    ASSERT_NE(b, nullptr);
    ++count;
    ASSERT_EQ(a->child1 == nullptr, b->child1 == nullptr);
    if (!a->child1) {
        ASSERT_EQ(a->node_type.lr.left, b->node_type.lr.left);
        ASSERT_EQ(a->node_type.lr.right, b->node_type.lr.right);
        return;
    }
    ASSERT_EQ(a->node_type.sub.divfeat, b->node_type.sub.divfeat);
    ASSERT_EQ(a->node_type.sub.divlow, b->node_type.sub.divlow);
    ASSERT_EQ(a->node_type.sub.divhigh, b->node_type.sub.divhigh);
    expectSameNodes(a->child1, b->child1, count);
    expectSameNodes(a->child2, b->child2, count);
}

void expectSameTree(const PointCloud& points, int threads) {
    const Adaptor data{points};
    Tree serial(3, data, nanoflann::KDTreeSingleIndexAdaptorParams(10));  // built by nanoflann
    detail::TreeNodes nodes;
    Tree parallel(3, data, detail::unbuiltTree());
    tbb::task_arena(threads).execute([&] { detail::buildTree(parallel, nodes); });
    ASSERT_EQ(serial.vAcc, parallel.vAcc);
    for (int d = 0; d < 3; ++d) {
        EXPECT_EQ(serial.root_bbox[d].low, parallel.root_bbox[d].low);
        EXPECT_EQ(serial.root_bbox[d].high, parallel.root_bbox[d].high);
    }
    std::size_t count = 0;
    expectSameNodes(serial.root_node, parallel.root_node, count);
    EXPECT_GT(count, points.size() / 10) << "a tree of leaves of at most 10 points";
    // a search walks the nodes just compared: the same answers
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> where(-1.5, 1.5);
    for (int q = 0; q < 200; ++q) {
        const double x[3] = {where(rng), where(rng), where(rng)};
        std::array<std::uint32_t, 8> ia{}, ib{};
        std::array<double, 8> da{}, db{};
        ASSERT_EQ(serial.knnSearch(x, 8, ia.data(), da.data()), parallel.knnSearch(x, 8, ib.data(), db.data()));
        EXPECT_EQ(ia, ib);
        EXPECT_EQ(da, db);
    }
}

}  // namespace

TEST(KdTree, BuiltInParallelIsTheSerialTreeNodeForNode) {
    for (const int threads : {1, 2}) {
        SCOPED_TRACE(threads);
        expectSameTree(randomSphere(100000, 0.01, 3), threads);
    }
}

TEST(KdTree, RepeatedAndFlatPointsGiveTheSerialTree) {
    // repeated points make equal coordinates at the splits, where the order
    // of the index array decides which side a point goes to
    PointCloud repeated = randomTorus(30000, 0.7, 0.25, 5);
    for (std::size_t i = 0; i < 20000; ++i) repeated.push_back(repeated[i * 7 % repeated.size()]);
    PointCloud flat;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 40000; ++i) flat.emplace_back(std::round(u(rng) * 64) / 64, u(rng), 0.0);
    for (const int threads : {1, 2}) {
        SCOPED_TRACE(threads);
        expectSameTree(repeated, threads);
        expectSameTree(flat, threads);
    }
}

TEST(KdTree, AnEmptyCloudBuildsNoNodes) {
    const PointCloud none;
    const Adaptor data{none};
    detail::TreeNodes nodes;
    Tree tree(3, data, detail::unbuiltTree());
    detail::buildTree(tree, nodes);
    EXPECT_EQ(tree.root_node, nullptr);
}

#endif
