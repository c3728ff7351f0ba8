#include "cloudsdf/volume.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/solid_sign.h"
#include "vdb_check.h"

#include <openvdb/points/PointConversion.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace cloudsdf {

namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::FloatTree;

double defaultBand(double eps, double voxel) { return 0.1 + eps + 2.0 * voxel; }

void validate(const VolumeSettings& s) {
    if (s.resolution < 8 || s.resolution > 4096)
        throw ValueError("resolution must be in 8..4096 (got " + std::to_string(s.resolution) + ")");
    if (!(s.band <= 2.0) || std::isnan(s.band))
        throw ValueError("band must be at most 2 normalized units (<= 0 for the default)");
}

}  // namespace

SdfVolume buildVolume(const CloudSdf& sdf, const VolumeSettings& settings,
                      openvdb::util::NullInterrupter* interrupter) {
    validate(settings);
    const double voxel = 2.0 / settings.resolution;
    const double eps = sdf.settings().eps;
    const double band = settings.band > 0 ? settings.band : defaultBand(eps, voxel);
    if (band < voxel) throw ValueError("band must be at least one voxel (" + std::to_string(voxel) + ")");
    // A voxel can be active only if dist(x) - eps < band, i.e. dist < reach.
    const double reach = band + eps;
    const PointCloud& surface = sdf.surfacePoints();
    if (maxNorm(surface) + reach + voxel > sdf.queryRadius())
        throw ValueError("band " + std::to_string(band) +
                         " reaches beyond the region the sign hulls were built for; "
                         "raise the query margin or narrow the band");

    auto transform = openvdb::math::Transform::createLinearTransform(voxel);
    transform->postTranslate(openvdb::Vec3d(0.5 * voxel));  // centres at (i + 0.5) * voxel

    // Topology: every leaf node within `reach` of a surface point. Mark the
    // leaves holding points on a grid of leaf coordinates, then dilate that
    // coarse grid (cheap) instead of dilating voxels.
    openvdb::MaskGrid coarse;
    {
        auto acc = coarse.getAccessor();
        for (const Vec3& p : surface) {
            const Coord ijk = transform->worldToIndexCellCentered(openvdb::Vec3d(p.x(), p.y(), p.z()));
            acc.setValueOn(Coord(ijk.x() >> 3, ijk.y() >> 3, ijk.z() >> 3));
        }
        const int leaves = int(std::ceil((reach / voxel + 1.0) / 8.0));
        openvdb::tools::dilateActiveValues(coarse.tree(), leaves, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::IGNORE_TILES);
    }
    FloatGrid::Ptr grid = FloatGrid::create(float(band));
    grid->setTransform(transform);
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName("sdf");
    FloatTree& tree = grid->tree();
    for (auto it = coarse.cbeginValueOn(); it; ++it) {
        const Coord c = it.getCoord();
        tree.touchLeaf(Coord(c.x() * 8, c.y() * 8, c.z() * 8));  // * 8, not << 3: c may be negative
    }

    // f of eq. (1) at every voxel of every leaf, in parallel over leaves.
    openvdb::tree::LeafManager<FloatTree> leaves(tree);
    const std::size_t leafCount = leaves.leafCount();
    std::atomic<std::size_t> done{0};
    std::atomic<bool> stop{false};
    const double leafHalfDiagonal = 3.5 * std::sqrt(3.0) * voxel;
    const float fBand = float(band);
    tbb::enumerable_thread_specific<std::vector<int>> leafViews;
    if (interrupter) interrupter->start("Signed distance per voxel");
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leafCount, 4), [&](const auto& range) {
        if (stop) return;
        if (interrupter && interrupter->wasInterrupted(int(100.0 * done / std::max<std::size_t>(1, leafCount)))) {
            stop = true;
            return;
        }
        for (std::size_t l = range.begin(); l != range.end(); ++l) {
            auto& leaf = leaves.leaf(l);
            const openvdb::Vec3d c = transform->indexToWorld(leaf.origin().asVec3d() + openvdb::Vec3d(3.5));
            const Vec3 centre(c.x(), c.y(), c.z());
            const double centreNearest = sdf.pointDistance(centre);
            if (centreNearest - leafHalfDiagonal - sdf.distanceSlack() > reach) continue;
            int hint = 0;
            // The views that may see some voxel of this leaf, found at its
            // first sign query: the others hide all of it (the same answers).
            std::vector<int>& views = leafViews.local();
            bool viewsKnown = false;
            // Bounds on the distance to the nearest surface point, carried
            // from voxel to voxel by the triangle inequality: voxels that
            // are surely beyond reach are skipped, the rest search within
            // the upper bound.
            Vec3 last = centre;
            double lo = centreNearest, hi = centreNearest;
            for (auto v = leaf.beginValueAll(); v; ++v) {
                const openvdb::Vec3d w = transform->indexToWorld(v.getCoord());
                const Vec3 x(w.x(), w.y(), w.z());
                const double step = (x - last).norm();
                last = x;
                lo -= step;
                hi += step;
                double d = reach;
                if (lo - sdf.distanceSlack() < reach) {
                    double nearest = hi;
                    d = sdf.distance(x, nearest);
                    lo = hi = nearest;
                }
                if (d >= reach) {  // |f| >= band; sign is set by the flood fill
                    v.setValue(fBand);
                    v.setValueOff();
                    continue;
                }
                if (!viewsKnown) {
                    const openvdb::Vec3d a = transform->indexToWorld(leaf.origin());
                    const openvdb::Vec3d b = transform->indexToWorld(leaf.origin() + Coord(7));
                    const Vec3 pad = Vec3::Constant(1e-9);
                    sdf.visibility().viewsThatMaySee(Vec3(a.x(), a.y(), a.z()) - pad, Vec3(b.x(), b.y(), b.z()) + pad, views);
                    viewsKnown = true;
                }
                const double f = sdf.visibility().sign(x, views, &hint) * d - eps;
                if (std::abs(f) >= band) {
                    v.setValue(f > 0 ? fBand : -fBand);
                    v.setValueOff();
                } else {
                    v.setValue(float(f));
                    v.setValueOn();
                }
            }
        }
        done += range.size();
    });
    if (interrupter) {
        interrupter->end();
        if (stop || interrupter->wasInterrupted(100)) throw Interrupted();
    }
    SolidSignStats solid;
    if (sdf.settings().sign == SignMode::Solid)
        solid = makeClosedPartsSolid(tree, *transform, sdf, band, interrupter);

    // Leaves with no active voxel carry no sign information: drop them and
    // let the flood fill give their region the sign of its neighbours.
    std::vector<Coord> drop;
    for (std::size_t l = 0; l < leafCount; ++l)
        if (leaves.leaf(l).isEmpty()) drop.push_back(leaves.leaf(l).origin());
    for (const Coord& o : drop) delete tree.stealNode<FloatTree::LeafNodeType>(o, fBand, false);
    if (tree.activeVoxelCount() == 0) throw InputError("the volume has no voxels near the surface");
    openvdb::tools::signedFloodFill(tree);
    openvdb::tools::pruneLevelSet(tree);

    SdfVolume volume;
    volume.grid = grid;
    volume.surfacePoints = surface;
    volume.cloudPoints = sdf.points();
    VolumeInfo& info = volume.info;
    const SdfSettings& s = sdf.settings();
    info.offset = sdf.normalization().offset;
    info.scale = sdf.normalization().scale;
    info.eps = eps;
    info.distance = distanceModeName(s.distance);
    info.sign = signModeName(s.sign);
    info.signWall = solid.wall;
    info.signEnclosedVoxels = solid.enclosedVoxels;
    info.signWallVoxelsChanged = solid.wallVoxelsChanged;
    info.views = s.visibility.views;
    info.viewRadius = s.visibility.viewRadius;
    info.gammaSign = s.visibility.gammaSign;
    info.gammaSurface = s.visibility.gammaSurface;
    info.hprRadiusSign = sdf.visibility().signRadius();
    info.hprRadiusSurface = sdf.visibility().surfaceRadius();
    info.resolution = settings.resolution;
    info.voxelSize = voxel;
    info.band = band;
    info.filtered = s.filter;
    info.filterNeighbors = s.filterSettings.neighbors;
    info.filterStddev = s.filterSettings.stddevMultiplier;
    info.normalized = s.normalize;
    info.pointsIn = sdf.counts().pointsIn;
    info.pointsFiltered = sdf.counts().pointsFiltered;
    info.surfacePoints = sdf.counts().surfacePoints;
    info.activeVoxels = tree.activeVoxelCount();
    writeInfo(info, *grid);
    return volume;
}

