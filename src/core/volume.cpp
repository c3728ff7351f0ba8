#include "cloudsdf/volume.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/cloud_sdf.h"
#include "cloudsdf/error.h"
#include "cloudsdf/solid_sign.h"
#include "detail/box_nearest.h"
#include "detail/cube_neighbours.h"
#include "detail/phase.h"
#include "detail/vdb_check.h"

#include <openvdb/points/PointConversion.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>
#include <tbb/task_arena.h>

#define XXH_INLINE_ALL  // header only: no library to link or ship
#include <xxhash.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <stdexcept>

namespace cloudsdf {

namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::FloatTree;

double defaultBand(double eps, double voxel) { return 0.1 + eps + 2.0 * voxel; }

void validate(const VolumeSettings& s) {
    if (s.resolution < 8 || s.resolution > 4096)
        throw ValueError("resolution must be in 8..4096 (got " + std::to_string(s.resolution) + ")");
    if (!(s.band <= 2.0) || std::isnan(s.band))
        throw ValueError("band must be at most 2 normalized units (<= 0 for the default)");
    if (!(s.signHullCell <= 0 || (s.signHullCell >= 0.1 && s.signHullCell <= 16)))
        throw ValueError("sign hull cell must be 0 (every point) or 0.1 .. 16 voxels (< 0 for the default)");
    if (!(s.surfaceHullCell <= 0 || (s.surfaceHullCell >= 0.1 && s.surfaceHullCell <= 16)))
        throw ValueError("surface hull cell must be 0 (every point) or 0.1 .. 16 voxels (< 0 for the default)");
}

}  // namespace

std::vector<Coord> bandLeafOrigins(const PointCloud& points, const openvdb::math::Transform& transform,
                                   double reach) {
    // Mark the leaves holding points on a grid of leaf coordinates, then
    // dilate that coarse grid (cheap) instead of dilating voxels.
    openvdb::MaskGrid coarse;
    auto acc = coarse.getAccessor();
    for (const Vec3& p : points) {
        const Coord ijk = transform.worldToIndexCellCentered(openvdb::Vec3d(p.x(), p.y(), p.z()));
        acc.setValueOn(Coord(ijk.x() >> 3, ijk.y() >> 3, ijk.z() >> 3));
    }
    const double voxel = transform.voxelSize()[0];
    const int leaves = int(std::ceil((reach / voxel + 1.0) / 8.0));
    openvdb::tools::dilateActiveValues(coarse.tree(), leaves, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::IGNORE_TILES);
    std::vector<Coord> origins;
    for (auto it = coarse.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        origins.emplace_back(c.x() * 8, c.y() * 8, c.z() * 8);  // * 8, not << 3: c may be negative
    }
    std::sort(origins.begin(), origins.end());
    return origins;
}

namespace {

/// What every voxel of the band is sampled with.
struct BandShape {
    double voxel = 0, eps = 0;
    double band = 0;   ///< |f| < band is active
    double reach = 0;  ///< band + eps: dist beyond it leaves a voxel inactive
    double recordNearest = 0;  ///< dist below it: the voxel's nearest point is kept (BandNearest)
    double recordNeighbours = 0;  ///< dist below it: the k nearest the blend searched are kept
    std::size_t neighbourCount = 0;  ///< k of each kept set (0: none kept)
};

/// What a leaf's voxels hold while the views are swept. Where dist < reach
/// the sign decides the value: the leaf holds the value for a voxel some view
/// sees (f = dist - eps), this its value if none does (f = -dist - eps), so
/// the sign is all that is left to find and dist is computed once.
struct PendingSign {
    openvdb::util::NodeMask<3> needed;          ///< dist < reach: the sign matters
    openvdb::util::NodeMask<3> unseen;          ///< needed, and no view has seen it yet
    openvdb::util::NodeMask<3> activeIfHidden;  ///< |-dist - eps| < band
    std::vector<float> hiddenValue;             ///< per needed voxel, in offset order
    BandNearest::Leaf nearest;                  ///< dist < recordNearest: the nearest point
};

/// The centres of one leaf's voxels, each coordinate as
/// transform.indexToWorld gives it, bit for bit: buildVolume's transform
/// scales and translates (it checks so), so a centre's x depends on its
/// index's x alone and eight calls give all 512 (a call per voxel, through
/// the map's virtual function, was 3% of a convert).
struct LeafCentres {
    double x[8], y[8], z[8];
    LeafCentres(const openvdb::math::Transform& transform, const Coord& origin) {
        for (int i = 0; i < 8; ++i) {
            const openvdb::Vec3d w = transform.indexToWorld(origin + Coord(i));
            x[i] = w.x();
            y[i] = w.y();
            z[i] = w.z();
        }
    }
    /// voxel origin + (i, j, k)
    Vec3 at(int i, int j, int k) const { return Vec3(x[i], y[j], z[k]); }
    /// the voxel at a leaf offset, x * 64 + y * 8 + z
    Vec3 atOffset(openvdb::Index n) const { return at(int(n >> 6), int((n >> 3) & 7), int(n & 7)); }
};

/// f as the voxel keeps it: the value where |f| < band (active), +-band
/// beyond (inactive; the flood fill sets the sign of those beyond reach).
bool bandValue(double f, double band, float& value) {
    const bool active = std::abs(f) < band;
    value = active ? float(f) : (f > 0 ? float(band) : -float(band));
    return active;
}

/// eq. (3) at the voxels of one leaf that have a surface point within
/// `cap`: the nearest point's index and squared distance, found through the
/// leaf's eight 4^3 cubes (box_nearest.h: the same answers as one k-d tree
/// search per voxel, at about half the cost on a band's voxels).
struct LeafNearest {
    openvdb::util::NodeMask<3> found;
    std::array<std::uint32_t, 512> index;
    std::array<double, 512> squaredDistance;
    /// Voxels within the plane blend (the others' distance is eq. (3)), and
    /// of those the ones whose k nearest the cube found (cube_neighbours.h):
    /// slot[n] * k into the two lists; the tree searches for the others.
    openvdb::util::NodeMask<3> blends, blended;
    std::array<std::uint16_t, 512> slot;
    std::size_t k = 0;
    std::vector<std::uint32_t> neighbourIndex;
    std::vector<double> neighbourSquaredDistance;
    /// Empty again, keeping the lists' memory (one per thread is reused).
    void clear() {
        found.setOff();
        blends.setOff();
        blended.setOff();
        k = 0;
        neighbourIndex.clear();
        neighbourSquaredDistance.clear();
    }
};

/// The radius a cube gathers the blend's points within, beyond its half
/// diagonal, in spacings h of its first voxel's nearest point: the blend
/// reaches blendEnd h, and the k nearest a further sqrt(k_h / pi) h (k_h the
/// spacing's neighbour count). 0.8 of that left 0.3% of spot's voxels to
/// the tree, at 124 points a list (1.0: 0.03%, 174 points).
constexpr double kGatherShare = 0.8;
// The first scan keeps the points within d0^2 + this (k + 1) h^2 / pi: on a
// sheet of spacing h, 1.5 times the area that holds the k + 1 nearest.
constexpr double kGuessArea = 1.5;

/// False: no voxel of the leaf has a point within `cap`. `centres`: the
/// voxel centres of the leaf at `origin`.
bool nearestInLeaf(const Coord& origin, const LeafCentres& centres, const SurfaceDistance& distance,
                   const openvdb::math::Transform& transform, double voxel, double cap, LeafNearest& out) {
    const PlaneDistance& cloud = distance.plane();
    auto world = [&](const openvdb::Vec3d& index) {
        const openvdb::Vec3d w = transform.indexToWorld(index);
        return Vec3(w.x(), w.y(), w.z());
    };
    const openvdb::Vec3d o = origin.asVec3d();
    // one leaf and one cube per thread, their lists' memory kept from leaf
    // to leaf (nothing in here waits on TBB: a thread runs one leaf at a time)
    thread_local detail::BoxNearest leaf, cube;
    leaf.assign(cloud, world(o + openvdb::Vec3d(3.5)), 3.5 * voxel, cap);
    if (leaf.empty()) return false;
    // Two levels: a 4^3 cube's candidates are few enough to scan per voxel;
    // a third level of 2^3 cubes, or none (each voxel scanning the leaf's),
    // cost more (docs/performance.md, Session 13).
    const PlaneDistanceSettings& blend = cloud.settings();
    const double neighbourReach = blend.blendEnd + std::sqrt(double(blend.normalNeighbors) / M_PI);
    thread_local detail::CubeNeighbours neighbours;
    std::uint32_t rowIndex[4][detail::CubeNeighbours::kMaxK];
    double rowSquared[4][detail::CubeNeighbours::kMaxK];
    for (int c4 = 0; c4 < 8; ++c4) {
        const Coord a(c4 & 4 ? 4 : 0, c4 & 2 ? 4 : 0, c4 & 1 ? 4 : 0);
        const Vec3 cubeCentre = world(o + a.asVec3d() + openvdb::Vec3d(1.5));
        cube.assign(leaf, cubeCentre, 1.5 * voxel);
        if (cube.empty()) continue;
        neighbours.clear();
        static_assert(detail::BoxNearest::kRow == 4, "a row is the cube's side");
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                // the cube's row along z: z is the last index of a leaf's offsets
                const int n0 = int(FloatTree::LeafNodeType::coordToOffset(a + Coord(i, j, 0)));
                Vec3 centre[4];
                std::uint32_t index[4];
                double squaredDistance[4];
                for (int k = 0; k < 4; ++k) centre[k] = centres.at(a.x() + i, a.y() + j, a.z() + k);
                const unsigned found = cube.nearestAlongZ(centre, index, squaredDistance);
                unsigned want = 0;
                double guess2[4] = {};
                for (int k = 0; k < 4; ++k)
                    if (found & (1u << k)) {
                        out.index[n0 + k] = index[k];
                        out.squaredDistance[n0 + k] = squaredDistance[k];
                        out.found.setOn(n0 + k);
                        const std::size_t q = distance.blendNeighbours(index[k], squaredDistance[k]);
                        if (q == 0) continue;
                        out.blends.setOn(n0 + k);
                        out.k = q;
                        const double h = cloud.spacing()[index[k]];
                        guess2[k] = squaredDistance[k] + kGuessArea * double(q + 1) / M_PI * h * h;
                        want |= 1u << k;
                    }
                static_assert(sizeof(PlaneDistance::Neighbours::index) / sizeof(std::uint32_t) ==
                                  detail::CubeNeighbours::kMaxK, "room for the widest blend");
                if (!want) continue;
                if (!neighbours.gathered()) {
                    int k0 = 0;
                    while (!(want >> k0 & 1)) ++k0;
                    const double h = cloud.spacing()[index[k0]];
                    neighbours.gather(cloud, cubeCentre, 1.5 * std::sqrt(3.0) * voxel + kGatherShare * neighbourReach * h);
                }
                const unsigned done = neighbours.nearestAlongZ(centre, want, out.k, guess2, rowIndex, rowSquared);
                for (int k = 0; k < 4; ++k)
                    if (done & (1u << k)) {
                        out.blended.setOn(n0 + k);
                        out.slot[n0 + k] = std::uint16_t(out.neighbourIndex.size() / out.k);
                        out.neighbourIndex.insert(out.neighbourIndex.end(), rowIndex[k], rowIndex[k] + out.k);
                        out.neighbourSquaredDistance.insert(out.neighbourSquaredDistance.end(), rowSquared[k],
                                                            rowSquared[k] + out.k);
                    }
            }
    }
    return true;
}

