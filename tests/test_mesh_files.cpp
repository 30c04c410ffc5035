// Wavefront OBJ and PLY inputs (src/obj_read.cpp, src/ply_read.cpp): what remeshers write, read
// as the glTF they stand for.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <sstream>
#include <fstream>
#include <string>
#include <vector>

#include "uvpreserve/convert.h"
#include "uvpreserve/gltf.h"
#include "test_util.h"

namespace fs = std::filesystem;
using uvp::ErrorKind;
using uvp::LoadedScene;
using uvp::LoadOptions;
using uvp::Status;

namespace {

Status loadText(const std::string& text, LoadedScene& scene, const std::string& name = "remesh.obj") {
  return uvp::loadSceneFromMemory(reinterpret_cast<const unsigned char*>(text.data()), text.size(), "", name,
                                  LoadOptions{}, scene);
}

bool hasWarning(const LoadedScene& scene, const std::string& part) {
  for (const std::string& w : scene.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

const fs::path kSampleScene = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
const fs::path kSampleRemesh = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";

// The sample original's base colour image, as the file a scan's texture would be.
void writeSampleTexture(const fs::path& file) {
  const uvp_test::Glb glb = uvp_test::parseGlb(uvp_test::readFileBytes(kSampleScene));
  const nlohmann::json& view = glb.doc["bufferViews"][glb.doc["images"][0]["bufferView"].get<size_t>()];
  std::ofstream(file, std::ios::binary)
      .write(reinterpret_cast<const char*>(glb.bin.data() + view.value("byteOffset", size_t(0))),
             std::streamsize(view["byteLength"].get<size_t>()));
}

// The sample converted from its GLB original and from `original` (the same scene in another
// format), one thread each.
void convertSampleBothWays(const fs::path& original, uvp::ConvertResult& fromGltf, uvp::ConvertResult& fromFile) {
  uvp::ConvertOptions options;
  options.transfer.threads = 1;
  REQUIRE(uvp::convertScenes(kSampleScene.string(), kSampleRemesh.string(), options, fromGltf).ok());
  const Status s = uvp::convertScenes(original.string(), kSampleRemesh.string(), options, fromFile);
  REQUIRE_MESSAGE(s.ok(), s.message);
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "obj" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST_CASE("obj: a quad, a pentagon and a triangle with every corner form, negative indices and continuations") {
  // A unit quad in z = 0 whose 0-2 diagonal is the longer one (corner 2 pulled out), a pentagon in
  // its own object, and a triangle written with relative indices over a continued line.
  const std::string text =
      "# a comment\n"
      "mtllib shoe.mtl\n"
      "o Quad\n"
      "v 0 0 0\nv 1 0 0\nv 2 2 0   # trailing comment\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 0 2\n"  // not unit: read as (0, 0, 1)
      "usemtl leather\n"
      "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
      "o Pentagon\n"
      "v 0 0 1\nv 1 0 1\nv 1.5 1 1\nv 0.5 1.5 1\nv -0.5 1 1\n"
      "f 5 6 7 8 9\r\n"
      "v 3 0 0\nv 4 0 0\nv 3 1 0\n"
      "f -3 \\\n -2 -1\n"
      "l 1 2\n";
  LoadedScene scene;
  const Status s = loadText(text, scene);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(scene.primitives.size() == 2);
  const auto& quad = scene.primitives[0];
  CHECK(quad.nodeName == "Quad");
  CHECK(quad.meshName == "Quad");
  REQUIRE(quad.positions.size() == 4);
  // The shorter diagonal 1-3 (length sqrt 2 against sqrt 8): triangles (0, 1, 3) and (1, 2, 3).
  CHECK(quad.indices == std::vector<uint32_t>{0, 1, 3, 1, 2, 3});
  REQUIRE(quad.uvs.size() == 4);
  CHECK(quad.uvs[2].x == doctest::Approx(1.0));
  CHECK(quad.uvs[2].y == doctest::Approx(0.0));  // OBJ's v = 1 is glTF's top row
  CHECK(quad.uvs[0].y == doctest::Approx(1.0));
  REQUIRE(quad.normals.size() == 4);
  CHECK(quad.normals[0].z == doctest::Approx(1.0));
  const auto& pentagon = scene.primitives[1];
  CHECK(pentagon.nodeName == "Pentagon");
  // A fan from its first corner, then the triangle of relative indices (vertices 10, 11, 12).
  REQUIRE(pentagon.indices.size() == 12);
  CHECK(std::vector<uint32_t>(pentagon.indices.begin(), pentagon.indices.begin() + 9) ==
        std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4});
  CHECK(pentagon.positions[pentagon.indices[9]] == glm::vec3(3, 0, 0));
  CHECK(pentagon.positions[pentagon.indices[11]] == glm::vec3(3, 1, 0));
  CHECK(pentagon.uvs.empty());
  CHECK(pentagon.normals.empty());
  CHECK(hasWarning(scene, "remesh.obj: material library 'shoe.mtl' cannot be read"));  // no folder to read from
  CHECK(hasWarning(scene, "1 line and point elements skipped"));
}

TEST_CASE("obj: concave polygons are cut into triangles inside them (an L-shaped hexagon, a dart-shaped quad)") {
  // The L: corners counter-clockwise from (2, 0), area 3 (a 2 x 2 square less a 1 x 1 corner): a
  // fan from its first corner would cover the missing corner. The dart: area 2.1, its reflex
  // corner the second; its shorter diagonal, first to third, runs outside it.
  const std::string text =
      "o L\nv 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 2 3 4 5 6 1\n"
      "o Dart\nv 10 0 0\nv 11 0.9 0\nv 12 0 0\nv 11 3 0\nf 7 8 9 10\n";
  LoadedScene scene;
  REQUIRE(loadText(text, scene).ok());
  REQUIRE(scene.primitives.size() == 2);
  for (size_t k = 0; k < 2; ++k) {
    const auto& p = scene.primitives[k];
    INFO(p.nodeName);
    REQUIRE(p.indices.size() == 3 * (p.positions.size() - 2));
    double total = 0;
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]], c = p.positions[p.indices[t + 2]];
      const double z = double((b - a).x) * (c - a).y - double((c - a).x) * (b - a).y;
      CHECK(z > 0);  // counter-clockwise like the polygon: no triangle folded over
      total += 0.5 * z;
    }
    CHECK(total == doctest::Approx(k == 0 ? 3.0 : 2.1));
  }
}

