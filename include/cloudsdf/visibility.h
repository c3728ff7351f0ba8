#pragma once
// Stage 4: hidden point removal (Katz, Tal, Basri, "Direct visibility of point
// sets", SIGGRAPH 2007) and the visibility sign vis(x) of eq. (2).
//
// For a view C and radius R every point p is flipped about the sphere of
// radius R around C:  p' = C + q (2R/|q| - 1), q = p - C.  The convex hull of
// the flipped points and C decides visibility: p is visible from C when p' is
// a vertex of (or lies on) that hull; a query point x is hidden from C when x'
// lies strictly inside it (METHOD.md, 4 and 7).
//
//     ViewHull hull(flippedCloud, view, radius);         // Qhull, once per view
//     bool seen = hull.sees(x);                          // ~O(1) per query
//
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace cloudsdf {

/// The HPR hull of one view, built once and queried millions of times.
///
/// Query cost: the hull facets that do not touch C are projected
/// gnomonically from C (a plane through C maps to a line, so the facets tile
/// a convex polygon without overlap) and bucketed in a uniform 2D grid. A
/// query flips x, projects it, finds the one facet whose projection holds it
/// (a few candidates per cell) and tests that facet's plane: O(1) expected,
/// exact with respect to the hull (a ray from C through x' leaves the hull
/// through exactly that facet, so x' is inside iff it is behind that plane).
class ViewHull {
public:
    /// @param points  #P points, normalized units
    /// @param view    the viewpoint C
    /// @param radius  R of the spherical flip; must exceed |p - C| for every
    ///                point and every later query
    /// @param keepQueryStructure  false when only the visible points are
    ///                wanted (surface selection): skips the facet grid
    /// @param cull    drop points provably inside the hull of a subset before
    ///                Qhull runs (exact; same hull, less work) {true}
    /// @param likelyVertices  indices of points expected to be the hull's
    ///                vertices (those seen from C at a larger radius), culled
    ///                against instead of the default subset: the hull is the
    ///                same whatever they are, and when no other point lies
    ///                outside their hull, Qhull runs once, on them only {none}
    /// @param algorithm  how the hull is computed {Lifted}
    /// @param spatialOrder  every index of `points` once, neighbours in
    ///                space near each other (spatialOrder()): the culling
    ///                visits the points in it, so that its queries of the
    ///                subset's hull stay in cache. The same hull {index order}
    /// @throw ValueError radius not larger than every |p - C|
    /// @throw InputError Qhull failed for a reason other than a flat input
    ViewHull(const PointCloud& points, const Vec3& view, double radius,
             bool keepQueryStructure = true, bool cull = true,
             const std::vector<int>* likelyVertices = nullptr,
             HullAlgorithm algorithm = HullAlgorithm::Lifted,
             const std::vector<int>* spatialOrder = nullptr);

    /// Indices into `points` of the points visible from C (hull vertices).
    /// In increasing order.
    const std::vector<int>& visibleIndices() const { return visible_; }

    /// True when x (normalized units, |x - C| < R) is visible from C, i.e.
    /// its flipped image is not strictly inside the hull. Thread-safe.
    bool sees(const Vec3& x) const;
    /// The same answer, faster for a run of nearby queries: the far facet
    /// the last one left the hull through is tried first. `facetHint`
    /// starts as any value (~0u: none) and is this hull's own, one per run.
    bool sees(const Vec3& x, std::uint32_t& facetHint) const;

    /// The same answer from every facet plane, for tests: O(F).
    bool seesBruteForce(const Vec3& x) const;

    /// True only when sees(x) is false for every x in the box [lo, hi]
    /// (false: no claim). A certificate from the cells the box projects
    /// into, decided by the same comparison as sees()'s deep-inside test, so
    /// skipping this view for the box never changes an answer.
    bool hidesBox(const Vec3& lo, const Vec3& hi) const;

    const Vec3& view() const { return view_; }
    double radius() const { return radius_; }
    /// True when the flipped points and C were coplanar: the hull has no
    /// interior, every point lies on it, and every query is visible.
    bool flat() const { return flat_; }
    std::size_t facetCount() const { return planes_.size(); }
    /// Bytes this hull holds for its queries (its facets and their grid).
    std::size_t memoryBytes() const;
    /// How many input points were culled before Qhull ran (see .cpp).
    std::size_t culledPoints() const { return culled_; }

private:
    friend class VisibilityModel;  // renumbers the visible points of a subset's hull
    struct Plane { double n[3]; double d; };          // n.y + d <= 0 inside
    struct Triangle2 { double u[3], v[3]; };          // gnomonic projection
    /// A far facet as sees() tests it: its plane, and its projection as three
    /// edge functions a u + b v + c, scaled so that inside is >= 0 and the
    /// slack is relative to the triangle's size. One cache-friendly record.
    struct FarFacet { double a[3], b[3], c[3]; Plane plane; };

    /// The public constructor with `cellsPerFacet` cells of the query grid
    /// per far facet (visibility.cpp says why the culling takes fewer).
    ViewHull(const PointCloud& points, const Vec3& view, double radius, bool keepQueryStructure, bool cull,
             const std::vector<int>* likelyVertices, HullAlgorithm algorithm,
             const std::vector<int>* spatialOrder, double cellsPerFacet);
    Vec3 flip(const Vec3& x) const;                   // relative to C
    // flip() of the point C + q, from q (q != 0)
    Vec3 flipOffset(const Vec3& q) const { return q * (2.0 * radius_ / q.norm() - 1.0); }
    // sees(x) with `facetHint` as in sees(x, facetHint) (null: none)
    bool seesQuery(const Vec3& x, std::uint32_t* facetHint) const;
    // sees() of y = flip(x); `facetHint` as in sees(x, facetHint) (null: none)
    bool seesFlipped(const Vec3& y, std::uint32_t* facetHint) const;
    // seesFlipped(y) for y in front of C (y.e0 > 0) whose gnomonic
    // coordinates u = y.e1 / y.e0, v = y.e2 / y.e0 in this view's frame are known
    bool seesProjected(const Vec3& y, double u, double v, std::uint32_t* facetHint) const;
    /// `farVertices`: the far facets' vertices, projected (sorted in place)
    void buildInnerRadii(std::vector<std::pair<double, double>>& farVertices, double extent);
    bool insidePlane(const Plane& p, const Vec3& y) const;

    Vec3 view_;
    double radius_;
    bool flat_ = false;
    std::size_t culled_ = 0;
    std::vector<int> visible_;
    Vec3 e0_, e1_, e2_;            // view frame, e0 towards the origin
    std::vector<Plane> planes_;    // every hull facet
    std::vector<FarFacet> far_;    // facets not incident to C
    // uniform grid over the projected far facets, CSR layout
    double u0_ = 0, v0_ = 0, cellInv_ = 1;
    int gridN_ = 0;
    std::vector<std::uint32_t> cellStart_;
    std::vector<std::uint32_t> cellFacets_;
    // per cell: |y|^2 below this is inside the hull without a facet test
    // (-1 where the cell is not wholly inside the projected far facets)
    std::vector<double> cellInner2_;
};

/// The points' cells in a uniform grid of spacing `cell`: cellOf[i] in
/// 0 .. count - 1, the same id for points in the same cube. Deterministic.
struct PointCells {
    std::vector<int> cellOf;
    int count = 0;
};
/// @throw ValueError cell not positive, or so small that the cloud spans
///        2^20 cells or more along an axis
PointCells pointCells(const PointCloud& points, double cell);

/// The indices of `points` in Morton (Z-curve) order over their bounding
/// box, ties by index: near points near each other. Deterministic.
std::vector<int> spatialOrder(const PointCloud& points);

/// The surface subset P_s (METHOD.md, 5) and the k sign hulls of eq. (2).
///
/// The constructor builds each view's surface hull (P_s is their union) and
/// keeps only its visible points. The sign hulls are built when first needed:
/// all k at once, and kept, by sign(); or one view at a time by signHull(),
/// for a caller that sweeps the views and frees each hull once its queries
/// are answered (buildVolume: memory of a few hulls instead of k; on a
/// noise-free cloud every point is a vertex of every hull).
class VisibilityModel {
public:
    /// @param points       #P filtered, normalized points
    /// @param queryRadius  every later query x satisfies |x| <= queryRadius
    /// @throw ValueError bad settings, InputError Qhull failure, Interrupted
    VisibilityModel(const PointCloud& points, const VisibilitySettings& settings,
                    double queryRadius,
                    openvdb::util::NullInterrupter* interrupter = nullptr);
    ~VisibilityModel();

    /// vis(x) of eq. (2): +1 if some view sees x, else -1. `hint` (in/out) is
    /// the view to try first; pass the last answer's view for coherent
    /// queries (it changes speed, never the answer). Thread-safe. The first
    /// call builds and keeps the k sign hulls (settings.memoryBudget bounds
    /// them: InputError beyond it).
    int sign(const Vec3& x, int* hint = nullptr) const;

    /// View v's sign hull, built now: the hull sign() asks. Thread-safe.
    /// With `subset`: the hull of the points the view sees at the surface
    /// radius, one per cell (the nearest to C, ties to the lowest index). It
    /// lies inside the exact hull, so it sees whatever that one sees, and
    /// also a few points just under the surface, where a chord between two
    /// kept points passes above them: up to about half a cell deep
    /// (docs/parameters.md, "The sign hulls' subset").
    ViewHull signHull(int view, const PointCells* subset = nullptr) const;
    /// pointCells(points, cell) where the constructor made those cells (the
    /// surface hulls' cubes, at the side first tried; taken or not), else
    /// null: a sweep's signHull subset of that side need not make them again.
    const PointCells* cellsOf(double cell) const;
    /// The order in which a sweep should visit the views: consecutive ones
    /// far apart on the view sphere, so that a visible query meets a view
    /// that sees it within the first few (speed only, never the answer).
    std::vector<int> sweepOrder() const;

    /// P_s: union of the points visible from some view at the surface radius,
    /// as indices into the constructor's points, increasing.
    const std::vector<int>& surfaceIndices() const { return surface_; }
    /// The points view v sees at the surface radius, as indices into the
    /// constructor's points, increasing (P_s is their union).
    const std::vector<int>& surfaceVisible(int view) const { return surfaceVisible_[std::size_t(view)]; }

    /// The settings as used: surfaceCell 0 where the cubes were not taken.
    const VisibilitySettings& settings() const { return settings_; }
    /// The share of the trial views' cube-seen points their exact hulls see
    /// too, for the cubes tried last (-1: none were tried). The cubes are
    /// taken at 0.95 and up, and at 0.80 and up where the cloud measures no
    /// noise; from 0.6 up, cubes not taken are tried once more at half the
    /// side (docs/parameters.md, "The surface hulls' subset").
    double cubeAgreement() const { return cubeAgreement_; }
    const PointCloud& viewpoints() const { return views_; }
    int viewCount() const { return int(views_.size()); }
    double signRadius() const { return signRadius_; }        ///< largest R used for the sign
    double surfaceRadius() const { return surfaceRadius_; }  ///< largest R used for P_s
    double queryRadius() const { return queryRadius_; }

private:
    const std::vector<ViewHull>& keptHulls() const;

    PointCloud points_;
    VisibilitySettings settings_;
    PointCloud views_;
    std::vector<std::vector<int>> surfaceVisible_;  // per view: its visible points at the surface radius
    std::vector<int> spatialOrder_;                 // of points_, for the hulls' culling
    std::vector<double> signR_;                     // per view: the sign hull's flip radius
    std::vector<int> surface_;
    double signRadius_ = 0, surfaceRadius_ = 0, queryRadius_ = 0;
    double cubeAgreement_ = -1;
    PointCells firstCells_;                         // pointCells(points_, firstCell_), or none
    double firstCell_ = 0;
    struct Kept;                                    // the k sign hulls, built once by sign()
    std::unique_ptr<Kept> kept_;
};

}  // namespace cloudsdf
