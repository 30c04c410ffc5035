// What the OBJ and PLY readers share (mesh_files.h): their meshes written as a GLB, and the
// description of a file in neither format.
#include "mesh_files.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <string_view>

#include <nlohmann/json.hpp>

namespace uvp {
namespace detail {

using nlohmann::json;

bool unitNormal(const glm::dvec3& n, glm::vec3& unit) {
  const double length = glm::length(n);
  if (!(length > 1e-30) || !std::isfinite(length)) return false;
  unit = std::fabs(length - 1.0) <= 1e-6 ? glm::vec3(n) : glm::vec3(n / length);
  return true;
}

namespace {
// Valid UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF).
bool isUtf8(const std::string& s) {
  static const uint32_t kLeast[4] = {0, 0x80, 0x800, 0x10000};
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = (unsigned char)s[i];
    size_t extra = 0;
    uint32_t code = c;
    if (c < 0x80) {
      ++i;
      continue;
    }
    if ((c >> 5) == 0x6) extra = 1, code = c & 0x1F;
    else if ((c >> 4) == 0xE) extra = 2, code = c & 0x0F;
    else if ((c >> 3) == 0x1E) extra = 3, code = c & 0x07;
    else return false;
    if (i + extra >= s.size()) return false;
    for (size_t k = 1; k <= extra; ++k) {
      const unsigned char d = (unsigned char)s[i + k];
      if ((d >> 6) != 0x2) return false;
      code = code << 6 | (d & 0x3F);
    }
    if (code < kLeast[extra] || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return false;
    i += extra + 1;
  }
  return true;
}
}  // namespace

std::string asUtf8(const std::string& name) {
  if (isUtf8(name)) return name;
  std::string out;
  for (const char c : name) {
    const unsigned char u = (unsigned char)c;
    if (u < 0x80) out += c;
    else out += {char(0xC0 | (u >> 6)), char(0x80 | (u & 0x3F))};
  }
  return out;
}

std::string printable(std::string_view text, size_t most) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < most; ++i)
    out += (text[i] >= 0x20 && text[i] < 0x7F) ? text[i] : '?';
  return out;
}

std::string textEncoding(const unsigned char* data, size_t size, size_t& at) {
  at = 0;
  if (size >= 3 && data[0] == 0xEF && data[1] == 0xBB && data[2] == 0xBF) at = 3;
  if (size >= 2 && ((data[0] == 0xFE && data[1] == 0xFF) || (data[0] == 0xFF && data[1] == 0xFE)))
    return "UTF-16 text (save it as UTF-8 or ASCII)";
  return "";
}

