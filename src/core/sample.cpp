#include "cloudsdf/sample.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/io.h"
#include "cloudsdf/npz.h"
#include "detail/phase.h"
#include "detail/point_tree.h"

#include <openvdb/tools/Interpolation.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <random>
#include <utility>

namespace fs = std::filesystem;

namespace cloudsdf {

namespace {

// --- deterministic random streams -------------------------------------------

std::uint64_t mix(std::uint64_t z) {  // splitmix64's finalizer
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

enum Stream : std::uint64_t { kTrainingStream = 1, kSurfaceStream = 2 };

std::uint64_t streamSeed(std::uint64_t seed, Stream stream, int rotation, std::size_t chunk) {
    std::uint64_t h = mix(seed);
    h = mix(h ^ mix(static_cast<std::uint64_t>(stream)));
    h = mix(h ^ mix(static_cast<std::uint64_t>(rotation) + 0x100));
    return mix(h ^ mix(static_cast<std::uint64_t>(chunk) + 0x10000));
}

/// mt19937_64 with fixed transforms (std::*_distribution are
/// implementation-defined).
class Rng {
public:
    explicit Rng(std::uint64_t seed) : engine_(seed) {}
    /// [0, 1)
    double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
    /// Two independent standard normals (Box-Muller).
    void normal2(double& a, double& b) {
        const double u1 = 1.0 - uniform();  // (0, 1]
        const double u2 = uniform();
        const double r = std::sqrt(-2.0 * std::log(u1));
        const double t = 2.0 * M_PI * u2;
        a = r * std::cos(t);
        b = r * std::sin(t);
    }

private:
    std::mt19937_64 engine_;
};

void checkCopy(int rotation, int rotations) {
    if (rotations < 1) throw ValueError("rotations must be at least 1");
    if (rotation < 0 || rotation >= rotations)
        throw ValueError("rotation copy " + std::to_string(rotation) + " outside 0.." +
                         std::to_string(rotations - 1));
}

void checkCount(std::uint64_t count, const char* what) {
    if (count == 0) throw ValueError(std::string(what) + " must be at least 1");
    if (count > kMaxSampleCount)
        throw ValueError(std::string(what) + " " + std::to_string(count) +
                         " is absurdly large (at most " + std::to_string(kMaxSampleCount) + ")");
}

TriangleMesh zeroLevelMesh(const SdfVolume& volume) {
    MeshSettings settings;
    settings.normalized = true;
    return extractMesh(volume, settings);  // InputError when there is no zero level set
}

using Sampler = openvdb::tools::GridSampler<openvdb::FloatGrid::ConstAccessor,
                                            openvdb::tools::BoxSampler>;

}  // namespace

// --- settings -----------------------------------------------------------------

std::uint64_t SampleSettings::nearCount() const {
    return static_cast<std::uint64_t>(std::llround(static_cast<double>(count) * nearFraction));
}

void SampleSettings::validate() const {
    checkCount(count, "sample count");
    if (!(nearFraction >= 0.0 && nearFraction <= 1.0))
        throw ValueError("near-surface fraction must lie in [0, 1]");
    if (!(variance >= 0.0 && std::isfinite(variance)) || !(variance2 >= 0.0 && std::isfinite(variance2)))
        throw ValueError("variances must be finite and >= 0");
    checkCount(surfaceCount, "surface sample count");
}

Eigen::Matrix3d copyRotation(int index, int count) {
    checkCopy(index, count);
    const double a = 2.0 * M_PI * index / count;
    const double c = index == 0 ? 1.0 : std::cos(a), s = index == 0 ? 0.0 : std::sin(a);
    Eigen::Matrix3d r;
    r << c, -s, 0, s, c, 0, 0, 0, 1;
    return r;
}

// --- the sampler ----------------------------------------------------------------

namespace {
/// The last beyond-band query and its nearest distance (-1: none yet).
struct NearestHint {
    Vec3 at = Vec3::Zero();
    double distance = -1;
};
}  // namespace

struct SdfSampler::Impl {
    const SdfVolume* volume = nullptr;
    TriangleMesh mesh;
    std::vector<double> cdf;  // inclusive prefix sums of triangle areas
    /// guide[j]: the first triangle whose sum passes j / g of the area (g
    /// triangles; guide[g] = g), where surfacePoint's search starts
    std::vector<std::uint32_t> guide;
    double area = 0;
    /// P_s (the volume's surface points), for the true distance beyond the band
    std::unique_ptr<detail::PointTree> tree;
    float band = 0;  ///< the grid's background: |value| == band means beyond the band

