#include "cloudsdf/plane_distance.h"

#include "cloudsdf/error.h"
#include "detail/cell_grid.h"
#include "detail/point_tree.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <optional>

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

/// PCA of a neighbourhood: eigenvalues ascending, the first eigenvector the normal.
Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> neighbourhoodPca(const PointCloud& points,
                                                                const std::uint32_t* idx, std::size_t found) {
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
    return eig;
}

/// What a quadric fit computes in, kept from one fit to the next of the
/// same size: a fresh QR and its matrices made a dozen allocations a fit,
/// 4% of a Corn50 convert (docs/performance.md, Session 20). The same
/// Eigen types and calls as a fresh one, so the same numbers.
struct QuadricFit {
    Eigen::MatrixXd a;
    Eigen::VectorXd z, residual;
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr;
};

/// Least-squares height field z = c0 + c1 x + c2 y + c3 x^2 + c4 xy + c5 y^2
/// over points idx[0..found) around `origin`, in the PCA frame (normal = the
/// first column), in units of h. `rss`: the residual sum of squares; the
/// residuals are left in fit.residual.
Eigen::Matrix<double, 6, 1> fitQuadric(const PointCloud& points, const std::uint32_t* idx, std::size_t found,
                                       const Vec3& origin, const Eigen::Matrix3d& frame, double h, double& rss,
                                       QuadricFit& fit) {
    Eigen::MatrixXd& a = fit.a;
    Eigen::VectorXd& z = fit.z;
    a.resize(Eigen::Index(found), 6);
    z.resize(Eigen::Index(found));
    for (std::size_t j = 0; j < found; ++j) {
        const Vec3 q = frame.transpose() * (points[idx[j]] - origin) / h;
        a.row(j) << 1, q[1], q[2], q[1] * q[1], q[1] * q[2], q[2] * q[2];
        z[j] = q[0];
    }
    const Eigen::Matrix<double, 6, 1> c = fit.qr.compute(a).solve(z);
    fit.residual = z - a * c;
    rss = fit.residual.squaredNorm();
    return c;
}

/// What the residuals of quadric fits say about a cloud's noise.
struct NoiseEstimate {
    double ratio = 0;     ///< the noise over the local spacing
    double kurtosis = 0;  ///< of the residuals, each over its fit's RMS
};

/// At a sample of the points, a quadric height field z = a + bx + cy + dx^2
/// + exy + fy^2 is fitted (least squares, in the PCA frame) to the point and
/// its 10 nearest neighbours, and again to its 20; q10, q20 are the lower
/// quartiles of the RMS residuals over the local spacing h. A quadric
/// follows curvature, so an exact sample of a smooth patch leaves almost
/// nothing; creases and detail leave residuals at some points, noise at
/// every point: hence the quartile. Noise leaves about the same residual at
/// both sizes (q20 = 1.17 q10, measured on noisy spheres); shape the quadric
/// cannot follow grows as the cube of the patch's radius, 8x in the square
/// from 10 to 20 neighbours (sparse mesh samples: q20 = 3.5 - 35 q10). With
/// q^2 = noise^2 + shape^2 at 10 neighbours, the two sizes give the noise:
///   shape^2 = (q20^2 - 1.17^2 q10^2) / (8 - 1.17^2),
///   noise^2 = q10^2 - shape^2.
/// The kurtosis of the 20-neighbour residuals tells noise (Gaussian: 2.8
/// after the fit) from two sheets closer than the spacing, such as both
/// faces of a thin plate, whose residuals are about +- half their gap (1.9 -
/// 2.4): an RMS alone would call them noise. docs/parameters.md, "Noise".
/// `nearest(i, k, idx, d2)`: the k nearest points to point i (itself
/// among them), nearest first, as PointTree::nearest gives them; returns
/// how many were found.
template <class Nearest>
NoiseEstimate estimateNoise(const PointCloud& points, const Nearest& nearest) {
    constexpr int kSmall = 10, kLarge = 20;
    constexpr double kNoiseGrowth = 1.17, kShapeGrowth = 8.0;
    const std::size_t n = points.size();
    if (n < std::size_t(kLarge + 1)) return {};
    // a fixed, thread-independent sample: every stride-th point
    const std::size_t stride = std::max<std::size_t>(1, n / 8192);
    const std::size_t m = (n + stride - 1) / stride;
    std::vector<double> small(m, -1.0), large(m, -1.0), fourth(m, 0.0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 64),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        std::uint32_t idx[kLarge + 1];
        double d2[kLarge + 1];
        QuadricFit fits[2];  // one of each size
        for (std::size_t s = range.begin(); s != range.end(); ++s) {
            const std::size_t i = s * stride;
            if (nearest(i, std::size_t(kLarge + 1), idx, d2) != std::size_t(kLarge + 1)) continue;
            const double h = std::sqrt(d2[kSmall]) * std::sqrt(M_PI / kSmall);
            if (!(h > 0)) continue;
            for (const int k : {kSmall, kLarge}) {
                const std::size_t size = k + 1;
                const auto eig = neighbourhoodPca(points, idx, size);
                double rss = 0;
                QuadricFit& fit = fits[k == kLarge];
                const auto c = fitQuadric(points, idx, size, points[i], eig.eigenvectors(), h, rss, fit);
                if (!c.allFinite() || !std::isfinite(rss)) continue;
                (k == kSmall ? small : large)[s] = std::sqrt(rss / double(size - 6));
                if (k == kLarge && rss > 0)
                    fourth[s] = (fit.residual.array() / std::sqrt(rss / double(size))).pow(4).sum();
            }
        }
    });
    NoiseEstimate e;
    double sum4 = 0, count = 0;  // in sample order: the same sum for any thread count
    for (std::size_t s = 0; s < m; ++s)
        if (fourth[s] > 0) { sum4 += fourth[s]; count += kLarge + 1; }
    e.kurtosis = count > 0 ? sum4 / count : 0;  // each fit's residuals have mean square 1
    const auto quartile = [](std::vector<double>& r) {
        r.erase(std::remove_if(r.begin(), r.end(), [](double x) { return !(x >= 0); }), r.end());
        if (r.empty()) return 0.0;
        const auto q = r.begin() + r.size() / 4;
        std::nth_element(r.begin(), q, r.end());
        return *q;
    };
    const double q10 = quartile(small), q20 = quartile(large);
    const double shape2 = std::max(0.0, (q20 * q20 - kNoiseGrowth * kNoiseGrowth * q10 * q10) /
                                            (kShapeGrowth - kNoiseGrowth * kNoiseGrowth));
    e.ratio = std::sqrt(std::max(0.0, q10 * q10 - shape2));
    return e;
}

