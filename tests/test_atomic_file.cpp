// AtomicFile: temporaries that never nest, carry their writer in their name,
// and are removed by a later run only when that writer is gone.
#include "support.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/io.h>
#include <cloudsdf/npz.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <sys/wait.h>
#include <unistd.h>

using namespace cloudsdf;
using namespace cloudsdf::test;
namespace fs = std::filesystem;

namespace {

/// The pid of a process that has exited (and was reaped).
long deadPid() {
    const pid_t child = fork();
    if (child == 0) _exit(0);
    int status = 0;
    waitpid(child, &status, 0);
    return child;
}

/// A child that sleeps until killed; its pid is alive meanwhile.
struct LiveChild {
    pid_t pid = fork();
    LiveChild() {
        if (pid == 0) {
            pause();
            _exit(0);
        }
    }
    ~LiveChild() {
        kill(pid, SIGKILL);
        int status = 0;
        waitpid(pid, &status, 0);
    }
};

std::string temporary(const std::string& stem, const std::string& host, long pid, int n,
                      const std::string& ext) {
    return "." + stem + ".cloudsdf-tmp." + host + "." + std::to_string(pid) + "." +
           std::to_string(n) + ext;
}

void age(const std::string& path, std::chrono::hours hours) {
    fs::last_write_time(path, fs::file_time_type::clock::now() - hours);
}

}  // namespace

TEST(AtomicFile, TemporariesNeverNest) {
    ScratchDir dir;
    // writeNpz and writeCloudPly are atomic on their own; called on another
    // AtomicFile's temporary they write straight to it (issue 15 found
    // "..p10a.tmp21918_1.tmp21918_4.npz.xr4hd6" after a kill)
    AtomicFile npz(dir.file("p10a.npz"));
    AtomicFile ply(dir.file("p10a.ply"));
    {
        AtomicFile inner(npz.tempPath());
        EXPECT_EQ(inner.tempPath(), npz.tempPath());  // no temporary of a temporary
        writeText(inner.tempPath(), "x");
        inner.commit();
        EXPECT_TRUE(fileExists(npz.tempPath()));
    }
    EXPECT_TRUE(fileExists(npz.tempPath()));  // the outer one still owns it
    const std::vector<float> values{1, 2, 3, 4};
    writeNpz(npz.tempPath(), {NpyArray::of("pos", values, {1, 4})});
    writeCloudPly(ply.tempPath(), PointCloud{Vec3(1, 2, 3)});
    std::vector<std::string> files = listDir(dir.path());
    ASSERT_EQ(files.size(), 2u);
    for (const std::string& f : files) {
        const auto t = parseTemporaryName(f);
        ASSERT_TRUE(t) << f;
        EXPECT_FALSE(t->legacy);
        EXPECT_EQ(t->host, temporaryHost());
        EXPECT_EQ(t->pid, static_cast<long>(getpid()));
        EXPECT_TRUE(t->target == "p10a.npz" || t->target == "p10a.ply") << f;
    }
    npz.commit();
    ply.commit();
    EXPECT_EQ(listDir(dir.path()), (std::vector<std::string>{"p10a.npz", "p10a.ply"}));
    EXPECT_EQ(readCloud(dir.file("p10a.ply")).size(), 1u);
}

TEST(AtomicFile, UncommittedTemporaryIsRemoved) {
    ScratchDir dir;
    {
        AtomicFile out(dir.file("a.npz"));
        writeText(out.tempPath(), "x");
        EXPECT_EQ(listDir(dir.path()).size(), 1u);
    }
    EXPECT_TRUE(listDir(dir.path()).empty());
}

