// PLY read as a glTF document (mesh_files.h): Instant Meshes' and MeshLab's format.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string_view>
#include <tuple>

#include "mesh_files.h"

namespace uvp {
namespace detail {
namespace {

enum class Encoding { Ascii, LittleEndian, BigEndian };

struct ScalarType {
  int bytes = 0;  // 0: not a type
  bool isFloat = false, isSigned = false;
};

ScalarType scalarType(std::string_view name) {
  if (name == "char" || name == "int8") return {1, false, true};
  if (name == "uchar" || name == "uint8") return {1, false, false};
  if (name == "short" || name == "int16") return {2, false, true};
  if (name == "ushort" || name == "uint16") return {2, false, false};
  if (name == "int" || name == "int32") return {4, false, true};
  if (name == "uint" || name == "uint32") return {4, false, false};
  if (name == "float" || name == "float32") return {4, true, true};
  if (name == "double" || name == "float64") return {8, true, true};
  return {};
}

struct Property {
  std::string name;
  ScalarType type;       // the value's, or a list's items'
  bool list = false;
  ScalarType countType;  // a list's count
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  size_t at = 0;
  for (std::string_view w = nextToken(line, at); !w.empty(); w = nextToken(line, at)) out.push_back(w);
  return out;
}

// The body, one value at a time in the file's encoding. Every read is bounds-checked.
class BodyReader {
 public:
  BodyReader(const unsigned char* data, size_t size, size_t at, Encoding encoding)
      : data_(data), size_(size), at_(at), encoding_(encoding) {}

  bool read(const ScalarType& type, double& value) {
    if (encoding_ == Encoding::Ascii) {
      while (at_ < size_ && (isBlank(char(data_[at_])) || data_[at_] == '\n')) ++at_;
      const size_t begin = at_;
      while (at_ < size_ && !isBlank(char(data_[at_])) && data_[at_] != '\n') ++at_;
      if (at_ == begin) return false;
      return parseWhole(std::string_view(reinterpret_cast<const char*>(data_ + begin), at_ - begin), value);
    }
    if (size_ - at_ < size_t(type.bytes)) return false;
    unsigned char b[8];
    std::memcpy(b, data_ + at_, size_t(type.bytes));
    at_ += size_t(type.bytes);
    if (encoding_ == Encoding::BigEndian) std::reverse(b, b + type.bytes);
    if (type.isFloat) {
      if (type.bytes == 4) {
        float f;
        std::memcpy(&f, b, 4);
        value = f;
      } else {
        std::memcpy(&value, b, 8);
      }
      return true;
    }
    uint64_t u = 0;
    for (int k = type.bytes - 1; k >= 0; --k) u = u << 8 | b[k];
    if (type.isSigned && (u >> (8 * type.bytes - 1)) != 0) u |= ~uint64_t(0) << (8 * type.bytes - 1);
    value = type.isSigned ? double(int64_t(u)) : double(u);
    return true;
  }
  size_t remaining() const { return size_ - at_; }

