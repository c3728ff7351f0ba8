#include "detail/winding_number.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace cloudsdf::detail {

namespace {
constexpr std::uint32_t kLeafSize = 8;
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
    nodes_.reserve(2 * point_.size() / kLeafSize + 2);
    expansions_.reserve(nodes_.capacity());
    nodes_.resize(1);
    expansions_.resize(1);
    order_.resize(point_.size());
    std::iota(order_.begin(), order_.end(), 0u);
    build(0, 0, std::uint32_t(point_.size()));
    // the points in tree order, gathered once (the build moves indices only)
    std::vector<Vec3> p(point_.size()), d(point_.size());
    for (std::size_t i = 0; i < order_.size(); ++i) {
        p[i] = point_[order_[i]];
        d[i] = dipole_[order_[i]];
    }
    point_.swap(p);
    dipole_.swap(d);
    order_ = {};
}

// Fills node n for the points order_[begin, end), then splits them at the
// median of the longest axis into two children (leaves of at most kLeafSize).
void WindingNumber::build(std::uint32_t n, std::uint32_t begin, std::uint32_t end) {
    auto point = [&](std::uint32_t i) -> const Vec3& { return point_[order_[i]]; };
    {
        Node& node = nodes_[n];
        Expansion& far = expansions_[n];
        node.begin = begin;
        node.end = end;
        double area = 0;
        Vec3 sum = Vec3::Zero();
        for (std::uint32_t i = begin; i < end; ++i) {
            const Vec3& dipole = dipole_[order_[i]];
            const double a = dipole.norm();
            sum += a * point(i);
            area += a;
            far.dipole += dipole;
        }
        node.centre = area > 0 ? Vec3(sum / area) : point(begin);
        double radius2 = 0;
        for (std::uint32_t i = begin; i < end; ++i) {
            const Vec3 offset = point(i) - node.centre;
            radius2 = std::max(radius2, offset.squaredNorm());
            far.moment += offset * dipole_[order_[i]].transpose();
        }
        node.farRadius2 = beta2_ * radius2;
        far.trace = far.moment.trace();
    }
    if (end - begin <= kLeafSize) return;
    Vec3 lo = point(begin), hi = lo;
    for (std::uint32_t i = begin; i < end; ++i) {
        lo = lo.cwiseMin(point(i));
        hi = hi.cwiseMax(point(i));
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    // a permutation of the node's positions by the axis (ties by position:
    // a fixed order), applied to the indices
    std::vector<std::uint32_t> byAxis(end - begin);
    std::iota(byAxis.begin(), byAxis.end(), begin);
    const std::uint32_t mid = (end - begin) / 2;
    std::nth_element(byAxis.begin(), byAxis.begin() + mid, byAxis.end(), [&](std::uint32_t a, std::uint32_t b) {
        return point(a)[axis] < point(b)[axis] || (point(a)[axis] == point(b)[axis] && a < b);
    });
    for (std::uint32_t& i : byAxis) i = order_[i];
    std::copy(byAxis.begin(), byAxis.end(), order_.begin() + begin);
    const std::uint32_t left = std::uint32_t(nodes_.size());
    nodes_.resize(left + 2);
    expansions_.resize(left + 2);
    nodes_[n].left = left;
    build(left, begin, begin + mid);
    build(left + 1, begin + mid, end);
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
