#pragma once
// Stage 8: DeepSDF training samples drawn from a volume (METHOD.md, "DeepSDF's
// training-data conventions"; Park et al., CVPR 2019, sec. 5 and its
// PreprocessMesh.cpp).
//
// Of N samples (500,000), a share of 47/50 lies near the zero level set: points
// drawn uniformly by area on the extracted zero-level mesh, each perturbed
// twice by isotropic Gaussian noise of variance 0.005 and 0.0005 (per axis;
// std = sqrt(variance)). The rest are uniform in the cube [-1,1]^3. Each
// sample's value is the volume's trilinear interpolation (OpenVDB BoxSampler)
// at that point within the band; beyond it (where the volume holds only
// +-band) its true f of eq. (1) from the volume's surface points P_s:
// dist - eps outside, -(dist + eps) inside, dist = |x - nearest P_s| (what
// both distance modes are that far from the cloud), the sign the volume's,
// never less than band in magnitude. A volume without stored surface points
// (synthetic ones) keeps +-band there.
//
//     SdfSampler sampler(readVolume("plant.vdb"));        // extracts the mesh once
//     SdfSamples s = sampler.sample(SampleSettings{});
//     writeSdfSamples("plant.npz", s);                    // pos / neg, float32
//
// Rotated copies (the Corn50 augmentation): copy j of K is rotated about z by
// 2 pi j / K. Rotating the sample coordinates is exact for an SDF: a point x
// of the copy takes the volume's value at R^-1 x, and is stored as x.
//
// Determinism: the samples are cut into fixed chunks of kSampleChunk; chunk c
// of copy j draws from its own std::mt19937_64 stream, seeded from
// (seed, j, c) alone, with hand-written uniform and Gaussian transforms, and
// the chunks are concatenated in order (their values are looked up in space
// order, a block of chunks at a time, and put back in sample order: the
// lookups' order changes no value). The result is identical for any
// thread count and from run to run (the Gaussian uses libm's log/cos/sin, so
// another C library could differ in the last bit); copy 0 of K equals the
// unrotated sample.
#include "cloudsdf/settings.h"
#include "cloudsdf/cloud.h"
#include "cloudsdf/mesh.h"
#include "cloudsdf/volume.h"

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cloudsdf {

/// Samples per RNG stream (fixed: it defines the sequence).
constexpr std::size_t kSampleChunk = 8192;
/// Largest accepted sample count (4 GB of output per 2.7e8; 1e9 is absurd).
constexpr std::uint64_t kMaxSampleCount = 1000000000ull;

/// DeepSDF's arrays: rows of x y z sdf, normalized units, row-major float32.
struct SdfSamples {
    std::vector<float> pos;  ///< #pos x 4, sdf > 0, in sample order
    std::vector<float> neg;  ///< #neg x 4, sdf <= 0, in sample order
    std::size_t posCount() const { return pos.size() / 4; }
    std::size_t negCount() const { return neg.size() / 4; }
};

/// The z rotation of copy `index` of `count`: angle 2 pi index / count.
/// @throw ValueError count < 1 or index outside [0, count)
Eigen::Matrix3d copyRotation(int index, int count);

/// Draws samples from one volume; built once (mesh extraction, area table),
/// then queried for any number of copies and seeds. Thread-safe after
/// construction. The volume must outlive the sampler.
class SdfSampler {
public:
    /// Extracts the zero level set (extractMesh, normalized units).
    /// @throw InputError no "sdf" grid, or no zero level set (an empty or
    ///        all-one-sign volume); Interrupted
    /// The volume's surface points (readVolume with points) give the values
    /// beyond the band; without them those stay +-band.
    explicit SdfSampler(const SdfVolume& volume,
                        openvdb::util::NullInterrupter* interrupter = nullptr);
    /// With the zero-level mesh passed in (normalized units).
    /// @throw InputError no "sdf" grid or a mesh without area
    SdfSampler(const SdfVolume& volume, TriangleMesh surface);
    /// The sampler keeps a reference to the volume: a temporary would dangle.
    explicit SdfSampler(SdfVolume&&, openvdb::util::NullInterrupter* = nullptr) = delete;
    SdfSampler(SdfVolume&&, TriangleMesh) = delete;
    ~SdfSampler();
    SdfSampler(SdfSampler&&) noexcept;

    /// N samples of copy `rotation` of `rotations` (see copyRotation).
    /// @throw ValueError bad settings or copy; Interrupted (polled per chunk)
    SdfSamples sample(const SampleSettings& settings, int rotation = 0, int rotations = 1,
                      openvdb::util::NullInterrupter* interrupter = nullptr) const;

    /// `count` points uniformly by area on the zero level set of copy
    /// `rotation`, normalized units (a stream separate from sample()'s).
    /// @throw ValueError count 0 or > kMaxSampleCount, bad copy
    PointCloud surfacePoints(std::uint64_t count, std::uint64_t seed, int rotation = 0,
                             int rotations = 1) const;

    /// The value sample() gives at x (normalized units, unrotated): the
    /// volume's trilinear value in the band, the true f beyond it.
    double value(const Vec3& x) const;

    const SdfVolume& volume() const;
    const TriangleMesh& surface() const;  ///< the zero-level mesh, normalized units
    double surfaceArea() const;           ///< its area, normalized units^2

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The volume's trilinear values (OpenVDB's BoxSampler, what sample() and
/// SdfSampler::value use) at `count` points given as x y z rows of `xyz`
/// (normalized units), into `out`; in parallel, polling `interrupter`.
/// @throw InputError no "sdf" grid; Interrupted
void trilinearValues(const SdfVolume& volume, const double* xyz, std::size_t count, float* out,
                     openvdb::util::NullInterrupter* interrupter = nullptr);

/// The volume's own settings undone: DeepSDF's NormalizationParameters, so
/// that normalized = (x + offset) * scale, for copy `rotation` of
/// `rotations`. Arrays: offset (3,) and scale (1,), float64; a rotated copy
/// (rotation != 0) adds rotation (3,3), float64, with
/// normalized_copy = rotation . ((x + offset) * scale); DeepSDF ignores it.
/// @throw IoError; ValueError bad copy
void writeNormalization(const std::string& path, const VolumeInfo& info, int rotation = 0,
                        int rotations = 1);

/// pos and neg as an .npz (float32, stored), atomically. @throw IoError
void writeSdfSamples(const std::string& path, const SdfSamples& samples);

/// "<dir>/<stem>_rot<NN><ext>" for copy j of K > 1 (NN zero-padded to at
/// least two digits, or to the digits of K - 1); `path` itself for K = 1.
std::string rotatedPath(const std::string& path, int rotation, int rotations);

/// The files one shape (or its K copies) produces; an empty path is skipped.
struct SampleFiles {
    std::string samples;        ///< .npz of pos/neg
    std::string normalization;  ///< .npz NormalizationParameters
    /// .ply SurfaceSamples: surfacePoints() of the copy in the cloud's units,
    /// x = n / scale - offset (DeepSDF's frame for them: its evaluate.py
    /// maps the reconstructed mesh so before the Chamfer distance). A
    /// rotated copy's are the cloud rotated about its centre -offset.
    std::string surface;
};

/// The files of every copy (rotatedPath of each non-empty path).
std::vector<SampleFiles> copyFiles(const SampleFiles& base, int rotations);

/// Rows written for one copy.
struct CopyCounts {
    std::size_t pos = 0, neg = 0;
};

/// Sample every copy (0 .. rotations-1) and write its files. Every file is
/// first written beside its target and all are renamed into place at the end,
/// so on any failure none of them is left (or changed). Returns the counts of
/// each copy (zeros when no samples path was given).
/// @throw ValueError bad settings or rotations outside 1..1000; IoError; Interrupted
std::vector<CopyCounts> writeSampleFiles(const SdfSampler& sampler, const SampleSettings& settings,
                      const SampleFiles& base, int rotations = 1,
                      openvdb::util::NullInterrupter* interrupter = nullptr);

}  // namespace cloudsdf
