// PCD (ascii, binary, binary_compressed), read here from one in-memory copy
// of the file, not through pcl::PCDReader.
//
// Why not PCL's reader: it trusts its header. Fuzzing (issue 16) found a heap
// over-read that exited 0 (PCL keeps parsing header lines after DATA, so a
// FIELDS line placed there changed the point step but not the buffer), a
// SIGSEGV in PCDReader::readBodyBinary on COUNT 1073741824 or SIZE -4, 96 GiB
// requested when WIDTH x HEIGHT wrapped at 32 bits. Validating its input well
// enough to make those impossible means parsing the header exactly as PCL
// does anyway, so the whole format is read here (docs/hardening.md):
// - the header ends at the DATA line; every count, size, offset and the point
//   total is checked (64-bit, overflow-checked) against the bytes actually in
//   the file before anything is allocated;
// - binary_compressed is PCL's layout (uint32 compressed size, uint32 raw
//   size, LZF, then field after field); the LZF decoder is bounds-checked on
//   both sides and the raw size must be what the header's points need;
// - ascii as PCL reads it: one point per line, only exactly empty lines
//   skipped, every line must have exactly the declared number of values.
#include "detail/pcd_reader.h"
#include "detail/read_bytes.h"

#include "cloudsdf/error.h"
#include "detail/words.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

namespace cloudsdf::detail {
namespace {

enum class PcdData { Ascii, Binary, BinaryCompressed };

struct PcdField {
    std::string name;
    uint64_t size = 0;    ///< bytes of one element: 1, 2, 4 or 8
    char type = 'F';      ///< I, U or F
    uint64_t count = 1;   ///< elements
    uint64_t offset = 0;  ///< within a point (binary) or of the field's block start (compressed: times points)
};

struct PcdHeader {
    std::vector<PcdField> fields;
    uint64_t width = 0, height = 1, points = 0, step = 0;
    PcdData data = PcdData::Ascii;
    size_t bodyOffset = 0;
    size_t lines = 0;  ///< header lines, so body line numbers continue
};

// No field larger than this per point: real files carry descriptors of a few
// hundred values (FPFH 33, VFH 308); 1 MiB per point is far beyond any.
constexpr uint64_t kMaxStep = uint64_t(1) << 20;

bool isPcdSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }  // pcl::split's set

void splitPcd(std::string_view line, std::vector<std::string_view>& words) {
    splitWords(line, words, isPcdSpace);
}


PcdHeader parseHeader(const std::string& path, std::string_view data) {
    const auto malformed = [&](const std::string& why) {
        return InputError(path + ": malformed PCD header (" + why + ")");
    };
    const auto number = [&](std::string_view word, const char* what) {
        uint64_t v = 0;
        const char* end = word.data() + word.size();
        const auto r = std::from_chars(word.data(), end, v);
        if (r.ec == std::errc::result_out_of_range)
            throw malformed(std::string(what) + " '" + clipWord(word) + "' is too large");
        if (r.ec != std::errc() || r.ptr != end)
            throw malformed(std::string(what) + " '" + clipWord(word) + "' is not a whole number >= 0");
        return v;
    };

    PcdHeader h;
    std::vector<std::string_view> words, sizes, types, counts;
    bool haveFields = false, haveWidth = false, havePoints = false, seenKeyword = false;
    size_t pos = 0;
    for (;;) {
        if (pos >= data.size()) {
            if (!seenKeyword) throw InputError(path + ": not a PCD file (no header)");
            throw InputError(path + ": not a PCD file, or its header has no DATA line");
        }
        size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        const std::string_view line = data.substr(pos, end - pos);
        pos = std::min(end + 1, data.size());
        ++h.lines;
        splitPcd(line, words);
        if (words.empty() || words[0][0] == '#') continue;
        const std::string_view key = words[0];
        const auto values = [&] { return std::vector<std::string_view>(words.begin() + 1, words.end()); };
        const auto once = [&](bool& seen) {
            if (seen) throw malformed(std::string(key) + " given twice");
            seen = true;
        };
        if (key == "VERSION" || key == "VIEWPOINT") {
            seenKeyword = true;
        } else if (key == "FIELDS" || key == "COLUMNS") {
            once(haveFields);
            seenKeyword = true;
            for (const auto w : values()) h.fields.push_back(PcdField{std::string(w)});
        } else if (key == "SIZE") {
            if (!sizes.empty()) throw malformed("SIZE given twice");
            seenKeyword = true;
            sizes = values();
        } else if (key == "TYPE") {
            if (!types.empty()) throw malformed("TYPE given twice");
            seenKeyword = true;
            types = values();
        } else if (key == "COUNT") {
            if (!counts.empty()) throw malformed("COUNT given twice");
            seenKeyword = true;
            counts = values();
        } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
            seenKeyword = true;
            if (words.size() != 2) throw malformed(std::string(key) + " needs one value");
            const uint64_t v = number(words[1], key == "WIDTH" ? "WIDTH" : key == "HEIGHT" ? "HEIGHT" : "POINTS");
            if (key == "WIDTH") once(haveWidth), h.width = v;
            else if (key == "HEIGHT") h.height = v;
            else once(havePoints), h.points = v;
        } else if (key == "DATA") {
            if (!seenKeyword) throw InputError(path + ": not a PCD file (DATA before any header line)");
            if (words.size() != 2)
                throw malformed("DATA needs one of ascii, binary, binary_compressed");
            if (words[1] == "ascii") h.data = PcdData::Ascii;
            else if (words[1] == "binary") h.data = PcdData::Binary;
            else if (words[1] == "binary_compressed") h.data = PcdData::BinaryCompressed;
            else throw malformed("unknown DATA type '" + clipWord(words[1]) + "'");
            h.bodyOffset = end == data.size() ? data.size() : end + 1;
            break;
        } else {
            if (!seenKeyword) throw InputError(path + ": not a PCD file");
            throw malformed("unknown header line '" + clipWord(line) + "'");
        }
    }