/// dist(x) at every voxel of one leaf, and both values eq. (1) can give it.
void distanceLeaf(FloatTree::LeafNodeType& leaf, const CloudSdf& sdf, const openvdb::math::Transform& transform,
                  const BandShape& shape, PendingSign& pending) {
    pending.nearest.origin = leaf.origin();
    const double reach = shape.reach;
    const float fBand = float(shape.band);
    // A voxel whose nearest point lies beyond reach + slack has dist >=
    // reach (CloudSdf::distanceSlack): |f| >= band whatever the sign.
    thread_local LeafNearest nearest;  // 7 KB and two lists: not allocated per leaf
    nearest.clear();
    const LeafCentres centres(transform, leaf.origin());
    if (!nearestInLeaf(leaf.origin(), centres, sdf.surfaceDistance(), transform, shape.voxel,
                       reach + sdf.distanceSlack(), nearest))
        return;
    PlaneDistance::Neighbours searched;
    // the leaf's lists gathered here and copied once, at their size (grown
    // voxel by voxel, they were a dozen allocations a leaf)
    thread_local std::vector<float> hiddenValue;
    thread_local std::vector<std::uint32_t> nearestIndex, neighbours;
    hiddenValue.clear();
    nearestIndex.clear();
    neighbours.clear();
    for (auto v = leaf.beginValueAll(); v; ++v) {
        double d = reach;
        const int n = int(v.pos());
        if (nearest.found.isOn(n)) {
            if (!nearest.blends.isOn(n)) {
                // beyond the blend: eq. (3), what distanceFromNearest returns there
                d = std::sqrt(nearest.squaredDistance[n]);
                searched.count = 0;
            } else if (nearest.blended.isOn(n)) {
                const std::size_t at = std::size_t(nearest.slot[n]) * nearest.k;
                d = sdf.surfaceDistance().plane().distanceFromNeighbours(
                    centres.atOffset(v.pos()), nearest.index[n], nearest.squaredDistance[n],
                    &nearest.neighbourIndex[at], &nearest.neighbourSquaredDistance[at], nearest.k, &searched);
            } else {
                d = sdf.surfaceDistance().distanceFromNearest(centres.atOffset(v.pos()), nearest.index[n],
                                                              nearest.squaredDistance[n], &searched);
            }
            if (d < shape.recordNearest) {
                pending.nearest.recorded.setOn(n);
                nearestIndex.push_back(nearest.index[n]);
            }
            if (d < shape.recordNeighbours && searched.count == shape.neighbourCount) {
                pending.nearest.searched.setOn(n);
                neighbours.insert(neighbours.end(), searched.index, searched.index + searched.count);
            }
        }
        if (d >= reach) {  // |f| >= band whatever the sign
            v.setValue(fBand);
            v.setValueOff();
            continue;
        }
        float value = 0;
        const bool active = bandValue(d - shape.eps, shape.band, value);
        v.setValue(value);
        leaf.setActiveState(v.pos(), active);
        pending.needed.setOn(v.pos());
        if (bandValue(-d - shape.eps, shape.band, value)) pending.activeIfHidden.setOn(v.pos());
        hiddenValue.push_back(value);
    }
    pending.hiddenValue.assign(hiddenValue.begin(), hiddenValue.end());
    pending.nearest.nearest.assign(nearestIndex.begin(), nearestIndex.end());
    pending.nearest.neighbours.assign(neighbours.begin(), neighbours.end());
    pending.unseen = pending.needed;
}