TEST_CASE("obj: corners that share a position but not a UV are two vertices, and groups name objects when there is no o") {
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 0.5 0\nvt 0.5 1\nvt 0 1\nvt 1 0\nvt 1 1\n"
      "g Upper\n"
      "f 1/1 2/2 3/3\n"
      "g Sole\n"
      "f 1/4 3/6 4/5\n"
      "g Upper\n"
      "f 3/3 2/2 1/1\n";
  LoadedScene scene;
  const Status s = loadText(text, scene);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(scene.primitives.size() == 2);
  CHECK(scene.primitives[0].nodeName == "Upper");
  CHECK(scene.primitives[0].positions.size() == 3);  // both faces of Upper share their three corners
  CHECK(scene.primitives[0].indices == std::vector<uint32_t>{0, 1, 2, 2, 1, 0});
  CHECK(scene.primitives[1].nodeName == "Sole");
  CHECK(scene.primitives[1].positions.size() == 3);
}

TEST_CASE("obj: UVs or normals on only some corners are dropped for that object, with a warning") {
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\nvn 0 0 0\n"
      "o A\nf 1/1 2/1 3/1\nf 2 4 3\n"
      "o B\nf 1//1 2//2 3//1\n";
  LoadedScene scene;
  REQUIRE(loadText(text, scene).ok());
  REQUIRE(scene.primitives.size() == 2);
  CHECK(scene.primitives[0].uvs.empty());
  CHECK(scene.primitives[1].normals.empty());  // a zero-length normal
  CHECK(hasWarning(scene, "1 object(s) with texture coordinates on only some face corners"));
  CHECK(hasWarning(scene, "1 object(s) with normals missing or of zero length"));
}

TEST_CASE("obj: malformed files are refused with the line and the reason") {
  struct Bad {
    const char* text;
    const char* reason;
  };
  const Bad cases[] = {
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4: face corner '0' has a bad index"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "a face refers to vertex 4 of 3"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2/1 3/1\nvt 0 0\n", "a face refers to texture coordinate 2 of 1"},
      {"v 0 0 0\nv 1 0 0\nf -3 -2 -1\n", "line 3: face corner '-3' refers before the first element"},
      {"v 0 0 zero\n", "line 1: 'v' has a value that is not a number: 'zero'"},
      {"v 0 0 1e39\n", "line 1: 'v' has a value out of range: '1e39'"},
      {"v 0 0 nan\n", "line 1: 'v' has a value out of range: 'nan'"},
      {"v 0 0\n", "line 1: 'v' needs 3 numbers, has 2"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", "line 4: face corner '1/1/1/1' has more than three indices"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n", "line 4: face corner '/1' has no position index"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces (f lines)"},
      {"", "no faces (f lines)"},
      {"MZ\x90\x00garbage\n", "not an OBJ file (no faces; the first unknown statement is 'MZ"},
  };
  for (const Bad& bad : cases) {
    INFO("text: " << bad.text);
    LoadedScene scene;
    const Status s = loadText(std::string(bad.text, bad.text + std::strlen(bad.text)), scene);
    REQUIRE(!s.ok());
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK_MESSAGE(s.message.rfind("remesh.obj: ", 0) == 0, s.message);
    CHECK_MESSAGE(s.message.find(bad.reason) != std::string::npos, s.message);
    CHECK(scene.primitives.empty());
  }
}

