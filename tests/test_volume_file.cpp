// The .vdb file's grids (docs/volume-format.md): "sdf" first, the points as
// Vec3S point lists by default, OpenVDB point grids on request and in files
// of 0.1.0, and the same points -- so the same areas -- from every storage.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/synth.h>
#include <cloudsdf/volume.h>

#include <openvdb/openvdb.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/Interpolation.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <tuple>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

// A volume of 0.1.0 (its point grids "surface_points" and "points"), made by
// that version: `cloudsdf synth plant --leaves 2 --density 4000 -o
// plant2.ply; cloudsdf convert plant2.ply --resolution 32 --views 12 --band
// 0.08 -o plant2_0.1.0.vdb`.
const std::string kLegacy = std::string(CLOUDSDF_TEST_SOURCE_DIR) + "/data/legacy/plant2_0.1.0.vdb";

std::vector<std::pair<std::string, std::string>> gridsInFile(const std::string& path) {
    openvdb::io::File file(path);
    file.open(false);
    std::vector<std::pair<std::string, std::string>> grids;
    const openvdb::GridPtrVecPtr all = file.readAllGridMetadata();  // (kept: the loop must not outlive it)
    for (const auto& g : *all) grids.emplace_back(g->getName(), g->type());
    file.close();
    return grids;
}

/// A 2-leaf synthetic plant, 4,000 points per unit area, cloud units.
PointCloud smallPlantCloud() {
    PlantSettings plant;
    plant.leaves = 2;
    ScanSettings sampling;
    sampling.density = 4000;
    return makePlant(plant)->sample(sampling);
}

/// The small, quick conversion every test here uses: 48^3, 12 views.
SdfVolume convertSmall(const PointCloud& cloud) {
    ConvertSettings s;
    s.volume.resolution = 48;
    s.sdf.visibility.views = 12;
    return convertCloud(cloud, s);
}

SdfVolume smallPlant() { return convertSmall(smallPlantCloud()); }

}  // namespace

TEST(VolumeFile, SdfIsTheFirstGridAndEveryGridIsOnePyopenvdbReads) {
    openvdb::initialize();
    ScratchDir dir;
    const SdfVolume v = smallPlant();
    writeVolume(dir.file("v.vdb"), v);
    const auto grids = gridsInFile(dir.file("v.vdb"));  // listed by name, as readers see them
    ASSERT_EQ(grids.size(), 3u);
    EXPECT_EQ(grids[0].first, "sdf");
    EXPECT_EQ(grids[0].second, openvdb::FloatGrid::gridType());
    for (std::size_t i = 1; i < grids.size(); ++i) {
        EXPECT_EQ(grids[i].second, openvdb::Vec3SGrid::gridType()) << grids[i].first;
        EXPECT_LT(grids[0].first, grids[i].first);
    }
    EXPECT_EQ(grids[1].first, "source_points");
    EXPECT_EQ(grids[2].first, "surface_points");
}

