// The point cloud reader on .xyz bytes (src/io.cpp, src/pcd_reader.cpp).
#include "fuzz_reader.h"
#include "detail/cloud_bytes.h"

CLOUDSDF_FUZZ_READER([](std::string_view b) { cloudsdf::detail::readCloudBytes("fuzz.xyz", b); })