    void buildTree() {
        band = volume->grid->background();
        if (volume->surfacePoints.empty()) return;  // then beyond-band values stay +-band
        tree = std::make_unique<detail::PointTree>(volume->surfacePoints);
    }

    /// The value at q (unrotated, normalized): the trilinear `v` inside the
    /// band; beyond it (all eight corners at +-band, so v is exactly +-band)
    /// eq. (1) from the surface points: dist = |q - nearest P_s| (what
    /// dist(x) is there in either distance mode: PlaneDistance blends to
    /// eq. (3) within a few spacings), sign from the volume,
    /// f = dist - eps outside, -dist - eps inside, never inside the band.
    float value(const Vec3& q, float v) const {
        NearestHint none;
        return value(q, v, none);
    }
    /// The same, bounding the search by the last point `hint` saw (the
    /// nearest surface point lies within d(last) + |q - last| of q).
    float value(const Vec3& q, float v, NearestHint& hint) const {
        if (!tree || std::abs(v) < band) return v;
        const double bound = hint.distance >= 0 ? hint.distance + (q - hint.at).norm() : 0;
        double d2 = 0;
        tree->nearest(q, d2, bound);
        const double d = std::sqrt(d2), eps = volume->info.eps();
        hint = {q, d};
        return v > 0 ? float(std::max<double>(band, d - eps)) : float(-std::max<double>(band, d + eps));
    }

    void buildTable() {
        cdf.resize(mesh.triangles.size());
        double sum = 0;
        for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
            const auto& t = mesh.triangles[i];
            const Vec3& a = mesh.vertices[t[0]];
            sum += 0.5 * (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a).norm();
            cdf[i] = sum;
        }
        area = sum;
        if (!(area > 0)) throw InputError("the zero level set has no area");
        const std::size_t g = cdf.size();
        guide.resize(g + 1);
        std::size_t i = 0;  // upper_bound of each bound in turn (the bounds increase)
        for (std::size_t j = 0; j < g; ++j) {
            const double bound = double(j) * (area / double(g));
            while (i < g && !(bound < cdf[i])) ++i;
            guide[j] = static_cast<std::uint32_t>(i);
        }
        guide[g] = static_cast<std::uint32_t>(g);
    }

