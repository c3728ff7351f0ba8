// Hidden point removal and the visibility sign (METHOD.md, 4-7).
#include "random_clouds.h"
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/views.h>
#include <cloudsdf/visibility.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {

PointCloud torusCloud(int n, double R, double r) {
    PointCloud pts;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 2 * M_PI), w(0, 1);
    while (int(pts.size()) < n) {
        const double a = u(rng), b = u(rng);
        // rejection by the area element (R + r cos b) for uniform density
        if (w(rng) * (R + r) > R + r * std::cos(b)) continue;
        pts.emplace_back((R + r * std::cos(b)) * std::cos(a), (R + r * std::cos(b)) * std::sin(a),
                         r * std::sin(b));
    }
    return pts;
}

PointCloud randomInBox(int n, double half, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-half, half);
    PointCloud pts(n);
    for (auto& p : pts) p = Vec3(u(rng), u(rng), u(rng));
    return pts;
}

}  // namespace

TEST(FibonacciSphere, PointsLieOnTheSphereAndSpreadEvenly) {
    const PointCloud v = fibonacciSphere(50, 2.0);
    ASSERT_EQ(v.size(), 50u);
    Vec3 mean = Vec3::Zero();
    for (const Vec3& p : v) {
        EXPECT_NEAR(p.norm(), 2.0, 1e-12);
        mean += p / 50.0;
    }
    EXPECT_LT(mean.norm(), 0.05);  // balanced around the origin
    EXPECT_THROW(fibonacciSphere(0), ValueError);
}

TEST(ViewHull, FastSignTestAgreesWithEveryFacetOnRandomPoints) {
    const PointCloud clouds[] = {fibonacciSphere(2000, 1.0), torusCloud(3000, 0.7, 0.3)};
    const PointCloud queries = randomInBox(20000, std::sqrt(3.0), 11);
    for (const PointCloud& cloud : clouds) {
        for (const Vec3& c : fibonacciSphere(12, 2.0)) {
            const double far = c.norm() + 1.75;
            for (double gamma : {0.5, 1.0, 2.0}) {
                ViewHull hull(cloud, c, far * std::pow(10.0, gamma));
                ASSERT_FALSE(hull.flat());
                int hidden = 0;
                for (const Vec3& x : queries) {
                    const bool fast = hull.sees(x);
                    ASSERT_EQ(fast, hull.seesBruteForce(x)) << "view " << c.transpose() << " gamma " << gamma
                                                            << " x " << x.transpose();
                    hidden += !fast;
                }
                EXPECT_GT(hidden, 100);  // the test must see both answers
            }
        }
    }
}

TEST(ViewHull, AFacetHintChangesNoAnswer) {
    // Random samples (with and without noise) and queries both coherent (a
    // row of voxels through the shape, as the volume asks them) and
    // scattered; the hint starts empty, stale from another hull, or wild.
    const PointCloud clouds[] = {randomSphere(5000, 0, 21), randomSphere(5000, 0.01, 22),
                                 randomTorus(6000, 0.7, 0.3, 23)};
    PointCloud rows;
    for (int j = 0; j < 40; ++j)
        for (int i = 0; i < 40; ++i)
            for (int k = 0; k < 64; ++k) rows.emplace_back(-1.0 + i / 20.0, -1.0 + j / 20.0, -1.2 + k / 26.0);
    const PointCloud scattered = randomInBox(20000, 1.3, 12);
    for (const PointCloud& cloud : clouds) {
        const ViewHull other(cloud, Vec3(0, 0, -2), 20.0);
        for (const Vec3& c : fibonacciSphere(6, 2.0)) {
            const ViewHull hull(cloud, c, 20.0 * (c.norm() + 1.4));
            ASSERT_FALSE(hull.flat());
            for (const PointCloud* queries : {static_cast<const PointCloud*>(&rows), &scattered})
                for (std::uint32_t start : {~0u, 0u, 7u, std::uint32_t(other.facetCount() / 2), 1u << 30}) {
                    std::uint32_t hint = start;
                    int hidden = 0, seen = 0;
                    for (const Vec3& x : *queries) {
                        const bool answer = hull.sees(x);
                        ASSERT_EQ(hull.sees(x, hint), answer) << "view " << c.transpose() << " x " << x.transpose();
                        (answer ? seen : hidden) += 1;
                    }
                    EXPECT_GT(hidden, 100);  // both answers asked
                    EXPECT_GT(seen, 100);
                }
        }
    }
}

