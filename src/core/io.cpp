// Stage 0: reading and writing point clouds.
//
// PLY and the text formats are parsed by hand from one in-memory copy of the
// file: a Corn50 cloud (2 MB) loads in about a millisecond, and every kind of
// malformed input gets its own message naming the file. Binary PLY vertices
// are decoded column by column with the scalar type and byte order resolved
// once per column, not per value. PCD is read in src/core/pcd_reader.cpp. No count
// from a header is trusted: each is checked against the bytes present before
// anything is allocated (docs/hardening.md).
#include "cloudsdf/io.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "detail/words.h"
#include "detail/mesh_read.h"
#include "detail/cloud_bytes.h"
#include "detail/pcd_reader.h"
#include "detail/read_bytes.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

namespace cloudsdf {

namespace {
using detail::isSpace;
using detail::splitWords;

using detail::parseNumber;

constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;


std::string_view trimLeft(std::string_view s) {
    size_t i = 0;
    while (i < s.size() && isSpace(s[i])) ++i;
    return s.substr(i);
}


/// Walks a buffer line by line ('\n', with a trailing '\r' dropped), counting
/// lines from 1 so that messages can point at them.
struct LineCursor {
    std::string_view data;
    size_t pos = 0;
    size_t lineNo = 0;

    bool next(std::string_view& line) {
        if (pos >= data.size()) return false;
        size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        line = data.substr(pos, end - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        pos = end + 1;
        ++lineNo;
        return true;
    }
    /// The next line that is not blank (ASCII PLY bodies pass those over).
    bool nextItem(std::string_view& line) {
        while (next(line))
            if (!trimLeft(line).empty()) return true;
        return false;
    }
};

std::string describe(const Vec3& p) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.9g, %.9g, %.9g)", p.x(), p.y(), p.z());
    return buf;
}

std::string excerpt(std::string_view line) {
    constexpr size_t kMax = 60;
    return line.size() <= kMax ? std::string(line) : std::string(line.substr(0, kMax)) + "...";
}

[[noreturn]] void throwNonFinite(const std::string& path, size_t index, const Vec3& p,
                                 size_t line = 0) {
    throw InputError(path + ": point " + std::to_string(index) +
                     (line ? " (line " + std::to_string(line) + ")" : std::string()) +
                     " has a non-finite coordinate " + describe(p));
}

bool isFinite(const Vec3& p) {
    return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// --- PLY --------------------------------------------------------------------

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };
enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };

bool plyTypeFromName(std::string_view name, PlyType& type) {
    // The PLY spec's original names and the sized aliases most writers use.
    static const std::pair<std::string_view, PlyType> kNames[] = {
        {"char", PlyType::Int8},      {"int8", PlyType::Int8},
        {"uchar", PlyType::UInt8},    {"uint8", PlyType::UInt8},
        {"short", PlyType::Int16},    {"int16", PlyType::Int16},
        {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},
        {"int", PlyType::Int32},      {"int32", PlyType::Int32},
        {"uint", PlyType::UInt32},    {"uint32", PlyType::UInt32},
        {"float", PlyType::Float32},  {"float32", PlyType::Float32},
        {"double", PlyType::Float64}, {"float64", PlyType::Float64}};
    for (const auto& [n, t] : kNames)
        if (n == name) {
            type = t;
            return true;
        }
    return false;
}

size_t plySize(PlyType type) {
    switch (type) {
        case PlyType::Int8:
        case PlyType::UInt8: return 1;
        case PlyType::Int16:
        case PlyType::UInt16: return 2;
        case PlyType::Int32:
        case PlyType::UInt32:
        case PlyType::Float32: return 4;
        case PlyType::Float64: return 8;
    }
    return 0;
}

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::Float32;  // of the items, for a list
    bool isList = false;
    PlyType countType = PlyType::UInt8;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    std::vector<PlyProperty> properties;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t bodyOffset = 0;  ///< first byte after "end_header\n"
    size_t lines = 0;       ///< header lines, so body line numbers continue
};