TEST_CASE("obj: other formats given by mistake are named in the error") {
  struct Foreign {
    std::string bytes, name, looks;
  };
  std::string stl(84, '\0');
  stl[80] = 1;
  stl += std::string(50, '\0');
  const Foreign cases[] = {
      {"ply\nformat binary_little_endian 1.0\nelement vertex 3\nend_header\n", "remesh.glb", "a PLY file (name it .ply to read it as one)"},
      {stl, "remesh.stl", "a binary STL file"},
      {"solid remesh\n facet normal 0 0 1\n", "remesh.stl", "an ASCII STL file"},
      {std::string("Kaydara FBX Binary  \0\x1a\0", 23), "remesh.fbx", "a binary FBX file"},
      {"\x89PNG\r\n\x1a\n", "remesh.glb", "a PNG image"},
      {"# Blender OBJ\nv 0 0 0\n", "remesh.txt", "a Wavefront OBJ file (name it .obj to read it as one)"},
  };
  for (const Foreign& f : cases) {
    INFO(f.name << ": " << f.looks);
    LoadedScene scene;
    const Status s = loadText(f.bytes, scene, f.name);
    REQUIRE(!s.ok());
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK_MESSAGE(s.message == f.name + ": not a glTF file: it looks like " + f.looks +
                                   "; this tool reads glTF 2.0 (.gltf, .glb), Wavefront OBJ (.obj) and PLY (.ply)",
                  s.message);
  }
  // glTF JSON is still read as such, a byte order mark and leading blank lines included.
  LoadedScene scene;
  const Status s = loadText("\xEF\xBB\xBF\n {\"asset\": {\"version\": \"2.0\"}}", scene, "empty.gltf");
  CHECK_MESSAGE(s.ok(), s.message);
}

namespace {

// A PLY file of positions (and normals) and polygons in the encoding asked, with the extra
// properties a real file has (colours, a quality, a per-face flag) around the ones read.
std::string plyFile(const std::string& format, const std::vector<glm::vec3>& positions, const std::vector<glm::vec3>& normals,
                    const std::vector<glm::vec2>& uvs, const std::vector<std::vector<uint32_t>>& polygons) {
  std::string t = "ply\nformat " + format + " 1.0\ncomment made by the test\nelement vertex " + std::to_string(positions.size()) +
                  "\nproperty float x\nproperty float y\nproperty float z\n";
  if (!normals.empty()) t += "property float nx\nproperty float ny\nproperty float nz\n";
  t += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!uvs.empty()) t += "property double s\nproperty double t\n";
  t += "element face " + std::to_string(polygons.size()) + "\nproperty list uchar int vertex_indices\nproperty uchar flags\n";
  t += "element edge 0\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  const bool ascii = format == "ascii", big = format == "binary_big_endian";
  auto put = [&](const void* value, size_t bytes) {
    unsigned char b[8];
    std::memcpy(b, value, bytes);
    if (big) std::reverse(b, b + bytes);
    t.append(reinterpret_cast<const char*>(b), bytes);
  };
  std::ostringstream text;
  text.precision(9);
  for (size_t v = 0; v < positions.size(); ++v) {
    std::vector<float> f = {positions[v].x, positions[v].y, positions[v].z};
    if (!normals.empty()) f.insert(f.end(), {normals[v].x, normals[v].y, normals[v].z});
    const unsigned char rgb[3] = {200, 100, 50};
    if (ascii) {
      for (float x : f) text << x << " ";
      text << "200 100 50";
      if (!uvs.empty()) text << " " << double(uvs[v].x) << " " << double(uvs[v].y);
      text << "\n";
    } else {
      for (float x : f) put(&x, 4);
      t.append(reinterpret_cast<const char*>(rgb), 3);
      if (!uvs.empty()) {
        const double st[2] = {uvs[v].x, uvs[v].y};
        put(&st[0], 8);
        put(&st[1], 8);
      }
    }
  }
  for (const auto& polygon : polygons) {
    if (ascii) {
      text << polygon.size();
      for (uint32_t c : polygon) text << " " << c;
      text << " 0\n";
    } else {
      t.push_back(char(polygon.size()));
      for (uint32_t c : polygon) {
        const int32_t i = int32_t(c);
        put(&i, 4);
      }
      t.push_back(0);
    }
  }
  return ascii ? t + text.str() : t;
}

}  // namespace

