#pragma once
// Private to the library: numbers as the evaluation's table, CSV and
// warnings print them.
#include <cmath>
#include <cstdio>
#include <string>

namespace cloudsdf::detail {

/// %g with `precision` significant digits; "nan" for NaN.
inline std::string num(double v, int precision = 6) {
    if (std::isnan(v)) return "nan";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    return buf;
}

}  // namespace cloudsdf::detail