/// vis(x) of eq. (2) at every needed voxel, the views swept a few at a time
/// (as many as threads): each batch's sign hulls are built, asked by every
/// voxel no earlier view has seen, and freed. A voxel no view sees takes its
/// hidden value. The same answers as asking all k hulls voxel by voxel.
/// `subset`: the cells each sign hull takes one point of (null: every point).
void signBySweep(openvdb::tree::LeafManager<FloatTree>& leaves, std::vector<PendingSign>& pending,
                 const VisibilityModel& visibility, const PointCells* subset,
                 const openvdb::math::Transform& transform, openvdb::util::NullInterrupter* interrupter) {
    const detail::PhaseScope phase(interrupter, "Sign per voxel");
    std::vector<std::size_t> open;  // leaves with a voxel no view has seen yet
    for (std::size_t l = 0; l < pending.size(); ++l)
        if (!pending[l].unseen.isOff()) open.push_back(l);
    const std::vector<int> order = visibility.sweepOrder();
    const int k = int(order.size());
    const int batch = std::clamp(tbb::this_task_arena::max_concurrency(), 1, k);
    // The next batch's hulls are built while this batch's are asked: the
    // hulls of a batch take unequal times (5 - 28 ms on spot), and a thread
    // done with its own would otherwise wait for the other's.
    using Hulls = std::vector<std::optional<ViewHull>>;
    const auto build = [&](Hulls& hulls, int first, tbb::task_group& group) {
        hulls.assign(std::size_t(std::min(batch, k - first)), std::nullopt);
        for (std::size_t j = 0; j < hulls.size(); ++j)
            group.run([&hulls, &visibility, &order, subset, first, j] {
                hulls[j].emplace(visibility.signHull(order[std::size_t(first) + j], subset));
            });
    };
    Hulls hulls, next;
    {
        tbb::task_group group;
        build(hulls, 0, group);
        group.wait();
    }
    for (int first = 0; first < k && !open.empty(); first += batch) {
        if (interrupter && interrupter->wasInterrupted(100 * first / k)) throw Interrupted();
        tbb::task_group group;
        if (first + batch < k) build(next, first + batch, group);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, open.size(), 4), [&](const auto& range) {
            // per hull, the facet its last query left through (ViewHull::sees)
            std::vector<std::uint32_t> facetHint(hulls.size(), ~0u);
            for (std::size_t i = range.begin(); i != range.end(); ++i) {
                const FloatTree::LeafNodeType& leaf = leaves.leaf(open[i]);
                PendingSign& p = pending[open[i]];
                // the boxes of voxel centres below, padded for rounding
                const LeafCentres centre(transform, leaf.origin());
                const Vec3 pad = Vec3::Constant(1e-9);
                const Vec3 lo = centre.at(0, 0, 0) - pad, hi = centre.at(7, 7, 7) + pad;
                for (std::size_t h = 0; h < hulls.size(); ++h) {
                    const auto& hull = hulls[h];
                    if (p.unseen.isOff()) break;
                    if (hull->hidesBox(lo, hi)) continue;  // no voxel of the leaf is seen from here
                    // Near the surface a leaf is rarely hidden whole, but its
                    // deeper 4^3 quarters often are: each is asked once, when
                    // it first holds an unseen voxel. Most hidden voxels lie a
                    // few voxels under the surface, where a quarter straddles
                    // it; there a 2^3 octant whose first voxel asked is hidden
                    // is asked once as a box (spot 100k, sign hulls of 2-voxel
                    // cubes: 11.4 -> 9.0 million voxel queries, for 1.3
                    // million octant boxes).
                    // the cube of `side` voxels from (i, j, k): no voxel of it seen from here
                    auto hidesCube = [&](int i, int j, int k, int side) {
                        return hull->hidesBox(centre.at(i, j, k) - pad,
                                              centre.at(i + side - 1, j + side - 1, k + side - 1) + pad);
                    };
                    unsigned asked = 0, hidden = 0;
                    std::uint64_t askedOctant = 0, hiddenOctant = 0;
                    for (auto on = p.unseen.beginOn(); on; ++on) {
                        const openvdb::Index n = on.pos();  // x * 64 + y * 8 + z
                        const unsigned q = ((n >> 6) & 4) | ((n >> 4) & 2) | ((n >> 2) & 1);
                        if (!(asked >> q & 1)) {
                            asked |= 1u << q;
                            if (hidesCube(q & 4 ? 4 : 0, q & 2 ? 4 : 0, q & 1 ? 4 : 0, 4)) hidden |= 1u << q;
                        }
                        if (hidden >> q & 1) continue;
                        const std::uint64_t octant = std::uint64_t(1)
                                                     << ((((n >> 7) & 3) << 4) | (((n >> 4) & 3) << 2) | ((n >> 1) & 3));
                        if (hiddenOctant & octant) continue;
                        const bool firstOfOctant = !(askedOctant & octant);
                        askedOctant |= octant;
                        if (hull->sees(centre.atOffset(n), facetHint[h])) {
                            p.unseen.setOff(n);
                        } else if (firstOfOctant) {
                            if (hidesCube(int(n >> 6) & 6, int(n >> 3) & 6, int(n) & 6, 2)) hiddenOctant |= octant;
                        }
                    }
                }
            }
        });
        group.wait();
        open.erase(std::remove_if(open.begin(), open.end(), [&](std::size_t l) { return pending[l].unseen.isOff(); }),
                   open.end());
        std::swap(hulls, next);
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, open.size(), 16), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            FloatTree::LeafNodeType& leaf = leaves.leaf(open[i]);
            const PendingSign& p = pending[open[i]];
            std::size_t n = 0;
            for (auto on = p.needed.beginOn(); on; ++on, ++n)
                if (p.unseen.isOn(on.pos())) {
                    leaf.setValueOnly(on.pos(), p.hiddenValue[n]);
                    leaf.setActiveState(on.pos(), p.activeIfHidden.isOn(on.pos()));
                }
        }
    });
}

/// Leaves with no active voxel carry no sign information: drop them and let
/// the flood fill give their region the sign of its neighbours.
void dropEmptyLeaves(FloatTree& tree, float background) {
    std::vector<Coord> drop;
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf)
        if (leaf->isEmpty()) drop.push_back(leaf->origin());
    for (const Coord& o : drop) delete tree.stealNode<FloatTree::LeafNodeType>(o, background, false);
}

