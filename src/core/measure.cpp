// Stage 8: area, volume and leaf area of the eps-model (see measure.h and
// docs/area.md for the method and its measured error).
#include "cloudsdf/measure.h"

#include "cloudsdf/error.h"
#include "detail/cell_grid.h"
#include "cloudsdf/volume.h"
#include "detail/phase.h"
#include "detail/point_area.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <Eigen/Eigenvalues>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <optional>

namespace cloudsdf {

using namespace detail;  // the private helpers: src/detail/

namespace {

struct VertexInfo {
    Vec3 medial = Vec3::Zero();  // the vertex moved onto the sheet (thin vertices)
    Vec3 normal = Vec3::Zero();  // outward unit normal (the grid's gradient)
    Vec3 sheet = Vec3::Zero();   // the sheet's unit normal at `medial` (unoriented)
    double spread = 0;           // std. dev. of moved positions across the sheet, within eps
    bool thick = false;
};

// Points leaf area: the longest run (in eps) of f below the thick limit
// along a point's normal that it needs to know (point_area.h grades up to it).
constexpr double kPointDeepRunMax = 1.2;

// Signed volume of the closed polyhedron between triangle (v0 v1 v2),
// outward, and its moved copy (m0 m1 m2) beneath it.
double prismVolume(const Vec3 v[3], const Vec3 m[3]) {
    const Vec3 o = v[0];
    auto tet = [&](const Vec3& a, const Vec3& b, const Vec3& c) {
        return (a - o).dot((b - o).cross(c - o)) / 6.0;
    };
    double vol = tet(v[0], v[1], v[2]) + tet(m[0], m[2], m[1]);
    for (int e = 0; e < 3; ++e) {
        const int a = e, b = (e + 1) % 3;
        vol += tet(v[a], m[a], m[b]) + tet(v[a], m[b], v[b]);
    }
    return vol;
}

void accumulateBounds(PartMeasure& p, const Vec3& x, bool first) {
    if (first) {
        p.boundsMin = p.boundsMax = x;
    } else {
        p.boundsMin = p.boundsMin.cwiseMin(x);
        p.boundsMax = p.boundsMax.cwiseMax(x);
    }
}

// Steiner's formula for parallel surfaces, A(-eps) = A - 2 eps M + eps^2 K,
// per triangle: the eps-model's thick surface deflated back by eps, i.e. the
// scanned surface of the thick parts. M (integrated mean curvature) from the
// dihedral angles, 1/2 |e| theta_e per edge, half to each of its triangles;
// K (integrated Gaussian curvature) from the angle deficits, each corner's
// share 2 pi / valence - angle. Returns -2 eps M_t + eps^2 K_t per triangle.
std::vector<double> thickCurvatureTerms(const TriangleMesh& mesh, double eps) {
    const std::size_t nt = mesh.triangles.size();
    std::vector<double> term(nt, 0.0);
    std::vector<Vec3> normal(nt);
    for (std::size_t t = 0; t < nt; ++t) {
        const auto& f = mesh.triangles[t];
        const Vec3 n = (mesh.vertices[f[1]] - mesh.vertices[f[0]]).cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
        normal[t] = n.norm() > 0 ? Vec3(n.normalized()) : Vec3::Zero();
    }
    // each vertex's triangles (compressed rows): an edge's two triangles are
    // found among its first vertex's few
    const std::size_t nv = mesh.vertices.size();
    std::vector<int> valence(nv, 0);
    for (const auto& f : mesh.triangles)
        for (int k = 0; k < 3; ++k) ++valence[f[k]];
    std::vector<std::size_t> rowStart(nv + 1, 0);
    for (std::size_t v = 0; v < nv; ++v) rowStart[v + 1] = rowStart[v] + std::size_t(valence[v]);
    std::vector<std::size_t> fill(rowStart.begin(), rowStart.end() - 1);
    std::vector<std::size_t> faces(rowStart[nv]);
    for (std::size_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) faces[fill[mesh.triangles[t][k]]++] = t;
    // each triangle takes half of each of its edges' term (both triangles
    // of an edge find the same angle), in parallel
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t t = range.begin(); t != range.end(); ++t) {
            const auto& f = mesh.triangles[t];
            for (int e = 0; e < 3; ++e) {
                const int a = f[e], b = f[(e + 1) % 3];
                // the first triangle other than t that holds edge (b, a)
                std::size_t u = nt;
                for (std::size_t r = rowStart[a]; r != rowStart[a + 1] && u == nt; ++r) {
                    const std::size_t c = faces[r];
                    if (c == t) continue;
                    const auto& g = mesh.triangles[c];
                    for (int k = 0; k < 3; ++k)
                        if (g[k] == b && g[(k + 1) % 3] == a) u = c;
                }
                if (u == nt) continue;
                const Vec3 edge = mesh.vertices[b] - mesh.vertices[a];
                const double len = edge.norm();
                if (len <= 0) continue;
                const double theta = std::atan2(normal[t].cross(normal[u]).dot(edge / len), normal[t].dot(normal[u]));
                term[t] += -2 * eps * 0.25 * len * theta;  // -2 eps * (1/2 |e| theta) / 2
            }
        }
    });
    constexpr double kTwoPi = 6.283185307179586;
    for (std::size_t t = 0; t < nt; ++t) {
        const auto& f = mesh.triangles[t];
        for (int k = 0; k < 3; ++k) {
            const Vec3 p = mesh.vertices[f[k]];
            const Vec3 e1 = mesh.vertices[f[(k + 1) % 3]] - p, e2 = mesh.vertices[f[(k + 2) % 3]] - p;
            const double angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));
            term[t] += eps * eps * (kTwoPi / std::max(1, valence[f[k]]) - angle);
        }
    }
    return term;
}