SdfVolume convertCloud(const PointCloud& raw, const ConvertSettings& settings,
                       openvdb::util::NullInterrupter* interrupter) {
    validate(settings.volume);
    ConvertSettings s = settings;
    // The sign hulls must cover every voxel the band can reach.
    const double voxel = 2.0 / s.volume.resolution;
    const double band = s.volume.band > 0 ? s.volume.band : defaultBand(s.sdf.eps, voxel);
    s.sdf.queryMargin = std::max(s.sdf.queryMargin, band + s.sdf.eps + 2 * voxel);
    CloudSdf sdf(raw, s.sdf, interrupter);
    SdfVolume volume = buildVolume(sdf, s.volume, interrupter);
    // Keep the points the filter removed too: `area` counts every point
    // inside the model (the filter thins a clean sheet's edges, and the
    // outliers it exists for lie outside the model anyway).
    volume.cloudPoints.clear();
    for (const Vec3& p : raw)
        if (p.allFinite()) volume.cloudPoints.push_back(sdf.normalization().apply(p));
    return volume;
}

// ---------------------------------------------------------------------------
// Metadata

void writeInfo(const VolumeInfo& i, openvdb::GridBase& g) {
    g.insertMeta("offset", openvdb::Vec3DMetadata(openvdb::Vec3d(i.offset.x(), i.offset.y(), i.offset.z())));
    g.insertMeta("scale", openvdb::DoubleMetadata(i.scale));
    g.insertMeta("eps", openvdb::DoubleMetadata(i.eps));
    g.insertMeta("distance", openvdb::StringMetadata(i.distance));
    g.insertMeta("sign", openvdb::StringMetadata(i.sign));
    g.insertMeta("sign_wall", openvdb::DoubleMetadata(i.signWall));
    g.insertMeta("sign_enclosed_voxels", openvdb::Int64Metadata(openvdb::Int64(i.signEnclosedVoxels)));
    g.insertMeta("sign_wall_voxels_changed", openvdb::Int64Metadata(openvdb::Int64(i.signWallVoxelsChanged)));
    g.insertMeta("views", openvdb::Int32Metadata(i.views));
    g.insertMeta("view_radius", openvdb::DoubleMetadata(i.viewRadius));
    g.insertMeta("gamma_sign", openvdb::DoubleMetadata(i.gammaSign));
    g.insertMeta("gamma_surface", openvdb::DoubleMetadata(i.gammaSurface));
    g.insertMeta("hpr_radius_sign", openvdb::DoubleMetadata(i.hprRadiusSign));
    g.insertMeta("hpr_radius_surface", openvdb::DoubleMetadata(i.hprRadiusSurface));
    g.insertMeta("resolution", openvdb::Int32Metadata(i.resolution));
    g.insertMeta("voxel_size", openvdb::DoubleMetadata(i.voxelSize));
    g.insertMeta("band", openvdb::DoubleMetadata(i.band));
    g.insertMeta("filtered", openvdb::BoolMetadata(i.filtered));
    g.insertMeta("filter_neighbors", openvdb::Int32Metadata(i.filterNeighbors));
    g.insertMeta("filter_stddev", openvdb::DoubleMetadata(i.filterStddev));
    g.insertMeta("normalized", openvdb::BoolMetadata(i.normalized));
    g.insertMeta("points_in", openvdb::Int64Metadata(openvdb::Int64(i.pointsIn)));
    g.insertMeta("points_filtered", openvdb::Int64Metadata(openvdb::Int64(i.pointsFiltered)));
    g.insertMeta("surface_points", openvdb::Int64Metadata(openvdb::Int64(i.surfacePoints)));
    g.insertMeta("source", openvdb::StringMetadata(i.source));
    g.insertMeta("cloudsdf_version", openvdb::StringMetadata(i.version));
}

