// preprocess: DeepSDF's data tree from a split of clouds, with resume,
// failures listed, deterministic sharding. Mostly through the real CLI.
#include "support.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/preprocess.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <unistd.h>
#include <algorithm>

using namespace cloudsdf;
using namespace cloudsdf::test;
namespace fs = std::filesystem;

namespace {

/// An ellipsoid's surface (a Fibonacci spiral, scaled), centred at c.
PointCloud ellipsoid(int n, const Vec3& c, const Vec3& radii) {
    PointCloud pts;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, rho = std::sqrt(1.0 - z * z);
        pts.push_back(c + Vec3(rho * std::cos(golden * i), rho * std::sin(golden * i), z).cwiseProduct(radii));
    }
    return pts;
}

void writeXyz(const std::string& path, const PointCloud& pts) {
    std::string text = "# x y z\n";
    char line[128];
    for (const Vec3& p : pts) {
        std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
        text += line;
    }
    writeText(path, text);
}

/// scans/plants/{a.ply, b.xyz, c/scan.ply, bad.ply}, scans/d.xyz; "missing" has no file.
struct Source {
    ScratchDir dir;
    std::string root = dir.file("scans");
    Source() {
        fs::create_directories(root + "/plants/c");
        writeCloudPly(root + "/plants/a.ply", ellipsoid(8000, Vec3(5, 5, 5), Vec3(2, 2, 2)));
        writeXyz(root + "/plants/b.xyz", ellipsoid(8000, Vec3(0, 0, 0), Vec3(1, 0.6, 0.4)));
        writeCloudPly(root + "/plants/c/scan.ply", ellipsoid(8000, Vec3(0, 1, 0), Vec3(0.5, 1, 1)));
        writeXyz(root + "/d.xyz", ellipsoid(8000, Vec3(-3, 0, 1), Vec3(1, 1, 2)));
        // a corrupt cloud: the header promises 1000 vertices, the body holds two lines
        writeText(root + "/plants/bad.ply",
                  "ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n1 2 3\n4 5\n");
    }
    std::string split(const std::string& name, const std::string& json) const {
        const std::string path = dir.file(name);
        writeText(path, json);
        return path;
    }
};

const char* kSmall = " --resolution 32 --views 12 --count 4000 --surface-count 200";

std::vector<std::string> treeFiles(const std::string& root) {
    std::vector<std::string> files;
    if (!fs::exists(root)) return files;
    for (const auto& e : fs::recursive_directory_iterator(root))
        if (e.is_regular_file()) files.push_back(fs::relative(e.path(), root).string());
    std::sort(files.begin(), files.end());
    return files;
}

nlohmann::json python(const std::string& script, const std::string& args) {
    RunResult r = runPython(script, args);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return nlohmann::json::parse(r.out.empty() ? "{}" : r.out);
}

}  // namespace

// --- the whole run ------------------------------------------------------------------

