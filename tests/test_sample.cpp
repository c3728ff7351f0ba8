// DeepSDF sample drawing against analytic truth: level-set spheres (exact
// distances at voxel centres) first, then clouds through the real pipeline
// (f evaluated directly with CloudSdf, no grid), then the CLI and numpy.
#include "support.h"

#include <cloudsdf/cloud_sdf.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/npz.h>
#include <cloudsdf/sample.h>
#include <cloudsdf/volume.h>

#include <nlohmann/json.hpp>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/io/File.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <filesystem>

#include <cmath>
#include <random>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

using Vec4f = Eigen::Vector4f;

struct Init {
    Init() { openvdb::initialize(); }
} init;

double bandFor(int resolution) { return 0.1 + 0.02 + 2.0 * 2.0 / resolution; }

/// A narrow-band sphere in the grid convention of volume.h (voxel 2/N, band
/// 0.1 + eps + 2 voxels, +-band beyond it).
SdfVolume sphereVolume(double radius, const Vec3& centre, int resolution = 128) {
    const double voxel = 2.0 / resolution, band = bandFor(resolution);
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        float(radius), openvdb::Vec3f(float(centre.x()), float(centre.y()), float(centre.z())),
        float(voxel), float(band / voxel));
    grid->setName("sdf");
    SdfVolume v;
    v.grid = grid;
    v.info.settings.volume.resolution = resolution;
    v.info.settings.volume.band = band;
    v.info.offset = Vec3(0.5, -0.25, 2.0);  // arbitrary, to see it in the normalization file
    v.info.scale = 0.125;
    return v;
}

std::vector<Vec4f> rows(const SdfSamples& s) {
    std::vector<Vec4f> r;
    for (std::size_t i = 0; i < s.pos.size(); i += 4) r.emplace_back(s.pos[i], s.pos[i + 1], s.pos[i + 2], s.pos[i + 3]);
    for (std::size_t i = 0; i < s.neg.size(); i += 4) r.emplace_back(s.neg[i], s.neg[i + 1], s.neg[i + 2], s.neg[i + 3]);
    return r;
}

double sphereSdf(const Eigen::Vector3d& x, const Vec3& c, double r) { return (x - c).norm() - r; }

/// Standard deviation of the analytic distance of every sample (all near).
double distanceSpread(const SdfSamples& s, const Vec3& c, double r) {
    double sum = 0, sum2 = 0;
    std::size_t n = 0;
    for (const Vec4f& q : rows(s)) {
        const double d = sphereSdf(Vec3(q[0], q[1], q[2]), c, r);
        sum += d;
        sum2 += d * d;
        ++n;
    }
    const double mean = sum / n;
    return std::sqrt(sum2 / n - mean * mean);
}

nlohmann::json python(const std::string& script, const std::string& args) {
    RunResult r = runPython(script, args);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return nlohmann::json::parse(r.out.empty() ? "{}" : r.out);
}

}  // namespace

// --- counts, signs, layout ------------------------------------------------------

TEST(Sample, CountsSumToRequestAndSidesHaveTheirSign) {
    const SdfVolume v = sphereVolume(0.5, Vec3::Zero());
    SdfSampler sampler(v);
    for (std::uint64_t count : {1ull, 2ull, 3ull, 8193ull, 100000ull}) {
        SampleSettings s;
        s.count = count;
        const SdfSamples out = sampler.sample(s);
        EXPECT_EQ(out.posCount() + out.negCount(), count);
        for (std::size_t i = 3; i < out.pos.size(); i += 4) ASSERT_GT(out.pos[i], 0.0f);
        for (std::size_t i = 3; i < out.neg.size(); i += 4) ASSERT_LE(out.neg[i], 0.0f);
    }
    SampleSettings s;
    EXPECT_EQ(s.count, 500000u);
    EXPECT_EQ(s.nearCount(), 470000u);  // 47/50
}

TEST(Sample, ValuesAreTheSpheresDistanceInsideTheBand) {
    const double r = 0.5;
    const SdfVolume v = sphereVolume(r, Vec3::Zero());
    SdfSampler sampler(v);
    SampleSettings s;
    s.count = 200000;
    const SdfSamples out = sampler.sample(s);
    const double voxel = v.info.voxelSize(), band = v.info.band();
    std::size_t inBand = 0;
    double worst = 0;
    for (const Vec4f& q : rows(out)) {
        const double d = sphereSdf(Vec3(q[0], q[1], q[2]), Vec3::Zero(), r);
        if (std::abs(d) < band - 2 * voxel) {
            ++inBand;
            worst = std::max(worst, std::abs(d - q[3]));
        } else if (std::abs(d) > band + 2 * voxel) {
            EXPECT_NEAR(std::abs(q[3]), band, 1e-5);  // clamped beyond the band
            EXPECT_EQ(q[3] > 0, d > 0);               // ... with the right sign
        }
    }
    EXPECT_GT(inBand, 150000u);
    // trilinear interpolation of exact distances: O(voxel^2 / r)
    EXPECT_LT(worst, 0.05 * voxel);
}