TEST(ViewHull, CullingBeforeQhullChangesNothing) {
    // a noisy torus: a thick shell with many hidden points
    PointCloud cloud = torusCloud(20000, 0.7, 0.25);
    std::mt19937 rng(9);
    std::normal_distribution<double> noise(0, 0.01);
    for (Vec3& p : cloud) p += Vec3(noise(rng), noise(rng), noise(rng));
    std::size_t culled = 0;
    for (const Vec3& c : fibonacciSphere(6, 2.0)) {
        for (double gamma : {0.5, 1.0, 2.0, 3.0}) {
            const double R = 3.0 * std::pow(10.0, gamma);
            const ViewHull fast(cloud, c, R, true, true), plain(cloud, c, R, true, false);
            ASSERT_EQ(fast.visibleIndices(), plain.visibleIndices()) << "gamma " << gamma;
            culled += fast.culledPoints();
        }
    }
    EXPECT_GT(culled, 100000u);  // it must actually cull
}

TEST(ViewHull, LikelyVerticesChangeNothing) {
    // VisibilityModel hands each sign hull the points its surface hull (a
    // larger radius) saw; any set, good or bad, must give the same hull.
    PointCloud cloud = torusCloud(20000, 0.7, 0.25);
    std::mt19937 rng(10);
    std::normal_distribution<double> noise(0, 0.01);
    for (Vec3& p : cloud) p += Vec3(noise(rng), noise(rng), noise(rng));
    const PointCloud queries = randomInBox(5000, 1.2, 11);
    int reused = 0;
    for (const Vec3& c : fibonacciSphere(4, 2.0)) {
        const double R = 3.0 * 10.0;
        const ViewHull plain(cloud, c, R, true, false);
        std::vector<int> wider = ViewHull(cloud, c, 3.0 * 100.0, false).visibleIndices();
        std::vector<int> some(wider.begin(), wider.begin() + wider.size() / 3);
        std::vector<int> none;
        for (const std::vector<int>* likely : {&wider, &some, &none}) {
            const ViewHull shared(cloud, c, R, true, true, likely);
            ASSERT_EQ(shared.visibleIndices(), plain.visibleIndices());
            for (const Vec3& x : queries) ASSERT_EQ(shared.sees(x), plain.sees(x)) << x.transpose();
            reused += likely == &wider && shared.culledPoints() == cloud.size() - wider.size();
        }
    }
    EXPECT_GT(reused, 0);  // the one-Qhull path must be taken too
}

TEST(ViewHull, SpatialOrderGivesTheSameHull) {
    // The culling in Morton order (what VisibilityModel passes) against index
    // order: the same visible points and answers, on a cloud whose index
    // order is random, with and without the subset of likely vertices, and
    // with exact duplicates (ties the subset's choice must break by index).
    PointCloud cloud = torusCloud(20000, 0.7, 0.25);
    for (int i = 0; i < 500; ++i) cloud.push_back(cloud[std::size_t(37 * i)]);
    const std::vector<int> order = spatialOrder(cloud);
    std::vector<int> sorted(order);
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < int(cloud.size()); ++i) ASSERT_EQ(sorted[std::size_t(i)], i);  // a permutation
    // neighbours in it are near: the mean step is a small part of the size
    double step = 0;
    for (std::size_t k = 1; k < order.size(); ++k) step += (cloud[order[k]] - cloud[order[k - 1]]).norm();
    EXPECT_LT(step / double(order.size()), 0.03);
    const PointCloud queries = randomInBox(5000, 1.2, 12);
    for (const Vec3& c : fibonacciSphere(3, 2.0)) {
        const std::vector<int> wider = ViewHull(cloud, c, 300.0, false).visibleIndices();
        EXPECT_EQ(ViewHull(cloud, c, 300.0, false, true, nullptr, HullAlgorithm::Lifted, &order).visibleIndices(),
                  wider);
        for (const std::vector<int>* likely : {static_cast<const std::vector<int>*>(nullptr), &wider}) {
            const ViewHull plain(cloud, c, 30.0, true, true, likely);
            const ViewHull ordered(cloud, c, 30.0, true, true, likely, HullAlgorithm::Lifted, &order);
            ASSERT_EQ(ordered.visibleIndices(), plain.visibleIndices());
            EXPECT_EQ(ordered.culledPoints(), plain.culledPoints());
            for (const Vec3& x : queries) ASSERT_EQ(ordered.sees(x), plain.sees(x)) << x.transpose();
        }
    }
}