VolumeInfo readInfo(const openvdb::GridBase& g) {
    if (!g.getMetadata<openvdb::StringMetadata>("cloudsdf_version"))
        throw InputError("grid '" + g.getName() + "' was not written by cloudsdf (no cloudsdf_version metadata)");
    auto get = [&g](const char* key, auto fallback) {
        using T = decltype(fallback);
        if (auto m = g.getMetadata<openvdb::TypedMetadata<T>>(key)) return m->value();
        throw InputError(std::string("volume metadata '") + key + "' is missing or of the wrong type");
    };
    VolumeInfo i;
    const openvdb::Vec3d o = get("offset", openvdb::Vec3d());
    i.offset = Vec3(o.x(), o.y(), o.z());
    i.scale = get("scale", 0.0);
    i.eps = get("eps", 0.0);
    i.distance = get("distance", std::string());
    // volumes written before the solid sign carry no "sign": they are HPR's
    if (g.getMetadata<openvdb::StringMetadata>("sign")) {
        i.sign = get("sign", std::string());
        i.signWall = get("sign_wall", 0.0);
        i.signEnclosedVoxels = std::uint64_t(get("sign_enclosed_voxels", openvdb::Int64()));
        i.signWallVoxelsChanged = std::uint64_t(get("sign_wall_voxels_changed", openvdb::Int64()));
    } else {
        i.sign = "hpr";
    }
    i.views = get("views", 0);
    i.viewRadius = get("view_radius", 0.0);
    i.gammaSign = get("gamma_sign", 0.0);
    i.gammaSurface = get("gamma_surface", 0.0);
    i.hprRadiusSign = get("hpr_radius_sign", 0.0);
    i.hprRadiusSurface = get("hpr_radius_surface", 0.0);
    i.resolution = get("resolution", 0);
    i.voxelSize = get("voxel_size", 0.0);
    i.band = get("band", 0.0);
    i.filtered = get("filtered", false);
    i.filterNeighbors = get("filter_neighbors", 0);
    i.filterStddev = get("filter_stddev", 0.0);
    i.normalized = get("normalized", false);
    i.pointsIn = std::uint64_t(get("points_in", openvdb::Int64()));
    i.pointsFiltered = std::uint64_t(get("points_filtered", openvdb::Int64()));
    i.surfacePoints = std::uint64_t(get("surface_points", openvdb::Int64()));
    i.source = get("source", std::string());
    i.version = get("cloudsdf_version", std::string());
    if (!(i.scale > 0) || !(i.voxelSize > 0) || !(i.band > 0))
        throw InputError("volume metadata has a non-positive scale, voxel size or band");
    // Values a volume from convert or synth can have; anything else would
    // turn into NaN vertices or unbounded work downstream (issue 16).
    if (!i.offset.allFinite()) throw InputError("volume metadata 'offset' is not finite");
    if (!(i.scale >= 1e-12 && i.scale <= 1e12))
        throw InputError("volume metadata 'scale' " + std::to_string(i.scale) + " is outside 1e-12 .. 1e12");
    if (i.resolution < 8 || i.resolution > 4096)
        throw InputError("volume metadata 'resolution' " + std::to_string(i.resolution) + " is outside 8 .. 4096");
    if (!(std::abs(i.voxelSize * i.resolution - 2.0) <= 1e-6))
        throw InputError("volume metadata 'voxel_size' is not 2 / resolution");
    if (!(i.band < 4.0)) throw InputError("volume metadata 'band' is not below 4 normalized units");
    if (!std::isfinite(i.eps)) throw InputError("volume metadata 'eps' is not finite");
    return i;
}

