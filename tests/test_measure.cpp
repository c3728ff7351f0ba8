// Area, volume and leaf area of eps-models against analytic truth: ideal
// volumes straight from distance functions (sphere, torus, disk, plant), then
// the real pipeline (synth -> convertCloud -> measure), then the CLI.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/synth.h>
#include <cloudsdf/volume.h>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

SdfVolume idealVolume(const Shape& shape, double eps, int resolution,
                      const Normalization& norm = Normalization::identity()) {
    VolumeSettings vs;
    vs.resolution = resolution;
    return distanceVolume(shape, eps, vs, norm);
}

double rel(double measured, double truth) { return (measured - truth) / truth; }

ScanSettings sampling(double density, double noise = 0) {
    ScanSettings s;
    s.density = density;
    s.noise = noise;
    return s;
}

// Two spheres, apart: two components.
class TwoSpheres : public Shape {
public:
    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "two spheres";
        t.area = 4 * M_PI * (0.3 * 0.3 + 0.2 * 0.2);
        return t;
    }
    PointCloud sample(const ScanSettings&) const override { return {}; }
    double distance(const Vec3& x) const override {
        return std::min((x - Vec3(-0.4, 0, 0)).norm() - 0.3, (x - Vec3(0.5, 0, 0)).norm() - 0.2);
    }
    std::pair<Vec3, Vec3> bounds() const override { return {Vec3(-0.7, -0.3, -0.3), Vec3(0.7, 0.3, 0.3)}; }
};

}  // namespace

TEST(MeasureIdeal, SphereAreaAndVolumeWithinOnePercent) {
    const double r = 0.5, eps = 0.02, R = r + eps;
    const SdfVolume v = idealVolume(*makeSphere(r), eps, 256);
    MeasureSettings mesh, levelSet;
    levelSet.method = MeasureMethod::LevelSet;
    const AreaMeasure a = measureVolume(v, mesh), b = measureVolume(v, levelSet);
    const double S = 4 * M_PI * R * R, V = 4.0 / 3.0 * M_PI * R * R * R;
    std::printf("sphere r+eps=%.2f @256: mesh S %+.4f%% V %+.4f%%, levelset S %+.4f%% V %+.4f%%\n", R,
                100 * rel(a.total.area, S), 100 * rel(a.total.volume, V), 100 * rel(b.total.area, S),
                100 * rel(b.total.volume, V));
    EXPECT_NEAR(a.total.area, S, 0.01 * S);
    EXPECT_NEAR(a.total.volume, V, 0.01 * V);
    EXPECT_NEAR(b.total.area, S, 0.01 * S);
    EXPECT_NEAR(b.total.volume, V, 0.01 * V);
    // a solid: all thick, no leaf
    EXPECT_EQ(a.total.thinTriangles, 0u);
    EXPECT_NEAR(a.total.thickArea, a.total.area, 1e-12);
    EXPECT_EQ(a.total.leafArea, 0.0);
    ASSERT_EQ(a.components.size(), 1u);
    // deflated by eps: the sphere itself
    EXPECT_NEAR(a.total.thickAreaCore, 4 * M_PI * r * r, 0.01 * 4 * M_PI * r * r);
}

TEST(MeasureIdeal, TorusAreaAndVolume) {
    const double R = 0.6, r = 0.2, eps = 0.02;
    const AreaMeasure m = measureVolume(idealVolume(*makeTorus(R, r), eps, 256));
    const double S = 4 * M_PI * M_PI * R * (r + eps), V = 2 * M_PI * M_PI * R * (r + eps) * (r + eps);
    std::printf("torus @256: S %+.4f%% V %+.4f%%, deflated %+.4f%%\n", 100 * rel(m.total.area, S),
                100 * rel(m.total.volume, V), 100 * rel(m.total.thickAreaCore, 4 * M_PI * M_PI * R * r));
    EXPECT_NEAR(m.total.thickAreaCore, 4 * M_PI * M_PI * R * r, 0.01 * 4 * M_PI * M_PI * R * r);
    EXPECT_NEAR(m.total.area, S, 0.01 * S);
    EXPECT_NEAR(m.total.volume, V, 0.01 * V);
    EXPECT_EQ(m.total.thinTriangles, 0u);
}