// --- the scheme's distributions ---------------------------------------------------

/// The truth, independently: points uniform on the sphere (normalized
/// Gaussians, not a mesh), perturbed with N(0, var) per axis (half with var1,
/// half with var2), and the spread of their distance to it.
double expectedSpread(double r, double var1, double var2, std::size_t n = 400000) {
    std::mt19937_64 rng(12345);
    std::normal_distribution<double> g(0.0, 1.0);
    double sum = 0, sum2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
        Vec3 p(g(rng), g(rng), g(rng));
        p *= r / p.norm();
        const double sd = std::sqrt(i % 2 ? var2 : var1);
        const double d = (p + sd * Vec3(g(rng), g(rng), g(rng))).norm() - r;
        sum += d;
        sum2 += d * d;
    }
    const double mean = sum / n;
    return std::sqrt(sum2 / n - mean * mean);
}

TEST(Sample, NearSurfaceSpreadFollowsTheVariances) {
    const double r = 0.5;
    const SdfVolume v = sphereVolume(r, Vec3::Zero());
    SdfSampler sampler(v);
    // Sampling error of a spread from 2e5 samples: ~0.2%; 1% is a clear margin
    // and still tells variance from std (sqrt(0.005) vs 0.005) by far.
    for (double var : {0.005, 0.0005, 0.02}) {
        SampleSettings s;
        s.count = 200000;
        s.nearFraction = 1.0;
        s.variance = s.variance2 = var;
        const double expected = expectedSpread(r, var, var);
        EXPECT_NEAR(distanceSpread(sampler.sample(s), Vec3::Zero(), r), expected, 0.01 * expected)
            << "variance " << var;
        // for a flat surface the spread would be sqrt(var); the sphere bends it a little
        EXPECT_NEAR(expected, std::sqrt(var), 0.05 * std::sqrt(var));
    }
    // Defaults: both perturbations, in equal numbers.
    SampleSettings s;
    s.count = 200000;
    s.nearFraction = 1.0;
    const double expected = expectedSpread(r, 0.005, 0.0005);
    EXPECT_NEAR(distanceSpread(sampler.sample(s), Vec3::Zero(), r), expected, 0.01 * expected);
}

TEST(Sample, UniformSamplesFillTheCube) {
    const double r = 0.5;
    const SdfVolume v = sphereVolume(r, Vec3::Zero());
    SdfSampler sampler(v);
    SampleSettings s;
    s.count = 200000;
    s.nearFraction = 0.0;
    const SdfSamples out = sampler.sample(s);
    const auto all = rows(out);
    ASSERT_EQ(all.size(), s.count);
    Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9), mean = Vec3::Zero(), m2 = Vec3::Zero();
    std::array<std::size_t, 8> octant{};
    for (const Vec4f& q : all) {
        const Vec3 x(q[0], q[1], q[2]);
        lo = lo.cwiseMin(x);
        hi = hi.cwiseMax(x);
        mean += x;
        m2 += x.cwiseProduct(x);
        ++octant[(x.x() > 0) + 2 * (x.y() > 0) + 4 * (x.z() > 0)];
    }
    mean /= double(all.size());
    m2 /= double(all.size());
    for (int a = 0; a < 3; ++a) {
        EXPECT_GE(lo[a], -1.0);
        EXPECT_LE(hi[a], 1.0);
        EXPECT_LT(lo[a], -0.999);
        EXPECT_GT(hi[a], 0.999);
        EXPECT_NEAR(mean[a], 0.0, 0.01);
        EXPECT_NEAR(m2[a], 1.0 / 3.0, 0.01);  // variance of U(-1,1)
    }
    for (std::size_t c : octant) EXPECT_NEAR(double(c) / all.size(), 0.125, 0.005);
    // The share inside the sphere is its share of the cube's volume.
    const double p = (4.0 / 3.0) * M_PI * r * r * r / 8.0;
    const double sigma = std::sqrt(p * (1 - p) / all.size());
    EXPECT_NEAR(double(out.negCount()) / all.size(), p, 5 * sigma);
}

