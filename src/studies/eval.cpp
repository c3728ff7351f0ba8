#include "cloudsdf/eval.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/mesh.h"
#include "cloudsdf/volume.h"
#include "detail/number_text.h"
#include "detail/phase.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>

namespace cloudsdf {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
const double kNaN = std::numeric_limits<double>::quiet_NaN();

using detail::num;

inline double unit(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

std::string baseName(const std::string& path) {
    const auto slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

void checkInterrupt(openvdb::util::NullInterrupter* interrupter, int percent) {
    if (interrupter && interrupter->wasInterrupted(percent)) throw Interrupted();
}

/// f(i) for i in [0, n), in parallel; each result lands at its own index.
/// Polls the interrupter between chunks, as every stage does.
/// @throw Interrupted
template <class F>
void parallelMap(openvdb::util::NullInterrupter* interrupter, std::size_t n, F&& f) {
    detail::parallelPolled(interrupter, n, 256, false, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) f(i);
    });
}

double mean(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;  // fixed order: deterministic
    return v.empty() ? kNaN : s / double(v.size());
}

double quantile(std::vector<double> v, double q) {
    if (v.empty()) return kNaN;
    const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
}

void validate(const EvalSettings& s) {
    if (s.densities.empty()) throw ValueError("no densities to evaluate");
    for (double d : s.densities)
        if (!(d > 0) || !std::isfinite(d))
            throw ValueError("densities must be positive points per unit area (got " +
                             std::to_string(d) + ")");
    if (s.eps.empty()) throw ValueError("no eps values to evaluate");
    for (double e : s.eps)
        if (!(e >= 0 && e <= 0.5)) throw ValueError("eps must be in 0..0.5 (normalized units)");
    if (s.distances.empty()) throw ValueError("no distance modes to evaluate");
    if (s.surfaceSamples < 100 || s.cubeSamples < 100 || s.nearSamples < 100 ||
        s.chamferSamples < 100)
        throw ValueError("sample counts must be at least 100");
    if (!(s.nearBand > 0 && s.nearBand <= 1)) throw ValueError("near band must be in (0, 1]");
    if (s.chamferResolution != 0 && (s.chamferResolution < 16 || s.chamferResolution > 1024))
        throw ValueError("chamfer resolution must be 0 (off) or 16..1024");
}

/// The narrow band of voxels around P_s where f_cloud's zero set can be,
/// with vis(x) once per voxel (it does not depend on eps or the distance).
struct Band {
    openvdb::math::Transform::Ptr transform;
    std::vector<openvdb::Coord> coords;
    std::vector<Vec3> positions;
    std::vector<signed char> sign;
    double width = 0;  // |f| < width is active
};

Band makeBand(const CloudSdf& sdf, int resolution, double density, double maxEps) {
    Band band;
    const double voxel = 2.0 / resolution;
    // Sign flips lie within about a sample spacing of the cloud.
    const double spacing = 1.0 / std::sqrt(density);
    band.width = std::min(0.3, std::max(4.0 * voxel, 2.0 * spacing));
    const double reach = band.width + maxEps;
    band.transform = openvdb::math::Transform::createLinearTransform(voxel);
    band.transform->postTranslate(openvdb::Vec3d(0.5 * voxel));
    const std::vector<openvdb::Coord> leafOrigins = bandLeafOrigins(sdf.surfacePoints(), *band.transform, reach);
    // Keep the voxels whose nearest surface point is within reach, and
    // evaluate vis there, in parallel over leaves (fixed order afterwards).
    const double qr = sdf.queryRadius() * (1 - 1e-9);
    std::vector<std::vector<std::pair<openvdb::Coord, signed char>>> perLeaf(leafOrigins.size());
    const double halfDiagonal = 3.5 * std::sqrt(3.0) * voxel;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leafOrigins.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t l = r.begin(); l != r.end(); ++l) {
            const openvdb::Coord o = leafOrigins[l];
            const openvdb::Vec3d c = band.transform->indexToWorld(o.asVec3d() + openvdb::Vec3d(3.5));
            if (sdf.distance(Vec3(c.x(), c.y(), c.z())) - halfDiagonal > reach) continue;
            int hint = 0;
            auto& out = perLeaf[l];
            for (int i = 0; i < 8; ++i)
                for (int j = 0; j < 8; ++j)
                    for (int k = 0; k < 8; ++k) {
                        const openvdb::Coord ijk = o.offsetBy(i, j, k);
                        const openvdb::Vec3d w = band.transform->indexToWorld(ijk);
                        const Vec3 x(w.x(), w.y(), w.z());
                        if (x.norm() >= qr) continue;
                        if (sdf.distance(x) >= reach) continue;
                        out.emplace_back(ijk, static_cast<signed char>(sdf.sign(x, &hint)));
                    }
        }
    });
    for (const auto& leaf : perLeaf)
        for (const auto& v : leaf) {
            band.coords.push_back(v.first);
            const openvdb::Vec3d w = band.transform->indexToWorld(v.first);
            band.positions.emplace_back(w.x(), w.y(), w.z());
            band.sign.push_back(v.second);
        }
    return band;
}

