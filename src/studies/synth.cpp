// Synthetic shapes with known truth (see synth.h): the five shapes, their
// sampling and their distance functions. The ideal volume is built in
// synth_volume.cpp, the truth written in synth_truth.cpp.
#include "cloudsdf/synth.h"

#include "cloudsdf/error.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>

namespace cloudsdf {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMaxPoints = 5e7;

// Platform-independent random numbers: mt19937_64 is fully specified by the
// standard, the distributions of <random> are not, so they are done here.
class Random {
public:
    explicit Random(std::uint64_t seed) : engine_(seed) {}
    double uniform() { return double(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
    double uniform(double a, double b) { return a + (b - a) * uniform(); }
    double normal() {
        if (hasSpare_) {
            hasSpare_ = false;
            return spare_;
        }
        double u1 = uniform();
        while (u1 <= 0.0) u1 = uniform();
        const double u2 = uniform();
        const double r = std::sqrt(-2.0 * std::log(u1));
        spare_ = r * std::sin(2 * kPi * u2);
        hasSpare_ = true;
        return r * std::cos(2 * kPi * u2);
    }

private:
    std::mt19937_64 engine_;
    bool hasSpare_ = false;
    double spare_ = 0;
};

void checkSampling(const ScanSettings& s, double area) {
    if (!(s.density > 0) || !std::isfinite(s.density))
        throw ValueError("density must be positive, got " + std::to_string(s.density));
    if (!(s.noise >= 0) || !std::isfinite(s.noise))
        throw ValueError("noise must be >= 0, got " + std::to_string(s.noise));
    if (s.density * area > kMaxPoints)
        throw ValueError("density " + std::to_string(s.density) + " gives " +
                         std::to_string(s.density * area) + " points (at most 5e7)");
}

std::size_t countFor(double density, double area) {
    return std::size_t(std::llround(density * area));
}

void addNoise(PointCloud& points, double sigma, Random& rng) {
    if (sigma <= 0) return;
    for (Vec3& p : points) p += sigma * Vec3(rng.normal(), rng.normal(), rng.normal());
}

// A one-part shape's cloud: round(density * area) draws of `point`, then
// the noise, all from one stream seeded with settings.seed.
template <class Draw>
PointCloud sampleOnePart(const ScanSettings& s, double area, Draw point) {
    checkSampling(s, area);
    Random rng(s.seed);
    PointCloud pts(countFor(s.density, area));
    for (Vec3& p : pts) p = point(rng);
    addNoise(pts, s.noise, rng);
    return pts;
}

void checkPositive(double v, const char* what) {
    if (!(v > 0) || !std::isfinite(v))
        throw ValueError(std::string(what) + " must be positive, got " + std::to_string(v));
}

// Gauss-Legendre nodes and weights on [-1, 1], 10 points.
constexpr std::array<double, 10> kGlX = {
    -0.9739065285171717, -0.8650633666889845, -0.6794095682990244, -0.4333953941292472,
    -0.1488743389816312, 0.1488743389816312,  0.4333953941292472,  0.6794095682990244,
    0.8650633666889845,  0.9739065285171717};
constexpr std::array<double, 10> kGlW = {
    0.0666713443086881, 0.1494513491505806, 0.2190863625159820, 0.2692667193099963,
    0.2955242247147529, 0.2955242247147529, 0.2692667193099963, 0.2190863625159820,
    0.1494513491505806, 0.0666713443086881};

// Closest distance from p to triangle abc (Ericson, Real-Time Collision Detection 5.1.5).
double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return ap.norm();
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return bp.norm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + ab * (d1 / (d1 - d3)))).norm();
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return cp.norm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + ac * (d2 / (d2 - d6)))).norm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return (p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).norm();
    const double denom = 1.0 / (va + vb + vc);
    return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

double boxDistance(const Vec3& x, const Vec3& half) {
    const Vec3 q = x.cwiseAbs() - half;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Capped cylinder around the z axis, z in [z0, z1].
double cylinderDistance(const Vec3& x, double radius, double z0, double z1) {
    const double rho = std::hypot(x[0], x[1]);
    const double zc = 0.5 * (z0 + z1), hh = 0.5 * (z1 - z0);
    const double dr = rho - radius, dz = std::abs(x[2] - zc) - hh;
    return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0)) + std::min(std::max(dr, dz), 0.0);
}