TEST(MeasureIdeal, DiskOneSidedAreaWithinTwoPercent) {
    const double r = 0.6, eps = 0.02;
    for (int res : {128, 256, 512}) {
        const AreaMeasure m = measureVolume(idealVolume(*makeDisk(r), eps, res));
        const double A = M_PI * r * r;
        // the slab: S = 2A + pi eps L + 2 pi eps^2 (the rim's torus-like part), V = 2 eps A + pi eps^2 L / 2 + ...
        std::printf("disk r=%.1f @%d: medial %+.3f%%, steiner %+.3f%%, half S %+.3f%%, thick %.2g of S\n", r,
                    res, 100 * rel(m.total.leafAreaMedial, A), 100 * rel(m.total.leafAreaSteiner, A),
                    100 * rel(0.5 * m.total.area, A), m.total.thickArea / m.total.area);
        if (res >= 256) {
            EXPECT_NEAR(m.total.leafArea, A, 0.02 * A) << res;
            EXPECT_NEAR(m.total.leafAreaSteiner, A, 0.02 * A) << res;
        }
        EXPECT_LT(m.total.thickArea, 0.001 * m.total.area) << res;
    }
}

TEST(MeasureIdeal, ComponentsAreSeparateAndSorted) {
    const double eps = 0.02;
    const AreaMeasure m = measureVolume(idealVolume(TwoSpheres(), eps, 192));
    ASSERT_EQ(m.components.size(), 2u);
    const double s1 = 4 * M_PI * (0.3 + eps) * (0.3 + eps), s2 = 4 * M_PI * (0.2 + eps) * (0.2 + eps);
    EXPECT_NEAR(m.components[0].area, s1, 0.01 * s1);
    EXPECT_NEAR(m.components[1].area, s2, 0.01 * s2);
    EXPECT_NEAR(m.components[0].volume, 4.0 / 3.0 * M_PI * std::pow(0.3 + eps, 3), 0.01 * 0.15);
    EXPECT_NEAR(m.components[0].boundsMin.x(), -0.72, 0.01);
    EXPECT_NEAR(m.total.area, m.components[0].area + m.components[1].area, 1e-9);
}

TEST(MeasureIdeal, CloudUnitsScaleAreaAndVolume) {
    Normalization norm;
    norm.scale = 0.25;  // radius 2 in cloud units -> 0.5 normalized
    norm.offset = Vec3(1, 2, 3);
    const AreaMeasure m = measureVolume(idealVolume(*makeSphere(2.0), 0.02, 192, norm));
    EXPECT_DOUBLE_EQ(m.scale, 0.25);
    const double S = 4 * M_PI * 0.52 * 0.52;
    EXPECT_NEAR(m.total.area, S, 0.01 * S);
    EXPECT_NEAR(m.cloudArea(m.total.area), S * 16, 0.01 * S * 16);
    EXPECT_NEAR(m.cloudVolume(m.total.volume), m.total.volume * 64, 1e-9);
    EXPECT_NEAR(m.cloudLength(m.eps), 0.08, 1e-12);
}