    /// What a point uniformly by area on the mesh draws: which share of the
    /// area (u), and where in its triangle (r1, r2).
    struct Draw {
        double u, r1, r2;
    };
    static Draw draw(Rng& rng) {
        const double u = rng.uniform();
        const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
        return {u, r1, r2};
    }
    /// The point a draw names.
    Vec3 pointAt(const Draw& d) const {
        const double target = d.u * area;
        // The triangle is the first whose running sum passes target: a
        // binary search, started from the guide's bracket. target lies
        // between bucket j's bounds (j = floor(u g)) up to rounding, far
        // inside one bucket's width either side, so the answer lies in
        // [guide[j - 1], guide[j + 2]] and the search there finds it.
        const std::size_t g = cdf.size(), j = std::min(g - 1, static_cast<std::size_t>(d.u * double(g)));
        auto it = std::upper_bound(cdf.begin() + guide[j > 0 ? j - 1 : 0],
                                   cdf.begin() + guide[std::min(g, j + 2)], target);
        const std::size_t i = std::min<std::size_t>(it - cdf.begin(), cdf.size() - 1);
        const auto& t = mesh.triangles[i];
        return (1.0 - d.r1) * mesh.vertices[t[0]] + d.r1 * (1.0 - d.r2) * mesh.vertices[t[1]] +
               d.r1 * d.r2 * mesh.vertices[t[2]];
    }
    /// A point uniformly by area on the mesh.
    Vec3 surfacePoint(Rng& rng) const { return pointAt(draw(rng)); }
};

namespace {
void checkVolume(const SdfVolume& volume) {
    if (!volume.grid) throw InputError("the volume has no \"sdf\" grid");
}
}  // namespace

SdfSampler::SdfSampler(const SdfVolume& volume, openvdb::util::NullInterrupter* interrupter)
    : impl_(std::make_unique<Impl>()) {
    checkVolume(volume);
    impl_->volume = &volume;
    if (interrupter) interrupter->start("Extracting the zero level set");
    impl_->mesh = zeroLevelMesh(volume);
    if (interrupter) {
        interrupter->end();
        if (interrupter->wasInterrupted()) throw Interrupted();
    }
    impl_->buildTable();
    impl_->buildTree();
}

SdfSampler::SdfSampler(const SdfVolume& volume, TriangleMesh surface)
    : impl_(std::make_unique<Impl>()) {
    checkVolume(volume);
    impl_->volume = &volume;
    impl_->mesh = std::move(surface);
    if (impl_->mesh.triangles.empty()) throw InputError("the zero-level mesh has no triangles");
    impl_->buildTable();
    impl_->buildTree();
}

SdfSampler::~SdfSampler() = default;
SdfSampler::SdfSampler(SdfSampler&&) noexcept = default;

const SdfVolume& SdfSampler::volume() const { return *impl_->volume; }
const TriangleMesh& SdfSampler::surface() const { return impl_->mesh; }
double SdfSampler::surfaceArea() const { return impl_->area; }

double SdfSampler::value(const Vec3& x) const {
    const openvdb::FloatGrid& grid = *impl_->volume->grid;
    const openvdb::FloatGrid::ConstAccessor accessor = grid.getConstAccessor();
    Sampler sampler(accessor, grid.transform());  // keeps a reference to the accessor
    return impl_->value(x, sampler.wsSample(openvdb::Vec3d(x.x(), x.y(), x.z())));
}

void trilinearValues(const SdfVolume& volume, const double* xyz, std::size_t count, float* out,
                     openvdb::util::NullInterrupter* interrupter) {
    checkVolume(volume);
    const openvdb::FloatGrid& grid = *volume.grid;
    constexpr std::size_t kChunk = 16384;
    std::atomic<bool> cancelled{false};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, kChunk), [&](const tbb::blocked_range<std::size_t>& r) {
        if (cancelled || (interrupter && interrupter->wasInterrupted())) {
            cancelled = true;
            return;
        }
        const openvdb::FloatGrid::ConstAccessor accessor = grid.getConstAccessor();
        Sampler sampler(accessor, grid.transform());  // as sample() and value()
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            out[i] = sampler.wsSample(openvdb::Vec3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
    });
    if (cancelled) throw Interrupted();
}

namespace {

/// A block of samples in the order sample() looks their values up in:
/// bucketed by cells of a 16^3 grid over [-1, 1]^3 (outside it clamped),
/// the cells in Morton order, each cell's samples in sample order (a
/// counting sort: linear, deterministic). Drawn in sample order,
/// neighbouring samples lie anywhere on the surface, and each trilinear
/// lookup and nearest-point search missed the caches; in this order most
/// hit the leaves and tree nodes the one before used, and its answer
/// bounds the next search. (16^3 cells: few enough that the sort's writes
/// stay in cache, small enough, 2 leaves a side at 256^3, for the lookups.)
struct SpaceOrder {
    std::vector<Vec3> points;          ///< R^-1 x, where the volume is asked
    std::vector<std::uint32_t> index;  ///< each one's place in the block
};

SpaceOrder spaceOrder(const std::vector<Vec3>& x, const Eigen::Matrix3d& Rinv) {
    constexpr int kBits = 4, kCells = 1 << kBits, kAll = kCells * kCells * kCells;
    auto cellOf = [](double c) {
        const double i = std::floor((c + 1.0) * (0.5 * kCells));
        return i >= 0 ? static_cast<std::uint32_t>(std::min(i, double(kCells - 1))) : 0u;  // NaN: 0
    };
    std::uint32_t spread[kCells];  // 4 bits to every third of 12
    for (std::uint32_t v = 0; v < std::uint32_t(kCells); ++v) {
        spread[v] = 0;
        for (int b = 0; b < kBits; ++b) spread[v] |= ((v >> b) & 1u) << (3 * b);
    }
    // The sort in slices at once: each slice counts its cells, then places
    // its samples after those of every cell before and of the slices before
    // in the same cell: the serial sort's order, whatever the threads.
    const std::size_t n = x.size(), slices = (n + kSampleChunk - 1) / kSampleChunk;
    std::vector<std::uint16_t> cell(n);
    std::vector<std::uint32_t> start(slices * kAll, 0);  // slice by slice
    tbb::parallel_for(std::size_t(0), slices, [&](std::size_t t) {
        std::uint32_t* count = &start[t * kAll];
        for (std::size_t i = t * kSampleChunk; i < std::min(n, (t + 1) * kSampleChunk); ++i) {
            const Vec3 q = Rinv * x[i];
            cell[i] = static_cast<std::uint16_t>(spread[cellOf(q.x())] | spread[cellOf(q.y())] << 1 |
                                                 spread[cellOf(q.z())] << 2);
            ++count[cell[i]];
        }
    });
    std::uint32_t sum = 0;
    for (int c = 0; c < kAll; ++c)
        for (std::size_t t = 0; t < slices; ++t) sum += std::exchange(start[t * kAll + c], sum);
    SpaceOrder order{std::vector<Vec3>(n), std::vector<std::uint32_t>(n)};
    tbb::parallel_for(std::size_t(0), slices, [&](std::size_t t) {
        std::uint32_t* next = &start[t * kAll];
        for (std::size_t i = t * kSampleChunk; i < std::min(n, (t + 1) * kSampleChunk); ++i) {
            const std::uint32_t j = next[cell[i]]++;
            order.points[j] = Rinv * x[i];
            order.index[j] = static_cast<std::uint32_t>(i);
        }
    });
    return order;
}

/// Chunks drawn, ordered and looked up at once: bounds the memory of a
/// huge count (about 60 bytes a sample of the block besides the result).
constexpr std::size_t kChunksPerBlock = 64;
/// Values looked up per task.
constexpr std::size_t kLookupRun = 4096;

/// `more` elements more, the room growing geometrically (block after block).
void growBy(std::vector<float>& v, std::size_t more) {
    if (v.capacity() - v.size() < more) v.reserve(std::max(v.size() + more, 2 * v.capacity()));
    v.resize(v.size() + more);
}

}  // namespace