    if (!haveFields || h.fields.empty()) throw malformed("no FIELDS");
    if (!haveWidth) throw malformed("no WIDTH");
    const size_t n = h.fields.size();
    if (sizes.size() != n || types.size() != n || (!counts.empty() && counts.size() != n))
        throw malformed("FIELDS has " + std::to_string(n) + " entries, SIZE " +
                        std::to_string(sizes.size()) + ", TYPE " + std::to_string(types.size()) +
                        (counts.empty() ? std::string() : ", COUNT " + std::to_string(counts.size())));
    for (size_t i = 0; i < n; ++i) {
        PcdField& f = h.fields[i];
        f.size = number(sizes[i], "SIZE");
        if (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8)
            throw malformed("SIZE of field '" + clipWord(f.name) + "' is " + std::to_string(f.size) +
                            ", not 1, 2, 4 or 8");
        if (types[i].size() != 1 || std::string_view("IUF").find(types[i][0]) == std::string_view::npos)
            throw malformed("TYPE of field '" + clipWord(f.name) + "' is '" + clipWord(types[i]) +
                            "', not I, U or F");
        f.type = types[i][0];
        if (f.type == 'F' && f.size != 4 && f.size != 8)
            throw malformed("field '" + clipWord(f.name) + "' is TYPE F with SIZE " +
                            std::to_string(f.size) + " (4 or 8 expected)");
        f.count = counts.empty() ? 1 : number(counts[i], "COUNT");
        if (f.count == 0 || f.count > kMaxStep / f.size)
            throw malformed("COUNT of field '" + clipWord(f.name) + "' is " + std::to_string(f.count));
        f.offset = h.step;
        h.step += f.size * f.count;  // each term <= kMaxStep, n terms: no overflow
        if (h.step > kMaxStep)
            throw malformed("a point would take " + std::to_string(h.step) + " bytes (at most " +
                            std::to_string(kMaxStep) + ")");
    }
    if (h.height != 0 && h.width > std::numeric_limits<uint64_t>::max() / h.height)
        throw malformed("WIDTH x HEIGHT overflows");
    const uint64_t wh = h.width * h.height;
    if (!havePoints) h.points = wh;
    if (wh != h.points)
        throw malformed("WIDTH x HEIGHT = " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                        " = " + std::to_string(wh) + " differs from POINTS " + std::to_string(h.points));
    return h;
}

