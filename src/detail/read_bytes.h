#pragma once
// Private to the readers (src/core/read_bytes.cpp): the whole file, and a
// number from a word. Shared by every format, so that each reports
// file-system and number errors in the same words.
#include <string>
#include <string_view>

namespace cloudsdf::detail {

/// The whole file as bytes. @throw IoError "<path>: cannot open: <strerror>"
/// (also for directories) or "<path>: cannot read: <strerror>".
std::string readWholeFile(const std::string& path);

/// Parse all of `token` as a decimal number (locale-independent; accepts a
/// leading '+', "nan" and "inf"). False if any character is left over.
bool parseNumber(std::string_view token, double& value);

}  // namespace cloudsdf::detail
