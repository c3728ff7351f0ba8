// The structure of a .vdb file, checked before OpenVDB reads it.
//
// OpenVDB's reader trusts every length in the file: a string length becomes
// an allocation (a file shifted by one byte asked for 11.5 GB and took 70 s,
// issue 16), a descriptor's offsets are followed without a look at the
// file's size, and inside a tree a chunk size is read into a buffer sized by
// the node before it is compared with that size (a heap overflow in
// bloscFromStream), or becomes an allocation (~10 PB). This walks exactly
// what OpenVDB 10 reads (io/Archive.cc readHeader, MetaMap::readMeta,
// GridDescriptor::read, the per-grid compression flags, grid metadata and
// transform, then Tree/RootNode/InternalNode/LeafNode readTopology and
// readBuffers with io::readCompressedValues, and the PointDataLeafNode
// passes for the point grids of old files) and checks each count, mask,
// flag, chunk size and offset against the bytes present and the grid's byte
// range from its descriptor (docs/hardening.md).
#include "detail/vdb_check.h"

#include "cloudsdf/error.h"

#include <openvdb/io/Compression.h>
#include <openvdb/points/StreamCompression.h>

#include <array>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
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
    std::string context = {};  ///< "grid 'sdf': " while in a grid's stream

    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(path + ": not a valid OpenVDB file: " + context + what + " (at byte " +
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

/// io::DelayedLoadMetadata::readValue ("__delayedload", which OpenVDB writes
/// into every grid's metadata): a count, then the per-leaf mask bytes and the
/// compressed sizes, each raw or one blosc chunk whose header it trusts.
void checkDelayedLoad(Cursor& c, uint32_t bytes);

/// What the tree walk needs from a grid's metadata.
struct GridMeta {
    bool half = false;  ///< "is_saved_as_half_float": values stored as 16-bit halves
};

/// MetaMap::readMeta: a count, then (name, type, byte count, bytes) each.
GridMeta checkMetaMap(Cursor& c, const char* what) {
    GridMeta meta;
    const uint32_t count = c.get<uint32_t>(what);
    if (count > (c.end - c.pos) / 12) c.fail(std::string(what) + ": " + std::to_string(count) + " entries");
    for (uint32_t i = 0; i < count; ++i) {
        const std::string name = c.string("metadata name");
        const std::string type = c.string("metadata type");
        const uint32_t bytes = c.get<uint32_t>("metadata size");
        const uint32_t fixed = fixedMetadataSize(type);
        // OpenVDB reads sizeof(T) for these, whatever the file says.
        if (fixed && bytes != fixed)
            c.fail("metadata of type " + type + " with " + std::to_string(bytes) + " bytes");
        c.need(bytes, "metadata value");
        // a bool is read into a bool: any byte but 0 or 1 is undefined behaviour
        if (type == "bool" && uint8_t(c.data[size_t(c.pos)]) > 1) c.fail("metadata '" + name + "' is a bool of value " +
                                                                  std::to_string(uint8_t(c.data[size_t(c.pos)])));
        if (name == "is_saved_as_half_float") {
            // GridBase::saveFloatAsHalf: asBool() of whatever type; ours and
            // OpenVDB's are bool
            if (type != "bool") c.fail("metadata 'is_saved_as_half_float' of type " + type);
            meta.half = c.data[size_t(c.pos)] != 0;
        }
        if (type == "__delayedload") {
            Cursor inner = c;
            inner.end = c.pos + bytes;
            checkDelayedLoad(inner, bytes);
        }
        c.pos += bytes;
    }
    return meta;
}

// --- chunks: io::readData, bloscFromStream, unzipFromStream ------------------------

/// The 16-byte header of a blosc chunk of `chunk` bytes must say so, and that it
/// unpacks to `expected` bytes: blosc trusts it (it is given no source size).
/// `padded`: compression::bloscCompress pads arrays below 128 bytes to 128.
void checkBloscHeader(Cursor& c, uint64_t chunk, uint64_t expected, const std::string& what, bool padded = false) {
    if (chunk < 16) c.fail(what + ": blosc chunk of " + std::to_string(chunk) + " bytes");
    uint32_t nbytes, cbytes;
    std::memcpy(&nbytes, c.data.data() + c.pos + 4, 4);
    std::memcpy(&cbytes, c.data.data() + c.pos + 12, 4);
    if (cbytes != chunk || (nbytes != expected && !(padded && expected <= 128 && nbytes == 128)))
        c.fail(what + ": blosc header of " + std::to_string(cbytes) + " bytes unpacking to " + std::to_string(nbytes) +
               " in a chunk of " + std::to_string(chunk) + " for " + std::to_string(expected));
    // BLOSC_MEMCPYED: the bytes follow the header as they are
    if ((uint8_t(c.data[size_t(c.pos) + 2]) & 0x2) && uint64_t(nbytes) + 16 != chunk)
        c.fail(what + ": uncompressed blosc chunk of " + std::to_string(chunk) + " bytes for " + std::to_string(nbytes));
}

void checkDelayedLoad(Cursor& c, uint32_t bytes) {
    if (bytes == 0) return;
    const uint32_t count = c.get<uint32_t>("delayed-load metadata");
    // one per leaf; a leaf takes 64 bytes of mask at least
    if (count > c.data.size() / 64) c.fail("delayed-load metadata for " + std::to_string(count) + " leaves");
    const uint32_t masks = c.get<uint32_t>("delayed-load metadata");
    if (masks > 0) {
        c.need(masks, "delayed-load metadata");
        checkBloscHeader(c, masks, count, "delayed-load masks", true);
        c.pos += masks;
    } else {
        c.need(count, "delayed-load masks");
        c.pos += count;
    }
    const uint32_t sizes = c.get<uint32_t>("delayed-load metadata");
    if (sizes == 0xffffffffu) return;
    if (sizes > 0) {
        c.need(sizes, "delayed-load metadata");
        checkBloscHeader(c, sizes, uint64_t(count) * 8, "delayed-load sizes", true);
        c.pos += sizes;
    } else {
        c.need(uint64_t(count) * 8, "delayed-load sizes");
        c.pos += uint64_t(count) * 8;
    }
}

// --- trees ----------------------------------------------------------------------------

enum : uint32_t { kZip = 0x1, kActiveMask = 0x2, kBlosc = 0x4 };

/// A tree type readVolume reads, as the descriptor names it.
struct TreeType {
    const char* name;
    uint32_t valueSize;  ///< sizeof(ValueType)
    uint32_t halfSize;   ///< sizeof its half type, 0 if not a real type
    bool points;         ///< PointDataLeafNode buffers (multi-pass)
};
constexpr TreeType kTreeTypes[] = {
    {"Tree_float_5_4_3", 4, 2, false},
    {"Tree_vec3s_5_4_3", 12, 6, false},
    {"Tree_ptdataidx32_5_4_3", 4, 0, true},
};

/// A node's bit mask as util::NodeMask stores it (64-bit words, bit i of word i/64).
struct Mask {
    const char* bits = nullptr;
    uint32_t size = 0;  ///< bits
    bool on(uint32_t i) const { return (uint8_t(bits[i >> 3]) >> (i & 7)) & 1; }
    uint32_t count() const {
        uint32_t n = 0;
        for (uint32_t i = 0; i < size / 8; ++i) n += uint32_t(__builtin_popcount(uint8_t(bits[i])));
        return n;
    }
};

struct TreeWalk {
    Cursor& c;  ///< its context names the grid
    const TreeType type;
    const uint32_t compression;
    const bool half;
    std::vector<Mask> leaves;  ///< value masks from the topology, in buffer order

    [[noreturn]] void fail(const std::string& what) const { c.fail(what); }

    Mask mask(uint32_t bits, const char* what) {
        c.need(bits / 8, what);
        Mask m{c.data.data() + c.pos, bits};
        c.pos += bits / 8;
        return m;
    }

    /// One chunk of `expected` bytes as io::readData reads it. In the
    /// topology (`unpack`), a compressed chunk is also unpacked here: a
    /// failure there would throw inside RootNode::readTopology, which leaks
    /// the node it is reading.
    void chunk(uint64_t expected, bool unpack, const char* what) {
        if (!(compression & (kZip | kBlosc))) {
            c.need(expected, what);
            c.pos += expected;
            return;
        }
        const uint64_t at = c.pos;
        const int64_t n = c.get<int64_t>(what);
        const std::string kind = compression & kBlosc ? "blosc" : "zip";
        if (n <= 0) {
            // uncompressed; OpenVDB reads -n bytes into the buffer before comparing
            if (uint64_t(0) - uint64_t(n) != expected)
                fail(std::string(what) + ": uncompressed " + kind + " chunk of " + std::to_string(uint64_t(0) - uint64_t(n)) +
                     " bytes for " + std::to_string(expected));
            c.need(expected, what);
            c.pos += expected;
            return;
        }
        c.need(uint64_t(n), what);  // it becomes a new[] of that size
        if (compression & kBlosc) checkBloscHeader(c, uint64_t(n), expected, what);
        c.pos += uint64_t(n);
        if (!unpack) return;
        std::istringstream in(c.data.substr(size_t(at), size_t(c.pos - at)));
        std::vector<char> out(size_t(expected) + 1);
        try {
            if (compression & kBlosc) openvdb::io::bloscFromStream(in, out.data(), size_t(expected));
            else openvdb::io::unzipFromStream(in, out.data(), size_t(expected));
        } catch (const std::exception&) {
            c.pos = at;
            fail(std::string(what) + ": a " + kind + " chunk that does not unpack to " + std::to_string(expected) + " bytes");
        }
    }

    /// io::readCompressedValues for `count` values of a node with `valueMask`.
    void values(uint32_t count, const Mask& valueMask, bool unpack, const char* what) {
        const uint8_t meta = c.get<uint8_t>(what);  // NO_MASK_OR_INACTIVE_VALS .. NO_MASK_AND_ALL_VALS
        if (meta > 6) fail(std::string(what) + ": compression metadata " + std::to_string(meta));
        if (meta == 2 || meta == 4 || meta == 5) c.need(type.valueSize, what), c.pos += type.valueSize;
        if (meta == 5) c.need(type.valueSize, what), c.pos += type.valueSize;
        if (meta >= 3 && meta <= 5) mask(count, what);  // the selection mask
        uint64_t n = count;
        if ((compression & kActiveMask) && meta != 6) n = valueMask.count();
        const bool fromHalf = half && type.halfSize;
        if (fromHalf && n == 0) return;  // HalfReader reads nothing
        chunk(n * (fromHalf ? type.halfSize : type.valueSize), unpack, what);
    }

    /// InternalNode::readTopology (log2 dimension `log2`: 5, then 4), and
    /// LeafNode::readTopology below it (the value mask).
    void internalTopology(int log2) {
        const uint32_t size = 1u << (3 * log2);
        const Mask children = mask(size, "internal node child mask");
        const Mask active = mask(size, "internal node value mask");
        values(size, active, /*unpack=*/true, "internal node values");
        for (uint32_t i = 0; i < size; ++i) {
            if (!children.on(i)) continue;
            if (log2 == 5) internalTopology(4);
            else leaves.push_back(mask(512, "leaf value mask"));
        }
    }

    void topology(uint64_t blockPos) {
        c.end = blockPos;
        if (c.get<int32_t>("tree buffer count") != 1) fail("tree buffer count is not 1");
        if (type.points) {
            // A point grid's leaves are made with the background as their
            // value (PointDataLeafNode's PartialCreate constructor), which
            // must be 0: any other value asserts in OpenVDB's header, and in
            // a Release build would stand for point offsets.
            // createPointDataGrid writes 0.
            const uint64_t at = c.pos;
            if (const uint32_t background = c.get<uint32_t>("background")) {
                c.pos = at;
                fail("a point grid with a background of " + std::to_string(background) + " (it is 0)");
            }
        } else {
            c.need(type.valueSize, "background"), c.pos += type.valueSize;
        }
        const uint32_t tiles = c.get<uint32_t>("root tile count");
        const uint32_t children = c.get<uint32_t>("root child count");
        if (tiles > (c.end - c.pos) / (13 + type.valueSize)) fail("root tile count " + std::to_string(tiles));
        if (children > (c.end - c.pos) / (12 + 2 * 4096 + 1)) fail("root child count " + std::to_string(children));
        auto origin = [&](const char* what) {
            std::array<int32_t, 3> v;
            for (int32_t& x : v) {
                x = c.get<int32_t>(what);
                // aligned to a root child (4096 voxels), far from overflow
                if (x % 4096 != 0 || x < -(1 << 30) || x > (1 << 30))
                    fail(std::string(what) + " " + std::to_string(x) + " is not a multiple of 4096 within +-2^30");
            }
            return v;
        };
        for (uint32_t t = 0; t < tiles; ++t) {
            origin("root tile origin");
            c.need(type.valueSize, "root tile"), c.pos += type.valueSize;
            if (c.get<uint8_t>("root tile") > 1) fail("root tile active flag is not 0 or 1");
        }
        // Strictly increasing: the root's map keeps one child per origin
        // (another one at the same origin leaked) and reads the buffers in
        // that order.
        std::array<int32_t, 3> last{};
        for (uint32_t k = 0; k < children; ++k) {
            const auto o = origin("root child origin");
            if (k > 0 && !(last < o)) fail("root child origins not in increasing order");
            last = o;
            internalTopology(5);
        }
        if (c.pos != blockPos)
            fail("the topology ends at byte " + std::to_string(c.pos) + ", its descriptor says " + std::to_string(blockPos));
    }

    /// LeafNode::readBuffers of each leaf, in order: its value mask again, then its values.
    void buffers(uint64_t endPos) {
        c.end = endPos;
        if (type.points) {
            pointBuffers();
        } else {
            for (const Mask& topo : leaves) {
                const Mask m = mask(512, "leaf value mask");
                if (std::memcmp(m.bits, topo.bits, 64) != 0) fail("a leaf's value mask differs from its topology");
                values(512, m, /*unpack=*/false, "leaf values");
            }
        }
        if (c.pos != endPos)
            fail("the buffers end at byte " + std::to_string(c.pos) + ", its descriptor says " + std::to_string(endPos));
    }

    void pointBuffers();

    /// The blosc chunk at the cursor (its header checked) unpacked as the
    /// point grid's reader will (compression::bloscDecompress): an exception
    /// inside PointDataLeafNode::readBuffers leaks the paged stream's pages.
    std::unique_ptr<char[]> unpackPoints(uint64_t expected, const char* what) {
        try {
            return openvdb::compression::bloscDecompress(c.data.data() + c.pos, size_t(expected), true);
        } catch (const std::exception&) {
            fail(std::string(what) + ": a blosc chunk that does not unpack to " + std::to_string(expected) + " bytes");
        }
    }
};

/// PointDataLeafNode::readBuffers, pass by pass over all leaves (Grid::readBuffers
/// with multi-pass IO), for the one layout readVolume reads from an old file:
/// one attribute "P" of type vec3s with the null codec, written paged
/// (cloudsdf 0.1.0's point grids, tools::createPointDataGrid<NullCodec>).
/// The voxel values (each voxel's end offset into P) are unpacked and checked
/// against P's size: OpenVDB does not check them, and the point iterators
/// index P with them.
void TreeWalk::pointBuffers() {
    const uint16_t passes = c.get<uint16_t>("point grid pass count");
    if (leaves.empty()) return;  // nothing is read in any pass
    if (passes != 6) fail("point grid of " + std::to_string(passes) + " passes (one attribute, P, takes 6)");
    const size_t n = leaves.size();
    for (size_t i = 0; i < n; ++i) c.get<uint16_t>("point leaf voxel buffer size");  // pass 0
    // pass 1: the attribute descriptor (the first leaf's, shared when its
    // header says so) and each leaf's attribute metadata
    std::vector<uint64_t> sizes(n), stored(n);  // P's points, and the bytes its metadata says it takes
    std::vector<bool> paged(n);
    bool shared = false;
    for (size_t i = 0; i < n; ++i) {
        if (!shared) {
            const uint8_t header = c.get<uint8_t>("point leaf header");
            if (header > 1) fail("point leaf header flags " + std::to_string(header));
            shared = header & 1;
            const uint64_t attributes = c.get<uint64_t>("point attribute count");
            if (attributes != 1) fail(std::to_string(attributes) + " point attributes (a cloudsdf point grid has P only)");
            const std::string valueType = c.string("point attribute type");
            const std::string codec = c.string("point attribute codec");
            const std::string name = c.string("point attribute name");
            if (valueType != "vec3s" || codec != "null" || name != "P" || c.get<uint64_t>("point attribute index") != 0)
                fail("point attribute '" + name.substr(0, 40) + "' of type " + valueType.substr(0, 40) + "/" +
                     codec.substr(0, 40) + " (a cloudsdf point grid has P, vec3s/null)");
            if (c.get<uint64_t>("point group count") != 0) fail("point groups (a cloudsdf point grid has none)");
            checkMetaMap(c, "point attribute metadata");
        }
        const uint64_t bytes = c.get<uint64_t>("point attribute size");
        const uint8_t flags = c.get<uint8_t>("point attribute flags");
        const uint8_t serialization = c.get<uint8_t>("point attribute flags");
        const uint32_t size = c.get<uint32_t>("point attribute length");
        // constant stride 1, not uniform, not strided; paged (with blosc) or not
        if (!(flags & 0x8) || flags >= 0x20 || (serialization != 0 && serialization != 0x8))
            fail("point attribute P with flags " + std::to_string(flags) + "/" + std::to_string(serialization));
        if (size == 0 || bytes < 6 || bytes - 6 > c.end - c.pos)
            fail("point attribute P of " + std::to_string(size) + " points in " + std::to_string(bytes) + " bytes");
        paged[i] = serialization == 0x8;
        if (paged[i] && bytes - 6 != uint64_t(size) * 12)
            fail("point attribute P of " + std::to_string(size) + " points in " + std::to_string(bytes) + " bytes");
        sizes[i] = size;
        stored[i] = bytes - 6;
    }
    // pass 2: the page headers of P's paged leaves (compression::PagedInputStream,
    // size only): a leaf's values must lie inside one page, and the pages end
    // with the last leaf (a leaf across a page's end is read past that page)
    std::vector<std::pair<int32_t, int64_t>> pages;  // compressed (< 0: raw), uncompressed
    std::vector<size_t> firstLeaf;                   // the leaf whose read reads the page
    uint64_t index = 0, pageBytes = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!paged[i]) continue;
        if (index == pageBytes) {
            const int32_t compressed = c.get<int32_t>("point page header");
            const int64_t uncompressed = compressed > 0 ? c.get<int32_t>("point page header") : -int64_t(compressed);
            if (compressed == 0 || compressed == INT32_MIN || uncompressed <= 0)
                fail("point page of " + std::to_string(compressed) + " / " + std::to_string(uncompressed) + " bytes");
            pages.emplace_back(compressed, uncompressed);
            firstLeaf.push_back(i);
            index = 0;
            pageBytes = uint64_t(uncompressed);
        }
        if (sizes[i] * 12 > pageBytes - index) fail("a leaf's points cross the end of their page");
        index += sizes[i] * 12;
    }
    if (index != pageBytes) fail("the last point page is not filled");
    // pass 3: the voxel values (the PointDataIndex32 specialization of
    // readCompressedValues: a 16-bit size, 0xffff for raw)
    for (size_t i = 0; i < n; ++i) {
        const Mask m = mask(512, "point leaf value mask");
        if (std::memcmp(m.bits, leaves[i].bits, 64) != 0) fail("a leaf's value mask differs from its topology");
        const uint16_t bytes = c.get<uint16_t>("point voxel values");
        std::vector<uint32_t> offsets(512);
        if (bytes == 0xffff) {
            c.need(2048, "point voxel values");
            std::memcpy(offsets.data(), c.data.data() + c.pos, 2048);
            c.pos += 2048;
        } else {
            c.need(bytes, "point voxel values");
            checkBloscHeader(c, bytes, 2048, "point voxel values");
            std::memcpy(offsets.data(), unpackPoints(2048, "point voxel values").get(), 2048);
            c.pos += bytes;
        }
        for (size_t v = 1; v < 512; ++v)
            if (offsets[v] < offsets[v - 1]) fail("point voxel offsets that decrease");
        if (offsets[511] != sizes[i])
            fail("a leaf of " + std::to_string(offsets[511]) + " points holds " + std::to_string(sizes[i]) + " positions");
    }
    // pass 4: each leaf's P: a page's body where the leaf starts one, or
    // (not paged) a blosc flag and the bytes of its metadata; pass 5 reads nothing
    size_t page = 0;
    for (size_t i = 0; i < n; ++i) {
        if (paged[i]) {
            if (page == pages.size() || firstLeaf[page] != i) continue;
            const auto [compressed, uncompressed] = pages[page++];
            if (compressed < 0) {
                c.need(uint64_t(uncompressed), "point page");
                c.pos += uint64_t(uncompressed);
            } else {
                c.need(uint64_t(compressed), "point page");
                checkBloscHeader(c, uint64_t(compressed), uint64_t(uncompressed), "point page", true);
                // Page::decompress unpacks into twice the header's size, and needs 16 bytes to spare
                if (uncompressed < 16) fail("a compressed point page of " + std::to_string(uncompressed) + " bytes");
                unpackPoints(uint64_t(uncompressed), "point page");
                c.pos += uint64_t(compressed);
            }
            continue;
        }
        const uint8_t blosc = c.get<uint8_t>("point attribute P");
        if (blosc > 1) fail("point attribute P with a blosc flag of " + std::to_string(blosc));
        c.need(stored[i], "point attribute P");
        if (blosc) {
            checkBloscHeader(c, stored[i], sizes[i] * 12, "point attribute P", true);
            unpackPoints(sizes[i] * 12, "point attribute P");
        } else if (stored[i] != sizes[i] * 12)
            fail("point attribute P of " + std::to_string(sizes[i]) + " points in " + std::to_string(stored[i]) + " bytes");
        c.pos += stored[i];
    }
}

