#include "cloudsdf/visibility.h"

#include "cloudsdf/error.h"
#include "cloudsdf/normalize.h"
#include "cloudsdf/plane_distance.h"
#include "detail/cell_grid.h"
#include "detail/lower_hull.h"
#include "cloudsdf/views.h"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <Eigen/Geometry>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <unistd.h>

namespace cloudsdf {

namespace {

// Planes and queries compare against this, relative to R: a flipped point
// within it of a facet counts as on the hull (visible), as METHOD.md asks.
constexpr double kPlaneTolerance = 1e-10;
// Inclusive point-in-triangle slack in the gnomonic plane, so a query on the
// shared edge of two facets never falls through the crack between them.
constexpr double kEdgeTolerance = 1e-12;
// Culling pays only for clouds larger than this; about this many points
// share a direction cell of the coarse hull.
constexpr int kCullMinPoints = 500;
constexpr double kCullPointsPerCell = 8.0;
// Cells of the query grid per far facet. A finer grid lists fewer facets
// per cell and gives tighter inner radii, for a larger grid to build: the
// hulls the sweep asks (tens of queries per facet) are fastest at 8, the
// culling's subset hull (a few per facet) at 2 (docs/performance.md,
// Session 17).
constexpr double kQueryCellsPerFacet = 8.0;
constexpr double kCullCellsPerFacet = 2.0;
// The surface hulls from cubes (VisibilitySettings::surfaceCell): views
// tried both ways, and the share of a seen cube's points they must find
// visible (docs/parameters.md, "The surface hulls' subset")
constexpr int kCubeTrialViews = 2;
constexpr double kCubeAgreement = 0.95;
constexpr double kCubeMinDensity = 1.25;
// Down to this agreement the cubes are taken where the cloud measures no
// noise: a dense exact sample's cubes hold surface the exact hulls leave
// to other views (mesh samples at 10 points a cube: 0.84-0.91), a noisy
// one's the points under its front (in 1-voxel cubes at 256^3: noisy
// spheres 0.38-0.91, scans 0.05-0.51)
constexpr double kCubeAgreementIfExact = 0.80;
// Cubes that fail the gate from this agreement up are tried once more at
// half the side (a dense sample on a coarse grid: spot 1M at 128^3 agrees
// 0.75 in cubes of 2 voxels, 0.84 in cubes of 1); below it a cloud is
// noisy (scans and noisy spheres: 0.02-0.55 at 2 voxels) and the second
// try would cost its two cube hulls for nothing
constexpr double kCubeRetryAgreement = 0.6;

struct QhullResult {
    std::vector<int> vertices;  // input indices (the last one is C), sorted
    struct Facet { double n[3]; double d; int v[3]; };
    std::vector<Facet> facets;
    bool flat = false;
};

// Hull of `pts` (3 x n, row-major points) with Qhull's reentrant library.
// A flat input (all points and C coplanar) is reported, not thrown: its hull
// has no interior, so every point is on it.
QhullResult runQhull(std::vector<double>& pts, bool wantFacets) {
    QhullResult result;
    const int n = int(pts.size() / 3);
    char* errBuffer = nullptr;
    std::size_t errSize = 0;
    FILE* errFile = open_memstream(&errBuffer, &errSize);
    qhT qhStorage;
    qhT* qh = &qhStorage;
    qh_zero(qh, errFile);
    // Qt: triangulated facets. Qc: keep coplanar points (on a facet: visible).
    char flags[] = "qhull Qt Qc";
    const int code = qh_new_qhull(qh, 3, n, pts.data(), False, flags, nullptr, errFile);
    if (code == 0) {
        std::vector<char> isVertex(n, 0);
        vertexT* vertex;
        vertexT** vertexp;
        facetT* facet;
        FORALLvertices { isVertex[qh_pointid(qh, vertex->point)] = 1; }
        FORALLfacets {
            if (facet->coplanarset) {
                pointT* point;
                pointT** pointp;
                FOREACHpoint_(facet->coplanarset) { isVertex[qh_pointid(qh, point)] = 1; }
            }
            if (!wantFacets) continue;
            QhullResult::Facet f;
            for (int k = 0; k < 3; ++k) f.n[k] = facet->normal[k];
            f.d = facet->offset;
            int k = 0;
            FOREACHvertex_(facet->vertices) { if (k < 3) f.v[k++] = qh_pointid(qh, vertex->point); }
            if (k != 3) continue;
            // Qhull's vertex order follows facet->toporient; make it
            // counter-clockwise seen from outside so projections agree.
            const double* a = &pts[3 * f.v[0]];
            const double* b = &pts[3 * f.v[1]];
            const double* c = &pts[3 * f.v[2]];
            const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                                  e1[0] * e2[1] - e1[1] * e2[0]};
            if (cr[0] * f.n[0] + cr[1] * f.n[1] + cr[2] * f.n[2] < 0) std::swap(f.v[1], f.v[2]);
            result.facets.push_back(f);
        }
        for (int i = 0; i < n; ++i)
            if (isVertex[i]) result.vertices.push_back(i);
    }
    qh_freeqhull(qh, !qh_ALL);
    int curlong = 0, totlong = 0;
    qh_memfreeshort(qh, &curlong, &totlong);
    std::fclose(errFile);
    std::string message = errBuffer ? std::string(errBuffer, errSize) : std::string();
    std::free(errBuffer);
    if (code == qh_ERRsingular || (code == qh_ERRinput && message.find("QH6154") != std::string::npos)) {
        result = QhullResult();
        result.flat = true;
        return result;
    }
    if (code != 0) {
        const auto eol = message.find('\n');
        throw InputError("convex hull failed (Qhull code " + std::to_string(code) +
                         "): " + message.substr(0, eol));
    }
    return result;
}

// The same hull from the lower hull of the lifted points (lower_hull.h):
// `pts` flipped relative to C, C itself (the origin) last. Planes from the
// facets' own vertices, oriented with C inside. Qhull where the lifting does
// not apply (a point not in front of C) or the insertion met a degeneracy.
QhullResult liftedHull(std::vector<double>& pts, const Vec3& e0, const Vec3& e1, const Vec3& e2,
                       bool wantFacets) {
    const int m = int(pts.size() / 3) - 1;
    std::vector<std::array<double, 3>> lifted(m);
    for (int i = 0; i < m; ++i) {
        const Vec3 y(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
        const double a = y.dot(e0);
        if (!(a > 0)) return runQhull(pts, wantFacets);
        lifted[i] = {y.dot(e1) / a, y.dot(e2) / a, 1.0 / a};
    }
    const detail::LowerHull lower = detail::lowerHull(lifted, wantFacets);
    if (lower.failed) return runQhull(pts, wantFacets);
    QhullResult result;
    if (lower.flat) {
        result.flat = true;
        return result;
    }
    result.vertices = lower.vertices;
    if (!wantFacets) return result;
    result.facets.reserve(lower.triangles.size() + lower.boundary.size());
    auto point = [&](int i) { return Vec3(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]); };
    auto add = [&](Vec3 n, int a, int b, int c, const Vec3& inside) {
        n.normalize();
        double d = -n.dot(point(a));
        if (n.dot(inside) + d > 0) { n = -n; d = -d; }
        result.facets.push_back(QhullResult::Facet{{n.x(), n.y(), n.z()}, d, {a, b, c}});
    };
    for (const auto& t : lower.triangles) {
        const Vec3 ya = point(t[0]), yb = point(t[1]), yc = point(t[2]);
        add((yb - ya).cross(yc - ya), t[0], t[1], t[2], Vec3::Zero());
    }
    // facets through C: one per edge of the 2D hull, C on it, the facing
    // triangle's third vertex inside
    for (std::size_t e = 0; e < lower.boundary.size(); ++e) {
        const int a = lower.boundary[e][0], b = lower.boundary[e][1];
        const auto& t = lower.triangles[lower.boundaryTriangle[e]];
        const int c = t[0] != a && t[0] != b ? t[0] : t[1] != a && t[1] != b ? t[1] : t[2];
        add(point(a).cross(point(b)), a, b, m, point(c));
    }
    return result;
}

}  // namespace

