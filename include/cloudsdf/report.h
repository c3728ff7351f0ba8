#pragma once
// The JSON reports of `cloudsdf info --json` and `cloudsdf area --json`,
// built in one place for the CLI and the Python module (cloudsdf.Volume.info
// and .area parse the same text), so both give the same keys and numbers.
#include "cloudsdf/measure.h"
#include "cloudsdf/volume.h"

#include <string>

namespace cloudsdf {

/// `info --json` of a volume (read with its points, or the counts of the
/// stored points are 0), `file` its path; pretty-printed with `indent`
/// spaces (< 0: one line). Keys in the order `info` prints them.
std::string volumeReportJson(const SdfVolume& volume, const std::string& file, int indent = 2);

/// `area --json` of a measure made with `settings` from `input`
/// (`volumeInput`: a volume, else a mesh); at most `maxComponents`
/// components listed; keys sorted.
std::string areaReportJson(const AreaMeasure& measure, const MeasureSettings& settings,
                           const std::string& input, bool volumeInput, int maxComponents = 100,
                           int indent = 2);

}  // namespace cloudsdf
