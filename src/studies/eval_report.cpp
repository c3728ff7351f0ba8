// The evaluation's report as CSV, a table and JSON (eval.h).
#include "cloudsdf/eval.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"
#include "detail/number_text.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace cloudsdf {

using detail::num;

namespace {
std::string csvField(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}
}  // namespace

std::string evalCsv(const EvalReport& report) {
    std::ostringstream out;
    out << "mesh,density,points,eps,distance,surface_error_mean,surface_error_p90,chamfer,"
           "sign_accuracy,sign_accuracy_near,surface_fraction,seconds\n";
    for (const EvalRow& r : report.rows)
        out << csvField(r.mesh) << ',' << num(r.density) << ',' << r.points << ',' << num(r.eps)
            << ',' << distanceModeName(r.distance) << ',' << num(r.surfaceErrorMean) << ','
            << num(r.surfaceErrorP90) << ',' << num(r.chamfer) << ',' << num(r.signAccuracy)
            << ',' << num(r.signAccuracyNear) << ',' << num(r.surfaceFraction) << ','
            << num(r.seconds, 4) << '\n';
    return out.str();
}

void writeEvalCsv(const std::string& path, const EvalReport& report) {
    AtomicFile file(path);
    {
        std::ofstream out(file.tempPath(), std::ios::binary);
        out << evalCsv(report);
        out.flush();
        if (!out) throw IoError("cannot write " + path);
    }
    file.commit();
}

std::string evalTable(const EvalReport& report) {
    std::ostringstream out;
    char line[512];
    out << report.mesh << ": " << report.topology.describe() << ", normalized area "
        << num(report.area, 4) << "\n";
    std::snprintf(line, sizeof line, "%8s %7s %5s %5s %9s %7s %9s %7s %8s %6s %6s %6s %6s %6s %7s\n",
                  "density", "points", "eps", "dist", "err_mean", "err_%", "err_p90", "p90_%",
                  "chamfer", "sign", "in", "out", "near", "P_s/P", "seconds");
    out << line;
    for (const EvalRow& r : report.rows) {
        auto pct = [](double v) { return std::isnan(v) ? std::string("nan") : num(100.0 * v, 3); };
        std::snprintf(line, sizeof line,
                      "%8g %7zu %5g %5s %9.5f %6.3f%% %9.5f %6.3f%% %8.5f %6s %6s %6s %6s %6.3f %7.2f\n",
                      r.density, r.points, r.eps, distanceModeName(r.distance), r.surfaceErrorMean,
                      100.0 * r.surfaceErrorMean / kObjectSize, r.surfaceErrorP90,
                      100.0 * r.surfaceErrorP90 / kObjectSize, r.chamfer,
                      pct(r.signAccuracy).c_str(), pct(r.signAccuracyInside).c_str(),
                      pct(r.signAccuracyOutside).c_str(), pct(r.signAccuracyNear).c_str(),
                      r.surfaceFraction, r.seconds);
        out << line;
    }
    out << "sign: cube points (in, out: inside and outside apart), near: within "
        << "the near band, in %; err_% = error / object size (2); total " << num(report.seconds, 3)
        << " s\n";
    return out.str();
}

std::string evalJson(const EvalReport& report) {
    using nlohmann::json;
    auto val = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
    json j;
    j["mesh"] = report.mesh;
    j["area"] = report.area;
    j["signed_truth"] = report.signedTruth;
    j["topology"] = {{"vertices", report.topology.vertices},
                     {"triangles", report.topology.triangles},
                     {"boundary_edges", report.topology.boundaryEdges},
                     {"non_manifold_edges", report.topology.nonManifoldEdges},
                     {"inconsistent_edges", report.topology.inconsistentEdges},
                     {"watertight", report.topology.watertight()}};
    j["warnings"] = report.warnings;
    j["seconds"] = report.seconds;
    json rows = json::array();
    for (const EvalRow& r : report.rows)
        rows.push_back({{"mesh", r.mesh},
                        {"density", r.density},
                        {"points", r.points},
                        {"eps", r.eps},
                        {"distance", distanceModeName(r.distance)},
                        {"surface_error_mean", val(r.surfaceErrorMean)},
                        {"surface_error_p90", val(r.surfaceErrorP90)},
                        {"chamfer", val(r.chamfer)},
                        {"sign_accuracy", val(r.signAccuracy)},
                        {"sign_accuracy_near", val(r.signAccuracyNear)},
                        {"sign_accuracy_inside", val(r.signAccuracyInside)},
                        {"sign_accuracy_outside", val(r.signAccuracyOutside)},
                        {"surface_fraction", val(r.surfaceFraction)},
                        {"seconds", r.seconds}});
    j["rows"] = rows;
    return j.dump(2);
}

}  // namespace cloudsdf
