#include "cloudsdf/atomic_file.h"

#include "cloudsdf/error.h"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <unistd.h>

namespace fs = std::filesystem;

namespace cloudsdf {

namespace {
std::atomic<unsigned> gCounter{0};
}

AtomicFile::AtomicFile(std::string target) : target_(std::move(target)) {
    if (target_.empty()) throw IoError("output path is empty");
    fs::path p(target_);
    fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        throw IoError(target_ + ": directory " + dir.string() + " does not exist");
    if (fs::is_directory(p, ec)) throw IoError(target_ + ": is a directory");
    if (access(dir.c_str(), W_OK) != 0)
        throw IoError(target_ + ": directory " + dir.string() + " is not writable");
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
