#include "detail/lower_hull.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace cloudsdf::detail {

namespace {

using i64 = std::int64_t;
using i128 = __int128;

// Coordinates are rounded to integers below 2^40, so that a 3x3 determinant
// of differences (41-bit factors, three per term, six terms) stays below
// 2^125 and is exact in 128 bits.
constexpr double kLevels = 1099511627775.0;  // 2^40 - 1
// ...but never finer than this fraction of the largest magnitude: a range
// that is only rounding noise (a sheet seen edge-on) must stay flat.
constexpr double kFinest = 1.0 / 1125899906842624.0;  // 2^-50

struct IPoint { i64 x, y, z; };

// Each predicate first evaluates its determinant in doubles: the
// differences of 40-bit integers are exact there, and when the result clears
// Shewchuk's error bound for that expression (Adaptive Precision Floating-
// Point Arithmetic, 1997: ccwerrboundA, o3derrboundA) its sign is right.
// Only near-degenerate cases pay for the 128-bit evaluation.
constexpr double kOrient2Bound = 3.4e-16, kOrient3Bound = 7.8e-16;

int orient2(const IPoint& a, const IPoint& b, const IPoint& c) {
    const i64 bx = b.x - a.x, by = b.y - a.y, cx = c.x - a.x, cy = c.y - a.y;
    const double l = double(bx) * double(cy), r = double(by) * double(cx);
    const double det = l - r, bound = kOrient2Bound * (std::abs(l) + std::abs(r));
    if (det > bound) return 1;
    if (-det > bound) return -1;
    const i128 d = i128(bx) * cy - i128(by) * cx;
    return (d > 0) - (d < 0);
}

// > 0: d lies above the plane through a, b, c (counter-clockwise in x, y),
// < 0 below, 0 on it: the sign of ((b - a) x (c - a)) . (d - a).
int orient3(const IPoint& a, const IPoint& b, const IPoint& c, const IPoint& d) {
    const i64 bx = b.x - a.x, by = b.y - a.y, bz = b.z - a.z;
    const i64 cx = c.x - a.x, cy = c.y - a.y, cz = c.z - a.z;
    const i64 dx = d.x - a.x, dy = d.y - a.y, dz = d.z - a.z;
    {
        const double p1 = double(by) * double(cz), p2 = double(bz) * double(cy);
        const double p3 = double(bz) * double(cx), p4 = double(bx) * double(cz);
        const double p5 = double(bx) * double(cy), p6 = double(by) * double(cx);
        const double det = (p1 - p2) * double(dx) + (p3 - p4) * double(dy) + (p5 - p6) * double(dz);
        const double bound = kOrient3Bound * ((std::abs(p1) + std::abs(p2)) * std::abs(double(dx)) +
                                              (std::abs(p3) + std::abs(p4)) * std::abs(double(dy)) +
                                              (std::abs(p5) + std::abs(p6)) * std::abs(double(dz)));
        if (det > bound) return 1;
        if (-det > bound) return -1;
    }
    const i128 m1 = i128(by) * cz - i128(bz) * cy;
    const i128 m2 = i128(bz) * cx - i128(bx) * cz;
    const i128 m3 = i128(bx) * cy - i128(by) * cx;
    const i128 det = m1 * dx + m2 * dy + m3 * dz;
    return (det > 0) - (det < 0);
}

std::uint64_t hilbertIndex(std::uint32_t x, std::uint32_t y) {
    constexpr std::uint32_t n = 1u << 16;
    std::uint64_t d = 0;
    for (std::uint32_t s = n / 2; s > 0; s /= 2) {
        const std::uint32_t rx = (x & s) ? 1 : 0, ry = (y & s) ? 1 : 0;
        d += std::uint64_t(s) * s * ((3 * rx) ^ ry);
        if (ry == 0) {
            if (rx == 1) { x = n - 1 - x; y = n - 1 - y; }
            std::swap(x, y);
        }
    }
    return d;
}

constexpr int kInfinite = -1;  // the vertex at infinity of the 2D triangulation
constexpr int kDead = -2;      // a freed triangle slot

enum class State : char { Untouched, Vertex, Hidden, OnHull, Duplicate };

// A triangle: vertices counter-clockwise, n[k] the neighbour across the edge
// opposite v[k]. An infinite triangle (a, b, inf) holds the 2D hull's edge
// a -> b with the outside on its left.
struct Tri { int v[3]; int n[3]; };

class Triangulation {
public:
    /// `expected`: points to be inserted (a triangulation of n points
    /// holds at most 2n triangles, the infinite ones counted)
    Triangulation(const std::vector<IPoint>& p, std::size_t expected) : p_(p), state_(p.size(), State::Untouched) {
        t_.reserve(2 * expected + 8);
        stack_.reserve(64);
    }

