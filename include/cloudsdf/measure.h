#pragma once
// Stage 8: area and volume of the eps-corrected model, and the one-sided
// area of its thin parts (leaves) -- METHOD.md, "Measuring leaf area
// through eps"; method and error in docs/area.md.
//
//     SdfVolume v = readVolume("plant.vdb", true);  // with its cloud
//     AreaMeasure m = measureVolume(v);
//     double leaf = m.cloudArea(m.total.leafArea);   // cloud units^2
//
// The model f = vis * dist - eps of a sheet is a slab of half-thickness eps
// around it; of a solid, the solid inflated by eps. Where only a sheet lies
// beneath the surface, f never drops below -eps (dist >= 0, vis = +1);
// inside a solid it does (vis = -1). So each surface vertex is classified
// by the minimum of f along its inward normal, over (1.5 + thickDepth) eps
// + 2 voxels: thick below -(1 + thickDepth) eps, thin otherwise.
//
// One-sided leaf area of the thin parts, three estimators:
//  - Points (default): a sheet sampled with areal density rho holds rho A
//    points wherever noise moved them, so A = sum over the cloud's points on
//    thin parts of 1 / rho, with rho measured in disks that lie wholly on a
//    leaf (away from its edge points and from thick parts) and carried to
//    the points near the edges. Needs the cloud, which convert stores in the
//    volume; src/detail/point_area.h.
//  - Medial: move every thin vertex v by eps (+ f(v)) against its normal,
//    onto the sheet (the surface is the eps-offset of the sheet, so that is
//    the sheet point nearest v); the slab's two sides then both cover the
//    sheet, its rounded rim collapses onto the sheet's boundary:
//        A = 1/2 sum over thin triangles of  n_T . (vector area of T moved).
//    It ends a leaf at its outermost points: inside the true edge on a clean
//    scan, outside it by a couple of sigma on a noisy one.
//  - Steiner: A = V_thin / eps - S_thin / 2 (METHOD.md), with V_thin the
//    volume between the thin triangles and their moved copies.
#include "cloudsdf/settings.h"
#include "cloudsdf/mesh.h"

#include <openvdb/util/NullInterrupter.h>

#include <algorithm>
#include <cmath>

#include <cstddef>
#include <vector>

namespace cloudsdf {

struct SdfVolume;

/// The measures of one part of the model (everything, or one connected
/// component); units as stated by the AreaMeasure that holds it.
struct PartMeasure {
    double area = 0;         ///< S: area of the eps-model's surface
    double volume = 0;       ///< V: volume it encloses
    double thinArea = 0;     ///< S over thin surface (leaves)
    double thickArea = 0;    ///< S over thick surface (stalk): area - thinArea
    /// The thick surface deflated by eps (Steiner: S - 2 eps M + eps^2 K from
    /// the mesh's curvature): the scanned surface of the thick parts.
    double thickAreaCore = 0;
    double thinVolume = 0;   ///< volume between thin surface and the sheet (Steiner's V_thin)
    double leafArea = 0;     ///< one-sided area of the thin parts, by the chosen method
    double leafAreaMedial = 0;   ///< with AreaMeasure::hasMedial only
    double leafAreaSteiner = 0;
    double leafAreaPoints = 0;  ///< computed with LeafAreaMethod::Points only
    std::size_t triangles = 0;
    std::size_t thinTriangles = 0;
    Vec3 boundsMin = Vec3::Zero(), boundsMax = Vec3::Zero();
};

struct AreaMeasure {
    /// Normalization of the measured volume: normalized = (x + offset) * scale.
    double scale = 1.0;
    /// eps in normalized units; 0 when measuring a mesh (no eps, no thin/thick split).
    double eps = 0.0;
    bool hasThickness = false;     ///< thin/thick split and leaf area available
    /// The estimator PartMeasure::leafArea holds: the one asked for, except
    /// Points on a volume that stores no cloud, or whose thin parts are all
    /// too narrow to measure the density in (then Medial).
    LeafAreaMethod leafMethod = LeafAreaMethod::Points;
    /// Whether leafAreaMedial and sheetSpread were computed: the medial
    /// estimator was used, or MeasureSettings::compareEstimators.
    bool hasMedial = false;
    /// Mean std. dev., across the sheet, of the thin surface moved onto it
    /// (normalized units): ~0 for a clean sheet, grows with the scan's noise.
    double sheetSpread = 0;
    /// The points leaf area: thin points counted, of which interior (density
    /// measured there), and their mean density (points per normalized unit area).
    std::size_t pointsCounted = 0, pointsInterior = 0;
    double pointDensity = 0;
    double pointNoise = 0;  ///< median spread of the thin points across their sheet
    /// The points leaf area's relative sampling error (one standard
    /// deviation): the density is measured at the M interior of the N thin
    /// points, so the count in that part of the leaves carries a relative
    /// error sqrt((1 - M/N) / M), whether the scan's points fall at random
    /// (Poisson) or a fixed number per leaf. Systematic errors come on top
    /// (docs/area.md). 0 without the points estimate.
    double pointsSamplingError() const {
        if (leafMethod != LeafAreaMethod::Points || pointsInterior == 0 || pointsCounted == 0) return 0;
        const double m = double(pointsInterior), n = double(pointsCounted);
        return std::sqrt(std::max(0.0, 1 - m / n) / m);
    }
    PartMeasure total;             ///< normalized units (mesh input: the mesh's units)
    /// Connected components of the surface, largest area first, normalized units.
    std::vector<PartMeasure> components;
    double seconds = 0;            ///< time spent measuring (meshing included)

    /// With MeasureSettings::keepMesh: the measured surface (normalized
    /// units), whether each triangle counted as thin, and each vertex moved
    /// onto the sheet (meaningful for vertices of thin triangles).
    TriangleMesh mesh;
    std::vector<char> thin;
    std::vector<Vec3> medial;

    /// normalized -> cloud units
    double cloudLength(double l) const { return l / scale; }
    double cloudArea(double a) const { return a / (scale * scale); }
    double cloudVolume(double v) const { return v / (scale * scale * scale); }
};

/// Measure the zero level set of a volume's "sdf" grid (its eps-model).
/// Reports normalized units; AreaMeasure::cloud* convert.
/// @throw InputError the volume has no surface; ValueError bad settings; Interrupted
AreaMeasure measureVolume(const SdfVolume& volume, const MeasureSettings& settings = {},
                          openvdb::util::NullInterrupter* interrupter = nullptr);

/// Measure a closed triangle mesh (area, enclosed volume, components), in the
/// mesh's own units (scale 1, no eps: no leaf area).
/// @throw InputError no triangles
AreaMeasure measureMesh(const TriangleMesh& mesh);

}  // namespace cloudsdf
