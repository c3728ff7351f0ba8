#pragma once
// Stage 3: the k viewpoints of the method, spread on a sphere (METHOD.md, 3).
#include "cloudsdf/cloud.h"

namespace cloudsdf {

/// `count` points of a Fibonacci sphere of `radius` around the origin
/// (normalized units). Deterministic; nearly uniform by area.
/// @throw ValueError count < 1 or radius <= 0
PointCloud fibonacciSphere(int count, double radius = 2.0);

}  // namespace cloudsdf
