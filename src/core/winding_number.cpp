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
    nodes_.resize(1);
    build(0, 0, std::uint32_t(point_.size()));
}

// Fills node n for the points [begin, end), then splits them at the median
// of the longest axis into two children (leaves of at most kLeafSize).
void WindingNumber::build(std::uint32_t n, std::uint32_t begin, std::uint32_t end) {
    {
        Node& node = nodes_[n];
        node.begin = begin;
        node.end = end;
        double area = 0;
        Vec3 sum = Vec3::Zero();
        for (std::uint32_t i = begin; i < end; ++i) {
            const double a = dipole_[i].norm();
            sum += a * point_[i];
            area += a;
            node.dipole += dipole_[i];
        }
        node.centre = area > 0 ? Vec3(sum / area) : point_[begin];
        for (std::uint32_t i = begin; i < end; ++i)
            node.radius2 = std::max(node.radius2, (point_[i] - node.centre).squaredNorm());
    }
    if (end - begin <= kLeafSize) return;
    Vec3 lo = point_[begin], hi = lo;
    for (std::uint32_t i = begin; i < end; ++i) {
        lo = lo.cwiseMin(point_[i]);
        hi = hi.cwiseMax(point_[i]);
    }
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    // a permutation by the axis (ties by index: a fixed order), applied to
    // both arrays
    std::vector<std::uint32_t> order(end - begin);
    std::iota(order.begin(), order.end(), begin);
    const std::uint32_t mid = (end - begin) / 2;
    std::nth_element(order.begin(), order.begin() + mid, order.end(), [&](std::uint32_t a, std::uint32_t b) {
        return point_[a][axis] < point_[b][axis] || (point_[a][axis] == point_[b][axis] && a < b);
    });
    std::vector<Vec3> p(order.size()), d(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
        p[i] = point_[order[i]];
        d[i] = dipole_[order[i]];
    }
    std::copy(p.begin(), p.end(), point_.begin() + begin);
    std::copy(d.begin(), d.end(), dipole_.begin() + begin);
    const std::uint32_t left = std::uint32_t(nodes_.size());
    nodes_.resize(left + 2);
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
        const Node& node = nodes_[stack[--top]];
        const Vec3 d = node.centre - q;
        const double r2 = d.squaredNorm();
        if (r2 > beta2_ * node.radius2) {  // far: the node's dipole
            w += node.dipole.dot(d) / (r2 * std::sqrt(r2));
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
