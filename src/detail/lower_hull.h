#pragma once
// Private to the library: the lower convex hull of lifted 2D points, the
// structure an HPR hull reduces to (visibility.cpp).
//
// Seen from the view C, a flipped point y = a (e0 + u e1 + v e2), a > 0, is
// lifted to (u, v, 1/a). A plane n.y + d = 0 not through C becomes the plane
// 1/a = (n.w)/(-d), w = (1, u, v), and "inside the hull" (n.y + d <= 0 for
// every facet) becomes "above every such plane". So the hull's facets that
// do not touch C are the lower convex hull of the lifted points, its facets
// through C are the edges of their 2D convex hull, and its vertices are the
// same points. The lower hull is a 2D regular triangulation, built here by
// incremental insertion in Hilbert order with Lawson flips (Edelsbrunner &
// Shah 1996: 2-2 flips, and 3-1 flips that drop a point the new one hides).
//
// Exact: coordinates are rounded once to 40-bit integers per axis (an affine
// map with positive scales keeps every orientation), then every predicate
// is an exact 128-bit determinant, so the triangulation is the true lower
// hull of the rounded points; no tolerance, no flip cycles. Where the input
// is degenerate in a way the insertion does not handle (three points exactly
// collinear in (u, v) at an insertion), it reports failure and the caller
// uses Qhull instead.
#include <array>
#include <cstddef>
#include <vector>

namespace cloudsdf::detail {

struct LowerHull {
    /// Indices of the input points on the lower hull: its vertices, and the
    /// points lying exactly on it (as Qhull's Qc keeps coplanar points).
    /// Increasing.
    std::vector<int> vertices;
    /// The lower hull's facets, counter-clockwise in (x, y).
    std::vector<std::array<int, 3>> triangles;
    /// Edges (a, b) of the 2D convex hull of the vertices, the hull's
    /// interior to the right of a -> b. Each neighbours triangle `boundaryTriangle`.
    std::vector<std::array<int, 2>> boundary;
    std::vector<int> boundaryTriangle;  ///< index into triangles
    /// Fewer than three points not on one line in (x, y): no lower hull.
    bool flat = false;
    /// The insertion met a degeneracy it does not handle (see above).
    bool failed = false;
};

/// Lower convex hull of the points (x, y, z). `wantTriangles` false: only
/// `vertices` (and `flat` / `failed`) are filled.
LowerHull lowerHull(const std::vector<std::array<double, 3>>& points, bool wantTriangles);

}  // namespace cloudsdf::detail