TEST_CASE("ply: ASCII, little- and big-endian files give the same mesh: quads split along the shorter diagonal, v flipped") {
  const std::vector<glm::vec3> positions = {{0, 0, 0}, {1, 0, 0}, {2, 2, 0}, {0, 1, 0}, {3, 0, 0}};
  const std::vector<glm::vec3> normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  const std::vector<glm::vec2> uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5f, 0.25f}};
  const std::vector<std::vector<uint32_t>> polygons = {{0, 1, 2, 3}, {1, 4, 2}};
  for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    INFO(format);
    LoadedScene scene;
    const Status s = loadText(plyFile(format, positions, normals, uvs, polygons), scene, "remesh.ply");
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(scene.primitives.size() == 1);
    const auto& p = scene.primitives[0];
    CHECK(p.positions == positions);
    CHECK(p.indices == std::vector<uint32_t>{0, 1, 3, 1, 2, 3, 1, 4, 2});
    REQUIRE(p.normals.size() == 5);
    CHECK(p.normals[4] == glm::vec3(0, 0, 1));
    REQUIRE(p.uvs.size() == 5);
    CHECK(p.uvs[4].x == doctest::Approx(0.5));
    CHECK(p.uvs[4].y == doctest::Approx(0.75));
    CHECK(hasWarning(scene, "remesh.ply: PLY elements not read: edge"));
    CHECK(hasWarning(scene, "PLY properties not read: vertex.red, vertex.green, vertex.blue, face.flags"));
  }
}

TEST_CASE("ply: malformed files are refused with the reason, before allocating for counts they cannot hold") {
  const std::string head = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar uint vertex_indices\nend_header\n";
  auto floats = [](std::vector<float> v) { return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4); };
  const std::string vertices = floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
  auto face = [](std::vector<uint32_t> c) {
    std::string f(1, char(c.size()));
    return f + std::string(reinterpret_cast<const char*>(c.data()), c.size() * 4);
  };
  struct Bad {
    std::string bytes, reason;
  };
  const Bad cases[] = {
      {"ply\nformat ascii 1.0\nelement vertex 3\n", "the header has no end_header line"},
      {"ply\nformat binary_middle_endian 1.0\nend_header\n", "header line 2: unknown format 'binary_middle_endian'"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n", "header line 4: unknown property type 'half'"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n", "header line 4: bad list property"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
       "the vertex element has no x, y and z properties"},
      {"ply\nformat binary_little_endian 1.0\nelement vertex 5000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + vertices,
       "more than 2^32 - 1 vertices"},
      {"ply\nformat binary_little_endian 1.0\nelement vertex 300000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + vertices,
       "the vertex element declares 300000000 records, more than the file holds"},
      {head + vertices.substr(0, 32), "record 2 of the vertex element is cut short or not a number (property z)"},
      {head + vertices + face({0, 1, 3}), "a face refers to vertex 3 of 3 (0-based)"},
      {head + vertices + std::string(1, char(200)) + "abc", "record 0 of the face element is cut short"},
      {head + vertices, "the face element declares 1 records, more than the file holds"},
      {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
       "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
       "vertex 1 has a position or texture coordinate out of range"},
      {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
       "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n",
       "face 0 has a bad vertex index"},
      {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
       "no faces"},
      {"plyx\n", "not a PLY file"},
  };
  for (const Bad& bad : cases) {
    INFO("reason: " << bad.reason);
    LoadedScene scene;
    const Status s = loadText(bad.bytes, scene, "remesh.ply");
    REQUIRE(!s.ok());
    CHECK(s.kind == ErrorKind::InvalidInput);
    CHECK_MESSAGE(s.message.rfind("remesh.ply: ", 0) == 0, s.message);
    CHECK_MESSAGE(s.message.find(bad.reason) != std::string::npos, s.message);
  }
}

