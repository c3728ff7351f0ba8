// The one-sided leaf area counted from the points (see point_area.h).
#include "detail/point_area.h"

#include "detail/phase.h"

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>

namespace cloudsdf::detail {

namespace {

using Neighbours = PointIndex::Neighbours;
constexpr double kPi = 3.141592653589793;
// Each thin point takes the mean area per point of the kSmoothing nearest
// interior points.
constexpr std::size_t kSmoothing = 32;
// Neighbours of each point for its plane and the edge test: the 48 nearest,
// or those within R if more (dense clouds), up to 256.
constexpr std::size_t kNeighbours = 48;
constexpr std::size_t kMaxNeighbours = 256;

// A monotone stand-in for atan2(y, x), in [0, 4): each quadrant maps onto a
// unit interval, so an angle of 90 degrees is exactly 1 wherever it starts.
double diamondAngle(double x, double y) {
    const double s = std::abs(x) + std::abs(y);
    if (s == 0) return 0;
    if (y >= 0) return x >= 0 ? y / s : 1 - x / s;
    return x < 0 ? 2 - y / s : 3 + x / s;
}

// A neighbour of the point whose plane is fitted: its offset from the
// point, squared distance and index (the point itself among them: 0, 0, i).
struct Near {
    Vec3 offset;
    double d2;
    std::uint32_t index;
};

// Moves the k nearest of `near` (ties by index) to its front, in no
// particular order, and drops the rest.
void keepNearest(std::vector<Near>& near, std::size_t k) {
    auto closer = [](const Near& a, const Near& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index); };
    std::nth_element(near.begin(), near.begin() + std::ptrdiff_t(k - 1), near.end(), closer);
    near.resize(k);
}

// The widest angle (diamondAngle units: 1 = 90 degrees) between
// consecutive neighbours of point i around it, in the plane of normal n --
// exact wherever it exceeds a quarter unit: gaps within one of 16 sectors
// are narrower, so only the gaps from one occupied sector's last angle to
// the next one's first can be wider (no sort).
double widestGap(std::size_t i, const Vec3& n, const std::vector<Near>& near) {
    constexpr int kSectors = 16;
    double first[kSectors], last[kSectors];
    std::fill(first, first + kSectors, std::numeric_limits<double>::infinity());
    std::fill(last, last + kSectors, -std::numeric_limits<double>::infinity());
    const Vec3 u = n.unitOrthogonal(), w = n.cross(u);
    for (const Near& q : near) {
        if (q.index == i) continue;
        const double a = diamondAngle(q.offset.dot(u), q.offset.dot(w));
        const int s = std::min(kSectors - 1, int(a * (kSectors / 4)));
        first[s] = std::min(first[s], a);
        last[s] = std::max(last[s], a);
    }
    double gap = 0, previous = 0;
    int firstSector = -1;
    for (int s = 0; s < kSectors; ++s) {
        if (!(first[s] <= last[s])) continue;
        if (firstSector < 0) firstSector = s;
        else gap = std::max(gap, first[s] - previous);
        previous = last[s];
    }
    if (firstSector < 0) return 4;
    return std::max(gap, first[firstSector] + 4 - previous);  // around through 0
}

// The plane through the neighbours (PCA): unit normal, and their standard
// deviation across it.
Vec3 planeNormal(const std::vector<Near>& near, double& spread) {
    Vec3 sum = Vec3::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    for (const Near& q : near) {
        sum += q.offset;
        outer += q.offset * q.offset.transpose();
    }
    const double n = double(near.size());
    const Vec3 mean = sum / n;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(outer / n - mean * mean.transpose());
    spread = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
    return eig.eigenvectors().col(0);
}

// The points in Morton (Z-curve) order of their 1024^3 cells in the bounding
// box: neighbours in space then lie near in memory, which every search
// below reads (a scan's own order is near in space only along its lines).
std::vector<Vec3> spatialOrder(const PointCloud& cloud) {
    Vec3 lo = cloud[0], hi = cloud[0];
    for (const Vec3& p : cloud) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const double extent = std::max((hi - lo).maxCoeff(), 1e-300);
    auto spread = [](std::uint64_t v) {  // 10 bits to every third of 30
        v = (v | (v << 16)) & 0x030000FFull;
        v = (v | (v << 8)) & 0x0300F00Full;
        v = (v | (v << 4)) & 0x030C30C3ull;
        return (v | (v << 2)) & 0x09249249ull;
    };
    std::vector<std::pair<std::uint64_t, std::uint32_t>> key(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        std::uint64_t m = 0;
        for (int d = 0; d < 3; ++d)
            m |= spread(std::uint64_t(std::clamp((cloud[i][d] - lo[d]) / extent * 1024.0, 0.0, 1023.0))) << d;
        key[i] = {m, std::uint32_t(i)};
    }
    tbb::parallel_sort(key.begin(), key.end());  // distinct pairs: one order
    std::vector<Vec3> sorted(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) sorted[i] = cloud[key[i].second];
    return sorted;
}

}  // namespace