// The sheet's normal at every thin vertex's moved position: the direction of
// least spread (principal component analysis) of the moved positions within
// eps of it. On the flat of a leaf that is the leaf's normal; at its rim,
// where the moved vertices spread across the (noisy) sheet's thickness, it is
// still the leaf's normal, not the rim's.
double sheetNormals(std::vector<VertexInfo>& info, double radius) {
    std::vector<Vec3> medial;  // of the thin vertices
    std::vector<std::size_t> vertex;
    for (std::size_t i = 0; i < info.size(); ++i)
        if (!info[i].thick) medial.push_back(info[i].medial), vertex.push_back(i);
    const CellGrid grid(medial, radius);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, medial.size(), 2048),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t m = range.begin(); m != range.end(); ++m) {
            VertexInfo& vi = info[vertex[m]];
            Vec3 sum = Vec3::Zero();
            Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
            int n = 0;
            grid.visit(medial[m], radius, [&](std::uint32_t, const Vec3& p, double) {
                const Vec3 d = p - medial[m];
                sum += d;
                outer += d * d.transpose();
                ++n;
                return true;
            });
            if (n < 6) {
                vi.sheet = vi.normal;
                continue;
            }
            const Vec3 mean = sum / n;
            const Eigen::Matrix3d cov = outer / n - mean * mean.transpose();
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
            vi.sheet = eig.eigenvectors().col(0);  // smallest eigenvalue first
            vi.spread = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
        }
    });
    double sum = 0;
    std::size_t n = 0;
    for (const VertexInfo& vi : info)
        if (!vi.thick) sum += vi.spread, ++n;
    return n ? sum / n : 0.0;
}

