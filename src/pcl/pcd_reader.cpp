// PCD through PCL's own reader, so that every variant PCL writes (ascii,
// binary, binary_compressed with LZF) reads exactly as PCL reads it.
//
// PCL is lenient where this library must not be: its ascii reader turns a line
// with the wrong number of values into a zero point (and a non-number into 0),
// ignores lines past the declared count, and only prints its complaints. So
// the body is checked here first, and PCL's failures become typed errors.
#include "pcd_reader.h"

#include "cloudsdf/error.h"
#include "quiet_pcl.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <vector>

namespace cloudsdf::detail {
namespace {

enum PcdDataType { kAscii = 0, kBinary = 1, kBinaryCompressed = 2 };  // PCL's numbering

bool isPcdSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }  // pcl::split's set

void splitPcd(std::string_view line, std::vector<std::string_view>& words) {
    words.clear();
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && isPcdSpace(line[i])) ++i;
        const size_t start = i;
        while (i < line.size() && !isPcdSpace(line[i])) ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
}

/// Checks the ascii body line by line as PCL will read it (getline; only
/// exactly empty lines skipped), so that no line is zero-filled or ignored.
void checkAsciiBody(const std::string& path, std::string_view data, size_t bodyOffset,
                    const pcl::PCLPointCloud2& cloud, const size_t axisField[3]) {
    size_t perLine = 0, axisWord[3] = {0, 0, 0};
    for (size_t d = 0; d < cloud.fields.size(); ++d) {
        for (int a = 0; a < 3; ++a)
            if (d == axisField[a]) axisWord[a] = perLine;
        perLine += cloud.fields[d].count;
    }
    const size_t declared = size_t(cloud.width) * cloud.height;
    size_t lineNo = 1;
    for (size_t i = 0; i < bodyOffset; ++i) lineNo += data[i] == '\n';

    size_t points = 0;
    std::vector<std::string_view> words;
    for (size_t pos = bodyOffset; pos < data.size(); ++lineNo) {
        size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        const std::string_view line = data.substr(pos, end - pos);
        pos = end + 1;
        if (line.empty()) continue;
        splitPcd(line, words);
        const auto at = [&] { return path + ": line " + std::to_string(lineNo) + ": "; };
        if (points == declared) {
            if (words.empty()) continue;  // trailing white space
            throw InputError(at() + "more points than the " + std::to_string(declared) +
                             " the header declares");
        }
        if (words.size() != perLine)
            throw InputError(at() + "point " + std::to_string(points) + " has " +
                             std::to_string(words.size()) + " values, the header declares " +
                             std::to_string(perLine));
        for (int a = 0; a < 3; ++a) {
            const std::string_view word = words[axisWord[a]];
            double value = 0;
            if (!parseNumber(word, value))
                throw InputError(at() + "'" + std::string(word) + "' is not a number");
        }
        ++points;
    }
    if (points < declared)
        throw InputError(path + ": truncated: the header declares " + std::to_string(declared) +
                         " points, the file holds " + std::to_string(points));
}

/// PCL maps a truncated binary body past the end of the file only after its
/// own size check; repeat the check here to report counts.
void checkBinaryBody(const std::string& path, std::string_view data, size_t bodyOffset,
                     int dataType, const pcl::PCLPointCloud2& cloud) {
    const size_t declared = size_t(cloud.width) * cloud.height;
    const size_t available = data.size() - bodyOffset;
    if (dataType == kBinary) {
        if (available / cloud.point_step < declared)
            throw InputError(path + ": truncated: the header declares " + std::to_string(declared) +
                             " points, the file holds " +
                             std::to_string(available / cloud.point_step));
        return;
    }
    // binary_compressed: uint32 compressed size, uint32 raw size, LZF bytes.
    uint32_t sizes[2] = {0, 0};
    if (available >= 8) std::memcpy(sizes, data.data() + bodyOffset, 8);
    if (available < 8 || available - 8 < sizes[0])
        throw InputError(path + ": truncated: the compressed body should hold " +
                         std::to_string(sizes[0]) + " bytes, the file holds " +
                         std::to_string(available < 8 ? 0 : available - 8));
    if (sizes[1] != cloud.data.size())
        throw InputError(path + ": corrupt binary_compressed body: it unpacks to " +
                         std::to_string(sizes[1]) + " bytes, but " + std::to_string(declared) +
                         " points need " + std::to_string(cloud.data.size()));
}

/// Index of the field named "x", "y" or "z"; fields.size() if absent.
size_t fieldIndex(const pcl::PCLPointCloud2& cloud, int axis) {
    const std::string name(1, "xyz"[axis]);
    const auto it = std::find_if(cloud.fields.begin(), cloud.fields.end(),
                                 [&](const pcl::PCLPointField& f) { return f.name == name; });
    return static_cast<size_t>(it - cloud.fields.begin());
}