    bool start(int a, int b, int c) {
        if (orient2(p_[a], p_[b], p_[c]) < 0) std::swap(b, c);
        const int t0 = make(a, b, c);
        const int iab = make(b, a, kInfinite), ibc = make(c, b, kInfinite), ica = make(a, c, kInfinite);
        glue(t0, iab); glue(t0, ibc); glue(t0, ica);
        glue(iab, ibc); glue(ibc, ica); glue(ica, iab);
        state_[a] = state_[b] = state_[c] = State::Vertex;
        last_ = t0;
        return !failed_;
    }

    void insert(int pi) {
        int kind = 0;
        const int tr = locate(pi, kind);
        if (kind == kDegenerate) { failed_ = true; return; }
        if (kind == kInside) insertInside(pi, tr);
        else insertOutside(pi, tr);
        flip(pi);
    }

    /// A point left on the hull when it was met: still on it at the end?
    bool stillOnHull(int pi) {
        int kind = 0;
        const int tr = locate(pi, kind, /*allowOnEdge=*/true);
        if (tr < 0 || isInfinite(tr)) return kind != kDegenerate;  // cannot happen: the hull only grows
        const Tri& t = t_[tr];
        return orient3(p_[t.v[0]], p_[t.v[1]], p_[t.v[2]], p_[pi]) <= 0;
    }

    bool failed() const { return failed_; }
    State& state(int i) { return state_[i]; }
    const std::vector<Tri>& triangles() const { return t_; }

private:
    static constexpr int kInside = 0, kOutside = 1, kDegenerate = 2;

    int make(int a, int b, int c) {
        Tri t{{a, b, c}, {-1, -1, -1}};
        if (!free_.empty()) {
            const int i = free_.back();
            free_.pop_back();
            t_[i] = t;
            return i;
        }
        t_.push_back(t);
        return int(t_.size()) - 1;
    }
    void release(int i) {
        t_[i].v[0] = kDead;
        free_.push_back(i);
    }
    bool isInfinite(int i) const {
        const Tri& t = t_[i];
        return t.v[0] == kInfinite || t.v[1] == kInfinite || t.v[2] == kInfinite;
    }
    static int indexOf(const Tri& t, int v) {
        return t.v[0] == v ? 0 : t.v[1] == v ? 1 : t.v[2] == v ? 2 : -1;
    }
    // Links a and b across the edge they share (found by its vertices).
    void glue(int a, int b) {
        if (a < 0 || b < 0) { failed_ = true; return; }
        Tri& ta = t_[a];
        Tri& tb = t_[b];
        for (int ka = 0; ka < 3; ++ka) {
            const int u = ta.v[(ka + 1) % 3], w = ta.v[(ka + 2) % 3];
            for (int kb = 0; kb < 3; ++kb)
                if (tb.v[(kb + 1) % 3] == w && tb.v[(kb + 2) % 3] == u) {
                    ta.n[ka] = b;
                    tb.n[kb] = a;
                    return;
                }
        }
        failed_ = true;
    }

    // Visibility walk from the last triangle touched; the edge tried first
    // rotates so that the walk cannot cycle.
    int locate(int pi, int& kind, bool allowOnEdge = false) {
        int cur = last_;
        if (cur < 0 || t_[cur].v[0] == kDead) {
            cur = 0;
            while (t_[cur].v[0] == kDead) ++cur;
        }
        const IPoint& p = p_[pi];
        const std::size_t limit = 4 * t_.size() + 64;
        for (std::size_t step = 0; step < limit; ++step) {
            const Tri& t = t_[cur];
            const int inf = indexOf(t, kInfinite);
            if (inf >= 0) {
                const int a = t.v[(inf + 1) % 3], b = t.v[(inf + 2) % 3];
                if (orient2(p_[a], p_[b], p) > 0) { kind = kOutside; return cur; }
                cur = t.n[inf];
                continue;
            }
            rotate_ = (rotate_ + 1) % 3;
            bool moved = false;
            int zeros = 0;
            for (int j = 0; j < 3; ++j) {
                const int k = (rotate_ + j) % 3;
                const int o = orient2(p_[t.v[(k + 1) % 3]], p_[t.v[(k + 2) % 3]], p);
                if (o < 0) { cur = t.n[k]; moved = true; break; }
                if (o == 0) ++zeros;
            }
            if (!moved) {
                kind = zeros && !allowOnEdge ? kDegenerate : kInside;
                return cur;
            }
        }
        kind = kDegenerate;
        return -1;
    }