// ---------------------------------------------------------------------------
// Files

namespace {

// OpenVDB stamps each file with a random UUID (bytes 21..56 of the header:
// magic, format version, library version, offsets flag, then the UUID). We
// replace it by one derived from the rest of the file, so identical volumes
// give identical bytes.
void makeUuidDeterministic(const std::string& path) {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    std::string bytes = ss.str();
    constexpr std::size_t at = 21, len = 36;
    if (bytes.size() < at + len) return;
    const std::string uuid = bytes.substr(at, len);
    if (uuid[8] != '-' || uuid[13] != '-' || uuid[18] != '-' || uuid[23] != '-') return;
    std::uint64_t h1 = 1469598103934665603ull, h2 = 7809847782465536322ull;
    for (std::size_t i = 0; i < bytes.size(); ++i) {
        if (i >= at && i < at + len) continue;
        h1 = (h1 ^ std::uint8_t(bytes[i])) * 1099511628211ull;
        h2 = (h2 ^ std::uint8_t(bytes[i])) * 0x100000001b3ull + 0x9e3779b97f4a7c15ull;
    }
    char text[40];
    std::snprintf(text, sizeof text, "%08x-%04x-%04x-%04x-%012llx", unsigned(h1 >> 32),
                  unsigned((h1 >> 16) & 0xffff), unsigned(h1 & 0xffff), unsigned(h2 >> 48),
                  static_cast<unsigned long long>(h2 & 0xffffffffffffull));
    f.seekp(at);
    f.write(text, len);
}

openvdb::points::PointDataGrid::Ptr pointGrid(const PointCloud& points, double voxel, const char* name) {
    std::vector<openvdb::Vec3R> positions;
    positions.reserve(points.size());
    for (const Vec3& p : points) positions.emplace_back(p.x(), p.y(), p.z());
    openvdb::points::PointAttributeVector<openvdb::Vec3R> wrapper(positions);
    auto transform = openvdb::math::Transform::createLinearTransform(voxel);
    auto index = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(wrapper, *transform);
    auto grid = openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                                     openvdb::points::PointDataGrid>(*index, wrapper, *transform);
    grid->setName(name);
    return grid;
}

/// Each point of a point grid as its voxel (cell) and its offset in it, in
/// the grid's order: what readPoints and the point lists are made of.
template <class F>
void forEachPoint(const openvdb::points::PointDataGrid& grid, F&& f) {
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        const auto& array = leaf->constAttributeArray("P");
        openvdb::points::AttributeHandle<openvdb::Vec3f> handle(array);
        for (auto idx = leaf->beginIndexOn(); idx; ++idx) f(idx.getCoord(), handle.get(*idx));
    }
}