SdfSamples SdfSampler::sample(const SampleSettings& settings, int rotation, int rotations,
                              openvdb::util::NullInterrupter* interrupter) const {
    settings.validate();
    const Eigen::Matrix3d R = copyRotation(rotation, rotations);
    const Eigen::Matrix3d Rinv = R.transpose();
    const std::uint64_t n = settings.count, near = settings.nearCount();
    const double s1 = std::sqrt(settings.variance), s2 = std::sqrt(settings.variance2);
    const std::size_t chunks = static_cast<std::size_t>((n + kSampleChunk - 1) / kSampleChunk);
    static_assert(kSampleChunk % 2 == 0, "a chunk must hold whole near-surface pairs");
    const openvdb::FloatGrid& grid = *impl_->volume->grid;

    const detail::PhaseScope phase(interrupter, "Sampling");
    std::atomic<bool> cancelled{false};
    std::atomic<std::uint64_t> finished{0};  // samples drawn plus samples looked up, of 2 n
    auto stopped = [&] {
        if (!cancelled && interrupter && interrupter->wasInterrupted(int(50 * finished / n)))
            cancelled = true;
        return cancelled.load();
    };
    SdfSamples all;
    for (std::size_t block = 0; block < chunks; block += kChunksPerBlock) {
        const std::uint64_t first = std::uint64_t(block) * kSampleChunk;
        const std::uint64_t last = std::min<std::uint64_t>(n, first + kChunksPerBlock * kSampleChunk);
        const std::size_t size = static_cast<std::size_t>(last - first);

        // 1. The points, chunk by chunk from each chunk's own stream.
        std::vector<Vec3> x(size);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(block, std::min(chunks, block + kChunksPerBlock), 1),
                          [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t c = range.begin(); c != range.end(); ++c) {
                if (stopped()) return;
                Rng rng(streamSeed(settings.seed, kTrainingStream, rotation, c));
                const std::uint64_t begin = std::uint64_t(c) * kSampleChunk;
                const std::uint64_t end = std::min<std::uint64_t>(n, begin + kSampleChunk);
                // near pairs in batches: first every draw, in stream order,
                // then the lookups, which miss the caches (the area table,
                // the triangles) and overlap when no call lies between them
                constexpr std::size_t kBatch = 32;
                Impl::Draw draws[kBatch];
                double g[kBatch][6];
                std::uint64_t k = begin;
                while (k < std::min(end, near)) {
                    const std::size_t pairs = std::min<std::uint64_t>(kBatch, (std::min(end, near) - k + 1) / 2);
                    for (std::size_t b = 0; b < pairs; ++b) {
                        draws[b] = Impl::draw(rng);
                        rng.normal2(g[b][0], g[b][1]);
                        rng.normal2(g[b][2], g[b][3]);
                        rng.normal2(g[b][4], g[b][5]);
                    }
                    for (std::size_t b = 0; b < pairs; ++b, k += 2) {
                        const Vec3 p = R * impl_->pointAt(draws[b]);
                        x[k - first] = p + s1 * Vec3(g[b][0], g[b][1], g[b][2]);
                        if (k + 1 < near) x[k + 1 - first] = p + s2 * Vec3(g[b][3], g[b][4], g[b][5]);
                    }
                }
                for (k = std::max(begin, near); k < end; ++k) {
                    const double u = rng.uniform(), v = rng.uniform(), w = rng.uniform();
                    x[k - first] = Vec3(2 * u - 1, 2 * v - 1, 2 * w - 1);
                }
                finished += end - begin;
            }
        });
        if (cancelled) throw Interrupted();

        // 2. The values at R^-1 x, in space order (any order gives the same;
        // the order is freed before the rows are made).
        const std::vector<float> value = [&] {
            const SpaceOrder order = spaceOrder(x, Rinv);
            std::vector<float> v(size);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, (size + kLookupRun - 1) / kLookupRun, 1),
                              [&](const tbb::blocked_range<std::size_t>& range) {
                const openvdb::FloatGrid::ConstAccessor accessor = grid.getConstAccessor();
                Sampler sampler(accessor, grid.transform());  // keeps a reference to the accessor
                NearestHint hint;
                for (std::size_t r = range.begin(); r != range.end(); ++r) {
                    if (stopped()) return;
                    const std::size_t end = std::min(size, (r + 1) * kLookupRun);
                    for (std::size_t j = r * kLookupRun; j < end; ++j) {
                        const Vec3& q = order.points[j];
                        v[order.index[j]] = impl_->value(q, sampler.wsSample(openvdb::Vec3d(q.x(), q.y(), q.z())), hint);
                    }
                    finished += end - r * kLookupRun;
                }
            });
            return v;
        }();
        if (cancelled) throw Interrupted();

        // 3. The rows by sign, in sample order: each chunk's after those
        // of the chunks before it.
        const std::size_t slices = (size + kSampleChunk - 1) / kSampleChunk;
        std::vector<std::size_t> posBefore(slices + 1, 0);
        tbb::parallel_for(std::size_t(0), slices, [&](std::size_t t) {
            const auto begin = value.begin() + t * kSampleChunk;
            posBefore[t + 1] = static_cast<std::size_t>(std::count_if(
                begin, begin + std::min(kSampleChunk, size - t * kSampleChunk), [](float v) { return v > 0.0f; }));
        });
        std::partial_sum(posBefore.begin(), posBefore.end(), posBefore.begin());
        const std::size_t pos0 = all.pos.size(), neg0 = all.neg.size();
        growBy(all.pos, 4 * posBefore[slices]);
        growBy(all.neg, 4 * (size - posBefore[slices]));
        tbb::parallel_for(std::size_t(0), slices, [&](std::size_t t) {
            float* pos = all.pos.data() + pos0 + 4 * posBefore[t];
            float* neg = all.neg.data() + neg0 + 4 * (t * kSampleChunk - posBefore[t]);
            for (std::size_t k = t * kSampleChunk; k < std::min(size, (t + 1) * kSampleChunk); ++k) {
                float*& row = value[k] > 0.0f ? pos : neg;
                *row++ = float(x[k].x());
                *row++ = float(x[k].y());
                *row++ = float(x[k].z());
                *row++ = value[k];
            }
        });
    }
    return all;
}

