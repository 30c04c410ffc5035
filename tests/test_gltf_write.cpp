// Tests for writeScene / writeSceneGlbToMemory. The scenes are built by hand as tinygltf models
// (no dependency on the reader) and the output is read back with tinygltf directly.
#include <doctest/doctest.h>
#include <tiny_gltf.h>

#include <glm/gtc/constants.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include "document.h"
#include "optimize.h"
#include "uvpreserve/gltf.h"

#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<unsigned char>;

// Two real (tiny) PNG files: 1x1 red and 2x1 green/blue.
const Bytes kPngA = {0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d,
                     0x49, 0x48, 0x44, 0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01,
                     0x08, 0x02, 0x00, 0x00, 0x00, 0x90, 0x77, 0x53, 0xde, 0x00, 0x00, 0x00,
                     0x0c, 0x49, 0x44, 0x41, 0x54, 0x78, 0xda, 0x63, 0xf8, 0xcf, 0xc0, 0x00,
                     0x00, 0x03, 0x01, 0x01, 0x00, 0xf7, 0x03, 0x41, 0x43, 0x00, 0x00, 0x00,
                     0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
const Bytes kPngB = {0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d,
                     0x49, 0x48, 0x44, 0x52, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01,
                     0x08, 0x02, 0x00, 0x00, 0x00, 0x7b, 0x40, 0xe8, 0xdd, 0x00, 0x00, 0x00,
                     0x0f, 0x49, 0x44, 0x41, 0x54, 0x78, 0xda, 0x63, 0x60, 0xf8, 0xcf, 0xc0,
                     0xc0, 0xf0, 0x1f, 0x00, 0x06, 0x01, 0x01, 0xff, 0xe4, 0x84, 0xf1, 0x35,
                     0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};

struct TempDir {
  fs::path path;
  TempDir() {
    static int counter = 0;
    path = fs::temp_directory_path() /
           ("uvp_write_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(path))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
};

void writeFile(const fs::path& p, const Bytes& b) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

tinygltf::Value object(std::map<std::string, tinygltf::Value> m) {
  return tinygltf::Value(std::move(m));
}
tinygltf::Value numbers(std::vector<double> v) {
  tinygltf::Value::Array a;
  for (double d : v) a.emplace_back(d);
  return tinygltf::Value(std::move(a));
}

// The original: two materials, two textures, one sampler, two PNG images (one kept as-is by the
// reader, one still in a bufferView with no mimeType recorded).
uvp::LoadedScene makeOriginal() {
  auto doc = std::make_shared<uvp::Document>();
  tinygltf::Model& m = doc->model;
  m.asset.copyright = "Original Authors";

  tinygltf::Material textured;
  textured.name = "Textured";
  textured.pbrMetallicRoughness.baseColorTexture.index = 0;
  textured.pbrMetallicRoughness.baseColorTexture.extensions["KHR_texture_transform"] =
      object({{"offset", numbers({0.5, 0.0})}, {"scale", numbers({2.0, 2.0})}});
  textured.pbrMetallicRoughness.metallicFactor = 0.0;
  textured.emissiveTexture.index = 0;
  textured.emissiveFactor = {1.0, 1.0, 1.0};
  textured.extensions["KHR_materials_emissive_strength"] =
      object({{"emissiveStrength", tinygltf::Value(2.5)}});
  textured.extras = object({{"note", tinygltf::Value(std::string("original"))}});
  m.materials.push_back(textured);

  tinygltf::Material plain;
  plain.name = "Plain";
  plain.pbrMetallicRoughness.baseColorFactor = {0.2, 0.4, 0.6, 1.0};
  plain.normalTexture.index = 1;
  plain.normalTexture.scale = 0.5;
  plain.doubleSided = true;
  plain.emissiveFactor = {0.0, 0.0, 0.0};  // what a parsed material holds
  m.materials.push_back(plain);

  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  sampler.wrapT = TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT;
  m.samplers.push_back(sampler);

  tinygltf::Texture t0;
  t0.name = "albedoTex";
  t0.sampler = 0;
  t0.source = 0;
  tinygltf::Texture t1;
  t1.sampler = 0;
  t1.source = 1;
  m.textures = {t0, t1};

  tinygltf::Image a;
  a.name = "albedo";
  a.as_is = true;
  a.image = kPngA;
  a.mimeType = "image/png";
  a.uri = "textures/albedo.png";
  tinygltf::Image b;
  b.bufferView = 0;
  b.extras = object({{"kind", tinygltf::Value(std::string("normal"))}});
  m.images = {a, b};

  tinygltf::Buffer buffer;
  // Something before the image, as geometry would be. (Filled by copy: an insert after the
  // eight bytes made GCC 12 warn of a read of size 0 inside the library, -Wstringop-overread.)
  buffer.data.resize(8 + kPngB.size());
  for (unsigned char i = 0; i < 8; ++i) buffer.data[i] = static_cast<unsigned char>(i + 1);
  std::copy(kPngB.begin(), kPngB.end(), buffer.data.begin() + 8);
  m.buffers.push_back(buffer);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = 8;
  view.byteLength = kPngB.size();
  m.bufferViews.push_back(view);

  m.extensionsUsed = {"KHR_texture_transform", "KHR_materials_emissive_strength"};
  m.extensionsRequired = {"KHR_texture_transform"};

  uvp::LoadedScene scene;
  scene.path = "/nonexistent/original.glb";
  doc->path = scene.path;
  scene.document = doc;
  return scene;
}

// Node transforms of the remesh, as the reader would compute them.
const glm::dmat4 kRoot = glm::translate(glm::dmat4(1.0), glm::dvec3(1, 2, 3));
const glm::dmat4 kMirrored = kRoot * glm::translate(glm::dmat4(1.0), glm::dvec3(0, 0, 5)) *
                             glm::scale(glm::dmat4(1.0), glm::dvec3(-1, 1, 1));
const glm::dquat kQuarterTurnY(std::cos(glm::quarter_pi<double>()), 0.0,
                               std::sin(glm::quarter_pi<double>()), 0.0);  // (w, x, y, z)
const glm::dmat4 kInstance = kRoot * glm::translate(glm::dmat4(1.0), glm::dvec3(-4, 0, 0)) *
                             glm::mat4_cast(kQuarterTurnY) *
                             glm::scale(glm::dmat4(1.0), glm::dvec3(2, 2, 2));

// The remesh: Root -> {Mirrored (mesh 0, negative scale, skinned), Instance (mesh 0), Empty
// (mesh 1, gets no output), CameraLight}, plus a skin, an animation, a camera and a light.
uvp::LoadedScene makeRemesh() {
  auto doc = std::make_shared<uvp::Document>();
  tinygltf::Model& m = doc->model;
  m.asset.generator = "some remesher";

  tinygltf::Node root;
  root.name = "Root";
  root.translation = {1, 2, 3};
  root.children = {1, 2, 3, 4};
  root.extras = object({{"id", tinygltf::Value(7)}});
  tinygltf::Node mirrored;
  mirrored.name = "Mirrored";
  mirrored.mesh = 0;
  mirrored.skin = 0;
  mirrored.translation = {0, 0, 5};
  mirrored.scale = {-1, 1, 1};
  tinygltf::Node instance;
  instance.name = "Instance";
  instance.mesh = 0;
  instance.translation = {-4, 0, 0};
  instance.rotation = {kQuarterTurnY.x, kQuarterTurnY.y, kQuarterTurnY.z, kQuarterTurnY.w};
  instance.scale = {2, 2, 2};
  tinygltf::Node empty;
  empty.name = "Empty";
  empty.mesh = 1;
  empty.weights = {0.5};
  tinygltf::Node cameraLight;
  cameraLight.name = "CameraLight";
  cameraLight.camera = 0;
  cameraLight.extensions["KHR_lights_punctual"] = object({{"light", tinygltf::Value(0)}});
  m.nodes = {root, mirrored, instance, empty, cameraLight};

  tinygltf::Mesh shared;
  shared.name = "Shared";
  shared.extras = object({{"lod", tinygltf::Value(1)}});
  shared.primitives.resize(2);
  shared.primitives[0].extensions["KHR_draco_mesh_compression"] =
      object({{"bufferView", tinygltf::Value(0)}});
  tinygltf::Mesh morph;
  morph.name = "Morphing";
  morph.primitives.resize(1);
  morph.weights = {0.5};
  m.meshes = {shared, morph};

  tinygltf::Skin skin;
  skin.joints = {0};
  m.skins.push_back(skin);
  m.animations.resize(1);

  tinygltf::Camera camera;
  camera.type = "perspective";
  camera.perspective.yfov = 0.8;
  camera.perspective.znear = 0.1;  // zfar 0: infinite projection
  m.cameras.push_back(camera);
  tinygltf::Light light;
  light.type = "point";
  light.color = {1.0, 0.9, 0.8};
  light.intensity = 3.0;
  m.lights.push_back(light);

  tinygltf::Scene scene;
  scene.name = "Scene";
  scene.nodes = {0};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  m.extensionsUsed = {"KHR_draco_mesh_compression", "KHR_lights_punctual", "KHR_mesh_quantization"};
  m.extensionsRequired = {"KHR_draco_mesh_compression", "KHR_mesh_quantization"};

  uvp::LoadedScene loaded;
  loaded.path = "/nonexistent/remesh.glb";
  doc->path = loaded.path;
  loaded.document = doc;
  return loaded;
}

// An output primitive given in local space, moved to world space the way the reader does it
// (including the winding flip for mirrored nodes).
uvp::OutputPrimitive makeOutput(int node, int mesh, int prim, const glm::dmat4& worldFromLocal,
                                const std::vector<glm::vec3>& local,
                                const std::vector<glm::vec3>& localNormals,
                                const std::vector<glm::vec2>& uvs,
                                const std::vector<uint32_t>& localIndices, int material) {
  uvp::OutputPrimitive p;
  p.remeshNode = node;
  p.remeshMesh = mesh;
  p.remeshPrimitive = prim;
  p.worldFromLocal = worldFromLocal;
  const glm::dmat3 normalMatrix = glm::transpose(glm::inverse(glm::dmat3(worldFromLocal)));
  for (const glm::vec3& v : local)
    p.positions.push_back(glm::vec3(worldFromLocal * glm::dvec4(v, 1.0)));
  for (const glm::vec3& n : localNormals)
    p.normals.push_back(glm::vec3(glm::normalize(normalMatrix * glm::dvec3(n))));
  p.uvs = uvs;
  p.indices = localIndices;
  if (glm::determinant(glm::dmat3(worldFromLocal)) < 0)
    for (size_t t = 0; t < p.indices.size(); t += 3) std::swap(p.indices[t + 1], p.indices[t + 2]);
  p.material = material;
  return p;
}

const std::vector<glm::vec3> kTriangle = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
const std::vector<glm::vec3> kTriangleNormals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
const std::vector<glm::vec2> kTriangleUvs = {{0, 0}, {1, 0}, {0, 1}};
const std::vector<glm::vec3> kQuad = {{0, 0, 1}, {2, 0, 1}, {2, 3, 1}, {0, 3, 1}};
const std::vector<glm::vec2> kQuadUvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
const std::vector<uint32_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

// Given out of order on purpose: the writer sorts by (node, primitive index).
std::vector<uvp::OutputPrimitive> makeOutputs() {
  return {
      makeOutput(2, 0, 1, kInstance, kQuad, {}, kQuadUvs, kQuadIndices, 1),
      makeOutput(1, 0, 0, kMirrored, kTriangle, kTriangleNormals, kTriangleUvs, {0, 1, 2}, 0),
      makeOutput(2, 0, 0, kInstance, kTriangle, kTriangleNormals, kTriangleUvs, {0, 1, 2}, 0),
      makeOutput(1, 0, 1, kMirrored, kQuad, {}, {}, kQuadIndices, -1),
  };
}

uvp::WriteOptions testOptions() {
  uvp::WriteOptions o;
  o.generator = "uvp-test";
  return o;
}

// Keeps the encoded bytes so they can be compared with the input.
bool keepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                    const unsigned char* bytes, int size, void*) {
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

tinygltf::Model readBack(const fs::path& path) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keepImageBytes, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = path.extension() == ".gltf"
                      ? loader.LoadASCIIFromFile(&model, &err, &warn, path.string())
                      : loader.LoadBinaryFromFile(&model, &err, &warn, path.string());
  INFO(err);
  REQUIRE(ok);
  return model;
}

tinygltf::Model readBack(const Bytes& glb) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keepImageBytes, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool ok =
      loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), unsigned(glb.size()));
  INFO(err);
  REQUIRE(ok);
  return model;
}

