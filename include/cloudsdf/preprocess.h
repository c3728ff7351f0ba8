#pragma once
// Whole datasets: the drop-in for DeepSDF's preprocess_data.py, on point
// clouds, headless. For every instance of a DeepSDF split, find its cloud,
// convert it (stages 1-6) and sample it (stage 8), writing DeepSDF's layout:
//
//     <data-dir>/SdfSamples/<dataset>/<class>/<instance>.npz
//     <data-dir>/NormalizationParameters/<dataset>/<class>/<instance>.npz
//     <data-dir>/SurfaceSamples/<dataset>/<class>/<instance>.ply
//
// (with K rotations: <instance>_rotNN.* for NN = 00 .. K-1).
//
//     PreprocessSettings s;
//     s.source = "scans"; s.split = "train.json"; s.dataDir = "data";
//     PreprocessReport r = preprocess(s);      // r.failed() lists what went wrong
//
// Resume: a shape whose every output exists is skipped; every file is
// written beside its target and renamed into place only once all of a
// shape's files are written, so a crash or Ctrl-C never leaves a partial
// shape. SIGKILL can leave hidden temporaries (".<name>.cloudsdf-tmp.*",
// see atomic_file.h); the next run over the same shard removes those whose
// writer is gone (never a live task's) and redoes what is missing.
// A bad shape (missing or corrupt cloud, degenerate geometry) is recorded
// with its reason and the run goes on.
#include "cloudsdf/sample.h"
#include "cloudsdf/volume.h"

#include <openvdb/util/NullInterrupter.h>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace cloudsdf {

/// One instance of a split.
struct ShapeId {
    std::string dataset, className, instance;
    /// "dataset/class/instance"
    std::string key() const { return dataset + "/" + className + "/" + instance; }
    bool operator<(const ShapeId& o) const;
    bool operator==(const ShapeId& o) const;
};

/// Read a DeepSDF split {dataset: {class: [instance, ...]}}. Returns every
/// instance, sorted by (dataset, class, instance), duplicates removed.
/// @throw IoError unreadable
/// @throw InputError not JSON, not of that shape, a name that is empty or
///        holds '/', '\\' or is "." / "..", or no instance at all. One
///        message, naming the file and what is wrong.
std::vector<ShapeId> readSplit(const std::string& path);

/// Extensions tried, in this order, by findCloud.
const std::vector<std::string>& cloudExtensions();  // ply pcd xyz txt csv pts

/// The cloud of a shape under `source`, the first that exists of
///  1. <source>/<class>/<instance>.<ext>
///  2. <source>/<class>/<instance>/<instance>.<ext>, then the only cloud file
///     in <source>/<class>/<instance>/ (a folder per instance, as ShapeNet)
///  3. <source>/<instance>.<ext>                     (a flat folder)
/// for <ext> in cloudExtensions() (lower or upper case). "" when none.
std::string findCloud(const std::string& source, const ShapeId& shape);

/// A deterministic partition of the sorted instance list: shard `index` of
/// `count` takes the instances k with k mod count == index (strided, so
/// that every class is spread over the shards). Shards never overlap and
/// together cover the list.
struct Shard {
    int index = 0;
    int count = 1;
};

/// "i/n" (0 <= i < n) or "slurm", from the array job's variables:
///  - `shards` = 0: the array's range is the shard list, so that resubmitting
///    some of its indices (--array=0,2,5 of a first --array=0-5) keeps every
///    task's share: n = (SLURM_ARRAY_TASK_MAX - MIN) / STEP + 1 and
///    i = (SLURM_ARRAY_TASK_ID - MIN) / STEP (--array=1-10 and 0-18:2 work);
///    without SLURM_ARRAY_TASK_MAX (very old Slurm) n = SLURM_ARRAY_TASK_COUNT.
///  - `shards` = N > 0 (--shards N): the array index is the shard index,
///    i = SLURM_ARRAY_TASK_ID, 0 <= i < N, whatever subset was submitted
///    (--array=4 --shards 10 redoes shard 4 of 10).
/// `note`, when given, is set to a one-line hint when the submitted array
/// does not look like the whole range (a list with holes, or a start above
/// 1) and `shards` = 0, so n may not be the first submission's count.
/// @throw ValueError malformed, out of range, slurm variables unset, or
///        `shards` with "i/n" that disagrees
Shard parseShard(const std::string& text, int shards = 0, std::string* note = nullptr);