TEST(VolumeFile, PointListsGiveBackExactlyThePointsOfPointGrids) {
    openvdb::initialize();
    ScratchDir dir;
    const SdfVolume v = smallPlant();
    writeVolume(dir.file("lists.vdb"), v);
    writeVolume(dir.file("grids.vdb"), v, PointStorage::PointDataGrids);
    const auto grids = gridsInFile(dir.file("grids.vdb"));
    ASSERT_EQ(grids.size(), 3u);
    EXPECT_EQ(grids[0].first, "points");
    EXPECT_EQ(grids[0].second, openvdb::points::PointDataGrid::gridType());
    const SdfVolume a = readVolume(dir.file("lists.vdb"), true);
    const SdfVolume b = readVolume(dir.file("grids.vdb"), true);
    ASSERT_EQ(a.cloudPoints.size(), v.cloudPoints.size());
    ASSERT_EQ(a.surfacePoints.size(), v.surfacePoints.size());
    // bit for bit, in the same order
    EXPECT_TRUE(a.cloudPoints == b.cloudPoints);
    EXPECT_TRUE(a.surfacePoints == b.surfacePoints);
    EXPECT_TRUE(a.cloudPoints == storedPoints(v.cloudPoints, v.info.voxelSize()));
    // and they are the cloud, to the float offsets' rounding
    double worst = 0;
    PointCloud sorted = storedPoints(v.cloudPoints, v.info.voxelSize()), original = v.cloudPoints;
    auto byX = [](const Vec3& p, const Vec3& q) { return std::tie(p[0], p[1], p[2]) < std::tie(q[0], q[1], q[2]); };
    std::sort(sorted.begin(), sorted.end(), byX);
    std::sort(original.begin(), original.end(), byX);
    for (std::size_t i = 0; i < sorted.size(); ++i) worst = std::max(worst, (sorted[i] - original[i]).norm());
    EXPECT_LT(worst, 1e-7);
    const AreaMeasure ma = measureVolume(a), mb = measureVolume(b);
    EXPECT_GT(ma.pointsCounted, 0u);
    EXPECT_EQ(ma.total.leafArea, mb.total.leafArea);
    EXPECT_EQ(ma.pointsCounted, mb.pointsCounted);
    // the same bytes for the same volume
    writeVolume(dir.file("again.vdb"), v);
    EXPECT_EQ(readText(dir.file("lists.vdb")), readText(dir.file("again.vdb")));
}

TEST(VolumeFile, AVolumeOfVersion010ReadsAndMeasuresAsBefore) {
    openvdb::initialize();
    ScratchDir dir;
    const SdfVolume old = readVolume(kLegacy, true);
    EXPECT_EQ(old.cloudPoints.size(), 1703u);  // `info` of 0.1.0 on this file
    EXPECT_EQ(old.surfacePoints.size(), 1492u);
    EXPECT_EQ(old.info.version, "0.1.0");
    writeVolume(dir.file("new.vdb"), old);
    const SdfVolume now = readVolume(dir.file("new.vdb"), true);
    EXPECT_TRUE(now.cloudPoints == old.cloudPoints);
    EXPECT_TRUE(now.surfacePoints == old.surfacePoints);
    const AreaMeasure a = measureVolume(old), b = measureVolume(now);
    EXPECT_EQ(a.total.leafArea, b.total.leafArea);
    // `area --json` of 0.1.0 on this file: leaf_area 0.3026495163321448,
    // points_counted 1521, total_area 0.5620611375674568 (cloud units)
    EXPECT_NEAR(a.cloudArea(a.total.leafArea), 0.3026495163321448, 1e-12);
    EXPECT_EQ(a.pointsCounted, 1521u);
    EXPECT_NEAR(a.cloudArea(a.total.area), 0.5620611375674568, 1e-12);
    // the CLI's reports of both files agree except for the file name
    const RunResult ra = runCli("area --json -q " + kLegacy), rb = runCli("area --json -q " + dir.file("new.vdb"));
    ASSERT_EQ(ra.exitCode, 0) << ra.err;
    ASSERT_EQ(rb.exitCode, 0) << rb.err;
    auto strip = [](std::string s) {  // input and seconds differ
        std::string out;
        std::istringstream in(s);
        for (std::string line; std::getline(in, line);)
            if (line.find("\"input\"") == std::string::npos && line.find("\"seconds\"") == std::string::npos)
                out += line + "\n";
        return out;
    };
    EXPECT_EQ(strip(ra.out), strip(rb.out));
    EXPECT_NE(ra.out.find("\"points_counted\": 1521"), std::string::npos) << ra.out;
    const RunResult info = runCli("info " + kLegacy);
    ASSERT_EQ(info.exitCode, 0) << info.err;
    EXPECT_NE(info.out.find("cloud_points_stored    1703"), std::string::npos) << info.out;
}