TEST(Sample, SurfacePointsAreUniformByAreaNotByDensity) {
    // Two spheres of radius 0.2 and 0.4: 1/5 of the area on the small one.
    const Vec3 c1(-0.55, 0, 0), c2(0.35, 0, 0);
    SdfVolume v = sphereVolume(0.2, c1);
    SdfVolume big = sphereVolume(0.4, c2);
    openvdb::tools::csgUnion(*v.grid, *big.grid);
    SdfSampler sampler(v);
    EXPECT_NEAR(sampler.surfaceArea(), 4 * M_PI * (0.04 + 0.16), 0.01 * 4 * M_PI * 0.2);
    const PointCloud pts = sampler.surfacePoints(100000, 7);
    ASSERT_EQ(pts.size(), 100000u);
    std::size_t small = 0;
    double worst = 0;
    for (const Vec3& p : pts) {
        const double d1 = sphereSdf(p, c1, 0.2), d2 = sphereSdf(p, c2, 0.4);
        small += std::abs(d1) < std::abs(d2);
        worst = std::max(worst, std::min(std::abs(d1), std::abs(d2)));
    }
    EXPECT_LT(worst, 0.1 * v.info.voxelSize());  // on the surface (the mesh's chords)
    const double sigma = std::sqrt(0.2 * 0.8 / pts.size());
    EXPECT_NEAR(double(small) / pts.size(), 0.2, 5 * sigma);
    // Within one sphere, uniform over directions: mean position is its centre.
    Vec3 mean = Vec3::Zero();
    std::size_t n = 0;
    for (const Vec3& p : pts)
        if (std::abs(sphereSdf(p, c2, 0.4)) < 0.01) mean += p, ++n;
    mean /= double(n);
    EXPECT_LT((mean - c2).norm(), 0.01);
}

// --- determinism ------------------------------------------------------------------------

TEST(Sample, SameSeedSameSamplesWhateverTheThreadCount) {
    const SdfVolume v = sphereVolume(0.5, Vec3(0.1, 0, 0));
    SdfSampler sampler(v);
    SampleSettings s;
    s.count = 60001;
    s.seed = 42;
    SdfSamples one, many;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = sampler.sample(s);
    }
    many = sampler.sample(s);
    EXPECT_EQ(one.pos, many.pos);
    EXPECT_EQ(one.neg, many.neg);
    s.seed = 43;
    const SdfSamples other = sampler.sample(s);
    EXPECT_NE(other.pos, many.pos);
    EXPECT_EQ(other.posCount() + other.negCount(), s.count);
    EXPECT_EQ(sampler.surfacePoints(1000, 1), sampler.surfacePoints(1000, 1));
    EXPECT_NE(sampler.surfacePoints(1000, 1), sampler.surfacePoints(1000, 2));
}

// --- rotations --------------------------------------------------------------------------

TEST(Sample, RotatedCopiesRotatedBackMatchTheUnrotatedVolume) {
    const Vec3 c(0.3, 0.1, -0.05);
    const double r = 0.35;
    const SdfVolume v = sphereVolume(r, c);
    SdfSampler sampler(v);
    SampleSettings s;
    s.count = 50000;
    const int K = 8;
    // copy 0 of K is the unrotated sample
    EXPECT_EQ(sampler.sample(s, 0, K).pos, sampler.sample(s).pos);
    for (int j : {1, 3, 6}) {
        const Eigen::Matrix3d R = copyRotation(j, K);
        const Vec3 rc = R * c;
        const SdfSamples out = sampler.sample(s, j, K);
        EXPECT_EQ(out.posCount() + out.negCount(), s.count);
        double worstBack = 0, worstAnalytic = 0, meanNear = 0;
        std::size_t near = 0;
        for (const Vec4f& q : rows(out)) {
            const Vec3 x(q[0], q[1], q[2]);
            // rotated back into the volume's frame, the volume gives the same value
            worstBack = std::max(worstBack, std::abs(sampler.value(R.transpose() * x) - q[3]));
            const double d = sphereSdf(x, rc, r);  // the rotated sphere, analytically
            if (std::abs(d) < v.info.band() - 2 * v.info.voxelSize()) {
                worstAnalytic = std::max(worstAnalytic, std::abs(d - q[3]));
                meanNear += d;
                ++near;
            }
        }
        EXPECT_LT(worstBack, 2e-5) << "copy " << j;  // float rounding of the stored x
        EXPECT_LT(worstAnalytic, 0.05 * v.info.voxelSize()) << "copy " << j;
        EXPECT_GT(near, s.count / 2);
        EXPECT_NEAR(meanNear / near, 0.0, 0.01);  // samples surround the rotated sphere
    }
    EXPECT_THROW(copyRotation(8, 8), ValueError);
    EXPECT_THROW(copyRotation(0, 0), ValueError);
    const Eigen::Matrix3d R = copyRotation(1, 4);  // pi/2 about z
    EXPECT_NEAR((R * Vec3(1, 0, 0) - Vec3(0, 1, 0)).norm(), 0.0, 1e-15);
}

TEST(Sample, RotatedPathNames) {
    EXPECT_EQ(rotatedPath("d/plant.npz", 0, 1), "d/plant.npz");
    EXPECT_EQ(rotatedPath("d/plant.npz", 3, 32), "d/plant_rot03.npz");
    EXPECT_EQ(rotatedPath("plant.ply", 31, 32), "plant_rot31.ply");
    EXPECT_EQ(rotatedPath("p.npz", 7, 1000), "p_rot007.npz");
    EXPECT_THROW(rotatedPath("p.npz", 1, 1), ValueError);
}

