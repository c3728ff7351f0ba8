// cloudsdf-bench: times `convert` phase by phase on a real cloud and prints a
// table (read, filter, HPR (the surface hulls), distance index, dist and
// vis per voxel (vis: the sign hulls' sweep, their building included), the
// solid sign, write; band voxels; peak memory), then
// the stages that read its 256^3 volume: `sample` (500,000 DeepSDF samples
// and the .npz), `mesh` (+ .ply) and `area` (its default points estimator
// and the medial one). Each run is a child process so its peak memory and
// CPU time are its own.
//
//     build/cloudsdf-bench [--cloud ../shared/data/corn50/10.ply]
//                          [--resolutions 128,256,512] [--repeat 3]
//
// Clouds sampled from meshes (noise-free, as DeepSDF users make them): each
// --mesh is sampled uniformly on its triangles (--mesh-points, --seed) and
// converted like a cloud; --scaling prints one row per point count and
// resolution (sampled from --scaling-mesh) to show how time grows.
//
//     build/cloudsdf-bench --mesh ../shared/data/meshes/fandisk.obj --mesh ../shared/data/meshes/spot.obj
//     build/cloudsdf-bench --scaling --scaling-points 10000,100000,1000000 --resolutions 128,256,512
//
// --peer instead times the whole `cloudsdf convert` process beside a peer's
// HPR loop, pair by pair, on --cloud and each --mesh sample (peer.h).
#include <cloudsdf/cloud_sdf.h>
#include <cloudsdf/io.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/sample.h>
#include <cloudsdf/volume.h>

#include "../cloudsdf/heap.h"
#include "peer.h"

#include <CLI/CLI.hpp>
#include <openvdb/util/NullInterrupter.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <sys/resource.h>
#include <sys/wait.h>
#include <thread>
#include <type_traits>
#include <unistd.h>

using namespace cloudsdf;
using Clock = std::chrono::steady_clock;

namespace {

// Records when each named phase of the library starts and ends.
struct PhaseTimer : openvdb::util::NullInterrupter {
    std::map<std::string, double> seconds;
    std::string current;
    Clock::time_point t0;
    std::map<std::string, double> firstStart;  // seconds since construction
    Clock::time_point created = Clock::now();
    std::map<std::string, double> before;  // time between the last phase's end and this one's starts
    Clock::time_point lastEnd = created;
    void start(const char* name) override {
        current = name ? name : "";
        t0 = Clock::now();
        firstStart.emplace(current, std::chrono::duration<double>(t0 - created).count());
        before[current] += std::chrono::duration<double>(t0 - lastEnd).count();
    }
    void end() override {
        lastEnd = Clock::now();
        seconds[current] += std::chrono::duration<double>(lastEnd - t0).count();
    }
};

struct Row {
    double read = 0, filter = 0, hpr = 0, index = 0, dist = 0, vis = 0, solid = 0, write = 0, total = 0;
    double bandVoxels = 0, surface = 0, filtered = 0;
    double cpu = 0;  // user + system seconds of the whole run (all threads)
};

// --phases: every named phase of each run, on stderr (what the table sums
// into its columns, the solid column's steps above all, one by one)
bool gPrintPhases = false;

Row runOnce(const std::string& cloudPath, int resolution, const std::string& outPath, const ConvertSettings& base) {
    Row r;
    const auto t0 = Clock::now();
    PointCloud cloud = readCloud(cloudPath);
    const auto t1 = Clock::now();
    ConvertSettings s = base;
    s.volume.resolution = resolution;
    PhaseTimer timer;
    SdfVolume v = convertCloud(cloud, s, &timer);
    const auto t2 = Clock::now();
    writeVolume(outPath, v);
    const auto t3 = Clock::now();
    r.read = std::chrono::duration<double>(t1 - t0).count();
    r.filter = timer.seconds["Outlier removal"];
    r.hpr = timer.seconds["Hidden point removal"];
    r.index = timer.seconds["Distance index"];
    r.dist = timer.seconds["Distance per voxel"];
    r.vis = timer.seconds["Sign per voxel"];  // the sign hulls' sweep, their building included
    for (const auto& [name, sec] : timer.seconds)  // the solid sign's phases (solid_sign.h)
        if (name.rfind("Enclosed regions", 0) == 0 || name.rfind("Closed parts", 0) == 0) r.solid += sec;
    r.write = std::chrono::duration<double>(t3 - t2).count();
    if (gPrintPhases)
        for (const auto& [name, sec] : timer.seconds)
            std::fprintf(stderr, "phase %4d %-42s %8.3f\n", resolution, name.c_str(), sec);
    r.total = std::chrono::duration<double>(t3 - t0).count();
    r.bandVoxels = double(v.info.activeVoxels);
    r.surface = double(v.info.surfacePoints);
    r.filtered = double(v.info.pointsFiltered);
    return r;
}

struct Timed {
    double wall = 0, cpu = 0, peakMiB = 0;
};

/// Runs `work` in a forked child, so that its peak memory and CPU time are
/// its own, and passes its result back through a pipe. `usage` gets the
/// child's CPU seconds (all threads) and peak MiB. False on any failure.
template <class Result>
bool runInChild(const std::function<Result()>& work, Result& result, Timed& usage) {
    static_assert(std::is_trivially_copyable_v<Result>, "the result crosses a pipe as bytes");
    int fd[2];
    if (pipe(fd) != 0) return false;
    const pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        openvdb::initialize();
        Result r{};
        try {
            r = work();
        } catch (const std::exception& e) {
            std::fprintf(stderr, "error: %s\n", e.what());
            _exit(1);
        }
        if (write(fd[1], &r, sizeof r) != sizeof r) _exit(1);
        _exit(0);
    }
    close(fd[1]);
    const bool ok = read(fd[0], &result, sizeof result) == sizeof result;
    close(fd[0]);
    int status = 0;
    rusage ru{};
    wait4(pid, &status, 0, &ru);
    if (!ok || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        if (WIFSIGNALED(status)) std::fprintf(stderr, "error: the timed child died of signal %d\n", WTERMSIG(status));
        return false;
    }
    usage.cpu = ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    usage.peakMiB = ru.ru_maxrss / 1024.0;
    return true;
}

