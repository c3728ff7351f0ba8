#include "support.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>

namespace fs = std::filesystem;

namespace cloudsdf::test {

ScratchDir::ScratchDir() {
    std::string tmpl = (fs::temp_directory_path() / "cloudsdf-test-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
}

ScratchDir::~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
}

RunResult run(const std::string& commandLine) {
    ScratchDir scratch;
    const std::string outPath = scratch.file("out"), errPath = scratch.file("err");
    const std::string full = "(" + commandLine + ") >" + outPath + " 2>" + errPath + " </dev/null";
    const int status = std::system(full.c_str());
    RunResult r;
    r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = readText(outPath);
    r.err = readText(errPath);
    return r;
}

RunResult runCli(const std::string& args) {
    return run(std::string(CLOUDSDF_CLI) + " " + args);
}

RunResult runPython(const std::string& script, const std::string& args) {
    return run(std::string(CLOUDSDF_PYTHON) + " " + std::string(CLOUDSDF_TEST_SOURCE_DIR) +
               "/python/" + script + " " + args);
}

std::string sharedData(const std::string& relative) {
    const fs::path p = fs::path(CLOUDSDF_SHARED_DATA) / relative;
    return fs::exists(p) ? p.string() : std::string();
}

bool fileExists(const std::string& path) { return fs::exists(path); }

std::string readText(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void writeText(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
}

std::vector<std::string> listDir(const std::string& dir) {
    std::vector<std::string> names;
    if (!fs::exists(dir)) return names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

}  // namespace cloudsdf::test
