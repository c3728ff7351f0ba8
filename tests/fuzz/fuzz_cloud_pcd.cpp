// The point cloud reader on .pcd bytes (src/io.cpp, src/pcd_reader.cpp).
#include "fuzz_reader.h"
#include "detail/cloud_bytes.h"

CLOUDSDF_FUZZ_READER([](std::string_view b) { cloudsdf::detail::readCloudBytes("fuzz.pcd", b); })
