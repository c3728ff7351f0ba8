// cloudsdf eval: the paper's evaluation (its Figs. 3 and 4) on a mesh: the
// cloud SDF of area-uniform samples against the mesh's true SDF, per density
// and eps. Prints a table (or JSON), writes a CSV and a plot.
#include "command.h"
#include "options.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/eval.h>

#include <cstdio>
#include <memory>

namespace cloudsdf::cli {
namespace {

struct EvalOptions {
    std::string input, csv, plot;
    std::vector<double> densities{10, 30, 100, 300, 1000, 3000};
    std::vector<double> eps{0.0, 0.02};
    std::vector<std::string> distances{"plane"};
    EvalSettings settings;
    bool json = false, quiet = false;
    int threads = 0;
};

int runEval(const EvalOptions& o) {
    const auto limit = limitThreads(o.threads);
    EvalSettings s = o.settings;
    s.densities = o.densities;
    s.eps = o.eps;
    s.distances.clear();
    for (const std::string& d : o.distances) s.distances.push_back(parseDistanceMode(d));
    checkOutputs({o.input}, {o.csv, o.plot});  // before any work
    Progress progress(o.quiet);

    progress.phase("Evaluating " + o.input);
    const EvalReport report = namingInput(o.input, [&] { return evaluateMeshFile(o.input, s, &progress); });
    progress.done(std::to_string(report.rows.size()) + " rows, " + report.topology.describe());
    for (const std::string& w : report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

    if (o.json) std::printf("%s\n", evalJson(report).c_str());
    else std::printf("%s", evalTable(report).c_str());
    std::fflush(stdout);
    if (!o.csv.empty()) {
        progress.phase("Writing " + o.csv);
        writeEvalCsv(o.csv, report);
        progress.done();
    }
    if (!o.plot.empty()) {
        progress.phase("Writing " + o.plot);
        writeEvalPlot(o.plot, report);
        progress.done();
    }
    return 0;
}

std::function<int()> setupEval(CLI::App& app) {
    auto o = std::make_shared<EvalOptions>();
    auto& s = o->settings;
    app.add_option("mesh", o->input, "mesh (.obj .off .ply .stl), normalized to the unit sphere here")
        ->required()->check(CLI::ExistingFile);
    app.add_option("--densities", o->densities, "points per unit area of the normalized mesh")
        ->delimiter(',')->capture_default_str();
    app.add_option("--eps", o->eps, "eps values of f = vis*dist - eps, normalized units")
        ->delimiter(',')->capture_default_str();
    app.add_option("--distance", o->distances, "dist(x): point (eq. 3, the paper) or plane (local planes); a list measures each")
        ->delimiter(',')->capture_default_str();
    app.add_option("--csv", o->csv, "write the rows as CSV");
    app.add_option("--plot", o->plot, "write a PNG of surface error against density");
    app.add_flag("--json", o->json, "print JSON instead of the table");
    app.add_option("--seed", s.seed, "sampling seed")->capture_default_str();
    bindVisibility(app, s.sdf.visibility);
    app.add_option("--chamfer-resolution", s.chamferResolution,
                   "voxels across [-1,1] for the cloud's zero set (0: skip the Chamfer distance)")
        ->capture_default_str();
    bindThreads(app, o->threads);
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runEval(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(80, "eval", "mesh -> accuracy of the cloud SDF against the true SDF, per density", setupEval);

}  // namespace cloudsdf::cli