// Samples of the "sdf" grid at points in normalized units (one per thread).
class GridProbe {
public:
    /// zone: where a march may find f below the thick limit (deepZone), or
    /// null: anywhere
    explicit GridProbe(const openvdb::FloatGrid& grid, const openvdb::MaskGrid* zone = nullptr)
        : acc_(grid.getConstAccessor()), xform_(grid.transform()), dx_(grid.voxelSize()[0]),
          zone_(zone ? std::make_optional(zone->getConstAccessor()) : std::nullopt) {}
    /// False where no march from x within the zone's reach can see a value
    /// below its limit: the march's answer is known without it.
    bool mayGoDeep(const Vec3& x) const {
        if (!zone_) return true;
        const openvdb::Vec3d p = index(x);
        return zone_->isValueOn(openvdb::Coord(openvdb::math::Floor(p[0]), openvdb::math::Floor(p[1]),
                                               openvdb::math::Floor(p[2])));
    }
    /// Triquadratic: its error on the tight (radius eps) rims of a slab is
    /// O(dx^3) instead of trilinear's O(dx^2 / eps), which biased the moved
    /// rim by ~0.05 voxel.
    double fine(const Vec3& x) const {
        return double(openvdb::tools::QuadraticSampler::sample(acc_, index(x)));
    }
    double coarse(const Vec3& x) const { return double(openvdb::tools::BoxSampler::sample(acc_, index(x))); }
    /// Central differences of fine() over one voxel.
    Vec3 gradient(const Vec3& x) const {
        const openvdb::Vec3d p = index(x);
        Vec3 g;
        for (int k = 0; k < 3; ++k) {
            openvdb::Vec3d a = p, b = p;
            a[k] += 0.5;
            b[k] -= 0.5;
            g[k] = (double(openvdb::tools::QuadraticSampler::sample(acc_, a)) -
                    double(openvdb::tools::QuadraticSampler::sample(acc_, b))) / dx_;
        }
        return g;
    }
    /// The longest run of consecutive samples x + j step dir, j = 1 ..
    /// steps, where f (trilinear) is below `limit`, stopping at `enough`.
    int runBelowAlong(const Vec3& x, const Vec3& dir, int steps, double step, double limit, int enough) const {
        int below = 0, longest = 0;
        for (int j = 1; j <= steps && longest < enough; ++j) {
            below = coarse(x + (j * step) * dir) < limit ? below + 1 : 0;
            longest = std::max(longest, below);
        }
        return longest;
    }
    /// The least f at x (fine) and x + j step dir, j = 1 .. steps
    /// (trilinear), stopping once below `limit`.
    double minimumAlong(const Vec3& x, const Vec3& dir, int steps, double step, double limit) const {
        double fmin = fine(x);
        for (int j = 1; j <= steps && fmin >= limit; ++j) fmin = std::min(fmin, coarse(x + (j * step) * dir));
        return fmin;
    }

private:
    openvdb::Vec3d index(const Vec3& x) const { return xform_.worldToIndex(openvdb::Vec3d(x[0], x[1], x[2])); }
    openvdb::FloatGrid::ConstAccessor acc_;
    const openvdb::math::Transform& xform_;
    double dx_;
    std::optional<openvdb::MaskGrid::ConstAccessor> zone_;
};

// The voxels within `reach` voxels (in each axis) of a value below `limit`
// -- a voxel's or a tile's, active or not. A sample (trilinear or
// triquadratic) below the limit needs such a value among its support, so
// marches of that reach from outside this zone see none: on a plant, most
// of the surface (its leaves) is outside it. Null where the background
// itself lies below the limit.
openvdb::MaskGrid::Ptr deepZone(const openvdb::FloatGrid& grid, float limit, int reach) {
    if (!(grid.background() >= limit)) return nullptr;
    using LeafT = openvdb::FloatTree::LeafNodeType;
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    std::vector<char> deep(leaves.leafCount(), 0);
    leaves.foreach([&](const LeafT& leaf, std::size_t n) {
        const float* v = leaf.buffer().data();
        bool any = false;
        for (openvdb::Index k = 0; k < LeafT::SIZE; ++k) any |= v[k] < limit;
        deep[n] = any;
    });
    auto zone = openvdb::MaskGrid::create();
    auto acc = zone->getAccessor();
    for (std::size_t n = 0; n < deep.size(); ++n) {
        if (!deep[n]) continue;
        const LeafT& leaf = leaves.leaf(n);
        for (openvdb::Index k = 0; k < LeafT::SIZE; ++k)
            if (leaf.getValue(k) < limit) acc.setValueOn(leaf.offsetToGlobalCoord(k));
    }
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(it.getLeafDepth() - 1);  // the tiles above the leaves
    for (; it; ++it) {
        if (!(*it < limit)) continue;
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        zone->tree().fill(box, true, true);
    }
    if (reach > 0)
        openvdb::tools::dilateActiveValues(zone->tree(), reach, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::EXPAND_TILES);
    return zone;
}

