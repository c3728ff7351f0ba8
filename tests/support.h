#pragma once
// Shared helpers for the tests: a scratch directory per test, running the
// real CLI, running Debian's python3 as an independent reader, and locating
// ../shared/data (tests that need it skip cleanly when it is absent).
#include <gtest/gtest.h>

#include <string>

namespace cloudsdf::test {

/// A fresh directory removed at destruction.
class ScratchDir {
public:
    ScratchDir();
    ~ScratchDir();
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

struct RunResult {
    int exitCode = -1;
    std::string out;   // stdout
    std::string err;   // stderr
};

/// Run a shell command line; captures stdout and stderr.
RunResult run(const std::string& commandLine);

/// Run build/cloudsdf with the given argument string.
RunResult runCli(const std::string& args);

/// Run a python3 script (Debian's interpreter, which has numpy, pyopenvdb,
/// open3d) with arguments. Empty path when python3 is missing.
RunResult runPython(const std::string& script, const std::string& args = "");

/// ../shared/data/<relative>, or "" when it does not exist.
std::string sharedData(const std::string& relative);

bool fileExists(const std::string& path);
std::string readText(const std::string& path);
void writeText(const std::string& path, const std::string& text);
/// Files in a directory (names only, sorted).
std::vector<std::string> listDir(const std::string& dir);

}  // namespace cloudsdf::test

#define CLOUDSDF_REQUIRE_SHARED(VAR, REL)                                 \
    const std::string VAR = ::cloudsdf::test::sharedData(REL);            \
    if (VAR.empty()) GTEST_SKIP() << "shared data not present: " << REL