// ---------------------------------------------------------------------------
class Sphere : public Shape {
public:
    explicit Sphere(double r) : r_(r) { checkPositive(r, "sphere radius"); }
    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "sphere";
        t.area = 4 * kPi * r_ * r_;
        t.volume = 4.0 / 3.0 * kPi * r_ * r_ * r_;
        return t;
    }
    PointCloud sample(const ScanSettings& s) const override {
        return sampleOnePart(s, truth().area, [this](Random& rng) {
            const double z = rng.uniform(-1, 1), phi = rng.uniform(0, 2 * kPi);
            const double rho = std::sqrt(std::max(0.0, 1 - z * z));
            return Vec3(r_ * Vec3(rho * std::cos(phi), rho * std::sin(phi), z));
        });
    }
    double distance(const Vec3& x) const override { return x.norm() - r_; }
    std::pair<Vec3, Vec3> bounds() const override {
        return {Vec3::Constant(-r_), Vec3::Constant(r_)};
    }

private:
    double r_;
};

class Torus : public Shape {
public:
    Torus(double R, double r) : R_(R), r_(r) {
        checkPositive(R, "torus major radius");
        checkPositive(r, "torus minor radius");
        if (r >= R) throw ValueError("torus minor radius must be smaller than the major radius");
    }
    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "torus";
        t.area = 4 * kPi * kPi * R_ * r_;
        t.volume = 2 * kPi * kPi * R_ * r_ * r_;
        return t;
    }
    PointCloud sample(const ScanSettings& s) const override {
        return sampleOnePart(s, truth().area, [this](Random& rng) {
            double theta;
            do theta = rng.uniform(0, 2 * kPi);  // area element (R + r cos theta)
            while (rng.uniform() * (R_ + r_) > R_ + r_ * std::cos(theta));
            const double phi = rng.uniform(0, 2 * kPi);
            const double rho = R_ + r_ * std::cos(theta);
            return Vec3(rho * std::cos(phi), rho * std::sin(phi), r_ * std::sin(theta));
        });
    }
    double distance(const Vec3& x) const override {
        return std::hypot(std::hypot(x[0], x[1]) - R_, x[2]) - r_;
    }
    std::pair<Vec3, Vec3> bounds() const override {
        return {Vec3(-R_ - r_, -R_ - r_, -r_), Vec3(R_ + r_, R_ + r_, r_)};
    }

private:
    double R_, r_;
};

class Disk : public Shape {
public:
    explicit Disk(double r) : r_(r) { checkPositive(r, "disk radius"); }
    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "disk";
        t.area = kPi * r_ * r_;
        t.closed = false;
        return t;
    }
    PointCloud sample(const ScanSettings& s) const override {
        return sampleOnePart(s, truth().area, [this](Random& rng) {
            const double rho = r_ * std::sqrt(rng.uniform()), phi = rng.uniform(0, 2 * kPi);
            return Vec3(rho * std::cos(phi), rho * std::sin(phi), 0.0);
        });
    }
    double distance(const Vec3& x) const override {
        const double rho = std::hypot(x[0], x[1]);
        return rho <= r_ ? std::abs(x[2]) : std::hypot(rho - r_, x[2]);
    }
    std::pair<Vec3, Vec3> bounds() const override {
        return {Vec3(-r_, -r_, 0), Vec3(r_, r_, 0)};
    }

private:
    double r_;
};

class Box : public Shape {
public:
    explicit Box(const Vec3& h) : h_(h) {
        for (int i = 0; i < 3; ++i) checkPositive(h[i], "box half extent");
    }
    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "box";
        t.area = 8 * (h_[0] * h_[1] + h_[1] * h_[2] + h_[0] * h_[2]);
        t.volume = 8 * h_[0] * h_[1] * h_[2];
        return t;
    }
    PointCloud sample(const ScanSettings& s) const override {
        checkSampling(s, truth().area);
        Random rng(s.seed);
        PointCloud pts;
        for (int axis = 0; axis < 3; ++axis) {
            const int u = (axis + 1) % 3, v = (axis + 2) % 3;
            const double faceArea = 4 * h_[u] * h_[v];
            for (int side = -1; side <= 1; side += 2) {
                const std::size_t n = countFor(s.density, faceArea);
                for (std::size_t i = 0; i < n; ++i) {
                    Vec3 p;
                    p[axis] = side * h_[axis];
                    p[u] = rng.uniform(-h_[u], h_[u]);
                    p[v] = rng.uniform(-h_[v], h_[v]);
                    pts.push_back(p);
                }
            }
        }
        addNoise(pts, s.noise, rng);
        return pts;
    }
    double distance(const Vec3& x) const override { return boxDistance(x, h_); }
    std::pair<Vec3, Vec3> bounds() const override { return {-h_, h_}; }

