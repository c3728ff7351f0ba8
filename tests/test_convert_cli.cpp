// `cloudsdf convert` and `info` as a user runs them: real files in, one
// clear error line and no output file for every kind of bad input, the same
// bytes for any thread count.
#include "random_clouds.h"
#include "support.h"

#include <cloudsdf/io.h>
#include <cloudsdf/views.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

std::string spherePly(const ScratchDir& dir, int n = 3000) {
    const std::string path = dir.file("sphere.ply");
    writeCloudPly(path, fibonacciSphere(n, 0.5));
    return path;
}

// The run failed with one "error:" line naming `name`, and left no file in
// the output directory besides the inputs.
void expectCleanFailure(const RunResult& r, const std::string& name, const ScratchDir& out) {
    EXPECT_NE(r.exitCode, 0);
    EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_TRUE(listDir(out.path()).empty()) << "left behind: " << listDir(out.path()).front();
}

}  // namespace

TEST(ConvertCli, WritesAVolumeThatInfoDescribes) {
    ScratchDir dir;
    const std::string in = spherePly(dir);
    const RunResult c = runCli("convert " + in + " -o " + dir.file("s.vdb") + " --resolution 64 --quiet");
    ASSERT_EQ(c.exitCode, 0) << c.err;
    EXPECT_TRUE(c.err.empty()) << c.err;  // --quiet
    const RunResult i = runCli("info " + dir.file("s.vdb") + " --json");
    ASSERT_EQ(i.exitCode, 0) << i.err;
    const auto j = nlohmann::json::parse(i.out);
    EXPECT_EQ(j["offset"].size(), 3u);
    EXPECT_NEAR(j["scale"].get<double>(), 2.0, 1e-3);  // radius 0.5 -> 1
    EXPECT_EQ(j["eps"].get<double>(), 0.02);
    EXPECT_EQ(j["views"].get<int>(), 50);
    EXPECT_EQ(j["resolution"].get<int>(), 64);
    EXPECT_DOUBLE_EQ(j["voxel_size"].get<double>(), 2.0 / 64);
    EXPECT_GT(j["active_voxels"].get<long>(), 1000);
    EXPECT_EQ(j["points_in"].get<long>(), 3000);
    EXPECT_EQ(j["cloud_points_stored"].get<long>(), 3000);  // every input point, for area
    EXPECT_LE(j["points_filtered"].get<long>(), 3000);
    EXPECT_GT(j["surface_points"].get<long>(), 2500);
    EXPECT_EQ(j["source"].get<std::string>(), in);
}

TEST(ConvertCli, NoisyCloudsWidenThePlanesUnlessAskedNotTo) {
    // 5,000 uniformly random points on the unit sphere with Gaussian noise
    // 0.003 (6% of their spacing): measured noisy, the plane fit widened
    ScratchDir dir;
    writeCloudPly(dir.file("noisy.ply"), randomSphere(5000, 0.003, 5));
    writeCloudPly(dir.file("exact.ply"), fibonacciSphere(5000, 1.0));
    const auto info = [&](const std::string& cloud, const std::string& options) {
        const RunResult c = runCli("convert " + dir.file(cloud) + " -o " + dir.file("v.vdb") +
                                   " --resolution 64 --quiet" + options);
        EXPECT_EQ(c.exitCode, 0) << c.err;
        const RunResult i = runCli("info " + dir.file("v.vdb") + " --json");
        EXPECT_EQ(i.exitCode, 0) << i.err;
        return nlohmann::json::parse(i.out);
    };
    const auto adapted = info("noisy.ply", "");
    EXPECT_TRUE(adapted["plane_adapt_to_noise"].get<bool>());
    EXPECT_GT(adapted["plane_noise"].get<double>(), 0.035);
    EXPECT_EQ(adapted["plane_widening"].get<double>(), 2.0);
    const auto fixed = info("noisy.ply", " --no-noise-adapt");
    EXPECT_FALSE(fixed["plane_adapt_to_noise"].get<bool>());
    EXPECT_EQ(fixed["plane_noise"].get<double>(), 0.0);
    EXPECT_EQ(fixed["plane_widening"].get<double>(), 1.0);
    const auto exact = info("exact.ply", "");
    EXPECT_LT(exact["plane_noise"].get<double>(), 0.005);
    EXPECT_EQ(exact["plane_widening"].get<double>(), 1.0);
}

TEST(ConvertCli, SameBytesForAnyThreadCount) {
    ScratchDir dir;
    const std::string in = spherePly(dir);
    for (const char* t : {"1", "2", "4"}) {
        const RunResult r = runCli("convert " + in + " -o " + dir.file(std::string("t") + t + ".vdb") +
                                   " --resolution 64 --quiet --threads " + t);
        ASSERT_EQ(r.exitCode, 0) << r.err;
    }
    const std::string one = readText(dir.file("t1.vdb"));
    EXPECT_GT(one.size(), 1000u);
    EXPECT_EQ(one, readText(dir.file("t2.vdb")));
    EXPECT_EQ(one, readText(dir.file("t4.vdb")));
}

