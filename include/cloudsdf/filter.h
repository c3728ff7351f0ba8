#pragma once
// Stage 1: noise removal. The paper (and this stage) uses PCL's statistical
// outlier removal (Rusu et al., "Towards 3D point cloud based object maps for
// household environments", RAS 2008): a point goes when its mean distance to
// its `neighbors` nearest neighbours exceeds the global mean of that figure by
// more than `stddevMultiplier` standard deviations.
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"

namespace cloudsdf {

/// Returns the inliers of `points`, in their original order. Clouds with no
/// more than `neighbors` points are returned unchanged (too few to judge).
/// The decision is taken on a float copy (the floats PCL's PointXYZ
/// holds); the points returned are the input's doubles, unchanged.
/// @throw ValueError neighbors < 1, stddevMultiplier <= 0 or not finite, a
///                   point is not finite (PCL would drop it silently), or
///                   PclClass asked of a program linked without it
///                   (src/detail/pcl_reference.h)
PointCloud removeStatisticalOutliers(const PointCloud& points,
                                     const OutlierFilterSettings& settings = {});

}  // namespace cloudsdf