PointCloud SdfSampler::surfacePoints(std::uint64_t count, std::uint64_t seed, int rotation,
                                     int rotations) const {
    checkCount(count, "surface sample count");
    const Eigen::Matrix3d R = copyRotation(rotation, rotations);
    PointCloud points(count);
    const std::size_t chunks = static_cast<std::size_t>((count + kSampleChunk - 1) / kSampleChunk);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t c = range.begin(); c != range.end(); ++c) {
            Rng rng(streamSeed(seed, kSurfaceStream, rotation, c));
            const std::uint64_t begin = std::uint64_t(c) * kSampleChunk;
            const std::uint64_t end = std::min<std::uint64_t>(count, begin + kSampleChunk);
            for (std::uint64_t k = begin; k < end; ++k) points[k] = R * impl_->surfacePoint(rng);
        }
    });
    return points;
}

// --- files ------------------------------------------------------------------------

void writeSdfSamples(const std::string& path, const SdfSamples& samples) {
    writeNpz(path, {NpyArray::of("pos", samples.pos, {samples.posCount(), 4}),
                    NpyArray::of("neg", samples.neg, {samples.negCount(), 4})});
}

void writeNormalization(const std::string& path, const VolumeInfo& info, int rotation,
                        int rotations) {
    const Eigen::Matrix3d R = copyRotation(rotation, rotations);
    const std::vector<double> offset{info.offset.x(), info.offset.y(), info.offset.z()};
    const std::vector<double> scale{info.scale};
    std::vector<double> r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r.push_back(R(i, j));
    std::vector<NpyArray> arrays{NpyArray::of("offset", offset), NpyArray::of("scale", scale)};
    if (rotation != 0) arrays.push_back(NpyArray::of("rotation", r, {3, 3}));
    writeNpz(path, arrays);
}

