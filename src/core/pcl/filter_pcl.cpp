// pcl::StatisticalOutlierRemoval itself, for OutlierFilterSettings::
// Implementation::PclClass: the reference filter.cpp's default reproduces
// (src/detail/pcl_reference.h says why this unit stands alone).
#include "detail/pcl_reference.h"

#include "quiet_pcl.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>

namespace cloudsdf::detail {

std::vector<int> pclClassInliers(const std::vector<std::array<float, 3>>& points, int neighbors,
                                 double stddevMultiplier) {
    auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    cloud->resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
        (*cloud)[i] = pcl::PointXYZ(points[i][0], points[i][1], points[i][2]);
    const QuietPcl quiet;
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(cloud);
    sor.setMeanK(neighbors);
    sor.setStddevMulThresh(stddevMultiplier);
    pcl::Indices kept;
    sor.filter(kept);
    // PCL visits the input in order, so this is already sorted; the sort only
    // makes "increasing order" independent of that implementation detail.
    std::sort(kept.begin(), kept.end());
    return std::vector<int>(kept.begin(), kept.end());
}

}  // namespace cloudsdf::detail
