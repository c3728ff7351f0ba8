#pragma once
// Private to the library: a uniform grid over points for short-reach
// searches (the points within about a cell of a query). Used by the leaf
// area counted from the points, by the sheet normals of measure.cpp, and
// for the cubes the sign hulls take one point of (visibility.cpp).
#include "cloudsdf/cloud.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace cloudsdf::detail {

/// Points bucketed into cubic cells: the points within a radius of about a
/// cell, by scanning the cells the query's box overlaps. Cheaper than a
/// kd-tree for such short reaches (no tree to walk, and a cell's points lie
/// together in memory; measured in docs/parameters.md, "Speed choices"); a
/// long reach costs at most one pass over the occupied cells.
class CellGrid {
public:
    using Neighbours = std::vector<std::pair<std::uint32_t, double>>;  ///< (index, squared distance)
    CellGrid(const std::vector<Vec3>& points, double cell);
    /// Every point closer than `radius`: (index into the points given,
    /// squared distance), in a deterministic order.
    void within(const Vec3& x, double radius, Neighbours& out) const {
        out.clear();
        visit(x, radius, [&](std::uint32_t i, const Vec3&, double d2) {
            out.emplace_back(i, d2);
            return true;
        });
    }
    /// The occupied cells, numbered 0 .. cellCount() - 1 in key order.
    std::size_t cellCount() const { return keys_.size(); }
    /// Calls f(cell number, index into the points given) for every point,
    /// cell by cell.
    template <class F> void forEachPoint(F&& f) const {
        for (std::size_t c = 0; c < keys_.size(); ++c)
            for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) f(c, index_[k]);
    }
    /// Whether any point lies closer than `radius`.
    bool anyWithin(const Vec3& x, double radius) const {
        return !visit(x, radius, [](std::uint32_t, const Vec3&, double) { return false; });
    }
    /// Calls f(index, point, squared distance) for every point closer than
    /// `radius`, in within()'s order, until f returns false; returns whether
    /// it never did.
    template <class F> bool visit(const Vec3& x, double radius, F&& f) const {
        if (points_.empty()) return true;
        const double r2 = radius * radius;
        // A cell's points are screened in float, in blocks the compiler
        // vectorizes, against the reach widened by the floats' rounding;
        // the few that pass are decided in double.
        const float qx = float(x[0] - origin_[0]), qy = float(x[1] - origin_[1]), qz = float(x[2] - origin_[2]);
        const double slack = radius + 1e-6 * (extent_ + (x - origin_).cwiseAbs().maxCoeff());
        const float screen = float(slack * slack * (1 + 1e-5));
        auto scan = [&](std::size_t c) {
            constexpr std::uint32_t kBlock = 64;
            float d2f[kBlock];
            for (std::uint32_t b = start_[c], e = start_[c + 1]; b < e; b += kBlock) {
                const std::uint32_t n = std::min(kBlock, e - b);
                const float *px = &fx_[b], *py = &fy_[b], *pz = &fz_[b];
                for (std::uint32_t j = 0; j < n; ++j) {
                    const float dx = px[j] - qx, dy = py[j] - qy, dz = pz[j] - qz;
                    d2f[j] = dx * dx + dy * dy + dz * dz;
                }
                for (std::uint32_t j = 0; j < n; ++j) {
                    if (!(d2f[j] < screen)) continue;
                    const std::uint32_t k = b + j;
                    if (const double d2 = (points_[k] - x).squaredNorm(); d2 < r2 && !f(index_[k], points_[k], d2))
                        return false;
                }
            }
            return true;
        };
        std::int64_t lo[3], hi[3];
        double cells = 1;
        for (int d = 0; d < 3; ++d) {
            auto cellOf = [&](double v) {  // clamped before the cast: far queries stay defined
                return std::int64_t(std::floor(std::clamp((v - origin_[d]) * inverse_, -1.0, double(kSide))));
            };
            lo[d] = std::max<std::int64_t>(0, cellOf(x[d] - radius));
            hi[d] = std::min<std::int64_t>(kSide - 1, cellOf(x[d] + radius));
            if (lo[d] > hi[d]) return true;
            cells *= double(hi[d] - lo[d] + 1);
        }
        if (cells > double(keys_.size())) {  // a long reach: every occupied cell
            for (std::size_t c = 0; c < keys_.size(); ++c)
                if (!scan(c)) return false;
            return true;
        }
        // the squared distance from x to cell n's slab along axis d; cells
        // wholly beyond the reach (with a margin for the rounding of the
        // points' cell numbers) are not scanned
        const double beyond = r2 * (1 + 1e-9);
        auto gap2 = [&](int d, std::int64_t n) {
            const double g = std::max({0.0, origin_[d] + double(n) * cell_ - x[d], x[d] - origin_[d] - double(n + 1) * cell_});
            return g * g;
        };
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
            const double gi = gap2(0, i);
            for (std::int64_t j = lo[1]; j <= hi[1]; ++j) {
                const double gj = gi + gap2(1, j);
                if (gj >= beyond) continue;
                for (std::int64_t k = lo[2]; k <= hi[2]; ++k) {
                    if (gj + gap2(2, k) >= beyond) continue;
                    const std::size_t c = find(pack(i, j, k));
                    if (c != kNone && !scan(c)) return false;
                }
            }
        }
        return true;
    }

private:
    static constexpr std::int64_t kSide = std::int64_t(1) << 21;  // cells per axis, at most
    static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
    static std::uint64_t pack(std::int64_t i, std::int64_t j, std::int64_t k) {
        return (std::uint64_t(i) << 42) | (std::uint64_t(j) << 21) | std::uint64_t(k);
    }
    std::size_t find(std::uint64_t key) const {  // the occupied cell's number, or kNone
        for (std::size_t h = hash(key);; h = (h + 1) & mask_) {
            const std::uint32_t c = slot_[h];
            if (c == kEmpty) return kNone;
            if (keys_[c] == key) return c;
        }
    }
    std::size_t hash(std::uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> shift_); }
    static constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
    Vec3 origin_ = Vec3::Zero();
    double cell_ = 1, inverse_ = 1;
    double extent_ = 0;                  // of the points' bounding box
    std::vector<Vec3> points_;           // sorted by cell
    std::vector<float> fx_, fy_, fz_;    // the same, less origin_, in float
    std::vector<std::uint32_t> index_;   // their indices in the points given
    std::vector<std::uint64_t> keys_;    // occupied cells, ascending
    std::vector<std::uint32_t> start_;   // cell c holds points_[start_[c] .. start_[c + 1])
    std::vector<std::uint32_t> slot_;    // open-addressing table: cell numbers
    std::size_t mask_ = 0;
    int shift_ = 64;
};

}  // namespace cloudsdf::detail