/// Index of the field named "x", "y" or "z"; fields.size() if absent.
size_t fieldIndex(const PcdHeader& h, int axis) {
    const std::string name(1, "xyz"[axis]);
    const auto it = std::find_if(h.fields.begin(), h.fields.end(),
                                 [&](const PcdField& f) { return f.name == name; });
    return static_cast<size_t>(it - h.fields.begin());
}

template <typename T>
double loadAs(const char* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
}

double load(const PcdField& f, const char* p) {
    switch (f.type) {
        case 'I':
            switch (f.size) {
                case 1: return loadAs<int8_t>(p);
                case 2: return loadAs<int16_t>(p);
                case 4: return loadAs<int32_t>(p);
                default: return loadAs<int64_t>(p);
            }
        case 'U':
            switch (f.size) {
                case 1: return loadAs<uint8_t>(p);
                case 2: return loadAs<uint16_t>(p);
                case 4: return loadAs<uint32_t>(p);
                default: return loadAs<uint64_t>(p);
            }
        default: return f.size == 4 ? loadAs<float>(p) : loadAs<double>(p);
    }
}

/// An ascii value as the field's type holds it (a float field rounds to
/// float, as PCL's read did). False if an integer field gets a non-integer
/// or an out-of-range value.
bool asFieldType(const PcdField& f, double& v) {
    if (f.type == 'F') {
        if (f.size == 4) v = static_cast<double>(static_cast<float>(v));
        return true;
    }
    if (!std::isfinite(v) || v != std::floor(v)) return false;
    const double bits = double(f.size * 8);
    const double lo = f.type == 'U' ? 0.0 : -std::ldexp(1.0, int(bits) - 1);
    const double hi = f.type == 'U' ? std::ldexp(1.0, int(bits)) : std::ldexp(1.0, int(bits) - 1);
    return v >= lo && v < hi;
}

PointCloud readAscii(const std::string& path, std::string_view data, const PcdHeader& h,
                     const size_t axisField[3]) {
    uint64_t perLine = 0;
    size_t axisWord[3] = {0, 0, 0};
    for (size_t d = 0; d < h.fields.size(); ++d) {
        for (int a = 0; a < 3; ++a)
            if (d == axisField[a]) axisWord[a] = size_t(perLine);
        perLine += h.fields[d].count;
    }
    // Every value takes at least 2 bytes ("0 "): reserve no more points than
    // the body can hold, whatever the header says (the loop below counts).
    const uint64_t room = (data.size() - h.bodyOffset) / (2 * perLine) + 1;
    PointCloud out;
    out.reserve(size_t(std::min(h.points, room)));
    size_t lineNo = h.lines + 1;
    std::vector<std::string_view> words;
    for (size_t pos = h.bodyOffset; pos < data.size(); ++lineNo) {
        size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        const std::string_view line = data.substr(pos, end - pos);
        pos = end + 1;
        if (line.empty()) continue;
        splitPcd(line, words);
        const auto at = [&] { return path + ": line " + std::to_string(lineNo) + ": "; };
        if (out.size() == h.points) {
            if (words.empty()) continue;  // trailing white space
            throw InputError(at() + "more points than the " + std::to_string(h.points) +
                             " the header declares");
        }
        if (words.size() != perLine)
            throw InputError(at() + "point " + std::to_string(out.size()) + " has " +
                             std::to_string(words.size()) + " values, the header declares " +
                             std::to_string(perLine));
        Vec3 p;
        for (int a = 0; a < 3; ++a) {
            const std::string_view word = words[axisWord[a]];
            if (!parseNumber(word, p[a]))
                throw InputError(at() + "'" + clipWord(word) + "' is not a number");
            if (!asFieldType(h.fields[axisField[a]], p[a]))
                throw InputError(at() + "'" + clipWord(word) + "' does not fit field '" +
                                 h.fields[axisField[a]].name + "' (TYPE " +
                                 h.fields[axisField[a]].type + ", SIZE " +
                                 std::to_string(h.fields[axisField[a]].size) + ")");
        }
        out.push_back(p);
    }
    if (out.size() < h.points)
        throw InputError(path + ": truncated: the header declares " + std::to_string(h.points) +
                         " points, the file holds " + std::to_string(out.size()));
    return out;
}

