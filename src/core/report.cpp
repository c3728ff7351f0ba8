#include "cloudsdf/report.h"

#include <nlohmann/json.hpp>

namespace cloudsdf {

std::string volumeReportJson(const SdfVolume& v, const std::string& file, int indent) {
    const VolumeInfo& i = v.info;
    const auto bbox = v.grid->evalActiveVoxelBoundingBox();
    float minValue = 0, maxValue = 0;
    v.grid->evalMinMax(minValue, maxValue);
    nlohmann::ordered_json j;
    j["file"] = file;
    j["grid"] = v.grid->getName();
    j["source"] = i.source;
    j["cloudsdf_version"] = i.version;
    j["offset"] = {i.offset.x(), i.offset.y(), i.offset.z()};
    j["scale"] = i.scale;
    j["eps"] = i.eps();
    j["distance"] = distanceModeName(i.settings.sdf.distance);
    j["sign"] = signModeName(i.settings.sdf.sign);
    j["sign_wall"] = i.signWall;
    j["sign_enclosed_voxels"] = i.signEnclosedVoxels;
    j["sign_wall_voxels_changed"] = i.signWallVoxelsChanged;
    j["sign_winding_voxels_changed"] = i.signWindingVoxelsChanged;
    j["views"] = i.settings.sdf.visibility.views;
    j["view_radius"] = i.settings.sdf.visibility.viewRadius;
    j["gamma_sign"] = i.settings.sdf.visibility.gammaSign;
    j["gamma_surface"] = i.settings.sdf.visibility.gammaSurface;
    j["hpr_radius_sign"] = i.hprRadiusSign;
    j["hpr_radius_surface"] = i.hprRadiusSurface;
    j["resolution"] = i.resolution();
    j["voxel_size"] = i.voxelSize();
    j["band"] = i.band();
    j["sign_hull_cell"] = i.settings.volume.signHullCell;  // voxels; 0: the exact sign hulls
    j["surface_hull_cell"] = i.settings.volume.surfaceHullCell;  // voxels; 0: the exact P_s
    j["filtered"] = i.settings.sdf.filter;
    j["filter_neighbors"] = i.settings.sdf.filterSettings.neighbors;
    j["filter_stddev"] = i.settings.sdf.filterSettings.stddevMultiplier;
    j["normalized"] = i.settings.sdf.normalize;
    const PlaneDistanceSettings& plane = i.settings.sdf.plane;
    j["plane_normal_neighbors"] = plane.normalNeighbors;
    j["plane_query_neighbors"] = plane.queryNeighbors;
    j["plane_weight_width"] = plane.weightWidth;
    j["plane_blend_start"] = plane.blendStart;
    j["plane_blend_end"] = plane.blendEnd;
    j["plane_cover"] = plane.cover;
    j["plane_adapt_to_noise"] = plane.adaptToNoise;
    j["plane_noise"] = i.planeNoise;
    j["plane_noise_kurtosis"] = i.planeNoiseKurtosis;
    j["plane_widening"] = i.planeWidening;
    j["query_margin"] = i.settings.sdf.queryMargin;
    j["margin"] = i.settings.sdf.margin;
    j["frame"] = i.frame;  // of the file: "cloud" = transform and values in cloud units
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
    return j.dump(indent);
}

namespace {

template <class T>
nlohmann::json orNull(bool known, const T& value) {
    return known ? nlohmann::json(value) : nlohmann::json(nullptr);
}

/// The parts of the surface, under the same keys in the total and in each
/// component (null for a mesh input: no thickness, no leaves).
void putSurfaceParts(nlohmann::json& j, const AreaMeasure& m, const PartMeasure& p) {
    const bool t = m.hasThickness;
    j["leaf_area"] = orNull(t, m.cloudArea(p.leafArea));
    j["thick_area"] = orNull(t, m.cloudArea(p.thickArea));
    j["thick_area_core"] = orNull(t, m.cloudArea(p.thickAreaCore));
    j["thin_area"] = orNull(t, m.cloudArea(p.thinArea));
}

nlohmann::json componentJson(const AreaMeasure& m, const PartMeasure& p) {
    const bool t = m.hasThickness;
    nlohmann::json c;
    c["area"] = m.cloudArea(p.area);
    c["volume"] = m.cloudVolume(p.volume);
    putSurfaceParts(c, m, p);
    c["area_normalized"] = orNull(t, p.area);
    c["volume_normalized"] = orNull(t, p.volume);
    c["leaf_area_normalized"] = orNull(t, p.leafArea);
    c["triangles"] = p.triangles;
    c["bounds_min"] = {p.boundsMin[0], p.boundsMin[1], p.boundsMin[2]};
    c["bounds_max"] = {p.boundsMax[0], p.boundsMax[1], p.boundsMax[2]};
    return c;
}

}  // namespace

std::string areaReportJson(const AreaMeasure& m, const MeasureSettings& settings, const std::string& input,
                           bool volumeInput, int maxComponents, int indent) {
    const bool t = m.hasThickness;
    const PartMeasure& p = m.total;
    nlohmann::json j;
    j["input"] = input;
    j["input_type"] = volumeInput ? "volume" : "mesh";
    j["units"] = volumeInput ? "cloud" : "mesh";
    j["total_area"] = m.cloudArea(p.area);
    j["volume"] = m.cloudVolume(p.volume);
    putSurfaceParts(j, m, p);
    j["leaf_area_medial"] = orNull(t && m.hasMedial, m.cloudArea(p.leafAreaMedial));
    j["leaf_area_steiner"] = orNull(t, m.cloudArea(p.leafAreaSteiner));
    j["leaf_area_points"] = orNull(t && m.leafMethod == LeafAreaMethod::Points, m.cloudArea(p.leafAreaPoints));
    j["total_area_normalized"] = orNull(t, p.area);
    j["volume_normalized"] = orNull(t, p.volume);
    j["leaf_area_normalized"] = orNull(t, p.leafArea);
    j["thick_area_normalized"] = orNull(t, p.thickArea);
    j["eps"] = orNull(t, m.eps);
    j["sheet_spread_normalized"] = orNull(t && m.hasMedial, m.sheetSpread);
    j["eps_cloud"] = orNull(t, m.cloudLength(m.eps));
    j["scale"] = m.scale;
    j["method"] = settings.method == MeasureMethod::Mesh ? "mesh" : "levelset";
    j["leaf_method"] = orNull(t, leafAreaMethodName(m.leafMethod));
    j["points_counted"] = orNull(t && m.pointsCounted > 0, m.pointsCounted);
    j["points_interior"] = orNull(t && m.pointsCounted > 0, m.pointsInterior);
    j["points_density_normalized"] = orNull(t && m.pointsCounted > 0, m.pointDensity);
    j["points_noise_normalized"] = orNull(t && m.pointsCounted > 0, m.pointNoise);
    j["leaf_area_sampling_error"] = orNull(t && m.pointsSamplingError() > 0, m.pointsSamplingError());
    j["thick_depth"] = settings.thickDepth;
    j["triangles"] = p.triangles;
    j["seconds"] = m.seconds;
    j["component_count"] = m.components.size();
    j["components"] = nlohmann::json::array();
    for (std::size_t i = 0; i < m.components.size() && int(i) < maxComponents; ++i)
        j["components"].push_back(componentJson(m, m.components[i]));
    return j.dump(indent);
}

}  // namespace cloudsdf
