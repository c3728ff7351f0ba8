#pragma once
// Internal: the PCD reader lives in the PCL-facing object library (src/pcl/)
// so that PCL's headers stay out of src/io.cpp. Not part of the public API.
#include "cloudsdf/cloud.h"

#include <string>
#include <string_view>

namespace cloudsdf::detail {

/// Read the x y z fields of a .pcd file (ascii, binary or binary_compressed)
/// through pcl::PCDReader, in the file's own units, as doubles. Nothing is
/// dropped silently: NaN/Inf points (PCL's "missing" marker in organized
/// clouds) and malformed ascii lines are errors, not skipped or zeroed.
/// @throw IoError    missing or unreadable file
/// @throw InputError malformed, truncated, no points, no x/y/z field,
///                   non-finite coordinates. Messages name the file.
PointCloud readPcd(const std::string& path);

// Shared by all readers (defined in src/io.cpp), so every format reports
// file-system errors in the same words.

/// The whole file as bytes. @throw IoError "<path>: cannot open: <strerror>"
/// (also for directories) or "<path>: cannot read: <strerror>".
std::string readWholeFile(const std::string& path);

/// Parse all of `token` as a decimal number (locale-independent; accepts a
/// leading '+', "nan" and "inf"). False if any character is left over.
bool parseNumber(std::string_view token, double& value);

}  // namespace cloudsdf::detail
