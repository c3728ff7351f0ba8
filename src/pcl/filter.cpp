// Stage 1: noise removal with PCL's StatisticalOutlierRemoval, as in the
// paper. PCL works in float; the decision (inlier or not) is taken on the
// float copy, but the points returned are the caller's doubles, picked by
// index, so filtering never costs precision.
#include "cloudsdf/filter.h"

#include "cloudsdf/error.h"
#include "quiet_pcl.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace cloudsdf {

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

    auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    cloud->resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
        const Vec3& p = points[i];
        // PCL would skip a non-finite point without a word (is_dense=false).
        if (!p.allFinite())
            throw ValueError("outlier filter: point " + std::to_string(i) + " is not finite");
        (*cloud)[i] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                    static_cast<float>(p.z()));
    }

    const detail::QuietPcl quiet;
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(settings.neighbors);
    sor.setStddevMulThresh(settings.stddevMultiplier);
    pcl::Indices kept;
    sor.filter(kept);
    // PCL visits the input in order, so this is already sorted; the sort only
    // makes "original order" independent of that implementation detail.
    std::sort(kept.begin(), kept.end());

    PointCloud inliers;
    inliers.reserve(kept.size());
    for (const auto index : kept) inliers.push_back(points[static_cast<size_t>(index)]);
    return inliers;
}

}  // namespace cloudsdf
