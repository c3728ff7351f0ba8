#pragma once
// Pictures of what a conversion produced (the paper's Fig. 1): a shaded depth
// picture of a volume's zero level set, ray cast with OpenVDB's
// LevelSetRayIntersector, and of a point cloud from the same view (disk
// splats with a z-buffer); RGB images and their PNG files (libpng).
//
//     RenderSettings view;                     // azimuth 30, elevation 20
//     writePng("depth.png", renderVolume(readVolume("plant.vdb"), view));
//     writePng("cloud.png", renderCloud(cloud, view));
//
// Views: the camera looks at `centre` from azimuth (degrees about +z, from
// +x towards +y) and elevation (degrees above the xy plane), z up, with a
// perspective of `fieldOfView` degrees, far enough away that the sphere of
// `radius` around `centre` fits the picture. Volumes are drawn in normalized
// units (they fill the unit sphere); clouds are framed by their own bounding
// sphere (DeepSDF's normalization), so a cloud and its volume line up.
#include "cloudsdf/cloud.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cloudsdf {

struct SdfVolume;

/// 8-bit RGB picture, rows top to bottom.
struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;  ///< 3 * width * height

    Image() = default;
    Image(int w, int h, std::uint8_t r = 0, std::uint8_t g = 0, std::uint8_t b = 0);
    void set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
        if (x < 0 || y < 0 || x >= width || y >= height) return;
        std::uint8_t* p = &rgb[3 * (std::size_t(y) * width + x)];
        p[0] = r; p[1] = g; p[2] = b;
    }
    const std::uint8_t* at(int x, int y) const { return &rgb[3 * (std::size_t(y) * width + x)]; }
};

/// Write an 8-bit RGB PNG, atomically. @throw IoError; ValueError empty image
void writePng(const std::string& path, const Image& image);

/// Read a PNG as 8-bit RGB (palette, grey, 16-bit and alpha are converted).
/// @throw IoError unreadable; InputError not a PNG
Image readPng(const std::string& path);

struct RenderSettings {
    int width = 512, height = 512;  ///< pixels {512 x 512}; 16 .. 8192
    double azimuth = 30;            ///< degrees about +z {30}
    double elevation = 20;          ///< degrees above the xy plane {20}; -89 .. 89
    double fieldOfView = 30;        ///< degrees, vertical {30}
    Vec3 centre = Vec3::Zero();     ///< point looked at (volumes) {origin}
    double radius = 1.0;            ///< sphere that must fit the picture (volumes) {1}
    /// Splat radius of a cloud point in pixels; 0 picks one from the point
    /// count and the picture size {0}
    int splatRadius = 0;
};

/// Shaded depth picture of the zero level set of a level-set grid (world
/// coordinates), lit from the camera: brightness = normal shading, fading
/// with depth. Deterministic.
/// @throw ValueError bad settings or a grid that is not a uniform level set;
///        Interrupted
Image renderLevelSet(const openvdb::FloatGrid& grid, const RenderSettings& settings,
                     openvdb::util::NullInterrupter* interrupter = nullptr);

/// renderLevelSet of the volume's "sdf" grid, in normalized units.
Image renderVolume(const SdfVolume& volume, const RenderSettings& settings,
                   openvdb::util::NullInterrupter* interrupter = nullptr);

/// Splats of the points (any units) with a z-buffer, coloured by depth.
/// The camera frames the cloud's bounding sphere: settings.centre and
/// settings.radius are replaced by the box centre and the largest distance
/// from it. @throw InputError no points; ValueError bad settings
Image renderCloud(const PointCloud& points, const RenderSettings& settings);

/// Render a file: .vdb through readVolume and renderVolume, anything else
/// through readCloud and renderCloud; write the PNG. Returns the picture.
/// @throw IoError, InputError, ValueError
Image renderFile(const std::string& input, const std::string& outputPng,
                 const RenderSettings& settings,
                 openvdb::util::NullInterrupter* interrupter = nullptr);

}  // namespace cloudsdf
