#pragma once
// Stage 6: the sparse narrow-band SDF volume, and its .vdb file.
//
// The grid is an OpenVDB FloatGrid named "sdf", class level set, voxel size
// 2 / resolution, voxel centres at ((i + 0.5) * voxel) in normalized units,
// so that resolution^3 voxels tile the cube [-1,1]^3 exactly (the grid is
// sparse and extends past the cube where the band does). Active voxels hold
// f(x) of eq. (1) where |f| < band; every other voxel and tile holds +-band
// with the right sign (inside negative).
//
//     SdfVolume v = convertCloud(readCloud("plant.ply"), ConvertSettings{});
//     writeVolume("plant.vdb", v);
//
#include "cloudsdf/cloud.h"
#include "cloudsdf/settings.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <string>
#include <vector>

namespace cloudsdf {

class CloudSdf;  // cloud_sdf.h: what buildVolume samples

/// How a volume was made and what came of it, stored as metadata of the
/// "sdf" grid (writeInfo / readInfo, the one serializer: docs/volume-format.md
/// lists the keys).
struct VolumeInfo {
    /// Every setting the conversion used, as used: `settings.volume.band` is
    /// the band itself (never the 0 that asks for the default), and
    /// `settings.sdf.queryMargin` the margin after convertCloud widened it
    /// for the band.
    ConvertSettings settings;
    Vec3 offset = Vec3::Zero();   ///< normalization: normalized = (x + offset) * scale
    double scale = 1.0;
    double hprRadiusSign = 0, hprRadiusSurface = 0;  ///< largest R over the views
    double signWall = 0;             ///< solid: the wall half-thickness (solid_sign.h)
    std::uint64_t signEnclosedVoxels = 0;  ///< solid: voxels found enclosed and made inside
    std::uint64_t signWallVoxelsChanged = 0;  ///< solid: voxels under the surface re-signed
    std::uint64_t signWindingVoxelsChanged = 0;  ///< solid: seen voxels the winding number made inside
    /// The cloud's measured noise over its spacing, the kurtosis of its
    /// residuals, and the factor (1 .. 2) the plane fit and blend were
    /// widened by for them (PlaneDistance::noise)
    double planeNoise = 0, planeNoiseKurtosis = 0, planeWidening = 1;
    /// The frame writeVolume stores the "sdf" grid in (metadata "frame"):
    /// "normalized" (voxel centres at (i + 0.5) * voxelSize, values in
    /// normalized units; DeepSDF's frame) {default}, or "cloud": the grid's
    /// transform and values in the cloud's units and place, so that world
    /// x = n / scale - offset and the value is f / scale. In memory a volume
    /// is always normalized (readVolume converts back); eps, band and
    /// voxel_size stay in normalized units in either frame. Files without
    /// the key are normalized.
    std::string frame = "normalized";
    std::uint64_t pointsIn = 0, pointsFiltered = 0, surfacePoints = 0;
    std::uint64_t activeVoxels = 0;
    std::string source;
    std::string version = CLOUDSDF_VERSION;

