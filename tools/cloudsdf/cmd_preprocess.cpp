// cloudsdf preprocess: DeepSDF's preprocess_data.py for point clouds.
//
//     cloudsdf preprocess --source scans/ --split train.json --data-dir data/
//         [--name corn50] [--jobs N] [--shard i/n | --shard slurm [--shards N]]
//
// Writes data/SdfSamples/<dataset>/<class>/<instance>.npz,
// data/NormalizationParameters/..., data/SurfaceSamples/....ply; skips shapes
// already done; goes on past bad clouds and lists them at the end (exit 1).
// SIGINT / SIGTERM / SIGHUP stop it after the shapes in flight are abandoned
// (their temporaries removed), exit 128 + signal; a rerun resumes.
// Cloud lookup: see findCloud in include/cloudsdf/preprocess.h.
#include "command.h"
#include "options.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/preprocess.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>

namespace cloudsdf::cli {
namespace {

struct PreprocessOptions {
    PreprocessSettings settings;
    ConvertOptions convert;
    std::string shard;
    int shards = 0;
    std::string writeSplit;
    bool list = false, quiet = false;
};

/// Only the interrupt flag: shapes run in parallel, so OpenVDB-style live
/// percentages of single shapes would garble; this command draws its own.
class QuietInterrupter : public openvdb::util::NullInterrupter {
public:
    bool wasInterrupted(int = -1) override { return interruptRequested(); }
};

const char* statusWord(ShapeOutcome::Status s) {
    switch (s) {
    case ShapeOutcome::Done: return "done";
    case ShapeOutcome::Skipped: return "skipped (outputs exist)";
    case ShapeOutcome::Failed: return "FAILED";
    }
    return "";
}

int runPreprocess(PreprocessOptions& o) {
    PreprocessSettings& s = o.settings;
    s.convert = o.convert.resolved();
    if (o.shards > 0 && o.shard.empty()) throw ValueError("--shards N goes with --shard slurm");
    std::string shardNote;
    if (!o.shard.empty()) s.shard = parseShard(o.shard, o.shards, &shardNote);
    if (!shardNote.empty()) std::fprintf(stderr, "note: %s\n", shardNote.c_str());
    const auto limit = limitThreads(s.threads);

    if (!o.writeSplit.empty()) checkOutputs({s.split}, {o.writeSplit});  // before any work
    if (o.list) {  // the shard's shapes and the clouds they would use
        for (const ShapeId& shape : shardShapes(readSplit(s.split), s.shard)) {
            const std::string cloud = findCloud(s.source, shape);
            std::printf("%s\t%s\n", shape.key().c_str(), cloud.empty() ? "MISSING" : cloud.c_str());
        }
        return 0;
    }
    if (!o.writeSplit.empty()) {
        const std::string text = outputSplitJson(readSplit(s.split), s);
        AtomicFile out(o.writeSplit);
        std::ofstream(out.tempPath(), std::ios::binary) << text;
        out.commit();
    }

    const bool tty = !o.quiet && isatty(STDERR_FILENO);
    std::mutex printMutex;
    double doneSeconds = 0;
    std::size_t doneShapes = 0;
    auto onShape = [&](const ShapeOutcome& r, std::size_t finished, std::size_t total) {
        if (r.status == ShapeOutcome::Done) doneSeconds += r.seconds, ++doneShapes;
        // per-shape lines on a terminal; scripts reading stderr see only errors
        if (!tty && r.status != ShapeOutcome::Failed) return;
        std::lock_guard<std::mutex> lock(printMutex);
        if (tty) std::fprintf(stderr, "\r\033[K");
        if (r.status == ShapeOutcome::Failed)
            std::fprintf(stderr, "error: %s: %s\n", r.shape.key().c_str(), r.error.c_str());
        else
            std::fprintf(stderr, "[%zu/%zu] %s %s, %.1f s\n", finished, total, r.shape.key().c_str(),
                         statusWord(r.status), r.seconds);
        if (tty && finished < total)
            std::fprintf(stderr, "preprocess %3d%% (%zu/%zu shapes)", int(100 * finished / total),
                         finished, total);
        std::fflush(stderr);
    };
    QuietInterrupter interrupter;
    const PreprocessReport report = preprocess(s, onShape, &interrupter);

    const std::vector<ShapeOutcome> failed = report.failed();
    std::printf("%zu shapes in the split, %zu in this shard (%d/%d): %zu done, %zu skipped, %zu failed",
                report.splitShapes, report.outcomes.size(), s.shard.index, s.shard.count,
                report.count(ShapeOutcome::Done), report.count(ShapeOutcome::Skipped), failed.size());
    if (doneShapes) std::printf("; %.2f s per converted shape", doneSeconds / doneShapes);
    if (!report.removedTemporaries.empty())
        std::printf("; %zu stale temporaries of a killed run removed", report.removedTemporaries.size());
    std::printf("; %.1f s in all\n", report.seconds);
    if (!failed.empty()) {
        std::fprintf(stderr, "error: %zu of %zu shapes failed:\n", failed.size(), report.outcomes.size());
        for (const ShapeOutcome& f : failed)
            std::fprintf(stderr, "  %s: %s\n", f.shape.key().c_str(), f.error.c_str());
        return 1;
    }
    return 0;
}

std::function<int()> setupPreprocess(CLI::App& app) {
    auto o = std::make_shared<PreprocessOptions>();
    PreprocessSettings& s = o->settings;
    app.add_option("--source", s.source,
                   "folder of clouds: <source>/<class>/<instance>.{ply,pcd,xyz,txt,csv,pts}, "
                   "<source>/<class>/<instance>/ (one cloud inside), or <source>/<instance>.<ext>")
        ->required();
    app.add_option("--split", s.split, "DeepSDF split .json {dataset: {class: [instance, ...]}}")
        ->required();
    app.add_option("-d,--data-dir", s.dataDir,
                   "output root: SdfSamples/, NormalizationParameters/, SurfaceSamples/")
        ->required();
    app.add_option("--name", s.name,
                   "dataset folder name in the output (default: the split's dataset key)");
    app.add_option("--jobs", s.jobs, "shapes converted at once")->capture_default_str()
        ->check(CLI::Range(1, 1024));
    bindThreads(app, s.threads, "threads in all (0: every core), shared among the jobs");
    app.add_option("--shard", o->shard,
                   "i/n: only shapes k with k mod n == i of the sorted list; 'slurm': from the "
                   "array job, i = (SLURM_ARRAY_TASK_ID - MIN) / STEP of n = (MAX - MIN) / STEP + 1 "
                   "(the array's range, so resubmitting some indices keeps the shares)");
    app.add_option("--shards", o->shards,
                   "with --shard slurm: n = N and i = SLURM_ARRAY_TASK_ID (0..N-1), whatever "
                   "subset of the indices was submitted (e.g. --array=4 --shards 10)")
        ->check(CLI::Range(1, 1000000));
    app.add_flag("--overwrite", s.overwrite, "redo shapes whose outputs already exist");
    app.add_flag("--list", o->list, "print this shard's shapes and their clouds, do nothing else");
    app.add_option("--write-split", o->writeSplit,
                   "also write the split of the output names (with _rotNN under --rotations)");
    o->convert.settings = s.convert;  // convert's defaults, DeepSDF's margin (preprocess.h)
    bindConvert(app, o->convert);     // every option of `convert`
    // sampling
    SampleSettings& m = s.sample;
    app.add_option("--count", m.count, "samples per shape (DeepSDF: 500000)")->capture_default_str();
    app.add_option("--near-fraction", m.nearFraction, "share near the zero level set (47/50)")
        ->capture_default_str();
    app.add_option("--variance", m.variance, "variance of the first perturbation")
        ->capture_default_str();
    app.add_option("--variance2", m.variance2, "variance of the second perturbation")
        ->capture_default_str();
    app.add_option("--seed", m.seed, "random seed (every shape uses it)")->capture_default_str();
    app.add_option("--surface-count", m.surfaceCount, "points per SurfaceSamples .ply")
        ->capture_default_str();
    app.add_option("--rotations", s.rotations,
                   "K copies per shape rotated about z by 2 pi j / K: <instance>_rotNN")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    app.add_flag("-q,--quiet", o->quiet, "report only failures and the summary");
    return [o] { return runPreprocess(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(40, "preprocess", "DeepSDF's preprocess_data.py on clouds: split -> SdfSamples/...",
                 setupPreprocess);

}  // namespace cloudsdf::cli
