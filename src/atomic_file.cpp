#include "cloudsdf/atomic_file.h"

#include "cloudsdf/error.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace cloudsdf {

namespace {
std::atomic<unsigned> gCounter{0};
}

namespace {
/// The target's directory, after checking that a file can be put there.
fs::path checkTarget(const std::string& target) {
    if (target.empty()) throw IoError("output path is empty");
    fs::path p(target);
    fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        throw IoError(target + ": directory " + dir.string() + " does not exist");
    if (fs::is_directory(p, ec)) throw IoError(target + ": is a directory");
    if (access(dir.c_str(), W_OK) != 0)
        throw IoError(target + ": directory " + dir.string() + " is not writable");
    return dir;
}
}  // namespace

void checkOutputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
    std::vector<std::pair<dev_t, ino_t>> taken;  // inputs, then outputs that exist
    std::vector<std::string> takenNames;
    for (const std::string& in : inputs) {
        struct stat st {};
        if (!in.empty() && ::stat(in.c_str(), &st) == 0) {
            taken.emplace_back(st.st_dev, st.st_ino);
            takenNames.push_back(in);
        }
    }
    const size_t inputCount = taken.size();
    std::vector<fs::path> named;
    for (const std::string& out : outputs) {
        if (out.empty()) continue;
        checkTarget(out);
        struct stat st {};
        if (::stat(out.c_str(), &st) == 0) {
            for (size_t k = 0; k < taken.size(); ++k)
                if (taken[k].first == st.st_dev && taken[k].second == st.st_ino)
                    throw IoError(out + ": is " + (k < inputCount ? "the input " : "also the output ") +
                                  takenNames[k] + "; refusing to overwrite it");
            taken.emplace_back(st.st_dev, st.st_ino);
            takenNames.push_back(out);
        }
        std::error_code ec;
        const fs::path canonical = fs::weakly_canonical(fs::path(out), ec);
        for (const fs::path& other : named)
            if (!ec && other == canonical) throw IoError(out + ": named as two outputs");
        if (!ec) named.push_back(canonical);
    }
}

AtomicFile::AtomicFile(std::string target) : target_(std::move(target)) {
    const fs::path p(target_);
    const fs::path dir = checkTarget(target_);
    // Keep the extension last: some writers (OpenMesh) choose the format by it.
    temp_ = (dir / ("." + p.stem().string() + ".tmp" + std::to_string(getpid()) + "_" +
                    std::to_string(gCounter++) + p.extension().string())).string();
}

AtomicFile::~AtomicFile() {
    if (!committed_) {
        std::error_code ec;
        fs::remove(temp_, ec);
    }
}

void AtomicFile::commit() {
    if (!fs::exists(temp_)) throw IoError(target_ + ": nothing was written");
    if (std::rename(temp_.c_str(), target_.c_str()) != 0)
        throw IoError(target_ + ": cannot rename into place: " + std::strerror(errno));
    committed_ = true;
}

void makeDirectories(const std::string& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw IoError(dir + ": cannot create directory: " + ec.message());
}

}  // namespace cloudsdf