/// `work` timed in a child process, `repeat` times. Empty on failure.
std::vector<Timed> timeInChild(const std::function<void()>& work, int repeat) {
    std::vector<Timed> runs;
    for (int k = 0; k < repeat; ++k) {
        Timed t;
        const std::function<double()> timed = [&] {
            const auto t0 = Clock::now();
            work();
            return std::chrono::duration<double>(Clock::now() - t0).count();
        };
        if (!runInChild(timed, t.wall, t)) return {};
        runs.push_back(t);
    }
    return runs;
}

Timed median(std::vector<Timed> runs) {
    std::sort(runs.begin(), runs.end(), [](const Timed& a, const Timed& b) { return a.wall < b.wall; });
    Timed m = runs[runs.size() / 2];
    for (const Timed& r : runs) m.peakMiB = std::max(m.peakMiB, r.peakMiB);
    return m;
}

/// The phases of `area` (points estimator), as the library names them to
/// its interrupter; crosses the pipe from the child as bytes.
struct AreaPhases {
    static constexpr int kMax = 24;
    char name[kMax][48] = {};
    double seconds[kMax] = {};
    double before[kMax] = {};  // outside any phase, before this one
    int count = 0;
    double read = 0, total = 0;
};

/// The third table: where `area`'s time goes. One child reads the volume
/// once and measures it `repeat` times; each phase's fastest run is printed
/// (the machine's noise only ever adds).
int benchAreaPhases(const std::string& vdb, int repeat) {
    const std::function<AreaPhases()> work = [&] {
        AreaPhases r;
        const auto t0 = Clock::now();
        const SdfVolume v = readVolume(vdb, true);
        r.read = std::chrono::duration<double>(Clock::now() - t0).count();
        r.total = 1e300;
        for (int k = 0; k < repeat; ++k) {
            PhaseTimer timer;
            const auto t1 = Clock::now();
            measureVolume(v, MeasureSettings{}, &timer);
            r.total = std::min(r.total, std::chrono::duration<double>(Clock::now() - t1).count());
            if (k == 0) {  // the phases, in the order the library ran them
                std::vector<std::pair<double, std::string>> order;
                for (const auto& [name, first] : timer.firstStart) order.push_back({first, name});
                std::sort(order.begin(), order.end());
                for (const auto& [first, name] : order) {
                    if (r.count == AreaPhases::kMax) break;
                    std::snprintf(r.name[r.count], sizeof r.name[0], "%s", name.c_str());
                    r.seconds[r.count++] = 1e300;
                }
            }
            for (int p = 0; p < r.count; ++p) {
                r.seconds[p] = std::min(r.seconds[p], timer.seconds[r.name[p]]);
                r.before[p] = k == 0 ? timer.before[r.name[p]] : std::min(r.before[p], timer.before[r.name[p]]);
            }
        }
        return r;
    };
    AreaPhases m;
    Timed usage;
    if (!runInChild(work, m, usage)) return 1;
    std::printf("\narea (points estimator) phase by phase: the fastest of %d runs in one process\n", repeat);
    std::printf("%-36s %8s %14s\n", "phase", "wall", "before it");
    std::printf("%-36s %8.3f\n", "read .vdb (with the cloud, once)", m.read);
    double sum = 0;
    for (int k = 0; k < m.count; ++k) {
        std::printf("%-36s %8.3f %14.3f\n", m.name[k], m.seconds[k], m.before[k]);
        sum += m.seconds[k];
    }
    std::printf("%-36s %8.3f\n", "sum of the phases", sum);
    std::printf("%-36s %8.3f\n", "fastest whole measurement", m.total);
    return 0;
}

