#include "cloudsdf/npz.h"

#include "cloudsdf/atomic_file.h"
#include "cloudsdf/error.h"

#include <zip.h>

#include <memory>
#include <set>

namespace cloudsdf {

namespace {

const char* descr(NpyType type) {
    switch (type) {
    case NpyType::Float32: return "<f4";
    case NpyType::Float64: return "<f8";
    case NpyType::Int32: return "<i4";
    case NpyType::Int64: return "<i8";
    case NpyType::UInt8: return "|u1";
    }
    return "<f4";
}

std::size_t itemSize(NpyType type) {
    switch (type) {
    case NpyType::Float32: case NpyType::Int32: return 4;
    case NpyType::Float64: case NpyType::Int64: return 8;
    case NpyType::UInt8: return 1;
    }
    return 4;
}

struct ZipCloser {
    void operator()(zip_t* z) const { if (z) zip_discard(z); }
};

// 1980-01-01 00:00:00 in MS-DOS format, what numpy's savez writes.
constexpr zip_uint16_t kDosTime = 0;
constexpr zip_uint16_t kDosDate = (0 << 9) | (1 << 5) | 1;

}  // namespace

NpyArray NpyArray::of(std::string name, const std::vector<float>& v, std::vector<std::size_t> shape) {
    NpyArray a{std::move(name), NpyType::Float32, std::move(shape), v.data()};
    if (a.elementCount() != v.size())
        throw ValueError("npz array '" + a.name + "': shape does not match " +
                         std::to_string(v.size()) + " elements");
    return a;
}

NpyArray NpyArray::of(std::string name, const std::vector<double>& v, std::vector<std::size_t> shape) {
    NpyArray a{std::move(name), NpyType::Float64, std::move(shape), v.data()};
    if (a.elementCount() != v.size())
        throw ValueError("npz array '" + a.name + "': shape does not match " +
                         std::to_string(v.size()) + " elements");
    return a;
}

std::size_t NpyArray::elementCount() const {
    std::size_t n = 1;
    for (std::size_t s : shape) n *= s;
    return n;
}

std::size_t NpyArray::byteCount() const { return elementCount() * itemSize(type); }

std::string npyHeader(NpyType type, const std::vector<std::size_t>& shape) {
    std::string dict = std::string("{'descr': '") + descr(type) +
                       "', 'fortran_order': False, 'shape': (";
    for (std::size_t i = 0; i < shape.size(); ++i) {
        if (i) dict += ", ";
        dict += std::to_string(shape[i]);
    }
    if (shape.size() == 1) dict += ",";  // a Python 1-tuple
    dict += "), }";
    // magic (6) + version (2) + header length (2) + dict + padding + '\n'
    const std::size_t unpadded = 10 + dict.size() + 1;
    const std::size_t total = (unpadded + 63) / 64 * 64;
    dict.append(total - unpadded, ' ');
    dict += '\n';
    const std::size_t headerLength = dict.size();
    if (headerLength > 65535) throw ValueError("npy header too long for format 1.0");
    std::string out("\x93NUMPY\x01\x00", 8);
    out += static_cast<char>(headerLength & 0xff);
    out += static_cast<char>((headerLength >> 8) & 0xff);
    out += dict;
    return out;
}

void writeNpz(const std::string& path, const std::vector<NpyArray>& arrays,
              NpzCompression compression) {
    if (arrays.empty()) throw ValueError(path + ": an npz needs at least one array");
    std::set<std::string> names;
    for (const NpyArray& a : arrays) {
        if (a.name.empty()) throw ValueError(path + ": npz array with an empty name");
        if (!names.insert(a.name).second)
            throw ValueError(path + ": npz array name '" + a.name + "' used twice");
        if (!a.data && a.elementCount() > 0)
            throw ValueError(path + ": npz array '" + a.name + "' has no data");
    }

    AtomicFile out(path);
    int error = 0;
    std::unique_ptr<zip_t, ZipCloser> archive(
        zip_open(out.tempPath().c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error));
    if (!archive) {
        zip_error_t ze;
        zip_error_init_with_code(&ze, error);
        const std::string msg = zip_error_strerror(&ze);
        zip_error_fini(&ze);
        throw IoError(path + ": cannot create zip: " + msg);
    }
    auto fail = [&](const std::string& what) {
        throw IoError(path + ": " + what + ": " + zip_strerror(archive.get()));
    };

    // Headers must outlive zip_close (libzip reads the fragments then).
    std::vector<std::string> headers;
    headers.reserve(arrays.size());
    for (const NpyArray& a : arrays) {
        headers.push_back(npyHeader(a.type, a.shape));
        zip_buffer_fragment_t fragments[2];
        zip_uint64_t count = 0;
        fragments[count++] = {reinterpret_cast<zip_uint8_t*>(headers.back().data()),
                              headers.back().size()};
        if (a.byteCount() > 0)
            fragments[count++] = {const_cast<zip_uint8_t*>(static_cast<const zip_uint8_t*>(a.data)),
                                  a.byteCount()};
        zip_source_t* source = zip_source_buffer_fragment(archive.get(), fragments, count, 0);
        if (!source) fail("cannot add " + a.name);
        const zip_int64_t index =
            zip_file_add(archive.get(), (a.name + ".npy").c_str(), source, ZIP_FL_ENC_UTF_8);
        if (index < 0) {
            zip_source_free(source);
            fail("cannot add " + a.name);
        }
        const auto i = static_cast<zip_uint64_t>(index);
        const int rc = compression == NpzCompression::Store
                           ? zip_set_file_compression(archive.get(), i, ZIP_CM_STORE, 0)
                           : zip_set_file_compression(archive.get(), i, ZIP_CM_DEFLATE, 6);
        if (rc != 0) fail("cannot set compression of " + a.name);
        if (zip_file_set_dostime(archive.get(), i, kDosTime, kDosDate, 0) != 0)
            fail("cannot set the time of " + a.name);
    }
    if (zip_close(archive.get()) != 0) fail("cannot write zip");
    archive.release();  // zip_close freed it
    out.commit();
}

}  // namespace cloudsdf