nlohmann::json glbJson(const Bytes& glb) {
  REQUIRE(glb.size() >= 20);
  uint32_t length = 0;
  std::memcpy(&length, glb.data() + 12, 4);
  return nlohmann::json::parse(glb.begin() + 20, glb.begin() + 20 + length);
}

template <typename T>
std::vector<T> accessorData(const tinygltf::Model& m, int index, int components) {
  const tinygltf::Accessor& a = m.accessors.at(size_t(index));
  const tinygltf::BufferView& v = m.bufferViews.at(size_t(a.bufferView));
  const Bytes& data = m.buffers.at(size_t(v.buffer)).data;
  std::vector<T> out(a.count * size_t(components));
  std::memcpy(out.data(), data.data() + v.byteOffset + a.byteOffset, out.size() * sizeof(T));
  return out;
}

std::vector<uint32_t> indexData(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& a = m.accessors.at(size_t(index));
  std::vector<uint32_t> out;
  if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
    for (uint16_t i : accessorData<uint16_t>(m, index, 1)) out.push_back(i);
  } else {
    out = accessorData<uint32_t>(m, index, 1);
  }
  return out;
}

Bytes imageBytes(const tinygltf::Model& m, size_t index) {
  const tinygltf::Image& image = m.images.at(index);
  return image.image;  // filled by keepImageBytes, from a bufferView or a file alike
}

