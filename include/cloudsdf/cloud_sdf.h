#pragma once
// Eq. (1) of the paper, evaluated anywhere: f(x) = vis(x) * dist(x) - eps.
// Runs stages 1-5 on a raw cloud (filter, normalize, HPR, P_s, distance
// index) and answers f at any point of normalized space. The volume stage
// samples it on a grid; tests and the evaluation call it directly.
//
//     CloudSdf sdf(readCloud("plant.ply"), SdfSettings{});
//     double f = sdf(Vec3(0.1, 0.2, 0.0));     // normalized units
//
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"
#include "cloudsdf/filter.h"
#include "cloudsdf/normalize.h"
#include "cloudsdf/plane_distance.h"
#include "cloudsdf/visibility.h"

#include <openvdb/util/NullInterrupter.h>

#include <memory>
#include <string>

namespace cloudsdf {

struct CloudCounts {
    std::size_t pointsIn = 0;        ///< as read
    std::size_t pointsFiltered = 0;  ///< after outlier removal
    std::size_t surfacePoints = 0;   ///< |P_s|
};

class CloudSdf {
public:
    /// @param raw  #P points in cloud units
    /// @throw InputError too few or degenerate points; ValueError bad settings;
    ///        Interrupted
    CloudSdf(const PointCloud& raw, const SdfSettings& settings,
             openvdb::util::NullInterrupter* interrupter = nullptr);

    /// f(x) of eq. (1) at x in normalized units. `hint`: see VisibilityModel::sign.
    double operator()(const Vec3& x, int* hint = nullptr) const {
        return sign(x, hint) * distance(x) - settings_.eps;
    }
    /// dist(x): eq. (3), or its plane-corrected form (settings().distance)
    double distance(const Vec3& x) const { return distance_(x); }
    /// The same, with `nearest` as in PlaneDistance: on entry a bound on the
    /// distance to the nearest surface point (<= 0: none), on return that
    /// distance; `nearestIndex`, when given, receives that point's index into
    /// surfacePoints(). Coherent queries (neighbouring voxels) run faster with it.
    double distance(const Vec3& x, double& nearest, std::uint32_t* nearestIndex = nullptr) const {
        return distance_(x, nearest, nearestIndex);
    }
    /// eq. (3) exactly, whatever the mode
    double pointDistance(const Vec3& x) const { return distance_.pointDistance(x); }
    /// distance(x) >= pointDistance(x) - distanceSlack() everywhere: lets
    /// callers cull with the cheap eq. (3)
    double distanceSlack() const { return slack_; }
    /// vis(x), eq. (2)
    int sign(const Vec3& x, int* hint = nullptr) const { return visibility_->sign(x, hint); }

    const SdfSettings& settings() const { return settings_; }
    const Normalization& normalization() const { return normalization_; }
    const CloudCounts& counts() const { return counts_; }
    /// filtered cloud, normalized units
    const PointCloud& points() const { return points_; }
    /// P_s, normalized units
    const PointCloud& surfacePoints() const { return distance_.points(); }
    const VisibilityModel& visibility() const { return *visibility_; }
    /// dist(x) and the surface points' tangent planes
    const SurfaceDistance& surfaceDistance() const { return distance_; }
    double queryRadius() const { return visibility_->queryRadius(); }

private:
    SdfSettings settings_;
    Normalization normalization_;
    CloudCounts counts_;
    PointCloud points_;
    std::unique_ptr<VisibilityModel> visibility_;
    SurfaceDistance distance_;
    double slack_ = 0;
};

}  // namespace cloudsdf