 private:
  const unsigned char* data_;
  size_t size_, at_;
  Encoding encoding_;
};

bool isWholeNumber(double v) { return std::isfinite(v) && v == std::floor(v); }

}  // namespace

std::string plyToGlb(const unsigned char* data, size_t size, const ReadBeside& readBeside,
                     std::vector<unsigned char>& glb, std::vector<std::string>& notes) {
  glb.clear();
  // The header: text lines up to end_header.
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  size_t at = 0, lineNumber = 0;
  Encoding encoding = Encoding::Ascii;
  bool haveFormat = false, ended = false;
  size_t unknownHeaderLines = 0;
  std::string firstUnknownHeaderLine, textureFile;
  std::vector<Element> elements;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(at, end - at);
    at = end + 1;
    ++lineNumber;
    const std::vector<std::string_view> w = words(line);
    auto bad = [&](const std::string& why) { return "header line " + std::to_string(lineNumber) + ": " + why; };
    if (lineNumber == 1) {
      if (w.size() != 1 || w[0] != "ply") return "not a PLY file (it does not start with 'ply')";
      continue;
    }
    // MeshLab names a textured mesh's image in a comment: "comment TextureFile scan.jpg".
    if (w.size() >= 3 && w[0] == "comment" && w[1] == "TextureFile") {
      size_t after = 0;
      nextToken(line, after);
      nextToken(line, after);
      textureFile = std::string(trimmed(line.substr(after)));
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      ended = true;
      break;
    }
    if (w[0] == "format") {
      if (w.size() != 3 || w[2] != "1.0") return bad("unsupported format line '" + std::string(line) + "'");
      if (w[1] == "ascii") encoding = Encoding::Ascii;
      else if (w[1] == "binary_little_endian") encoding = Encoding::LittleEndian;
      else if (w[1] == "binary_big_endian") encoding = Encoding::BigEndian;
      else return bad("unknown format '" + std::string(w[1]) + "'");
      haveFormat = true;
    } else if (w[0] == "element") {
      uint64_t count = 0;
      if (w.size() != 3 || !parseWhole(w[2], count))
        return bad("bad element line '" + std::string(line) + "'");
      elements.push_back({std::string(w[1]), count, {}});
    } else if (w[0] == "property") {
      if (elements.empty()) return bad("a property before any element");
      Property property;
      if (w.size() == 5 && w[1] == "list") {
        property.list = true;
        property.countType = scalarType(w[2]);
        property.type = scalarType(w[3]);
        property.name = std::string(w[4]);
        if (property.countType.bytes == 0 || property.countType.isFloat || property.type.bytes == 0)
          return bad("bad list property '" + std::string(line) + "'");
      } else if (w.size() == 3) {
        property.type = scalarType(w[1]);
        property.name = std::string(w[2]);
        if (property.type.bytes == 0) return bad("unknown property type '" + std::string(w[1]) + "'");
      } else {
        return bad("bad property line '" + std::string(line) + "'");
      }
      elements.back().properties.push_back(property);
    } else {
      // Not PLY, but written by exporters (Blender 2.4's "Created by ..." without "comment"):
      // skipped, and named.
      if (unknownHeaderLines++ == 0) firstUnknownHeaderLine = printable(line, 40);
    }
  }
  if (!ended) return "the header has no end_header line";
  if (!haveFormat) return "the header has no format line";

