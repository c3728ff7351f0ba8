// Stage 1: statistical outlier removal. A sphere with far outliers has a
// known answer (the outliers go, the sphere stays); then order, precision,
// the small-cloud rule, bad settings, and the real Corn50 plant.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/filter.h>
#include <cloudsdf/io.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <time.h>

using namespace cloudsdf;

namespace {

/// `n` points uniformly on the unit sphere, then `outliers` points at
/// distance 3..6 from the centre (far beyond any neighbour distance on the
/// sphere, about 0.05 here), interleaved so that order matters.
PointCloud sphereWithOutliers(size_t n, size_t outliers, unsigned seed = 7) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> gauss;
    std::uniform_real_distribution<double> radius(3.0, 6.0);
    PointCloud points;
    const size_t every = outliers ? n / outliers : n + 1;
    for (size_t i = 0; i < n; ++i) {
        Vec3 p(gauss(rng), gauss(rng), gauss(rng));
        // 1/3 + 1e-12 etc.: doubles a float copy would not reproduce.
        points.push_back(p.normalized() * (1.0 + 1e-12 * double(i % 7)));
        if (outliers && i % every == every - 1 && points.size() < n + outliers) {
            Vec3 q(gauss(rng), gauss(rng), gauss(rng));
            points.push_back(q.normalized() * radius(rng));
        }
    }
    return points;
}

double threadCpuMs() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return 1e3 * double(t.tv_sec) + 1e-6 * double(t.tv_nsec);
}

/// True if `sub` is `full` with some points left out, order and values kept.
bool isOrderedSubset(const PointCloud& sub, const PointCloud& full) {
    size_t j = 0;
    for (const Vec3& p : sub) {
        while (j < full.size() && full[j] != p) ++j;
        if (j == full.size()) return false;
        ++j;
    }
    return true;
}

}  // namespace

TEST(OutlierFilter, RemovesFarOutliersKeepsSphere) {
    const PointCloud points = sphereWithOutliers(5000, 50);
    ASSERT_EQ(points.size(), 5050u);
    const PointCloud kept = removeStatisticalOutliers(points);
    size_t sphere = 0, far = 0;
    for (const Vec3& p : kept) (p.norm() < 1.5 ? sphere : far)++;
    EXPECT_EQ(far, 0u);
    EXPECT_GE(sphere, 4750u);  // >= 95% of the sphere
    EXPECT_TRUE(isOrderedSubset(kept, points));  // order, and the original doubles
}

TEST(OutlierFilter, DefaultsKeepAnOutlierFreeCloudWhole) {
    // The statistic measures spread, not outliers: with none present, a
    // one-sigma threshold still cuts the upper tail (12-16% of any clean
    // cloud, measured in docs/parameters.md), which punches holes through
    // which hidden points look visible. The defaults must not.
    const PointCloud points = sphereWithOutliers(20000, 0);
    const size_t kept = removeStatisticalOutliers(points).size();
    EXPECT_GE(kept, 19800u);  // < 1% removed
    EXPECT_LT(removeStatisticalOutliers(points, {50, 1.0}).size(), 18500u);  // the old default: > 7.5%
}

TEST(OutlierFilter, ParallelStatisticEqualsPclsClass) {
    using Impl = OutlierFilterSettings::Implementation;
    for (const auto& [n, outliers] : {std::pair<size_t, size_t>{20000, 0}, {20000, 200}, {3000, 30}}) {
        const PointCloud points = sphereWithOutliers(n, outliers, unsigned(n + outliers));
        for (const OutlierFilterSettings base : {OutlierFilterSettings{}, OutlierFilterSettings{50, 1.0}}) {
            OutlierFilterSettings pcl = base, ours = base;
            pcl.implementation = Impl::PclClass;
            ours.implementation = Impl::Parallel;
            const PointCloud a = removeStatisticalOutliers(points, pcl);
            EXPECT_EQ(removeStatisticalOutliers(points, ours), a) << n << " points, " << outliers << " outliers";
            EXPECT_LT(a.size(), points.size());  // the comparison must have something to agree on
        }
    }
}

TEST(OutlierFilter, SettingsAreUsed) {
    // No outliers: they would inflate the spread so that even 0.2 sigma keeps
    // the whole sphere. Random sampling leaves some points more isolated.
    const PointCloud points = sphereWithOutliers(2000, 0);
    const size_t loose = removeStatisticalOutliers(points, {20, 3.0}).size();
    const size_t tight = removeStatisticalOutliers(points, {20, 0.2}).size();
    EXPECT_LE(loose, 2000u);
    EXPECT_LT(tight, loose);
}

TEST(OutlierFilter, TinyCloudsUnchanged) {
    PointCloud points = sphereWithOutliers(9, 0);
    points.push_back({100, 100, 100});  // an obvious outlier, but 10 points only
    EXPECT_EQ(removeStatisticalOutliers(points), points);
    EXPECT_EQ(removeStatisticalOutliers({}), PointCloud{});
    EXPECT_EQ(removeStatisticalOutliers({{1, 2, 3}}, {1, 1.0}), (PointCloud{{1, 2, 3}}));
}

TEST(OutlierFilter, BadSettingsThrow) {
    const PointCloud points = sphereWithOutliers(100, 0);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (const OutlierFilterSettings& s : {OutlierFilterSettings{0, 1.0}, OutlierFilterSettings{-3, 1.0},
                                           OutlierFilterSettings{50, 0.0}, OutlierFilterSettings{50, -1.0},
                                           OutlierFilterSettings{50, nan}})
        EXPECT_THROW(removeStatisticalOutliers(points, s), ValueError);
    // Bad settings are refused even when the cloud is too small to filter.
    EXPECT_THROW(removeStatisticalOutliers({}, {0, 1.0}), ValueError);
}

TEST(OutlierFilter, NonFinitePointThrows) {
    PointCloud points = sphereWithOutliers(100, 0);
    points[17].x() = std::numeric_limits<double>::quiet_NaN();
    try {
        removeStatisticalOutliers(points);
        ADD_FAILURE() << "no exception";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("point 17"), std::string::npos) << e.what();
    }
}

TEST(OutlierFilter, Corn50) {
    CLOUDSDF_REQUIRE_SHARED(path, "corn50/10.ply");
    const PointCloud points = readCloud(path);
    // Wall time, and CPU time too: on a shared machine only the latter is
    // stable (PCL's filter runs on one thread).
    const auto start = std::chrono::steady_clock::now();
    const double cpuStart = threadCpuMs();
    const PointCloud kept = removeStatisticalOutliers(points);
    const double cpu = threadCpuMs() - cpuStart;
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ info     ] corn50/10.ply: filter (10, 3.0) kept %zu of %zu, removed %zu, "
                "in %.1f ms wall, %.1f ms cpu\n",
                kept.size(), points.size(), points.size() - kept.size(), ms, cpu);
    EXPECT_TRUE(isOrderedSubset(kept, points));
    // A real scan loses some points, never many (1.7% measured).
    EXPECT_GT(kept.size(), points.size() * 95 / 100);
    EXPECT_LT(kept.size(), points.size());
    EXPECT_EQ(removeStatisticalOutliers(points), kept);  // deterministic
    OutlierFilterSettings pcl;
    pcl.implementation = OutlierFilterSettings::Implementation::PclClass;
    EXPECT_EQ(removeStatisticalOutliers(points, pcl), kept);  // PCL's own class agrees
}