// --- files -------------------------------------------------------------------------------

TEST(Sample, WritesSamplesNormalizationAndSurfaceForEveryCopy) {
    const SdfVolume v = sphereVolume(0.5, Vec3::Zero());
    SdfSampler sampler(v);
    ScratchDir dir;
    SampleSettings s;
    s.count = 20000;
    s.surfaceCount = 500;
    writeSampleFiles(sampler, s, {dir.file("a.npz"), dir.file("a_norm.npz"), dir.file("a.ply")}, 4);
    EXPECT_EQ(listDir(dir.path()).size(), 12u);  // 4 copies x 3 files, no temporaries
    for (int j = 0; j < 4; ++j) {
        const std::string nn = "_rot0" + std::to_string(j);
        EXPECT_TRUE(fileExists(dir.file("a" + nn + ".npz")));
        EXPECT_TRUE(fileExists(dir.file("a" + nn + ".ply")));
        const auto norm = python("normalization_summary.py", dir.file("a_norm" + nn + ".npz"));
        EXPECT_EQ(norm["offset"]["shape"], nlohmann::json({3}));
        EXPECT_EQ(norm["scale"]["shape"], nlohmann::json({1}));
        EXPECT_EQ(norm["offset"]["values"], nlohmann::json({0.5, -0.25, 2.0}));
        EXPECT_EQ(norm["scale"]["values"][0].get<double>(), 0.125);
        EXPECT_EQ(norm["keys"].size(), j == 0 ? 2u : 3u);  // rotated copies carry "rotation"
        const PointCloud surface = readCloud(dir.file("a" + nn + ".ply"));
        ASSERT_EQ(surface.size(), 500u);
        // each copy draws its own points (more information for training), rotated,
        // in the cloud's frame: x = n / scale - offset (DeepSDF's SurfaceSamples)
        const PointCloud expected = sampler.surfacePoints(500, 0, j, 4);
        for (std::size_t k : {std::size_t(0), std::size_t(499)})
            EXPECT_NEAR((surface[k] - (expected[k] / v.info.scale - v.info.offset)).norm(), 0.0, 1e-5);
    }
    const auto sum = python("samples_summary.py",
                            dir.file("a_rot01.npz") + " --sphere 0.5 0 0 0 --band 0.1");
    EXPECT_EQ(sum["keys"], nlohmann::json({"neg", "pos"}));
    EXPECT_EQ(sum["pos"]["dtype"], "float32");
    EXPECT_EQ(sum["neg"]["dtype"], "float32");
    EXPECT_EQ(sum["pos"]["shape"][1], 4);
    EXPECT_EQ(sum["count"], 20000);
    EXPECT_TRUE(sum["pos_all_positive"].get<bool>());
    EXPECT_TRUE(sum["neg_all_nonpositive"].get<bool>());
    EXPECT_LT(sum["max_error"].get<double>(), 0.05 * v.info.voxelSize());
}

TEST(Sample, FailuresLeaveNoFileBehind) {
    const SdfVolume v = sphereVolume(0.5, Vec3::Zero());
    SdfSampler sampler(v);
    ScratchDir dir;
    SampleSettings s;
    s.count = 1000;
    // the second target's directory does not exist: checked before any work
    EXPECT_THROW(writeSampleFiles(sampler, s, {dir.file("a.npz"), dir.file("no/such/n.npz"), ""}),
                 IoError);
    EXPECT_TRUE(listDir(dir.path()).empty());
    s.count = 0;
    EXPECT_THROW(writeSampleFiles(sampler, s, {dir.file("a.npz"), "", ""}), ValueError);
    EXPECT_TRUE(listDir(dir.path()).empty());
}

TEST(Sample, BadSettingsAndVolumesThrow) {
    const SdfVolume v = sphereVolume(0.5, Vec3::Zero());
    SdfSampler sampler(v);
    auto with = [](auto f) { SampleSettings s; f(s); return s; };
    EXPECT_THROW(sampler.sample(with([](SampleSettings& s) { s.count = 0; })), ValueError);
    EXPECT_THROW(sampler.sample(with([](SampleSettings& s) { s.count = kMaxSampleCount + 1; })), ValueError);
    EXPECT_THROW(sampler.sample(with([](SampleSettings& s) { s.nearFraction = 1.5; })), ValueError);
    EXPECT_THROW(sampler.sample(with([](SampleSettings& s) { s.variance = -1; })), ValueError);
    EXPECT_THROW(sampler.sample(with([](SampleSettings& s) { s.variance2 = NAN; })), ValueError);
    EXPECT_THROW(sampler.sample(SampleSettings{}, 2, 2), ValueError);
    SdfVolume none;
    EXPECT_THROW(SdfSampler{none}, InputError);
    SdfVolume flat;  // all outside: no zero level set
    flat.grid = openvdb::FloatGrid::create(0.1f);
    flat.grid->setName("sdf");
    flat.info.settings.volume.band = 0.1;
    EXPECT_THROW(SdfSampler{flat}, InputError);
}

