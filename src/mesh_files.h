// Mesh files that are not glTF, read as the glTF document they stand for: Wavefront OBJ and PLY,
// what remeshers write (Instant Meshes: OBJ and PLY; QuadriFlow: OBJ). Internal: gltf_read.cpp's
// loader calls them for files named .obj and .ply, so such a file goes through the same checks,
// world-space flattening and pairing as a glTF file. Without them a user converted every remesh
// first, and a converter that triangulates quads its own way could move the surface.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

namespace uvp {
namespace detail {

// One mesh of such a file: its vertices and polygons, becoming one node and one triangle
// primitive.
struct PlainMesh {
  std::string name;                  // the node's and the mesh's ("" for none)
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;    // empty, or one per position, unit length
  std::vector<glm::vec2> uvs;        // empty, or one per position; glTF's v (downwards)
  std::vector<uint32_t> polygonSizes;  // corners of each polygon (3 or more)
  std::vector<uint32_t> corners;       // vertex indices, polygon after polygon
};

// A normal made unit length; one already unit to float precision is kept bit for bit (a file
// written from a glTF mesh reads back with its normals). False for a zero or non-finite one.
bool unitNormal(const glm::dvec3& n, glm::vec3& unit);

// The meshes as a GLB in memory, each polygon triangulated: a quad along its shorter diagonal
// (the better-shaped pair of triangles, and on a bent quad the one nearer the surface the
// remesher meant), a larger polygon as a fan from its first corner. Returns "" or the reason.
std::string plainMeshesToGlb(const std::vector<PlainMesh>& meshes, const std::string& generator,
                             std::vector<unsigned char>& glb);

// Wavefront OBJ text: one mesh per object (`o` lines; else `g` groups by name; else the whole
// file); positions, normals and texture coordinates (v flipped: OBJ's v runs up the image,
// glTF's down), the last two only where every face corner of the object has one; corners
// sharing position, UV and normal indices are one vertex, numbered in the order of those
// indices. Negative (relative) indices are resolved as the format defines. What has no place
// here (materials, lines, points, free-form geometry, vertex colours) is skipped and named in
// `notes`. Returns "" or the reason the text is not usable OBJ (with its line number).
std::string objToGlb(const unsigned char* data, size_t size, std::vector<unsigned char>& glb,
                     std::vector<std::string>& notes);

// PLY (ASCII, binary little- or big-endian): the `vertex` element's x, y, z, its nx, ny, nz
// where it has all three, its texture coordinates (s, t / u, v / texture_u, texture_v; v
// flipped as OBJ's) and the `face` element's vertex_indices (or vertex_index) lists, as one mesh;
// other elements and properties are skipped and named in `notes`. Returns "" or the reason.
std::string plyToGlb(const unsigned char* data, size_t size, std::vector<unsigned char>& glb,
                     std::vector<std::string>& notes);

// A short description of a file that is not glTF ("a PLY file", "a PNG image", ...) from its
// first bytes, or "" when it does not look like any format this knows. The loader puts it in the
// one-line error instead of a JSON parser's complaint about the first byte.
std::string describeForeignFile(const unsigned char* data, size_t size);

}  // namespace detail
}  // namespace uvp
