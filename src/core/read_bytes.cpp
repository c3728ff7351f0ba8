// What every reader shares (detail/read_bytes.h): the whole file, and a
// number from a word, so that every format reports the same errors in the
// same words.
#include "detail/read_bytes.h"

#include "cloudsdf/error.h"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace cloudsdf::detail {

std::string readWholeFile(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError(path + ": cannot open: " + std::strerror(errno));
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0) throw IoError(path + ": cannot open: " + std::strerror(errno));
    // open() succeeds on a directory; read() would fail with a vaguer message.
    if (S_ISDIR(st.st_mode)) throw IoError(path + ": cannot open: " + std::strerror(EISDIR));

    // st_size is only a hint (pipes, files that change while read): read to
    // EOF. One spare byte lets the final, empty read() see EOF without growing.
    std::string bytes(st.st_size > 0 ? static_cast<size_t>(st.st_size) + 1 : 4096, '\0');
    size_t used = 0;
    for (;;) {
        if (used == bytes.size()) bytes.resize(bytes.size() * 2);
        const ssize_t n = ::read(fd, &bytes[used], bytes.size() - used);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw IoError(path + ": cannot read: " + std::strerror(errno));
        }
        if (n == 0) break;
        used += static_cast<size_t>(n);
    }
    bytes.resize(used);
    return bytes;
}

bool parseNumber(std::string_view token, double& value) {
    const char* begin = token.data();
    const char* end = begin + token.size();
    // from_chars (locale-independent, unlike strtod) rejects a leading '+',
    // which some writers emit.
    if (begin != end && *begin == '+') {
        ++begin;
        if (begin != end && *begin == '-') return false;
    }
    if (begin == end) return false;
    const auto result = std::from_chars(begin, end, value);
    return result.ec == std::errc() && result.ptr == end;
}

}  // namespace cloudsdf::detail
