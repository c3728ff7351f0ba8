// cloudsdf info: grid statistics and every parameter a volume was made with.
#include "command.h"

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
    const VolumeInfo& i = v.info;
    const auto bbox = v.grid->evalActiveVoxelBoundingBox();
    float minValue = 0, maxValue = 0;
    v.grid->evalMinMax(minValue, maxValue);
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["grid"] = v.grid->getName();
    j["source"] = i.source;
    j["cloudsdf_version"] = i.version;
    j["offset"] = {i.offset.x(), i.offset.y(), i.offset.z()};
    j["scale"] = i.scale;
    j["eps"] = i.eps;
    j["distance"] = i.distance;
    j["sign"] = i.sign;
    j["sign_wall"] = i.signWall;
    j["sign_enclosed_voxels"] = i.signEnclosedVoxels;
    j["sign_wall_voxels_changed"] = i.signWallVoxelsChanged;
    j["views"] = i.views;
    j["view_radius"] = i.viewRadius;
    j["gamma_sign"] = i.gammaSign;
    j["gamma_surface"] = i.gammaSurface;
    j["hpr_radius_sign"] = i.hprRadiusSign;
    j["hpr_radius_surface"] = i.hprRadiusSurface;
    j["resolution"] = i.resolution;
    j["voxel_size"] = i.voxelSize;
    j["band"] = i.band;
    j["filtered"] = i.filtered;
    j["filter_neighbors"] = i.filterNeighbors;
    j["filter_stddev"] = i.filterStddev;
    j["normalized"] = i.normalized;
    j["points_in"] = i.pointsIn;
    j["points_filtered"] = i.pointsFiltered;
    j["surface_points"] = i.surfacePoints;
    j["surface_points_stored"] = v.surfacePoints.size();
    j["cloud_points_stored"] = v.cloudPoints.size();  // what area's points estimator counts
    j["active_voxels"] = v.grid->activeVoxelCount();
    j["leaf_nodes"] = v.grid->tree().leafCount();
    j["memory_bytes"] = v.grid->memUsage();
    j["active_bbox_index"] = {{bbox.min().x(), bbox.min().y(), bbox.min().z()},
                              {bbox.max().x(), bbox.max().y(), bbox.max().z()}};
    j["value_range"] = {minValue, maxValue};
    if (o.json) {
        std::cout << j.dump(2) << "\n";
        return 0;
    }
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
