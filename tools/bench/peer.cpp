#include "peer.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <nlohmann/json.hpp>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace cloudsdf::bench {

namespace {

/// A whole process run to its end.
struct ProcessRun {
    double wall = 0, peakMiB = 0;
    bool ok = false;  // exited with 0
    std::string out;  // its stdout (its stderr passes through)
};

ProcessRun runProcess(const std::vector<std::string>& args) {
    ProcessRun run;
    int fd[2];
    if (pipe(fd) != 0) return run;
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid < 0) {
        close(fd[0]);
        close(fd[1]);
        return run;
    }
    if (pid == 0) {
        dup2(fd[1], STDOUT_FILENO);
        close(fd[0]);
        close(fd[1]);
        std::vector<char*> argv;
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execvp(argv[0], argv.data());  // a bare name is looked up on PATH
        std::fprintf(stderr, "cloudsdf-bench: cannot run %s: %s\n", args[0].c_str(), std::strerror(errno));
        _exit(127);
    }
    close(fd[1]);
    char buffer[4096];
    for (;;) {
        const ssize_t n = read(fd[0], buffer, sizeof buffer);
        if (n > 0) run.out.append(buffer, std::size_t(n));
        else if (n == 0 || errno != EINTR) break;
    }
    close(fd[0]);
    int status = 0;
    rusage usage{};
    while (wait4(pid, &status, 0, &usage) < 0 && errno == EINTR) {
    }
    run.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    run.peakMiB = usage.ru_maxrss / 1024.0;
    run.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    return run;
}

/// The number after "hpr_seconds" in the peer's output, or -1.
double loopSeconds(const std::string& out) {
    const std::size_t at = out.find("hpr_seconds");
    if (at == std::string::npos) return -1;
    char* end = nullptr;
    const char* begin = out.c_str() + at + std::strlen("hpr_seconds");
    const double s = std::strtod(begin, &end);
    return end == begin ? -1 : s;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t m = v.size() / 2;
    return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

std::string cloudsdfBesideThis() {
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) return "cloudsdf";
    const std::string path(self, std::size_t(n));
    const std::size_t slash = path.find_last_of('/');
    return slash == std::string::npos ? "cloudsdf" : path.substr(0, slash + 1) + "cloudsdf";
}

int benchPeer(const std::vector<PeerCloud>& clouds, const PeerSettings& settings) {
    if (!settings.json) {
        std::printf("%s against %s %s, convert's defaults, %d pairs in turn, medians\n", settings.cloudsdf.c_str(),
                    settings.python.c_str(), settings.script.c_str(), settings.pairs);
        std::printf("%-20s %9s %9s %14s %12s %15s\n", "cloud", "convert s", "peak MiB", "peer process s",
                    "peer loop s", "convert / loop");
    }
    nlohmann::json report = {{"cloudsdf", settings.cloudsdf},
                             {"peer", settings.python + " " + settings.script},
                             {"pairs", settings.pairs},
                             {"hardware_threads", std::thread::hardware_concurrency()},
                             {"clouds", nlohmann::json::array()}};
    const std::string out = "/tmp/cloudsdf-bench-peer-" + std::to_string(getpid()) + ".vdb";
    for (const PeerCloud& cloud : clouds) {
        std::vector<double> convert, peerProcess, peerLoop, ratio;
        double peakMiB = 0;
        for (int k = 0; k < settings.pairs; ++k) {
            const ProcessRun ours = runProcess({settings.cloudsdf, "convert", cloud.path, "-o", out, "-q"});
            std::remove(out.c_str());
            if (!ours.ok) {
                std::fprintf(stderr, "cloudsdf-bench: %s convert %s failed\n", settings.cloudsdf.c_str(),
                             cloud.path.c_str());
                return 1;
            }
            const ProcessRun peer = runProcess({settings.python, settings.script, cloud.path});
            const double loop = loopSeconds(peer.out);
            if (!peer.ok || !(loop > 0)) {
                std::fprintf(stderr, "cloudsdf-bench: %s %s %s failed or printed no hpr_seconds\n",
                             settings.python.c_str(), settings.script.c_str(), cloud.path.c_str());
                return 1;
            }
            convert.push_back(ours.wall);
            peakMiB = std::max(peakMiB, ours.peakMiB);
            peerProcess.push_back(peer.wall);
            peerLoop.push_back(loop);
            ratio.push_back(ours.wall / loop);
        }
        if (settings.json) {
            report["clouds"].push_back({{"cloud", cloud.label},
                                        {"path", cloud.path},
                                        {"convert_seconds", convert},
                                        {"convert_peak_mib", peakMiB},
                                        {"peer_process_seconds", peerProcess},
                                        {"peer_loop_seconds", peerLoop},
                                        {"ratio", ratio},
                                        {"convert_median", median(convert)},
                                        {"peer_loop_median", median(peerLoop)},
                                        {"ratio_median", median(ratio)}});
        } else {
            std::printf("%-20s %9.3f %9.0f %14.3f %12.3f %15.3f\n", cloud.label.c_str(), median(convert), peakMiB,
                        median(peerProcess), median(peerLoop), median(ratio));
            std::fflush(stdout);
        }
    }
    if (settings.json) std::printf("%s\n", report.dump(1).c_str());
    return 0;
}

}  // namespace cloudsdf::bench
