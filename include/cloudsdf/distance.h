#pragma once
// Stage 5: dist(x) of eq. (3), the distance to the nearest surface point.
#include "cloudsdf/cloud.h"

#include <memory>

namespace cloudsdf {

/// Nearest-point distance over a fixed point set (a nanoflann k-d tree).
class PointDistance {
public:
    /// @param points #P_s points (copied); must not be empty
    /// @throw InputError empty set
    explicit PointDistance(const PointCloud& points);
    ~PointDistance();
    PointDistance(PointDistance&&) noexcept;
    PointDistance& operator=(PointDistance&&) noexcept;

    /// min over p of |x - p|. Thread-safe.
    double operator()(const Vec3& x) const;
    /// Index of the nearest point and its squared distance. Thread-safe.
    int nearest(const Vec3& x, double* squaredDistance = nullptr) const;
    /// Indices of the k nearest points, nearest first.
    std::vector<int> nearestK(const Vec3& x, int k) const;

    const PointCloud& points() const;

private:
    struct Index;
    std::unique_ptr<Index> index_;
};

}  // namespace cloudsdf
