#pragma once
// Options shared by several subcommands, bound once: the cloud-to-volume
// settings (convert, preprocess; eval takes the visibility part), and the
// thread limit. The defaults shown in --help are those of
// include/cloudsdf/settings.h.
#include <cloudsdf/settings.h>

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <memory>
#include <string>

namespace cloudsdf::cli {

/// The cloud-SDF options as typed: modes by name, switches as "--no-" flags.
struct ConvertOptions {
    ConvertSettings settings;
    std::string distance = distanceModeName(SdfSettings{}.distance);
    std::string sign = signModeName(SdfSettings{}.sign);
    bool noFilter = false, noNormalize = false, noNoiseAdapt = false;

    /// The settings they name. @throw ValueError an unknown mode
    ConvertSettings resolved() const;
};

/// --views, --gamma-sign, --gamma-surface
void bindVisibility(CLI::App& app, VisibilitySettings& settings);
/// Every option of a conversion: --resolution, --eps, --band, --distance,
/// --sign, the visibility ones, --filter-neighbors, --filter-stddev,
/// --no-filter, --no-normalize, --no-noise-adapt.
void bindConvert(CLI::App& app, ConvertOptions& options);

/// --threads: at most `threads` TBB workers (0: every core).
void bindThreads(CLI::App& app, int& threads, const std::string& help = "worker threads (0: all cores)");
/// The limit --threads asked for, held for the command's lifetime (null: none).
std::unique_ptr<tbb::global_control> limitThreads(int threads);

}  // namespace cloudsdf::cli
