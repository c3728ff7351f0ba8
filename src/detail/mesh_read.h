#pragma once
// Internal: the mesh readers (OBJ, OFF, STL in src/mesh_read.cpp; PLY in
// src/io.cpp beside the PLY cloud reader, whose header parser it shares).
// Our own, not OpenMesh's: see docs/hardening.md. Not part of the public API.
#include "cloudsdf/mesh.h"

#include <string>
#include <string_view>

namespace cloudsdf::detail {

/// The faces of a mesh file's bytes as triangles (polygons fanned), vertices
/// as stored (not merged). The format comes from `ext` (".obj", ".off",
/// ".ply", ".stl"). Every count is checked against the bytes present, every
/// face index against the vertex count.
/// @throw InputError naming `path` and the problem
TriangleMesh readMeshBytes(const std::string& path, std::string_view data, const std::string& ext);

/// PLY (ascii or binary): the vertex element's x y z, the face element's
/// vertex_indices (or vertex_index) lists.
TriangleMesh readPlyMesh(const std::string& path, std::string_view data);

}  // namespace cloudsdf::detail
