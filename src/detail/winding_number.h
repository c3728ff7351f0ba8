#pragma once
// The generalized winding number of an oriented point cloud (Barill, Dickson,
// Schmidt, Levin, Jacobson, "Fast winding numbers for soups and clouds",
// SIGGRAPH 2018), for the solid sign (solid_sign.cpp, step 4):
//
//   w(q) = sum_i a_i n_i . (p_i - q) / (4 pi |p_i - q|^3)
//
// p_i a point, n_i its outward unit normal, a_i the surface area it stands
// for. w is about 1 inside a closed, consistently oriented surface and 0
// outside it; an open sheet alone gives |w| < 1/2 everywhere. Unlike the
// plane of the nearest points, w integrates the whole surface, so a sparse
// or tilted neighbourhood does not decide it.
//
// Barnes-Hut: a k-d tree of the points keeps per node the area-weighted
// centre c, the dipole D = sum a_i n_i and the radius r around c; a node
// farther than beta r from q counts as its dipole, D . (c - q) / (4 pi
// |c - q|^3) (the first-order term of Barill et al.'s expansion), so a query
// costs O(log n). Deterministic: a fixed tree and a fixed visiting order.
//
//     WindingNumber w(points, normals, areas);
//     bool inside = w(q) > 0.5;
//
#include "cloudsdf/cloud.h"

#include <cstdint>
#include <vector>

namespace cloudsdf::detail {

class WindingNumber {
public:
    /// @param points, normals, areas  one entry per point (normals unit
    ///        length and outward; a point with area 0 counts for nothing)
    /// @param beta  a node counts as its dipole beyond beta times its radius
    WindingNumber(const PointCloud& points, const std::vector<Vec3>& normals, const std::vector<double>& areas,
                  double beta = 2.0);

    /// w(q). Thread-safe.
    double operator()(const Vec3& q) const;

private:
    struct Node {
        Vec3 centre = Vec3::Zero();  // area-weighted
        Vec3 dipole = Vec3::Zero();  // sum a_i n_i
        double radius2 = 0;          // squared radius around centre
        std::uint32_t begin = 0, end = 0;  // the node's points: [begin, end) of point_
        std::uint32_t left = 0;      // children left, left + 1; 0 for a leaf
    };
    void build(std::uint32_t n, std::uint32_t begin, std::uint32_t end);

    std::vector<Vec3> point_, dipole_;  // per point, in tree order: p_i and a_i n_i
    std::vector<std::uint32_t> order_;  // while building: tree position -> index into point_
    std::vector<Node> nodes_;
    double beta2_;
};

}  // namespace cloudsdf::detail