PlyHeader parsePlyHeader(const std::string& path, std::string_view data) {
    LineCursor cur{data};
    std::string_view line;
    if (!cur.next(line) || line != "ply")
        throw InputError(path + ": not a PLY file (the first line is not 'ply')");
    auto bad = [&](const std::string& what) {
        return InputError(path + ": PLY header line " + std::to_string(cur.lineNo) + ": " + what);
    };
    PlyHeader header;
    bool haveFormat = false;
    std::vector<std::string_view> words;
    for (;;) {
        if (!cur.next(line)) throw InputError(path + ": truncated: the PLY header has no end_header");
        splitWords(line, words);
        if (words.empty()) continue;
        const std::string_view keyword = words[0];
        if (keyword == "end_header") break;
        if (keyword == "comment" || keyword == "obj_info") continue;
        if (keyword == "format") {
            if (words.size() < 2) throw bad("format line without a format");
            if (words[1] == "ascii") header.format = PlyFormat::Ascii;
            else if (words[1] == "binary_little_endian") header.format = PlyFormat::BinaryLittleEndian;
            else if (words[1] == "binary_big_endian") header.format = PlyFormat::BinaryBigEndian;
            else
                throw bad("unknown format '" + std::string(words[1]) +
                          "' (expected ascii, binary_little_endian or binary_big_endian)");
            haveFormat = true;
        } else if (keyword == "element") {
            PlyElement element;
            const char* end = words.size() == 3 ? words[2].data() + words[2].size() : nullptr;
            const auto parsed = end ? std::from_chars(words[2].data(), end, element.count)
                                    : std::from_chars_result{nullptr, std::errc::invalid_argument};
            if (parsed.ec == std::errc::result_out_of_range)
                throw bad("element '" + excerpt(words[1]) + "' count " + excerpt(words[2]) +
                          " is too large");
            if (parsed.ec != std::errc() || parsed.ptr != end)
                throw bad("malformed element line '" + excerpt(line) + "'");
            element.name = words[1];
            header.elements.push_back(std::move(element));
        } else if (keyword == "property") {
            if (header.elements.empty()) throw bad("property before any element");
            PlyProperty property;
            std::string_view typeName;
            if (words.size() == 5 && words[1] == "list") {
                property.isList = true;
                if (!plyTypeFromName(words[2], property.countType))
                    throw bad("unknown property type '" + std::string(words[2]) + "'");
                if (property.countType == PlyType::Float32 || property.countType == PlyType::Float64)
                    throw bad("a list length must have an integer type");
                typeName = words[3];
                property.name = words[4];
            } else if (words.size() == 3) {
                typeName = words[1];
                property.name = words[2];
            } else {
                throw bad("malformed property line '" + excerpt(line) + "'");
            }
            if (!plyTypeFromName(typeName, property.type))
                throw bad("unknown property type '" + std::string(typeName) + "'");
            header.elements.back().properties.push_back(std::move(property));
        } else {
            throw bad("unknown keyword '" + std::string(keyword) + "'");
        }
    }
    if (!haveFormat) throw InputError(path + ": the PLY header has no format line");
    header.bodyOffset = std::min(cur.pos, data.size());
    header.lines = cur.lineNo;
    return header;
}

/// Where the positions live: the vertex element and its x, y, z properties.
struct VertexLayout {
    size_t element = 0;
    size_t axis[3] = {0, 0, 0};  ///< property index of x, y, z
};

