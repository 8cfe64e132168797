// Structural checks of mesh files before assimp reads them (src/mesh/precheck.cpp).
#pragma once

#include <string>

namespace visgrasp::mesh::detail {

/// Walks a PLY (ascii or binary, by its magic line), OFF or OBJ file (by its extension) against
/// the counts it declares and the numbers it holds; throws core::Error naming the file, the
/// field and the value for a header without end_header, counts the data do not fill, counts
/// over 5e7, a token that is not a number (a decimal comma), or a face index naming no vertex.
/// Other formats pass unchecked.
void PrecheckMeshFile(const std::string& path);

/// The file's extension in lower case, with its dot (".ply"; "" without one).
std::string LowerExtension(const std::string& path);

}  // namespace visgrasp::mesh::detail