TEST(PreprocessCli, WritesTheTreeListsFailuresAndResumes) {
    Source src;
    const std::string split = src.split(
        "split.json",
        R"({"test": {"plants": ["a", "b", "c", "bad", "missing"], "other": ["d"]}})");
    const std::string data = src.dir.file("data");
    const std::string args = "preprocess --source " + src.root + " --split " + split +
                             " --data-dir " + data + " --jobs 2" + kSmall;
    RunResult r = runCli(args);
    EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
    // one line per failed shape, with its reason, and a list at the end
    EXPECT_NE(r.err.find("error: test/plants/bad: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("bad.ply"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("error: test/plants/missing: no cloud found"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("2 of 6 shapes failed"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("4 done, 0 skipped, 2 failed"), std::string::npos) << r.out;

    std::vector<std::string> expected{".datasources.json"};
    for (const char* s : {"other/d", "plants/a", "plants/b", "plants/c"}) {
        expected.push_back(std::string("NormalizationParameters/test/") + s + ".npz");
        expected.push_back(std::string("SdfSamples/test/") + s + ".npz");
        expected.push_back(std::string("SurfaceSamples/test/") + s + ".ply");
    }
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(treeFiles(data), expected);  // nothing for the failures, no temporaries
    // DeepSDF's record of where each dataset came from
    const auto sources = nlohmann::json::parse(readText(data + "/.datasources.json"));
    EXPECT_EQ(sources, nlohmann::json({{"test", fs::absolute(src.root).lexically_normal().string()}}));

    // DeepSDF reads them with np.load
    const auto s = python("samples_summary.py", data + "/SdfSamples/test/plants/a.npz");
    EXPECT_EQ(s["keys"], nlohmann::json({"neg", "pos"}));
    EXPECT_EQ(s["pos"]["dtype"], "float32");
    EXPECT_EQ(s["count"], 4000);
    EXPECT_TRUE(s["pos_all_positive"].get<bool>());
    EXPECT_TRUE(s["neg_all_nonpositive"].get<bool>());
    const auto n = python("normalization_summary.py", data + "/NormalizationParameters/test/plants/a.npz");
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(n["offset"]["values"][i].get<double>(), -5.0, 0.05);
    // radius 2 -> radius 1 / 1.03 (DeepSDF's margin, preprocess's default)
    EXPECT_NEAR(n["scale"]["values"][0].get<double>(), 0.5 / 1.03, 0.005);
    const PointCloud surface = readCloud(data + "/SurfaceSamples/test/plants/a.ply");
    EXPECT_EQ(surface.size(), 200u);
    for (const Vec3& p : surface)  // in the cloud's frame: around (5, 5, 5), radius 2 + eps
        ASSERT_NEAR((p - Vec3(5, 5, 5)).norm(), 2.0 * (1 + 1.03 * 0.02), 0.08) << p.transpose();

    // exactly what convert --margin 1.03 and sample write
    const std::string vdb = src.dir.file("a.vdb");
    RunResult c = runCli("convert -q " + src.root + "/plants/a.ply -o " + vdb +
                         " --resolution 32 --views 12 --margin 1.03");
    ASSERT_EQ(c.exitCode, 0) << c.err;
    RunResult m = runCli("sample -q " + vdb + " -o " + src.dir.file("a.npz") + " --count 4000 --surface-count 200" +
                         " --normalization " + src.dir.file("a_norm.npz") + " --surface " + src.dir.file("a.ply"));
    ASSERT_EQ(m.exitCode, 0) << m.err;
    EXPECT_EQ(readText(src.dir.file("a.npz")), readText(data + "/SdfSamples/test/plants/a.npz"));
    EXPECT_EQ(readText(src.dir.file("a_norm.npz")), readText(data + "/NormalizationParameters/test/plants/a.npz"));
    EXPECT_EQ(readText(src.dir.file("a.ply")), readText(data + "/SurfaceSamples/test/plants/a.ply"));

    // a second run does no work: every finished shape is skipped, files untouched
    const auto before = fs::last_write_time(data + "/SdfSamples/test/plants/a.npz");
    RunResult again = runCli(args);
    EXPECT_EQ(again.exitCode, 1);
    EXPECT_NE(again.out.find("0 done, 4 skipped, 2 failed"), std::string::npos) << again.out;
    EXPECT_EQ(fs::last_write_time(data + "/SdfSamples/test/plants/a.npz"), before);

    // without the bad ones: success, still nothing to do
    const std::string good = src.split("good.json", R"({"test": {"plants": ["a", "b", "c"], "other": ["d"]}})");
    RunResult ok = runCli("preprocess --source " + src.root + " --split " + good + " --data-dir " +
                          data + kSmall);
    EXPECT_EQ(ok.exitCode, 0) << ok.err;
    EXPECT_NE(ok.out.find("0 done, 4 skipped, 0 failed"), std::string::npos) << ok.out;

    // one job or two, the same bytes (a shape never depends on its neighbours)
    const std::string data1 = src.dir.file("data1");
    RunResult one = runCli("preprocess -q --jobs 1 --source " + src.root + " --split " + good +
                           " --data-dir " + data1 + kSmall);
    EXPECT_EQ(one.exitCode, 0) << one.err;
    for (const std::string& f : expected)
        EXPECT_EQ(readText(data + "/" + f), readText(data1 + "/" + f)) << f;
}

TEST(PreprocessCli, RotationsAndTheOutputSplit) {
    Source src;
    const std::string split = src.split("s.json", R"({"corn": {"plants": ["a"]}})");
    const std::string data = src.dir.file("data");
    RunResult r = runCli("preprocess -q --source " + src.root + " --split " + split + " --data-dir " +
                         data + " --name corn50 --rotations 2 --write-split " +
                         src.dir.file("out.json") + kSmall);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(treeFiles(data), (std::vector<std::string>{
                                   ".datasources.json",
                                   "NormalizationParameters/corn50/plants/a_rot00.npz",
                                   "NormalizationParameters/corn50/plants/a_rot01.npz",
                                   "SdfSamples/corn50/plants/a_rot00.npz",
                                   "SdfSamples/corn50/plants/a_rot01.npz",
                                   "SurfaceSamples/corn50/plants/a_rot00.ply",
                                   "SurfaceSamples/corn50/plants/a_rot01.ply"}));
    EXPECT_EQ(nlohmann::json::parse(readText(src.dir.file("out.json"))),
              nlohmann::json::parse(R"({"corn50": {"plants": ["a_rot00", "a_rot01"]}})"));
    // --name is the dataset DeepSDF's map records
    EXPECT_TRUE(nlohmann::json::parse(readText(data + "/.datasources.json")).contains("corn50"));
    // a second source under the same name is refused, as DeepSDF does
    Source other;
    const std::string split2 = other.split("s.json", R"({"corn": {"plants": ["a"]}})");
    RunResult clash = runCli("preprocess -q --source " + other.root + " --split " + split2 +
                             " --data-dir " + data + " --name corn50" + kSmall);
    EXPECT_NE(clash.exitCode, 0);
    EXPECT_NE(clash.err.find("already comes from"), std::string::npos) << clash.err;
}

// --- sharding -----------------------------------------------------------------------

TEST(PreprocessCli, ShardsPartitionTheSplitWithNoOverlapAndNoGap) {
    Source src;
    nlohmann::json j;
    for (int i = 0; i < 10; ++i) j["ds"][i % 2 ? "odd" : "even"].push_back("s" + std::to_string(i));
    const std::string split = src.split("s.json", j.dump());
    const std::string base = "preprocess --list --source " + src.root + " --split " + split +
                             " --data-dir " + src.dir.file("data");
    std::multiset<std::string> seen;
    for (int i = 0; i < 3; ++i) {
        RunResult r = runCli(base + " --shard " + std::to_string(i) + "/3");
        ASSERT_EQ(r.exitCode, 0) << r.err;
        std::istringstream in(r.out);
        for (std::string line; std::getline(in, line);) seen.insert(line.substr(0, line.find('\t')));
        // slurm gives the same share
        RunResult s = run("SLURM_ARRAY_TASK_ID=" + std::to_string(i) +
                          " SLURM_ARRAY_TASK_COUNT=3 " + std::string(CLOUDSDF_CLI) + " " + base +
                          " --shard slurm");
        EXPECT_EQ(s.out, r.out);
        // --array=1-3: ids start at 1
        RunResult m = run("SLURM_ARRAY_TASK_ID=" + std::to_string(i + 1) +
                          " SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=3 " +
                          std::string(CLOUDSDF_CLI) + " " + base + " --shard slurm");
        EXPECT_EQ(m.out, r.out);
    }
    EXPECT_EQ(seen.size(), 10u);
    EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), 10u);  // no overlap
    EXPECT_EQ(listDir(src.dir.file("data")).size(), 0u);                   // --list writes nothing

    RunResult unset = run("env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_COUNT " +
                          std::string(CLOUDSDF_CLI) + " " + base + " --shard slurm");
    EXPECT_EQ(unset.exitCode, 1);
    EXPECT_NE(unset.err.find("SLURM_ARRAY_TASK_ID"), std::string::npos);
    for (const char* bad : {"3/3", "a/b", "-1/2", "1/0", "1", "slurm2"})
        EXPECT_EQ(runCli(base + " --shard " + bad).exitCode, 1) << bad;
}

