// Synthetic shapes: analytic truth, sampling uniform by area and
// deterministic, the plant's leaves, the ideal volumes, the `synth` subcommand.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/synth.h>
#include <cloudsdf/volume.h>

#include <nlohmann/json.hpp>
#include <openvdb/tools/Interpolation.h>

#include <cmath>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

ScanSettings sampling(double density, double noise = 0, std::uint64_t seed = 0) {
    ScanSettings s;
    s.density = density;
    s.noise = noise;
    s.seed = seed;
    return s;
}

// Binomial tolerance: 5 standard deviations of a fraction p over n draws.
double fractionTolerance(double p, std::size_t n) { return 5 * std::sqrt(p * (1 - p) / double(n)); }

}  // namespace

TEST(SynthTruth, AnalyticAreasAndVolumes) {
    const ShapeTruth s = makeSphere(0.5)->truth();
    EXPECT_DOUBLE_EQ(s.area, 4 * M_PI * 0.25);
    EXPECT_DOUBLE_EQ(s.volume, 4.0 / 3.0 * M_PI * 0.125);
    const ShapeTruth t = makeTorus(0.6, 0.2)->truth();
    EXPECT_DOUBLE_EQ(t.area, 4 * M_PI * M_PI * 0.6 * 0.2);
    EXPECT_DOUBLE_EQ(t.volume, 2 * M_PI * M_PI * 0.6 * 0.04);
    const ShapeTruth d = makeDisk(0.8)->truth();
    EXPECT_DOUBLE_EQ(d.area, M_PI * 0.64);
    EXPECT_FALSE(d.closed);
    const ShapeTruth b = makeBox(Vec3(0.1, 0.2, 0.3))->truth();
    EXPECT_NEAR(b.area, 8 * (0.02 + 0.06 + 0.03), 1e-15);
    EXPECT_NEAR(b.volume, 8 * 0.006, 1e-15);
    EXPECT_THROW(makeSphere(-1), ValueError);
    EXPECT_THROW(makeTorus(0.2, 0.3), ValueError);
    EXPECT_THROW(makeShape("cone"), ValueError);
}

TEST(SynthTruth, UntwistedLeafAreasMatchTheClosedForm) {
    // No twist, no jitter: the area element is 1 and a leaf's area is
    // length * width * (a/2 + 1/6) / ((1+a)/2)^2.
    PlantSettings ps;
    ps.twist = 0;
    ps.jitter = 0;
    ps.leaves = 5;
    const ShapeTruth t = makePlant(ps)->truth();
    ASSERT_EQ(t.leafAreas.size(), 5u);
    const double f = ps.baseFraction, a = ((2 - f) - 2 * std::sqrt(1 - f)) / f;
    EXPECT_NEAR(4 * a / ((1 + a) * (1 + a)), f, 1e-12);  // the base width is what was asked
    double sum = 0;
    for (int k = 0; k < 5; ++k) {
        const double q = k / 4.0;
        const double length = ps.leafLength * (1 - 0.4 * q), width = ps.leafWidth * (0.9 + 0.1 * (1 - q));
        const double exact = length * width * (a / 2 + 1.0 / 6.0) / (0.25 * (1 + a) * (1 + a));
        EXPECT_NEAR(t.leafAreas[k], exact, 1e-12 * exact) << k;
        sum += t.leafAreas[k];
    }
    EXPECT_NEAR(t.leafArea, sum, 1e-12);
    EXPECT_NEAR(t.stalkArea, 2 * M_PI * ps.stalkRadius * ps.height + 2 * M_PI * ps.stalkRadius * ps.stalkRadius,
                1e-12);
    EXPECT_NEAR(t.area, t.leafArea + t.stalkArea, 1e-12);
}

TEST(SynthTruth, TwistedLeafAreaAgreesWithItsTriangulation) {
    PlantSettings ps;
    ps.twist = 2.0;  // strongly twisted: the area element is no longer 1
    const auto plant = makePlant(ps);
    const ShapeTruth t = plant->truth();
    const TriangleMesh sheet = plant->sheetMesh();
    const double area = measureMesh(sheet).total.area;
    EXPECT_NEAR(area, t.leafArea, 2e-4 * t.leafArea);
    PlantSettings flat = ps;
    flat.twist = 0;
    EXPECT_GT(t.leafArea, makePlant(flat)->truth().leafArea * 1.0001);
}

TEST(SynthSample, CountsAreDensityTimesAreaAndPointsLieOnTheSurface) {
    const std::vector<std::shared_ptr<Shape>> shapes{makeSphere(), makeTorus(), makeDisk(), makeBox(),
                                                     makePlant()};
    for (const auto& shape : shapes) {
        const ShapeTruth t = shape->truth();
        const PointCloud pts = shape->sample(sampling(5000));
        EXPECT_NEAR(double(pts.size()), 5000 * t.area, 6) << t.shape;
        double worst = 0;
        for (std::size_t i = 0; i < pts.size(); i += 7) worst = std::max(worst, std::abs(shape->distance(pts[i])));
        // the plant's distance is to its leaves' triangulation
        EXPECT_LT(worst, t.shape == "plant" ? 2e-5 : 1e-12) << t.shape;
    }
}