TEST(MeasureIdeal, PlantLeafAreaWithinThreePercent) {
    for (int leaves : {4, 8}) {
        PlantSettings ps;
        ps.leaves = leaves;
        const auto plant = makePlant(ps);
        const ShapeTruth t = plant->truth();
        for (int res : {256, 512}) {
            const auto start = std::chrono::steady_clock::now();
            const AreaMeasure m = measureVolume(idealVolume(*plant, 0.02, res));
            const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            std::printf("ideal plant %d leaves @%d: leaf medial %+.3f%% steiner %+.3f%%, thick area %.4f "
                        "(stalk %.4f), %zu components, build+measure %.2fs (measure %.3fs)\n",
                        leaves, res, 100 * rel(m.total.leafAreaMedial, t.leafArea),
                        100 * rel(m.total.leafAreaSteiner, t.leafArea), m.total.thickArea, t.stalkArea,
                        m.components.size(), secs, m.seconds);
            // The stalk's ends (within eps of its caps, no deep interior
            // below them) count as thin: +0.002 normalized, about +3% of
            // four leaves, +1% of eight (docs/area.md).
            const double tolerance = leaves == 4 ? 0.04 : 0.03;
            EXPECT_NEAR(m.total.leafArea, t.leafArea, tolerance * t.leafArea) << leaves << " @" << res;
            EXPECT_EQ(m.components.size(), 1u);
            // the stalk's own surface, less the patches under the leaf bases
            // and its ends within eps of the caps (thin by the criterion, ~5%)
            std::printf("  thick deflated %.4f vs stalk %.4f (%+.2f%%)\n", m.total.thickAreaCore, t.stalkArea,
                        100 * rel(m.total.thickAreaCore, t.stalkArea));
            EXPECT_NEAR(m.total.thickAreaCore, t.stalkArea, 0.10 * t.stalkArea);
        }
    }
}

TEST(MeasureMeshInput, AreaVolumeAndComponentsOfAMesh) {
    const double eps = 0.02;
    const TriangleMesh mesh = extractMesh(idealVolume(TwoSpheres(), eps, 128));
    const AreaMeasure m = measureMesh(mesh);
    EXPECT_FALSE(m.hasThickness);
    ASSERT_EQ(m.components.size(), 2u);
    EXPECT_NEAR(m.total.volume, 4.0 / 3.0 * M_PI * (std::pow(0.32, 3) + std::pow(0.22, 3)), 0.002);
    EXPECT_THROW(measureMesh(TriangleMesh{}), InputError);
    CLOUDSDF_REQUIRE_SHARED(spot, "meshes/spot.obj");
    const AreaMeasure s = measureMesh(readMesh(spot));
    EXPECT_EQ(s.components.size(), 1u);
    EXPECT_GT(s.total.volume, 0);
}

TEST(MeasureErrors, NoSurfaceOrNoEps) {
    SdfVolume v = idealVolume(*makeSphere(0.5), 0.02, 32);
    SdfVolume empty = v;
    empty.grid = openvdb::FloatGrid::create(float(v.info.band()));
    empty.grid->setTransform(v.grid->transform().copy());
    empty.grid->setGridClass(openvdb::GRID_LEVEL_SET);
    EXPECT_THROW(measureVolume(empty), InputError);
    SdfVolume noEps = v;
    noEps.info.settings.sdf.eps = 0;
    EXPECT_THROW(measureVolume(noEps), InputError);
    MeasureSettings bad;
    bad.thickDepth = 0;
    EXPECT_THROW(measureVolume(v, bad), ValueError);
}

// --- the real pipeline: synth -> convertCloud -> measure ----------------------
// Synthetic clouds are clean: the statistical outlier filter is off (with the
// convert's default of 1 standard deviation it drops ~16% of any clean cloud,
// preferentially leaf edges; see docs/area.md).

namespace {
SdfVolume convertClean(const PointCloud& cloud, int resolution) {
    ConvertSettings cs;
    cs.volume.resolution = resolution;
    cs.sdf.filter = false;
    return convertCloud(cloud, cs);
}
}  // namespace

TEST(MeasurePipeline, SphereFromPointsWithinOnePercent) {
    const auto sphere = makeSphere(0.8);
    const SdfVolume v = convertClean(sphere->sample(sampling(5000)), 128);
    const AreaMeasure m = measureVolume(v);
    const double R = 1.0 + v.info.eps();  // normalized: the sphere touches the unit sphere
    const double S = 4 * M_PI * R * R, V = 4.0 / 3.0 * M_PI * R * R * R;
    const double Rc = 0.8 * R;          // cloud units
    std::printf("sphere from %zu points @128: S %+.3f%% V %+.3f%%, cloud S %+.3f%%\n",
                std::size_t(v.info.pointsIn), 100 * rel(m.total.area, S), 100 * rel(m.total.volume, V),
                100 * rel(m.cloudArea(m.total.area), 4 * M_PI * Rc * Rc));
    EXPECT_NEAR(m.total.area, S, 0.01 * S);
    EXPECT_NEAR(m.total.volume, V, 0.01 * V);
    EXPECT_NEAR(m.cloudArea(m.total.area), 4 * M_PI * Rc * Rc, 0.01 * 4 * M_PI * Rc * Rc);
    EXPECT_NEAR(m.cloudVolume(m.total.volume), 4.0 / 3.0 * M_PI * Rc * Rc * Rc, 0.01 * 4.0 / 3.0 * M_PI * Rc * Rc * Rc);
}

