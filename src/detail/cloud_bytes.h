#pragma once
// Private to the library and its fuzzers: readCloud on bytes already in
// memory (defined in src/core/io.cpp, beside readCloud).
#include "cloudsdf/cloud.h"

#include <string>
#include <string_view>

namespace cloudsdf::detail {

/// A cloud from bytes already in memory, the format from `path`'s extension
/// (.ply .pcd .xyz .txt .csv .pts; `path` only names them). For the fuzzers.
PointCloud readCloudBytes(const std::string& path, std::string_view data);

}  // namespace cloudsdf::detail
