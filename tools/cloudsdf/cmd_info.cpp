// cloudsdf info: grid statistics and every parameter a volume was made with.
#include "command.h"

#include <cloudsdf/report.h>
#include <cloudsdf/volume.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace cloudsdf::cli {
namespace {

struct InfoOptions {
    std::string input;
    bool json = false;
};

int runInfo(const InfoOptions& o) {
    const SdfVolume v = readVolume(o.input, true);
    // the library builds the report (the Python module's Volume.info() too)
    const std::string report = volumeReportJson(v, o.input);
    if (o.json) {
        std::cout << report << "\n";
        return 0;
    }
    const auto j = nlohmann::ordered_json::parse(report);
    for (auto it = j.begin(); it != j.end(); ++it) {
        std::string value = it.value().is_string() ? it.value().get<std::string>() : it.value().dump();
        std::printf("%-22s %s\n", it.key().c_str(), value.c_str());
    }
    return 0;
}

std::function<int()> setupInfo(CLI::App& app) {
    auto o = std::make_shared<InfoOptions>();
    app.add_option("input", o->input, "volume written by convert (.vdb)")->required();
    app.add_flag("--json", o->json, "machine-readable output");
    return [o] { return runInfo(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(20, "info", "grid statistics and the parameters a volume was made with", setupInfo);

}  // namespace cloudsdf::cli
