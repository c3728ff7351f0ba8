// The .off mesh reader (src/mesh_read.cpp, src/io.cpp for PLY).
#include "fuzz_reader.h"
#include "detail/mesh_read.h"

CLOUDSDF_FUZZ_READER([](std::string_view b) { cloudsdf::detail::readMeshBytes("fuzz.off", b, ".off"); })