VertexLayout findVertexLayout(const std::string& path, const PlyHeader& header) {
    VertexLayout layout;
    const auto it = std::find_if(header.elements.begin(), header.elements.end(),
                                 [](const PlyElement& e) { return e.name == "vertex"; });
    if (it == header.elements.end()) throw InputError(path + ": the PLY file has no vertex element");
    layout.element = static_cast<size_t>(it - header.elements.begin());
    const auto& props = it->properties;
    for (int a = 0; a < 3; ++a) {
        const std::string name(1, "xyz"[a]);
        const auto p = std::find_if(props.begin(), props.end(),
                                    [&](const PlyProperty& q) { return q.name == name; });
        if (p == props.end()) {
            std::string have;
            for (const auto& q : props) have += (have.empty() ? "" : " ") + q.name;
            throw InputError(path + ": the PLY vertex element has no '" + name +
                             "' property (it has: " + (have.empty() ? "none" : have) + ")");
        }
        if (p->isList) throw InputError(path + ": the PLY vertex property '" + name + "' is a list");
        layout.axis[a] = static_cast<size_t>(p - props.begin());
    }
    if (it->count == 0) throw InputError(path + ": no points");
    return layout;
}

InputError truncated(const std::string& path, const PlyElement& element, uint64_t present) {
    const std::string noun = element.name == "vertex" ? "vertices" : "'" + element.name + "' elements";
    return InputError(path + ": truncated: the header declares " + std::to_string(element.count) +
                      " " + noun + ", the file holds " + std::to_string(present));
}

template <typename T, bool Swap>
T load(const char* p) {
    T value;
    if constexpr (Swap) {
        char bytes[sizeof(T)];
        for (size_t k = 0; k < sizeof(T); ++k) bytes[k] = p[sizeof(T) - 1 - k];
        std::memcpy(&value, bytes, sizeof(T));
    } else {
        std::memcpy(&value, p, sizeof(T));
    }
    return value;
}

template <bool Swap>
double loadAs(const char* p, PlyType type) {
    switch (type) {
        case PlyType::Int8: return load<int8_t, Swap>(p);
        case PlyType::UInt8: return load<uint8_t, Swap>(p);
        case PlyType::Int16: return load<int16_t, Swap>(p);
        case PlyType::UInt16: return load<uint16_t, Swap>(p);
        case PlyType::Int32: return load<int32_t, Swap>(p);
        case PlyType::UInt32: return load<uint32_t, Swap>(p);
        case PlyType::Float32: return load<float, Swap>(p);
        case PlyType::Float64: return load<double, Swap>(p);
    }
    return 0.0;
}

/// The hot loop: one coordinate of every vertex, fixed stride, fixed type.
template <typename T, bool Swap>
void decodeColumn(const char* first, size_t stride, int axis, PointCloud& out) {
    for (size_t i = 0; i < out.size(); ++i)
        out[i][axis] = static_cast<double>(load<T, Swap>(first + i * stride));
}

template <bool Swap>
void decodeColumn(PlyType type, const char* first, size_t stride, int axis, PointCloud& out) {
    switch (type) {
        case PlyType::Int8: return decodeColumn<int8_t, Swap>(first, stride, axis, out);
        case PlyType::UInt8: return decodeColumn<uint8_t, Swap>(first, stride, axis, out);
        case PlyType::Int16: return decodeColumn<int16_t, Swap>(first, stride, axis, out);
        case PlyType::UInt16: return decodeColumn<uint16_t, Swap>(first, stride, axis, out);
        case PlyType::Int32: return decodeColumn<int32_t, Swap>(first, stride, axis, out);
        case PlyType::UInt32: return decodeColumn<uint32_t, Swap>(first, stride, axis, out);
        case PlyType::Float32: return decodeColumn<float, Swap>(first, stride, axis, out);
        case PlyType::Float64: return decodeColumn<double, Swap>(first, stride, axis, out);
    }
}

/// Bytes of one item, or 0 if the element has a list property (sizes vary).
size_t fixedItemSize(const PlyElement& element) {
    size_t size = 0;
    for (const auto& p : element.properties) {
        if (p.isList) return 0;
        size += plySize(p.type);
    }
    return size;
}

