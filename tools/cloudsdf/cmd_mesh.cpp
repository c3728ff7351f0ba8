// cloudsdf mesh: volume -> triangle mesh of its zero level set (PLY, OBJ,
// OFF, STL), closed and outward, in the input cloud's units by default.
#include "command.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/volume.h>

#include <memory>

namespace cloudsdf::cli {
namespace {

struct MeshOptions {
    std::string input, output;
    MeshSettings settings;
    bool quiet = false;
};

int runMesh(const MeshOptions& o) {
    checkOutputs({o.input}, {o.output});  // before any work
    Progress progress(o.quiet);
    progress.phase("Loading " + o.input);
    const SdfVolume volume = readVolume(o.input);
    progress.done(std::to_string(volume.grid->activeVoxelCount()) + " band voxels");

    progress.phase("Meshing");
    const TriangleMesh mesh = extractMesh(volume, o.settings);
    progress.done(std::to_string(mesh.vertices.size()) + " vertices, " +
                  std::to_string(mesh.triangles.size()) + " triangles, " +
                  (o.settings.normalized ? "normalized units" : "cloud units"));

    progress.phase("Writing " + o.output);
    writeMesh(o.output, mesh);
    progress.done();
    return 0;
}

std::function<int()> setupMesh(CLI::App& app) {
    auto o = std::make_shared<MeshOptions>();
    app.add_option("input", o->input, "volume (.vdb) written by convert")->required();
    app.add_option("-o,--output", o->output, "output mesh (.ply .obj .off .stl)")->required();
    app.add_option("--iso", o->settings.iso, "level to extract, normalized units")
        ->capture_default_str();
    app.add_option("--adaptivity", o->settings.adaptivity,
                   "OpenVDB adaptivity: 0 uniform triangles, up to 1 fewest")
        ->capture_default_str()->check(CLI::Range(0.0, 1.0));
    app.add_flag("--normalized", o->settings.normalized,
                 "keep unit-sphere coordinates (default: the input cloud's own units)");
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runMesh(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(50, "mesh", "volume -> closed, outward triangle mesh (.ply .obj .off .stl)", setupMesh);

}  // namespace cloudsdf::cli
