// The oriented cloud's winding number (src/detail/winding_number.h): about 1
// inside a closed random sample, 0 outside, below 1/2 beside an open disk,
// and its Barnes-Hut sum close to the exact sum over every point.
#include "detail/winding_number.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <random>

using namespace cloudsdf;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Oriented {
    PointCloud points;
    std::vector<Vec3> normals;
    std::vector<double> areas;
};

Oriented randomSphere(int n, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    Oriented o;
    while (int(o.points.size()) < n) {
        Vec3 v(g(rng), g(rng), g(rng));
        if (!(v.norm() > 1e-9)) continue;
        v.normalize();
        o.points.push_back(v);
        o.normals.push_back(v);
        o.areas.push_back(4 * kPi / n);
    }
    return o;
}

double exactSum(const Oriented& o, const Vec3& q) {
    double w = 0;
    for (std::size_t i = 0; i < o.points.size(); ++i) {
        const Vec3 e = o.points[i] - q;
        w += o.areas[i] * o.normals[i].dot(e) / std::pow(e.norm(), 3);
    }
    return w / (4 * kPi);
}

}  // namespace

TEST(WindingNumber, IsOneInsideARandomSphereAndZeroOutside) {
    const Oriented o = randomSphere(5000, 3);
    const detail::WindingNumber w(o.points, o.normals, o.areas);
    std::mt19937_64 rng(4);
    std::normal_distribution<double> g;
    int wrong = 0;
    for (int i = 0; i < 2000; ++i) {
        const Vec3 dir = Vec3(g(rng), g(rng), g(rng)).normalized();
        const double r = i % 2 ? 0.8 : 1.2;  // 0.2 from the surface, four spacings
        const double value = w(r * dir);
        wrong += r < 1 ? !(std::abs(value - 1) < 0.1) : !(std::abs(value) < 0.1);
        // the expansion at beta 3: within 0.01 of the exact sum (0.0083 seen;
        // the dipole alone at beta 2: 0.03)
        if (i < 50) EXPECT_NEAR(value, exactSum(o, r * dir), 0.01);
    }
    EXPECT_EQ(wrong, 0);
}

// Under a crease, within a spacing of both faces, the nodes' far field
// decides much of w, and a node straddling the edge is poorly a dipole at
// its centre: the second-order expansion (the moment) keeps w near the
// exact sum. A random sample of a cube's faces, normals of the faces.
TEST(WindingNumber, MatchesTheExactSumUnderTheEdgesOfACube) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    Oriented o;
    const int n = 6000;
    for (int i = 0; i < n; ++i) {
        const int face = i % 6, axis = face / 2;
        const double side = face % 2 ? 0.5 : -0.5;
        Vec3 p(u(rng), u(rng), u(rng));
        p[axis] = side;
        Vec3 normal = Vec3::Zero();
        normal[axis] = face % 2 ? 1 : -1;
        o.points.push_back(p);
        o.normals.push_back(normal);
        o.areas.push_back(6.0 / n);  // spacing 0.032
    }
    const detail::WindingNumber w(o.points, o.normals, o.areas);
    double worst = 0, total = 0;
    const int queries = 300;
    for (int i = 0; i < queries; ++i) {
        // under one of the cube's 12 edges, 0.02 .. 0.04 inside both faces
        const int edge = i % 12, along = edge / 4;
        Vec3 q;
        q[along] = 0.8 * u(rng);
        const int a = (along + 1) % 3, b = (along + 2) % 3;
        const double depth = 0.02 + 0.02 * (u(rng) + 0.5);
        q[a] = (edge & 1 ? 0.5 : -0.5) - (edge & 1 ? depth : -depth);
        q[b] = (edge & 2 ? 0.5 : -0.5) - (edge & 2 ? depth : -depth);
        const double error = std::abs(w(q) - exactSum(o, q));
        worst = std::max(worst, error);
        total += error;
    }
    // seen: 0.0168 / 0.0076 (the dipole alone: 0.0294 / 0.0164)
    EXPECT_LT(worst, 0.022);
    EXPECT_LT(total / queries, 0.011);
}

TEST(WindingNumber, AnOpenDiskStaysBelowOneHalf) {
    // a disk seen from one side only, every normal up: |w| < 1/2 beside it
    std::mt19937_64 rng(6);
    std::uniform_real_distribution<double> u(0, 1);
    Oriented o;
    const int n = 4000;
    while (int(o.points.size()) < n) {
        const double rho = std::sqrt(u(rng)), phi = 2 * kPi * u(rng);
        o.points.emplace_back(rho * std::cos(phi), rho * std::sin(phi), 0.0);
        o.normals.emplace_back(0, 0, 1);
        o.areas.push_back(kPi / n);
    }
    const detail::WindingNumber w(o.points, o.normals, o.areas);
    for (double z : {-0.3, -0.1, 0.1, 0.3}) {
        const double value = w(Vec3(0.2, 0.1, z));
        EXPECT_LT(std::abs(value), 0.5) << z;
        EXPECT_GT(std::abs(value), 0.3) << z;      // the disk is there
        EXPECT_EQ(value > 0, z < 0) << z;          // behind the normals: positive
    }
}

TEST(WindingNumber, PointsWithoutAreaCountForNothing) {
    Oriented o = randomSphere(2000, 8);
    std::fill(o.areas.begin(), o.areas.end(), 0.0);
    const detail::WindingNumber w(o.points, o.normals, o.areas);
    EXPECT_EQ(w(Vec3::Zero()), 0.0);
}

// The tree's large subtrees are built in parallel into the layout one
// thread's build gives: w is the same to the bit whatever the threads.
TEST(WindingNumber, TheSameValuesWhateverTheThreads) {
    Oriented o = randomSphere(40000, 9);  // several subtrees above the parallel size
    std::mt19937_64 rng(10);
    std::normal_distribution<double> g;
    for (Vec3& p : o.points) p += 0.01 * Vec3(g(rng), g(rng), g(rng));  // noisy: no symmetric ties
    std::vector<Vec3> queries;
    for (int i = 0; i < 500; ++i) queries.push_back(1.5 * Vec3(g(rng), g(rng), g(rng)));
    auto values = [&](int threads) {
        std::vector<double> w;
        tbb::task_arena(threads).execute([&] {
            const detail::WindingNumber number(o.points, o.normals, o.areas);
            for (const Vec3& q : queries) w.push_back(number(q));
        });
        return w;
    };
    const std::vector<double> one = values(1);
    EXPECT_EQ(values(2), one);
    int inside = 0;
    for (std::size_t i = 0; i < queries.size(); ++i) inside += queries[i].norm() < 0.95 && one[i] > 0.5;
    EXPECT_GT(inside, 0);  // the queries meet both sides
}