/// What the volume stores of how it was made (VolumeInfo).
VolumeInfo describe(const CloudSdf& sdf, const VolumeSettings& settings, double band, const SolidSignStats& solid,
                    const FloatTree& tree) {
    VolumeInfo info;
    info.settings.sdf = sdf.settings();
    info.settings.volume = settings;
    info.settings.volume.band = band;
    info.offset = sdf.normalization().offset;
    info.scale = sdf.normalization().scale;
    info.signWall = solid.wall;
    info.signEnclosedVoxels = solid.enclosedVoxels;
    info.signWallVoxelsChanged = solid.wallVoxelsChanged;
    info.signWindingVoxelsChanged = solid.windingVoxelsChanged;
    info.planeNoise = sdf.surfaceDistance().plane().noise();
    info.planeNoiseKurtosis = sdf.surfaceDistance().plane().noiseKurtosis();
    info.planeWidening = sdf.surfaceDistance().plane().widening();
    info.hprRadiusSign = sdf.visibility().signRadius();
    info.hprRadiusSurface = sdf.visibility().surfaceRadius();
    info.pointsIn = sdf.counts().pointsIn;
    info.pointsFiltered = sdf.counts().pointsFiltered;
    info.surfacePoints = sdf.counts().surfacePoints;
    info.activeVoxels = tree.activeVoxelCount();
    return info;
}

}  // namespace

SdfVolume buildVolume(const CloudSdf& sdf, const VolumeSettings& settings,
                      openvdb::util::NullInterrupter* interrupter) {
    validate(settings);
    BandShape shape;
    shape.voxel = 2.0 / settings.resolution;
    shape.eps = sdf.settings().eps;
    shape.band = settings.band > 0 ? settings.band : defaultBand(shape.eps, shape.voxel);
    if (shape.band < shape.voxel)
        throw ValueError("band must be at least one voxel (" + std::to_string(shape.voxel) + ")");
    // A voxel can be active only if dist(x) - eps < band, i.e. dist < reach.
    shape.reach = shape.band + shape.eps;
    const PointCloud& surface = sdf.surfacePoints();
    if (sdf.settings().sign == SignMode::Solid) {
        const PlaneDistance& plane = sdf.surfaceDistance().plane();
        const double wall = solidWall(shape.eps, shape.voxel, plane.spacing());
        shape.recordNearest = solidNearestReach(wall, shape.voxel);
        if (sdf.surfaceDistance().mode() == DistanceMode::Plane) {
            shape.recordNeighbours = solidNeighboursReach(wall);
            shape.neighbourCount = std::min(std::size_t(plane.settings().queryNeighbors), surface.size());
        }
    }
    if (maxNorm(surface) + shape.reach + shape.voxel > sdf.queryRadius())
        throw ValueError("band " + std::to_string(shape.band) +
                         " reaches beyond the region the sign hulls were built for; "
                         "raise the query margin or narrow the band");

    auto transform = openvdb::math::Transform::createLinearTransform(shape.voxel);
    transform->postTranslate(openvdb::Vec3d(0.5 * shape.voxel));  // centres at (i + 0.5) * voxel
    // LeafCentres takes each coordinate from its own index: no rotation
    if (transform->mapType() != openvdb::math::UniformScaleTranslateMap::mapType())
        throw std::logic_error("buildVolume: the grid's map is not a scale and translation");
    FloatGrid::Ptr grid = FloatGrid::create(float(shape.band));
    grid->setTransform(transform);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName("sdf");
    FloatTree& tree = grid->tree();
    for (const Coord& origin : bandLeafOrigins(surface, *transform, shape.reach)) tree.touchLeaf(origin);

    // f of eq. (1) at every voxel of every leaf: dist in parallel over
    // leaves, then vis(x) view by view.
    openvdb::tree::LeafManager<FloatTree> leaves(tree);
    std::vector<PendingSign> pending(leaves.leafCount());
    detail::parallelPhase(interrupter, "Distance per voxel", leaves.leafCount(), 4,
                          [&](std::size_t begin, std::size_t end) {
        for (std::size_t l = begin; l != end; ++l) distanceLeaf(leaves.leaf(l), sdf, *transform, shape, pending[l]);
    });
    // The paper's sign keeps every point by default: nothing after it
    // corrects what a subset's hull sees just under the surface.
    VolumeSettings used = settings;
    used.signHullCell = signHullCell(settings, sdf.settings().sign);
    used.surfaceHullCell = sdf.visibility().settings().surfaceCell / shape.voxel;  // as the sdf was built
    // (the surface hulls' cubes are these where both sides are 2 voxels)
    std::optional<PointCells> own;
    const PointCells* subset = nullptr;
    if (used.signHullCell > 0) {
        const double cell = used.signHullCell * shape.voxel;
        subset = sdf.visibility().cellsOf(cell);
        if (!subset) subset = &own.emplace(pointCells(sdf.points(), cell));
    }
    signBySweep(leaves, pending, sdf.visibility(), subset, *transform, interrupter);
    BandNearest nearest;
    nearest.within = shape.recordNearest;
    nearest.neighbourCount = shape.neighbourCount;
    nearest.leaves.reserve(pending.size());
    for (PendingSign& p : pending) nearest.leaves.push_back(std::move(p.nearest));
    pending = {};
    SolidSignStats solid;
    if (sdf.settings().sign == SignMode::Solid)
        solid = makeClosedPartsSolid(tree, *transform, sdf, shape.band, &nearest, interrupter);
    nearest = {};

    dropEmptyLeaves(tree, float(shape.band));
    if (tree.activeVoxelCount() == 0) throw InputError("the volume has no voxels near the surface");
    openvdb::tools::signedFloodFill(tree);
    openvdb::tools::pruneLevelSet(tree);

    SdfVolume volume;
    volume.grid = grid;
    volume.surfacePoints = surface;
    volume.cloudPoints = sdf.points();
    volume.info = describe(sdf, used, shape.band, solid, tree);
    writeInfo(volume.info, *grid);
    return volume;
}

SdfVolume convertCloud(const PointCloud& raw, const ConvertSettings& settings,
                       openvdb::util::NullInterrupter* interrupter) {
    validate(settings.volume);
    ConvertSettings s = settings;
    // The sign hulls must cover every voxel the band can reach.
    const double voxel = 2.0 / s.volume.resolution;
    const double band = s.volume.band > 0 ? s.volume.band : defaultBand(s.sdf.eps, voxel);
    s.sdf.queryMargin = std::max(s.sdf.queryMargin, band + s.sdf.eps + 2 * voxel);
    s.sdf.visibility.surfaceCell = surfaceHullCell(s.volume, s.sdf.sign) * voxel;
    CloudSdf sdf(raw, s.sdf, interrupter);
    SdfVolume volume = buildVolume(sdf, s.volume, interrupter);
    // Keep the points the filter removed too: `area` counts every point
    // inside the model (the filter thins a clean sheet's edges, and the
    // outliers it exists for lie outside the model anyway).
    volume.cloudPoints.clear();
    for (const Vec3& p : raw)
        if (p.allFinite()) volume.cloudPoints.push_back(sdf.normalization().apply(p));
    return volume;
}

// ---------------------------------------------------------------------------
// Frames

const std::string& checkFrame(const std::string& frame) {
    if (frame != "normalized" && frame != "cloud")
        throw ValueError("frame must be normalized or cloud (got '" + frame + "')");
    return frame;
}

