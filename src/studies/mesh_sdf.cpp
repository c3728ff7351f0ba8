#include "cloudsdf/mesh_sdf.h"

#include "cloudsdf/error.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cloudsdf {

// ---------------------------------------------------------------------------
// geometry kernels

namespace {

// Closest point on triangle abc to p (Ericson, RTCD 5.1.5): exact regions.
Vec3 closestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return a + v * ab;
    }
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        return a + w * ac;
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + w * (c - b);
    }
    const double denom = va + vb + vc;
    if (!(denom > 0)) {
        // Degenerate (collinear) triangle: nearest of the three edges.
        auto seg = [&](const Vec3& s, const Vec3& e) {
            const Vec3 d = e - s;
            const double l2 = d.squaredNorm();
            const double t = l2 > 0 ? std::clamp((p - s).dot(d) / l2, 0.0, 1.0) : 0.0;
            return Vec3(s + t * d);
        };
        Vec3 best = seg(a, b);
        for (const Vec3& q : {seg(b, c), seg(c, a)})
            if ((q - p).squaredNorm() < (best - p).squaredNorm()) best = q;
        return best;
    }
    const double v = vb / denom, w = vc / denom;
    return a + ab * v + ac * w;
}

// Signed solid angle of triangle abc seen from p (Van Oosterom & Strackee
// 1983); positive when p sees the triangle's back (p inside an outward mesh).
double solidAngle(const Vec3& p, const Vec3& a0, const Vec3& b0, const Vec3& c0) {
    const Vec3 a = a0 - p, b = b0 - p, c = c0 - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double det = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    return 2.0 * std::atan2(det, den);
}

struct Box {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
    void grow(const Vec3& p) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
    void grow(const Box& b) { lo = lo.cwiseMin(b.lo); hi = hi.cwiseMax(b.hi); }
    double squaredDistance(const Vec3& p) const {
        const Vec3 d = (lo - p).cwiseMax(p - hi).cwiseMax(Vec3::Zero());
        return d.squaredNorm();
    }
};

struct Node {
    Box box;
    int left = -1, right = -1;     // children (internal)
    int begin = 0, end = 0;        // triangle range in order_ (leaf)
    Vec3 centre = Vec3::Zero();    // area-weighted centroid (winding dipole)
    Vec3 areaNormal = Vec3::Zero();  // sum of area vectors (outward)
    double radius = 0;             // max |vertex - centre| over the node
    bool leaf() const { return left < 0; }
};

constexpr int kLeafSize = 8;

}  // namespace

struct MeshSdf::Impl {
    std::vector<Vec3> a, b, c;        // triangle corners, in tree order
    std::vector<Node> nodes;
    MeshTopology topology;
    double beta = 2.0;
    double orientation = 1.0;         // +1 outward, -1 when the mesh faces in

    int build(std::vector<int>& order, const std::vector<Vec3>& centroid,
              const std::vector<Vec3>& A, const std::vector<Vec3>& B,
              const std::vector<Vec3>& C, int begin, int end) {
        const int id = int(nodes.size());
        nodes.emplace_back();
        Box box, cbox;
        for (int i = begin; i < end; ++i) {
            const int t = order[i];
            box.grow(A[t]); box.grow(B[t]); box.grow(C[t]);
            cbox.grow(centroid[t]);
        }
        nodes[id].box = box;
        if (end - begin <= kLeafSize) {
            nodes[id].begin = begin;
            nodes[id].end = end;
            return id;
        }
        const Vec3 extent = cbox.hi - cbox.lo;
        int axis = 0;
        if (extent[1] > extent[axis]) axis = 1;
        if (extent[2] > extent[axis]) axis = 2;
        const int mid = (begin + end) / 2;
        std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                         [&](int l, int r) {
                             if (centroid[l][axis] != centroid[r][axis])
                                 return centroid[l][axis] < centroid[r][axis];
                             return l < r;
                         });
        const int left = build(order, centroid, A, B, C, begin, mid);
        const int right = build(order, centroid, A, B, C, mid, end);
        nodes[id].left = left;
        nodes[id].right = right;
        return id;
    }

    // Bottom-up dipole data: area vectors and centroids; the radius bounds
    // every corner of every triangle under the node.
    void finish(int id) {
        Node& n = nodes[id];
        if (n.leaf()) {
            double area = 0;
            Vec3 weighted = Vec3::Zero();
            for (int i = n.begin; i < n.end; ++i) {
                const Vec3 an = 0.5 * (b[i] - a[i]).cross(c[i] - a[i]);
                const double ar = an.norm();
                n.areaNormal += an;
                weighted += ar * (a[i] + b[i] + c[i]) / 3.0;
                area += ar;
            }
            n.centre = area > 0 ? Vec3(weighted / area) : Vec3(0.5 * (n.box.lo + n.box.hi));
            for (int i = n.begin; i < n.end; ++i)
                n.radius = std::max({n.radius, (a[i] - n.centre).norm(),
                                     (b[i] - n.centre).norm(), (c[i] - n.centre).norm()});
            n.radius = std::max(n.radius, 1e-300);
            return;
        }
        finish(n.left);
        finish(n.right);
        Node& m = nodes[id];
        const Node& l = nodes[m.left];
        const Node& r = nodes[m.right];
        m.areaNormal = l.areaNormal + r.areaNormal;
        // centre weighted by the (positive) area of each side
        const double wl = leafArea(m.left), wr = leafArea(m.right);
        m.centre = (wl + wr) > 0 ? Vec3((wl * l.centre + wr * r.centre) / (wl + wr))
                                 : Vec3(0.5 * (m.box.lo + m.box.hi));
        // a bound: child radius plus centre offset (cheap and safe)
        m.radius = std::max((l.centre - m.centre).norm() + l.radius,
                            (r.centre - m.centre).norm() + r.radius);
    }

    std::vector<double> areas;  // per node, total unsigned area
    double leafArea(int id) const { return areas[id]; }
    void computeAreas(int id) {
        Node& n = nodes[id];
        if (n.leaf()) {
            double s = 0;
            for (int i = n.begin; i < n.end; ++i)
                s += 0.5 * (b[i] - a[i]).cross(c[i] - a[i]).norm();
            areas[id] = s;
            return;
        }
        computeAreas(n.left);
        computeAreas(n.right);
        areas[id] = areas[n.left] + areas[n.right];
    }

    double distance2(const Vec3& x, Vec3* closest) const {
        double best = std::numeric_limits<double>::infinity();
        Vec3 bestPoint = Vec3::Zero();
        // depth-first, nearer child first, pruned by box distance: exact.
        struct Entry { int node; double d2; };
        Entry stack[128];
        int top = 0;
        stack[top++] = {0, nodes[0].box.squaredDistance(x)};
        while (top > 0) {
            const Entry e = stack[--top];
            if (e.d2 >= best) continue;
            const Node& n = nodes[e.node];
            if (n.leaf()) {
                for (int i = n.begin; i < n.end; ++i) {
                    const Vec3 q = closestOnTriangle(x, a[i], b[i], c[i]);
                    const double d2 = (q - x).squaredNorm();
                    if (d2 < best) { best = d2; bestPoint = q; }
                }
                continue;
            }
            const double dl = nodes[n.left].box.squaredDistance(x);
            const double dr = nodes[n.right].box.squaredDistance(x);
            if (dl < dr) {
                if (dr < best) stack[top++] = {n.right, dr};
                if (dl < best) stack[top++] = {n.left, dl};
            } else {
                if (dl < best) stack[top++] = {n.left, dl};
                if (dr < best) stack[top++] = {n.right, dr};
            }
        }
        if (closest) *closest = bestPoint;
        return best;
    }

    double winding(const Vec3& x) const {
        double omega = 0;
        int stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& n = nodes[stack[--top]];
            const Vec3 d = n.centre - x;
            const double dist = d.norm();
            if (dist > beta * n.radius) {
                // first-order (dipole) term of the far field
                omega += n.areaNormal.dot(d) / (dist * dist * dist);
                continue;
            }
            if (n.leaf()) {
                for (int i = n.begin; i < n.end; ++i) omega += solidAngle(x, a[i], b[i], c[i]);
                continue;
            }
            stack[top++] = n.left;
            stack[top++] = n.right;
        }
        return orientation * omega / (4.0 * M_PI);
    }
};