/// Point k of a grid with cell transform `xform`: (cell + offset) * h in double.
Vec3 cellPoint(const openvdb::math::Transform& xform, const Coord& cell, const openvdb::Vec3f& offset) {
    const openvdb::Vec3d w = xform.indexToWorld(cell.asVec3d() + openvdb::Vec3d(offset));
    return Vec3(w.x(), w.y(), w.z());
}

PointCloud readPoints(const openvdb::points::PointDataGrid& grid) {
    PointCloud points;
    points.reserve(std::size_t(openvdb::points::pointCount(grid.tree())));
    forEachPoint(grid, [&](const Coord& c, const openvdb::Vec3f& o) { points.push_back(cellPoint(grid.transform(), c, o)); });
    return points;
}

// --- point lists: the points in a Vec3SGrid (volume.h) ------------------------

constexpr const char* kListTag = "cloudsdf_point_list";
constexpr std::uint64_t kListLeafSlots = 512;
constexpr std::uint64_t kListLeavesPerAxis = 1024;
/// At most 2^29 points (two slots each): 1024 x 1024 x 512 leaves.
constexpr std::uint64_t kMaxListPoints = std::uint64_t(1) << 29;

Coord listLeafOrigin(std::uint64_t leaf) {
    return Coord(int(8 * (leaf % kListLeavesPerAxis)), int(8 * (leaf / kListLeavesPerAxis % kListLeavesPerAxis)),
                 int(8 * (leaf / (kListLeavesPerAxis * kListLeavesPerAxis))));
}

