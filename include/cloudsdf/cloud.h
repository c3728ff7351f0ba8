#pragma once
// The one plain point-cloud type the pipeline passes between stages. PCL,
// Qhull and OpenMesh types stay inside the units that use them.
#include <Eigen/Core>
#include <vector>

namespace cloudsdf {

using Vec3 = Eigen::Vector3d;

/// #P points, in whatever space the producing stage documents
/// (cloud units before normalization, unit-sphere units after).
using PointCloud = std::vector<Vec3>;

}  // namespace cloudsdf