private:
    Vec3 h_;
};

// ---------------------------------------------------------------------------
// A ribbon leaf: midrib c(s) a circular arc in the vertical plane of azimuth
// alpha, s in [0, length] arc length; rulings b(s) = cos psi b0 + sin psi N(s)
// with psi = twist * s / length; surface x(s, t) = c(s) + t b(s), |t| <= w(s)/2.
// In the orthonormal frame {T, b, m} the area element is
//     |x_s x x_t| = sqrt((1 + t kappa sin psi)^2 + (t psi')^2).
struct Leaf {
    Vec3 base;            // on the stalk surface
    Vec3 d, b0, up{0, 0, 1};
    double length = 0, width = 0, a = 0, pmax = 1;
    double theta0 = 0, kappa = 0, twist = 0;

    double w(double s) const {
        const double u = s / length;
        return std::max(0.0, width * (1 - u) * (a + u) / pmax);
    }
    double theta(double s) const { return theta0 - kappa * s; }
    double psi(double s) const { return twist * s / length; }
    Vec3 T(double s) const { return std::cos(theta(s)) * d + std::sin(theta(s)) * up; }
    Vec3 N(double s) const { return -std::sin(theta(s)) * d + std::cos(theta(s)) * up; }
    Vec3 midrib(double s) const {
        if (std::abs(kappa) < 1e-12) return base + s * T(0);
        return base + (std::sin(theta0) - std::sin(theta(s))) / kappa * d +
               (std::cos(theta(s)) - std::cos(theta0)) / kappa * up;
    }
    Vec3 ruling(double s) const { return std::cos(psi(s)) * b0 + std::sin(psi(s)) * N(s); }
    Vec3 point(double s, double t) const { return midrib(s) + t * ruling(s); }
    double jacobian(double s, double t) const {
        const double dpsi = twist / length;
        return std::hypot(1 + t * kappa * std::sin(psi(s)), t * dpsi);
    }
    double jacobianMax() const {
        const double t = 0.5 * width;
        return std::hypot(1 + t * std::abs(kappa), t * std::abs(twist) / length);
    }
    // One-sided area: composite Gauss-Legendre, 64 panels x 10 nodes in s,
    // 10 nodes across the width (the integrand is smooth: ~1e-14 relative).
    double area() const {
        const int panels = 64;
        const double h = length / panels;
        double sum = 0;
        for (int p = 0; p < panels; ++p) {
            for (int i = 0; i < 10; ++i) {
                const double s = (p + 0.5) * h + 0.5 * h * kGlX[i];
                const double half = 0.5 * w(s);
                double inner = 0;
                for (int j = 0; j < 10; ++j) inner += kGlW[j] * jacobian(s, half * kGlX[j]);
                sum += 0.5 * h * kGlW[i] * half * inner;
            }
        }
        return sum;
    }
};

