// cloudsdf area: surface area, enclosed volume and one-sided leaf area of a
// volume's eps-model (or area and volume of a closed mesh), per connected
// component, in cloud and normalized units. Method: docs/area.md.
#include "command.h"
#include "progress.h"

#include <cloudsdf/error.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/report.h>
#include <cloudsdf/volume.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

namespace cloudsdf::cli {
namespace {

struct AreaOptions {
    std::string input;
    MeasureSettings settings;
    bool json = false, quiet = false;
    int maxComponents = 100;
};

bool isVolumePath(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".vdb";
}

int runArea(const AreaOptions& o) {
    Progress progress(o.quiet);
    AreaMeasure m;
    const bool volumeInput = isVolumePath(o.input);
    if (volumeInput) {
        progress.phase("Loading " + o.input);
        const SdfVolume volume = readVolume(o.input, true);
        progress.done(std::to_string(volume.grid->activeVoxelCount()) + " band voxels");
        progress.phase("Measuring");
        m = measureVolume(volume, o.settings, &progress);
    } else {
        progress.phase("Loading " + o.input);
        const TriangleMesh mesh = readMesh(o.input);
        progress.done(std::to_string(mesh.vertices.size()) + " vertices, " +
                      std::to_string(mesh.triangles.size()) + " triangles");
        progress.phase("Measuring");
        m = measureMesh(mesh);
    }
    progress.done(std::to_string(m.components.size()) + " components");

    const bool t = m.hasThickness;
    const PartMeasure& p = m.total;
    if (o.json) {  // the library builds the report (the Python module's Volume.area() too)
        std::printf("%s\n", areaReportJson(m, o.settings, o.input, volumeInput, o.maxComponents).c_str());
        return 0;
    }
    const char* u = volumeInput ? "cloud units" : "mesh units";
    std::printf("%s (%s)\n", o.input.c_str(), u);
    std::printf("  total area      %.6g\n", m.cloudArea(p.area));
    std::printf("  volume          %.6g\n", m.cloudVolume(p.volume));
    if (t) {
        if (m.pointsSamplingError() > 0)
            std::printf("  leaf area       %.6g   (one-sided, thin parts, %s; sampling error +-%.1f%%)\n",
                        m.cloudArea(p.leafArea), leafAreaMethodName(m.leafMethod), 100 * m.pointsSamplingError());
        else
            std::printf("  leaf area       %.6g   (one-sided, thin parts, %s)\n", m.cloudArea(p.leafArea),
                        leafAreaMethodName(m.leafMethod));
        std::printf("  thick area      %.6g   (surface of parts thicker than %.3g eps)\n",
                    m.cloudArea(p.thickArea), o.settings.thickDepth);
        std::printf("  thick, deflated %.6g   (the same surface moved back by eps: the scanned one)\n",
                    m.cloudArea(p.thickAreaCore));
        std::printf("  normalized      area %.6g, leaf area %.6g, eps %.4g, scale %.6g\n", p.area,
                    p.leafArea, m.eps, m.scale);
    }
    std::printf("  components      %zu\n", m.components.size());
    for (std::size_t i = 0; i < m.components.size() && i < 10; ++i) {
        const PartMeasure& c = m.components[i];
        if (t)
            std::printf("    %2zu  area %.6g  volume %.6g  leaf %.6g  thick %.6g\n", i,
                        m.cloudArea(c.area), m.cloudVolume(c.volume), m.cloudArea(c.leafArea),
                        m.cloudArea(c.thickArea));
        else
            std::printf("    %2zu  area %.6g  volume %.6g\n", i, m.cloudArea(c.area),
                        m.cloudVolume(c.volume));
    }
    if (m.components.size() > 10) std::printf("    ... (--json lists them all)\n");
    return 0;
}

std::function<int()> setupArea(CLI::App& app) {
    auto o = std::make_shared<AreaOptions>();
    app.add_option("input", o->input, "volume (.vdb) or closed mesh (.ply .obj .off .stl)")->required();
    app.add_flag("--json", o->json, "print JSON (keys: total_area, volume, leaf_area, thick_area, ...)");
    const std::map<std::string, MeasureMethod> methods{{"mesh", MeasureMethod::Mesh},
                                                        {"levelset", MeasureMethod::LevelSet}};
    app.add_option("--method", o->settings.method, "total area and volume from the mesh or OpenVDB's LevelSetMeasure")
        ->transform(CLI::CheckedTransformer(methods, CLI::ignore_case))
        ->default_str("mesh");
    const std::map<std::string, LeafAreaMethod> leafMethods{{"points", LeafAreaMethod::Points},
                                                             {"medial", LeafAreaMethod::Medial},
                                                             {"steiner", LeafAreaMethod::Steiner}};
    app.add_option("--leaf-method", o->settings.leafMethod,
                   "leaf area: points (the cloud's thin points times their area per point; a volume "
                   "from an older version falls back to medial), medial (the thin surface projected "
                   "onto the sheet: 2-3x faster, noise widens it) or steiner (V/eps - S/2); docs/area.md")
        ->transform(CLI::CheckedTransformer(leafMethods, CLI::ignore_case))
        ->default_str("points");
    app.add_flag("--compare", o->settings.compareEstimators,
                 "also the medial estimate (leaf_area_medial, sheet_spread_normalized; null without it) "
                 "beside the points one: ~8% slower");
    app.add_option("--point-radius", o->settings.pointRadius,
                   "points leaf area: radius of the density disks, in eps (at least: a sparse cloud gets "
                   "wider ones)")
        ->capture_default_str()->check(CLI::Range(0.05, 10.0));

    app.add_option("--thick-depth", o->settings.thickDepth,
                   "thick where f along the inward normal drops below -(1 + this) * eps")
        ->capture_default_str()->check(CLI::Range(0.01, 100.0));
    app.add_option("--adaptivity", o->settings.adaptivity, "adaptivity of the measured mesh (0 .. 1)")
        ->capture_default_str()->check(CLI::Range(0.0, 1.0));
    app.add_option("--max-components", o->maxComponents, "components listed in the JSON")
        ->capture_default_str()->check(CLI::Range(0, 1000000));
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runArea(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(60, "area", "volume or mesh -> area, volume, one-sided leaf area (docs/area.md)", setupArea);

}  // namespace cloudsdf::cli