/// Steps over one binary item of an element with list properties, checking
/// bounds. Calls visit(propertyIndex, bytes) for each scalar property.
template <bool Swap, typename Visit>
bool stepItem(const PlyElement& element, std::string_view data, size_t& pos, Visit&& visit) {
    for (size_t j = 0; j < element.properties.size(); ++j) {
        const PlyProperty& p = element.properties[j];
        if (!p.isList) {
            if (data.size() - pos < plySize(p.type)) return false;
            visit(j, data.data() + pos);
            pos += plySize(p.type);
            continue;
        }
        if (data.size() - pos < plySize(p.countType)) return false;
        const double length = loadAs<Swap>(data.data() + pos, p.countType);
        pos += plySize(p.countType);
        // A negative length is corruption; treating it as truncation is honest
        // enough (the rest of the body cannot be located).
        if (length < 0 || (data.size() - pos) / plySize(p.type) < length) return false;
        pos += static_cast<size_t>(length) * plySize(p.type);
    }
    return true;
}

/// Bytes of one item at the least (a list counts its length field only).
size_t minimumItemSize(const PlyElement& element) {
    size_t size = 0;
    for (const auto& p : element.properties) size += plySize(p.isList ? p.countType : p.type);
    return size;
}

template <bool Swap>
size_t skipBinaryElement(const std::string& path, std::string_view data, size_t pos,
                         const PlyElement& element) {
    // No properties: the items take no bytes, whatever their count.
    if (element.properties.empty()) return pos;
    if (const size_t fixed = fixedItemSize(element)) {
        const uint64_t present = (data.size() - pos) / fixed;
        if (element.count > present) throw truncated(path, element, present);
        return pos + static_cast<size_t>(element.count) * fixed;
    }
    // With lists: a count the remaining bytes cannot hold fails at once.
    const size_t least = minimumItemSize(element), left = data.size() - pos;
    if (element.count > left / least)
        throw InputError(path + ": truncated: the header declares " + std::to_string(element.count) +
                         " '" + excerpt(element.name) + "' elements of at least " +
                         std::to_string(least) + " bytes each, " + std::to_string(left) +
                         " bytes are left");
    for (uint64_t i = 0; i < element.count; ++i)
        if (!stepItem<Swap>(element, data, pos, [](size_t, const char*) {}))
            throw truncated(path, element, i);
    return pos;
}

template <bool Swap>
PointCloud readBinaryPly(const std::string& path, std::string_view data, const PlyHeader& header,
                         const VertexLayout& layout) {
    size_t pos = header.bodyOffset;
    for (size_t e = 0; e < layout.element; ++e)
        pos = skipBinaryElement<Swap>(path, data, pos, header.elements[e]);
    // Elements after the vertices (faces ...) are not needed: not read at all.
    const PlyElement& vertex = header.elements[layout.element];
    const auto& props = vertex.properties;

    if (const size_t stride = fixedItemSize(vertex)) {
        const uint64_t present = (data.size() - pos) / stride;
        if (vertex.count > present) throw truncated(path, vertex, present);
        PointCloud out(static_cast<size_t>(vertex.count));
        for (int a = 0; a < 3; ++a) {
            size_t offset = 0;
            for (size_t j = 0; j < layout.axis[a]; ++j) offset += plySize(props[j].type);
            decodeColumn<Swap>(props[layout.axis[a]].type, data.data() + pos + offset, stride, a, out);
        }
        return out;
    }

    // Rare: vertices with a list property, so items differ in size.
    PointCloud out;
    out.reserve(static_cast<size_t>(std::min<uint64_t>(vertex.count, data.size() - pos)));
    for (uint64_t i = 0; i < vertex.count; ++i) {
        Vec3 p;
        const bool complete = stepItem<Swap>(vertex, data, pos, [&](size_t j, const char* bytes) {
            for (int a = 0; a < 3; ++a)
                if (j == layout.axis[a]) p[a] = loadAs<Swap>(bytes, props[j].type);
        });
        if (!complete) throw truncated(path, vertex, i);
        out.push_back(p);
    }
    return out;
}