namespace {

/// The cloud frame's transform of a grid whose normalized transform is
/// linear(cell) translated by `shift` * cell: x = (n) / scale - offset.
openvdb::math::Transform::Ptr cloudTransform(const VolumeInfo& info, double cell, double shift) {
    auto t = openvdb::math::Transform::createLinearTransform(cell / info.scale);
    t->postTranslate(openvdb::Vec3d(shift * cell / info.scale) -
                     openvdb::Vec3d(info.offset.x(), info.offset.y(), info.offset.z()));
    return t;
}

openvdb::math::Transform::Ptr normalizedSdfTransform(double voxel) {
    auto t = openvdb::math::Transform::createLinearTransform(voxel);
    t->postTranslate(openvdb::Vec3d(0.5 * voxel));  // as buildVolume's
    return t;
}

/// Every value of `grid` (voxels, tiles, background) times `factor`, in double.
void scaleValues(FloatGrid& grid, double factor) {
    for (auto it = grid.tree().beginValueAll(); it; ++it) it.setValue(float(double(*it) * factor));
    grid.tree().root().setBackground(float(double(grid.background()) * factor), false);
}

}  // namespace

openvdb::FloatGrid::Ptr gridInFrame(const SdfVolume& volume, const std::string& frame) {
    if (!volume.grid) throw ValueError("no grid");
    checkFrame(frame);
    if (frame == "normalized") {
        FloatGrid::Ptr g = volume.grid->copy();  // shares the tree, own metadata
        g->insertMeta("frame", openvdb::StringMetadata(frame));
        return g;
    }
    FloatGrid::Ptr g = volume.grid->deepCopy();
    scaleValues(*g, 1.0 / volume.info.scale);
    g->setTransform(cloudTransform(volume.info, volume.info.voxelSize(), 0.5));
    g->insertMeta("frame", openvdb::StringMetadata(frame));
    return g;
}

// ---------------------------------------------------------------------------
// Metadata

namespace {

/// The metadata type each stored field is written as.
openvdb::Metadata::Ptr toMeta(const Vec3& v) { return openvdb::Vec3DMetadata(openvdb::Vec3d(v.x(), v.y(), v.z())).copy(); }
openvdb::Metadata::Ptr toMeta(double v) { return openvdb::DoubleMetadata(v).copy(); }
openvdb::Metadata::Ptr toMeta(int v) { return openvdb::Int32Metadata(v).copy(); }
openvdb::Metadata::Ptr toMeta(std::uint64_t v) { return openvdb::Int64Metadata(openvdb::Int64(v)).copy(); }
openvdb::Metadata::Ptr toMeta(bool v) { return openvdb::BoolMetadata(v).copy(); }
openvdb::Metadata::Ptr toMeta(const std::string& v) { return openvdb::StringMetadata(v).copy(); }
openvdb::Metadata::Ptr toMeta(DistanceMode v) { return toMeta(std::string(distanceModeName(v))); }
openvdb::Metadata::Ptr toMeta(SignMode v) { return toMeta(std::string(signModeName(v))); }

template <class M, class T>
bool fromMeta(const openvdb::GridBase& g, const char* key, T& value) {
    const auto m = g.getMetadata<M>(key);
    if (m) value = T(m->value());
    return bool(m);
}
bool fromMeta(const openvdb::GridBase& g, const char* key, Vec3& v) {
    openvdb::Vec3d o;
    if (!fromMeta<openvdb::Vec3DMetadata>(g, key, o)) return false;
    v = Vec3(o.x(), o.y(), o.z());
    return true;
}
bool fromMeta(const openvdb::GridBase& g, const char* key, double& v) { return fromMeta<openvdb::DoubleMetadata>(g, key, v); }
bool fromMeta(const openvdb::GridBase& g, const char* key, int& v) { return fromMeta<openvdb::Int32Metadata>(g, key, v); }
bool fromMeta(const openvdb::GridBase& g, const char* key, std::uint64_t& v) { return fromMeta<openvdb::Int64Metadata>(g, key, v); }
bool fromMeta(const openvdb::GridBase& g, const char* key, bool& v) { return fromMeta<openvdb::BoolMetadata>(g, key, v); }
bool fromMeta(const openvdb::GridBase& g, const char* key, std::string& v) { return fromMeta<openvdb::StringMetadata>(g, key, v); }
template <class Mode, class Parse>
bool modeFromMeta(const openvdb::GridBase& g, const char* key, Mode& v, Parse parse) {
    std::string name;
    if (!fromMeta(g, key, name)) return false;
    try {
        v = parse(name);
    } catch (const ValueError&) {
        throw InputError(std::string("volume metadata '") + key + "' is '" + name.substr(0, 40) + "', not a known mode");
    }
    return true;
}
bool fromMeta(const openvdb::GridBase& g, const char* key, DistanceMode& v) { return modeFromMeta(g, key, v, parseDistanceMode); }
bool fromMeta(const openvdb::GridBase& g, const char* key, SignMode& v) { return modeFromMeta(g, key, v, parseSignMode); }

/// Whether a key every cloudsdf volume has, or one that older volumes lack
/// (they read as the default of settings.h, or what readInfo sets).
enum class Key { Required, Optional };

/// Every stored value: its metadata key and its place in VolumeInfo, once.
/// writeInfo and readInfo both walk this list, so that nothing is written
/// that is not read back, and the reverse.
template <class Info, class Visit>
void forEachStored(Info& i, Visit&& visit) {
    auto& s = i.settings;
    visit("offset", i.offset, Key::Required);
    visit("scale", i.scale, Key::Required);
    visit("eps", s.sdf.eps, Key::Required);
    visit("distance", s.sdf.distance, Key::Required);
    visit("sign", s.sdf.sign, Key::Optional);  // since 0.1.x's solid sign (readInfo)
    visit("sign_wall", i.signWall, Key::Optional);
    visit("sign_enclosed_voxels", i.signEnclosedVoxels, Key::Optional);
    visit("sign_wall_voxels_changed", i.signWallVoxelsChanged, Key::Optional);
    visit("sign_winding_voxels_changed", i.signWindingVoxelsChanged, Key::Optional);
    visit("views", s.sdf.visibility.views, Key::Required);
    visit("view_radius", s.sdf.visibility.viewRadius, Key::Required);
    visit("gamma_sign", s.sdf.visibility.gammaSign, Key::Required);
    visit("gamma_surface", s.sdf.visibility.gammaSurface, Key::Required);
    visit("hpr_radius_sign", i.hprRadiusSign, Key::Required);
    visit("hpr_radius_surface", i.hprRadiusSurface, Key::Required);
    visit("resolution", s.volume.resolution, Key::Required);
    visit("band", s.volume.band, Key::Required);
    visit("sign_hull_cell", s.volume.signHullCell, Key::Optional);  // since session 14; before: 0
    visit("surface_hull_cell", s.volume.surfaceHullCell, Key::Optional);  // since session 18; before: 0
    visit("filtered", s.sdf.filter, Key::Required);
    visit("filter_neighbors", s.sdf.filterSettings.neighbors, Key::Required);
    visit("filter_stddev", s.sdf.filterSettings.stddevMultiplier, Key::Required);
    visit("normalized", s.sdf.normalize, Key::Required);
    // not stored before issue 13: the plane distance's settings, the query margin
    visit("plane_normal_neighbors", s.sdf.plane.normalNeighbors, Key::Optional);
    visit("plane_query_neighbors", s.sdf.plane.queryNeighbors, Key::Optional);
    visit("plane_weight_width", s.sdf.plane.weightWidth, Key::Optional);
    visit("plane_blend_start", s.sdf.plane.blendStart, Key::Optional);
    visit("plane_blend_end", s.sdf.plane.blendEnd, Key::Optional);
    visit("plane_cover", s.sdf.plane.cover, Key::Optional);
    // not stored before session 12: the noise the planes adapted to
    visit("plane_adapt_to_noise", s.sdf.plane.adaptToNoise, Key::Optional);
    visit("plane_noise", i.planeNoise, Key::Optional);
    visit("plane_noise_kurtosis", i.planeNoiseKurtosis, Key::Optional);
    visit("plane_widening", i.planeWidening, Key::Optional);
    visit("query_margin", s.sdf.queryMargin, Key::Optional);
    // not stored before issue 14: the normalization's margin, the grid's frame
    visit("margin", s.sdf.margin, Key::Optional);
    visit("frame", i.frame, Key::Optional);
    visit("points_in", i.pointsIn, Key::Required);
    visit("points_filtered", i.pointsFiltered, Key::Required);
    visit("surface_points", i.surfacePoints, Key::Required);
    visit("source", i.source, Key::Required);
    visit("cloudsdf_version", i.version, Key::Required);
}

}  // namespace

