// cloudsdf: point clouds to signed distance volumes. main only wires the
// subcommands together (each lives in its own cmd_*.cpp) and turns every
// exception into one line on stderr and a nonzero exit.
#include "command.h"
#include "heap.h"
#include "progress.h"

#include <cloudsdf/error.h>

#include <openvdb/openvdb.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>
#include <unistd.h>

namespace cloudsdf::cli {
std::vector<Command>& commands() {
    static std::vector<Command> all;
    return all;
}
}  // namespace cloudsdf::cli

int main(int argc, char** argv) {
    using namespace cloudsdf::cli;
    prepareHeap();
    openvdb::initialize();
    installInterruptHandler();

    CLI::App app{"cloudsdf: signed distance volumes from point clouds, headless "
                 "(Nelson & Papanikolopoulos, IROS 2020)"};
    app.set_version_flag("--version", std::string("cloudsdf ") + CLOUDSDF_VERSION);
    app.require_subcommand(1);

    auto& all = commands();
    std::sort(all.begin(), all.end(),
              [](const Command& a, const Command& b) { return a.order < b.order; });
    std::function<int()> action;
    for (const Command& command : all) {
        CLI::App* sub = app.add_subcommand(command.name, command.description);
        auto run = command.setup(*sub);
        sub->callback([&action, run] { action = run; });
    }

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    try {
        return action ? action() : 1;
    } catch (const cloudsdf::Interrupted&) {
        // 128 + signal, as a shell reports a process killed by it (SIGINT 130, SIGTERM 143)
        const int sig = interruptSignal() > 0 ? interruptSignal() : SIGINT;
        const char* name = sig == SIGTERM ? "SIGTERM" : sig == SIGHUP ? "SIGHUP" : "SIGINT";
        std::fprintf(stderr, "%serror: interrupted by %s\n", isatty(STDERR_FILENO) ? "\n" : "", name);
        return 128 + sig;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
