#include "cloudsdf/views.h"

#include "cloudsdf/error.h"

#include <cmath>

namespace cloudsdf {

PointCloud fibonacciSphere(int count, double radius) {
    if (count < 1) throw ValueError("views must be at least 1 (got " + std::to_string(count) + ")");
    if (!(radius > 0)) throw ValueError("view radius must be positive");
    // Golden-angle spiral with points at the centres of equal-area bands.
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    PointCloud views;
    views.reserve(count);
    for (int i = 0; i < count; ++i) {
        const double z = 1.0 - (2.0 * i + 1.0) / count;
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        const double phi = golden * i;
        views.emplace_back(radius * r * std::cos(phi), radius * r * std::sin(phi), radius * z);
    }
    return views;
}

}  // namespace cloudsdf