PointCloud readAsciiPly(const std::string& path, std::string_view data, const PlyHeader& header,
                        const VertexLayout& layout) {
    LineCursor cur{data, header.bodyOffset, header.lines};
    std::string_view line;
    // One item per line; blank lines carry nothing and are passed over.
    for (size_t e = 0; e < layout.element; ++e)
        for (uint64_t i = 0; i < header.elements[e].count; ++i)
            if (!cur.nextItem(line)) throw truncated(path, header.elements[e], i);

    const PlyElement& vertex = header.elements[layout.element];
    PointCloud out;
    out.reserve(static_cast<size_t>(std::min<uint64_t>(vertex.count, data.size() / 6)));
    std::vector<std::string_view> words;
    for (uint64_t i = 0; i < vertex.count; ++i) {
        if (!cur.nextItem(line)) throw truncated(path, vertex, i);
        // Built only on error: one string per line would cost more than parsing it.
        const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
        splitWords(line, words);
        Vec3 p;
        const size_t declared = vertex.properties.size();
        size_t w = 0, j = 0;  // next word, next property
        for (; j < declared && w < words.size(); ++j) {
            if (vertex.properties[j].isList) {
                double length = 0;
                if (!parseNumber(words[w], length) || length < 0 || length != std::floor(length))
                    throw InputError(at() + "bad list length '" + std::string(words[w]) + "'");
                // Past the end of the line means too few values (and a huge
                // length must not overflow the word index).
                w = length < double(words.size()) ? w + 1 + static_cast<size_t>(length)
                                                  : words.size() + 1;
                continue;
            }
            for (int a = 0; a < 3; ++a)
                if (j == layout.axis[a] && !parseNumber(words[w], p[a]))
                    throw InputError(at() + "'" + std::string(words[w]) + "' is not a number");
            ++w;
        }
        if (j < declared || w != words.size())
            throw InputError(at() + "vertex " + std::to_string(i) + " has " +
                             std::to_string(words.size()) + " values, " +
                             (j < declared || w > words.size() ? "too few" : "too many") +
                             " for the " + std::to_string(declared) +
                             " properties the header declares");
        if (!isFinite(p)) throwNonFinite(path, i, p, cur.lineNo);
        out.push_back(p);
    }
    return out;
}

PointCloud readPly(const std::string& path, std::string_view data) {
    const PlyHeader header = parsePlyHeader(path, data);
    const VertexLayout layout = findVertexLayout(path, header);
    if (header.format == PlyFormat::Ascii) return readAsciiPly(path, data, header, layout);
    const bool swap = (header.format == PlyFormat::BinaryBigEndian) != kHostBigEndian;
    PointCloud out = swap ? readBinaryPly<true>(path, data, header, layout)
                          : readBinaryPly<false>(path, data, header, layout);
    for (size_t i = 0; i < out.size(); ++i)
        if (!isFinite(out[i])) throwNonFinite(path, i, out[i]);
    return out;
}

// --- XYZ / TXT / CSV / PTS ----------------------------------------------------

/// Reads "x y z ..." or "x,y,z,..." (either separator, spaces around commas
/// allowed; two commas in a row are an empty, hence bad, field). Returns how
/// many of the three leading numbers parsed; 3 means a point.
int parseXyz(std::string_view line, Vec3& p) {
    const char* c = line.data();
    const char* end = c + line.size();
    for (int k = 0; k < 3; ++k) {
        while (c != end && isSpace(*c)) ++c;
        if (k > 0 && c != end && *c == ',') {
            ++c;
            while (c != end && isSpace(*c)) ++c;
        }
        const char* token = c;
        while (c != end && !isSpace(*c) && *c != ',') ++c;
        if (!parseNumber(std::string_view(token, static_cast<size_t>(c - token)), p[k])) return k;
    }
    return 3;
}