// The lifted lower hull (the default) against Qhull, the reference: the
// same visible points, the same facet count and the same answer to every
// query, on uniformly random clouds with and without noise, a noise-free
// sheet (every point a vertex), exact duplicates, a grid (exactly collinear
// points: the fallback to Qhull) and a handful of points.
TEST(ViewHull, LiftedHullIsQhullsHull) {
    std::mt19937 rng(21);
    std::normal_distribution<double> gauss(0, 1);
    std::uniform_real_distribution<double> unit(-1, 1);
    auto sphere = [&](int n, double noise) {
        PointCloud pts;
        while (int(pts.size()) < n) {
            const Vec3 d(gauss(rng), gauss(rng), gauss(rng));
            pts.push_back(0.9 * d.normalized() + noise * Vec3(gauss(rng), gauss(rng), gauss(rng)));
        }
        return pts;
    };
    PointCloud disk;
    while (disk.size() < 8000) {
        const Vec3 p(unit(rng), unit(rng), 0);
        if (p.norm() < 0.9) disk.push_back(Eigen::AngleAxisd(0.4, Vec3(1, 2, 0).normalized()) * p);
    }
    PointCloud twice = sphere(3000, 0);
    twice.insert(twice.end(), twice.begin(), twice.end());
    PointCloud grid;
    for (int i = 0; i < 30; ++i)
        for (int j = 0; j < 30; ++j) grid.emplace_back(i / 29.0 - 0.5, j / 29.0 - 0.5, 0.1 * ((i + j) % 2));
    const PointCloud clouds[] = {sphere(20000, 0), sphere(20000, 0.01), torusCloud(20000, 0.6, 0.25), disk,
                                 twice, grid, sphere(6, 0)};
    PointCloud queries = randomInBox(20000, 1.2, 5);
    for (int i = 0; i < 20000; ++i) queries.push_back(0.9 * Vec3(gauss(rng), gauss(rng), gauss(rng)).normalized() +
                                                      0.02 * Vec3(unit(rng), unit(rng), unit(rng)));
    int compared = 0, hidden = 0;
    for (const PointCloud& cloud : clouds) {
        for (const Vec3& c : fibonacciSphere(5, 2.0)) {
            for (double gamma : {1.0, 1.5, 3.0}) {
                const double R = 3.0 * std::pow(10.0, gamma);
                const ViewHull lifted(cloud, c, R, true, true, nullptr, HullAlgorithm::Lifted);
                const ViewHull qhull(cloud, c, R, true, true, nullptr, HullAlgorithm::Qhull);
                ASSERT_EQ(lifted.flat(), qhull.flat());
                ASSERT_EQ(lifted.visibleIndices(), qhull.visibleIndices())
                    << cloud.size() << " points, view " << c.transpose() << ", gamma " << gamma;
                ASSERT_EQ(lifted.facetCount(), qhull.facetCount());
                for (const Vec3& x : queries) {
                    const bool seen = lifted.sees(x);
                    ASSERT_EQ(seen, qhull.sees(x)) << x.transpose();
                    hidden += !seen;
                }
                ++compared;
            }
        }
    }
    EXPECT_EQ(compared, 7 * 5 * 3);
    EXPECT_GT(hidden, 100000);  // both answers are compared
}

