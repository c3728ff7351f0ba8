#pragma once
// Every setting of the pipeline and its default, in one place.
//
// Each stage's header documents what its settings do to it; this header only
// holds them, so that a default is written once: the stages, VolumeInfo (what
// a volume stores of how it was made: include/cloudsdf/volume.h), the CLI's
// options (tools/cloudsdf/options.h binds them for every subcommand that
// converts) and the Python module all take them from here. Defaults are the
// measured best; docs/parameters.md says how each was chosen. The studies
// (eval.h, synth.h, preprocess.h) keep their own settings beside them: they
// are a layer above and reuse these.
//
// Plain data only: no stage's code is needed to include it.
#include <cstdint>
#include <string>

namespace cloudsdf {

// Stage 1: statistical outlier removal (filter.h).
struct OutlierFilterSettings {
    int neighbors = 10;             ///< k of the k-nearest-neighbour mean {10}
    double stddevMultiplier = 3.0;  ///< threshold in standard deviations {3.0}
    // Both chosen by measurement (docs/parameters.md): 50 and 1.0, PCL's
    // tutorial values, remove the upper 12-16% of every outlier-free cloud.

    /// Who computes it. Both give the same inliers; PclClass is
    /// pcl::StatisticalOutlierRemoval itself (one thread; in libcloudsdf.so,
    /// not in programs that link libcloudsdf.a without its PCL unit:
    /// src/detail/pcl_reference.h), Parallel the same statistic over the
    /// same floats with nanoflann's kd-tree, from all TBB threads {Parallel}
    enum class Implementation { Parallel, PclClass } implementation = Implementation::Parallel;
};

// Stage 4: hidden point removal and vis(x) (visibility.h).
/// How a view's convex hull is computed. Both give the same hull, up to
/// points within rounding distance of a facet (docs/performance.md).
enum class HullAlgorithm {
    /// The lower hull of the points lifted from C (src/detail/lower_hull.h): exact
    /// integer predicates, several times faster than Qhull where most
    /// points are hull vertices (clouds sampled from meshes) {default}
    Lifted,
    /// Qhull (Qt Qc), the reference; also the fallback of Lifted on
    /// degenerate input
    Qhull,
};

struct VisibilitySettings {
    int views = 50;            ///< k, viewpoints on a Fibonacci sphere {50}
    double viewRadius = 2.0;   ///< radius of that sphere, normalized units {2}
    /// Sign-test radius: R = 10^gammaSign * (largest |x - C| over the region
    /// that will be queried). See docs/parameters.md for the measurement. {1}
    double gammaSign = 1.0;
    /// Surface-selection radius: R = 10^gammaSurface * max |p - C| over the
    /// cloud. See docs/parameters.md. {1.5}
    double gammaSurface = 1.5;
    /// Bytes the k sign hulls may hold together when they are kept, as
    /// CloudSdf::sign keeps them (eval, the Python module) {0: half the
    /// physical memory}. Beyond it sign() throws instead of exhausting
    /// memory: on a noise-free sheet every point is a hull vertex from every
    /// view. (`convert` sweeps the views and holds a few hulls at a time.)
    double memoryBudget = 0;
    /// How each view's hull is computed {Lifted}
    HullAlgorithm hull = HullAlgorithm::Lifted;
    /// Side of the cubes, normalized units, the surface hulls take one point
    /// of (per view the one nearest the view): a cube whose point the view
    /// sees gives all its points to P_s. Taken only at 1.25 points a cube or
    /// more and where the first two views, computed both ways, agree to 95%;
    /// VisibilityModel::settings() says 0 where not. 0: every point, the
    /// exact P_s of METHOD.md {0; convert sets it from
    /// VolumeSettings::surfaceHullCell}
    double surfaceCell = 0;
};

// Stage 5: dist(x) (plane_distance.h).
/// Which dist(x) the cloud SDF uses.
enum class DistanceMode {
    Point,  ///< eq. (3) of the paper: distance to the nearest surface point
    Plane,  ///< PlaneDistance: local tangent planes near the cloud {default}
};

/// "point" or "plane". @throw ValueError anything else
DistanceMode parseDistanceMode(const std::string& name);
const char* distanceModeName(DistanceMode mode);

struct PlaneDistanceSettings {
    int normalNeighbors = 10;  ///< k of the PCA plane fit (and of the spacing) {10}; >= 3
    int queryNeighbors = 6;    ///< planes blended per query {6}; >= 1
    /// Width of the Gaussian weights, in units of h {0.5}; > 0.
    double weightWidth = 0.5;
    /// Blend to eq. (3) between d0 = blendStart * h {1.5} and blendEnd * h {3};
    /// 0 <= blendStart < blendEnd.
    double blendStart = 1.5;
    double blendEnd = 3.0;
    double cover = 1.0;
    /// Widen normalNeighbors, queryNeighbors and weightWidth up to twice
    /// when the cloud measures noisy (PlaneDistance::noise) {on}
    bool adaptToNoise = true;
};

// Stages 1-5 together: f(x) = vis(x) * dist(x) - eps (cloud_sdf.h).
/// How vis(x) of eq. (1) is decided.
enum class SignMode {
    Hpr,    ///< the paper's eq. (2): visible from some view
    Solid,  ///< eq. (2), then closed parts made solid on the band (solid_sign.h) {default}
};
/// "hpr" or "solid". @throw ValueError anything else
SignMode parseSignMode(const std::string& name);
const char* signModeName(SignMode mode);

struct SdfSettings {
    bool filter = true;                 ///< statistical outlier removal {on}
    OutlierFilterSettings filterSettings;
    bool normalize = true;              ///< fit the unit sphere {on}; off: the
                                        ///< cloud is taken as already normalized
    /// The cloud fills radius 1 / margin of the unit sphere {1}; 1 .. 2.
    /// DeepSDF's own preprocessing uses 1.03 (`preprocess`'s default: docs/deepsdf.md).
    double margin = 1.0;
    VisibilitySettings visibility;
    /// vis(x): the paper's HPR alone, or HPR with closed parts made solid
    /// (docs/parameters.md, "Sign", measures both) {Solid}. Solid acts on
    /// the sampled band (buildVolume); CloudSdf::sign() is eq. (2) alone.
    SignMode sign = SignMode::Solid;
    double eps = 0.02;                  ///< eps of eq. (1), normalized units {0.02}
    /// dist(x): Point is eq. (3); Plane removes its sparse-sampling
    /// overestimate near the surface (docs/eval.md measures both) {Plane}
    DistanceMode distance = DistanceMode::Plane;
    PlaneDistanceSettings plane;
    /// Queries reach |x| <= max(sqrt(3), max|p| + queryMargin): the cube
    /// [-1,1]^3 and a margin around the cloud. Sets the sign-test radius.
    double queryMargin = 0.25;
};

// Stage 6: the sampled volume (volume.h).
struct VolumeSettings {
    int resolution = 256;   ///< voxels across [-1,1] {256}; 8 .. 4096
    /// Half-width of the band of active voxels in normalized units; <= 0
    /// selects the default 0.1 + eps + 2 voxels (DeepSDF clamps |sdf| to 0.1).
    double band = 0;
    /// The sign hulls' points: at most one per cube of this many voxels a
    /// side (the one nearest the view), so a dense cloud's 50 hulls hold the
    /// grid's detail and not every point. The hull of a subset lies inside
    /// the exact one: it sees every voxel the exact hull sees, and a few
    /// voxels just under the surface besides, which the solid sign then
    /// corrects (docs/parameters.md, "The sign hulls' subset") {< 0: 4 with
    /// the solid sign, 0 with hpr}; 0: every point (the exact eq. (2)).
    double signHullCell = -1;
    /// The surface hulls' cubes (VisibilitySettings::surfaceCell), in voxels:
    /// P_s from one point per cube and view, all of a seen cube's points
    /// kept, where the cloud is dense and the cubes agree with exact HPR
    /// (docs/parameters.md, "The surface hulls' subset") {< 0: 2 with the
    /// solid sign, 0 with hpr}; 0: every point (the exact P_s).
    double surfaceHullCell = -1;
};

/// The sign hull cell `volume` asks for under `sign`: its own, or the
/// default (a volume records this).
inline double signHullCell(const VolumeSettings& volume, SignMode sign) {
    return volume.signHullCell >= 0 ? volume.signHullCell : sign == SignMode::Solid ? 4.0 : 0.0;
}

/// The surface hull cell `volume` asks for under `sign` (a volume records it).
inline double surfaceHullCell(const VolumeSettings& volume, SignMode sign) {
    return volume.surfaceHullCell >= 0 ? volume.surfaceHullCell : sign == SignMode::Solid ? 2.0 : 0.0;
}

struct ConvertSettings {
    SdfSettings sdf;
    VolumeSettings volume;
};

// Stage 7: meshes of a level set (mesh.h).
struct MeshSettings {
    double iso = 0.0;         ///< level to extract, normalized units {0}
    double adaptivity = 0.0;  ///< OpenVDB's adaptivity, 0 .. 1 {0}
    bool normalized = false;  ///< keep unit-sphere coordinates {false: cloud units}
};

// Stage 8: DeepSDF samples (sample.h).
struct SampleSettings {
    std::uint64_t count = 500000;   ///< N, all samples {500000}; 1 .. kMaxSampleCount
    double nearFraction = 0.94;     ///< share near the zero level set {47/50}; 0 .. 1
    double variance = 0.005;        ///< first perturbation's variance, normalized units^2 {0.005}
    double variance2 = 0.0005;      ///< second perturbation's variance {0.0005}
    std::uint64_t seed = 0;         ///< RNG seed {0}
    /// Points in the SurfaceSamples .ply {30000, the default of DeepSDF's
    /// SampleVisibleMeshSurface}; >= 1.
    std::uint64_t surfaceCount = 30000;