    double eps() const { return settings.sdf.eps; }
    int resolution() const { return settings.volume.resolution; }
    double voxelSize() const { return 2.0 / settings.volume.resolution; }
    double band() const { return settings.volume.band; }
};

struct SdfVolume {
    openvdb::FloatGrid::Ptr grid;  ///< "sdf"
    VolumeInfo info;
    PointCloud surfacePoints;      ///< P_s, normalized units
    /// The cloud, normalized units, for `area` to count the leaf area from:
    /// convertCloud keeps every finite input point (before the outlier
    /// filter), buildVolume the filtered P. Empty in volumes written before
    /// it was stored.
    PointCloud cloudPoints;
};

/// The 8^3 leaves a band of half-width `reach` around `points` (normalized
/// units) touches on a grid with `transform`: every leaf within reach of a
/// point, as leaf origins in index space, sorted. buildVolume's topology and
/// the evaluation's band (eval.h) both start from it.
std::vector<openvdb::Coord> bandLeafOrigins(const PointCloud& points, const openvdb::math::Transform& transform,
                                            double reach);

/// Sample f of `sdf` over the narrow band. Deterministic for any thread count.
/// @throw ValueError resolution outside 8..4096 or a band that is too wide
///        for the query region; Interrupted
SdfVolume buildVolume(const CloudSdf& sdf, const VolumeSettings& settings,
                      openvdb::util::NullInterrupter* interrupter = nullptr);

/// The whole pipeline in one call: stages 1-6.
SdfVolume convertCloud(const PointCloud& raw, const ConvertSettings& settings,
                       openvdb::util::NullInterrupter* interrupter = nullptr);

/// How writeVolume stores the points (SdfVolume::surfacePoints, cloudPoints).
enum class PointStorage {
    /// Vec3SGrids "surface_points" and "source_points" (point lists, below):
    /// every grid of the file is one Debian's pyopenvdb, Blender and the
    /// OpenVDB tools read {default}.
    Lists,
    /// OpenVDB point grids "surface_points" and "points" (PointDataGrid), as
    /// versions up to 0.1.0 wrote them: OpenVDB's point tools and Houdini read
    /// them as points, pyopenvdb's readAll() refuses the whole file.
    PointDataGrids,
};

/// "normalized" or "cloud" (VolumeInfo::frame). @throw ValueError anything else
const std::string& checkFrame(const std::string& frame);

/// The "sdf" grid as writeVolume stores it in `frame` (a copy for "cloud":
/// transform x = ((i + 0.5) * voxelSize) / scale - offset, every value and
/// the background divided by scale, metadata "frame" set; the grid itself,
/// with "frame" set, for "normalized").
openvdb::FloatGrid::Ptr gridInFrame(const SdfVolume& volume, const std::string& frame);

/// Write the "sdf" grid with its metadata and the points (PointStorage),
/// atomically, in the frame volume.info.frame (gridInFrame). The point
/// lists always decode to normalized units (their cell_size is the
/// normalized cell, so `area` counts the same points in either frame); in
/// the cloud frame their transforms (which only viewers' bounds use) and
/// the point grids' transforms put them in the cloud's place. "sdf" is the first grid in the file and by name (readers list
/// grids sorted by name; Blender shows the first). Bytes are identical for
/// identical volumes (the header's file UUID is derived from the contents).
///
/// A point list (docs/volume-format.md) is a Vec3SGrid with metadata
/// cloudsdf_point_list = 1, point_count = N and cell_size = h (4 voxels):
/// slot 2k holds point k's cell (integers), slot 2k+1 its offset in the cell
/// (float), and the point is (cell + offset) * h, computed in double: the
/// exact numbers OpenVDB's point grid of the same points gives back, in its
/// order, so every result (area's above all) is the same in both storages.
/// Slot s is voxel (8 * (L % 1024) + (s % 512) / 64, 8 * (L / 1024 % 1024) +
/// (s / 8) % 8, 8 * (L / 1048576) + s % 8) with L = s / 512.
/// @throw IoError
void writeVolume(const std::string& path, const SdfVolume& volume,
                 PointStorage storage = PointStorage::Lists);

/// `points` as writeVolume stores them and readVolume returns them (their
/// order and rounding); the cell is 4 * voxelSize.
PointCloud storedPoints(const PointCloud& points, double voxelSize);

/// Read a volume written by writeVolume, in either storage and either frame
/// (a cloud-frame grid is checked against offset, scale and voxel_size and
/// converted back to normalized: values times scale, rounded to float;
/// info.frame says what the file held); `withPoints`:
/// also its stored points, the cloud (SdfVolume::cloudPoints, which the
/// leaf area counts) and the surface points (which info reports); the other
/// stages need neither.
/// @throw IoError unreadable; InputError not a cloudsdf volume (no "sdf"
///        float grid or missing metadata), a malformed point list
SdfVolume readVolume(const std::string& path, bool withPoints = false);

/// Metadata <-> struct (exposed for tests and `info`).
void writeInfo(const VolumeInfo& info, openvdb::GridBase& grid);
VolumeInfo readInfo(const openvdb::GridBase& grid);

}  // namespace cloudsdf