TEST(Preprocess, ShardArithmetic) {
    std::vector<ShapeId> all;
    for (int i = 0; i < 23; ++i) all.push_back({"d", "c", "i" + std::to_string(100 + i)});
    for (int n : {1, 2, 3, 7, 23, 40}) {
        std::multiset<std::string> seen;
        for (int i = 0; i < n; ++i)
            for (const ShapeId& s : shardShapes(all, {i, n})) seen.insert(s.key());
        EXPECT_EQ(seen.size(), all.size()) << n;
        EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), all.size()) << n;
    }
    EXPECT_EQ(parseShard("2/5").index, 2);
    EXPECT_EQ(parseShard("2/5").count, 5);
    EXPECT_THROW(parseShard("5/5"), ValueError);
    EXPECT_THROW(parseShard(" 1/2"), ValueError);
    EXPECT_THROW(shardShapes(all, {0, 0}), ValueError);
}

/// Sets Slurm's array variables for one scope (and unsets the others).
struct SlurmEnv {
    static constexpr const char* kNames[] = {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN",
                                             "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_STEP",
                                             "SLURM_ARRAY_TASK_COUNT"};
    SlurmEnv(long id, long min, long max, long step, long count) {
        const long values[] = {id, min, max, step, count};
        for (int k = 0; k < 5; ++k) {
            if (values[k] < 0) unsetenv(kNames[k]);
            else setenv(kNames[k], std::to_string(values[k]).c_str(), 1);
        }
    }
    ~SlurmEnv() {
        for (const char* n : kNames) unsetenv(n);
    }
};