// ---------------------------------------------------------------------------
// ViewHull

Vec3 ViewHull::flip(const Vec3& x) const { return flipOffset(x - view_); }

bool ViewHull::insidePlane(const Plane& p, const Vec3& y) const {
    return p.n[0] * y[0] + p.n[1] * y[1] + p.n[2] * y[2] + p.d < -kPlaneTolerance * radius_;
}

ViewHull::ViewHull(const PointCloud& points, const Vec3& view, double radius,
                   bool keepQueryStructure, bool cull, const std::vector<int>* likelyVertices,
                   HullAlgorithm algorithm, const std::vector<int>* spatialOrder)
    : ViewHull(points, view, radius, keepQueryStructure, cull, likelyVertices, algorithm, spatialOrder,
               kQueryCellsPerFacet) {}

ViewHull::ViewHull(const PointCloud& points, const Vec3& view, double radius,
                   bool keepQueryStructure, bool cull, const std::vector<int>* likelyVertices,
                   HullAlgorithm algorithm, const std::vector<int>* spatialOrder, double cellsPerFacet)
    : view_(view), radius_(radius) {
    const int n = int(points.size());
    // View frame: e0 looks from C towards the origin (the cloud's centre).
    e0_ = view.norm() > 0 ? Vec3(-view.normalized()) : Vec3(0, 0, 1);
    e1_ = (std::abs(e0_.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(e0_).normalized();
    e2_ = e0_.cross(e1_);

    // The culling below visits the points in `spatialOrder` (slot s holds
    // point at(s)), so that consecutive queries of the subset's hull land in
    // the same few cells of its grid; everything it decides is per point,
    // and what it hands on is sorted by index again.
    const bool ordered = spatialOrder && int(spatialOrder->size()) == n;
    auto at = [&](int s) { return ordered ? (*spatialOrder)[s] : s; };
    // Point i flipped relative to C (C itself is the origin).
    auto flipOf = [&](int i) {
        const Vec3 q = points[i] - view;
        const double r = q.norm();
        if (!(r < radius))
            throw ValueError("HPR radius " + std::to_string(radius) +
                             " does not exceed the distance to every point");
        return r > 0 ? Vec3(q * (2.0 * radius / r - 1.0)) : Vec3(Vec3::Zero());
    };
    std::vector<Vec3> flippedPoints(n);  // by slot
    for (int s = 0; s < n; ++s) flippedPoints[s] = flipOf(at(s));

    // Exact culling: the hull of a subset lies inside the full hull, so a
    // point strictly inside the hull of a subset cannot be a vertex of (or
    // lie on) the full hull. Qhull then runs on the survivors only. The
    // subset is `likelyVertices` when given, else the nearest point per
    // direction cell. See docs/performance.md for what this buys.
    std::vector<int> candidates;
    if (cull && n > 4 * kCullMinPoints) {
        std::vector<char> isRep(n, 0);
        // the flipped points' gnomonic coordinates (by slot), where the
        // direction cells computed them: the subset's hull, in the same
        // frame, takes them instead of dividing again
        std::vector<double> pu, pv;
        std::vector<char> inFront;
        if (likelyVertices) {
            for (int i : *likelyVertices)
                if (i >= 0 && i < n) isRep[i] = 1;
        } else {
            const int cells = std::max(4, int(std::sqrt(double(n) / kCullPointsPerCell)));
            std::vector<int> best(std::size_t(cells) * cells, -1);
            std::vector<double> bestRho(best.size(), -1.0);
            // cone of the cloud as seen from C, in gnomonic coordinates
            double uMin = 1e300, uMax = -1e300, vMin = 1e300, vMax = -1e300;
            pu.resize(n);
            pv.resize(n);
            inFront.resize(n);
            for (int s = 0; s < n; ++s) {
                const double a = flippedPoints[s].dot(e0_);
                inFront[s] = a > 0;
                pu[s] = a > 0 ? flippedPoints[s].dot(e1_) / a : 0;
                pv[s] = a > 0 ? flippedPoints[s].dot(e2_) / a : 0;
                uMin = std::min(uMin, pu[s]); uMax = std::max(uMax, pu[s]);
                vMin = std::min(vMin, pv[s]); vMax = std::max(vMax, pv[s]);
            }
            const double inv = cells / (std::max(uMax - uMin, vMax - vMin) * (1 + 1e-9) + 1e-300);
            for (int s = 0; s < n; ++s) {
                const int ci = std::min(cells - 1, int((pu[s] - uMin) * inv));
                const int cj = std::min(cells - 1, int((pv[s] - vMin) * inv));
                const std::size_t c = std::size_t(cj) * cells + ci;
                const double rho = flippedPoints[s].squaredNorm();
                // the nearest to C per cell, ties to the lowest index
                if (rho > bestRho[c] || (rho == bestRho[c] && at(s) < best[c])) { bestRho[c] = rho; best[c] = at(s); }
            }
            for (int i : best)
                if (i >= 0) isRep[i] = 1;
        }
        std::vector<int> repIndex;
        PointCloud reps;
        for (int i = 0; i < n; ++i)
            if (isRep[i]) { repIndex.push_back(i); reps.push_back(points[i]); }
        if (reps.size() >= 4) {
            ViewHull coarse(reps, view, radius, true, false, nullptr, algorithm, nullptr, kCullCellsPerFacet);
            if (!coarse.flat()) {
                std::vector<int> outside;
                const bool projected = !pu.empty();
                std::uint32_t facet = ~0u;  // the last query's (spatial order: mostly the next one's too)
                for (int s = 0; s < n; ++s) {
                    if (isRep[at(s)]) continue;
                    const bool seen = projected ? !inFront[s] || coarse.seesProjected(flippedPoints[s], pu[s], pv[s], &facet)
                                                : coarse.seesFlipped(flippedPoints[s], &facet);
                    if (seen) outside.push_back(at(s));
                }
                if (ordered) std::sort(outside.begin(), outside.end());
                if (outside.empty()) {
                    // Nothing outside the subset's hull: it is the hull.
                    for (int& v : coarse.visible_) v = repIndex[v];
                    const std::size_t culled = std::size_t(n) - reps.size();
                    *this = std::move(coarse);
                    culled_ = culled;
                    return;
                }
                std::merge(repIndex.begin(), repIndex.end(), outside.begin(), outside.end(),
                           std::back_inserter(candidates));
                culled_ = std::size_t(n) - candidates.size();
            }
        }
    }
    if (culled_ == 0) {
        candidates.resize(n);
        for (int i = 0; i < n; ++i) candidates[i] = i;
    }
    const int m = int(candidates.size());
    std::vector<double> flipped;
    flipped.reserve(3 * (m + 1));
    for (int i : candidates) {
        const Vec3 y = ordered ? flipOf(i) : flippedPoints[i];  // the same numbers either way
        for (int k = 0; k < 3; ++k) flipped.push_back(y[k]);
    }
    flipped.resize(flipped.size() + 3, 0.0);  // C

    QhullResult hull = algorithm == HullAlgorithm::Lifted
                             ? liftedHull(flipped, e0_, e1_, e2_, keepQueryStructure)
                             : runQhull(flipped, keepQueryStructure);
    if (hull.flat) {
        flat_ = true;
        visible_.resize(n);
        for (int i = 0; i < n; ++i) visible_[i] = i;
        return;
    }
    for (int v : hull.vertices)
        if (v < m) visible_.push_back(candidates[v]);
    if (!keepQueryStructure) return;

    // Planes of every facet; the far ones (not touching C) get projected.
    planes_.reserve(hull.facets.size());
    std::vector<Triangle2> tris;
    tris.reserve(hull.facets.size());
    far_.reserve(hull.facets.size());
    std::vector<std::pair<double, double>> farVertices;  // projected, each once
    std::vector<char> isFarVertex(m, 0);
    double uMin = 1e300, uMax = -1e300, vMin = 1e300, vMax = -1e300;
    for (const auto& f : hull.facets) {
        planes_.push_back(Plane{{f.n[0], f.n[1], f.n[2]}, f.d});
        if (f.v[0] == m || f.v[1] == m || f.v[2] == m) continue;
        Triangle2 t;
        for (int k = 0; k < 3; ++k) {
            const double* y = &flipped[3 * f.v[k]];
            const Vec3 yv(y[0], y[1], y[2]);
            const double a = yv.dot(e0_);
            t.u[k] = yv.dot(e1_) / a;
            t.v[k] = yv.dot(e2_) / a;
            if (!isFarVertex[f.v[k]]) {
                isFarVertex[f.v[k]] = 1;
                farVertices.emplace_back(t.u[k], t.v[k]);
            }
            uMin = std::min(uMin, t.u[k]); uMax = std::max(uMax, t.u[k]);
            vMin = std::min(vMin, t.v[k]); vMax = std::max(vMax, t.v[k]);
        }
        // Edge e: w = (u1 - u0)(v - v0) - (v1 - v0)(u - u0), made >= 0
        // inside and divided by twice the area, so that the inclusive slack
        // kEdgeTolerance is relative to the triangle's own size.
        const double area = (t.u[1] - t.u[0]) * (t.v[2] - t.v[0]) - (t.u[2] - t.u[0]) * (t.v[1] - t.v[0]);
        const double scale = (area >= 0 ? 1.0 : -1.0) / std::max(std::abs(area), 1e-300);
        FarFacet ff;
        for (int e = 0; e < 3; ++e) {
            const int e1 = (e + 1) % 3;
            const double du = t.u[e1] - t.u[e], dv = t.v[e1] - t.v[e];
            ff.a[e] = -dv * scale;
            ff.b[e] = du * scale;
            ff.c[e] = (dv * t.u[e] - du * t.v[e]) * scale;
        }
        ff.plane = planes_.back();
        far_.push_back(ff);
        tris.push_back(t);
    }
    if (far_.empty()) return;

    // Uniform grid over the projected far facets, cellsPerFacet cells per facet.
    gridN_ = std::clamp(int(std::sqrt(cellsPerFacet * double(far_.size()))), 1, 4096);
    const double extent = std::max(uMax - uMin, vMax - vMin) * (1 + 1e-9) + 1e-300;
    u0_ = uMin;
    v0_ = vMin;
    cellInv_ = gridN_ / extent;
    // The cells a far facet's projection meets, row by row: the triangle's
    // u-extent within the row's strip of v. A triangle covers about half of
    // its bounding box, and a cell's list is what sees() scans and what its
    // inner radius is the least over. Widened by the edge slack (and the
    // rounding of the extent's ends) so that a query the inclusive test
    // accepts is always in a cell that lists the triangle.
    const double pad = 1e-9 * extent, cell = 1.0 / cellInv_;
    struct Span { int row, i0, i1; };  // cells i0 .. i1 of a row
    std::vector<Span> spans;
    spans.reserve(4 * tris.size());
    std::vector<std::uint32_t> spanStart(tris.size() + 1, 0);
    cellStart_.assign(std::size_t(gridN_) * gridN_ + 1, 0);
    for (std::size_t f = 0; f < tris.size(); ++f) {
        const Triangle2& t = tris[f];
        double slope[3];  // du / dv along each edge (used only where it crosses a row's line)
        for (int k = 0; k < 3; ++k) {
            const int k1 = (k + 1) % 3;
            const double dv = t.v[k1] - t.v[k];
            slope[k] = dv != 0 ? (t.u[k1] - t.u[k]) / dv : 0.0;
        }
        const double tv0 = std::min({t.v[0], t.v[1], t.v[2]}), tv1 = std::max({t.v[0], t.v[1], t.v[2]});
        const int j0 = std::clamp(int((tv0 - pad - v0_) * cellInv_), 0, gridN_ - 1);
        const int j1 = std::clamp(int((tv1 + pad - v0_) * cellInv_), 0, gridN_ - 1);
        for (int j = j0; j <= j1; ++j) {
            const double va = v0_ + j * cell - pad, vb = v0_ + (j + 1) * cell + pad;
            double lo = 1e300, hi = -1e300;
            for (int k = 0; k < 3; ++k) {
                if (t.v[k] >= va && t.v[k] <= vb) {
                    lo = std::min(lo, t.u[k]);
                    hi = std::max(hi, t.u[k]);
                }
                const int k1 = (k + 1) % 3;
                for (const double line : {va, vb})
                    if ((t.v[k] - line) * (t.v[k1] - line) < 0) {
                        const double u = t.u[k] + (line - t.v[k]) * slope[k];
                        lo = std::min(lo, u);
                        hi = std::max(hi, u);
                    }
            }
            if (!(lo <= hi)) continue;  // the strip misses the triangle (its v-range lies within the pad)
            const Span span{j, std::clamp(int((lo - pad - u0_) * cellInv_), 0, gridN_ - 1),
                            std::clamp(int((hi + pad - u0_) * cellInv_), 0, gridN_ - 1)};
            for (int i = span.i0; i <= span.i1; ++i) ++cellStart_[std::size_t(j) * gridN_ + i + 1];
            spans.push_back(span);
        }
        spanStart[f + 1] = std::uint32_t(spans.size());
    }
    for (std::size_t c = 1; c < cellStart_.size(); ++c) cellStart_[c] += cellStart_[c - 1];
    cellFacets_.resize(cellStart_.back());
    std::vector<std::uint32_t> fill(cellStart_.begin(), cellStart_.end() - 1);
    for (std::size_t f = 0; f < tris.size(); ++f)
        for (std::uint32_t k = spanStart[f]; k < spanStart[f + 1]; ++k)
            for (int i = spans[k].i0; i <= spans[k].i1; ++i)
                cellFacets_[fill[std::size_t(spans[k].row) * gridN_ + i]++] = std::uint32_t(f);
    buildInnerRadii(farVertices, extent);
}

// Fast rejection for sees(). The projected far facets tile a convex polygon
// (the cross-section of the hull's cone at C). A ray from C through a cell
// wholly inside that polygon leaves the hull through one of the facets the
// cell lists, and no facet plane is crossed before the exit (the segment
// from C to the exit lies in the convex hull). So the smallest distance from
// C at which the ray can cross a listed plane, over the whole cell, bounds
// the exit from below: a flipped query nearer to C than that is strictly
// inside, whichever facet the full test would pick. Deep hidden points (the
// inside of a solid, tested against every view) are decided by this one
// comparison.
void ViewHull::buildInnerRadii(std::vector<std::pair<double, double>>& p, double extent) {
    cellInner2_.assign(std::size_t(gridN_) * gridN_, -1.0);
    // The polygon: the 2D convex hull of the projected far vertices
    // (Andrew's monotone chain), counter-clockwise.
    using P2 = std::pair<double, double>;
    std::sort(p.begin(), p.end());
    p.erase(std::unique(p.begin(), p.end()), p.end());
    if (p.size() < 3) return;
    auto cross = [](const P2& o, const P2& a, const P2& b) {
        return (a.first - o.first) * (b.second - o.second) - (a.second - o.second) * (b.first - o.first);
    };
    std::vector<P2> hull(2 * p.size());
    std::size_t h = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        while (h >= 2 && cross(hull[h - 2], hull[h - 1], p[i]) <= 0) --h;
        hull[h++] = p[i];
    }
    for (std::size_t i = p.size() - 1, lower = h + 1; i-- > 0;) {
        while (h >= lower && cross(hull[h - 2], hull[h - 1], p[i]) <= 0) --h;
        hull[h++] = p[i];
    }
    hull.resize(h - 1);
    if (hull.size() < 3) return;
    // Where each horizontal grid line crosses the polygon: [lo, hi] in u.
    const double cell = 1.0 / cellInv_;
    const double margin = 1e-9 * extent;
    std::vector<double> lo(gridN_ + 1, 1e300), hi(gridN_ + 1, -1e300);
    for (int j = 0; j <= gridN_; ++j) {
        const double v = v0_ + j * cell;
        for (std::size_t e = 0; e < hull.size(); ++e) {
            const P2& a = hull[e];
            const P2& b = hull[(e + 1) % hull.size()];
            if ((a.second - v) * (b.second - v) > 0 || a.second == b.second) continue;
            const double u = a.first + (v - a.second) / (b.second - a.second) * (b.first - a.first);
            lo[j] = std::min(lo[j], u);
            hi[j] = std::max(hi[j], u);
        }
    }
    // each far facet's normal in the view frame, once (a facet is listed
    // by several cells)
    std::vector<std::array<double, 3>> inFrame(far_.size());
    for (std::size_t f = 0; f < far_.size(); ++f) {
        const Vec3 n(far_[f].plane.n[0], far_[f].plane.n[1], far_[f].plane.n[2]);
        inFrame[f] = {n.dot(e0_), n.dot(e1_), n.dot(e2_)};
    }
    for (int j = 0; j < gridN_; ++j) {
        // a convex polygon's width is concave in v: the row's extremes bound it
        const double rowLo = std::max(lo[j], lo[j + 1]) + margin;
        const double rowHi = std::min(hi[j], hi[j + 1]) - margin;
        const double va = v0_ + j * cell, vb = va + cell;
        for (int i = 0; i < gridN_; ++i) {
            const double ua = u0_ + i * cell, ub = ua + cell;
            const std::size_t c = std::size_t(j) * gridN_ + i;
            if (!(ua >= rowLo && ub <= rowHi) || cellStart_[c] == cellStart_[c + 1]) continue;
            // Along w = e0 + u e1 + v e2 a plane n.y + d = 0 is crossed at
            // |y| = -d |w| / (n.w); over the cell |w| is smallest at the
            // point nearest (0, 0) and n.w, linear, is largest at a corner.
            const double uc = std::clamp(0.0, ua, ub), vc = std::clamp(0.0, va, vb);
            const double wMin = std::sqrt(1.0 + uc * uc + vc * vc);
            double inner = 1e300;
            for (std::uint32_t k = cellStart_[c]; k < cellStart_[c + 1]; ++k) {
                const Plane& pl = far_[cellFacets_[k]].plane;
                const auto& [n0, n1, n2] = inFrame[cellFacets_[k]];
                const double nw = std::max({n0 + ua * n1 + va * n2, n0 + ub * n1 + va * n2,
                                            n0 + ua * n1 + vb * n2, n0 + ub * n1 + vb * n2});
                if (nw > 0) inner = std::min(inner, -pl.d * wMin / nw);
            }
            // Shrunk so that the answer never differs from the facet test's,
            // whose plane tolerance is kPlaneTolerance * R.
            inner = inner * (1.0 - 1e-8) - 2.0 * kPlaneTolerance * radius_;
            if (inner > 0 && inner < 1e299) cellInner2_[c] = inner * inner;
        }
    }
}

bool ViewHull::sees(const Vec3& x) const { return seesQuery(x, nullptr); }

bool ViewHull::sees(const Vec3& x, std::uint32_t& facetHint) const { return seesQuery(x, &facetHint); }

bool ViewHull::seesQuery(const Vec3& x, std::uint32_t* facetHint) const {
    if (flat_ || gridN_ == 0) return true;
    // The flip scales q = x - C by a positive factor, so y's gnomonic
    // coordinates are q's: computed from q they need not wait for the
    // square root and the division of the flip (spot's convert: 8%).
    const Vec3 q = x - view_;
    const double a = q.dot(e0_);
    if (!(a > 0)) return true;  // behind C: outside the hull's cone
    const double inv = 1.0 / a;
    const double u = q.dot(e1_) * inv, v = q.dot(e2_) * inv;
    return seesProjected(flipOffset(q), u, v, facetHint);
}

bool ViewHull::seesFlipped(const Vec3& y, std::uint32_t* facetHint) const {
    const double a = y.dot(e0_);
    if (!(a > 0)) return true;  // behind C: outside the hull's cone
    return seesProjected(y, y.dot(e1_) / a, y.dot(e2_) / a, facetHint);
}

bool ViewHull::seesProjected(const Vec3& y, double u, double v, std::uint32_t* facetHint) const {
    auto holds = [u, v](const FarFacet& f) {
        return f.a[0] * u + f.b[0] * v + f.c[0] >= -kEdgeTolerance &&
               f.a[1] * u + f.b[1] * v + f.c[1] >= -kEdgeTolerance &&
               f.a[2] * u + f.b[2] * v + f.c[2] >= -kEdgeTolerance;
    };
    // Neighbouring queries mostly leave through the same facet, so the last
    // one's is tried first: it decides 67% of Corn50's culling queries, and
    // spot's facet tests fall from 32.8 to 25.4 million (docs/performance.md,
    // Session 20). Any facet whose
    // projection holds (u, v) gives the answer below: where two do, (u, v)
    // lies within kEdgeTolerance of their shared edge, where both planes
    // cross the ray within rounding of each other, far inside the plane
    // tolerance.
    if (facetHint && *facetHint < far_.size() && holds(far_[*facetHint]))
        return !insidePlane(far_[*facetHint].plane, y);
    if (flat_ || gridN_ == 0) return true;
    const int i = int(std::floor((u - u0_) * cellInv_));
    const int j = int(std::floor((v - v0_) * cellInv_));
    if (i < 0 || j < 0 || i >= gridN_ || j >= gridN_) return true;
    const std::size_t cell = std::size_t(j) * gridN_ + i;
    if (y.squaredNorm() < cellInner2_[cell]) return false;
    for (std::uint32_t k = cellStart_[cell]; k < cellStart_[cell + 1]; ++k) {
        const FarFacet& f = far_[cellFacets_[k]];
        if (holds(f)) {
            if (facetHint) *facetHint = cellFacets_[k];
            return !insidePlane(f.plane, y);
        }
    }
    return true;  // the ray from C misses every far facet: outside the cone
}

bool ViewHull::hidesBox(const Vec3& lo, const Vec3& hi) const {
    if (flat_ || gridN_ == 0) return false;
    // The gnomonic projection maps the box (convex) into the convex hull of
    // its projected corners, so their bounding rectangle holds every query's
    // cell; a margin far above rounding covers sees()'s own projection (a
    // whole cell of margin asked twice the cells of a leaf's box, and each
    // can spoil the certificate).
    double uLo = 1e300, uHi = -1e300, vLo = 1e300, vHi = -1e300;
    for (int k = 0; k < 8; ++k) {
        const Vec3 q = Vec3(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z()) - view_;
        const double a = q.dot(e0_);
        if (!(a > 0)) return false;
        const double u = q.dot(e1_) / a, v = q.dot(e2_) / a;
        uLo = std::min(uLo, u); uHi = std::max(uHi, u);
        vLo = std::min(vLo, v); vHi = std::max(vHi, v);
    }
    const double pad = 1e-9 * gridN_ / cellInv_;  // relative to the grid's extent
    const double i0 = std::floor((uLo - pad - u0_) * cellInv_), i1 = std::floor((uHi + pad - u0_) * cellInv_);
    const double j0 = std::floor((vLo - pad - v0_) * cellInv_), j1 = std::floor((vHi + pad - v0_) * cellInv_);
    if (i0 < 0 || j0 < 0 || i1 >= gridN_ || j1 >= gridN_) return false;
    // the flipped radius 2R - |x - C| is largest at the box's point nearest C
    const Vec3 nearest = view_.cwiseMax(lo).cwiseMin(hi);
    const double yMax = 2.0 * radius_ - (nearest - view_).norm();
    const double yMax2 = yMax * yMax * (1.0 + 1e-12);
    for (int j = int(j0); j <= int(j1); ++j)
        for (int i = int(i0); i <= int(i1); ++i)
            if (!(yMax2 < cellInner2_[std::size_t(j) * gridN_ + i])) return false;
    return true;
}

std::size_t ViewHull::memoryBytes() const {
    return planes_.capacity() * sizeof(Plane) + far_.capacity() * sizeof(FarFacet) +
           cellStart_.capacity() * sizeof(std::uint32_t) + cellFacets_.capacity() * sizeof(std::uint32_t) +
           cellInner2_.capacity() * sizeof(double) + visible_.capacity() * sizeof(int);
}

bool ViewHull::seesBruteForce(const Vec3& x) const {
    if (flat_ || planes_.empty()) return true;
    const Vec3 y = flip(x);
    for (const Plane& p : planes_)
        if (!insidePlane(p, y)) return true;
    return false;
}

// ---------------------------------------------------------------------------
// VisibilityModel

PointCells pointCells(const PointCloud& points, double cell) {
    if (!(cell > 0) || !std::isfinite(cell)) throw ValueError("pointCells: the cell must be positive");
    PointCells cells;
    if (points.empty()) return cells;
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
    // CellGrid would coarsen a cell this small; a caller asked for this one
    if (!((hi - lo).maxCoeff() / cell < double(1 << 20)))
        throw ValueError("pointCells: the cell is too small for the cloud's extent");
    const detail::CellGrid grid(points, cell);
    cells.cellOf.resize(points.size());
    grid.forEachPoint([&](std::size_t c, std::uint32_t i) { cells.cellOf[i] = int(c); });
    cells.count = int(grid.cellCount());
    return cells;
}

std::vector<int> spatialOrder(const PointCloud& points) {
    const int n = int(points.size());
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (const Vec3& p : points) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
    const double extent = (hi - lo).maxCoeff();
    const double scale = extent > 0 ? double((1 << 21) - 1) / extent : 0.0;
    // 21 bits per axis, interleaved
    auto spread = [](std::uint64_t v) {
        v &= 0x1fffff;
        v = (v | v << 32) & 0x1f00000000ffffULL;
        v = (v | v << 16) & 0x1f0000ff0000ffULL;
        v = (v | v << 8) & 0x100f00f00f00f00fULL;
        v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
        v = (v | v << 2) & 0x1249249249249249ULL;
        return v;
    };
    std::vector<std::pair<std::uint64_t, int>> keyed(n);
    for (int i = 0; i < n; ++i) {
        const Vec3 c = (points[i] - lo) * scale;
        const auto axis = [&](int k) { return std::uint64_t(std::clamp(c[k], 0.0, double((1 << 21) - 1))); };
        keyed[i] = {spread(axis(0)) | spread(axis(1)) << 1 | spread(axis(2)) << 2, i};
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = keyed[i].second;
    return order;
}

namespace {
std::string gib(double bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.2f GiB", bytes / double(1 << 30));
    return text;
}

// Per cube of `cells` the point nearest c among `among` (increasing
// indices; every point when null), ties to the lowest index: their
// indices, increasing. The subsets of the sign hulls and the surface hulls.
std::vector<int> nearestPerCube(const PointCloud& points, const PointCells& cells, const Vec3& c,
                                const std::vector<int>* among) {
    std::vector<int> best(std::size_t(cells.count), -1);
    std::vector<double> bestD2(best.size());
    auto visit = [&](int i) {  // in increasing index: the strict test keeps the lowest on ties
        const int cube = cells.cellOf[std::size_t(i)];
        const double d2 = (points[std::size_t(i)] - c).squaredNorm();
        if (best[cube] < 0 || d2 < bestD2[cube]) { best[cube] = i; bestD2[cube] = d2; }
    };
    if (among)
        for (int i : *among) visit(i);
    else
        for (int i = 0; i < int(points.size()); ++i) visit(i);
    best.erase(std::remove(best.begin(), best.end(), -1), best.end());
    std::sort(best.begin(), best.end());
    return best;
}

// The points of the cubes whose point nearest C is visible from C, in
// increasing index: the surface hull of one point per cube. On a dense
// exact cloud that hull has a fraction of the vertices, and nearly every
// point is visible anyway (docs/parameters.md, "The surface hulls' subset").
std::vector<int> seenCubes(const PointCloud& points, const PointCells& cells, const Vec3& c, double radius,
                           HullAlgorithm algorithm, const std::vector<int>& order) {
    const std::vector<int> chosenIndex = nearestPerCube(points, cells, c, nullptr);
    std::vector<int> slot(points.size(), -1);  // point -> its place in `chosen`
    PointCloud chosen;
    chosen.reserve(chosenIndex.size());
    for (int i : chosenIndex) {
        slot[std::size_t(i)] = int(chosen.size());
        chosen.push_back(points[std::size_t(i)]);
    }
    std::vector<char> seen(std::size_t(cells.count), 0);
    if (chosen.size() < 4) {
        std::fill(seen.begin(), seen.end(), 1);  // too few to span a hull: HPR sees them all
    } else {
        std::vector<int> chosenOrder;
        chosenOrder.reserve(chosen.size());
        for (int i : order)
            if (slot[std::size_t(i)] >= 0) chosenOrder.push_back(slot[std::size_t(i)]);
        const ViewHull hull(chosen, c, radius, false, true, nullptr, algorithm, &chosenOrder);
        for (int j : hull.visibleIndices()) seen[std::size_t(cells.cellOf[std::size_t(chosenIndex[std::size_t(j)])])] = 1;
    }
    std::vector<int> visible;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (seen[std::size_t(cells.cellOf[i])]) visible.push_back(int(i));
    return visible;
}
}  // namespace

struct VisibilityModel::Kept {
    std::once_flag once;
    std::vector<ViewHull> hulls;
};

VisibilityModel::VisibilityModel(const PointCloud& points, const VisibilitySettings& s,
                                 double queryRadius, openvdb::util::NullInterrupter* interrupter)
    : points_(points), settings_(s), queryRadius_(queryRadius), kept_(std::make_unique<Kept>()) {
    if (s.views < 1 || s.views > 10000) throw ValueError("views must be in 1..10000");
    if (!(s.surfaceCell >= 0 && s.surfaceCell <= 4)) throw ValueError("the surface cell must be in 0..4 (normalized units)");
    if (!(s.gammaSign >= 0 && s.gammaSign <= 6) || !(s.gammaSurface >= 0 && s.gammaSurface <= 6))
        throw ValueError("HPR gamma must be in 0..6");
    if (points.size() < 4) throw InputError("need at least 4 points for visibility (got " +
                                            std::to_string(points.size()) + ")");
    views_ = fibonacciSphere(s.views, s.viewRadius);
    const double cloudRadius = maxNorm(points);
    if (!(cloudRadius < s.viewRadius) || !(queryRadius < s.viewRadius))
        throw ValueError("the cloud (radius " + std::to_string(cloudRadius) + ") and its query region (radius " +
                         std::to_string(queryRadius) + ") must lie inside the view sphere (radius " +
                         std::to_string(s.viewRadius) + "); normalize the cloud");

    const int k = s.views;
    surfaceVisible_.resize(k);
    signR_.resize(k);
    std::vector<double> surfaceR(k);
    // Cubes of side `cell`; none below kCubeMinDensity points per cube, where
    // their hull would be about as large as the points' (a sparse cloud
    // keeps its exact P_s)
    auto cubesOf = [&](double cell) {
        PointCells cubes = pointCells(points, cell);
        if (double(cubes.count) * kCubeMinDensity > double(points.size())) cubes = {};
        return cubes;
    };
    PointCells cells;
    tbb::parallel_invoke([&] { spatialOrder_ = spatialOrder(points); },
                         [&] { if (settings_.surfaceCell > 0) cells = cubesOf(settings_.surfaceCell); });
    if (cells.count > 0) {  // kept for cellsOf(): the sign hulls' subset takes cubes of the same side
        firstCells_ = cells;
        firstCell_ = settings_.surfaceCell;
    }
    if (interrupter) interrupter->start("Hidden point removal");
    std::atomic<int> finished{0};
    // Each view's flip radii, once (the trial views' hulls are built up to
    // three times)
    tbb::parallel_for(0, k, [&](int v) {
        const Vec3& c = views_[v];
        // the largest squared distance, then one root: sqrt is monotone and
        // correctly rounded, so the same number as the largest root
        double far2 = 0;
        for (const Vec3& p : points) far2 = std::max(far2, (p - c).squaredNorm());
        surfaceR[v] = std::sqrt(far2) * std::pow(10.0, s.gammaSurface);
        // The sign hull must contain every later query in its flip sphere.
        signR_[v] = (c.norm() + queryRadius_) * std::pow(10.0, s.gammaSign);
    });
    // View v's surface hull, exact or from `cubes`
    auto surfaceOf = [&](int v, const PointCells* cubes) {
        const Vec3& c = views_[v];
        return cubes ? seenCubes(points, *cubes, c, surfaceR[v], s.hull, spatialOrder_)
                     : ViewHull(points, c, surfaceR[v], false, true, nullptr, s.hull, &spatialOrder_).visibleIndices();
    };
    // The cubes stand in for the points only where they agree: the first
    // two views, both ways, must find nearly every point of a seen cube
    // visible, or most of them on a cloud that measures no noise (mesh
    // samples: 84-99%; a noisy scan's cubes also hold the points under its
    // front: 2-25%). Those views keep their exact answer.
    int first = 0;
    if (cells.count > 0) {
        first = std::min(k, kCubeTrialViews);
        tbb::parallel_for(0, first, [&](int v) {
            if (interrupter && interrupter->wasInterrupted(0)) return;
            surfaceVisible_[v] = surfaceOf(v, nullptr);
            ++finished;
        });
        // the share of the points `cubes` give the trial views that their
        // exact hulls see too
        auto agreementOf = [&](const PointCells& cubes) {
            std::vector<std::size_t> agree(first), given(first);
            tbb::parallel_for(0, first, [&](int v) {
                const std::vector<int> seen = surfaceOf(v, &cubes);
                std::vector<int> both;
                std::set_intersection(seen.begin(), seen.end(), surfaceVisible_[v].begin(), surfaceVisible_[v].end(),
                                      std::back_inserter(both));
                agree[v] = both.size();
                given[v] = seen.size();
            });
            return double(std::accumulate(agree.begin(), agree.end(), std::size_t(0))) /
                   double(std::max<std::size_t>(1, std::accumulate(given.begin(), given.end(), std::size_t(0))));
        };
        std::optional<double> noise;  // measured once, where the agreement leaves it to the noise
        auto taken = [&](double agreement) {
            if (agreement >= kCubeAgreement) return true;
            if (!(agreement >= kCubeAgreementIfExact)) return false;
            if (!noise) noise = measureNoise(points);
            return *noise < kNoiseFreeRatio;
        };
        cubeAgreement_ = agreementOf(cells);
        bool take = taken(cubeAgreement_);
        if (!take && cubeAgreement_ >= kCubeRetryAgreement) {
            PointCells half = cubesOf(settings_.surfaceCell / 2);
            if (half.count > 0) {
                cells = std::move(half);
                settings_.surfaceCell /= 2;
                cubeAgreement_ = agreementOf(cells);
                take = taken(cubeAgreement_);
            }
        }
        if (!take) cells = {};
    }
    if (cells.count == 0) settings_.surfaceCell = 0;  // as used
    // One task per view, each hull single-threaded.
    tbb::parallel_for(first, k, [&](int v) {
        if (interrupter && interrupter->wasInterrupted(100 * finished / k)) return;
        surfaceVisible_[v] = surfaceOf(v, cells.count > 0 ? &cells : nullptr);
        ++finished;
    });
    if (interrupter) {
        const bool stop = interrupter->wasInterrupted(100);
        interrupter->end();
        if (stop) throw Interrupted();
    }
    signRadius_ = *std::max_element(signR_.begin(), signR_.end());
    surfaceRadius_ = *std::max_element(surfaceR.begin(), surfaceR.end());

    std::vector<char> inSurface(points.size(), 0);
    for (const auto& vis : surfaceVisible_)
        for (int i : vis) inSurface[i] = 1;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (inSurface[i]) surface_.push_back(int(i));
}

VisibilityModel::~VisibilityModel() = default;

const PointCells* VisibilityModel::cellsOf(double cell) const {
    return firstCells_.count > 0 && cell == firstCell_ ? &firstCells_ : nullptr;
}

ViewHull VisibilityModel::signHull(int v, const PointCells* subset) const {
    if (subset) {
        if (subset->cellOf.size() != points_.size()) throw ValueError("signHull: the cells are not of this cloud");
        // per cell the visible point nearest C
        const std::vector<int> best = nearestPerCube(points_, *subset, views_[v], &surfaceVisible_[std::size_t(v)]);
        if (best.size() < 4) return signHull(v);  // too few to span a hull: every point
        PointCloud chosen;
        chosen.reserve(best.size());
        for (int i : best) chosen.push_back(points_[std::size_t(i)]);
        // Nearly every chosen point is a vertex: culling would buy nothing.
        ViewHull hull(chosen, views_[v], signR_[v], true, false, nullptr, settings_.hull);
        for (int& i : hull.visible_) i = best[std::size_t(i)];
        return hull;
    }
    // A point visible at the sign radius is nearly always visible at the
    // (larger) surface radius too, so the surface hull's visible points are
    // the sign hull's likely vertices and usually its only input (exact
    // either way; see ViewHull).
    const bool nested = settings_.gammaSign <= settings_.gammaSurface;
    return ViewHull(points_, views_[v], signR_[v], true, true, nested ? &surfaceVisible_[v] : nullptr,
                    settings_.hull, &spatialOrder_);
}

std::vector<int> VisibilityModel::sweepOrder() const {
    // Fibonacci view v sits at height 1 - (2v + 1) / k: neighbours in index
    // look from nearly the same height. Stepping by the coprime nearest to
    // k / golden ratio^2 alternates between far heights.
    const int k = viewCount();
    int step = std::max(1, int(std::lround(0.381966 * k)));
    while (std::gcd(step, k) != 1) ++step;
    std::vector<int> order(k);
    for (int j = 0; j < k; ++j) order[j] = int((std::int64_t(j) * step) % k);
    return order;
}

const std::vector<ViewHull>& VisibilityModel::keptHulls() const {
    std::call_once(kept_->once, [this] {
        const int k = viewCount();
        const double budget = settings_.memoryBudget > 0
                                  ? settings_.memoryBudget
                                  : 0.5 * double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGESIZE));
        std::vector<std::optional<ViewHull>> built(k);
        std::atomic<std::size_t> held{0}, visibleSum{0};
        std::atomic<int> finished{0};
        std::atomic<bool> overBudget{false};
        // Isolated: a caller inside a parallel loop must not pick up, while it
        // waits here, another of its own tasks that would wait for this once.
        tbb::this_task_arena::isolate([&] {
            tbb::parallel_for(0, k, [&](int v) {
                if (overBudget) return;
                built[v].emplace(signHull(v));
                visibleSum += built[v]->visibleIndices().size();
                if (double(held += built[v]->memoryBytes()) > budget) overBudget = true;
                ++finished;
            });
        });
        if (overBudget) {
            const double perView = double(held) / std::max(1, int(finished));  // what all k would hold
            throw InputError("exact hidden point removal would hold about " + gib(perView * k) +
                             " of hulls (limit " + gib(budget) + "): about " +
                             std::to_string(visibleSum / std::max(1, int(finished))) + " of " +
                             std::to_string(points_.size()) +
                             " points are visible from each view, as on a noise-free sheet; "
                             "subsample the cloud, add noise, or use fewer views");
        }
        kept_->hulls.reserve(k);
        for (auto& h : built) kept_->hulls.push_back(std::move(*h));
    });
    return kept_->hulls;
}

int VisibilityModel::sign(const Vec3& x, int* hint) const {
    const std::vector<ViewHull>& hulls = keptHulls();
    const int k = int(hulls.size());
    const int first = hint && *hint >= 0 && *hint < k ? *hint : 0;
    for (int step = 0; step < k; ++step) {
        const int v = (first + step) % k;
        if (hulls[v].sees(x)) {
            if (hint) *hint = v;
            return 1;
        }
    }
    return -1;
}

}  // namespace cloudsdf
