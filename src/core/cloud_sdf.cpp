#include "cloudsdf/cloud_sdf.h"

#include "cloudsdf/error.h"

#include <algorithm>
#include <cmath>

namespace cloudsdf {

SignMode parseSignMode(const std::string& name) {
    if (name == "hpr") return SignMode::Hpr;
    if (name == "solid") return SignMode::Solid;
    throw ValueError("unknown sign '" + name + "' (expected hpr or solid)");
}

const char* signModeName(SignMode mode) { return mode == SignMode::Solid ? "solid" : "hpr"; }

namespace {

void validate(const SdfSettings& s) {
    if (!(s.eps >= 0 && s.eps <= 0.5)) throw ValueError("eps must be in 0..0.5 (normalized units)");
    if (!(s.queryMargin >= 0)) throw ValueError("query margin must be >= 0");
    if (!(s.margin >= 1.0 && s.margin <= 2.0))
        throw ValueError("normalization margin must be in 1..2 (DeepSDF: 1.03)");
    if (!(s.visibility.viewRadius > 1.0 && s.visibility.viewRadius <= 100))
        throw ValueError("view radius must be in (1, 100]");
}

PointCloud prepare(const PointCloud& raw, const SdfSettings& s, CloudCounts& counts,
                   Normalization& normalization, openvdb::util::NullInterrupter* interrupter) {
    counts.pointsIn = raw.size();
    for (const Vec3& p : raw)
        if (!p.allFinite()) throw InputError("cloud has non-finite coordinates");
    if (raw.empty()) throw InputError("cloud has no points");
    if (interrupter) interrupter->start("Outlier removal");
    PointCloud kept = s.filter ? removeStatisticalOutliers(raw, s.filterSettings) : raw;
    if (interrupter) interrupter->end();
    counts.pointsFiltered = kept.size();
    if (kept.size() < 4)
        throw InputError("cloud has " + std::to_string(kept.size()) +
                         " points after filtering; at least 4 are needed");
    normalization = s.normalize ? fitUnitSphere(kept, s.margin) : Normalization::identity();
    if (s.normalize) return normalization.apply(kept);
    if (!(maxNorm(kept) > 0)) throw InputError("all points coincide at the origin");
    return kept;
}

}  // namespace

CloudSdf::CloudSdf(const PointCloud& raw, const SdfSettings& settings,
                   openvdb::util::NullInterrupter* interrupter)
    : settings_((validate(settings), settings)),
      points_(prepare(raw, settings_, counts_, normalization_, interrupter)),
      visibility_(std::make_unique<VisibilityModel>(
          points_, settings_.visibility,
          std::max(std::sqrt(3.0) * (1 + 1e-9), maxNorm(points_) + settings_.queryMargin),
          interrupter)),
      distance_([this, interrupter] {
          if (interrupter) interrupter->start("Distance index");
          PointCloud surface;
          surface.reserve(visibility_->surfaceIndices().size());
          for (int i : visibility_->surfaceIndices()) surface.push_back(points_[i]);
          if (surface.empty()) throw InputError("no surface points");
          SurfaceDistance index(surface, settings_.distance, settings_.plane);
          if (interrupter) interrupter->end();
          return index;
      }()) {
    counts_.surfacePoints = distance_.points().size();
    if (settings_.distance == DistanceMode::Plane)
        for (double s : distance_.plane().spacing()) slack_ = std::max(slack_, s);
}

}  // namespace cloudsdf