TEST(SynthSample, UniformByArea) {
    // sphere: the cap z > r/2 holds a quarter of the area
    const PointCloud s = makeSphere(1.0)->sample(sampling(20000));
    std::size_t cap = 0;
    for (const Vec3& p : s) cap += p.z() > 0.5;
    EXPECT_NEAR(double(cap) / s.size(), 0.25, fractionTolerance(0.25, s.size()));
    // torus: the outer half (cos theta > 0) holds (pi R + 2 r) / (2 pi R)
    const double R = 0.6, r = 0.2;
    const PointCloud t = makeTorus(R, r)->sample(sampling(20000));
    std::size_t outer = 0;
    for (const Vec3& p : t) outer += std::hypot(p.x(), p.y()) > R;
    const double expected = (M_PI * R + 2 * r) / (2 * M_PI * R);
    EXPECT_NEAR(double(outer) / t.size(), expected, fractionTolerance(expected, t.size()));
    // disk: the inner half radius holds a quarter
    const PointCloud d = makeDisk(1.0)->sample(sampling(20000));
    std::size_t inner = 0;
    for (const Vec3& p : d) inner += std::hypot(p.x(), p.y()) < 0.5;
    EXPECT_NEAR(double(inner) / d.size(), 0.25, fractionTolerance(0.25, d.size()));
    // box: each face by its area (the +x face: 4 * 0.4 * 0.3 of 8 * (0.24 + 0.12 + 0.18))
    const PointCloud b = makeBox()->sample(sampling(20000));
    std::size_t px = 0;
    for (const Vec3& p : b) px += p.x() == 0.6;
    EXPECT_NEAR(double(px), 20000 * 4 * 0.4 * 0.3, 1);
}

TEST(SynthSample, DeterministicBySeedAndNoiseHasTheAskedSpread) {
    const auto plant = makePlant();
    const PointCloud a = plant->sample(sampling(20000, 0.002, 7));
    const PointCloud b = plant->sample(sampling(20000, 0.002, 7));
    const PointCloud c = plant->sample(sampling(20000, 0.002, 8));
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]);
    EXPECT_NE(a[0], c[0]);
    // radial spread of a noisy sphere: the std. dev. of |p| - r is sigma
    const double sigma = 0.004;
    const PointCloud s = makeSphere(1.0)->sample(sampling(20000, sigma));
    double sum = 0, sum2 = 0;
    for (const Vec3& p : s) {
        sum += p.norm() - 1;
        sum2 += (p.norm() - 1) * (p.norm() - 1);
    }
    const double mean = sum / s.size(), sd = std::sqrt(sum2 / s.size() - mean * mean);
    EXPECT_NEAR(sd, sigma, 0.03 * sigma);
    EXPECT_THROW(plant->sample(sampling(0)), ValueError);
    EXPECT_THROW(plant->sample(sampling(100, -1)), ValueError);
    EXPECT_THROW(plant->sample(sampling(1e12)), ValueError);
}

TEST(SynthPlant, GeometryVariesBySeedAndLeavesStayApart) {
    for (int leaves : {4, 8, 12}) {
        for (std::uint64_t seed : {0u, 1u, 2u}) {
            PlantSettings ps;
            ps.leaves = leaves;
            ps.seed = seed;
            const auto plant = makePlant(ps);
            const ShapeTruth t = plant->truth();
            ASSERT_EQ(t.leafAreas.size(), std::size_t(leaves));
            // Leaves must not touch: their eps-slabs (2 * 0.02 normalized,
            // ~0.035 cloud) have to stay apart. Points of different leaves,
            // away from the stalk, are at least 0.06 apart.
            const TriangleMesh sheet = plant->sheetMesh();
            std::vector<int> label;
            const int count = meshComponents(sheet, label);
            ASSERT_EQ(count, leaves);
            std::vector<std::vector<Vec3>> per(leaves);
            for (std::size_t f = 0; f < sheet.triangles.size(); f += 3) {
                const Vec3& p = sheet.vertices[sheet.triangles[f][0]];
                if (std::hypot(p.x(), p.y()) > ps.stalkRadius + 0.08) per[label[f]].push_back(p);
            }
            double closest = 1e9;
            for (int i = 0; i < leaves; ++i)
                for (int j = i + 1; j < leaves; ++j)
                    for (const Vec3& p : per[i])
                        for (const Vec3& q : per[j]) closest = std::min(closest, (p - q).squaredNorm());
            EXPECT_GT(std::sqrt(closest), 0.06) << leaves << " leaves, seed " << seed;
        }
    }
    EXPECT_NE(makePlant(PlantSettings{})->truth().leafArea, [] {
        PlantSettings ps;
        ps.seed = 3;
        return makePlant(ps)->truth().leafArea;
    }());
}