TEST(VolumeFile, AMalformedPointListIsAnInputError) {
    openvdb::initialize();
    ScratchDir dir;
    const SdfVolume v = smallPlant();
    writeVolume(dir.file("v.vdb"), v);
    openvdb::io::File in(dir.file("v.vdb"));
    in.open(false);
    openvdb::GridPtrVec grids = *in.getGrids();
    in.close();
    for (auto& g : grids)
        if (g->getName() == "source_points") g->insertMeta("point_count", openvdb::Int64Metadata(5));
    openvdb::io::File out(dir.file("bad.vdb"));
    out.write(grids);
    out.close();
    EXPECT_NO_THROW(readVolume(dir.file("bad.vdb")));  // the points only when asked for
    try {
        readVolume(dir.file("bad.vdb"), true);
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("source_points"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("bad.vdb"), std::string::npos) << e.what();
    }
}

// What a volume stores of how it was made is every setting it was made with
// (issue 13): each field of ConvertSettings written with a value other than
// its default comes back, through a file, as written.
TEST(VolumeInfoFile, EverySettingComesBackThroughTheFile) {
    ScratchDir dir;
    const PointCloud cloud = readCloud(std::string(CLOUDSDF_TEST_SOURCE_DIR) + "/data/legacy/plant2.ply");
    ConvertSettings s;
    s.volume.resolution = 40;
    s.volume.band = 0.19;
    s.sdf.eps = 0.03;
    s.sdf.sign = SignMode::Hpr;
    s.sdf.distance = DistanceMode::Point;
    s.sdf.filter = false;
    s.sdf.filterSettings.neighbors = 7;
    s.sdf.filterSettings.stddevMultiplier = 2.5;
    s.sdf.visibility.views = 9;
    s.sdf.visibility.gammaSign = 0.75;
    s.sdf.visibility.gammaSurface = 1.25;
    s.sdf.plane.normalNeighbors = 12;
    s.sdf.plane.queryNeighbors = 5;
    s.sdf.plane.weightWidth = 0.6;
    s.sdf.plane.blendStart = 1.25;
    s.sdf.plane.blendEnd = 2.75;
    s.sdf.plane.cover = 0.9;
    s.sdf.plane.adaptToNoise = false;
    s.sdf.queryMargin = 0.5;  // wider than the band needs: kept as given
    SdfVolume v = convertCloud(cloud, s);
    writeVolume(dir.file("v.vdb"), v);
    const ConvertSettings r = readVolume(dir.file("v.vdb")).info.settings;
    EXPECT_EQ(r.volume.resolution, 40);
    EXPECT_EQ(r.volume.band, 0.19);
    EXPECT_EQ(r.sdf.eps, 0.03);
    EXPECT_EQ(r.sdf.sign, SignMode::Hpr);
    EXPECT_EQ(r.sdf.distance, DistanceMode::Point);
    EXPECT_FALSE(r.sdf.filter);
    EXPECT_EQ(r.sdf.filterSettings.neighbors, 7);
    EXPECT_EQ(r.sdf.filterSettings.stddevMultiplier, 2.5);
    EXPECT_EQ(r.sdf.visibility.views, 9);
    EXPECT_EQ(r.sdf.visibility.gammaSign, 0.75);
    EXPECT_EQ(r.sdf.visibility.gammaSurface, 1.25);
    EXPECT_EQ(r.sdf.plane.normalNeighbors, 12);
    EXPECT_EQ(r.sdf.plane.queryNeighbors, 5);
    EXPECT_EQ(r.sdf.plane.weightWidth, 0.6);
    EXPECT_EQ(r.sdf.plane.blendStart, 1.25);
    EXPECT_EQ(r.sdf.plane.blendEnd, 2.75);
    EXPECT_EQ(r.sdf.plane.cover, 0.9);
    EXPECT_FALSE(r.sdf.plane.adaptToNoise);
    EXPECT_EQ(r.sdf.queryMargin, 0.5);
    EXPECT_TRUE(r.sdf.normalize);
}

