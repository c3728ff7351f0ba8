#pragma once
// Stage 2: normalization into the unit sphere, in DeepSDF's convention
// (its NormalizationParameters): normalized = (x + offset) * scale.
#include "cloudsdf/cloud.h"

namespace cloudsdf {

struct Normalization {
    Vec3 offset = Vec3::Zero();  ///< cloud units
    double scale = 1.0;          ///< normalized units per cloud unit

    Vec3 apply(const Vec3& x) const { return (x + offset) * scale; }
    Vec3 undo(const Vec3& n) const { return n / scale - offset; }
    PointCloud apply(const PointCloud& points) const;

    static Normalization identity() { return {}; }
};

/// offset = -(centre of the bounding box), scale = 1 / (largest distance of a
/// point from that centre), so that the cloud fits the unit sphere and
/// touches it (DeepSDF's choice of centre). `margin` >= 1 divides the scale:
/// the cloud then fills radius 1 / margin (DeepSDF's
/// ComputeNormalizationParameters uses 1.03, docs/method.md).
/// @throw InputError when all points coincide (nothing to scale).
Normalization fitUnitSphere(const PointCloud& points, double margin = 1.0);

/// Largest |p| over the cloud (0 for an empty cloud).
double maxNorm(const PointCloud& points);

}  // namespace cloudsdf
