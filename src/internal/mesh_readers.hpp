// visgrasp's own readers of PLY, OFF, OBJ and STL (src/mesh/readers.cpp); other formats go to
// assimp (src/mesh/mesh.cpp).
#pragma once

#include <string>

#include "visgrasp/mesh/mesh.hpp"

namespace visgrasp::mesh::detail {

/// \brief Reads a PLY (by its magic line, whatever the extension), OFF, OBJ or STL file (by its
/// extension) into `out`: coordinates in double precision, polygons triangulated (ear clipping
/// up to kMaxEarClipCorners corners, a fan beyond), points and lines dropped, and only the
/// vertices the triangles use kept, in the order they are first used. Returns false, leaving
/// `out` alone, for any other format. Throws core::Error naming the file, the field and the
/// value for a header without end_header, counts the data do not fill, counts over 5e7, a
/// token that is not a number (a decimal comma), or an index naming no vertex.
bool ReadOwnFormat(const std::string& path, TriangleMesh& out);

/// Reads the file with assimp, all parts merged (points and lines dropped): LoadMesh's reader
/// for every format but those four, and the tests' reference for them.
TriangleMesh LoadWithAssimp(const std::string& path);

/// Polygons of more corners than this are triangulated as a fan from their first corner.
inline constexpr int kMaxEarClipCorners = 64;

/// The file's extension in lower case, with its dot (".ply"; "" without one).
std::string LowerExtension(const std::string& path);

}  // namespace visgrasp::mesh::detail
