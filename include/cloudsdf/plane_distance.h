#pragma once
// A better dist(x) than eq. (3) near the surface.
//
// Eq. (3), the distance to the nearest surface point, overestimates the
// distance to the sampled surface by about half the sample spacing: on the
// surface itself it is |x - p| ~ 0.5 / sqrt(density) instead of 0, so the
// zero set of f shrinks into bubbles around the points and the paper's
// surface error (its Figs. 3 and 4) is dominated by it. PlaneDistance fits a
// tangent plane to each surface point's k nearest neighbours (PCA: the
// eigenvector of the smallest eigenvalue of the neighbourhood covariance, as
// PCL's NormalEstimation does) and answers, near the cloud, the distance to
// the Gaussian-weighted mean of the planes of the query's nearest points (a
// moving-least-squares-style implicit, continuous in x; planes on another
// sheet than the nearest point's, such as the far side of a thin part or the
// other face of a crease, are left out). Away from the cloud it blends
// smoothly to eq. (3), over a distance tied to the local sample spacing, so
// that plane extensions never create surface where there are no points:
//
//   p0, d0 = nearest surface point and |x - p0|                (eq. 3)
//   h      = local spacing at p0 (1 / sqrt(local density))
//   s_i    = n_i . (x - p_i), n_i turned to agree with n_0
//   dp     = |sum w_i s_i| / sum w_i,  w_i = exp(-|x - p_i|^2 / (width h)^2)
//   dp     = clamp(dp, d0 - cover * h, d0)
//   t      = smoothstep((d0 - start h) / ((end - start) h))
//   dist   = (1 - t) dp + t d0
//
// Measured (docs/eval.md): the mean surface error at 100 points per unit
// area falls from 2.5% of the object's size (eq. 3) to 0.5-0.7% (spot, fandisk).
//
// A noisy cloud (adaptToNoise, on by default) gets wider planes: the
// constructor measures the noise over the spacing from quadric fits at a
// sample of the points (noise(), noiseKurtosis()) and, for Gaussian-like
// noise, fits the normals to up to twice as many neighbours, blends up to
// twice as many planes twice as wide, and moves each plane onto its point's
// fitted quadric, s_i -= offset_i + slope_i . t + curvature_i |t|^2 (t the
// tangential part of x - p_i), since a plane through a noisy point carries
// its noise. An exact cloud measures no noise and is not changed
// (docs/parameters.md, "Noise").
//
//     PlaneDistance dist(sdf.surfacePoints());     // normalized units
//     double d = dist(x);                          // >= 0, thread-safe
//
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cloudsdf {

/// dist(x) over a fixed point set with local tangent planes. Thread-safe.
class PlaneDistance {
public:
    /// @param points #P_s surface points (copied), normalized units
    /// @throw InputError empty set; ValueError bad settings
    explicit PlaneDistance(const PointCloud& points, const PlaneDistanceSettings& settings = {});
    ~PlaneDistance();
    PlaneDistance(PlaneDistance&&) noexcept;
    PlaneDistance& operator=(PlaneDistance&&) noexcept;

    /// The blended distance described above, >= 0, never more than eq. (3).
    double operator()(const Vec3& x) const;
    /// The same, faster for coherent queries. `nearest`, on entry: an upper
    /// bound on the distance from x to its nearest point (<= 0: none), which
    /// prunes the search (the distance from x to the last query's nearest
    /// point is one, and a tight one); on return: that distance, eq. (3).
    /// `nearestIndex`, when given, receives that point's index.
    double operator()(const Vec3& x, double& nearest, std::uint32_t* nearestIndex = nullptr) const;
    /// eq. (3): distance to the nearest point. `bound` and `nearestIndex` as above.
    double pointDistance(const Vec3& x, double bound = 0, std::uint32_t* nearestIndex = nullptr) const;
    /// The k nearest points a blend searched, as nearest() gives them.
    struct Neighbours {
        std::uint32_t index[32];
        std::size_t count = 0;  ///< 0: no search (x lies beyond the blend)
    };
    /// The blended distance of x whose nearest point (eq. (3)) is already
    /// known: its index and squared distance, exactly as the tree gives them.
    /// operator()(x, nearest, nearestIndex) is this after a tree search.
    /// `searched`, when given, receives the settings().queryNeighbors nearest
    /// points the blend found (nearest(x, k, ...)'s answer), or count 0.
    double distanceFromNearest(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                               Neighbours* searched = nullptr) const;
    /// How many nearest points distanceFromNearest searches for x whose
    /// nearest point is this (settings().queryNeighbors), or 0 where x lies
    /// beyond the blend and no search is made.
    std::size_t blendNeighbours(std::uint32_t nearestIndex, double squaredDistance) const;
    /// distanceFromNearest with its search's answer already found: the
    /// blendNeighbours() nearest points of x as nearest() gives them (`found`
    /// of them: indices and squared distances). Only where blendNeighbours > 0.
    double distanceFromNeighbours(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                                  const std::uint32_t* index, const double* squaredDistances, std::size_t found,
                                  Neighbours* searched = nullptr) const;
    /// Appends the index of every point closer than `radius` to x (the
    /// tree's order: deterministic, not sorted).
    void pointsWithin(const Vec3& x, double radius, std::vector<std::uint32_t>& index) const;
    /// The k (1 .. 32) nearest points to x, nearest first: their indices into
    /// points() and squared distances. Returns how many were found.
    std::size_t nearest(const Vec3& x, std::size_t k, std::uint32_t* index, double* squaredDistance) const;
    /// nearest(points()[i], k, ...)'s indices, without a search for k up to
    /// 6: kept from the plane fit's search for more (the first k of it).
    std::size_t pointNeighbours(std::size_t i, std::size_t k, std::uint32_t* index) const;

    const PointCloud& points() const;
    /// Unit normals of the fitted planes, unoriented (#P_s).
    const std::vector<Vec3>& normals() const;
    /// Local sample spacing h at each point (#P_s), normalized units.
    const std::vector<double>& spacing() const;
    /// The settings as used: queryNeighbors and weightWidth widened for noise
    /// (normalNeighbors stays the spacing's k; the normals were fitted to
    /// up to twice as many).
    const PlaneDistanceSettings& settings() const;
    /// The cloud's noise over its spacing and the kurtosis of its residuals
    /// (0 with adaptToNoise off), and the factor, 1 .. 2, the fit and blend
    /// were widened by for them (plane_distance.cpp, estimateNoise).
    double noise() const;
    double noiseKurtosis() const;
    double widening() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The noise over the local spacing PlaneDistance(points).noise() measures
/// (the same sampled quadric fits, to rounding), without fitting every
/// point's plane: the fits' neighbours from a grid of the points (0.05 s
/// for 100,000 points, 0.2 s for 1,000,000).
double measureNoise(const PointCloud& points);
/// Below this noise measure a cloud is exact: mesh samples measure 0 -
/// 0.0065, Gaussian noise of 6% of the spacing 0.042. PlaneDistance widens
/// nothing below it (docs/parameters.md, "Noise").
constexpr double kNoiseFreeRatio = 0.015;

/// The distance a CloudSdf uses, chosen at run time: one object that
/// answers either eq. (3) or PlaneDistance. Thread-safe. The tangent planes
/// and spacings are fitted in either mode: the solid sign orients and
/// blends them (solid_sign.cpp) and the volume culls with the spacing
/// (CloudSdf::distanceSlack), whichever distance eq. (1) uses.
///
///     SurfaceDistance dist(surfacePoints, DistanceMode::Plane);
///     double d = dist(x);
class SurfaceDistance {
public:
    /// @throw InputError empty set; ValueError bad settings
    SurfaceDistance(const PointCloud& points, DistanceMode mode,
                    const PlaneDistanceSettings& settings = {});
    double operator()(const Vec3& x) const {
        return mode_ == DistanceMode::Plane ? (*plane_)(x) : plane_->pointDistance(x);
    }
    /// `nearest` in/out as in PlaneDistance::operator()(x, nearest, nearestIndex).
    double operator()(const Vec3& x, double& nearest, std::uint32_t* nearestIndex = nullptr) const {
        if (mode_ == DistanceMode::Plane) return (*plane_)(x, nearest, nearestIndex);
        return nearest = plane_->pointDistance(x, nearest, nearestIndex);
    }
    /// operator()(x, ...) of x whose nearest point and its squared distance
    /// are already known (PlaneDistance::distanceFromNearest; `searched`
    /// count 0 in point mode).
    double distanceFromNearest(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                               PlaneDistance::Neighbours* searched = nullptr) const;
    /// PlaneDistance::blendNeighbours in plane mode; 0 in point mode.
    std::size_t blendNeighbours(std::uint32_t nearestIndex, double squaredDistance) const;
    /// eq. (3) whatever the mode: 1-Lipschitz, for conservative culling
    /// (dist(x) >= pointDistance(x) - cover * h, and equal beyond blendEnd * h).
    double pointDistance(const Vec3& x) const { return plane_->pointDistance(x); }
    DistanceMode mode() const { return mode_; }
    const PointCloud& points() const { return plane_->points(); }
    const PlaneDistance& plane() const { return *plane_; }

private:
    DistanceMode mode_;
    std::shared_ptr<const PlaneDistance> plane_;
};

}  // namespace cloudsdf
