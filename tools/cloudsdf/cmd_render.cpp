// cloudsdf render: a shaded depth picture of a volume's zero level set
// (.vdb) or of a point cloud (anything else), as PNG (the paper's Fig. 1).
#include "command.h"
#include "progress.h"

#include <cloudsdf/atomic_file.h>
#include <cloudsdf/error.h>
#include <cloudsdf/render.h>

#include <cstdio>
#include <memory>

namespace cloudsdf::cli {
namespace {

struct RenderOptions {
    std::string input, output;
    std::vector<double> view{30, 20};
    int size = 512;
    int width = 0, height = 0;
    RenderSettings settings;
    bool quiet = false;
};

int runRender(const RenderOptions& o) {
    if (o.view.size() != 2) throw ValueError("--view takes azimuth,elevation in degrees");
    RenderSettings s = o.settings;
    s.azimuth = o.view[0];
    s.elevation = o.view[1];
    s.width = o.width > 0 ? o.width : o.size;
    s.height = o.height > 0 ? o.height : o.size;
    checkOutputs({o.input}, {o.output});  // before any work
    Progress progress(o.quiet);
    progress.phase("Rendering " + o.input);
    const Image image = namingInput(o.input, [&] { return renderFile(o.input, o.output, s, &progress); });
    progress.done(std::to_string(image.width) + "x" + std::to_string(image.height) + " -> " + o.output);
    return 0;
}

std::function<int()> setupRender(CLI::App& app) {
    auto o = std::make_shared<RenderOptions>();
    app.add_option("input", o->input, "volume (.vdb) or point cloud (.ply .pcd .xyz ...)")
        ->required()->check(CLI::ExistingFile);
    app.add_option("-o,--output", o->output, "output picture (.png)")->required();
    app.add_option("--view", o->view, "azimuth,elevation in degrees (azimuth about +z, from +x)")
        ->delimiter(',')->expected(2)->capture_default_str();
    app.add_option("--size", o->size, "picture width and height in pixels")
        ->capture_default_str()->check(CLI::Range(16, 8192));
    app.add_option("--width", o->width, "picture width (overrides --size)")->check(CLI::Range(16, 8192));
    app.add_option("--height", o->height, "picture height (overrides --size)")->check(CLI::Range(16, 8192));
    app.add_option("--fov", o->settings.fieldOfView, "vertical field of view, degrees")
        ->capture_default_str()->check(CLI::Range(5.0, 120.0));
    app.add_option("--splat", o->settings.splatRadius, "cloud splat radius in pixels (0: automatic)")
        ->capture_default_str()->check(CLI::Range(0, 64));
    app.add_flag("-q,--quiet", o->quiet, "no progress or phase reports on stderr");
    return [o] { return runRender(*o); };
}

}  // namespace

CLOUDSDF_COMMAND(90, "render", "volume or point cloud -> shaded depth picture (.png)", setupRender);

}  // namespace cloudsdf::cli
