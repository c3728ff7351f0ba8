#include "cloudsdf/solid_sign.h"

#include "detail/phase.h"
#include "detail/point_tree.h"
#include "detail/winding_number.h"

#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

namespace cloudsdf {

using namespace detail;  // parallelPhase, serialPhase, PointTree, WindingNumber

namespace {

using openvdb::Coord;
using openvdb::FloatTree;
using Leaf = FloatTree::LeafNodeType;
constexpr int kDim = 8;                  // voxels along a leaf's edge
constexpr int kVoxels = kDim * kDim * kDim;
constexpr std::uint16_t kNone = 0xffff;  // a voxel in no component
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
// inside where w exceeds kWindingInside (docs/parameters.md, "Sign"); w is
// not asked where the voxel lies within 37 degrees of that point's outward
// normal (kFrontCosine): plainly outside, and most of the seen voxels.
constexpr int kVoteViews = 3;
constexpr double kVoteAgreement = 0.5;
constexpr int kGateNeighbors = 6;
constexpr double kWindingReach = 2.0;
constexpr double kWindingInside = 0.5;
constexpr double kFrontCosine = 0.8;

int offsetOf(int x, int y, int z) { return (x * kDim + y) * kDim + z; }  // LeafNode's layout

// A re-signed value g: kept, active, inside the band; beyond it clamped to
// +-band and switched off, as buildVolume leaves such voxels.
void storeInBand(Leaf::ValueOnIter& it, float g, float band) {
    if (std::abs(g) < band) it.setValue(g);
    else {
        it.setValue(g > 0 ? band : -band);
        it.setValueOff();
    }
}

// The open voxels of one leaf (f above the wall) in 6-connected components.
struct LeafLabels {
    std::uint32_t count = 0;           // components in this leaf
    std::uint32_t first = 0;           // id of the first, global
    std::vector<std::uint16_t> label;  // per voxel; empty: all open, one component
    std::uint16_t at(int offset) const { return label.empty() ? std::uint16_t(0) : label[offset]; }
};

LeafLabels labelLeaf(const Leaf& leaf, float openAbove) {
    LeafLabels out;
    const float* v = leaf.buffer().data();
    int open = 0;
    for (int i = 0; i < kVoxels; ++i) open += v[i] > openAbove;
    if (open == 0) return out;
    out.count = 1;
    if (open == kVoxels) return out;
    out.label.assign(kVoxels, kNone);
    std::uint16_t next = 0;
    std::array<std::uint16_t, kVoxels> stack;
    for (int seed = 0; seed < kVoxels; ++seed) {
        if (!(v[seed] > openAbove) || out.label[seed] != kNone) continue;
        int top = 0;
        stack[top++] = std::uint16_t(seed);
        out.label[seed] = next;
        while (top > 0) {
            const int i = stack[--top];
            const int x = i >> 6, y = (i >> 3) & 7, z = i & 7;
            const int nb[6][3] = {{x - 1, y, z}, {x + 1, y, z}, {x, y - 1, z},
                                  {x, y + 1, z}, {x, y, z - 1}, {x, y, z + 1}};
            for (const auto& c : nb) {
                if (c[0] < 0 || c[0] >= kDim || c[1] < 0 || c[1] >= kDim || c[2] < 0 || c[2] >= kDim) continue;
                const int j = offsetOf(c[0], c[1], c[2]);
                if (v[j] > openAbove && out.label[j] == kNone) {
                    out.label[j] = next;
                    stack[top++] = std::uint16_t(j);
                }
            }
        }
        ++next;
    }
    out.count = next;
    return out;
}

// The leaves on a dense lattice of leaf positions, one empty cell of margin
// on every side, and the 6-connected components of its empty cells.
struct Lattice {
    Coord lo;                  // leaf position (origin / 8) of cell (1, 1, 1)
    int nx = 0, ny = 0, nz = 0;
    std::vector<std::int32_t> leaf;   // leaf index, or -1 for an empty cell
    std::vector<std::uint32_t> empty; // empty cells: their component

    std::size_t cell(int i, int j, int k) const { return (std::size_t(i) * ny + j) * nz + k; }

