#pragma once
// Private to the library: nanoflann's k-d tree built once, on every thread,
// node for node the tree its own buildIndex() makes.
//
// Every k-d tree here was built twice: nanoflann's constructor builds the
// index unless told to skip it, and the callers then called buildIndex()
// again (the same tree: the build starts from the identity order). And the
// build runs on one core: 17 - 25 ms for 100,000 points, three or four
// times a convert (the outlier filter, dist(x), the solid sign, the
// sampler), while the other core waits. The two halves of a split hold
// disjoint runs of the tree's index array, so subtrees of `kParallelGrain`
// points and more are built at once, each with nodes from a pool of its
// own; every split, every node's values and the index array come out as
// the serial build makes them, so every search answers the same
// (tests/test_kd_tree.cpp compares the trees node by node).
//
//     Tree tree(3, adaptor, detail::unbuiltTree());  // not built yet
//     detail::TreeNodes nodes;                       // lives as long as the tree
//     detail::buildTree(tree, nodes);
//
// nanoflann 1.5 renamed the members this reads; there, buildTree is
// buildIndex() (serial, the same tree).
#include <nanoflann.hpp>

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cstddef>
#include <deque>
#include <mutex>

namespace cloudsdf::detail {

/// nanoflann's parameters for a tree buildTree will build: leaves of
/// `leafSize` points (nanoflann's default, 10), no build in the constructor.
inline nanoflann::KDTreeSingleIndexAdaptorParams unbuiltTree(std::size_t leafSize = 10) {
    return nanoflann::KDTreeSingleIndexAdaptorParams(leafSize,
                                                     nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex);
}

/// The node pools of a tree's parallel subtrees (the tree's own pool holds
/// the rest). Must outlive every search of the tree.
class TreeNodes {
public:
    nanoflann::PooledAllocator& newPool() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return pools_.emplace_back();  // a deque: earlier pools stay put
    }

private:
    std::mutex mutex_;
    std::deque<nanoflann::PooledAllocator> pools_;
};

/// Subtrees of at least this many points are built beside their sibling.
constexpr std::size_t kParallelGrain = 4096;

#if defined(NANOFLANN_VERSION) && NANOFLANN_VERSION < 0x150

namespace tree_build {

// KDTreeBaseClass::divideTree (nanoflann 1.4.2), statement for statement,
// with the node allocated from `pool` and large halves built at once.
template <class Tree>
typename Tree::NodePtr divide(Tree& t, nanoflann::PooledAllocator& pool, TreeNodes& nodes,
                              typename Tree::Offset left, typename Tree::Offset right,
                              typename Tree::BoundingBox& bbox) {
    using Node = typename Tree::Node;
    Node* node = pool.template allocate<Node>();
    const int dims = int(t.dim);
    if ((right - left) <= static_cast<typename Tree::Offset>(t.m_leaf_max_size)) {
        node->child1 = node->child2 = nullptr;  // a leaf
        node->node_type.lr.left = left;
        node->node_type.lr.right = right;
        for (int i = 0; i < dims; ++i) {
            bbox[i].low = t.dataset_get(t, t.vAcc[left], i);
            bbox[i].high = t.dataset_get(t, t.vAcc[left], i);
        }
        for (typename Tree::Offset k = left + 1; k < right; ++k)
            for (int i = 0; i < dims; ++i) {
                if (bbox[i].low > t.dataset_get(t, t.vAcc[k], i)) bbox[i].low = t.dataset_get(t, t.vAcc[k], i);
                if (bbox[i].high < t.dataset_get(t, t.vAcc[k], i)) bbox[i].high = t.dataset_get(t, t.vAcc[k], i);
            }
        return node;
    }
    typename Tree::Offset idx;
    typename Tree::Dimension cutfeat;
    typename Tree::DistanceType cutval;
    t.middleSplit_(t, left, right - left, idx, cutfeat, cutval, bbox);
    node->node_type.sub.divfeat = cutfeat;
    typename Tree::BoundingBox leftBox(bbox), rightBox(bbox);
    leftBox[cutfeat].high = cutval;
    rightBox[cutfeat].low = cutval;
    if (right - left >= kParallelGrain) {
        nanoflann::PooledAllocator& other = nodes.newPool();
        tbb::parallel_invoke([&] { node->child1 = divide(t, pool, nodes, left, left + idx, leftBox); },
                             [&] { node->child2 = divide(t, other, nodes, left + idx, right, rightBox); });
    } else {
        node->child1 = divide(t, pool, nodes, left, left + idx, leftBox);
        node->child2 = divide(t, pool, nodes, left + idx, right, rightBox);
    }
    node->node_type.sub.divlow = leftBox[cutfeat].high;
    node->node_type.sub.divhigh = rightBox[cutfeat].low;
    for (int i = 0; i < dims; ++i) {
        bbox[i].low = std::min(leftBox[i].low, rightBox[i].low);
        bbox[i].high = std::max(leftBox[i].high, rightBox[i].high);
    }
    return node;
}

}  // namespace tree_build

/// KDTreeSingleIndexAdaptor::buildIndex() (nanoflann 1.4.2) of a tree made
/// with unbuiltTree(), its subtrees in parallel; `nodes` keeps their pools.
template <class Tree>
void buildTree(Tree& tree, TreeNodes& nodes) {
    tree.m_size = tree.dataset.kdtree_get_point_count();
    tree.m_size_at_index_build = tree.m_size;
    tree.init_vind();
    tree.freeIndex(tree);
    tree.m_size_at_index_build = tree.m_size;
    if (tree.m_size == 0) return;
    tree.computeBoundingBox(tree.root_bbox);
    tree.root_node = tree_build::divide(tree, tree.pool, nodes, 0, tree.m_size, tree.root_bbox);
}

#else

template <class Tree>
void buildTree(Tree& tree, TreeNodes&) {
    tree.buildIndex();
}

#endif

}  // namespace cloudsdf::detail
