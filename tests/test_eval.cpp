// eval: the paper's mesh-versus-cloud evaluation, on an icosphere (where eq.
// (3)'s surface error has a closed form: the mean distance from a surface
// point to the nearest of n uniform samples, ~ 0.5 / sqrt(density)), on open
// and empty meshes, through the CLI, and on the shared meshes' targets.
#include "mesh_fixtures.h"
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/eval.h>
#include <cloudsdf/render.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>

using namespace cloudsdf;
using cloudsdf::test::icosphere;
using cloudsdf::test::ScratchDir;

namespace {

EvalSettings quick() {
    EvalSettings s;
    s.surfaceSamples = 4000;
    s.cubeSamples = 4000;
    s.nearSamples = 2000;
    s.chamferSamples = 4000;
    s.chamferResolution = 64;
    return s;
}

const EvalRow& find(const EvalReport& r, double density, double eps, DistanceMode mode) {
    for (const EvalRow& row : r.rows)
        if (row.density == density && row.eps == eps && row.distance == mode) return row;
    throw std::runtime_error("row not found");
}

}  // namespace

TEST(Eval, SphereSurfaceErrorFallsWithDensity) {
    EvalSettings s = quick();
    s.densities = {30, 100, 300, 1000};
    s.eps = {0.0};
    s.distances = {DistanceMode::Point, DistanceMode::Plane};
    const EvalReport r = evaluateMesh(icosphere(4), "ico", s);
    ASSERT_EQ(r.rows.size(), 8u);
    EXPECT_TRUE(r.signedTruth);
    for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
    EXPECT_NEAR(r.area, 4 * M_PI, 0.002 * 4 * M_PI);  // the icosphere's chords
    for (DistanceMode mode : {DistanceMode::Point, DistanceMode::Plane}) {
        double last = 1e9;
        for (double d : s.densities) {
            const EvalRow& row = find(r, d, 0.0, mode);
            EXPECT_LT(row.surfaceErrorMean, last) << d;
            EXPECT_LE(row.surfaceErrorMean, row.surfaceErrorP90);
            last = row.surfaceErrorMean;
            EXPECT_EQ(row.points, std::size_t(std::round(d * r.area)));
            EXPECT_GT(row.surfaceFraction, 0.5);
            EXPECT_LE(row.surfaceFraction, 1.0);
        }
    }
    for (double d : s.densities) {
        const EvalRow& point = find(r, d, 0.0, DistanceMode::Point);
        const EvalRow& plane = find(r, d, 0.0, DistanceMode::Plane);
        // eq. (3) at eps = 0 is the distance to the nearest sample:
        // mean 0.5 / sqrt(density) for a Poisson sample of the surface.
        EXPECT_NEAR(point.surfaceErrorMean, 0.5 / std::sqrt(d), 0.15 * 0.5 / std::sqrt(d)) << d;
        EXPECT_LT(plane.surfaceErrorMean, 0.5 * point.surfaceErrorMean) << d;
    }
    const EvalRow& dense = find(r, 1000, 0.0, DistanceMode::Plane);
    EXPECT_GT(dense.signAccuracy, 0.97);
    EXPECT_GT(dense.signAccuracyOutside, 0.99);
    EXPECT_LT(dense.chamfer, 0.02);
    EXPECT_GT(dense.seconds, 0);
}

TEST(Eval, EpsShiftsTheSurfaceError) {
    EvalSettings s = quick();
    s.densities = {1000};
    s.eps = {0.0, 0.02};
    const EvalReport r = evaluateMesh(icosphere(4), "ico", s);
    ASSERT_EQ(r.rows.size(), 2u);
    // with good distances the eps-inflated surface sits ~eps off the truth
    EXPECT_NEAR(find(r, 1000, 0.02, DistanceMode::Plane).surfaceErrorMean, 0.02, 0.003);
    EXPECT_LT(find(r, 1000, 0.0, DistanceMode::Plane).surfaceErrorMean, 0.003);
}

TEST(Eval, CsvHeaderAndPlot) {
    ScratchDir dir;
    EvalSettings s = quick();
    s.densities = {30, 300};
    s.eps = {0.0, 0.02};
    s.chamferResolution = 0;  // skipped: chamfer is nan
    const EvalReport r = evaluateMesh(icosphere(3), "ico, \"quoted\"", s);
    writeEvalCsv(dir.file("e.csv"), r);
    std::istringstream csv(cloudsdf::test::readText(dir.file("e.csv")));
    std::string header, line;
    std::getline(csv, header);
    EXPECT_EQ(header,
              "mesh,density,points,eps,distance,surface_error_mean,surface_error_p90,chamfer,"
              "sign_accuracy,sign_accuracy_near,surface_fraction,seconds");
    int rows = 0;
    while (std::getline(csv, line)) {
        ++rows;
        EXPECT_NE(line.find("\"ico, \"\"quoted\"\"\""), std::string::npos) << line;
        EXPECT_NE(line.find(",nan,"), std::string::npos) << line;  // chamfer skipped
    }
    EXPECT_EQ(rows, 4);

    writeEvalPlot(dir.file("e.png"), r, PlotSettings{640, 400});
    const Image im = readPng(dir.file("e.png"));
    EXPECT_EQ(im.width, 640);
    EXPECT_EQ(im.height, 400);
    std::size_t dark = 0, coloured = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const std::uint8_t* p = im.at(x, y);
            dark += p[0] < 80 && p[1] < 80 && p[2] < 80;
            coloured += std::abs(int(p[0]) - int(p[2])) > 80;  // the two series' colours
        }
    EXPECT_GT(dark, 500u);      // axes, ticks, labels
    EXPECT_GT(coloured, 200u);  // lines and markers
    const auto py = cloudsdf::test::runPython("png_stats.py", dir.file("e.png"));
    ASSERT_EQ(py.exitCode, 0) << py.err;
    const auto stats = nlohmann::json::parse(py.out);
    EXPECT_EQ(stats["width"], 640);
    EXPECT_EQ(stats["height"], 400);
    EXPECT_GT(stats["distinct"].get<int>(), 4);
}

