// The .vdb reader (src/vdb_check.cpp, readVolume in src/volume.cpp) with its
// points. OpenVDB reads from a path, so the bytes go to an in-memory file
// (memfd) first, named by /proc/self/fd.
#include "fuzz_reader.h"

#include <cloudsdf/volume.h>

#include <openvdb/openvdb.h>

#include <string>
#include <sys/mman.h>
#include <unistd.h>

namespace {
int memoryFile() {
    static const int fd = memfd_create("fuzz.vdb", 0);
    return fd;
}
void readVdb(std::string_view bytes) {
    static const bool once = (openvdb::initialize(), true);
    (void)once;
    const int fd = memoryFile();
    if (fd < 0 || ftruncate(fd, 0) != 0 || pwrite(fd, bytes.data(), bytes.size(), 0) != ssize_t(bytes.size()))
        __builtin_trap();
    cloudsdf::readVolume("/proc/self/fd/" + std::to_string(fd), true);
}
}  // namespace

CLOUDSDF_FUZZ_READER(readVdb)