/// The instances of one shard, in order. @throw ValueError bad shard
std::vector<ShapeId> shardShapes(const std::vector<ShapeId>& sorted, const Shard& shard);

/// DeepSDF's normalization margin: its ComputeNormalizationParameters
/// (src/Utils.cpp) scales shapes to radius 1 / 1.03. docs/deepsdf.md
/// measures why `preprocess` uses it and `convert` does not.
constexpr double kDeepSdfMargin = 1.03;

/// The conversion settings of `preprocess`: the defaults, with DeepSDF's margin.
inline ConvertSettings deepSdfConvertSettings() {
    ConvertSettings s;
    s.sdf.margin = kDeepSdfMargin;
    return s;
}

struct PreprocessSettings {
    std::string source;    ///< folder of clouds (see findCloud)
    std::string split;     ///< split .json
    std::string dataDir;   ///< output root
    /// Output dataset folder; "" uses the split's dataset key (what DeepSDF's
    /// loader joins with the split), else this name replaces it (DeepSDF's --name).
    std::string name;
    /// {deepSdfConvertSettings(): margin 1.03, the rest convert's defaults}
    ConvertSettings convert = deepSdfConvertSettings();
    SampleSettings sample;
    int rotations = 1;     ///< copies about z per shape {1}; 1 .. 1000
    int jobs = 1;          ///< shapes at once {1}; >= 1
    /// Threads in all {0: every core}; each of the `jobs` shapes works in its
    /// own TBB arena of max(1, threads / jobs), so the total stays bounded.
    int threads = 0;
    Shard shard;
    bool overwrite = false;  ///< redo shapes whose outputs exist {false}
    /// Temporaries of this shard's outputs left by a killed run are removed
    /// at the start when their writer is gone: a process of this host that
    /// no longer runs, or, for other hosts (whose processes cannot be looked
    /// up), a file untouched for longer than this {6 h}.
    std::chrono::seconds staleAfter{6 * 3600};
};

/// The output files of a shape (copy 0 .. K-1 names: copyFiles).
SampleFiles shapeFiles(const PreprocessSettings& settings, const ShapeId& shape);

struct ShapeOutcome {
    enum Status { Done, Skipped, Failed };
    ShapeId shape;
    Status status = Failed;
    std::string cloud;    ///< the cloud used ("" when none was found)
    std::string error;    ///< why it failed
    double seconds = 0;   ///< wall time of this shape
    std::size_t points = 0;  ///< cloud points read
};

struct PreprocessReport {
    std::size_t splitShapes = 0;         ///< instances in the whole split
    std::vector<ShapeOutcome> outcomes;  ///< this shard's shapes, in list order
    double seconds = 0;                  ///< wall time of the run
    std::vector<std::string> removedTemporaries;  ///< stale ones of a killed run
    std::size_t count(ShapeOutcome::Status s) const;
    std::vector<ShapeOutcome> failed() const;
};

/// Called once per finished shape, from worker threads but never two at once;
/// `finished` of `total` in this shard.
using ShapeCallback =
    std::function<void(const ShapeOutcome& outcome, std::size_t finished, std::size_t total)>;

/// Run the whole shard. Failures of single shapes are in the report, not thrown.
/// @throw IoError the split is unreadable or the data directory cannot be
///        created; InputError malformed split; ValueError bad settings;
///        Interrupted (after in-flight shapes stop; finished shapes stay)
PreprocessReport preprocess(const PreprocessSettings& settings,
                            const ShapeCallback& onShape = {},
                            openvdb::util::NullInterrupter* interrupter = nullptr);

/// The split, as its instances are named in the output: with K > 1 rotations
/// each instance becomes <instance>_rot00 .. _rot<K-1>, under the output
/// dataset name. JSON text, for DeepSDF's training specs.
std::string outputSplitJson(const std::vector<ShapeId>& shapes, const PreprocessSettings& settings);

}  // namespace cloudsdf