TEST(MeasurePipeline, DiskFromPointsWithinTwoPercent) {
    const double r = 0.8;
    const auto disk = makeDisk(r);
    for (double noise : {0.0, 0.002}) {
        const SdfVolume v = convertClean(disk->sample(sampling(2e4, noise)), 256);
        MeasureSettings compare;  // for the medial figure printed
        compare.compareEstimators = true;
        const AreaMeasure m = measureVolume(v, compare);
        const double A = M_PI * r * r;
        std::printf("disk from %zu points, noise %.3f @256: points %+.3f%% medial %+.3f%% steiner %+.3f%%, "
                    "thick %.3g of S\n",
                    std::size_t(v.info.pointsIn), noise, 100 * rel(m.cloudArea(m.total.leafArea), A),
                    100 * rel(m.cloudArea(m.total.leafAreaMedial), A),
                    100 * rel(m.cloudArea(m.total.leafAreaSteiner), A), m.total.thickArea / m.total.area);
        EXPECT_NEAR(m.cloudArea(m.total.leafArea), A, 0.02 * A) << noise;
        EXPECT_LT(m.total.thickArea, 0.01 * m.total.area) << noise;
    }
}

TEST(MeasurePipeline, PlantLeafAreaWithinThreePercentAt256And512) {
    // Noise 0.001 (0.05 eps), no filter: within 3% at both resolutions, with
    // the default (points) estimator; the noise 0.004 case is the next test.
    const auto plant = makePlant();  // 8 leaves, seed 0
    const ShapeTruth t = plant->truth();
    const PointCloud cloud = plant->sample(sampling(1e5, 0.001));
    for (int res : {256, 512}) {
        const auto start = std::chrono::steady_clock::now();
        const SdfVolume v = convertClean(cloud, res);
        const double convertSecs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        MeasureSettings compare;  // for the medial figure printed
        compare.compareEstimators = true;
        const AreaMeasure m = measureVolume(v, compare);
        std::printf("plant from %zu points @%d: leaf points %+.3f%% medial %+.3f%% steiner %+.3f%%, thick %.4f "
                    "(stalk %.4f), convert %.1fs, measure %.3fs\n",
                    cloud.size(), res, 100 * rel(m.cloudArea(m.total.leafArea), t.leafArea),
                    100 * rel(m.cloudArea(m.total.leafAreaMedial), t.leafArea),
                    100 * rel(m.cloudArea(m.total.leafAreaSteiner), t.leafArea), m.cloudArea(m.total.thickArea),
                    t.stalkArea, convertSecs, m.seconds);
        EXPECT_NEAR(m.cloudArea(m.total.leafArea), t.leafArea, 0.03 * t.leafArea) << res;
        EXPECT_GT(m.cloudArea(m.total.thickArea), t.stalkArea);  // the stalk inflated by eps
        EXPECT_LT(m.cloudArea(m.total.thickArea), 2 * t.stalkArea);
    }
}

// --- the `area` subcommand ----------------------------------------------------