// hidesBox is a certificate: wherever it claims a box, no point of the box
// is seen; and it does claim the inside of a solid.
TEST(ViewHull, HidesBoxNeverContradictsSees) {
    std::mt19937 rng(4);
    std::normal_distribution<double> gauss(0, 1);
    std::uniform_real_distribution<double> unit(0, 1);
    PointCloud cloud;
    while (cloud.size() < 20000) cloud.push_back(0.9 * Vec3(gauss(rng), gauss(rng), gauss(rng)).normalized());
    int claimed = 0, boxes = 0;
    for (const Vec3& c : fibonacciSphere(4, 2.0)) {
        const ViewHull hull(cloud, c, 10.0 * (c.norm() + 1.75));
        for (int b = 0; b < 3000; ++b, ++boxes) {
            const Vec3 lo = Vec3(unit(rng), unit(rng), unit(rng)) * 1.8 - Vec3::Constant(0.9);
            const Vec3 hi = lo + Vec3::Constant(0.01 + 0.1 * unit(rng));
            if (!hull.hidesBox(lo, hi)) continue;
            ++claimed;
            for (int k = 0; k < 64; ++k) {
                const Vec3 x = lo + (hi - lo).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
                ASSERT_FALSE(hull.sees(x)) << "box " << lo.transpose() << " .. " << hi.transpose();
            }
            for (int k = 0; k < 8; ++k)  // and its corners
                ASSERT_FALSE(hull.sees(Vec3(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z())));
        }
    }
    EXPECT_GT(claimed, boxes / 20);  // deep boxes inside the sphere are claimed
}

TEST(ViewHull, SeesTheNearHemisphereOfASphere) {
    const PointCloud cloud = fibonacciSphere(4000, 1.0);
    const Vec3 c(0, 0, 2);
    ViewHull hull(cloud, c, 10.0 * 3.0, false);
    int wrong = 0;
    for (int i : hull.visibleIndices()) wrong += cloud[i].z() < 0.45;  // horizon from z=2 is z=0.5
    EXPECT_EQ(wrong, 0);
    EXPECT_GT(hull.visibleIndices().size(), 800u);  // the cap above z = 0.5 holds a quarter (1000)
}

TEST(ViewHull, CoplanarInputSeenFromItsPlaneIsFlatAndVisible) {
    PointCloud square;
    for (int i = 0; i < 20; ++i)
        for (int j = 0; j < 20; ++j) square.emplace_back(i / 19.0 - 0.5, j / 19.0 - 0.5, 0.0);
    ViewHull inPlane(square, Vec3(2, 0, 0), 100.0);
    EXPECT_TRUE(inPlane.flat());
    EXPECT_EQ(inPlane.visibleIndices().size(), square.size());
    EXPECT_TRUE(inPlane.sees(Vec3(0, 0, 0.1)));
    ViewHull above(square, Vec3(0, 0, 2), 100.0);
    EXPECT_FALSE(above.flat());
}

TEST(VisibilityModel, InsideOfAClosedSphereIsHiddenFromEveryView) {
    const PointCloud cloud = fibonacciSphere(20000, 1.0);
    VisibilitySettings s;
    s.gammaSign = 1.0;
    VisibilityModel model(cloud, s, std::sqrt(3.0) + 1e-6);
    // METHOD.md: every query farther than 0.0156 from the surface gets the
    // right sign at gamma 0.1..0.5 with 20,000 points; at gamma 1 a few
    // interior misses remain, so allow 0.5% there.
    int wrongInside = 0, wrongOutside = 0, inside = 0, outside = 0;
    for (const Vec3& x : randomInBox(20000, 1.5, 3)) {
        const double r = x.norm();
        if (std::abs(r - 1.0) < 0.0156 || r > std::sqrt(3.0)) continue;
        const int sign = model.sign(x);
        if (r < 1) { ++inside; wrongInside += sign != -1; }
        else { ++outside; wrongOutside += sign != 1; }
    }
    EXPECT_GT(inside, 1000);
    EXPECT_EQ(wrongOutside, 0);
    EXPECT_LE(wrongInside, inside / 200);
}

TEST(VisibilityModel, TorusHoleIsVisible) {
    const PointCloud cloud = torusCloud(8000, 0.7, 0.3);
    VisibilityModel model(cloud, VisibilitySettings{}, 1.8);
    EXPECT_EQ(model.sign(Vec3(0, 0, 0)), 1);
    EXPECT_EQ(model.sign(Vec3(0.7, 0, 0)), -1);   // inside the tube
    EXPECT_EQ(model.sign(Vec3(0, -0.7, 0.1)), -1);
    EXPECT_EQ(model.sign(Vec3(0, 0, 0.5)), 1);
}

TEST(VisibilityModel, HintChangesSpeedNotAnswers) {
    const PointCloud cloud = torusCloud(3000, 0.7, 0.3);
    VisibilityModel model(cloud, VisibilitySettings{}, 1.8);
    int hint = 0;
    for (const Vec3& x : randomInBox(5000, 1.0, 5)) ASSERT_EQ(model.sign(x, &hint), model.sign(x));
}