// --- speed (reported; the acceptance number is for the Corn50 volume below) ------------

// --- against f(x) of eq. (1), evaluated directly (no grid) ------------------------------

namespace {

/// Points on the unit sphere (a Fibonacci spiral: no RNG, no clumps).
PointCloud unitSphereCloud(int n) {
    PointCloud pts;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, rho = std::sqrt(1.0 - z * z);
        pts.emplace_back(rho * std::cos(golden * i), rho * std::sin(golden * i), z);
    }
    return pts;
}

struct Agreement {
    double all = 0;         ///< share of near samples within one voxel of clamped f
    double continuous = 0;  ///< the same among samples where vis(x) has no jump
    double jumps = 0;       ///< share of samples with a sign jump in their voxel
};

/// Near-surface samples against f(x) (the volume holds +-band beyond the
/// band; the sampler gives f there from the surface points). Where vis(x) changes between the 8 voxel centres
/// around x, f jumps by 2 dist(x) and no interpolation of voxel values can
/// follow it: `continuous` leaves those out, `all` does not.
Agreement agreement(const PointCloud& cloud, const ConvertSettings& settings, std::size_t checked) {
    const CloudSdf sdf(cloud, settings.sdf);
    const SdfVolume volume = buildVolume(sdf, settings.volume);
    SdfSampler sampler(volume);
    SampleSettings s;
    s.count = 2 * checked;
    s.nearFraction = 1.0;  // only near-surface samples
    const SdfSamples out = sampler.sample(s);
    const auto all = rows(out);
    const double voxel = volume.info.voxelSize();
    const openvdb::math::Transform& xf = volume.grid->transform();
    std::size_t good = 0, n = 0, smooth = 0, smoothGood = 0;
    int hint = 0;
    for (std::size_t i = 0; i < all.size(); i += 2, ++n) {  // every other: half the work
        const Vec3 x(all[i][0], all[i][1], all[i][2]);
        const int sign = sdf.sign(x, &hint);
        // beyond the band the samples carry the true f (SdfSampler), not +-band
        const double f = sign * sdf.distance(x) - settings.sdf.eps;
        const bool ok = std::abs(f - all[i][3]) <= voxel;
        good += ok;
        const openvdb::Vec3d q = xf.worldToIndex(openvdb::Vec3d(x.x(), x.y(), x.z()));
        bool jump = false;
        for (int c = 0; c < 8 && !jump; ++c) {
            const openvdb::Vec3d w = xf.indexToWorld(openvdb::Vec3d(
                std::floor(q[0]) + (c & 1), std::floor(q[1]) + (c >> 1 & 1), std::floor(q[2]) + (c >> 2)));
            jump = sdf.sign(Vec3(w[0], w[1], w[2]), &hint) != sign;
        }
        if (!jump) ++smooth, smoothGood += ok;
    }
    return {double(good) / n, double(smoothGood) / smooth, 1.0 - double(smooth) / n};
}

}  // namespace

TEST(SampleEndToEnd, AgreesWithDirectEvaluationOnTheUnitSphere) {
    // 30000 points: spacing 0.02, so the balls of radius eps = 0.02 close the surface
    const PointCloud cloud = unitSphereCloud(30000);
    for (DistanceMode mode : {DistanceMode::Point, DistanceMode::Plane}) {
        ConvertSettings settings;
        settings.volume.resolution = 128;
        settings.sdf.distance = mode;
        const Agreement a = agreement(cloud, settings, 20000);
        const char* name = mode == DistanceMode::Point ? "point" : "plane";
        std::printf("[ result ] unit sphere, 128^3, %s distance: %.4f of near samples within one "
                    "voxel of f; %.4f where vis has no jump; %.4f have a jump\n",
                    name, a.all, a.continuous, a.jumps);
        // Measured (session 2): point 0.998, plane 1.000; continuous 1.000.
        // (Session 1 measured 0.94-0.95: the old outlier-filter default cut
        // holes in this clean sphere through which interior voxels saw out.)
        EXPECT_GE(a.all, 0.99) << name;
        EXPECT_GE(a.continuous, 0.99) << name;
    }
}