TEST(MeasurePipeline, PointsLeafAreaResistsNoiseThatWidensTheMesh) {
    // Noise 0.004 (0.2 eps) widens every leaf's band of points by a couple
    // of sigma and the mesh with it (medial +13% here, docs/area.md); the
    // count of points does not depend on where the noise moved them.
    const auto plant = makePlant();
    const ShapeTruth t = plant->truth();
    const SdfVolume v = convertClean(plant->sample(sampling(1e5, 0.004)), 256);
    ASSERT_EQ(v.cloudPoints.size(), std::size_t(v.info.pointsIn));
    MeasureSettings points;
    points.leafMethod = LeafAreaMethod::Points;
    points.compareEstimators = true;
    const AreaMeasure m = measureVolume(v, points);
    const double leaf = m.cloudArea(m.total.leafArea);
    ASSERT_TRUE(m.hasMedial);
    std::printf("plant, noise 0.004 @256: points %+.2f%% (medial %+.2f%%), %zu of %zu points counted, "
                "%zu interior, noise %.4f\n",
                100 * rel(leaf, t.leafArea), 100 * rel(m.cloudArea(m.total.leafAreaMedial), t.leafArea),
                m.pointsCounted, v.cloudPoints.size(), m.pointsInterior, m.pointNoise);
    EXPECT_EQ(m.leafMethod, LeafAreaMethod::Points);
    EXPECT_NEAR(leaf, t.leafArea, 0.05 * t.leafArea);
    EXPECT_GT(m.cloudArea(m.total.leafAreaMedial), 1.08 * t.leafArea);  // what it replaces here
    // without the comparison: the same answer, and no medial figure
    MeasureSettings quick = points;
    quick.compareEstimators = false;
    const AreaMeasure alone = measureVolume(v, quick);
    EXPECT_FALSE(alone.hasMedial);
    EXPECT_EQ(alone.total.leafArea, m.total.leafArea);
    EXPECT_EQ(alone.total.leafAreaMedial, 0.0);
    EXPECT_EQ(alone.total.thickArea, m.total.thickArea);
    // the stalk's points are not counted: about the leaves' share of the cloud
    const double leafShare = t.leafArea / t.area;
    EXPECT_NEAR(double(m.pointsCounted) / double(v.cloudPoints.size()), leafShare, 0.05);
    // per component sums add up to the total
    double sum = 0;
    for (const PartMeasure& c : m.components) sum += c.leafAreaPoints;
    EXPECT_NEAR(sum, m.total.leafAreaPoints, 1e-9 * m.total.leafAreaPoints);
}

TEST(MeasurePipeline, PointsLeafAreaOfADiskAndItsFallback) {
    const double r = 0.8, A = M_PI * r * r;
    const SdfVolume v = convertClean(makeDisk(r)->sample(sampling(2e4, 0.002)), 256);
    MeasureSettings points;
    points.leafMethod = LeafAreaMethod::Points;
    const AreaMeasure m = measureVolume(v, points);
    std::printf("disk, noise 0.002 @256: points %+.3f%%\n", 100 * rel(m.cloudArea(m.total.leafArea), A));
    EXPECT_NEAR(m.cloudArea(m.total.leafArea), A, 0.02 * A);
    // the same number, to the last bit, on one thread and on three
    for (int threads : {1, 3}) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        const AreaMeasure again = measureVolume(v, points);
        EXPECT_EQ(again.total.leafArea, m.total.leafArea) << threads;
        EXPECT_EQ(again.pointsInterior, m.pointsInterior) << threads;
    }
    // a volume without the cloud (an ideal one here) measures with medial
    VolumeSettings vs;
    vs.resolution = 128;
    const AreaMeasure ideal = measureVolume(distanceVolume(*makeDisk(0.6), 0.02, vs), points);
    EXPECT_EQ(ideal.leafMethod, LeafAreaMethod::Medial);
    EXPECT_EQ(ideal.pointsCounted, 0u);
    EXPECT_DOUBLE_EQ(ideal.total.leafArea, ideal.total.leafAreaMedial);
    points.pointRadius = 0;
    EXPECT_THROW(measureVolume(v, points), ValueError);
}