TEST(Preprocess, SlurmShardFromTheArrayRange) {
    auto shard = [](int shards = 0, std::string* note = nullptr) {
        const Shard s = parseShard("slurm", shards, note);
        return std::to_string(s.index) + "/" + std::to_string(s.count);
    };
    std::string note;
    {   // --array=0-5, task 5
        SlurmEnv env(5, 0, 5, 1, 6);
        EXPECT_EQ(shard(0, &note), "5/6");
        EXPECT_TRUE(note.empty()) << note;
    }
    {   // resubmitting --array=0,2,5 of it: the same shares (issue 15: was "5/3")
        SlurmEnv env(5, 0, 5, 1, 3);
        EXPECT_EQ(shard(0, &note), "5/6");
        EXPECT_NE(note.find("--shards"), std::string::npos);  // but a hint in the log
        SlurmEnv env2(2, 0, 5, 1, 3);
        EXPECT_EQ(shard(), "2/6");
    }
    {   // --array=1-10 and --array=0-10:5
        SlurmEnv a(10, 1, 10, 1, 10);
        EXPECT_EQ(shard(0, &note), "9/10");
        EXPECT_TRUE(note.empty()) << note;
        SlurmEnv b(10, 0, 10, 5, 3);
        EXPECT_EQ(shard(), "2/3");
        SlurmEnv c(5, 0, 10, 5, 3);
        EXPECT_EQ(shard(), "1/3");
    }
    {   // --array=4 alone: one shard of everything, unless --shards says otherwise
        SlurmEnv env(4, 4, 4, 1, 1);
        EXPECT_EQ(shard(0, &note), "0/1");
        EXPECT_NE(note.find("--shards"), std::string::npos);
        EXPECT_EQ(shard(10, &note), "4/10");
        EXPECT_TRUE(note.empty());
        EXPECT_THROW(shard(4), ValueError);  // index 4 is not a shard of 4
    }
    {   // without SLURM_ARRAY_TASK_MAX (very old Slurm): the task count
        SlurmEnv env(2, 1, -1, -1, 3);
        EXPECT_EQ(shard(), "1/3");
    }
    {   // ids that do not fit the range
        SlurmEnv a(3, 0, 10, 2, 6);
        EXPECT_THROW(shard(), ValueError);
        SlurmEnv b(11, 0, 10, 1, 11);
        EXPECT_THROW(shard(), ValueError);
        SlurmEnv c(-1, 0, 10, 1, 11);  // no task id
        EXPECT_THROW(shard(), ValueError);
        EXPECT_THROW(shard(3), ValueError);
    }
    EXPECT_EQ(parseShard("1/4", 4).count, 4);
    EXPECT_THROW(parseShard("1/4", 3), ValueError);
}

