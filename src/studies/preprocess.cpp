#include "cloudsdf/preprocess.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/io.h"

#include <nlohmann/json.hpp>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <tuple>

namespace fs = std::filesystem;

namespace cloudsdf {

bool ShapeId::operator<(const ShapeId& o) const {
    return std::tie(dataset, className, instance) < std::tie(o.dataset, o.className, o.instance);
}
bool ShapeId::operator==(const ShapeId& o) const {
    return std::tie(dataset, className, instance) == std::tie(o.dataset, o.className, o.instance);
}

// --- the split ------------------------------------------------------------------

namespace {

void checkName(const std::string& path, const std::string& what, const std::string& name) {
    if (name.empty() || name == "." || name == ".." ||
        name.find_first_of("/\\") != std::string::npos || name.find('\0') != std::string::npos)
        throw InputError(path + ": " + what + " name '" + name +
                         "' is not usable as a file name (empty, '.', '..' or holds a slash)");
}

bool parseInt(const std::string& text, long& value) {
    if (text.empty()) return false;
    char* end = nullptr;
    errno = 0;
    value = std::strtol(text.c_str(), &end, 10);
    return errno == 0 && end && *end == '\0' && !std::isspace(static_cast<unsigned char>(text[0]));
}

}  // namespace

std::vector<ShapeId> readSplit(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        std::error_code ec;
        throw IoError(path + (fs::exists(path, ec) ? ": cannot read the split file"
                                                   : ": split file does not exist"));
    }
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        throw InputError(path + ": malformed split JSON: " + e.what());
    }
    const char* shape = " (a DeepSDF split is {\"dataset\": {\"class\": [\"instance\", ...]}})";
    if (!j.is_object()) throw InputError(path + ": the split is not a JSON object" + shape);
    std::vector<ShapeId> shapes;
    for (const auto& [dataset, classes] : j.items()) {
        checkName(path, "dataset", dataset);
        if (!classes.is_object())
            throw InputError(path + ": dataset '" + dataset + "' is not an object of classes" + shape);
        for (const auto& [className, instances] : classes.items()) {
            checkName(path, "class", className);
            if (!instances.is_array())
                throw InputError(path + ": " + dataset + "/" + className +
                                 " is not a list of instance names" + shape);
            for (const auto& instance : instances) {
                if (!instance.is_string())
                    throw InputError(path + ": " + dataset + "/" + className +
                                     " holds a non-string instance name " + instance.dump());
                const std::string name = instance.get<std::string>();
                checkName(path, "instance", name);
                shapes.push_back({dataset, className, name});
            }
        }
    }
    if (shapes.empty()) throw InputError(path + ": the split names no instances");
    std::sort(shapes.begin(), shapes.end());
    shapes.erase(std::unique(shapes.begin(), shapes.end()), shapes.end());
    return shapes;
}

// --- finding clouds ------------------------------------------------------------------

const std::vector<std::string>& cloudExtensions() {
    static const std::vector<std::string> exts{"ply", "pcd", "xyz", "txt", "csv", "pts"};
    return exts;
}

