#pragma once
// The solid sign's enclosed regions (solid_sign.cpp, steps 1 and 5): the
// band's voxels above a level, in 6-connected components across leaf faces
// and through the empty space between leaves, and which of them a flood
// from outside the band cannot reach. Per leaf a flood fill of its 512
// voxels, then a union-find across the leaves' faces (the smaller root
// winning, so the labels do not depend on the threads), both in parallel.
//
//     Lattice lattice(leaves, emptyCount);                // leaves sorted by origin
//     Regions beyond(leaves, lattice, emptyCount, level, interrupter);
//     beyond.fill(eps, band, deeper, interrupter);        // enclosed -> inside
//
#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace cloudsdf::detail {

using Leaf = openvdb::FloatTree::LeafNodeType;
constexpr int kLeafDim = 8;  // voxels along a leaf's edge

// The open voxels of one leaf (f above the wall) in 6-connected components.
struct LeafLabels {
    std::uint32_t count = 0;           // components in this leaf
    std::uint32_t first = 0;           // id of the first, global
    std::vector<std::uint16_t> label;  // per voxel; empty: all open, one component
    std::uint16_t at(int offset) const { return label.empty() ? std::uint16_t(0) : label[offset]; }
};

// The leaves on a dense lattice of leaf positions, one empty cell of margin
// on every side, and the 6-connected components of its empty cells.
struct Lattice {
    openvdb::Coord lo;                 // leaf position (origin / 8) of cell (1, 1, 1)
    int nx = 0, ny = 0, nz = 0;
    std::vector<std::int32_t> leaf;    // leaf index, or -1 for an empty cell
    std::vector<std::uint32_t> empty;  // empty cells: their component

    std::size_t cell(int i, int j, int k) const { return (std::size_t(i) * ny + j) * nz + k; }

    /// @param leaves  the band's leaves, not empty; `emptyCount` receives
    ///                the number of components of the empty cells
    Lattice(const std::vector<Leaf*>& leaves, std::uint32_t& emptyCount);
    // lattice cell of a leaf origin
    openvdb::Coord cellOf(const openvdb::Coord& origin) const {
        return openvdb::Coord(origin.x() / kLeafDim - lo.x() + 1, origin.y() / kLeafDim - lo.y() + 1,
                              origin.z() / kLeafDim - lo.z() + 1);
    }
    // lattice cell holding voxel ijk, or false outside the lattice
    bool cellOfVoxel(const openvdb::Coord& ijk, openvdb::Coord& c) const {
        auto floorDiv = [](int a) { return a >= 0 ? a / kLeafDim : -((-a + kLeafDim - 1) / kLeafDim); };
        c = openvdb::Coord(floorDiv(ijk.x()) - lo.x() + 1, floorDiv(ijk.y()) - lo.y() + 1,
                           floorDiv(ijk.z()) - lo.z() + 1);
        return c.x() >= 0 && c.x() < nx && c.y() >= 0 && c.y() < ny && c.z() >= 0 && c.z() < nz;
    }
};

// Components of the voxels above `openAbove` (6-connected, across leaf faces
// and through the empty space between leaves), and which are enclosed: not
// connected to the lattice's margin.
class Regions {
public:
    Regions(const std::vector<Leaf*>& leaves, const Lattice& lattice, std::uint32_t emptyCount,
            float openAbove, openvdb::util::NullInterrupter* interrupter);
    bool open(std::size_t leaf, int offset) const { return leaves_[leaf]->getValue(offset) > openAbove_; }
    /// an open voxel's region is enclosed
    bool enclosed(std::size_t leaf, int offset) const {
        return parent_[labels_[leaf].first + labels_[leaf].at(offset)] != outside_;
    }
    bool emptyEnclosed(std::size_t cell) const { return parent_[lattice_.empty[cell]] != outside_; }

    /// Enclosed open voxels are inside: f = -d - eps = -f - 2 eps, in the
    /// regions whose largest f exceeds `deeper`. Returns how many.
    std::size_t fill(double eps, float band, float deeper, openvdb::util::NullInterrupter* interrupter);

private:
    // the union across faces, in parallel; each region's representative is
    // its smallest id, whatever the threads
    void joinAcrossFaces();

    const std::vector<Leaf*>& leaves_;
    const Lattice& lattice_;
    float openAbove_;
    std::vector<LeafLabels> labels_;
    std::vector<std::uint32_t> parent_;
    std::uint32_t outside_ = 0;
};

}  // namespace cloudsdf::detail
