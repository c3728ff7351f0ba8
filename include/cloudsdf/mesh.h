#pragma once
// Stage 7: triangle meshes of the zero level set (OpenVDB volumeToMesh), mesh
// files (own readers, OpenMesh writers), and the utilities every later stage
// measures and samples a mesh with (topology, area, volume, components,
// unit-sphere fit, area-uniform samples).
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"

#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace cloudsdf {

struct SdfVolume;

/// A plain indexed triangle mesh; OpenMesh types stay inside mesh.cpp.
struct TriangleMesh {
    std::vector<Vec3> vertices;              ///< #V positions
    std::vector<std::array<int, 3>> triangles; ///< #F vertex indices, outward (counter-clockwise seen from outside)
};

/// The iso-surface of any level-set grid (inside negative) as triangles in
/// the grid's world coordinates: quads split along the shorter diagonal,
/// outward-oriented, degenerate triangles dropped; empty where the grid has
/// no surface at `iso`. What extractMesh, eval and measure all mesh with.
/// @throw ValueError adaptivity outside [0, 1]
TriangleMesh meshLevelSet(const openvdb::FloatGrid& grid, double iso = 0.0, double adaptivity = 0.0);

/// The iso-surface of the volume's "sdf" grid (meshLevelSet), in cloud units
/// unless settings.normalized; closed and outward-oriented.
/// @throw InputError the volume has no surface at that level; ValueError
TriangleMesh extractMesh(const SdfVolume& volume, const MeshSettings& settings = {});

/// Read a mesh (OBJ, OFF, PLY, STL by extension; our own readers, every
/// count and index checked), merging vertices with identical positions (OBJ
/// files split them at UV seams).
/// @throw IoError unreadable; InputError malformed, out-of-range index, no faces
TriangleMesh readMesh(const std::string& path);

/// Write a mesh (PLY, OBJ, OFF, STL by extension) through OpenMesh, atomically.
/// @throw ValueError unknown extension; IoError
void writeMesh(const std::string& path, const TriangleMesh& mesh);

// ---------------------------------------------------------------------------
// Mesh utilities (src/core/mesh_utils.cpp): what eval, measure, synth and the
// bench measure and sample a TriangleMesh with.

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

/// Signed enclosed volume (divergence theorem); positive for a closed,
/// outward-oriented mesh.
double meshVolume(const TriangleMesh& mesh);
/// Connected components (triangles sharing a vertex): one label per triangle,
/// 0 .. count-1, numbered by first triangle. Returns count.
int meshComponents(const TriangleMesh& mesh, std::vector<int>& label);

/// The mesh scaled into the unit sphere: bounding-box centre to the origin,
/// farthest vertex at distance 1. @throw InputError no vertices / one point
TriangleMesh normalizeMesh(const TriangleMesh& mesh);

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
