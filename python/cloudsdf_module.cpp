// The Python module `cloudsdf` (docs/python.md): point clouds as numpy arrays
// in, signed distance volumes, DeepSDF samples, meshes and areas out. A thin
// layer: every call is the library call the CLI's subcommand makes
// (tools/cloudsdf/cmd_*.cpp), so the numbers are the CLI's.
//
// Work runs with the GIL released; Ctrl-C reaches it through an OpenVDB
// interrupter that, on the calling thread, briefly takes the GIL back to run
// PyErr_CheckSignals (the library then unwinds: Interrupted, which becomes
// the pending KeyboardInterrupt). Library errors become Python exceptions with
// the CLI's message: IoError -> OSError, InputError and ValueError ->
// ValueError, other errors -> RuntimeError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cloudsdf/cloud_sdf.h>
#include <cloudsdf/error.h>
#include <cloudsdf/io.h>
#include <cloudsdf/measure.h>
#include <cloudsdf/mesh.h>
#include <cloudsdf/report.h>
#include <cloudsdf/sample.h>
#include <cloudsdf/volume.h>

#include <openvdb/util/NullInterrupter.h>
#include <tbb/global_control.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unistd.h>

namespace py = pybind11;
using namespace cloudsdf;

namespace {

/// Polls Python's signal handlers (Ctrl-C) from the thread that made the
/// call, at most every 20 ms; the library's worker threads see the flag.
class PythonInterrupter : public openvdb::util::NullInterrupter {
public:
    PythonInterrupter() : owner_(std::this_thread::get_id()) {}
    bool wasInterrupted(int = -1) override {
        if (flag_.load(std::memory_order_relaxed)) return true;
        if (std::this_thread::get_id() != owner_) return false;
        const auto now = std::chrono::steady_clock::now();
        if (now - last_ < std::chrono::milliseconds(20)) return false;
        last_ = now;
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) flag_ = true;  // the exception stays pending
        return flag_;
    }
    bool interrupted() const { return flag_; }

private:
    std::thread::id owner_;
    std::atomic<bool> flag_{false};
    std::chrono::steady_clock::time_point last_{};
};

/// Run `work(interrupter)` without the GIL; Ctrl-C -> KeyboardInterrupt.
template <class F>
auto withoutGil(F&& work, int threads = 0) {
    PythonInterrupter interrupter;
    auto raiseInterrupt = [] {
        if (!PyErr_Occurred()) PyErr_SetNone(PyExc_KeyboardInterrupt);
        throw py::error_already_set();
    };
    try {
        std::optional<decltype(work(&interrupter))> result;
        {
            py::gil_scoped_release release;
            std::unique_ptr<tbb::global_control> limit;
            if (threads > 0)
                limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                              std::size_t(threads));
            result.emplace(work(&interrupter));
        }
        if (interrupter.interrupted()) raiseInterrupt();
        return std::move(*result);
    } catch (const Interrupted&) {
        raiseInterrupt();
        throw;  // not reached
    }
}

template <class T>
void checkRange(const char* name, T value, T lo, T hi) {
    if (!(value >= lo && value <= hi))
        throw ValueError(std::string(name) + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "] (got " + std::to_string(value) + ")");
}

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// (N, 3) rows -> a view; ValueError for any other shape.
const double* rows3(const DoubleArray& a, const char* what, std::size_t& n) {
    if (a.ndim() != 2 || a.shape(1) != 3)
        throw ValueError(std::string(what) + " must be an (N, 3) array of x y z rows (got " +
                         std::to_string(a.ndim()) + " dimensions" +
                         (a.ndim() >= 2 ? ", " + std::to_string(a.shape(1)) + " columns" : std::string()) + ")");
    n = std::size_t(a.shape(0));
    return a.data();
}

py::array_t<double> cloudArray(const PointCloud& cloud) {
    py::array_t<double> out({py::ssize_t(cloud.size()), py::ssize_t(3)});
    double* d = out.mutable_data();
    for (std::size_t i = 0; i < cloud.size(); ++i)
        for (int k = 0; k < 3; ++k) d[3 * i + k] = cloud[i][k];
    return out;
}

