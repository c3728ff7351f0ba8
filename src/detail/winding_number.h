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
// centre c, the dipole D = sum a_i n_i, the moment M = sum (p_i - c)
// (a_i n_i)^T and the radius r around c; a node farther than beta r from q
// counts as its expansion about c (Barill et al.'s, to second order): with
// d = c - q,
//
//   (D . d + tr M - 3 d^T M d / |d|^2) / (4 pi |d|^3)
//
// so a query costs O(log n). Near a sparse surface the far field decides
// much of w: under the edges of a random cube (tests/test_winding_number.cpp)
// the dipole alone at beta 2 was off from the exact sum by 0.05 on average,
// the expansion at beta 2 by 0.03 and at beta 3 by 0.008; on fandisk sampled
// at 300 points per unit area (four seeds) the dipole alone left 41 of
// 15,105 inside signs wrong, the expansion 22, as many as the exact sum
// (docs/parameters.md, "Sign", session 11). beta 3 with the moment costs
// about 0.02 s of a 1.5 s convert (Corn50 plant 10; docs/performance.md).
// Deterministic: a fixed tree and a fixed visiting order.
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
    /// @param beta  a node counts as its expansion beyond beta times its radius
    WindingNumber(const PointCloud& points, const std::vector<Vec3>& normals, const std::vector<double>& areas,
                  double beta = 3.0);

    /// w(q). Thread-safe.
    double operator()(const Vec3& q) const;

private:
    // What a query reads of every node it meets (48 bytes), apart from
    // what it reads only of the nodes it takes as far (the expansion, 104):
    // a query takes about half the nodes it meets as far, so the split cuts
    // the bytes it walks by a third (docs/performance.md, Session 17).
    struct Node {
        Vec3 centre = Vec3::Zero();  // area-weighted
        double farRadius2 = 0;       // beta^2 times the squared radius around centre
        std::uint32_t begin = 0, end = 0;  // the node's points: [begin, end) of point_
        std::uint32_t left = 0;      // children left, left + 1; 0 for a leaf
    };
    struct Expansion {
        Vec3 dipole = Vec3::Zero();  // sum a_i n_i
        Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();  // sum (p_i - centre) (a_i n_i)^T
        double trace = 0;            // of moment
    };
    static std::uint32_t subtreeNodes(std::uint32_t count);
    void build(std::uint32_t n, std::uint32_t begin, std::uint32_t end, std::uint32_t next);

    std::vector<Vec3> point_, dipole_;  // per point, in tree order: p_i and a_i n_i
    std::vector<double> strength_;      // while building: |a_i n_i|, beside point_
    std::vector<Node> nodes_;
    std::vector<Expansion> expansions_;  // one per node
    double beta2_;
};

}  // namespace cloudsdf::detail