    /// round(count * nearFraction): near-surface samples (two per surface
    /// point; an odd count leaves the last point with one).
    std::uint64_t nearCount() const;
    /// @throw ValueError count 0 or > kMaxSampleCount, nearFraction outside
    ///        [0,1], a variance negative or not finite, surfaceCount 0
    void validate() const;
};

// Stage 9: areas and volumes (measure.h).
/// How the total area S and volume V of a volume are measured.
enum class MeasureMethod {
    Mesh,      ///< sums over the extracted triangles (default: see docs/area.md)
    LevelSet,  ///< OpenVDB's LevelSetMeasure (smeared Dirac delta, 3 voxels wide)
};

/// Which estimator gives PartMeasure::leafArea.
enum class LeafAreaMethod {
    /// the cloud's thin points times their area per point, from the density
    /// inside the leaves (default); needs the cloud stored in the volume
    /// (volumes from older versions and ideal ones: Medial instead)
    Points,
    Medial,   ///< the thin surface moved onto the sheet and projected
    Steiner,  ///< V_thin / eps - S_thin / 2
};

/// "points", "medial", "steiner"
const char* leafAreaMethodName(LeafAreaMethod method);

struct MeasureSettings {
    MeasureMethod method = MeasureMethod::Mesh;
    LeafAreaMethod leafMethod = LeafAreaMethod::Points;
    /// A vertex is thick where f along its inward normal drops below
    /// -(1 + thickDepth) eps: parts whose own half-thickness exceeds
    /// thickDepth * eps {1}; > 0. Lower values let mis-signed voxels inside
    /// a leaf's slab (f down to -2 eps) turn leaf surface thick; higher ones
    /// count more of a thick part's ends (within eps of a cap) as thin.
    double thickDepth = 1.0;
    /// Adaptivity of the mesh measured (0 .. 1) {0}.
    double adaptivity = 0.0;
    /// Points leaf area: radius of the disks the density is counted in, in
    /// units of eps {0.5}; > 0.
    double pointRadius = 0.5;
    /// Keep the measured mesh and its per-triangle classification in the
    /// result (AreaMeasure::mesh, thin, medial) {false}.
    bool keepMesh = false;
    /// Also the medial estimate (PartMeasure::leafAreaMedial, and
    /// AreaMeasure::sheetSpread) when another estimator gives the leaf area
    /// {false}: it costs ~8% of the points estimator's time. (Steiner's is
    /// always there: it is free.)
    bool compareEstimators = false;
};

}  // namespace cloudsdf