void writeInfo(const VolumeInfo& info, openvdb::GridBase& g) {
    forEachStored(info, [&g](const char* key, const auto& value, Key) { g.insertMeta(key, *toMeta(value)); });
    g.insertMeta("voxel_size", openvdb::DoubleMetadata(info.voxelSize()));  // for readers without the resolution rule
}

VolumeInfo readInfo(const openvdb::GridBase& g) {
    if (!g.getMetadata<openvdb::StringMetadata>("cloudsdf_version"))
        throw InputError("grid '" + g.getName() + "' was not written by cloudsdf (no cloudsdf_version metadata)");
    VolumeInfo i;
    // volumes written before the solid sign carry no "sign": they are HPR's
    i.settings.sdf.sign = SignMode::Hpr;
    // nor did the planes adapt to noise before session 12
    i.settings.sdf.plane.adaptToNoise = false;
    // nor did the sign hulls take a subset before session 14
    i.settings.volume.signHullCell = 0;
    // nor the surface hulls before session 18
    i.settings.volume.surfaceHullCell = 0;
    forEachStored(i, [&g](const char* key, auto& value, Key presence) {
        if (!fromMeta(g, key, value) && presence == Key::Required)
            throw InputError(std::string("volume metadata '") + key + "' is missing or of the wrong type");
    });
    double voxelSize = 0;
    if (!fromMeta(g, "voxel_size", voxelSize))
        throw InputError("volume metadata 'voxel_size' is missing or of the wrong type");
    if (!(i.scale > 0) || !(voxelSize > 0) || !(i.band() > 0))
        throw InputError("volume metadata has a non-positive scale, voxel size or band");
    // Values a volume from convert or synth can have; anything else would
    // turn into NaN vertices or unbounded work downstream (issue 16).
    if (!i.offset.allFinite()) throw InputError("volume metadata 'offset' is not finite");
    if (!(i.scale >= 1e-12 && i.scale <= 1e12))
        throw InputError("volume metadata 'scale' " + std::to_string(i.scale) + " is outside 1e-12 .. 1e12");
    if (i.resolution() < 8 || i.resolution() > 4096)
        throw InputError("volume metadata 'resolution' " + std::to_string(i.resolution()) + " is outside 8 .. 4096");
    if (!(std::abs(voxelSize * i.resolution() - 2.0) <= 1e-6))
        throw InputError("volume metadata 'voxel_size' is not 2 / resolution");
    if (!(i.band() < 4.0)) throw InputError("volume metadata 'band' is not below 4 normalized units");
    if (!std::isfinite(i.eps())) throw InputError("volume metadata 'eps' is not finite");
    if (!(i.settings.sdf.margin >= 1.0 && i.settings.sdf.margin <= 2.0))
        throw InputError("volume metadata 'margin' is outside 1 .. 2");
    if (i.frame != "normalized" && i.frame != "cloud")
        throw InputError("volume metadata 'frame' is '" + i.frame.substr(0, 40) + "' (normalized or cloud)");
    return i;
}

// ---------------------------------------------------------------------------
// Files

namespace {

// OpenVDB stamps each file with a random UUID (bytes 21..56 of the header:
// magic, format version, library version, offsets flag, then the UUID). We
// replace it by one derived from the rest of the file, so identical volumes
// give identical bytes: XXH3's 128 bits of every byte but the UUID's, read
// through a mapping of the file OpenVDB has just written (a byte-wise FNV
// over a copy took 27 ms of spot's 15 MB volume; this takes 2,
// docs/performance.md).
/// @throw IoError naming `shownPath` (the temporary file is `path`)
void makeUuidDeterministic(const std::string& path, const std::string& shownPath) {
    const auto fail = [&](const char* what) {
        const int error = errno;  // before the message's allocations
        throw IoError(shownPath + ": cannot set the volume's UUID: " + what + " (" + std::strerror(error) + ")");
    };
    const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) fail("cannot reopen the file");
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0) fail("cannot stat the file");
    constexpr std::size_t at = 21, len = 36;
    const std::size_t size = std::size_t(st.st_size);
    if (size < at + len) return;  // not what OpenVDB writes: nothing to replace
    char text[40];
    if (::pread(fd, text, len, off_t(at)) != ssize_t(len)) fail("cannot read the file");
    if (text[8] != '-' || text[13] != '-' || text[18] != '-' || text[23] != '-') return;  // no UUID there
    void* mapped = ::mmap(nullptr, size, PROT_READ, MAP_SHARED | MAP_POPULATE, fd, 0);
    if (mapped == MAP_FAILED) fail("cannot map the file");
    const char* bytes = static_cast<const char*>(mapped);
    XXH3_state_t state;
    XXH3_128bits_reset(&state);
    XXH3_128bits_update(&state, bytes, at);  // every byte but the UUID's, in order
    XXH3_128bits_update(&state, bytes + at + len, size - at - len);
    const XXH128_hash_t h = XXH3_128bits_digest(&state);
    ::munmap(mapped, size);
    std::snprintf(text, sizeof text, "%08x-%04x-%04x-%04x-%012llx", unsigned(h.high64 >> 32),
                  unsigned((h.high64 >> 16) & 0xffff), unsigned(h.high64 & 0xffff), unsigned(h.low64 >> 48),
                  static_cast<unsigned long long>(h.low64 & 0xffffffffffffull));
    if (::pwrite(fd, text, len, off_t(at)) != ssize_t(len)) fail("cannot write it");
}

openvdb::points::PointDataGrid::Ptr pointGrid(const PointCloud& points, double voxel, const char* name,
                                              const VolumeInfo* cloudFrame = nullptr) {
    std::vector<openvdb::Vec3R> positions;
    positions.reserve(points.size());
    for (const Vec3& p : points) positions.emplace_back(p.x(), p.y(), p.z());
    openvdb::points::PointAttributeVector<openvdb::Vec3R> wrapper(positions);
    auto transform = openvdb::math::Transform::createLinearTransform(voxel);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrapper, *transform);
    auto grid = openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                                     openvdb::points::PointDataGrid>(*index, wrapper, *transform);
    grid->setName(name);
    // the same cells and offsets, placed in the cloud's units (readVolume
    // decodes them with the normalized cell)
    if (cloudFrame) grid->setTransform(cloudTransform(*cloudFrame, voxel, 0.0));
    return grid;
}

