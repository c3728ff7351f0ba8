#include "detail/box_nearest.h"

#include "detail/point_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cloudsdf::detail {

namespace {

// The cube is widened by this (relative) before any test: voxel centres
// computed through the grid's transform may lie a rounding error outside
// it, and a candidate kept too many costs nothing but time.
constexpr double kPad = 1e-7;

// max over the corners of the cube of |corner - p|: |x - p| is convex in x.
double farthestCorner(const Vec3& centre, double half, const Vec3& p) {
    const Vec3 d = (p - centre).cwiseAbs() + Vec3::Constant(half);
    return d.norm();
}

}  // namespace

void BoxNearest::assign(const PlaneDistance& cloud, const Vec3& centre, double half, double cap) {
    centre_ = centre;
    half_ = half * (1 + kPad) + 1e-12;
    cap_ = cap;
    candidates_.clear();
    const PointCloud& points = cloud.points();
    std::uint32_t nearest = 0;
    const double d = cloud.pointDistance(centre, 0, &nearest);
    const double halfDiagonal = std::sqrt(3.0) * half_;
    if (d - halfDiagonal >= cap) return;  // |x - p| >= d - |x - centre| >= cap everywhere
    const double reach = std::min(farthestCorner(centre, half_, points[nearest]), cap);
    near_.clear();
    cloud.pointsWithin(centre, (reach + halfDiagonal) * (1 + kPad) + 1e-12, near_);
    keep(near_.size(), [&](std::size_t k) {
        const Vec3& p = points[near_[k]];
        return Candidate{p.x(), p.y(), p.z(), near_[k]};
    }, points[nearest]);
}

void BoxNearest::assign(const BoxNearest& parent, const Vec3& centre, double half) {
    centre_ = centre;
    half_ = half * (1 + kPad) + 1e-12;
    cap_ = parent.cap_;
    candidates_.clear();
    // The parent's nearest candidate to the centre is a point of the cloud
    // near it: a good reference (any point of the cloud is a valid one).
    if (parent.candidates_.empty()) return;
    const Candidate* best = &parent.candidates_[0];
    double bestD2 = std::numeric_limits<double>::infinity();
    for (const Candidate& c : parent.candidates_) {
        const double e = treeSquaredDistance(centre, c);
        if (e < bestD2) { bestD2 = e; best = &c; }
    }
    keep(parent.candidates_.size(), [&](std::size_t k) { return parent.candidates_[k]; },
         Vec3(best->x, best->y, best->z));
}

double BoxNearest::treeSquaredDistance(const Vec3& x, const Candidate& c) {
    return detail::treeSquaredDistance(x, c.x, c.y, c.z);
}

template <class At>
void BoxNearest::keep(std::size_t count, const At& at, const Vec3& reference) {
    // Every nearest point lies within `reach` of the cube...
    const double reach = std::min(farthestCorner(centre_, half_, reference), cap_) * (1 + kPad) + 1e-12;
    const double reach2 = reach * reach;
    const Vec3 p = reference - centre_;
    const double p2 = p.squaredNorm();
    // every candidate written, the count advanced by the tests' verdict:
    // no branch on it (about one in five is kept, in runs the branch
    // predictor misses)
    candidates_.resize(count);  // empty before: assign() cleared it
    Candidate* out = candidates_.data();
    std::size_t kept = 0;
    for (std::size_t k = 0; k < count; ++k) {
        const Candidate c = at(k);
        const Vec3 q(c.x - centre_.x(), c.y - centre_.y(), c.z - centre_.z());
        const Vec3 beyond = (q.cwiseAbs() - Vec3::Constant(half_)).cwiseMax(0.0);
        // ...and on its side of the bisector with the reference somewhere in
        // the cube: min over x = centre + t, |t_i| <= half, of
        // |x - q|^2 - |x - p|^2 = |q|^2 - |p|^2 - 2 t.(q - p) is at t = half sign(q - p).
        const double q2 = q.squaredNorm();
        const double least = q2 - p2 - 2.0 * half_ * (q - p).lpNorm<1>();
        out[kept] = c;
        kept += (beyond.squaredNorm() <= reach2) & (least <= 1e-9 * (q2 + p2) + 1e-18);
    }
    candidates_.resize(kept);
}

bool BoxNearest::nearest(const Vec3& x, std::uint32_t& index, double& squaredDistance) const {
    double best = std::numeric_limits<double>::infinity();
    const Candidate* found = nullptr;
    for (const Candidate& c : candidates_) {
        const double d2 = treeSquaredDistance(x, c);  // the tree's value, bit for bit
        if (d2 < best) { best = d2; found = &c; }
    }
    if (!found || !(best < cap_ * cap_)) return false;
    index = found->index;
    squaredDistance = best;
    return true;
}

unsigned BoxNearest::nearestAlongZ(const Vec3 (&x)[kRow], std::uint32_t (&index)[kRow],
                                   double (&squaredDistance)[kRow]) const {
    unsigned found = 0;
    for (int r = 1; r < kRow; ++r)
        if (x[r].x() != x[0].x() || x[r].y() != x[0].y()) {  // not a row (a rotated transform)
            for (int q = 0; q < kRow; ++q)
                if (nearest(x[q], index[q], squaredDistance[q])) found |= 1u << q;
            return found;
        }
    double best[kRow], z[kRow];
    std::int64_t nearestOf[kRow];  // as wide as a double: the compare's mask selects it
    for (int r = 0; r < kRow; ++r) {
        best[r] = std::numeric_limits<double>::infinity();
        z[r] = x[r].z();
        nearestOf[r] = -1;
    }
    const double x0 = x[0].x(), y0 = x[0].y();
    const std::int64_t count = std::int64_t(candidates_.size());
    for (std::int64_t k = 0; k < count; ++k) {
        const Candidate& c = candidates_[std::size_t(k)];
        // ((0 + dx^2) + dy^2) + dz^2, treeSquaredDistance's sum, bit for bit
        const double dx = x0 - c.x, dy = y0 - c.y;
        const double xy = dx * dx + dy * dy;
        for (int r = 0; r < kRow; ++r) {  // branch-free: the compiler keeps the row in vector registers
            const double dz = z[r] - c.z;
            const double d2 = xy + dz * dz;
            const bool nearer = d2 < best[r];
            best[r] = nearer ? d2 : best[r];
            nearestOf[r] = nearer ? k : nearestOf[r];
        }
    }
    for (int r = 0; r < kRow; ++r) {
        if (nearestOf[r] < 0 || !(best[r] < cap_ * cap_)) continue;
        index[r] = candidates_[std::size_t(nearestOf[r])].index;
        squaredDistance[r] = best[r];
        found |= 1u << r;
    }
    return found;
}

}  // namespace cloudsdf::detail
