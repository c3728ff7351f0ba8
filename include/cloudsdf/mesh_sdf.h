#pragma once
// The true signed distance of a triangle mesh, the reference that the
// evaluation (issue 5; the paper's Figs. 3 and 4) measures the cloud SDF
// against, and area-uniform sampling of points on a mesh.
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

/// Edge-based topology of a triangle mesh (positions are compared by index:
/// merge duplicate positions first, as readMesh does).
struct MeshTopology {
    std::size_t vertices = 0;
    std::size_t triangles = 0;
    std::size_t degenerateTriangles = 0;  ///< repeated index or zero area
    std::size_t boundaryEdges = 0;        ///< edges of exactly one triangle
    std::size_t nonManifoldEdges = 0;     ///< edges of three or more triangles
    std::size_t inconsistentEdges = 0;    ///< two triangles, same direction
    /// Closed, edge-manifold and consistently oriented: the inside is
    /// well defined and the SDF is signed.
    bool watertight() const {
        return triangles > 0 && boundaryEdges == 0 && nonManifoldEdges == 0 &&
               inconsistentEdges == 0;
    }
    /// One line such as "open: 12 boundary edges" or "watertight".
    std::string describe() const;
};

/// Count boundary, non-manifold and inconsistently oriented edges.
MeshTopology checkTopology(const TriangleMesh& mesh);

/// Total area of the triangles, in the mesh's units squared.
double meshArea(const TriangleMesh& mesh);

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

/// `count` points uniformly distributed by area on the mesh, deterministic
/// for a seed (std::mt19937_64 and fixed arithmetic, so the same on every
/// platform). `faces` (optional) receives the triangle of each point.
/// @throw InputError the mesh has no area
PointCloud sampleSurfacePoints(const TriangleMesh& mesh, std::size_t count,
                               std::uint64_t seed,
                               std::vector<int>* faces = nullptr);

/// round(density * area) points (at least one), uniformly by area:
/// `density` in points per unit area of the mesh's units.
/// @throw ValueError density <= 0 or not finite; InputError no area
PointCloud sampleSurfaceDensity(const TriangleMesh& mesh, double density,
                                std::uint64_t seed);

}  // namespace cloudsdf