/// Each point of a point grid as its voxel (cell) and its offset in it, in
/// the grid's order: what readPoints and the point lists are made of.
template <class F>
void forEachPoint(const openvdb::points::PointDataGrid& grid, F&& f) {
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        const auto& array = leaf->constAttributeArray("P");
        openvdb::points::AttributeHandle<openvdb::Vec3f> handle(array);
        for (auto idx = leaf->beginIndexOn(); idx; ++idx) f(idx.getCoord(), handle.get(*idx));
    }
}

/// Point k of a grid with cell transform `xform`: (cell + offset) * h in double.
Vec3 cellPoint(const openvdb::math::Transform& xform, const Coord& cell, const openvdb::Vec3f& offset) {
    const openvdb::Vec3d w = xform.indexToWorld(cell.asVec3d() + openvdb::Vec3d(offset));
    return Vec3(w.x(), w.y(), w.z());
}

/// `cell` > 0: decode with linear(cell) instead of the grid's transform (a
/// cloud-frame file's point grids).
PointCloud readPoints(const openvdb::points::PointDataGrid& grid, double cell = 0) {
    PointCloud points;
    points.reserve(std::size_t(openvdb::points::pointCount(grid.tree())));
    const auto own = openvdb::math::Transform::createLinearTransform(cell > 0 ? cell : 1.0);
    const openvdb::math::Transform& xform = cell > 0 ? *own : grid.transform();
    forEachPoint(grid, [&](const Coord& c, const openvdb::Vec3f& o) { points.push_back(cellPoint(xform, c, o)); });
    return points;
}

// --- point lists: the points in a Vec3SGrid (volume.h) ------------------------

constexpr const char* kListTag = "cloudsdf_point_list";
constexpr std::uint64_t kListLeafSlots = 512;
constexpr std::uint64_t kListLeavesPerAxis = 1024;
/// At most 2^29 points (two slots each): 1024 x 1024 x 512 leaves.
constexpr std::uint64_t kMaxListPoints = std::uint64_t(1) << 29;

Coord listLeafOrigin(std::uint64_t leaf) {
    return Coord(int(8 * (leaf % kListLeavesPerAxis)), int(8 * (leaf / kListLeavesPerAxis % kListLeavesPerAxis)),
                 int(8 * (leaf / (kListLeavesPerAxis * kListLeavesPerAxis))));
}

openvdb::Vec3SGrid::Ptr pointList(const PointCloud& points, double voxel, const char* name,
                                  const VolumeInfo* cloudFrame = nullptr) {
    const auto grid = pointGrid(points, voxel, name);
    auto list = openvdb::Vec3SGrid::create(openvdb::Vec3f(0));
    list->setName(name);
    // the slots tile [-1,1]^3 (8192 voxels across): viewers that bound a file
    // by all its grids (Blender) see the volume's cube
    auto xform = openvdb::math::Transform::createLinearTransform(2.0 / (8.0 * kListLeavesPerAxis));
    xform->postTranslate(openvdb::Vec3d(-1.0));
    if (cloudFrame) {  // the cube's place in the cloud's units
        const VolumeInfo& i = *cloudFrame;
        xform = openvdb::math::Transform::createLinearTransform(2.0 / (8.0 * kListLeavesPerAxis) / i.scale);
        xform->postTranslate(openvdb::Vec3d(-1.0 / i.scale) - openvdb::Vec3d(i.offset.x(), i.offset.y(), i.offset.z()));
    }
    list->setTransform(xform);
    auto& tree = list->tree();
    std::uint64_t slot = 0;
    openvdb::Vec3STree::LeafNodeType* leaf = nullptr;
    auto put = [&](const openvdb::Vec3f& value) {
        if (slot % kListLeafSlots == 0) leaf = tree.touchLeaf(listLeafOrigin(slot / kListLeafSlots));
        leaf->setValueOn(openvdb::Index(slot % kListLeafSlots), value);
        ++slot;
    };
    forEachPoint(*grid, [&](const Coord& c, const openvdb::Vec3f& o) {
        put(openvdb::Vec3f(float(c.x()), float(c.y()), float(c.z())));
        put(o);
    });
    list->insertMeta(kListTag, openvdb::Int32Metadata(1));
    list->insertMeta("point_count", openvdb::Int64Metadata(openvdb::Int64(slot / 2)));
    list->insertMeta("cell_size", openvdb::DoubleMetadata(voxel));
    return list;
}

/// @throw InputError (the caller names the file)
PointCloud readPointList(const openvdb::Vec3SGrid& list) {
    const std::string name = "'" + list.getName() + "'";
    const auto tag = list.getMetadata<openvdb::Int32Metadata>(kListTag);
    const auto count = list.getMetadata<openvdb::Int64Metadata>("point_count");
    const auto cell = list.getMetadata<openvdb::DoubleMetadata>("cell_size");
    if (!tag || !count || !cell) throw InputError("grid " + name + " is not a cloudsdf point list (no point_count, cell_size)");
    const openvdb::Int64 n = count->value();
    const double h = cell->value();
    if (n < 0 || std::uint64_t(n) > kMaxListPoints)
        throw InputError("grid " + name + ": point_count " + std::to_string(n) + " out of range");
    if (!(h > 0 && h < 100)) throw InputError("grid " + name + ": cell_size is not a small positive number");
    if (list.tree().activeVoxelCount() != 2 * std::uint64_t(n) || list.tree().activeTileCount() != 0)
        throw InputError("grid " + name + ": holds " + std::to_string(list.tree().activeVoxelCount()) +
                         " slots for point_count " + std::to_string(n) + " (two each)");
    const auto xform = openvdb::math::Transform::createLinearTransform(h);  // as pointGrid's
    const auto acc = list.getConstAccessor();
    PointCloud points;
    points.reserve(std::size_t(n));
    for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) {
        const std::uint64_t s = 2 * k;
        const auto* leaf = acc.probeConstLeaf(listLeafOrigin(s / kListLeafSlots));
        if (!leaf || !leaf->isValueOn(openvdb::Index(s % kListLeafSlots)) ||
            !leaf->isValueOn(openvdb::Index(s % kListLeafSlots + 1)))
            throw InputError("grid " + name + ": slot " + std::to_string(s) + " is missing");
        const openvdb::Vec3f c = leaf->getValue(openvdb::Index(s % kListLeafSlots));
        const openvdb::Vec3f o = leaf->getValue(openvdb::Index(s % kListLeafSlots + 1));
        for (int a = 0; a < 3; ++a)
            if (!(std::abs(c[a]) <= 1e7f && c[a] == std::floor(c[a]) && std::abs(o[a]) <= 1.0f))
                throw InputError("grid " + name + ": point " + std::to_string(k) + " is malformed");
        points.push_back(cellPoint(*xform, Coord(int(c[0]), int(c[1]), int(c[2])), o));
    }
    return points;
}

}  // namespace

PointCloud storedPoints(const PointCloud& points, double voxelSize) {
    if (points.empty()) return {};
    openvdb::initialize();
    return readPoints(*pointGrid(points, 4 * voxelSize, "points"));
}

