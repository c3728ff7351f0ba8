#include "cloudsdf/render.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "cloudsdf/io.h"
#include "cloudsdf/volume.h"

#include <openvdb/math/Ray.h>
#include <openvdb/tools/RayIntersector.h>
#include <png.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

namespace cloudsdf {

Image::Image(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b)
    : width(w), height(h), rgb(std::size_t(3) * std::max(0, w) * std::max(0, h)) {
    for (std::size_t i = 0; i < rgb.size(); i += 3) {
        rgb[i] = r;
        rgb[i + 1] = g;
        rgb[i + 2] = b;
    }
}

// ---------------------------------------------------------------------------
// PNG (libpng's simplified API)

void writePng(const std::string& path, const Image& image) {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != std::size_t(3) * image.width * image.height)
        throw ValueError("cannot write an empty or inconsistent image to " + path);
    AtomicFile file(path);
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    png.width = png_uint_32(image.width);
    png.height = png_uint_32(image.height);
    png.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&png, file.tempPath().c_str(), 0, image.rgb.data(),
                                 png_int_32(3 * image.width), nullptr)) {
        const std::string message = png.message;
        png_image_free(&png);
        throw IoError("cannot write " + path + ": " + message);
    }
    file.commit();
}

Image readPng(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw IoError("cannot open " + path);
    unsigned char sig[8] = {0};
    const std::size_t got = std::fread(sig, 1, 8, f);
    std::fclose(f);
    if (got != 8 || png_sig_cmp(sig, 0, 8) != 0) throw InputError(path + " is not a PNG file");
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&png, path.c_str()))
        throw InputError("cannot read " + path + ": " + png.message);
    png.format = PNG_FORMAT_RGB;
    Image image(int(png.width), int(png.height));
    if (!png_image_finish_read(&png, nullptr, image.rgb.data(), png_int_32(3 * png.width), nullptr)) {
        const std::string message = png.message;
        png_image_free(&png);
        throw InputError("cannot decode " + path + ": " + message);
    }
    return image;
}

// ---------------------------------------------------------------------------
// cameras

namespace {

struct Camera {
    Vec3 eye, forward, right, up;
    double tanHalf = 0, aspect = 1, near = 0, far = 1;
    int width = 0, height = 0;

    Camera(const RenderSettings& s, const Vec3& centre, double radius) {
        if (s.width < 16 || s.height < 16 || s.width > 8192 || s.height > 8192)
            throw ValueError("image size must be 16..8192 pixels (got " + std::to_string(s.width) +
                             "x" + std::to_string(s.height) + ")");
        if (!(std::abs(s.elevation) <= 89)) throw ValueError("elevation must be in -89..89 degrees");
        if (!std::isfinite(s.azimuth)) throw ValueError("azimuth must be finite");
        if (!(s.fieldOfView >= 5 && s.fieldOfView <= 120))
            throw ValueError("field of view must be in 5..120 degrees");
        if (!(radius > 0) || !std::isfinite(radius) || !centre.allFinite())
            throw ValueError("the view needs a finite centre and a positive radius");
        width = s.width;
        height = s.height;
        aspect = double(width) / height;
        const double az = s.azimuth * M_PI / 180, el = s.elevation * M_PI / 180;
        const Vec3 dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        const double half = 0.5 * s.fieldOfView * M_PI / 180;
        tanHalf = std::tan(half);
        // the sphere fits the narrower of the two picture extents
        const double fitHalf = aspect >= 1 ? half : std::atan(tanHalf * aspect);
        const double distance = 1.05 * radius / std::sin(fitHalf);
        eye = centre + distance * dir;
        forward = -dir;
        right = forward.cross(Vec3::UnitZ()).normalized();
        up = right.cross(forward);
        near = std::max(1e-9, distance - radius);
        far = distance + radius;
    }
    Vec3 ray(int i, int j) const {
        const double x = (2.0 * (i + 0.5) / width - 1.0) * tanHalf * aspect;
        const double y = (1.0 - 2.0 * (j + 0.5) / height) * tanHalf;
        return (forward + x * right + y * up).normalized();
    }
};

constexpr std::uint8_t kBackground[3] = {38, 42, 50};

}  // namespace

