#pragma once
/// Binary STL writing and reading for the twin's CAD models (models/prism.stl).
/// Binary STL: an 80-byte header, a little-endian uint32 face count, then per face 12 float32
/// (normal, three vertices, mm) and a uint16 attribute (0). Reading merges bit-identical vertices.

#include <filesystem>

#include "sim/prism_model.hpp"

namespace lscan::sim {

/// Writes `mesh` atomically (temporary file, then rename). Throws InputError on failure.
void writeBinaryStl(const std::filesystem::path& path, const Mesh& mesh);

/// Reads a binary STL (materials all kHousing). Throws InputError for a missing, short or
/// inconsistent file (size != 84 + 50 * count) or non-finite coordinates.
Mesh readBinaryStl(const std::filesystem::path& path);

}  // namespace lscan::sim