TEST(PreprocessCli, ShardsSurviveResubmittingSomeIndices) {
    Source src;
    nlohmann::json j;
    for (int i = 0; i < 20; ++i) j["ds"]["c"].push_back("s" + std::to_string(100 + i));
    const std::string split = src.split("s.json", j.dump());
    const std::string base = std::string(CLOUDSDF_CLI) + " preprocess --list --source " + src.root +
                             " --split " + split + " --data-dir " + src.dir.file("data");
    auto list = [&](const std::string& env, const std::string& args) {
        return run("env -u SLURM_ARRAY_TASK_COUNT -u SLURM_ARRAY_TASK_MAX -u SLURM_ARRAY_TASK_MIN "
                   "-u SLURM_ARRAY_TASK_STEP " + env + " " + base + " " + args);
    };
    for (int i : {0, 2, 5}) {
        // --array=0,2,5 resubmitted from a first --array=0-5
        const RunResult want = runCli(base.substr(base.find(' ') + 1) + " --shard " +
                                      std::to_string(i) + "/6");
        ASSERT_EQ(want.exitCode, 0) << want.err;
        const RunResult got = list("SLURM_ARRAY_TASK_ID=" + std::to_string(i) +
                                       " SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_MAX=5"
                                       " SLURM_ARRAY_TASK_STEP=1 SLURM_ARRAY_TASK_COUNT=3",
                                   "--shard slurm");
        ASSERT_EQ(got.exitCode, 0) << got.err;
        EXPECT_EQ(got.out, want.out);
        EXPECT_NE(got.err.find("note: "), std::string::npos) << got.err;
        // --array=5 --shards 6
        const RunResult one = list("SLURM_ARRAY_TASK_ID=" + std::to_string(i) +
                                       " SLURM_ARRAY_TASK_MIN=" + std::to_string(i) +
                                       " SLURM_ARRAY_TASK_MAX=" + std::to_string(i) +
                                       " SLURM_ARRAY_TASK_COUNT=1",
                                   "--shard slurm --shards 6");
        ASSERT_EQ(one.exitCode, 0) << one.err;
        EXPECT_EQ(one.out, want.out);
        EXPECT_TRUE(one.err.empty()) << one.err;
    }
    // mistakes: one error line, nonzero
    for (const auto& [env, args] : std::vector<std::pair<std::string, std::string>>{
             {"SLURM_ARRAY_TASK_ID=6", "--shard slurm --shards 6"},
             {"SLURM_ARRAY_TASK_ID=1", "--shards 6"},
             {"SLURM_ARRAY_TASK_ID=1", "--shard 1/4 --shards 6"},
             {"SLURM_ARRAY_TASK_ID=x SLURM_ARRAY_TASK_COUNT=3", "--shard slurm"}}) {
        const RunResult r = list(env, args);
        EXPECT_NE(r.exitCode, 0) << args;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
        EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
    }
}

// --- the split and the lookup -----------------------------------------------------------

