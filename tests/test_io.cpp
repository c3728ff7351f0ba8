// Stage 0: readCloud / writeCloudPly. Every fixture is written byte by byte
// here (no PCL in the tests), so what the reader must return is known
// exactly; then the real Corn50 file, then every kind of bad input.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/io.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <time.h>

using namespace cloudsdf;
using cloudsdf::test::ScratchDir;
using cloudsdf::test::writeText;

namespace {

constexpr bool kHostBigEndian = __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__;

// Values chosen to expose precision loss (1/3, 0.1), sign and magnitude errors.
const PointCloud kPoints = {{0.1, -2.5, 3.0},
                            {1.0 / 3.0, 1e-7, -123456.789},
                            {0.0, 0.0, 0.0},
                            {42.125, -7.75, 1000.0},
                            {-1e-3, 5.5e5, -0.2}};

PointCloud asFloats(const PointCloud& points) {
    PointCloud out;
    // Element by element: with Eigen 3.4 and GCC 12 at -O2 or more,
    // p.cast<float>().cast<double>() came back unrounded in x and y.
    for (const Vec3& p : points)
        out.emplace_back(double(float(p.x())), double(float(p.y())), double(float(p.z())));
    return out;
}

/// Appends scalars in a chosen byte order.
struct Bytes {
    bool bigEndian = false;
    std::string data;