tinygltf::Material withoutLegacy(tinygltf::Material m) {
  // Parsing also fills the legacy parameter maps; they are not part of what we write.
  m.values.clear();
  m.additionalValues.clear();
  return m;
}

void checkVec3(const std::vector<float>& data, const std::vector<glm::vec3>& expected) {
  REQUIRE(data.size() == expected.size() * 3);
  for (size_t i = 0; i < expected.size(); ++i) {
    CHECK(data[3 * i + 0] == doctest::Approx(expected[i].x).epsilon(1e-5));
    CHECK(data[3 * i + 1] == doctest::Approx(expected[i].y).epsilon(1e-5));
    CHECK(data[3 * i + 2] == doctest::Approx(expected[i].z).epsilon(1e-5));
  }
}

// The common checks on a read-back output of makeOriginal/makeRemesh/makeOutputs.
void checkScene(const tinygltf::Model& out, const uvp::LoadedScene& original) {
  const tinygltf::Model& om = original.document->model;

  // Nodes, hierarchy, names, transforms, extras.
  REQUIRE(out.nodes.size() == 5);
  CHECK(out.nodes[0].name == "Root");
  CHECK(out.nodes[0].children == std::vector<int>{1, 2, 3, 4});
  CHECK(out.nodes[0].translation == std::vector<double>{1, 2, 3});
  CHECK(out.nodes[0].extras.Get("id").Get<int>() == 7);
  CHECK(out.nodes[1].name == "Mirrored");
  CHECK(out.nodes[1].scale == std::vector<double>{-1, 1, 1});
  CHECK(out.nodes[1].skin == -1);
  CHECK(out.nodes[3].name == "Empty");
  CHECK(out.nodes[3].mesh == -1);
  CHECK(out.nodes[3].weights.empty());
  CHECK(out.nodes[4].camera == 0);
  CHECK(out.nodes[4].extensions.count("KHR_lights_punctual") == 1);
  CHECK(out.skins.empty());
  CHECK(out.animations.empty());
  REQUIRE(out.scenes.size() == 1);
  CHECK(out.scenes[0].name == "Scene");
  CHECK(out.defaultScene == 0);
  REQUIRE(out.cameras.size() == 1);
  CHECK(out.cameras[0].perspective.yfov == doctest::Approx(0.8));
  REQUIRE(out.lights.size() == 1);
  CHECK(out.lights[0].intensity == doctest::Approx(3.0));

  // One mesh per instancing node, keeping the mesh's name and extras.
  REQUIRE(out.meshes.size() == 2);
  CHECK(out.nodes[1].mesh == 0);
  CHECK(out.nodes[2].mesh == 1);
  for (const tinygltf::Mesh& mesh : out.meshes) {
    CHECK(mesh.name == "Shared");
    CHECK(mesh.extras.Get("lod").Get<int>() == 1);
    REQUIRE(mesh.primitives.size() == 2);
    const tinygltf::Primitive& tri = mesh.primitives[0];  // remeshPrimitive 0 comes first
    const tinygltf::Primitive& quad = mesh.primitives[1];
    CHECK(tri.mode == TINYGLTF_MODE_TRIANGLES);
    CHECK(tri.extensions.empty());
    CHECK(tri.attributes.count("NORMAL") == 1);
    CHECK(tri.attributes.count("TEXCOORD_0") == 1);
    CHECK(quad.attributes.count("NORMAL") == 0);
    // Only the Instance's quad has UVs (it is textured); the Mirrored one has no material.
    CHECK(quad.attributes.count("TEXCOORD_0") == (&mesh == &out.meshes[1] ? 1u : 0u));
    CHECK(tri.material == 0);

    // Back in local space, winding restored (the mirrored node's world winding was flipped).
    checkVec3(accessorData<float>(out, tri.attributes.at("POSITION"), 3), kTriangle);
    checkVec3(accessorData<float>(out, tri.attributes.at("NORMAL"), 3), kTriangleNormals);
    checkVec3(accessorData<float>(out, quad.attributes.at("POSITION"), 3), kQuad);
    CHECK(indexData(out, tri.indices) == std::vector<uint32_t>{0, 1, 2});
    CHECK(indexData(out, quad.indices) == kQuadIndices);
    CHECK(out.accessors[size_t(tri.indices)].componentType ==
          TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    const std::vector<float> uv = accessorData<float>(out, tri.attributes.at("TEXCOORD_0"), 2);
    CHECK(uv == std::vector<float>{0, 0, 1, 0, 0, 1});
    const tinygltf::Accessor& pos = out.accessors[size_t(quad.attributes.at("POSITION"))];
    REQUIRE(pos.minValues.size() == 3);
    REQUIRE(pos.maxValues.size() == 3);
    for (int c = 0; c < 3; ++c) {
      CHECK(pos.minValues[size_t(c)] == doctest::Approx(glm::vec3(0, 0, 1)[c]));
      CHECK(pos.maxValues[size_t(c)] == doctest::Approx(glm::vec3(2, 3, 1)[c]));
    }
  }
  CHECK(out.meshes[0].primitives[1].material == -1);
  CHECK(out.meshes[1].primitives[1].material == 1);

  // Everything in one buffer, views 4-byte aligned with the right targets.
  CHECK(out.buffers.size() == 1);
  for (const tinygltf::BufferView& v : out.bufferViews) {
    CHECK(v.buffer == 0);
    CHECK(v.byteOffset % 4 == 0);
  }
  const tinygltf::Primitive& tri = out.meshes[0].primitives[0];
  CHECK(out.bufferViews[size_t(out.accessors[size_t(tri.attributes.at("POSITION"))].bufferView)]
            .target == TINYGLTF_TARGET_ARRAY_BUFFER);
  CHECK(out.bufferViews[size_t(out.accessors[size_t(tri.indices)].bufferView)].target ==
        TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);

  // The original's materials, textures, samplers and images, bytes unchanged.
  REQUIRE(out.materials.size() == om.materials.size());
  for (size_t i = 0; i < om.materials.size(); ++i)
    CHECK(withoutLegacy(out.materials[i]) == withoutLegacy(om.materials[i]));
  CHECK(out.textures == om.textures);
  CHECK(out.samplers == om.samplers);
  REQUIRE(out.images.size() == 2);
  CHECK(imageBytes(out, 0) == kPngA);
  CHECK(imageBytes(out, 1) == kPngB);
  CHECK(out.images[0].name == "albedo");
  CHECK(out.images[1].extras.Get("kind").Get<std::string>() == "normal");

  // Asset and extensions.
  CHECK(out.asset.generator == "uvp-test");
  CHECK(out.asset.copyright == "Original Authors");
  CHECK(out.asset.version == "2.0");
  CHECK(out.extensionsUsed == std::vector<std::string>{"KHR_lights_punctual",
                                                       "KHR_materials_emissive_strength",
                                                       "KHR_texture_transform"});
  CHECK(out.extensionsRequired == std::vector<std::string>{"KHR_texture_transform"});
}

}  // namespace