TEST(Preprocess, ReadSplitSortsAndRejectsMalformedFiles) {
    ScratchDir dir;
    writeText(dir.file("ok.json"), R"({"b": {"y": ["2", "1"]}, "a": {"x": ["z", "z"]}})");
    const auto shapes = readSplit(dir.file("ok.json"));
    ASSERT_EQ(shapes.size(), 3u);
    EXPECT_EQ(shapes[0].key(), "a/x/z");
    EXPECT_EQ(shapes[1].key(), "b/y/1");
    EXPECT_EQ(shapes[2].key(), "b/y/2");
    for (const char* bad : {"{", "[]", R"({"a": ["x"]})", R"({"a": {"x": "y"}})",
                            R"({"a": {"x": [1]}})", R"({"a": {"x": ["../up"]}})",
                            R"({"a": {"x": []}})", R"({"a": {"..": ["i"]}})", ""}) {
        writeText(dir.file("bad.json"), bad);
        EXPECT_THROW(readSplit(dir.file("bad.json")), InputError) << bad;
    }
    EXPECT_THROW(readSplit(dir.file("none.json")), IoError);
}

TEST(Preprocess, FindCloudLookupOrder) {
    ScratchDir dir;
    const std::string s = dir.path();
    fs::create_directories(s + "/cls/folder");
    fs::create_directories(s + "/cls/two");
    writeText(s + "/cls/i.xyz", "0 0 0\n");
    writeText(s + "/cls/i.ply", "ply\n");          // .ply is tried first
    writeText(s + "/cls/folder/anything.pcd", "x");  // the only cloud in its folder
    writeText(s + "/cls/folder/notes.md", "x");
    writeText(s + "/cls/two/a.ply", "x");
    writeText(s + "/cls/two/b.ply", "x");           // two clouds: ambiguous, not taken
    writeText(s + "/flat.TXT", "0 0 0\n");
    EXPECT_EQ(findCloud(s, {"d", "cls", "i"}), s + "/cls/i.ply");
    EXPECT_EQ(findCloud(s, {"d", "cls", "folder"}), s + "/cls/folder/anything.pcd");
    EXPECT_EQ(findCloud(s, {"d", "cls", "two"}), "");
    EXPECT_EQ(findCloud(s, {"d", "cls", "flat"}), s + "/flat.TXT");
    EXPECT_EQ(findCloud(s, {"d", "cls", "nothing"}), "");
}

// --- bad input: one clear error, nonzero, nothing written --------------------------------

TEST(PreprocessCli, BadInputOneErrorLine) {
    Source src;
    const std::string good = src.split("good.json", R"({"t": {"plants": ["a"]}})");
    const std::string malformed = src.split("bad.json", R"({"t": {"plants": ["a")");
    writeText(src.dir.file("file"), "x");
    const std::string data = src.dir.file("data");
    const std::vector<std::string> bad{
        "--source " + src.root + " --split " + malformed + " --data-dir " + data,
        "--source " + src.root + " --split " + src.dir.file("none.json") + " --data-dir " + data,
        "--source " + src.dir.file("nosource") + " --split " + good + " --data-dir " + data,
        "--source " + src.root + " --split " + good + " --data-dir " + src.dir.file("file") + "/d",
        "--source " + src.root + " --split " + good + " --data-dir " + data + " --count 0",
        "--source " + src.root + " --split " + good + " --data-dir " + data + " --count 5000000000",
    };
    for (const std::string& args : bad) {
        RunResult r = runCli("preprocess " + args);
        EXPECT_EQ(r.exitCode, 1) << args;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
        EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
        EXPECT_FALSE(fs::exists(data)) << args;
    }
}

// --- Ctrl-C --------------------------------------------------------------------------

