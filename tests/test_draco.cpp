// KHR_draco_mesh_compression inputs (src/draco_read.cpp): Draco-compressed primitives read as the
// plain accessors they stand for. Files are made here with libdraco's encoder (known answers),
// by gltf-transform with Google's encoder (tools/draco.mjs, as web pipelines write them), and one
// comes from Debian's assimp-testmodels (the Khronos sample 2CylinderEngine).
#include <doctest/doctest.h>
#include <sys/wait.h>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "uvpreserve/convert.h"
#include "uvpreserve/gltf.h"
#include "uvpreserve/quality.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using uvp::LoadedScene;
using uvp::LoadOptions;
using uvp::Status;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "draco" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A small mesh with known attributes: an n x n grid of quads over [0, 1]^2, bent in z, UVs a
// linear map of (x, y), normals up.
struct SourceMesh {
  std::vector<std::array<float, 3>> positions, normals;
  std::vector<std::array<float, 2>> uvs;
  std::vector<uint32_t> indices;
};

SourceMesh gridMesh(int n) {
  SourceMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = float(i) / float(n), y = float(j) / float(n);
      m.positions.push_back({x, y, 0.25f * x * x});
      m.normals.push_back({0.0f, 0.0f, 1.0f});
      m.uvs.push_back({0.1f + 0.8f * x, 0.2f + 0.5f * y});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  return m;
}

// The Draco bitstream of `m` (POSITION id 0, NORMAL id 1, TEX_COORD id 2). bits 0: no
// quantization (lossless).
std::vector<unsigned char> encodeDraco(const SourceMesh& m, int method, int positionBits = 0, int uvBits = 0) {
  draco::Mesh mesh;
  const uint32_t n = uint32_t(m.positions.size());
  mesh.set_num_points(n);
  auto addAttribute = [&](draco::GeometryAttribute::Type type, int components, const float* data) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, uint8_t(components), draco::DT_FLOAT32, false, int64_t(sizeof(float)) * components, 0);
    const int id = mesh.AddAttribute(ga, true, n);
    for (uint32_t i = 0; i < n; ++i)
      mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), data + size_t(i) * size_t(components));
    return id;
  };
  addAttribute(draco::GeometryAttribute::POSITION, 3, m.positions[0].data());
  addAttribute(draco::GeometryAttribute::NORMAL, 3, m.normals[0].data());
  addAttribute(draco::GeometryAttribute::TEX_COORD, 2, m.uvs[0].data());
  for (size_t t = 0; t < m.indices.size(); t += 3)
    mesh.AddFace({draco::PointIndex(m.indices[t]), draco::PointIndex(m.indices[t + 1]), draco::PointIndex(m.indices[t + 2])});
  draco::Encoder encoder;
  encoder.SetEncodingMethod(method);
  encoder.SetSpeedOptions(5, 5);
  if (positionBits > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, positionBits);
  if (uvBits > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, uvBits);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
  REQUIRE_MESSAGE(status.ok(), status.error_msg_string());
  return std::vector<unsigned char>(buffer.data(), buffer.data() + buffer.size());
}

