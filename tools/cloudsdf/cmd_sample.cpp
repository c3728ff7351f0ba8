// cloudsdf sample: DeepSDF training samples (.npz of pos/neg) from a volume.
//
//     cloudsdf sample plant.vdb -o plant.npz [--count 500000] [--seed 0]
//     cloudsdf sample plant.vdb -o plant.npz --rotations 32
//         --normalization plant_norm.npz --surface plant_surface.ply
//
// With --rotations K every output becomes K files <stem>_rotNN<ext>.
// The NormalizationParameters .npz and the SurfaceSamples .ply are written
// only when their paths are given (`preprocess` writes DeepSDF's whole tree).
#include "command.h"
#include "options.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/sample.h>
#include <cloudsdf/volume.h>

#include <cstdio>
#include <memory>

namespace cloudsdf::cli {
namespace {

struct SampleOptions {
    std::string input;
    SampleFiles files;
    SampleSettings settings;
    int rotations = 1;
    int threads = 0;
    bool quiet = false;
};

int runSample(const SampleOptions& o) {
    const auto limit = limitThreads(o.threads);
    o.settings.validate();  // before any work
    checkOutputs({o.input}, {o.files.samples, o.files.normalization, o.files.surface});
    Progress progress(o.quiet);

    progress.phase("Loading " + o.input);
    // with its points: the surface points give the values beyond the band
    const SdfVolume volume = readVolume(o.input, true);
    progress.done(std::to_string(volume.grid->activeVoxelCount()) + " band voxels");

    progress.phase("Extracting the zero level set");
    const SdfSampler sampler(volume, &progress);
    char detail[96];
    std::snprintf(detail, sizeof detail, "%zu triangles, area %.4g", sampler.surface().triangles.size(),
                  sampler.surfaceArea());
    progress.done(detail);

    progress.phase("Sampling and writing " + std::to_string(o.rotations) +
                   (o.rotations == 1 ? " copy" : " copies"));
    const std::vector<CopyCounts> counts =
        writeSampleFiles(sampler, o.settings, o.files, o.rotations, &progress);
    std::size_t pos = 0, neg = 0;
    for (const CopyCounts& c : counts) pos += c.pos, neg += c.neg;
    progress.done(std::to_string(pos) + " pos, " + std::to_string(neg) + " neg");
    return 0;
}

std::function<int()> setupSample(CLI::App& app) {
    auto o = std::make_shared<SampleOptions>();
    auto& s = o->settings;
    app.add_option("input", o->input, "volume written by `cloudsdf convert` (.vdb)")->required();
    app.add_option("-o,--output", o->files.samples,
                   "SdfSamples .npz: float32 pos (sdf > 0) and neg (sdf <= 0), rows x y z sdf")
        ->required();
    app.add_option("--normalization", o->files.normalization,
                   "also write DeepSDF's NormalizationParameters .npz (offset, scale) here");
    app.add_option("--surface", o->files.surface,
                   "also write SurfaceSamples .ply (points on the zero level set, in the cloud's units and "
                   "place as DeepSDF's evaluate.py expects: x = n / scale - offset) here");
    app.add_option("--count", s.count, "samples in all (DeepSDF: 500000)")->capture_default_str();
    app.add_option("--near-fraction", s.nearFraction,
                   "share of samples near the zero level set (DeepSDF: 47/50)")
        ->capture_default_str();
    app.add_option("--variance", s.variance,
                   "Gaussian variance (not std) of the first perturbation, normalized units^2")
        ->capture_default_str();
    app.add_option("--variance2", s.variance2, "Gaussian variance of the second perturbation")
        ->capture_default_str();
    app.add_option("--seed", s.seed, "random seed: same seed, same bytes")->capture_default_str();
    app.add_option("--surface-count", s.surfaceCount, "points in the --surface .ply")
        ->capture_default_str();
    app.add_option("--rotations", o->rotations,
                   "K copies rotated about z by 2 pi j / K, written as <stem>_rotNN<ext>")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    bindThreads(app, o->threads);
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runSample(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(30, "sample", "volume -> DeepSDF training samples (.npz pos/neg)", setupSample);

}  // namespace cloudsdf::cli
