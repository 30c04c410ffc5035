// Mesh files that are not glTF, read as the glTF document they stand for: Wavefront OBJ and PLY,
// what remeshers write (Instant Meshes: OBJ and PLY; QuadriFlow: OBJ). Internal: gltf_read.cpp's
// loader calls them for files named .obj and .ply, so such a file goes through the same checks,
// world-space flattening and pairing as a glTF file. Without them a user converted every remesh
// first, and a converter that triangulates quads its own way could move the surface; a scan's
// OBJ + MTL + JPEG (the usual photogrammetry export) is an original with its photo texture.
#pragma once
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <glm/glm.hpp>

namespace uvp {
namespace detail {

// A material of such a file (an OBJ's MTL): a diffuse colour or texture, as a glTF material that
// is not metallic and fully rough (glTF's defaults would draw it as polished metal).
struct PlainMaterial {
  std::string name;
  glm::vec4 baseColor{1.0f};
  std::string baseColorUri;          // the texture's image, a URI relative to the file's folder; "" for none
  bool clamp = false;                // clamp to edge instead of repeating
  glm::vec2 uvScale{1.0f}, uvOffset{0.0f};  // a glTF KHR_texture_transform, when not the identity
};

// One mesh of such a file: its vertices and polygons, becoming one node and one mesh with a
// triangle primitive per material.
struct PlainMesh {
  std::string name;                  // the node's and the mesh's ("" for none)
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;    // empty, or one per position, unit length
  std::vector<glm::vec2> uvs;        // empty, or one per position; glTF's v (downwards)
  std::vector<uint32_t> polygonSizes;  // corners of each polygon (3 or more)
  std::vector<uint32_t> corners;       // vertex indices, polygon after polygon
  std::vector<int> polygonMaterials;   // empty (no material), or each polygon's index into the materials (-1: none)
};

// A file path as a relative URI: backslashes as slashes, and every byte a URI may not hold as
// is (spaces, '%', '+', non-ASCII) percent-encoded, so the loader's URI decoding gives it back.
std::string uriFromPath(const std::string& path);

// Text scanning both readers share. Blanks are spaces, tabs, form feeds and carriage returns
// (a CRLF file's lines end in one).
inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r'; }
// The next token of `s` from `at` (empty at the end); `at` moves past it.
inline std::string_view nextToken(std::string_view s, size_t& at) {
  while (at < s.size() && isBlank(s[at])) ++at;
  const size_t begin = at;
  while (at < s.size() && !isBlank(s[at])) ++at;
  return s.substr(begin, at - begin);
}
inline std::string_view trimmed(std::string_view s) {
  while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
  return s;
}
// A whole token as a number (a leading '+' allowed). std::from_chars, not strtod: the library may
// run in a program whose locale writes decimals with a comma.
template <typename T>
bool parseWhole(std::string_view token, T& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
  return error == std::errc() && end == token.data() + token.size();
}

// Names as glTF's JSON needs them, UTF-8: a name that is not (an old exporter's Latin-1 or
// Windows-1252, "Terraind\xe6k") is read as Latin-1.
std::string asUtf8(const std::string& name);
// A short piece of a file's text fit for a one-line message: printable ASCII, others as '?'.
std::string printable(std::string_view text, size_t most = 32);
// What a text file's first bytes say of its encoding: "" for UTF-8 or ASCII (a UTF-8 byte order
// mark is skipped: `at` moves past it), else why it cannot be read ("UTF-16 text").
std::string textEncoding(const unsigned char* data, size_t size, size_t& at);

// A normal made unit length; one already unit to float precision is kept bit for bit (a file
// written from a glTF mesh reads back with its normals). False for a zero or non-finite one.
bool unitNormal(const glm::dvec3& n, glm::vec3& unit);

// The meshes as a GLB in memory, each polygon triangulated: a convex quad along its shorter
// diagonal, another convex polygon as a fan, a concave one by ear clipping in its plane (its
// triangles inside it). Returns "" or the reason.
std::string plainMeshesToGlb(const std::vector<PlainMesh>& meshes, const std::vector<PlainMaterial>& materials,
                             const std::string& generator, std::vector<unsigned char>& glb);

// Reads a file named relative to the OBJ's folder (an MTL library), under the loader's URI rules
// (no absolute paths or paths out of the folder unless allowed); with `bytes` null it only checks
// that the file may be read and exists (a texture the loader will read). Returns "" or why not.
using ReadBeside = std::function<std::string(const std::string& relativePath, std::vector<unsigned char>* bytes)>;

// Wavefront OBJ text: one mesh per object (`o` lines; else `g` groups by name; else the whole
// file); positions, normals and texture coordinates (v flipped: OBJ's v runs up the image,
// glTF's down), the last two only where every face corner of the object has one; corners
// sharing position, UV and normal indices are one vertex, numbered in the order of those
// indices. Negative (relative) indices are resolved as the format defines. The MTL libraries
// (read through `readBeside`; none when it is empty) give each `usemtl` material its diffuse
// colour (Kd) and texture (map_Kd, with its -s, -o and -clamp options), as a scan's OBJ + MTL +
// JPEG holds its photo texture; a texture named by an absolute or missing path is looked for
// beside the MTL (exporters write the path of the machine they ran on). What has no place here
// (other material maps, lines, points, free-form geometry, vertex colours) is skipped and named
// in `notes`. Returns "" or the reason the text is not usable OBJ (with its line number).
std::string objToGlb(const unsigned char* data, size_t size, const ReadBeside& readBeside,
                     std::vector<unsigned char>& glb, std::vector<std::string>& notes);

// PLY (ASCII, binary little- or big-endian): the `vertex` element's x, y, z, its nx, ny, nz
// where it has all three, its texture coordinates (s, t / u, v / texture_u, texture_v; v
// flipped as OBJ's) and the `face` element's vertex_indices (or vertex_index) lists, as one mesh;
// MeshLab's textured PLY too: per-corner UVs in the faces' `texcoord` lists (each distinct vertex
// and UV a vertex) and the image named by "comment TextureFile" (read through `readBeside`, as
// the base colour texture of one material). Other elements and properties are skipped and named
// in `notes`. Returns "" or the reason.
std::string plyToGlb(const unsigned char* data, size_t size, const ReadBeside& readBeside,
                     std::vector<unsigned char>& glb, std::vector<std::string>& notes);

// A short description of a file that is not glTF ("a PLY file", "a PNG image", ...) from its
// first bytes, or "" when it does not look like any format this knows. The loader puts it in the
// one-line error instead of a JSON parser's complaint about the first byte.
std::string describeForeignFile(const unsigned char* data, size_t size);

}  // namespace detail
}  // namespace uvp