TEST(AtomicFile, ParsesOnlyOurTemporaries) {
    auto t = parseTemporaryName(".p10a.cloudsdf-tmp.node-7.21918.4.npz");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->target, "p10a.npz");
    EXPECT_EQ(t->host, "node-7");
    EXPECT_EQ(t->pid, 21918);
    // libzip's own temporary on top, a dotted instance name, no extension
    t = parseTemporaryName(".p10.a.cloudsdf-tmp.n1.5.0.npz.xr4hd6");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->target, "p10.a.npz");
    t = parseTemporaryName(".README.cloudsdf-tmp.n1.5.0");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->target, "README");
    t = parseTemporaryName("..datasources.cloudsdf-tmp.n1.5.0.json");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->target, ".datasources.json");
    // the old format, nested, as issue 15 found it
    t = parseTemporaryName("..p10a.tmp21918_1.tmp21918_4.npz.xr4hd6");
    ASSERT_TRUE(t);
    EXPECT_TRUE(t->legacy);
    EXPECT_EQ(t->target, "p10a.npz");
    t = parseTemporaryName(".p10a.tmp21918_1.ply");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->target, "p10a.ply");
    for (const char* other : {"p10a.npz", ".datasources.json", ".hidden", ".", "..",
                              ".p.cloudsdf-tmp.h.x.1.npz", ".p.cloudsdf-tmp.h.1.npz",
                              ".p.cloudsdf-tmp.h.1.2.npz.toolong7", ".p.tmpx_1.npz", "p.tmp1_2.npz"})
        EXPECT_FALSE(parseTemporaryName(other)) << other;
}

TEST(AtomicFile, RemovesOnlyStaleTemporariesOfTheNamedTargets) {
    ScratchDir dir;
    const std::string host = temporaryHost();
    const long dead = deadPid();
    LiveChild live;
    ASSERT_GT(live.pid, 0);
    const std::chrono::seconds bound = std::chrono::hours(6);

    AtomicFile mine(dir.file("mine.npz"));  // this process's live temporary
    writeText(mine.tempPath(), "x");
    const std::string mineName = fs::path(mine.tempPath()).filename().string();
    struct Case {
        std::string name;
        bool removed;
    };
    const std::vector<Case> cases{
        {temporary("a", host, dead, 0, ".npz"), true},                 // writer gone
        {temporary("a", host, dead, 1, ".npz") + ".xr4hd6", true},     // libzip's, writer gone
        {temporary("b", host, getpid(), 99, ".ply"), true},            // this pid, not a live one
        {temporary("a", host, live.pid, 2, ".npz"), false},            // another live task's
        {temporary("a", "otherhost", dead, 3, ".npz"), false},         // other host, fresh
        {"..a.tmp123_1.tmp123_2.npz.abc123", false},                   // old format, fresh
        {temporary("c", host, dead, 4, ".npz"), false},                // not a named target
        {"a.npz", false},
        {".a.npz", false},
    };
    for (const Case& c : cases) writeText(dir.file(c.name), "x");
    const std::vector<std::string> removed =
        removeStaleTemporaries(dir.path(), {"a.npz", "b.ply", "mine.npz"}, bound);
    for (const Case& c : cases)
        EXPECT_EQ(fileExists(dir.file(c.name)), !c.removed) << c.name;
    EXPECT_EQ(removed.size(), 3u);
    EXPECT_TRUE(fileExists(mine.tempPath())) << mineName;

    // older than the bound: the other host's, the old format's, and even a
    // live pid's (a reused pid cannot be told apart)
    age(dir.file(temporary("a", "otherhost", dead, 3, ".npz")), std::chrono::hours(7));
    age(dir.file("..a.tmp123_1.tmp123_2.npz.abc123"), std::chrono::hours(7));
    age(dir.file(temporary("a", host, live.pid, 2, ".npz")), std::chrono::hours(7));
    EXPECT_EQ(removeStaleTemporaries(dir.path(), {"a.npz"}, bound).size(), 3u);
    std::vector<std::string> left{temporary("c", host, dead, 4, ".npz"), ".a.npz", mineName, "a.npz"};
    std::sort(left.begin(), left.end());
    EXPECT_EQ(listDir(dir.path()), left);
    EXPECT_TRUE(removeStaleTemporaries(dir.file("absent"), {"a.npz"}, bound).empty());
}