    Lattice(const std::vector<Leaf*>& leaves, std::uint32_t& emptyCount) {
        Coord mn = leaves.front()->origin(), mx = mn;
        for (const Leaf* l : leaves) {
            mn.minComponent(l->origin());
            mx.maxComponent(l->origin());
        }
        lo = Coord(mn.x() / kDim, mn.y() / kDim, mn.z() / kDim);  // origins are multiples of 8
        nx = (mx.x() - mn.x()) / kDim + 3;
        ny = (mx.y() - mn.y()) / kDim + 3;
        nz = (mx.z() - mn.z()) / kDim + 3;
        leaf.assign(std::size_t(nx) * ny * nz, -1);
        for (std::size_t n = 0; n < leaves.size(); ++n) {
            const Coord c = cellOf(leaves[n]->origin());
            leaf[cell(c.x(), c.y(), c.z())] = std::int32_t(n);
        }
        // components of the empty cells, by a flood from each unlabelled one
        empty.assign(leaf.size(), 0);
        std::vector<char> seen(leaf.size(), 0);
        std::vector<std::size_t> stack;
        emptyCount = 0;
        for (std::size_t s = 0; s < leaf.size(); ++s) {
            if (leaf[s] >= 0 || seen[s]) continue;
            seen[s] = 1;
            stack.push_back(s);
            while (!stack.empty()) {
                const std::size_t c = stack.back();
                stack.pop_back();
                empty[c] = emptyCount;
                const int i = int(c / (std::size_t(ny) * nz)), j = int(c / nz % ny), k = int(c % nz);
                const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                                      {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
                for (const auto& q : nb) {
                    if (q[0] < 0 || q[0] >= nx || q[1] < 0 || q[1] >= ny || q[2] < 0 || q[2] >= nz) continue;
                    const std::size_t d = cell(q[0], q[1], q[2]);
                    if (leaf[d] < 0 && !seen[d]) {
                        seen[d] = 1;
                        stack.push_back(d);
                    }
                }
            }
            ++emptyCount;
        }
    }
    // lattice cell of a leaf origin
    Coord cellOf(const Coord& origin) const {
        return Coord(origin.x() / kDim - lo.x() + 1, origin.y() / kDim - lo.y() + 1,
                     origin.z() / kDim - lo.z() + 1);
    }
    // lattice cell holding voxel ijk, or false outside the lattice
    bool cellOfVoxel(const Coord& ijk, Coord& c) const {
        auto floorDiv = [](int a) { return a >= 0 ? a / kDim : -((-a + kDim - 1) / kDim); };
        c = Coord(floorDiv(ijk.x()) - lo.x() + 1, floorDiv(ijk.y()) - lo.y() + 1, floorDiv(ijk.z()) - lo.z() + 1);
        return c.x() >= 0 && c.x() < nx && c.y() >= 0 && c.y() < ny && c.z() >= 0 && c.z() < nz;
    }
};

// Face voxels: for axis a and side (0: low, 1: high), the 64 offsets.
std::array<int, 64> faceOffsets(int axis, int side) {
    std::array<int, 64> out{};
    const int w = side ? kDim - 1 : 0;
    int n = 0;
    for (int u = 0; u < kDim; ++u)
        for (int v = 0; v < kDim; ++v) {
            int c[3];
            c[axis] = w;
            c[(axis + 1) % 3] = u;
            c[(axis + 2) % 3] = v;
            out[n++] = offsetOf(c[0], c[1], c[2]);
        }
    return out;
}


// Components of the voxels above `openAbove` (6-connected, across leaf faces
// and through the empty space between leaves), and which are enclosed: not
// connected to the lattice's margin.
class Regions {
public:
    Regions(const std::vector<Leaf*>& leaves, const Lattice& lattice, std::uint32_t emptyCount,
            float openAbove, openvdb::util::NullInterrupter* interrupter)
        : leaves_(leaves), lattice_(lattice), openAbove_(openAbove), labels_(leaves.size()) {
        parallelPhase(interrupter, "Enclosed regions: labels", leaves.size(), 16, [&](std::size_t b, std::size_t e) {
            for (std::size_t n = b; n < e; ++n) labels_[n] = labelLeaf(*leaves[n], openAbove);
        });
        std::uint32_t ids = emptyCount;
        for (LeafLabels& l : labels_) {
            l.first = ids;
            ids += l.count;
        }
        parent_.resize(ids);
        std::iota(parent_.begin(), parent_.end(), 0u);
        serialPhase(interrupter, "Enclosed regions: union", [&] { joinAcrossFaces(); });
        outside_ = parent_[lattice.empty[lattice.cell(0, 0, 0)]];
    }
    bool open(std::size_t leaf, int offset) const { return leaves_[leaf]->getValue(offset) > openAbove_; }
    /// an open voxel's region is enclosed
    bool enclosed(std::size_t leaf, int offset) const {
        return parent_[labels_[leaf].first + labels_[leaf].at(offset)] != outside_;
    }
    bool emptyEnclosed(std::size_t cell) const { return parent_[lattice_.empty[cell]] != outside_; }

