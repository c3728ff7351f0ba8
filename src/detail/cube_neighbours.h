#pragma once
// Private to the library: the k nearest surface points of the voxels of one
// small cube near the surface, for the plane blend of dist(x) (volume.cpp).
//
// Every voxel closer to the surface than blendEnd spacings asks its k
// nearest points (432,000 of spot's voxels: 0.3 s of one core in k-d tree
// searches), and the voxels of a 4^3 cube share nearly all of theirs. So
// the cube gathers, once, every point within a radius of its centre, and a
// row of four voxels along z scans that list together (the x-y part of each
// distance summed once), keeping those within a guess of the k-th distance.
//
// Exact where it answers: the list holds every point within
// radius - |x - centre| of a voxel x, so when its k-th nearest in the list
// lies closer than that, the list's k nearest are the cloud's, with the
// tree's squared distances (treeSquaredDistance), nearest first. Where two
// of the k + 1 nearest are equally near, the tree's order among them is its
// traversal's, so the row leaves that voxel to the tree (false), as it does
// where the list cannot prove the answer.
//
//     CubeNeighbours cube;
//     cube.gather(plane, centre, radius);  // once, at the first voxel that needs it
//     unsigned done = cube.nearestAlongZ(row, want, k, guess2, index, squaredDistance);
#include "cloudsdf/plane_distance.h"

#include <cstdint>
#include <vector>

namespace cloudsdf::detail {

class CubeNeighbours {
public:
    static constexpr int kRow = 4;
    static constexpr std::size_t kMaxK = 32;

    /// Every point of `cloud` within `radius` of `centre`.
    void gather(const PlaneDistance& cloud, const Vec3& centre, double radius);
    bool gathered() const { return gathered_; }
    void clear() { gathered_ = false; }

    /// For the row points flagged in `want` (bit r: x[r]; the row shares x
    /// and y, as voxels along z do): the k (<= kMaxK) nearest points of
    /// x[r], nearest first, as PlaneDistance::nearest gives them, into
    /// index[r] and squaredDistance[r]. guess2[r]: a squared distance
    /// likely to hold k + 1 of them (a smaller one only costs a second
    /// scan). Bit r of the result: x[r]'s answer is there; the caller asks
    /// the tree for the others.
    unsigned nearestAlongZ(const Vec3 (&x)[kRow], unsigned want, std::size_t k, const double (&guess2)[kRow],
                           std::uint32_t (&index)[kRow][kMaxK], double (&squaredDistance)[kRow][kMaxK]) const;

private:
    bool gathered_ = false;
    Vec3 centre_ = Vec3::Zero();
    double radius_ = 0;
    std::vector<double> x_, y_, z_;  // the gathered points, in the tree's order
    std::vector<std::uint32_t> index_;
};

}  // namespace cloudsdf::detail