// A GLB holding one primitive compressed as `draco` (bufferView 0), its accessors without
// bufferViews (count = the mesh's points and corners), Draco required; `edit` changes the JSON.
std::vector<unsigned char> dracoGlb(const std::vector<unsigned char>& draco, size_t points, size_t corners,
                                    const std::function<void(json&, std::vector<unsigned char>&)>& edit = {}) {
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_draco_mesh_compression"}},
      {"extensionsRequired", {"KHR_draco_mesh_compression"}},
      {"buffers", {{{"byteLength", draco.size()}}}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco.size()}}}},
      {"accessors",
       {{{"componentType", 5125}, {"count", corners}, {"type", "SCALAR"}},
        {{"componentType", 5126}, {"count", points}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0.25}}},
        {{"componentType", 5126}, {"count", points}, {"type", "VEC3"}},
        {{"componentType", 5126}, {"count", points}, {"type", "VEC2"}}}},
      {"meshes",
       {{{"primitives",
          {{{"attributes", {{"POSITION", 1}, {"NORMAL", 2}, {"TEXCOORD_0", 3}}},
            {"indices", 0},
            {"mode", 4},
            {"extensions",
             {{"KHR_draco_mesh_compression",
               {{"bufferView", 0}, {"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}}}}}}}}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"scenes", {{{"nodes", {0}}}}},
      {"scene", 0}};
  std::vector<unsigned char> bin = draco;
  if (edit) edit(doc, bin);
  while (bin.size() % 4) bin.push_back(0);
  doc["buffers"][0]["byteLength"] = bin.size();
  return uvp_test::makeGlb(doc, bin);
}

Status loadBytes(const std::vector<unsigned char>& bytes, LoadedScene& scene, const std::string& name = "draco.glb") {
  return uvp::loadSceneFromMemory(bytes.data(), bytes.size(), "", name, LoadOptions{}, scene);
}

// A triangle as its corners' (position, uv), rotated to start at its smallest corner: the same
// for any vertex numbering and any rotation of the corners (the winding kept).
using Corner = std::tuple<float, float, float, float, float>;
std::vector<std::array<Corner, 3>> trianglesOf(const std::vector<glm::vec3>& p, const std::vector<glm::vec2>& uv,
                                               const std::vector<uint32_t>& indices) {
  std::vector<std::array<Corner, 3>> out;
  for (size_t t = 0; t < indices.size(); t += 3) {
    std::array<Corner, 3> c;
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = indices[t + size_t(k)];
      c[size_t(k)] = {p[v].x, p[v].y, p[v].z, uv[v].x, uv[v].y};
    }
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    out.push_back(c);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<glm::vec3> asVec3(const std::vector<std::array<float, 3>>& a) {
  std::vector<glm::vec3> out;
  for (const auto& v : a) out.emplace_back(v[0], v[1], v[2]);
  return out;
}
std::vector<glm::vec2> asVec2(const std::vector<std::array<float, 2>>& a) {
  std::vector<glm::vec2> out;
  for (const auto& v : a) out.emplace_back(v[0], v[1]);
  return out;
}

}  // namespace

TEST_CASE("draco: a mesh compressed without quantization reads back exactly (sequential in its order, edgebreaker renumbered)") {
  const SourceMesh m = gridMesh(4);
  const auto expected = trianglesOf(asVec3(m.positions), asVec2(m.uvs), m.indices);
  for (int method : {draco::MESH_SEQUENTIAL_ENCODING, draco::MESH_EDGEBREAKER_ENCODING}) {
    CAPTURE(method);
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(encodeDraco(m, method), m.positions.size(), m.indices.size()), scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(scene.primitives.size() == 1);
    const uvp::MeshPrimitive& p = scene.primitives[0];
    REQUIRE(p.positions.size() == m.positions.size());
    REQUIRE(p.uvs.size() == m.positions.size());
    REQUIRE(p.normals.size() == m.positions.size());
    CHECK(trianglesOf(p.positions, p.uvs, p.indices) == expected);
    for (const glm::vec3& n : p.normals) CHECK(n == glm::vec3(0, 0, 1));
    CHECK(p.uvQuantum == 0.0f);  // floats
    if (method == draco::MESH_SEQUENTIAL_ENCODING) {  // the sequential coder keeps the numbering
      CHECK(p.indices == m.indices);
      CHECK(p.positions == asVec3(m.positions));
      CHECK(p.uvs == asVec2(m.uvs));
    } else {
      CHECK(p.indices != m.indices);  // (so the check above is not the sequential one again)
    }
    CHECK(scene.warnings.empty());
  }
}

TEST_CASE("draco: indices in 8 and 16 bits, or none, and an uncompressed fallback the Draco data replaces") {
  const SourceMesh m = gridMesh(3);
  const std::vector<unsigned char> bits = encodeDraco(m, draco::MESH_EDGEBREAKER_ENCODING);
  const auto expected = trianglesOf(asVec3(m.positions), asVec2(m.uvs), m.indices);
  for (int componentType : {5121, 5123}) {
    CAPTURE(componentType);
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(bits, m.positions.size(), m.indices.size(),
                                        [&](json& doc, std::vector<unsigned char>&) { doc["accessors"][0]["componentType"] = componentType; }),
                               scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(trianglesOf(scene.primitives[0].positions, scene.primitives[0].uvs, scene.primitives[0].indices) == expected);
  }
  {  // No indices accessor: the faces still give the triangles.
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(bits, m.positions.size(), m.indices.size(),
                                        [&](json& doc, std::vector<unsigned char>&) { doc["meshes"][0]["primitives"][0].erase("indices"); }),
                               scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(trianglesOf(scene.primitives[0].positions, scene.primitives[0].uvs, scene.primitives[0].indices) == expected);
  }
  {  // Draco used, not required, with uncompressed accessors beside it (zeros here): a loader that
     // reads Draco must take the Draco data (the extension's conformance section).
    LoadedScene scene;
    const Status s = loadBytes(
        dracoGlb(bits, m.positions.size(), m.indices.size(),
                 [&](json& doc, std::vector<unsigned char>& bin) {
                   doc.erase("extensionsRequired");
                   const size_t n = m.positions.size(), at = (bin.size() + 3) / 4 * 4;
                   bin.resize(at + n * 12 * 2 + n * 8 + m.indices.size() * 4, 0);
                   doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", bin.size() - at}});
                   doc["accessors"][0]["bufferView"] = 1;
                   doc["accessors"][0]["byteOffset"] = n * 32;
                   doc["accessors"][1]["bufferView"] = 1;
                   doc["accessors"][2]["bufferView"] = 1;
                   doc["accessors"][2]["byteOffset"] = n * 12;
                   doc["accessors"][3]["bufferView"] = 1;
                   doc["accessors"][3]["byteOffset"] = n * 24;
                 }),
        scene);
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(trianglesOf(scene.primitives[0].positions, scene.primitives[0].uvs, scene.primitives[0].indices) == expected);
  }
}

TEST_CASE("draco: quantized attributes come back within their quantization step") {
  const SourceMesh m = gridMesh(6);
  LoadedScene scene;
  const Status s = loadBytes(dracoGlb(encodeDraco(m, draco::MESH_EDGEBREAKER_ENCODING, 11, 10), m.positions.size(), m.indices.size()), scene);
  REQUIRE_MESSAGE(s.ok(), s.message);
  const uvp::MeshPrimitive& p = scene.primitives[0];
  REQUIRE(p.positions.size() == m.positions.size());
  // Each decoded vertex lies within a step (the range over 2^bits - 1) of a source vertex with the
  // same UV to its step: range 1 for positions, 0.8 for the UVs' widest axis.
  const float positionStep = 1.0f / 2047, uvStep = 0.8f / 1023;
  size_t matched = 0;
  for (size_t v = 0; v < p.positions.size(); ++v) {
    bool found = false;
    for (size_t w = 0; w < m.positions.size() && !found; ++w) {
      const glm::vec3 d = p.positions[v] - glm::vec3(m.positions[w][0], m.positions[w][1], m.positions[w][2]);
      const glm::vec2 e = p.uvs[v] - glm::vec2(m.uvs[w][0], m.uvs[w][1]);
      found = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)}) <= positionStep &&
              std::max(std::abs(e.x), std::abs(e.y)) <= uvStep;
    }
    matched += found;
  }
  CHECK(matched == p.positions.size());
  CHECK(p.indices.size() == m.indices.size());
  // The UVs' grid (Draco's range, the widest axis's 0.8, over 2^10 - 1 steps) is kept for the
  // refinement, and the values are those Draco's own dequantization gives, bit for bit (the
  // reader dequantizes texture coordinates itself to learn the grid).
  CHECK(p.uvQuantum == doctest::Approx(0.8 / 1023).epsilon(1e-5));
  const std::vector<unsigned char> bits = encodeDraco(m, draco::MESH_EDGEBREAKER_ENCODING, 11, 10);
  draco::DecoderBuffer input;
  input.Init(reinterpret_cast<const char*>(bits.data()), bits.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&input);
  REQUIRE(decoded.ok());
  const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  const draco::PointAttribute* uv = mesh->GetAttributeByUniqueId(2);
  REQUIRE(uv != nullptr);
  REQUIRE(mesh->num_points() == p.uvs.size());
  size_t same = 0;
  for (uint32_t v = 0; v < mesh->num_points(); ++v) {
    float value[2];
    REQUIRE(uv->ConvertValue<float>(uv->mapped_index(draco::PointIndex(v)), 2, value));
    same += std::memcmp(value, &p.uvs[v], sizeof value) == 0;
  }
  CHECK(same == p.uvs.size());
}

TEST_CASE("draco: malformed compressed primitives are refused with the primitive and the reason") {
  const SourceMesh m = gridMesh(2);
  const std::vector<unsigned char> bits = encodeDraco(m, draco::MESH_EDGEBREAKER_ENCODING);
  const size_t n = m.positions.size(), corners = m.indices.size();
  using Edit = std::function<void(json&, std::vector<unsigned char>&)>;
  const std::string at = "draco.glb: mesh 0 primitive 0: KHR_draco_mesh_compression: ";
  const std::vector<std::pair<Edit, std::string>> cases = {
      {[](json& d, std::vector<unsigned char>& b) { d["bufferViews"][0]["byteLength"] = b.size() / 2; },
       "the Draco data of bufferView 0 does not decode as a mesh"},
      {[](json&, std::vector<unsigned char>& b) { std::fill(b.begin(), b.end(), 0x5A); },
       "the Draco data of bufferView 0 does not decode as a mesh"},
      {[](json& d, std::vector<unsigned char>&) { d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["TEXCOORD_0"] = 7; },
       "attribute TEXCOORD_0: the Draco mesh has no attribute with id 7"},
      {[](json& d, std::vector<unsigned char>&) { d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["COLOR_0"] = 1; },
       "attribute COLOR_0 is not among the primitive's attributes"},
      {[](json& d, std::vector<unsigned char>&) { d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["NORMAL"] = -1; },
       "attribute NORMAL must name a non-negative Draco attribute id"},
      {[](json& d, std::vector<unsigned char>&) { d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"] = 3; },
       "attributes must be an object"},
      {[](json& d, std::vector<unsigned char>&) { d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"] = "0"; },
       "bufferView must name one of the file's bufferViews"},  // (seen before tinygltf reads the indices)
      {[](json& d, std::vector<unsigned char>&) {
         d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"] = 0;
         d["meshes"][0]["primitives"][0]["mode"] = 0;
       },
       "the primitive's mode is 0; Draco meshes are TRIANGLES (4) or TRIANGLE_STRIP (5)"},
      {[&](json& d, std::vector<unsigned char>&) { d["accessors"][1]["count"] = n + 1; },
       "attribute POSITION: accessor 1 has count " + std::to_string(n + 1) + " but the Draco mesh has " + std::to_string(n) + " vertices"},
      {[](json& d, std::vector<unsigned char>&) { d["accessors"][3]["type"] = "VEC3"; },
       "attribute TEXCOORD_0: the Draco attribute has 2 components, accessor 3 3"},
      {[](json& d, std::vector<unsigned char>&) { d["accessors"][3]["componentType"] = 5123; },
       "attribute TEXCOORD_0: the Draco attribute holds floating-point values, accessor 3 integers"},
      {[](json& d, std::vector<unsigned char>&) { d["accessors"][0]["componentType"] = 5126; },
       "indices accessor 0 is not an unsigned integer scalar"},
      {[&](json& d, std::vector<unsigned char>&) { d["accessors"][0]["count"] = corners - 3; },
       "indices accessor 0 has count " + std::to_string(corners - 3) + " but the Draco mesh has " + std::to_string(corners / 3) + " triangles"},
      {[](json& d, std::vector<unsigned char>&) {
         d["accessors"][1]["sparse"] = {{"count", 1},
                                        {"indices", {{"bufferView", 0}, {"componentType", 5125}}},
                                        {"values", {{"bufferView", 0}}}};
       },
       "attribute POSITION: accessor 1 is sparse"},
      {[](json& d, std::vector<unsigned char>&) {  // a second primitive filling accessor 1 with another attribute
         json second = d["meshes"][0]["primitives"][0];
         second["extensions"]["KHR_draco_mesh_compression"]["attributes"]["POSITION"] = 1;
         second["attributes"]["POSITION"] = 1;
         second["attributes"]["NORMAL"] = 1;
         second["extensions"]["KHR_draco_mesh_compression"]["attributes"].erase("NORMAL");
         d["meshes"][0]["primitives"].push_back(second);
       },
       ""},
  };
  for (size_t k = 0; k < cases.size(); ++k) {
    CAPTURE(k);
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(bits, n, corners, cases[k].first), scene);
    CHECK_FALSE(s.ok());
    CHECK(s.message.find('\n') == std::string::npos);
    if (!cases[k].second.empty()) {
      CHECK_MESSAGE(s.message.rfind(at + cases[k].second, 0) == 0, s.message);
    } else {
      CHECK_MESSAGE(s.message == "draco.glb: mesh 0 primitive 1: KHR_draco_mesh_compression: attribute POSITION: accessor 1 is filled by two different Draco attributes",
                    s.message);
    }
  }
  {  // A compressed bufferView index past the file's: refused before tinygltf reads the file.
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(bits, n, corners, [](json& d, std::vector<unsigned char>&) {
                                 d["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"] = 5;
                               }),
                               scene);
    CHECK(s.message == at + "bufferView must name one of the file's bufferViews");
  }
  {  // 8-bit indices cannot number more than 256 vertices.
    const SourceMesh big = gridMesh(16);
    LoadedScene scene;
    const Status s = loadBytes(dracoGlb(encodeDraco(big, draco::MESH_SEQUENTIAL_ENCODING), big.positions.size(), big.indices.size(),
                                        [](json& d, std::vector<unsigned char>&) { d["accessors"][0]["componentType"] = 5121; }),
                               scene);
    CHECK(s.message == at + "the Draco mesh has 289 vertices, more than indices accessor 0 can number");
  }
}

TEST_CASE("draco: the Khronos sample 2CylinderEngine (assimp-testmodels: .gltf + .bin, 29 Draco meshes) reads whole") {
  const fs::path file = "/usr/share/assimp/models/glTF2/draco/2CylinderEngine.gltf";
  REQUIRE_MESSAGE(fs::exists(file), "assimp-testmodels is not installed: run scripts/setup.sh");
  std::ifstream in(file);
  const json doc = json::parse(in);
  LoadedScene scene;
  const Status s = uvp::loadScene(file.string(), LoadOptions{}, scene);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(scene.filesRead.size() == 2);  // the .gltf and its .bin
  // Every instanced primitive's vertex and triangle counts are its accessors', and its positions
  // lie inside the POSITION accessor's bounds (as the exporter wrote them from the uncompressed
  // data) once placed by the node: checked in the primitive's own space through worldFromLocal.
  size_t checked = 0;
  for (const uvp::MeshPrimitive& p : scene.primitives) {
    CAPTURE(p.label());
    const json& prim = doc["meshes"][size_t(p.mesh)]["primitives"][size_t(p.primitive)];
    REQUIRE(prim.contains("extensions"));
    const json& position = doc["accessors"][prim["attributes"]["POSITION"].get<size_t>()];
    CHECK(p.positions.size() == position["count"].get<size_t>());
    CHECK(p.normals.size() == p.positions.size());
    const size_t corners = doc["accessors"][prim["indices"].get<size_t>()]["count"].get<size_t>();
    CHECK(p.indices.size() <= corners);  // (degenerate triangles are dropped)
    CHECK(p.indices.size() + 3 * 8 >= corners);
    const glm::dmat4 localFromWorld = glm::inverse(p.worldFromLocal);
    size_t outside = 0;
    for (const glm::vec3& w : p.positions) {
      const glm::dvec3 q(localFromWorld * glm::dvec4(glm::dvec3(w), 1.0));
      for (int c = 0; c < 3; ++c) {
        const double lo = position["min"][size_t(c)].get<double>(), hi = position["max"][size_t(c)].get<double>();
        const double slack = 1e-4 * (hi - lo) + 1e-4;
        outside += q[c] < lo - slack || q[c] > hi + slack;
      }
    }
    CHECK(outside == 0);
    for (const glm::vec3& nrm : p.normals) CHECK(std::abs(glm::length(nrm) - 1.0f) < 1e-3f);
    ++checked;
  }
  CHECK(checked >= 29);
}

TEST_CASE("draco: the sample and a shared pair compressed by gltf-transform convert as the plain files do, and pass the validator") {
  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  REQUIRE_MESSAGE(fs::exists(tools / "node_modules" / "@gltf-transform" / "core" / "package.json"),
                  "gltf-transform is not installed: run `npm ci --prefix tools`");
  const fs::path dir = scratch("gltf-transform");
  struct Pair {
    std::string name;
    fs::path scene, remesh;
  };
  std::vector<Pair> pairs = {{"sample", fs::path(UVP_SOURCE_DIR) / "assets" / "sample_scene.glb",
                              fs::path(UVP_SOURCE_DIR) / "assets" / "sample_remesh.glb"}};
  const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / "mrfixit_qflow";
  if (fs::exists(shared / "scene.glb")) pairs.push_back({"mrfixit_qflow", shared / "scene.glb", shared / "remesh.glb"});
  std::vector<std::string> outputs;
  for (const Pair& pair : pairs) {
    CAPTURE(pair.name);
    const fs::path scene = dir / (pair.name + "_scene_draco.glb"), remesh = dir / (pair.name + "_remesh_draco.glb");
    for (const auto& [from, to] : {std::pair{pair.scene, scene}, std::pair{pair.remesh, remesh}}) {
      const std::string cmd = "node " + uvp_test::shellQuote((tools / "draco.mjs").string()) + " " +
                              uvp_test::shellQuote(from.string()) + " " + uvp_test::shellQuote(to.string());
      REQUIRE(std::system(cmd.c_str()) == 0);
      CHECK(fs::file_size(to) < fs::file_size(from));
      const json doc = uvp_test::parseGlb(uvp_test::readFileBytes(to)).doc;
      CHECK(doc["extensionsRequired"].dump().find("KHR_draco_mesh_compression") != std::string::npos);
    }
    // In the library: the compressed files convert as the plain ones do, within what the
    // quantization (positions 14 bits, UVs 12 bits) and the renumbering move.
    uvp::ConvertOptions options;
    uvp::ConvertResult plain, compressed;
    REQUIRE(uvp::convertScenes(pair.scene.string(), pair.remesh.string(), options, plain).ok());
    const Status s = uvp::convertScenes(scene.string(), remesh.string(), options, compressed);
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(compressed.remesh.primitives.size() == plain.remesh.primitives.size());
    size_t plainTriangles = 0, compressedTriangles = 0;
    for (const auto& p : plain.remesh.primitives) plainTriangles += p.indices.size();
    for (const auto& p : compressed.remesh.primitives) compressedTriangles += p.indices.size();
    // (gltf-transform welds the remesh's duplicate vertices; a triangle that leaves degenerate goes)
    CHECK(compressedTriangles <= plainTriangles);
    CHECK(compressedTriangles * 100 >= plainTriangles * 99);
    const auto& a = compressed.report.quality;
    const auto& b = plain.report.quality;
    MESSAGE(pair.name << ": over 1 texel Draco " << a.shareOver1 << ", plain " << b.shareOver1 << "; p99 " << a.p99 << " / " << b.p99);
    CHECK(a.shareOver1 <= b.shareOver1 * 1.25 + 1e-3);
    CHECK(a.p99 <= b.p99 * 1.5 + 0.5);
    // The CLI: default, -noq and -c outputs, each valid, the -c one read back with the geometry of
    // the default one.
    for (const char* setting : {"", "-noq", "-c"}) {
      const fs::path out = dir / (pair.name + "_out" + setting + ".glb");
      const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(scene.string()) + " " +
                              uvp_test::shellQuote(remesh.string()) + " -o " + uvp_test::shellQuote(out.string()) + " -q " + setting;
      REQUIRE(std::system(cmd.c_str()) == 0);
      outputs.push_back(out.string());
    }
    LoadedScene plainOut, packedOut;
    REQUIRE(uvp::loadScene(outputs[outputs.size() - 3], LoadOptions{}, plainOut).ok());
    REQUIRE(uvp::loadScene(outputs.back(), LoadOptions{}, packedOut).ok());
    REQUIRE(plainOut.primitives.size() == packedOut.primitives.size());
    // The triangles drawn, as positions and UVs: the index codec may rotate a triangle's corners,
    // and -c stores normals through the octahedral filter, so the weld of equal stored vertices
    // can differ, and with it which zero-area triangles (two corners equal) are left.
    auto drawn = [](const uvp::MeshPrimitive& m) {
      auto all = trianglesOf(m.positions, m.uvs, m.indices);
      all.erase(std::remove_if(all.begin(), all.end(), [](const std::array<Corner, 3>& t) {
                  return t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
                }),
                all.end());
      return all;
    };
    for (size_t k = 0; k < plainOut.primitives.size(); ++k)
      CHECK(drawn(plainOut.primitives[k]) == drawn(packedOut.primitives[k]));
  }
  uvp_test::checkOutputsValid(outputs, dir);
}

// ---- Draco output (WriteOptions::draco, the CLI's --draco) ----

namespace {

// A triangle as its corners' (position, normal, uv), rotated to start at its smallest corner.
using FullCorner = std::tuple<float, float, float, float, float, float, float, float>;
std::vector<std::array<FullCorner, 3>> drawnTriangles(const uvp::MeshPrimitive& m) {
  std::vector<std::array<FullCorner, 3>> out;
  for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    std::array<FullCorner, 3> c;
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = m.indices[t + size_t(k)];
      c[size_t(k)] = {m.positions[v].x, m.positions[v].y, m.positions[v].z, m.normals[v].x,
                      m.normals[v].y,   m.normals[v].z,   m.uvs[v].x,      m.uvs[v].y};
    }
    // Two corners at one position draw nothing (edgebreaker, whose connectivity is the
    // positions', leaves such triangles out).
    auto at = [&](int k) { return m.positions[m.indices[t + size_t(k)]]; };
    if (at(0) == at(1) || at(1) == at(2) || at(0) == at(2)) continue;
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    out.push_back(c);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("draco output: lossless under -noq, quantized within Draco's steps (UVs at most 1/8 texel), decoded alike by Google's decoder, valid, deterministic") {
  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  REQUIRE_MESSAGE(fs::exists(tools / "node_modules" / "@gltf-transform" / "core" / "package.json"),
                  "gltf-transform is not installed: run `npm ci --prefix tools`");
  const fs::path dir = scratch("output");
  std::vector<std::pair<std::string, fs::path>> pairs = {{"sample", fs::path(UVP_SOURCE_DIR) / "assets"}};
  for (const char* name : {"mrfixit_qflow", "sydney_vox2500"}) {
    const fs::path shared = fs::path(UVP_SHARED_DIR) / "cases" / name;
    if (fs::exists(shared / "scene.glb")) pairs.push_back({name, shared});
  }
  std::vector<std::string> outputs;
  for (const auto& [name, folder] : pairs) {
    CAPTURE(name);
    const bool sample = name == "sample";
    const fs::path scene = folder / (sample ? "sample_scene.glb" : "scene.glb");
    const fs::path remesh = folder / (sample ? "sample_remesh.glb" : "remesh.glb");
    uvp::ConvertOptions options;
    options.measureQuality = false;
    uvp::ConvertResult r;
    REQUIRE(uvp::convertScenes(scene.string(), remesh.string(), options, r).ok());
    // Float (-noq), meshopt-compressed (-c), Draco lossless (--draco -noq), Draco quantized (--draco).
    std::vector<unsigned char> glb[4];
    LoadedScene back[4];
    for (int k = 0; k < 4; ++k) {
      uvp::WriteOptions w;
      w.quantize = k == 1 || k == 3;
      w.compress = k == 1;
      w.draco = k >= 2;
      REQUIRE(uvp::writeSceneGlbToMemory(r.original, r.remesh, r.primitives, w, glb[k]).ok());
      const Status s = loadBytes(glb[k], back[k], name + ".glb");
      REQUIRE_MESSAGE(s.ok(), s.message);
      REQUIRE(back[k].primitives.size() == back[0].primitives.size());
      if (k >= 2) {  // the same bytes again, and with 2 threads
        for (int threads : {1, 2}) {
          w.threads = threads;
          std::vector<unsigned char> again;
          REQUIRE(uvp::writeSceneGlbToMemory(r.original, r.remesh, r.primitives, w, again).ok());
          CHECK(again == glb[k]);
        }
        const json doc = uvp_test::parseGlb(glb[k]).doc;
        CHECK(doc["extensionsRequired"] == json::array({"KHR_draco_mesh_compression"}));
        CHECK(doc.dump().find("KHR_mesh_quantization") == std::string::npos);
      }
    }
    MESSAGE(name << ": bytes -noq " << glb[0].size() << ", -c " << glb[1].size() << ", --draco -noq " << glb[2].size()
                 << ", --draco " << glb[3].size());
    CHECK(glb[3].size() < glb[1].size());
    CHECK(glb[2].size() < glb[0].size());

    for (size_t i = 0; i < back[0].primitives.size(); ++i) {
      CAPTURE(i);
      const uvp::MeshPrimitive &plain = back[0].primitives[i], &lossless = back[2].primitives[i], &quantized = back[3].primitives[i];
      REQUIRE(plain.normals.size() == plain.positions.size());
      REQUIRE(lossless.normals.size() == lossless.positions.size());
      CHECK(lossless.material == plain.material);
      CHECK(quantized.material == plain.material);
      // Lossless: exactly the triangles the float file draws, corner for corner.
      CHECK(drawnTriangles(lossless) == drawnTriangles(plain));
      CHECK(lossless.uvQuantum == 0.0f);
      // Quantized: TEXCOORD_0's step is at most 1/8 texel of the material's texture, and every
      // vertex lies within half a position step (14 bits over the primitive's extent) of a float
      // vertex whose UV is within half a UV step.
      REQUIRE(quantized.material >= 0);
      const glm::dvec2 texels = uvp::texelsPerUV(uvp::textureSpaceOf(back[3].materials.at(size_t(quantized.material))));
      REQUIRE(texels.x > 0);
      CHECK(quantized.uvQuantum > 0.0f);
      CHECK(double(quantized.uvQuantum) * std::max(texels.x, texels.y) <= 0.125 + 1e-9);
      // In the node's space, where Draco quantized them.
      REQUIRE(quantized.worldFromLocal == plain.worldFromLocal);
      const glm::dmat4 localFromWorld = glm::inverse(plain.worldFromLocal);
      auto local = [&](const std::vector<glm::vec3>& world) {
        std::vector<glm::vec3> out;
        for (const glm::vec3& p : world) out.push_back(glm::vec3(localFromWorld * glm::dvec4(glm::dvec3(p), 1.0)));
        return out;
      };
      const std::vector<glm::vec3> plainLocal = local(plain.positions), quantizedLocal = local(quantized.positions);
      glm::vec3 lo = plainLocal[0], hi = plainLocal[0];
      for (const glm::vec3& p : plainLocal) lo = glm::min(lo, p), hi = glm::max(hi, p);
      const glm::vec3 size = hi - lo;
      const float extent = std::max({size.x, size.y, size.z});
      const float tolerance = 0.5f * extent / 16383.0f * 1.001f + 1e-6f * extent;
      const float uvTolerance = 0.5f * quantized.uvQuantum * 1.001f + 1e-6f;
      std::multimap<std::tuple<int, int, int>, uint32_t> cells;
      const float cell = 4 * tolerance;
      auto key = [&](const glm::vec3& p, int dx, int dy, int dz) {
        return std::make_tuple(int(std::floor((p.x - lo.x) / cell)) + dx, int(std::floor((p.y - lo.y) / cell)) + dy,
                               int(std::floor((p.z - lo.z) / cell)) + dz);
      };
      for (uint32_t v = 0; v < plainLocal.size(); ++v) cells.emplace(key(plainLocal[v], 0, 0, 0), v);
      size_t unmatched = 0;
      for (size_t v = 0; v < quantizedLocal.size(); ++v) {
        const glm::vec3& p = quantizedLocal[v];
        bool found = false;
        for (int dx = -1; dx <= 1 && !found; ++dx)
          for (int dy = -1; dy <= 1 && !found; ++dy)
            for (int dz = -1; dz <= 1 && !found; ++dz) {
              auto range = cells.equal_range(key(p, dx, dy, dz));
              for (auto it = range.first; it != range.second && !found; ++it) {
                const glm::vec3 d = glm::abs(plainLocal[it->second] - p);
                const glm::vec2 du = glm::abs(plain.uvs[it->second] - quantized.uvs[v]);
                found = d.x <= tolerance && d.y <= tolerance && d.z <= tolerance && du.x <= uvTolerance &&
                        du.y <= uvTolerance;
              }
            }
        unmatched += found ? 0 : 1;
      }
      CHECK(unmatched == 0);
      // Edgebreaker gives a vertex one copy per fan between attribute seams: a few more vertices.
      MESSAGE(name << " primitive " << i << ": vertices -noq " << plain.positions.size() << ", --draco "
                   << quantized.positions.size() << "; triangles " << plain.indices.size() / 3 << " / "
                   << quantized.indices.size() / 3 << "; UV step " << quantized.uvQuantum * std::max(texels.x, texels.y)
                   << " texel");
      CHECK(quantized.indices.size() <= plain.indices.size());
    }

    // Google's decoder (draco3dgltf, through gltf-transform) reads the file to the same numbers,
    // and what it decodes (written without Draco) passes the validator, which checks the
    // accessors' counts and POSITION bounds against the data.
    const fs::path draco = dir / (name + "_draco.glb"), decoded = dir / (name + "_decoded.glb");
    {
      std::ofstream f(draco, std::ios::binary);
      f.write(reinterpret_cast<const char*>(glb[3].data()), std::streamsize(glb[3].size()));
    }
    const std::string cmd = "node " + uvp_test::shellQuote((tools / "draco.mjs").string()) + " " +
                            uvp_test::shellQuote(draco.string()) + " " + uvp_test::shellQuote(decoded.string()) + " --decode";
    REQUIRE(std::system(cmd.c_str()) == 0);
    LoadedScene google;
    REQUIRE(uvp::loadScene(decoded.string(), LoadOptions{}, google).ok());
    REQUIRE(google.primitives.size() == back[3].primitives.size());
    for (size_t i = 0; i < google.primitives.size(); ++i) {
      const uvp::MeshPrimitive &a = google.primitives[i], &b = back[3].primitives[i];
      CHECK(a.indices == b.indices);
      CHECK(a.positions == b.positions);
      CHECK(a.normals == b.normals);
      CHECK(a.uvs == b.uvs);
      CHECK(a.material == b.material);
    }
    outputs.push_back(draco.string());
    outputs.push_back(decoded.string());
  }
  uvp_test::checkOutputsValid(outputs, dir);
}

TEST_CASE("draco output: the CLI's --draco excludes -c and takes no value") {
  const fs::path dir = scratch("cli");
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  for (const std::string args : {"--draco -c", "-c --draco", "--draco=1"}) {
    CAPTURE(args);
    const fs::path out = dir / "out.glb", log = dir / "stderr.txt";
    const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote((assets / "sample_scene.glb").string()) +
                            " " + uvp_test::shellQuote((assets / "sample_remesh.glb").string()) + " -o " +
                            uvp_test::shellQuote(out.string()) + " " + args + " 2> " + uvp_test::shellQuote(log.string());
    const int rc = std::system(cmd.c_str());
    CHECK(WEXITSTATUS(rc) == 1);
    CHECK(!fs::exists(out));
    std::ifstream f(log);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    CHECK(text.find(args == "--draco=1" ? "--draco takes no value" : "-c and --draco are two compressions") != std::string::npos);
  }
}
