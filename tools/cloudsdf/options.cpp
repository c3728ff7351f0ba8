#include "options.h"

namespace cloudsdf::cli {

ConvertSettings ConvertOptions::resolved() const {
    ConvertSettings s = settings;
    s.sdf.filter = !noFilter;
    s.sdf.normalize = !noNormalize;
    s.sdf.plane.adaptToNoise = !noNoiseAdapt;
    s.sdf.distance = parseDistanceMode(distance);
    s.sdf.sign = parseSignMode(sign);
    return s;
}

void bindVisibility(CLI::App& app, VisibilitySettings& v) {
    app.add_option("--views", v.views, "viewpoints on a sphere of radius 2")
        ->capture_default_str()->check(CLI::Range(1, 10000));
    app.add_option("--gamma-sign", v.gammaSign,
                   "sign-test HPR radius R = 10^gamma * farthest query from the view")
        ->capture_default_str()->check(CLI::Range(0.0, 6.0));
    app.add_option("--gamma-surface", v.gammaSurface,
                   "surface-selection HPR radius R = 10^gamma * farthest point from the view")
        ->capture_default_str()->check(CLI::Range(0.0, 6.0));
}

void bindConvert(CLI::App& app, ConvertOptions& o) {
    ConvertSettings& s = o.settings;
    app.add_option("--resolution", s.volume.resolution, "voxels across [-1,1] (voxel = 2/N)")
        ->capture_default_str()->check(CLI::Range(8, 4096));
    app.add_option("--eps", s.sdf.eps, "eps of f = vis*dist - eps, normalized units")
        ->capture_default_str()->check(CLI::Range(0.0, 0.5));
    bindVisibility(app, s.sdf.visibility);
    app.add_option("--distance", o.distance,
                   "dist(x): point (eq. 3 of the paper) or plane (local tangent planes near the cloud)")
        ->capture_default_str()->check(CLI::IsMember({"point", "plane"}));
    app.add_option("--sign", o.sign,
                   "vis(x): hpr (eq. 2 of the paper) or solid (hpr, then enclosed regions and the "
                   "side under the surface of closed parts made inside)")
        ->capture_default_str()->check(CLI::IsMember({"hpr", "solid"}));
    app.add_option("--band", s.volume.band,
                   "half-width of the active band, normalized units (0: 0.1 + eps + 2 voxels)")
        ->capture_default_str()->check(CLI::Range(0.0, 2.0));
    app.add_option("--sign-hull-cell", s.volume.signHullCell,
                   "voxels: each view's sign hull takes one point per cube of this side, the grid's "
                   "detail instead of every point of a dense cloud (0: every point, the exact eq. 2; "
                   "-1: 4 with --sign solid, 0 with hpr)")
        ->capture_default_str()->check(CLI::Range(-1.0, 16.0));
    app.add_option("--surface-hull-cell", s.volume.surfaceHullCell,
                   "voxels: each view's surface hull takes one point per cube of this side, and a "
                   "cube whose point is seen gives all its points to the distance; taken only where "
                   "the first two views agree with every point's hulls, or nearly and the cloud measures "
                   "no noise, as on a dense mesh sample (0: every point, the paper's P_s; -1: 2 with "
                   "--sign solid, 0 with hpr)")
        ->capture_default_str()->check(CLI::Range(-1.0, 16.0));
    app.add_option("--filter-neighbors", s.sdf.filterSettings.neighbors,
                   "statistical outlier removal: neighbours averaged")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    app.add_option("--filter-stddev", s.sdf.filterSettings.stddevMultiplier,
                   "statistical outlier removal: threshold in standard deviations")
        ->capture_default_str()->check(CLI::PositiveNumber);
    app.add_flag("--no-filter", o.noFilter, "skip statistical outlier removal");
    app.add_flag("--no-noise-adapt", o.noNoiseAdapt,
                 "plane dist(x): keep the fit and blend widths however noisy the cloud measures "
                 "(default: widened up to twice for noise; `info` shows plane_noise)");
    app.add_option("--margin", s.sdf.margin,
                   "normalization margin: the cloud fills radius 1/margin (DeepSDF's preprocessing: 1.03)")
        ->capture_default_str()->check(CLI::Range(1.0, 2.0));
    app.add_flag("--no-normalize", o.noNormalize,
                 "take coordinates as already normalized (inside the unit sphere)");
}

void bindThreads(CLI::App& app, int& threads, const std::string& help) {
    app.add_option("--threads", threads, help)->capture_default_str()->check(CLI::Range(0, 4096));
}

std::unique_ptr<tbb::global_control> limitThreads(int threads) {
    if (threads <= 0) return nullptr;
    return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
}

}  // namespace cloudsdf::cli