TEST_CASE("write: glb restores local space, winding, materials and image bytes") {
  TempDir dir;
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();
  const fs::path out = dir.path / "out.glb";
  const uvp::Status st =
      uvp::writeScene(out.string(), original, remesh, makeOutputs(), testOptions());
  INFO(st.message);
  REQUIRE(st.ok());
  checkScene(readBack(out), original);

  // Images live in bufferViews with a mimeType, never as URIs; the infinite camera has no zfar.
  const nlohmann::json j = glbJson(uvp_test::readFileBytes(out));
  for (const auto& image : j["images"]) {
    CHECK(image.contains("bufferView"));
    CHECK(image["mimeType"] == "image/png");
    CHECK_FALSE(image.contains("uri"));
  }
  CHECK_FALSE(j["buffers"][0].contains("uri"));
  CHECK_FALSE(j["cameras"][0]["perspective"].contains("zfar"));
  CHECK(dir.entries() == std::vector<std::string>{"out.glb"});  // no temporary left behind
}

TEST_CASE("write: glb to memory matches the file and is deterministic") {
  TempDir dir;
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();
  Bytes first, second;
  REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, makeOutputs(), testOptions(), first).ok());
  REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, makeOutputs(), testOptions(), second).ok());
  CHECK(first == second);
  CHECK(first.size() % 4 == 0);
  checkScene(readBack(first), original);

  const fs::path a = dir.path / "a.glb", b = dir.path / "b.glb";
  REQUIRE(uvp::writeScene(a.string(), original, remesh, makeOutputs(), testOptions()).ok());
  REQUIRE(uvp::writeScene(b.string(), original, remesh, makeOutputs(), testOptions()).ok());
  CHECK(uvp_test::readFileBytes(a) == first);
  CHECK(uvp_test::readFileBytes(b) == first);

  const fs::path ga = dir.path / "x" / "s.gltf", gb = dir.path / "y" / "s.gltf";
  fs::create_directories(ga.parent_path());
  fs::create_directories(gb.parent_path());
  REQUIRE(uvp::writeScene(ga.string(), original, remesh, makeOutputs(), testOptions()).ok());
  REQUIRE(uvp::writeScene(gb.string(), original, remesh, makeOutputs(), testOptions()).ok());
  for (const char* name : {"s.gltf", "s.bin", "albedo.png", "s_img1.png"})
    CHECK(uvp_test::readFileBytes(ga.parent_path() / name) == uvp_test::readFileBytes(gb.parent_path() / name));
}