/// math::Transform::read: a map type name, then that map's fixed bytes.
void checkTransform(Cursor& c) {
    static const std::pair<const char*, uint32_t> kMaps[] = {
        {"AffineMap", 128}, {"UnitaryMap", 128}, {"ScaleMap", 120}, {"UniformScaleMap", 120},
        {"TranslationMap", 24}, {"ScaleTranslateMap", 144}, {"UniformScaleTranslateMap", 144}};
    const std::string type = c.string("transform type");
    for (const auto& [name, size] : kMaps)
        if (type == name) {
            c.need(size, "transform");
            c.pos += size;
            return;
        }
    c.fail("transform of type '" + type.substr(0, 40) + "' (a volume's is linear)");
}

/// What Archive::readGrid reads of one grid, from `gridPos` to `endPos`.
void checkGrid(Cursor& c, uint32_t version, const std::string& name, std::string type, uint64_t gridPos,
               uint64_t blockPos, uint64_t endPos) {
    const std::string grid = "grid '" + name + "'";
    const std::string halfSuffix = "_HalfFloat";  // GridDescriptor::read strips it
    if (type.size() > halfSuffix.size() && type.compare(type.size() - halfSuffix.size(), halfSuffix.size(), halfSuffix) == 0)
        type.resize(type.size() - halfSuffix.size());
    const TreeType* tree = nullptr;
    for (const TreeType& t : kTreeTypes)
        if (type == t.name) tree = &t;
    if (!tree) c.fail(grid + " has type '" + type.substr(0, 40) + "', which a cloudsdf volume does not hold");
    c.context = grid + ": ";
    c.pos = gridPos;
    c.end = blockPos;
    const uint32_t compression = c.get<uint32_t>("compression flags");
    const GridMeta meta = checkMetaMap(c, "grid metadata");
    checkTransform(c);
    TreeWalk walk{c, *tree, compression, meta.half, {}};
    walk.topology(blockPos);
    if (tree->points && version < 224) c.fail("a point grid in a file older than format 224");
    walk.buffers(endPos);
    c.context.clear();
}

}  // namespace

void checkVdbStructure(const std::string& path, const std::vector<std::string>& trees) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(path + ": cannot read");
    checkVdbBytes(path, data, trees);
}

void checkVdbBytes(const std::string& path, const std::string& data, const std::vector<std::string>& trees) {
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
        const std::string name = c.string("grid name");
        const std::string type = c.string("grid type");
        const std::string parent = c.string("instance parent name");  // version >= 216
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
        // Its tree too, if readVolume is to read it (OpenVDB reads any grid
        // of that name: a suffix after '\x1e' only tells two apart).
        const std::string base = name.substr(0, name.find('\x1e'));
        bool wanted = false;
        for (const std::string& t : trees) wanted = wanted || t == base;
        if (wanted) {
            if (!parent.empty()) c.fail("grid '" + base + "' is an instance of another grid (a cloudsdf volume has none)");
            checkGrid(c, version, base, type, uint64_t(gridPos), uint64_t(blockPos), uint64_t(endPos));
        }
        c.pos = uint64_t(endPos);
    }
}

}  // namespace cloudsdf::detail