TEST(PreprocessCli, CtrlCLeavesNoPartialFileAndARerunResumes) {
    ScratchDir dir;
    const std::string root = dir.file("scans");
    fs::create_directories(root + "/plants");
    nlohmann::json split;
    const int shapes = 16;  // 0.2-0.5 s each at the settings below: the signal lands mid-run
    for (int i = 0; i < shapes; ++i) {
        const std::string name = "s" + std::to_string(i);
        writeCloudPly(root + "/plants/" + name + ".ply",
                      ellipsoid(10000, Vec3(i, 0, 0), Vec3(1, 0.5 + 0.02 * i, 0.4)));
        split["ds"]["plants"].push_back(name);
    }
    writeText(dir.file("split.json"), split.dump());
    const std::string data = dir.file("data");
    const std::string args = " preprocess -q --source " + root + " --split " + dir.file("split.json") +
                             " --data-dir " + data + " --resolution 64 --count 20000 --surface-count 1000";
    // SIGINT after 1.5 s, as a terminal's Ctrl-C would send it
    const RunResult cut = run("timeout --preserve-status -s INT 1.5 " + std::string(CLOUDSDF_CLI) + args);
    ASSERT_EQ(cut.exitCode, 130) << "not interrupted mid-run (too fast?): " << cut.out << cut.err;
    EXPECT_NE(cut.err.find("interrupted"), std::string::npos) << cut.err;
    // nothing half-written: no temporaries, and every sample file numpy can read
    std::size_t finished = 0;
    for (const std::string& f : treeFiles(data)) {
        const std::string name = fs::path(f).filename().string();
        EXPECT_TRUE(name == ".datasources.json" || name[0] != '.') << "temporary left: " << f;
        EXPECT_EQ(name.find(".tmp"), std::string::npos) << "temporary left: " << f;
        EXPECT_FALSE(parseTemporaryName(name)) << "temporary left: " << f;
        if (fs::path(f).extension() == ".npz" && f.rfind("SdfSamples/", 0) == 0) {
            ++finished;
            const auto s = python("samples_summary.py", data + "/" + f);
            EXPECT_EQ(s["count"], 20000) << f;
        }
    }
    EXPECT_LT(finished, std::size_t(shapes));
    // the rerun does only what is missing
    const RunResult again = runCli(args.substr(1) + " --jobs 2");
    ASSERT_EQ(again.exitCode, 0) << again.err;
    std::size_t complete = 0;
    for (const std::string& f : treeFiles(data))
        complete += fs::path(f).extension() == ".npz" && f.rfind("SdfSamples/", 0) == 0;
    EXPECT_EQ(complete, std::size_t(shapes));
    const RunResult third = runCli(args.substr(1));
    ASSERT_EQ(third.exitCode, 0) << third.err;
    EXPECT_NE(third.out.find("0 done, " + std::to_string(shapes) + " skipped"), std::string::npos) << third.out;
}

// --- what Slurm sends: SIGTERM (scancel, time limit, preemption), SIGHUP, SIGKILL ------------

