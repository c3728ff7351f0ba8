// The ideal eps-model volume of a synthetic shape, f = d(x) - eps from its
// exact distance function (synth.h, distanceVolume).
#include "cloudsdf/synth.h"

#include "cloudsdf/error.h"

#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>

namespace cloudsdf {

SdfVolume distanceVolume(const Shape& shape, double eps, const VolumeSettings& settings,
                         const Normalization& norm, openvdb::util::NullInterrupter* interrupter) {
    using openvdb::Coord;
    using openvdb::FloatGrid;
    if (settings.resolution < 8 || settings.resolution > 4096)
        throw ValueError("resolution must be 8 .. 4096, got " + std::to_string(settings.resolution));
    if (!(eps > 0) || !std::isfinite(eps)) throw ValueError("eps must be positive");
    if (!(norm.scale > 0) || !std::isfinite(norm.scale)) throw ValueError("normalization scale must be positive");
    const double dx = 2.0 / settings.resolution;
    const double band = settings.band > 0 ? settings.band : 2 * eps + 4 * dx;

    auto transform = openvdb::math::Transform::createLinearTransform(dx);
    transform->postTranslate(openvdb::Vec3d(0.5 * dx));

    if (interrupter) interrupter->start("Sampling the shape's distance");
    // Sheets: OpenVDB's exact unsigned distance to their triangulation, wide
    // enough that a block centre's value bounds the whole block.
    const double blockReach = 4 * std::sqrt(3.0) * dx + dx;  // centre to corner, + rounding
    FloatGrid::Ptr udf;
    const TriangleMesh sheet = shape.sheetMesh();
    if (!sheet.triangles.empty()) {
        std::vector<openvdb::Vec3s> pts;
        pts.reserve(sheet.vertices.size());
        for (const Vec3& v : sheet.vertices) {
            const Vec3 n = norm.apply(v);
            pts.emplace_back(float(n[0]), float(n[1]), float(n[2]));
        }
        std::vector<openvdb::Vec3I> tris;
        for (const auto& t : sheet.triangles) tris.emplace_back(t[0], t[1], t[2]);
        const float bandVoxels = float((band + eps + blockReach) / dx + 2);
        udf = openvdb::tools::meshToUnsignedDistanceField<FloatGrid>(
            *transform, pts, tris, std::vector<openvdb::Vec4I>(), bandVoxels);
    }
    const float udfFar = udf ? udf->background() : 0.f;
    auto field = [&](const Vec3& n, double udfValue) {
        double d = norm.scale * shape.solidDistance(norm.undo(n));
        if (udf) d = std::min(d, udfValue);
        return d - eps;
    };

    // Blocks of 8^3 voxels (leaf nodes) over the bounds, + band + eps.
    auto [lo, hi] = shape.bounds();
    const Vec3 nlo = norm.apply(lo).array() - (band + eps + dx);
    const Vec3 nhi = norm.apply(hi).array() + (band + eps + dx);
    Coord cmin, cmax;
    for (int i = 0; i < 3; ++i) {
        cmin[i] = int(std::floor(nlo[i] / dx - 0.5)) & ~7;
        cmax[i] = int(std::ceil(nhi[i] / dx - 0.5));
    }
    std::vector<Coord> origins;
    for (int i = cmin[0]; i <= cmax[0]; i += 8)
        for (int j = cmin[1]; j <= cmax[1]; j += 8)
            for (int k = cmin[2]; k <= cmax[2]; k += 8) origins.emplace_back(i, j, k);

    using LeafT = FloatGrid::TreeType::LeafNodeType;
    std::vector<std::unique_ptr<LeafT>> leaves(origins.size());
    std::atomic<bool> cancelled{false};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, origins.size(), 64),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        if (cancelled || (interrupter && interrupter->wasInterrupted(
                                             int(100.0 * range.begin() / origins.size())))) {
            cancelled = true;
            return;
        }
        std::unique_ptr<FloatGrid::ConstAccessor> acc;
        if (udf) acc = std::make_unique<FloatGrid::ConstAccessor>(udf->getConstAccessor());
        for (std::size_t b = range.begin(); b != range.end(); ++b) {
            const Coord o = origins[b];
            const Coord centreIjk = o + Coord(4, 4, 4);
            const Vec3 centre = Vec3(o[0] + 4.0, o[1] + 4.0, o[2] + 4.0) * dx;  // corner-shared centre
            const double fc = field(centre, acc ? acc->getValue(centreIjk) : udfFar);
            if (std::abs(fc) > band + blockReach) continue;
            auto leaf = std::make_unique<LeafT>(o, float(band), false);
            for (int i = 0; i < 8; ++i)
                for (int j = 0; j < 8; ++j)
                    for (int k = 0; k < 8; ++k) {
                        const Coord ijk = o + Coord(i, j, k);
                        const Vec3 n = (Vec3(ijk[0], ijk[1], ijk[2]).array() + 0.5) * dx;
                        const double f = field(n, acc ? acc->getValue(ijk) : udfFar);
                        if (std::abs(f) < band) leaf->setValueOn(ijk, float(f));
                        else leaf->setValueOff(ijk, float(f < 0 ? -band : band));
                    }
            leaves[b] = std::move(leaf);
        }
    });
    if (cancelled) {
        if (interrupter) interrupter->end();
        throw Interrupted();
    }

    FloatGrid::Ptr grid = FloatGrid::create(float(band));
    grid->setName("sdf");
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setTransform(transform);
    for (auto& leaf : leaves)
        if (leaf) grid->tree().addLeaf(leaf.release());
    openvdb::tools::signedFloodFill(grid->tree());
    openvdb::tools::pruneLevelSet(grid->tree());
    if (interrupter) interrupter->end();

    SdfVolume volume;
    volume.grid = grid;
    volume.info.offset = norm.offset;
    volume.info.scale = norm.scale;
    volume.info.settings.sdf.eps = eps;
    volume.info.settings.sdf.visibility.views = 0;  // no views: the truth itself
    volume.info.settings.sdf.filter = false;
    volume.info.settings.volume.resolution = settings.resolution;
    volume.info.settings.volume.band = band;
    volume.info.activeVoxels = grid->activeVoxelCount();
    volume.info.source = "synth:" + shape.truth().shape;
    writeInfo(volume.info, *grid);  // so that writeVolume/readVolume take it
    return volume;
}

}  // namespace cloudsdf
