// .npz writing: numpy (an independent reader) loads what we write, with the
// right keys, dtypes, shapes and values; bytes are deterministic; failures
// leave nothing behind.
#include "support.h"

#include <cloudsdf/error.h>
#include <cloudsdf/npz.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <thread>

using namespace cloudsdf;
using namespace cloudsdf::test;

namespace {
nlohmann::json summary(const std::string& path) {
    RunResult r = runPython("npz_summary.py", path);
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return nlohmann::json::parse(r.out);
}
}  // namespace

TEST(Npz, HeaderIsNumpyV1PaddedTo64) {
    const std::string h = npyHeader(NpyType::Float32, {500000, 4});
    EXPECT_EQ(h.size() % 64, 0u);
    EXPECT_EQ(h.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
    const std::size_t len = static_cast<unsigned char>(h[8]) | (static_cast<unsigned char>(h[9]) << 8);
    EXPECT_EQ(len + 10, h.size());
    EXPECT_EQ(h.back(), '\n');
    EXPECT_NE(h.find("{'descr': '<f4', 'fortran_order': False, 'shape': (500000, 4), }"),
              std::string::npos);
    const std::string one = npyHeader(NpyType::Float64, {3});
    EXPECT_NE(one.find("'shape': (3,), }"), std::string::npos);
    EXPECT_NE(one.find("'<f8'"), std::string::npos);
    EXPECT_EQ(one.size() % 64, 0u);
}

TEST(Npz, NumpyLoadsKeysDtypesShapesValues) {
    ScratchDir dir;
    std::vector<float> pos(5 * 4);
    for (std::size_t i = 0; i < pos.size(); ++i) pos[i] = 0.5f * static_cast<float>(i) - 3.0f;
    std::vector<float> neg;  // 0 x 4: DeepSDF files may have an empty side
    std::vector<double> offset{1.25, -2.5, 1e-9};
    std::vector<double> scale{0.125};
    const std::string path = dir.file("a.npz");
    writeNpz(path, {NpyArray::of("pos", pos, {5, 4}), NpyArray::of("neg", neg, {0, 4}),
                    NpyArray::of("offset", offset), NpyArray::of("scale", scale)});
    const auto s = summary(path);
    EXPECT_EQ(s["keys"], nlohmann::json({"neg", "offset", "pos", "scale"}));
    EXPECT_EQ(s["arrays"]["pos"]["dtype"], "float32");
    EXPECT_EQ(s["arrays"]["pos"]["shape"], nlohmann::json({5, 4}));
    EXPECT_FALSE(s["arrays"]["pos"]["fortran"].get<bool>());
    for (std::size_t i = 0; i < pos.size(); ++i)
        EXPECT_EQ(s["arrays"]["pos"]["values"][i].get<double>(), pos[i]);
    EXPECT_EQ(s["arrays"]["neg"]["shape"], nlohmann::json({0, 4}));
    EXPECT_EQ(s["arrays"]["neg"]["dtype"], "float32");
    EXPECT_EQ(s["arrays"]["offset"]["dtype"], "float64");
    EXPECT_EQ(s["arrays"]["offset"]["shape"], nlohmann::json({3}));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(s["arrays"]["offset"]["values"][i].get<double>(), offset[i]);
    EXPECT_EQ(s["arrays"]["scale"]["shape"], nlohmann::json({1}));
    // stored, as numpy's savez, with the fixed 1980-01-01 time and no extra fields
    for (const auto& [name, z] : s["zip"].items()) {
        EXPECT_EQ(z["compress_type"], 0) << name;
        EXPECT_EQ(z["date_time"], nlohmann::json({1980, 1, 1, 0, 0, 0})) << name;
        EXPECT_EQ(z["extra"], 0) << name;
    }
    // nothing else in the directory (no temporaries)
    EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"a.npz"});
}

TEST(Npz, DeflateIsLoadableToo) {
    ScratchDir dir;
    std::vector<float> v(1000 * 4, 0.25f);
    writeNpz(dir.file("d.npz"), {NpyArray::of("pos", v, {1000, 4})}, NpzCompression::Deflate);
    const auto s = summary(dir.file("d.npz"));
    EXPECT_EQ(s["arrays"]["pos"]["shape"], nlohmann::json({1000, 4}));
    EXPECT_EQ(s["arrays"]["pos"]["min"].get<double>(), 0.25);
    EXPECT_EQ(s["zip"]["pos.npy"]["compress_type"], 8);
}

TEST(Npz, SameArraysSameBytesWhateverTheClock) {
    ScratchDir dir;
    std::vector<float> v(4000);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i) * 1e-3f;
    writeNpz(dir.file("1.npz"), {NpyArray::of("pos", v, {1000, 4})});
    std::this_thread::sleep_for(std::chrono::milliseconds(2100));  // DOS times tick in 2 s
    writeNpz(dir.file("2.npz"), {NpyArray::of("pos", v, {1000, 4})});
    EXPECT_EQ(readText(dir.file("1.npz")), readText(dir.file("2.npz")));
    v[7] += 1.0f;
    writeNpz(dir.file("3.npz"), {NpyArray::of("pos", v, {1000, 4})});
    EXPECT_NE(readText(dir.file("1.npz")), readText(dir.file("3.npz")));
}

TEST(Npz, BadArgumentsAndPathsThrowAndLeaveNothing) {
    ScratchDir dir;
    std::vector<float> v(8, 1.0f);
    EXPECT_THROW(writeNpz(dir.file("x.npz"), {}), ValueError);
    EXPECT_THROW(writeNpz(dir.file("x.npz"), {NpyArray::of("a", v), NpyArray::of("a", v)}), ValueError);
    EXPECT_THROW(NpyArray::of("a", v, {3, 4}), ValueError);
    EXPECT_THROW(writeNpz(dir.file("missing/x.npz"), {NpyArray::of("a", v)}), IoError);
    EXPECT_THROW(writeNpz("/proc/x.npz", {NpyArray::of("a", v)}), IoError);
    EXPECT_TRUE(listDir(dir.path()).empty());
}

TEST(Npz, OverwritesAnExistingFileAtomically) {
    ScratchDir dir;
    writeText(dir.file("o.npz"), "not a zip");
    std::vector<float> v(8, 2.0f);
    writeNpz(dir.file("o.npz"), {NpyArray::of("a", v, {2, 4})});
    const auto s = summary(dir.file("o.npz"));
    EXPECT_EQ(s["arrays"]["a"]["shape"], nlohmann::json({2, 4}));
    EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"o.npz"});
}