class Plant : public Shape {
public:
    explicit Plant(const PlantSettings& ps) : ps_(ps) {
        if (ps.leaves < 1 || ps.leaves > 24)
            throw ValueError("plant leaves must be 1 .. 24, got " + std::to_string(ps.leaves));
        checkPositive(ps.height, "plant height");
        checkPositive(ps.stalkRadius, "stalk radius");
        checkPositive(ps.leafLength, "leaf length");
        checkPositive(ps.leafWidth, "leaf width");
        if (!(ps.baseFraction >= 0 && ps.baseFraction <= 0.9))
            throw ValueError("leaf base fraction must be in [0, 0.9]");
        if (!(ps.jitter >= 0 && ps.jitter <= 0.3)) throw ValueError("jitter must be in [0, 0.3]");
        if (!(std::abs(ps.leafCurvature) < 6)) throw ValueError("leaf curvature must be below 6 rad");
        if (!(std::abs(ps.twist) < 6)) throw ValueError("leaf twist must be below 6 rad");
        if (ps.leafWidth * (std::abs(ps.leafCurvature) + 1e-9) / ps.leafLength >= 1.5)
            throw ValueError("leaves too wide for their curvature (they would fold)");

        z0_ = -0.5 * ps.height;
        z1_ = 0.5 * ps.height;
        const double f = ps.baseFraction;
        const double a = f <= 0 ? 0.0 : ((2 - f) - 2 * std::sqrt(1 - f)) / f;
        Random rng(ps.seed ^ 0x9e3779b97f4a7c15ull);
        const int n = ps.leaves;
        for (int k = 0; k < n; ++k) {
            const double q = n > 1 ? double(k) / (n - 1) : 0.5;  // 0 bottom .. 1 top
            const double j1 = rng.uniform(-1, 1), j2 = rng.uniform(-1, 1), j3 = rng.uniform(-1, 1),
                         j4 = rng.uniform(-1, 1), j5 = rng.uniform(-1, 1), j6 = rng.uniform(-1, 1);
            Leaf leaf;
            const double z = z0_ + ps.height * (0.12 + 0.72 * q + 0.02 * ps.jitter * j1);
            const double alpha = k * (kPi + 0.35) + 0.5 * ps.jitter * j2;
            leaf.d = Vec3(std::cos(alpha), std::sin(alpha), 0);
            leaf.b0 = Vec3(-std::sin(alpha), std::cos(alpha), 0);
            leaf.base = ps.stalkRadius * leaf.d + Vec3(0, 0, z);
            leaf.length = ps.leafLength * (1 - 0.4 * q) * (1 + ps.jitter * j3);
            leaf.width = ps.leafWidth * (0.9 + 0.1 * (1 - q)) * (1 + ps.jitter * j4);
            leaf.a = a;
            leaf.pmax = 0.25 * (1 + a) * (1 + a);
            leaf.theta0 = 0.45 + 0.5 * q + ps.jitter * j5;
            leaf.kappa = ps.leafCurvature * (1 + ps.jitter * j6) / leaf.length;
            leaf.twist = ps.twist * ((k % 2) ? 1.0 : -1.0);
            leaves_.push_back(leaf);
        }
        // Triangulation of the leaves: rulings every <= 2e-3 along the
        // midrib, 8 segments across (rulings are straight; a twisted quad
        // deviates by < 1e-5 from its two triangles).
        for (const Leaf& leaf : leaves_) {
            const int rows = std::max(8, int(std::ceil(leaf.length / 2e-3)));
            const int cols = 8;
            const int first = int(sheet_.vertices.size());
            for (int i = 0; i < rows; ++i) {  // row `rows` is the tip
                const double s = leaf.length * i / rows, half = 0.5 * leaf.w(s);
                for (int j = 0; j <= cols; ++j)
                    sheet_.vertices.push_back(leaf.point(s, -half + 2 * half * j / cols));
            }
            const int tip = int(sheet_.vertices.size());
            sheet_.vertices.push_back(leaf.midrib(leaf.length));
            auto at = [&](int i, int j) { return first + i * (cols + 1) + j; };
            for (int i = 0; i + 1 < rows; ++i)
                for (int j = 0; j < cols; ++j) {
                    sheet_.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
                    sheet_.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
                }
            for (int j = 0; j < cols; ++j)
                sheet_.triangles.push_back({at(rows - 1, j), at(rows - 1, j + 1), tip});
            leafTriangleEnd_.push_back(int(sheet_.triangles.size()));
        }
        // per-leaf bounds for distance queries
        int begin = 0;
        for (int end : leafTriangleEnd_) {
            Vec3 lo = Vec3::Constant(std::numeric_limits<double>::max()), hi = -lo;
            for (int t = begin; t < end; ++t)
                for (int v : sheet_.triangles[t]) {
                    lo = lo.cwiseMin(sheet_.vertices[v]);
                    hi = hi.cwiseMax(sheet_.vertices[v]);
                }
            leafBounds_.push_back({lo, hi});
            begin = end;
        }
    }

    ShapeTruth truth() const override {
        ShapeTruth t;
        t.shape = "plant";
        t.closed = false;
        for (const Leaf& leaf : leaves_) t.leafAreas.push_back(leaf.area());
        for (double a : t.leafAreas) t.leafArea += a;
        const double r = ps_.stalkRadius, h = ps_.height;
        t.stalkArea = 2 * kPi * r * h + 2 * kPi * r * r;
        t.stalkVolume = kPi * r * r * h;
        t.stalkRadius = r;
        t.area = t.leafArea + t.stalkArea;
        t.volume = t.stalkVolume;
        return t;
    }