namespace {

bool isFile(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

std::string firstWithExtension(const fs::path& dir, const std::string& stem) {
    for (const std::string& ext : cloudExtensions())
        for (const std::string& e : {ext, upper(ext)}) {
            const fs::path p = dir / (stem + "." + e);
            if (isFile(p)) return p.string();
        }
    return {};
}

bool hasCloudExtension(const fs::path& p) {
    std::string ext = p.extension().string();
    if (ext.empty()) return false;
    ext = ext.substr(1);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const auto& all = cloudExtensions();
    return std::find(all.begin(), all.end(), ext) != all.end();
}

}  // namespace

std::string findCloud(const std::string& source, const ShapeId& shape) {
    const fs::path root(source);
    if (std::string p = firstWithExtension(root / shape.className, shape.instance); !p.empty())
        return p;
    const fs::path folder = root / shape.className / shape.instance;
    std::error_code ec;
    if (fs::is_directory(folder, ec)) {
        if (std::string p = firstWithExtension(folder, shape.instance); !p.empty()) return p;
        std::vector<std::string> clouds;
        for (const auto& e : fs::directory_iterator(folder, ec))
            if (isFile(e.path()) && hasCloudExtension(e.path())) clouds.push_back(e.path().string());
        if (clouds.size() == 1) return clouds.front();
    }
    return firstWithExtension(root, shape.instance);
}

// --- shards ---------------------------------------------------------------------

namespace {

/// An integer environment variable: false when unset. @throw ValueError not an integer
bool envInt(const char* name, long& value) {
    const char* v = std::getenv(name);
    if (!v) return false;
    if (!parseInt(v, value))
        throw ValueError(std::string("--shard slurm: ") + name + "='" + v + "' is not an integer");
    return true;
}

}  // namespace

Shard parseShard(const std::string& text, int shards, std::string* note) {
    Shard s;
    long i = 0, n = 0;
    if (note) note->clear();
    if (shards < 0 || shards > 1000000) throw ValueError("--shards must lie in 1..1000000");
    if (text == "slurm") {
        long id = 0;
        if (!envInt("SLURM_ARRAY_TASK_ID", id))
            throw ValueError("--shard slurm: SLURM_ARRAY_TASK_ID is not set (run inside an "
                             "sbatch --array job)");
        if (shards > 0) {  // the array index is the shard index
            if (id < 0 || id >= shards)
                throw ValueError("--shard slurm --shards " + std::to_string(shards) +
                                 ": SLURM_ARRAY_TASK_ID=" + std::to_string(id) + " is not in 0.." +
                                 std::to_string(shards - 1) +
                                 " (with --shards N the array indices are the shards: --array=0-" +
                                 std::to_string(shards - 1) + " or part of it)");
            i = id;
            n = shards;
        } else {
            long min = 0, max = 0, step = 1, count = 0;
            const bool haveMin = envInt("SLURM_ARRAY_TASK_MIN", min);
            const bool haveMax = envInt("SLURM_ARRAY_TASK_MAX", max);
            envInt("SLURM_ARRAY_TASK_STEP", step);
            const bool haveCount = envInt("SLURM_ARRAY_TASK_COUNT", count);
            if (!haveMax && !haveCount)
                throw ValueError("--shard slurm: neither SLURM_ARRAY_TASK_MAX nor "
                                 "SLURM_ARRAY_TASK_COUNT is set (run inside an sbatch --array job)");
            if (haveMax && !haveMin)
                throw ValueError("--shard slurm: SLURM_ARRAY_TASK_MAX is set but SLURM_ARRAY_TASK_MIN is not");
            if (step < 1 || id < min || (id - min) % step != 0 || (haveMax && id > max))
                throw ValueError("--shard slurm: task id " + std::to_string(id) +
                                 " does not fit the array's min, max and step");
            i = (id - min) / step;
            n = haveMax ? (max - min) / step + 1 : count;
            if (note && haveMax && ((haveCount && count < n) || min > 1))
                *note = "shard " + std::to_string(i) + "/" + std::to_string(n) +
                        " from the array's range " + std::to_string(min) + "-" + std::to_string(max) +
                        (step > 1 ? ":" + std::to_string(step) : std::string()) +
                        (haveCount ? " (" + std::to_string(count) + " tasks submitted)" : std::string()) +
                        "; if this resubmits part of a larger array, give --shards N (N: that "
                        "array's task count, indices 0..N-1)";
        }
    } else {
        const auto slash = text.find('/');
        if (slash == std::string::npos || !parseInt(text.substr(0, slash), i) ||
            !parseInt(text.substr(slash + 1), n))
            throw ValueError("--shard '" + text + "': expected i/n (e.g. 0/4) or 'slurm'");
        if (shards > 0 && n != shards)
            throw ValueError("--shards " + std::to_string(shards) + " goes with --shard slurm "
                             "(or agrees with --shard i/n), not --shard " + text);
    }
    if (n < 1 || n > 1000000 || i < 0 || i >= n)
        throw ValueError("--shard " + std::to_string(i) + "/" + std::to_string(n) +
                         ": need 0 <= i < n");
    s.index = static_cast<int>(i);
    s.count = static_cast<int>(n);
    return s;
}

std::vector<ShapeId> shardShapes(const std::vector<ShapeId>& sorted, const Shard& shard) {
    if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
        throw ValueError("shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count) +
                         ": need 0 <= i < n");
    std::vector<ShapeId> mine;
    for (std::size_t k = static_cast<std::size_t>(shard.index); k < sorted.size();
         k += static_cast<std::size_t>(shard.count))
        mine.push_back(sorted[k]);
    return mine;
}

// --- running --------------------------------------------------------------------

SampleFiles shapeFiles(const PreprocessSettings& settings, const ShapeId& shape) {
    const fs::path root(settings.dataDir);
    const std::string dataset = settings.name.empty() ? shape.dataset : settings.name;
    auto at = [&](const char* sub, const char* ext) {
        return (root / sub / dataset / shape.className / (shape.instance + ext)).string();
    };
    return {at("SdfSamples", ".npz"), at("NormalizationParameters", ".npz"),
            at("SurfaceSamples", ".ply")};
}

std::size_t PreprocessReport::count(ShapeOutcome::Status s) const {
    return static_cast<std::size_t>(std::count_if(
        outcomes.begin(), outcomes.end(), [s](const ShapeOutcome& o) { return o.status == s; }));
}

std::vector<ShapeOutcome> PreprocessReport::failed() const {
    std::vector<ShapeOutcome> f;
    for (const ShapeOutcome& o : outcomes)
        if (o.status == ShapeOutcome::Failed) f.push_back(o);
    return f;
}

namespace {

void validate(const PreprocessSettings& s) {
    if (s.source.empty()) throw ValueError("no source folder given");
    std::error_code ec;
    if (!fs::is_directory(s.source, ec)) throw IoError(s.source + ": source folder does not exist");
    if (s.split.empty()) throw ValueError("no split file given");
    if (s.dataDir.empty()) throw ValueError("no data directory given");
    if (!s.name.empty()) checkName("--name", "dataset", s.name);
    if (s.jobs < 1 || s.jobs > 1024) throw ValueError("jobs must lie in 1..1024");
    if (s.threads < 0 || s.threads > 4096) throw ValueError("threads must lie in 0..4096");
    if (s.rotations < 1 || s.rotations > 1000) throw ValueError("rotations must lie in 1..1000");
    if (s.staleAfter.count() < 0) throw ValueError("staleAfter must not be negative");
    s.sample.validate();
    const int r = s.convert.volume.resolution;
    if (r < 8 || r > 4096) throw ValueError("resolution must lie in 8..4096");
    if (!(s.convert.sdf.eps >= 0 && s.convert.sdf.eps < 1)) throw ValueError("eps must lie in [0, 1)");
    if (s.convert.sdf.visibility.views < 1) throw ValueError("views must be at least 1");
}

bool allExist(const std::vector<SampleFiles>& copies) {
    for (const SampleFiles& f : copies)
        if (!isFile(f.samples) || !isFile(f.normalization) || !isFile(f.surface)) return false;
    return true;
}

std::string noCloudMessage(const PreprocessSettings& s, const ShapeId& shape) {
    std::string exts;
    for (const std::string& e : cloudExtensions()) exts += (exts.empty() ? "" : ",") + e;
    const std::string ci = shape.className + "/" + shape.instance;
    return "no cloud found under " + s.source + " (tried " + ci + ".{" + exts + "}, " + ci +
           "/, " + shape.instance + ".{" + exts + "})";
}

ShapeOutcome processShape(const PreprocessSettings& s, const ShapeId& shape,
                          openvdb::util::NullInterrupter* interrupter) {
    const auto t0 = std::chrono::steady_clock::now();
    ShapeOutcome out;
    out.shape = shape;
    auto finish = [&](ShapeOutcome::Status status) {
        out.status = status;
        out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return out;
    };
    try {
        const SampleFiles files = shapeFiles(s, shape);
        if (!s.overwrite && allExist(copyFiles(files, s.rotations))) return finish(ShapeOutcome::Skipped);
        out.cloud = findCloud(s.source, shape);
        if (out.cloud.empty()) {
            out.error = noCloudMessage(s, shape);
            return finish(ShapeOutcome::Failed);
        }
        const PointCloud cloud = readCloud(out.cloud);
        out.points = cloud.size();
        SdfVolume volume;
        try {
            volume = convertCloud(cloud, s.convert, interrupter);
        } catch (const Interrupted&) {
            throw;
        } catch (const std::exception& e) {
            throw InputError(out.cloud + ": " + e.what());
        }
        volume.info.source = out.cloud;
        // the surface points as a written volume keeps them: the same samples
        // as `convert` then `sample` (the values beyond the band use them)
        volume.surfacePoints = storedPoints(volume.surfacePoints, volume.info.voxelSize());
        const SdfSampler sampler(volume, interrupter);
        for (const std::string* f : {&files.samples, &files.normalization, &files.surface})
            makeDirectories(fs::path(*f).parent_path().string());
        writeSampleFiles(sampler, s.sample, files, s.rotations, interrupter);
        return finish(ShapeOutcome::Done);
    } catch (const Interrupted&) {
        throw;
    } catch (const std::exception& e) {
        out.error = e.what();
        return finish(ShapeOutcome::Failed);
    }
}

// DeepSDF's preprocess_data.py records, in <data dir>/.datasources.json,
// which source folder each dataset name came from (append_data_source_map),
// and refuses a name already taken by another source. The same here.
void appendDataSourceMap(const PreprocessSettings& s, const std::vector<ShapeId>& shapes) {
    const fs::path mapPath = fs::path(s.dataDir) / ".datasources.json";
    nlohmann::json map = nlohmann::json::object();
    std::error_code ec;
    if (fs::exists(mapPath, ec)) {
        std::ifstream in(mapPath);
        try {
            map = nlohmann::json::parse(in);
        } catch (const nlohmann::json::exception& e) {
            throw InputError(mapPath.string() + ": not JSON (" + e.what() + ")");
        }
        if (!map.is_object()) throw InputError(mapPath.string() + ": not a JSON object");
    }
    const std::string source = fs::absolute(s.source).lexically_normal().string();
    bool changed = false;
    for (const ShapeId& shape : shapes) {
        const std::string name = s.name.empty() ? shape.dataset : s.name;
        if (!map.contains(name)) {
            map[name] = source;
            changed = true;
        } else if (map[name] != source) {
            throw InputError(mapPath.string() + ": dataset '" + name + "' already comes from " +
                             map[name].dump() + ", not " + source + " (DeepSDF's rule; use --name)");
        }
    }
    if (!changed) return;
    AtomicFile out(mapPath.string());
    {
        std::ofstream f(out.tempPath());
        f << map.dump(2) << "\n";
        if (!f) throw IoError(mapPath.string() + ": cannot write");
    }
    out.commit();
}

// Temporaries a killed run left of this shard's outputs (and of the data
// source map), where their writer is gone. Other shards' files are not looked
// at, and a live writer's temporaries stay (atomic_file.h).
std::vector<std::string> removeStale(const PreprocessSettings& s, const std::vector<ShapeId>& shapes) {
    std::map<std::string, std::set<std::string>> targets;  // directory -> target file names
    targets[s.dataDir].insert(".datasources.json");
    for (const ShapeId& shape : shapes)
        for (const SampleFiles& f : copyFiles(shapeFiles(s, shape), s.rotations))
            for (const std::string* p : {&f.samples, &f.normalization, &f.surface}) {
                const fs::path path(*p);
                targets[path.parent_path().string()].insert(path.filename().string());
            }
    std::vector<std::string> removed;
    for (const auto& [dir, names] : targets)
        for (std::string& r : removeStaleTemporaries(dir, names, s.staleAfter))
            removed.push_back(std::move(r));
    return removed;
}

}  // namespace

PreprocessReport preprocess(const PreprocessSettings& settings, const ShapeCallback& onShape,
                            openvdb::util::NullInterrupter* interrupter) {
    const auto t0 = std::chrono::steady_clock::now();
    validate(settings);
    const std::vector<ShapeId> all = readSplit(settings.split);
    const std::vector<ShapeId> shapes = shardShapes(all, settings.shard);
    makeDirectories(settings.dataDir);
    PreprocessReport report;
    report.removedTemporaries = removeStale(settings, shapes);
    appendDataSourceMap(settings, shapes);

    report.splitShapes = all.size();
    report.outcomes.resize(shapes.size());
    for (std::size_t i = 0; i < shapes.size(); ++i) report.outcomes[i].shape = shapes[i];

    const int threads = settings.threads > 0 ? settings.threads : tbb::info::default_concurrency();
    const int jobs = std::max(1, std::min<int>(settings.jobs, static_cast<int>(shapes.size())));
    const int perJob = std::max(1, threads / jobs);

    std::atomic<std::size_t> next{0};
    std::atomic<bool> interrupted{false};
    std::mutex callbackMutex;
    std::size_t finished = 0;

    auto work = [&] {
        tbb::task_arena arena(perJob);
        arena.execute([&] {
            while (!interrupted) {
                if (interrupter && interrupter->wasInterrupted()) {
                    interrupted = true;
                    break;
                }
                const std::size_t i = next++;
                if (i >= shapes.size()) break;
                ShapeOutcome outcome;
                try {
                    outcome = processShape(settings, shapes[i], interrupter);
                } catch (const Interrupted&) {
                    interrupted = true;
                    break;
                }
                std::lock_guard<std::mutex> lock(callbackMutex);
                report.outcomes[i] = outcome;
                ++finished;
                if (onShape) {
                    try {
                        onShape(outcome, finished, shapes.size());
                    } catch (...) {
                        // a reporting failure must not lose the data
                    }
                }
            }
        });
    };
    std::vector<std::thread> helpers;
    for (int j = 1; j < jobs; ++j) helpers.emplace_back(work);
    work();
    for (std::thread& t : helpers) t.join();
    if (interrupted) throw Interrupted();
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

std::string outputSplitJson(const std::vector<ShapeId>& shapes, const PreprocessSettings& settings) {
    nlohmann::json j = nlohmann::json::object();
    for (const ShapeId& s : shapes) {
        const std::string dataset = settings.name.empty() ? s.dataset : settings.name;
        auto& list = j[dataset][s.className];
        if (settings.rotations <= 1) {
            list.push_back(s.instance);
        } else {
            for (int r = 0; r < settings.rotations; ++r) {
                // the name the files get: <instance>_rotNN.<ext>, whatever dots the name holds
                const std::string file = rotatedPath(s.instance + ".npz", r, settings.rotations);
                list.push_back(file.substr(0, file.size() - 4));
            }
        }
    }
    return j.dump(2) + "\n";
}

}  // namespace cloudsdf
