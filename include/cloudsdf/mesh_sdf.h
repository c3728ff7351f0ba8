#pragma once
// The true signed distance of a triangle mesh, the reference that the
// evaluation (issue 5; the paper's Figs. 3 and 4) measures the cloud SDF
// against. (Sampling points on a mesh and its topology are mesh.h's.)
//
// Distance: exact point-to-triangle distance (Ericson, "Real-Time Collision
// Detection", 5.1.5) over a bounding-volume hierarchy, searched nearest box
// first with a box-distance bound, so the answer is the exact minimum.
// Sign: the generalized winding number (Jacobson, Kavan, Sorkine-Hornung,
// "Robust inside-outside segmentation using generalized winding numbers",
// SIGGRAPH 2013), evaluated hierarchically as in Barill et al., "Fast winding
// numbers for soups and clouds" (SIGGRAPH 2018): exact solid angles
// (Van Oosterom-Strackee) for nearby triangles, a first-order dipole for
// far-away clusters. Only the threshold w > 1/2 is used, so the far-field
// approximation never flips a sign except within a hair of the surface.
//
//     MeshSdf truth(mesh);                        // builds the hierarchy once
//     double d = truth(Vec3(0.1, 0.2, 0.3));      // < 0 inside (watertight)
//     if (!truth.isSigned()) ...                  // open mesh: unsigned only
//
#include "cloudsdf/cloud.h"
#include "cloudsdf/mesh.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cloudsdf {

/// Exact distance to a triangle mesh, signed by the winding number when the
/// mesh is watertight. Thread-safe queries; O(log F) expected per distance.
class MeshSdf {
public:
    /// @param mesh  #V vertices, #F triangles (copied), any units
    /// @param windingBeta  far-field criterion of the hierarchical winding
    ///        number: a cluster of radius r is approximated by a dipole when
    ///        the query is farther than beta * r from its centre {2}
    /// @throw InputError no triangles, an index out of range, a non-finite
    ///        vertex, or every triangle degenerate
    /// @throw ValueError windingBeta < 1
    explicit MeshSdf(const TriangleMesh& mesh, double windingBeta = 2.0);
    ~MeshSdf();
    MeshSdf(MeshSdf&&) noexcept;
    MeshSdf& operator=(MeshSdf&&) noexcept;

    /// Exact unsigned distance from x to the nearest triangle, mesh units.
    /// `closest` (optional) receives the nearest surface point.
    double unsignedDistance(const Vec3& x, Vec3* closest = nullptr) const;

    /// Generalized winding number at x: ~1 inside a closed, outward-oriented
    /// mesh, ~0 outside (orientation is normalized: a closed mesh whose
    /// triangles face inwards also gives ~1 inside).
    double windingNumber(const Vec3& x) const;

    /// windingNumber(x) > 1/2.
    bool inside(const Vec3& x) const { return windingNumber(x) > 0.5; }

    /// Signed distance (negative inside) when isSigned(), else the unsigned
    /// distance.
    double operator()(const Vec3& x) const;

    /// True when the mesh is watertight (see MeshTopology).
    bool isSigned() const;
    const MeshTopology& topology() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace cloudsdf