    template <typename T>
    Bytes& put(T value) {
        char b[sizeof(T)];
        std::memcpy(b, &value, sizeof(T));
        if (bigEndian != kHostBigEndian) std::reverse(b, b + sizeof(T));
        data.append(b, sizeof(T));
        return *this;
    }
};

std::string num(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

/// Runs `read`, expects an E whose message holds every one of `parts`.
template <typename E>
void expectError(const std::function<void()>& read, const std::vector<std::string>& parts) {
    try {
        read();
        ADD_FAILURE() << "no exception";
    } catch (const E& e) {
        for (const auto& part : parts)
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
                << "message '" << e.what() << "' lacks '" << part << "'";
    } catch (const std::exception& e) {
        ADD_FAILURE() << "wrong exception type: " << e.what();
    }
}

/// readCloud(path) must throw E naming the file and saying each of `parts`.
template <typename E>
void expectReadError(const std::string& path, std::vector<std::string> parts) {
    parts.push_back(path);
    SCOPED_TRACE(path);
    expectError<E>([&] { readCloud(path); }, parts);
}

void expectSame(const PointCloud& expected, const PointCloud& actual) {
    ASSERT_EQ(expected.size(), actual.size());
    for (size_t i = 0; i < expected.size(); ++i)
        for (int a = 0; a < 3; ++a) EXPECT_EQ(expected[i][a], actual[i][a]) << "point " << i << " axis " << a;
}

// --- PLY fixtures ---------------------------------------------------------------

/// Vertices with normals and colours around x y z, a 'camera' element with a
/// list before them and a face element after: everything a reader must skip.
std::string plyHeader(const std::string& format, const std::string& coordType, size_t vertices) {
    return "ply\nformat " + format + " 1.0\ncomment test fixture\n"
           "element camera 2\nproperty list uchar int ids\nproperty float focal\n"
           "element vertex " + std::to_string(vertices) + "\n"
           "property float nx\nproperty " + coordType + " x\nproperty " + coordType + " y\n"
           "property uchar red\nproperty " + coordType + " z\nproperty float ny\n"
           "property uint8 green\n"
           "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
}

template <typename Coord>
std::string binaryPly(bool bigEndian, const std::string& coordType, const PointCloud& points) {
    Bytes b{bigEndian, plyHeader(bigEndian ? "binary_big_endian" : "binary_little_endian",
                                 coordType, points.size())};
    b.put<uint8_t>(3).put<int32_t>(7).put<int32_t>(8).put<int32_t>(9).put<float>(1.5f);
    b.put<uint8_t>(0).put<float>(2.5f);  // an empty list
    for (const Vec3& p : points) {
        // Deduced (not explicit) template arguments: Coord is dependent here.
        b.put(0.25f).put(Coord(p.x())).put(Coord(p.y()));
        b.put(uint8_t(200)).put(Coord(p.z())).put(-1.f).put(uint8_t(17));
    }
    b.put<uint8_t>(3).put<int32_t>(0).put<int32_t>(1).put<int32_t>(2);
    b.put<uint8_t>(4).put<int32_t>(1).put<int32_t>(2).put<int32_t>(3).put<int32_t>(4);
    return b.data;
}

std::string asciiPly(const PointCloud& points) {
    std::string s = plyHeader("ascii", "double", points.size());
    s += "3 7 8 9 1.5\n0 2.5\n";
    for (const Vec3& p : points)
        s += "0.25 " + num(p.x()) + " " + num(p.y()) + " 200 " + num(p.z()) + " -1 17\n";
    s += "3 0 1 2\n4 1 2 3 4\n";
    return s;
}

}  // namespace

TEST(ReadPly, AsciiWithExtraPropertiesAndElementsIsExact) {
    ScratchDir dir;
    writeText(dir.file("a.ply"), asciiPly(kPoints));
    expectSame(kPoints, readCloud(dir.file("a.ply")));
}

TEST(ReadPly, BinaryBothEndiansFloatAndDouble) {
    ScratchDir dir;
    for (bool big : {false, true}) {
        SCOPED_TRACE(big ? "big endian" : "little endian");
        writeText(dir.file("d.ply"), binaryPly<double>(big, "double", kPoints));
        expectSame(kPoints, readCloud(dir.file("d.ply")));
        writeText(dir.file("f.ply"), binaryPly<float>(big, "float32", kPoints));
        expectSame(asFloats(kPoints), readCloud(dir.file("f.ply")));
    }
}

TEST(ReadPly, IntegerCoordinateTypes) {
    ScratchDir dir;
    const PointCloud ints = {{1, -2, 3}, {-100, 120, 0}, {7, 8, -9}};
    for (bool big : {false, true}) {
        writeText(dir.file("s.ply"), binaryPly<int16_t>(big, "short", ints));
        expectSame(ints, readCloud(dir.file("s.ply")));
        writeText(dir.file("i.ply"), binaryPly<int32_t>(big, "int32", ints));
        expectSame(ints, readCloud(dir.file("i.ply")));
        writeText(dir.file("c.ply"), binaryPly<int8_t>(big, "char", ints));
        expectSame(ints, readCloud(dir.file("c.ply")));
    }
    const PointCloud unsignedInts = {{1, 2, 3}, {250, 0, 65}};
    writeText(dir.file("u.ply"), binaryPly<uint8_t>(true, "uchar", unsignedInts));
    expectSame(unsignedInts, readCloud(dir.file("u.ply")));
    writeText(dir.file("u16.ply"), binaryPly<uint16_t>(false, "uint16", unsignedInts));
    expectSame(unsignedInts, readCloud(dir.file("u16.ply")));
    writeText(dir.file("u32.ply"), binaryPly<uint32_t>(true, "uint", unsignedInts));
    expectSame(unsignedInts, readCloud(dir.file("u32.ply")));
}

TEST(ReadPly, CrlfHeaderAndUppercaseExtension) {
    ScratchDir dir;
    writeText(dir.file("w.PLY"), "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty float x\r\n"
                                 "property float y\r\nproperty float z\r\nend_header\r\n"
                                 "1 2 3\r\n\r\n4 5 6\r\n");
    expectSame({{1, 2, 3}, {4, 5, 6}}, readCloud(dir.file("w.PLY")));
}

TEST(ReadPly, VertexWithListPropertyInBinary) {
    ScratchDir dir;
    Bytes b{false, "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
                   "property list uchar float tags\nproperty double y\nproperty double z\nend_header\n"};
    b.put<double>(1).put<uint8_t>(2).put<float>(0).put<float>(0).put<double>(2).put<double>(3);
    b.put<double>(4).put<uint8_t>(0).put<double>(5).put<double>(6);
    writeText(dir.file("l.ply"), b.data);
    expectSame({{1, 2, 3}, {4, 5, 6}}, readCloud(dir.file("l.ply")));
}

// --- PCD (read through PCL; the files are written here by hand) --------------------

namespace {

std::string pcdHeader(const std::string& fields, const std::string& sizes, const std::string& types,
                      size_t width, size_t height, const std::string& data) {
    std::string counts;
    for (size_t i = 0, n = std::count(fields.begin(), fields.end(), ' ') + 1; i < n; ++i)
        counts += i ? " 1" : "1";
    return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields +
           "\nSIZE " + sizes + "\nTYPE " + types + "\nCOUNT " + counts + "\nWIDTH " +
           std::to_string(width) + "\nHEIGHT " + std::to_string(height) +
           "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(width * height) + "\nDATA " +
           data + "\n";
}

/// LZF as PCL reads it, using only literal runs (control byte n-1, then n
/// bytes, n <= 32): a valid stream that needs no compressor.
std::string lzfLiterals(const std::string& raw) {
    std::string out;
    for (size_t i = 0; i < raw.size(); i += 32) {
        const size_t n = std::min<size_t>(32, raw.size() - i);
        out.push_back(static_cast<char>(n - 1));
        out.append(raw, i, n);
    }
    return out;
}

}  // namespace

TEST(ReadPcd, Ascii) {
    ScratchDir dir;
    std::string s = pcdHeader("x y z rgb", "4 4 4 4", "F F F U", kPoints.size(), 1, "ascii");
    for (const Vec3& p : kPoints)
        s += num(float(p.x())) + " " + num(float(p.y())) + " " + num(float(p.z())) + " 4278190080\n";
    writeText(dir.file("a.pcd"), s);
    expectSame(asFloats(kPoints), readCloud(dir.file("a.pcd")));
}

TEST(ReadPcd, BinaryDoubleWithExtraField) {
    ScratchDir dir;
    Bytes b{false, pcdHeader("intensity x y z", "4 8 8 8", "F F F F", kPoints.size(), 1, "binary")};
    for (const Vec3& p : kPoints) b.put<float>(0.5f).put<double>(p.x()).put<double>(p.y()).put<double>(p.z());
    writeText(dir.file("b.PCD"), b.data);
    expectSame(kPoints, readCloud(dir.file("b.PCD")));
}

TEST(ReadPcd, BinaryCompressed) {
    ScratchDir dir;
    // binary_compressed stores field after field (all x, then all y, ...).
    Bytes raw;
    for (int a = 0; a < 3; ++a)
        for (const Vec3& p : kPoints) raw.put<float>(float(p[a]));
    for (const Vec3& p : kPoints) raw.put<uint16_t>(static_cast<uint16_t>(p.x() > 0));
    const std::string packed = lzfLiterals(raw.data);
    Bytes b{false, pcdHeader("x y z label", "4 4 4 2", "F F F U", kPoints.size(), 1,
                             "binary_compressed")};
    b.put<uint32_t>(uint32_t(packed.size())).put<uint32_t>(uint32_t(raw.data.size()));
    b.data += packed;
    writeText(dir.file("c.pcd"), b.data);
    expectSame(asFloats(kPoints), readCloud(dir.file("c.pcd")));
}

TEST(ReadPcd, OrganizedCloudWithMissingPointsSaysSo) {
    ScratchDir dir;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    Bytes b{false, pcdHeader("x y z", "4 4 4", "F F F", 3, 2, "binary")};
    for (int i = 0; i < 6; ++i) {
        const float v = (i == 4 || i == 5) ? nan : float(i);
        b.put<float>(v).put<float>(v).put<float>(v);
    }
    writeText(dir.file("o.pcd"), b.data);
    expectReadError<InputError>(dir.file("o.pcd"),
                                {"point 4", "row 1, column 1", "organized 3 x 2", "NaN", "2 of 6"});
}

TEST(ReadPcd, BadInputs) {
    ScratchDir dir;
    const std::string head = pcdHeader("x y z", "4 4 4", "F F F", 3, 1, "ascii");
    // PCL alone would turn this short line into the point (0, 0, 0).
    writeText(dir.file("short.pcd"), head + "1 2 3\n4 5\n7 8 9\n");
    expectReadError<InputError>(dir.file("short.pcd"), {"line 13", "point 1", "2 values"});
    writeText(dir.file("word.pcd"), head + "1 2 3\n4 five 6\n7 8 9\n");
    expectReadError<InputError>(dir.file("word.pcd"), {"line 13", "'five'"});
    writeText(dir.file("few.pcd"), head + "1 2 3\n");
    expectReadError<InputError>(dir.file("few.pcd"), {"truncated", "3 points", "holds 1"});
    writeText(dir.file("many.pcd"), head + "1 2 3\n4 5 6\n7 8 9\n1 1 1\n");
    expectReadError<InputError>(dir.file("many.pcd"), {"line 15", "more points"});
    writeText(dir.file("nan.pcd"), head + "1 2 3\nnan 5 6\n7 8 9\n");
    expectReadError<InputError>(dir.file("nan.pcd"), {"point 1", "non-finite"});

    Bytes cut{false, pcdHeader("x y z", "4 4 4", "F F F", 4, 1, "binary")};
    for (int i = 0; i < 10; ++i) cut.put<float>(1.f);  // 3 points and a bit
    writeText(dir.file("cut.pcd"), cut.data);
    expectReadError<InputError>(dir.file("cut.pcd"), {"truncated", "4 points", "holds 3"});

    writeText(dir.file("noxyz.pcd"), pcdHeader("a b c", "4 4 4", "F F F", 1, 1, "ascii") + "1 2 3\n");
    expectReadError<InputError>(dir.file("noxyz.pcd"), {"no 'x' field", "a b c"});
    writeText(dir.file("zero.pcd"), pcdHeader("x y z", "4 4 4", "F F F", 0, 1, "ascii"));
    expectReadError<InputError>(dir.file("zero.pcd"), {"no points"});
    const std::string fields = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
    writeText(dir.file("bare.pcd"), fields + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA\n1 2 3\n");
    expectReadError<InputError>(dir.file("bare.pcd"), {"malformed PCD header"});  // PCL throws
    writeText(dir.file("wh.pcd"), fields + "WIDTH 2\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n");
    expectReadError<InputError>(dir.file("wh.pcd"), {"malformed PCD header"});
    Bytes packed{false, pcdHeader("x y z", "4 4 4", "F F F", 1, 1, "binary_compressed")};
    packed.put<uint32_t>(13).put<uint32_t>(16).put<uint8_t>(11).data += std::string(12, '\0');
    writeText(dir.file("size.pcd"), packed.data);
    expectReadError<InputError>(dir.file("size.pcd"), {"corrupt binary_compressed", "16 bytes", "need 12"});
    writeText(dir.file("junk.pcd"), "hello world\n");
    expectReadError<InputError>(dir.file("junk.pcd"), {"not a PCD file"});
    writeText(dir.file("empty.pcd"), "");
    expectReadError<InputError>(dir.file("empty.pcd"), {"no points"});
    expectReadError<IoError>(dir.file("missing.pcd"), {"cannot open", "No such file"});
}

// --- text formats -------------------------------------------------------------------

TEST(ReadText, XyzWithSpacesCommentsAndBlankLines) {
    ScratchDir dir;
    writeText(dir.file("p.xyz"), "# a comment\n\n  1 2 3\n4\t5   6\n   \n# another\n-7e-1 +8 9.5\n");
    expectSame({{1, 2, 3}, {4, 5, 6}, {-0.7, 8, 9.5}}, readCloud(dir.file("p.xyz")));
}

TEST(ReadText, CsvWithHeaderAndTxtWithSixColumns) {
    ScratchDir dir;
    writeText(dir.file("p.csv"), "x,y,z\r\n1,2,3\r\n4, 5 ,6\r\n");
    expectSame({{1, 2, 3}, {4, 5, 6}}, readCloud(dir.file("p.csv")));
    std::string txt;
    for (const Vec3& p : kPoints) txt += num(p.x()) + " " + num(p.y()) + " " + num(p.z()) + " 255 128 0\n";
    writeText(dir.file("p.TXT"), txt);
    expectSame(kPoints, readCloud(dir.file("p.TXT")));
}

TEST(ReadText, PtsWithCountLine) {
    ScratchDir dir;
    writeText(dir.file("p.pts"), "2\n1 2 3 -1200 10 20 30\n4 5 6 -1100 10 20 30\n");
    expectSame({{1, 2, 3}, {4, 5, 6}}, readCloud(dir.file("p.pts")));
}

// --- real data ------------------------------------------------------------------------

TEST(ReadPly, Corn50LoadsQuickly) {
    CLOUDSDF_REQUIRE_SHARED(path, "corn50/10.ply");
    readCloud(path);  // warm the page cache: measure parsing, not the disk
    // CPU time as well as wall time: on a shared machine only it is stable.
    const auto cpuMs = [] {
        timespec t{};
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
        return 1e3 * double(t.tv_sec) + 1e-6 * double(t.tv_nsec);
    };
    const auto start = std::chrono::steady_clock::now();
    const double cpuStart = cpuMs();
    const PointCloud points = readCloud(path);
    const double cpu = cpuMs() - cpuStart;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ info     ] corn50/10.ply: %zu points read in %.2f ms wall, %.2f ms cpu\n",
                points.size(), ms, cpu);
    ASSERT_EQ(points.size(), 70870u);
    // Bounds, first and last point as decoded independently (Python struct).
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    EXPECT_EQ(lo, Vec3(-0.41684398, -0.69470644, -0.72947198));
    EXPECT_EQ(hi, Vec3(0.4783403, 0.76668692, 0.93656504));
    EXPECT_EQ(points.front(), Vec3(-0.01679679, -0.037185062, 0.87598991));
    EXPECT_EQ(points.back(), Vec3(-0.0028624134, -0.0082211662, -0.71238083));
}