std::string rotatedPath(const std::string& path, int rotation, int rotations) {
    checkCopy(rotation, rotations);
    if (rotations == 1) return path;
    int digits = 2;
    for (int m = rotations - 1; m >= 100; m /= 10) ++digits;
    std::string nn = std::to_string(rotation);
    nn.insert(0, std::max<int>(0, digits - int(nn.size())), '0');
    const fs::path p(path);
    return (p.parent_path() / (p.stem().string() + "_rot" + nn + p.extension().string())).string();
}

std::vector<SampleFiles> copyFiles(const SampleFiles& base, int rotations) {
    checkCopy(0, rotations);
    std::vector<SampleFiles> files;
    auto name = [&](const std::string& p, int j) {
        return p.empty() ? std::string() : rotatedPath(p, j, rotations);
    };
    for (int j = 0; j < rotations; ++j)
        files.push_back({name(base.samples, j), name(base.normalization, j), name(base.surface, j)});
    return files;
}

std::vector<CopyCounts> writeSampleFiles(const SdfSampler& sampler, const SampleSettings& settings,
                      const SampleFiles& base, int rotations,
                      openvdb::util::NullInterrupter* interrupter) {
    settings.validate();
    if (rotations < 1 || rotations > 1000) throw ValueError("rotations must lie in 1..1000");
    const std::vector<SampleFiles> files = copyFiles(base, rotations);

    // Every target's directory is checked before any work is done.
    struct Pending {
        std::unique_ptr<AtomicFile> file;
        int copy;
        int kind;  // 0 samples, 1 normalization, 2 surface
    };
    std::vector<Pending> pending;
    for (int j = 0; j < rotations; ++j) {
        const std::string* paths[3] = {&files[j].samples, &files[j].normalization, &files[j].surface};
        for (int kind = 0; kind < 3; ++kind)
            if (!paths[kind]->empty())
                pending.push_back({std::make_unique<AtomicFile>(*paths[kind]), j, kind});
    }
    const VolumeInfo& info = sampler.volume().info;
    std::vector<CopyCounts> counts(rotations);
    for (Pending& p : pending) {
        const std::string& tmp = p.file->tempPath();
        switch (p.kind) {
        case 0: {
            const SdfSamples samples = sampler.sample(settings, p.copy, rotations, interrupter);
            counts[p.copy] = {samples.posCount(), samples.negCount()};
            writeSdfSamples(tmp, samples);
            break;
        }
        case 1: writeNormalization(tmp, info, p.copy, rotations); break;
        case 2: {
            // DeepSDF's SurfaceSamples are in the shape's own frame: its
            // evaluate.py maps the reconstruction by x = n / scale - offset
            // before the Chamfer distance
            PointCloud points = sampler.surfacePoints(settings.surfaceCount, settings.seed, p.copy, rotations);
            for (Vec3& x : points) x = x / info.scale - info.offset;
            writeCloudPly(tmp, points);
            break;
        }
        }
    }
    std::vector<std::string> committed;
    try {
        for (Pending& p : pending) {
            p.file->commit();
            committed.push_back(p.file->targetPath());
        }
    } catch (...) {
        std::error_code ec;
        for (const std::string& c : committed) fs::remove(c, ec);
        throw;
    }
    return counts;
}

}  // namespace cloudsdf