template <typename T>
void decodeColumn(const pcl::PCLPointCloud2& cloud, size_t offset, int axis, PointCloud& out) {
    const std::uint8_t* base = cloud.data.data() + offset;
    for (size_t i = 0; i < out.size(); ++i) {
        T value;
        std::memcpy(&value, base + i * cloud.point_step, sizeof(T));
        out[i][axis] = static_cast<double>(value);
    }
}

void decodeColumn(const std::string& path, const pcl::PCLPointCloud2& cloud,
                  const pcl::PCLPointField& field, int axis, PointCloud& out) {
    using F = pcl::PCLPointField;
    switch (field.datatype) {
        case F::INT8: return decodeColumn<std::int8_t>(cloud, field.offset, axis, out);
        case F::UINT8: return decodeColumn<std::uint8_t>(cloud, field.offset, axis, out);
        case F::INT16: return decodeColumn<std::int16_t>(cloud, field.offset, axis, out);
        case F::UINT16: return decodeColumn<std::uint16_t>(cloud, field.offset, axis, out);
        case F::INT32: return decodeColumn<std::int32_t>(cloud, field.offset, axis, out);
        case F::UINT32: return decodeColumn<std::uint32_t>(cloud, field.offset, axis, out);
        case F::INT64: return decodeColumn<std::int64_t>(cloud, field.offset, axis, out);
        case F::UINT64: return decodeColumn<std::uint64_t>(cloud, field.offset, axis, out);
        case F::FLOAT32: return decodeColumn<float>(cloud, field.offset, axis, out);
        case F::FLOAT64: return decodeColumn<double>(cloud, field.offset, axis, out);
        default:
            throw InputError(path + ": the PCD field '" + field.name +
                             "' has an unsupported SIZE/TYPE");
    }
}

[[noreturn]] void throwNonFinite(const std::string& path, const PointCloud& points,
                                 const pcl::PCLPointCloud2& cloud) {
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
    if (cloud.height > 1 && p.hasNaN())
        throw InputError(path + ": point " + std::to_string(first) + " (row " +
                         std::to_string(first / cloud.width) + ", column " +
                         std::to_string(first % cloud.width) + ") is NaN: this is an organized " +
                         std::to_string(cloud.width) + " x " + std::to_string(cloud.height) +
                         " cloud, where PCL marks missing measurements with NaN (" + counts +
                         " points are missing); remove them first, e.g. with "
                         "pcl::removeNaNFromPointCloud");
    throw InputError(path + ": point " + std::to_string(first) + " has a non-finite coordinate " +
                     coords + " (" + counts + " points are non-finite)");
}

}  // namespace

PointCloud readPcd(const std::string& path) {
    // Our own read gives the IoError wording of the other formats (PCL only
    // returns -1), and the bytes for the checks PCL does not make.
    const std::string data = readWholeFile(path);
    if (data.empty()) throw InputError(path + ": no points");

    const QuietPcl quiet;
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 cloud;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0, dataType = 0;
    unsigned int bodyOffset = 0;
    // PCL signals most failures by returning -1, a few by throwing (e.g.
    // std::out_of_range for a bare "DATA" line); both become InputError.
    int status = -1;
    std::string why = "FIELDS/SIZE/TYPE/COUNT disagree, or WIDTH x HEIGHT differs from POINTS";
    try {
        status = reader.readHeader(path, cloud, origin, orientation, version, dataType, bodyOffset);
    } catch (const std::exception& e) {
        why = e.what();
    }
    if (status < 0) throw InputError(path + ": malformed PCD header (" + why + ")");
    if (bodyOffset == 0 || bodyOffset > data.size())
        throw InputError(path + ": not a PCD file, or its header has no DATA line");
    if (size_t(cloud.width) * cloud.height == 0 || cloud.point_step == 0)
        throw InputError(path + ": no points");

    size_t axisField[3];
    for (int a = 0; a < 3; ++a) {
        axisField[a] = fieldIndex(cloud, a);
        if (axisField[a] < cloud.fields.size()) continue;
        std::string have;
        for (const auto& f : cloud.fields) have += (have.empty() ? "" : " ") + f.name;
        throw InputError(path + ": the PCD file has no '" + std::string(1, "xyz"[a]) +
                         "' field (it has: " + (have.empty() ? "none" : have) + ")");
    }

    if (dataType == kAscii) checkAsciiBody(path, data, bodyOffset, cloud, axisField);
    else checkBinaryBody(path, data, bodyOffset, dataType, cloud);

    status = -1;
    why = "corrupt data";
    try {
        status = reader.read(path, cloud);
    } catch (const std::exception& e) {
        why = e.what();
    }
    if (status < 0) throw InputError(path + ": PCL could not read the PCD body (" + why + ")");

    // Look the fields up again: read() parsed the header afresh.
    PointCloud points(size_t(cloud.width) * cloud.height);
    for (int a = 0; a < 3; ++a)
        decodeColumn(path, cloud, cloud.fields.at(fieldIndex(cloud, a)), a, points);
    for (const Vec3& p : points)
        if (!p.allFinite()) throwNonFinite(path, points, cloud);
    return points;
}

}  // namespace cloudsdf::detail
