#pragma once
// Clouds the way the world makes them, shared by the tests: uniformly random
// samples of analytic surfaces, with optional Gaussian noise. Seeded, so a
// test sees the same cloud on every run.
#include <cloudsdf/cloud.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace cloudsdf::test {

/// n points uniformly random on the unit sphere, each moved by Gaussian noise
/// of standard deviation `noise` per axis.
inline PointCloud randomSphere(int n, double noise, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    PointCloud out;
    while (int(out.size()) < n) {
        Vec3 v(g(rng), g(rng), g(rng));
        if (!(v.norm() > 1e-9)) continue;
        v.normalize();
        out.push_back(v + noise * Vec3(g(rng), g(rng), g(rng)));
    }
    return out;
}

/// n points uniformly random by area on the torus around z with radii R, r
/// (rejection on the area element R + r cos t).
inline PointCloud randomTorus(int n, double R, double r, std::uint64_t seed) {
    constexpr double kPi = 3.14159265358979323846;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    PointCloud out;
    while (int(out.size()) < n) {
        const double t = 2 * kPi * u(rng);
        if (u(rng) * (R + r) > R + r * std::cos(t)) continue;
        const double p = 2 * kPi * u(rng);
        out.emplace_back((R + r * std::cos(t)) * std::cos(p), (R + r * std::cos(t)) * std::sin(p), r * std::sin(t));
    }
    return out;
}

}  // namespace cloudsdf::test