openvdb::Vec3SGrid::Ptr pointList(const PointCloud& points, double voxel, const char* name) {
    const auto grid = pointGrid(points, voxel, name);
    auto list = openvdb::Vec3SGrid::create(openvdb::Vec3f(0));
    list->setName(name);
    // the slots tile [-1,1]^3 (8192 voxels across): viewers that bound a file
    // by all its grids (Blender) see the volume's cube
    auto xform = openvdb::math::Transform::createLinearTransform(2.0 / (8.0 * kListLeavesPerAxis));
    xform->postTranslate(openvdb::Vec3d(-1.0));
    list->setTransform(xform);
    auto& tree = list->tree();
    std::uint64_t slot = 0;
    openvdb::Vec3STree::LeafNodeType* leaf = nullptr;
    auto put = [&](const openvdb::Vec3f& value) {
        if (slot % kListLeafSlots == 0) leaf = tree.touchLeaf(listLeafOrigin(slot / kListLeafSlots));
        leaf->setValueOn(openvdb::Index(slot % kListLeafSlots), value);
        ++slot;
    };
    forEachPoint(*grid, [&](const Coord& c, const openvdb::Vec3f& o) {
        put(openvdb::Vec3f(float(c.x()), float(c.y()), float(c.z())));
        put(o);
    });
    list->insertMeta(kListTag, openvdb::Int32Metadata(1));
    list->insertMeta("point_count", openvdb::Int64Metadata(openvdb::Int64(slot / 2)));
    list->insertMeta("cell_size", openvdb::DoubleMetadata(voxel));
    return list;
}

/// @throw InputError (the caller names the file)
PointCloud readPointList(const openvdb::Vec3SGrid& list) {
    const std::string name = "'" + list.getName() + "'";
    const auto tag = list.getMetadata<openvdb::Int32Metadata>(kListTag);
    const auto count = list.getMetadata<openvdb::Int64Metadata>("point_count");
    const auto cell = list.getMetadata<openvdb::DoubleMetadata>("cell_size");
    if (!tag || !count || !cell) throw InputError("grid " + name + " is not a cloudsdf point list (no point_count, cell_size)");
    const openvdb::Int64 n = count->value();
    const double h = cell->value();
    if (n < 0 || std::uint64_t(n) > kMaxListPoints)
        throw InputError("grid " + name + ": point_count " + std::to_string(n) + " out of range");
    if (!(h > 0 && h < 100)) throw InputError("grid " + name + ": cell_size is not a small positive number");
    if (list.tree().activeVoxelCount() != 2 * std::uint64_t(n) || list.tree().activeTileCount() != 0)
        throw InputError("grid " + name + ": holds " + std::to_string(list.tree().activeVoxelCount()) +
                         " slots for point_count " + std::to_string(n) + " (two each)");
    const auto xform = openvdb::math::Transform::createLinearTransform(h);  // as pointGrid's
    const auto acc = list.getConstAccessor();
    PointCloud points;
    points.reserve(std::size_t(n));
    for (std::uint64_t k = 0; k < std::uint64_t(n); ++k) {
        const std::uint64_t s = 2 * k;
        const auto* leaf = acc.probeConstLeaf(listLeafOrigin(s / kListLeafSlots));
        if (!leaf || !leaf->isValueOn(openvdb::Index(s % kListLeafSlots)) ||
            !leaf->isValueOn(openvdb::Index(s % kListLeafSlots + 1)))
            throw InputError("grid " + name + ": slot " + std::to_string(s) + " is missing");
        const openvdb::Vec3f c = leaf->getValue(openvdb::Index(s % kListLeafSlots));
        const openvdb::Vec3f o = leaf->getValue(openvdb::Index(s % kListLeafSlots + 1));
        for (int a = 0; a < 3; ++a)
            if (!(std::abs(c[a]) <= 1e7f && c[a] == std::floor(c[a]) && std::abs(o[a]) <= 1.0f))
                throw InputError("grid " + name + ": point " + std::to_string(k) + " is malformed");
        points.push_back(cellPoint(*xform, Coord(int(c[0]), int(c[1]), int(c[2])), o));
    }
    return points;
}

}  // namespace