py::array_t<float> rows4(const std::vector<float>& v) {
    py::array_t<float> out({py::ssize_t(v.size() / 4), py::ssize_t(4)});
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

py::object jsonToPython(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

/// A volume and, built on first use, its sampler (the zero-level mesh).
struct Volume {
    std::shared_ptr<SdfVolume> v;
    std::string path;  ///< read from / last written to ("" if neither)
    std::shared_ptr<std::mutex> lock = std::make_shared<std::mutex>();
    std::shared_ptr<std::unique_ptr<SdfSampler>> sampler = std::make_shared<std::unique_ptr<SdfSampler>>();

    const SdfSampler& getSampler(openvdb::util::NullInterrupter* interrupter) const {
        std::lock_guard<std::mutex> guard(*lock);
        if (!*sampler) *sampler = std::make_unique<SdfSampler>(*v, interrupter);
        return **sampler;
    }
};

Volume convertPoints(const PointCloud& cloud, int resolution, double eps, int views, const std::string& distance,
                     const std::string& sign, double band, double gammaSign, double gammaSurface,
                     int filterNeighbors, double filterStddev, bool filter, bool normalize, int threads,
                     const std::string& source, const std::string& frame, double margin, bool adaptToNoise, double signHullCell,
                     double surfaceHullCell) {
    // the CLI's option ranges (cmd_convert.cpp)
    checkRange("resolution", resolution, 8, 4096);
    checkRange("eps", eps, 0.0, 0.5);
    checkRange("views", views, 1, 10000);
    checkRange("band", band, 0.0, 2.0);
    checkRange("gamma_sign", gammaSign, 0.0, 6.0);
    checkRange("gamma_surface", gammaSurface, 0.0, 6.0);
    checkRange("filter_neighbors", filterNeighbors, 1, 1000);
    if (!(filterStddev > 0 && std::isfinite(filterStddev))) throw ValueError("filter_stddev must be positive");
    checkRange("threads", threads, 0, 1024);
    checkFrame(frame);
    checkRange("margin", margin, 1.0, 2.0);
    ConvertSettings s;
    s.sdf.margin = margin;
    s.sdf.plane.adaptToNoise = adaptToNoise;
    s.volume.signHullCell = signHullCell;
    s.volume.surfaceHullCell = surfaceHullCell;
    s.volume.resolution = resolution;
    s.volume.band = band;
    s.sdf.eps = eps;
    s.sdf.visibility.views = views;
    s.sdf.visibility.gammaSign = gammaSign;
    s.sdf.visibility.gammaSurface = gammaSurface;
    s.sdf.filterSettings.neighbors = filterNeighbors;
    s.sdf.filterSettings.stddevMultiplier = filterStddev;
    s.sdf.filter = filter;
    s.sdf.normalize = normalize;
    s.sdf.distance = parseDistanceMode(distance);
    s.sdf.sign = parseSignMode(sign);
    auto volume = withoutGil(
        [&](openvdb::util::NullInterrupter* interrupter) {
            auto v = std::make_shared<SdfVolume>(convertCloud(cloud, s, interrupter));
            v->info.source = source;
            v->info.frame = frame;
            writeInfo(v->info, *v->grid);
            // the points as a file keeps them: read(write(v)) is v
            v->cloudPoints = storedPoints(v->cloudPoints, v->info.voxelSize());
            v->surfacePoints = storedPoints(v->surfacePoints, v->info.voxelSize());
            return v;
        },
        threads);
    return Volume{volume, ""};
}

std::string tempVdbPath() {
    static std::atomic<int> counter{0};
    return (std::filesystem::temp_directory_path() /
            ("cloudsdf-grid-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + ".vdb"))
        .string();
}

const char* kConvertDoc = R"(Convert a point cloud to a signed distance volume (`cloudsdf convert`).

points: an (N, 3) array of x y z rows in the cloud's units (any float or int
dtype), or the path of a cloud file (.ply .pcd .xyz .txt .csv .pts).
The settings are the CLI's options, with the same defaults and ranges:
resolution (voxels across [-1,1]), eps, views, distance ("plane" or
"point"), sign ("solid" or "hpr"), band (0: 0.1 + eps + 2 voxels),
gamma_sign, gamma_surface, filter_neighbors, filter_stddev, filter (the
outlier filter), normalize, threads (0: all cores), source (recorded in the
metadata; a path argument records itself), frame ("normalized" or "cloud":
the frame `write` stores the grid in, `cloudsdf convert --frame`; the
Volume itself is normalized either way), margin (the cloud fills radius
1/margin; DeepSDF's preprocessing: 1.03), adapt_to_noise (False:
`--no-noise-adapt`, the plane fit not widened for a noisy cloud),
sign_hull_cell (voxels; the sign hulls take one point per cube of that
side; 0: every point, the exact eq. (2); -1: 4 with the solid sign, 0 with
hpr), surface_hull_cell (voxels; the surface hulls take one point per cube
of that side where the cloud is dense and exact, `--surface-hull-cell`; 0:
every point, the exact P_s; -1: 2 with the solid sign, 0 with hpr; a
volume records 0 where the cubes were not taken).

Returns a Volume equal to what `read` gives for the file `write` makes.
Raises ValueError (bad settings, empty cloud, NaN, wrong shape), OSError
(unreadable file), KeyboardInterrupt (Ctrl-C).)";

// Both overloads of convert (a path, an array) under one argument list:
// the names, and defaults from the library's own settings.
template <class F>
void defConvert(py::module_& m, F&& f) {
    const ConvertSettings d;
    m.def("convert", std::forward<F>(f), py::arg("points"), py::arg("resolution") = d.volume.resolution,
          py::arg("eps") = d.sdf.eps, py::arg("views") = d.sdf.visibility.views, py::arg("distance") = distanceModeName(d.sdf.distance), py::arg("sign") = signModeName(d.sdf.sign),
          py::arg("band") = d.volume.band, py::arg("gamma_sign") = d.sdf.visibility.gammaSign,
          py::arg("gamma_surface") = d.sdf.visibility.gammaSurface,
          py::arg("filter_neighbors") = d.sdf.filterSettings.neighbors,
          py::arg("filter_stddev") = d.sdf.filterSettings.stddevMultiplier, py::arg("filter") = d.sdf.filter,
          py::arg("normalize") = d.sdf.normalize, py::arg("threads") = 0, py::arg("source") = "",
          py::arg("frame") = "normalized", py::arg("margin") = d.sdf.margin,
          py::arg("adapt_to_noise") = d.sdf.plane.adaptToNoise,
          py::arg("sign_hull_cell") = d.volume.signHullCell,
          py::arg("surface_hull_cell") = d.volume.surfaceHullCell, kConvertDoc);
}

}  // namespace

PYBIND11_MODULE(cloudsdf, m) {
    m.doc() = R"(cloudsdf: signed distance volumes straight from 3D point clouds.

    vol = cloudsdf.convert(points)            # (N, 3) array -> Volume
    pos, neg = vol.sample(500000, seed=0)     # DeepSDF SdfSamples, as `cloudsdf sample`
    d = vol.query(xyz)                        # trilinear SDF at (M, 3) normalized points
    verts, faces = vol.mesh()                 # zero level set, cloud units
    vol.area()["leaf_area"]; vol.info()       # the `area --json` / `info --json` dicts
    vol.write("x.vdb"); cloudsdf.read("x.vdb")

Normalized units: normalized = (x + offset) * scale (vol.offset, vol.scale).
See docs/python.md.)";
    m.attr("__version__") = CLOUDSDF_VERSION;
    openvdb::initialize();

    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const IoError& e) {
            PyErr_SetString(PyExc_OSError, e.what());
        } catch (const InputError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const ValueError& e) {
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const Interrupted&) {
            PyErr_SetNone(PyExc_KeyboardInterrupt);
        } catch (const Error& e) {
            PyErr_SetString(PyExc_RuntimeError, e.what());
        }
    });

    py::class_<Volume>(m, "Volume", R"(A signed distance volume: the OpenVDB level set `sdf` with its metadata
and the stored points (what `cloudsdf convert` writes). Make one with
cloudsdf.convert or cloudsdf.read.)")
        .def("write", [](Volume& self, const std::filesystem::path& file, bool pointDataGrids,
                         const std::optional<std::string>& frame) {
                const std::string path = file.string();
                SdfVolume out = *self.v;  // shares the grid; only the info may change
                if (frame) out.info.frame = checkFrame(*frame);
                withoutGil([&](openvdb::util::NullInterrupter*) {
                    writeVolume(path, out, pointDataGrids ? PointStorage::PointDataGrids : PointStorage::Lists);
                    return 0;
                });
                self.path = path;
            },
            py::arg("path"), py::arg("point_data_grids") = false, py::arg("frame") = py::none(),
            R"(Write the volume as a .vdb (atomically), as `cloudsdf convert` does.
point_data_grids: store the points as OpenVDB point grids (as 0.1.0;
pyopenvdb's readAll then refuses the file) instead of point lists.
frame: "normalized" or "cloud" (docs/volume-format.md); None: the volume's
own (Volume.frame: convert's frame=, or the file's for a read volume).)")
        .def("query", [](const Volume& self, const DoubleArray& xyz) {
                std::size_t n = 0;
                const double* d = rows3(xyz, "xyz", n);
                auto out = py::array_t<float>(static_cast<py::ssize_t>(n));
                float* o = out.mutable_data();
                withoutGil([&](openvdb::util::NullInterrupter* interrupter) {
                    trilinearValues(*self.v, d, n, o, interrupter);
                    return 0;
                });
                return out;
            },
            py::arg("xyz"),
            R"(The SDF at (M, 3) points in normalized units, as an (M,) float32 array:
trilinear interpolation of the grid, the values `sample` gives; +-band beyond
the band.)")
        .def("sample", [](const Volume& self, std::uint64_t count, std::uint64_t seed, double nearFraction,
                          double variance, double variance2, int rotation, int rotations, int threads) {
                SampleSettings s;
                s.count = count;
                s.seed = seed;
                s.nearFraction = nearFraction;
                s.variance = variance;
                s.variance2 = variance2;
                s.validate();
                const SdfSamples samples = withoutGil(
                    [&](openvdb::util::NullInterrupter* interrupter) {
                        return self.getSampler(interrupter).sample(s, rotation, rotations, interrupter);
                    },
                    threads);
                return py::make_tuple(rows4(samples.pos), rows4(samples.neg));
            },
            py::arg("count") = SampleSettings{}.count, py::arg("seed") = SampleSettings{}.seed,
            py::arg("near_fraction") = SampleSettings{}.nearFraction,
            py::arg("variance") = SampleSettings{}.variance, py::arg("variance2") = SampleSettings{}.variance2,
            py::arg("rotation") = 0,
            py::arg("rotations") = 1, py::arg("threads") = 0,
            R"(DeepSDF training samples, exactly the arrays `cloudsdf sample` writes
for the same settings: (pos, neg), float32 (n, 4) rows x y z sdf in
normalized units, sdf > 0 in pos, <= 0 in neg. Same seed, same arrays.
rotation/rotations: copy `rotation` of `rotations` rotated about z (the
files `--rotations K` writes).)")
        .def("mesh", [](const Volume& self, double iso, double adaptivity, bool normalized) {
                MeshSettings s;
                s.iso = iso;
                s.adaptivity = adaptivity;
                s.normalized = normalized;
                checkRange("adaptivity", adaptivity, 0.0, 1.0);
                const TriangleMesh mesh = withoutGil([&](openvdb::util::NullInterrupter*) { return extractMesh(*self.v, s); });
                py::array_t<std::int32_t> faces({py::ssize_t(mesh.triangles.size()), py::ssize_t(3)});
                std::int32_t* f = faces.mutable_data();
                for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
                    for (int k = 0; k < 3; ++k) f[3 * i + k] = mesh.triangles[i][k];
                return py::make_tuple(cloudArray(mesh.vertices), faces);
            },
            py::arg("iso") = MeshSettings{}.iso, py::arg("adaptivity") = MeshSettings{}.adaptivity,
            py::arg("normalized") = MeshSettings{}.normalized,
            R"(The closed, outward triangle mesh of the level set `iso` (normalized
units), as `cloudsdf mesh`: (vertices (V, 3) float64, faces (F, 3) int32),
in the cloud's units unless normalized=True.)")
        .def("area", [](const Volume& self, const std::string& leafMethod, const std::string& method,
                        bool compare, double pointRadius, double thickDepth, double adaptivity, int maxComponents) {
                MeasureSettings s;
                if (leafMethod == "points") s.leafMethod = LeafAreaMethod::Points;
                else if (leafMethod == "medial") s.leafMethod = LeafAreaMethod::Medial;
                else if (leafMethod == "steiner") s.leafMethod = LeafAreaMethod::Steiner;
                else throw ValueError("leaf_method must be points, medial or steiner (got '" + leafMethod + "')");
                if (method == "mesh") s.method = MeasureMethod::Mesh;
                else if (method == "levelset") s.method = MeasureMethod::LevelSet;
                else throw ValueError("method must be mesh or levelset (got '" + method + "')");
                checkRange("point_radius", pointRadius, 0.05, 10.0);
                checkRange("thick_depth", thickDepth, 0.01, 100.0);
                checkRange("adaptivity", adaptivity, 0.0, 1.0);
                checkRange("max_components", maxComponents, 0, 1000000);
                s.compareEstimators = compare;
                s.pointRadius = pointRadius;
                s.thickDepth = thickDepth;
                s.adaptivity = adaptivity;
                const std::string text = withoutGil([&](openvdb::util::NullInterrupter* interrupter) {
                    const AreaMeasure a = measureVolume(*self.v, s, interrupter);
                    return areaReportJson(a, s, self.path, true, maxComponents);
                });
                return jsonToPython(text);
            },
            py::arg("leaf_method") = "points", py::arg("method") = "mesh", py::arg("compare") = false,
            py::arg("point_radius") = MeasureSettings{}.pointRadius,
            py::arg("thick_depth") = MeasureSettings{}.thickDepth, py::arg("adaptivity") = MeasureSettings{}.adaptivity,
            py::arg("max_components") = 100,
            R"(Area, volume and one-sided leaf area: the dict of `cloudsdf area --json`
(keys total_area, volume, leaf_area, thick_area, ..., components), the same
numbers. Options as the CLI's (docs/area.md).)")
        .def("info", [](const Volume& self) { return jsonToPython(volumeReportJson(*self.v, self.path)); },
             R"(The dict of `cloudsdf info --json`: every parameter the volume was made
with, grid statistics, stored point counts.)")
        .def_property_readonly("grid", [](const Volume& self) {
                py::module_ vdb = py::module_::import("pyopenvdb");  // ImportError without python3-openvdb
                SdfVolume only;
                only.grid = self.v->grid;
                only.info = self.v->info;
                const std::string tmp = tempVdbPath();
                struct Remove {
                    std::string p;
                    ~Remove() { std::error_code ec; std::filesystem::remove(p, ec); }
                } remove{tmp};
                withoutGil([&](openvdb::util::NullInterrupter*) { writeVolume(tmp, only); return 0; });
                return vdb.attr("read")(tmp, "sdf");
            },
            R"(The `sdf` grid as a pyopenvdb.FloatGrid (a copy, with its metadata);
needs python3-openvdb.)")
        .def_property_readonly("frame", [](const Volume& self) { return self.v->info.frame; },
                               "the frame write() stores the grid in: 'normalized' or 'cloud' (the "
                               "Volume's own arrays and query() are normalized either way)")
        .def_property_readonly("resolution", [](const Volume& self) { return self.v->info.resolution(); })
        .def_property_readonly("eps", [](const Volume& self) { return self.v->info.eps(); },
                               "eps of f = vis * dist - eps, normalized units")
        .def_property_readonly("voxel_size", [](const Volume& self) { return self.v->info.voxelSize(); })
        .def_property_readonly("band", [](const Volume& self) { return self.v->info.band(); })
        .def_property_readonly("scale", [](const Volume& self) { return self.v->info.scale; },
                               "normalized = (x + offset) * scale")
        .def_property_readonly("offset", [](const Volume& self) {
                const Vec3& o = self.v->info.offset;
                return py::make_tuple(o.x(), o.y(), o.z());
            }, "normalized = (x + offset) * scale")
        .def_property_readonly("active_voxels", [](const Volume& self) { return self.v->grid->activeVoxelCount(); })
        .def_property_readonly("points", [](const Volume& self) { return cloudArray(self.v->cloudPoints); },
                               "the stored cloud (normalized units; empty for volumes without it)")
        .def_property_readonly("surface_points", [](const Volume& self) { return cloudArray(self.v->surfacePoints); },
                               "the stored surface points P_s (normalized units)")
        .def_readonly("path", &Volume::path, "the file read or last written ('' if none)")
        .def("__repr__", [](const Volume& self) {
            return "<cloudsdf.Volume resolution=" + std::to_string(self.v->info.resolution()) +
                   " eps=" + std::to_string(self.v->info.eps()) + " active_voxels=" +
                   std::to_string(self.v->grid->activeVoxelCount()) +
                   (self.path.empty() ? std::string() : " path='" + self.path + "'") + ">";
        });

    // the defaults are the library's (and so the CLI's)
    const ConvertSettings d;
    if (d.sdf.distance != DistanceMode::Plane || d.sdf.sign != SignMode::Solid)
        throw std::logic_error("cloudsdf: the module's distance/sign defaults differ from the library's");
    defConvert(m, [](const std::filesystem::path& file, int resolution, double eps, int views, const std::string& distance,
             const std::string& sign, double band, double gammaSign, double gammaSurface, int filterNeighbors,
             double filterStddev, bool filter, bool normalize, int threads, const std::string& source,
             const std::string& frame, double margin, bool adaptToNoise, double signHullCell, double surfaceHullCell) {
              const std::string path = file.string();
              const PointCloud cloud =
                  withoutGil([&](openvdb::util::NullInterrupter*) { return readCloud(path); });
              return convertPoints(cloud, resolution, eps, views, distance, sign, band, gammaSign, gammaSurface,
                                   filterNeighbors, filterStddev, filter, normalize, threads,
                                   source.empty() ? path : source, frame, margin, adaptToNoise, signHullCell,
                                   surfaceHullCell);
          });
    defConvert(m, [](const DoubleArray& points, int resolution, double eps, int views, const std::string& distance,
             const std::string& sign, double band, double gammaSign, double gammaSurface, int filterNeighbors,
             double filterStddev, bool filter, bool normalize, int threads, const std::string& source,
             const std::string& frame, double margin, bool adaptToNoise, double signHullCell, double surfaceHullCell) {
              std::size_t n = 0;
              const double* d = rows3(points, "points", n);
              PointCloud cloud(n);
              for (std::size_t i = 0; i < n; ++i) cloud[i] = Vec3(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
              return convertPoints(cloud, resolution, eps, views, distance, sign, band, gammaSign, gammaSurface,
                                   filterNeighbors, filterStddev, filter, normalize, threads, source, frame, margin, adaptToNoise,
                                   signHullCell, surfaceHullCell);
          });

    m.def("read", [](const std::filesystem::path& file) {
              const std::string path = file.string();
              auto v = withoutGil([&](openvdb::util::NullInterrupter*) {
                  return std::make_shared<SdfVolume>(readVolume(path, true));
              });
              return Volume{v, path};
          },
          py::arg("path"),
          R"(Read a .vdb written by `cloudsdf convert` (or Volume.write), with its
stored points, either storage. Raises OSError (missing, unreadable) or
ValueError (not a cloudsdf volume).)");
    m.def("read_cloud", [](const std::filesystem::path& file) {
              const std::string path = file.string();
              const PointCloud cloud = withoutGil([&](openvdb::util::NullInterrupter*) { return readCloud(path); });
              return cloudArray(cloud);
          },
          py::arg("path"),
          R"(The points of a cloud file (.ply .pcd .xyz .txt .csv .pts) as an (N, 3)
float64 array, in its own units; the reader `convert` uses.)");
}