/// A .pts file may open with its point count alone on a line.
bool isCountLine(std::string_view line) {
    std::vector<std::string_view> words;
    splitWords(line, words);
    double n = 0;
    return words.size() == 1 && parseNumber(words[0], n) && n >= 0 && n == std::floor(n);
}

PointCloud readText(const std::string& path, std::string_view data, bool pts) {
    LineCursor cur{data};
    PointCloud out;
    out.reserve(data.size() / 24);
    std::string_view line;
    bool first = true;  // the first line that is neither blank nor a comment
    while (cur.next(line)) {
        line = trimLeft(line);
        if (line.empty() || line[0] == '#') continue;
        Vec3 p;
        const int numbers = parseXyz(line, p);
        const bool wasFirst = first;
        first = false;
        if (numbers < 3) {
            // A header line (column names) or a .pts count line, only at the top.
            if (wasFirst && (numbers == 0 || (pts && isCountLine(line)))) continue;
            throw InputError(path + ": line " + std::to_string(cur.lineNo) +
                             ": expected at least 3 numbers (x y z), found " +
                             std::to_string(numbers) + ": '" + excerpt(line) + "'");
        }
        if (!isFinite(p)) throwNonFinite(path, out.size(), p, cur.lineNo);
        out.push_back(p);
    }
    if (out.empty()) throw InputError(path + ": no points");
    return out;
}

std::string lowerExtension(const std::string& path) {
    const size_t slash = path.find_last_of('/');
    const size_t dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

void appendLittleEndian(std::string& out, float value) {
    uint32_t bits;
    std::memcpy(&bits, &value, 4);
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((bits >> (8 * k)) & 0xffu));
}

}  // namespace

// --- PLY meshes (for `area` / `eval`; see src/mesh_read.h) ---------------------