    /// Enclosed open voxels are inside: f = -d - eps = -f - 2 eps, in the
    /// regions whose largest f exceeds `deeper`. Returns how many.
    std::size_t fill(double eps, float band, float deeper, openvdb::util::NullInterrupter* interrupter) {
        // each region's largest value: per leaf, then per root in leaf order
        std::vector<float> peak(parent_.size(), -std::numeric_limits<float>::infinity());
        for (std::size_t n = 0; n < leaves_.size(); ++n) {
            if (labels_[n].count == 0) continue;
            const float* v = leaves_[n]->buffer().data();
            for (int i = 0; i < kVoxels; ++i)
                if (v[i] > openAbove_) {
                    float& p = peak[parent_[labels_[n].first + labels_[n].at(i)]];
                    p = std::max(p, v[i]);
                }
        }
        std::vector<std::size_t> flipped(leaves_.size(), 0);
        parallelPhase(interrupter, "Enclosed regions: fill", leaves_.size(), 16, [&](std::size_t b, std::size_t e) {
            for (std::size_t n = b; n < e; ++n) {
                if (labels_[n].count == 0) continue;
                Leaf& leaf = *leaves_[n];
                for (int i = 0; i < kVoxels; ++i) {
                    if (!open(n, i) || !enclosed(n, i)) continue;
                    if (!(peak[parent_[labels_[n].first + labels_[n].at(i)]] > deeper)) continue;
                    const float g = -leaf.getValue(i) - float(2 * eps);
                    if (g > -band) leaf.setValueOn(i, g);
                    else leaf.setValueOff(i, -band);
                    ++flipped[n];
                }
            }
        });
        return std::accumulate(flipped.begin(), flipped.end(), std::size_t(0));
    }

private:
    std::uint32_t find(std::uint32_t a) {
        while (parent_[a] != a) a = parent_[a] = parent_[parent_[a]];
        return a;
    }
    // the smaller root wins: the representatives do not depend on the order
    void join(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a < b) parent_[b] = a;
        else if (b < a) parent_[a] = b;
    }
    void joinAcrossFaces() {
        std::array<std::array<int, 64>, 6> faces;
        for (int a = 0; a < 3; ++a)
            for (int side = 0; side < 2; ++side) faces[a * 2 + side] = faceOffsets(a, side);
        for (std::size_t n = 0; n < leaves_.size(); ++n) {
            const LeafLabels& L = labels_[n];
            if (L.count == 0) continue;
            const Coord c = lattice_.cellOf(leaves_[n]->origin());
            for (int a = 0; a < 3; ++a)
                for (int side = 0; side < 2; ++side) {
                    Coord q = c;
                    q[a] += side ? 1 : -1;
                    const std::size_t qc = lattice_.cell(q.x(), q.y(), q.z());
                    const std::array<int, 64>& mine = faces[a * 2 + side];
                    const std::int32_t m = lattice_.leaf[qc];
                    if (m < 0) {
                        for (int f : mine)
                            if (open(n, f)) join(L.first + L.at(f), lattice_.empty[qc]);
                    } else if (side == 1 && labels_[m].count > 0) {
                        const LeafLabels& M = labels_[m];
                        const std::array<int, 64>& theirs = faces[a * 2];
                        for (int f = 0; f < 64; ++f)
                            if (open(n, mine[f]) && open(std::size_t(m), theirs[f]))
                                join(L.first + L.at(mine[f]), M.first + M.at(theirs[f]));
                    }
                }
        }
        for (std::uint32_t i = 0; i < parent_.size(); ++i) find(i);  // flatten: read-only from here
    }

