#include "cloudsdf/plane_distance.h"

#include "cloudsdf/error.h"
#include "detail/point_tree.h"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace cloudsdf {

DistanceMode parseDistanceMode(const std::string& name) {
    if (name == "point") return DistanceMode::Point;
    if (name == "plane") return DistanceMode::Plane;
    throw ValueError("unknown distance '" + name + "' (expected point or plane)");
}

const char* distanceModeName(DistanceMode mode) {
    return mode == DistanceMode::Plane ? "plane" : "point";
}

namespace {
constexpr int kMaxQuery = 32;

// |n0 . (p - p0)| / |p - p0| above this: p lies on another sheet (~30 deg).
constexpr double kSameSheet = 0.5;
}  // namespace

struct PlaneDistance::Impl {
    PlaneDistanceSettings settings;
    detail::PointTree tree;
    std::vector<Vec3> normals;    // zero where no plane could be fitted
    std::vector<double> spacing;
    Impl(const PointCloud& p, const PlaneDistanceSettings& s)
        : settings(s), tree(p) {}
};

PlaneDistance::PlaneDistance(const PointCloud& points, const PlaneDistanceSettings& settings) {
    if (points.empty()) throw InputError("no surface points to measure distance to");
    if (settings.normalNeighbors < 3 || settings.normalNeighbors > 256)
        throw ValueError("plane distance: normalNeighbors must be in 3..256");
    if (settings.queryNeighbors < 1 || settings.queryNeighbors > kMaxQuery)
        throw ValueError("plane distance: queryNeighbors must be in 1..32");
    if (!(settings.blendStart >= 0) || !(settings.blendEnd > settings.blendStart) ||
        !std::isfinite(settings.blendEnd))
        throw ValueError("plane distance: need 0 <= blendStart < blendEnd");
    if (!(settings.weightWidth > 0) || !std::isfinite(settings.weightWidth))
        throw ValueError("plane distance: weightWidth must be > 0");
    if (!(settings.cover >= 0) || !std::isfinite(settings.cover))
        throw ValueError("plane distance: cover must be >= 0");
    impl_ = std::make_unique<Impl>(points, settings);
    const std::size_t n = points.size();
    impl_->normals.assign(n, Vec3::Zero());
    impl_->spacing.assign(n, 0.0);
    const int k = std::min<int>(settings.normalNeighbors, int(n) - 1);
    // Per point: PCA plane of its k nearest neighbours (and itself), and the
    // spacing h = r_k sqrt(pi / k) (r_k the k-th neighbour's distance), which
    // is 1 / sqrt(density) for a uniform sample of a surface.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<std::uint32_t> idx(k + 1);
        std::vector<double> d2(k + 1);
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            if (k < 1) continue;
            const std::size_t found =
                impl_->tree.nearest(points[i], k + 1, idx.data(), d2.data());
            impl_->spacing[i] = std::sqrt(d2[found - 1]) * std::sqrt(M_PI / double(found - 1));
            if (found < 3) continue;
            Vec3 mean = Vec3::Zero();
            for (std::size_t j = 0; j < found; ++j) mean += points[idx[j]];
            mean /= double(found);
            Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
            for (std::size_t j = 0; j < found; ++j) {
                const Vec3 q = points[idx[j]] - mean;
                cov += q * q.transpose();
            }
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
            eig.computeDirect(cov);
            const Eigen::Vector3d ev = eig.eigenvalues();
            // A line-like or degenerate neighbourhood has no plane.
            if (!(ev[1] > 1e-12 * std::max(ev[2], 1e-300))) continue;
            impl_->normals[i] = eig.eigenvectors().col(0).normalized();
        }
    });
    // A lone point (or coincident points) has no spacing: borrow the median.
    std::vector<double> positive;
    for (double h : impl_->spacing) if (h > 0) positive.push_back(h);
    double fallback = 0;
    if (!positive.empty()) {
        std::nth_element(positive.begin(), positive.begin() + positive.size() / 2, positive.end());
        fallback = positive[positive.size() / 2];
    }
    for (double& h : impl_->spacing) if (!(h > 0)) h = fallback;
}