    void insertInside(int pi, int tr) {
        const Tri t = t_[tr];
        const int a = t.v[0], b = t.v[1], c = t.v[2];
        const int s = orient3(p_[a], p_[b], p_[c], p_[pi]);
        last_ = tr;
        if (s > 0) { state_[pi] = State::Hidden; return; }    // above: never on the hull
        if (s == 0) { state_[pi] = State::OnHull; return; }   // decided at the end
        const int t1 = make(b, c, pi), t2 = make(c, a, pi);
        t_[tr] = Tri{{a, b, pi}, {-1, -1, -1}};
        glue(tr, t.n[2]); glue(t1, t.n[0]); glue(t2, t.n[1]);
        glue(tr, t1); glue(t1, t2); glue(t2, tr);
        state_[pi] = State::Vertex;
        stack_.insert(stack_.end(), {tr, t1, t2});
    }

    // pi outside the 2D hull, beyond the edge of infinite triangle tr: it is
    // an extreme point, so a vertex. The hull edges it sees become triangles.
    void insertOutside(int pi, int tr) {
        const Tri t = t_[tr];
        const int inf = indexOf(t, kInfinite);
        const int a = t.v[(inf + 1) % 3], b = t.v[(inf + 2) % 3];
        const int across = t.n[inf], acrossB = t.n[(inf + 1) % 3], acrossA = t.n[(inf + 2) % 3];
        t_[tr] = Tri{{a, b, pi}, {-1, -1, -1}};
        int ib = make(pi, b, kInfinite);  // hull edge b -> pi seen from outside
        int ia = make(a, pi, kInfinite);  // hull edge pi -> a
        glue(tr, across); glue(tr, ib); glue(tr, ia);
        glue(ib, acrossB); glue(ia, acrossA); glue(ib, ia);
        state_[pi] = State::Vertex;
        stack_.push_back(tr);
        last_ = tr;
        // b side: while pi also sees the next hull edge (b, c), close it
        for (int guard = 0; !failed_ && guard < int(t_.size()); ++guard) {
            const int j = t_[ib].n[0];  // across (b, inf): the infinite triangle (b, c, inf)
            const Tri tj = t_[j];
            const int jinf = indexOf(tj, kInfinite);
            const int bb = tj.v[(jinf + 1) % 3], c = tj.v[(jinf + 2) % 3];
            if (jinf < 0 || bb != t_[ib].v[1]) { failed_ = true; return; }
            if (orient2(p_[bb], p_[c], p_[pi]) <= 0) break;
            const int fj = tj.n[jinf], k = tj.n[(jinf + 1) % 3];
            const int fp = t_[ib].n[2], x1 = t_[ib].n[1];
            t_[j] = Tri{{bb, c, pi}, {-1, -1, -1}};
            t_[ib] = Tri{{pi, c, kInfinite}, {-1, -1, -1}};
            glue(j, fj); glue(j, fp); glue(j, ib); glue(ib, k); glue(ib, x1);
            stack_.push_back(j);
        }
        // a side: while pi also sees the previous hull edge (d, a)
        for (int guard = 0; !failed_ && guard < int(t_.size()); ++guard) {
            const int k2 = t_[ia].n[1];  // across (inf, a): the infinite triangle (d, a, inf)
            const Tri tk = t_[k2];
            const int kinf = indexOf(tk, kInfinite);
            const int d = tk.v[(kinf + 1) % 3], aa = tk.v[(kinf + 2) % 3];
            if (kinf < 0 || aa != t_[ia].v[0]) { failed_ = true; return; }
            if (orient2(p_[d], p_[aa], p_[pi]) <= 0) break;
            const int fk = tk.n[kinf], l = tk.n[(kinf + 2) % 3];
            const int fq = t_[ia].n[2], x2 = t_[ia].n[0];
            t_[k2] = Tri{{d, aa, pi}, {-1, -1, -1}};
            t_[ia] = Tri{{d, pi, kInfinite}, {-1, -1, -1}};
            glue(k2, fk); glue(k2, fq); glue(k2, ia); glue(ia, l); glue(ia, x2);
            stack_.push_back(k2);
        }
    }