void addPart(PartMeasure& into, const PartMeasure& p, bool first) {
    into.area += p.area;
    into.volume += p.volume;
    into.thinArea += p.thinArea;
    into.thickArea += p.thickArea;
    into.thinVolume += p.thinVolume;
    into.thickAreaCore += p.thickAreaCore;
    into.leafArea += p.leafArea;
    into.leafAreaMedial += p.leafAreaMedial;
    into.leafAreaSteiner += p.leafAreaSteiner;
    into.leafAreaPoints += p.leafAreaPoints;
    into.triangles += p.triangles;
    into.thinTriangles += p.thinTriangles;
    accumulateBounds(into, p.boundsMin, first);
    accumulateBounds(into, p.boundsMax, false);
}

// Per component sums over triangles, in triangle order (deterministic).
// `vertexInfo` empty: no thin/thick split. `pointArea`: the leaf area counted
// from the points per component (meshComponents' labels), empty: none.
// `label`, `count`: meshComponents' labels of the triangles.
// `medial`: the sheet normals are known (sheetNormals), so is the medial estimate.
AreaMeasure measureTriangles(const TriangleMesh& mesh, const std::vector<int>& label, int count,
                             const std::vector<VertexInfo>& vertexInfo, double eps, LeafAreaMethod leafMethod,
                             bool medial, const std::vector<double>& pointArea = {}) {
    AreaMeasure out;
    std::vector<PartMeasure> parts(count);
    std::vector<bool> seen(count, false);
    std::vector<Vec3> origin(count);  // a local origin per component, against cancellation
    {
        std::vector<bool> set(count, false);
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            const int c = label[t];
            if (!set[c]) origin[c] = mesh.vertices[mesh.triangles[t][0]];
            set[c] = true;
        }
    }
    const bool split = !vertexInfo.empty();
    const std::vector<double> core = split ? thickCurvatureTerms(mesh, eps) : std::vector<double>();
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        const int c = label[t];
        PartMeasure& p = parts[c];
        const Vec3 v[3] = {mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]};
        const Vec3 av = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]);
        const double a = av.norm();
        const Vec3 o = origin[c];
        p.area += a;
        p.volume += (v[0] - o).dot((v[1] - o).cross(v[2] - o)) / 6.0;
        ++p.triangles;
        for (int k = 0; k < 3; ++k) accumulateBounds(p, v[k], !seen[c] && k == 0);
        seen[c] = true;
        if (!split) continue;
        const VertexInfo* vi[3] = {&vertexInfo[tri[0]], &vertexInfo[tri[1]], &vertexInfo[tri[2]]};
        if (vi[0]->thick || vi[1]->thick || vi[2]->thick || a <= 0) {
            p.thickAreaCore += a + core[t];
            continue;
        }
        const Vec3 m[3] = {vi[0]->medial, vi[1]->medial, vi[2]->medial};
        p.thinArea += a;
        if (medial) {
            // project the moved triangle onto the sheet's tangent plane (normal
            // oriented to the triangle's side): the rim's images, a band across
            // the sheet's noisy thickness, then add nothing
            const Vec3 am = 0.5 * (m[1] - m[0]).cross(m[2] - m[0]);
            Vec3 ns = Vec3::Zero();
            for (int k = 0; k < 3; ++k) ns += vi[k]->sheet.dot(av) >= 0 ? vi[k]->sheet : Vec3(-vi[k]->sheet);
            ns = ns.norm() > 0 ? Vec3(ns.normalized()) : Vec3(av / a);
            p.leafAreaMedial += 0.5 * am.dot(ns);
        }
        p.thinVolume += prismVolume(v, m);
        ++p.thinTriangles;
    }
    for (PartMeasure& p : parts) {
        if (split) {
            p.thickArea = p.area - p.thinArea;
            p.leafAreaSteiner = eps > 0 ? p.thinVolume / eps - 0.5 * p.thinArea : 0.0;
            const std::size_t c = std::size_t(&p - parts.data());
            p.leafAreaPoints = c < pointArea.size() ? pointArea[c] : 0.0;
            p.leafArea = leafMethod == LeafAreaMethod::Medial    ? p.leafAreaMedial
                         : leafMethod == LeafAreaMethod::Steiner ? p.leafAreaSteiner
                                                                 : p.leafAreaPoints;
        } else {
            p.thickArea = p.area;
        }
    }
    // largest area first; ties by first triangle (the label order)
    std::vector<int> order(count);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return parts[a].area > parts[b].area; });
    for (int i = 0; i < count; ++i) {
        out.components.push_back(parts[order[i]]);
        addPart(out.total, parts[order[i]], i == 0);
    }
    out.eps = eps;
    out.hasThickness = split;
    return out;
}


}  // namespace