PlaneDistance::~PlaneDistance() = default;
PlaneDistance::PlaneDistance(PlaneDistance&&) noexcept = default;
PlaneDistance& PlaneDistance::operator=(PlaneDistance&&) noexcept = default;

double PlaneDistance::pointDistance(const Vec3& x, double bound, std::uint32_t* nearestIndex) const {
    double d2 = 0;
    const std::uint32_t i = impl_->tree.nearest(x, d2, bound);
    if (nearestIndex) *nearestIndex = i;
    return std::sqrt(d2);
}

std::size_t PlaneDistance::nearest(const Vec3& x, std::size_t k, std::uint32_t* index,
                                   double* squaredDistance) const {
    k = std::clamp<std::size_t>(k, 1, kMaxQuery);
    return impl_->tree.nearest(x, k, index, squaredDistance);
}

double PlaneDistance::operator()(const Vec3& x) const {
    double nearest = 0;
    return (*this)(x, nearest);
}

double PlaneDistance::operator()(const Vec3& x, double& nearest, std::uint32_t* nearestIndex) const {
    const Impl& m = *impl_;
    const PlaneDistanceSettings& ps = m.settings;
    std::uint32_t idx[kMaxQuery];
    double d2[kMaxQuery];
    // Most queries (a volume's band) are farther than blendEnd * h, where
    // the answer is eq. (3): one nearest neighbour decides that, at a
    // fraction of the cost of the full neighbourhood.
    idx[0] = m.tree.nearest(x, d2[0], nearest);
    if (nearestIndex) *nearestIndex = idx[0];
    const double d0 = nearest = std::sqrt(d2[0]);
    const double h = m.spacing[idx[0]];
    if (!(h > 0)) return d0;
    const double end = ps.blendEnd * h;
    if (d0 >= end) return d0;
    const std::size_t found = m.tree.nearest(x, std::size_t(ps.queryNeighbors), idx, d2);
    const Vec3& n0 = m.normals[idx[0]];
    if (!(n0.squaredNorm() > 0)) return d0;
    const Vec3& p0 = m.tree.points()[idx[0]];
    // Signed distances to the planes of the nearest points, each normal
    // turned to agree with the nearest point's; points off the nearest
    // point's tangent plane (the far side of a thin part, the other face of
    // a crease) are left out, so opposite sheets never cancel.
    const double inv = 1.0 / (ps.weightWidth * ps.weightWidth * h * h);
    double sum = 0, weight = 0;
    for (std::size_t j = 0; j < found; ++j) {
        const Vec3& n = m.normals[idx[j]];
        const Vec3& p = m.tree.points()[idx[j]];
        if (j > 0) {
            if (!(n.squaredNorm() > 0)) continue;
            const Vec3 e = p - p0;
            if (std::abs(n0.dot(e)) > kSameSheet * e.norm()) continue;
        }
        double dj = n.dot(x - p);
        if (n.dot(n0) < 0) dj = -dj;
        // shifted by d0^2: the same ratios without underflow
        const double w = std::exp(-(d2[j] - d2[0]) * inv);
        sum += w * dj;
        weight += w;
    }
    const double dp = std::clamp(std::abs(sum) / weight, std::max(0.0, d0 - ps.cover * h), d0);
    const double start = ps.blendStart * h;
    if (d0 <= start) return dp;
    const double t = (d0 - start) / (end - start);
    const double s = t * t * (3 - 2 * t);
    return (1 - s) * dp + s * d0;
}

const PointCloud& PlaneDistance::points() const { return impl_->tree.points(); }
const std::vector<Vec3>& PlaneDistance::normals() const { return impl_->normals; }
const std::vector<double>& PlaneDistance::spacing() const { return impl_->spacing; }
const PlaneDistanceSettings& PlaneDistance::settings() const { return impl_->settings; }

SurfaceDistance::SurfaceDistance(const PointCloud& points, DistanceMode mode,
                                 const PlaneDistanceSettings& settings)
    : mode_(mode), plane_(std::make_shared<const PlaneDistance>(points, settings)) {}

}  // namespace cloudsdf
