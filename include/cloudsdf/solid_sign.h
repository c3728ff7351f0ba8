#pragma once
// Stage 6b: a sign that is right inside closed parts (`--sign solid`).
//
// The paper's vis(x) leaks inside closed parts of sparse or randomly spaced
// clouds: a point just under the surface sees a view through the gap between
// front points (docs/parameters.md, the chord sag), so volumes get inner
// bubbles and the values just under the surface come out as dist - eps
// instead of -dist - eps. Three corrections of the sampled band, the first two
// exact consequences of what a scanner can have seen:
//
//  1. Enclosed regions. A region of f > 0 outside the walls {dist < wall}
//     (wall = max(eps, 2 voxels, the sample spacing)) that is not connected to the outside of
//     the band cannot have been seen from anywhere: it is inside, f = -dist -
//     eps. Labelled by 6-connected components (per leaf, then a union-find
//     across leaf faces and the empty space between leaves).
//  2. Under the surface (dist < wall). Each surface point's tangent-plane
//     normal is probed on both sides, just beyond the wall: where one side is
//     outside and the other inside, the point lies on a closed part and its
//     normal is turned outwards. A voxel in the wall whose nearest surface
//     point is on a closed part takes the sign of the weighted oriented plane
//     distance of its nearest points (the same weights as PlaneDistance).
//     Open sheets (a leaf: outside on both sides) keep vis(x), so they are
//     closed by eps exactly as before.
//  3. Seen voxels near a closed part. Each surface point's normal is turned
//     towards the side most of the views that see it lie on; the
//     generalized winding number of the oriented points (Barill et al. 2018)
//     makes a seen voxel within two walls of the surface inside where it
//     exceeds 1/2 and a point whose views agree is among its nearest. A
//     leaf is seen from both sides: its views disagree and it decides nothing.
//
// Deterministic: every decision depends on the band's values only, never on
// the order of the threads.
//
//     SolidSignStats s = makeClosedPartsSolid(grid->tree(), grid->transform(), sdf, band);
//
#include "cloudsdf/cloud_sdf.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace cloudsdf {

struct SolidSignStats {
    std::size_t enclosedVoxels = 0;    ///< voxels of f > 0 found enclosed and made inside
    std::size_t wallVoxelsChanged = 0; ///< voxels under the surface whose sign the normals changed
    std::size_t closedPoints = 0;      ///< surface points found on a closed part
    std::size_t windingVoxelsChanged = 0; ///< seen voxels the winding number made inside
    double wall = 0;                   ///< the wall half-thickness used, normalized units
};

/// The wall half-thickness: max(eps, 2 voxels, the surface points' 99th
/// percentile spacing), normalized units.
double solidWall(double eps, double voxel, const std::vector<double>& spacing);

/// Below this dist(x) the solid sign asks a voxel for its nearest surface
/// point (correction 3's reach, two walls, and a voxel of margin),
/// normalized units; `wall` as solidWall gives it.
double solidNearestReach(double wall, double voxel);

/// Below this dist(x) the solid sign weighs a voxel's k nearest surface
/// points (correction 2: the wall, with a hair of margin for the float the
/// voxel stores), normalized units; `wall` as solidWall gives it.
double solidNeighboursReach(double wall);

/// What the distance pass found of the band's voxels near the surface, so
/// that the solid sign need not search again: the nearest surface point of
/// the voxels with dist < within (correction 3 asks it of every seen voxel
/// near the surface; searching again cost a third of the solid sign,
/// docs/performance.md, Session 10), and the k nearest of the voxels the
/// plane blend searched them for within solidNeighboursReach (correction 2
/// weighs them; searching again cost a third of it again, Session 16).
struct BandNearest {
    /// One leaf's voxels: which are recorded, and their nearest points'
    /// indices into CloudSdf::surfacePoints(), in offset order.
    struct Leaf {
        openvdb::Coord origin;
        openvdb::util::NodeMask<3> recorded;
        std::vector<std::uint32_t> nearest;
        /// the voxels whose k nearest are kept, and those k per voxel
        /// (BandNearest::neighbourCount each, nearest first), in offset order
        openvdb::util::NodeMask<3> searched;
        std::vector<std::uint32_t> neighbours;
        /// voxel `offset`'s nearest point, or UINT32_MAX where not recorded
        std::uint32_t at(int offset) const;
        /// voxel `offset`'s k nearest points, or null where not kept
        const std::uint32_t* neighboursAt(int offset, std::size_t count) const;
    };
    double within = 0;            ///< normalized units
    /// k of every kept set: PlaneDistance::settings().queryNeighbors, or
    /// fewer where the surface has fewer points
    std::size_t neighbourCount = 0;
    std::vector<Leaf> leaves;     ///< one per leaf of the band, in any order
};

/// Corrects the sign of a sampled band in place (see above).
/// @param tree   the band as buildVolume samples it, before its empty leaves
///               are dropped: leaves holding f (active where |f| < band,
///               inactive +-band elsewhere); the flood fill runs after this
/// @param xform  the grid's transform (voxel centres in normalized units)
/// @param sdf    the cloud SDF the band was sampled from
/// @param band   the band's half-width, normalized units
/// @param nearest  the voxels' nearest points as the distance pass found
///               them (at least to solidNearestReach), or null: searched
///               again (the same answer)
/// @throw Interrupted
SolidSignStats makeClosedPartsSolid(openvdb::FloatTree& tree, const openvdb::math::Transform& xform,
                                    const CloudSdf& sdf, double band, const BandNearest* nearest = nullptr,
                                    openvdb::util::NullInterrupter* interrupter = nullptr);

}  // namespace cloudsdf