TEST_CASE("write: gltf writes the bin and image files beside it and reads back") {
  TempDir dir;
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();
  const fs::path out = dir.path / "scene.gltf";
  const uvp::Status st =
      uvp::writeScene(out.string(), original, remesh, makeOutputs(), testOptions());
  INFO(st.message);
  REQUIRE(st.ok());
  // The image with a relative uri keeps its file name; the embedded one gets <stem>_img<N>.
  CHECK(dir.entries() ==
        std::vector<std::string>{"albedo.png", "scene.bin", "scene.gltf", "scene_img1.png"});
  CHECK(uvp_test::readFileBytes(dir.path / "albedo.png") == kPngA);
  CHECK(uvp_test::readFileBytes(dir.path / "scene_img1.png") == kPngB);

  const Bytes text = uvp_test::readFileBytes(out);
  const nlohmann::json j = nlohmann::json::parse(text.begin(), text.end());
  CHECK(std::string(text.begin(), text.end()).find("data:") == std::string::npos);
  CHECK(j["buffers"][0]["uri"] == "scene.bin");
  CHECK(j["buffers"][0]["byteLength"] == fs::file_size(dir.path / "scene.bin"));
  CHECK(j["images"][0]["uri"] == "albedo.png");
  CHECK(j["images"][1]["uri"] == "scene_img1.png");
  checkScene(readBack(out), original);
}

TEST_CASE("write: gltf never overwrites an input image and encodes odd file names") {
  TempDir dir;
  uvp::LoadedScene original = makeOriginal();
  // The original's albedo.png sits where the output goes: it must not be replaced.
  const Bytes sentinel = {'k', 'e', 'e', 'p'};
  writeFile(dir.path / "albedo.png", sentinel);
  original.filesRead.push_back((dir.path / "albedo.png").string());
  const fs::path out = dir.path / "my scene.gltf";
  const uvp::Status st =
      uvp::writeScene(out.string(), original, makeRemesh(), makeOutputs(), testOptions());
  INFO(st.message);
  REQUIRE(st.ok());
  CHECK(uvp_test::readFileBytes(dir.path / "albedo.png") == sentinel);
  CHECK(uvp_test::readFileBytes(dir.path / "my scene_img0.png") == kPngA);
  const Bytes text = uvp_test::readFileBytes(out);
  const nlohmann::json j = nlohmann::json::parse(text.begin(), text.end());
  CHECK(j["buffers"][0]["uri"] == "my%20scene.bin");
  CHECK(j["images"][0]["uri"] == "my%20scene_img0.png");
  const tinygltf::Model back = readBack(out);
  CHECK(imageBytes(back, 0) == kPngA);
  CHECK(imageBytes(back, 1) == kPngB);
}

TEST_CASE("write: 16-bit indices up to 65535 vertices, 32-bit above") {
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();
  for (size_t vertexCount : {size_t(65535), size_t(65536), size_t(70000)}) {
    CAPTURE(vertexCount);
    std::vector<glm::vec3> positions(vertexCount);
    for (size_t i = 0; i < vertexCount; ++i)
      positions[i] = glm::vec3(float(i % 300), float(i / 300), 0.0f);
    std::vector<uint32_t> indices = {0, 1, uint32_t(vertexCount - 1)};
    const uvp::OutputPrimitive p = makeOutput(2, 0, 0, kInstance, positions, {}, {}, indices, -1);
    Bytes glb;
    uvp::WriteOptions options = testOptions();
    options.weldStored = false;  // keep the vertices no triangle uses: the count is what is tested
    REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, {p}, options, glb).ok());
    const tinygltf::Model back = readBack(glb);
    REQUIRE(back.meshes.size() == 1);
    const tinygltf::Primitive& prim = back.meshes[0].primitives[0];
    CHECK(back.accessors[size_t(prim.indices)].componentType ==
          (vertexCount <= 65535 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                                : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT));
    CHECK(indexData(back, prim.indices) == indices);
    CHECK(back.accessors[size_t(prim.attributes.at("POSITION"))].count == vertexCount);
  }
}

