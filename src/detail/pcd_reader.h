#pragma once
// Internal: the PCD reader (src/core/pcd_reader.cpp). Not part of the public API.
#include "cloudsdf/cloud.h"

#include <string>
#include <string_view>

namespace cloudsdf::detail {

/// Read the x y z fields of a .pcd file (ascii, binary or binary_compressed),
/// in the file's own units, as doubles. Parsed here, not by PCL: every count,
/// size and offset of the header is checked against the bytes present before
/// anything is allocated. Nothing is dropped silently: NaN/Inf points (PCL's
/// "missing" marker in organized clouds) and malformed ascii lines are errors.
/// @throw IoError    missing or unreadable file
/// @throw InputError malformed, truncated, no points, no x/y/z field,
///                   non-finite coordinates. Messages name the file.
PointCloud readPcd(const std::string& path);

/// The same from bytes already in memory (`path` only names them in errors).
PointCloud readPcdBytes(const std::string& path, std::string_view data);

}  // namespace cloudsdf::detail
