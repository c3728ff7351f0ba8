// Mesh files read here, not through OpenMesh (docs/hardening.md): fuzzing
// (issue 16) made OpenMesh's readers abort on an assertion (OBJ "f /1"),
// SEGV in its PLY probe, print without end on a PLY header without
// end_header, grow past 2.3 GB on an OFF face of length 2e9 or a PLY claiming
// 2^40 faces, and drop out-of-range face indices silently. These readers take
// only what `area` and `eval` need (positions and polygons), check every
// count against the bytes present before anything grows, and every index
// against the vertices. PLY lives in src/io.cpp with the cloud reader.
#include "detail/mesh_read.h"

#include "cloudsdf/error.h"
#include "detail/words.h"
#include "detail/read_bytes.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

namespace cloudsdf::detail {
namespace {

constexpr int64_t kMaxIndex = std::numeric_limits<int>::max() - 1;




struct Lines {
    std::string_view data;
    size_t pos = 0, lineNo = 0;
    bool next(std::string_view& line) {
        if (pos >= data.size()) return false;
        size_t end = data.find('\n', pos);
        if (end == std::string_view::npos) end = data.size();
        line = data.substr(pos, end - pos);
        pos = end + 1;
        ++lineNo;
        return true;
    }
};

bool parseInt(std::string_view word, int64_t& v) {
    if (!word.empty() && word[0] == '+') word.remove_prefix(1);
    const auto r = std::from_chars(word.data(), word.data() + word.size(), v);
    return r.ec == std::errc() && r.ptr == word.data() + word.size() && !word.empty();
}

void fan(const std::vector<int64_t>& ring, TriangleMesh& mesh) {
    for (size_t k = 2; k < ring.size(); ++k)
        mesh.triangles.push_back({int(ring[0]), int(ring[k - 1]), int(ring[k])});
}

void checkIndices(const std::string& path, const TriangleMesh& mesh) {
    for (const auto& t : mesh.triangles)
        for (const int i : t)
            if (i < 0 || size_t(i) >= mesh.vertices.size())
                throw InputError(path + ": a face refers to vertex " + std::to_string(i) +
                                 " (from 0), but the file has " +
                                 std::to_string(mesh.vertices.size()) + " vertices");
}

// --- OBJ ----------------------------------------------------------------------

TriangleMesh readObj(const std::string& path, std::string_view data) {
    TriangleMesh mesh;
    Lines cur{data};
    std::string_view line;
    std::vector<std::string_view> words;
    std::vector<int64_t> ring;
    while (cur.next(line)) {
        splitWords(line, words);
        if (words.empty() || words[0][0] == '#') continue;
        const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
        if (words[0] == "v") {
            if (words.size() < 4) throw InputError(at() + "a vertex needs x y z");
            Vec3 p;
            for (int a = 0; a < 3; ++a)
                if (!parseNumber(words[1 + a], p[a]))
                    throw InputError(at() + "'" + clipWord(words[1 + a]) + "' is not a number");
            if (mesh.vertices.size() >= size_t(kMaxIndex)) throw InputError(at() + "too many vertices");
            mesh.vertices.push_back(p);
        } else if (words[0] == "f") {
            if (words.size() < 4) throw InputError(at() + "a face needs at least 3 vertices");
            ring.clear();
            for (size_t k = 1; k < words.size(); ++k) {
                // v, v/vt, v//vn or v/vt/vn: the position index comes first.
                const std::string_view ref = words[k].substr(0, words[k].find('/'));
                int64_t i = 0;
                if (!parseInt(ref, i) || i == 0)
                    throw InputError(at() + "bad face vertex '" + clipWord(words[k]) + "'");
                // 1-based; negative counts back from the last vertex so far.
                const int64_t n = int64_t(mesh.vertices.size());
                const int64_t index = i > 0 ? i - 1 : n + i;
                if (index < 0 || index > kMaxIndex)
                    throw InputError(at() + "face vertex '" + clipWord(words[k]) +
                                     "' is out of range (" + std::to_string(n) + " vertices so far)");
                ring.push_back(index);
            }
            fan(ring, mesh);
        }
        // vt, vn, o, g, s, usemtl, mtllib, l, p ...: not needed.
    }
    return mesh;
}

// --- OFF ----------------------------------------------------------------------

TriangleMesh readOff(const std::string& path, std::string_view data) {
    Lines cur{data};
    std::string_view line;
    std::vector<std::string_view> words;
    // The next line with content; comments start with '#'.
    const auto next = [&] {
        while (cur.next(line)) {
            const size_t hash = line.find('#');
            if (hash != std::string_view::npos) line = line.substr(0, hash);
            splitWords(line, words);
            if (!words.empty()) return true;
        }
        return false;
    };
    if (!next() || words[0].size() < 3 || words[0].substr(words[0].size() - 3) != "OFF")
        throw InputError(path + ": not an OFF file (the first word is not OFF)");
    if (words[0] != "OFF" && words[0] != "COFF" && words[0] != "NOFF" && words[0] != "CNOFF")
        throw InputError(path + ": unsupported OFF variant '" + clipWord(words[0]) + "'");
    if (words.size() > 1 && words[1] == "BINARY")
        throw InputError(path + ": binary OFF is not supported");
    std::vector<std::string_view> counts(words.begin() + 1, words.end());
    if (counts.empty()) {
        if (!next()) throw InputError(path + ": truncated: no vertex and face counts");
        counts = words;
    }
    int64_t nv = 0, nf = 0;
    if (counts.size() < 2 || !parseInt(counts[0], nv) || !parseInt(counts[1], nf) || nv < 0 || nf < 0)
        throw InputError(path + ": line " + std::to_string(cur.lineNo) +
                         ": expected the vertex, face and edge counts");
    // Each vertex and face takes a line of at least 6 bytes ("0 0 0\n"): a
    // count the file cannot hold fails before anything is allocated.
    const uint64_t room = data.size() / 6 + 1;
    if (uint64_t(nv) > room || uint64_t(nf) > room || nv > kMaxIndex)
        throw InputError(path + ": truncated: the header declares " + std::to_string(nv) +
                         " vertices and " + std::to_string(nf) + " faces, the file has " +
                         std::to_string(data.size()) + " bytes");
    TriangleMesh mesh;
    mesh.vertices.reserve(size_t(nv));
    for (int64_t i = 0; i < nv; ++i) {
        if (!next())
            throw InputError(path + ": truncated: the header declares " + std::to_string(nv) +
                             " vertices, the file holds " + std::to_string(i));
        const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
        if (words.size() < 3) throw InputError(at() + "a vertex needs x y z");
        Vec3 p;
        for (int a = 0; a < 3; ++a)
            if (!parseNumber(words[a], p[a]))
                throw InputError(at() + "'" + clipWord(words[a]) + "' is not a number");
        mesh.vertices.push_back(p);
    }
    std::vector<int64_t> ring;
    for (int64_t f = 0; f < nf; ++f) {
        if (!next())
            throw InputError(path + ": truncated: the header declares " + std::to_string(nf) +
                             " faces, the file holds " + std::to_string(f));
        const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
        int64_t n = 0;
        if (!parseInt(words[0], n) || n < 3 || uint64_t(n) > words.size() - 1)
            throw InputError(at() + "face " + std::to_string(f) + " has a bad vertex count '" +
                             clipWord(words[0]) + "' (" + std::to_string(words.size() - 1) +
                             " values follow)");
        ring.clear();
        for (int64_t k = 0; k < n; ++k) {
            int64_t i = 0;
            if (!parseInt(words[1 + k], i) || i < 0 || i >= nv)
                throw InputError(at() + "face " + std::to_string(f) + ": vertex index '" +
                                 clipWord(words[1 + k]) + "' is not in 0 .. " + std::to_string(nv - 1));
            ring.push_back(i);
        }
        fan(ring, mesh);
    }
    return mesh;
}

// --- STL ----------------------------------------------------------------------

TriangleMesh readBinaryStl(std::string_view data, uint32_t n) {
    TriangleMesh mesh;
    mesh.vertices.reserve(size_t(n) * 3);
    mesh.triangles.reserve(n);
    for (uint32_t t = 0; t < n; ++t) {
        const char* facet = data.data() + 84 + size_t(t) * 50 + 12;  // past the normal
        for (int k = 0; k < 3; ++k) {
            float xyz[3];
            std::memcpy(xyz, facet + 12 * k, 12);
            mesh.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
        }
        const int first = int(3 * t);
        mesh.triangles.push_back({first, first + 1, first + 2});
    }
    return mesh;
}

TriangleMesh readStl(const std::string& path, std::string_view data) {
    // Binary: an 80-byte header, uint32 count, 50 bytes per triangle. Some
    // writers start binary headers with "solid", so the size decides first.
    if (data.size() >= 84) {
        uint32_t n = 0;
        std::memcpy(&n, data.data() + 80, 4);
        if (data.size() == 84 + uint64_t(n) * 50) {
            if (uint64_t(n) * 3 > uint64_t(kMaxIndex)) throw InputError(path + ": too many triangles");
            return readBinaryStl(data, n);
        }
        if (data.substr(0, 5) != "solid")
            throw InputError(path + ": binary STL declares " + std::to_string(n) +
                             " triangles (" + std::to_string(84 + uint64_t(n) * 50) +
                             " bytes), the file has " + std::to_string(data.size()) + " bytes");
    }
    if (data.substr(0, 5) != "solid")
        throw InputError(path + ": not an STL file (too short for binary, no 'solid' line)");
    TriangleMesh mesh;
    Lines cur{data};
    std::string_view line;
    std::vector<std::string_view> words;
    std::vector<int64_t> ring;
    bool inLoop = false;
    while (cur.next(line)) {
        splitWords(line, words);
        if (words.empty()) continue;
        const auto at = [&] { return path + ": line " + std::to_string(cur.lineNo) + ": "; };
        if (words[0] == "outer") {
            if (inLoop) throw InputError(at() + "'outer loop' inside a loop");
            inLoop = true;
            ring.clear();
        } else if (words[0] == "vertex") {
            if (!inLoop) throw InputError(at() + "a vertex outside 'outer loop'");
            if (words.size() != 4) throw InputError(at() + "a vertex needs x y z");
            Vec3 p;
            for (int a = 0; a < 3; ++a)
                if (!parseNumber(words[1 + a], p[a]))
                    throw InputError(at() + "'" + clipWord(words[1 + a]) + "' is not a number");
            if (mesh.vertices.size() >= size_t(kMaxIndex)) throw InputError(at() + "too many vertices");
            ring.push_back(int64_t(mesh.vertices.size()));
            mesh.vertices.push_back(p);
        } else if (words[0] == "endloop") {
            if (!inLoop || ring.size() < 3)
                throw InputError(at() + "a facet needs 3 vertices in its loop");
            fan(ring, mesh);
            inLoop = false;
        }
        // solid, facet normal, endfacet, endsolid: nothing to keep.
    }
    if (inLoop) throw InputError(path + ": truncated: a facet's loop is not closed");
    return mesh;
}

}  // namespace

TriangleMesh readMeshBytes(const std::string& path, std::string_view data, const std::string& ext) {
    if (data.empty()) throw InputError(path + ": empty file");
    TriangleMesh mesh = ext == ".obj"   ? readObj(path, data)
                        : ext == ".off" ? readOff(path, data)
                        : ext == ".stl" ? readStl(path, data)
                        : ext == ".ply" ? readPlyMesh(path, data)
                                        : throw InputError(path + ": unknown mesh extension '" + ext + "'");
    checkIndices(path, mesh);
    for (size_t i = 0; i < mesh.vertices.size(); ++i)
        if (!mesh.vertices[i].allFinite())
            throw InputError(path + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
    return mesh;
}

}  // namespace cloudsdf::detail