TEST_CASE("write: failures report OutputFailed and leave no file") {
  TempDir dir;
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();

  SUBCASE("missing directory") {
    const fs::path out = dir.path / "missing" / "out.glb";
    const uvp::Status st =
        uvp::writeScene(out.string(), original, remesh, makeOutputs(), testOptions());
    CHECK(st.kind == uvp::ErrorKind::OutputFailed);
    CHECK(st.message.rfind(out.string() + ": ", 0) == 0);
    CHECK_FALSE(fs::exists(dir.path / "missing"));
    const fs::path gltf = dir.path / "missing" / "out.gltf";
    CHECK(uvp::writeScene(gltf.string(), original, remesh, makeOutputs(), testOptions()).kind ==
          uvp::ErrorKind::OutputFailed);
    CHECK(dir.entries().empty());
  }
  SUBCASE("rename onto a directory fails and removes the temporary") {
    fs::create_directories(dir.path / "taken.glb" / "inside");
    const uvp::Status st = uvp::writeScene((dir.path / "taken.glb").string(), original, remesh,
                                           makeOutputs(), testOptions());
    CHECK(st.kind == uvp::ErrorKind::OutputFailed);
    CHECK(dir.entries() == std::vector<std::string>{"taken.glb"});
  }
  SUBCASE("unsupported extension") {
    const uvp::Status st = uvp::writeScene((dir.path / "out.obj").string(), original, remesh,
                                           makeOutputs(), testOptions());
    CHECK(st.kind == uvp::ErrorKind::OutputFailed);
    CHECK(dir.entries().empty());
  }
  SUBCASE("invalid primitives") {
    std::vector<uvp::OutputPrimitive> prims = makeOutputs();
    SUBCASE("material out of range") { prims[0].material = 2; }
    SUBCASE("index out of range") { prims[0].indices[0] = 99; }
    SUBCASE("node out of range") { prims[0].remeshNode = 5; }
    SUBCASE("normal count mismatch") { prims[1].normals.pop_back(); }
    SUBCASE("singular transform") { prims[0].worldFromLocal = glm::dmat4(0.0); }
    const uvp::Status st =
        uvp::writeScene((dir.path / "out.glb").string(), original, remesh, prims, testOptions());
    CHECK(st.kind == uvp::ErrorKind::OutputFailed);
    Bytes glb;
    CHECK(uvp::writeSceneGlbToMemory(original, remesh, prims, testOptions(), glb).kind ==
          uvp::ErrorKind::OutputFailed);
    CHECK(dir.entries().empty());
  }
}

TEST_CASE("write: refuses to overwrite an input file") {
  TempDir dir;
  uvp::LoadedScene original = makeOriginal();
  uvp::LoadedScene remesh = makeRemesh();
  const fs::path input = dir.path / "remesh.glb";
  const Bytes before = {'g', 'l', 'T', 'F'};
  writeFile(input, before);
  remesh.path = input.string();
  // Spelled differently, still the same file.
  const fs::path sameFile = dir.path / "." / "remesh.glb";
  const uvp::Status st =
      uvp::writeScene(sameFile.string(), original, remesh, makeOutputs(), testOptions());
  CHECK(st.kind == uvp::ErrorKind::OutputFailed);
  CHECK(st.message.find("input") != std::string::npos);
  CHECK(uvp_test::readFileBytes(input) == before);
  CHECK(dir.entries() == std::vector<std::string>{"remesh.glb"});

  // The .bin of a .gltf output must not replace an input's .bin either.
  writeFile(dir.path / "orig.bin", before);
  original.filesRead = {(dir.path / "orig.bin").string()};
  CHECK(uvp::writeScene((dir.path / "orig.gltf").string(), original, makeRemesh(), makeOutputs(),
                        testOptions())
            .kind == uvp::ErrorKind::OutputFailed);
  CHECK(uvp_test::readFileBytes(dir.path / "orig.bin") == before);
  CHECK(dir.entries() == std::vector<std::string>{"orig.bin", "remesh.glb"});
}

TEST_CASE("write: scene without output geometry or images") {
  uvp::LoadedScene original = makeOriginal();
  auto doc = std::make_shared<uvp::Document>(*original.document);
  doc->model.images.clear();
  doc->model.textures.clear();
  for (auto& m : doc->model.materials) {
    m.pbrMetallicRoughness.baseColorTexture = {};
    m.emissiveTexture = {};
    m.normalTexture = {};
  }
  original.document = doc;
  uvp::LoadedScene remesh = makeRemesh();
  auto rdoc = std::make_shared<uvp::Document>(*remesh.document);
  rdoc->model.asset.copyright = "Remesh Authors";
  tinygltf::Node bare;  // nothing but a mesh, which it loses
  bare.mesh = 1;
  rdoc->model.nodes.push_back(bare);
  rdoc->model.nodes[0].children.push_back(5);
  remesh.document = rdoc;
  Bytes glb;
  REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, {}, testOptions(), glb).ok());
  const nlohmann::json j = glbJson(glb);
  CHECK_FALSE(j.contains("buffers"));
  CHECK_FALSE(j.contains("meshes"));
  // Nodes left without any property must still be objects, not null.
  REQUIRE(j["nodes"].size() == 6);
  for (const auto& node : j["nodes"]) CHECK(node.is_object());
  const tinygltf::Model back = readBack(glb);
  CHECK(back.nodes.size() == 6);
  for (const auto& n : back.nodes) CHECK(n.mesh == -1);
  CHECK(back.asset.copyright == "Remesh Authors");
  CHECK(back.extensionsRequired.empty());
  // The emissive-strength extension sits on the material itself; the texture transform went
  // away with the texture reference, so it is no longer required.
  CHECK(back.extensionsUsed ==
        std::vector<std::string>{"KHR_lights_punctual", "KHR_materials_emissive_strength"});
}

