#pragma once
// Internal: checks a .vdb file's structure before OpenVDB reads it
// (src/core/vdb_check.cpp). Not part of the public API.
#include <string>
#include <vector>

namespace cloudsdf::detail {

/// Header, file metadata, grid descriptors and grid metadata, each length and
/// offset against the file's size, as OpenVDB 10 reads them; and the whole
/// stream (transform, topology, buffers) of every grid named in `trees`,
/// against that grid's byte range.
/// @throw IoError unreadable; InputError naming `path`, the grid and what is wrong
void checkVdbStructure(const std::string& path, const std::vector<std::string>& trees = {});

/// The same for bytes already in memory (`path` only names them).
void checkVdbBytes(const std::string& path, const std::string& data, const std::vector<std::string>& trees = {});

}  // namespace cloudsdf::detail