// A volume of 0.1.0 has none of the keys added since: they read as today's
// defaults, and the ones it has as it wrote them.
TEST(VolumeInfoFile, AVolumeOfVersion010ReadsTheDefaultsOfLaterKeys) {
    const VolumeInfo i = readVolume(kLegacy).info;
    const SdfSettings d;
    EXPECT_EQ(i.settings.sdf.plane.normalNeighbors, d.plane.normalNeighbors);
    EXPECT_EQ(i.settings.sdf.plane.blendEnd, d.plane.blendEnd);
    // made before the planes adapted to noise
    EXPECT_FALSE(i.settings.sdf.plane.adaptToNoise);
    EXPECT_EQ(i.planeNoise, 0.0);
    EXPECT_EQ(i.planeWidening, 1.0);
    EXPECT_EQ(i.settings.sdf.queryMargin, d.queryMargin);
    EXPECT_EQ(i.settings.sdf.sign, SignMode::Solid);
    EXPECT_EQ(i.resolution(), 32);
    EXPECT_EQ(i.settings.sdf.visibility.views, 12);
    EXPECT_NEAR(i.band(), 0.08, 1e-12);
}

// --- the cloud frame (convert --frame cloud) ----------------------------------

namespace {

/// A plant 37 cloud units across its sphere's radius-ish, far from the
/// origin: nothing about it is near the unit sphere.
PointCloud offsetPlant() {
    PointCloud cloud = smallPlantCloud();
    for (Vec3& p : cloud) p = 37.0 * p + Vec3(100.0, -50.0, 20.0);
    return cloud;
}

}  // namespace

TEST(VolumeFrame, ACloudFrameFileHoldsTheSdfInTheCloudsUnitsAndPlace) {
    openvdb::initialize();
    ScratchDir dir;
    const PointCloud cloud = offsetPlant();
    SdfVolume v = convertSmall(cloud);
    ASSERT_LT(v.info.scale, 0.1);  // really not unit-sized
    v.info.frame = "cloud";
    writeVolume(dir.file("cloud.vdb"), v);
    // read back by OpenVDB alone: world coordinates are the cloud's
    openvdb::io::File file(dir.file("cloud.vdb"));
    file.open(false);
    const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("sdf"));
    file.close();
    ASSERT_TRUE(grid);
    EXPECT_EQ(grid->metaValue<std::string>("frame"), "cloud");
    const double unit = 1.0 / v.info.scale;  // cloud units per normalized unit
    const double voxel = v.info.voxelSize() * unit, eps = v.info.eps() * unit;
    EXPECT_NEAR(grid->voxelSize()[0], voxel, 1e-9 * voxel);
    EXPECT_NEAR(grid->background(), v.info.band() * unit, 1e-5 * v.info.band() * unit);
    const auto acc = grid->getConstAccessor();
    openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor, openvdb::tools::BoxSampler> sampler(
        acc, grid->transform());
    double worst = 0, sum = 0;
    for (const Vec3& p : cloud) {
        const double f = sampler.wsSample(openvdb::Vec3d(p.x(), p.y(), p.z()));
        worst = std::max(worst, std::abs(f + eps));
        sum += f;
    }
    std::printf("[ result ] cloud frame, %zu cloud points: |f + eps| max %.4g, mean f %.4g, "
                "eps %.4g, voxel %.4g (cloud units)\n",
                cloud.size(), worst, sum / cloud.size(), eps, voxel);
    EXPECT_LT(worst, voxel);
    EXPECT_NEAR(sum / cloud.size(), -eps, 0.25 * voxel);
    // our reader gives the normalized volume back, values to float rounding
    const SdfVolume back = readVolume(dir.file("cloud.vdb"), true);
    EXPECT_EQ(back.info.frame, "cloud");
    EXPECT_EQ(back.grid->transform(), v.grid->transform());
    EXPECT_EQ(back.grid->activeVoxelCount(), v.grid->activeVoxelCount());
    EXPECT_FLOAT_EQ(back.grid->background(), v.grid->background());
    const auto va = v.grid->getConstAccessor();
    double worstValue = 0;
    for (auto it = back.grid->cbeginValueOn(); it; ++it)
        worstValue = std::max(worstValue, double(std::abs(*it - va.getValue(it.getCoord()))));
    EXPECT_LT(worstValue, 1e-6);
    // the point lists decode to the same normalized points in either frame
    SdfVolume normalized = v;
    normalized.info.frame = "normalized";
    writeVolume(dir.file("normalized.vdb"), normalized);
    const SdfVolume n = readVolume(dir.file("normalized.vdb"), true);
    EXPECT_EQ(n.info.frame, "normalized");
    EXPECT_TRUE(back.cloudPoints == n.cloudPoints);
    EXPECT_TRUE(back.surfacePoints == n.surfacePoints);
    // and so do the point grids of --point-data-grids, placed in the cloud
    writeVolume(dir.file("grids.vdb"), v, PointStorage::PointDataGrids);
    const SdfVolume g = readVolume(dir.file("grids.vdb"), true);
    EXPECT_TRUE(g.cloudPoints == n.cloudPoints);
}

