#include "cloudsdf/atomic_file.h"

#include "cloudsdf/error.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <regex>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace cloudsdf {

namespace {

std::atomic<unsigned> gCounter{0};
constexpr const char* kMarker = ".cloudsdf-tmp.";

// The temporaries of this process's live AtomicFiles.
std::mutex gLiveMutex;
std::set<std::string>& liveTemporaries() {
    static std::set<std::string> live;
    return live;
}
bool isLive(const std::string& path) {
    std::lock_guard<std::mutex> lock(gLiveMutex);
    return liveTemporaries().count(path) > 0;
}

bool allDigits(const std::string& s) {
    return !s.empty() && s.size() <= 18 &&
           std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

std::vector<std::string> splitDots(const std::string& s) {
    std::vector<std::string> parts;
    std::size_t start = 0;
    for (;;) {
        const std::size_t dot = s.find('.', start);
        parts.push_back(s.substr(start, dot - start));
        if (dot == std::string::npos) return parts;
        start = dot + 1;
    }
}

bool isLibzipSuffix(const std::string& s) {  // mkstemp's XXXXXX
    return s.size() == 6 &&
           std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isalnum(c); });
}

}  // namespace

const std::string& temporaryHost() {
    static const std::string host = [] {
        char buf[256] = {};
        if (gethostname(buf, sizeof buf - 1) != 0 || !buf[0]) return std::string("host");
        std::string h(buf);
        h = h.substr(0, h.find('.'));  // the short name
        for (char& c : h)
            if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-') c = '_';
        return h.empty() ? std::string("host") : h;
    }();
    return host;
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
    if (target_.empty()) throw IoError("output path is empty");
    if (isLive(target_)) {  // an outer AtomicFile's temporary: write it directly
        passThrough_ = true;
        temp_ = target_;
        return;
    }
    const fs::path p(target_);
    const fs::path dir = checkTarget(target_);
    // Keep the extension last: some writers (OpenMesh) choose the format by it.
    temp_ = (dir / ("." + p.stem().string() + kMarker + temporaryHost() + "." +
                    std::to_string(getpid()) + "." + std::to_string(gCounter++) +
                    p.extension().string())).string();
    std::lock_guard<std::mutex> lock(gLiveMutex);
    liveTemporaries().insert(temp_);
}

AtomicFile::~AtomicFile() {
    if (passThrough_) return;
    if (!committed_) {
        std::error_code ec;
        fs::remove(temp_, ec);
    }
    std::lock_guard<std::mutex> lock(gLiveMutex);
    liveTemporaries().erase(temp_);
}

void AtomicFile::commit() {
    if (!fs::exists(temp_)) throw IoError(target_ + ": nothing was written");
    if (passThrough_) {  // the outer AtomicFile renames
        committed_ = true;
        return;
    }
    if (std::rename(temp_.c_str(), target_.c_str()) != 0)
        throw IoError(target_ + ": cannot rename into place: " + std::strerror(errno));
    committed_ = true;
}

void makeDirectories(const std::string& dir) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) throw IoError(dir + ": cannot create directory: " + ec.message());
}

// --- stale temporaries -----------------------------------------------------------------

std::optional<TemporaryName> parseTemporaryName(const std::string& name) {
    if (name.size() < 2 || name[0] != '.') return std::nullopt;
    // .<stem>.cloudsdf-tmp.<host>.<pid>.<n>[<ext>][.XXXXXX]
    if (const std::size_t m = name.rfind(kMarker); m != std::string::npos && m >= 1) {
        const std::string stem = name.substr(1, m - 1);
        const std::vector<std::string> rest = splitDots(name.substr(m + std::strlen(kMarker)));
        // host, pid, n, then nothing, the extension, or the extension and libzip's suffix
        if (!stem.empty() && rest.size() >= 3 && rest.size() <= 5 && !rest[0].empty() &&
            allDigits(rest[1]) && allDigits(rest[2])) {
            TemporaryName t;
            t.host = rest[0];
            t.pid = std::stol(rest[1]);
            if (rest.size() == 5 && !isLibzipSuffix(rest[4])) return std::nullopt;
            if (rest.size() >= 4 && rest[3].empty()) return std::nullopt;
            t.target = stem + (rest.size() >= 4 ? "." + rest[3] : std::string());
            return t;
        }
    }
    // the old format, maybe nested: .<stem>.tmp<pid>_<n><ext>[.XXXXXX]
    static const std::regex legacy(R"(^\.(.+)\.tmp[0-9]+_[0-9]+((?:\.[^.]+)?)((?:\.[A-Za-z0-9]{6})?)$)");
    std::smatch m;
    if (!std::regex_match(name, m, legacy)) return std::nullopt;
    std::string target = m[1].str() + m[2].str();
    if (auto inner = parseTemporaryName(target); inner && inner->legacy) target = inner->target;
    TemporaryName t;
    t.target = target;
    t.legacy = true;
    return t;
}

bool isStaleTemporary(const std::string& path, const TemporaryName& name,
                      std::chrono::seconds bound) {
    struct stat st {};
    if (lstat(path.c_str(), &st) != 0) return false;  // gone already
    if (!name.legacy && name.host == temporaryHost() && name.pid > 0) {
        if (name.pid == static_cast<long>(getpid())) return !isLive(path);
        if (kill(static_cast<pid_t>(name.pid), 0) != 0 && errno == ESRCH) return true;
    }
    const auto age = std::chrono::system_clock::now() -
                     std::chrono::system_clock::from_time_t(st.st_mtime);
    return age > bound;
}

std::vector<std::string> removeStaleTemporaries(const std::string& dir,
                                                const std::set<std::string>& targets,
                                                std::chrono::seconds bound) {
    std::vector<std::string> removed;
    std::error_code ec;
    if (targets.empty() || !fs::is_directory(dir, ec)) return removed;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string file = it->path().filename().string();
        if (file.empty() || file[0] != '.') continue;
        const std::optional<TemporaryName> t = parseTemporaryName(file);
        if (!t || !targets.count(t->target)) continue;
        std::error_code regular;
        if (!it->is_regular_file(regular)) continue;
        const std::string path = it->path().string();
        if (!isStaleTemporary(path, *t, bound)) continue;
        std::error_code rm;
        if (fs::remove(path, rm)) removed.push_back(path);
    }
    return removed;
}

}  // namespace cloudsdf
