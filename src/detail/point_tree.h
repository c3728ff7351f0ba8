#pragma once
// nanoflann's k-d tree over a PointCloud it owns: the one index of points
// that dist(x) (plane_distance.cpp) and the samples beyond the band
// (sample.cpp) search. (The outlier filter searches a float copy of the
// cloud, as PCL has it, with its own adaptor: src/core/filter.cpp.)
#include "cloudsdf/cloud.h"
#include "detail/kd_tree.h"

#include <nanoflann.hpp>

#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace cloudsdf::detail {

/// The order a nanoflann tree keeps its points in (leaf by leaf, so
/// neighbours in it are neighbours in space): a loop that searches near
/// every point in turn stays in cache in it, unlike in a file's order, which
/// for a mesh sample is random (the outlier filter of the 1,000,000-point
/// synthetic plant: 2.1 s -> 1.3 s; docs/performance.md, Session 13). The
/// member's name changed in nanoflann 1.5.
template <class Tree>
auto treeOrder(const Tree& tree) -> decltype((tree.vAcc)) { return tree.vAcc; }
template <class Tree>
auto treeOrder(const Tree& tree) -> decltype((tree.vAcc_)) { return tree.vAcc_; }

/// |x - p|^2 summed as nanoflann's L2_Simple_Adaptor sums it, ((0 + dx^2) +
/// dy^2) + dz^2 with dx = x - p: the tree's own squared distance, bit for bit
/// (for answers found without a search that must equal the tree's).
inline double treeSquaredDistance(const Vec3& x, double px, double py, double pz) {
    const double dx = x.x() - px, dy = x.y() - py, dz = x.z() - pz;
    double d2 = 0;
    d2 += dx * dx;
    d2 += dy * dy;
    d2 += dz * dz;
    return d2;
}

class PointTree {
public:
    explicit PointTree(PointCloud points) : data_{std::move(points)}, tree_(3, data_, unbuiltTree()) {
        buildTree(tree_, nodes_);
    }
    PointTree(const PointTree&) = delete;  // the tree points into data_
    PointTree& operator=(const PointTree&) = delete;

    const PointCloud& points() const { return data_.points; }
    /// Every index once, in the tree's order (treeOrder).
    const std::vector<std::uint32_t>& order() const { return treeOrder(tree_); }

    /// Up to k nearest points, nearest first; returns how many were found.
    std::size_t nearest(const Vec3& x, std::size_t k, std::uint32_t* index, double* squaredDistance) const {
        return tree_.knnSearch(x.data(), k, index, squaredDistance);
    }

    /// The nearest point and its squared distance. `bound` > 0, when the
    /// caller knows the nearest point lies within it, prunes the search from
    /// the start instead of after the first leaf.
    std::uint32_t nearest(const Vec3& x, double& squaredDistance, double bound = 0) const {
        if (bound > 0) {
            // a hair wider: the caller's bound is exact only in real arithmetic
            const double b = bound * (1 + 1e-9) + 1e-12;
            NearestWithin result{b * b};
            tree_.findNeighbors(result, x.data(), nanoflann::SearchParams());
            if (result.index != std::numeric_limits<std::uint32_t>::max()) {
                squaredDistance = result.worst;
                return result.index;
            }
        }
        std::uint32_t index = 0;
        tree_.knnSearch(x.data(), 1, &index, &squaredDistance);
        return index;
    }

    /// Appends the index of every point closer than `radius` to x, in the
    /// tree's order (deterministic, not sorted).
    void within(const Vec3& x, double radius, std::vector<std::uint32_t>& out) const {
        Within result{radius * radius, out};
        tree_.findNeighbors(result, x.data(), nanoflann::SearchParams());
    }

private:
    struct Adaptor {
        PointCloud points;
        std::size_t kdtree_get_point_count() const { return points.size(); }
        double kdtree_get_pt(std::size_t i, std::size_t d) const { return points[i][int(d)]; }
        template <class B> bool kdtree_get_bbox(B&) const { return false; }
    };
    using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 3,
                                                     std::uint32_t>;
    // nanoflann result set for the one nearest point within a known bound.
    struct NearestWithin {
        double worst;  // squared
        std::uint32_t index = std::numeric_limits<std::uint32_t>::max();
        bool full() const { return true; }
        double worstDist() const { return worst; }
        bool addPoint(double d2, std::uint32_t i) {
            if (d2 < worst) { worst = d2; index = i; }
            return true;
        }
    };

    // nanoflann result set that keeps only the indices of a radius search.
    struct Within {
        double radius2;
        std::vector<std::uint32_t>& out;
        bool full() const { return true; }
        double worstDist() const { return radius2; }
        bool addPoint(double d2, std::uint32_t i) {
            if (d2 < radius2) out.push_back(i);
            return true;
        }
    };

    Adaptor data_;
    TreeNodes nodes_;  // before tree_: its nodes outlive it
    Tree tree_;
};

}  // namespace cloudsdf::detail