PointCloud storedPoints(const PointCloud& points, double voxelSize) {
    if (points.empty()) return {};
    openvdb::initialize();
    return readPoints(*pointGrid(points, 4 * voxelSize, "points"));
}

void writeVolume(const std::string& path, const SdfVolume& volume, PointStorage storage) {
    if (!volume.grid) throw ValueError(path + ": no grid to write");
    openvdb::initialize();
    AtomicFile out(path);
    try {
        // "sdf" first in the file and by name: readers list the grids sorted
        // by name (OpenVDB's File), Blender shows the first
        openvdb::GridPtrVec grids;
        grids.push_back(volume.grid);
        const double cell = 4 * volume.info.voxelSize;
        if (storage == PointStorage::Lists) {
            if (!volume.surfacePoints.empty()) grids.push_back(pointList(volume.surfacePoints, cell, "surface_points"));
            if (!volume.cloudPoints.empty()) grids.push_back(pointList(volume.cloudPoints, cell, "source_points"));
        } else {
            if (!volume.surfacePoints.empty()) grids.push_back(pointGrid(volume.surfacePoints, cell, "surface_points"));
            if (!volume.cloudPoints.empty()) grids.push_back(pointGrid(volume.cloudPoints, cell, "points"));
        }
        openvdb::io::File file(out.tempPath());
        file.write(grids);
        file.close();
    } catch (const openvdb::Exception& e) {
        throw IoError(path + ": cannot write volume: " + e.what());
    }
    makeUuidDeterministic(out.tempPath());
    out.commit();
}

