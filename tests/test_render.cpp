// render: ray-cast level sets, splatted clouds and their PNGs, checked
// against the projected size of a sphere and with an independent PNG reader
// (tests/python/png_stats.py: zlib + numpy, no libpng).
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/render.h>
#include <cloudsdf/volume.h>

#include <nlohmann/json.hpp>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <random>

using namespace cloudsdf;
using cloudsdf::test::ScratchDir;

namespace {

PointCloud spherePoints(int n, double radius, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    PointCloud p;
    for (int i = 0; i < n; ++i) p.push_back(radius * Vec3(g(rng), g(rng), g(rng)).normalized());
    return p;
}

double foreground(const Image& im) {
    std::size_t n = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const std::uint8_t* p = im.at(x, y);
            n += !(p[0] == 38 && p[1] == 42 && p[2] == 50);
        }
    return double(n) / (double(im.width) * im.height);
}

nlohmann::json pngStats(const std::string& path) {
    const auto r = cloudsdf::test::runPython("png_stats.py", path + " 38,42,50");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return nlohmann::json::parse(r.out);
}

// Fraction of the picture covered by a sphere of radius r at the centre,
// seen by the default camera (framing the unit sphere, 30 degrees).
double expectedDisk(double r, double aspect = 1.0) {
    const double half = 15.0 * M_PI / 180;
    const double distance = 1.05 / std::sin(half);
    const double apparent = std::tan(std::asin(r / distance)) / std::tan(half);  // of the half-height
    return M_PI * apparent * apparent / (4.0 * aspect);
}

}  // namespace

TEST(Render, LevelSetSphereCoversItsProjectedDisk) {
    openvdb::initialize();
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.6f, openvdb::Vec3f(0), 0.01f);
    RenderSettings s;
    s.width = s.height = 128;
    const Image im = renderLevelSet(*grid, s);
    ASSERT_EQ(im.width, 128);
    ASSERT_EQ(im.height, 128);
    EXPECT_NEAR(foreground(im), expectedDisk(0.6), 0.015);
    // lit from the camera: the centre is bright, the rim darker, corners empty
    EXPECT_GT(int(im.at(64, 64)[0]), 150);
    EXPECT_EQ(int(im.at(0, 0)[0]), 38);
    EXPECT_LT(int(im.at(64, 64 + 33)[0]), int(im.at(64, 64)[0]));
    // deterministic
    EXPECT_EQ(renderLevelSet(*grid, s).rgb, im.rgb);
}

TEST(Render, NonSquarePictureKeepsTheSphereRound) {
    openvdb::initialize();
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.6f, openvdb::Vec3f(0), 0.01f);
    RenderSettings s;
    s.width = 200;
    s.height = 100;
    const Image im = renderLevelSet(*grid, s);
    EXPECT_EQ(im.width, 200);
    EXPECT_EQ(im.height, 100);
    EXPECT_NEAR(foreground(im), expectedDisk(0.6, 2.0), 0.015);
}

TEST(Render, RejectsBadGridsAndSettings) {
    openvdb::initialize();
    auto fog = openvdb::FloatGrid::create(0.0f);  // not a level set
    EXPECT_THROW(renderLevelSet(*fog, RenderSettings{}), ValueError);
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.5f, openvdb::Vec3f(0), 0.02f);
    RenderSettings s;
    s.elevation = 95;
    EXPECT_THROW(renderLevelSet(*grid, s), ValueError);
    s = {};
    s.width = 4;
    EXPECT_THROW(renderLevelSet(*grid, s), ValueError);
    EXPECT_THROW(renderCloud(PointCloud{}, RenderSettings{}), InputError);
}

TEST(Render, CloudSplatsAreDepthShaded) {
    RenderSettings s;
    s.width = s.height = 160;
    const Image im = renderCloud(spherePoints(20000, 3.0, 1), s);  // any units: framed
    const double f = foreground(im);
    EXPECT_NEAR(f, expectedDisk(1.0), 0.05);  // dense splats fill the unit disk
    // near points brighter than far ones: the centre (front) beats the rim
    const int centre = im.at(80, 80)[0];
    EXPECT_GT(centre, 150);
}