std::string uriFromPath(const std::string& path) {
  static const char* kHex = "0123456789ABCDEF";
  std::string uri;
  for (const char c : path) {
    const unsigned char u = (unsigned char)c;
    if (c == '\\') uri += '/';
    else if (std::isalnum(u) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') uri += c;
    else uri += {'%', kHex[u >> 4], kHex[u & 15]};
  }
  return uri;
}

namespace {

// A growing binary buffer and the JSON that describes it.
struct GlbBuilder {
  json doc;
  std::vector<unsigned char> bin;

  int accessor(const void* values, size_t count, size_t elementBytes, int componentType, const char* type, int target,
               const json& minMax = json()) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t offset = bin.size();
    const auto* bytes = static_cast<const unsigned char*>(values);
    bin.insert(bin.end(), bytes, bytes + count * elementBytes);
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", count * elementBytes}, {"target", target}});
    json a = {{"bufferView", doc["bufferViews"].size() - 1}, {"componentType", componentType}, {"count", count}, {"type", type}};
    if (!minMax.is_null()) a.update(minMax);
    doc["accessors"].push_back(a);
    return int(doc["accessors"].size() - 1);
  }
};

// A polygon's corners c[0..n) as triangles: a convex quad along its shorter diagonal (the
// better-shaped pair, and on a bent quad the one nearer the surface the remesher meant), another
// convex polygon as a fan from its first corner, a concave one (a LightWave n-gon, a dart-shaped
// quad) by ear clipping in its plane (Newell's normal), so its triangles lie inside it; a fan
// where no ear is found (a polygon crossing itself or with no area).
void triangulatePolygon(const std::vector<glm::vec3>& positions, const uint32_t* c, uint32_t n, std::vector<uint32_t>& out) {
  auto at = [&](uint32_t k) { return glm::dvec3(positions[c[k]]); };
  auto fan = [&] {
    for (uint32_t k = 1; k + 1 < n; ++k) out.insert(out.end(), {c[0], c[k], c[k + 1]});
  };
  if (n == 3) {
    out.insert(out.end(), {c[0], c[1], c[2]});
    return;
  }
  glm::dvec3 normal(0.0);
  for (uint32_t k = 0; k < n; ++k) {
    const glm::dvec3 a = at(k), b = at((k + 1) % n);
    normal += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
  }
  const double length = glm::length(normal);
  if (!(length > 0) || !std::isfinite(length)) return fan();
  normal /= length;
  // The 2D corners, in the plane's frame; the signed area of corners (a, b, d) there.
  const glm::dvec3 u = glm::normalize(std::fabs(normal.x) < 0.9 ? glm::cross(normal, glm::dvec3(1, 0, 0)) : glm::cross(normal, glm::dvec3(0, 1, 0)));
  const glm::dvec3 v = glm::cross(normal, u);
  std::vector<glm::dvec2> q(n);
  for (uint32_t k = 0; k < n; ++k) q[k] = glm::dvec2(glm::dot(at(k), u), glm::dot(at(k), v));
  auto area = [&](uint32_t a, uint32_t b, uint32_t d) {
    return (q[b].x - q[a].x) * (q[d].y - q[a].y) - (q[d].x - q[a].x) * (q[b].y - q[a].y);
  };
  bool convex = true;
  for (uint32_t k = 0; k < n; ++k) convex &= area(k, (k + 1) % n, (k + 2) % n) > 0;
  if (convex && n == 4) {
    if (glm::length(at(1) - at(3)) < glm::length(at(0) - at(2))) out.insert(out.end(), {c[0], c[1], c[3], c[1], c[2], c[3]});
    else out.insert(out.end(), {c[0], c[1], c[2], c[0], c[2], c[3]});
    return;
  }
  // (A convex polygon's fan from any corner lies inside it. Ear clipping here costs up to n^3
  // steps: beyond kMostClipped corners, a file crafted to stall the reader would; a fan then.)
  constexpr uint32_t kMostClipped = 256;
  if (convex || n > kMostClipped) return fan();
  std::vector<uint32_t> left(n);
  for (uint32_t k = 0; k < n; ++k) left[k] = k;
  std::vector<uint32_t> ears;
  while (left.size() > 3) {
    const size_t m = left.size();
    bool clipped = false;
    for (size_t k = 0; k < m && !clipped; ++k) {
      const uint32_t a = left[(k + m - 1) % m], b = left[k], d = left[(k + 1) % m];
      if (!(area(a, b, d) > 0)) continue;  // reflex or flat: not an ear
      bool empty = true;  // no other corner inside (or on) the ear
      for (size_t j = 0; j < m && empty; ++j) {
        const uint32_t x = left[j];
        if (x == a || x == b || x == d) continue;
        empty = !(area(a, b, x) >= 0 && area(b, d, x) >= 0 && area(d, a, x) >= 0);
      }
      if (!empty) continue;
      ears.insert(ears.end(), {a, b, d});
      left.erase(left.begin() + std::ptrdiff_t(k));
      clipped = true;
    }
    if (!clipped) return fan();
  }
  ears.insert(ears.end(), {left[0], left[1], left[2]});
  for (const uint32_t k : ears) out.push_back(c[k]);
}

// The triangles of the polygons whose material is `material`.
std::vector<uint32_t> triangulate(const PlainMesh& mesh, int material) {
  std::vector<uint32_t> indices;
  size_t first = 0;
  for (size_t polygon = 0; polygon < mesh.polygonSizes.size(); ++polygon) {
    const uint32_t n = mesh.polygonSizes[polygon];
    const uint32_t* c = &mesh.corners[first];
    first += n;
    if ((mesh.polygonMaterials.empty() ? -1 : mesh.polygonMaterials[polygon]) == material) triangulatePolygon(mesh.positions, c, n, indices);
  }
  return indices;
}

}  // namespace