double smoothstep(double lo, double hi, double x) {
    const double t = std::clamp((x - lo) / (hi - lo), 0.0, 1.0);
    return t * t * (3 - 2 * t);
}

/// How much wider than asked the planes are fitted and blended, 0 .. 1:
/// none for a noise ratio below 0.015 (exact mesh samples measure 0 -
/// 0.0065) or a kurtosis below 2.45 (thin plates: 1.9 - 2.4), all of it
/// above 0.035 (Gaussian noise of 6% of the spacing measures 0.042) and
/// 2.65, smooth steps between.
double noiseWidening(const NoiseEstimate& e) {
    return smoothstep(kNoiseFreeRatio, 0.035, e.ratio) * smoothstep(2.45, 2.65, e.kurtosis);
}

NoiseEstimate estimateNoise(const detail::PointTree& tree) {
    return estimateNoise(tree.points(), [&](std::size_t i, std::size_t k, std::uint32_t* idx, double* d2) {
        return tree.nearest(tree.points()[i], k, idx, d2);
    });
}
}  // namespace

double measureNoise(const PointCloud& points) {
    if (points.empty()) return 0;
    // The sampled points' neighbours from a grid instead of a k-d tree of
    // every point: the tree took 0.5 s to build for 1,000,000 points, on
    // one core. A cell of about 20 points on a surface (sqrt(30 / n) of the
    // box for a surface of 1-6 times a face's area); the k nearest are
    // exact once k lie within the radius searched, doubled until they do.
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
    const double extent = (hi - lo).maxCoeff();
    double cell = extent > 0 ? extent * std::sqrt(30.0 / double(points.size())) : 1.0;
    // A cloud gathered in a corner of its box (a few far points) crowds the
    // cells; smaller ones then, as a surface's points per cell go as the
    // cell's square, lest every query scan most of the cloud.
    std::optional<detail::CellGrid> grid;
    for (int tries = 0;; ++tries) {
        grid.emplace(points, cell);
        const double perCell = double(points.size()) / double(std::max<std::size_t>(1, grid->cellCount()));
        if (perCell <= 200 || tries == 4) break;
        cell *= std::sqrt(20.0 / perCell);
    }
    const auto nearest = [&](std::size_t i, std::size_t k, std::uint32_t* idx, double* d2) {
        detail::CellGrid::Neighbours found;
        for (double r = cell;; r *= 2) {
            grid->within(points[i], r, found);
            if (found.size() >= k || !(r < 4 * extent)) break;
        }
        // nearest first, ties to the lower index: an order of its own
        const std::size_t m = std::min(k, found.size());
        std::partial_sort(found.begin(), found.begin() + std::ptrdiff_t(m), found.end(),
                          [](const auto& a, const auto& b) { return a.second < b.second || (a.second == b.second && a.first < b.first); });
        for (std::size_t j = 0; j < m; ++j) { idx[j] = found[j].first; d2[j] = found[j].second; }
        return m;
    };
    return estimateNoise(points, nearest).ratio;
}

