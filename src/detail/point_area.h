#pragma once
// Private to measure.cpp: the one-sided area of the thin parts counted from
// the cloud's points instead of read off the mesh (docs/area.md, "Leaf area,
// from the points").
//
// A sheet sampled with areal density rho holds rho * A points, wherever the
// noise has moved them: so A = sum over the sheet's points of 1 / rho. Mesh
// estimators end the leaf at its outermost points instead, which lie inside
// the true edge by a fraction of the spacing on a clean scan and outside it
// by a couple of sigma on a noisy one (both measured: docs/area.md). The
// density is estimated only where it is unbiased -- the interior, where a
// disk of radius R around a point lies wholly on the sheet -- and carried
// from there to the points near the edges.
#include "detail/cell_grid.h"
#include "detail/kd_tree.h"
#include "cloudsdf/cloud.h"

#include <nanoflann.hpp>
#include <openvdb/util/NullInterrupter.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace cloudsdf::detail {

/// The searches of the count over a copy of some points: a CellGrid for
/// reaches up to kGridReach cells, a kd-tree (nanoflann, built on first
/// need) beyond, where a far query would scan many cells.
class PointIndex {
public:
    using Neighbours = CellGrid::Neighbours;
    /// cell: the reach most queries will ask for
    PointIndex(std::vector<Vec3> points, double cell)
        : points_(std::move(points)), cell_(cell), grid_(points_, cell) {}
    PointIndex(const PointIndex&) = delete;
    PointIndex& operator=(const PointIndex&) = delete;
    bool empty() const { return points_.empty(); }
    /// The nearest point's index and squared distance; empty: (max, inf).
    std::pair<std::uint32_t, double> nearest(const Vec3& x) const {
        std::uint32_t i = std::numeric_limits<std::uint32_t>::max();
        double d2 = std::numeric_limits<double>::infinity();
        if (points_.empty()) return {i, d2};
        nanoflann::KNNResultSet<double, std::uint32_t> result(1);
        result.init(&i, &d2);
        tree().findNeighbors(result, x.data(), nanoflann::SearchParams());
        return {i, d2};
    }
    /// The k nearest points (ties by index, in no particular order), by
    /// radius searches starting at `guess` (<= 0: one cell; a good guess
    /// saves most of the cost). Returns the k-th distance, the next query's
    /// guess.
    double nearestWithin(const Vec3& x, std::size_t k, double guess, Neighbours& out) const {
        k = std::min(k, points_.size());
        if (k == 0) {
            out.clear();
            return 0;
        }
        if (!(guess > 0)) guess = cell_;
        for (;; guess *= 1.5) {
            within(x, guess, out);
            if (out.size() >= k) break;
        }
        auto closer = [](const auto& a, const auto& b) { return a.second < b.second || (a.second == b.second && a.first < b.first); };
        std::nth_element(out.begin(), out.begin() + std::ptrdiff_t(k - 1), out.end(), closer);
        out.resize(k);
        return std::sqrt(out.back().second);
    }
    /// Calls f(index, point, squared distance) for every point closer than
    /// `radius`, in within()'s order, until f returns false.
    template <class F> void visit(const Vec3& x, double radius, F&& f) const {
        if (radius <= kGridReach * cell_) {
            grid_.visit(x, radius, f);
            return;
        }
        Neighbours nb;
        within(x, radius, nb);
        for (const auto& [j, d2] : nb)
            if (!f(j, points_[j], d2)) return;
    }
    /// Every point closer than `radius`, in a deterministic order.
    void within(const Vec3& x, double radius, Neighbours& out) const {
        if (radius <= kGridReach * cell_) return grid_.within(x, radius, out);
        out.clear();
        if (points_.empty()) return;
        nanoflann::RadiusResultSet<double, std::uint32_t> result(radius * radius, out);
        tree().findNeighbors(result, x.data(), nanoflann::SearchParams(32, 0, false));
    }
    /// Whether any point lies closer than `radius` (stops at the first found).
    bool anyWithin(const Vec3& x, double radius) const {
        if (radius <= kGridReach * cell_) return grid_.anyWithin(x, radius);
        if (points_.empty()) return false;
        struct First {  // a nanoflann result set that wants one point
            double radius2;
            bool found = false;
            bool full() const { return true; }
            bool addPoint(double d2, std::uint32_t) { return !(found = d2 < radius2); }
            double worstDist() const { return radius2; }
        } first{radius * radius};
        tree().findNeighbors(first, x.data(), nanoflann::SearchParams(32, 0, false));
        return first.found;
    }

private:
    static constexpr double kGridReach = 3;
    struct Adaptor {
        const std::vector<Vec3>* points;
        std::size_t kdtree_get_point_count() const { return points->size(); }
        double kdtree_get_pt(std::size_t i, std::size_t d) const { return (*points)[i][int(d)]; }
        template <class B> bool kdtree_get_bbox(B&) const { return false; }
    };
    using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 3,
                                                     std::uint32_t>;
    const Tree& tree() const {
        std::call_once(treeBuilt_, [this] {
            tree_ = std::make_unique<Tree>(3, adaptor_, unbuiltTree());
            buildTree(*tree_, nodes_);
        });
        return *tree_;
    }
    std::vector<Vec3> points_;
    double cell_;
    CellGrid grid_;
    Adaptor adaptor_{&points_};
    mutable std::once_flag treeBuilt_;
    mutable TreeNodes nodes_;  // before tree_: its nodes outlive it
    mutable std::unique_ptr<Tree> tree_;
};

/// What the count needs to know of one vertex of the measured surface.
struct SheetVertex {
    Vec3 medial;        ///< the vertex moved onto the sheet (or the thick core)
    int component = 0;  ///< connected component of the surface
};

/// What the count asks of the volume.
struct ModelProbe {
    /// How far (in eps, up to 1.2) f stays below -(1 + thickDepth) eps along
    /// `dir` (unit) from x, within the march's reach: 0 on a sheet, the
    /// depth of the deep inside across on a solid's surface.
    std::function<double(const Vec3& x, const Vec3& dir)> deepRun;
    /// Whether x lies inside the eps-model (f < 0).
    std::function<bool(const Vec3& x)> inside;
};

struct PointAreaResult {
    std::vector<double> area;            ///< one-sided leaf area per component
    std::size_t thinPoints = 0;          ///< points counted
    std::size_t interiorPoints = 0;      ///< of which the density was measured at
    double meanDensity = 0;              ///< points per unit area, over the interior
    double noise = 0;                    ///< median spread of the thin points across their sheet
    double radius = 0;                   ///< R used (the one asked for, or wider for a sparse cloud)
};

/// @param points     the cloud, normalized units
/// @param model      f of the volume, sampled (thick parts, inside)
/// @param vertices   the surface's vertices (medial positions, components)
/// @param components number of connected components
/// @param radius     R of the density disks (at least; a sparse cloud gets wider ones)
/// @param eps        the model's eps
/// @param interrupter polled between chunks of work; its start() names each phase
/// @throw Interrupted
PointAreaResult pointLeafArea(const PointCloud& points, const ModelProbe& model,
                              const std::vector<SheetVertex>& vertices, int components, double radius,
                              double eps, openvdb::util::NullInterrupter* interrupter = nullptr);

}  // namespace cloudsdf::detail
