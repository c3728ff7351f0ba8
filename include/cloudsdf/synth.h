#pragma once
// Synthetic shapes with known truth: point clouds sampled the way a scanner
// sees a surface (uniformly by area, optional Gaussian noise), their exact
// areas and volumes, and -- where one exists -- their distance function, from
// which an ideal eps-model volume f = d(x) - eps (eq. (1) with exact
// visibility and a continuous surface) is built for tests.
//
//     auto plant = makePlant(PlantSettings{});          // cloud units
//     PointCloud cloud = plant->sample(ScanSettings{}); // 1e5 points per unit area
//     ShapeTruth truth = plant->truth();                  // truth.leafArea, ...
//     writeTruth("plant.json", truth, ScanSettings{}, cloud.size());
//
// Units: every length is in the shape's own ("cloud") units. The default
// sizes fit the cube [-1,1]^3, so that cloud units and normalized units are
// close (the plant normalizes with a scale of about 1.15).
#include "cloudsdf/cloud.h"
#include "cloudsdf/mesh.h"
#include "cloudsdf/normalize.h"
#include "cloudsdf/volume.h"

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cloudsdf {

/// How a synthetic scan samples a shape's surface.
struct ScanSettings {
    double density = 1e5;     ///< points per unit area of surface, cloud units {1e5}; > 0
    double noise = 0.0;       ///< std. dev. of isotropic Gaussian noise, cloud units {0}; >= 0
    std::uint64_t seed = 0;   ///< same seed and settings, same points on every platform {0}
};

/// What is known exactly about a shape (cloud units).
struct ShapeTruth {
    std::string shape;              ///< "sphere", "torus", "disk", "box", "plant"
    double area = 0;                ///< surface area; a sheet counts one side
    double volume = 0;              ///< enclosed volume; 0 for sheets and the plant's leaves
    bool closed = true;             ///< false for sheets (disk) and for the plant
    /// Plant only: the one-sided area of each leaf (a ribbon, integrated by
    /// Gauss-Legendre quadrature to ~1e-12 relative), their sum, and the
    /// stalk's area (lateral surface and both caps) and volume.
    std::vector<double> leafAreas;
    double leafArea = 0;
    double stalkArea = 0;
    double stalkVolume = 0;
    double stalkRadius = 0;
};

/// A synthetic shape: its points, its truth, its distance function.
class Shape {
public:
    virtual ~Shape() = default;
    virtual ShapeTruth truth() const = 0;
    /// Points on the surface, uniformly distributed by area, round(density *
    /// area) of them per part, plus noise; a sheet is sampled once (both of
    /// its sides are the same points). Deterministic in `settings.seed`.
    /// @throw ValueError density <= 0 or noise < 0, or more than 5e7 points
    virtual PointCloud sample(const ScanSettings& settings) const = 0;
    /// Signed distance (inside negative) for closed shapes, unsigned distance
    /// for sheets, cloud units. The plant's is exact for the stalk and the
    /// distance to a fine triangulation of the leaves (sheetMesh(); its
    /// deviation from the ribbons is below 1e-5) elsewhere.
    virtual double distance(const Vec3& x) const = 0;
    /// The parts that distanceVolume meshes with OpenVDB instead of calling
    /// distance() per voxel: a triangulation of the sheets (empty by
    /// default), and the distance to everything else (default: distance()).
    virtual TriangleMesh sheetMesh() const { return {}; }
    virtual double solidDistance(const Vec3& x) const { return distance(x); }
    /// Axis-aligned bounds of the surface, cloud units.
    virtual std::pair<Vec3, Vec3> bounds() const = 0;
};

/// @throw ValueError for non-positive or inconsistent sizes (all makers)
std::unique_ptr<Shape> makeSphere(double radius = 0.8);
/// Ring around z: major radius R (centre to tube centre), minor radius r < R.
std::unique_ptr<Shape> makeTorus(double majorRadius = 0.6, double minorRadius = 0.2);
/// Flat disk of zero thickness in the plane z = 0.
std::unique_ptr<Shape> makeDisk(double radius = 0.8);
/// Axis-aligned box centred at the origin.
std::unique_ptr<Shape> makeBox(const Vec3& halfExtents = Vec3(0.6, 0.4, 0.3));

/// A corn-like plant: a vertical stalk (closed cylinder, z from -height/2 to
/// +height/2) and `leaves` ribbon leaves, alternating sides up the stalk.
/// Leaf k leaves the stalk surface at height z_k, rising at an angle and
/// arching down along a circular arc (curvature `leafCurvature` / length),
/// twisting about its midrib by up to `twist`, with width
///     w(u) = leafWidth * (1 - u) (a + u) / ((1 + a) / 2)^2,  u = s / length,
/// a = `baseFraction`-derived, widest near the middle and pointed at the tip.
/// Sizes and angles get a seeded jitter of up to `jitter` (relative) so that
/// different seeds give different plants; the truth follows the geometry.
struct PlantSettings {
    int leaves = 8;               ///< 1 .. 24 {8}
    double height = 1.6;          ///< stalk length {1.6}
    double stalkRadius = 0.035;   ///< {0.035}: 1.75 eps after normalization (scale ~1.006)
    double leafLength = 0.7;      ///< lowest leaves; upper leaves get shorter {0.7}
    double leafWidth = 0.09;      ///< maximum width {0.09}
    double baseFraction = 0.2;    ///< width at the stalk / maximum width {0.2}; 0 .. 0.9
    double leafCurvature = 1.8;   ///< total turn of the midrib, radians {1.8}
    double twist = 0.6;           ///< total twist about the midrib, radians {0.6}
    double jitter = 0.1;          ///< relative random variation {0.1}; 0 .. 0.3
    std::uint64_t seed = 0;       ///< geometry seed {0}
};
std::unique_ptr<Shape> makePlant(const PlantSettings& settings = {});

/// By name: "sphere", "torus", "disk", "box" with default sizes, "plant" with
/// PlantSettings{}. @throw ValueError unknown name
std::unique_ptr<Shape> makeShape(const std::string& name);

/// The ideal eps-model of a shape as a cloudsdf volume, in the volume
/// convention of volume.h (voxel 2/resolution, centres at (i+0.5)*voxel,
/// band `band`, sign by flood fill): f(n) = scale * d(n / scale - offset) - eps
/// for n in normalized units, d = shape.distance in cloud units. info gets
/// eps, offset, scale, resolution, voxel size and band; no surface points.
/// `settings.band` <= 0 selects 2 eps + 4 voxels (enough for measuring; a
/// DeepSDF-sized band is 0.1 + eps + 2 voxels).
/// @throw ValueError resolution outside 8..4096, eps <= 0; Interrupted
SdfVolume distanceVolume(const Shape& shape, double eps, const VolumeSettings& settings,
                         const Normalization& normalization = Normalization::identity(),
                         openvdb::util::NullInterrupter* interrupter = nullptr);

/// Write the truth as JSON (atomically): {"shape", "area", "volume",
/// "closed", "points", "density", "noise", "seed", and for the plant
/// "leaf_areas", "leaf_area", "stalk_area", "stalk_volume", "stalk_radius",
/// "leaves"}; all lengths in cloud units. @throw IoError
void writeTruth(const std::string& path, const ShapeTruth& truth, const ScanSettings& sampling,
                std::size_t points);

}  // namespace cloudsdf
