// cloudsdf synth: synthetic point clouds with known truth (a corn-like plant,
// sphere, torus, thin disk, box), for tests, benchmarks and the README's
// end-to-end example.
#include "command.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/synth.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace cloudsdf::cli {
namespace {

struct SynthOptions {
    std::string shape, output, truth;
    ScanSettings sampling;
    PlantSettings plant;
    double radius = 0.8, majorRadius = 0.6, minorRadius = 0.2;
    std::vector<double> halfExtents{0.6, 0.4, 0.3};
    bool quiet = false;
};

int runSynth(SynthOptions o) {
    std::string ext = std::filesystem::path(o.output).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".ply") throw ValueError(o.output + ": synth writes PLY point clouds (.ply)");
    checkOutputs({}, {o.output, o.truth});  // before any work
    Progress progress(o.quiet);
    progress.phase("Sampling " + o.shape);
    std::unique_ptr<Shape> shape;
    if (o.shape == "plant") {
        o.plant.seed = o.sampling.seed;
        shape = makePlant(o.plant);
    } else if (o.shape == "sphere") {
        shape = makeSphere(o.radius);
    } else if (o.shape == "torus") {
        shape = makeTorus(o.majorRadius, o.minorRadius);
    } else if (o.shape == "disk") {
        shape = makeDisk(o.radius);
    } else {
        shape = makeBox(Vec3(o.halfExtents[0], o.halfExtents[1], o.halfExtents[2]));
    }
    const PointCloud cloud = shape->sample(o.sampling);
    const ShapeTruth truth = shape->truth();
    progress.done(std::to_string(cloud.size()) + " points, area " + std::to_string(truth.area));

    progress.phase("Writing " + o.output);
    writeCloudPly(o.output, cloud);
    if (!o.truth.empty()) writeTruth(o.truth, truth, o.sampling, cloud.size());
    progress.done();
    return 0;
}

std::function<int()> setupSynth(CLI::App& app) {
    auto o = std::make_shared<SynthOptions>();
    o->sampling.noise = 0.002;
    app.add_option("shape", o->shape, "plant | sphere | torus | disk | box")
        ->required()->check(CLI::IsMember({"plant", "sphere", "torus", "disk", "box"}));
    app.add_option("-o,--output", o->output, "output point cloud (.ply)")->required();
    app.add_option("--truth", o->truth, "write the truth (areas, volume, per-leaf areas) as JSON");
    app.add_option("--density", o->sampling.density, "points per unit area of surface")
        ->capture_default_str()->check(CLI::PositiveNumber);
    app.add_option("--noise", o->sampling.noise, "std. dev. of Gaussian noise, cloud units")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    app.add_option("--seed", o->sampling.seed, "random seed (plant: geometry and sampling)")
        ->capture_default_str();
    auto* g = "Shape parameters (cloud units)";
    app.add_option("--radius", o->radius, "sphere / disk radius")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(g);
    app.add_option("--major-radius", o->majorRadius, "torus: centre to tube centre")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(g);
    app.add_option("--minor-radius", o->minorRadius, "torus: tube radius")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(g);
    app.add_option("--half-extents", o->halfExtents, "box: half sizes x y z")
        ->expected(3)->capture_default_str()->check(CLI::PositiveNumber)->group(g);
    auto* p = "Plant parameters (cloud units)";
    PlantSettings& ps = o->plant;
    app.add_option("--leaves", ps.leaves, "number of leaves")
        ->capture_default_str()->check(CLI::Range(1, 24))->group(p);
    app.add_option("--height", ps.height, "stalk length")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(p);
    app.add_option("--stalk-radius", ps.stalkRadius, "stalk radius")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(p);
    app.add_option("--leaf-length", ps.leafLength, "length of the lowest leaves (upper ones shorter)")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(p);
    app.add_option("--leaf-width", ps.leafWidth, "maximum leaf width")
        ->capture_default_str()->check(CLI::PositiveNumber)->group(p);
    app.add_option("--base-fraction", ps.baseFraction, "leaf width at the stalk / maximum width")
        ->capture_default_str()->check(CLI::Range(0.0, 0.9))->group(p);
    app.add_option("--curvature", ps.leafCurvature, "total turn of a leaf's midrib, radians")
        ->capture_default_str()->check(CLI::Range(-6.0, 6.0))->group(p);
    app.add_option("--twist", ps.twist, "total twist of a leaf about its midrib, radians")
        ->capture_default_str()->check(CLI::Range(-6.0, 6.0))->group(p);
    app.add_option("--jitter", ps.jitter, "relative random variation of the leaves")
        ->capture_default_str()->check(CLI::Range(0.0, 0.3))->group(p);
    app.add_flag("-q,--quiet", o->quiet, "no phase reports on stderr");
    return [o] { return runSynth(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(70, "synth", "synthetic point cloud with known truth (plant, sphere, torus, disk, box)",
                 setupSynth);

}  // namespace cloudsdf::cli