std::string plainMeshesToGlb(const std::vector<PlainMesh>& meshes, const std::vector<PlainMaterial>& materials,
                             const std::string& generator, std::vector<unsigned char>& glb) {
  glb.clear();
  GlbBuilder out;
  out.doc = {{"asset", {{"version", "2.0"}, {"generator", generator}}},
             {"scene", 0}, {"scenes", json::array({json::object({{"nodes", json::array()}})})},
             {"nodes", json::array()}, {"meshes", json::array()}, {"buffers", json::array()},
             {"bufferViews", json::array()}, {"accessors", json::array()}};
  // Materials as glTF ones, in the order of their first use, each texture with its own image.
  std::vector<int> gltfMaterial(materials.size(), -1);
  auto materialIndex = [&](int m) -> int {
    if (m < 0 || size_t(m) >= materials.size()) return -1;
    if (gltfMaterial[size_t(m)] >= 0) return gltfMaterial[size_t(m)];
    const PlainMaterial& pm = materials[size_t(m)];
    json pbr = {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}};
    if (pm.baseColor != glm::vec4(1.0f)) pbr["baseColorFactor"] = {pm.baseColor.r, pm.baseColor.g, pm.baseColor.b, pm.baseColor.a};
    if (!pm.baseColorUri.empty()) {
      if (!out.doc.contains("images")) out.doc["images"] = json::array(), out.doc["textures"] = json::array(), out.doc["samplers"] = json::array();
      out.doc["images"].push_back({{"uri", pm.baseColorUri}});
      const int wrap = pm.clamp ? 33071 : 10497;
      out.doc["samplers"].push_back({{"wrapS", wrap}, {"wrapT", wrap}});
      out.doc["textures"].push_back({{"source", out.doc["images"].size() - 1}, {"sampler", out.doc["samplers"].size() - 1}});
      json info = {{"index", out.doc["textures"].size() - 1}};
      if (pm.uvScale != glm::vec2(1.0f) || pm.uvOffset != glm::vec2(0.0f)) {
        info["extensions"]["KHR_texture_transform"] = {{"scale", {pm.uvScale.x, pm.uvScale.y}}, {"offset", {pm.uvOffset.x, pm.uvOffset.y}}};
        if (!out.doc.contains("extensionsUsed")) out.doc["extensionsUsed"] = json::array({"KHR_texture_transform"});
      }
      pbr["baseColorTexture"] = info;
    }
    json material = {{"pbrMetallicRoughness", pbr}};
    if (!pm.name.empty()) material["name"] = asUtf8(pm.name);
    if (!out.doc.contains("materials")) out.doc["materials"] = json::array();
    out.doc["materials"].push_back(material);
    return gltfMaterial[size_t(m)] = int(out.doc["materials"].size() - 1);
  };
  for (const PlainMesh& mesh : meshes) {
    if (mesh.polygonSizes.empty()) continue;
    glm::vec3 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
    for (const glm::vec3& v : mesh.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
    // One set of vertex accessors, shared by the mesh's primitives (one per material).
    json attributes = json::object();
    attributes["POSITION"] = out.accessor(mesh.positions.data(), mesh.positions.size(), 12, 5126, "VEC3", 34962,
                                          {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}});
    if (!mesh.normals.empty()) attributes["NORMAL"] = out.accessor(mesh.normals.data(), mesh.normals.size(), 12, 5126, "VEC3", 34962);
    if (!mesh.uvs.empty()) attributes["TEXCOORD_0"] = out.accessor(mesh.uvs.data(), mesh.uvs.size(), 8, 5126, "VEC2", 34962);
    std::vector<int> used;  // materials in the order of their first polygon
    if (mesh.polygonMaterials.empty()) used.push_back(-1);
    for (const int m : mesh.polygonMaterials)
      if (std::find(used.begin(), used.end(), m) == used.end()) used.push_back(m);
    json primitives = json::array();
    for (const int m : used) {
      const std::vector<uint32_t> indices = triangulate(mesh, m);
      json primitive = {{"mode", 4}, {"attributes", attributes}};
      primitive["indices"] = out.accessor(indices.data(), indices.size(), 4, 5125, "SCALAR", 34963);
      if (const int g = materialIndex(m); g >= 0) primitive["material"] = g;
      primitives.push_back(primitive);
    }
    if (out.bin.size() > size_t(std::numeric_limits<uint32_t>::max()) - 4096) return "too large for a GLB (over 4 GiB of geometry)";
    json gltfMesh = {{"primitives", primitives}};
    json node = {{"mesh", out.doc["meshes"].size()}};
    if (!mesh.name.empty()) gltfMesh["name"] = node["name"] = asUtf8(mesh.name);
    out.doc["meshes"].push_back(gltfMesh);
    out.doc["scenes"][0]["nodes"].push_back(out.doc["nodes"].size());
    out.doc["nodes"].push_back(node);
  }
  while (out.bin.size() % 4) out.bin.push_back(0);
  out.doc["buffers"].push_back({{"byteLength", out.bin.size()}});

  std::string text = out.doc.dump();
  while (text.size() % 4) text.push_back(' ');
  const uint64_t total = 12 + 8 + uint64_t(text.size()) + 8 + out.bin.size();
  if (total > std::numeric_limits<uint32_t>::max()) return "too large for a GLB (over 4 GiB)";
  glb.reserve(size_t(total));
  auto u32 = [&](uint64_t v) {
    for (int k = 0; k < 4; ++k) glb.push_back((unsigned char)(v >> (8 * k)));
  };
  u32(0x46546C67);
  u32(2);
  u32(total);
  u32(text.size());
  u32(0x4E4F534A);
  glb.insert(glb.end(), text.begin(), text.end());
  u32(out.bin.size());
  u32(0x004E4942);
  glb.insert(glb.end(), out.bin.begin(), out.bin.end());
  return "";
}