TEST(SynthVolume, IdealVolumeHoldsTheAnalyticSdfMinusEps) {
    const auto torus = makeTorus(0.6, 0.2);
    VolumeSettings vs;
    vs.resolution = 64;
    const double eps = 0.02;
    const SdfVolume v = distanceVolume(*torus, eps, vs);
    EXPECT_EQ(v.grid->getName(), "sdf");
    EXPECT_EQ(v.grid->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_DOUBLE_EQ(v.info.eps(), eps);
    const double band = v.info.band();
    auto acc = v.grid->getConstAccessor();
    int wrong = 0, checked = 0;
    for (int i = -32; i < 32; ++i)
        for (int j = -32; j < 32; ++j)
            for (int k = -32; k < 32; ++k) {
                const openvdb::Coord ijk(i, j, k);
                const openvdb::Vec3d w = v.grid->indexToWorld(ijk);
                EXPECT_NEAR(w.x(), (i + 0.5) * 2.0 / 64, 1e-12);
                const double f = torus->distance(Vec3(w.x(), w.y(), w.z())) - eps;
                const double g = acc.getValue(ijk);
                ++checked;
                if (std::abs(f) < band - 1e-6) wrong += std::abs(g - f) > 1e-6;
                else wrong += (g < 0) != (f < 0) || std::abs(std::abs(g) - band) > 1e-6;
            }
    EXPECT_EQ(wrong, 0) << checked;
    EXPECT_THROW(distanceVolume(*torus, 0.0, vs), ValueError);
    vs.resolution = 4;
    EXPECT_THROW(distanceVolume(*torus, eps, vs), ValueError);
}

// --- the `synth` subcommand -------------------------------------------------

TEST(SynthCli, PlantWithTruth) {
    ScratchDir dir;
    const RunResult r = runCli("synth plant -o " + dir.file("plant.ply") + " --truth " + dir.file("plant.json") +
                               " --leaves 6 --noise 0.001 --density 20000 --seed 3 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const PointCloud cloud = readCloud(dir.file("plant.ply"));
    const auto truth = nlohmann::json::parse(readText(dir.file("plant.json")));
    EXPECT_EQ(truth["shape"], "plant");
    EXPECT_EQ(truth["points"].get<std::size_t>(), cloud.size());
    ASSERT_EQ(truth["leaf_areas"].size(), 6u);
    double sum = 0;
    for (const auto& a : truth["leaf_areas"]) sum += a.get<double>();
    EXPECT_NEAR(truth["leaf_area"].get<double>(), sum, 1e-12);
    EXPECT_GT(truth["stalk_area"].get<double>(), 0);
    EXPECT_DOUBLE_EQ(truth["noise"].get<double>(), 0.001);
    EXPECT_NEAR(double(cloud.size()), 20000 * truth["area"].get<double>(), 10);
    // the library gives the same plant for the same seed
    PlantSettings ps;
    ps.leaves = 6;
    ps.seed = 3;
    EXPECT_NEAR(makePlant(ps)->truth().leafArea, sum, 1e-12);
}

TEST(SynthCli, ShapesAndHelp) {
    ScratchDir dir;
    RunResult r = runCli("synth sphere --radius 2 -o " + dir.file("s.ply") + " --truth " + dir.file("s.json") +
                         " --noise 0 --density 1000 -q");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto t = nlohmann::json::parse(readText(dir.file("s.json")));
    EXPECT_NEAR(t["area"].get<double>(), 16 * M_PI, 1e-9);
    for (const Vec3& p : readCloud(dir.file("s.ply"))) ASSERT_NEAR(p.norm(), 2.0, 1e-5);
    r = runCli("synth box --half-extents 0.1 0.2 0.3 -o " + dir.file("b.ply") + " -q");
    EXPECT_EQ(r.exitCode, 0) << r.err;
    r = runCli("synth --help");
    EXPECT_EQ(r.exitCode, 0);
    for (const char* opt : {"--leaves", "--noise", "--density", "--seed", "--truth", "--radius"})
        EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
    EXPECT_NE(r.out.find("0.002"), std::string::npos);  // defaults are shown
}

TEST(SynthCli, BadInputFailsAndWritesNothing) {
    ScratchDir dir;
    for (const std::string args : {"cone -o " + dir.file("c.ply"), "plant -o " + dir.file("p.xyz"),
                                   "plant --density 0 -o " + dir.file("p.ply"),
                                   "plant --leaves 100 -o " + dir.file("p.ply"),
                                   "torus --major-radius 0.1 --minor-radius 0.2 -o " + dir.file("t.ply"),
                                   "plant --density 1e12 -o " + dir.file("p.ply")}) {
        const RunResult r = runCli("synth " + args);
        EXPECT_NE(r.exitCode, 0) << args;
        EXPECT_FALSE(r.err.empty()) << args;
    }
    EXPECT_TRUE(listDir(dir.path()).empty());
}