/// The second table: the stages that start from a .vdb. Every stage
/// includes reading the volume, as the subcommand does.
int benchDownstream(const std::string& cloudPath, int repeat, const ConvertSettings& base, bool areaPhasesOnly) {
    const std::string dir = "/tmp/cloudsdf-bench-" + std::to_string(getpid());
    const std::string vdb = dir + ".vdb";
    const auto convert = timeInChild([&] {
        writeVolume(vdb, convertCloud(readCloud(cloudPath), base));
    }, 1);
    if (convert.empty()) return 1;
    if (areaPhasesOnly) {
        const int status = benchAreaPhases(vdb, repeat);
        std::remove(vdb.c_str());
        return status;
    }
    struct Stage { const char* name; std::function<void()> work; };
    MeasureSettings medial;  // area's default is the points estimator
    medial.leafMethod = LeafAreaMethod::Medial;
    const std::vector<Stage> stages{
        {"read .vdb", [&] { readVolume(vdb); }},
        {"sample 500k + npz", [&] {
             // with the cloud, as `cloudsdf sample` reads it: the values beyond
             // the band search its surface points (without them they stay
             // +-band, and this stage timed less work than users run)
             const SdfVolume volume = readVolume(vdb, true);  // the sampler keeps a reference
             const SdfSampler sampler(volume);
             writeSampleFiles(sampler, SampleSettings{}, {dir + ".npz", "", ""});
         }},
        {"mesh + ply", [&] { writeMesh(dir + ".ply", extractMesh(readVolume(vdb))); }},
        {"area", [&] { measureVolume(readVolume(vdb, true)); }},
        {"area (medial)", [&] { measureVolume(readVolume(vdb), medial); }},
        {"mesh + area", [&] {
             const SdfVolume v = readVolume(vdb, true);
             writeMesh(dir + ".ply", extractMesh(v));
             measureVolume(v);
         }},
        {"mesh + area (medial)", [&] {
             const SdfVolume v = readVolume(vdb);
             writeMesh(dir + ".ply", extractMesh(v));
             measureVolume(v, medial);
         }},
    };
    std::printf("\nstages reading the 256^3 volume of %s (each includes reading the .vdb), median of %d runs\n",
                cloudPath.c_str(), repeat);
    std::printf("%-20s %8s %8s %9s\n", "stage", "wall", "cpu", "peak MiB");
    for (const Stage& st : stages) {
        const auto runs = timeInChild(st.work, repeat);
        if (runs.empty()) return 1;
        const Timed m = median(runs);
        std::printf("%-20s %8.3f %8.3f %9.0f\n", st.name, m.wall, m.cpu, m.peakMiB);
    }
    const int status = benchAreaPhases(vdb, repeat);
    for (const char* ext : {".vdb", ".npz", ".ply"}) std::remove((dir + ext).c_str());
    return status;
}

/// `count` points uniformly random on the mesh's triangles (seeded), as a
/// binary PLY at `path`.
void sampleMeshTo(const std::string& meshPath, std::size_t count, std::uint64_t seed, const std::string& path) {
    writeCloudPly(path, sampleSurfacePoints(readMesh(meshPath), count, seed));
}

/// One table row per resolution: convert `cloudPath` `repeat` times, each in
/// a child, and print the median run. False when a run failed.
bool convertRows(const std::string& label, const std::string& cloudPath, const std::vector<int>& resolutions,
                 int repeat, const ConvertSettings& base) {
    for (int res : resolutions) {
        std::vector<Row> rows;
        double peakMiB = 0;
        const std::string out = "/tmp/cloudsdf-bench-" + std::to_string(getpid()) + ".vdb";
        const std::function<Row()> convert = [&] { return runOnce(cloudPath, res, out, base); };
        for (int k = 0; k < repeat; ++k) {
            Row r;
            Timed usage;
            const bool ok = runInChild(convert, r, usage);
            std::remove(out.c_str());
            if (!ok) return false;
            r.cpu = usage.cpu;
            rows.push_back(r);
            peakMiB = std::max(peakMiB, usage.peakMiB);
        }
        std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.total < b.total; });
        const Row& m = rows[rows.size() / 2];
        std::printf("%-14s %6d %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %8.3f %8.3f %11.0f %9.0f %9.0f\n",
                    label.c_str(), res, m.read, m.filter, m.hpr, m.index, m.dist, m.vis, m.solid, m.write, m.total, m.cpu,
                    m.bandVoxels, m.surface, peakMiB);
        std::fflush(stdout);
    }
    return true;
}

