#include "detail/enclosed_regions.h"

#include "detail/phase.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <array>
#include <atomic>
#include <limits>
#include <numeric>

namespace cloudsdf::detail {

namespace {

using openvdb::Coord;
constexpr int kDim = kLeafDim;
constexpr int kVoxels = kDim * kDim * kDim;
constexpr std::uint16_t kNoComponent = 0xffff;  // a voxel in no component

int offsetOf(int x, int y, int z) { return (x * kDim + y) * kDim + z; }  // LeafNode's layout

// The open voxels of one leaf (f above the wall) in 6-connected components.
LeafLabels labelLeaf(const Leaf& leaf, float openAbove) {
    LeafLabels out;
    const float* v = leaf.buffer().data();
    int open = 0;
    for (int i = 0; i < kVoxels; ++i) open += v[i] > openAbove;
    if (open == 0) return out;
    out.count = 1;
    if (open == kVoxels) return out;
    out.label.assign(kVoxels, kNoComponent);
    std::uint16_t next = 0;
    std::array<std::uint16_t, kVoxels> stack;
    for (int seed = 0; seed < kVoxels; ++seed) {
        if (!(v[seed] > openAbove) || out.label[seed] != kNoComponent) continue;
        int top = 0;
        stack[top++] = std::uint16_t(seed);
        out.label[seed] = next;
        while (top > 0) {
            const int i = stack[--top];
            const int x = i >> 6, y = (i >> 3) & 7, z = i & 7;
            const int nb[6][3] = {{x - 1, y, z}, {x + 1, y, z}, {x, y - 1, z},
                                  {x, y + 1, z}, {x, y, z - 1}, {x, y, z + 1}};
            for (const auto& c : nb) {
                if (c[0] < 0 || c[0] >= kDim || c[1] < 0 || c[1] >= kDim || c[2] < 0 || c[2] >= kDim) continue;
                const int j = offsetOf(c[0], c[1], c[2]);
                if (v[j] > openAbove && out.label[j] == kNoComponent) {
                    out.label[j] = next;
                    stack[top++] = std::uint16_t(j);
                }
            }
        }
        ++next;
    }
    out.count = next;
    return out;
}

// Face voxels: for axis a and side (0: low, 1: high), the 64 offsets.
std::array<int, 64> faceOffsets(int axis, int side) {
    std::array<int, 64> out{};
    const int w = side ? kDim - 1 : 0;
    int n = 0;
    for (int u = 0; u < kDim; ++u)
        for (int v = 0; v < kDim; ++v) {
            int c[3];
            c[axis] = w;
            c[(axis + 1) % 3] = u;
            c[(axis + 2) % 3] = v;
            out[n++] = offsetOf(c[0], c[1], c[2]);
        }
    return out;
}

}  // namespace

Lattice::Lattice(const std::vector<Leaf*>& leaves, std::uint32_t& emptyCount) {
    Coord mn = leaves.front()->origin(), mx = mn;
    for (const Leaf* l : leaves) {
        mn.minComponent(l->origin());
        mx.maxComponent(l->origin());
    }
    lo = Coord(mn.x() / kDim, mn.y() / kDim, mn.z() / kDim);  // origins are multiples of 8
    nx = (mx.x() - mn.x()) / kDim + 3;
    ny = (mx.y() - mn.y()) / kDim + 3;
    nz = (mx.z() - mn.z()) / kDim + 3;
    leaf.assign(std::size_t(nx) * ny * nz, -1);
    for (std::size_t n = 0; n < leaves.size(); ++n) {
        const Coord c = cellOf(leaves[n]->origin());
        leaf[cell(c.x(), c.y(), c.z())] = std::int32_t(n);
    }
    // components of the empty cells, by a flood from each unlabelled one
    empty.assign(leaf.size(), 0);
    std::vector<char> seen(leaf.size(), 0);
    std::vector<std::size_t> stack;
    emptyCount = 0;
    for (std::size_t s = 0; s < leaf.size(); ++s) {
        if (leaf[s] >= 0 || seen[s]) continue;
        seen[s] = 1;
        stack.push_back(s);
        while (!stack.empty()) {
            const std::size_t c = stack.back();
            stack.pop_back();
            empty[c] = emptyCount;
            const int i = int(c / (std::size_t(ny) * nz)), j = int(c / nz % ny), k = int(c % nz);
            const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                                  {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
            for (const auto& q : nb) {
                if (q[0] < 0 || q[0] >= nx || q[1] < 0 || q[1] >= ny || q[2] < 0 || q[2] >= nz) continue;
                const std::size_t d = cell(q[0], q[1], q[2]);
                if (leaf[d] < 0 && !seen[d]) {
                    seen[d] = 1;
                    stack.push_back(d);
                }
            }
        }
        ++emptyCount;
    }
}

Regions::Regions(const std::vector<Leaf*>& leaves, const Lattice& lattice, std::uint32_t emptyCount,
        float openAbove, openvdb::util::NullInterrupter* interrupter)
    : leaves_(leaves), lattice_(lattice), openAbove_(openAbove), labels_(leaves.size()) {
    parallelPhase(interrupter, "Enclosed regions: labels", leaves.size(), 16, [&](std::size_t b, std::size_t e) {
        for (std::size_t n = b; n < e; ++n) labels_[n] = labelLeaf(*leaves[n], openAbove);
    });
    std::uint32_t ids = emptyCount;
    for (LeafLabels& l : labels_) {
        l.first = ids;
        ids += l.count;
    }
    parent_.resize(ids);
    std::iota(parent_.begin(), parent_.end(), 0u);
    {
        const PhaseScope phase(interrupter, "Enclosed regions: union");
        joinAcrossFaces();
    }
    outside_ = parent_[lattice.empty[lattice.cell(0, 0, 0)]];
}

std::size_t Regions::fill(double eps, float band, float deeper, openvdb::util::NullInterrupter* interrupter) {
    // each region's largest value: per leaf component (in parallel), then
    // per root (the largest of floats: the same in any order)
    constexpr float kNone = -std::numeric_limits<float>::infinity();
    std::vector<float> componentPeak(parent_.size(), kNone);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves_.size(), 64), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t n = r.begin(); n != r.end(); ++n) {
            if (labels_[n].count == 0) continue;
            const float* v = leaves_[n]->buffer().data();
            float* p = &componentPeak[labels_[n].first];  // this leaf's own ids
            for (int i = 0; i < kVoxels; ++i)
                if (v[i] > openAbove_) p[labels_[n].at(i)] = std::max(p[labels_[n].at(i)], v[i]);
        }
    });
    std::vector<float> peak(parent_.size(), kNone);
    for (std::size_t id = 0; id < parent_.size(); ++id)
        if (componentPeak[id] != kNone) peak[parent_[id]] = std::max(peak[parent_[id]], componentPeak[id]);
    std::vector<std::size_t> flipped(leaves_.size(), 0);
    parallelPhase(interrupter, "Enclosed regions: fill", leaves_.size(), 16, [&](std::size_t b, std::size_t e) {
        for (std::size_t n = b; n < e; ++n) {
            if (labels_[n].count == 0) continue;
            Leaf& leaf = *leaves_[n];
            for (int i = 0; i < kVoxels; ++i) {
                if (!open(n, i) || !enclosed(n, i)) continue;
                if (!(peak[parent_[labels_[n].first + labels_[n].at(i)]] > deeper)) continue;
                const float g = -leaf.getValue(i) - float(2 * eps);
                if (g > -band) leaf.setValueOn(i, g);
                else leaf.setValueOff(i, -band);
                ++flipped[n];
            }
        }
    });
    return std::accumulate(flipped.begin(), flipped.end(), std::size_t(0));
}