// --- bad input --------------------------------------------------------------------------

TEST(ReadErrors, MissingEmptyUnknownAndDirectory) {
    ScratchDir dir;
    expectReadError<IoError>(dir.file("nope.ply"), {"cannot open", "No such file"});
    expectReadError<IoError>(dir.file("nope.xyz"), {"cannot open"});
    writeText(dir.file("empty.ply"), "");
    expectReadError<InputError>(dir.file("empty.ply"), {"no points"});
    writeText(dir.file("comments.xyz"), "# nothing\n\n");
    expectReadError<InputError>(dir.file("comments.xyz"), {"no points"});
    writeText(dir.file("cloud.obj"), "v 1 2 3\n");
    expectReadError<InputError>(dir.file("cloud.obj"), {"unknown extension '.obj'", ".ply", ".pcd", ".xyz"});
    writeText(dir.file("cloud"), "1 2 3\n");
    expectReadError<InputError>(dir.file("cloud"), {"no file extension", ".csv"});
    std::filesystem::create_directory(dir.file("sub.ply"));
    expectReadError<IoError>(dir.file("sub.ply"), {"cannot open", "Is a directory"});
}

TEST(ReadErrors, TruncatedAndLyingPly) {
    ScratchDir dir;
    std::string full = binaryPly<double>(false, "double", kPoints);
    // Cut inside the third vertex: faces and two vertices and a bit are gone.
    const size_t vertexBytes = 8 * 3 + 4 + 4 + 1 + 1, faceBytes = 13 + 17;
    writeText(dir.file("cut.ply"), full.substr(0, full.size() - faceBytes - 2 * vertexBytes - 5));
    expectReadError<InputError>(dir.file("cut.ply"), {"truncated", "declares 5 vertices", "holds 2"});
    // Header says 1000 vertices, the body has 5 (and the faces, read as vertices).
    std::string lying = full;
    lying.replace(lying.find("element vertex 5"), 16, "element vertex 1000");
    writeText(dir.file("lying.ply"), lying);
    expectReadError<InputError>(dir.file("lying.ply"), {"truncated", "1000", "holds 5"});
    std::string lyingAscii = asciiPly(kPoints);
    lyingAscii.replace(lyingAscii.find("element vertex 5"), 16, "element vertex 9");
    writeText(dir.file("lying_ascii.ply"), lyingAscii);
    // The two face lines are read as vertices, and do not fit.
    expectReadError<InputError>(dir.file("lying_ascii.ply"), {"line", "vertex 5", "too few"});
    lyingAscii = asciiPly(kPoints);
    lyingAscii.replace(lyingAscii.find("element face 2"), 14, "element face 0");
    lyingAscii.replace(lyingAscii.find("element vertex 5"), 16, "element vertex 9");
    writeText(dir.file("lying_ascii2.ply"), lyingAscii.substr(0, lyingAscii.find("3 0 1 2\n")));
    expectReadError<InputError>(dir.file("lying_ascii2.ply"), {"truncated", "declares 9", "holds 5"});
    writeText(dir.file("no_end.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
    expectReadError<InputError>(dir.file("no_end.ply"), {"end_header"});
}

TEST(ReadErrors, MalformedPlyHeaders) {
    ScratchDir dir;
    const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
    writeText(dir.file("nox.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\n"
                                   "property float z\nend_header\n1 2\n");
    expectReadError<InputError>(dir.file("nox.ply"), {"no 'x' property", "y z"});
    writeText(dir.file("fmt.ply"), "ply\nformat binary_middle_endian 1.0\nelement vertex 1\n" + xyz + "end_header\n");
    expectReadError<InputError>(dir.file("fmt.ply"), {"unknown format 'binary_middle_endian'"});
    writeText(dir.file("novertex.ply"), "ply\nformat ascii 1.0\nelement face 0\nend_header\n");
    expectReadError<InputError>(dir.file("novertex.ply"), {"no vertex element"});
    writeText(dir.file("zero.ply"), "ply\nformat ascii 1.0\nelement vertex 0\n" + xyz + "end_header\n");
    expectReadError<InputError>(dir.file("zero.ply"), {"no points"});
    writeText(dir.file("type.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n");
    expectReadError<InputError>(dir.file("type.ply"), {"line 4", "unknown property type 'real'"});
    writeText(dir.file("magic.ply"), "PLY?\n");
    expectReadError<InputError>(dir.file("magic.ply"), {"not a PLY file"});
    writeText(dir.file("word.ply"), "ply\nformat ascii 1.0\nelement vertex 2\n" + xyz + "end_header\n1 2 3\n4 x 6\n");
    expectReadError<InputError>(dir.file("word.ply"), {"line 9", "'x' is not a number"});
}

TEST(ReadErrors, NonFiniteCoordinates) {
    ScratchDir dir;
    writeText(dir.file("nan.ply"), "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                   "property float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n7 nan 9\n");
    expectReadError<InputError>(dir.file("nan.ply"), {"point 2", "line 10", "non-finite"});
    PointCloud bad = kPoints;
    bad[3].z() = std::numeric_limits<double>::infinity();
    writeText(dir.file("inf.ply"), binaryPly<double>(true, "double", bad));
    expectReadError<InputError>(dir.file("inf.ply"), {"point 3", "non-finite", "inf"});
    writeText(dir.file("inf.xyz"), "1 2 3\n# skip\n4 5 6\nInf 0 0\n");
    expectReadError<InputError>(dir.file("inf.xyz"), {"point 2", "line 4", "non-finite"});
}

TEST(ReadErrors, TextLineWithTooFewNumbers) {
    ScratchDir dir;
    writeText(dir.file("two.xyz"), "1 2 3\n4 5 6\n7 8\n");
    expectReadError<InputError>(dir.file("two.xyz"), {"line 3", "at least 3 numbers", "found 2"});
    writeText(dir.file("hole.csv"), "x,y,z\n1,,3\n");
    expectReadError<InputError>(dir.file("hole.csv"), {"line 2", "found 1"});
    // A header is only allowed as the first line.
    writeText(dir.file("late.txt"), "1 2 3\nx y z\n");
    expectReadError<InputError>(dir.file("late.txt"), {"line 2", "found 0"});
    // A count line is only a .pts convention.
    writeText(dir.file("count.xyz"), "2\n1 2 3\n4 5 6\n");
    expectReadError<InputError>(dir.file("count.xyz"), {"line 1", "found 1"});
}

TEST(ReadErrors, EveryPrefixOfAFileFailsCleanly) {
    // Cut a file after every byte: each prefix must either read the right
    // points (cut after the vertices: the faces are not needed) or throw
    // InputError naming the file; nothing may crash or return other points.
    ScratchDir dir;
    Bytes pcd{false, pcdHeader("x y z", "4 4 4", "F F F", 3, 1, "binary_compressed")};
    {
        Bytes raw;
        for (int a = 0; a < 3; ++a)
            for (int i = 0; i < 3; ++i) raw.put<float>(float(kPoints[i][a]));
        const std::string packed = lzfLiterals(raw.data);
        pcd.put<uint32_t>(uint32_t(packed.size())).put<uint32_t>(uint32_t(raw.data.size()));
        pcd.data += packed;
    }
    const PointCloud three(kPoints.begin(), kPoints.begin() + 3);
    const struct {
        std::string name, bytes;
        PointCloud points;
    } files[] = {{"b.ply", binaryPly<double>(true, "double", kPoints), kPoints},
                 {"a.ply", asciiPly(kPoints), kPoints},
                 {"c.pcd", pcd.data, asFloats(three)}};
    for (const auto& f : files) {
        for (size_t n = 0; n < f.bytes.size(); ++n) {
            const std::string path = dir.file(std::to_string(n) + f.name);
            writeText(path, f.bytes.substr(0, n));
            try {
                const PointCloud got = readCloud(path);
                ASSERT_EQ(got.size(), f.points.size()) << path;
                for (size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], f.points[i]) << path;
            } catch (const InputError& e) {
                ASSERT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
            }
            std::filesystem::remove(path);
        }
    }
}

// --- writing --------------------------------------------------------------------------------

TEST(WritePly, RoundTripAsFloat) {
    ScratchDir dir;
    writeCloudPly(dir.file("out.ply"), kPoints);
    expectSame(asFloats(kPoints), readCloud(dir.file("out.ply")));
    const std::string bytes = cloudsdf::test::readText(dir.file("out.ply"));
    EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
    EXPECT_EQ(cloudsdf::test::listDir(dir.path()), std::vector<std::string>{"out.ply"});  // no temporaries
}

TEST(WritePly, UnwritablePathThrowsAndLeavesNothing) {
    ScratchDir dir;
    expectError<IoError>([&] { writeCloudPly(dir.file("no/such/dir/out.ply"), kPoints); },
                         {"no/such/dir/out.ply"});
    EXPECT_TRUE(cloudsdf::test::listDir(dir.path()).empty());
}