TEST(ConvertCli, BadInputFilesFailCleanly) {
    ScratchDir in, out;
    const std::string vdb = out.file("x.vdb");
    // missing
    expectCleanFailure(runCli("convert " + in.file("missing.ply") + " -o " + vdb), "missing.ply", out);
    // empty
    writeText(in.file("empty.xyz"), "");
    expectCleanFailure(runCli("convert " + in.file("empty.xyz") + " -o " + vdb), "empty.xyz", out);
    // truncated binary PLY and a header that lies about its count
    const std::string good = spherePly(in);
    const std::string bytes = readText(good);
    writeText(in.file("truncated.ply"), bytes.substr(0, bytes.size() / 2));
    expectCleanFailure(runCli("convert " + in.file("truncated.ply") + " -o " + vdb), "truncated.ply", out);
    std::string lying = bytes;
    lying.replace(lying.find("element vertex 3000"), 19, "element vertex 9000");
    writeText(in.file("lying.ply"), lying);
    expectCleanFailure(runCli("convert " + in.file("lying.ply") + " -o " + vdb), "lying.ply", out);
    // NaN and Inf
    writeText(in.file("nan.xyz"), "0 0 0\n1 0 0\nnan 1 0\n0 0 1\n1 1 1\n");
    expectCleanFailure(runCli("convert " + in.file("nan.xyz") + " -o " + vdb), "nan.xyz", out);
    writeText(in.file("inf.xyz"), "0 0 0\n1 0 0\n0 inf 0\n0 0 1\n1 1 1\n");
    expectCleanFailure(runCli("convert " + in.file("inf.xyz") + " -o " + vdb), "inf.xyz", out);
    // one point, all points equal
    writeText(in.file("one.xyz"), "1 2 3\n");
    expectCleanFailure(runCli("convert " + in.file("one.xyz") + " -o " + vdb), "one.xyz", out);
    std::string same;
    for (int i = 0; i < 100; ++i) same += "1 2 3\n";
    writeText(in.file("same.xyz"), same);
    expectCleanFailure(runCli("convert " + in.file("same.xyz") + " -o " + vdb), "same.xyz", out);
    // not a point cloud at all
    writeText(in.file("garbage.ply"), "this is not a ply file\n");
    expectCleanFailure(runCli("convert " + in.file("garbage.ply") + " -o " + vdb), "garbage.ply", out);
}

TEST(ConvertCli, DegenerateButValidCloudsConvert) {
    ScratchDir dir;
    std::string line, plane;
    for (int i = 0; i < 300; ++i) line += std::to_string(i * 0.01) + " 0 0\n";
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) plane += std::to_string(i * 0.025) + " " + std::to_string(j * 0.025) + " 1\n";
    writeText(dir.file("line.xyz"), line);
    writeText(dir.file("plane.xyz"), plane);
    for (const char* name : {"line", "plane"}) {
        const RunResult r = runCli("convert " + dir.file(std::string(name) + ".xyz") + " -o " +
                                   dir.file(std::string(name) + ".vdb") + " --resolution 64 --quiet");
        EXPECT_EQ(r.exitCode, 0) << name << ": " << r.err;
        EXPECT_TRUE(fileExists(dir.file(std::string(name) + ".vdb")));
    }
}

TEST(ConvertCli, AbsurdOptionsAndUnwritableOutputFailCleanly) {
    ScratchDir in, out;
    const std::string cloud = spherePly(in, 500);
    const std::string vdb = out.file("x.vdb");
    for (const std::string opts : {"--resolution 0", "--resolution 100000", "--eps -0.1", "--views 0",
                                   "--band -1", "--threads -2"}) {
        const RunResult r = runCli("convert " + cloud + " -o " + vdb + " " + opts);
        EXPECT_NE(r.exitCode, 0) << opts;
        EXPECT_FALSE(r.err.empty()) << opts;
        EXPECT_TRUE(listDir(out.path()).empty()) << opts;
    }
    const RunResult r = runCli("convert " + cloud + " -o /nonexistent-dir/x.vdb --resolution 32");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("/nonexistent-dir/x.vdb"), std::string::npos) << r.err;
}

TEST(ConvertCli, InfoRejectsFilesThatAreNotOurVolumes) {
    ScratchDir dir;
    writeText(dir.file("junk.vdb"), "not a vdb");
    RunResult r = runCli("info " + dir.file("junk.vdb"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("junk.vdb"), std::string::npos) << r.err;
    r = runCli("info " + dir.file("absent.vdb"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("absent.vdb"), std::string::npos) << r.err;
}

TEST(ConvertCli, Corn50PlantConverts) {
    CLOUDSDF_REQUIRE_SHARED(plant, "corn50/10.ply");
    ScratchDir dir;
    const RunResult c = runCli("convert " + plant + " -o " + dir.file("p.vdb") + " --resolution 128 --quiet");
    ASSERT_EQ(c.exitCode, 0) << c.err;
    const auto j = nlohmann::json::parse(runCli("info " + dir.file("p.vdb") + " --json").out);
    EXPECT_EQ(j["points_in"].get<long>(), 70870);
    EXPECT_GT(j["points_filtered"].get<long>(), 60000);
    EXPECT_GT(j["surface_points"].get<long>(), 10000);
    EXPECT_GT(j["active_voxels"].get<long>(), 50000);
}