namespace {

/// A library's message cut to one short line: OpenVDB's can run to
/// kilobytes (a truncated file gave 22-33 KB, a shifted one 1.93 GB).
std::string shortMessage(const char* what) {
    std::string m(what);
    for (char& c : m)
        if (c == '\n' || c == '\r') c = ' ';
    constexpr std::size_t kMax = 160;
    if (m.size() > kMax) m = m.substr(0, kMax) + "...";
    return m;
}

/// What the tree of a readable volume may hold: leaves of active voxels
/// (convert and synth prune to inactive tiles), inside the index box that
/// [-1,1]^3 spans at its resolution, with a margin. Bounds the work of
/// every command that reads it (a 68 KB file with active tiles over 4096^3
/// kept `area` busy past a minute, `mesh` past 6 GB).
void checkActiveRegion(const std::string& path, const FloatGrid& grid, const VolumeInfo& info) {
    const auto& tree = grid.tree();
    if (const auto tiles = tree.activeTileCount())
        throw InputError(path + ": the 'sdf' grid has " + std::to_string(tiles) +
                         " active tiles (a cloudsdf volume has none)");
    if (tree.activeVoxelCount() == 0) throw InputError(path + ": the 'sdf' grid has no active voxels (no surface)");
    const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    const int r = info.resolution;
    const openvdb::CoordBBox allowed(Coord(-r), Coord(r));
    if (!allowed.isInside(box))
        throw InputError(path + ": the 'sdf' grid's active voxels reach outside [-" + std::to_string(r) +
                         ", " + std::to_string(r) + "]^3 (twice the cube its resolution spans)");
    const double bg = grid.background();
    if (!(bg > 0 && std::isfinite(bg))) throw InputError(path + ": the 'sdf' grid's background is not positive");
    const openvdb::Vec3d v = grid.voxelSize();
    if (!grid.hasUniformVoxels() || !grid.transform().isLinear() ||
        !(std::abs(v[0] - info.voxelSize) <= 1e-9 * info.voxelSize + 1e-12))
        throw InputError(path + ": the 'sdf' grid's transform does not match its voxel_size metadata");
}

}  // namespace

SdfVolume readVolume(const std::string& path, bool withPoints) {
    openvdb::initialize();
    // Lengths and offsets checked before OpenVDB follows them, the trees of
    // the grids read here included (src/vdb_check.cpp).
    static const std::vector<std::string> kSdf{"sdf"};
    static const std::vector<std::string> kAll{"sdf", "surface_points", "source_points", "points"};
    detail::checkVdbStructure(path, withPoints ? kAll : kSdf);
    SdfVolume volume;
    try {
        openvdb::io::File file(path);
        file.open(false);
        if (!file.hasGrid("sdf")) throw InputError(path + ": no grid named 'sdf' (not a cloudsdf volume)");
        // The metadata first: unusable values fail before any tree is read.
        {
            const openvdb::GridBase::Ptr meta = file.readGridMetadata("sdf");
            if (!meta->isType<FloatGrid>()) throw InputError(path + ": grid 'sdf' is not a float grid");
            try {
                volume.info = readInfo(*meta);
            } catch (const InputError& e) {
                throw InputError(path + ": " + e.what());
            }
        }
        auto base = file.readGrid("sdf");
        volume.grid = openvdb::gridPtrCast<FloatGrid>(base);
        if (!volume.grid) throw InputError(path + ": grid 'sdf' is not a float grid");
        try {
            volume.info = readInfo(*volume.grid);
        } catch (const InputError& e) {
            throw InputError(path + ": " + e.what());
        }
        checkActiveRegion(path, *volume.grid, volume.info);
        if (withPoints) {
            // point lists (Vec3SGrid) or, in older files, OpenVDB point grids
            auto stored = [&](const char* name, PointCloud& into) {
                if (!file.hasGrid(name)) return;
                const openvdb::GridBase::Ptr g = file.readGrid(name);
                if (auto list = openvdb::gridPtrCast<openvdb::Vec3SGrid>(g)) {
                    try {
                        into = readPointList(*list);
                    } catch (const InputError& e) {
                        throw InputError(path + ": " + e.what());
                    }
                } else if (auto pts = openvdb::gridPtrCast<openvdb::points::PointDataGrid>(g)) {
                    into = readPoints(*pts);
                }
            };
            stored("surface_points", volume.surfacePoints);
            stored("source_points", volume.cloudPoints);
            if (volume.cloudPoints.empty()) stored("points", volume.cloudPoints);
        }
        file.close();
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        // A size read from a corrupt tree (e.g. ~1 EB in bloscFromStream).
        throw InputError(path + ": not a readable OpenVDB file: a size in it is corrupt (allocation refused)");
    } catch (const std::exception& e) {
        throw InputError(path + ": not a readable OpenVDB file: " + shortMessage(e.what()));
    }
    return volume;
}

}  // namespace cloudsdf