void printHeader() {
    std::printf("%-14s %6s %7s %7s %7s %7s %7s %7s %7s %7s %8s %8s %11s %9s %9s\n", "cloud", "res", "read", "filter",
                "hpr", "index", "dist", "vis", "solid", "write", "wall", "cpu", "band vox", "surface", "peak MiB");
}

std::string stem(const std::string& path) {
    const auto slash = path.find_last_of('/');
    std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    const auto dot = name.find_last_of('.');
    return dot == std::string::npos ? name : name.substr(0, dot);
}

/// --peer (peer.h): --cloud, then each --mesh sampled to a temporary file
/// (removed whatever happens).
int peerTable(const std::string& cloudPath, const std::vector<std::string>& meshes, std::size_t meshPoints,
              std::uint64_t seed, bench::PeerSettings peer) {
    struct Samples {
        std::vector<std::string> paths;
        ~Samples() {
            for (const std::string& p : paths) std::remove(p.c_str());
        }
    } samples;
    if (peer.cloudsdf.empty()) peer.cloudsdf = bench::cloudsdfBesideThis();
    // the folder too: Corn50's clouds are 10.ply, 11.ply ...
    const std::filesystem::path given(cloudPath);
    std::vector<bench::PeerCloud> clouds{{(given.parent_path().filename() / given.stem()).string(), cloudPath}};
    for (std::size_t m = 0; m < meshes.size(); ++m) {
        samples.paths.push_back("/tmp/cloudsdf-bench-peer-" + std::to_string(getpid()) + "-" + std::to_string(m) +
                                ".ply");
        sampleMeshTo(meshes[m], meshPoints, seed, samples.paths.back());
        clouds.push_back({stem(meshes[m]) + " " + std::to_string(meshPoints / 1000) + "k", samples.paths.back()});
    }
    return bench::benchPeer(clouds, peer);
}

}  // namespace