TEST(SampleEndToEnd, AgreesWithDirectEvaluationOnCorn50) {
    CLOUDSDF_REQUIRE_SHARED(path, "corn50/10.ply");
    ConvertSettings settings;  // the paper's settings: 256^3, eps 0.02, 50 views
    const Agreement a = agreement(readCloud(path), settings, 20000);
    std::printf("[ result ] corn50/10, 256^3: %.4f of near samples within one voxel of f; "
                "%.4f where vis has no jump; %.4f have a jump\n", a.all, a.continuous, a.jumps);
    EXPECT_GE(a.all, 0.99);
}

// --- the command line ---------------------------------------------------------------------

namespace {

/// A small cloudsdf volume of the unit sphere, made once with `convert`.
const std::string& sphereVdb() {
    static ScratchDir dir;
    static std::string path;
    if (path.empty()) {
        writeCloudPly(dir.file("sphere.ply"), unitSphereCloud(20000));  // spacing 0.025 < 2 eps
        RunResult r = runCli("convert " + dir.file("sphere.ply") + " -o " + dir.file("sphere.vdb") +
                             " --resolution 64 -q");
        EXPECT_EQ(r.exitCode, 0) << r.err;
        path = dir.file("sphere.vdb");
    }
    return path;
}

int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(SampleCli, WritesWhatNumpyAndDeepSdfExpect) {
    ScratchDir dir;
    RunResult r = runCli("sample " + sphereVdb() + " -o " + dir.file("s.npz") +
                         " --count 30000 --normalization " + dir.file("n.npz") + " --surface " +
                         dir.file("s.ply") + " --surface-count 1000");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(r.err, "");  // phase reports go to a terminal only
    const auto s = python("samples_summary.py", dir.file("s.npz"));
    EXPECT_EQ(s["keys"], nlohmann::json({"neg", "pos"}));
    EXPECT_EQ(s["pos"]["dtype"], "float32");
    EXPECT_EQ(s["neg"]["dtype"], "float32");
    EXPECT_EQ(s["pos"]["shape"][1], 4);
    EXPECT_EQ(s["neg"]["shape"][1], 4);
    EXPECT_EQ(s["count"], 30000);
    EXPECT_TRUE(s["pos_all_positive"].get<bool>());
    EXPECT_TRUE(s["neg_all_nonpositive"].get<bool>());
    EXPECT_GT(s["neg"]["shape"][0].get<int>(), 1000);  // a closed sphere has an inside
    const auto n = python("normalization_summary.py", dir.file("n.npz"));
    EXPECT_EQ(n["keys"], nlohmann::json({"offset", "scale"}));
    EXPECT_EQ(n["offset"]["shape"], nlohmann::json({3}));
    EXPECT_EQ(n["scale"]["shape"], nlohmann::json({1}));
    EXPECT_EQ(readCloud(dir.file("s.ply")).size(), 1000u);
    // on the zero level set of the eps-inflated unit sphere, in the cloud's units
    // (here about the normalized ones: the cloud is the unit sphere; the
    // exact sheet depends on the sign test near the surface; never outside 1 + eps)
    for (const Vec3& p : readCloud(dir.file("s.ply"))) {
        ASSERT_LT(p.norm(), 1.02 + 0.0313);
        ASSERT_GT(p.norm(), 0.7);
    }
}

TEST(SampleCli, SameSeedSameBytesDifferentSeedDifferentSamples) {
    ScratchDir dir;
    for (const char* name : {"a", "b"})
        ASSERT_EQ(runCli("sample " + sphereVdb() + " -q --count 20000 --seed 5 -o " + dir.file(name) +
                         ".npz").exitCode, 0);
    ASSERT_EQ(runCli("sample " + sphereVdb() + " -q --count 20000 --seed 6 --threads 1 -o " +
                     dir.file("c.npz")).exitCode, 0);
    ASSERT_EQ(runCli("sample " + sphereVdb() + " -q --count 20000 --seed 5 --threads 1 -o " +
                     dir.file("d.npz")).exitCode, 0);
    EXPECT_EQ(readText(dir.file("a.npz")), readText(dir.file("b.npz")));
    EXPECT_EQ(readText(dir.file("a.npz")), readText(dir.file("d.npz")));  // 1 thread or all
    EXPECT_NE(readText(dir.file("a.npz")), readText(dir.file("c.npz")));
    const auto cmp = python("samples_summary.py", dir.file("a.npz") + " --compare " + dir.file("c.npz"));
    EXPECT_FALSE(cmp["equal"].get<bool>());
    EXPECT_EQ(cmp["count"], 20000);
}

TEST(SampleCli, RotationsWriteNumberedCopies) {
    ScratchDir dir;
    RunResult r = runCli("sample " + sphereVdb() + " -q --count 5000 --rotations 3 -o " +
                         dir.file("p.npz") + " --normalization " + dir.file("p_norm.npz") +
                         " --surface " + dir.file("p.ply") + " --surface-count 100");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const char* nn : {"00", "01", "02"}) {
        EXPECT_TRUE(fileExists(dir.file(std::string("p_rot") + nn + ".npz")));
        EXPECT_TRUE(fileExists(dir.file(std::string("p_rot") + nn + ".ply")));
        EXPECT_TRUE(fileExists(dir.file(std::string("p_norm_rot") + nn + ".npz")));
    }
    EXPECT_EQ(listDir(dir.path()).size(), 9u);
    const auto n1 = python("normalization_summary.py", dir.file("p_norm_rot01.npz"));
    EXPECT_EQ(n1["rotation"]["shape"], nlohmann::json({3, 3}));
    EXPECT_NEAR(n1["rotation"]["values"][0].get<double>(), std::cos(2 * M_PI / 3), 1e-12);
}