const char* leafAreaMethodName(LeafAreaMethod method) {
    switch (method) {
        case LeafAreaMethod::Points: return "points";
        case LeafAreaMethod::Medial: return "medial";
        case LeafAreaMethod::Steiner: return "steiner";
    }
    return "?";
}

AreaMeasure measureMesh(const TriangleMesh& mesh) {
    if (mesh.triangles.empty()) throw InputError("the mesh has no triangles");
    const auto start = std::chrono::steady_clock::now();
    std::vector<int> label;
    const int count = meshComponents(mesh, label);
    AreaMeasure m = measureTriangles(mesh, label, count, {}, 0.0, LeafAreaMethod::Medial, false);
    m.scale = 1.0;
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return m;
}

namespace {

void checkMeasurable(const SdfVolume& volume, const MeasureSettings& settings) {
    if (!volume.grid) throw InputError("volume has no \"sdf\" grid");
    if (!(settings.thickDepth > 0) || !std::isfinite(settings.thickDepth))
        throw ValueError("thickDepth must be positive");
    if (!(settings.pointRadius > 0) || !std::isfinite(settings.pointRadius))
        throw ValueError("pointRadius must be positive");
    const double eps = volume.info.eps();
    if (!(eps > 0) || !std::isfinite(eps))
        throw InputError("the volume's eps is " + std::to_string(eps) +
                         ": leaf area needs the eps-model of eq. (1) with eps > 0");
    if (!(volume.info.scale > 0) || !std::isfinite(volume.info.scale))
        throw InputError("volume metadata has an invalid scale");
    if (!volume.grid->hasUniformVoxels()) throw InputError("the volume's voxels are not cubic");
}

/// The inward marches that tell thin from thick surface, in steps of half a voxel.
struct Marches {
    double depthLimit = 0;  ///< f below it is a thick part's deep inside
    double step = 0;
    int steps = 0;          ///< a mesh vertex's march
    int enough = 0;         ///< steps below the limit that make a point thick
    int pointSteps = 0;     ///< a cloud point's march