TEST(VisibilityModel, SurfaceSubsetDropsPointsBuriedInAThickShell) {
    // Two concentric spheres: the inner one is hidden from every view.
    PointCloud cloud = fibonacciSphere(3000, 1.0);
    for (const Vec3& p : fibonacciSphere(1000, 0.8)) cloud.push_back(p);
    VisibilitySettings s;
    s.gammaSurface = 1.0;
    VisibilityModel model(cloud, s, 1.8);
    int inner = 0;
    for (int i : model.surfaceIndices()) inner += i >= 3000;
    EXPECT_EQ(inner, 0);
    EXPECT_GT(model.surfaceIndices().size(), 2900u);
}

TEST(PointCells, SameCubeSameCell) {
    const PointCloud pts{{0, 0, 0}, {0.09, 0.09, 0.09}, {0.11, 0, 0}, {0, 0.11, 0}, {0.05, 0.05, 0.05}, {0.5, 0.5, 0.5}};
    const PointCells cells = pointCells(pts, 0.1);
    ASSERT_EQ(cells.cellOf.size(), pts.size());
    EXPECT_EQ(cells.count, 4);
    EXPECT_EQ(cells.cellOf[0], cells.cellOf[1]);
    EXPECT_EQ(cells.cellOf[0], cells.cellOf[4]);
    EXPECT_NE(cells.cellOf[0], cells.cellOf[2]);
    EXPECT_NE(cells.cellOf[2], cells.cellOf[3]);
    EXPECT_NE(cells.cellOf[3], cells.cellOf[5]);
    for (int c : cells.cellOf) EXPECT_TRUE(c >= 0 && c < cells.count);
    EXPECT_THROW(pointCells(pts, 0.0), ValueError);
    EXPECT_THROW(pointCells(pts, 1e-9), ValueError);
    EXPECT_EQ(pointCells(PointCloud{}, 0.1).count, 0);
}

TEST(VisibilityModel, TheSignHullOfASubsetSeesWhatTheExactOneSeesAndLittleMore) {
    // 60,000 random points on the unit sphere (spacing about 0.014); cubes of
    // 0.03 keep about a quarter. The subset's hull lies inside the exact one:
    // every query the exact hull sees it sees, and what it sees besides lies
    // just under the surface, between the kept points.
    const PointCloud cloud = test::randomSphere(60000, 0.0, 21);
    const VisibilityModel model(cloud, VisibilitySettings{}, std::sqrt(3.0) + 1e-6);
    const PointCells cells = pointCells(cloud, 0.03);
    const PointCloud queries = randomInBox(30000, 1.2, 9);
    for (int v : {0, 17, 33}) {
        const ViewHull exact = model.signHull(v), subset = model.signHull(v, &cells);
        EXPECT_LT(subset.visibleIndices().size(), exact.visibleIndices().size() / 2);
        const std::vector<int>& surface = model.surfaceVisible(v);
        for (int i : subset.visibleIndices())
            ASSERT_TRUE(std::binary_search(surface.begin(), surface.end(), i));
        int lost = 0, gained = 0, hidden = 0;
        double deepest = 0;
        for (const Vec3& x : queries) {
            const bool e = exact.sees(x), s = subset.sees(x);
            hidden += !e;
            lost += e && !s;
            if (s && !e) {
                ++gained;
                deepest = std::max(deepest, 1.0 - x.norm());
            }
        }
        EXPECT_EQ(lost, 0) << "view " << v;
        EXPECT_GT(hidden, 5000);
        EXPECT_LT(gained, hidden / 500) << "view " << v;  // 5-12 of 18,000 measured
        EXPECT_LT(deepest, 0.025) << "view " << v;  // 0.009-0.018 measured: about half a cube
    }
    const PointCells ofAnother = pointCells(PointCloud(10, Vec3::Zero()), 0.1);
    EXPECT_THROW(model.signHull(0, &ofAnother), ValueError);
}

namespace {
std::size_t countNotIn(const std::vector<int>& a, const std::vector<int>& b) {  // |a \ b|, both sorted
    std::vector<int> d;
    std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(d));
    return d.size();
}
VisibilitySettings withSurfaceCell(double cell) {
    VisibilitySettings s;
    s.surfaceCell = cell;
    return s;
}
}  // namespace