TEST(MeasurePipeline, PointsSamplingErrorIsCalibratedOnASparsePlant) {
    // 4 leaves at density 2e4 (~2,600 thin points, ~900 interior): the
    // density is measured on few points, and the seeds scatter by ~3%
    // (docs/area.md, "Limits"). The reported sampling error must be of that
    // size: the errors over six seeds, in units of it, have an RMS near 1.
    double sum2 = 0;
    const int seeds = 6;
    for (int seed = 0; seed < seeds; ++seed) {
        PlantSettings ps;
        ps.leaves = 4;
        ps.seed = std::uint64_t(seed);
        ScanSettings ss = sampling(2e4);
        ss.seed = std::uint64_t(seed);
        const auto plant = makePlant(ps);
        const AreaMeasure m = measureVolume(convertCloud(plant->sample(ss), ConvertSettings{}));
        ASSERT_EQ(m.leafMethod, LeafAreaMethod::Points) << seed;
        const double err = rel(m.cloudArea(m.total.leafArea), plant->truth().leafArea);
        const double sigma = m.pointsSamplingError();
        std::printf("sparse plant seed %d: %+.2f%%, sampling error %.2f%% (%zu of %zu thin points interior)\n", seed,
                    100 * err, 100 * sigma, m.pointsInterior, m.pointsCounted);
        EXPECT_GT(sigma, 0.015) << seed;  // ~1/sqrt(900) at most, and not a tiny figure
        EXPECT_LT(sigma, 0.05) << seed;
        EXPECT_LT(std::abs(err), 4 * sigma) << seed;
        sum2 += (err / sigma) * (err / sigma);
    }
    const double rms = std::sqrt(sum2 / seeds);
    EXPECT_GT(rms, 0.3);
    EXPECT_LT(rms, 2.0);
}

TEST(MeasurePipeline, PointsFallBackToMedialWhereNoLeafIsWideEnough) {
    // leaves at most 0.03 wide (1.5 eps), noise 0.002: no disk of R = eps / 2
    // lies inside one 4.5 sigma clear of its edge points (docs/area.md)
    PlantSettings narrow;
    narrow.leafWidth = 0.03;
    const SdfVolume v = convertCloud(makePlant(narrow)->sample(sampling(1e5, 0.002)), ConvertSettings{});
    MeasureSettings points;
    points.leafMethod = LeafAreaMethod::Points;
    const AreaMeasure m = measureVolume(v, points);
    EXPECT_GT(m.pointsCounted, 0u);
    EXPECT_EQ(m.pointsInterior, 0u);
    EXPECT_EQ(m.leafMethod, LeafAreaMethod::Medial);
    EXPECT_DOUBLE_EQ(m.total.leafArea, m.total.leafAreaMedial);
    EXPECT_GT(m.total.leafArea, 0);
}