void writeVolume(const std::string& path, const SdfVolume& volume, PointStorage storage) {
    if (!volume.grid) throw ValueError(path + ": no grid to write");
    openvdb::initialize();
    AtomicFile out(path);
    try {
        // "sdf" first in the file and by name: readers list the grids sorted
        // by name (OpenVDB's File), Blender shows the first
        openvdb::GridPtrVec grids;
        grids.push_back(gridInFrame(volume, volume.info.frame));
        const double cell = 4 * volume.info.voxelSize();
        const VolumeInfo* cloud = volume.info.frame == "cloud" ? &volume.info : nullptr;
        if (storage == PointStorage::Lists) {
            if (!volume.surfacePoints.empty()) grids.push_back(pointList(volume.surfacePoints, cell, "surface_points", cloud));
            if (!volume.cloudPoints.empty()) grids.push_back(pointList(volume.cloudPoints, cell, "source_points", cloud));
        } else {
            if (!volume.surfacePoints.empty()) grids.push_back(pointGrid(volume.surfacePoints, cell, "surface_points", cloud));
            if (!volume.cloudPoints.empty()) grids.push_back(pointGrid(volume.cloudPoints, cell, "points", cloud));
        }
        openvdb::io::File file(out.tempPath());
        file.write(grids);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError(path + ": cannot write volume: " + e.what());
    }
    makeUuidDeterministic(out.tempPath(), path);
    out.commit();
}

namespace {

/// A library's message cut to one short line: OpenVDB's can run to
/// kilobytes (a truncated file gave 22-33 KB, a shifted one 1.93 GB).
std::string shortMessage(const char* what) {
    std::string m(what);
    for (char& c : m)
        if (c == '\n' || c == '\r') c = ' ';
    constexpr std::size_t kMax = 160;
    if (m.size() > kMax) m = m.substr(0, kMax) + "...";
    return m;
}

/// What the tree of a readable volume may hold: leaves of active voxels
/// (convert and synth prune to inactive tiles), inside the index box that
/// [-1,1]^3 spans at its resolution, with a margin. Bounds the work of
/// every command that reads it (a 68 KB file with active tiles over 4096^3
/// kept `area` busy past a minute, `mesh` past 6 GB).
void checkActiveRegion(const std::string& path, const FloatGrid& grid, const VolumeInfo& info) {
    const auto& tree = grid.tree();
    if (const auto tiles = tree.activeTileCount())
        throw InputError(path + ": the 'sdf' grid has " + std::to_string(tiles) +
                         " active tiles (a cloudsdf volume has none)");
    if (tree.activeVoxelCount() == 0) throw InputError(path + ": the 'sdf' grid has no active voxels (no surface)");
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const int r = info.resolution();
    const openvdb::CoordBBox allowed(Coord(-r), Coord(r));
    if (!allowed.isInside(box))
        throw InputError(path + ": the 'sdf' grid's active voxels reach outside [-" + std::to_string(r) +
                         ", " + std::to_string(r) + "]^3 (twice the cube its resolution spans)");
    const double bg = grid.background();
    if (!(bg > 0 && std::isfinite(bg))) throw InputError(path + ": the 'sdf' grid's background is not positive");
    const openvdb::Vec3d v = grid.voxelSize();
    if (!grid.hasUniformVoxels() || !grid.transform().isLinear() ||
        !(std::abs(v[0] - info.voxelSize()) <= 1e-9 * info.voxelSize() + 1e-12))
        throw InputError(path + ": the 'sdf' grid's transform does not match its voxel_size metadata");
}

/// A cloud-frame grid (gridInFrame) checked and turned back into the
/// normalized one: its transform must be exactly what offset, scale and
/// voxel_size give (else it is refused: a grid placed elsewhere would be
/// read with wrong distances), its values are multiplied by scale.
void toNormalizedFrame(const std::string& path, FloatGrid& grid, const VolumeInfo& info) {
    const openvdb::math::Transform& t = grid.transform();
    const auto expected = cloudTransform(info, info.voxelSize(), 0.5);
    bool ok = t.isLinear() && grid.hasUniformVoxels();
    if (ok) {
        const double v = expected->voxelSize()[0];
        ok = std::abs(grid.voxelSize()[0] - v) <= 1e-9 * v;
        for (const Coord& c : {Coord(0), Coord(info.resolution())}) {
            const openvdb::Vec3d a = t.indexToWorld(c), b = expected->indexToWorld(c);
            const double tol = 1e-9 * (std::abs(b[0]) + std::abs(b[1]) + std::abs(b[2]) + v * info.resolution());
            ok = ok && (a - b).length() <= tol;
        }
    }
    if (!ok)
        throw InputError(path + ": the 'sdf' grid's transform does not match its cloud frame "
                                "(offset, scale and voxel_size metadata)");
    scaleValues(grid, info.scale);
    grid.setTransform(normalizedSdfTransform(info.voxelSize()));
}

}  // namespace

SdfVolume readVolume(const std::string& path, bool withPoints) {
    openvdb::initialize();
    // Lengths and offsets checked before OpenVDB follows them, the trees of
    // the grids read here included (src/vdb_check.cpp).
    static const std::vector<std::string> kSdf{"sdf"};
    static const std::vector<std::string> kAll{"sdf", "surface_points", "source_points", "points"};
    detail::checkVdbStructure(path, withPoints ? kAll : kSdf);
    SdfVolume volume;
    try {
        openvdb::io::File file(path);
        file.open(false);
        if (!file.hasGrid("sdf")) throw InputError(path + ": no grid named 'sdf' (not a cloudsdf volume)");
        // The metadata first: unusable values fail before any tree is read.
        {
            const openvdb::GridBase::Ptr meta = file.readGridMetadata("sdf");
            if (!meta->isType<FloatGrid>()) throw InputError(path + ": grid 'sdf' is not a float grid");
            try {
                volume.info = readInfo(*meta);
            } catch (const InputError& e) {
                throw InputError(path + ": " + e.what());
            }
        }
        auto base = file.readGrid("sdf");
        volume.grid = openvdb::gridPtrCast<FloatGrid>(base);
        if (!volume.grid) throw InputError(path + ": grid 'sdf' is not a float grid");
        try {
            volume.info = readInfo(*volume.grid);
        } catch (const InputError& e) {
            throw InputError(path + ": " + e.what());
        }
        if (volume.info.frame == "cloud") toNormalizedFrame(path, *volume.grid, volume.info);
        checkActiveRegion(path, *volume.grid, volume.info);
        if (withPoints) {
            // point lists (Vec3SGrid) or, in older files, OpenVDB point grids
            auto stored = [&](const char* name, PointCloud& into) {
                if (!file.hasGrid(name)) return;
                const openvdb::GridBase::Ptr g = file.readGrid(name);
                if (auto list = openvdb::gridPtrCast<openvdb::Vec3SGrid>(g)) {
                    try {
                        into = readPointList(*list);
                    } catch (const InputError& e) {
                        throw InputError(path + ": " + e.what());
                    }
                } else if (auto pts = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(g)) {
                    into = readPoints(*pts, volume.info.frame == "cloud" ? 4 * volume.info.voxelSize() : 0.0);
                }
            };
            stored("surface_points", volume.surfacePoints);
            stored("source_points", volume.cloudPoints);
            if (volume.cloudPoints.empty()) stored("points", volume.cloudPoints);
        }
        file.close();
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        // A size read from a corrupt tree (e.g. ~1 EB in bloscFromStream).
        throw InputError(path + ": not a readable OpenVDB file: a size in it is corrupt (allocation refused)");
    } catch (const std::exception& e) {
        throw InputError(path + ": not a readable OpenVDB file: " + shortMessage(e.what()));
    }
    return volume;
}

}  // namespace cloudsdf
