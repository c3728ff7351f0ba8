#pragma once
// NumPy .npz files (a zip archive of .npy arrays), written with libzip: the
// container DeepSDF reads its training samples and normalization parameters
// from (`np.load(f)["pos"]`).
//
//     std::vector<float> pos(4 * n);                      // n x 4, row-major
//     writeNpz("plant.npz", {NpyArray::of("pos", pos, {n, 4})});
//
// Each member is "<name>.npy" in format version 1.0: the magic, a header dict
// {'descr': '<f4', 'fortran_order': False, 'shape': (n, 4), } padded with
// spaces to a multiple of 64 bytes, then the data in C order, little-endian.
// Bytes are a function of the arrays alone: entry times are fixed at
// 1980-01-01 00:00 (what numpy's own savez writes), entry order is the
// argument order, nothing depends on the clock, the host or the time zone.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cloudsdf {

/// Element types an array can have (.npy 'descr').
enum class NpyType { Float32, Float64, Int32, Int64, UInt8 };

/// A view of one array to be stored; it does not own `data`.
struct NpyArray {
    std::string name;                  ///< key in the archive ("pos"; ".npy" is appended)
    NpyType type = NpyType::Float32;
    std::vector<std::size_t> shape;    ///< C order; {} is a 0-d scalar
    const void* data = nullptr;        ///< product(shape) elements, native (little-endian) order

    static NpyArray of(std::string name, const std::vector<float>& v, std::vector<std::size_t> shape);
    static NpyArray of(std::string name, const std::vector<double>& v, std::vector<std::size_t> shape);
    /// 1-D array of the whole vector.
    static NpyArray of(std::string name, const std::vector<float>& v) { return of(std::move(name), v, {v.size()}); }
    static NpyArray of(std::string name, const std::vector<double>& v) { return of(std::move(name), v, {v.size()}); }

    std::size_t elementCount() const;
    std::size_t byteCount() const;
};

/// How members are stored in the zip.
enum class NpzCompression {
    /// Stored, as numpy's savez. The default: float samples barely compress
    /// (about 10% with deflate) and deflate is ~50x slower to write.
    Store,
    /// Deflated, as numpy's savez_compressed.
    Deflate,
};

/// The complete .npy v1.0 header (magic, version, length, dict, padding,
/// '\n') for an array; its size is a multiple of 64.
/// @throw ValueError a header that does not fit v1.0 (more than 65535 bytes)
std::string npyHeader(NpyType type, const std::vector<std::size_t>& shape);

/// Write `arrays` into a new .npz at `path`, atomically (a temporary beside
/// it, renamed into place; nothing is left behind on failure).
/// @throw ValueError  no arrays, an empty or duplicate name, a null data
///                    pointer for a non-empty array
/// @throw IoError     the directory is missing or unwritable, libzip failed
void writeNpz(const std::string& path, const std::vector<NpyArray>& arrays,
              NpzCompression compression = NpzCompression::Store);

}  // namespace cloudsdf
