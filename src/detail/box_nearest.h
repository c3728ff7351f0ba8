#pragma once
// Private to the library: exact nearest surface points for the voxels of a
// small cube, the distance pass's one-nearest searches (volume.cpp).
//
// A volume's band asks the nearest point of millions of voxels, most of
// them far from the cloud (the band reaches 0.1 + 2 eps beyond it), where a
// k-d tree search opens many cells whose points all lie farther than the
// answer. Neighbouring voxels share their candidates, so a cube of voxels
// gathers them once: every point that is the nearest of some x in the cube
// lies within U = max over the corners of |corner - p| of the cube, for any
// point p (|x - p| is convex in x), and on x's side of the bisector of p and
// itself; a point q with the whole cube on p's side (|x - p| < |x - q| for
// every x in it: linear in x, so decided at one corner) is never nearest.
// Against a far sheet that leaves the points under the cube and about a
// cube's width around, whatever the distance. A child cube takes its
// candidates from its parent's, with the same two tests, so a leaf of 8^3
// voxels is searched once in the tree and its eight 4^3 cubes from the
// survivors; each voxel then scans a few dozen points (volume.cpp), a row
// of four voxels along z at once (nearestAlongZ).
//
// Exact: the candidates always include the nearest point of every x in the
// cube whose nearest lies within `cap`, and nearest() compares the same
// squared distances, summed in the same order, as the tree. (Only where two
// points are exactly equally near may it name the other of them.)
//
// Near a medial point (the middle of a sphere, under a wide band) nearly
// every point can be nearest and a cube keeps most of the cloud; a tree
// search per voxel there opens as many, so the cube is still the cheaper
// (docs/performance.md, Session 13: a sphere's whole inside at --band 0.85).
//
//     BoxNearest leaf(plane, centre, half, cap);
//     BoxNearest cube(leaf, childCentre, childHalf);  // a cube inside the leaf
//     if (cube.nearest(x, index, d2)) ...          // else |x - p| >= cap for all p
#include "cloudsdf/plane_distance.h"

#include <cstdint>
#include <vector>

namespace cloudsdf::detail {

class BoxNearest {
public:
    /// The cube of half side `half` round `centre`, its candidates from the
    /// whole cloud (one nearest search and one radius search in its tree).
    BoxNearest(const PlaneDistance& cloud, const Vec3& centre, double half, double cap) {
        assign(cloud, centre, half, cap);
    }
    /// A cube inside `parent`'s (with the same cap), its candidates drawn from the parent's.
    BoxNearest(const BoxNearest& parent, const Vec3& centre, double half) { assign(parent, centre, half); }
    /// An empty cube, to assign() later.
    BoxNearest() = default;

    /// The same as constructing anew, keeping the lists' memory: a caller
    /// that visits cube after cube reuses one (the distance pass visits
    /// 12,000 leaves and eight cubes each on spot, and the heap's lock was
    /// a tenth of its time).
    void assign(const PlaneDistance& cloud, const Vec3& centre, double half, double cap);
    /// `parent` another cube than this one (its list is read while this one's is written).
    void assign(const BoxNearest& parent, const Vec3& centre, double half);

    /// x's nearest point (x inside the cube): its index and squared
    /// distance. False where every point lies at least `cap` from x.
    bool nearest(const Vec3& x, std::uint32_t& index, double& squaredDistance) const;
    /// nearest() for a row of kRow points of the cube that share x and y
    /// (voxels along z): the same answers, each candidate's x-y part summed
    /// once for the row. Bit r of the result: x[r] has a nearest point.
    static constexpr int kRow = 4;
    unsigned nearestAlongZ(const Vec3 (&x)[kRow], std::uint32_t (&index)[kRow],
                           double (&squaredDistance)[kRow]) const;
    /// No point can be nearer than `cap` to any x in the cube.
    bool empty() const { return candidates_.empty(); }
    /// How many points the cube keeps as candidates.
    std::size_t size() const { return candidates_.size(); }

private:
    struct Candidate {
        Candidate() {}  // left unset: keep() sizes the list before it writes it
        Candidate(double x_, double y_, double z_, std::uint32_t i) : x(x_), y(y_), z(z_), index(i) {}
        double x, y, z;
        std::uint32_t index;
    };
    // Appends what of at(0) .. at(count - 1) can be the nearest point in
    // this cube, given that `reference` is a point of the cloud.
    template <class At>
    void keep(std::size_t count, const At& at, const Vec3& reference);
    // |x - c|^2 summed as nanoflann's L2_Simple_Adaptor sums it
    static double treeSquaredDistance(const Vec3& x, const Candidate& c);

    Vec3 centre_;
    double half_ = 0, cap_ = 0;
    std::vector<Candidate> candidates_;  // in the order they were found
    std::vector<std::uint32_t> near_;    // the radius search's answer (scratch)
};

}  // namespace cloudsdf::detail