TEST(PreprocessCli, TermAndHupStopCleanlyAndARunAfterKillRemovesItsTemporaries) {
    ScratchDir dir;
    const std::string root = dir.file("scans");
    fs::create_directories(root + "/plants");
    nlohmann::json split;
    const int shapes = 8;  // signals after 1, 2, 3 complete shapes
    for (int i = 0; i < shapes; ++i) {
        const std::string name = "s" + std::to_string(i);
        writeCloudPly(root + "/plants/" + name + ".ply",
                      ellipsoid(10000, Vec3(i, 0, 0), Vec3(1, 0.5 + 0.02 * i, 0.4)));
        split["ds"]["plants"].push_back(name);
    }
    writeText(dir.file("split.json"), split.dump());
    const std::string data = dir.file("data");
    const std::string cmd = std::string(CLOUDSDF_CLI) + " preprocess -q --source " + root +
                            " --split " + dir.file("split.json") + " --data-dir " + data +
                            " --resolution 64 --count 20000 --surface-count 1000";
    auto temporaries = [&] {
        std::vector<std::string> t;
        for (const std::string& f : treeFiles(data))
            if (parseTemporaryName(fs::path(f).filename().string())) t.push_back(f);
        return t;
    };
    auto complete = [&] {  // shapes with all three files
        std::size_t n = 0;
        for (int i = 0; i < shapes; ++i) {
            const std::string s = "/ds/plants/s" + std::to_string(i);
            n += fileExists(data + "/SdfSamples" + s + ".npz") &&
                 fileExists(data + "/NormalizationParameters" + s + ".npz") &&
                 fileExists(data + "/SurfaceSamples" + s + ".ply");
        }
        return n;
    };
    // start it, signal it once `need` shapes are complete (so mid-shape), wait: "pid exit-code"
    writeText(dir.file("cut.sh"),
              "sig=$1; need=$2; shift 2\n"
              "\"$@\" > " + dir.file("out.txt") + " & p=$!\n"
              "while kill -0 $p 2>/dev/null; do\n"
              "  [ $(find " + data + "/SurfaceSamples -name '[!.]*.ply' 2>/dev/null | wc -l) -ge $need ] && break\n"
              "  sleep 0.05\n"
              "done\n"
              "kill -$sig $p 2>/dev/null; wait $p; echo \"$p $?\"\n");
    auto cut = [&](const std::string& sig) {
        RunResult r = run("bash " + dir.file("cut.sh") + " " + sig + " " +
                          std::to_string(complete() + 1) + " " + cmd);
        r.out = readText(dir.file("out.txt")) + "|" + r.out;  // cloudsdf's stdout | "pid code"
        return r;
    };
    for (const auto& [sig, code] : {std::pair<std::string, int>{"TERM", 143}, {"HUP", 129}}) {
        const RunResult r = cut(sig);
        const std::string status = r.out.substr(r.out.find('|') + 1);
        ASSERT_EQ(std::stoi(status.substr(status.find(' ') + 1)), code) << r.out << r.err;
        EXPECT_EQ(r.err, "error: interrupted by SIG" + sig + "\n");  // one line, nothing else
        EXPECT_EQ(temporaries(), std::vector<std::string>{}) << sig;
        EXPECT_EQ(r.out.find('|'), 0u) << r.out;  // no summary of an unfinished run
    }
    const std::size_t before = complete();
    EXPECT_GE(before, 2u);
    EXPECT_LT(before, std::size_t(shapes));

    // SIGKILL: nothing can clean up; what it leaves (and what we plant under
    // its pid) goes on the next run, but not another live writer's temporary
    const RunResult killed = cut("KILL");
    const long pid = std::stol(killed.out.substr(killed.out.find('|') + 1));
    const std::string dirOf = data + "/SdfSamples/ds/plants/";
    const std::string host = temporaryHost();
    auto planted = [&](const std::string& stem, long writer) {
        const std::string path = dirOf + "." + stem + ".cloudsdf-tmp." + host + "." +
                                 std::to_string(writer) + ".77.npz";
        writeText(path, "partial");
        return path;
    };
    const std::size_t afterKill = complete();
    const std::string stale = planted("s7", pid);
    const std::string zipStale = planted("s6", pid) + ".Xy12Zw";
    writeText(zipStale, "partial");
    const std::string liveWriter = planted("s5", getpid());  // this test process: alive
    const std::string otherShape = planted("zz", pid);        // not a target of this split
    const RunResult again = run(cmd);
    ASSERT_EQ(again.exitCode, 0) << again.err;
    EXPECT_NE(again.out.find("stale temporaries of a killed run removed"), std::string::npos)
        << again.out;
    EXPECT_FALSE(fileExists(stale));
    EXPECT_FALSE(fileExists(zipStale));
    EXPECT_FALSE(fileExists(zipStale.substr(0, zipStale.size() - 7)));
    EXPECT_TRUE(fileExists(liveWriter));
    EXPECT_TRUE(fileExists(otherShape));
    fs::remove(liveWriter);
    fs::remove(otherShape);
    EXPECT_EQ(temporaries(), std::vector<std::string>{});
    EXPECT_EQ(complete(), std::size_t(shapes));
    // ... and it redid only what was missing
    EXPECT_NE(again.out.find(std::to_string(shapes - afterKill) + " done, " +
                             std::to_string(afterKill) + " skipped"),
              std::string::npos) << again.out;
}