TEST_CASE("write: sampler extensions and nested texture extensions are kept and declared") {
  uvp::LoadedScene original = makeOriginal();
  auto doc = std::make_shared<uvp::Document>(*original.document);
  doc->model.samplers[0].extensions["EXT_example_sampler"] =
      object({{"anisotropy", tinygltf::Value(8)}});
  // A textureInfo inside a material extension carries its own extension.
  doc->model.materials[1].extensions["KHR_materials_clearcoat"] = object(
      {{"clearcoatFactor", tinygltf::Value(1.0)},
       {"clearcoatTexture",
        object({{"index", tinygltf::Value(1)},
                {"extensions", object({{"KHR_texture_transform",
                                        object({{"rotation", tinygltf::Value(0.5)}})}})}})}});
  doc->model.materials[1].extras =
      object({{"extensions", object({{"NOT_AN_EXTENSION", object({{"x", tinygltf::Value(1)}})}})}});
  original.document = doc;
  Bytes glb;
  REQUIRE(
      uvp::writeSceneGlbToMemory(original, makeRemesh(), makeOutputs(), testOptions(), glb).ok());
  const tinygltf::Model back = readBack(glb);
  CHECK(back.samplers == doc->model.samplers);
  CHECK(withoutLegacy(back.materials[1]) == withoutLegacy(doc->model.materials[1]));
  CHECK(back.extensionsUsed ==
        std::vector<std::string>{"EXT_example_sampler", "KHR_lights_punctual",
                                 "KHR_materials_clearcoat", "KHR_materials_emissive_strength",
                                 "KHR_texture_transform"});
}

// KHR_texture_transform of material m's base-colour (else normal) texture as T * R * S, with
// the reader's rotation convention (rows [cos sin; -sin cos]); identity when absent.
glm::dmat3 uvTransformOf(const nlohmann::json& j, int m) {
  glm::dmat3 t(1.0), r(1.0), sc(1.0);
  if (m < 0 || !j.contains("materials")) return t;
  const nlohmann::json& mat = j["materials"][size_t(m)];
  const nlohmann::json* info = nullptr;
  if (mat.contains("pbrMetallicRoughness") && mat["pbrMetallicRoughness"].contains("baseColorTexture"))
    info = &mat["pbrMetallicRoughness"]["baseColorTexture"];
  else if (mat.contains("normalTexture"))
    info = &mat["normalTexture"];
  if (!info || !info->contains("extensions") || !(*info)["extensions"].contains("KHR_texture_transform")) return t;
  const nlohmann::json& e = (*info)["extensions"]["KHR_texture_transform"];
  const double rot = e.value("rotation", 0.0);
  const std::vector<double> o = e.value("offset", std::vector<double>{0, 0}), s = e.value("scale", std::vector<double>{1, 1});
  t[2][0] = o[0];
  t[2][1] = o[1];
  r[0][0] = std::cos(rot);
  r[1][0] = std::sin(rot);
  r[0][1] = -std::sin(rot);
  r[1][1] = std::cos(rot);
  sc[0][0] = s[0];
  sc[1][1] = s[1];
  return t * r * sc;
}

// KHR_mesh_quantization and EXT_meshopt_compression: what the reader gets back from a quantized
// and/or compressed output is the -noq geometry within the quantization steps, with the
// dequantization on the mesh node (folded into its TRS, or a child node when it has children)
// and on the materials' KHR_texture_transform.
TEST_CASE("write: quantized and compressed outputs load back with the same world-space geometry") {
  uvp::LoadedScene original = makeOriginal();
  uvp::LoadedScene remesh = makeRemesh();
  auto doc = std::make_shared<uvp::Document>(*remesh.document);
  doc->model.nodes[2].children = {4};  // the Instance mesh node gets a child
  doc->model.nodes[0].children = {1, 2, 3};
  remesh.document = doc;
  const std::vector<uvp::OutputPrimitive> outputs = makeOutputs();

  auto load = [&](bool quantize, bool compress, uvp::LoadedScene& out, nlohmann::json& json) {
    uvp::WriteOptions o = testOptions();
    o.quantize = quantize;
    o.compress = compress;
    Bytes glb;
    REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, outputs, o, glb).ok());
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, glb.data() + 12, 4);
    json = nlohmann::json::parse(glb.begin() + 20, glb.begin() + 20 + jsonLength);
    const uvp::Status s = uvp::loadSceneFromMemory(glb.data(), glb.size(), "", "out.glb", {}, out);
    REQUIRE_MESSAGE(s.ok(), s.message);
  };
  uvp::LoadedScene reference;
  nlohmann::json referenceJson;
  load(false, false, reference, referenceJson);
  CHECK(referenceJson["extensionsRequired"] == nlohmann::json({"KHR_texture_transform"}));  // the remesh's are gone
  REQUIRE(reference.primitives.size() == 4);

  for (int variant = 0; variant < 3; ++variant) {
    const bool quantize = variant != 1, compress = variant != 0;
    CAPTURE(quantize);
    CAPTURE(compress);
    uvp::LoadedScene got;
    nlohmann::json j;
    load(quantize, compress, got, j);
    const auto required = j.value("extensionsRequired", std::vector<std::string>{});
    auto has = [&](const char* e) { return std::find(required.begin(), required.end(), e) != required.end(); };
    CHECK(has("KHR_mesh_quantization") == quantize);
    CHECK(has("EXT_meshopt_compression") == compress);
    // Compressed quantized normals go through the octahedral filter (9 bits for -vn 8, decoded
    // as 16-bit x, y, z); nothing else does.
    for (const auto& mesh : j["meshes"])
      for (const auto& primitive : mesh["primitives"])
        for (const auto& attribute : primitive["attributes"].items()) {
          const std::string name = attribute.key();  // (CAPTURE's lambda cannot take a structured binding)
          const auto& index = attribute.value();
          CAPTURE(name);
          const auto& accessor = j["accessors"][index.get<size_t>()];
          const auto& view = j["bufferViews"][accessor["bufferView"].get<size_t>()];
          const bool octahedral = quantize && compress && name == "NORMAL";
          CHECK((view.contains("extensions") ? view["extensions"]["EXT_meshopt_compression"].value("filter", "NONE")
                                             : std::string("NONE")) == (octahedral ? "OCTAHEDRAL" : "NONE"));
          if (octahedral) {
            CHECK(accessor["componentType"] == TINYGLTF_COMPONENT_TYPE_SHORT);
            CHECK(view["byteStride"] == 8);
          }
        }
    if (quantize) {
      // The mesh of the node with children moved to a new child node; the other node kept it.
      CHECK(j["nodes"].size() == referenceJson["nodes"].size() + 1);
      CHECK(!j["nodes"][2].contains("mesh"));
      CHECK(j["nodes"][1].contains("mesh"));
    }
    REQUIRE(got.primitives.size() == reference.primitives.size());
    for (size_t i = 0; i < got.primitives.size(); ++i) {
      const uvp::MeshPrimitive& a = got.primitives[i];
      const uvp::MeshPrimitive& b = reference.primitives[i];
      CAPTURE(i);
      REQUIRE(a.positions.size() == b.positions.size());
      CHECK(a.indices == b.indices);
      CHECK(a.material == b.material);
      for (size_t v = 0; v < a.positions.size(); ++v)
        CHECK(glm::length(a.positions[v] - b.positions[v]) < 2e-3f);  // 14 bits over a few units
      REQUIRE(a.normals.size() == b.normals.size());
      for (size_t v = 0; v < a.normals.size(); ++v)
        CHECK(glm::dot(glm::normalize(a.normals[v]), b.normals[v]) > 0.999f);
      REQUIRE(a.uvs.size() == b.uvs.size());
      const glm::dmat3 ta = uvTransformOf(j, a.material), tb = uvTransformOf(referenceJson, b.material);
      for (size_t v = 0; v < a.uvs.size(); ++v) {
        const glm::dvec3 ua = ta * glm::dvec3(a.uvs[v], 1.0), ub = tb * glm::dvec3(b.uvs[v], 1.0);
        CHECK(glm::length(glm::dvec2(ua) - glm::dvec2(ub)) < 1e-3);
      }
    }
  }
}

