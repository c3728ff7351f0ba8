#include "progress.h"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <unistd.h>

namespace cloudsdf::cli {

namespace {
std::atomic<bool> gInterrupted{false};
std::atomic<int> gSignal{0};
std::mutex gPrintMutex;
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler needs lock-free atomics");
extern "C" void onInterrupt(int sig) {
    int none = 0;
    gSignal.compare_exchange_strong(none, sig);  // the first signal names the exit code
    gInterrupted = true;
}
}  // namespace

bool interruptRequested() { return gInterrupted.load(); }
int interruptSignal() { return gSignal.load(); }

void installInterruptHandler() {
    struct sigaction action {};
    action.sa_handler = onInterrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;  // reads and writes go on; the work stops at its next poll
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &action, nullptr);
}

Progress::Progress(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {}

void Progress::start(const char* name) {
    task_ = name ? name : "";
    lastPercent_ = -1;
}

void Progress::end() {
    if (!quiet_ && tty_ && lastPercent_ >= 0) {
        std::lock_guard<std::mutex> lock(gPrintMutex);
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
    }
    lastPercent_ = -1;
}

bool Progress::wasInterrupted(int percent) {
    // Threads poll out of order: within a phase the line only moves forward.
    if (!quiet_ && tty_ && percent > lastPercent_) {
        std::lock_guard<std::mutex> lock(gPrintMutex);
        if (percent > lastPercent_) {
            lastPercent_ = percent;
            std::fprintf(stderr, "\r\033[K%s %3d%%", task_.c_str(), percent);
            std::fflush(stderr);
        }
    }
    return gInterrupted.load();
}

void Progress::phase(const std::string& name) {
    phase_ = name;
    phaseStart_ = std::chrono::steady_clock::now();
    if (!quiet_ && tty_) {
        std::lock_guard<std::mutex> lock(gPrintMutex);
        std::fprintf(stderr, "%s ...", name.c_str());
        std::fflush(stderr);
    }
}

void Progress::done(const std::string& detail) {
    if (quiet_ || !tty_) return;  // scripts reading stderr see only errors
    const auto ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - phaseStart_).count();
    std::lock_guard<std::mutex> lock(gPrintMutex);
    if (tty_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "%s [done, %.0f ms%s%s]\n", phase_.c_str(), ms,
                 detail.empty() ? "" : " : ", detail.c_str());
}

}  // namespace cloudsdf::cli