TEST(SampleCli, BadInputOneErrorLineAndNothingWritten) {
    ScratchDir dir;
    // a .vdb that is not ours: a level set named "sdf" without cloudsdf metadata
    {
        auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(0.5f, openvdb::Vec3f(0), 0.05f);
        g->setName("sdf");
        openvdb::io::File(dir.file("foreign.vdb")).write({g});
        auto d = openvdb::FloatGrid::create(0.0f);
        d->setName("density");
        openvdb::io::File(dir.file("nosdf.vdb")).write({d});
        writeText(dir.file("text.vdb"), "this is not a vdb file\n");
    }
    const std::string out = dir.file("out") + "/o.npz";  // the directory exists, empty
    std::filesystem::create_directory(dir.file("out"));
    writeText(dir.file("file"), "x");
    const std::vector<std::string> bad{
        "sample " + dir.file("foreign.vdb") + " -o " + out,
        "sample " + dir.file("nosdf.vdb") + " -o " + out,
        "sample " + dir.file("text.vdb") + " -o " + out,
        "sample " + dir.file("missing.vdb") + " -o " + out,
        "sample " + sphereVdb() + " --count 0 -o " + out,
        "sample " + sphereVdb() + " --count 2000000000 -o " + out,
        "sample " + sphereVdb() + " --variance -1 -o " + out,
        "sample " + sphereVdb() + " -o " + dir.file("file") + "/o.npz",           // under a file
        "sample " + sphereVdb() + " -o " + dir.file("no/such/dir") + "/o.npz",    // missing dir
        "sample " + sphereVdb() + " -o " + out + " --surface " + dir.file("no/s.ply"),
    };
    for (const std::string& args : bad) {
        RunResult r = runCli(args + " -q");
        EXPECT_NE(r.exitCode, 0) << args;
        EXPECT_EQ(lines(r.err), 1) << args << "\n" << r.err;
        EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << args << "\n" << r.err;
        EXPECT_TRUE(listDir(dir.file("out")).empty()) << args;
    }
}

// --- beyond the band, and the frame of SurfaceSamples (issue 14) -------------------

namespace {

/// The unit-sphere cloud at radius 12.5 around (40, -7, 3): cloud units far from normalized.
PointCloud offsetSphereCloud(int n) {
    PointCloud cloud = unitSphereCloud(n);
    for (Vec3& p : cloud) p = 12.5 * p + Vec3(40.0, -7.0, 3.0);
    return cloud;
}

SdfVolume sphereCloudVolume(const PointCloud& cloud, int resolution = 64) {
    ConvertSettings s;
    s.volume.resolution = resolution;
    s.sdf.visibility.views = 20;
    SdfVolume v = convertCloud(cloud, s);
    v.surfacePoints = storedPoints(v.surfacePoints, v.info.voxelSize());  // as a file keeps them
    return v;
}

}  // namespace

TEST(SampleEndToEnd, SamplesBeyondTheBandCarryTheirTrueDistance) {
    const SdfVolume v = sphereCloudVolume(offsetSphereCloud(20000));
    const SdfSampler sampler(v);
    SampleSettings s;
    s.count = 6000;
    s.nearFraction = 0.0;  // uniform in the cube: most lie beyond the band
    const auto all = rows(sampler.sample(s));
    const double band = v.info.band(), eps = v.info.eps();
    std::size_t atBand = 0, beyond = 0;
    double worstNearest = 0, worstAnalytic = 0;
    for (const Vec4f& q : all) {
        const Vec3 x(q[0], q[1], q[2]);
        if (std::abs(q[3]) == float(band)) ++atBand;
        if (std::abs(q[3]) <= band + 1e-6) continue;
        ++beyond;
        double d2 = 1e300;  // brute force over P_s
        for (const Vec3& p : v.surfacePoints) d2 = std::min(d2, (p - x).squaredNorm());
        const double d = std::sqrt(d2), f = q[3] > 0 ? d - eps : -d - eps;
        worstNearest = std::max(worstNearest, std::abs(f - q[3]));
        // the sphere's own: |x| - 1 - eps (the points lie on it; spacing ~0.025)
        worstAnalytic = std::max(worstAnalytic, std::abs(x.norm() - 1.0 - eps - q[3]));
    }
    std::printf("[ result ] %zu uniform samples: %zu beyond the band, %zu exactly at +-band; "
                "|f - (dist to P_s -+ eps)| max %.2g, |f - analytic| max %.4f\n",
                all.size(), beyond, atBand, worstNearest, worstAnalytic);
    EXPECT_GT(beyond, all.size() * 2 / 5);  // the cube outside the sphere and its band: ~46%
    EXPECT_LT(atBand, all.size() / 200);  // was 7.7% of DeepSDF's mix in the issue, all beyond
    EXPECT_LT(worstNearest, 1e-6);
    EXPECT_LT(worstAnalytic, 0.03);
    // the same bytes whatever the thread count
    SampleSettings t;
    t.count = 30000;
    t.seed = 9;
    SdfSamples one;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = sampler.sample(t);
    }
    const SdfSamples many = sampler.sample(t);
    EXPECT_EQ(one.pos, many.pos);
    EXPECT_EQ(one.neg, many.neg);
    // value() is what sample() gives
    const Vec3 corner(0.9, 0.9, 0.9);
    EXPECT_NEAR(sampler.value(corner), corner.norm() - 1.0 - eps, 0.03);
}