namespace detail {
namespace {

bool isFaceList(const PlyProperty& p) {
    return p.isList && (p.name == "vertex_indices" || p.name == "vertex_index");
}

bool isIntegerType(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

/// Fans one polygon into triangles; indices are range-checked once all
/// vertices are known (faces may come first in a PLY file).
void addFace(const std::string& path, uint64_t face, const std::vector<double>& ring,
             TriangleMesh& mesh) {
    if (ring.size() < 3)
        throw InputError(path + ": face " + std::to_string(face) + " has " +
                         std::to_string(ring.size()) + " vertices (at least 3 needed)");
    for (const double i : ring)
        if (!(i >= 0 && i < double(std::numeric_limits<int>::max())) || i != std::floor(i))
        {
            char text[32];
            std::snprintf(text, sizeof text, "%.9g", i);
            throw InputError(path + ": face " + std::to_string(face) + " has a bad vertex index " + text);
        }
    for (size_t k = 2; k < ring.size(); ++k)
        mesh.triangles.push_back({int(ring[0]), int(ring[k - 1]), int(ring[k])});
}

void checkFaceIndices(const std::string& path, const TriangleMesh& mesh) {
    for (const auto& t : mesh.triangles)
        for (const int i : t)
            if (size_t(i) >= mesh.vertices.size())
                throw InputError(path + ": a face refers to vertex " + std::to_string(i) +
                                 ", but the file has " + std::to_string(mesh.vertices.size()) +
                                 " vertices");
}

template <bool Swap>
void readBinaryPlyMesh(const std::string& path, std::string_view data, const PlyHeader& header,
                       const VertexLayout& layout, TriangleMesh& mesh) {
    size_t pos = header.bodyOffset;
    std::vector<double> ring;
    for (size_t e = 0; e < header.elements.size(); ++e) {
        const PlyElement& element = header.elements[e];
        const bool isVertex = e == layout.element, isFace = element.name == "face";
        if (!isVertex && !isFace) {
            pos = skipBinaryElement<Swap>(path, data, pos, element);
            continue;
        }
        // A count the remaining bytes cannot hold fails before anything grows.
        const size_t least = minimumItemSize(element), left = data.size() - pos;
        if (least == 0 || element.count > left / least)
            throw InputError(path + ": truncated: the header declares " +
                             std::to_string(element.count) + " '" + excerpt(element.name) +
                             "' elements of at least " + std::to_string(least) +
                             " bytes each, " + std::to_string(left) + " bytes are left");
        if (isVertex) {
            if (element.count >= uint64_t(std::numeric_limits<int>::max()))
                throw InputError(path + ": " + std::to_string(element.count) + " vertices are too many");
            mesh.vertices.reserve(size_t(element.count));
            for (uint64_t i = 0; i < element.count; ++i) {
                Vec3 p;
                if (!stepItem<Swap>(element, data, pos, [&](size_t j, const char* bytes) {
                        for (int a = 0; a < 3; ++a)
                            if (j == layout.axis[a]) p[a] = loadAs<Swap>(bytes, element.properties[j].type);
                    }))
                    throw truncated(path, element, i);
                mesh.vertices.push_back(p);
            }
            continue;
        }
        bool haveList = false;
        for (const auto& p : element.properties) haveList |= isFaceList(p);
        if (!haveList) throw InputError(path + ": the PLY face element has no vertex_indices list");
        for (uint64_t i = 0; i < element.count; ++i) {
            bool done = false;
            for (const PlyProperty& p : element.properties) {
                const size_t size = plySize(p.type);
                if (!p.isList) {
                    if (data.size() - pos < size) throw truncated(path, element, i);
                    pos += size;
                    continue;
                }
                if (data.size() - pos < plySize(p.countType)) throw truncated(path, element, i);
                const double length = loadAs<Swap>(data.data() + pos, p.countType);
                pos += plySize(p.countType);
                if (length < 0 || (data.size() - pos) / size < length) throw truncated(path, element, i);
                if (isFaceList(p) && !done) {
                    if (!isIntegerType(p.type))
                        throw InputError(path + ": the PLY face indices have a floating-point type");
                    ring.clear();
                    for (size_t k = 0; k < size_t(length); ++k)
                        ring.push_back(loadAs<Swap>(data.data() + pos + k * size, p.type));
                    addFace(path, i, ring, mesh);
                    done = true;
                }
                pos += size_t(length) * size;
            }
        }
    }
}

void readAsciiPlyMesh(const std::string& path, std::string_view data, const PlyHeader& header,
                      const VertexLayout& layout, TriangleMesh& mesh) {
    LineCursor cur{data, header.bodyOffset, header.lines};
    std::string_view line;
    std::vector<std::string_view> words;
    std::vector<double> ring;
    for (size_t e = 0; e < header.elements.size(); ++e) {
        const PlyElement& element = header.elements[e];
        const bool isVertex = e == layout.element, isFace = element.name == "face";
        if (isVertex && element.count >= uint64_t(std::numeric_limits<int>::max()))
            throw InputError(path + ": " + std::to_string(element.count) + " vertices are too many");
        if (isVertex) mesh.vertices.reserve(size_t(std::min<uint64_t>(element.count, data.size() / 6)));
        for (uint64_t i = 0; i < element.count; ++i) {
            if (!cur.nextItem(line)) throw truncated(path, element, i);
            if (!isVertex && !isFace) continue;
            const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
            splitWords(line, words);
            Vec3 p(0, 0, 0);
            bool haveRing = false;
            size_t w = 0;
            for (const PlyProperty& prop : element.properties) {
                if (w >= words.size()) throw InputError(at() + "too few values");
                double v = 0;
                if (!parseNumber(words[w], v)) throw InputError(at() + "'" + excerpt(words[w]) + "' is not a number");
                if (!prop.isList) {
                    for (int a = 0; a < 3; ++a)
                        if (isVertex && &prop == &element.properties[layout.axis[a]]) p[a] = v;
                    ++w;
                    continue;
                }
                if (v < 0 || v != std::floor(v) || v > double(words.size() - w - 1))
                    throw InputError(at() + "bad list length '" + excerpt(words[w]) + "'");
                const size_t length = size_t(v);
                if (isFace && isFaceList(prop) && !haveRing) {
                    ring.clear();
                    for (size_t k = 0; k < length; ++k) {
                        double index = 0;
                        if (!parseNumber(words[w + 1 + k], index))
                            throw InputError(at() + "'" + excerpt(words[w + 1 + k]) + "' is not a number");
                        ring.push_back(index);
                    }
                    haveRing = true;
                }
                w += 1 + length;
            }
            if (w != words.size()) throw InputError(at() + "too many values");
            if (isVertex) mesh.vertices.push_back(p);
            else if (haveRing) addFace(path, i, ring, mesh);
            else throw InputError(path + ": the PLY face element has no vertex_indices list");
        }
    }
}

}  // namespace

TriangleMesh readPlyMesh(const std::string& path, std::string_view data) {
    const PlyHeader header = parsePlyHeader(path, data);
    const VertexLayout layout = findVertexLayout(path, header);
    TriangleMesh mesh;
    if (header.format == PlyFormat::Ascii) {
        readAsciiPlyMesh(path, data, header, layout, mesh);
    } else {
        const bool swap = (header.format == PlyFormat::BinaryBigEndian) != kHostBigEndian;
        if (swap) readBinaryPlyMesh<true>(path, data, header, layout, mesh);
        else readBinaryPlyMesh<false>(path, data, header, layout, mesh);
    }
    checkFaceIndices(path, mesh);
    return mesh;
}

}  // namespace detail

namespace detail {
PointCloud readCloudBytes(const std::string& path, std::string_view data) {
    const std::string ext = lowerExtension(path);
    if (ext == ".pcd") return readPcdBytes(path, data);
    if (data.empty()) throw InputError(path + ": no points");
    if (ext == ".ply") return readPly(path, data);
    return readText(path, data, ext == ".pts");
}
}  // namespace detail

PointCloud readCloud(const std::string& path) {
    const std::string ext = lowerExtension(path);
    if (ext == ".pcd") return detail::readPcd(path);
    const bool ply = ext == ".ply";
    const bool text = ext == ".xyz" || ext == ".txt" || ext == ".csv" || ext == ".pts";
    if (!ply && !text)
        throw InputError(path + ": " +
                         (ext.empty() ? std::string("no file extension")
                                      : "unknown extension '" + ext + "'") +
                         " (supported: .ply .pcd .xyz .txt .csv .pts)");
    const std::string data = detail::readWholeFile(path);
    if (data.empty()) throw InputError(path + ": no points");
    return ply ? readPly(path, data) : readText(path, data, ext == ".pts");
}

void writeCloudPly(const std::string& path, const PointCloud& points) {
    AtomicFile file(path);
    std::string bytes = "ply\nformat binary_little_endian 1.0\ncomment written by cloudsdf " +
                        std::string(CLOUDSDF_VERSION) + "\nelement vertex " +
                        std::to_string(points.size()) +
                        "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    bytes.reserve(bytes.size() + 12 * points.size());
    for (const Vec3& p : points)
        for (int a = 0; a < 3; ++a) appendLittleEndian(bytes, static_cast<float>(p[a]));

    std::FILE* out = std::fopen(file.tempPath().c_str(), "wb");
    if (!out) throw IoError(path + ": cannot write: " + std::strerror(errno));
    const bool written = std::fwrite(bytes.data(), 1, bytes.size(), out) == bytes.size();
    const int writeErrno = errno;
    // A full disk often shows only when the buffer is flushed, at fclose.
    if (std::fclose(out) != 0 || !written)
        throw IoError(path + ": cannot write: " + std::strerror(written ? errno : writeErrno));
    file.commit();
}

}  // namespace cloudsdf
