#include "cloudsdf/eval.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/render.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>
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

std::string num(double v, int precision = 6) {
    if (std::isnan(v)) return "nan";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    return buf;
}

inline double unit(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

std::string baseName(const std::string& path) {
    const auto slash = path.find_last_of('/');
    return slash == std::string::npos ? path : path.substr(slash + 1);
}

void checkInterrupt(openvdb::util::NullInterrupter* interrupter, int percent) {
    if (interrupter && interrupter->wasInterrupted(percent)) throw Interrupted();
}

/// f(i) for i in [0, n), in parallel; each result lands at its own index.
template <class F>
void parallelMap(std::size_t n, F&& f) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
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

TriangleMesh toMesh(const std::vector<openvdb::Vec3s>& points,
                    const std::vector<openvdb::Vec3I>& tris,
                    const std::vector<openvdb::Vec4I>& quads) {
    TriangleMesh m;
    m.vertices.reserve(points.size());
    for (const auto& p : points) m.vertices.emplace_back(p.x(), p.y(), p.z());
    for (const auto& t : tris) m.triangles.push_back({int(t[0]), int(t[1]), int(t[2])});
    for (const auto& q : quads) {
        m.triangles.push_back({int(q[0]), int(q[1]), int(q[2])});
        m.triangles.push_back({int(q[0]), int(q[2]), int(q[3])});
    }
    return m;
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
    const PointCloud& surface = sdf.surfacePoints();
    openvdb::MaskGrid coarse;
    {
        auto acc = coarse.getAccessor();
        for (const Vec3& p : surface) {
            const openvdb::Coord ijk =
                band.transform->worldToIndexCellCentered(openvdb::Vec3d(p.x(), p.y(), p.z()));
            acc.setValueOn(openvdb::Coord(ijk.x() >> 3, ijk.y() >> 3, ijk.z() >> 3));
        }
        const int leaves = int(std::ceil((reach / voxel + 1.0) / 8.0));
        openvdb::tools::dilateActiveValues(coarse.tree(), leaves,
                                           openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::IGNORE_TILES);
    }
    std::vector<openvdb::Coord> leafOrigins;
    for (auto it = coarse.cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        leafOrigins.emplace_back(c.x() * 8, c.y() * 8, c.z() * 8);  // not << 3: c may be negative
    }
    std::sort(leafOrigins.begin(), leafOrigins.end(),
              [](const openvdb::Coord& a, const openvdb::Coord& b) { return a < b; });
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
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);
    return toMesh(points, tris, quads);
}

}  // namespace