TEST(AreaCli, JsonKeysInCloudAndNormalizedUnits) {
    ScratchDir dir;
    Normalization norm;
    norm.scale = 0.5;  // cloud units are twice the normalized ones
    const double r = 0.6, eps = 0.02;
    writeVolume(dir.file("disk.vdb"), idealVolume(*makeDisk(2 * r), eps, 256, norm));
    const RunResult res = runCli("area " + dir.file("disk.vdb") + " --json -q");
    ASSERT_EQ(res.exitCode, 0) << res.err;
    const auto j = nlohmann::json::parse(res.out);
    for (const char* key : {"total_area", "volume", "leaf_area", "thick_area", "total_area_normalized",
                            "leaf_area_normalized", "eps", "components"})
        EXPECT_TRUE(j.contains(key)) << key;
    const double A = M_PI * r * r;  // normalized
    EXPECT_NEAR(j["leaf_area_normalized"].get<double>(), A, 0.02 * A);
    EXPECT_NEAR(j["leaf_area"].get<double>(), 4 * A, 0.02 * 4 * A);
    EXPECT_NEAR(j["total_area"].get<double>(), 4 * j["total_area_normalized"].get<double>(), 1e-9);
    EXPECT_NEAR(j["volume"].get<double>(), 8 * j["volume_normalized"].get<double>(), 1e-9);
    EXPECT_DOUBLE_EQ(j["eps"].get<double>(), eps);
    ASSERT_EQ(j["components"].size(), 1u);
    EXPECT_NEAR(j["components"][0]["area"].get<double>(), j["total_area"].get<double>(), 1e-9);
    EXPECT_NEAR(j["thick_area"].get<double>(), 0, 0.001 * j["total_area"].get<double>());
    // an ideal volume stores no cloud: the medial estimate is the answer,
    // so it is there, and the points' figures are not
    EXPECT_EQ(j["leaf_method"], "medial");
    EXPECT_DOUBLE_EQ(j["leaf_area_medial"].get<double>(), j["leaf_area"].get<double>());
    EXPECT_TRUE(j["leaf_area_points"].is_null());
    EXPECT_TRUE(j["leaf_area_sampling_error"].is_null());

    // the human-readable report, and the mesh written by `mesh` measured as a mesh
    const RunResult text = runCli("area " + dir.file("disk.vdb") + " -q");
    EXPECT_NE(text.out.find("leaf area"), std::string::npos) << text.out;
    ASSERT_EQ(runCli("mesh " + dir.file("disk.vdb") + " -o " + dir.file("disk.obj") + " -q").exitCode, 0);
    const RunResult meshRun = runCli("area " + dir.file("disk.obj") + " --json -q");
    ASSERT_EQ(meshRun.exitCode, 0) << meshRun.err;
    const auto mj = nlohmann::json::parse(meshRun.out);
    EXPECT_NEAR(mj["total_area"].get<double>(), j["total_area"].get<double>(), 1e-5 * j["total_area"].get<double>());
    EXPECT_NEAR(mj["volume"].get<double>(), j["volume"].get<double>(), 1e-4 * j["volume"].get<double>());
    EXPECT_TRUE(mj["leaf_area"].is_null());
    EXPECT_TRUE(mj["eps"].is_null());
    EXPECT_EQ(mj["input_type"], "mesh");
}

