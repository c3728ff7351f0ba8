#pragma once
// Progress on stderr while it is a terminal, through OpenVDB's interrupter
// interface (the same object drives OpenVDB's own tools), plus PCL-style
// phase reports ("Loading plant.ply [done, 120 ms : 70870 points]").
#include <openvdb/util/NullInterrupter.h>

#include <atomic>
#include <chrono>
#include <string>

namespace cloudsdf::cli {

class Progress : public openvdb::util::NullInterrupter {
public:
    /// quiet: print nothing. Otherwise, while stderr is a terminal, a live
    /// percentage and one line per finished phase; nothing when it is not
    /// (pipes and logs then hold only errors and warnings).
    explicit Progress(bool quiet);
    void start(const char* name = nullptr) override;
    void end() override;
    bool wasInterrupted(int percent = -1) override;

    /// A phase of the command: prints "name [done, N ms : detail]".
    void phase(const std::string& name);
    void done(const std::string& detail = "");

private:
    bool quiet_;
    bool tty_;
    std::string task_;
    std::atomic<int> lastPercent_{-1};  // polled from every worker thread
    std::string phase_;
    std::chrono::steady_clock::time_point phaseStart_;
};

/// Set by SIGINT, SIGTERM (what Slurm sends on scancel, time limit and
/// preemption) and SIGHUP; polled by Progress::wasInterrupted. The command
/// then stops at its next poll, its temporaries removed as the stack unwinds.
bool interruptRequested();
/// The first of those signals received, 0 if none: the exit code is 128 + it.
int interruptSignal();
void installInterruptHandler();

}  // namespace cloudsdf::cli
