// A uniform grid over points (see cell_grid.h).
#include "detail/cell_grid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

namespace cloudsdf::detail {

CellGrid::CellGrid(const std::vector<Vec3>& points, double cell) {
    if (points.empty()) return;
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    origin_ = lo;
    // no finer than the packing's 2^21 cells per axis can number
    cell = std::max(cell, (hi - lo).maxCoeff() / double(kSide - 2));
    if (!(cell > 0)) cell = 1;
    cell_ = cell;
    inverse_ = 1.0 / cell;
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order(points.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 8192), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            std::int64_t c[3];
            for (int d = 0; d < 3; ++d)
                c[d] = std::clamp<std::int64_t>(std::int64_t(std::floor((points[i][d] - lo[d]) * inverse_)), 0, kSide - 1);
            order[i] = {pack(c[0], c[1], c[2]), std::uint32_t(i)};
        }
    });
    tbb::parallel_sort(order.begin(), order.end());  // the pairs are distinct: one order, whatever the threads
    points_.resize(points.size());
    index_.resize(points.size());
    fx_.resize(points.size());
    fy_.resize(points.size());
    fz_.resize(points.size());
    extent_ = (hi - lo).maxCoeff();
    for (std::size_t k = 0; k < order.size(); ++k) {
        points_[k] = points[order[k].second];
        index_[k] = order[k].second;
        fx_[k] = float(points_[k][0] - lo[0]);
        fy_[k] = float(points_[k][1] - lo[1]);
        fz_[k] = float(points_[k][2] - lo[2]);
        if (k == 0 || order[k].first != order[k - 1].first) {
            keys_.push_back(order[k].first);
            start_.push_back(std::uint32_t(k));
        }
    }
    start_.push_back(std::uint32_t(points.size()));
    int bits = 1;
    while ((std::size_t(1) << bits) < 2 * keys_.size()) ++bits;
    shift_ = 64 - bits;
    mask_ = (std::size_t(1) << bits) - 1;
    slot_.assign(mask_ + 1, kEmpty);
    for (std::size_t c = 0; c < keys_.size(); ++c) {
        std::size_t h = hash(keys_[c]);
        while (slot_[h] != kEmpty) h = (h + 1) & mask_;
        slot_[h] = std::uint32_t(c);
    }
}

}  // namespace cloudsdf::detail
