#pragma once
// The paper's evaluation (its Figs. 3 and 4): how far the point-cloud SDF is
// from a mesh's true SDF, as a function of the cloud's density.
//
// For a mesh: normalize it to the unit sphere (DeepSDF's convention, the
// same fit as fitUnitSphere on its vertices), compute its true SDF (MeshSdf:
// exact distance, winding-number sign; unsigned when the mesh is not
// watertight), and for each density sample a cloud uniformly by area (fixed
// seed), build the cloud SDF (CloudSdf with filtering off: the samples are
// clean, and statistical outlier removal would only thin sharp edges and thin
// parts; normalization off: the samples are already in the mesh's normalized
// frame, so both SDFs share one frame), and for each eps and distance mode
// measure, in unit-sphere units:
//  - surface error: mean and 90th percentile of |f_cloud(x)| at points x on
//    the true surface (where the true SDF is 0);
//  - chamfer: symmetric Chamfer distance between the zero sets,
//    (mean_a d(a, Z_cloud) + mean_b |sdf_true(b)|) / 2, a from the true
//    surface, b from Z_cloud; Z_cloud is f_cloud's zero level set, sampled on
//    a narrow band (chamferResolution voxels across [-1,1]) and meshed with
//    OpenVDB's volumeToMesh; distances to it are exact point-to-triangle;
//  - sign accuracy: the fraction of random points of the cube [-1,1]^3, and
//    of random points within nearBand of the surface, where sign(f_cloud)
//    equals the sign of the true SDF (inside negative);
//  - surface fraction |P_s| / |P| and seconds (CloudSdf build, counted in
//    every row that uses it, plus that row's own work).
//
//     EvalReport r = evaluateMeshFile("spot.obj", EvalSettings{});
//     writeEvalCsv("spot.csv", r);
//     writeEvalPlot("spot.png", r);
//
#include "cloudsdf/cloud_sdf.h"
#include "cloudsdf/mesh.h"
#include "cloudsdf/mesh_sdf.h"
#include "cloudsdf/plane_distance.h"

#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cloudsdf {

struct EvalSettings {
    /// Points per unit area of the normalized mesh {10,30,100,300,1000,3000}
    std::vector<double> densities{10, 30, 100, 300, 1000, 3000};
    /// eps of eq. (1), normalized units {0, 0.02}
    std::vector<double> eps{0.0, 0.02};
    /// dist(x) modes to measure {plane}
    std::vector<DistanceMode> distances{DistanceMode::Plane};
    PlaneDistanceSettings plane;
    /// Cloud pipeline. eps, filter and normalize are overridden (see above).
    SdfSettings sdf;
    std::uint64_t seed = 1;           ///< cloud sampling seed {1}
    int surfaceSamples = 20000;       ///< true-surface points for the surface error {20000}
    int cubeSamples = 20000;          ///< random points of the cube {20000}
    int nearSamples = 10000;          ///< random points within nearBand {10000}
    double nearBand = 0.05;           ///< {0.05}
    int chamferResolution = 128;      ///< voxels across [-1,1] for Z_cloud {128}; 0: skip chamfer
    int chamferSamples = 20000;       ///< points drawn on Z_cloud {20000}
};

struct EvalRow {
    std::string mesh;                 ///< file name (or the name given)
    double density = 0;               ///< points per unit area
    std::size_t points = 0;           ///< |P|
    double eps = 0;
    DistanceMode distance = DistanceMode::Plane;
    double surfaceErrorMean = 0, surfaceErrorP90 = 0;  ///< normalized units
    double chamfer = 0;               ///< normalized units; NaN when Z_cloud is empty or skipped
    double signAccuracy = 0;          ///< 0..1; NaN when the truth is unsigned
    double signAccuracyNear = 0;      ///< 0..1; NaN when the truth is unsigned
    double signAccuracyInside = 0;    ///< cube points inside the mesh only; 0..1 or NaN
    double signAccuracyOutside = 0;   ///< cube points outside the mesh only; 0..1 or NaN
    double surfaceFraction = 0;       ///< |P_s| / |P|
    double seconds = 0;
};

struct EvalReport {
    std::string mesh;
    MeshTopology topology;
    bool signedTruth = true;          ///< false: open mesh, sign metrics are NaN
    double area = 0;                  ///< of the normalized mesh
    std::vector<EvalRow> rows;        ///< density-major, then eps, then distance
    std::vector<std::string> warnings;
    double seconds = 0;               ///< whole evaluation
};

/// The object size the percentages refer to: the normalized diameter, 2.
constexpr double kObjectSize = 2.0;

/// Evaluate a mesh (any units; it is normalized here).
/// @throw InputError no triangles, no area; ValueError a density <= 0 or not
///        finite, no densities or eps, eps outside 0..0.5, bad sample counts;
///        Interrupted
EvalReport evaluateMesh(const TriangleMesh& mesh, const std::string& name,
                        const EvalSettings& settings,
                        openvdb::util::NullInterrupter* interrupter = nullptr);

/// readMesh + evaluateMesh (the row's mesh is the file name).
EvalReport evaluateMeshFile(const std::string& path, const EvalSettings& settings,
                            openvdb::util::NullInterrupter* interrupter = nullptr);

/// CSV with the header
/// mesh,density,points,eps,distance,surface_error_mean,surface_error_p90,chamfer,sign_accuracy,sign_accuracy_near,surface_fraction,seconds
/// (distances in unit-sphere units, accuracies as fractions), atomically.
/// @throw IoError
void writeEvalCsv(const std::string& path, const EvalReport& report);
std::string evalCsv(const EvalReport& report);

/// A fixed-width table for a terminal (errors also as % of object size).
std::string evalTable(const EvalReport& report);

/// The report as JSON text (rows plus topology and warnings).
std::string evalJson(const EvalReport& report);

struct PlotSettings {
    int width = 800, height = 560;    ///< pixels {800 x 560}
};

/// PNG of the mean surface error (% of object size) against density (log
/// axis), one line per (eps, distance), like the paper's Figs. 3 and 4.
/// @throw IoError; ValueError no rows
void writeEvalPlot(const std::string& path, const EvalReport& report,
                   const PlotSettings& settings = {});

}  // namespace cloudsdf