/// Z_cloud: the zero set of s * D - eps over the band, as triangles.
TriangleMesh zeroSet(const Band& band, const std::vector<float>& distance, double eps) {
    const float width = float(band.width);
    openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(width);
    grid->setTransform(band.transform->copy());
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    {
        auto acc = grid->getAccessor();
        for (std::size_t i = 0; i < band.coords.size(); ++i) {
            const float f = float(band.sign[i] * double(distance[i]) - eps);
            if (std::abs(f) < width) acc.setValueOn(band.coords[i], f);
            else acc.setValueOff(band.coords[i], f > 0 ? width : -width);
        }
    }
    if (grid->tree().activeVoxelCount() == 0) return {};
    openvdb::tools::signedFloodFill(grid->tree());
    return meshLevelSet(*grid);
}

}  // namespace

EvalReport evaluateMesh(const TriangleMesh& input, const std::string& name,
                        const EvalSettings& settings,
                        openvdb::util::NullInterrupter* interrupter) {
    const auto t0 = Clock::now();
    validate(settings);
    if (input.triangles.empty()) throw InputError(name + ": the mesh has no faces");
    EvalReport report;
    report.mesh = name;
    const TriangleMesh mesh = normalizeMesh(input);
    const MeshSdf truth(mesh);
    report.topology = truth.topology();
    report.signedTruth = truth.isSigned();
    report.area = meshArea(mesh);
    if (!(report.area > 0)) throw InputError(name + ": the mesh has no area");
    if (!report.signedTruth)
        report.warnings.push_back(name + " is " + report.topology.describe() +
                                  ": its SDF is unsigned, sign accuracy is not reported");
    for (double d : settings.densities) {
        const double n = std::round(d * report.area);
        if (n < 4)
            throw ValueError("density " + std::to_string(d) + " gives " +
                             std::to_string(int(n)) + " points on " + name + " (area " +
                             std::to_string(report.area) + "); at least 4 are needed");
        if (n > 5e7) throw ValueError("density " + std::to_string(d) + " gives too many points");
    }
    const double maxEps = *std::max_element(settings.eps.begin(), settings.eps.end());

    // --- the truth, once -----------------------------------------------
    if (interrupter) interrupter->start("True SDF");
    const PointCloud surface = sampleSurfacePoints(mesh, settings.surfaceSamples, settings.seed + 1001);
    PointCloud cube(settings.cubeSamples);
    {
        std::mt19937_64 rng(settings.seed + 2002);
        for (Vec3& x : cube) {
            const double a = unit(rng), b = unit(rng), c = unit(rng);
            x = Vec3(2 * a - 1, 2 * b - 1, 2 * c - 1);
        }
    }
    std::vector<char> cubeInside(cube.size(), 0);
    if (report.signedTruth) parallelMap(interrupter, cube.size(), [&](std::size_t i) { cubeInside[i] = truth.inside(cube[i]); });
    // Points within nearBand of the surface: surface samples pushed along a
    // random direction by up to nearBand, kept if the true |SDF| < nearBand.
    PointCloud near;
    std::vector<char> nearInside;
    {
        const PointCloud base = sampleSurfacePoints(mesh, 2 * settings.nearSamples, settings.seed + 3003);
        std::mt19937_64 rng(settings.seed + 3004);
        PointCloud candidates(base.size());
        for (std::size_t i = 0; i < base.size(); ++i) {
            Vec3 dir;
            do {
                dir = Vec3(2 * unit(rng) - 1, 2 * unit(rng) - 1, 2 * unit(rng) - 1);
            } while (dir.squaredNorm() > 1 || dir.squaredNorm() < 1e-6);
            candidates[i] = base[i] + dir.normalized() * ((2 * unit(rng) - 1) * settings.nearBand);
        }
        std::vector<double> sd(candidates.size());
        parallelMap(interrupter, candidates.size(), [&](std::size_t i) { sd[i] = truth(candidates[i]); });
        for (std::size_t i = 0; i < candidates.size() && int(near.size()) < settings.nearSamples; ++i)
            if (std::abs(sd[i]) < settings.nearBand) {
                near.push_back(candidates[i]);
                nearInside.push_back(sd[i] < 0);
            }
    }
    if (interrupter) interrupter->end();

    // --- per density ---------------------------------------------------------
    const std::size_t totalSteps = settings.densities.size();
    for (std::size_t di = 0; di < settings.densities.size(); ++di) {
        checkInterrupt(interrupter, int(100 * di / totalSteps));
        const double density = settings.densities[di];
        const auto tBuild = Clock::now();
        const PointCloud cloud = sampleSurfaceDensity(mesh, density, settings.seed);
        SdfSettings sdfSettings = settings.sdf;
        sdfSettings.filter = false;
        sdfSettings.normalize = false;
        sdfSettings.eps = 0;
        const CloudSdf sdf(cloud, sdfSettings, interrupter);
        // vis(x) at every sample point: independent of eps and distance.
        std::vector<signed char> sSurface(surface.size()), sCube(cube.size()), sNear(near.size());
        parallelMap(interrupter, surface.size(), [&](std::size_t i) { sSurface[i] = static_cast<signed char>(sdf.sign(surface[i])); });
        if (report.signedTruth) {
            parallelMap(interrupter, cube.size(), [&](std::size_t i) { sCube[i] = static_cast<signed char>(sdf.sign(cube[i])); });
            parallelMap(interrupter, near.size(), [&](std::size_t i) { sNear[i] = static_cast<signed char>(sdf.sign(near[i])); });
        }
        Band band;
        if (settings.chamferResolution > 0)
            band = makeBand(sdf, settings.chamferResolution, density, maxEps);
        const double buildSeconds = since(tBuild);
        const double surfaceFraction =
            double(sdf.counts().surfacePoints) / double(std::max<std::size_t>(1, sdf.counts().pointsFiltered));

        for (const DistanceMode mode : settings.distances) {
            checkInterrupt(interrupter, int(100 * di / totalSteps));
            const auto tDist = Clock::now();
            const SurfaceDistance dist(sdf.surfacePoints(), mode, settings.plane);
            std::vector<double> dSurface(surface.size()), dCube(cube.size()), dNear(near.size());
            parallelMap(interrupter, surface.size(), [&](std::size_t i) { dSurface[i] = dist(surface[i]); });
            if (report.signedTruth) {
                parallelMap(interrupter, cube.size(), [&](std::size_t i) { dCube[i] = dist(cube[i]); });
                parallelMap(interrupter, near.size(), [&](std::size_t i) { dNear[i] = dist(near[i]); });
            }
            std::vector<float> dBand(band.positions.size());
            parallelMap(interrupter, band.positions.size(), [&](std::size_t i) { dBand[i] = float(dist(band.positions[i])); });
            const double distSeconds = since(tDist);

            for (const double eps : settings.eps) {
                const auto tRow = Clock::now();
                EvalRow row;
                row.mesh = name;
                row.density = density;
                row.points = cloud.size();
                row.eps = eps;
                row.distance = mode;
                row.surfaceFraction = surfaceFraction;
                std::vector<double> err(surface.size());
                for (std::size_t i = 0; i < surface.size(); ++i)
                    err[i] = std::abs(sSurface[i] * dSurface[i] - eps);
                row.surfaceErrorMean = mean(err);
                row.surfaceErrorP90 = quantile(err, 0.9);
                if (report.signedTruth) {
                    std::size_t ok = 0;
                    for (std::size_t i = 0; i < cube.size(); ++i)
                        ok += ((sCube[i] * dCube[i] - eps) < 0) == bool(cubeInside[i]);
                    row.signAccuracy = double(ok) / double(cube.size());
                    ok = 0;
                    for (std::size_t i = 0; i < near.size(); ++i)
                        ok += ((sNear[i] * dNear[i] - eps) < 0) == bool(nearInside[i]);
                    row.signAccuracyNear = near.empty() ? kNaN : double(ok) / double(near.size());
                    // inside and outside apart (METHOD.md: a small sign
                    // radius fills concavities, a large one empties thin parts)
                    std::size_t in = 0, inOk = 0, out = 0, outOk = 0;
                    for (std::size_t i = 0; i < cube.size(); ++i) {
                        const bool pred = (sCube[i] * dCube[i] - eps) < 0;
                        if (cubeInside[i]) { ++in; inOk += pred; } else { ++out; outOk += !pred; }
                    }
                    row.signAccuracyInside = in ? double(inOk) / double(in) : kNaN;
                    row.signAccuracyOutside = out ? double(outOk) / double(out) : kNaN;
                } else {
                    row.signAccuracy = row.signAccuracyNear = kNaN;
                    row.signAccuracyInside = row.signAccuracyOutside = kNaN;
                }
                row.chamfer = kNaN;
                if (settings.chamferResolution > 0) {
                    const TriangleMesh z = zeroSet(band, dBand, eps);
                    if (z.triangles.empty() || !(meshArea(z) > 0)) {
                        report.warnings.push_back("density " + num(density) + ", eps " + num(eps) +
                                                  ": the cloud SDF has no zero set near the cloud "
                                                  "(no sign change): chamfer is nan");
                    } else {
                        const MeshSdf zsdf(z);
                        std::vector<double> a(surface.size());
                        parallelMap(interrupter, surface.size(), [&](std::size_t i) { a[i] = zsdf.unsignedDistance(surface[i]); });
                        const PointCloud zb = sampleSurfacePoints(z, settings.chamferSamples, settings.seed + 4004);
                        std::vector<double> b(zb.size());
                        parallelMap(interrupter, zb.size(), [&](std::size_t i) { b[i] = truth.unsignedDistance(zb[i]); });
                        row.chamfer = 0.5 * (mean(a) + mean(b));
                    }
                }
                row.seconds = buildSeconds + distSeconds + since(tRow);
                report.rows.push_back(row);
            }
        }
    }
    checkInterrupt(interrupter, 100);
    report.seconds = since(t0);
    return report;
}

EvalReport evaluateMeshFile(const std::string& path, const EvalSettings& settings,
                            openvdb::util::NullInterrupter* interrupter) {
    validate(settings);
    const TriangleMesh mesh = readMesh(path);
    return evaluateMesh(mesh, baseName(path), settings, interrupter);
}

}  // namespace cloudsdf