TEST(VisibilityModel, SurfaceFromCubesOnADenseExactCloudIsNearlyTheExactOne) {
    // 80,000 random points of a torus (spacing about 0.005) in cubes of 0.01:
    // about two points a cube, a mesh sample's density at 256^3.
    const PointCloud cloud = test::randomTorus(80000, 0.6, 0.25, 31);
    const VisibilityModel exact(cloud, VisibilitySettings{}, 1.8), cubes(cloud, withSurfaceCell(0.01), 1.8);
    EXPECT_EQ(exact.settings().surfaceCell, 0.0);
    ASSERT_EQ(cubes.settings().surfaceCell, 0.01);  // taken: the first views agree
    const std::size_t n = cloud.size();
    EXPECT_LT(countNotIn(exact.surfaceIndices(), cubes.surfaceIndices()), n / 1000);
    EXPECT_LT(countNotIn(cubes.surfaceIndices(), exact.surfaceIndices()), n / 100);
    for (int v : {5, 20, 40}) {  // per view too: what the cubes add lies in seen cubes
        EXPECT_LT(countNotIn(exact.surfaceVisible(v), cubes.surfaceVisible(v)), exact.surfaceVisible(v).size() / 100);
        EXPECT_LT(countNotIn(cubes.surfaceVisible(v), exact.surfaceVisible(v)), exact.surfaceVisible(v).size() / 10);
    }
}

TEST(VisibilityModel, SurfaceFromCubesStillDropsHiddenPoints) {
    // A dense outer sphere and an inner one it hides from every view: the
    // inner points' cubes are hidden too.
    PointCloud cloud = test::randomSphere(60000, 0.0, 32);
    for (const Vec3& p : test::randomSphere(20000, 0.0, 33)) cloud.push_back(0.8 * p);
    const VisibilityModel cubes(cloud, withSurfaceCell(0.015), 1.8);
    ASSERT_EQ(cubes.settings().surfaceCell, 0.015);
    int inner = 0;
    for (int i : cubes.surfaceIndices()) inner += i >= 60000;
    EXPECT_EQ(inner, 0);
    EXPECT_GT(cubes.surfaceIndices().size(), 59000u);
}

TEST(VisibilityModel, KeepsTheCellsItMadeForTheSignSubset) {
    // buildVolume's sign subset takes cubes of the surface hulls' side (2
    // voxels both): the model hands over the ones it made, the same cells.
    const PointCloud cloud = test::randomSphere(60000, 0.0, 36);
    const VisibilityModel cubes(cloud, withSurfaceCell(0.015), 1.8);
    const PointCells* kept = cubes.cellsOf(0.015);
    ASSERT_NE(kept, nullptr);
    const PointCells made = pointCells(cloud, 0.015);
    EXPECT_EQ(kept->count, made.count);
    EXPECT_EQ(kept->cellOf, made.cellOf);
    EXPECT_EQ(cubes.cellsOf(0.0075), nullptr);  // another side: the caller makes them
    EXPECT_EQ(VisibilityModel(cloud, VisibilitySettings{}, 1.8).cellsOf(0.015), nullptr);  // none made
}

TEST(VisibilityModel, SurfaceFromCubesFallsBackWhereTheyDisagreeOrBuyNothing) {
    // A noisy dense shell: the cubes also hold the points under its front,
    // which exact HPR leaves out, so the first views disagree and every view
    // is exact. A sparse cloud has about a point per cube: exact too.
    // (Noise 0.01 in cubes of 0.02: 1.7 points a cube, 72% of them visible
    // exactly; 5,000 points in cubes of 0.01: 1.02.)
    const PointCloud noisy = test::randomSphere(80000, 0.01, 34), sparse = test::randomSphere(5000, 0.0, 35);
    for (const PointCloud* cloud : {&noisy, &sparse}) {
        const double cell = cloud == &noisy ? 0.02 : 0.01;
        const VisibilityModel exact(*cloud, VisibilitySettings{}, 1.8), cubes(*cloud, withSurfaceCell(cell), 1.8);
        EXPECT_EQ(cubes.settings().surfaceCell, 0.0);
        EXPECT_EQ(cubes.surfaceIndices(), exact.surfaceIndices());
        for (int v = 0; v < exact.viewCount(); ++v) ASSERT_EQ(cubes.surfaceVisible(v), exact.surfaceVisible(v));
    }
    EXPECT_LT(VisibilityModel(noisy, VisibilitySettings{}, 1.8).surfaceIndices().size(), noisy.size() * 9 / 10);
}