PointAreaResult pointLeafArea(const PointCloud& cloud, const ModelProbe& model,
                              const std::vector<SheetVertex>& vertices, int components, double radius,
                              double eps, openvdb::util::NullInterrupter* interrupter) {
    PointAreaResult out;
    out.area.assign(std::size_t(std::max(components, 0)), 0.0);
    if (cloud.empty() || vertices.empty()) return out;
    const std::vector<Vec3> points = serialPhase(interrupter, "Ordering the points", [&] { return spatialOrder(cloud); });
    const PointIndex index = serialPhase(interrupter, "Indexing the points", [&] { return PointIndex(points, radius); });

    // Each point's plane, from its kNeighbours nearest points (or, where
    // those lie closer than R, from points across the disk of radius R), and
    // whether they leave a gap of more than 90 degrees around it in that
    // plane: an edge (PCL's BoundaryEstimation criterion; inside a sheet that happens
    // with probability ~k (3/4)^(k-1), 1e-4 here).
    std::vector<Vec3> normal(points.size(), Vec3::Zero());
    std::vector<double> spread(points.size(), 0.0);
    std::vector<char> boundary(points.size(), 0);
    std::vector<double> kth(points.size(), 0.0);
    const std::size_t k48 = std::min(kNeighbours, points.size());
    parallelPhase(interrupter, "Fitting the points' planes", points.size(), 512,
                  [&](std::size_t begin, std::size_t end) {
        std::vector<Near> near;
        // the reach to search first: R after a point of a dense part, else a
        // little beyond the last 48th distance (points in the spatial order
        // are near)
        double guess = radius;
        double crowd = 0;  // the last dense point's estimated count within R
        for (std::size_t i = begin; i != end; ++i) {
            const Vec3& x = points[i];
            bool found = false;
            if (crowd > 1.5 * kMaxNeighbours) {
                // so dense that the kMaxNeighbours nearest lie well within R:
                // look there first (if that many are found, they are those)
                const double inner = radius * std::sqrt(1.3 * kMaxNeighbours / crowd);
                near.clear();
                index.visit(x, inner, [&](std::uint32_t j, const Vec3& q, double d2) {
                    near.push_back({q - x, d2, j});
                    return true;
                });
                if (near.size() >= kMaxNeighbours) {
                    crowd = double(near.size()) * (radius / inner) * (radius / inner);
                    keepNearest(near, kMaxNeighbours);
                    kth[i] = 0;
                    found = true;
                }
            }
            for (double reach = guess; !found; reach *= 1.5) {
                near.clear();
                std::size_t inDisk = 0;
                index.visit(x, reach, [&](std::uint32_t j, const Vec3& q, double d2) {
                    near.push_back({q - x, d2, j});
                    inDisk += d2 < radius * radius;
                    return true;
                });
                if (inDisk >= kNeighbours) {
                    // a dense cloud: 48 points span too little of a noisy
                    // sheet to give its plane, so where they lie within R
                    // take the disk of radius R (at most its
                    // kMaxNeighbours nearest points)
                    if (reach > radius)
                        near.erase(std::remove_if(near.begin(), near.end(),
                                                  [&](const Near& q) { return !(q.d2 < radius * radius); }),
                                   near.end());
                    crowd = double(near.size());
                    if (near.size() > kMaxNeighbours) keepNearest(near, kMaxNeighbours);
                    kth[i] = 0;  // < R: the median below needs only how many are
                    guess = radius;
                    break;
                }
                if (near.size() >= k48) {  // the 48 nearest, found
                    crowd = 0;
                    keepNearest(near, k48);
                    kth[i] = std::sqrt(near.back().d2);
                    guess = std::max(radius, 1.05 * kth[i]);
                    break;
                }
            }
            if (near.size() < 4) continue;
            const Vec3 n = planeNormal(near, spread[i]);
            normal[i] = n;
            boundary[i] = widestGap(i, n, near) > 1.0;  // 90 degrees
        }
    });

    // A sparse cloud needs wider disks: at least ~12 points in each (where
    // the estimate below is biased by e^-12), about the nearest 48 / 4.
    {
        std::vector<double> sorted = kth;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        radius = std::max(radius, 0.5 * sorted[sorted.size() / 2]);
    }
    out.radius = radius;

    // Thick: the deep inside of a solid lies along the normal on one side.
    // How thick, graded over the deep run 0.4 .. 1.2 eps (half thick at 0.8:
    // a half-thickness of thickDepth + 0.4 eps): a thinner deep pocket is
    // mostly a sign error of the convert, which a finer or turned grid
    // resolves differently, and a hard cut made the leaf area jump where a
    // part is near it (a plant's top whorl). A point counts 1 - thickness
    // of its share. The fully thick are grown by R once: where a stalk's cap
    // meets its side no march reaches the deep inside (the cap is within
    // eps of the side), and a disk at a leaf's first R would straddle both.
    // Points outside the model (outliers the filter removed) count nowhere.
    std::vector<double> thickness(points.size(), 0.0);
    std::vector<char> thick(points.size(), 0), skip(points.size(), 0);
    parallelPhase(interrupter, "Grading thick points", points.size(), 1024, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) {
            const Vec3& n = normal[i];
            if (n.squaredNorm() == 0) continue;
            const double run = std::max(model.deepRun(points[i], n), model.deepRun(points[i], -n));
            thickness[i] = std::clamp((run - 0.4) / 0.8, 0.0, 1.0);
            thick[i] = thickness[i] >= 0.5;
        }
    });
    parallelPhase(interrupter, "Grading thick points", points.size(), 4096, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) skip[i] = thickness[i] >= 1.0 || !model.inside(points[i]);
    });
    std::vector<Vec3> fullyThick;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (thickness[i] >= 1.0) fullyThick.push_back(points[i]);
    if (!fullyThick.empty()) {
        // each point asks whether a fully thick one lies within R (a point
        // of its own: no two threads write one flag)
        const PointIndex thickIndex = serialPhase(interrupter, "Indexing the points",
                                                  [&] { return PointIndex(std::move(fullyThick), radius); });
        parallelPhase(interrupter, "Grading thick points", points.size(), 2048, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i != end; ++i)
                if (!skip[i] && thickIndex.anyWithin(points[i], radius)) skip[i] = 1;
        });
    }

    // Each thin point belongs to the component of the nearest moved vertex.
    std::vector<Vec3> medial;
    medial.reserve(vertices.size());
    for (const SheetVertex& v : vertices) medial.push_back(v.medial);
    const PointIndex vertexIndex = serialPhase(interrupter, "Indexing the points", [&] { return PointIndex(std::move(medial), eps); });
    std::vector<Vec3> thin, thinNormal;
    std::vector<double> thinSpread, thinWeight;
    std::vector<int> thinLabel;
    for (std::size_t i = 0; i < points.size(); ++i) {
        if (skip[i] || normal[i].squaredNorm() == 0) continue;
        thin.push_back(points[i]);
        thinNormal.push_back(normal[i]);
        thinSpread.push_back(spread[i]);
        thinWeight.push_back(1.0 - thickness[i]);
    }
    out.thinPoints = thin.size();
    if (thin.empty()) return out;
    thinLabel.resize(thin.size());
    parallelPhase(interrupter, "Labelling thin points", thin.size(), 4096, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) thinLabel[i] = vertices[vertexIndex.nearest(thin[i]).first].component;
    });

    // The density disks must reach neither past an edge nor into a thick part.
    std::vector<Vec3> edge;
    for (std::size_t i = 0; i < points.size(); ++i)
        if ((boundary[i] && !skip[i]) || thick[i]) edge.push_back(points[i]);

    std::vector<double> sorted = thinSpread;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    out.noise = sorted[sorted.size() / 2];
    // Noise blurs a leaf's edge over ~2 sigma each way, and the edge points
    // are the outermost ones, ~2.5 sigma out: a disk has the full density
    // where it stays 4.5 sigma inside them. Its cylinder is as high as the
    // model's slab: points within eps across are one sheet to the model
    // (two layers of a scan, one each side of a leaf, are counted both in
    // the leaf's points and in its density).
    const double margin = radius + 4.5 * out.noise;
    const double slab = std::max(eps, 4.5 * out.noise);
    const double reach = std::sqrt(radius * radius + slab * slab);
    const PointIndex edgeIndex = serialPhase(interrupter, "Indexing the points", [&] { return PointIndex(std::move(edge), margin); });
    const PointIndex thinIndex = serialPhase(interrupter, "Indexing the points", [&] { return PointIndex(thin, reach); });

    // The area per point where the disk lies on the sheet, from the n
    // neighbours in its cylinder: pi R^2 / (n + 1). For points scattered at
    // random (Poisson, density rho, lambda = rho pi R^2 neighbours expected)
    // its mean is (1 - e^-lambda) / rho, where pi R^2 / n would overestimate
    // 1 / rho by ~1 / lambda.
    const double disk = kPi * radius * radius;
    std::vector<double> cell(thin.size(), -1.0);  // < 0: not interior
    parallelPhase(interrupter, "Measuring the point density", thin.size(), 1024, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i != end; ++i) {
            const Vec3& p = thin[i];
            if (edgeIndex.anyWithin(p, margin)) continue;
            int count = 0;
            thinIndex.visit(p, reach, [&](std::uint32_t j, const Vec3& q, double d2) {
                const double h = thinNormal[i].dot(q - p);
                count += j != i && std::abs(h) <= slab && d2 - h * h <= radius * radius;
                return true;
            });
            cell[i] = disk / (count + 1);
        }
    });
    std::vector<Vec3> interior;
    std::vector<double> interiorCell;
    double cellSum = 0;
    for (std::size_t i = 0; i < thin.size(); ++i)
        if (cell[i] > 0) {
            interior.push_back(thin[i]);
            interiorCell.push_back(cell[i]);
            cellSum += cell[i];
        }
    out.interiorPoints = interior.size();
    if (interior.empty()) return out;  // no sheet wider than 2 margin: nothing to count against
    out.meanDensity = double(interior.size()) / cellSum;
    const PointIndex interiorIndex = serialPhase(interrupter, "Indexing the points", [&] {
        // cells twice the reach of the kSmoothing nearest at that density:
        // the points near an edge look farther (measured: as fast as a
        // kd-tree, and 20% faster than cells of the reach itself)
        return PointIndex(std::move(interior), 2 * std::sqrt(double(kSmoothing) / (kPi * out.meanDensity)));
    });

    // Every thin point stands for the mean area per point of the nearest
    // interior points (the density varies across a real scan).
    std::vector<double> share(thin.size(), 0.0);
    parallelPhase(interrupter, "Sharing the density out", thin.size(), 1024, [&](std::size_t begin, std::size_t end) {
        Neighbours nb;
        double guess = 0;  // the last point's distance
        for (std::size_t i = begin; i != end; ++i) {
            guess = interiorIndex.nearestWithin(thin[i], kSmoothing, 1.05 * guess, nb);
            double sum = 0;
            for (const auto& [j, d2] : nb) sum += interiorCell[j];
            share[i] = sum / double(nb.size());
        }
    });
    for (std::size_t i = 0; i < thin.size(); ++i) out.area[std::size_t(thinLabel[i])] += thinWeight[i] * share[i];
    return out;
}

}  // namespace cloudsdf::detail