TEST(VolumeFrame, MeshAndAreaOfACloudFrameVolumeAreThoseOfTheNormalizedOne) {
    openvdb::initialize();
    ScratchDir dir;
    SdfVolume v = convertSmall(offsetPlant());
    writeVolume(dir.file("n.vdb"), v);
    v.info.frame = "cloud";
    writeVolume(dir.file("c.vdb"), v);
    const SdfVolume a = readVolume(dir.file("n.vdb"), true), b = readVolume(dir.file("c.vdb"), true);
    const TriangleMesh ma = extractMesh(a), mb = extractMesh(b);
    ASSERT_EQ(ma.triangles.size(), mb.triangles.size());
    ASSERT_EQ(ma.vertices.size(), mb.vertices.size());
    EXPECT_TRUE(ma.triangles == mb.triangles);
    double worst = 0;
    for (std::size_t i = 0; i < ma.vertices.size(); ++i)
        worst = std::max(worst, (ma.vertices[i] - mb.vertices[i]).norm());
    EXPECT_LT(worst, 1e-5 * v.info.voxelSize() / v.info.scale);  // cloud units
    const AreaMeasure aa = measureVolume(a), ab = measureVolume(b);
    EXPECT_NEAR(aa.cloudArea(aa.total.area), ab.cloudArea(ab.total.area), 1e-5 * aa.cloudArea(aa.total.area));
    EXPECT_NEAR(aa.cloudArea(aa.total.leafArea), ab.cloudArea(ab.total.leafArea),
                1e-5 * aa.cloudArea(aa.total.leafArea));
    EXPECT_EQ(aa.pointsCounted, ab.pointsCounted);
}

TEST(VolumeFrame, AMisplacedOrUnknownFrameIsRefused) {
    openvdb::initialize();
    ScratchDir dir;
    SdfVolume v = smallPlant();
    v.info.frame = "cloud";
    auto write = [&](const std::string& name, const openvdb::FloatGrid::Ptr& g) {
        openvdb::io::File out(dir.file(name));
        out.write(openvdb::GridPtrVec{g});
        out.close();
        return dir.file(name);
    };
    EXPECT_NO_THROW(readVolume(write("good.vdb", gridInFrame(v, "cloud"))));
    auto shifted = gridInFrame(v, "cloud");
    shifted->transform().postTranslate(openvdb::Vec3d(shifted->voxelSize()[0], 0, 0));  // one voxel off
    auto scaled = gridInFrame(v, "cloud");
    scaled->setTransform(openvdb::math::Transform::createLinearTransform(1.01 * scaled->voxelSize()[0]));
    auto unscaled = gridInFrame(v, "normalized");  // normalized grid labelled cloud
    unscaled->insertMeta("frame", openvdb::StringMetadata("cloud"));
    for (const auto& [name, grid] : {std::make_pair("shifted.vdb", shifted), std::make_pair("scaled.vdb", scaled),
                                     std::make_pair("unscaled.vdb", unscaled)}) {
        const std::string path = write(name, grid);
        try {
            readVolume(path);
            ADD_FAILURE() << name << ": no error";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("cloud frame"), std::string::npos) << e.what();
        }
    }
    auto odd = gridInFrame(v, "cloud");
    odd->insertMeta("frame", openvdb::StringMetadata("sideways"));
    try {
        readVolume(write("odd.vdb", odd));
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("'frame'"), std::string::npos) << e.what();
    }
    EXPECT_THROW(gridInFrame(v, "sideways"), ValueError);
}
