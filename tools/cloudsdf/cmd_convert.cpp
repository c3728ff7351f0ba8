// cloudsdf convert: point cloud -> eps-corrected SDF volume (.vdb).
#include "command.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/volume.h>

#include <tbb/global_control.h>

#include <cstdio>
#include <memory>
#include <thread>

namespace cloudsdf::cli {
namespace {

struct ConvertOptions {
    std::string input, output;
    ConvertSettings settings;
    bool noFilter = false, noNormalize = false, quiet = false, pointDataGrids = false;
    std::string distance = "plane";
    std::string sign = "solid";
    std::string frame = "normalized";
    int threads = 0;
    unsigned seed = 0;
};

int runConvert(const ConvertOptions& o) {
    std::unique_ptr<tbb::global_control> limit;
    if (o.threads > 0)
        limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, o.threads);
    ConvertSettings s = o.settings;
    s.sdf.filter = !o.noFilter;
    s.sdf.normalize = !o.noNormalize;
    s.sdf.distance = parseDistanceMode(o.distance);
    s.sdf.sign = parseSignMode(o.sign);
    checkOutputs({o.input}, {o.output});  // before any work
    Progress progress(o.quiet);

    progress.phase("Loading " + o.input);
    PointCloud cloud = readCloud(o.input);
    progress.done(std::to_string(cloud.size()) + " points");

    progress.phase("Converting");
    SdfVolume volume;
    try {
        volume = convertCloud(cloud, s, &progress);
    } catch (const Interrupted&) {
        throw;
    } catch (const Error& e) {
        throw Error(o.input + ": " + e.what());
    }
    volume.info.source = o.input;
    volume.info.frame = o.frame;
    writeInfo(volume.info, *volume.grid);
    progress.done(std::to_string(volume.info.pointsFiltered) + " filtered, " +
                  std::to_string(volume.info.surfacePoints) + " surface points, " +
                  std::to_string(volume.info.activeVoxels) + " band voxels");

    progress.phase("Writing " + o.output);
    writeVolume(o.output, volume, o.pointDataGrids ? PointStorage::PointDataGrids : PointStorage::Lists);
    progress.done();
    return 0;
}

std::function<int()> setupConvert(CLI::App& app) {
    auto o = std::make_shared<ConvertOptions>();
    auto& s = o->settings;
    app.add_option("input", o->input, "point cloud (.ply .pcd .xyz .txt .csv .pts)")->required();
    app.add_option("-o,--output", o->output, "output volume (.vdb)")->required();
    app.add_option("--resolution", s.volume.resolution, "voxels across [-1,1] (voxel = 2/N)")
        ->capture_default_str()->check(CLI::Range(8, 4096));
    app.add_option("--eps", s.sdf.eps, "eps of f = vis*dist - eps, normalized units")
        ->capture_default_str()->check(CLI::Range(0.0, 0.5));
    app.add_option("--views", s.sdf.visibility.views, "viewpoints on a sphere of radius 2")
        ->capture_default_str()->check(CLI::Range(1, 10000));
    app.add_option("--distance", o->distance,
                   "dist(x): point (eq. 3 of the paper) or plane (local tangent planes near the cloud)")
        ->capture_default_str()->check(CLI::IsMember({"point", "plane"}));
    app.add_option("--sign", o->sign,
                   "vis(x): hpr (eq. 2 of the paper) or solid (hpr, then enclosed regions and the "
                   "side under the surface of closed parts made inside)")
        ->capture_default_str()->check(CLI::IsMember({"hpr", "solid"}));
    app.add_option("--band", s.volume.band,
                   "half-width of the active band, normalized units (0: 0.1 + eps + 2 voxels)")
        ->capture_default_str()->check(CLI::Range(0.0, 2.0));
    app.add_option("--gamma-sign", s.sdf.visibility.gammaSign,
                   "sign-test HPR radius R = 10^gamma * farthest query from the view")
        ->capture_default_str()->check(CLI::Range(0.0, 6.0));
    app.add_option("--gamma-surface", s.sdf.visibility.gammaSurface,
                   "surface-selection HPR radius R = 10^gamma * farthest point from the view")
        ->capture_default_str()->check(CLI::Range(0.0, 6.0));
    app.add_option("--filter-neighbors", s.sdf.filterSettings.neighbors,
                   "statistical outlier removal: neighbours averaged")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    app.add_option("--filter-stddev", s.sdf.filterSettings.stddevMultiplier,
                   "statistical outlier removal: threshold in standard deviations")
        ->capture_default_str()->check(CLI::PositiveNumber);
    app.add_flag("--no-filter", o->noFilter, "skip statistical outlier removal");
    app.add_option("--margin", s.sdf.margin,
                   "normalization margin: the cloud fills radius 1/margin (DeepSDF's preprocessing: 1.03)")
        ->capture_default_str()->check(CLI::Range(1.0, 2.0));
    app.add_flag("--no-normalize", o->noNormalize,
                 "take coordinates as already normalized (inside the unit sphere)");
    app.add_option("--frame", o->frame,
                   "frame of the written grid: normalized (the unit sphere, DeepSDF's) or cloud (transform "
                   "and values in the cloud's units and place: f(p) ~ -eps / scale at cloud points; "
                   "docs/volume-format.md)")
        ->capture_default_str()->check(CLI::IsMember({"normalized", "cloud"}));
    app.add_flag("--point-data-grids", o->pointDataGrids,
                 "store the points as OpenVDB point grids (as 0.1.0 did: for OpenVDB's point tools "
                 "and Houdini; pyopenvdb's readAll() then refuses the file) instead of Vec3S point "
                 "lists (docs/volume-format.md)");
    app.add_option("--threads", o->threads, "worker threads (0: all cores)")
        ->capture_default_str()->check(CLI::Range(0, 1024));
    app.add_option("--seed", o->seed, "random seed (the conversion itself is deterministic)")
        ->capture_default_str();
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runConvert(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(10, "convert", "point cloud -> signed distance volume (.vdb)", setupConvert);

}  // namespace cloudsdf::cli
