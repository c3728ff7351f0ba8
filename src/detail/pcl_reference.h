#pragma once
// Private to the library: PCL's own pcl::StatisticalOutlierRemoval, the
// reference the outlier filter's default (filter.cpp) is tested against.
//
// Why it is declared weak: every program that links PCL pays for it at
// start, before main, whether it calls PCL or not. The dynamic loader
// resolves the 64,000 relocations of PCL's six libraries (Debian builds
// them BIND_NOW): 17 ms of every `cloudsdf` command (`--version` 90 -> 73
// ms; an empty program linked against the same libraries 95 -> 63 ms;
// docs/performance.md, Session 20), 2% of a Corn50 convert.
// The default filter needs nothing of PCL, so the definition lives in its
// own unit (src/core/pcl/filter_pcl.cpp) and this weak reference does not
// pull it out of libcloudsdf.a: the CLI and the benchmarks start without
// PCL. libcloudsdf.so (what `cmake --install` gives consumers) holds every
// unit, so there the reference is set; a program linking libcloudsdf.a
// gets it by linking that unit too (the filter's test does).
#include <array>
#include <vector>

namespace cloudsdf::detail {

/// The indices of `cloud`'s inliers as pcl::StatisticalOutlierRemoval
/// (setMeanK(neighbors), setStddevMulThresh(stddevMultiplier)) finds them,
/// in increasing order. Null where the program was linked without it.
[[gnu::weak]] std::vector<int> pclClassInliers(const std::vector<std::array<float, 3>>& cloud, int neighbors,
                                               double stddevMultiplier);

}  // namespace cloudsdf::detail
