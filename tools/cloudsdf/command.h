#pragma once
// Subcommand registry: each tools/cloudsdf/cmd_*.cpp defines one subcommand
// (an options struct, a setup that binds them, a run) and registers it with
// CLOUDSDF_COMMAND, so main.cpp never changes when a subcommand is added.
#include <cloudsdf/error.h>

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace cloudsdf::cli {

struct Command {
    int order;                                 // position in --help
    std::string name;
    std::string description;
    // Bind options on `app`; return the action to run after parsing.
    std::function<std::function<int()>(CLI::App& app)> setup;
};

std::vector<Command>& commands();

struct Registrar {
    explicit Registrar(Command c) { commands().push_back(std::move(c)); }
};

/// f(), its error lines naming `input` once: a message that does not start
/// with the input's name gets it in front; Interrupted passes unchanged.
template <class F>
auto namingInput(const std::string& input, F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const Interrupted&) {
        throw;
    } catch (const Error& e) {
        const std::string message = e.what();
        if (message.rfind(input, 0) == 0) throw;
        throw Error(input + ": " + message);
    }
}

}  // namespace cloudsdf::cli

#define CLOUDSDF_COMMAND(ORDER, NAME, DESCRIPTION, SETUP)                  \
    static ::cloudsdf::cli::Registrar cloudsdf_command_registrar_##ORDER( \
        ::cloudsdf::cli::Command{ORDER, NAME, DESCRIPTION, SETUP})