TriangleMesh normalizeMesh(const TriangleMesh& mesh) {
    if (mesh.vertices.empty()) throw InputError("the mesh has no vertices");
    const Normalization n = fitUnitSphere(mesh.vertices);
    TriangleMesh out = mesh;
    for (Vec3& v : out.vertices) v = n.apply(v);
    return out;
}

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
    if (report.signedTruth) parallelMap(cube.size(), [&](std::size_t i) { cubeInside[i] = truth.inside(cube[i]); });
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
        parallelMap(candidates.size(), [&](std::size_t i) { sd[i] = truth(candidates[i]); });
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
        parallelMap(surface.size(), [&](std::size_t i) { sSurface[i] = static_cast<signed char>(sdf.sign(surface[i])); });
        if (report.signedTruth) {
            parallelMap(cube.size(), [&](std::size_t i) { sCube[i] = static_cast<signed char>(sdf.sign(cube[i])); });
            parallelMap(near.size(), [&](std::size_t i) { sNear[i] = static_cast<signed char>(sdf.sign(near[i])); });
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
            parallelMap(surface.size(), [&](std::size_t i) { dSurface[i] = dist(surface[i]); });
            if (report.signedTruth) {
                parallelMap(cube.size(), [&](std::size_t i) { dCube[i] = dist(cube[i]); });
                parallelMap(near.size(), [&](std::size_t i) { dNear[i] = dist(near[i]); });
            }
            std::vector<float> dBand(band.positions.size());
            parallelMap(band.positions.size(), [&](std::size_t i) { dBand[i] = float(dist(band.positions[i])); });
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
                        parallelMap(surface.size(), [&](std::size_t i) { a[i] = zsdf.unsignedDistance(surface[i]); });
                        const PointCloud zb = sampleSurfacePoints(z, settings.chamferSamples, settings.seed + 4004);
                        std::vector<double> b(zb.size());
                        parallelMap(zb.size(), [&](std::size_t i) { b[i] = truth.unsignedDistance(zb[i]); });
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

// ---------------------------------------------------------------------------
// output

namespace {
std::string csvField(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}
}  // namespace

std::string evalCsv(const EvalReport& report) {
    std::ostringstream out;
    out << "mesh,density,points,eps,distance,surface_error_mean,surface_error_p90,chamfer,"
           "sign_accuracy,sign_accuracy_near,surface_fraction,seconds\n";
    for (const EvalRow& r : report.rows)
        out << csvField(r.mesh) << ',' << num(r.density) << ',' << r.points << ',' << num(r.eps)
            << ',' << distanceModeName(r.distance) << ',' << num(r.surfaceErrorMean) << ','
            << num(r.surfaceErrorP90) << ',' << num(r.chamfer) << ',' << num(r.signAccuracy)
            << ',' << num(r.signAccuracyNear) << ',' << num(r.surfaceFraction) << ','
            << num(r.seconds, 4) << '\n';
    return out.str();
}

void writeEvalCsv(const std::string& path, const EvalReport& report) {
    AtomicFile file(path);
    {
        std::ofstream out(file.tempPath(), std::ios::binary);
        out << evalCsv(report);
        out.flush();
        if (!out) throw IoError("cannot write " + path);
    }
    file.commit();
}

std::string evalTable(const EvalReport& report) {
    std::ostringstream out;
    char line[512];
    out << report.mesh << ": " << report.topology.describe() << ", normalized area "
        << num(report.area, 4) << "\n";
    std::snprintf(line, sizeof line, "%8s %7s %5s %5s %9s %7s %9s %7s %8s %6s %6s %6s %6s %6s %7s\n",
                  "density", "points", "eps", "dist", "err_mean", "err_%", "err_p90", "p90_%",
                  "chamfer", "sign", "in", "out", "near", "P_s/P", "seconds");
    out << line;
    for (const EvalRow& r : report.rows) {
        auto pct = [](double v) { return std::isnan(v) ? std::string("nan") : num(100.0 * v, 3); };
        std::snprintf(line, sizeof line,
                      "%8g %7zu %5g %5s %9.5f %6.3f%% %9.5f %6.3f%% %8.5f %6s %6s %6s %6s %6.3f %7.2f\n",
                      r.density, r.points, r.eps, distanceModeName(r.distance), r.surfaceErrorMean,
                      100.0 * r.surfaceErrorMean / kObjectSize, r.surfaceErrorP90,
                      100.0 * r.surfaceErrorP90 / kObjectSize, r.chamfer,
                      pct(r.signAccuracy).c_str(), pct(r.signAccuracyInside).c_str(),
                      pct(r.signAccuracyOutside).c_str(), pct(r.signAccuracyNear).c_str(),
                      r.surfaceFraction, r.seconds);
        out << line;
    }
    out << "sign: cube points (in, out: inside and outside apart), near: within "
        << "the near band, in %; err_% = error / object size (2); total " << num(report.seconds, 3)
        << " s\n";
    return out.str();
}

std::string evalJson(const EvalReport& report) {
    using nlohmann::json;
    auto val = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
    json j;
    j["mesh"] = report.mesh;
    j["area"] = report.area;
    j["signed_truth"] = report.signedTruth;
    j["topology"] = {{"vertices", report.topology.vertices},
                     {"triangles", report.topology.triangles},
                     {"boundary_edges", report.topology.boundaryEdges},
                     {"non_manifold_edges", report.topology.nonManifoldEdges},
                     {"inconsistent_edges", report.topology.inconsistentEdges},
                     {"watertight", report.topology.watertight()}};
    j["warnings"] = report.warnings;
    j["seconds"] = report.seconds;
    json rows = json::array();
    for (const EvalRow& r : report.rows)
        rows.push_back({{"mesh", r.mesh},
                        {"density", r.density},
                        {"points", r.points},
                        {"eps", r.eps},
                        {"distance", distanceModeName(r.distance)},
                        {"surface_error_mean", val(r.surfaceErrorMean)},
                        {"surface_error_p90", val(r.surfaceErrorP90)},
                        {"chamfer", val(r.chamfer)},
                        {"sign_accuracy", val(r.signAccuracy)},
                        {"sign_accuracy_near", val(r.signAccuracyNear)},
                        {"sign_accuracy_inside", val(r.signAccuracyInside)},
                        {"sign_accuracy_outside", val(r.signAccuracyOutside)},
                        {"surface_fraction", val(r.surfaceFraction)},
                        {"seconds", r.seconds}});
    j["rows"] = rows;
    return j.dump(2);
}

// ---------------------------------------------------------------------------
// the plot

namespace {

void fillRect(Image& im, int x0, int y0, int x1, int y1, const std::uint8_t* c) {
    for (int y = std::max(0, y0); y <= std::min(im.height - 1, y1); ++y)
        for (int x = std::max(0, x0); x <= std::min(im.width - 1, x1); ++x) im.set(x, y, c[0], c[1], c[2]);
}

void drawLine(Image& im, double x0, double y0, double x1, double y1, const std::uint8_t* c, int thick) {
    const int steps = int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
    for (int i = 0; i <= steps; ++i) {
        const double t = double(i) / steps;
        const int x = int(std::lround(x0 + t * (x1 - x0))), y = int(std::lround(y0 + t * (y1 - y0)));
        fillRect(im, x - thick / 2, y - thick / 2, x + (thick - 1) / 2, y + (thick - 1) / 2, c);
    }
}

double niceStep(double range, int targetTicks) {
    const double raw = range / std::max(1, targetTicks);
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
        if (m * mag >= raw) return m * mag;
    return 10 * mag;
}

std::string tickLabel(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
    return buf;
}

}  // namespace

void writeEvalPlot(const std::string& path, const EvalReport& report, const PlotSettings& ps) {
    if (report.rows.empty()) throw ValueError("nothing to plot: the report has no rows");
    if (ps.width < 200 || ps.height < 150 || ps.width > 8192 || ps.height > 8192)
        throw ValueError("plot size must be 200x150 .. 8192x8192");
    Image im(ps.width, ps.height, 255, 255, 255);
    const int scale = std::max(1, std::min(ps.width, ps.height) / 280);
    const int charH = 7 * scale;
    const int left = 12 * scale + charH + 6 * 6 * scale, right = ps.width - 14 * scale;
    const int top = 3 * charH, bottom = ps.height - 4 * charH;

    // data ranges: x = log10(density), y = mean error in % of the object size
    double xmin = 1e300, xmax = -1e300, ymax = 0;
    for (const EvalRow& r : report.rows) {
        xmin = std::min(xmin, std::log10(r.density));
        xmax = std::max(xmax, std::log10(r.density));
        if (std::isfinite(r.surfaceErrorMean)) ymax = std::max(ymax, 100.0 * r.surfaceErrorMean / kObjectSize);
    }
    xmin = std::floor(xmin);
    xmax = std::max(std::ceil(xmax), xmin + 1);
    ymax = std::max(ymax, 2.5) * 1.08;  // keep the paper's band in view
    const double ystep = niceStep(ymax, 6);
    ymax = std::ceil(ymax / ystep) * ystep;
    auto px = [&](double lx) { return left + (lx - xmin) / (xmax - xmin) * (right - left); };
    auto py = [&](double y) { return bottom - y / ymax * (bottom - top); };

    const std::uint8_t black[3] = {0, 0, 0}, grid[3] = {225, 225, 225}, band[3] = {236, 236, 246};
    // the paper's range, 1% to 2.5% of the object size
    fillRect(im, left, int(py(2.5)), right, int(py(1.0)), band);
    drawText(im, left + 4 * scale, int(py(2.5)) + 2 * scale, "PAPER 1-2.5%", scale, 120, 120, 160);
    // grid, ticks and labels
    for (double y = 0; y <= ymax + 1e-9; y += ystep) {
        const int yy = int(std::lround(py(y)));
        if (y > 0) drawLine(im, left, yy, right, yy, grid, 1);
        drawLine(im, left - 4 * scale, yy, left, yy, black, std::max(1, scale / 2));
        const std::string label = tickLabel(y);
        drawText(im, left - 6 * scale - textWidth(label, scale), yy - charH / 2, label, scale, 0, 0, 0);
    }
    for (int e = int(xmin); e <= int(xmax); ++e) {
        const int xx = int(std::lround(px(e)));
        drawLine(im, xx, top, xx, bottom, grid, 1);
        for (int m = 2; m < 10 && e < int(xmax); ++m) {
            const int xm = int(std::lround(px(e + std::log10(double(m)))));
            drawLine(im, xm, bottom, xm, bottom + 2 * scale, black, 1);
        }
        drawLine(im, xx, bottom, xx, bottom + 4 * scale, black, std::max(1, scale / 2));
        const std::string label = tickLabel(std::pow(10.0, e));
        drawText(im, xx - textWidth(label, scale) / 2, bottom + 6 * scale, label, scale, 0, 0, 0);
    }
    drawLine(im, left, top, left, bottom, black, std::max(1, scale / 2));
    drawLine(im, left, bottom, right, bottom, black, std::max(1, scale / 2));
    const std::string xlabel = "DENSITY (POINTS / UNIT AREA)";
    drawText(im, (left + right - textWidth(xlabel, scale)) / 2, bottom + 6 * scale + charH + 4 * scale,
             xlabel, scale, 0, 0, 0);
    const std::string ylabel = "SURFACE ERROR (% OF SIZE)";
    drawText(im, 4 * scale, (top + bottom + textWidth(ylabel, scale)) / 2, ylabel, scale, 0, 0, 0, true);
    const std::string title = "MEAN SURFACE ERROR VS DENSITY: " + report.mesh;
    drawText(im, (ps.width - textWidth(title, scale)) / 2, charH, title, scale, 0, 0, 0);

    // one line per (eps, distance), in the order the rows first name them
    static const std::uint8_t palette[][3] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44},
                                              {148, 103, 189}, {255, 127, 14}, {23, 190, 207}};
    std::vector<std::pair<double, DistanceMode>> series;
    for (const EvalRow& r : report.rows) {
        const auto key = std::make_pair(r.eps, r.distance);
        if (std::find(series.begin(), series.end(), key) == series.end()) series.push_back(key);
    }
    for (std::size_t s = 0; s < series.size(); ++s) {
        const std::uint8_t* c = palette[s % 6];
        std::vector<std::pair<double, double>> pts;
        for (const EvalRow& r : report.rows)
            if (r.eps == series[s].first && r.distance == series[s].second && std::isfinite(r.surfaceErrorMean))
                pts.emplace_back(px(std::log10(r.density)), py(100.0 * r.surfaceErrorMean / kObjectSize));
        std::sort(pts.begin(), pts.end());
        for (std::size_t i = 1; i < pts.size(); ++i)
            drawLine(im, pts[i - 1].first, pts[i - 1].second, pts[i].first, pts[i].second, c, 2 * scale);
        for (const auto& p : pts)
            fillRect(im, int(p.first) - 2 * scale, int(p.second) - 2 * scale, int(p.first) + 2 * scale,
                     int(p.second) + 2 * scale, c);
        // legend, top right
        char label[64];
        std::snprintf(label, sizeof label, "EPS=%g %s", series[s].first, distanceModeName(series[s].second));
        const int ly = top + 4 * scale + int(s) * (charH + 4 * scale);
        const int lx = right - textWidth(label, scale) - 16 * scale;
        fillRect(im, lx - 14 * scale, ly + charH / 2 - scale, lx - 4 * scale, ly + charH / 2 + scale, c);
        drawText(im, lx, ly, label, scale, c[0], c[1], c[2]);
    }
    writePng(path, im);
}

}  // namespace cloudsdf