    PointCloud sample(const ScanSettings& s) const override {
        const ShapeTruth truth = this->truth();
        checkSampling(s, truth.area);
        Random rng(s.seed);
        PointCloud pts;
        pts.reserve(countFor(s.density, truth.area) + 16);
        // stalk: lateral surface, then the two caps
        const double r = ps_.stalkRadius, h = ps_.height;
        const std::size_t lateral = countFor(s.density, 2 * kPi * r * h);
        for (std::size_t i = 0; i < lateral; ++i) {
            const double phi = rng.uniform(0, 2 * kPi), z = rng.uniform(z0_, z1_);
            pts.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
        }
        for (double zc : {z0_, z1_}) {
            const std::size_t cap = countFor(s.density, kPi * r * r);
            for (std::size_t i = 0; i < cap; ++i) {
                const double rho = r * std::sqrt(rng.uniform()), phi = rng.uniform(0, 2 * kPi);
                pts.emplace_back(rho * std::cos(phi), rho * std::sin(phi), zc);
            }
        }
        // leaves: rejection sampling in (s, t) by the area element
        for (std::size_t k = 0; k < leaves_.size(); ++k) {
            const Leaf& leaf = leaves_[k];
            const std::size_t n = countFor(s.density, truth.leafAreas[k]);
            const double jmax = leaf.jacobianMax();
            for (std::size_t i = 0; i < n;) {
                const double sv = rng.uniform(0, leaf.length);
                const double tv = rng.uniform(-0.5, 0.5) * leaf.width;
                const double accept = rng.uniform() * jmax;
                if (std::abs(tv) > 0.5 * leaf.w(sv) || accept > leaf.jacobian(sv, tv)) continue;
                pts.push_back(leaf.point(sv, tv));
                ++i;
            }
        }
        addNoise(pts, s.noise, rng);
        return pts;
    }

    double solidDistance(const Vec3& x) const override {
        return cylinderDistance(x, ps_.stalkRadius, z0_, z1_);
    }

    double distance(const Vec3& x) const override {
        double best = solidDistance(x);
        int begin = 0;
        for (std::size_t k = 0; k < leaves_.size(); ++k) {
            const int end = leafTriangleEnd_[k];
            const auto& [lo, hi] = leafBounds_[k];
            const double boxDist = (x.cwiseMax(lo).cwiseMin(hi) - x).norm();
            if (boxDist < std::abs(best))
                for (int t = begin; t < end; ++t) {
                    const auto& tri = sheet_.triangles[t];
                    const double d = pointTriangleDistance(x, sheet_.vertices[tri[0]],
                                                           sheet_.vertices[tri[1]],
                                                           sheet_.vertices[tri[2]]);
                    if (d < std::abs(best)) best = d;  // leaves are outside the stalk
                }
            begin = end;
        }
        return best;
    }

    TriangleMesh sheetMesh() const override { return sheet_; }

    std::pair<Vec3, Vec3> bounds() const override {
        Vec3 lo(-ps_.stalkRadius, -ps_.stalkRadius, z0_), hi(ps_.stalkRadius, ps_.stalkRadius, z1_);
        for (const auto& [l, h] : leafBounds_) {
            lo = lo.cwiseMin(l);
            hi = hi.cwiseMax(h);
        }
        return {lo, hi};
    }

private:
    PlantSettings ps_;
    double z0_ = 0, z1_ = 0;
    std::vector<Leaf> leaves_;
    TriangleMesh sheet_;
    std::vector<int> leafTriangleEnd_;
    std::vector<std::pair<Vec3, Vec3>> leafBounds_;
};

}  // namespace

std::unique_ptr<Shape> makeSphere(double radius) { return std::make_unique<Sphere>(radius); }
std::unique_ptr<Shape> makeTorus(double R, double r) { return std::make_unique<Torus>(R, r); }
std::unique_ptr<Shape> makeDisk(double radius) { return std::make_unique<Disk>(radius); }
std::unique_ptr<Shape> makeBox(const Vec3& half) { return std::make_unique<Box>(half); }
std::unique_ptr<Shape> makePlant(const PlantSettings& s) { return std::make_unique<Plant>(s); }

std::unique_ptr<Shape> makeShape(const std::string& name) {
    if (name == "sphere") return makeSphere();
    if (name == "torus") return makeTorus();
    if (name == "disk") return makeDisk();
    if (name == "box") return makeBox();
    if (name == "plant") return makePlant();
    throw ValueError("unknown shape \"" + name + "\" (sphere, torus, disk, box, plant)");
}

}  // namespace cloudsdf
