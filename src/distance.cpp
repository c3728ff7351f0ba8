#include "cloudsdf/distance.h"

#include "cloudsdf/error.h"

#include <nanoflann.hpp>

#include <cmath>

namespace cloudsdf {

namespace {
// nanoflann's dataset adaptor over a PointCloud.
struct CloudAdaptor {
    PointCloud points;
    std::size_t kdtree_get_point_count() const { return points.size(); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const { return points[i][int(d)]; }
    template <class B> bool kdtree_get_bbox(B&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>, CloudAdaptor, 3, std::uint32_t>;
}  // namespace

struct PointDistance::Index {
    CloudAdaptor data;
    KdTree tree;
    explicit Index(const PointCloud& p)
        : data{p}, tree(3, data, nanoflann::KDTreeSingleIndexAdaptorParams(12)) {
        tree.buildIndex();
    }
};

PointDistance::PointDistance(const PointCloud& points) {
    if (points.empty()) throw InputError("no surface points to measure distance to");
    index_ = std::make_unique<Index>(points);
}
PointDistance::~PointDistance() = default;
PointDistance::PointDistance(PointDistance&&) noexcept = default;
PointDistance& PointDistance::operator=(PointDistance&&) noexcept = default;

int PointDistance::nearest(const Vec3& x, double* squaredDistance) const {
    std::uint32_t idx = 0;
    double d2 = 0;
    index_->tree.knnSearch(x.data(), 1, &idx, &d2);
    if (squaredDistance) *squaredDistance = d2;
    return int(idx);
}

double PointDistance::operator()(const Vec3& x) const {
    double d2 = 0;
    nearest(x, &d2);
    return std::sqrt(d2);
}

std::vector<int> PointDistance::nearestK(const Vec3& x, int k) const {
    k = std::max(0, std::min<int>(k, int(index_->data.points.size())));
    std::vector<std::uint32_t> idx(k);
    std::vector<double> d2(k);
    const std::size_t found = index_->tree.knnSearch(x.data(), k, idx.data(), d2.data());
    return std::vector<int>(idx.begin(), idx.begin() + found);
}

const PointCloud& PointDistance::points() const { return index_->data.points; }

}  // namespace cloudsdf