TEST_CASE("write: orderStored orders the triangles on the stored vertices even where quantization merged none") {
  const uvp::LoadedScene original = makeOriginal();
  const uvp::LoadedScene remesh = makeRemesh();
  // A 40 x 40 grid, its triangles scrambled: far apart on the position grid and with distinct
  // UVs, so no two vertices quantize to the same.
  const uint32_t n = 40;
  std::vector<glm::vec3> positions;
  std::vector<glm::vec2> uvs;
  for (uint32_t j = 0; j <= n; ++j)
    for (uint32_t i = 0; i <= n; ++i) {
      positions.push_back(glm::vec3(float(i), float(j), 0.0f));
      uvs.push_back(glm::vec2(float(i) / n, float(j) / n));
    }
  std::vector<std::array<uint32_t, 3>> triangles;
  for (uint32_t j = 0; j < n; ++j)
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      triangles.push_back({a, b, d});
      triangles.push_back({a, d, c});
    }
  uint64_t state = 42;
  for (size_t k = triangles.size() - 1; k > 0; --k) {  // Fisher-Yates with a fixed generator
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    std::swap(triangles[k], triangles[size_t(state >> 33) % (k + 1)]);
  }
  std::vector<uint32_t> indices;
  for (const auto& t : triangles) indices.insert(indices.end(), t.begin(), t.end());
  const uvp::OutputPrimitive p = makeOutput(2, 0, 0, kInstance, positions, {}, uvs, indices, -1);
  const double scrambled = uvp::detail::analyzeEfficiency(p.positions, p.indices).acmr;
  auto areaOf = [](const std::vector<glm::vec3>& v, const std::vector<uint32_t>& i) {
    double area = 0;
    for (size_t t = 0; t + 2 < i.size(); t += 3) {
      const glm::dvec3 a(v[i[t]]), b(v[i[t + 1]]), c(v[i[t + 2]]);
      area += 0.5 * glm::length(glm::cross(b - a, c - a));
    }
    return area;
  };
  auto written = [&](bool orderStored, size_t& vertexCount) {
    uvp::WriteOptions options = testOptions();
    options.quantize = true;
    options.orderStored = orderStored;
    Bytes glb;
    REQUIRE(uvp::writeSceneGlbToMemory(original, remesh, {p}, options, glb).ok());
    uvp::LoadedScene back;
    REQUIRE(uvp::loadSceneFromMemory(glb.data(), glb.size(), "", "out.glb", {}, back).ok());
    REQUIRE(back.primitives.size() == 1);
    const uvp::MeshPrimitive& m = back.primitives[0];
    vertexCount = m.positions.size();
    CHECK(m.indices.size() == indices.size());
    CHECK(areaOf(m.positions, m.indices) == doctest::Approx(areaOf(p.positions, p.indices)).epsilon(1e-3));
    return uvp::detail::analyzeEfficiency(m.positions, m.indices).acmr;
  };
  size_t kept = 0, ordered = 0;
  const double keptAcmr = written(false, kept), orderedAcmr = written(true, ordered);
  CHECK(kept == positions.size());  // nothing merged
  CHECK(ordered == positions.size());
  CHECK(keptAcmr == doctest::Approx(scrambled));  // the given order stands
  CHECK(orderedAcmr < 0.5 * scrambled);           // cache order
  MESSAGE("ACMR scrambled " << scrambled << ", written with orderStored " << orderedAcmr);
}
