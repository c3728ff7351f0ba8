// Stage 1: noise removal with PCL's statistical outlier removal, as in the
// paper: PCL's class (src/core/pcl/filter_pcl.cpp), or its statistic
// computed with nanoflann's kd-tree on all cores (the default; the same
// inliers, and no PCL in the program: detail/pcl_reference.h). PCL works in
// float; the decision (inlier or not) is taken on the float copy, but the
// points returned are the caller's doubles, picked by index, so filtering
// never costs precision.
#include "cloudsdf/filter.h"

#include "cloudsdf/error.h"
#include "detail/kd_tree.h"
#include "detail/pcl_reference.h"
#include "detail/point_tree.h"

#include <nanoflann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace cloudsdf {

namespace {

// pcl::StatisticalOutlierRemoval<PointXYZ>::applyFilterIndices (PCL 1.13),
// statement for statement, with the k-nearest-neighbour searches (all of its
// cost) spread over TBB threads: the same float and double arithmetic in the
// same order, so the same inliers (tests/test_filter.cpp compares).
// nanoflann's view of the float copy PCL's class searches (PointXYZ's x, y, z).
struct FloatCloud {
    const std::vector<std::array<float, 3>>& cloud;
    std::size_t kdtree_get_point_count() const { return cloud.size(); }
    float kdtree_get_pt(std::size_t i, std::size_t d) const { return cloud[i][d]; }
    template <class Box> bool kdtree_get_bbox(Box&) const { return false; }
};
using FloatTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FloatCloud>, FloatCloud,
                                                      3, std::uint32_t>;

std::vector<int> parallelOutlierRemoval(const std::vector<std::array<float, 3>>& cloud,
                                        const OutlierFilterSettings& settings) {
    // The k nearest by nanoflann over the same floats: the same squared
    // distances, summed from the nearest out as PCL's FLANN search returns
    // them, 3-4x faster than pcl::search::KdTree (docs/performance.md).
    const FloatCloud data{cloud};
    detail::TreeNodes nodes;
    FloatTree tree(3, data, detail::unbuiltTree());
    detail::buildTree(tree, nodes);
    const int n = int(cloud.size());
    const int searcherK = settings.neighbors + 1;  // the query finds itself
    std::vector<float> distances(n);
    std::vector<char> valid(n, 0);
    // Each point's own statistic, so visiting them in the tree's order (near
    // ones together: in cache; detail::treeOrder) gives the same distances.
    const auto& order = detail::treeOrder(tree);
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 512), [&](const tbb::blocked_range<int>& range) {
        std::vector<std::uint32_t> nnIndices(searcherK);
        std::vector<float> nnDists(searcherK);
        for (int r = range.begin(); r != range.end(); ++r) {
            const int i = int(order[r]);
            if (tree.knnSearch(cloud[i].data(), std::size_t(searcherK), nnIndices.data(), nnDists.data()) <
                std::size_t(searcherK)) {
                distances[i] = 0.0f;
                continue;
            }
            double distSum = 0.0;
            for (int k = 1; k < searcherK; ++k) distSum += std::sqrt(nnDists[k]);
            distances[i] = static_cast<float>(distSum / settings.neighbors);
            valid[i] = 1;
        }
    });
    int validDistances = 0;
    for (char v : valid) validDistances += v;
    double sum = 0, sqSum = 0;
    for (const float& distance : distances) {
        sum += distance;
        sqSum += distance * distance;  // a float product, as in PCL
    }
    const double mean = sum / static_cast<double>(validDistances);
    const double variance = (sqSum - sum * sum / static_cast<double>(validDistances)) /
                            (static_cast<double>(validDistances) - 1);
    const double threshold = mean + settings.stddevMultiplier * std::sqrt(variance);
    std::vector<int> kept;
    kept.reserve(n);
    for (int i = 0; i < n; ++i)
        if (!(distances[i] > threshold)) kept.push_back(i);
    return kept;
}

}  // namespace

PointCloud removeStatisticalOutliers(const PointCloud& points,
                                     const OutlierFilterSettings& settings) {
    if (settings.neighbors < 1)
        throw ValueError("outlier filter: neighbors must be at least 1, got " +
                         std::to_string(settings.neighbors));
    if (!(settings.stddevMultiplier > 0) || !std::isfinite(settings.stddevMultiplier))
        throw ValueError("outlier filter: stddevMultiplier must be a positive number, got " +
                         std::to_string(settings.stddevMultiplier));
    // PCL searches neighbors + 1 points (the query finds itself): with fewer
    // there is nothing to compare against.
    if (points.size() <= static_cast<size_t>(settings.neighbors)) return points;

    std::vector<std::array<float, 3>> cloud(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
        const Vec3& p = points[i];
        // PCL would skip a non-finite point without a word (is_dense=false).
        if (!p.allFinite())
            throw ValueError("outlier filter: point " + std::to_string(i) + " is not finite");
        cloud[i] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    }

    std::vector<int> kept;
    if (settings.implementation == OutlierFilterSettings::Implementation::PclClass) {
        if (!detail::pclClassInliers)
            throw ValueError("outlier filter: PCL's class is not linked into this program "
                             "(libcloudsdf.so has it; src/detail/pcl_reference.h)");
        kept = detail::pclClassInliers(cloud, settings.neighbors, settings.stddevMultiplier);
    } else {
        kept = parallelOutlierRemoval(cloud, settings);  // in increasing order
    }

    PointCloud inliers;
    inliers.reserve(kept.size());
    for (const auto index : kept) inliers.push_back(points[static_cast<size_t>(index)]);
    return inliers;
}

}  // namespace cloudsdf
