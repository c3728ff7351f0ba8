#include "detail/cube_neighbours.h"

#include <algorithm>
#include <cmath>

namespace cloudsdf::detail {

void CubeNeighbours::gather(const PlaneDistance& cloud, const Vec3& centre, double radius) {
    gathered_ = true;
    centre_ = centre;
    radius_ = radius;
    index_.clear();
    cloud.pointsWithin(centre, radius, index_);
    const PointCloud& points = cloud.points();
    x_.resize(index_.size());
    y_.resize(index_.size());
    z_.resize(index_.size());
    for (std::size_t j = 0; j < index_.size(); ++j) {
        const Vec3& p = points[index_[j]];
        x_[j] = p.x();
        y_[j] = p.y();
        z_[j] = p.z();
    }
}

unsigned CubeNeighbours::nearestAlongZ(const Vec3 (&x)[kRow], unsigned want, std::size_t k,
                                       const double (&guess2)[kRow], std::uint32_t (&index)[kRow][kMaxK],
                                       double (&squaredDistance)[kRow][kMaxK]) const {
    const std::size_t n = x_.size();
    if (!gathered_ || k == 0 || k > kMaxK || n < k) return 0;
    int first = 0;
    while (first < kRow && !(want >> first & 1)) ++first;
    if (first == kRow) return 0;
    const double x0 = x[first].x(), y0 = x[first].y();
    double limit2[kRow] = {}, cut[kRow] = {}, z[kRow] = {};
    for (int r = 0; r < kRow; ++r) {
        if (!(want >> r & 1)) continue;
        if (x[r].x() != x0 || x[r].y() != y0) return 0;  // not a row (a rotated transform): the tree
        // every point within `limit` of x[r] is in the list; a hair less, for rounding
        const double limit = radius_ - (x[r] - centre_).norm();
        if (!(limit > 0)) { want &= ~(1u << r); continue; }
        limit2[r] = limit * limit * (1 - 1e-9);
        cut[r] = std::min(guess2[r], limit2[r]);
        z[r] = x[r].z();
    }
    // The points within each voxel's cut, compacted without a branch: a
    // slot is written for every point and kept where it passes.
    thread_local std::vector<std::uint32_t> chosen;
    thread_local std::vector<double> chosenD2;
    chosen.resize(kRow * (n + 1));
    chosenD2.resize(kRow * (n + 1));
    std::size_t count[kRow] = {};
    auto scan = [&](unsigned rows) {
        for (int r = 0; r < kRow; ++r)
            if (rows >> r & 1) count[r] = 0;
        for (std::size_t j = 0; j < n; ++j) {
            // ((0 + dx^2) + dy^2) + dz^2, the tree's sum, bit for bit
            const double dx = x0 - x_[j], dy = y0 - y_[j];
            const double xy = dx * dx + dy * dy;
            for (int r = 0; r < kRow; ++r) {
                if (!(rows >> r & 1)) continue;
                const double dz = z[r] - z_[j];
                const double d2 = xy + dz * dz;
                const std::size_t at = std::size_t(r) * (n + 1) + count[r];
                chosen[at] = std::uint32_t(j);
                chosenD2[at] = d2;
                count[r] += d2 <= cut[r];
            }
        }
    };
    scan(want);
    unsigned again = 0;  // too few within the guess: the whole list's reach
    for (int r = 0; r < kRow; ++r)
        if ((want >> r & 1) && count[r] < k + 1 && cut[r] < limit2[r]) {
            cut[r] = limit2[r];
            again |= 1u << r;
        }
    if (again) scan(again);
    unsigned done = 0;
    for (int r = 0; r < kRow; ++r) {
        if (!(want >> r & 1) || count[r] < k) continue;
        std::uint32_t* c = chosen.data() + std::size_t(r) * (n + 1);
        double* d = chosenD2.data() + std::size_t(r) * (n + 1);
        // the k + 1 nearest first (insertion into the first k + 1 places)
        const std::size_t keep = std::min(count[r], k + 1);
        for (std::size_t j = 1; j < count[r]; ++j) {
            const double e = d[j];
            const std::uint32_t t = c[j];
            std::size_t i = std::min(j, keep);
            if (i == keep && !(e < d[keep - 1])) continue;  // beyond the first k + 1
            if (i == keep) --i;  // it displaces the last of them
            while (i > 0 && d[i - 1] > e) {
                d[i] = d[i - 1];
                c[i] = c[i - 1];
                --i;
            }
            d[i] = e;
            c[i] = t;
        }
        bool tie = false;
        for (std::size_t j = 0; j + 1 < keep; ++j) tie |= d[j] == d[j + 1];
        if (tie) continue;  // the tree's traversal orders equal distances
        for (std::size_t j = 0; j < k; ++j) {
            index[r][j] = index_[c[j]];
            squaredDistance[r][j] = d[j];
        }
        done |= 1u << r;
    }
    return done;
}

}  // namespace cloudsdf::detail