MeshSdf::MeshSdf(const TriangleMesh& mesh, double windingBeta) : impl_(std::make_unique<Impl>()) {
    if (!(windingBeta >= 1.0)) throw ValueError("winding-number beta must be >= 1");
    if (mesh.triangles.empty()) throw InputError("the mesh has no triangles");
    for (const Vec3& v : mesh.vertices)
        if (!v.allFinite()) throw InputError("the mesh has a non-finite vertex");
    const auto nv = std::int64_t(mesh.vertices.size());
    std::vector<Vec3> A, B, C, centroid;
    for (const auto& tri : mesh.triangles) {
        for (int k = 0; k < 3; ++k)
            if (tri[k] < 0 || tri[k] >= nv)
                throw InputError("a triangle refers to vertex " + std::to_string(tri[k]) +
                                 " of " + std::to_string(nv));
        const Vec3& a = mesh.vertices[tri[0]];
        const Vec3& b = mesh.vertices[tri[1]];
        const Vec3& c = mesh.vertices[tri[2]];
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
        A.push_back(a); B.push_back(b); C.push_back(c);
        centroid.push_back((a + b + c) / 3.0);
    }
    if (A.empty()) throw InputError("every triangle of the mesh is degenerate");
    impl_->beta = windingBeta;
    impl_->topology = checkTopology(mesh);
    std::vector<int> order(A.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = int(i);
    impl_->nodes.reserve(2 * A.size() / kLeafSize + 2);
    impl_->build(order, centroid, A, B, C, 0, int(order.size()));
    impl_->a.resize(order.size());
    impl_->b.resize(order.size());
    impl_->c.resize(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
        impl_->a[i] = A[order[i]];
        impl_->b[i] = B[order[i]];
        impl_->c[i] = C[order[i]];
    }
    impl_->areas.assign(impl_->nodes.size(), 0.0);
    impl_->computeAreas(0);
    impl_->finish(0);
    // Orientation from the enclosed volume (divergence theorem).
    double volume = 0;
    for (std::size_t i = 0; i < order.size(); ++i)
        volume += impl_->a[i].dot(impl_->b[i].cross(impl_->c[i])) / 6.0;
    impl_->orientation = volume < 0 ? -1.0 : 1.0;
}

MeshSdf::~MeshSdf() = default;
MeshSdf::MeshSdf(MeshSdf&&) noexcept = default;
MeshSdf& MeshSdf::operator=(MeshSdf&&) noexcept = default;

double MeshSdf::unsignedDistance(const Vec3& x, Vec3* closest) const {
    return std::sqrt(impl_->distance2(x, closest));
}

double MeshSdf::windingNumber(const Vec3& x) const { return impl_->winding(x); }

double MeshSdf::operator()(const Vec3& x) const {
    const double d = unsignedDistance(x);
    if (!isSigned()) return d;
    return inside(x) ? -d : d;
}

bool MeshSdf::isSigned() const { return impl_->topology.watertight(); }
const MeshTopology& MeshSdf::topology() const { return impl_->topology; }

}  // namespace cloudsdf