TEST(Eval, OpenMeshWarnsAndReportsUnsignedMetrics) {
    TriangleMesh open = icosphere(3);
    open.triangles.resize(open.triangles.size() - 20);
    EvalSettings s = quick();
    s.densities = {300};
    s.eps = {0.0};
    const EvalReport r = evaluateMesh(open, "open", s);
    EXPECT_FALSE(r.signedTruth);
    ASSERT_FALSE(r.warnings.empty());
    EXPECT_NE(r.warnings[0].find("unsigned"), std::string::npos);
    ASSERT_EQ(r.rows.size(), 1u);
    EXPECT_TRUE(std::isnan(r.rows[0].signAccuracy));
    EXPECT_TRUE(std::isnan(r.rows[0].signAccuracyNear));
    EXPECT_TRUE(std::isfinite(r.rows[0].surfaceErrorMean));
    EXPECT_LT(r.rows[0].surfaceErrorMean, 0.02);
}

TEST(Eval, BadInputThrows) {
    EvalSettings s = quick();
    s.densities = {100, 0};
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    s.densities = {-3};
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    s.densities = {};
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    s.densities = {0.1};  // ~1 point on the sphere
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    s = quick();
    s.eps = {};
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    s = quick();
    s.eps = {0.7};
    EXPECT_THROW(evaluateMesh(icosphere(2), "ico", s), ValueError);
    TriangleMesh noFaces = icosphere(1);
    noFaces.triangles.clear();
    EXPECT_THROW(evaluateMesh(noFaces, "nofaces", quick()), InputError);
}

TEST(EvalCli, TableCsvPlotJsonAndErrors) {
    ScratchDir dir;
    cloudsdf::test::writeObj(dir.file("ico.obj"), icosphere(3));
    auto r = cloudsdf::test::runCli("eval " + dir.file("ico.obj") + " --densities 100,300 --eps 0 -q" +
                                    " --distance point,plane --csv " + dir.file("e.csv") +
                                    " --plot " + dir.file("e.png") + " --chamfer-resolution 48");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.out.find("err_mean"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("plane"), std::string::npos);
    EXPECT_NE(r.out.find("point"), std::string::npos);
    EXPECT_TRUE(cloudsdf::test::fileExists(dir.file("e.csv")));
    EXPECT_EQ(readPng(dir.file("e.png")).width, 800);

    r = cloudsdf::test::runCli("eval " + dir.file("ico.obj") +
                               " --densities 300 --eps 0 --json -q --chamfer-resolution 0");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["rows"].size(), 1u);
    EXPECT_TRUE(j["signed_truth"].get<bool>());
    EXPECT_EQ(j["rows"][0]["distance"], "plane");

    for (const std::string& bad : {"--densities 0", "--densities -10,100", "--distance planar",
                                   "--eps -1"}) {
        r = cloudsdf::test::runCli("eval " + dir.file("ico.obj") + " " + bad + " -q");
        EXPECT_NE(r.exitCode, 0) << bad;
        EXPECT_NE(r.err.find("error"), std::string::npos) << bad << ": " << r.err;
    }
    // no faces: nothing to evaluate
    cloudsdf::test::writeText(dir.file("points.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    r = cloudsdf::test::runCli("eval " + dir.file("points.obj") + " -q");
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find("error:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("face"), std::string::npos) << r.err;
    // open: a warning, unsigned metrics, success
    TriangleMesh open = icosphere(3);
    open.triangles.resize(open.triangles.size() - 20);
    cloudsdf::test::writeObj(dir.file("open.obj"), open);
    r = cloudsdf::test::runCli("eval " + dir.file("open.obj") + " --densities 300 --eps 0 -q --csv " +
                               dir.file("o.csv"));
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_NE(r.err.find("warning:"), std::string::npos) << r.err;
    EXPECT_NE(cloudsdf::test::readText(dir.file("o.csv")).find(",nan,nan,"), std::string::npos);
}

// The target: eps = 0 and the default (plane) distance, surface
// error <= 1% of the object size at 100 points per unit area and <= 0.5% at
// 1000, on both shared meshes.
TEST(EvalShared, SpotAndFandiskMeetTheTarget) {
    CLOUDSDF_REQUIRE_SHARED(spot, "meshes/spot.obj");
    CLOUDSDF_REQUIRE_SHARED(fandisk, "meshes/fandisk.obj");
    EvalSettings s;
    s.densities = {100, 1000};
    s.eps = {0.0};
    s.chamferResolution = 0;
    for (const std::string& path : {spot, fandisk}) {
        const EvalReport r = evaluateMeshFile(path, s);
        ASSERT_EQ(r.rows.size(), 2u);
        EXPECT_TRUE(r.signedTruth) << path;
        EXPECT_LE(100 * r.rows[0].surfaceErrorMean / kObjectSize, 1.0) << path;
        EXPECT_LE(100 * r.rows[1].surfaceErrorMean / kObjectSize, 0.5) << path;
    }
}