// sample() draws a block of samples, then looks their values up in space
// order and puts each back in its place: every row must carry the value at
// its own point, across blocks (more than 524,288 samples), in a rotated copy,
// for any thread count.
TEST(SampleEndToEnd, EveryRowCarriesTheValueAtItsOwnPointAcrossBlocks) {
    const SdfVolume v = sphereCloudVolume(offsetSphereCloud(20000));
    const SdfSampler sampler(v);
    SampleSettings s;
    s.count = 1100003;  // three blocks, the last partial, an odd count
    s.nearFraction = 0.5;
    s.seed = 3;
    const Eigen::Matrix3d Rinv = copyRotation(1, 3).transpose();
    const SdfSamples many = sampler.sample(s, 1, 3);
    ASSERT_EQ(many.posCount() + many.negCount(), s.count);
    const auto all = rows(many);
    // the stored point is x rounded to float: its value differs from the
    // row's by at most that rounding times the slope (1), a wrong row's by
    // about the distance between two random samples
    double worst = 0;
    std::size_t beyond = 0, checked = 0;
    for (std::size_t i = 0; i < all.size(); i += 37) {
        const Vec3 x(all[i][0], all[i][1], all[i][2]);
        worst = std::max(worst, std::abs(sampler.value(Rinv * x) - all[i][3]));
        beyond += std::abs(all[i][3]) > v.info.band();
        ++checked;
    }
    std::printf("[ result ] %zu of %zu rows checked (%zu beyond the band): |row - value(x)| max %.2g\n",
                checked, all.size(), beyond, worst);
    EXPECT_GT(beyond, checked / 6);  // 23%: half the samples uniform in the cube
    EXPECT_LT(worst, 1e-5);
    SdfSamples one;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = sampler.sample(s, 1, 3);
    }
    EXPECT_EQ(one.pos, many.pos);
    EXPECT_EQ(one.neg, many.neg);
}

TEST(SampleEndToEnd, SurfaceSamplesAreInTheCloudsFrameAsDeepSdfsEvaluateExpects) {
    ScratchDir dir;
    const PointCloud cloud = offsetSphereCloud(20000);
    const SdfVolume v = sphereCloudVolume(cloud);
    const SdfSampler sampler(v);
    SampleSettings s;
    s.count = 1000;
    s.surfaceCount = 2000;
    const int K = 4;
    writeSampleFiles(sampler, s, {"", "", dir.file("s.ply")}, K);
    for (int j = 0; j < K; ++j) {
        const PointCloud points = readCloud(rotatedPath(dir.file("s.ply"), j, K));
        ASSERT_EQ(points.size(), 2000u);
        const Eigen::Matrix3d R = copyRotation(j, K);
        double worstRadius = 0, worstLevel = 0;
        for (const Vec3& x : points) {
            // the cloud's sphere (radius 12.5 + eps in cloud units around its centre),
            // rotated about that centre for copy j
            worstRadius = std::max(worstRadius, std::abs((x - Vec3(40, -7, 3)).norm() - 12.5 * (1 + v.info.eps())));
            // DeepSDF's evaluate.py: normalized = (x + offset) * scale, here of copy j
            const Vec3 n = (x + v.info.offset) * v.info.scale;
            worstLevel = std::max(worstLevel, std::abs(sampler.value(R.transpose() * n)));
        }
        EXPECT_LT(worstRadius, 12.5 * 0.03) << "copy " << j;
        EXPECT_LT(worstLevel, 0.1 * v.info.voxelSize()) << "copy " << j;  // on the zero level set
    }
}