namespace {

// Union-find that threads share: a link goes from the larger root to the
// smaller, by compare-and-swap, so every path descends and each component's
// root is its smallest id, whatever order the links came in: the labels
// the serial union gave (it too let the smaller root win).
struct SharedUnion {
    std::vector<std::atomic<std::uint32_t>> parent;
    explicit SharedUnion(std::size_t n) : parent(n) {
        for (std::size_t i = 0; i < n; ++i) parent[i].store(std::uint32_t(i), std::memory_order_relaxed);
    }
    std::uint32_t find(std::uint32_t a) {
        for (;;) {
            const std::uint32_t p = parent[a].load(std::memory_order_relaxed);
            if (p == a) return a;
            // halving: a's parent becomes its grandparent, still an ancestor
            const std::uint32_t g = parent[p].load(std::memory_order_relaxed);
            std::uint32_t expected = p;
            if (g != p) parent[a].compare_exchange_weak(expected, g, std::memory_order_relaxed);
            a = g;
        }
    }
    void join(std::uint32_t a, std::uint32_t b) {
        for (;;) {
            a = find(a);
            b = find(b);
            if (a == b) return;
            if (a > b) std::swap(a, b);
            std::uint32_t expected = b;  // b still a root: hang it under a
            if (parent[b].compare_exchange_strong(expected, a, std::memory_order_relaxed)) return;
        }
    }
};

}  // namespace

void Regions::joinAcrossFaces() {
    std::array<std::array<int, 64>, 6> faces;
    for (int a = 0; a < 3; ++a)
        for (int side = 0; side < 2; ++side) faces[a * 2 + side] = faceOffsets(a, side);
    SharedUnion regions(parent_.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves_.size(), 64), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t n = r.begin(); n != r.end(); ++n) {
            const LeafLabels& L = labels_[n];
            if (L.count == 0) continue;
            const Coord c = lattice_.cellOf(leaves_[n]->origin());
            for (int a = 0; a < 3; ++a)
                for (int side = 0; side < 2; ++side) {
                    Coord q = c;
                    q[a] += side ? 1 : -1;
                    const std::size_t qc = lattice_.cell(q.x(), q.y(), q.z());
                    const std::array<int, 64>& mine = faces[a * 2 + side];
                    const std::int32_t m = lattice_.leaf[qc];
                    if (m < 0) {
                        for (int f : mine)
                            if (open(n, f)) regions.join(L.first + L.at(f), lattice_.empty[qc]);
                    } else if (side == 1 && labels_[m].count > 0) {
                        const LeafLabels& M = labels_[m];
                        const std::array<int, 64>& theirs = faces[a * 2];
                        for (int f = 0; f < 64; ++f)
                            if (open(n, mine[f]) && open(std::size_t(m), theirs[f]))
                                regions.join(L.first + L.at(mine[f]), M.first + M.at(theirs[f]));
                    }
                }
        }
    });
    // every id to its root: read-only from here
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, parent_.size(), 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) parent_[i] = regions.find(std::uint32_t(i));
    });
}

}  // namespace cloudsdf::detail
