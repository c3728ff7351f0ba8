// The evaluation's plot: surface error against density (eval.h), drawn
// without a plotting library: lines, ticks and the 5x7 font.
#include "cloudsdf/eval.h"

#include "cloudsdf/error.h"
#include "cloudsdf/render.h"
#include "detail/bitmap_font.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace cloudsdf {

using detail::drawText;
using detail::textWidth;

namespace {

void fillRect(Image& im, int x0, int y0, int x1, int y1, const std::uint8_t* c) {
    for (int y = std::max(0, y0); y <= std::min(im.height - 1, y1); ++y)
        for (int x = std::max(0, x0); x <= std::min(im.width - 1, x1); ++x) im.set(x, y, c[0], c[1], c[2]);
}

void drawLine(Image& im, double x0, double y0, double x1, double y1, const std::uint8_t* c, int thick) {
    const int steps = int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
    for (int i = 0; i <= steps; ++i) {
        const double t = double(i) / steps;
        const int x = int(std::lround(x0 + t * (x1 - x0))), y = int(std::lround(y0 + t * (y1 - y0)));
        fillRect(im, x - thick / 2, y - thick / 2, x + (thick - 1) / 2, y + (thick - 1) / 2, c);
    }
}

double niceStep(double range, int targetTicks) {
    const double raw = range / std::max(1, targetTicks);
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
        if (m * mag >= raw) return m * mag;
    return 10 * mag;
}

std::string tickLabel(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", std::abs(v) < 1e-12 ? 0.0 : v);
    return buf;
}

}  // namespace

void writeEvalPlot(const std::string& path, const EvalReport& report, const PlotSettings& ps) {
    if (report.rows.empty()) throw ValueError("nothing to plot: the report has no rows");
    if (ps.width < 200 || ps.height < 150 || ps.width > 8192 || ps.height > 8192)
        throw ValueError("plot size must be 200x150 .. 8192x8192");
    Image im(ps.width, ps.height, 255, 255, 255);
    const int scale = std::max(1, std::min(ps.width, ps.height) / 280);
    const int charH = 7 * scale;
    const int left = 12 * scale + charH + 6 * 6 * scale, right = ps.width - 14 * scale;
    const int top = 3 * charH, bottom = ps.height - 4 * charH;

    // data ranges: x = log10(density), y = mean error in % of the object size
    double xmin = 1e300, xmax = -1e300, ymax = 0;
    for (const EvalRow& r : report.rows) {
        xmin = std::min(xmin, std::log10(r.density));
        xmax = std::max(xmax, std::log10(r.density));
        if (std::isfinite(r.surfaceErrorMean)) ymax = std::max(ymax, 100.0 * r.surfaceErrorMean / kObjectSize);
    }
    xmin = std::floor(xmin);
    xmax = std::max(std::ceil(xmax), xmin + 1);
    ymax = std::max(ymax, 2.5) * 1.08;  // keep the paper's band in view
    const double ystep = niceStep(ymax, 6);
    ymax = std::ceil(ymax / ystep) * ystep;
    auto px = [&](double lx) { return left + (lx - xmin) / (xmax - xmin) * (right - left); };
    auto py = [&](double y) { return bottom - y / ymax * (bottom - top); };

    const std::uint8_t black[3] = {0, 0, 0}, grid[3] = {225, 225, 225}, band[3] = {236, 236, 246};
    // the paper's range, 1% to 2.5% of the object size
    fillRect(im, left, int(py(2.5)), right, int(py(1.0)), band);
    drawText(im, left + 4 * scale, int(py(2.5)) + 2 * scale, "PAPER 1-2.5%", scale, 120, 120, 160);
    // grid, ticks and labels
    for (double y = 0; y <= ymax + 1e-9; y += ystep) {
        const int yy = int(std::lround(py(y)));
        if (y > 0) drawLine(im, left, yy, right, yy, grid, 1);
        drawLine(im, left - 4 * scale, yy, left, yy, black, std::max(1, scale / 2));
        const std::string label = tickLabel(y);
        drawText(im, left - 6 * scale - textWidth(label, scale), yy - charH / 2, label, scale, 0, 0, 0);
    }
    for (int e = int(xmin); e <= int(xmax); ++e) {
        const int xx = int(std::lround(px(e)));
        drawLine(im, xx, top, xx, bottom, grid, 1);
        for (int m = 2; m < 10 && e < int(xmax); ++m) {
            const int xm = int(std::lround(px(e + std::log10(double(m)))));
            drawLine(im, xm, bottom, xm, bottom + 2 * scale, black, 1);
        }
        drawLine(im, xx, bottom, xx, bottom + 4 * scale, black, std::max(1, scale / 2));
        const std::string label = tickLabel(std::pow(10.0, e));
        drawText(im, xx - textWidth(label, scale) / 2, bottom + 6 * scale, label, scale, 0, 0, 0);
    }
    drawLine(im, left, top, left, bottom, black, std::max(1, scale / 2));
    drawLine(im, left, bottom, right, bottom, black, std::max(1, scale / 2));
    const std::string xlabel = "DENSITY (POINTS / UNIT AREA)";
    drawText(im, (left + right - textWidth(xlabel, scale)) / 2, bottom + 6 * scale + charH + 4 * scale,
             xlabel, scale, 0, 0, 0);
    const std::string ylabel = "SURFACE ERROR (% OF SIZE)";
    drawText(im, 4 * scale, (top + bottom + textWidth(ylabel, scale)) / 2, ylabel, scale, 0, 0, 0, true);
    const std::string title = "MEAN SURFACE ERROR VS DENSITY: " + report.mesh;
    drawText(im, (ps.width - textWidth(title, scale)) / 2, charH, title, scale, 0, 0, 0);

    // one line per (eps, distance), in the order the rows first name them
    static const std::uint8_t palette[][3] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44},
                                              {148, 103, 189}, {255, 127, 14}, {23, 190, 207}};
    std::vector<std::pair<double, DistanceMode>> series;
    for (const EvalRow& r : report.rows) {
        const auto key = std::make_pair(r.eps, r.distance);
        if (std::find(series.begin(), series.end(), key) == series.end()) series.push_back(key);
    }
    for (std::size_t s = 0; s < series.size(); ++s) {
        const std::uint8_t* c = palette[s % 6];
        std::vector<std::pair<double, double>> pts;
        for (const EvalRow& r : report.rows)
            if (r.eps == series[s].first && r.distance == series[s].second && std::isfinite(r.surfaceErrorMean))
                pts.emplace_back(px(std::log10(r.density)), py(100.0 * r.surfaceErrorMean / kObjectSize));
        std::sort(pts.begin(), pts.end());
        for (std::size_t i = 1; i < pts.size(); ++i)
            drawLine(im, pts[i - 1].first, pts[i - 1].second, pts[i].first, pts[i].second, c, 2 * scale);
        for (const auto& p : pts)
            fillRect(im, int(p.first) - 2 * scale, int(p.second) - 2 * scale, int(p.first) + 2 * scale,
                     int(p.second) + 2 * scale, c);
        // legend, top right
        char label[64];
        std::snprintf(label, sizeof label, "EPS=%g %s", series[s].first, distanceModeName(series[s].second));
        const int ly = top + 4 * scale + int(s) * (charH + 4 * scale);
        const int lx = right - textWidth(label, scale) - 16 * scale;
        fillRect(im, lx - 14 * scale, ly + charH / 2 - scale, lx - 4 * scale, ly + charH / 2 + scale, c);
        drawText(im, lx, ly, label, scale, c[0], c[1], c[2]);
    }
    writePng(path, im);
}

}  // namespace cloudsdf
