#pragma once
// Internal: checks a .vdb file's structure before OpenVDB reads it
// (src/vdb_check.cpp). Not part of the public API.
#include <string>

namespace cloudsdf::detail {

/// Header, file metadata, grid descriptors and grid metadata, each length and
/// offset against the file's size, as OpenVDB 10 reads them.
/// @throw IoError unreadable; InputError naming `path` and what is wrong
void checkVdbStructure(const std::string& path);

/// The same for bytes already in memory (`path` only names them).
void checkVdbBytes(const std::string& path, const std::string& data);

}  // namespace cloudsdf::detail
