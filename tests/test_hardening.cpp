// Issue 16: hostile inputs. Every reader must refuse a header that promises
// more than the file holds, at once, with one error naming the file; outputs
// are checked before any work. The files in tests/fuzz/regressions/ (inputs
// that crashed, hung or exhausted memory in a reader once) are fed to their
// reader here, in the normal suite, each within a time bound.
#include "support.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/synth.h>
#include <cloudsdf/volume.h>

#include <openvdb/openvdb.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>

using namespace cloudsdf;
using cloudsdf::test::ScratchDir;
using cloudsdf::test::writeText;
namespace fs = std::filesystem;

namespace {

/// `read` must throw E within `seconds`, its message naming `path` and
/// holding each of `parts`, on one short line.
template <typename E>
void expectError(const std::string& path, const std::function<void()>& read,
                 std::vector<std::string> parts, double seconds = 5.0) {
    SCOPED_TRACE(path);
    parts.push_back(path);
    const auto start = std::chrono::steady_clock::now();
    try {
        read();
        ADD_FAILURE() << "no exception";
    } catch (const E& e) {
        const std::string m = e.what();
        for (const auto& part : parts)
            EXPECT_NE(m.find(part), std::string::npos) << "message '" << m << "' lacks '" << part << "'";
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
        EXPECT_LT(m.size(), 400u) << m;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "wrong exception type: " << e.what();
    }
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(took, seconds);
}

void cloudError(const std::string& path, const std::vector<std::string>& parts) {
    expectError<InputError>(path, [&] { readCloud(path); }, parts);
}
void meshError(const std::string& path, const std::vector<std::string>& parts) {
    expectError<InputError>(path, [&] { readMesh(path); }, parts);
}

std::string le32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
std::string f32(float v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

const std::string kPcdXyz = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

}  // namespace

// --- PCD -------------------------------------------------------------------------

TEST(HostilePcd, HeaderLineAfterDataIsBodyAndTheBodySizeMustMatch) {
    // The over-read of issue 16: PCL parsed a FIELDS line after DATA, which
    // grew the point step but not the buffer. Here the bytes after DATA are
    // the body, and a body that is not POINTS x step bytes is refused.
    ScratchDir dir;
    std::string s = kPcdXyz + "WIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary\n"
                              "FIELDS x y z pad\nSIZE 4 4 4 4000\nTYPE F F F U\nCOUNT 1 1 1 1\n";
    for (int i = 0; i < 3000; ++i) s += f32(float(i));
    writeText(dir.file("after.pcd"), s);
    cloudError(dir.file("after.pcd"), {"binary body holds", "1000 x 12 = 12000"});
}

TEST(HostilePcd, CountsSizesAndOverflowsAreRefusedBeforeAnyAllocation) {
    ScratchDir dir;
    const std::string tail = "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n" + std::string(12, '\0');
    writeText(dir.file("count.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1073741824 1 1\n" + tail);
    cloudError(dir.file("count.pcd"), {"malformed PCD header", "COUNT of field 'x'", "1073741824"});
    writeText(dir.file("size.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE -4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + tail);
    cloudError(dir.file("size.pcd"), {"malformed PCD header", "SIZE", "'-4'"});
    writeText(dir.file("size3.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE 3 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + tail);
    cloudError(dir.file("size3.pcd"), {"SIZE of field 'x' is 3"});
    writeText(dir.file("ftype.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE 2 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + tail);
    cloudError(dir.file("ftype.pcd"), {"TYPE F with SIZE 2"});
    // 2^32 x 24 wraps to 0 in 32 bits: PCL asked for 96 GiB.
    writeText(dir.file("wrap.pcd"), kPcdXyz + "WIDTH 4294967296\nHEIGHT 24\nPOINTS 0\nDATA binary\n");
    cloudError(dir.file("wrap.pcd"), {"malformed PCD header", "4294967296 x 24", "differs from POINTS 0"});
    writeText(dir.file("big.pcd"), kPcdXyz + "WIDTH 99999999999999999999\nHEIGHT 1\nDATA binary\n");
    cloudError(dir.file("big.pcd"), {"WIDTH", "too large"});
    writeText(dir.file("ovf.pcd"), kPcdXyz + "WIDTH 18446744073709551615\nHEIGHT 2\nDATA binary\n");
    cloudError(dir.file("ovf.pcd"), {"WIDTH x HEIGHT overflows"});
    // POINTS x step = 4 GiB in a file of 100 bytes: refused at once (PCL: 31 s, 4.3 GB).
    writeText(dir.file("4g.pcd"), kPcdXyz + "WIDTH 357913942\nHEIGHT 1\nPOINTS 357913942\nDATA binary\n" +
                                      std::string(24, '\0'));
    cloudError(dir.file("4g.pcd"), {"truncated", "357913942 points", "holds 2"});
    // A compressed body that claims to unpack to 4 GiB from 8 bytes.
    std::string packed = kPcdXyz + "WIDTH 357913941\nHEIGHT 1\nPOINTS 357913941\nDATA binary_compressed\n";
    packed += le32(8) + le32(4294967292u) + std::string(8, '\0');
    writeText(dir.file("4gz.pcd"), packed);
    cloudError(dir.file("4gz.pcd"), {"corrupt binary_compressed", "8 compressed bytes cannot unpack"});
    // A corrupt LZF stream (a back reference before the start).
    std::string lzf = kPcdXyz + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary_compressed\n";
    lzf += le32(2) + le32(12) + std::string("\xe0\xff", 2);
    writeText(dir.file("lzf.pcd"), lzf);
    cloudError(dir.file("lzf.pcd"), {"bad LZF data"});
    // Keywords twice, unknown lines, field lists that disagree.
    writeText(dir.file("twice.pcd"), kPcdXyz + "FIELDS a b c\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
    cloudError(dir.file("twice.pcd"), {"FIELDS given twice"});
    writeText(dir.file("disagree.pcd"), "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
    cloudError(dir.file("disagree.pcd"), {"FIELDS has 3 entries, SIZE 2"});
    writeText(dir.file("uint.pcd"), "FIELDS x y z\nSIZE 1 4 4\nTYPE U F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n300 2 3\n");
    cloudError(dir.file("uint.pcd"), {"line 7", "'300' does not fit field 'x'"});
}

TEST(HostilePcd, ValidVariantsStillRead) {
    ScratchDir dir;
    // Integer fields, COUNT > 1 before x, no COUNT line, no POINTS line.
    std::string s = "VERSION 0.7\nFIELDS h x y z\nSIZE 2 2 4 8\nTYPE U I I F\nCOUNT 3 1 1 1\nWIDTH 2\nHEIGHT 1\nDATA binary\n";
    for (int i = 0; i < 2; ++i) {
        const uint16_t h[3] = {1, 2, 3};
        const int16_t x = int16_t(-5 + i);
        const int32_t y = 70000 + i;
        const double z = 0.1 * i;
        s.append(reinterpret_cast<const char*>(h), 6);
        s.append(reinterpret_cast<const char*>(&x), 2);
        s.append(reinterpret_cast<const char*>(&y), 4);
        s.append(reinterpret_cast<const char*>(&z), 8);
    }
    writeText(dir.file("ints.pcd"), s);
    const PointCloud p = readCloud(dir.file("ints.pcd"));
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p[1], Vec3(-4, 70001, 0.1));
    writeText(dir.file("a.pcd"), "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n0.1 2 3\n\n4 5 6\n");
    const PointCloud a = readCloud(dir.file("a.pcd"));
    ASSERT_EQ(a.size(), 2u);
    EXPECT_EQ(a[0].x(), double(0.1f));
}

// --- PLY clouds ---------------------------------------------------------------------

TEST(HostilePly, ElementWithoutPropertiesAndAHugeCountDoesNotLoop) {
    ScratchDir dir;
    std::string s = "ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\n"
                    "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    s += f32(1) + f32(2) + f32(3);
    writeText(dir.file("junk.ply"), s);
    const auto start = std::chrono::steady_clock::now();
    const PointCloud p = readCloud(dir.file("junk.ply"));  // the items take no bytes
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0], Vec3(1, 2, 3));
    // With a list, a count the bytes cannot hold fails at once.
    std::string l = "ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\n"
                    "property list uchar int ids\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n" + std::string(100, '\0');
    writeText(dir.file("list.ply"), l);
    cloudError(dir.file("list.ply"), {"truncated", "1000000000000000000 'junk' elements"});
}

TEST(HostilePly, CountOverflowIsNotNoPoints) {
    ScratchDir dir;
    writeText(dir.file("big.ply"), "ply\nformat ascii 1.0\nelement vertex 18446744073709551616\n"
                                   "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
    cloudError(dir.file("big.ply"), {"PLY header line 3", "count 18446744073709551616 is too large"});
}

// --- meshes (our readers, not OpenMesh's) -------------------------------------------

TEST(HostileMesh, WhatCrashedOrHungOpenMeshIsAClearError) {
    ScratchDir dir;
    writeText(dir.file("slash.obj"), "v 0 0 0\nf /1\n");  // OpenMesh: assertion, SIGABRT
    meshError(dir.file("slash.obj"), {"line 2", "a face needs at least 3"});
    writeText(dir.file("slash3.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n");
    meshError(dir.file("slash3.obj"), {"line 4", "bad face vertex '/1'"});
    writeText(dir.file("range.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");  // OpenMesh dropped it
    meshError(dir.file("range.obj"), {"refers to vertex 3", "has 3 vertices"});
    writeText(dir.file("neg.obj"), "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n");
    meshError(dir.file("neg.obj"), {"line 3", "out of range"});
    writeText(dir.file("noend.ply"), "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                     "property float y\nproperty float z\n");  // OpenMesh printed forever
    meshError(dir.file("noend.ply"), {"no end_header"});
    writeText(dir.file("face2e9.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2000000000 0 1 2\n");
    meshError(dir.file("face2e9.off"), {"line 6", "bad vertex count '2000000000'"});
    writeText(dir.file("offrange.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
    meshError(dir.file("offrange.off"), {"line 6", "'3' is not in 0 .. 2"});
    writeText(dir.file("offcount.off"), "OFF\n3000000000 1 0\n0 0 0\n");
    meshError(dir.file("offcount.off"), {"truncated", "3000000000 vertices"});
    std::string faces = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                        "property float y\nproperty float z\nelement face 1099511627776\n"
                        "property list uchar int vertex_indices\nend_header\n";
    for (int i = 0; i < 9; ++i) faces += f32(float(i % 2));
    faces += std::string("\x03", 1) + le32(0) + le32(1) + le32(2);
    writeText(dir.file("faces.ply"), faces);  // OpenMesh grew past 2.3 GB
    meshError(dir.file("faces.ply"), {"truncated", "1099511627776 'face' elements"});
    std::string stl(80, ' ');
    stl += le32(1000000000);
    writeText(dir.file("lie.stl"), stl + std::string(50, '\0'));
    meshError(dir.file("lie.stl"), {"binary STL declares 1000000000 triangles"});
    writeText(dir.file("open.stl"), "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n");
    meshError(dir.file("open.stl"), {"loop is not closed"});
}

TEST(HostileMesh, EveryFormatReadsTheSameTetrahedron) {
    ScratchDir dir;
    writeText(dir.file("t.obj"), "# tet\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\n"
                                 "f 1/1 3/1 2/1\nf 1//1 2//1 4//1\nf -4 -1 -2\nf 2 3 4\n");
    writeText(dir.file("t.off"), "OFF # comment\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
                                 "3 0 2 1\n3 0 1 3\n3 0 3 2 255 0 0\n3 1 2 3\n");
    writeText(dir.file("t.ply"), "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\n"
                                 "property double y\nproperty double z\nelement face 4\n"
                                 "property uchar flags\nproperty list uchar int vertex_indices\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n0 0 1\n7 3 0 2 1\n7 3 0 1 3\n7 3 0 3 2\n7 3 1 2 3\n");
    std::string b = "ply\nformat binary_little_endian 1.0\nelement face 4\n"
                    "property list uchar uint vertex_indices\nelement vertex 4\nproperty float x\n"
                    "property float y\nproperty float z\nend_header\n";
    const int tris[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    for (const auto& t : tris) b += std::string("\x03", 1) + le32(t[0]) + le32(t[1]) + le32(t[2]);
    const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (const auto& p : v) b += f32(p[0]) + f32(p[1]) + f32(p[2]);
    writeText(dir.file("tb.ply"), b);
    std::string stl(80, ' ');
    stl += le32(4);
    for (const auto& t : tris) {
        stl += std::string(12, '\0');
        for (int k : t) stl += f32(v[k][0]) + f32(v[k][1]) + f32(v[k][2]);
        stl += std::string(2, '\0');
    }
    writeText(dir.file("t.stl"), stl);
    std::string astl = "solid t\n";
    for (const auto& t : tris) {
        astl += "facet normal 0 0 0\nouter loop\n";
        for (int k : t) astl += "vertex " + std::to_string(v[k][0]) + " " + std::to_string(v[k][1]) + " " +
                                std::to_string(v[k][2]) + "\n";
        astl += "endloop\nendfacet\n";
    }
    writeText(dir.file("ta.stl"), astl + "endsolid t\n");
    for (const char* name : {"t.obj", "t.off", "t.ply", "tb.ply", "t.stl", "ta.stl"}) {
        SCOPED_TRACE(name);
        const TriangleMesh m = readMesh(dir.file(name));
        EXPECT_EQ(m.vertices.size(), 4u);
        ASSERT_EQ(m.triangles.size(), 4u);
        double volume = 0;  // outward (counter-clockwise) faces: +1/6
        for (const auto& t : m.triangles)
            volume += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
        EXPECT_NEAR(volume, 1.0 / 6.0, 1e-12);
    }
}

// --- .vdb -------------------------------------------------------------------------------

namespace {

SdfVolume smallSphere() {
    VolumeSettings vs;
    vs.resolution = 16;
    return distanceVolume(*makeSphere(0.6), 0.02, vs);
}

std::string bytesOf(const std::string& path) { return cloudsdf::test::readText(path); }

void vdbError(const std::string& path, const std::vector<std::string>& parts) {
    expectError<InputError>(path, [&] { readVolume(path, true); }, parts, 10.0);
}

}  // namespace

TEST(HostileVdb, ShiftedTruncatedAndCorruptFilesFailFastWithShortLines) {
    ScratchDir dir;
    writeVolume(dir.file("ok.vdb"), smallSphere());
    const std::string ok = bytesOf(dir.file("ok.vdb"));
    ASSERT_GT(ok.size(), 200u);
    EXPECT_NO_THROW(readVolume(dir.file("ok.vdb"), true));
    writeText(dir.file("shift.vdb"), std::string(1, '\0') + ok);  // 70 s and 11.5 GB before
    vdbError(dir.file("shift.vdb"), {"not an OpenVDB file"});
    writeText(dir.file("shift2.vdb"), ok.substr(0, 8) + ok.substr(9));  // one byte gone inside
    expectError<InputError>(dir.file("shift2.vdb"), [&] { readVolume(dir.file("shift2.vdb")); }, {}, 10.0);
    // Truncated anywhere: a short error, never a crash (22-33 KB lines before).
    for (const size_t n : {size_t(10), size_t(60), size_t(100), ok.size() / 3, ok.size() / 2, ok.size() - 10}) {
        const std::string p = dir.file("cut" + std::to_string(n) + ".vdb");
        writeText(p, ok.substr(0, n));
        expectError<InputError>(p, [&] { readVolume(p, true); }, {}, 10.0);
    }
    // A file metadata count of 2^32 - 1.
    std::string len = ok;
    std::memset(&len[57], 0xff, 4);
    writeText(dir.file("len.vdb"), len);
    vdbError(dir.file("len.vdb"), {"not a valid OpenVDB file"});
}

// --- .vdb trees (src/vdb_check.cpp walks them before OpenVDB does) ----------------------

namespace {

const std::string kLegacyVdb = std::string(CLOUDSDF_TEST_SOURCE_DIR) + "/data/legacy/plant2_0.1.0.vdb";

/// A volume with both point lists, as convert writes it.
SdfVolume sphereWithPoints() {
    SdfVolume v = smallSphere();
    if (v.cloudPoints.empty()) v.cloudPoints = {Vec3(0.1, 0.2, 0.3), Vec3(-0.4, 0.5, 0.6), Vec3(0.7, -0.8, 0.9)};
    if (v.surfacePoints.empty()) v.surfacePoints = {Vec3(0.6, 0, 0), Vec3(0, 0.6, 0)};
    return v;
}

/// `from`'s grids and file metadata written again by OpenVDB with `compression`
/// (io::COMPRESS_*), as half floats if `half`.
void resave(const std::string& from, const std::string& to, uint32_t compression, bool half) {
    openvdb::io::File in(from);
    in.open(false);
    openvdb::GridPtrVecPtr grids = in.getGrids();
    openvdb::MetaMap::Ptr meta = in.getMetadata();
    in.close();
    for (auto& g : *grids) g->setSaveFloatAsHalf(half);
    openvdb::io::File out(to);
    out.setCompression(compression);
    out.write(*grids, *meta);
    out.close();
}

/// Where grid `name`'s first root child's compression metadata byte is:
/// after its transform (UniformScaleTranslateMap: 144 bytes), the tree's
/// buffer count, the background, the tile and child counts, the tiles, the
/// child's origin and its two 4096-byte masks. `value`: bytes per value.
const std::string kMap = std::string("\x18\0\0\0UniformScaleTranslateMap", 28);
size_t firstInternalMeta(const std::string& bytes, const std::string& name, size_t value) {
    const size_t at = bytes.find(kMap, bytes.find(le32(uint32_t(name.size())) + name));
    EXPECT_NE(at, std::string::npos);
    if (at == std::string::npos) return 0;
    size_t pos = at + kMap.size() + 144 + 4 + value;
    uint32_t tiles;
    std::memcpy(&tiles, &bytes[pos], 4);
    return pos + 8 + size_t(tiles) * (13 + value) + 12 + 2 * 4096;
}
/// Where that node's value chunk starts (an int64 size, then the chunk;
/// with blosc or zip): after the metadata byte and what it adds.
size_t firstInternalChunk(const std::string& bytes, const std::string& name, size_t value) {
    size_t pos = firstInternalMeta(bytes, name, value);
    const int meta = bytes[pos++];
    if (meta == 2 || meta == 4 || meta == 5) pos += value;
    if (meta == 5) pos += value;
    if (meta >= 3 && meta <= 5) pos += 4096;
    return pos;
}

int64_t int64At(const std::string& bytes, size_t pos) {
    int64_t v;
    std::memcpy(&v, &bytes[pos], 8);
    return v;
}
std::string withInt64(std::string bytes, size_t pos, int64_t v) {
    std::memcpy(&bytes[pos], &v, 8);
    return bytes;
}

}  // namespace

TEST(HostileVdb, ValidVolumesInEveryCompressionAndAsHalfFloatsStillRead) {
    // The walk must accept whatever OpenVDB writes: every compression it
    // supports, half floats, its own point grids (the legacy file).
    openvdb::initialize();
    ScratchDir dir;
    const SdfVolume v = sphereWithPoints();
    writeVolume(dir.file("ok.vdb"), v);
    const SdfVolume ok = readVolume(dir.file("ok.vdb"), true);
    const SdfVolume legacy = readVolume(kLegacyVdb, true);
    ASSERT_FALSE(ok.cloudPoints.empty());
    ASSERT_FALSE(legacy.cloudPoints.empty());
    using namespace openvdb::io;
    for (const uint32_t c : std::vector<uint32_t>{COMPRESS_NONE, COMPRESS_ZIP, COMPRESS_ACTIVE_MASK,
                                                  COMPRESS_ZIP | COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC,
                                                  COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK})
        for (const bool half : {false, true}) {
            SCOPED_TRACE("compression " + std::to_string(c) + (half ? ", half floats" : ""));
            const std::string p = dir.file("c" + std::to_string(c) + (half ? "h" : "") + ".vdb");
            resave(dir.file("ok.vdb"), p, c, half);
            SdfVolume r;
            ASSERT_NO_THROW(r = readVolume(p, true));
            EXPECT_EQ(r.grid->activeVoxelCount(), ok.grid->activeVoxelCount());
            EXPECT_EQ(r.cloudPoints.size(), ok.cloudPoints.size());
            EXPECT_EQ(r.surfacePoints.size(), ok.surfacePoints.size());
            if (!half) {
                EXPECT_TRUE(r.cloudPoints == ok.cloudPoints);
                for (auto it = ok.grid->cbeginValueOn(); it; ++it)
                    ASSERT_EQ(r.grid->tree().getValue(it.getCoord()), *it);
            }
            const std::string q = dir.file("legacy" + std::to_string(c) + (half ? "h" : "") + ".vdb");
            resave(kLegacyVdb, q, c, half);
            SdfVolume l;
            ASSERT_NO_THROW(l = readVolume(q, true));
            EXPECT_TRUE(l.cloudPoints == legacy.cloudPoints);  // point grids keep full floats
            EXPECT_TRUE(l.surfacePoints == legacy.surfacePoints);
        }
}

TEST(HostileVdb, VolumesResavedByPyopenvdbStillRead) {
    ScratchDir dir;
    writeVolume(dir.file("ok.vdb"), sphereWithPoints());
    const SdfVolume ok = readVolume(dir.file("ok.vdb"), true);
    for (const char* mode : {"", "half"}) {
        SCOPED_TRACE(mode);
        const auto r = cloudsdf::test::runPython("vdb_resave.py", dir.file("ok.vdb") + " " + dir.file("py.vdb") + " " + mode);
        if (r.exitCode == 77) GTEST_SKIP() << "pyopenvdb missing";
        ASSERT_EQ(r.exitCode, 0) << r.err;
        SdfVolume p;
        ASSERT_NO_THROW(p = readVolume(dir.file("py.vdb"), true));
        EXPECT_EQ(p.grid->activeVoxelCount(), ok.grid->activeVoxelCount());
        EXPECT_EQ(p.cloudPoints.size(), ok.cloudPoints.size());
        EXPECT_EQ(p.surfacePoints.size(), ok.surfacePoints.size());
    }
}

TEST(HostileVdb, ChunkSizesInsideTheTreeAreCheckedBeforeOpenVdbReadsThem) {
    // Issue 16's fuzz findings inside OpenVDB 10, each made by hand: its
    // bloscFromStream/unzipFromStream read |size| bytes of a negative
    // (uncompressed) chunk size into the node's buffer before comparing it
    // with the buffer's size (a heap overflow in InternalNode::readTopology,
    // in Release too), and allocate a positive one as it is (~10 PB).
    openvdb::initialize();
    ScratchDir dir;
    writeVolume(dir.file("ok.vdb"), sphereWithPoints());
    // blosc on the sdf; zip on a point list (OpenVDB does not zip level sets)
    struct Case {
        uint32_t compression;
        const char* grid;
        size_t value;
        const char* kind;
    };
    for (const Case& k : {Case{openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK, "sdf", 4, "blosc"},
                          Case{openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK, "source_points", 12, "zip"}}) {
        SCOPED_TRACE(k.kind);
        resave(dir.file("ok.vdb"), dir.file("in.vdb"), k.compression, false);
        const std::string ok = bytesOf(dir.file("in.vdb"));
        const std::string grid = std::string("grid '") + k.grid + "'";
        auto read = [](const std::string& p) { return [p] { readVolume(p, true); }; };
        const size_t at = firstInternalChunk(ok, k.grid, k.value);
        const int64_t size = int64At(ok, at);
        // found the chunk size (16, blosc's header alone, or 0 for zip: these
        // internal nodes hold no active values, and with mask compression
        // only those are stored)
        ASSERT_EQ(size, k.kind == std::string("blosc") ? 16 : 0);
        // uncompressed and larger than the node's buffer: the overflow
        writeText(dir.file("neg.vdb"), withInt64(ok, at, -(std::abs(size) + 4096)));
        expectError<InputError>(dir.file("neg.vdb"), read(dir.file("neg.vdb")),
                                {grid, "internal node values", std::string("uncompressed ") + k.kind + " chunk"}, 5.0);
        // uncompressed, as large as the file
        writeText(dir.file("negend.vdb"), withInt64(ok, at, -int64_t(ok.size())));
        expectError<InputError>(dir.file("negend.vdb"), read(dir.file("negend.vdb")), {grid, "internal node values"}, 5.0);
        // 10 PB
        writeText(dir.file("huge.vdb"), withInt64(ok, at, int64_t(1) << 53));
        expectError<InputError>(dir.file("huge.vdb"), read(dir.file("huge.vdb")),
                                {grid, "truncated internal node values"}, 5.0);
        // INT64_MIN: its negation overflows
        writeText(dir.file("min.vdb"), withInt64(ok, at, std::numeric_limits<int64_t>::min()));
        expectError<InputError>(dir.file("min.vdb"), read(dir.file("min.vdb")), {grid, "internal node values"}, 5.0);
        // a compressed chunk one byte shorter or longer: the header or the rest of the tree disagrees
        for (const int64_t d : {-1, 1}) {
            writeText(dir.file("short.vdb"), withInt64(ok, at, size + d));
            expectError<InputError>(dir.file("short.vdb"), read(dir.file("short.vdb")), {grid}, 5.0);
        }
        // a compression metadata byte OpenVDB does not know
        std::string meta = ok;
        const size_t metaAt = firstInternalMeta(ok, k.grid, k.value);
        ASSERT_LT(metaAt, at);
        meta[metaAt] = 9;
        writeText(dir.file("meta.vdb"), meta);
        expectError<InputError>(dir.file("meta.vdb"), read(dir.file("meta.vdb")), {grid, "compression metadata 9"}, 5.0);
    }
}

TEST(HostileVdb, APointListTopologyCutShortIsRefusedBeforeOpenVdbLeaksIt) {
    // Issue 16: RootNode::readTopology leaks the child it is reading when
    // that read throws (a point list's topology cut short). The walk checks
    // the topology ends exactly at the grid's data offset.
    openvdb::initialize();
    ScratchDir dir;
    writeVolume(dir.file("ok.vdb"), sphereWithPoints());
    const std::string ok = bytesOf(dir.file("ok.vdb"));
    // after source_points's transform, its tree's buffer count and background (vec3s)
    const size_t at = ok.find(kMap, ok.find(le32(13) + "source_points"));
    ASSERT_NE(at, std::string::npos);
    const size_t counts = at + kMap.size() + 144 + 4 + 12;
    uint32_t tiles, children;
    std::memcpy(&tiles, &ok[counts], 4);
    std::memcpy(&children, &ok[counts + 4], 4);
    ASSERT_EQ(tiles, 0u);
    ASSERT_GE(children, 1u);
    // one more root child than the topology holds: it runs into the buffers
    std::string more = ok;
    const uint32_t n = children + 1;
    std::memcpy(&more[counts + 4], &n, 4);
    writeText(dir.file("more.vdb"), more);
    expectError<InputError>(dir.file("more.vdb"), [&] { readVolume(dir.file("more.vdb"), true); },
                            {"grid 'source_points'"}, 5.0);
    // the first child's child mask with one more bit on: a node the
    // topology does not hold
    std::string bit = ok;
    const size_t mask = counts + 8 + 12;
    size_t k = 0;
    while (k < 4096 && bit[mask + k] == char(0xff)) ++k;
    ASSERT_LT(k, 4096u);
    bit[mask + k] = char(uint8_t(bit[mask + k]) | (uint8_t(bit[mask + k]) + 1));  // lowest 0 bit set
    writeText(dir.file("bit.vdb"), bit);
    expectError<InputError>(dir.file("bit.vdb"), [&] { readVolume(dir.file("bit.vdb"), true); },
                            {"grid 'source_points'"}, 5.0);
    // the sdf alone still reads: the point lists are walked only when read
    EXPECT_NO_THROW(readVolume(dir.file("bit.vdb"), false));
}

TEST(HostileVdb, AnOldPointGridWithACorruptPageIsRefusedBeforeOpenVdbLeaksIt) {
    // Found by fuzz_vdb on the legacy file: a page of P (the points' blosc
    // pages, read in PointDataLeafNode::readBuffers' last pass) that does not
    // unpack makes OpenVDB throw mid-pass and leak the paged stream's pages.
    // The walk unpacks the old point grids' pages first.
    openvdb::initialize();
    ScratchDir dir;
    SdfVolume v = smallSphere();
    v.cloudPoints.clear();
    for (int i = 0; i < 300; ++i) v.cloudPoints.push_back(Vec3(0.5 * std::cos(i), 0.5 * std::sin(i), 0.003 * i - 0.45));
    writeVolume(dir.file("old.vdb"), v, PointStorage::PointDataGrids);
    const SdfVolume ok = readVolume(dir.file("old.vdb"), true);
    ASSERT_EQ(ok.cloudPoints.size(), 300u);
    const std::string bytes = bytesOf(dir.file("old.vdb"));
    // "points" is the file's last grid and P's page bodies its last bytes: the
    // last page is a blosc chunk whose header's compressed size reaches the end
    size_t at = 0;
    for (size_t k = 16; k < 65536 && k <= bytes.size() && !at; ++k) {
        uint32_t cbytes, nbytes;
        std::memcpy(&nbytes, &bytes[bytes.size() - k + 4], 4);
        std::memcpy(&cbytes, &bytes[bytes.size() - k + 12], 4);
        if (cbytes == k && nbytes == 300 * 12) at = bytes.size() - k;
    }
    ASSERT_GT(at, 0u);
    for (const size_t field : {size_t(8), size_t(16)}) {  // blosc's block size; its first block's offset
        SCOPED_TRACE(field);
        std::string bad = bytes;
        std::memset(&bad[at + field], 0xff, 4);
        writeText(dir.file("bad.vdb"), bad);
        vdbError(dir.file("bad.vdb"), {"grid 'points'", "point page", "does not unpack"});
        EXPECT_NO_THROW(readVolume(dir.file("bad.vdb"), false));  // the sdf alone
    }
}

TEST(HostileVdb, AnOldPointGridWithABackgroundOtherThanZeroIsRefused) {
    // Found by fuzz_vdb on the legacy file: OpenVDB makes each point leaf
    // with the tree's background as its value and asserts that it is 0
    // (PointDataLeafNode's PartialCreate constructor); a Release build reads
    // on. The walk refuses it first.
    openvdb::initialize();
    ScratchDir dir;
    SdfVolume v = smallSphere();
    v.cloudPoints = {Vec3(0.1, 0.2, 0.3), Vec3(-0.4, 0.5, 0.6), Vec3(0.7, -0.8, 0.9)};
    writeVolume(dir.file("old.vdb"), v, PointStorage::PointDataGrids);
    ASSERT_EQ(readVolume(dir.file("old.vdb"), true).cloudPoints.size(), 3u);
    std::string bad = bytesOf(dir.file("old.vdb"));
    // after the transform (a UniformScaleMap here: its five Vec3d) and the tree's buffer count
    const std::string map = le32(15) + "UniformScaleMap";
    const size_t at = bad.find(map, bad.find(le32(6) + "points"));
    ASSERT_NE(at, std::string::npos);
    const size_t background = at + map.size() + 120 + 4;
    ASSERT_EQ(bad.substr(background, 4), le32(0));
    bad.replace(background, 4, le32(7));
    writeText(dir.file("bad.vdb"), bad);
    vdbError(dir.file("bad.vdb"), {"grid 'points'", "background of 7"});
    EXPECT_NO_THROW(readVolume(dir.file("bad.vdb"), false));  // the sdf alone
}

TEST(HostileVdb, MetadataThatWouldGiveNaNOrUnboundedWorkIsRefused) {
    ScratchDir dir;
    {
        SdfVolume v = smallSphere();
        v.info.offset = Vec3(std::nan(""), 0, 0);
        writeInfo(v.info, *v.grid);
        writeVolume(dir.file("nan.vdb"), v);
        vdbError(dir.file("nan.vdb"), {"'offset' is not finite"});
    }
    {
        SdfVolume v = smallSphere();
        v.info.scale = 1e-300;
        writeInfo(v.info, *v.grid);
        writeVolume(dir.file("tiny.vdb"), v);
        vdbError(dir.file("tiny.vdb"), {"'scale'", "outside 1e-12 .. 1e12"});
    }
    {
        SdfVolume v = smallSphere();
        v.info.settings.volume.band = std::numeric_limits<double>::infinity();
        writeInfo(v.info, *v.grid);
        writeVolume(dir.file("band.vdb"), v);
        vdbError(dir.file("band.vdb"), {"'band'"});
    }
    {
        // Active tiles over 4096^3 in a tiny file: area/sample/mesh ran for minutes.
        SdfVolume v = smallSphere();
        v.grid->tree().fill(openvdb::CoordBBox(openvdb::Coord(-2048), openvdb::Coord(2047)), -0.01f, true);
        writeVolume(dir.file("tiles.vdb"), v);
        vdbError(dir.file("tiles.vdb"), {"active tiles"});
    }
    {
        SdfVolume v = smallSphere();
        v.grid->tree().setValueOn(openvdb::Coord(1000, 0, 0), 0.01f);
        writeVolume(dir.file("far.vdb"), v);
        vdbError(dir.file("far.vdb"), {"reach outside [-16, 16]^3"});
    }
    {
        // No active voxels: OpenVDB's ray DDA overflowed on it (render).
        SdfVolume v = smallSphere();
        v.grid->tree().clear();
        writeVolume(dir.file("empty.vdb"), v);
        vdbError(dir.file("empty.vdb"), {"no active voxels"});
    }
}

// --- outputs ------------------------------------------------------------------------------

TEST(Outputs, AnOutputNamingAnInputIsRefusedByIdentity) {
    ScratchDir dir;
    writeText(dir.file("in.ply"), "x");
    expectError<IoError>(dir.file("in.ply"), [&] { checkOutputs({dir.file("in.ply")}, {dir.file("in.ply")}); },
                         {"is the input", "refusing"});
    // Another spelling and a hard link are the same file.
    const std::string other = dir.path() + "/./sub/../in.ply";
    fs::create_directory(dir.file("sub"));
    expectError<IoError>(other, [&] { checkOutputs({dir.file("in.ply")}, {other}); }, {"is the input"});
    fs::create_hard_link(dir.file("in.ply"), dir.file("link.ply"));
    expectError<IoError>(dir.file("link.ply"), [&] { checkOutputs({dir.file("in.ply")}, {dir.file("link.ply")}); },
                         {"is the input"});
    expectError<IoError>(dir.file("no/such/o.vdb"), [&] { checkOutputs({}, {dir.file("no/such/o.vdb")}); },
                         {"does not exist"});
    expectError<IoError>(dir.file("sub"), [&] { checkOutputs({}, {dir.file("sub")}); }, {"is a directory"});
    expectError<IoError>(dir.file("a.npz"), [&] { checkOutputs({}, {dir.file("a.npz"), dir.file("a.npz")}); },
                         {"two outputs"});
    EXPECT_NO_THROW(checkOutputs({dir.file("in.ply")}, {dir.file("out.vdb"), ""}));
}

TEST(Outputs, EverySubcommandChecksItsOutputsBeforeWorking) {
    ScratchDir dir;
    ASSERT_EQ(cloudsdf::test::runCli("synth sphere -q -o " + dir.file("s.ply")).exitCode, 0);
    const std::string before = bytesOf(dir.file("s.ply"));
    const std::string missing = dir.file("missing/out");
    const struct {
        std::string args, expect;
    } cases[] = {
        {"convert " + dir.file("s.ply") + " -o " + dir.file("s.ply"), "is the input"},
        {"convert " + dir.file("s.ply") + " -o " + missing + ".vdb", "does not exist"},
        {"render " + dir.file("s.ply") + " -o " + dir.file("s.ply"), "is the input"},
        {"render " + dir.file("s.ply") + " -o " + missing + ".png", "does not exist"},
        {"sample " + dir.file("s.ply") + " -o " + dir.file("s.ply"), "is the input"},
        {"sample " + dir.file("s.ply") + " -o " + dir.file("o.npz") + " --normalization " + dir.file("s.ply"),
         "is the input"},
        {"mesh " + dir.file("s.ply") + " -o " + dir.file("s.ply"), "is the input"},
        {"eval " + dir.file("s.ply") + " --csv " + dir.file("s.ply"), "is the input"},
        {"eval " + dir.file("s.ply") + " --csv " + missing + ".csv", "does not exist"},
        {"synth sphere -o " + missing + ".ply", "does not exist"},
        {"synth sphere -o " + dir.file("t.ply") + " --truth " + missing + ".json", "does not exist"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.args);
        const auto start = std::chrono::steady_clock::now();
        const auto r = cloudsdf::test::runCli(c.args + " -q");
        EXPECT_NE(r.exitCode, 0);
        EXPECT_NE(r.err.find("error: "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
        EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 4.0);  // start-up only
    }
    EXPECT_EQ(bytesOf(dir.file("s.ply")), before);
    EXPECT_FALSE(fs::exists(dir.file("t.ply")));
}

// --- the fuzzers' regression corpus -------------------------------------------------------

TEST(FuzzRegressions, EveryKeptInputFailsCleanlyAndQuickly) {
    const fs::path root = fs::path(CLOUDSDF_TEST_SOURCE_DIR) / "fuzz" / "regressions";
    ASSERT_TRUE(fs::is_directory(root)) << root;
    size_t files = 0;
    for (const auto& kind : {"cloud", "mesh", "vdb"}) {
        if (!fs::is_directory(root / kind)) continue;
        for (const auto& entry : fs::directory_iterator(root / kind)) {
            const std::string path = entry.path().string();
            if (entry.path().filename().string()[0] == '.' || entry.path().extension() == ".md") continue;
            ++files;
            std::function<void()> read;
            if (std::string(kind) == "cloud") read = [&] { readCloud(path); };
            else if (std::string(kind) == "mesh") read = [&] { readMesh(path); };
            else read = [&] { readVolume(path, true); };
            SCOPED_TRACE(path);
            const auto start = std::chrono::steady_clock::now();
            try {
                read();
                ADD_FAILURE() << "read without an error";
            } catch (const InputError& e) {
                EXPECT_LT(std::string(e.what()).size(), 400u);
            } catch (const IoError& e) {
                EXPECT_LT(std::string(e.what()).size(), 400u);
            } catch (const std::exception& e) {
                ADD_FAILURE() << "wrong exception type: " << e.what();
            }
            EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
        }
    }
    EXPECT_GT(files, 10u);
}
