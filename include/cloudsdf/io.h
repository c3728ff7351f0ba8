#pragma once
// Stage 0: reading and writing point clouds.
#include "cloudsdf/cloud.h"

#include <string>

namespace cloudsdf {

/// Read the vertex positions of a point cloud, in its own units.
/// Formats, chosen by extension (case-insensitive):
///  - .ply: ascii, binary_little_endian, binary_big_endian; x y z of any
///    scalar type; other properties (colours, normals) and other elements
///    (faces) are skipped.
///  - .pcd: through PCL (ascii, binary, binary_compressed).
///  - .xyz .txt .csv .pts: one point a line, 3 or more columns separated by
///    white space or commas; the first three are x y z; lines starting with
///    '#' and a non-numeric header line are skipped. The header may only be
///    the first line that is not a comment; a .pts file may instead start
///    with its point count alone on that line.
/// Points with a NaN or infinite coordinate make the file invalid.
/// @throw IoError    the file is missing or unreadable
/// @throw InputError malformed, truncated, no points, non-finite coordinates,
///                   unknown extension. Messages name the file.
PointCloud readCloud(const std::string& path);

/// Write points as binary little-endian PLY (float x y z), atomically
/// (through AtomicFile: a failed write leaves no file behind).
/// @throw IoError the directory is missing or unwritable, or the write failed
void writeCloudPly(const std::string& path, const PointCloud& points);

}  // namespace cloudsdf