TEST_CASE("obj, ply: a remesh written as OBJ or PLY converts exactly as the same remesh in glTF, and passes the validator") {
  // The sample's remesh (under a rotated, scaled root node) and one shared pair's, written as OBJ
  // in world space: the same triangles, corners and normals give the same output geometry.
  struct Pair {
    fs::path scene, remesh;
  };
  std::vector<Pair> pairs = {{fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb",
                              fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb"}};
  const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / "mrfixit_qflow";
  if (fs::exists(shared / "remesh.glb"))
    pairs.push_back({shared / "scene.glb", shared / "remesh.glb"});
  else
    MESSAGE("no shared case mrfixit_qflow: the sample only");
  const fs::path dir = scratch("roundtrip");
  std::vector<std::string> outputs;
  for (size_t k = 0; k < pairs.size(); ++k) {
    INFO("pair " << pairs[k].remesh);
    LoadedScene remesh;
    REQUIRE(uvp::loadScene(pairs[k].remesh.string(), LoadOptions{}, remesh).ok());
    const fs::path obj = dir / ("remesh" + std::to_string(k) + ".obj");
    {
      std::ofstream out(obj);
      out.precision(9);
      size_t base = 1;
      for (const auto& p : remesh.primitives) {
        out << "o " << p.nodeName << "\n";
        for (const glm::vec3& v : p.positions) out << "v " << v.x << " " << v.y << " " << v.z << "\n";
        for (const glm::vec3& n : p.normals) out << "vn " << n.x << " " << n.y << " " << n.z << "\n";
        for (size_t t = 0; t < p.indices.size(); t += 3) {
          out << "f";
          for (int c = 0; c < 3; ++c) {
            const size_t i = base + p.indices[t + c];
            out << " " << i;
            if (!p.normals.empty()) out << "//" << i;
          }
          out << "\n";
        }
        base += p.positions.size();
        REQUIRE(p.normals.size() == p.positions.size());
      }
    }
    // The same remesh as a binary PLY, where it is one mesh (PLY holds one).
    std::vector<fs::path> files = {obj};
    if (remesh.primitives.size() == 1) {
      const auto& p = remesh.primitives[0];
      std::vector<std::vector<uint32_t>> triangles;
      for (size_t t = 0; t < p.indices.size(); t += 3) triangles.push_back({p.indices[t], p.indices[t + 1], p.indices[t + 2]});
      files.push_back(dir / ("remesh" + std::to_string(k) + ".ply"));
      std::ofstream(files.back(), std::ios::binary) << plyFile("binary_little_endian", p.positions, p.normals, {}, triangles);
    }
    uvp::ConvertOptions options;
    options.transfer.threads = 1;
    uvp::ConvertResult fromGltf;
    REQUIRE(uvp::convertScenes(pairs[k].scene.string(), pairs[k].remesh.string(), options, fromGltf).ok());
    for (const fs::path& file : files) {
      INFO("as " << file);
      uvp::ConvertResult fromFile;
      const Status s = uvp::convertScenes(pairs[k].scene.string(), file.string(), options, fromFile);
      REQUIRE_MESSAGE(s.ok(), s.message);
      REQUIRE(fromFile.primitives.size() == fromGltf.primitives.size());
      for (size_t i = 0; i < fromFile.primitives.size(); ++i) {
        const auto &a = fromFile.primitives[i], &b = fromGltf.primitives[i];
        CHECK(a.indices == b.indices);
        CHECK(a.positions == b.positions);
        CHECK(a.uvs == b.uvs);
        // Normals are made unit length again once read (world space), which can move the last bit.
        REQUIRE(a.normals.size() == b.normals.size());
        float normalDifference = 0;
        for (size_t v = 0; v < a.normals.size(); ++v) normalDifference = std::max(normalDifference, glm::length(a.normals[v] - b.normals[v]));
        CHECK(normalDifference < 1e-6f);
        CHECK(a.material == b.material);
      }
      // The same warnings, but for what the PLY writer adds (its colours, flags and edges).
      std::vector<std::string> warnings;
      for (const std::string& w : fromFile.report.warnings)
        if (w.find("PLY ") == std::string::npos) warnings.push_back(w);
      CHECK(warnings == fromGltf.report.warnings);
      // The CLI: the output, and a depfile naming the file as an input.
      const fs::path result = dir / ("out" + std::to_string(k) + file.extension().string() + ".glb");
      const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(pairs[k].scene.string()) + " " +
                              uvp_test::shellQuote(file.string()) + " -o " + uvp_test::shellQuote(result.string()) +
                              " -q --depfile " + uvp_test::shellQuote((dir / "out.d").string());
      REQUIRE(std::system(cmd.c_str()) == 0);
      outputs.push_back(result.string());
      std::ifstream dep(dir / "out.d");
      const std::string depText((std::istreambuf_iterator<char>(dep)), std::istreambuf_iterator<char>());
      CHECK_MESSAGE(depText.find(file.filename().string()) != std::string::npos, depText);
    }
  }
  uvp_test::checkOutputsValid(outputs, dir);
}

TEST_CASE("obj: a quad remesh (as Instant Meshes and QuadriFlow write) converts with each quad as two triangles") {
  // The sample's remesh again, each pair of triangles sharing an edge written as one quad where
  // they make one (a remesher's quads, triangulated by the glTF remesh): the reader splits each
  // along its shorter diagonal, and the conversion stays as good as the triangulated file's.
  LoadedScene remesh;
  REQUIRE(uvp::loadScene((fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb").string(), LoadOptions{}, remesh).ok());
  REQUIRE(remesh.primitives.size() == 1);
  const auto& p = remesh.primitives[0];
  const fs::path dir = scratch("quads");
  const fs::path obj = dir / "remesh.obj";
  size_t quads = 0, triangles = 0;
  {
    std::ofstream out(obj);
    out.precision(9);
    for (const glm::vec3& v : p.positions) out << "v " << v.x << " " << v.y << " " << v.z << "\n";
    // Consecutive triangles (a, b, c), (a, c, d) of the file: the quad a b c d.
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      const uint32_t* f = &p.indices[t];
      if (t + 3 < p.indices.size() && p.indices[t + 3] == f[0] && p.indices[t + 4] == f[2]) {
        out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << " " << p.indices[t + 5] + 1 << "\n";
        ++quads;
        t += 3;
      } else {
        out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
        ++triangles;
      }
    }
  }
  MESSAGE(quads << " quads and " << triangles << " triangles written");
  REQUIRE(quads > 0);
  uvp::ConvertOptions options;
  uvp::ConvertResult fromGltf, fromObj;
  REQUIRE(uvp::convertScenes((fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb").string(),
                             (fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb").string(), options, fromGltf)
              .ok());
  const Status s = uvp::convertScenes((fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb").string(), obj.string(),
                                      options, fromObj);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(fromObj.remesh.primitives[0].indices.size() == p.indices.size());
  const auto& a = fromObj.report.quality;
  const auto& b = fromGltf.report.quality;
  MESSAGE("over 1 texel: OBJ quads " << a.shareOver1 << ", glTF triangles " << b.shareOver1 << "; p99 " << a.p99 << " / " << b.p99);
  CHECK(a.shareOver1 <= b.shareOver1 * 1.25 + 1e-4);
  CHECK(a.p99 <= b.p99 * 1.25 + 0.05);
}

TEST_CASE("obj: an original as OBJ + MTL + texture (a scan's export) converts as its glTF, its texture carried") {
  // The sample's original written as a photogrammetry tool writes a scan: scene.obj with vt,
  // usemtl and an mtllib whose map_Kd names the texture by an absolute path of another machine
  // (the file itself beside the MTL, its name with a space), with a bump map not read.
  const fs::path sceneGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
  const fs::path remeshGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";
  LoadedScene scene;
  REQUIRE(uvp::loadScene(sceneGlb.string(), LoadOptions{}, scene).ok());
  REQUIRE(scene.primitives.size() == 1);
  const auto& p = scene.primitives[0];
  REQUIRE(p.uvs.size() == p.positions.size());
  const fs::path dir = scratch("scan");
  {
    writeSampleTexture(dir / "leather basecolor.png");
    std::ofstream(dir / "scan.mtl") << "# exported\nnewmtl leather\nKd 0.64 0.64 0.64\nNs 10\n"
                                       "map_Kd C:\\Users\\operator\\scans\\leather basecolor.png\nmap_Bump bump.png\n";
    std::ofstream obj(dir / "scan.obj");
    obj.precision(17);  // every float, and 1 - v, back exactly
    obj << "mtllib scan.mtl\no " << p.nodeName << "\n";
    for (const glm::vec3& v : p.positions) obj << "v " << v.x << " " << v.y << " " << v.z << "\n";
    for (const glm::vec2& t : p.uvs) obj << "vt " << t.x << " " << 1.0 - double(t.y) << "\n";
    obj << "usemtl leather\n";
    for (size_t t = 0; t < p.indices.size(); t += 3)
      obj << "f " << p.indices[t] + 1 << "/" << p.indices[t] + 1 << " " << p.indices[t + 1] + 1 << "/" << p.indices[t + 1] + 1
          << " " << p.indices[t + 2] + 1 << "/" << p.indices[t + 2] + 1 << "\n";
  }
  uvp::ConvertResult fromGltf, fromObj;
  convertSampleBothWays(dir / "scan.obj", fromGltf, fromObj);
  // The material: the texture alone (Kd beside a photo texture is not a tint), not metallic.
  REQUIRE(fromObj.original.materials.size() == 1);
  CHECK(fromObj.original.materials[0].baseColorWidth == fromGltf.original.materials[0].baseColorWidth);
  CHECK(fromObj.original.materials[0].baseColorHeight == fromGltf.original.materials[0].baseColorHeight);
  CHECK(fromObj.original.materials[0].baseColorWidth > 0);
  REQUIRE(fromObj.primitives.size() == fromGltf.primitives.size());
  for (size_t i = 0; i < fromObj.primitives.size(); ++i) {
    CHECK(fromObj.primitives[i].material == 0);
    CHECK(fromObj.primitives[i].indices == fromGltf.primitives[i].indices);
    CHECK(fromObj.primitives[i].positions == fromGltf.primitives[i].positions);
    CHECK(fromObj.primitives[i].uvs == fromGltf.primitives[i].uvs);
  }
  bool bumpNoted = false;
  for (const std::string& w : fromObj.report.warnings) bumpNoted |= w.find("material maps not read: map_Bump") != std::string::npos;
  CHECK(bumpNoted);
  // The CLI: the texture's bytes in the output unchanged, the MTL and the texture in the depfile.
  const fs::path result = dir / "out.glb";
  const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote((dir / "scan.obj").string()) + " " +
                          uvp_test::shellQuote(remeshGlb.string()) + " -o " + uvp_test::shellQuote(result.string()) +
                          " -q --depfile " + uvp_test::shellQuote((dir / "out.d").string());
  REQUIRE(std::system(cmd.c_str()) == 0);
  const uvp_test::Glb out = uvp_test::parseGlb(uvp_test::readFileBytes(result));
  REQUIRE(out.doc.contains("images"));
  const nlohmann::json& view = out.doc["bufferViews"][out.doc["images"][0]["bufferView"].get<size_t>()];
  const std::vector<unsigned char> texture = uvp_test::readFileBytes(dir / "leather basecolor.png");
  REQUIRE(view["byteLength"].get<size_t>() == texture.size());
  CHECK(std::memcmp(out.bin.data() + view.value("byteOffset", size_t(0)), texture.data(), texture.size()) == 0);
  CHECK(out.doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] == 0.0);
  std::ifstream dep(dir / "out.d");
  const std::string depText((std::istreambuf_iterator<char>(dep)), std::istreambuf_iterator<char>());
  CHECK_MESSAGE(depText.find("scan.mtl") != std::string::npos, depText);
  CHECK_MESSAGE(depText.find("leather\\ basecolor.png") != std::string::npos, depText);

  // Without its texture, or without its library, it still converts: the material without the
  // texture, or no material, each with a warning naming what is missing.
  fs::remove(dir / "leather basecolor.png");
  uvp::ConvertOptions options;
  options.transfer.threads = 1;
  uvp::ConvertResult noTexture;
  REQUIRE(uvp::convertScenes((dir / "scan.obj").string(), remeshGlb.string(), options, noTexture).ok());
  CHECK(noTexture.original.materials.size() == 1);
  CHECK(noTexture.original.materials[0].baseColorWidth == 0);
  bool textureNoted = false;
  for (const std::string& w : noTexture.report.warnings)
    textureNoted |= w.find("material 'leather': texture 'C:\\Users\\operator\\scans\\leather basecolor.png' not found") != std::string::npos;
  CHECK(textureNoted);
  fs::remove(dir / "scan.mtl");
  uvp::ConvertResult noLibrary;
  REQUIRE(uvp::convertScenes((dir / "scan.obj").string(), remeshGlb.string(), options, noLibrary).ok());
  CHECK(noLibrary.original.materials.empty());
  bool libraryNoted = false;
  for (const std::string& w : noLibrary.report.warnings) libraryNoted |= w.find("material library 'scan.mtl' cannot be read") != std::string::npos;
  CHECK(libraryNoted);
}

TEST_CASE("obj, ply: real files of Debian's assimp-testmodels: Latin-1 names, a header Blender 2.4 broke, UTF-16 text") {
  const fs::path models = "/usr/share/assimp/models";
  REQUIRE_MESSAGE(fs::exists(models / "OBJ" / "regr01.obj"), "assimp-testmodels is not installed (scripts/setup.sh installs it)");
  {
    // Material names in Latin-1 ("Terraind\xe6k", 3ds Max's Max2Mtl): read as such, written as UTF-8.
    LoadedScene scene;
    const Status s = uvp::loadScene((models / "OBJ" / "regr01.obj").string(), LoadOptions{}, scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    bool found = false;
    for (const auto& m : scene.materials) found |= m.name == "Terraind\xc3\xa6k";
    CHECK(found);
    CHECK(scene.primitives.size() > 10);
    CHECK(scene.filesRead.size() == 2);  // the OBJ and its MTL
  }
  {
    // "Created by Blender3D 247 ..." as a header line of its own: skipped with a warning.
    LoadedScene scene;
    const Status s = uvp::loadScene((models / "PLY" / "Wuson.ply").string(), LoadOptions{}, scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(scene.primitives.size() == 1);
    CHECK(scene.primitives[0].positions.size() == 11184);
    CHECK(scene.primitives[0].normals.size() == 11184);
    CHECK(hasWarning(scene, "1 header line(s) not PLY skipped (the first: 'Created by Blender3D 247"));
  }
  {
    LoadedScene scene;
    const Status s = uvp::loadScene((models / "OBJ" / "box_UTF16BE.obj").string(), LoadOptions{}, scene);
    CHECK(s.message == (models / "OBJ" / "box_UTF16BE.obj").string() + ": UTF-16 text (save it as UTF-8 or ASCII)");
  }
  {
    // The same box with and without a last line ending, and with a line of 10,000 characters.
    LoadedScene box, noEnd, longLine;
    REQUIRE(uvp::loadScene((models / "OBJ" / "box.obj").string(), LoadOptions{}, box).ok());
    REQUIRE(uvp::loadScene((models / "OBJ" / "box_without_lineending.obj").string(), LoadOptions{}, noEnd).ok());
    REQUIRE(uvp::loadScene((models / "OBJ" / "box_longline.obj").string(), LoadOptions{}, longLine).ok());
    REQUIRE(box.primitives.size() == 1);
    REQUIRE(noEnd.primitives.size() == 1);
    REQUIRE(longLine.primitives.size() == 1);
    CHECK(noEnd.primitives[0].indices == box.primitives[0].indices);
    CHECK(longLine.primitives[0].positions == box.primitives[0].positions);
  }
}

TEST_CASE("ply: a MeshLab textured PLY original (per-corner texcoord lists, comment TextureFile) converts as its glTF") {
  const fs::path sceneGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
  const fs::path remeshGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";
  LoadedScene scene;
  REQUIRE(uvp::loadScene(sceneGlb.string(), LoadOptions{}, scene).ok());
  const auto& p = scene.primitives[0];
  const fs::path dir = scratch("meshlab");
  {
    writeSampleTexture(dir / "scan.png");
    // Binary, the texcoords as doubles (1 - v back exactly); MeshLab writes floats.
    std::string t = "ply\nformat binary_little_endian 1.0\ncomment VCGLIB generated\ncomment TextureFile scan.png\nelement vertex " +
                    std::to_string(p.positions.size()) + "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(p.indices.size() / 3) +
                    "\nproperty list uchar int vertex_indices\nproperty list uchar double texcoord\nend_header\n";
    for (const glm::vec3& v : p.positions) t.append(reinterpret_cast<const char*>(&v), 12);
    for (size_t f = 0; f < p.indices.size(); f += 3) {
      t.push_back(3);
      for (int c = 0; c < 3; ++c) t.append(reinterpret_cast<const char*>(&p.indices[f + c]), 4);
      t.push_back(6);
      for (int c = 0; c < 3; ++c) {
        const double uv[2] = {p.uvs[p.indices[f + c]].x, 1.0 - double(p.uvs[p.indices[f + c]].y)};
        t.append(reinterpret_cast<const char*>(uv), 16);
      }
    }
    std::ofstream(dir / "scan.ply", std::ios::binary) << t;
  }
  uvp::ConvertResult fromGltf, fromPly;
  convertSampleBothWays(dir / "scan.ply", fromGltf, fromPly);
  REQUIRE(fromPly.original.primitives.size() == 1);
  CHECK(fromPly.original.primitives[0].positions.size() == p.positions.size());  // one vertex per glTF vertex
  REQUIRE(fromPly.original.materials.size() == 1);
  CHECK(fromPly.original.materials[0].baseColorWidth == fromGltf.original.materials[0].baseColorWidth);
  REQUIRE(fromPly.primitives.size() == fromGltf.primitives.size());
  for (size_t i = 0; i < fromPly.primitives.size(); ++i) {
    CHECK(fromPly.primitives[i].indices == fromGltf.primitives[i].indices);
    CHECK(fromPly.primitives[i].uvs == fromGltf.primitives[i].uvs);
  }
  CHECK(std::find(fromPly.report.filesRead.begin(), fromPly.report.filesRead.end(), (dir / "scan.png").string()) !=
        fromPly.report.filesRead.end());
}

TEST_CASE("obj: an original without vt, or the two files given the other way round, is refused saying so") {
  const fs::path dir = scratch("novt");
  const fs::path sceneGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb";
  const fs::path remeshGlb = fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb";
  LoadedScene remesh;
  REQUIRE(uvp::loadScene(remeshGlb.string(), LoadOptions{}, remesh).ok());
  {
    std::ofstream obj(dir / "scene.obj");
    obj.precision(9);
    for (const glm::vec3& v : remesh.primitives[0].positions) obj << "v " << v.x << " " << v.y << " " << v.z << "\n";
    const auto& idx = remesh.primitives[0].indices;
    for (size_t t = 0; t < idx.size(); t += 3) obj << "f " << idx[t] + 1 << " " << idx[t + 1] + 1 << " " << idx[t + 2] + 1 << "\n";
  }
  uvp::ConvertResult result;
  Status s = uvp::convertScenes((dir / "scene.obj").string(), remeshGlb.string(), {}, result);
  CHECK(s.kind == ErrorKind::InvalidInput);
  CHECK_MESSAGE(s.message == (dir / "scene.obj").string() + ": node 0 mesh 0 primitive 0 has no TEXCOORD_0 (no vt texture coordinates on its faces)",
                s.message);
  // The textured original given as the remesh, and a remesh without UVs as the original.
  s = uvp::convertScenes((dir / "scene.obj").string(), sceneGlb.string(), {}, result);
  CHECK(s.kind == ErrorKind::InvalidInput);
  CHECK_MESSAGE(s.message.find("; the remesh " + sceneGlb.string() + " has UVs: were SCENE and REMESH given the other way round?") !=
                    std::string::npos,
                s.message);
}