static int benchMain(int argc, char** argv) {
    CLI::App app{"cloudsdf-bench: per-phase timing of convert"};
    std::string cloudPath = "../shared/data/corn50/10.ply";
    std::vector<int> resolutions{128, 256, 512};
    int repeat = 3;
    ConvertSettings settings;
    VisibilitySettings& visibility = settings.sdf.visibility;
    app.add_option("--cloud", cloudPath, "point cloud to convert")->capture_default_str();
    app.add_option("--resolutions", resolutions, "resolutions to time")->delimiter(',')->capture_default_str();
    app.add_option("--repeat", repeat, "runs per resolution; the median is printed")->capture_default_str();
    app.add_option("--gamma-sign", visibility.gammaSign, "sign-test HPR gamma")->capture_default_str();
    app.add_option("--gamma-surface", visibility.gammaSurface, "surface HPR gamma")->capture_default_str();
    std::string sign = signModeName(SdfSettings{}.sign);
    app.add_option("--sign", sign, "vis(x): hpr or solid (the solid column: the solid sign's own phases)")
        ->capture_default_str()->check(CLI::IsMember({"hpr", "solid"}));
    app.add_option("--sign-hull-cell", settings.volume.signHullCell,
                   "voxels: the sign hulls take one point per cube of this side (0: every point; -1: convert's default)")
        ->capture_default_str()->check(CLI::Range(-1.0, 16.0));
    app.add_option("--surface-hull-cell", settings.volume.surfaceHullCell,
                   "voxels: the surface hulls take one point per cube of this side (0: every point; -1: convert's default)")
        ->capture_default_str()->check(CLI::Range(-1.0, 16.0));
    std::vector<std::string> meshes;
    std::size_t meshPoints = 100000;
    std::uint64_t seed = 1;
    bool scaling = false;
    std::string scalingMesh = "../shared/data/meshes/spot.obj";
    std::vector<std::size_t> scalingPoints{10000, 30000, 100000, 300000, 1000000};
    app.add_option("--mesh", meshes, "also convert clouds sampled uniformly from these meshes (repeatable)");
    app.add_option("--mesh-points", meshPoints, "points sampled from each --mesh")->capture_default_str();
    app.add_option("--seed", seed, "seed of the mesh sampling")->capture_default_str();
    app.add_flag("--scaling", scaling, "the scaling table: --scaling-points x --resolutions, from --scaling-mesh");
    app.add_option("--scaling-mesh", scalingMesh, "mesh the scaling table samples")->capture_default_str();
    app.add_option("--scaling-points", scalingPoints, "point counts of the scaling table")
        ->delimiter(',')->capture_default_str();
    bool skipDownstream = false, areaPhasesOnly = false;
    app.add_flag("--area-phases", areaPhasesOnly, "only convert once at 256^3 and time area phase by phase");
    app.add_flag("--skip-downstream", skipDownstream, "time convert only (no sample / mesh / area table)");
    app.add_flag("--phases", gPrintPhases, "also print every named phase of each convert run on stderr (seconds)");
    bench::PeerSettings peer;
    app.add_option("--peer", peer.script,
                   "instead of the phase tables: whole `cloudsdf convert` processes beside this peer's HPR loop, "
                   "pair by pair (tools/bench/open3d_hpr.py)");
    app.add_option("--peer-python", peer.python, "the peer's interpreter")->capture_default_str();
    app.add_option("--pairs", peer.pairs, "with --peer: pairs per cloud; the medians are printed")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    app.add_option("--cloudsdf", peer.cloudsdf, "with --peer: the cloudsdf binary to time (default: the one beside this)");
    app.add_flag("--json", peer.json, "with --peer: one JSON object, every pair's figures too, instead of the table");
    CLI11_PARSE(app, argc, argv);
    // before prepareHeap(): its huge-pages setting passes to the processes
    // started, and the peer must run as its users run it
    if (!peer.script.empty()) return peerTable(cloudPath, meshes, meshPoints, seed, peer);
    cloudsdf::cli::prepareHeap();  // as the cloudsdf command does; each timed child inherits it
    settings.sdf.sign = parseSignMode(sign);
    const double hullCell = signHullCell(settings.volume, settings.sdf.sign);
    const double surfaceCell = surfaceHullCell(settings.volume, settings.sdf.sign);  // where taken
    if (areaPhasesOnly) return benchDownstream(cloudPath, repeat, settings, true);

    const std::string sampled = "/tmp/cloudsdf-bench-sample-" + std::to_string(getpid()) + ".ply";
    if (scaling) {
        std::printf("scaling: %s sampled uniformly (seed %llu, noise-free), %d views, sign %s, sign hull cell %g "
                    "voxels, surface hull cell %g voxels (or half) where taken, %u hardware threads, median of %d runs\n",
                    scalingMesh.c_str(), (unsigned long long)seed, visibility.views, sign.c_str(), hullCell,
                    surfaceCell, std::thread::hardware_concurrency(),
                    repeat);
        printHeader();
        for (std::size_t n : scalingPoints) {
            sampleMeshTo(scalingMesh, n, seed, sampled);
            const bool ok = convertRows(std::to_string(n), sampled, resolutions, repeat, settings);
            std::remove(sampled.c_str());
            if (!ok) return 1;
        }
        return 0;
    }

    std::printf("cloud %s, %d views, eps 0.02, sign %s, gamma sign %.2f, gamma surface %.2f, sign hull cell %g "
                "voxels, surface hull cell %g voxels (or half) where taken, %u hardware threads, median of %d runs\n",
                cloudPath.c_str(), visibility.views, sign.c_str(), visibility.gammaSign, visibility.gammaSurface,
                hullCell, surfaceCell,
                std::thread::hardware_concurrency(), repeat);
    printHeader();
    if (!convertRows(stem(cloudPath), cloudPath, resolutions, repeat, settings)) return 1;
    for (const std::string& mesh : meshes) {
        sampleMeshTo(mesh, meshPoints, seed, sampled);
        const bool ok = convertRows(stem(mesh) + " " + std::to_string(meshPoints / 1000) + "k", sampled,
                                    resolutions, repeat, settings);
        std::remove(sampled.c_str());
        if (!ok) return 1;
    }
    std::fflush(stdout);
    return skipDownstream ? 0 : benchDownstream(cloudPath, repeat, settings, false);
}

int main(int argc, char** argv) {
    try {
        return benchMain(argc, argv);
    } catch (const std::exception& e) {  // a mesh or cloud it cannot read
        std::fprintf(stderr, "cloudsdf-bench: %s\n", e.what());
        return 1;
    }
}
