// Wavefront OBJ read as a glTF document (mesh_files.h).
#include "mesh_files.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <string_view>
#include <tuple>

#include <glm/glm.hpp>

namespace uvp {
namespace detail {
namespace {

// A face corner's position, UV and normal indices, 0-based (-1: absent). 32 bits: a scan's OBJ
// holds millions of corners, and a glTF mesh cannot index more than 2^32 vertices anyway.
struct Corner {
  int32_t v = -1, t = -1, n = -1;
  bool operator==(const Corner& o) const { return v == o.v && t == o.t && n == o.n; }
};

struct Face {
  uint32_t firstCorner = 0, cornerCount = 0;
  uint32_t object = 0, group = 0;  // the `o` and `g` in force at the face (0: none yet)
  uint32_t material = 0;           // the `usemtl` in force (an index into materialNames; 0: none)
};

struct Parsed {
  std::vector<glm::vec3> positions;  // as glTF stores them
  std::vector<glm::dvec3> normals;   // made unit length once the file is read
  std::vector<glm::dvec2> uvs;       // v flipped once the file is read
  std::vector<Corner> corners;
  std::vector<Face> faces;
  std::vector<std::string> objectNames{""}, groupNames{""};  // index 0: before any o / g
  std::vector<std::string> materialNames{""};                 // index 0: no usemtl yet
  std::map<std::string, uint32_t> materialIds;
  uint32_t material = 0;
  std::vector<std::string> libraries;  // mtllib file names, in order
  // Counted for the notes: what the file holds that a glTF mesh here has no place for.
  size_t linesAndPoints = 0, freeForm = 0, shortFaces = 0, colouredVertices = 0;
  bool textureMaps = false;  // usemap / maplib
  std::string unknownKeyword;
};

std::string atLine(size_t line, const std::string& what) { return "line " + std::to_string(line) + ": " + what; }

// One statement (comments and continuations already removed). Returns "" or the error.
std::string parseStatement(std::string_view s, size_t lineNumber, Parsed& p) {
  size_t at = 0;
  const std::string_view keyword = nextToken(s, at);
  if (keyword.empty()) return "";
  auto numbers = [&](double* out, int least, int most, int& count) -> std::string {
    count = 0;
    for (std::string_view token = nextToken(s, at); !token.empty(); token = nextToken(s, at)) {
      double value = 0;
      if (!parseWhole(token, value))
        return atLine(lineNumber, "'" + std::string(keyword) + "' has a value that is not a number: '" + std::string(token) + "'");
      if (!std::isfinite(value) || std::fabs(value) > double(std::numeric_limits<float>::max()))
        return atLine(lineNumber, "'" + std::string(keyword) + "' has a value out of range: '" + std::string(token) + "'");
      if (count < most) out[count] = value;
      ++count;
    }
    if (count < least)
      return atLine(lineNumber, "'" + std::string(keyword) + "' needs " + std::to_string(least) + " numbers, has " + std::to_string(count));
    return "";
  };
  if ((keyword == "v" || keyword == "vt" || keyword == "vn") &&
      std::max({p.positions.size(), p.uvs.size(), p.normals.size()}) >= size_t(std::numeric_limits<int32_t>::max()))
    return atLine(lineNumber, "more than 2^31 - 1 elements of one kind");
  if (keyword == "v") {
    double xyz[3];
    int count = 0;
    if (std::string why = numbers(xyz, 3, 3, count); !why.empty()) return why;
    if (count >= 6) ++p.colouredVertices;  // x y z r g b: a common extension (MeshLab, ZBrush)
    p.positions.emplace_back(xyz[0], xyz[1], xyz[2]);
  } else if (keyword == "vt") {
    double uv[2] = {0, 0};
    int count = 0;
    if (std::string why = numbers(uv, 1, 2, count); !why.empty()) return why;
    p.uvs.emplace_back(uv[0], uv[1]);
  } else if (keyword == "vn") {
    double n[3];
    int count = 0;
    if (std::string why = numbers(n, 3, 3, count); !why.empty()) return why;
    p.normals.emplace_back(n[0], n[1], n[2]);
  } else if (keyword == "f") {
    Face face;
    face.firstCorner = uint32_t(p.corners.size());
    face.object = uint32_t(p.objectNames.size() - 1);
    face.group = uint32_t(p.groupNames.size() - 1);
    face.material = p.material;
    if (p.corners.size() >= size_t(std::numeric_limits<uint32_t>::max()) - 1024)
      return atLine(lineNumber, "more face corners than 2^32");
    for (std::string_view token = nextToken(s, at); !token.empty(); token = nextToken(s, at)) {
      // v, v/vt, v//vn or v/vt/vn; a negative index counts back from the last element read.
      std::string_view part[3];
      int parts = 0;
      size_t from = 0;
      for (;;) {
        const size_t slash = token.find('/', from);
        if (parts == 3) return atLine(lineNumber, "face corner '" + std::string(token) + "' has more than three indices");
        part[parts++] = token.substr(from, slash == std::string_view::npos ? std::string_view::npos : slash - from);
        if (slash == std::string_view::npos) break;
        from = slash + 1;
      }
      const size_t counts[3] = {p.positions.size(), p.uvs.size(), p.normals.size()};
      int64_t resolved[3] = {-1, -1, -1};
      for (int k = 0; k < parts; ++k) {
        if (part[k].empty()) {
          if (k == 0) return atLine(lineNumber, "face corner '" + std::string(token) + "' has no position index");
          continue;
        }
        int64_t index = 0;
        if (!parseWhole(part[k], index) || index == 0)
          return atLine(lineNumber, "face corner '" + std::string(token) + "' has a bad index");
        // Positive indices may refer ahead (checked once the file is read); negative ones are
        // relative to what has been read so far.
        if (index < 0) {
          if (-index > int64_t(counts[k]))
            return atLine(lineNumber, "face corner '" + std::string(token) + "' refers before the first element");
          resolved[k] = int64_t(counts[k]) + index;
        } else {
          if (index > std::numeric_limits<int32_t>::max())
            return atLine(lineNumber, "face corner '" + std::string(token) + "' has an index beyond 2^31");
          resolved[k] = index - 1;
        }
      }
      p.corners.push_back({int32_t(resolved[0]), int32_t(resolved[1]), int32_t(resolved[2])});
      ++face.cornerCount;
    }
    if (face.cornerCount < 3) {
      p.corners.resize(face.firstCorner);
      ++p.shortFaces;
    } else {
      p.faces.push_back(face);
    }
  } else if (keyword == "o" || keyword == "g") {
    const std::string name(trimmed(s.substr(at)));
    (keyword == "o" ? p.objectNames : p.groupNames).push_back(name);
  } else if (keyword == "usemtl") {
    const std::string name(trimmed(s.substr(at)));
    const auto id = p.materialIds.emplace(name, uint32_t(p.materialNames.size()));
    if (id.second) p.materialNames.push_back(name);
    p.material = name.empty() ? 0 : id.first->second;
  } else if (keyword == "mtllib") {
    // The whole rest of the line: exporters keep spaces in file names (the format would split
    // them into several libraries; readLibraries tries that when the whole name is missing).
    if (std::string name(trimmed(s.substr(at))); !name.empty()) p.libraries.push_back(name);
  } else if (keyword == "usemap" || keyword == "maplib") {
    p.textureMaps = true;
  } else if (keyword == "l" || keyword == "p") {
    ++p.linesAndPoints;
  } else if (keyword == "vp" || keyword == "cstype" || keyword == "deg" || keyword == "bmat" || keyword == "step" ||
             keyword == "curv" || keyword == "curv2" || keyword == "surf" || keyword == "parm" || keyword == "trim" ||
             keyword == "hole" || keyword == "scrv" || keyword == "sp" || keyword == "end" || keyword == "con") {
    ++p.freeForm;
  } else if (keyword == "s" || keyword == "mg" || keyword == "lod" || keyword == "bevel" || keyword == "c_interp" ||
             keyword == "d_interp" || keyword == "shadow_obj" || keyword == "trace_obj" || keyword == "ctech" ||
             keyword == "stech" || keyword == "call" || keyword == "csh") {
    // Display and rendering hints: nothing to carry.
  } else if (p.unknownKeyword.empty()) {
    p.unknownKeyword = printable(keyword);
  }
  return "";
}

std::string parseObj(const unsigned char* data, size_t size, Parsed& p) {
  size_t start = 0;
  if (std::string why = textEncoding(data, size, start); !why.empty()) return why;
  const std::string_view text(reinterpret_cast<const char*>(data + start), size - start);
  std::string joined;  // a statement continued over lines with a trailing backslash
  size_t lineNumber = 0, statementLine = 0;
  for (size_t at = 0; at < text.size();) {
    size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(at, end - at);
    at = end + 1;
    ++lineNumber;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trimmed(line);
    if (!line.empty() && line.back() == '\\') {
      if (joined.empty()) statementLine = lineNumber;
      joined.append(line.substr(0, line.size() - 1)).push_back(' ');
      continue;
    }
    size_t number = lineNumber;
    if (!joined.empty()) {
      joined.append(line);
      line = joined;
      number = statementLine;
    }
    if (std::string why = parseStatement(line, number, p); !why.empty()) return why;
    joined.clear();
  }
  if (!joined.empty())
    if (std::string why = parseStatement(joined, statementLine, p); !why.empty()) return why;
  for (const Corner& c : p.corners)
    if (c.v >= int64_t(p.positions.size()) || c.t >= int64_t(p.uvs.size()) || c.n >= int64_t(p.normals.size()))
      return "a face refers to " +
             std::string(c.v >= int64_t(p.positions.size()) ? "vertex " + std::to_string(c.v + 1) + " of " + std::to_string(p.positions.size())
                         : c.t >= int64_t(p.uvs.size()) ? "texture coordinate " + std::to_string(c.t + 1) + " of " + std::to_string(p.uvs.size())
                                                        : "normal " + std::to_string(c.n + 1) + " of " + std::to_string(p.normals.size()));
  return "";
}

// The directory part of a relative path, with its slash ("" for none).
std::string folderOf(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}

// An MTL library's materials: newmtl, Kd and map_Kd (with -s, -o and -clamp); `folder` is the
// library's folder relative to the OBJ's, where its texture paths start. Other maps are named in
// `skippedMaps`; a texture that cannot be found is dropped and named in `notes`.
void parseMtl(std::string_view text, const std::string& folder, const ReadBeside& readBeside,
              std::vector<PlainMaterial>& materials, std::vector<std::string>& skippedMaps, std::vector<std::string>& notes) {
  for (size_t at = 0; at < text.size();) {
    size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(at, end - at);
    at = end + 1;
    if (const size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trimmed(line);
    size_t pos = 0;
    const std::string_view keyword = nextToken(line, pos);
    if (keyword == "newmtl") {
      materials.push_back(PlainMaterial{});
      materials.back().name = std::string(trimmed(line.substr(pos)));
      materials.back().baseColor = glm::vec4(0.8f, 0.8f, 0.8f, 1.0f);  // the format's usual default
      continue;
    }
    if (materials.empty()) continue;
    PlainMaterial& m = materials.back();
    if (keyword == "Kd") {
      double rgb[3] = {0.8, 0.8, 0.8};
      int k = 0;
      for (std::string_view token = nextToken(line, pos); !token.empty() && k < 3; token = nextToken(line, pos))
        if (!parseWhole(token, rgb[k++])) k = 4;
      if (k == 1) rgb[1] = rgb[2] = rgb[0];  // "Kd r" stands for grey
      if (k == 1 || k == 3) {
        if (m.baseColorUri.empty())  // (a texture stands alone: below)
          for (int c = 0; c < 3; ++c) m.baseColor[c] = float(std::clamp(std::isfinite(rgb[c]) ? rgb[c] : 0.8, 0.0, 1.0));
      }
    } else if (keyword == "map_Kd") {
      // Options, then the file name (the rest of the line: names may hold spaces).
      glm::dvec2 scale(1.0), offset(0.0);
      bool clamp = false;
      for (;;) {
        const size_t before = pos;
        const std::string_view option = nextToken(line, pos);
        if (option.size() < 2 || option[0] != '-' || std::isdigit((unsigned char)option[1])) {
          pos = before;
          break;
        }
        // Each option's values: as many numbers (or on/off) as follow it.
        std::vector<double> values;
        std::string flag;
        for (;;) {
          const size_t valueAt = pos;
          const std::string_view value = nextToken(line, pos);
          double number = 0;
          if (!value.empty() && parseWhole(value, number)) {
            values.push_back(number);
          } else if (value == "on" || value == "off") {
            flag = std::string(value);
          } else if (option == "-imfchan" && value.size() == 1) {
            flag = std::string(value);
          } else {
            pos = valueAt;
            break;
          }
          if (!flag.empty()) break;
        }
        if (option == "-s" && !values.empty()) scale = glm::dvec2(values[0], values.size() > 1 ? values[1] : 1.0);
        else if (option == "-o" && !values.empty()) offset = glm::dvec2(values[0], values.size() > 1 ? values[1] : 0.0);
        else if (option == "-clamp") clamp = flag == "on";
      }
      const std::string file(trimmed(line.substr(pos)));
      if (file.empty()) continue;
      // The path as written, else the file of that name beside the library: exporters write
      // absolute paths of the machine they ran on (C:\Users\...\scan.jpg).
      std::string found, why;
      const std::string name = file.substr(file.find_last_of("/\\") == std::string::npos ? 0 : file.find_last_of("/\\") + 1);
      for (const std::string& candidate : {folder + file, file, folder + name}) {
        why = readBeside(candidate, nullptr);
        if (why.empty()) {
          found = candidate;
          break;
        }
      }
      if (found.empty()) {
        notes.push_back("material '" + m.name + "': texture '" + file + "' not found beside the MTL (" + why + "): read without it");
        continue;
      }
      m.baseColorUri = uriFromPath(found);
      // The texture alone, as Blender's and obj2gltf's importers take it: exporters write Kd 0.64
      // or 0.8 beside a photo texture meant to be seen as it is.
      m.baseColor = glm::vec4(1.0f);
      m.clamp = clamp;
      // OBJ's texture coordinate u' = s u + o (v upwards); in glTF's v, downwards:
      // v'_gltf = 1 - (s (1 - v_gltf) + o) = s v_gltf + (1 - s - o).
      m.uvScale = glm::vec2(float(scale.x), float(scale.y));
      m.uvOffset = glm::vec2(float(offset.x), float(1.0 - scale.y - offset.y));
    } else if (keyword.substr(0, 4) == "map_" || keyword == "bump" || keyword == "norm" || keyword == "disp" ||
               keyword == "decal" || keyword == "refl") {
      const std::string k(keyword);
      if (std::find(skippedMaps.begin(), skippedMaps.end(), k) == skippedMaps.end()) skippedMaps.push_back(k);
    }
  }
}

// Every library the OBJ names, read through readBeside; materials in library order.
std::vector<PlainMaterial> readLibraries(const Parsed& p, const ReadBeside& readBeside, std::vector<std::string>& notes) {
  std::vector<PlainMaterial> materials;
  std::vector<std::string> skippedMaps;
  auto read = [&](const std::string& name, std::vector<unsigned char>& bytes) {
    return readBeside ? readBeside(name, &bytes) : std::string("no folder to read it from");
  };
  for (const std::string& library : p.libraries) {
    std::vector<std::pair<std::string, std::vector<unsigned char>>> found(1);
    if (std::string why = read(library, found[0].second); why.empty()) {
      found[0].first = library;
    } else if (library.find(' ') != std::string::npos && readBeside) {
      // "mtllib a.mtl b.mtl": several libraries, as the format defines.
      found.clear();
      size_t pos = 0;
      for (std::string_view token = nextToken(library, pos); !token.empty(); token = nextToken(library, pos)) {
        std::vector<unsigned char> bytes;
        if (std::string whyNot = read(std::string(token), bytes); whyNot.empty())
          found.emplace_back(std::string(token), std::move(bytes));
        else
          notes.push_back("material library '" + std::string(token) + "' cannot be read (" + whyNot + "): its materials are left out");
      }
    } else {
      notes.push_back("material library '" + library + "' cannot be read (" + why + "): its materials are left out");
      found.clear();
    }
    for (const auto& [name, bytes] : found) {
      size_t start = 0;
      if (std::string why = textEncoding(bytes.data(), bytes.size(), start); !why.empty()) {
        notes.push_back("material library '" + name + "' is " + why + ": its materials are left out");
        continue;
      }
      parseMtl(std::string_view(reinterpret_cast<const char*>(bytes.data() + start), bytes.size() - start), folderOf(name), readBeside,
               materials, skippedMaps, notes);
    }
  }
  if (!skippedMaps.empty()) {
    std::string list;
    for (const std::string& k : skippedMaps) list += (list.empty() ? "" : ", ") + k;
    notes.push_back("material maps not read: " + list + " (only map_Kd)");
  }
  return materials;
}

}  // namespace

std::string objToGlb(const unsigned char* data, size_t size, const ReadBeside& readBeside,
                     std::vector<unsigned char>& glb, std::vector<std::string>& notes) {
  glb.clear();
  Parsed p;
  if (std::string why = parseObj(data, size, p); !why.empty()) return why;
  if (p.faces.empty()) {
    if (!p.unknownKeyword.empty() && p.positions.empty())
      return "not an OBJ file (no faces; the first unknown statement is '" + p.unknownKeyword + "')";
    return "no faces (f lines)";
  }

  // Objects: `o` where the file names any (Blender's export), else `g` (Maya's, 3ds Max's), else
  // the whole file; in the order of their first face.
  const bool byObject = p.objectNames.size() > 1;
  const bool byGroup = !byObject && p.groupNames.size() > 1;
  std::vector<uint32_t> objectOf(p.faces.size());
  std::vector<std::string> names;
  {
    std::map<std::pair<uint32_t, std::string>, uint32_t> ids;  // keyed by name too: `g a` twice is one object
    for (size_t f = 0; f < p.faces.size(); ++f) {
      const uint32_t key = byObject ? p.faces[f].object : byGroup ? p.faces[f].group : 0;
      const std::string& name = byObject ? p.objectNames[key] : byGroup ? p.groupNames[key] : p.objectNames[0];
      // Objects are told apart by `o` line (two objects may share a name), groups by name.
      const auto id = ids.emplace(std::make_pair(byGroup ? 0u : key, name), uint32_t(names.size()));
      if (id.second) names.push_back(name);
      objectOf[f] = id.first->second;
    }
  }

  // Faces bucketed by object (a counting sort: one pass, whatever the number of objects).
  std::vector<uint32_t> objectStart(names.size() + 1, 0), facesByObject(p.faces.size());
  for (const uint32_t o : objectOf) ++objectStart[o + 1];
  for (size_t o = 0; o < names.size(); ++o) objectStart[o + 1] += objectStart[o];
  {
    std::vector<uint32_t> next(objectStart.begin(), objectStart.end() - 1);
    for (size_t f = 0; f < p.faces.size(); ++f) facesByObject[next[objectOf[f]]++] = uint32_t(f);
  }

  // Each usemtl name's material (-1: none, or not in any library).
  const std::vector<PlainMaterial> materials = readLibraries(p, readBeside, notes);
  std::vector<int> materialOf(p.materialNames.size(), -1);
  std::vector<std::string> undefined;
  for (size_t k = 1; k < p.materialNames.size(); ++k) {
    for (size_t m = 0; m < materials.size(); ++m)
      if (materials[m].name == p.materialNames[k]) materialOf[k] = int(m);
    if (materialOf[k] < 0 && !p.libraries.empty()) undefined.push_back(p.materialNames[k]);
  }
  if (!undefined.empty()) {
    std::string list;
    for (size_t k = 0; k < undefined.size() && k < 6; ++k) list += (k ? ", " : "") + undefined[k];
    notes.push_back("materials not defined in the MTL libraries read (their faces get none): " + list + (undefined.size() > 6 ? ", ..." : ""));
  }
  if (p.libraries.empty() && p.materialNames.size() > 1) notes.push_back("usemtl without an mtllib: the faces get no material");

  std::vector<PlainMesh> meshes(names.size());
  size_t droppedNormals = 0, partialUVs = 0, partialNormals = 0;
  for (uint32_t object = 0; object < names.size(); ++object) {
    const uint32_t* faces = &facesByObject[objectStart[object]];
    const size_t faceCount = objectStart[object + 1] - objectStart[object];
    bool allUVs = true, allNormals = true, anyUVs = false, anyNormals = false;
    size_t cornerCount = 0;
    for (size_t i = 0; i < faceCount; ++i) {
      const Face& face = p.faces[faces[i]];
      cornerCount += face.cornerCount;
      for (uint32_t k = 0; k < face.cornerCount; ++k) {
        const Corner& c = p.corners[face.firstCorner + k];
        allUVs &= c.t >= 0, anyUVs |= c.t >= 0;
        allNormals &= c.n >= 0, anyNormals |= c.n >= 0;
      }
    }
    partialUVs += anyUVs && !allUVs;
    partialNormals += anyNormals && !allNormals;
    auto kept = [&](Corner c) {
      if (!allUVs) c.t = -1;
      if (!allNormals) c.n = -1;
      return c;
    };
    // The object's vertices: its distinct corners, in the order of their position (then UV and
    // normal) indices, so that an OBJ written from a glTF mesh reads back with its vertex order
    // (the transfer breaks ties by vertex index).
    std::vector<Corner> distinct;
    distinct.reserve(cornerCount);
    for (size_t i = 0; i < faceCount; ++i) {
      const Face& face = p.faces[faces[i]];
      for (uint32_t k = 0; k < face.cornerCount; ++k) distinct.push_back(kept(p.corners[face.firstCorner + k]));
    }
    auto byIndices = [](const Corner& a, const Corner& b) { return std::tie(a.v, a.t, a.n) < std::tie(b.v, b.t, b.n); };
    std::sort(distinct.begin(), distinct.end(), byIndices);
    distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
    PlainMesh& mesh = meshes[object];
    mesh.name = names[object];
    bool normalsUsable = allNormals;
    for (const Corner& c : distinct) {
      mesh.positions.push_back(p.positions[size_t(c.v)]);
      if (allUVs) mesh.uvs.emplace_back(float(p.uvs[size_t(c.t)].x), float(1.0 - p.uvs[size_t(c.t)].y));
      if (normalsUsable) {
        glm::vec3 unit;
        normalsUsable = unitNormal(p.normals[size_t(c.n)], unit);
        mesh.normals.push_back(unit);
      }
    }
    if (allNormals && !normalsUsable) {
      mesh.normals.clear();
      ++droppedNormals;
    }
    mesh.polygonSizes.reserve(faceCount);
    mesh.corners.reserve(cornerCount);
    for (size_t i = 0; i < faceCount; ++i) {
      const Face& face = p.faces[faces[i]];
      mesh.polygonSizes.push_back(face.cornerCount);
      mesh.polygonMaterials.push_back(materialOf[face.material]);
      for (uint32_t k = 0; k < face.cornerCount; ++k)
        mesh.corners.push_back(uint32_t(
            std::lower_bound(distinct.begin(), distinct.end(), kept(p.corners[face.firstCorner + k]), byIndices) -
            distinct.begin()));
    }
  }

  if (p.textureMaps) notes.push_back("usemap / maplib texture maps are not read");
  if (p.linesAndPoints) notes.push_back(std::to_string(p.linesAndPoints) + " line and point elements skipped");
  if (p.freeForm) notes.push_back(std::to_string(p.freeForm) + " free-form curve and surface statements skipped");
  if (p.shortFaces) notes.push_back(std::to_string(p.shortFaces) + " faces with fewer than 3 corners skipped");
  if (p.colouredVertices) notes.push_back("vertex colours (v x y z r g b) are not read");
  if (partialUVs) notes.push_back(std::to_string(partialUVs) + " object(s) with texture coordinates on only some face corners: read without them");
  if (partialNormals + droppedNormals)
    notes.push_back(std::to_string(partialNormals + droppedNormals) +
                    " object(s) with normals missing or of zero length on some face corners: read without normals");
  if (!p.unknownKeyword.empty()) notes.push_back("unknown statements skipped (the first: '" + p.unknownKeyword + "')");
  p = Parsed{};  // the file's arrays are not needed to write the GLB
  return plainMeshesToGlb(meshes, materials, "gltf-uvpreserve OBJ reader", glb);
}

}  // namespace detail
}  // namespace uvp