    Marches(const MeasureSettings& settings, double eps, double dx) {
        depthLimit = -(1.0 + settings.thickDepth) * eps;
        step = 0.5 * dx;
        // march far enough to reach the threshold through a noisy, obliquely
        // hit thick wall: (1 + thickDepth) eps, + eps / 2, + 2 voxels
        steps = int(std::ceil(((1.5 + settings.thickDepth) * eps + 2 * dx) / step));
        // A point on a solid's surface reaches the solid's deep inside (f
        // below the limit) within thickDepth eps, + 2 voxels for noise, and f
        // stays that low for a while; how long (up to kPointDeepRunMax eps)
        // grades the point from thin to thick (src/detail/point_area.h).
        enough = int(std::ceil(kPointDeepRunMax * eps / step));
        pointSteps = int(std::ceil((settings.thickDepth * eps + 2 * dx) / step)) + enough - 1;
    }
    /// Voxels the deep zone must cover: the longer march, + 2 voxels (a
    /// sample's support lies within 2 of the voxel its march starts in).
    int zoneReach(double dx) const { return int(std::ceil(std::max(steps, pointSteps) * step / dx)) + 2; }
};

/// Per vertex: the outward normal from the grid, thin or thick by the march
/// inward, and the vertex moved onto the sheet.
std::vector<VertexInfo> classifyVertices(const TriangleMesh& mesh, const openvdb::FloatGrid& grid,
                                         const openvdb::MaskGrid* zone, const Marches& marches, double eps,
                                         openvdb::util::NullInterrupter* interrupter) {
    // Area-weighted normals, the fallback where the grid's gradient vanishes.
    std::vector<Vec3> meshNormal(mesh.vertices.size(), Vec3::Zero());
    for (const auto& t : mesh.triangles) {
        const Vec3 n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                           .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
        for (int k = 0; k < 3; ++k) meshNormal[t[k]] += n;
    }
    std::vector<VertexInfo> info(mesh.vertices.size());
    parallelPhase(interrupter, "Classifying thin and thick surface", mesh.vertices.size(), 4096,
                  [&](std::size_t begin, std::size_t end) {
        const GridProbe probe(grid, zone);
        for (std::size_t i = begin; i != end; ++i) {
            const Vec3& x = mesh.vertices[i];
            const Vec3 g = probe.gradient(x);
            const double f0 = probe.fine(x);
            Vec3 n;
            if (g.norm() > 0.2) {
                n = g.normalized();
            } else {
                n = meshNormal[i].norm() > 0 ? meshNormal[i].normalized() : Vec3(0, 0, 1);
            }
            info[i].thick = probe.mayGoDeep(x) &&
                            probe.minimumAlong(x, -n, marches.steps, marches.step, marches.depthLimit) <
                                marches.depthLimit;
            info[i].normal = n;
            // f = dist - eps: the sheet point nearest x lies eps + f(x) below it.
            info[i].medial = x - (eps + f0) * n;
        }
    });
    return info;
}

/// The points estimator: the cloud's thin points and the area each stands for.
PointAreaResult countLeafPoints(const SdfVolume& volume, const TriangleMesh& mesh,
                                const std::vector<VertexInfo>& info, const std::vector<int>& label, int count,
                                const openvdb::MaskGrid* zone, const Marches& marches,
                                const MeasureSettings& settings, openvdb::util::NullInterrupter* interrupter) {
    const double eps = volume.info.eps();
    std::vector<SheetVertex> sheet(mesh.vertices.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) sheet[mesh.triangles[t][k]].component = label[t];
    for (std::size_t i = 0; i < info.size(); ++i) sheet[i].medial = info[i].medial;
    // an accessor per thread
    tbb::enumerable_thread_specific<GridProbe> probes(std::cref(*volume.grid), zone);
    ModelProbe model;
    model.deepRun = [&](const Vec3& x, const Vec3& dir) {
        const GridProbe& probe = probes.local();
        if (!probe.mayGoDeep(x)) return 0.0;
        return probe.runBelowAlong(x, dir, marches.pointSteps, marches.step, marches.depthLimit, marches.enough) *
               marches.step / eps;
    };
    model.inside = [&](const Vec3& x) { return probes.local().coarse(x) < 0; };
    return pointLeafArea(volume.cloudPoints, model, sheet, count, settings.pointRadius * eps, eps, interrupter);
}

/// keepMesh: the mesh, which triangles are thin, the sheet points.
void keepMesh(AreaMeasure& m, const TriangleMesh& mesh, const std::vector<VertexInfo>& info) {
    m.thin.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        m.thin[t] = !(info[tri[0]].thick || info[tri[1]].thick || info[tri[2]].thick);
    }
    m.medial.resize(mesh.vertices.size());
    for (std::size_t i = 0; i < info.size(); ++i) m.medial[i] = info[i].medial;
    m.mesh = mesh;
}

