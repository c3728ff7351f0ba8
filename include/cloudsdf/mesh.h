#pragma once
// Stage 7: triangle meshes of the zero level set (OpenVDB volumeToMesh), and
// mesh files (own readers, OpenMesh writers).
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"

#include <openvdb/openvdb.h>

#include <array>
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

}  // namespace cloudsdf
