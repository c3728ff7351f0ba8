#include "detail/winding_number.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_invoke.h>

namespace cloudsdf::detail {

namespace {
constexpr std::uint32_t kLeafSize = 8;
constexpr std::uint32_t kParallelPoints = 4096;  // smaller subtrees: one task
constexpr double kInvFourPi = 0.25 / M_PI;
}  // namespace

WindingNumber::WindingNumber(const PointCloud& points, const std::vector<Vec3>& normals,
                             const std::vector<double>& areas, double beta)
    : beta2_(beta * beta) {
    for (std::size_t i = 0; i < points.size(); ++i)
        if (areas[i] > 0) {
            point_.push_back(points[i]);
            dipole_.push_back(areas[i] * normals[i]);
        }
    if (point_.empty()) return;
    const std::uint32_t n = std::uint32_t(point_.size());
    nodes_.resize(subtreeNodes(n));
    expansions_.resize(nodes_.size());
    strength_.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) strength_[i] = dipole_[i].norm();
    build(0, 0, n, 1);  // leaves point_ and dipole_ in tree order
    strength_ = {};
}

// How many nodes the tree of `count` points has: build() splits at the
// median, so the shape depends on the count alone.
std::uint32_t WindingNumber::subtreeNodes(std::uint32_t count) {
    if (count <= kLeafSize) return 1;
    return 1 + subtreeNodes(count / 2) + subtreeNodes(count - count / 2);
}

// Fills node n for the points [begin, end) of point_, then reorders them by
// the median of the longest axis into two children (leaves of at most
// kLeafSize) at `next` and next + 1, their descendants after them (the left
// child's first). The points move with their dipoles, so each node sums a
// contiguous run. Every node's place follows from the counts, so large
// subtrees are built in parallel into the layout of one thread's
// depth-first build: the same tree, the same sums.
void WindingNumber::build(std::uint32_t n, std::uint32_t begin, std::uint32_t end, std::uint32_t next) {
    {
        double area = 0;
        Vec3 sum = Vec3::Zero(), dipole = Vec3::Zero();
        for (std::uint32_t i = begin; i < end; ++i) {
            const double a = strength_[i];
            sum += a * point_[i];
            area += a;
            dipole += dipole_[i];
        }
        const Vec3 centre = area > 0 ? Vec3(sum / area) : point_[begin];
        double radius2 = 0;
        Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();
        for (std::uint32_t i = begin; i < end; ++i) {
            const Vec3 offset = point_[i] - centre;
            radius2 = std::max(radius2, offset.squaredNorm());
            moment += offset * dipole_[i].transpose();
        }
        Node& node = nodes_[n];
        node.begin = begin;
        node.end = end;
        node.centre = centre;
        node.farRadius2 = beta2_ * radius2;
        Expansion& far = expansions_[n];
        far.dipole = dipole;
        far.moment = moment;
        far.trace = moment.trace();
    }
    if (end - begin <= kLeafSize) return;
    Vec3 lo = point_[begin], hi = lo;
    for (std::uint32_t i = begin; i < end; ++i) {
        lo = lo.cwiseMin(point_[i]);
        hi = hi.cwiseMax(point_[i]);
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    // the node's points split at the median by the axis (ties by position:
    // a fixed order), then moved into that order with their dipoles
    struct Keyed {
        double key;
        std::uint32_t at;
    };
    const std::uint32_t count = end - begin, mid = count / 2;
    std::vector<Keyed> byAxis(count);
    for (std::uint32_t i = begin; i < end; ++i) byAxis[i - begin] = {point_[i][axis], i};
    std::nth_element(byAxis.begin(), byAxis.begin() + mid, byAxis.end(), [](const Keyed& a, const Keyed& b) {
        return a.key < b.key || (a.key == b.key && a.at < b.at);
    });
    {
        std::vector<Vec3> p(count), d(count);
        std::vector<double> a(count);
        for (std::uint32_t k = 0; k < count; ++k) {
            p[k] = point_[byAxis[k].at];
            d[k] = dipole_[byAxis[k].at];
            a[k] = strength_[byAxis[k].at];
        }
        std::copy(p.begin(), p.end(), point_.begin() + begin);
        std::copy(d.begin(), d.end(), dipole_.begin() + begin);
        std::copy(a.begin(), a.end(), strength_.begin() + begin);
    }
    const std::uint32_t left = next;
    nodes_[n].left = left;
    const std::uint32_t rightNext = left + 2 + (subtreeNodes(mid) - 1);
    auto buildLeft = [&] { build(left, begin, begin + mid, left + 2); };
    auto buildRight = [&] { build(left + 1, begin + mid, end, rightNext); };
    if (count >= kParallelPoints) {
        tbb::parallel_invoke(buildLeft, buildRight);
    } else {
        buildLeft();
        buildRight();
    }
}

double WindingNumber::operator()(const Vec3& q) const {
    if (nodes_.empty()) return 0;
    double w = 0;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const std::uint32_t n = stack[--top];
        const Node& node = nodes_[n];
        const Vec3 d = node.centre - q;
        const double r2 = d.squaredNorm();
        if (r2 > node.farRadius2) {  // far: the node's expansion about its centre
            const Expansion& far = expansions_[n];
            const double r3 = r2 * std::sqrt(r2);
            w += far.dipole.dot(d) / r3;
            w += (far.trace - 3.0 * d.dot(far.moment * d) / r2) / r3;
            continue;
        }
        if (node.left == 0) {
            for (std::uint32_t i = node.begin; i < node.end; ++i) {
                const Vec3 e = point_[i] - q;
                const double s2 = e.squaredNorm();
                if (s2 > 0) w += dipole_[i].dot(e) / (s2 * std::sqrt(s2));
            }
            continue;
        }
        stack[top++] = node.left + 1;
        stack[top++] = node.left;
    }
    return w * kInvFourPi;
}

}  // namespace cloudsdf::detail