/// LZF (liblzf's format, as PCL writes it), bounds-checked on input and
/// output. Returns the bytes written, or npos on a corrupt stream.
size_t lzfDecompress(const unsigned char* in, size_t inSize, unsigned char* out, size_t outSize) {
    const unsigned char* ip = in;
    const unsigned char* const inEnd = in + inSize;
    unsigned char* op = out;
    unsigned char* const outEnd = out + outSize;
    constexpr size_t kBad = std::string::npos;
    while (ip < inEnd) {
        size_t ctrl = *ip++;
        if (ctrl < 32) {  // literal run of ctrl + 1 bytes
            const size_t len = ctrl + 1;
            if (size_t(inEnd - ip) < len || size_t(outEnd - op) < len) return kBad;
            std::memcpy(op, ip, len);
            ip += len;
            op += len;
            continue;
        }
        size_t len = ctrl >> 5;  // back reference
        if (ip >= inEnd) return kBad;
        if (len == 7) {
            len += *ip++;
            if (ip >= inEnd) return kBad;
        }
        const size_t distance = ((ctrl & 0x1f) << 8) + *ip++ + 1;
        len += 2;
        if (distance > size_t(op - out) || size_t(outEnd - op) < len) return kBad;
        const unsigned char* ref = op - distance;
        for (size_t k = 0; k < len; ++k) *op++ = *ref++;  // may overlap: byte by byte
    }
    return size_t(op - out);
}

InputError truncatedBinary(const std::string& path, uint64_t declared, uint64_t present) {
    return InputError(path + ": truncated: the header declares " + std::to_string(declared) +
                      " points, the file holds " + std::to_string(present));
}

PointCloud readBinary(const std::string& path, std::string_view data, const PcdHeader& h,
                      const size_t axisField[3]) {
    const uint64_t available = data.size() - h.bodyOffset;
    if (available / h.step < h.points) throw truncatedBinary(path, h.points, available / h.step);
    // PCL writes exactly POINTS x step bytes. More means the header does not
    // describe the body (e.g. a header line after DATA changed the layout).
    if (available != h.points * h.step)
        throw InputError(path + ": the binary body holds " + std::to_string(available) +
                         " bytes, but POINTS x point size = " + std::to_string(h.points) + " x " +
                         std::to_string(h.step) + " = " + std::to_string(h.points * h.step));
    PointCloud out(size_t(h.points));
    const char* body = data.data() + h.bodyOffset;
    for (int a = 0; a < 3; ++a) {
        const PcdField& f = h.fields[axisField[a]];
        for (size_t i = 0; i < out.size(); ++i) out[i][a] = load(f, body + i * h.step + f.offset);
    }
    return out;
}