/// MeasureMethod::LevelSet: S and V from OpenVDB's smeared delta; the thin
/// quantities stay the mesh's, the thick area takes the difference.
void measureByLevelSet(AreaMeasure& m, const openvdb::FloatGrid& grid, openvdb::util::NullInterrupter* interrupter) {
    openvdb::tools::LevelSetMeasure<openvdb::FloatGrid, openvdb::util::NullInterrupter> lsm(grid, interrupter);
    const double area = lsm.area(true), vol = lsm.volume(true);
    if (interrupter && interrupter->wasInterrupted()) throw Interrupted();
    m.total.area = area;
    m.total.volume = vol;
    m.total.thickArea = area - m.total.thinArea;
}

}  // namespace

AreaMeasure measureVolume(const SdfVolume& volume, const MeasureSettings& settings,
                          openvdb::util::NullInterrupter* interrupter) {
    const auto start = std::chrono::steady_clock::now();
    checkMeasurable(volume, settings);
    const double eps = volume.info.eps();
    const openvdb::FloatGrid& grid = *volume.grid;
    const double dx = grid.voxelSize()[0];

    MeshSettings ms;
    ms.iso = 0.0;
    ms.adaptivity = settings.adaptivity;
    ms.normalized = true;
    const TriangleMesh mesh =  // normalized units
        serialPhase(interrupter, "Extracting the surface", [&] { return extractMesh(volume, ms); });

    const Marches marches(settings, eps, dx);
    const auto zone = serialPhase(interrupter, "Finding the deep inside", [&] {
        return deepZone(grid, float(marches.depthLimit), marches.zoneReach(dx));
    });
    std::vector<VertexInfo> info = classifyVertices(mesh, grid, zone.get(), marches, eps, interrupter);

    std::vector<double> pointArea;
    PointAreaResult counted;
    std::vector<int> label;
    const int count = serialPhase(interrupter, "Labelling components", [&] { return meshComponents(mesh, label); });
    if (settings.leafMethod == LeafAreaMethod::Points && !volume.cloudPoints.empty()) {
        counted = countLeafPoints(volume, mesh, info, label, count, zone.get(), marches, settings, interrupter);
        // no leaf wide enough to measure the density in: nothing to count against
        if (counted.interiorPoints > 0) pointArea = counted.area;
    }
    // a volume without the cloud (an older file, an ideal test volume) or
    // without a measurable density: medial
    const LeafAreaMethod leafMethod = settings.leafMethod == LeafAreaMethod::Points && pointArea.empty()
                                          ? LeafAreaMethod::Medial
                                          : settings.leafMethod;
    // the medial estimate needs the sheet's normal at every thin vertex
    // (~8% of the time with the points estimator): only when it is the
    // answer or asked for
    const bool medial = leafMethod == LeafAreaMethod::Medial || settings.compareEstimators;
    double layer = 0;
    if (medial) layer = serialPhase(interrupter, "Sheet normals", [&] { return sheetNormals(info, eps); });
    AreaMeasure m = serialPhase(interrupter, "Measuring triangles", [&] {
        return measureTriangles(mesh, label, count, info, eps, leafMethod, medial, pointArea);
    });
    m.hasMedial = medial;
    m.leafMethod = leafMethod;
    m.pointsCounted = counted.thinPoints;
    m.pointsInterior = counted.interiorPoints;
    m.pointDensity = counted.meanDensity;
    m.pointNoise = counted.noise;
    m.scale = volume.info.scale;
    m.sheetSpread = layer;
    if (settings.keepMesh) keepMesh(m, mesh, info);
    if (settings.method == MeasureMethod::LevelSet) measureByLevelSet(m, grid, interrupter);
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return m;
}

}  // namespace cloudsdf
