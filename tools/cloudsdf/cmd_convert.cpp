// cloudsdf convert: point cloud -> eps-corrected SDF volume (.vdb).
#include "command.h"
#include "options.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/volume.h>

#include <cstdio>
#include <memory>
#include <thread>

namespace cloudsdf::cli {
namespace {

struct ConvertCommand {
    std::string input, output;
    ConvertOptions convert;
    bool quiet = false, pointDataGrids = false;
    std::string frame = "normalized";
    int threads = 0;
};

int runConvert(const ConvertCommand& o) {
    const auto limit = limitThreads(o.threads);
    const ConvertSettings s = o.convert.resolved();
    checkOutputs({o.input}, {o.output});  // before any work
    Progress progress(o.quiet);

    progress.phase("Loading " + o.input);
    PointCloud cloud = readCloud(o.input);
    progress.done(std::to_string(cloud.size()) + " points");

    progress.phase("Converting");
    SdfVolume volume = namingInput(o.input, [&] { return convertCloud(cloud, s, &progress); });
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
    auto o = std::make_shared<ConvertCommand>();
    app.add_option("input", o->input, "point cloud (.ply .pcd .xyz .txt .csv .pts)")->required();
    app.add_option("-o,--output", o->output, "output volume (.vdb)")->required();
    bindConvert(app, o->convert);
    app.add_option("--frame", o->frame,
                   "frame of the written grid: normalized (the unit sphere, DeepSDF's) or cloud (transform "
                   "and values in the cloud's units and place: f(p) ~ -eps / scale at cloud points; "
                   "docs/volume-format.md)")
        ->capture_default_str()->check(CLI::IsMember({"normalized", "cloud"}));
    app.add_flag("--point-data-grids", o->pointDataGrids,
                 "store the points as OpenVDB point grids (as 0.1.0 did: for OpenVDB's point tools "
                 "and Houdini; pyopenvdb's readAll() then refuses the file) instead of Vec3S point "
                 "lists (docs/volume-format.md)");
    bindThreads(app, o->threads);
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runConvert(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(10, "convert", "point cloud -> signed distance volume (.vdb)", setupConvert);

}  // namespace cloudsdf::cli