  // What is read: the vertex element's position, normal and texture coordinate properties, and
  // the face element's index lists.
  PlainMesh mesh;
  std::vector<glm::dvec3> normals;
  std::vector<std::string> skippedElements, skippedProperties;
  bool haveVertices = false, haveFaces = false, haveNormals = false, haveUVs = false;
  uint64_t shortFaces = 0;
  std::vector<glm::vec2> cornerUVs;  // per face corner (the face element's texcoord lists), v flipped
  bool cornerUVsBroken = false;
  BodyReader body(data, size, std::min(at, size), encoding);
  for (const Element& element : elements) {
    const bool isVertex = element.name == "vertex" && !haveVertices;
    const bool isFace = element.name == "face" && !haveFaces;
    // Slots of the vertex properties read: x y z, nx ny nz, u v (-1: absent).
    int slot[8];
    std::fill(slot, slot + 8, -1);
    int faceList = -1, faceTexcoords = -1;
    for (size_t k = 0; k < element.properties.size(); ++k) {
      const Property& pr = element.properties[k];
      int role = -1;
      if (isVertex && !pr.list) {
        static const char* const kNames[8][4] = {
            {"x", nullptr}, {"y", nullptr}, {"z", nullptr}, {"nx", nullptr}, {"ny", nullptr}, {"nz", nullptr},
            {"s", "u", "texture_u", "texture_s"}, {"t", "v", "texture_v", "texture_t"}};
        for (int r = 0; r < 8 && role < 0; ++r)
          for (const char* name : kNames[r])
            if (name && pr.name == name && slot[r] < 0) role = r;
      }
      if (role >= 0) slot[role] = int(k);
      else if (isFace && pr.list && (pr.name == "vertex_indices" || pr.name == "vertex_index") && faceList < 0 && !pr.type.isFloat)
        faceList = int(k);
      else if (isFace && pr.list && pr.name == "texcoord" && faceTexcoords < 0)  // MeshLab's per-corner UVs
        faceTexcoords = int(k);
      else if (isVertex || isFace)
        skippedProperties.push_back(element.name + "." + pr.name);
    }
    if (isVertex) {
      if (slot[0] < 0 || slot[1] < 0 || slot[2] < 0) return "the vertex element has no x, y and z properties";
      haveVertices = true;
      haveNormals = slot[3] >= 0 && slot[4] >= 0 && slot[5] >= 0;
      haveUVs = slot[6] >= 0 && slot[7] >= 0;
      for (int r = 3; r < 8; ++r)  // a partial normal or UV is not read
        if (slot[r] >= 0 && !(r < 6 ? haveNormals : haveUVs)) skippedProperties.push_back("vertex." + element.properties[size_t(slot[r])].name);
      if (element.count >= uint64_t(std::numeric_limits<uint32_t>::max())) return "more than 2^32 - 1 vertices";
    } else if (isFace) {
      if (faceList < 0) return "the face element has no vertex_indices list";
      haveFaces = true;
    } else {
      skippedElements.push_back(element.name);
    }
    // Every record takes at least one byte: a count beyond the file's size is a lie, refused
    // before anything is allocated for it.
    if (element.count > body.remaining() && !element.properties.empty())
      return "the " + element.name + " element declares " + std::to_string(element.count) + " records, more than the file holds";
    if (isVertex) {
      mesh.positions.reserve(size_t(element.count));
      if (haveNormals) normals.reserve(size_t(element.count));
      if (haveUVs) mesh.uvs.reserve(size_t(element.count));
    }
    if (isFace) mesh.polygonSizes.reserve(size_t(element.count));
    std::vector<uint32_t> polygon;
    std::vector<double> polygonUVs;
    const uint64_t records = element.properties.empty() ? 0 : element.count;  // no bytes to read
    for (uint64_t record = 0; record < records; ++record) {
      double values[8] = {0, 0, 0, 0, 0, 0, 0, 0};
      polygon.clear();
      polygonUVs.clear();
      for (size_t k = 0; k < element.properties.size(); ++k) {
        const Property& pr = element.properties[k];
        auto truncated = [&] {
          return "record " + std::to_string(record) + " of the " + element.name + " element is cut short or not a number (property " + pr.name + ")";
        };
        double value = 0;
        if (!pr.list) {
          if (!body.read(pr.type, value)) return truncated();
          if (isVertex)
            for (int r = 0; r < 8; ++r)
              if (slot[r] == int(k)) values[r] = value;
          continue;
        }
        if (!body.read(pr.countType, value) || !isWholeNumber(value) || value < 0) return truncated();
        const uint64_t items = uint64_t(value);
        if (items > body.remaining()) return truncated();
        const bool keep = isFace && int(k) == faceList, keepUVs = isFace && int(k) == faceTexcoords;
        for (uint64_t i = 0; i < items; ++i) {
          if (!body.read(pr.type, value)) return truncated();
          if (keepUVs) polygonUVs.push_back(value);
          if (keep) {
            if (!isWholeNumber(value) || value < 0 || value >= 4294967295.0)
              return "face " + std::to_string(record) + " has a bad vertex index";
            polygon.push_back(uint32_t(value));
          }
        }
      }
      if (isVertex) {
        // Positions and UVs must be numbers a float holds; a normal that is not is dropped below.
        for (const int r : {0, 1, 2, 6, 7})
          if (!std::isfinite(values[r]) || std::fabs(values[r]) > double(std::numeric_limits<float>::max()))
            return "vertex " + std::to_string(record) + " has a position or texture coordinate out of range";
        mesh.positions.emplace_back(values[0], values[1], values[2]);
        if (haveNormals) normals.emplace_back(values[3], values[4], values[5]);
        if (haveUVs) mesh.uvs.emplace_back(float(values[6]), float(1.0 - values[7]));
      } else if (isFace) {
        if (polygon.size() < 3) {
          ++shortFaces;
          continue;
        }
        mesh.polygonSizes.push_back(uint32_t(polygon.size()));
        mesh.corners.insert(mesh.corners.end(), polygon.begin(), polygon.end());
        if (faceTexcoords >= 0) {
          bool usable = polygonUVs.size() == 2 * polygon.size();
          for (const double t : polygonUVs) usable &= std::isfinite(t) && std::fabs(t) <= double(std::numeric_limits<float>::max());
          if (!usable) cornerUVsBroken = true;
          polygonUVs.resize(2 * polygon.size(), 0.0);
          for (size_t c = 0; c < polygon.size(); ++c)
            cornerUVs.emplace_back(float(polygonUVs[2 * c]), float(1.0 - polygonUVs[2 * c + 1]));
        }
      }
    }
  }
  if (!haveVertices) return "no vertex element";
  if (mesh.polygonSizes.empty()) return "no faces";
  for (const uint32_t c : mesh.corners)
    if (c >= mesh.positions.size())
      return "a face refers to vertex " + std::to_string(c) + " of " + std::to_string(mesh.positions.size()) + " (0-based)";
  if (haveNormals) {
    for (const glm::dvec3& n : normals) {
      glm::vec3 unit;
      if (!unitNormal(n, unit)) {
        mesh.normals.clear();
        notes.push_back("normals of zero length or not numbers on some vertices: read without normals");
        break;
      }
      mesh.normals.push_back(unit);
    }
  }
  // Per-corner UVs (where the vertices have none): each distinct (vertex, UV) a vertex, in the
  // order of the vertex index, then the UV.
  if (!cornerUVs.empty() && !haveUVs) {
    if (cornerUVsBroken) {
      notes.push_back("face texcoord lists that do not match their faces, or not numbers: read without UVs");
    } else {
      struct Key {
        uint32_t vertex;
        float u, v;
        uint32_t corner;
      };
      std::vector<Key> keys(mesh.corners.size());
      for (size_t c = 0; c < keys.size(); ++c) keys[c] = {mesh.corners[c], cornerUVs[c].x, cornerUVs[c].y, uint32_t(c)};
      auto sameVertex = [](const Key& a, const Key& b) {
        return a.vertex == b.vertex && std::memcmp(&a.u, &b.u, 4) == 0 && std::memcmp(&a.v, &b.v, 4) == 0;
      };
      std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
        uint32_t au, av, bu, bv;
        std::memcpy(&au, &a.u, 4), std::memcpy(&av, &a.v, 4), std::memcpy(&bu, &b.u, 4), std::memcpy(&bv, &b.v, 4);
        return std::tie(a.vertex, au, av, a.corner) < std::tie(b.vertex, bu, bv, b.corner);
      });
      PlainMesh split;
      split.polygonSizes = mesh.polygonSizes;
      split.corners.resize(mesh.corners.size());
      for (size_t k = 0; k < keys.size(); ++k) {
        if (k == 0 || !sameVertex(keys[k], keys[k - 1])) {
          split.positions.push_back(mesh.positions[keys[k].vertex]);
          if (!mesh.normals.empty()) split.normals.push_back(mesh.normals[keys[k].vertex]);
          split.uvs.emplace_back(keys[k].u, keys[k].v);
        }
        split.corners[keys[k].corner] = uint32_t(split.positions.size() - 1);
      }
      mesh = std::move(split);
    }
  } else if (!cornerUVs.empty()) {
    skippedProperties.push_back("face.texcoord");  // the vertices' own UVs are read
  }
  std::vector<PlainMaterial> materials;
  if (!textureFile.empty()) {
    const std::string why = readBeside ? readBeside(textureFile, nullptr) : "no folder to read it from";
    if (why.empty()) {
      materials.push_back(PlainMaterial{});
      materials[0].baseColorUri = uriFromPath(textureFile);
      mesh.polygonMaterials.assign(mesh.polygonSizes.size(), 0);
    } else {
      notes.push_back("texture '" + textureFile + "' (comment TextureFile) cannot be read (" + why + "): read without it");
    }
  }
  auto list = [](const std::vector<std::string>& names) {
    std::string s;
    for (size_t k = 0; k < names.size() && k < 6; ++k) s += (k ? ", " : "") + names[k];
    return names.size() > 6 ? s + ", ..." : s;
  };
  if (unknownHeaderLines)
    notes.push_back(std::to_string(unknownHeaderLines) + " header line(s) not PLY skipped (the first: '" + firstUnknownHeaderLine + "')");
  if (!skippedElements.empty()) notes.push_back("PLY elements not read: " + list(skippedElements));
  if (!skippedProperties.empty()) notes.push_back("PLY properties not read: " + list(skippedProperties));
  if (shortFaces) notes.push_back(std::to_string(shortFaces) + " faces with fewer than 3 corners skipped");
  return plainMeshesToGlb({mesh}, materials, "gltf-uvpreserve PLY reader", glb);
}

}  // namespace detail
}  // namespace uvp
