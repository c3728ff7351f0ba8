// Converts a synthetic sphere (radius 0.8, 4000 points) through the installed
// library and checks the SDF at the centre and on the x axis against the
// analytic |x| - r - eps (normalized units), and a written file read back.
#include <cloudsdf/sample.h>
#include <cloudsdf/volume.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
    const int n = 4000;
    const double radius = 0.8, pi = std::acos(-1.0);
    cloudsdf::PointCloud cloud;
    for (int i = 0; i < n; ++i) {  // Fibonacci sphere
        const double z = 1 - (2 * i + 1.0) / n, r = std::sqrt(1 - z * z), phi = i * pi * (3 - std::sqrt(5.0));
        cloud.emplace_back(radius * r * std::cos(phi), radius * r * std::sin(phi), radius * z);
    }
    cloudsdf::ConvertSettings s;
    s.volume.resolution = 48;
    s.sdf.visibility.views = 16;
    const cloudsdf::SdfVolume v = cloudsdf::convertCloud(cloud, s);
    // normalized: the sphere fills the unit sphere, so f(x) = |x| - 1 - eps
    const double eps = v.info.eps(), voxel = v.info.voxelSize();
    cloudsdf::SdfSampler sampler(v);
    int bad = 0;
    for (double x : {0.85, 0.95, 1.05}) {  // inside the band (0.1 + eps + 2 voxels)
        const double f = sampler.value(cloudsdf::Vec3(x, 0, 0)), want = x - 1 - eps;
        std::printf("f(%.2f, 0, 0) = %.5f  analytic %.5f\n", x, f, want);
        if (!(std::abs(f - want) < voxel)) ++bad;
    }
    const double centre = sampler.value(cloudsdf::Vec3(0, 0, 0));
    std::printf("f(0) = %.5f (inside: negative)\n", centre);
    if (!(centre < 0)) ++bad;
    if (argc > 1) {
        cloudsdf::writeVolume(argv[1], v);
        const cloudsdf::SdfVolume back = cloudsdf::readVolume(argv[1], true);
        std::printf("%s: %zu points stored, version %s\n", argv[1], back.cloudPoints.size(), back.info.version.c_str());
        if (back.cloudPoints.size() != std::size_t(n) || back.grid->activeVoxelCount() != v.grid->activeVoxelCount()) ++bad;
    }
    std::printf(bad ? "FAILED\n" : "ok\n");
    return bad ? 1 : 0;
}
