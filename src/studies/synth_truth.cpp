// A synthetic shape's truth as JSON (synth.h, writeTruth).
#include "cloudsdf/synth.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"

#include <nlohmann/json.hpp>

#include <fstream>

namespace cloudsdf {

void writeTruth(const std::string& path, const ShapeTruth& t, const ScanSettings& s,
                std::size_t points) {
    nlohmann::json j;
    j["shape"] = t.shape;
    j["area"] = t.area;
    j["volume"] = t.volume;
    j["closed"] = t.closed;
    j["points"] = points;
    j["density"] = s.density;
    j["noise"] = s.noise;
    j["seed"] = s.seed;
    j["units"] = "cloud";
    if (t.shape == "plant") {
        j["leaves"] = t.leafAreas.size();
        j["leaf_areas"] = t.leafAreas;
        j["leaf_area"] = t.leafArea;
        j["stalk_area"] = t.stalkArea;
        j["stalk_volume"] = t.stalkVolume;
        j["stalk_radius"] = t.stalkRadius;
    }
    AtomicFile out(path);
    {
        std::ofstream f(out.tempPath());
        f << j.dump(2) << "\n";
        if (!f) throw IoError(path + ": cannot write");
    }
    out.commit();
}

}  // namespace cloudsdf
