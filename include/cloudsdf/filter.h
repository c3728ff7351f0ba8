#pragma once
// Stage 1: noise removal. The paper (and this stage) uses PCL's statistical
// outlier removal (Rusu et al., "Towards 3D point cloud based object maps for
// household environments", RAS 2008): a point goes when its mean distance to
// its `neighbors` nearest neighbours exceeds the global mean of that figure by
// more than `stddevMultiplier` standard deviations.
#include "cloudsdf/cloud.h"

namespace cloudsdf {

struct OutlierFilterSettings {
    int neighbors = 10;             ///< k of the k-nearest-neighbour mean {10}
    double stddevMultiplier = 3.0;  ///< threshold in standard deviations {3.0}
    // Both chosen by measurement (docs/parameters.md): 50 and 1.0, PCL's
    // tutorial values, remove the upper 12-16% of every outlier-free cloud.

    /// Who computes it. Both give the same inliers; PclClass is
    /// pcl::StatisticalOutlierRemoval itself (one thread), Parallel the same
    /// statistic with PCL's kd-tree searched from all TBB threads {Parallel}
    enum class Implementation { Parallel, PclClass } implementation = Implementation::Parallel;
};

/// Returns the inliers of `points`, in their original order. Clouds with no
/// more than `neighbors` points are returned unchanged (too few to judge).
/// The decision is taken on a float copy (PCL's PointXYZ); the points
/// returned are the input's doubles, unchanged.
/// @throw ValueError neighbors < 1, stddevMultiplier <= 0 or not finite, or a
///                   point is not finite (PCL would drop it silently)
PointCloud removeStatisticalOutliers(const PointCloud& points,
                                     const OutlierFilterSettings& settings = {});

}  // namespace cloudsdf
