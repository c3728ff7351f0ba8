// Measures and samples of a triangle mesh (mesh.h, "Mesh utilities"):
// topology, area, enclosed volume, components, the unit-sphere fit, and
// area-uniform sampling. Plain loops over TriangleMesh; no OpenVDB, no OpenMesh.
#include "cloudsdf/mesh.h"

#include "cloudsdf/error.h"
#include "cloudsdf/normalize.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <sstream>
#include <unordered_map>

namespace cloudsdf {

// ---------------------------------------------------------------------------
// topology

std::string MeshTopology::describe() const {
    if (triangles == 0) return "no triangles";
    if (watertight()) {
        std::ostringstream s;
        s << "watertight (" << triangles << " triangles";
        if (degenerateTriangles) s << ", " << degenerateTriangles << " degenerate";
        s << ")";
        return s.str();
    }
    std::ostringstream s;
    s << "not watertight:";
    const char* sep = " ";
    if (boundaryEdges) { s << sep << boundaryEdges << " boundary edges"; sep = ", "; }
    if (nonManifoldEdges) { s << sep << nonManifoldEdges << " non-manifold edges"; sep = ", "; }
    if (inconsistentEdges) { s << sep << inconsistentEdges << " inconsistently oriented edges"; }
    return s.str();
}

MeshTopology checkTopology(const TriangleMesh& mesh) {
    MeshTopology t;
    t.vertices = mesh.vertices.size();
    t.triangles = mesh.triangles.size();
    // key: (min,max) vertex pair; value: count of uses, and the sum of
    // directions (+1 for min->max, -1 for max->min).
    struct Use { int count = 0; int direction = 0; };
    std::unordered_map<std::uint64_t, Use> edges;
    edges.reserve(mesh.triangles.size() * 2);
    const auto nv = std::int64_t(mesh.vertices.size());
    for (const auto& tri : mesh.triangles) {
        bool bad = false;
        for (int k = 0; k < 3; ++k) bad |= tri[k] < 0 || tri[k] >= nv;
        if (bad || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            ++t.degenerateTriangles;
            continue;
        }
        const Vec3& a = mesh.vertices[tri[0]];
        const Vec3& b = mesh.vertices[tri[1]];
        const Vec3& c = mesh.vertices[tri[2]];
        if ((b - a).cross(c - a).squaredNorm() == 0) ++t.degenerateTriangles;
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t i = std::uint32_t(tri[k]), j = std::uint32_t(tri[(k + 1) % 3]);
            const std::uint64_t key = (std::uint64_t(std::min(i, j)) << 32) | std::max(i, j);
            Use& u = edges[key];
            ++u.count;
            u.direction += i < j ? 1 : -1;
        }
    }
    for (const auto& e : edges) {
        if (e.second.count == 1) ++t.boundaryEdges;
        else if (e.second.count > 2) ++t.nonManifoldEdges;
        else if (e.second.direction != 0) ++t.inconsistentEdges;
    }
    return t;
}

double meshArea(const TriangleMesh& mesh) {
    double area = 0;
    const auto nv = std::int64_t(mesh.vertices.size());
    for (const auto& tri : mesh.triangles) {
        if (tri[0] < 0 || tri[1] < 0 || tri[2] < 0 || tri[0] >= nv || tri[1] >= nv || tri[2] >= nv)
            continue;
        const Vec3& a = mesh.vertices[tri[0]];
        area += 0.5 * (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).norm();
    }
    return area;
}

// ---------------------------------------------------------------------------
// volume and components

namespace {
int findRoot(std::vector<int>& parent, int i) {
    while (parent[i] != i) {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    return i;
}

}  // namespace

double meshVolume(const TriangleMesh& mesh) {
    if (mesh.vertices.empty()) return 0;
    const Vec3 o = mesh.vertices[0];
    double sum = 0;
    for (const auto& t : mesh.triangles)
        sum += (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
    return sum / 6.0;
}

int meshComponents(const TriangleMesh& mesh, std::vector<int>& label) {
    std::vector<int> parent(mesh.vertices.size());
    std::iota(parent.begin(), parent.end(), 0);
    for (const auto& t : mesh.triangles) {
        const int r0 = findRoot(parent, t[0]);
        for (int k = 1; k < 3; ++k) {
            const int r = findRoot(parent, t[k]);
            if (r != r0) parent[r] = r0;
        }
    }
    std::vector<int> id(mesh.vertices.size(), -1);
    label.assign(mesh.triangles.size(), -1);
    int count = 0;
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
        const int r = findRoot(parent, mesh.triangles[i][0]);
        if (id[r] < 0) id[r] = count++;
        label[i] = id[r];
    }
    return count;
}

TriangleMesh normalizeMesh(const TriangleMesh& mesh) {
    if (mesh.vertices.empty()) throw InputError("the mesh has no vertices");
    const Normalization n = fitUnitSphere(mesh.vertices);
    TriangleMesh out = mesh;
    for (Vec3& v : out.vertices) v = n.apply(v);
    return out;
}

// ---------------------------------------------------------------------------
// sampling

namespace {
// [0,1) from 53 random bits: the same on every standard library.
inline double unit(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }
}  // namespace

PointCloud sampleSurfacePoints(const TriangleMesh& mesh, std::size_t count,
                               std::uint64_t seed, std::vector<int>* faces) {
    const auto nv = std::int64_t(mesh.vertices.size());
    std::vector<double> cdf;
    std::vector<int> triIndex;
    double total = 0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        if (tri[0] < 0 || tri[1] < 0 || tri[2] < 0 || tri[0] >= nv || tri[1] >= nv || tri[2] >= nv)
            continue;
        const Vec3& a = mesh.vertices[tri[0]];
        const double area = 0.5 * (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).norm();
        if (!(area > 0)) continue;
        total += area;
        cdf.push_back(total);
        triIndex.push_back(int(t));
    }
    if (!(total > 0) || !std::isfinite(total)) throw InputError("the mesh has no surface area to sample");
    std::mt19937_64 rng(seed);
    PointCloud out;
    out.reserve(count);
    if (faces) { faces->clear(); faces->reserve(count); }
    for (std::size_t i = 0; i < count; ++i) {
        const double u = unit(rng) * total;
        std::size_t k = std::size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
        k = std::min(k, cdf.size() - 1);
        const auto& tri = mesh.triangles[triIndex[k]];
        const double r1 = std::sqrt(unit(rng)), r2 = unit(rng);
        const Vec3& a = mesh.vertices[tri[0]];
        const Vec3& b = mesh.vertices[tri[1]];
        const Vec3& c = mesh.vertices[tri[2]];
        out.push_back((1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c);
        if (faces) faces->push_back(triIndex[k]);
    }
    return out;
}

PointCloud sampleSurfaceDensity(const TriangleMesh& mesh, double density, std::uint64_t seed) {
    if (!(density > 0) || !std::isfinite(density))
        throw ValueError("density must be a positive number of points per unit area");
    const double area = meshArea(mesh);
    if (!(area > 0)) throw InputError("the mesh has no surface area to sample");
    const double n = std::round(density * area);
    if (n > 1e9) throw ValueError("density too high: more than 1e9 points");
    return sampleSurfacePoints(mesh, std::size_t(std::max(1.0, n)), seed);
}

}  // namespace cloudsdf
