#include "cloudsdf/normalize.h"

#include "cloudsdf/error.h"

#include <algorithm>
#include <cmath>

namespace cloudsdf {

PointCloud Normalization::apply(const PointCloud& points) const {
    PointCloud out;
    out.reserve(points.size());
    for (const Vec3& p : points) out.push_back(apply(p));
    return out;
}

Normalization fitUnitSphere(const PointCloud& points, double margin) {
    if (points.empty()) throw InputError("cannot normalize an empty cloud");
    Vec3 lo = points.front(), hi = points.front();
    for (const Vec3& p : points) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Vec3 centre = 0.5 * (lo + hi);
    double radius = 0;
    for (const Vec3& p : points) radius = std::max(radius, (p - centre).norm());
    // A cloud whose extent is lost in rounding has no shape to scale.
    const double extent = std::max(hi.cwiseAbs().maxCoeff(), lo.cwiseAbs().maxCoeff());
    if (!(radius > 1e-12 * std::max(1.0, extent)))
        throw InputError("all points coincide: nothing to normalize");
    Normalization n;
    n.offset = -centre;
    n.scale = 1.0 / (radius * margin);
    return n;
}

double maxNorm(const PointCloud& points) {
    double r = 0;
    for (const Vec3& p : points) r = std::max(r, p.norm());
    return r;
}

}  // namespace cloudsdf