    const std::vector<Leaf*>& leaves_;
    const Lattice& lattice_;
    float openAbove_;
    std::vector<LeafLabels> labels_;
    std::vector<std::uint32_t> parent_;
    std::uint32_t outside_ = 0;
};

}  // namespace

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
                                    const CloudSdf& sdf, double band,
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
                    const std::size_t found = plane.nearest(x, std::size_t(k), idx, d2);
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
    // number of the oriented surface points decides. A point is oriented
    // when step 2 found it on a closed part, or when the views that see it
    // agree on which side of its tangent plane they lie (a leaf is seen from
    // both sides and stays out: it adds nothing to w and decides no voxel).
    {
        const VisibilityModel& vis = sdf.visibility();
        std::vector<std::int32_t> toSurface(sdf.points().size(), -1);
        const std::vector<int>& surfaceIndex = vis.surfaceIndices();
        for (std::size_t j = 0; j < surfaceIndex.size(); ++j) toSurface[std::size_t(surfaceIndex[j])] = std::int32_t(j);
        std::vector<double> votes(surface.size(), 0), weights(surface.size(), 0);
        std::vector<int> views(surface.size(), 0);
        for (int v = 0; v < vis.viewCount(); ++v) {
            const Vec3& c = vis.viewpoints()[std::size_t(v)];
            for (int i : vis.surfaceVisible(v)) {
                const std::size_t j = std::size_t(toSurface[std::size_t(i)]);
                ++views[j];
                const Vec3 toView = (c - surface[j]).normalized();
                const double cosine = normals[j].dot(toView);
                votes[j] += cosine;
                weights[j] += std::abs(cosine);
            }
        }
        std::vector<Vec3> oriented(surface.size(), Vec3::Zero());
        std::vector<double> area(surface.size(), 0.0);
        std::vector<char> confident(surface.size(), 0);
        for (std::size_t j = 0; j < surface.size(); ++j) {
            if (closed[j]) {
                oriented[j] = outward[j];
                confident[j] = 1;
            } else if (normals[j].squaredNorm() > 0 && views[j] >= kVoteViews &&
                       votes[j] != 0) {
                oriented[j] = votes[j] > 0 ? normals[j] : Vec3(-normals[j]);
                confident[j] = std::abs(votes[j]) >= kVoteAgreement * weights[j];
            } else continue;
            area[j] = spacing[j] * spacing[j];
        }
        const WindingNumber winding(surface, oriented, area);
        // per surface point: the first confident point among it and its
        // nearest neighbours (-1: none), the gate of the voxels it is
        // nearest to; and a tree of the gated points, to skip whole leaves
        // (a leaf blade far from any closed part)
        std::vector<std::int32_t> gate(surface.size(), -1);
        parallelPhase(interrupter, "Closed parts: gate", surface.size(), 256, [&](std::size_t b, std::size_t e) {
            std::uint32_t idx[32];
            double d2[32];
            for (std::size_t j = b; j < e; ++j) {
                const std::size_t found = plane.nearest(surface[j], std::size_t(kGateNeighbors), idx, d2);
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
        const double reach = kWindingReach * wall;
        const double halfDiagonal = 0.5 * std::sqrt(3.0) * kDim * voxel;
        std::vector<std::size_t> flippedByWinding(leaves.size(), 0);
        if (!gated.empty()) {
            const PointTree gatedTree(std::move(gated));
            parallelPhase(interrupter, "Closed parts: winding number", leaves.size(), 8,
                          [&](std::size_t b, std::size_t e) {
                for (std::size_t n = b; n < e; ++n) {
                    Leaf& leaf = *leaves[n];
                    // a voxel's nearest point lies within reach + slack of it
                    // (dist >= eq. (3) - slack); if no gated point is that
                    // near any voxel of the leaf, none passes the gate
                    const openvdb::Vec3d lc = xform.indexToWorld(leaf.origin().asVec3d() + openvdb::Vec3d(3.5));
                    double dc2 = 0;
                    gatedTree.nearest(Vec3(lc.x(), lc.y(), lc.z()), dc2);
                    if (std::sqrt(dc2) > halfDiagonal + reach + sdf.distanceSlack()) continue;
                    for (auto it = leaf.beginValueOn(); it; ++it) {
                        const double d = double(*it) + eps;
                        if (!(d > 0) || !(d < reach)) continue;
                        const openvdb::Vec3d w = xform.indexToWorld(it.getCoord());
                        const Vec3 x(w.x(), w.y(), w.z());
                        std::uint32_t i0 = 0;
                        double d0 = 0;
                        if (plane.nearest(x, 1, &i0, &d0) == 0) continue;
                        const std::int32_t c = gate[i0];
                        if (c < 0) continue;  // a leaf, or no closed part near
                        // plainly in front of that point's plane: outside (most seen voxels; w is not asked)
                        const Vec3 r = x - surface[std::size_t(c)];
                        if (oriented[std::size_t(c)].dot(r) > kFrontCosine * r.norm()) continue;
                        if (!(winding(x) > kWindingInside)) continue;
                        storeInBand(it, float(-d - eps), fBand);
                        ++flippedByWinding[n];
                    }
                }
            });
        }
        stats.windingVoxelsChanged = std::accumulate(flippedByWinding.begin(), flippedByWinding.end(), std::size_t(0));
    }

    // 5. What is still enclosed, above zero, is inside too: small bubbles in
    // the wall where a gap between points leaves dist(x) > eps.
    Regions positive(leaves, lattice, emptyCount, 0.0f, interrupter);
    stats.enclosedVoxels += positive.fill(eps, fBand, 0.0f, interrupter);
    return stats;
}

}  // namespace cloudsdf