    // Lawson flips over the edges opposite pi until every one is locally
    // convex from below.
    void flip(int pi) {
        while (!stack_.empty() && !failed_) {
            const int ta = stack_.back();
            stack_.pop_back();
            const Tri A = t_[ta];
            if (A.v[0] == kDead || isInfinite(ta)) continue;
            const int k = indexOf(A, pi);
            if (k < 0) continue;
            const int tb = A.n[k];
            if (isInfinite(tb)) continue;  // a hull edge
            const Tri B = t_[tb];
            const int a = A.v[(k + 1) % 3], b = A.v[(k + 2) % 3];
            int kb = 0;
            while (kb < 3 && B.n[kb] != ta) ++kb;
            if (kb == 3) { failed_ = true; return; }
            const int q = B.v[kb];
            if (orient3(p_[a], p_[b], p_[pi], p_[q]) >= 0) continue;  // locally convex
            const int oa = orient2(p_[pi], p_[q], p_[a]), ob = orient2(p_[pi], p_[q], p_[b]);
            if (oa == 0 || ob == 0) { failed_ = true; return; }
            const int nAa = A.n[(k + 1) % 3], nAb = A.n[(k + 2) % 3];  // across (b, pi), (pi, a)
            const int ia = indexOf(B, a), ib = indexOf(B, b);
            const int nBa = B.n[ia], nBb = B.n[ib];                      // across (q, b), (a, q)
            if (oa != ob) {  // convex quad a, q, b, pi: 2-2 flip
                t_[ta] = Tri{{a, q, pi}, {-1, -1, -1}};
                t_[tb] = Tri{{q, b, pi}, {-1, -1, -1}};
                glue(ta, nBb); glue(ta, nAb); glue(tb, nBa); glue(tb, nAa); glue(ta, tb);
                stack_.push_back(ta);
                stack_.push_back(tb);
                last_ = ta;
                continue;
            }
            // Reflex at a (oa > 0: a inside triangle q, b, pi) or at b. With
            // three triangles round it, it lies above the triangle of the
            // other three (else the edge would be convex): a 3-1 flip drops it.
            const int r = oa > 0 ? a : b;
            const int t3 = oa > 0 ? nAb : nAa;
            if (t3 != (oa > 0 ? nBb : nBa) || t3 < 0 || isInfinite(t3)) continue;
            const Tri C = t_[t3];
            const int outer3 = C.n[indexOf(C, r)];
            if (oa > 0) {
                t_[ta] = Tri{{q, b, pi}, {-1, -1, -1}};
                glue(ta, nBa); glue(ta, nAa); glue(ta, outer3);
            } else {
                t_[ta] = Tri{{a, q, pi}, {-1, -1, -1}};
                glue(ta, nBb); glue(ta, nAb); glue(ta, outer3);
            }
            release(tb);
            release(t3);
            state_[r] = State::Hidden;
            stack_.push_back(ta);
            last_ = ta;
        }
    }

    const std::vector<IPoint>& p_;
    std::vector<State> state_;
    std::vector<Tri> t_;
    std::vector<int> free_;
    std::vector<int> stack_;
    int last_ = -1;
    int rotate_ = 0;
    bool failed_ = false;
};

// Rounds each axis onto at most 2^40 levels (x and y on one scale, so a
// thin range is not stretched).
std::vector<IPoint> toIntegers(const std::vector<std::array<double, 3>>& pts) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (const auto& p : pts)
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
    auto quantum = [&](double range, double magnitude) {
        return std::max({range / kLevels, magnitude * kFinest, 1e-300});
    };
    const double qxy = quantum(std::max(hi[0] - lo[0], hi[1] - lo[1]),
                               std::max({std::abs(lo[0]), std::abs(hi[0]), std::abs(lo[1]), std::abs(hi[1])}));
    const double qz = quantum(hi[2] - lo[2], std::max(std::abs(lo[2]), std::abs(hi[2])));
    std::vector<IPoint> out(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i)
        out[i] = IPoint{std::llround((pts[i][0] - lo[0]) / qxy), std::llround((pts[i][1] - lo[1]) / qxy),
                        std::llround((pts[i][2] - lo[2]) / qz)};
    return out;
}

}  // namespace