std::string describeForeignFile(const unsigned char* data, size_t size) {
  const std::string_view s(reinterpret_cast<const char*>(data), std::min<size_t>(size, 4096));
  auto starts = [&](std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; };
  if (starts("ply\n") || starts("ply\r\n")) return "a PLY file (name it .ply to read it as one)";
  if (starts("Kaydara FBX Binary")) return "a binary FBX file";
  if (starts("; FBX")) return "an ASCII FBX file";
  if (starts("BLENDER")) return "a Blender .blend file (export glTF 2.0 from Blender)";
  if (starts("\x89PNG")) return "a PNG image";
  if (starts("\xFF\xD8\xFF")) return "a JPEG image";
  if (starts("PK\x03\x04")) return "a ZIP archive (a .usdz, .3mf or .zip)";
  if (starts("#usda")) return "a USD file";
  if (starts("PXR-USDC")) return "a binary USD file";
  if (starts("#VRML")) return "a VRML file";
  if (starts("OFF\n") || starts("OFF\r\n")) return "an OFF file";
  if (starts("<?xml") && s.find("COLLADA") != std::string_view::npos) return "a COLLADA (.dae) file";
  if (starts("solid") && (s.find("facet") != std::string_view::npos || s.find("endsolid") != std::string_view::npos))
    return "an ASCII STL file";
  if (size >= 84) {
    const uint32_t count = uint32_t(data[80]) | uint32_t(data[81]) << 8 | uint32_t(data[82]) << 16 | uint32_t(data[83]) << 24;
    if (uint64_t(84) + uint64_t(count) * 50 == size) return "a binary STL file";
  }
  // OBJ text: the first statement is one of OBJ's own.
  size_t at = 0;
  while (at < s.size()) {
    size_t end = s.find('\n', at);
    if (end == std::string_view::npos) end = s.size();
    const std::string_view line = trimmed(s.substr(at, end - at));
    at = end + 1;
    if (line.empty() || line.front() == '#') continue;
    size_t k = 0;
    const std::string_view keyword = nextToken(line, k);
    if (keyword == "v" || keyword == "vn" || keyword == "vt" || keyword == "o" || keyword == "g" ||
        keyword == "mtllib" || keyword == "f" || keyword == "usemtl" || keyword == "s")
      return "a Wavefront OBJ file (name it .obj to read it as one)";
    break;
  }
  return "";
}

}  // namespace detail
}  // namespace uvp
