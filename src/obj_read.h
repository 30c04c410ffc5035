// Wavefront OBJ read as a glTF document. Internal: gltf_read.cpp's loader calls it for files named
// .obj, so an OBJ goes through the same checks, world-space flattening and pairing as a glTF file.
// Remeshers write OBJ (Instant Meshes, QuadriFlow); without this a user converted every remesh
// first, and a tool that turns quads into triangles its own way could move the surface.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

namespace uvp {
namespace detail {

// Parses OBJ text into a GLB in memory: one node and mesh per object (`o` lines; one named after
// nothing when the file has none) holding its faces as one triangle primitive. Polygons are
// triangulated (quads along their shorter diagonal, larger polygons as fans), positions become
// POSITION, normals NORMAL (made unit length where they are not) and texture coordinates TEXCOORD_0 (v flipped:
// OBJ's v runs up the image, glTF's down), each only where every face corner of the object has
// one. Corners sharing position, UV and normal indices are one vertex. Negative (relative)
// indices are resolved as the OBJ format defines. What has no glTF meaning here (materials,
// lines, points, free-form geometry, vertex colours) is skipped and named in `notes`.
// Returns "" or the reason the text is not usable OBJ (with its line number).
std::string objToGlb(const unsigned char* data, size_t size, std::vector<unsigned char>& glb,
                     std::vector<std::string>& notes);

// A short description of a file that is neither glTF nor OBJ ("a PLY file", "a PNG image", ...)
// from its first bytes, or "" when it does not look like any format this knows. The loader puts
// it in the one-line error instead of a JSON parser's complaint about the first byte.
std::string describeForeignFile(const unsigned char* data, size_t size);

}  // namespace detail
}  // namespace uvp