struct PlaneDistance::Impl {
    PlaneDistanceSettings settings;
    detail::PointTree tree;
    std::vector<Vec3> normals;    // zero where no plane could be fitted
    std::vector<double> spacing;
    double noise = 0, kurtosis = 0, widen = 1;
    // Noisy clouds: each point's fitted quadric, z(t) = offset + slope.t +
    // curvature |t|^2 along its normal (t: the tangential offset); a plane's
    // distance takes widen - 1 (0 .. 1) of it. Empty when widen is 1.
    struct Quadric { double offset = 0; Vec3 slope = Vec3::Zero(); double curvature = 0; };
    std::vector<Quadric> quadric;
    // Each point's nearest few (itself first) from the plane fit's search,
    // for pointNeighbours(): the first k of a search for more are the k
    // nearest, in the same order.
    static constexpr std::size_t kKept = 6;
    std::vector<std::uint32_t> kept;    // kKept per point
    std::vector<std::uint8_t> keptCount;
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
    impl_->kept.assign(n * Impl::kKept, 0);
    impl_->keptCount.assign(n, 0);
    const int k = std::min<int>(settings.normalNeighbors, int(n) - 1);
    // The cloud's noise decides how widely the planes are fitted and
    // blended: wide enough to average noise away, narrow where the cloud is
    // exact, so that creases stay sharp (docs/parameters.md, "Noise").
    const NoiseEstimate noise = settings.adaptToNoise ? estimateNoise(impl_->tree) : NoiseEstimate{};
    impl_->noise = noise.ratio;
    impl_->kurtosis = noise.kurtosis;
    const double widen = 1.0 + noiseWidening(noise);
    impl_->widen = widen;
    PlaneDistanceSettings& used = impl_->settings;
    used.queryNeighbors = std::min(kMaxQuery, int(std::lround(settings.queryNeighbors * widen)));
    used.weightWidth = settings.weightWidth * widen;
    // Noisy clouds: each point's plane anchored on its quadric (below), as
    // much as they are widened: the plane through a noisy point is offset
    // by its noise, and the planes of a convex patch all lie outside it.
    if (widen > 1.0) impl_->quadric.assign(n, Impl::Quadric{});
    const int kNormal = std::min<int>(int(std::lround(settings.normalNeighbors * widen)), int(n) - 1);
    // Per point: PCA plane of its kNormal nearest neighbours (and itself),
    // and the spacing h = r_k sqrt(pi / k) (r_k the k-th neighbour's
    // distance), which is 1 / sqrt(density) for a uniform sample of a surface.
    const std::vector<std::uint32_t>& order = impl_->tree.order();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<std::uint32_t> idx(kNormal + 1);
        std::vector<double> d2(kNormal + 1);
        QuadricFit fit;
        for (std::size_t r = range.begin(); r != range.end(); ++r) {
            const std::size_t i = order[r];  // each point's own results: any order gives the same
            if (k < 1) continue;
            const std::size_t found =
                impl_->tree.nearest(points[i], kNormal + 1, idx.data(), d2.data());
            const std::size_t kept = std::min(found, Impl::kKept);
            std::copy(idx.begin(), idx.begin() + std::ptrdiff_t(kept), impl_->kept.begin() + std::ptrdiff_t(i * Impl::kKept));
            impl_->keptCount[i] = std::uint8_t(kept);
            const std::size_t kth = std::min<std::size_t>(found - 1, std::size_t(k));
            impl_->spacing[i] = std::sqrt(d2[kth]) * std::sqrt(M_PI / double(kth));
            if (found < 3) continue;
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig =
                neighbourhoodPca(points, idx.data(), found);
            const Eigen::Vector3d ev = eig.eigenvalues();
            // A line-like or degenerate neighbourhood has no plane.
            if (!(ev[1] > 1e-12 * std::max(ev[2], 1e-300))) continue;
            impl_->normals[i] = eig.eigenvectors().col(0).normalized();
            if (widen > 1.0 && found >= 10) {
                const double hi = impl_->spacing[i];
                double rss = 0;
                const Eigen::Matrix3d& f = eig.eigenvectors();
                const auto c = fitQuadric(points, idx.data(), found, points[i], f, hi, rss, fit);
                if (!c.allFinite()) continue;
                Impl::Quadric& q = impl_->quadric[i];
                q.offset = std::clamp(c[0], -1.0, 1.0) * hi;
                q.slope = c[1] * f.col(1) + c[2] * f.col(2);
                if (q.slope.norm() > 1) q.slope.normalize();
                q.curvature = std::clamp(0.5 * (c[3] + c[5]), -0.5, 0.5) / hi;
            }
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

std::size_t PlaneDistance::pointNeighbours(std::size_t i, std::size_t k, std::uint32_t* index) const {
    const Impl& m = *impl_;
    const std::size_t n = m.tree.points().size();
    k = std::clamp<std::size_t>(k, 1, kMaxQuery);
    if (k <= Impl::kKept && m.keptCount[i] >= std::min(k, n)) {
        const std::size_t found = std::min<std::size_t>(k, m.keptCount[i]);
        std::copy_n(m.kept.begin() + std::ptrdiff_t(i * Impl::kKept), found, index);
        return found;
    }
    double squaredDistance[kMaxQuery];
    return m.tree.nearest(m.tree.points()[i], k, index, squaredDistance);
}

void PlaneDistance::pointsWithin(const Vec3& x, double radius, std::vector<std::uint32_t>& index) const {
    impl_->tree.within(x, radius, index);
}

double PlaneDistance::operator()(const Vec3& x, double& nearest, std::uint32_t* nearestIndex) const {
    // Most queries (a volume's band) are farther than blendEnd * h, where
    // the answer is eq. (3): one nearest neighbour decides that, at a
    // fraction of the cost of the full neighbourhood.
    double d2 = 0;
    const std::uint32_t i = impl_->tree.nearest(x, d2, nearest);
    if (nearestIndex) *nearestIndex = i;
    nearest = std::sqrt(d2);
    return distanceFromNearest(x, i, d2);
}

std::size_t PlaneDistance::blendNeighbours(std::uint32_t nearestIndex, double squaredDistance) const {
    const Impl& m = *impl_;
    const double h = m.spacing[nearestIndex];
    if (!(h > 0)) return 0;
    if (std::sqrt(squaredDistance) >= m.settings.blendEnd * h) return 0;  // beyond the blend: eq. (3)
    return std::size_t(m.settings.queryNeighbors);
}

double PlaneDistance::distanceFromNearest(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                                          Neighbours* searched) const {
    static_assert(sizeof(Neighbours::index) / sizeof(std::uint32_t) == kMaxQuery, "room for the widest query");
    if (searched) searched->count = 0;
    if (blendNeighbours(nearestIndex, squaredDistance) == 0) return std::sqrt(squaredDistance);
    std::uint32_t idx[kMaxQuery];
    double d2[kMaxQuery];
    const std::size_t found = impl_->tree.nearest(x, std::size_t(impl_->settings.queryNeighbors), idx, d2);
    return distanceFromNeighbours(x, nearestIndex, squaredDistance, idx, d2, found, searched);
}

double PlaneDistance::distanceFromNeighbours(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                                             const std::uint32_t* idx, const double* d2, std::size_t found,
                                             Neighbours* searched) const {
    const Impl& m = *impl_;
    const PlaneDistanceSettings& ps = m.settings;
    const double d0 = std::sqrt(squaredDistance);
    const double h = m.spacing[nearestIndex];
    const double end = ps.blendEnd * h;
    if (searched) {
        std::copy(idx, idx + found, searched->index);
        searched->count = found;
    }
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
        if (m.widen > 1.0) {
            const Impl::Quadric& q = m.quadric[idx[j]];
            const Vec3 t = (x - p) - dj * n;
            dj -= (m.widen - 1.0) * (q.offset + q.slope.dot(t) + q.curvature * t.squaredNorm());
        }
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
double PlaneDistance::noise() const { return impl_->noise; }
double PlaneDistance::noiseKurtosis() const { return impl_->kurtosis; }
double PlaneDistance::widening() const { return impl_->widen; }

std::size_t SurfaceDistance::blendNeighbours(std::uint32_t nearestIndex, double squaredDistance) const {
    return mode_ == DistanceMode::Plane ? plane_->blendNeighbours(nearestIndex, squaredDistance) : 0;
}

double SurfaceDistance::distanceFromNearest(const Vec3& x, std::uint32_t nearestIndex, double squaredDistance,
                                            PlaneDistance::Neighbours* searched) const {
    if (mode_ == DistanceMode::Plane) return plane_->distanceFromNearest(x, nearestIndex, squaredDistance, searched);
    if (searched) searched->count = 0;
    return std::sqrt(squaredDistance);
}

SurfaceDistance::SurfaceDistance(const PointCloud& points, DistanceMode mode,
                                 const PlaneDistanceSettings& settings)
    : mode_(mode), plane_(std::make_shared<const PlaneDistance>(points, settings)) {}

}  // namespace cloudsdf