PointCloud readCompressed(const std::string& path, std::string_view data, const PcdHeader& h,
                          const size_t axisField[3]) {
    // uint32 compressed size, uint32 raw size, LZF bytes.
    const size_t available = data.size() - h.bodyOffset;
    uint32_t sizes[2] = {0, 0};
    if (available >= 8) std::memcpy(sizes, data.data() + h.bodyOffset, 8);
    if (available < 8 || available - 8 < sizes[0])
        throw InputError(path + ": truncated: the compressed body should hold " +
                         std::to_string(sizes[0]) + " bytes, the file holds " +
                         std::to_string(available < 8 ? 0 : available - 8));
    if (available - 8 != sizes[0])
        throw InputError(path + ": the compressed body holds " + std::to_string(available - 8) +
                         " bytes, its size field says " + std::to_string(sizes[0]));
    // h.points * h.step cannot overflow unless it is far beyond 2^32 anyway.
    const bool fits = h.points <= std::numeric_limits<uint32_t>::max() / h.step;
    if (!fits || sizes[1] != h.points * h.step)
        throw InputError(path + ": corrupt binary_compressed body: it unpacks to " +
                         std::to_string(sizes[1]) + " bytes, but " + std::to_string(h.points) +
                         " points need " +
                         (fits ? std::to_string(h.points * h.step) : std::string("more than 4 GiB")));
    // LZF turns 3 input bytes into at most 264 output bytes: a raw size beyond
    // that ratio is a lie, refused before it is allocated.
    if (uint64_t(sizes[1]) > uint64_t(sizes[0]) * 88 + 8)
        throw InputError(path + ": corrupt binary_compressed body: " + std::to_string(sizes[0]) +
                         " compressed bytes cannot unpack to " + std::to_string(sizes[1]));
    std::vector<unsigned char> raw(sizes[1]);
    const size_t got = lzfDecompress(reinterpret_cast<const unsigned char*>(data.data()) + h.bodyOffset + 8,
                                     sizes[0], raw.data(), raw.size());
    if (got != raw.size())
        throw InputError(path + ": corrupt binary_compressed body (bad LZF data" +
                         (got == std::string::npos ? std::string()
                                                   : ": unpacks to " + std::to_string(got) + " bytes") +
                         ")");
    // Field after field: field f's block starts at points * (its offset in a point).
    PointCloud out(size_t(h.points));
    for (int a = 0; a < 3; ++a) {
        const PcdField& f = h.fields[axisField[a]];
        const char* block = reinterpret_cast<const char*>(raw.data()) + h.points * f.offset;
        for (size_t i = 0; i < out.size(); ++i) out[i][a] = load(f, block + i * f.size * f.count);
    }
    return out;
}

[[noreturn]] void throwNonFinite(const std::string& path, const PointCloud& points, const PcdHeader& h) {
    size_t first = points.size(), count = 0;
    for (size_t i = 0; i < points.size(); ++i)
        if (!points[i].allFinite()) {
            if (first == points.size()) first = i;
            ++count;
        }
    const Vec3& p = points[first];
    char coords[96];
    std::snprintf(coords, sizeof coords, "(%.9g, %.9g, %.9g)", p.x(), p.y(), p.z());
    const std::string counts = std::to_string(count) + " of " + std::to_string(points.size());
    // Organized clouds (HEIGHT > 1, one point per sensor pixel) use NaN for
    // pixels without a measurement: say so, since that is not corruption.
    if (h.height > 1 && p.hasNaN())
        throw InputError(path + ": point " + std::to_string(first) + " (row " +
                         std::to_string(first / h.width) + ", column " +
                         std::to_string(first % h.width) + ") is NaN: this is an organized " +
                         std::to_string(h.width) + " x " + std::to_string(h.height) +
                         " cloud, where PCL marks missing measurements with NaN (" + counts +
                         " points are missing); remove them first, e.g. with "
                         "pcl::removeNaNFromPointCloud");
    throw InputError(path + ": point " + std::to_string(first) + " has a non-finite coordinate " +
                     coords + " (" + counts + " points are non-finite)");
}

}  // namespace

PointCloud readPcd(const std::string& path) {
    const std::string data = readWholeFile(path);
    return readPcdBytes(path, data);
}

PointCloud readPcdBytes(const std::string& path, std::string_view data) {
    if (data.empty()) throw InputError(path + ": no points");
    const PcdHeader h = parseHeader(path, data);
    if (h.points == 0) throw InputError(path + ": no points");

    size_t axisField[3];
    for (int a = 0; a < 3; ++a) {
        axisField[a] = fieldIndex(h, a);
        if (axisField[a] < h.fields.size()) continue;
        std::string have;
        for (const auto& f : h.fields) have += (have.empty() ? "" : " ") + clipWord(f.name);
        throw InputError(path + ": the PCD file has no '" + std::string(1, "xyz"[a]) +
                         "' field (it has: " + clipWord(have) + ")");
    }

    PointCloud points = h.data == PcdData::Ascii    ? readAscii(path, data, h, axisField)
                        : h.data == PcdData::Binary ? readBinary(path, data, h, axisField)
                                                    : readCompressed(path, data, h, axisField);
    for (const Vec3& p : points)
        if (!p.allFinite()) throwNonFinite(path, points, h);
    return points;
}

}  // namespace cloudsdf::detail
