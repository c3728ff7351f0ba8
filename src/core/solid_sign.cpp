#include "cloudsdf/solid_sign.h"

#include "detail/enclosed_regions.h"
#include "detail/phase.h"
#include "detail/point_tree.h"
#include "detail/winding_number.h"

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <optional>
#include <vector>

namespace cloudsdf {

using namespace detail;  // Lattice, Regions, parallelPhase, serialPhase, PointTree, WindingNumber

namespace {

using openvdb::Coord;
using openvdb::FloatTree;
constexpr int kDim = kLeafDim;
constexpr std::uint32_t kNoPoint = std::numeric_limits<std::uint32_t>::max();
// The wall must close the gaps of a random sample: dist(x) on the surface
// in its largest gaps came to 0.65-0.97 times the 99th percentile spacing
// on random spheres (the 90th left holes in noisy ones; docs/parameters.md,
// "Sign"). Thicker walls hand more of the work to the normals of step 3.
constexpr double kWallSpacings = 1.0;
constexpr double kWallQuantile = 0.99;
// A wall voxel changes sign only where the oriented planes explain at least
// this share of its distance.
constexpr double kPlaneShare = 0.5;
// Step 4: a point is oriented by the side of its plane most of its views lie
// on (votes weighted by the cosine: a grazing view's side is unreliable); it
// is confident when at least kVoteViews see it and the net vote is at least
// kVoteAgreement of the votes' total. A seen voxel within kWindingReach walls
// of the surface whose nearest point has a confident point among its
// kGateNeighbors nearest (that point: the voxel's gate point) is
// inside where w exceeds kWindingInside (docs/parameters.md, "Sign": 0.45
// and 0.4 put more voxels under convex creases inside, but w is near 1/2 on
// the surface itself, and they moved the surface out by a tenth of a
// spacing); w is not asked where the voxel lies within 37 degrees of that
// point's outward normal (kFrontCosine): plainly outside, and most of the
// seen voxels.
constexpr int kVoteViews = 3;
constexpr double kVoteAgreement = 0.5;
constexpr int kGateNeighbors = 6;
constexpr double kWindingReach = 2.0;
constexpr double kWindingInside = 0.5;
constexpr double kFrontCosine = 0.8;

// A re-signed value g: kept, active, inside the band; beyond it clamped to
// +-band and switched off, as buildVolume leaves such voxels.
void storeInBand(Leaf::ValueOnIter& it, float g, float band) {
    if (std::abs(g) < band) it.setValue(g);
    else {
        it.setValue(g > 0 ? band : -band);
        it.setValueOff();
    }
}

// Step 4 of makeClosedPartsSolid: voxels under a closed part that HPR still
// calls seen. A point is oriented when step 2 found it on a closed part
// (`outward`, `closed`), or when the views that see it agree on which side
// of its tangent plane they lie (a leaf is seen from both sides and stays
// out: it adds nothing to w and decides no voxel); the winding number of
// the oriented points decides the voxels near them. `recorded[n]`: leaf n's
// nearest points from the distance pass, or null. Returns how many changed.
std::size_t windVoxels(const std::vector<Leaf*>& leaves, const std::vector<const BandNearest::Leaf*>& recorded,
                       const openvdb::math::Transform& xform, const CloudSdf& sdf,
                       const std::vector<Vec3>& outward, const std::vector<char>& closed, double wall,
                       float fBand, openvdb::util::NullInterrupter* interrupter) {
    const double eps = sdf.settings().eps;
    const double voxel = xform.voxelSize()[0];
    const PlaneDistance& plane = sdf.surfaceDistance().plane();
    const PointCloud& surface = plane.points();
    const std::vector<Vec3>& normals = plane.normals();
    const std::vector<double>& spacing = plane.spacing();
    const VisibilityModel& vis = sdf.visibility();
    std::vector<std::int32_t> toSurface(sdf.points().size(), -1);
    const std::vector<int>& surfaceIndex = vis.surfaceIndices();
    for (std::size_t j = 0; j < surfaceIndex.size(); ++j) toSurface[std::size_t(surfaceIndex[j])] = std::int32_t(j);
    std::vector<double> votes(surface.size(), 0), weights(surface.size(), 0);
    std::vector<int> views(surface.size(), 0);
    // in parallel over runs of surface points, each point's votes summed in
    // view order (the same sums whatever the threads); a view's visible
    // points and P_s are both in increasing order, so a run of P_s is a run
    // of each view's list
    parallelPhase(interrupter, "Closed parts: votes", surface.size(), 1024, [&](std::size_t b, std::size_t e) {
        for (int v = 0; v < vis.viewCount(); ++v) {
            const Vec3& c = vis.viewpoints()[std::size_t(v)];
            const std::vector<int>& seen = vis.surfaceVisible(v);
            const auto first = std::lower_bound(seen.begin(), seen.end(), surfaceIndex[b]);
            const auto last = std::lower_bound(first, seen.end(), surfaceIndex[e - 1] + 1);
            for (auto i = first; i != last; ++i) {
                const std::size_t j = std::size_t(toSurface[std::size_t(*i)]);
                ++views[j];
                const Vec3 toView = (c - surface[j]).normalized();
                const double cosine = normals[j].dot(toView);
                votes[j] += cosine;
                weights[j] += std::abs(cosine);
            }
        }
    });
    std::vector<Vec3> oriented(surface.size(), Vec3::Zero());
    std::vector<double> area(surface.size(), 0.0);
    std::vector<char> confident(surface.size(), 0);
    for (std::size_t j = 0; j < surface.size(); ++j) {
        if (closed[j]) {
            oriented[j] = outward[j];
            confident[j] = 1;
        } else if (normals[j].squaredNorm() > 0 && views[j] >= kVoteViews && votes[j] != 0) {
            oriented[j] = votes[j] > 0 ? normals[j] : Vec3(-normals[j]);
            confident[j] = std::abs(votes[j]) >= kVoteAgreement * weights[j];
        } else continue;
        area[j] = spacing[j] * spacing[j];
    }
    // per surface point: the first confident point among it and its
    // nearest neighbours (-1: none), the gate of the voxels it is nearest
    // to; and a tree of the gated points, to skip whole leaves (a leaf blade
    // far from any closed part)
    std::vector<std::int32_t> gate(surface.size(), -1);
    parallelPhase(interrupter, "Closed parts: gate", surface.size(), 256, [&](std::size_t b, std::size_t e) {
        std::uint32_t idx[32];
        for (std::size_t j = b; j < e; ++j) {
            const std::size_t found = plane.pointNeighbours(j, std::size_t(kGateNeighbors), idx);
            for (std::size_t i = 0; i < found; ++i)
                if (confident[idx[i]]) {
                    gate[j] = std::int32_t(idx[i]);
                    break;
                }
        }
    });
    PointCloud gated;
    for (std::size_t j = 0; j < surface.size(); ++j)
        if (gate[j] >= 0) gated.push_back(surface[j]);
    if (gated.empty()) return 0;
    // the winding number's tree and the gated points' k-d tree, both needed
    // only below, built at once
    std::optional<WindingNumber> winding;
    std::optional<PointTree> gatedTree;
    tbb::parallel_invoke([&] { winding.emplace(surface, oriented, area); },
                         [&] { gatedTree.emplace(std::move(gated)); });
    const double reach = kWindingReach * wall;
    const double halfDiagonal = 0.5 * std::sqrt(3.0) * kDim * voxel;
    std::vector<std::size_t> changed(leaves.size(), 0);
    parallelPhase(interrupter, "Closed parts: winding number", leaves.size(), 8, [&](std::size_t b, std::size_t e) {
        for (std::size_t n = b; n < e; ++n) {
            Leaf& leaf = *leaves[n];
            // a voxel's nearest point lies within reach + slack of it (dist
            // >= eq. (3) - slack); if no gated point is that near any voxel
            // of the leaf, none passes the gate
            const openvdb::Vec3d lc = xform.indexToWorld(leaf.origin().asVec3d() + openvdb::Vec3d(3.5));
            double dc2 = 0;
            gatedTree->nearest(Vec3(lc.x(), lc.y(), lc.z()), dc2);
            if (std::sqrt(dc2) > halfDiagonal + reach + sdf.distanceSlack()) continue;
            for (auto it = leaf.beginValueOn(); it; ++it) {
                const double d = double(*it) + eps;
                if (!(d > 0) || !(d < reach)) continue;
                const openvdb::Vec3d w = xform.indexToWorld(it.getCoord());
                const Vec3 x(w.x(), w.y(), w.z());
                std::uint32_t i0 = recorded[n] ? recorded[n]->at(int(it.pos())) : kNoPoint;
                double d0 = 0;
                if (i0 == kNoPoint && plane.nearest(x, 1, &i0, &d0) == 0) continue;
                const std::int32_t c = gate[i0];
                if (c < 0) continue;  // a leaf, or no closed part near
                // plainly in front of that point's plane: outside (most seen voxels; w is not asked)
                const Vec3 r = x - surface[std::size_t(c)];
                if (oriented[std::size_t(c)].dot(r) > kFrontCosine * r.norm()) continue;
                if (!((*winding)(x) > kWindingInside)) continue;
                storeInBand(it, float(-d - eps), fBand);
                ++changed[n];
            }
        }
    });
    return std::accumulate(changed.begin(), changed.end(), std::size_t(0));
}

}  // namespace

namespace {

// The rank of `offset` among the voxels a mask holds: its set bits below it.
std::size_t rankIn(const openvdb::util::NodeMask<3>& mask, int offset) {
    using Word = openvdb::Index64;
    const int word = offset >> 6;
    std::size_t rank = 0;
    for (int w = 0; w < word; ++w) rank += std::size_t(__builtin_popcountll(mask.getWord<Word>(openvdb::Index(w))));
    rank += std::size_t(__builtin_popcountll(mask.getWord<Word>(openvdb::Index(word)) & ((Word(1) << (offset & 63)) - 1)));
    return rank;
}

}  // namespace

std::uint32_t BandNearest::Leaf::at(int offset) const {
    if (!recorded.isOn(openvdb::Index(offset))) return kNoPoint;
    return nearest[rankIn(recorded, offset)];
}

const std::uint32_t* BandNearest::Leaf::neighboursAt(int offset, std::size_t count) const {
    if (!searched.isOn(openvdb::Index(offset))) return nullptr;
    return neighbours.data() + rankIn(searched, offset) * count;
}

double solidNeighboursReach(double wall) {
    // correction 2 takes dist from the stored float, |f + eps|, a few float
    // ulps from the double the distance pass had; a voxel it asks that was
    // not kept is searched again (the same answer)
    return wall * (1 + 1e-6) + 1e-9;
}

double solidNearestReach(double wall, double voxel) {
    return kWindingReach * wall + voxel;
}

double solidWall(double eps, double voxel, const std::vector<double>& spacing) {
    double h = 0;
    if (!spacing.empty()) {
        std::vector<double> s = spacing;
        const std::size_t q = std::min(s.size() - 1, std::size_t(kWallQuantile * double(s.size())));
        std::nth_element(s.begin(), s.begin() + std::ptrdiff_t(q), s.end());
        h = s[q];
    }
    return std::max({eps, 2.0 * voxel, kWallSpacings * h});
}

SolidSignStats makeClosedPartsSolid(FloatTree& tree, const openvdb::math::Transform& xform,
                                    const CloudSdf& sdf, double band, const BandNearest* nearest,
                                    openvdb::util::NullInterrupter* interrupter) {
    SolidSignStats stats;
    const double eps = sdf.settings().eps;
    const double voxel = xform.voxelSize()[0];
    const PlaneDistance& plane = sdf.surfaceDistance().plane();
    const double wall = stats.wall = solidWall(eps, voxel, plane.spacing());
    const float fBand = float(band);

    std::vector<Leaf*> leaves;
    tree.getNodes(leaves);
    if (leaves.empty()) return stats;
    // a fixed order (the tree's own is fixed too; sorting makes it explicit)
    std::sort(leaves.begin(), leaves.end(), [](const Leaf* a, const Leaf* b) { return a->origin() < b->origin(); });
    // the distance pass's nearest points, leaf by leaf (null where none)
    std::vector<const BandNearest::Leaf*> recorded(leaves.size(), nullptr);
    if (nearest) {
        std::vector<const BandNearest::Leaf*> byOrigin;
        for (const BandNearest::Leaf& l : nearest->leaves) byOrigin.push_back(&l);
        std::sort(byOrigin.begin(), byOrigin.end(),
                  [](const BandNearest::Leaf* a, const BandNearest::Leaf* b) { return a->origin < b->origin; });
        for (std::size_t n = 0, m = 0; n < leaves.size(); ++n) {
            while (m < byOrigin.size() && byOrigin[m]->origin < leaves[n]->origin()) ++m;
            if (m < byOrigin.size() && byOrigin[m]->origin == leaves[n]->origin()) recorded[n] = byOrigin[m];
        }
    }
    std::uint32_t emptyCount = 0;
    const Lattice lattice = serialPhase(interrupter, "Enclosed regions: lattice",
                                        [&] { return Lattice(leaves, emptyCount); });

    // 1. Regions beyond the wall. f = s d - eps with s = +1 for f > -eps, so
    // the distance is |f + eps|, and a voxel lies beyond the wall, outside,
    // when f > wall - eps.
    Regions beyond(leaves, lattice, emptyCount, float(wall - eps), interrupter);
    // Pockets just beyond the wall, outside, are enclosed too where dist(x)
    // has a local maximum: a region counts when it reaches 2 voxels deeper.
    stats.enclosedVoxels = beyond.fill(eps, fBand, float(wall - eps + 2 * voxel), interrupter);

    // 2. Which surface points lie on a closed part, and their outward normals:
    // the voxel just beyond the wall on each side of the tangent plane.
    const PointCloud& surface = plane.points();
    const std::vector<Vec3>& normals = plane.normals();
    std::vector<Vec3> outward(surface.size(), Vec3::Zero());
    const double probe = wall + 1.5 * voxel;
    enum Side { Unknown, Outside, Inside };
    auto sideAt = [&](const Vec3& q) {
        const Coord ijk = xform.worldToIndexCellCentered(openvdb::Vec3d(q.x(), q.y(), q.z()));
        Coord c;
        if (!lattice.cellOfVoxel(ijk, c)) return Outside;
        const std::size_t cell = lattice.cell(c.x(), c.y(), c.z());
        const std::int32_t leaf = lattice.leaf[cell];
        if (leaf < 0) return beyond.emptyEnclosed(cell) ? Inside : Outside;
        const int offset = int(Leaf::coordToOffset(ijk));
        const float f = leaves[std::size_t(leaf)]->getValue(offset);
        if (f > float(wall - eps)) return Outside;  // beyond the wall, not enclosed (those are negative now)
        if (f <= -float(wall + eps)) return Inside;
        return Unknown;                              // in a wall
    };
    std::vector<char> closed(surface.size(), 0);
    parallelPhase(interrupter, "Closed parts: normals", surface.size(), 256, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
            const Vec3& n = normals[j];
            if (!(n.squaredNorm() > 0)) continue;
            const Side plus = sideAt(surface[j] + probe * n);
            const Side minus = sideAt(surface[j] - probe * n);
            if (plus == Outside && minus == Inside) outward[j] = n;
            else if (plus == Inside && minus == Outside) outward[j] = -n;
            else continue;
            closed[j] = 1;
        }
    });
    for (char c : closed) stats.closedPoints += std::size_t(c);

    // 3. Voxels in the wall near a closed part: the sign of the weighted
    // oriented plane distance of their nearest surface points, where the
    // nearest point's own plane agrees and the planes account for at least
    // half of the distance (a plane tilted by sparse sampling does neither).
    const std::vector<double>& spacing = plane.spacing();
    const int k = plane.settings().queryNeighbors;
    const double width = plane.settings().weightWidth;
    // the distance pass's k nearest, where it kept them for these voxels
    const std::size_t kept = std::min(std::size_t(k), surface.size());
    const bool reuse = nearest && nearest->neighbourCount == kept && kept > 0;
    std::vector<std::size_t> changed(leaves.size(), 0);
    if (stats.closedPoints > 0)
        parallelPhase(interrupter, "Closed parts: sign under the surface", leaves.size(), 8,
                      [&](std::size_t b, std::size_t e) {
            std::uint32_t idx[32];
            double d2[32];
            for (std::size_t n = b; n < e; ++n) {
                Leaf& leaf = *leaves[n];
                for (auto it = leaf.beginValueOn(); it; ++it) {
                    const float f = *it;
                    const double d = std::abs(double(f) + eps);
                    if (!(d < wall)) continue;
                    const openvdb::Vec3d w = xform.indexToWorld(it.getCoord());
                    const Vec3 x(w.x(), w.y(), w.z());
                    const std::uint32_t* known =
                        reuse && recorded[n] ? recorded[n]->neighboursAt(int(it.pos()), kept) : nullptr;
                    std::size_t found = kept;
                    if (known) {
                        // the same points and squared distances as the search below
                        for (std::size_t i = 0; i < kept; ++i) {
                            idx[i] = known[i];
                            const Vec3& p = surface[known[i]];
                            d2[i] = treeSquaredDistance(x, p.x(), p.y(), p.z());
                        }
                    } else {
                        found = plane.nearest(x, std::size_t(k), idx, d2);
                    }
                    if (found == 0 || !closed[idx[0]]) continue;
                    const Vec3& p0 = surface[idx[0]];
                    const Vec3& n0 = outward[idx[0]];
                    const double h = spacing[idx[0]];
                    const double inv = h > 0 ? 1.0 / (width * width * h * h) : 0.0;
                    double sum = 0, weight = 0;
                    for (std::size_t i = 0; i < found; ++i) {
                        if (!closed[idx[i]]) continue;
                        const Vec3 q = surface[idx[i]] - p0;
                        if (i > 0 && std::abs(n0.dot(q)) > 0.5 * q.norm()) continue;  // another sheet
                        const double wi = std::exp(-(d2[i] - d2[0]) * inv);
                        sum += wi * outward[idx[i]].dot(x - surface[idx[i]]);
                        weight += wi;
                    }
                    const double s = sum / weight, s0 = n0.dot(x - p0);
                    if (!(s * s0 > 0) || !(std::abs(s) >= kPlaneShare * d)) continue;
                    const int sign = s > 0 ? 1 : -1;
                    if (sign == (double(f) > -eps ? 1 : -1)) continue;
                    storeInBand(it, float(sign * d - eps), fBand);
                    ++changed[n];
                }
            }
        });
    stats.wallVoxelsChanged = std::accumulate(changed.begin(), changed.end(), std::size_t(0));

    // 4. Voxels under a closed part that HPR still calls seen: the winding
    // number of the oriented surface points decides.
    if (!(nearest && nearest->within >= kWindingReach * wall)) recorded.assign(leaves.size(), nullptr);
    stats.windingVoxelsChanged =
        windVoxels(leaves, recorded, xform, sdf, outward, closed, wall, fBand, interrupter);

    // 5. What is still enclosed, above zero, is inside too: small bubbles in
    // the wall where a gap between points leaves dist(x) > eps.
    Regions positive(leaves, lattice, emptyCount, 0.0f, interrupter);
    stats.enclosedVoxels += positive.fill(eps, fBand, 0.0f, interrupter);
    return stats;
}

}  // namespace cloudsdf