TEST(AreaCli, BadInputFails) {
    ScratchDir dir;
    SdfVolume v = idealVolume(*makeSphere(0.5), 0.02, 32);
    v.grid = openvdb::FloatGrid::create(float(v.info.band()));  // no surface at all
    v.grid->setName("sdf");
    v.grid->setGridClass(openvdb::GRID_LEVEL_SET);
    v.grid->setTransform(openvdb::math::Transform::createLinearTransform(v.info.voxelSize()));
    writeInfo(v.info, *v.grid);
    writeVolume(dir.file("empty.vdb"), v);
    writeText(dir.file("cloud.ply"),
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
    for (const std::string& input : {dir.file("empty.vdb"), dir.file("cloud.ply"), dir.file("missing.vdb"),
                                     dir.file("cloud.xyz")}) {
        const RunResult r = runCli("area " + input + " --json");
        EXPECT_NE(r.exitCode, 0) << input;
        EXPECT_NE(r.err.find("error:"), std::string::npos) << input << ": " << r.err;
        EXPECT_TRUE(r.out.empty()) << input;
    }
    EXPECT_NE(runCli("area " + dir.file("empty.vdb")).err.find("no surface"), std::string::npos);
    EXPECT_NE(runCli("area " + dir.file("cloud.ply")).err.find("no faces"), std::string::npos);
}

// Diagnostics (run with --gtest_also_run_disabled_tests): per-leaf errors of
// the ideal plant, or of CLOUDSDF_DIAG_VDB (a convert of `synth plant`).
TEST(MeasureDiagnostics, DISABLED_PlantPerLeaf) {
    PlantSettings ps;
    const auto plant = makePlant(ps);
    const ShapeTruth t = plant->truth();
    const TriangleMesh sheet = plant->sheetMesh();
    std::vector<int> leafOf;
    meshComponents(sheet, leafOf);
    const char* path = std::getenv("CLOUDSDF_DIAG_VDB");
    for (int res : {256, 512}) {
        MeasureSettings ms;
        ms.keepMesh = true;
        SdfVolume vol;
        if (path) {
            if (res == 512) break;
            vol = readVolume(path);
        } else {
            vol = idealVolume(*plant, 0.02, res);
        }
        const AreaMeasure m = measureVolume(vol, ms);
        {  // thin triangles on the stalk: where?
            std::map<int, double> hist;
            for (std::size_t f = 0; f < m.mesh.triangles.size(); ++f) {
                if (!m.thin[f]) continue;
                const auto& tri = m.mesh.triangles[f];
                const Vec3 c = (m.mesh.vertices[tri[0]] + m.mesh.vertices[tri[1]] + m.mesh.vertices[tri[2]]) / 3.0;
                if (std::hypot(c.x(), c.y()) > ps.stalkRadius + 0.025) continue;
                hist[int(std::floor(c.z() * 20))] +=
                    0.5 * (m.mesh.vertices[tri[1]] - m.mesh.vertices[tri[0]]).cross(m.mesh.vertices[tri[2]] - m.mesh.vertices[tri[0]]).norm();
            }
            for (auto [z, a] : hist) std::printf("@%d thin on stalk z %.2f: %.5f\n", res, z / 20.0, a);
        }
        Normalization norm;
        norm.offset = vol.info.offset;
        norm.scale = vol.info.scale;
        const double s2 = norm.scale * norm.scale;
        const std::size_t nl = t.leafAreas.size();
        std::vector<double> medial(nl, 0.0), thinS(nl, 0.0), thickS(nl, 0.0), farMedial(nl, 0.0), farTruth(nl, 0.0);
        const double farRadius = ps.stalkRadius + 0.06;
        for (std::size_t s = 0; s < sheet.triangles.size(); ++s) {
            const auto& tri = sheet.triangles[s];
            const Vec3 c = (sheet.vertices[tri[0]] + sheet.vertices[tri[1]] + sheet.vertices[tri[2]]) / 3.0;
            if (std::hypot(c.x(), c.y()) > farRadius)
                farTruth[leafOf[s]] += 0.5 * (sheet.vertices[tri[1]] - sheet.vertices[tri[0]])
                                                 .cross(sheet.vertices[tri[2]] - sheet.vertices[tri[0]]).norm();
        }
        for (std::size_t f = 0; f < m.mesh.triangles.size(); ++f) {
            const auto& tri = m.mesh.triangles[f];
            const Vec3 v[3] = {m.mesh.vertices[tri[0]], m.mesh.vertices[tri[1]], m.mesh.vertices[tri[2]]};
            const Vec3 cv = norm.undo((v[0] + v[1] + v[2]) / 3.0);
            const Vec3 av = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]);
            if (std::hypot(cv.x(), cv.y()) < ps.stalkRadius + 0.04) continue;  // stalk
            double best = 1e9;
            int leaf = -1;
            for (std::size_t s = 0; s < sheet.triangles.size(); s += 3) {
                const double d = (sheet.vertices[sheet.triangles[s][0]] - cv).squaredNorm();
                if (d < best) best = d, leaf = leafOf[s];
            }
            if (!m.thin[f]) {
                thickS[leaf] += av.norm() / s2;
                continue;
            }
            const Vec3 mm[3] = {m.medial[tri[0]], m.medial[tri[1]], m.medial[tri[2]]};
            const Vec3 am = 0.5 * (mm[1] - mm[0]).cross(mm[2] - mm[0]);
            const double a = 0.5 * am.dot(av.normalized()) / s2;
            medial[leaf] += a;
            const Vec3 cm = norm.undo((mm[0] + mm[1] + mm[2]) / 3.0);
            if (std::hypot(cm.x(), cm.y()) > farRadius) farMedial[leaf] += a;
            thinS[leaf] += av.norm() / s2;
        }
        for (std::size_t k = 0; k < nl; ++k)
            std::printf("@%d leaf %zu: truth %.5f medial %+.3f%% (%+.6f) far part %+.3f%% (%+.6f) halfS %+.1f%% "
                        "thick S off the stalk %.5f\n",
                        res, k, t.leafAreas[k], 100 * rel(medial[k], t.leafAreas[k]), medial[k] - t.leafAreas[k],
                        100 * rel(farMedial[k], farTruth[k]), farMedial[k] - farTruth[k],
                        100 * rel(0.5 * thinS[k], t.leafAreas[k]), thickS[k]);
    }
}