TEST(VisibilityModel, SurfaceFromCubesBelowTheGateOnlyWhereTheCloudMeasuresNoNoise) {
    // Between agreements 0.80 and 0.95 the cloud's noise measure decides. The
    // exact torus in cubes of 0.03 (about 12 points a cube, a 1,000,000-point
    // mesh sample's density at 256^3) agrees 0.935 and measures no noise:
    // taken. A sphere with Gaussian noise 0.01 in cubes of 0.015 agrees 0.86
    // and measures 0.39: exact.
    const PointCloud torus = test::randomTorus(80000, 0.6, 0.25, 31), noisy = test::randomSphere(80000, 0.01, 34);
    const VisibilityModel dense(torus, withSurfaceCell(0.03), 1.8);
    EXPECT_GT(dense.cubeAgreement(), 0.80);
    EXPECT_LT(dense.cubeAgreement(), 0.95);
    EXPECT_EQ(dense.settings().surfaceCell, 0.03);
    const VisibilityModel exactTorus(torus, VisibilitySettings{}, 1.8);
    EXPECT_EQ(exactTorus.cubeAgreement(), -1.0);  // not tried
    EXPECT_LT(countNotIn(exactTorus.surfaceIndices(), dense.surfaceIndices()), torus.size() / 1000);

    const VisibilityModel shell(noisy, withSurfaceCell(0.015), 1.8), exact(noisy, VisibilitySettings{}, 1.8);
    EXPECT_GT(shell.cubeAgreement(), 0.80);
    EXPECT_LT(shell.cubeAgreement(), 0.95);
    EXPECT_EQ(shell.settings().surfaceCell, 0.0);
    EXPECT_EQ(shell.surfaceIndices(), exact.surfaceIndices());

    // Cubes below the band are tried once more at half the side: in cubes of
    // 0.1 the torus agrees under 0.80, in cubes of 0.05 0.88.
    const VisibilityModel coarse(torus, withSurfaceCell(0.1), 1.8);
    EXPECT_EQ(coarse.settings().surfaceCell, 0.05);
    EXPECT_GT(coarse.cubeAgreement(), 0.80);
}

TEST(VisibilityModel, ANoiseFreeSheetOverTheMemoryBudgetFailsClearly) {
    // Every point of a flat sample is a hull vertex from every view off its
    // plane, so the sign hulls hold ~2n facets each: kept all k at once (as
    // sign() keeps them; buildVolume sweeps them a few at a time instead), a
    // large enough sheet must fail with a clear error, not exhaust memory.
    PointCloud disk;
    for (const Vec3& p : fibonacciSphere(10000, 1.0))
        if (p.z() > 0) disk.emplace_back(p.x(), p.y(), 0.0);
    VisibilitySettings s;
    s.memoryBudget = 4e6;  // bytes; one hull of this disk holds about 1.5 MB
    try {
        VisibilityModel model(disk, s, 1.8);
        model.sign(Vec3(0, 0, 0.1));
        FAIL() << "no error";
    } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("visible from each view"), std::string::npos) << what;
        EXPECT_NE(what.find("GiB"), std::string::npos) << what;
    }
    s.memoryBudget = 0;  // the default, half the physical memory: fine
    const VisibilityModel model(disk, s, 1.8);
    EXPECT_EQ(model.sign(Vec3(0, 0, 0.1)), 1);
}

TEST(VisibilityModel, RejectsBadSettings) {
    const PointCloud cloud = fibonacciSphere(100, 1.0);
    VisibilitySettings s;
    s.views = 0;
    EXPECT_THROW(VisibilityModel(cloud, s, 1.8), ValueError);
    EXPECT_THROW(VisibilityModel(cloud, VisibilitySettings{}, 2.5), ValueError);  // query beyond the views
    EXPECT_THROW(VisibilityModel(cloud, withSurfaceCell(-0.1), 1.8), ValueError);
    EXPECT_THROW(VisibilityModel(cloud, withSurfaceCell(5.0), 1.8), ValueError);
    EXPECT_THROW(VisibilityModel(PointCloud(3, Vec3::Zero()), VisibilitySettings{}, 1.8), InputError);
}