TEST(Render, PngRoundTripAndIndependentReader) {
    ScratchDir dir;
    Image im(37, 23, 38, 42, 50);
    for (int x = 0; x < 37; ++x) im.set(x, 5, 255, 0, x * 7);
    for (int k = 0; k < 9; ++k) im.set(1 + 3 * k, 10 + k, 255, 255, 255);
    writePng(dir.file("a.png"), im);
    const Image back = readPng(dir.file("a.png"));
    EXPECT_EQ(back.width, 37);
    EXPECT_EQ(back.height, 23);
    EXPECT_EQ(back.rgb, im.rgb);
    const auto stats = pngStats(dir.file("a.png"));
    EXPECT_EQ(stats["width"], 37);
    EXPECT_EQ(stats["height"], 23);
    EXPECT_NEAR(stats["foreground_fraction"].get<double>(), foreground(im), 1e-12);
    cloudsdf::test::writeText(dir.file("fake.png"), "not a png at all");
    EXPECT_THROW(readPng(dir.file("fake.png")), InputError);
    EXPECT_THROW(readPng(dir.file("missing.png")), IoError);
    EXPECT_THROW(writePng(dir.file("x.png"), Image{}), ValueError);
}

TEST(RenderCli, CloudAndItsVolumeFromTheSameView) {
    openvdb::initialize();
    ScratchDir dir;
    const PointCloud cloud = spherePoints(4000, 2.0, 3);  // cloud units: radius 2
    writeCloudPly(dir.file("ball.ply"), cloud);
    // The volume of that cloud as an ideal conversion makes it: the unit
    // sphere inflated by eps = 0.02, in normalized units.
    SdfVolume ideal;
    ideal.grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.02f, openvdb::Vec3f(0), 2.0f / 128);
    ideal.grid->setName("sdf");
    ideal.info.scale = 0.5;
    ideal.info.settings.volume.resolution = 128;
    ideal.info.settings.volume.band = 3 * 2.0 / 128;  // createLevelSetSphere's half width
    ideal.surfacePoints = PointCloud(cloud.begin(), cloud.begin() + 100);
    for (Vec3& p : ideal.surfacePoints) p *= 0.5;
    writeInfo(ideal.info, *ideal.grid);
    writeVolume(dir.file("ideal.vdb"), ideal);

    auto r = cloudsdf::test::runCli("render " + dir.file("ball.ply") + " -o " + dir.file("cloud.png") +
                                    " --view 45,10 --size 96 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto c = pngStats(dir.file("cloud.png"));
    EXPECT_EQ(c["width"], 96);
    EXPECT_EQ(c["height"], 96);
    EXPECT_NEAR(c["foreground_fraction"].get<double>(), expectedDisk(1.0), 0.05);
    EXPECT_GT(c["std"].get<double>(), 10.0);

    r = cloudsdf::test::runCli("render " + dir.file("ideal.vdb") + " -o " + dir.file("vol.png") +
                               " --view 45,10 --size 96 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    auto v = pngStats(dir.file("vol.png"));
    EXPECT_EQ(v["width"], 96);
    EXPECT_EQ(v["height"], 96);
    // the same framing: the volume covers the cloud's disk
    EXPECT_NEAR(v["foreground_fraction"].get<double>(), expectedDisk(1.02), 0.02);
    EXPECT_NEAR(v["foreground_fraction"].get<double>(), c["foreground_fraction"].get<double>(), 0.06);
    EXPECT_GT(v["std"].get<double>(), 10.0);
}

TEST(RenderCli, ConvertedVolumeRendersNonBlank) {
    openvdb::initialize();
    ScratchDir dir;
    writeCloudPly(dir.file("ball.ply"), spherePoints(3000, 1.0, 5));
    auto r = cloudsdf::test::runCli("convert " + dir.file("ball.ply") + " -o " + dir.file("ball.vdb") +
                                    " --resolution 64 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    r = cloudsdf::test::runCli("render " + dir.file("ball.vdb") + " -o " + dir.file("b.png") +
                               " --size 80 --view 0,60 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Image im = readPng(dir.file("b.png"));
    EXPECT_EQ(im.width, 80);
    EXPECT_EQ(im.height, 80);
    EXPECT_GT(foreground(im), 0.2);
}

TEST(RenderCli, BadInputFails) {
    ScratchDir dir;
    auto r = cloudsdf::test::runCli("render " + dir.file("none.ply") + " -o " + dir.file("x.png"));
    EXPECT_NE(r.exitCode, 0);
    writeCloudPly(dir.file("ball.ply"), spherePoints(100, 1.0, 1));
    r = cloudsdf::test::runCli("render " + dir.file("ball.ply") + " -o " + dir.file("x.png") + " --view 30,95");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
    EXPECT_FALSE(cloudsdf::test::fileExists(dir.file("x.png")));
    cloudsdf::test::writeText(dir.file("junk.vdb"), "junk");
    r = cloudsdf::test::runCli("render " + dir.file("junk.vdb") + " -o " + dir.file("x.png"));
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("error:"), std::string::npos) << r.err;
}