Image renderLevelSet(const openvdb::FloatGrid& grid, const RenderSettings& settings,
                     openvdb::util::NullInterrupter* interrupter) {
    const Camera cam(settings, settings.centre, settings.radius);
    if (grid.getGridClass() != openvdb::GRID_LEVEL_SET)
        throw ValueError("renderLevelSet needs a level-set grid");
    if (!grid.hasUniformVoxels()) throw ValueError("renderLevelSet needs uniform voxels");
    // OpenVDB's ray intersector overflows a signed int in its DDA on a grid
    // without active voxels (UBSan, issue 16): there is nothing to hit anyway.
    if (grid.activeVoxelCount() == 0) throw InputError("nothing to render: the grid has no active voxels");
    using Intersector = openvdb::tools::LevelSetRayIntersector<openvdb::FloatGrid>;
    std::unique_ptr<Intersector> prototype;
    try {
        prototype = std::make_unique<Intersector>(grid);
    } catch (const openvdb::Exception& e) {
        throw ValueError(std::string("cannot ray cast the grid: ") + e.what());
    }
    Image image(cam.width, cam.height, kBackground[0], kBackground[1], kBackground[2]);
    const Vec3 light = (-cam.forward + 0.35 * cam.up + 0.2 * cam.right).normalized();
    std::atomic<bool> stop{false};
    std::atomic<int> rowsDone{0};
    if (interrupter) interrupter->start("Ray casting the zero level set");
    tbb::parallel_for(tbb::blocked_range<int>(0, cam.height, 8), [&](const tbb::blocked_range<int>& rows) {
        if (stop) return;
        if (interrupter && interrupter->wasInterrupted(100 * rowsDone / cam.height)) {
            stop = true;
            return;
        }
        Intersector intersector(*prototype);  // one accessor per thread
        for (int j = rows.begin(); j != rows.end(); ++j) {
            for (int i = 0; i < cam.width; ++i) {
                const Vec3 d = cam.ray(i, j);
                const openvdb::math::Ray<double> ray(openvdb::Vec3d(cam.eye.x(), cam.eye.y(), cam.eye.z()),
                                                     openvdb::Vec3d(d.x(), d.y(), d.z()));
                openvdb::Vec3d world, normal;
                double t = 0;
                if (!intersector.intersectsWS(ray, world, normal, t)) continue;
                Vec3 n(normal.x(), normal.y(), normal.z());
                const double len = n.norm();
                n = len > 0 ? Vec3(n / len) : Vec3(-d);
                if (n.dot(d) > 0) n = -n;
                const double lambert = std::max(0.0, n.dot(light));
                const double depth = std::clamp(((Vec3(world.x(), world.y(), world.z()) - cam.eye).norm() - cam.near) /
                                                    (cam.far - cam.near), 0.0, 1.0);
                const double shade = (0.18 + 0.82 * lambert) * (1.0 - 0.5 * depth);
                image.set(i, j, std::uint8_t(std::lround(235 * shade)),
                          std::uint8_t(std::lround(222 * shade)), std::uint8_t(std::lround(196 * shade)));
            }
        }
        rowsDone += rows.size();
    });
    if (interrupter) {
        interrupter->end();
        if (stop) throw Interrupted();
    }
    return image;
}

Image renderVolume(const SdfVolume& volume, const RenderSettings& settings,
                   openvdb::util::NullInterrupter* interrupter) {
    if (!volume.grid) throw InputError("the volume has no sdf grid");
    return renderLevelSet(*volume.grid, settings, interrupter);
}

Image renderCloud(const PointCloud& points, const RenderSettings& settings) {
    if (points.empty()) throw InputError("the cloud has no points to render");
    Vec3 lo = points.front(), hi = points.front();
    for (const Vec3& p : points) {
        if (!p.allFinite()) throw InputError("the cloud has non-finite coordinates");
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Vec3 centre = 0.5 * (lo + hi);
    double radius = 0;
    for (const Vec3& p : points) radius = std::max(radius, (p - centre).norm());
    if (!(radius > 0)) radius = 1;
    const Camera cam(settings, centre, radius);
    if (settings.splatRadius < 0 || settings.splatRadius > 64)
        throw ValueError("splat radius must be 0 (auto) .. 64 pixels");
    const int splat = settings.splatRadius > 0
                          ? settings.splatRadius
                          : std::clamp(int(std::lround(std::min(cam.width, cam.height) /
                                                       (2.2 * std::sqrt(double(points.size()))))), 1, 12);
    Image image(cam.width, cam.height, kBackground[0], kBackground[1], kBackground[2]);
    std::vector<float> zbuf(std::size_t(cam.width) * cam.height, std::numeric_limits<float>::infinity());
    const double focal = 0.5 * cam.height / cam.tanHalf;  // pixels per unit at depth 1
    for (const Vec3& p : points) {
        const Vec3 q = p - cam.eye;
        const double z = q.dot(cam.forward);
        if (!(z > 1e-9)) continue;
        const double u = 0.5 * cam.width + focal * q.dot(cam.right) / z - 0.5;
        const double v = 0.5 * cam.height - focal * q.dot(cam.up) / z - 0.5;
        const int ci = int(std::lround(u)), cj = int(std::lround(v));
        const double depth = std::clamp((z - cam.near) / (cam.far - cam.near), 0.0, 1.0);
        // near: warm and bright; far: cool and dark
        const double nr = 250, ng = 200, nb = 90, fr = 50, fg = 90, fb = 170;
        const double baseR = nr + (fr - nr) * depth, baseG = ng + (fg - ng) * depth, baseB = nb + (fb - nb) * depth;
        for (int dj = -splat; dj <= splat; ++dj)
            for (int di = -splat; di <= splat; ++di) {
                const int i = ci + di, j = cj + dj;
                if (i < 0 || j < 0 || i >= cam.width || j >= cam.height) continue;
                const double r2 = double(di * di + dj * dj) / double((splat + 0.5) * (splat + 0.5));
                if (r2 > 1) continue;
                // a sphere impostor: the splat bulges towards the camera
                const double bulge = std::sqrt(1 - r2);
                const float zz = float(z - bulge * splat / focal * z);
                float& zb = zbuf[std::size_t(j) * cam.width + i];
                if (zz >= zb) continue;
                zb = zz;
                const double shade = 0.55 + 0.45 * bulge;
                image.set(i, j, std::uint8_t(std::lround(baseR * shade)), std::uint8_t(std::lround(baseG * shade)),
                          std::uint8_t(std::lround(baseB * shade)));
            }
    }
    return image;
}

Image renderFile(const std::string& input, const std::string& outputPng,
                 const RenderSettings& settings, openvdb::util::NullInterrupter* interrupter) {
    std::string ext;
    const auto dot = input.find_last_of('.');
    if (dot != std::string::npos) ext = input.substr(dot + 1);
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    Image image = ext == "vdb" ? renderVolume(readVolume(input), settings, interrupter)
                               : renderCloud(readCloud(input), settings);
    writePng(outputPng, image);
    return image;
}

}  // namespace cloudsdf
