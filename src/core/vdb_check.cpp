// The structure of a .vdb file, checked before OpenVDB reads it.
//
// OpenVDB's reader trusts every length in the file: a string length becomes
// an allocation (a file shifted by one byte asked for 11.5 GB and took 70 s,
// issue 16), and a descriptor's offsets are followed without a look at the
// file's size. This walks exactly what OpenVDB 10 reads before any tree
// (io/Archive.cc readHeader, MetaMap::readMeta, GridDescriptor::read, the
// per-grid compression flags and grid metadata) and checks each length and
// offset against the bytes present. The trees themselves are not walked
// here; readVolume bounds what they may cost (src/volume.cpp).
#include "detail/vdb_check.h"

#include "cloudsdf/error.h"

#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace cloudsdf::detail {
namespace {

constexpr uint32_t kOldestVersion = 222;  // per-grid compression flags (OpenVDB 3+)
constexpr uint32_t kNewestVersion = 224;  // OPENVDB_FILE_VERSION of OpenVDB 10
constexpr uint32_t kMaxString = 1u << 20;

struct Cursor {
    const std::string& path;
    const std::string& data;
    uint64_t pos = 0;
    uint64_t end = 0;  ///< bytes past this do not belong to what is being read

    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(path + ": not a valid OpenVDB file: " + what + " (at byte " +
                         std::to_string(pos) + " of " + std::to_string(data.size()) + ")");
    }
    void need(uint64_t n, const char* what) const {
        if (end < pos || end - pos < n) fail(std::string("truncated ") + what);
    }
    template <typename T>
    T get(const char* what) {
        need(sizeof(T), what);
        T v;
        std::memcpy(&v, data.data() + pos, sizeof v);
        pos += sizeof v;
        return v;
    }
    std::string string(const char* what) {
        const uint32_t n = get<uint32_t>(what);
        if (n > kMaxString) fail(std::string(what) + " of " + std::to_string(n) + " bytes");
        need(n, what);
        std::string s = data.substr(size_t(pos), n);
        pos += n;
        return s;
    }
};

uint32_t fixedMetadataSize(const std::string& type) {
    static const std::pair<const char*, uint32_t> kSizes[] = {
        {"bool", 1},   {"int32", 4},  {"int64", 8},  {"float", 4},   {"double", 8},
        {"vec2i", 8},  {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12},  {"vec3s", 12},
        {"vec3d", 24}, {"vec4i", 16}, {"vec4s", 16}, {"vec4d", 32},  {"mat4s", 64},
        {"mat4d", 128}};
    for (const auto& [name, size] : kSizes)
        if (type == name) return size;
    return 0;  // string, or a type OpenVDB reads as opaque bytes of the stated size
}

/// MetaMap::readMeta: a count, then (name, type, byte count, bytes) each.
void checkMetaMap(Cursor& c, const char* what) {
    const uint32_t count = c.get<uint32_t>(what);
    if (count > (c.end - c.pos) / 12) c.fail(std::string(what) + ": " + std::to_string(count) + " entries");
    for (uint32_t i = 0; i < count; ++i) {
        c.string("metadata name");
        const std::string type = c.string("metadata type");
        const uint32_t bytes = c.get<uint32_t>("metadata size");
        const uint32_t fixed = fixedMetadataSize(type);
        // OpenVDB reads sizeof(T) for these, whatever the file says.
        if (fixed && bytes != fixed)
            c.fail("metadata of type " + type + " with " + std::to_string(bytes) + " bytes");
        c.need(bytes, "metadata value");
        c.pos += bytes;
    }
}

}  // namespace

void checkVdbStructure(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(path + ": cannot read");
    checkVdbBytes(path, data);
}

void checkVdbBytes(const std::string& path, const std::string& data) {
    Cursor c{path, data, 0, data.size()};
    if (data.size() < 8 || c.get<int64_t>("magic number") != int64_t(0x56444220))
        throw InputError(path + ": not an OpenVDB file (no VDB magic number at its start)");
    const uint32_t version = c.get<uint32_t>("file version");
    if (version < kOldestVersion || version > kNewestVersion)
        c.fail("file format version " + std::to_string(version) + " (this build reads " +
               std::to_string(kOldestVersion) + " .. " + std::to_string(kNewestVersion) + ")");
    c.get<uint32_t>("library major version");
    c.get<uint32_t>("library minor version");
    if (c.get<char>("grid offsets flag") != 1) c.fail("no grid offsets (not written by openvdb::io::File)");
    c.need(36, "UUID");
    for (int k = 0; k < 36; ++k) {
        const char ch = data[size_t(c.pos) + k];
        const bool dash = k == 8 || k == 13 || k == 18 || k == 23;
        if (dash ? ch != '-' : !std::isxdigit(static_cast<unsigned char>(ch))) c.fail("malformed UUID");
    }
    c.pos += 36;
    checkMetaMap(c, "file metadata");

    const int32_t grids = c.get<int32_t>("grid count");
    if (grids <= 0 || uint64_t(grids) > (c.end - c.pos) / 36)
        c.fail("grid count " + std::to_string(grids));
    for (int32_t g = 0; g < grids; ++g) {
        c.end = data.size();
        c.string("grid name");
        c.string("grid type");
        c.string("instance parent name");  // version >= 216
        const int64_t gridPos = c.get<int64_t>("grid offset");
        const int64_t blockPos = c.get<int64_t>("data offset");
        const int64_t endPos = c.get<int64_t>("end offset");
        if (gridPos < int64_t(c.pos) || blockPos < gridPos || endPos < blockPos ||
            uint64_t(endPos) > data.size())
            c.fail("grid " + std::to_string(g) + " offsets " + std::to_string(gridPos) + ", " +
                   std::to_string(blockPos) + ", " + std::to_string(endPos) + " out of order or past the end");
        // The grid: compression flags, its metadata, all before its data block.
        c.pos = uint64_t(gridPos);
        c.end = uint64_t(blockPos);
        const uint32_t compression = c.get<uint32_t>("compression flags");
        if (compression & ~uint32_t(0x7)) c.fail("unknown compression flags " + std::to_string(compression));
        checkMetaMap(c, "grid metadata");
        c.pos = uint64_t(endPos);
    }
}

}  // namespace cloudsdf::detail
