#pragma once
// Private to the readers: the words of a text line, and a word clipped for an
// error message (so that one hostile line never makes a huge error).
#include <string>
#include <string_view>
#include <vector>

namespace cloudsdf::detail {

/// The whitespace of the text formats (PLY headers, OBJ, OFF, XYZ).
inline bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

/// The words of `line`: the runs of characters between those `space` accepts.
template <class Space>
void splitWords(std::string_view line, std::vector<std::string_view>& words, Space space) {
    words.clear();
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && space(line[i])) ++i;
        const std::size_t start = i;
        while (i < line.size() && !space(line[i])) ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
}
inline void splitWords(std::string_view line, std::vector<std::string_view>& words) {
    splitWords(line, words, isSpace);
}

/// `word`, cut to 40 characters (with "...") for an error message.
inline std::string clipWord(std::string_view word) {
    constexpr std::size_t kMax = 40;
    return word.size() <= kMax ? std::string(word) : std::string(word.substr(0, kMax)) + "...";
}

}  // namespace cloudsdf::detail