LowerHull lowerHull(const std::vector<std::array<double, 3>>& points, bool wantTriangles) {
    LowerHull result;
    const int n = int(points.size());
    for (const auto& p : points)
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
            result.failed = true;
            return result;
        }
    const std::vector<IPoint> q = toIntegers(points);

    // Hilbert order (short walks), then x, y, z, index: points with the
    // same (x, y) end up together, the lowest first.
    // (The keys sorted beside their indices: the comparisons read memory in
    // order, not key[a] at random.)
    struct Keyed {
        std::uint64_t key;
        int index;
    };
    std::vector<Keyed> keyed(n);
    const i64 shift = 24;  // 40-bit coordinates -> 16-bit Hilbert cells
    for (int i = 0; i < n; ++i)
        keyed[i] = Keyed{hilbertIndex(std::uint32_t(q[i].x >> shift), std::uint32_t(q[i].y >> shift)), i};
    std::sort(keyed.begin(), keyed.end(), [&](const Keyed& ka, const Keyed& kb) {
        if (ka.key != kb.key) return ka.key < kb.key;
        const int a = ka.index, b = kb.index;
        if (q[a].x != q[b].x) return q[a].x < q[b].x;
        if (q[a].y != q[b].y) return q[a].y < q[b].y;
        if (q[a].z != q[b].z) return q[a].z < q[b].z;
        return a < b;
    });
    std::vector<int> order(n);
    for (int k = 0; k < n; ++k) order[k] = keyed[k].index;
    // One representative per (x, y): the rest lie above it or on it.
    std::vector<int> reps, sameAs(n, -1);
    reps.reserve(n);
    for (int k = 0; k < n; ++k) {
        const int i = order[k];
        if (!reps.empty()) {
            const int r = reps.back();
            if (q[r].x == q[i].x && q[r].y == q[i].y) { sameAs[i] = r; continue; }
        }
        reps.push_back(i);
    }

    // A first triangle: two points, and the first not on their line.
    int third = -1;
    if (reps.size() >= 3)
        for (std::size_t k = 2; k < reps.size(); ++k)
            if (orient2(q[reps[0]], q[reps[1]], q[reps[k]]) != 0) { third = int(k); break; }
    if (third < 0) {
        result.flat = true;
        return result;
    }
    Triangulation tri(q, reps.size());
    if (!tri.start(reps[0], reps[1], reps[third])) { result.failed = true; return result; }
    for (std::size_t k = 2; k < reps.size() && !tri.failed(); ++k)
        if (int(k) != third) tri.insert(reps[k]);
    if (tri.failed()) { result.failed = true; return result; }

    std::vector<char> onHull(n, 0);
    for (int i : reps) {
        State& s = tri.state(i);
        if (s == State::OnHull) s = tri.stillOnHull(i) ? State::Vertex : State::Hidden;
        onHull[i] = s == State::Vertex;
    }
    for (int i = 0; i < n; ++i)
        if (sameAs[i] >= 0) onHull[i] = onHull[sameAs[i]] && q[i].z == q[sameAs[i]].z;
    for (int i = 0; i < n; ++i)
        if (onHull[i]) result.vertices.push_back(i);
    if (!wantTriangles) return result;

    const auto& t = tri.triangles();
    std::vector<int> outIndex(t.size(), -1);
    for (std::size_t i = 0; i < t.size(); ++i) {
        const Tri& x = t[i];
        if (x.v[0] == kDead || x.v[0] == kInfinite || x.v[1] == kInfinite || x.v[2] == kInfinite) continue;
        outIndex[i] = int(result.triangles.size());
        result.triangles.push_back({x.v[0], x.v[1], x.v[2]});
    }
    for (std::size_t i = 0; i < t.size(); ++i) {
        const Tri& x = t[i];
        if (x.v[0] == kDead) continue;
        for (int k = 0; k < 3; ++k)
            if (x.v[k] == kInfinite) {
                result.boundary.push_back({x.v[(k + 1) % 3], x.v[(k + 2) % 3]});
                result.boundaryTriangle.push_back(outIndex[x.n[k]]);
            }
    }
    return result;
}

}  // namespace cloudsdf::detail
