// Pairing on tiny meshes with known answers, the convert pipeline on hand-built glTF files, and
// end-to-end runs of the CLI binary: exit codes, outputs read back with tinygltf, the shared
// real remesh cases.
#include <doctest/doctest.h>
#include <stb/stb_image_write.h>
#include <tiny_gltf.h>
#include <sys/wait.h>

#include <algorithm>
#include <functional>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "uvpreserve/convert.h"
#include "uvpreserve/pairing.h"
#include "uvpreserve/quality.h"
#include "deformation.h"

#include "test_util.h"

namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// Tiny meshes.

// An nx x ny grid over [x0, x0+w] x [y0, y0+h] at height z, counter-clockwise seen from +z.
uvp::MeshPrimitive grid(int nx, int ny, double x0, double y0, double w, double h, double z = 0.0,
                        const std::string& node = "", const std::string& mesh = "") {
  uvp::MeshPrimitive m;
  m.nodeName = node;
  m.meshName = mesh;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      m.positions.emplace_back(float(x0 + w * i / nx), float(y0 + h * j / ny), float(z));
      m.uvs.emplace_back(float(i) / nx, float(j) / ny);
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Hand-built glTF files.

struct TPrim {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  std::vector<glm::vec2> uv1;  // TEXCOORD_1 when not empty
  std::vector<glm::vec4> colors;  // COLOR_0 (VEC4 float) when not empty
  std::vector<glm::vec4> tangents;  // TANGENT when not empty
  std::vector<uint32_t> indices;
  int material = -1;
  std::vector<uvp::VariantMapping> variants;  // KHR_materials_variants mappings when not empty
};
struct TMesh {
  std::string name;
  std::vector<TPrim> prims;
};
struct TNode {
  TNode(std::string n = "", int m = -1, std::vector<int> c = {}) : name(std::move(n)), mesh(m), children(std::move(c)) {}
  std::string name;
  int mesh = -1;
  std::vector<int> children;
  glm::dmat4 matrix{1.0};  // used when !trs
  bool trs = false;
  glm::dvec3 t{0.0}, s{1.0};
  glm::dquat r{1, 0, 0, 0};
};
struct TScene {
  std::vector<TMesh> meshes;
  std::vector<TNode> nodes;
  std::vector<int> roots;  // empty: every node that is nobody's child
  int materials = 0;       // each gets its own small PNG base-colour texture
  bool occlusionOnSet1 = false;  // and samples it as an occlusion texture through TEXCOORD_1
  int plainMaterials = 0;  // more materials after those, a base-colour factor and no texture
  bool normalMap = false;  // the textured materials sample their texture as a normal map too
  std::vector<std::string> variantNames;  // KHR_materials_variants' root list when not empty
  // An animation moving node 0 (with a skin: bone 1); a skin on node 0 whose two joints are two bone nodes added after
  // the others (each vertex bound to bone 0 with weight 1 - x and to bone 1 with weight x, x its
  // local position); one morph target per primitive; EXT_mesh_gpu_instancing (two instances)
  // on node 0.
  bool animated = false, skinned = false, morphed = false, instanced = false;
  bool backwardsKeys = false;  // the animation's key times go back (invalid)
};

TPrim toPrim(const uvp::MeshPrimitive& m, bool withUVs, int material = -1) {
  TPrim p;
  p.positions = m.positions;
  if (withUVs) p.uvs = m.uvs;
  p.indices = m.indices;
  p.material = material;
  return p;
}

void appendPng(std::vector<unsigned char>& out, int colour) {
  unsigned char px[4 * 4 * 3];
  for (int i = 0; i < 16; ++i) {
    px[3 * i] = (unsigned char)(40 * colour + 10 * i);
    px[3 * i + 1] = (unsigned char)(200 - 30 * colour);
    px[3 * i + 2] = (unsigned char)(i * 15);
  }
  stbi_write_png_to_func(
      [](void* ctx, void* data, int size) {
        auto* v = static_cast<std::vector<unsigned char>*>(ctx);
        v->insert(v->end(), (unsigned char*)data, (unsigned char*)data + size);
      },
      &out, 4, 4, 3, px, 4 * 3);
}

void writeScene(const TScene& sc, const std::string& path) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "uvpreserve tests";
  model.buffers.emplace_back();
  auto& data = model.buffers[0].data;
  auto align = [&] { while (data.size() % 4) data.push_back(0); };
  auto view = [&](const void* bytes, size_t n, int target) {
    align();
    tinygltf::BufferView bv;
    bv.buffer = 0;
    bv.byteOffset = data.size();
    bv.byteLength = n;
    bv.target = target;
    data.insert(data.end(), (const unsigned char*)bytes, (const unsigned char*)bytes + n);
    model.bufferViews.push_back(bv);
    return int(model.bufferViews.size() - 1);
  };
  auto accessor = [&](int bv, int comp, size_t count, int type) {
    tinygltf::Accessor a;
    a.bufferView = bv;
    a.componentType = comp;
    a.count = count;
    a.type = type;
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  };
  for (int m = 0; m < sc.materials; ++m) {
    std::vector<unsigned char> png;
    appendPng(png, m);
    tinygltf::Image img;
    img.name = "tex" + std::to_string(m);
    img.mimeType = "image/png";
    img.bufferView = view(png.data(), png.size(), 0);
    model.images.push_back(img);
    tinygltf::Texture tex;
    tex.source = m;
    model.textures.push_back(tex);
    tinygltf::Material mat;
    mat.name = "material" + std::to_string(m);
    mat.pbrMetallicRoughness.baseColorTexture.index = m;
    if (sc.normalMap) mat.normalTexture.index = m;
    if (sc.occlusionOnSet1) {
      mat.occlusionTexture.index = m;
      mat.occlusionTexture.texCoord = 1;
    }
    model.materials.push_back(mat);
  }
  for (int m = 0; m < sc.plainMaterials; ++m) {
    tinygltf::Material mat;
    mat.name = "plain" + std::to_string(m);
    mat.pbrMetallicRoughness.baseColorFactor = {0.8, 0.1 * m, 0.2, 1.0};
    model.materials.push_back(mat);
  }
  for (const TMesh& tm : sc.meshes) {
    tinygltf::Mesh mesh;
    mesh.name = tm.name;
    for (const TPrim& p : tm.prims) {
      tinygltf::Primitive prim;
      prim.mode = TINYGLTF_MODE_TRIANGLES;
      prim.material = p.material;
      int pos = accessor(view(p.positions.data(), p.positions.size() * 12, TINYGLTF_TARGET_ARRAY_BUFFER),
                         TINYGLTF_COMPONENT_TYPE_FLOAT, p.positions.size(), TINYGLTF_TYPE_VEC3);
      glm::vec3 lo(1e30f), hi(-1e30f);
      for (auto& v : p.positions) { lo = glm::min(lo, v); hi = glm::max(hi, v); }
      model.accessors[pos].minValues = {lo.x, lo.y, lo.z};
      model.accessors[pos].maxValues = {hi.x, hi.y, hi.z};
      prim.attributes["POSITION"] = pos;
      // A float attribute when the primitive has one.
      auto floats = [&](const char* name, const auto& values, int type) {
        if (values.empty()) return;
        prim.attributes[name] = accessor(view(values.data(), values.size() * sizeof(values[0]), TINYGLTF_TARGET_ARRAY_BUFFER),
                                         TINYGLTF_COMPONENT_TYPE_FLOAT, values.size(), type);
      };
      floats("NORMAL", p.normals, TINYGLTF_TYPE_VEC3);
      floats("TEXCOORD_0", p.uvs, TINYGLTF_TYPE_VEC2);
      floats("TEXCOORD_1", p.uv1, TINYGLTF_TYPE_VEC2);
      floats("COLOR_0", p.colors, TINYGLTF_TYPE_VEC4);
      floats("TANGENT", p.tangents, TINYGLTF_TYPE_VEC4);
      if (!p.variants.empty()) {
        tinygltf::Value::Array mappings;
        for (const uvp::VariantMapping& v : p.variants) {
          tinygltf::Value::Array list;
          for (int k : v.variants) list.push_back(tinygltf::Value(k));
          tinygltf::Value::Object entry;
          entry["material"] = tinygltf::Value(v.material);
          entry["variants"] = tinygltf::Value(std::move(list));
          mappings.push_back(tinygltf::Value(std::move(entry)));
        }
        tinygltf::Value::Object ext;
        ext["mappings"] = tinygltf::Value(std::move(mappings));
        prim.extensions["KHR_materials_variants"] = tinygltf::Value(std::move(ext));
      }
      if (sc.skinned) {
        std::vector<unsigned char> joints(p.positions.size() * 4, 0);
        std::vector<glm::vec4> weights(p.positions.size());
        for (size_t v = 0; v < p.positions.size(); ++v) {
          joints[4 * v + 1] = 1;
          weights[v] = glm::vec4(1.0f - p.positions[v].x, p.positions[v].x, 0, 0);
        }
        prim.attributes["JOINTS_0"] = accessor(view(joints.data(), joints.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, p.positions.size(), TINYGLTF_TYPE_VEC4);
        floats("WEIGHTS_0", weights, TINYGLTF_TYPE_VEC4);
      }
      if (sc.morphed) {
        std::vector<glm::vec3> offsets(p.positions.size());
        float lo = 1e30f, hi = -1e30f;
        for (size_t v = 0; v < offsets.size(); ++v) {  // a lift of 0.01 x: linear across the surface
          offsets[v] = glm::vec3(0, 0, 0.01f * p.positions[v].x);
          lo = std::min(lo, offsets[v].z), hi = std::max(hi, offsets[v].z);
        }
        const int target = accessor(view(offsets.data(), offsets.size() * 12, TINYGLTF_TARGET_ARRAY_BUFFER),
                                    TINYGLTF_COMPONENT_TYPE_FLOAT, offsets.size(), TINYGLTF_TYPE_VEC3);
        model.accessors[size_t(target)].minValues = {0, 0, lo};
        model.accessors[size_t(target)].maxValues = {0, 0, hi};
        prim.targets.push_back({{"POSITION", target}});
      }
      prim.indices = accessor(view(p.indices.data(), p.indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, p.indices.size(), TINYGLTF_TYPE_SCALAR);
      mesh.primitives.push_back(prim);
    }
    model.meshes.push_back(mesh);
  }
  std::set<int> children;
  for (const TNode& tn : sc.nodes) {
    tinygltf::Node node;
    node.name = tn.name;
    node.mesh = tn.mesh;
    node.children = tn.children;
    children.insert(tn.children.begin(), tn.children.end());
    if (tn.trs) {
      node.translation = {tn.t.x, tn.t.y, tn.t.z};
      node.rotation = {tn.r.x, tn.r.y, tn.r.z, tn.r.w};
      node.scale = {tn.s.x, tn.s.y, tn.s.z};
    } else if (tn.matrix != glm::dmat4(1.0)) {
      const double* m = glm::value_ptr(tn.matrix);
      node.matrix.assign(m, m + 16);
    }
    model.nodes.push_back(node);
  }
  if (sc.animated && !model.nodes.empty()) {
    const float times[2] = {0, sc.backwardsKeys ? -1.0f : 1.0f};
    const glm::vec3 moves[2] = {glm::vec3(0), glm::vec3(0, 0, 1)};
    const int input = accessor(view(times, sizeof times, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_SCALAR);
    model.accessors[size_t(input)].minValues = {0};
    model.accessors[size_t(input)].maxValues = {1};
    const int output = accessor(view(moves, sizeof moves, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_VEC3);
    tinygltf::Animation animation;
    animation.name = "lift";
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = output;
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = sc.skinned ? int(model.nodes.size()) + 1 : 0;  // a skin's bone1 (added below), else node 0
    channel.target_path = "translation";
    animation.channels.push_back(channel);
    if (sc.morphed) {  // and the morph target's weight, which the output cannot carry
      const float weights[2] = {0, 1};
      tinygltf::AnimationSampler w;
      w.input = input;
      w.output = accessor(view(weights, sizeof weights, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_SCALAR);
      w.interpolation = "LINEAR";
      animation.samplers.push_back(w);
      tinygltf::AnimationChannel wc;
      wc.sampler = 1;
      wc.target_node = 0;
      wc.target_path = "weights";
      animation.channels.push_back(wc);
    }
    model.animations.push_back(animation);
  }
  int boneRoot = -1;
  if (sc.skinned && !model.nodes.empty()) {
    tinygltf::Skin skin;
    boneRoot = int(model.nodes.size());
    for (int b = 0; b < 2; ++b) {  // bone1 a child of bone0, one unit along x
      tinygltf::Node bone;
      bone.name = "bone" + std::to_string(b);
      if (b == 1) bone.translation = {1, 0, 0};
      skin.joints.push_back(int(model.nodes.size()));
      model.nodes.push_back(bone);
    }
    model.nodes[size_t(skin.joints[0])].children = {skin.joints[1]};
    // Inverse bind matrices: the inverses of the bones' translations.
    const float ibm[32] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1, 0, 0, 1};
    skin.inverseBindMatrices = accessor(view(ibm, sizeof ibm, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_MAT4);
    model.skins.push_back(skin);
    model.nodes[0].skin = 0;
  }
  if (sc.instanced && !model.nodes.empty()) {
    const glm::vec3 at[2] = {glm::vec3(0), glm::vec3(2, 0, 0)};
    const int translations = accessor(view(at, sizeof at, 0), TINYGLTF_COMPONENT_TYPE_FLOAT, 2, TINYGLTF_TYPE_VEC3);
    tinygltf::Value::Object attributes;
    attributes["TRANSLATION"] = tinygltf::Value(translations);
    tinygltf::Value::Object ext;
    ext["attributes"] = tinygltf::Value(std::move(attributes));
    model.nodes[0].extensions["EXT_mesh_gpu_instancing"] = tinygltf::Value(std::move(ext));
    model.extensionsUsed.push_back("EXT_mesh_gpu_instancing");
  }
  tinygltf::Scene scene;
  if (!sc.roots.empty()) scene.nodes = sc.roots;
  else
    for (int i = 0; i < int(sc.nodes.size()); ++i)
      if (!children.count(i)) scene.nodes.push_back(i);
  if (boneRoot >= 0) scene.nodes.push_back(boneRoot);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  if (!sc.variantNames.empty()) {
    tinygltf::Value::Array variants;
    for (const std::string& name : sc.variantNames) {
      tinygltf::Value::Object v;
      v["name"] = tinygltf::Value(name);
      variants.push_back(tinygltf::Value(std::move(v)));
    }
    tinygltf::Value::Object ext;
    ext["variants"] = tinygltf::Value(std::move(variants));
    model.extensions["KHR_materials_variants"] = tinygltf::Value(std::move(ext));
    model.extensionsUsed.push_back("KHR_materials_variants");
  }
  tinygltf::TinyGLTF gltf;
  const bool glb = fs::path(path).extension() == ".glb";
  REQUIRE(gltf.WriteGltfSceneToFile(&model, path, true, true, !glb, glb));
}

// ---------------------------------------------------------------------------------------------
// Reading outputs back with tinygltf directly.

bool keepImageBytes(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                    void*) {
  return true;  // the tests compare encoded bytes, they never need pixels
}

bool loadModel(const std::string& path, tinygltf::Model& model, std::string& err) {
  tinygltf::TinyGLTF gltf;
  gltf.SetImageLoader(keepImageBytes, nullptr);
  std::string warn;
  if (fs::path(path).extension() == ".glb") return gltf.LoadBinaryFromFile(&model, &err, &warn, path);
  return gltf.LoadASCIIFromFile(&model, &err, &warn, path);
}

// Any accessor as doubles (float, or integer types, normalized or not), `comps` per element.
std::vector<double> readAccessor(const tinygltf::Model& m, int index, int& comps) {
  std::vector<double> out;
  const tinygltf::Accessor& a = m.accessors.at(index);
  comps = tinygltf::GetNumComponentsInType(a.type);
  if (a.bufferView < 0) return std::vector<double>(a.count * comps, 0.0);
  const tinygltf::BufferView& bv = m.bufferViews.at(a.bufferView);
  const auto& buf = m.buffers.at(bv.buffer).data;
  const int csize = tinygltf::GetComponentSizeInBytes(a.componentType);
  const size_t stride = bv.byteStride ? bv.byteStride : size_t(csize * comps);
  const unsigned char* base = buf.data() + bv.byteOffset + a.byteOffset;
  for (size_t i = 0; i < a.count; ++i)
    for (int c = 0; c < comps; ++c) {
      const unsigned char* p = base + i * stride + c * csize;
      double v = 0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; memcpy(&f, p, 4); v = f; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = *p; if (a.normalized) v /= 255.0; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: v = *(const int8_t*)p; if (a.normalized) v = std::max(v / 127.0, -1.0); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t s; memcpy(&s, p, 2); v = s; if (a.normalized) v /= 65535.0; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t s; memcpy(&s, p, 2); v = s; if (a.normalized) v = std::max(v / 32767.0, -1.0); break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t s; memcpy(&s, p, 4); v = s; break; }
        default: break;
      }
      out.push_back(v);
    }
  return out;
}

glm::dmat4 localMatrix(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3) t = glm::translate(glm::dmat4(1.0), glm::make_vec3(n.translation.data()));
  if (n.rotation.size() == 4)
    r = glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3) s = glm::scale(glm::dmat4(1.0), glm::make_vec3(n.scale.data()));
  return t * r * s;
}

// A primitive instance of the output, in world space.
struct WorldPrim {
  int node = -1, material = -1;
  std::string nodeName;
  std::vector<glm::dvec3> positions;
  std::vector<glm::dvec2> uvs;  // empty when the primitive has no TEXCOORD_0
  std::vector<uint32_t> indices;
  size_t uvCount = 0;
};

std::vector<WorldPrim> worldPrims(const tinygltf::Model& m) {
  std::vector<WorldPrim> out;
  std::vector<std::pair<int, glm::dmat4>> stack;
  const int sceneIndex = m.defaultScene >= 0 ? m.defaultScene : 0;
  if (m.scenes.empty()) return out;
  for (int n : m.scenes[sceneIndex].nodes) stack.emplace_back(n, glm::dmat4(1.0));
  while (!stack.empty()) {
    auto [ni, parent] = stack.back();
    stack.pop_back();
    const tinygltf::Node& node = m.nodes.at(ni);
    const glm::dmat4 world = parent * localMatrix(node);
    for (int c : node.children) stack.emplace_back(c, world);
    if (node.mesh < 0) continue;
    for (const tinygltf::Primitive& p : m.meshes.at(node.mesh).primitives) {
      WorldPrim w;
      w.node = ni;
      w.nodeName = node.name;
      w.material = p.material;
      int comps = 0;
      std::vector<double> pos = readAccessor(m, p.attributes.at("POSITION"), comps);
      for (size_t i = 0; i + 2 < pos.size(); i += 3)
        w.positions.push_back(glm::dvec3(world * glm::dvec4(pos[i], pos[i + 1], pos[i + 2], 1.0)));
      auto uv = p.attributes.find("TEXCOORD_0");
      if (uv != p.attributes.end()) {
        std::vector<double> t = readAccessor(m, uv->second, comps);
        for (size_t i = 0; i + 1 < t.size(); i += 2) w.uvs.emplace_back(t[i], t[i + 1]);
        w.uvCount = m.accessors[uv->second].count;
      }
      if (p.indices >= 0) {
        std::vector<double> idx = readAccessor(m, p.indices, comps);
        for (double d : idx) w.indices.push_back(uint32_t(d));
      } else {
        for (uint32_t i = 0; i < w.positions.size(); ++i) w.indices.push_back(i);
      }
      out.push_back(std::move(w));
    }
  }
  return out;
}

std::vector<unsigned char> imageBytes(const tinygltf::Model& m, const tinygltf::Image& img) {
  if (img.bufferView < 0) return {};
  const auto& bv = m.bufferViews.at(img.bufferView);
  const auto& buf = m.buffers.at(bv.buffer).data;
  return std::vector<unsigned char>(buf.begin() + bv.byteOffset, buf.begin() + bv.byteOffset + bv.byteLength);
}

// The primitives of a written output in world space (the load must succeed).
std::vector<WorldPrim> loadWorldPrims(const fs::path& file) {
  tinygltf::Model model;
  std::string err;
  REQUIRE_MESSAGE(loadModel(file.string(), model, err), err);
  return worldPrims(model);
}

// ---------------------------------------------------------------------------------------------
// Running the CLI.

struct CliRun {
  int exitCode = -1;
  std::string stderrText;
  std::string setting;  // convertEachWayAndValidate's option: "", "-noq", "-c" or "--draco"
};

// A fresh directory under the build directory (next to the CLI binary).
fs::path tempDir(const std::string& name) {
  fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

CliRun runCli(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = uvp_test::shellQuote(UVP_CLI) + " " + args + " 2>" + uvp_test::shellQuote(err.string()) + " >/dev/null";
  const int rc = std::system(cmd.c_str());
  CliRun run;
  run.exitCode = (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
  std::ifstream in(err);
  run.stderrText.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  fs::remove(err);
  return run;
}

// The usual run inside one folder: dir/scene dir/remesh.glb -o dir/out plus extra arguments.
// convertScenes on dir/scene.glb and dir/remesh.glb with the default options; it must succeed.
uvp::ConvertResult convertPair(const fs::path& dir) {
  uvp::ConvertResult result;
  const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  return result;
}

CliRun convertInDir(const fs::path& dir, const std::string& extra, const std::string& scene = "scene.glb",
                    const std::string& out = "out.glb") {
  std::string args = uvp_test::shellQuote((dir / scene).string()) + " " + uvp_test::shellQuote((dir / "remesh.glb").string()) +
                     " -o " + uvp_test::shellQuote((dir / out).string());
  if (!extra.empty()) args += " " + extra;
  return runCli(args, dir);
}

size_t countLines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// Runs `validate` (tools/validate.js and the files) with its log in `dir`: every one of the
// `files` files must come out with 0 errors and 0 warnings.
void checkValidatorClean(const std::string& validate, const fs::path& dir, size_t files) {
  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  if (!fs::exists(tools / "node_modules" / "gltf-validator" / "package.json")) {
    FAIL("the glTF validator is not installed: run `npm ci --prefix tools`");
    return;
  }
  const fs::path log = dir / "validator.txt";
  const int rc = std::system((validate + " >" + uvp_test::shellQuote(log.string()) + " 2>&1").c_str());
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  INFO(text);
  CHECK(rc == 0);
  CHECK(countLines(text) >= files);
  size_t clean = 0;
  for (size_t at = text.find(": 0 errors, 0 warnings"); at != std::string::npos; at = text.find(": 0 errors, 0 warnings", at + 1))
    ++clean;
  CHECK(clean == files);
}

// The CLI run on dir/scene.glb and dir/remesh.glb with the default settings, -noq and -c
// (dir/out.glb, outnoq.glb, outc.glb): each must succeed, is read back with our loader and
// handed to `check`, and all three must pass the validator with 0 errors and 0 warnings.
void convertEachWayAndValidate(const fs::path& dir,
                               const std::function<void(const CliRun&, const uvp::LoadedScene&)>& check,
                               const std::string& scene = "scene.glb") {
  std::string validate = "node " + uvp_test::shellQuote((fs::path(UVP_SOURCE_DIR) / "tools" / "validate.js").string());
  for (const char* setting : {"", "-noq", "-c", "--draco"}) {
    CAPTURE(setting);
    const std::string name = std::string("out") + (*setting ? setting + 1 : "") + ".glb";
    CliRun run = convertInDir(dir, setting, scene, name);
    run.setting = setting;
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    validate += " " + uvp_test::shellQuote((dir / name).string());
    uvp::LoadedScene back;
    REQUIRE(uvp::loadScene((dir / name).string(), {}, back).ok());
    check(run, back);
  }
  checkValidatorClean(validate, dir, 4);
}

std::vector<std::string> filesIn(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<fs::path> sharedCases() {
  std::vector<fs::path> out;
  const fs::path root = fs::path(UVP_SHARED_DIR) / "cases";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && fs::exists(e.path() / "scene.glb") && fs::exists(e.path() / "remesh.glb"))
      out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Analytic UV of the test planes: a linear map of the original's local (x, y).
glm::dvec2 planeUV(const glm::dvec3& local) { return {0.1 + 0.8 * local.x, 0.2 + 0.5 * local.y}; }

uvp::MeshPrimitive uvPlane(int nx, int ny, double x0, double y0, double w, double h) {
  uvp::MeshPrimitive m = grid(nx, ny, x0, y0, w, h);
  for (size_t i = 0; i < m.positions.size(); ++i) m.uvs[i] = glm::vec2(planeUV(glm::dvec3(m.positions[i])));
  return m;
}


// The texel-error summaries of two pools of samples are the same figures.
void checkSameQuality(const uvp::TexelErrorStats& a, const uvp::TexelErrorStats& b) {
  CHECK(a.samples == b.samples);
  CHECK(a.median == b.median);
  CHECK(a.p90 == b.p90);
  CHECK(a.p99 == b.p99);
  CHECK(a.max == b.max);
  CHECK(a.shareOver1 == b.shareOver1);
  CHECK(a.shareOver10 == b.shareOver10);
}

// Every remesh primitive i paired by `rule` with exactly the originals expected[i].
void checkPairs(const std::vector<uvp::Pairing>& pairs, uvp::PairingRule rule,
                const std::vector<std::vector<size_t>>& expected) {
  REQUIRE(pairs.size() == expected.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    CAPTURE(i);
    CHECK(pairs[i].rule == rule);
    CHECK(pairs[i].originals == expected[i]);
  }
}

// A summary of several output primitives' samples pooled, from the per-output errors.
uvp::TexelErrorStats pooledQuality(const std::vector<std::vector<double>>& errors) {
  std::vector<double> all;
  for (const auto& e : errors) all.insert(all.end(), e.begin(), e.end());
  return uvp::summarizeTexelErrors(all);
}
}  // namespace

// =============================================================================================
// Pairing.

TEST_CASE("pairing: by node name then by mesh name") {
  std::vector<uvp::MeshPrimitive> originals = {grid(4, 4, 0, 0, 1, 1, 0, "a", "ma"),
                                               grid(4, 4, 5, 0, 1, 1, 0, "b", "mb")};
  // Lies over "a" but carries "b"'s node name: the name wins.
  std::vector<uvp::MeshPrimitive> remeshed = {grid(3, 3, 0, 0, 1, 1, 0, "b", "other"),
                                              grid(3, 3, 5, 0, 1, 1, 0, "x", "ma")};
  auto pairs = uvp::pairPrimitives(originals, remeshed, {});
  checkPairs(pairs, uvp::PairingRule::ByName, {{1}, {0}});
  CHECK(std::string(uvp::pairingRuleName(uvp::PairingRule::ByName)) == "name");
}

TEST_CASE("pairing: explicit pairs cover every primitive of the named original mesh") {
  std::vector<uvp::MeshPrimitive> originals = {grid(4, 4, 0, 0, 1, 1, 0, "n0", "body"),
                                               grid(4, 4, 1, 0, 1, 1, 0, "n0", "body"),
                                               grid(4, 4, 5, 0, 1, 1, 0, "n1", "wheel")};
  std::vector<uvp::MeshPrimitive> remeshed = {grid(3, 3, 0, 0, 2, 1, 0, "remesh", "src.001")};
  uvp::PairingOptions opt;
  opt.explicitPairs = {{"src.001", "body"}};
  auto pairs = uvp::pairPrimitives(originals, remeshed, opt);
  REQUIRE(pairs.size() == 1);
  CHECK(pairs[0].rule == uvp::PairingRule::Explicit);
  CHECK(pairs[0].originals == std::vector<size_t>{0, 1});
  // Explicit beats a matching name.
  remeshed[0].nodeName = "n1";
  opt.explicitPairs = {{"n1", "wheel"}, {"remesh", "body"}};
  pairs = uvp::pairPrimitives(originals, remeshed, opt);
  CHECK(pairs[0].rule == uvp::PairingRule::Explicit);
  CHECK(pairs[0].originals == std::vector<size_t>{2});
}

TEST_CASE("pairing: by order when counts match and the pair is plausible or else by geometry") {
  std::vector<uvp::MeshPrimitive> originals = {grid(4, 4, 0, 0, 1, 1), grid(4, 4, 5, 0, 1, 1)};
  std::vector<uvp::MeshPrimitive> remeshed = {grid(3, 5, 0, 0, 1, 1), grid(5, 3, 5, 0, 1, 1)};
  auto pairs = uvp::pairPrimitives(originals, remeshed, {});
  checkPairs(pairs, uvp::PairingRule::ByOrder, {{0}, {1}});
  CHECK(pairs[0].meanDistance == doctest::Approx(0.0).epsilon(1e-6));

  // The remesher reordered its output: order is implausible, geometry finds the right ones.
  std::swap(remeshed[0], remeshed[1]);
  pairs = uvp::pairPrimitives(originals, remeshed, {});
  CHECK(pairs[0].rule == uvp::PairingRule::ByGeometry);
  CHECK(pairs[0].originals == std::vector<size_t>{1});
  CHECK(pairs[1].rule == uvp::PairingRule::ByGeometry);
  CHECK(pairs[1].originals == std::vector<size_t>{0});
  // The originals' indices built on more threads give the same pairs and distances.
  for (int threads : {0, 2, 3}) {
    CAPTURE(threads);
    uvp::PairingOptions opt;
    opt.threads = threads;
    const auto again = uvp::pairPrimitives(originals, remeshed, opt);
    REQUIRE(again.size() == pairs.size());
    for (size_t i = 0; i < pairs.size(); ++i) {
      CHECK(again[i].rule == pairs[i].rule);
      CHECK(again[i].originals == pairs[i].originals);
      CHECK(again[i].meanDistance == pairs[i].meanDistance);
    }
  }
}

TEST_CASE("pairing: order is not taken for a remesh that lies on another original (two sheets the remesher swapped)") {
  // An upper and its lining 0.02 apart (2% of the size): the remesh holds them the other way
  // round. Each is near enough to the other's original for the order rule's distance test,
  // which paired each with the wrong sheet (every sample 128 texels off on such a pair).
  std::vector<uvp::MeshPrimitive> originals = {grid(8, 8, 0, 0, 1, 1, 0.0, "Upper", "upper"),
                                               grid(8, 8, 0, 0, 1, 1, 0.02, "Lining", "lining")};
  std::vector<uvp::MeshPrimitive> swapped = {grid(11, 9, 0, 0, 1, 1, 0.02, "src.001", "src.001"),
                                             grid(11, 9, 0, 0, 1, 1, 0.0, "src.000", "src.000")};
  auto pairs = uvp::pairPrimitives(originals, swapped, {});
  checkPairs(pairs, uvp::PairingRule::ByGeometry, {{1}, {0}});
  // In their order, order pairs them.
  std::swap(swapped[0], swapped[1]);
  pairs = uvp::pairPrimitives(originals, swapped, {});
  CHECK(pairs[0].rule == uvp::PairingRule::ByOrder);
  CHECK(pairs[0].originals == std::vector<size_t>{0});
  CHECK(pairs[1].rule == uvp::PairingRule::ByOrder);
  CHECK(pairs[1].originals == std::vector<size_t>{1});
  // Two coincident originals (a second copy of one sheet): neither lies clearly closer, and
  // order stands.
  originals[1] = grid(4, 4, 0, 0, 1, 1, 0.0, "UpperCopy", "upper_copy");
  swapped[1] = grid(11, 9, 0, 0, 1, 1, 0.0, "src.001", "src.001");
  pairs = uvp::pairPrimitives(originals, swapped, {});
  CHECK(pairs[0].rule == uvp::PairingRule::ByOrder);
  CHECK(pairs[1].rule == uvp::PairingRule::ByOrder);
  CHECK(pairs[1].originals == std::vector<size_t>{1});
}

TEST_CASE("pairing: by geometry a merged remesh over two originals pairs with both") {
  // Two halves of a plane with different materials; the remesher merged them (different names,
  // as Blender's "remesh"/"src.NNN" never match "<MS3DRoot>"/"Mesh_0").
  std::vector<uvp::MeshPrimitive> originals = {grid(4, 8, 0, 0, 0.5, 1, 0, "<MS3DRoot>", "Mesh_0"),
                                               grid(4, 8, 0.5, 0, 0.5, 1, 0, "<MS3DRoot>", "Mesh_0")};
  originals[0].material = 0;
  originals[1].material = 1;
  originals[0].nodeName = originals[1].nodeName = "<IQMRoot>";
  std::vector<uvp::MeshPrimitive> remeshed = {grid(7, 9, 0, 0, 1, 1, 0.001, "remesh", "src.008")};
  auto pairs = uvp::pairPrimitives(originals, remeshed, {});
  REQUIRE(pairs.size() == 1);
  CHECK(pairs[0].rule == uvp::PairingRule::ByGeometry);
  CHECK(pairs[0].originals == std::vector<size_t>{0, 1});
  CHECK(pairs[0].meanDistance == doctest::Approx(0.001).epsilon(1e-3));

  // A remesh over only one half pairs with that half only.
  remeshed = {grid(3, 9, 0.55, 0, 0.45, 1, 0, "remesh", "src.009"), grid(3, 3, 7, 7, 1, 1)};
  pairs = uvp::pairPrimitives(originals, remeshed, {});
  CHECK(pairs[0].rule == uvp::PairingRule::ByGeometry);
  CHECK(pairs[0].originals == std::vector<size_t>{1});
}

// One primitive holding all of `parts` (a remesher's merged output).
uvp::MeshPrimitive mergedPrimitive(const std::vector<uvp::MeshPrimitive>& parts, const std::string& node,
                                   const std::string& mesh) {
  uvp::MeshPrimitive m;
  m.nodeName = node;
  m.meshName = mesh;
  for (const auto& part : parts) {
    const uint32_t base = uint32_t(m.positions.size());
    m.positions.insert(m.positions.end(), part.positions.begin(), part.positions.end());
    for (uint32_t i : part.indices) m.indices.push_back(base + i);
  }
  return m;
}

TEST_CASE("pairing: originals no rule paired join the remesh primitive that lies on them") {
  // 60 separate parts, 0.8 wide, 1 apart: each holds under 2% of a merged remesh, so the
  // geometry rule's vote alone keeps one of them (before: originals.size() == 1), and a remesh
  // joined under part 0's name paired with part 0 alone.
  std::vector<uvp::MeshPrimitive> originals, remeshParts;
  for (int k = 0; k < 60; ++k) {
    const double x = (k % 10) * 1.0, y = (k / 10) * 1.0;
    originals.push_back(grid(2, 2, x, y, 0.8, 0.8, 0, "Part" + std::to_string(k), "part" + std::to_string(k)));
    remeshParts.push_back(grid(5, 4, x, y, 0.8, 0.8, 0.002));
  }
  std::vector<size_t> all(60);
  for (size_t k = 0; k < 60; ++k) all[k] = k;
  SUBCASE("merged, renamed: geometry, then the others joined") {
    const auto pairs = uvp::pairPrimitives(originals, {mergedPrimitive(remeshParts, "remesh", "src.001")}, {});
    REQUIRE(pairs.size() == 1);
    CHECK(pairs[0].rule == uvp::PairingRule::ByGeometry);
    CHECK(pairs[0].originals == all);
    CHECK(pairs[0].joined == 59);
    CHECK(pairs[0].meanDistance == doctest::Approx(0.002).epsilon(1e-3));
  }
  SUBCASE("joined under one part's name (Blender's Ctrl+J keeps the active object's)") {
    const auto pairs = uvp::pairPrimitives(originals, {mergedPrimitive(remeshParts, "Part7", "part7")}, {});
    REQUIRE(pairs.size() == 1);
    CHECK(pairs[0].rule == uvp::PairingRule::ByName);
    CHECK(pairs[0].originals == all);
    CHECK(pairs[0].joined == 59);
  }
  SUBCASE("a remesh of some parts joins those, not the others") {
    const std::vector<uvp::MeshPrimitive> first(remeshParts.begin(), remeshParts.begin() + 25);
    const auto pairs = uvp::pairPrimitives(originals, {mergedPrimitive(first, "Part0", "part0")}, {});
    REQUIRE(pairs.size() == 1);
    CHECK(pairs[0].originals == std::vector<size_t>(all.begin(), all.begin() + 25));
    CHECK(pairs[0].joined == 24);
  }
  SUBCASE("explicit pairs stay as given") {
    uvp::PairingOptions opt;
    opt.explicitPairs = {{"remesh", "Part3"}};
    const auto pairs = uvp::pairPrimitives(originals, {mergedPrimitive(remeshParts, "remesh", "src.001")}, opt);
    CHECK(pairs[0].rule == uvp::PairingRule::Explicit);
    CHECK(pairs[0].originals == std::vector<size_t>{3});
    CHECK(pairs[0].joined == 0);
  }
  SUBCASE("an original paired with another remesh primitive is not joined") {
    // Each part remeshed on its own, in another order and with other names: geometry pairs
    // each with its part, and nothing is left to join.
    std::vector<uvp::MeshPrimitive> separate;
    for (int k = 59; k >= 0; --k) separate.push_back(remeshParts[size_t(k)]);
    const auto pairs = uvp::pairPrimitives(originals, separate, {});
    REQUIRE(pairs.size() == 60);
    for (size_t r = 0; r < 60; ++r) {
      CHECK(pairs[r].originals == std::vector<size_t>{59 - r});
      CHECK(pairs[r].joined == 0);
    }
  }
}

TEST_CASE("pairing: an unpaired original beside the remesh is not joined, one the remesh lies on is") {
  // A plate and a small patch lying 0.01 above it (a label, an unremeshed part); the remesh
  // keeps the plate's name.
  std::vector<uvp::MeshPrimitive> originals = {grid(8, 8, 0, 0, 1, 1, 0, "Plate", "plate"),
                                               grid(2, 2, 0.4, 0.4, 0.2, 0.2, 0.01, "Label", "label"),
                                               // a coincident copy of the plate (a second LOD)
                                               grid(4, 4, 0, 0, 1, 1, 0, "PlateLOD1", "plate_lod1")};
  // The remesh lies on the plate only: under the patch it is 0.01 away from it, on the plate.
  uvp::MeshPrimitive flat = grid(10, 10, 0, 0, 1, 1, 0, "Plate", "plate");
  auto pairs = uvp::pairPrimitives(originals, {flat}, {});
  REQUIRE(pairs.size() == 1);
  CHECK(pairs[0].rule == uvp::PairingRule::ByName);
  CHECK(pairs[0].originals == std::vector<size_t>{0});
  CHECK(pairs[0].joined == 0);
  // A remesh that took the patch in (its vertices there on the patch, 0.01 over the plate)
  // joins it; the coincident copy, as close as the plate everywhere, never.
  uvp::MeshPrimitive bump = flat;
  for (auto& p : bump.positions)
    if (p.x >= 0.4f && p.x <= 0.6f && p.y >= 0.4f && p.y <= 0.6f) p.z = 0.01f;
  pairs = uvp::pairPrimitives(originals, {bump}, {});
  CHECK(pairs[0].originals == std::vector<size_t>{0, 1});
  CHECK(pairs[0].joined == 1);
  // A part as small as a button (0.02 square: 25 of a dense remesh's 40,401 vertices, which 256
  // samples would miss) is joined too.
  originals[1] = grid(1, 1, 0.4, 0.4, 0.02, 0.02, 0.01, "Button", "button");
  uvp::MeshPrimitive dense = grid(200, 200, 0, 0, 1, 1, 0, "Plate", "plate");
  size_t onButton = 0;
  for (auto& p : dense.positions)
    if (p.x >= 0.4f && p.x <= 0.42f && p.y >= 0.4f && p.y <= 0.42f) p.z = 0.01f, ++onButton;
  CHECK(onButton == 25);
  pairs = uvp::pairPrimitives(originals, {dense}, {});
  CHECK(pairs[0].originals == std::vector<size_t>{0, 1});
  CHECK(pairs[0].joined == 1);
}

TEST_CASE("pairing: a remesh far from every original is unmatched") {
  std::vector<uvp::MeshPrimitive> originals = {grid(4, 4, 0, 0, 1, 1, 0, "a", "m")};
  std::vector<uvp::MeshPrimitive> remeshed = {grid(4, 4, 0, 0, 1, 1, 0, "near", ""),
                                              grid(4, 4, 0, 0, 1, 1, 3.0, "far", "")};
  auto pairs = uvp::pairPrimitives(originals, remeshed, {});
  REQUIRE(pairs.size() == 2);
  CHECK(pairs[0].rule == uvp::PairingRule::ByGeometry);
  CHECK(pairs[0].originals == std::vector<size_t>{0});
  CHECK(pairs[1].rule == uvp::PairingRule::None);
  CHECK(pairs[1].originals.empty());
  CHECK(std::string(uvp::pairingRuleName(uvp::PairingRule::None)) == "none");

  // Same counts but implausible by order: falls to geometry, which finds nothing either.
  pairs = uvp::pairPrimitives(originals, {remeshed[1]}, {});
  CHECK(pairs[0].rule == uvp::PairingRule::None);
  CHECK(pairs[0].originals.empty());
}

TEST_CASE("pairing: deterministic and sampling is bounded") {
  std::vector<uvp::MeshPrimitive> originals = {grid(10, 10, 0, 0, 1, 1), grid(10, 10, 1, 0, 1, 1),
                                               grid(10, 10, 2, 0, 1, 1)};
  std::vector<uvp::MeshPrimitive> remeshed = {grid(40, 13, 0, 0, 3, 1, 0.01)};
  uvp::PairingOptions opt;
  opt.geometrySamples = 16;
  auto a = uvp::pairPrimitives(originals, remeshed, opt);
  auto b = uvp::pairPrimitives(originals, remeshed, opt);
  REQUIRE(a.size() == 1);
  CHECK(a[0].originals == b[0].originals);
  CHECK(a[0].originals == std::vector<size_t>{0, 1, 2});
  CHECK(a[0].meanDistance == b[0].meanDistance);
}

// =============================================================================================
// Convert on hand-built files.

// scene.glb: one textured uvPlane(n, n) of [0, 1]^2 under node `originalNode`; remesh.glb: a
// grid(gx, gy) over the same square, mesh `remeshMesh` under node `remeshNode`.
void writePlaneAndGrid(const fs::path& dir, int n, int gx, int gy, const std::string& originalNode,
                       const std::string& remeshMesh, const std::string& remeshNode) {
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(n, n, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{originalNode, 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{remeshMesh, {toPrim(grid(gx, gy, 0, 0, 1, 1), false)}}};
  rem.nodes = {{remeshNode, 0}};
  writeScene(rem, (dir / "remesh.glb").string());
}

// The scenes in a convert's result are the files as loaded: the arrays lent to the transfer
// (the remesh primitive's, and a single paired original's) came back.
void checkScenesAsLoaded(const uvp::ConvertResult& result, const fs::path& dir) {
  for (const auto& entry : {std::make_pair("scene.glb", &result.original), std::make_pair("remesh.glb", &result.remesh)}) {
    const auto& file = entry.first;  // (not a structured binding: CAPTURE's lambda cannot take one)
    const auto& scene = entry.second;
    CAPTURE(file);
    uvp::LoadedScene again;
    REQUIRE(uvp::loadScene((dir / file).string(), {}, again).ok());
    REQUIRE(scene->primitives.size() == again.primitives.size());
    for (size_t i = 0; i < again.primitives.size(); ++i) {
      CHECK(!scene->primitives[i].positions.empty());
      CHECK(scene->primitives[i].positions == again.primitives[i].positions);
      CHECK(scene->primitives[i].indices == again.primitives[i].indices);
      CHECK(scene->primitives[i].normals == again.primitives[i].normals);
      CHECK(scene->primitives[i].uvs == again.primitives[i].uvs);
    }
  }
}

TEST_CASE("convert: a merged remesh over two materials is split per material with exact UVs") {
  const fs::path dir = tempDir("convert-two-materials");
  TScene orig;
  orig.materials = 2;
  // The first primitive has a second UV set too; the merged surface gives the other one's
  // vertices (0, 0) in that set.
  auto secondUV = [](const glm::dvec3& p) { return glm::dvec2(0.9 - 0.6 * p.x, 0.05 + 0.9 * p.y); };
  TPrim left = toPrim(uvPlane(4, 8, 0, 0, 0.5, 1), true, 0);
  for (const glm::vec3& p : left.positions) left.uv1.push_back(glm::vec2(secondUV(glm::dvec3(p))));
  orig.meshes = {{"Mesh_0", {left, toPrim(uvPlane(4, 8, 0.5, 0, 0.5, 1), true, 1)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  // x = 0.5 is not a grid line: the default seam cutting splits the triangles across it.
  rem.meshes = {{"src.008", {toPrim(grid(11, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result;
  uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  checkScenesAsLoaded(result, dir);
  REQUIRE(result.report.primitives.size() == 1);
  CHECK(result.report.primitives[0].rule == uvp::PairingRule::ByGeometry);
  CHECK(result.report.primitives[0].originals.size() == 2);
  CHECK(result.report.primitives[0].outputPrimitives == 2);
  REQUIRE(result.primitives.size() == 2);
  std::set<int> materials;
  for (const auto& p : result.primitives) {
    materials.insert(p.material);
    CHECK(p.uvs.size() == p.positions.size());
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]], c = p.positions[p.indices[t + 2]];
      if (glm::length(glm::cross(b - a, c - a)) < 1e-9) continue;  // slivers have no side
      const double cx = (a.x + b.x + c.x) / 3;
      CHECK((cx < 0.5) == (p.material == 0));
    }
    std::vector<bool> used(p.positions.size(), false);
    for (uint32_t i : p.indices) used.at(i) = true;
    CHECK(std::count(used.begin(), used.end(), false) == 0);  // compacted
    for (size_t i = 0; i < p.positions.size(); ++i) {
      glm::dvec2 want = planeUV(glm::dvec3(p.positions[i]));
      CHECK(std::abs(p.uvs[i].x - want.x) < 1e-4);
      CHECK(std::abs(p.uvs[i].y - want.y) < 1e-4);
    }
    REQUIRE(p.uvSets.size() == 1);
    REQUIRE(p.uvSets[0].size() == p.positions.size());
    for (size_t i = 0; i < p.positions.size(); ++i) {
      // Each vertex on its own material's faces: material 1's have no second set.
      const glm::dvec2 want = p.material == 0 ? secondUV(glm::dvec3(p.positions[i])) : glm::dvec2(0.0);
      CHECK(std::abs(p.uvSets[0][i].x - want.x) < 1e-5);
      CHECK(std::abs(p.uvSets[0][i].y - want.y) < 1e-5);
    }
  }
  CHECK(materials == std::set<int>{0, 1});
  // Two output primitives of one remesh primitive: it and the whole output pool both.
  REQUIRE(result.sampleErrors.size() == 2);
  REQUIRE(result.report.primitives[0].outputs.size() == 2);
  for (size_t k = 0; k < 2; ++k)
    checkSameQuality(result.report.primitives[0].outputs[k].quality, uvp::summarizeTexelErrors(result.sampleErrors[k]));
  checkSameQuality(result.report.primitives[0].quality, pooledQuality(result.sampleErrors));
  checkSameQuality(result.report.quality, pooledQuality(result.sampleErrors));
  CHECK(result.report.quality.samples ==
        result.report.primitives[0].outputs[0].quality.samples + result.report.primitives[0].outputs[1].quality.samples);
  CHECK(result.report.inputVertices == 12 * 8);
  CHECK(result.report.outputPrimitives == 2);
  CHECK(result.report.times.total >= result.report.times.load);

  // Same through the CLI, read back with tinygltf: two primitives, two materials, images kept.
  CliRun run = convertInDir(dir, "-v");
  REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
  CHECK(run.stderrText.find("(geometry)") != std::string::npos);
  CHECK(run.stderrText.find("1 -> 2 primitives") != std::string::npos);
  tinygltf::Model out, in;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), out, err), err);
  REQUIRE(loadModel((dir / "scene.glb").string(), in, err));
  auto prims = worldPrims(out);
  REQUIRE(prims.size() == 2);
  std::set<int> outMaterials;
  for (const auto& p : prims) {
    REQUIRE(p.material >= 0);
    REQUIRE(p.material < int(out.materials.size()));
    outMaterials.insert(p.material);
    CHECK(p.uvs.size() == p.positions.size());
  }
  CHECK(outMaterials.size() == 2);
  REQUIRE(out.images.size() == in.images.size());
  for (size_t i = 0; i < in.images.size(); ++i) CHECK(imageBytes(out, out.images[i]) == imageBytes(in, in.images[i]));
}

TEST_CASE("convert: the original's TEXCOORD_1 and COLOR_0 are carried to the output, which stays valid") {
  // A material that samples its occlusion texture through TEXCOORD_1 (a lightmap layout): an
  // output without that set would be invalid glTF (MESH_PRIMITIVE_TOO_FEW_TEXCOORDS).
  const fs::path dir = tempDir("convert-uv1");
  auto secondUV = [](const glm::dvec3& p) { return glm::dvec2(0.3 + 0.5 * p.y, 0.1 + 0.7 * p.x); };
  TScene orig;
  orig.materials = 1;
  orig.occlusionOnSet1 = true;
  TPrim plane = toPrim(uvPlane(6, 6, 0, 0, 1, 1), true, 0);
  auto colour = [](const glm::dvec3& p) { return glm::dvec4(0.2 + 0.6 * p.x, 0.3 + 0.4 * p.y, 0.5, 0.25 + 0.5 * p.x); };
  for (const glm::vec3& p : plane.positions) {
    plane.uv1.push_back(glm::vec2(secondUV(glm::dvec3(p))));
    plane.colors.push_back(glm::vec4(colour(glm::dvec3(p))));
  }
  orig.meshes = {{"Mesh_0", {plane}}};
  orig.nodes = {{"part", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"part_remesh", {toPrim(grid(9, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"part_remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result;
  const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  checkScenesAsLoaded(result, dir);
  REQUIRE(result.original.primitives.size() == 1);
  REQUIRE(result.original.primitives[0].uvSets.size() == 1);  // lent to the transfer and given back
  CHECK(result.original.primitives[0].uvSets[0] == plane.uv1);
  REQUIRE(result.primitives.size() == 1);
  const uvp::OutputPrimitive& out = result.primitives[0];
  REQUIRE(out.uvSets.size() == 1);
  REQUIRE(out.uvSets[0].size() == out.positions.size());
  REQUIRE(out.colors.size() == out.positions.size());
  CHECK(out.colorAlpha);
  for (size_t v = 0; v < out.positions.size(); ++v) {
    const glm::dvec2 want = secondUV(glm::dvec3(out.positions[v]));
    CHECK(std::abs(out.uvSets[0][v].x - want.x) < 1e-5);
    CHECK(std::abs(out.uvSets[0][v].y - want.y) < 1e-5);
    const glm::dvec4 c = colour(glm::dvec3(out.positions[v]));
    for (int k = 0; k < 4; ++k) CHECK(std::abs(out.colors[v][k] - c[k]) < 1e-5);
  }

  // Through the CLI, default, -noq and -c: TEXCOORD_1 is in the file, with the right values
  // (read back with tinygltf where it can; -c is EXT_meshopt_compression, read by our loader).
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) {
    REQUIRE(back.primitives.size() == 1);
    const uvp::MeshPrimitive& b = back.primitives[0];
    REQUIRE(b.uvSets.size() == 1);
    REQUIRE(b.uvSets[0].size() == b.positions.size());
    REQUIRE(b.colors.size() == b.positions.size());
    CHECK(b.colorAlpha);
    for (size_t v = 0; v < b.positions.size(); ++v) {
      const glm::dvec2 want = secondUV(glm::dvec3(b.positions[v]));
      CHECK(std::abs(b.uvSets[0][v].x - want.x) < 1e-3);  // positions quantized by default
      CHECK(std::abs(b.uvSets[0][v].y - want.y) < 1e-3);
      const glm::dvec4 c = colour(glm::dvec3(b.positions[v]));
      for (int k = 0; k < 4; ++k) CHECK(std::abs(b.colors[v][k] - c[k]) < 1e-3);
    }
  });
  // The carried attributes are computed in parallel: the bytes do not depend on the thread count.
  for (const char* threads : {"--threads 1", "--threads 2"}) {
    CliRun run = convertInDir(dir, threads, "scene.glb", std::string("out_") + (threads + 10) + ".glb");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
  }
  CHECK(uvp_test::readFileBytes(dir / "out_1.glb") == uvp_test::readFileBytes(dir / "out_2.glb"));
  CHECK(uvp_test::readFileBytes(dir / "out_1.glb") == uvp_test::readFileBytes(dir / "out.glb"));
}

TEST_CASE("convert: one original and one remesh: the arrays lent to the transfer come back") {
  const fs::path dir = tempDir("convert-lent");
  writePlaneAndGrid(dir, 6, 9, 7, "part", "part_remesh", "part_remesh");
  uvp::ConvertResult result;
  const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(result.report.primitives.size() == 1);
  CHECK(result.report.primitives[0].originals.size() == 1);
  checkScenesAsLoaded(result, dir);
  // The quality meter reads the original after the transfer: it saw the whole surface.
  REQUIRE(result.report.primitives[0].outputs.size() == 1);
  CHECK(result.report.primitives[0].outputs[0].quality.samples > 0);
  CHECK(result.report.primitives[0].outputs[0].quality.p99 < 0.01);
  // One output primitive: its figures are the remesh primitive's and the whole output's.
  REQUIRE(result.sampleErrors.size() == 1);
  checkSameQuality(result.report.primitives[0].outputs[0].quality, uvp::summarizeTexelErrors(result.sampleErrors[0]));
  checkSameQuality(result.report.primitives[0].quality, result.report.primitives[0].outputs[0].quality);
  checkSameQuality(result.report.quality, result.report.primitives[0].outputs[0].quality);
}

TEST_CASE("convert: UVs stay right when the remesh node has another transform than the original") {
  const fs::path dir = tempDir("convert-transform");
  // The original: local plane z = 0, node with a matrix (rotate -90 deg about x, then move).
  const glm::dmat4 To = glm::translate(glm::dmat4(1.0), glm::dvec3(1, 2, 3)) *
                        glm::rotate(glm::dmat4(1.0), glm::radians(-90.0), glm::dvec3(1, 0, 0));
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(6, 6, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"<IQMRoot>", 0}};
  orig.nodes[0].matrix = To;
  writeScene(orig, (dir / "scene.gltf").string());

  // The remesh: another grid of the same world surface, stored in the local space of a child
  // node (TRS, non-uniform scale) under a scaled parent.
  TNode parent{"root", -1, {1}};
  parent.matrix = glm::scale(glm::dmat4(1.0), glm::dvec3(2.0));
  TNode child{"remesh", 0};
  child.trs = true;
  child.t = {0.5, -1.0, 2.0};
  child.r = glm::angleAxis(glm::radians(30.0), glm::normalize(glm::dvec3(1, 2, 3)));
  child.s = {1.5, 0.5, 2.0};
  const glm::dmat4 Tr = parent.matrix * glm::translate(glm::dmat4(1.0), child.t) * glm::mat4_cast(child.r) *
                        glm::scale(glm::dmat4(1.0), child.s);
  uvp::MeshPrimitive g = grid(9, 7, 0, 0, 1, 1);
  TPrim rp;
  const glm::dmat4 remeshFromOriginal = glm::inverse(Tr) * To;
  const glm::dvec3 n = glm::normalize(glm::transpose(glm::inverse(glm::dmat3(remeshFromOriginal))) * glm::dvec3(0, 0, 1));
  for (const auto& p : g.positions) {
    rp.positions.push_back(glm::vec3(remeshFromOriginal * glm::dvec4(glm::dvec3(p), 1.0)));
    rp.normals.push_back(glm::vec3(n));
  }
  rp.indices = g.indices;
  TScene rem;
  rem.meshes = {{"src.001", {rp}}};
  rem.nodes = {parent, child};
  writeScene(rem, (dir / "remesh.glb").string());

  CliRun run = convertInDir(dir, "-noq", "scene.gltf");  // exact float UVs
  REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
  auto prims = loadWorldPrims(dir / "out.glb");
  REQUIRE(prims.size() == 1);
  CHECK(prims[0].nodeName == "remesh");
  REQUIRE(prims[0].uvs.size() == prims[0].positions.size());
  CHECK(prims[0].positions.size() >= g.positions.size());
  const glm::dmat4 originalFromWorld = glm::inverse(To);
  double worst = 0;
  for (size_t i = 0; i < prims[0].positions.size(); ++i) {
    const glm::dvec3 local = glm::dvec3(originalFromWorld * glm::dvec4(prims[0].positions[i], 1.0));
    CHECK(std::abs(local.z) < 1e-4);  // still on the surface: the writer moved it back correctly
    worst = std::max(worst, glm::length(prims[0].uvs[i] - planeUV(local)));
  }
  CHECK(worst < 1e-4);
}

TEST_CASE("convert: a scene of many parts merged into one remesh keeps every part's material and UVs") {
  // 30 parts of 3 materials, each its own mesh and node; the remesher merged them into one
  // primitive named after part 0 (Blender's join keeps the active object's name). Before, the
  // name rule paired it with part 0 alone and 29 parts came out with part 0's material and UVs
  // off their own surface.
  const fs::path dir = tempDir("convert-many-parts-merged");
  TScene orig;
  orig.materials = 3;
  std::vector<uvp::MeshPrimitive> remeshParts;
  for (int k = 0; k < 30; ++k) {
    const double x = (k % 6) * 1.0, y = (k / 6) * 1.0;
    orig.meshes.push_back({"part" + std::to_string(k), {toPrim(uvPlane(2, 2, x, y, 0.8, 0.8), true, k % 3)}});
    orig.nodes.push_back({"Part" + std::to_string(k), k});
    remeshParts.push_back(grid(5, 4, x, y, 0.8, 0.8));
  }
  writeScene(orig, (dir / "scene.glb").string());
  auto writeRemesh = [&](size_t parts) {
    TScene rem;
    const uvp::MeshPrimitive merged =
        mergedPrimitive({remeshParts.begin(), remeshParts.begin() + long(parts)}, "Part0", "part0");
    rem.meshes = {{"part0", {toPrim(merged, false)}}};
    rem.nodes = {{"Part0", 0}};
    writeScene(rem, (dir / "remesh.glb").string());
  };
  // The part under a point, and its material.
  auto materialClassAt = [](const glm::dvec3& p) { return (int(std::floor(p.y)) * 6 + int(std::floor(p.x))) % 3; };
  SUBCASE("every part") {
    writeRemesh(30);
    convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
      CHECK(run.stderrText.find("paired with no remesh primitive") == std::string::npos);
      REQUIRE(back.primitives.size() == 3);  // one per material
      std::set<int> classes;
      for (const auto& prim : back.primitives) {
        std::set<int> here;
        for (size_t t = 0; t < prim.indices.size(); t += 3) {
          glm::dvec3 c(0.0);
          for (int j = 0; j < 3; ++j) c += glm::dvec3(prim.positions[prim.indices[t + size_t(j)]]) / 3.0;
          here.insert(materialClassAt(c));
        }
        CHECK(here.size() == 1);
        if (!here.empty()) classes.insert(*here.begin());
        if (run.setting != "-noq") continue;  // float UVs: exact
        REQUIRE(prim.uvs.size() == prim.positions.size());
        double worst = 0;
        for (size_t i = 0; i < prim.positions.size(); ++i)
          worst = std::max(worst, glm::length(glm::dvec2(prim.uvs[i]) - planeUV(glm::dvec3(prim.positions[i]))));
        CHECK(worst < 1e-4);
      }
      CHECK(classes == std::set<int>{0, 1, 2});
    });
    // The report says which originals were joined.
    const CliRun run = convertInDir(dir, "-q --report " + uvp_test::shellQuote((dir / "report.json").string()));
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    std::ifstream in(dir / "report.json");
    const nlohmann::json report = nlohmann::json::parse(in);
    CHECK(report["primitives"][0]["pairing"] == "name");
    CHECK(report["primitives"][0]["originals"].size() == 30);
    CHECK(report["primitives"][0]["originals_joined"] == 29);
  }
  SUBCASE("some parts left out of the remesh are named in a warning") {
    writeRemesh(28);
    CliRun run = convertInDir(dir, "");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    CHECK(run.stderrText.find("node 'Part28' mesh 'part28' primitive 0 is paired with no remesh primitive") !=
          std::string::npos);
    CHECK(run.stderrText.find("node 'Part29' mesh 'part29' primitive 0 is paired with no remesh primitive") !=
          std::string::npos);
    CHECK(run.stderrText.find("Part27' mesh 'part27' primitive 0 is paired with no") == std::string::npos);
    writeRemesh(20);
    run = convertInDir(dir, "");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    CHECK(run.stderrText.find("scene.glb: 10 primitives are paired with no remesh primitive") != std::string::npos);
    CHECK(run.stderrText.find("node 'Part20' mesh 'part20' primitive 0, node 'Part21' mesh 'part21' primitive 0, "
                              "node 'Part22' mesh 'part22' primitive 0 and 7 more") != std::string::npos);
    CHECK(countLines(run.stderrText) == 2);  // the warning and the summary
  }
}

TEST_CASE("convert: meshes instanced by two nodes") {
  const fs::path dir = tempDir("convert-instanced");
  SUBCASE("original mesh instanced twice, remesh merged into one mesh") {
    TScene orig;
    orig.materials = 1;
    orig.meshes = {{"Mesh_0", {toPrim(uvPlane(5, 5, 0, 0, 1, 1), true, 0)}}};
    orig.nodes = {{"left", 0}, {"right", 0}};
    orig.nodes[1].matrix = glm::translate(glm::dmat4(1.0), glm::dvec3(3, 0, 0));
    writeScene(orig, (dir / "scene.glb").string());
    uvp::MeshPrimitive a = grid(7, 6, 0, 0, 1, 1), b = grid(6, 7, 3, 0, 1, 1);
    TPrim merged = toPrim(a, false);
    for (uint32_t i : b.indices) merged.indices.push_back(i + uint32_t(a.positions.size()));
    merged.positions.insert(merged.positions.end(), b.positions.begin(), b.positions.end());
    TScene rem;
    rem.meshes = {{"src.002", {merged}}};
    rem.nodes = {{"remesh", 0}};
    writeScene(rem, (dir / "remesh.glb").string());

    CliRun run = convertInDir(dir, "-noq");  // exact float UVs
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    auto prims = loadWorldPrims(dir / "out.glb");
    REQUIRE(prims.size() == 1);  // one material: one primitive
    REQUIRE(prims[0].uvs.size() == prims[0].positions.size());
    double worst = 0;
    for (size_t i = 0; i < prims[0].positions.size(); ++i) {
      glm::dvec3 p = prims[0].positions[i];
      if (p.x > 2) p.x -= 3;  // the right instance's local space
      worst = std::max(worst, glm::length(prims[0].uvs[i] - planeUV(p)));
    }
    CHECK(worst < 1e-4);
  }
  SUBCASE("remesh mesh instanced twice over two different originals") {
    // Two distinct originals with different UV maps; the remesh reuses one mesh for both places,
    // so each instance needs its own UVs.
    TScene orig;
    orig.materials = 2;
    uvp::MeshPrimitive right = uvPlane(5, 5, 3, 0, 1, 1);
    for (auto& uv : right.uvs) uv = glm::vec2(1.0f - uv.x, uv.y * 0.5f);
    orig.meshes = {{"A", {toPrim(uvPlane(5, 5, 0, 0, 1, 1), true, 0)}}, {"B", {toPrim(right, true, 1)}}};
    orig.nodes = {{"a", 0}, {"b", 1}};
    writeScene(orig, (dir / "scene.glb").string());
    TScene rem;
    rem.meshes = {{"src.003", {toPrim(grid(8, 6, 0, 0, 1, 1), false)}}};
    rem.nodes = {{"r0", 0}, {"r1", 0}};
    rem.nodes[1].matrix = glm::translate(glm::dmat4(1.0), glm::dvec3(3, 0, 0));
    writeScene(rem, (dir / "remesh.glb").string());

    CliRun run = convertInDir(dir, "-noq");  // exact float UVs
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    auto prims = loadWorldPrims(dir / "out.glb");
    REQUIRE(prims.size() == 2);
    std::set<int> materials;
    for (const auto& p : prims) {
      REQUIRE(p.uvs.size() == p.positions.size());
      materials.insert(p.material);
      double worst = 0;
      for (size_t i = 0; i < p.positions.size(); ++i) {
        const bool isRight = p.positions[i].x > 2;
        glm::dvec3 local = p.positions[i];
        glm::dvec2 want = planeUV(local);
        if (isRight) {
          want = planeUV(local);
          want = glm::dvec2(1.0 - float(want.x), float(want.y) * 0.5);
        }
        worst = std::max(worst, glm::length(p.uvs[i] - want));
        CHECK(isRight == (p.material == 1));
      }
      CHECK(worst < 1e-4);
    }
    CHECK(materials == std::set<int>{0, 1});
  }
}

TEST_CASE("convert: a remesh that already has UVs gets them replaced with a warning") {
  const fs::path dir = tempDir("convert-replace-uvs");
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(4, 4, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  TPrim rp = toPrim(grid(5, 5, 0, 0, 1, 1), true);  // grid UVs, not the original's map
  rem.meshes = {{"src.004", {rp}}};
  rem.nodes = {{"remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  CliRun run = convertInDir(dir, "-noq");  // exact float UVs
  REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
  CHECK(run.stderrText.find("gltf-uvpreserve: warning: ") != std::string::npos);
  CHECK(run.stderrText.find("TEXCOORD_0") != std::string::npos);
  auto prims = loadWorldPrims(dir / "out.glb");
  REQUIRE(prims.size() == 1);
  for (size_t i = 0; i < prims[0].positions.size(); ++i)
    CHECK(glm::length(prims[0].uvs.at(i) - planeUV(prims[0].positions[i])) < 1e-4);

  // -q: nothing at all on success.
  run = convertInDir(dir, "-q", "scene.glb", "out2.glb");
  CHECK(run.exitCode == 0);
  CHECK(run.stderrText.empty());
}

TEST_CASE("convert: an unmatched remesh primitive is written without UVs and a warning") {
  const fs::path dir = tempDir("convert-unmatched");
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(4, 4, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"near", {toPrim(grid(5, 5, 0, 0, 1, 1), false)}}, {"far", {toPrim(grid(3, 3, 0, 0, 1, 1, 50.0), false)}}};
  rem.nodes = {{"n0", 0}, {"n1", 1}};
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult result;
  uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(result.primitives.size() == 2);
  bool warned = false;
  for (const auto& w : result.report.warnings)
    warned = warned || w.find("matches no original primitive; written without UVs") != std::string::npos;
  CHECK(warned);
  REQUIRE(result.report.primitives.size() == 2);
  CHECK(result.report.primitives[1].rule == uvp::PairingRule::None);
  int withUVs = 0, without = 0;
  for (const auto& p : result.primitives) {
    if (p.uvs.empty()) { ++without; CHECK(p.material == -1); }
    else ++withUVs;
  }
  CHECK(withUVs == 1);
  CHECK(without == 1);
  // Two remesh primitives of one output each: each its own figures, the whole output both (the
  // one without UVs infinitely wrong).
  REQUIRE(result.sampleErrors.size() == 2);
  for (size_t k = 0; k < 2; ++k) {
    REQUIRE(result.report.primitives[k].outputs.size() == 1);
    checkSameQuality(result.report.primitives[k].quality, uvp::summarizeTexelErrors(result.sampleErrors[k]));
  }
  checkSameQuality(result.report.quality, pooledQuality(result.sampleErrors));
  CHECK(std::isinf(result.report.quality.max));
  CHECK(std::isfinite(result.report.primitives[0].quality.max));
}

TEST_CASE("convert: a remesh that lies off its original, or partly beyond --max-distance, is named in a warning") {
  const fs::path dir = tempDir("convert-placement");
  // The original: the unit square z = 0 (diagonal 1.41, so the default --max-distance is 0.0707).
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(8, 8, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  // The remesh: a 20 x 20 grid of the square (edges 0.05), moved by `move`, plus `extra`
  // appended to the same primitive.
  auto convertWith = [&](const std::function<glm::vec3(glm::vec3)>& move, const uvp::MeshPrimitive* extra) {
    uvp::MeshPrimitive g = grid(20, 20, 0, 0, 1, 1);
    for (glm::vec3& p : g.positions) p = move(p);
    if (extra) {
      const uint32_t base = uint32_t(g.positions.size());
      g.positions.insert(g.positions.end(), extra->positions.begin(), extra->positions.end());
      g.uvs.insert(g.uvs.end(), extra->uvs.begin(), extra->uvs.end());
      for (uint32_t i : extra->indices) g.indices.push_back(base + i);
    }
    TScene rem;
    rem.meshes = {{"remeshed", {toPrim(g, false)}}};
    rem.nodes = {{"<MS3DRoot>", 0}};
    writeScene(rem, (dir / "remesh.glb").string());
    uvp::ConvertResult result;
    const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(result.report.primitives.size() == 1);
    return result.report;
  };
  auto warningWith = [](const uvp::ConvertReport& report, const std::string& text) {
    for (const std::string& w : report.warnings)
      if (w.find(text) != std::string::npos) return w;
    return std::string();
  };
  const std::string off = " lies off the original surface: ", partly = " have no surface within --max-distance";

  // On the surface, or a tenth of an edge above it (0.005: 0.35% of the diagonal): no warning.
  for (float lift : {0.0f, 0.005f}) {
    CAPTURE(lift);
    const uvp::ConvertReport report = convertWith([lift](glm::vec3 p) { return p + glm::vec3(0, 0, lift); }, nullptr);
    CHECK(report.primitives[0].stats.unmatchedCorners == 0);
    CHECK_MESSAGE(warningWith(report, off).empty(), warningWith(report, off));
    CHECK_MESSAGE(warningWith(report, partly).empty(), warningWith(report, partly));
  }
  // Lifted by 0.04 (0.8 of an edge, 2.8% of the diagonal), all within --max-distance: lies off.
  {
    const uvp::ConvertReport report = convertWith([](glm::vec3 p) { return p + glm::vec3(0, 0, 0.04f); }, nullptr);
    CHECK(report.primitives[0].stats.unmatchedCorners == 0);
    const std::string w = warningWith(report, off);
    CHECK_MESSAGE(w.find("node '<MS3DRoot>' mesh 'remeshed' primitive 0 (paired with node '<MS3DRoot>' mesh 'Mesh_0' "
                         "primitive 0 in ") != std::string::npos, w);
    CHECK_MESSAGE(w.find("its vertices lie 0.04 from it on average (0.8 times its median edge") != std::string::npos, w);
    CHECK_MESSAGE(w.find("so its UVs are unreliable") != std::string::npos, w);
  }
  // Tilted by 20 degrees about the square's middle line: the far ends are beyond --max-distance
  // (0.17 from the plane), the rest 0.03 away on average: lies off, with both figures.
  {
    const double a = glm::radians(20.0);
    const uvp::ConvertReport report = convertWith([a](glm::vec3 p) {
      const double x = p.x - 0.5;
      return glm::vec3(float(0.5 + x * std::cos(a)), p.y, float(x * std::sin(a)));
    }, nullptr);
    const uvp::TransferStats& st = report.primitives[0].stats;
    CHECK(st.unmatchedCorners > 0);
    const std::string w = warningWith(report, off);
    CHECK_MESSAGE(w.find(std::to_string(st.unmatchedCorners) + " of its 441 vertices (") != std::string::npos, w);
    CHECK_MESSAGE(w.find("%) have no surface within --max-distance (0.0707) and the others lie ") != std::string::npos, w);
  }
  // On the surface, with a flap of 9 vertices (2% of them) 0.5 above it, beyond --max-distance
  // (as a patch closing a hole of the original would be): the milder warning.
  {
    const uvp::MeshPrimitive flap = grid(2, 2, 0.4, 0.4, 0.2, 0.2, 0.5);
    const uvp::ConvertReport report = convertWith([](glm::vec3 p) { return p; }, &flap);
    CHECK(report.primitives[0].stats.unmatchedCorners == 9);
    CHECK_MESSAGE(warningWith(report, off).empty(), warningWith(report, off));
    const std::string w = warningWith(report, partly);
    CHECK_MESSAGE(w.find("(paired with node '<MS3DRoot>' mesh 'Mesh_0' primitive 0 in ") != std::string::npos, w);
    CHECK_MESSAGE(w.find(": 9 of its 450 vertices (2%) have no surface within --max-distance (0.0707); their UVs are "
                         "filled from their neighbours") != std::string::npos, w);
  }
  // The paper's method measures its distances to a face of the nearest vertex's ring: no such
  // warning there.
  {
    uvp::MeshPrimitive g = grid(20, 20, 0, 0, 1, 1, 0.04);
    TScene rem;
    rem.meshes = {{"remeshed", {toPrim(g, false)}}};
    rem.nodes = {{"<MS3DRoot>", 0}};
    writeScene(rem, (dir / "remesh.glb").string());
    uvp::ConvertOptions options;
    options.transfer.method = uvp::Method::Paper;
    uvp::ConvertResult result;
    REQUIRE(uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), options, result).ok());
    CHECK(warningWith(result.report, off).empty());
  }
}

TEST_CASE("convert: a remesh with one of its two parts inside out is named in a warning, and keeps its winding") {
  const fs::path dir = tempDir("convert-part-inside-out");
  // Two squares 5 apart, both facing +z, in one primitive of the original and of the remesh;
  // the remesh's second square wound the other way (an object of a merged remesh exported
  // inside out).
  auto merged = [](const uvp::MeshPrimitive& a, const uvp::MeshPrimitive& b) {
    uvp::MeshPrimitive m = a;
    const uint32_t base = uint32_t(m.positions.size());
    m.positions.insert(m.positions.end(), b.positions.begin(), b.positions.end());
    m.uvs.insert(m.uvs.end(), b.uvs.begin(), b.uvs.end());
    for (uint32_t i : b.indices) m.indices.push_back(base + i);
    return m;
  };
  TScene orig;
  orig.materials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(merged(uvPlane(8, 8, 0, 0, 1, 1), uvPlane(8, 8, 5, 0, 1, 1)), true, 0)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  uvp::MeshPrimitive second = grid(12, 12, 5, 0, 1, 1);
  for (size_t i = 0; i + 2 < second.indices.size(); i += 3) std::swap(second.indices[i + 1], second.indices[i + 2]);
  const uvp::MeshPrimitive remeshed = merged(grid(12, 12, 0, 0, 1, 1), second);
  TScene rem;
  rem.meshes = {{"remeshed", {toPrim(remeshed, false)}}};
  rem.nodes = {{"<MS3DRoot>", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult result;
  REQUIRE(uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result).ok());
  REQUIRE(result.report.primitives.size() == 1);
  const uvp::TransferStats& st = result.report.primitives[0].stats;
  CHECK(st.windingReversed);
  CHECK_FALSE(st.normalsReversed);
  CHECK(st.remeshParts == 2);
  CHECK(st.partsWindingReversed == 1);
  bool warned = false;
  for (const std::string& w : result.report.warnings)
    warned = warned || w.find("mesh 'remeshed' primitive 0 is inside out against the original in 1 of its 2 connected "
                              "parts (its triangles wound the other way, facing in)") != std::string::npos;
  CHECK(warned);
  // Each square keeps its winding (the first faces +z, the second -z) and its exact UVs.
  REQUIRE(result.primitives.size() == 1);
  const uvp::OutputPrimitive& p = result.primitives[0];
  size_t wrongWay = 0;
  double worst = 0;
  for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
    const glm::dvec3 a(p.positions[p.indices[t]]), b(p.positions[p.indices[t + 1]]), c(p.positions[p.indices[t + 2]]);
    const bool secondSquare = a.x + b.x + c.x > 7.5;
    wrongWay += (glm::cross(b - a, c - a).z > 0) == secondSquare;
  }
  for (size_t v = 0; v < p.positions.size(); ++v) worst = std::max(worst, glm::length(glm::dvec2(p.uvs[v]) - planeUV(glm::dvec3(p.positions[v]))));
  CHECK(wrongWay == 0);
  CHECK(worst < 1e-4);
}

TEST_CASE("convert: an original primitive without TEXCOORD_0 is invalid input") {
  const fs::path dir = tempDir("convert-no-uvs");
  TScene orig;
  orig.meshes = {{"Mesh_0", {toPrim(grid(4, 4, 0, 0, 1, 1), false)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"src", {toPrim(grid(5, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult result;
  uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  CHECK(s.kind == uvp::ErrorKind::InvalidInput);
  CHECK(s.message.find("has no TEXCOORD_0") != std::string::npos);
  CHECK(s.message.find("scene.glb") != std::string::npos);

  CliRun run = convertInDir(dir, "");
  CHECK(run.exitCode == 2);
  CHECK(run.stderrText.rfind("gltf-uvpreserve: ", 0) == 0);
  CHECK(!fs::exists(dir / "out.glb"));
}

TEST_CASE("convert: the original's tangents are carried, orthonormal, with their handedness through mirrored nodes") {
  // A normal-mapped plane whose U runs along +x: TANGENT (1, 0, 0, 1), NORMAL +z. The remesh
  // floats a little and is tilted, so its normals are not the original's: the carried tangents
  // must be made orthogonal to them again.
  const fs::path dir = tempDir("convert-tangents");
  TScene orig;
  orig.materials = 1;
  orig.normalMap = true;
  TPrim plane = toPrim(uvPlane(6, 6, 0, 0, 1, 1), true, 0);
  plane.normals.assign(plane.positions.size(), glm::vec3(0, 0, 1));
  plane.tangents.assign(plane.positions.size(), glm::vec4(1, 0, 0, 1));
  orig.meshes = {{"Mesh_0", {plane}}};
  orig.nodes = {{"part", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TPrim tilted = toPrim(grid(9, 7, 0, 0, 1, 1), false);
  for (glm::vec3& p : tilted.positions) p.z = 0.01f + 0.02f * p.x;
  TScene rem;
  rem.meshes = {{"part_remesh", {tilted}}};
  rem.nodes = {{"part_remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result = convertPair(dir);
  REQUIRE(result.primitives.size() == 1);
  const uvp::OutputPrimitive& out = result.primitives[0];
  REQUIRE(out.tangents.size() == out.positions.size());
  REQUIRE(out.normals.size() == out.positions.size());
  for (size_t v = 0; v < out.positions.size(); ++v) {
    const glm::dvec3 t(out.tangents[v]), n(out.normals[v]);
    CHECK(glm::length(t) == doctest::Approx(1.0).epsilon(1e-6));
    CHECK(std::abs(glm::dot(t, n)) < 1e-6);
    CHECK(t.x > 0.99);  // (1, 0, 0) tilted into the remesh's plane
    CHECK(out.tangents[v].w == 1.0f);
  }

  // Through the CLI, default, -noq and -c: TANGENT in the file, valid.
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) {
    REQUIRE(back.primitives.size() == 1);
    REQUIRE(back.primitives[0].tangents.size() == back.primitives[0].positions.size());
    for (const glm::vec4& t : back.primitives[0].tangents) {
      CHECK(t.x > 0.99f);
      CHECK(t.w == 1.0f);
    }
  });

  // The remesh under a mirroring node (x -> -x, and its vertices mirrored to stay on the
  // original): in world space the tangents are the same; in the file, local space, they point
  // along -x with the handedness flipped, so that bitangent = w * cross(normal, tangent) comes
  // out the same in world space.
  TScene mirrored = rem;
  for (glm::vec3& p : mirrored.meshes[0].prims[0].positions) p.x = -p.x;
  mirrored.nodes[0].trs = true;
  mirrored.nodes[0].s = glm::dvec3(-1, 1, 1);
  writeScene(mirrored, (dir / "remesh.glb").string());
  CliRun run = convertInDir(dir, "-noq", "scene.glb", "mirrored.glb");
  REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
  uvp::LoadedScene back;
  REQUIRE(uvp::loadScene((dir / "mirrored.glb").string(), {}, back).ok());
  REQUIRE(back.primitives.size() == 1);
  REQUIRE(back.primitives[0].tangents.size() == back.primitives[0].positions.size());
  for (const glm::vec4& t : back.primitives[0].tangents) {
    CHECK(t.x > 0.99f);
    CHECK(t.w == 1.0f);
  }
  tinygltf::Model file;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "mirrored.glb").string(), file, err), err);
  const tinygltf::Primitive& prim = file.meshes.at(0).primitives.at(0);
  REQUIRE(prim.attributes.count("TANGENT") == 1);
  const tinygltf::Accessor& acc = file.accessors.at(size_t(prim.attributes.at("TANGENT")));
  const tinygltf::BufferView& view = file.bufferViews.at(size_t(acc.bufferView));
  const float* raw = reinterpret_cast<const float*>(file.buffers.at(size_t(view.buffer)).data.data() + view.byteOffset + acc.byteOffset);
  for (size_t v = 0; v < acc.count; ++v) {
    CHECK(raw[4 * v] < -0.99f);
    CHECK(raw[4 * v + 3] == -1.0f);
  }

  // An original without tangents gives none, even where the remesh has its own (which follow
  // its old UVs, if any): those are dropped with a warning.
  orig.meshes[0].prims[0].tangents.clear();
  writeScene(orig, (dir / "scene.glb").string());
  rem.meshes[0].prims[0].tangents.assign(rem.meshes[0].prims[0].positions.size(), glm::vec4(0, 1, 0, 1));
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult plain = convertPair(dir);
  for (const uvp::OutputPrimitive& p : plain.primitives) CHECK(p.tangents.empty());
  size_t dropped = 0;
  for (const std::string& w : plain.report.warnings) dropped += w.find("has TANGENT; dropped") != std::string::npos;
  CHECK(dropped == 1);
}

TEST_CASE("convert: KHR_materials_variants mappings come through, per output primitive, with the variants list") {
  // Two halves of a plane, both material 0 by default; under the variants "red" and "blue" the
  // left half takes material 1 and the right half material 2 (a colourway per part). The remesh
  // merged them: the output keeps one primitive per half, each with its own mappings.
  const fs::path dir = tempDir("convert-variants");
  TScene orig;
  orig.materials = 3;
  orig.variantNames = {"red", "blue"};
  TPrim left = toPrim(uvPlane(4, 8, 0, 0, 0.5, 1), true, 0), right = toPrim(uvPlane(4, 8, 0.5, 0, 0.5, 1), true, 0);
  left.variants = {{1, {0, 1}}};
  right.variants = {{2, {0}}, {1, {1}}};
  orig.meshes = {{"Mesh_0", {left, right}}};
  orig.nodes = {{"shoe", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"shoe_remesh", {toPrim(grid(11, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"shoe_remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result;
  const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(result.original.primitives.size() == 2);
  CHECK(result.original.primitives[0].variants == left.variants);
  CHECK(result.original.primitives[1].variants == right.variants);
  REQUIRE(result.primitives.size() == 2);
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(p.material == 0);
    REQUIRE(p.uvs.size() == p.positions.size());
    // Each on its own half, with that half's mappings.
    size_t onLeft = 0, onRight = 0;
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]], c = p.positions[p.indices[t + 2]];
      if (glm::length(glm::cross(b - a, c - a)) < 1e-9) continue;
      ((a.x + b.x + c.x) / 3 < 0.5 ? onLeft : onRight) += 1;
    }
    CHECK((onLeft == 0) != (onRight == 0));
    CHECK(p.variants == (onLeft > 0 ? left.variants : right.variants));
  }

  // Through the CLI, default, -noq and -c: the mappings and the list in the file, valid.
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) {
    CHECK(back.warnings.empty());
    REQUIRE(back.primitives.size() == 2);
    std::set<size_t> kinds;
    for (const uvp::MeshPrimitive& p : back.primitives) {
      CHECK(p.uvs.size() == p.positions.size());
      if (p.variants == left.variants) kinds.insert(0);
      if (p.variants == right.variants) kinds.insert(1);
    }
    CHECK(kinds.size() == 2);
  });
  tinygltf::Model file;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), file, err), err);
  REQUIRE(file.extensions.count("KHR_materials_variants") == 1);
  CHECK(file.extensions.at("KHR_materials_variants").Get("variants").ArrayLen() == 2);
  CHECK(std::count(file.extensionsUsed.begin(), file.extensionsUsed.end(), "KHR_materials_variants") == 1);

  // The three materials share the primitives through the mappings, so they share one
  // quantization: the default file stores the UVs as normalized 16-bit integers, and every
  // material dequantizes them with the same KHR_texture_transform, which maps them back to the
  // plane's UVs within 1/8 texel (of the 4 x 4 textures) whichever material draws them.
  REQUIRE(file.materials.size() == 3);
  std::vector<double> transform;
  for (const tinygltf::Material& m : file.materials) {
    const auto& ext = m.pbrMetallicRoughness.baseColorTexture.extensions;
    REQUIRE(ext.count("KHR_texture_transform") == 1);
    const tinygltf::Value& t = ext.at("KHR_texture_transform");
    REQUIRE(t.Has("offset"));
    REQUIRE(t.Has("scale"));
    const std::vector<double> mine = {t.Get("offset").Get(0).GetNumberAsDouble(), t.Get("offset").Get(1).GetNumberAsDouble(),
                                      t.Get("scale").Get(0).GetNumberAsDouble(), t.Get("scale").Get(1).GetNumberAsDouble()};
    if (transform.empty()) transform = mine;
    CHECK(mine == transform);
  }
  REQUIRE(transform.size() == 4);
  REQUIRE(file.meshes.size() == 1);
  for (const tinygltf::Primitive& prim : file.meshes[0].primitives) {
    const tinygltf::Accessor& acc = file.accessors.at(size_t(prim.attributes.at("TEXCOORD_0")));
    CHECK(acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    CHECK(acc.normalized);
  }
  uvp::LoadedScene quantized;
  REQUIRE(uvp::loadScene((dir / "out.glb").string(), {}, quantized).ok());
  size_t checked = 0;
  for (const uvp::MeshPrimitive& p : quantized.primitives)
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const glm::dvec2 uv(transform[0] + transform[2] * p.uvs[v].x, transform[1] + transform[3] * p.uvs[v].y);
      const glm::dvec2 want = planeUV(glm::dvec3(p.positions[v]));
      CHECK(std::abs(uv.x - want.x) <= 1.0 / 32 + 1e-3);
      CHECK(std::abs(uv.y - want.y) <= 1.0 / 32 + 1e-3);
      ++checked;
    }
  CHECK(checked > 50);
  // With -noq the same file keeps float UVs and no transform.
  tinygltf::Model floats;
  REQUIRE_MESSAGE(loadModel((dir / "outnoq.glb").string(), floats, err), err);
  REQUIRE(floats.materials.size() == 3);
  for (const tinygltf::Material& m : floats.materials)
    CHECK(m.pbrMetallicRoughness.baseColorTexture.extensions.count("KHR_texture_transform") == 0);
  for (const tinygltf::Primitive& prim : floats.meshes.at(0).primitives)
    CHECK(floats.accessors.at(size_t(prim.attributes.at("TEXCOORD_0"))).componentType == TINYGLTF_COMPONENT_TYPE_FLOAT);

  // A mapping naming a material or variant the file does not have is dropped with a warning.
  orig.meshes[0].prims[0].variants = {{7, {0}}, {1, {5}}, {1, {0}}};
  writeScene(orig, (dir / "scene.glb").string());
  uvp::LoadedScene broken;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), {}, broken).ok());
  REQUIRE(broken.primitives.size() == 2);
  CHECK(broken.primitives[0].variants == std::vector<uvp::VariantMapping>{{1, {0}}});
  REQUIRE(broken.warnings.size() == 1);
  CHECK(broken.warnings[0].find("2 KHR_materials_variants mapping(s) naming no material or variant of the file; ignored") !=
        std::string::npos);
}

TEST_CASE("convert: variant materials share one UV quantization, also with a plain default material") {
  // The shoe's default material is a plain colour (no texture); its colourways (materials 0 and
  // 1) are textured. The UVs are quantized once for the group; the textured materials carry the
  // same dequantization, the plain one none (it samples no UVs).
  const fs::path dir = tempDir("convert-variants-plain");
  TScene orig;
  orig.materials = 2;
  orig.plainMaterials = 1;
  orig.variantNames = {"leather", "suede"};
  TPrim whole = toPrim(uvPlane(8, 8, 0, 0, 1, 1), true, 2);
  whole.variants = {{0, {0}}, {1, {1}}};
  orig.meshes = {{"Mesh_0", {whole}}};
  orig.nodes = {{"shoe", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"shoe_remesh", {toPrim(grid(9, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"shoe_remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) {
    REQUIRE(back.primitives.size() == 1);
    CHECK(back.primitives[0].material == 2);
    CHECK(back.primitives[0].variants == whole.variants);
  });
  tinygltf::Model file;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), file, err), err);
  REQUIRE(file.materials.size() == 3);
  const tinygltf::Accessor& acc = file.accessors.at(size_t(file.meshes.at(0).primitives.at(0).attributes.at("TEXCOORD_0")));
  CHECK(acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
  CHECK(acc.normalized);
  for (int m : {0, 1}) {
    const auto& ext = file.materials[size_t(m)].pbrMetallicRoughness.baseColorTexture.extensions;
    REQUIRE(ext.count("KHR_texture_transform") == 1);
    CHECK(ext.at("KHR_texture_transform").Get("scale").Get(0).GetNumberAsDouble() > 0.5);  // the plane's UVs span 0.8
  }
  CHECK(file.materials[2].pbrMetallicRoughness.baseColorTexture.index < 0);
  CHECK(file.materials[0].pbrMetallicRoughness.baseColorTexture.extensions.at("KHR_texture_transform") ==
        file.materials[1].pbrMetallicRoughness.baseColorTexture.extensions.at("KHR_texture_transform"));
}

TEST_CASE("convert: the remesh's node animations come through, and what the output cannot hold is named in warnings") {
  // The output is the remesh's node hierarchy: its node animations are carried (the mesh on an
  // animated node then gets its position dequantization from a child node, which the animation
  // does not overwrite). What it drops of either file is said, one line per file and kind, and
  // the file stays valid.
  const fs::path dir = tempDir("convert-not-carried");
  TScene orig;
  orig.materials = 1;
  orig.animated = true;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(6, 6, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"figure", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.animated = rem.morphed = rem.instanced = true;
  rem.meshes = {{"figure_remesh", {toPrim(grid(9, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result = convertPair(dir);
  const std::string scene = (dir / "scene.glb").string(), remesh = (dir / "remesh.glb").string();
  const std::vector<std::string> expected = {scene + ": 1 animation not carried: the output takes the remesh's scene"};
  for (const std::string& w : expected)
    CHECK_MESSAGE(std::count(result.report.warnings.begin(), result.report.warnings.end(), w) == 1, w);
  CHECK(result.report.warnings.size() == expected.size());
  REQUIRE(result.remesh.animations.size() == 1);
  REQUIRE(result.remesh.animations[0].channels.size() == 2);
  CHECK(result.remesh.animations[0].channels[0].path == "translation");
  CHECK(result.remesh.animations[0].channels[1].path == "weights");
  REQUIRE(result.primitives.size() == 1);
  REQUIRE(result.primitives[0].morphPositions.size() == 1);
  for (size_t v = 0; v < result.primitives[0].positions.size(); ++v) {  // the lift of 0.01 x, blended exactly
    const glm::vec3 d = result.primitives[0].morphPositions[0][v];
    CHECK(d.x == 0.0f);
    CHECK(d.y == 0.0f);
    CHECK(d.z == doctest::Approx(0.01 * result.primitives[0].positions[v].x).epsilon(1e-5));
  }
  CHECK(result.remesh.animations[0].samplers[0].input == std::vector<float>{0, 1});
  CHECK(result.remesh.animations[0].samplers[0].output == std::vector<float>{0, 0, 0, 0, 0, 1});
  // Nothing else was lost: the UVs are the plane's.
  REQUIRE(result.primitives.size() == 1);
  for (size_t v = 0; v < result.primitives[0].positions.size(); ++v) {
    const glm::dvec2 want = planeUV(glm::dvec3(result.primitives[0].positions[v]));
    CHECK(std::abs(result.primitives[0].uvs[v].x - want.x) < 1e-5);
    CHECK(std::abs(result.primitives[0].uvs[v].y - want.y) < 1e-5);
  }
  // The CLI prints them, the files validate, and each holds the animation and none of the rest;
  // read back, the mesh is where it was (the dequantization child under the animated node).
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    for (const std::string& w : expected) CHECK_MESSAGE(run.stderrText.find("warning: " + w) != std::string::npos, w);
    REQUIRE(back.animations.size() == 1);
    REQUIRE(back.animations[0].channels.size() == 2);
    CHECK(back.animations[0].channels[0].node == 0);
    CHECK(back.animations[0].channels[0].path == "translation");
    CHECK(back.animations[0].channels[1].path == "weights");
    REQUIRE(back.primitives.size() == 1);
    REQUIRE(back.primitives[0].morphPositions.size() == 1);
    for (size_t v = 0; v < back.primitives[0].positions.size(); ++v)
      CHECK(std::abs(back.primitives[0].morphPositions[0][v].z - 0.01f * back.primitives[0].positions[v].x) < 2e-6f);
    CHECK(back.animations[0].samplers[0].output == std::vector<float>{0, 0, 0, 0, 0, 1});
    REQUIRE(back.primitives.size() == 1);
    for (const glm::vec3& p : back.primitives[0].positions) {
      CHECK(p.x >= -1e-3f);
      CHECK(p.x <= 1 + 1e-3f);
      CHECK(std::abs(p.z) < 1e-3f);
    }
  });
  for (const char* name : {"out.glb", "outnoq.glb"}) {
    tinygltf::Model file;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / name).string(), file, err), err);
    CHECK(file.animations.size() == 1);
    CHECK(file.skins.empty());
    for (const tinygltf::Primitive& p : file.meshes.at(0).primitives) CHECK(p.targets.size() == 1);
    // Quantized, the animated node keeps its own transform (none) and a child carries the mesh,
    // with the GPU instances (their translations taken through the child's dequantization).
    const bool quantized = std::string(name) == "out.glb";
    CHECK((file.nodes.at(0).mesh < 0) == quantized);
    CHECK(file.nodes.at(0).translation.empty());
    CHECK(file.nodes.at(0).scale.empty());
    const tinygltf::Node& holder = quantized ? file.nodes.at(size_t(file.nodes.at(0).children.at(0))) : file.nodes.at(0);
    CHECK(holder.mesh == 0);
    CHECK(holder.extensions.count("EXT_mesh_gpu_instancing") == 1);
    CHECK(std::count(file.extensionsUsed.begin(), file.extensionsUsed.end(), "EXT_mesh_gpu_instancing") == 1);
    // Read with its instances in place (as an original is), the two copies are where the remesh's were.
    uvp::LoadOptions expand;
    expand.expandGpuInstances = true;
    uvp::LoadedScene back;
    REQUIRE(uvp::loadScene((dir / name).string(), expand, back).ok());
    REQUIRE(back.primitives.size() == 2);
    for (size_t k = 0; k < 2; ++k)
      for (const glm::vec3& p : back.primitives[k].positions) {
        CHECK(p.x >= 2.0f * float(k) - 1e-3f);
        CHECK(p.x <= 2.0f * float(k) + 1 + 1e-3f);
        CHECK(std::abs(p.z) < 1e-3f);
      }
  }
  // A file with none of these gives no such warning.
  TScene still = rem;
  still.animated = still.skinned = still.morphed = still.instanced = false;
  writeScene(still, (dir / "remesh.glb").string());
  orig.animated = orig.skinned = false;
  writeScene(orig, (dir / "scene.glb").string());
  uvp::ConvertResult quiet = convertPair(dir);
  for (const std::string& w : quiet.report.warnings) CHECK_MESSAGE(w.find("not carried") == std::string::npos, w);
  CHECK(quiet.remesh.animations.empty());
  // A malformed animation (its key times go back) is dropped with a warning; the job goes on.
  still.animated = still.backwardsKeys = true;
  writeScene(still, (dir / "remesh.glb").string());
  uvp::ConvertResult dropped = convertPair(dir);
  CHECK(dropped.remesh.animations.empty());
  CHECK(std::count(dropped.report.warnings.begin(), dropped.report.warnings.end(),
                   remesh + ": animation 0 channel 0: key times not finite and non-decreasing; dropped") == 1);
  CHECK(std::count(dropped.report.warnings.begin(), dropped.report.warnings.end(),
                   remesh + ": 1 animation channel not carried (only channels that move nodes or their morph weights are)") == 1);
}

// Two charts of one material meeting at x = 0.5 on the unit plane (the seam cut adds vertices
// inside the remesh's triangles there), the right one shifted in u.
TScene twoChartPlane() {
  TScene orig;
  orig.materials = 1;
  TPrim left = toPrim(uvPlane(4, 8, 0, 0, 0.5, 1), true, 0), right = toPrim(uvPlane(4, 8, 0.5, 0, 0.5, 1), true, 0);
  for (glm::vec2& uv : right.uvs) uv += glm::vec2(0.05f, 0.0f);
  orig.meshes = {{"Mesh_0", {left, right}}};
  orig.nodes = {{"figure", 0}};
  return orig;
}

// The skinning TScene::skinned gives, at any point of the plane: bone 1 weighs x, bone 0 1 - x;
// unused slots name joint 0. `slack`: how far the positions may be from where the weights were
// made (half a quantization step, read back from a quantized file).
void checkLinearWeights(const std::vector<glm::vec3>& positions, const std::vector<glm::u16vec4>& joints,
                        const std::vector<glm::vec4>& weights, double slack = 0.0) {
  REQUIRE(joints.size() == positions.size());
  REQUIRE(weights.size() == positions.size());
  for (size_t v = 0; v < positions.size(); ++v) {
    double onBone1 = 0, total = 0;
    for (int k = 0; k < 4; ++k) {
      total += weights[v][k];
      if (joints[v][k] == 1) onBone1 += weights[v][k];
      CHECK(joints[v][k] <= 1);
      if (weights[v][k] == 0.0f) CHECK(joints[v][k] == 0);
    }
    CHECK(total == doctest::Approx(1.0).epsilon(1e-6));
    CHECK(std::abs(onBone1 - positions[v].x) <= 1e-5 + slack);
    // On the unit plane z = 0, as the remesh's (and the original's) skin draws it at rest.
    CHECK(std::abs(positions[v].z) <= 1e-6 + slack);
    CHECK(positions[v].x >= -1e-6 - slack);
    CHECK(positions[v].x <= 1 + 1e-6 + slack);
  }
}

// Half the default 14-bit position grid's step over the unit plane, with float rounding.
constexpr double kHalfStep = 0.5 / 16383 + 1e-6;

// How far positions read back from a CLI output may be from the float ones: 0 for -noq; half
// a step of the 14-bit grid quantized files use (KHR_mesh_quantization's over the mesh, Draco's
// over the primitive: the same over the unit plane).
double positionSlack(const CliRun& run) { return run.setting == "-noq" ? 0.0 : kHalfStep; }

// A skinned output read back: the skin's rest placement (SkinInfo::worldFromBind) is the
// file's bind-space identity, times the position grid's dequantization where the file is
// quantized (it goes into the inverse bind matrices, as gltfpack puts it; Draco's accessors are
// floats, dequantized by the decoder).
void checkRestPlacement(const CliRun& run, const uvp::LoadedScene& back) {
  REQUIRE(back.skins.size() == 1);
  const uvp::SkinInfo& skin = back.skins[0];
  CHECK(skin.restUniform);
  const double scale = run.setting == "-noq" || run.setting == "--draco" ? 1.0 : 1.0 / 16383;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) {
      const double want = c == r ? (c == 3 ? 1.0 : scale) : 0.0;
      CHECK(skin.worldFromBind[c][r] == doctest::Approx(want).epsilon(1e-6));
    }
  REQUIRE(skin.inverseBind.size() == 2);
  // Bone 1 sits at x = 1: its inverse bind matrix moves the bind space back by 1, then (quantized) scales.
  CHECK(skin.inverseBind[1][3][0] == doctest::Approx(-1.0).epsilon(1e-6));
  CHECK(skin.inverseBind[1][0][0] == doctest::Approx(scale).epsilon(1e-6));
}

TEST_CASE("convert: a skinned remesh stays skinned: its skin, and its weights carried onto the new vertices") {
  // A decimated LOD of a rigged character keeps its rig: the remesh's skin (two bones, weights
  // 1 - x and x, linear across the surface) comes through, and every output vertex, also those
  // the seam cut and the refinement add inside the remesh's triangles, takes the blend of its
  // remesh triangle's weights, which reproduces the linear weights exactly. The skinned mesh's
  // positions are quantized as any other's, with their dequantization in the skin's inverse bind
  // matrices (a renderer ignores a skinned node's transform, where it goes otherwise); the
  // bones' animation comes through too.
  const fs::path dir = tempDir("convert-skinned-remesh");
  writeScene(twoChartPlane(), (dir / "scene.glb").string());
  TScene rem;
  rem.skinned = rem.animated = true;
  rem.meshes = {{"figure_lod1", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_lod1", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result = convertPair(dir);
  for (const std::string& w : result.report.warnings) CHECK_MESSAGE(w.find("not carried") == std::string::npos, w);
  REQUIRE(!result.primitives.empty());
  size_t added = 0;  // vertices off the remesh's grid lines x = k / 7: the seam cut's, at x = 0.5
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(p.skin == 0);
    checkLinearWeights(p.positions, p.joints, p.weights);
    for (const glm::vec3& v : p.positions) added += std::abs(v.x * 7 - std::round(v.x * 7)) > 1e-4;
  }
  CHECK(added > 0);

  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    checkRestPlacement(run, back);
    CHECK(back.skins[0].joints.size() == 2);
    REQUIRE(back.animations.size() == 1);
    for (const uvp::MeshPrimitive& p : back.primitives) {
      CHECK(p.skin == 0);
      checkLinearWeights(p.positions, p.joints, p.weights, positionSlack(run));
    }
  });
  for (const char* name : {"out.glb", "outnoq.glb"}) {
    CAPTURE(name);
    tinygltf::Model file;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / name).string(), file, err), err);
    REQUIRE(file.skins.size() == 1);
    CHECK(file.nodes.at(0).skin == 0);
    CHECK(file.nodes.at(0).mesh == 0);  // no dequantization child or transform on the skinned node
    CHECK(file.nodes.at(0).translation.empty());
    CHECK(file.nodes.at(0).scale.empty());
    CHECK(file.nodes.at(0).matrix.empty());
    const bool quantized = std::string(name) == "out.glb";
    for (const tinygltf::Primitive& p : file.meshes.at(0).primitives) {
      CHECK(file.accessors.at(size_t(p.attributes.at("POSITION"))).componentType ==
            (quantized ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_FLOAT));
      CHECK(file.accessors.at(size_t(p.attributes.at("JOINTS_0"))).componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE);
    }
  }
  // Broken skinning (JOINTS_0 without WEIGHTS_0) leaves the geometry usable: a warning, and the
  // remesh is read, and written, unskinned.
  tinygltf::Model broken;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "remesh.glb").string(), broken, err), err);
  broken.meshes.at(0).primitives.at(0).attributes.erase("WEIGHTS_0");
  tinygltf::TinyGLTF gltf;
  REQUIRE(gltf.WriteGltfSceneToFile(&broken, (dir / "remesh.glb").string(), true, true, false, true));
  uvp::ConvertResult unskinned = convertPair(dir);
  size_t warned = 0;
  for (const std::string& w : unskinned.report.warnings) warned += w.find("JOINTS_0 without WEIGHTS_0; read unskinned") != std::string::npos;
  CHECK(warned == 1);
  for (const uvp::OutputPrimitive& p : unskinned.primitives) {
    CHECK(p.joints.empty());
    CHECK(p.skin == -1);
  }
}

TEST_CASE("convert: a static remesh of a skinned original gets the original's rig: weights, skeleton, animation") {
  // A voxel remesh loses the rig; the original (two bones, weights 1 - x and x, an animation on
  // bone 1) gives it back: every output vertex blends the original's influences at its closest
  // point (linear weights come out exact), the skeleton's nodes join the output's scene, and the
  // animation that moves them comes along.
  const fs::path dir = tempDir("convert-skinned-original");
  TScene orig = twoChartPlane();
  orig.skinned = orig.animated = true;
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"figure_voxel", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_voxel", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result = convertPair(dir);
  for (const std::string& w : result.report.warnings) CHECK_MESSAGE(w.find("not carried") == std::string::npos, w);
  REQUIRE(!result.primitives.empty());
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(p.skin == 0);
    CHECK(p.skinFromOriginal);
    checkLinearWeights(p.positions, p.joints, p.weights);
  }
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    checkRestPlacement(run, back);
    // The joints are the grafted bones, after the remesh's node; the animation moves bone 1.
    CHECK(back.skins[0].joints == std::vector<int>{1, 2});
    REQUIRE(back.animations.size() == 1);
    REQUIRE(back.animations[0].channels.size() == 1);
    CHECK(back.animations[0].channels[0].node == 2);
    for (const uvp::MeshPrimitive& p : back.primitives) {
      CHECK(p.skin == 0);
      checkLinearWeights(p.positions, p.joints, p.weights, positionSlack(run));
    }
  });
  tinygltf::Model file;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), file, err), err);
  REQUIRE(file.nodes.size() == 3);
  CHECK(file.nodes[1].name == "bone0");
  CHECK(file.nodes[1].children == std::vector<int>{2});
  CHECK(file.nodes[2].name == "bone1");
  CHECK(file.nodes[0].skin == 0);
  CHECK(file.scenes.at(0).nodes == std::vector<int>{0, 1});

  // A remesh node with a transform (a renderer would ignore it under a skin, and the validator
  // warns of one): the skinned mesh moves to a root node of its own; the files stay clean.
  TScene placed = rem;
  placed.nodes[0].trs = true;  // identity, but stated
  writeScene(placed, (dir / "remesh.glb").string());
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    checkRestPlacement(run, back);
    CHECK(back.skins[0].joints == std::vector<int>{2, 3});
    for (const uvp::MeshPrimitive& p : back.primitives) {
      CHECK(p.node == 1);
      checkLinearWeights(p.positions, p.joints, p.weights, positionSlack(run));
    }
  });
  tinygltf::Model moved;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), moved, err), err);
  REQUIRE(moved.nodes.size() == 4);
  CHECK(moved.nodes[0].mesh == -1);
  CHECK(moved.nodes[1].name == moved.nodes[0].name);
  CHECK(moved.nodes[1].skin == 0);
  CHECK(moved.nodes[1].translation.empty());

  // With a skin of its own, the remesh keeps it, and the original's is said not to come through.
  rem.skinned = true;
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult own = convertPair(dir);
  for (const uvp::OutputPrimitive& p : own.primitives) CHECK(!p.skinFromOriginal);
  const std::string scene = (dir / "scene.glb").string();
  CHECK(std::count(own.report.warnings.begin(), own.report.warnings.end(),
                   scene + ": 1 skin (JOINTS_0 / WEIGHTS_0 on 2 primitives) not carried: no remesh primitive lies on its "
                           "skinned parts alone, or the remesh has its own") == 1);
  CHECK(std::count(own.report.warnings.begin(), own.report.warnings.end(),
                   scene + ": 1 animation not carried: the output takes the remesh's scene") == 1);
}

// Six bones, every one weighing on every point of the plane: w_k(x, y) = (1 + a_k x + b_k y) / 6,
// linear (so blends reproduce them exactly) and summing to 1; JOINTS_0 / WEIGHTS_0 hold bones
// 0-3, JOINTS_1 / WEIGHTS_1 bones 4 and 5. Bones at the origin (1-5 children of 0), identity inverse
// bind matrices.
const double kSixA[6] = {0.5, -0.5, 0.3, -0.3, 0.2, -0.2}, kSixB[6] = {0.2, 0.2, -0.4, 0.1, -0.3, 0.2};
double sixWeight(int k, const glm::vec3& p) { return (1.0 + kSixA[k] * p.x + kSixB[k] * p.y) / 6.0; }

void addSixBoneSkin(const fs::path& file) {
  tinygltf::Model model;
  std::string err;
  REQUIRE_MESSAGE(loadModel(file.string(), model, err), err);
  std::vector<unsigned char>& data = model.buffers.at(0).data;
  auto append = [&](const void* bytes, size_t size, int componentType, size_t count, int type) {
    while (data.size() % 4) data.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = size;
    data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
    model.bufferViews.push_back(view);
    tinygltf::Accessor accessor;
    accessor.bufferView = int(model.bufferViews.size() - 1);
    accessor.componentType = componentType;
    accessor.count = count;
    accessor.type = type;
    model.accessors.push_back(accessor);
    return int(model.accessors.size() - 1);
  };
  tinygltf::Skin skin;  // bone 0 the root, bones 1-5 its children
  for (int b = 0; b < 6; ++b) {
    tinygltf::Node bone;
    bone.name = "bone" + std::to_string(b);
    skin.joints.push_back(int(model.nodes.size()));
    if (b == 0) model.scenes.at(0).nodes.push_back(int(model.nodes.size()));
    model.nodes.push_back(bone);
  }
  for (int b = 1; b < 6; ++b) model.nodes[size_t(skin.joints[0])].children.push_back(skin.joints[size_t(b)]);
  model.skins.push_back(skin);
  model.nodes.at(0).skin = 0;
  for (tinygltf::Primitive& prim : model.meshes.at(size_t(model.nodes.at(0).mesh)).primitives) {
    // (copied out before `append` grows the arrays these would point into)
    const tinygltf::Accessor pa = model.accessors.at(size_t(prim.attributes.at("POSITION")));
    const tinygltf::BufferView pv = model.bufferViews.at(size_t(pa.bufferView));
    REQUIRE(pa.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT);
    std::vector<glm::vec3> positions(pa.count);
    std::memcpy(positions.data(), data.data() + pv.byteOffset + pa.byteOffset, pa.count * sizeof(glm::vec3));
    std::vector<unsigned char> j0(pa.count * 4), j1(pa.count * 4, 0);
    std::vector<float> w0(pa.count * 4), w1(pa.count * 4, 0.0f);
    for (size_t v = 0; v < pa.count; ++v) {
      for (int k = 0; k < 4; ++k) j0[4 * v + size_t(k)] = (unsigned char)k, w0[4 * v + size_t(k)] = float(sixWeight(k, positions[v]));
      for (int k = 0; k < 2; ++k) j1[4 * v + size_t(k)] = (unsigned char)(4 + k), w1[4 * v + size_t(k)] = float(sixWeight(4 + k, positions[v]));
    }
    prim.attributes["JOINTS_0"] = append(j0.data(), j0.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, pa.count, TINYGLTF_TYPE_VEC4);
    prim.attributes["WEIGHTS_0"] = append(w0.data(), w0.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, pa.count, TINYGLTF_TYPE_VEC4);
    prim.attributes["JOINTS_1"] = append(j1.data(), j1.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, pa.count, TINYGLTF_TYPE_VEC4);
    prim.attributes["WEIGHTS_1"] = append(w1.data(), w1.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, pa.count, TINYGLTF_TYPE_VEC4);
  }
  tinygltf::TinyGLTF gltf;
  REQUIRE(gltf.WriteGltfSceneToFile(&model, file.string(), true, true, false, true));
}

// Every vertex weighs each of the six bones as sixWeight says (within `slack` of its position).
template <typename P>
void checkSixBones(const P& p, double slack) {
  REQUIRE(p.joints.size() == p.positions.size());
  REQUIRE(p.joints1.size() == p.positions.size());
  REQUIRE(p.weights1.size() == p.positions.size());
  for (size_t v = 0; v < p.positions.size(); ++v) {
    double on[6] = {0, 0, 0, 0, 0, 0}, total = 0;
    for (int k = 0; k < 8; ++k) {
      const uint16_t joint = k < 4 ? p.joints[v][k] : p.joints1[v][k - 4];
      const float weight = k < 4 ? p.weights[v][k] : p.weights1[v][k - 4];
      REQUIRE(joint < 6);
      on[joint] += weight;
      total += weight;
      if (weight == 0.0f) CHECK(joint == 0);
    }
    CHECK(total == doctest::Approx(1.0).epsilon(1e-6));
    for (int b = 0; b < 6; ++b) CHECK(std::abs(on[b] - sixWeight(b, p.positions[v])) <= 1e-6 + 0.1 * slack);
  }
}

TEST_CASE("convert: an original's EXT_mesh_gpu_instancing instances are each a surface the remesh can lie on") {
  // An original with one part drawn twice by GPU instancing (at x = 0 and x = 2); the remesher
  // saw both copies as geometry, so the remesh has two. Each copy finds its surface and its UVs.
  // (Read at its node's transform only, the second copy had none near it.)
  const fs::path dir = tempDir("convert-gpu-instances");
  TScene orig;
  orig.materials = 1;
  orig.instanced = true;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(6, 6, 0, 0, 1, 1), true, 0)}}};
  orig.nodes = {{"part", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"part_remesh", {toPrim(grid(9, 7, 0, 0, 1, 1), false)}}, {"part_remesh.001", {toPrim(grid(9, 7, 2, 0, 1, 1), false)}}};
  rem.nodes = {{"part_remesh", 0}, {"part_remesh.001", 1}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::LoadedScene plain, expanded;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), {}, plain).ok());
  uvp::LoadOptions expand;
  expand.expandGpuInstances = true;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), expand, expanded).ok());
  CHECK(plain.primitives.size() == 1);
  REQUIRE(expanded.primitives.size() == 2);
  CHECK(expanded.primitives[1].gpuInstance == 1);
  CHECK(expanded.primitives[1].label() == "node 'part' instance 1 mesh 'Mesh_0' primitive 0");
  for (const glm::vec3& v : expanded.primitives[1].positions) CHECK(v.x >= 2.0f - 1e-6f);

  uvp::ConvertResult result = convertPair(dir);
  for (const std::string& w : result.report.warnings) CHECK_MESSAGE(w.find("without UVs") == std::string::npos, w);
  REQUIRE(result.report.qualityMeasured);
  CHECK(result.report.quality.shareOver1 == 0.0);
  size_t onSecond = 0;
  for (const uvp::OutputPrimitive& p : result.primitives) {
    REQUIRE(p.uvs.size() == p.positions.size());
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const glm::dvec3 at(p.positions[v].x - (p.positions[v].x > 1.5f ? 2.0 : 0.0), p.positions[v].y, p.positions[v].z);
      const glm::dvec2 want = planeUV(at);
      CHECK(std::abs(p.uvs[v].x - want.x) < 1e-5);
      CHECK(std::abs(p.uvs[v].y - want.y) < 1e-5);
      onSecond += p.positions[v].x > 1.5f;
    }
  }
  CHECK(onSecond > 0);
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) { CHECK(back.primitives.size() == 2); });

  // Instancing the reader cannot use (attributes of different counts) reads the node alone, with a warning.
  tinygltf::Model model;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "scene.glb").string(), model, err), err);
  tinygltf::Value::Object attributes = model.nodes.at(0).extensions.at("EXT_mesh_gpu_instancing").Get("attributes").Get<tinygltf::Value::Object>();
  const float one[3] = {1, 1, 1};
  std::vector<unsigned char>& data = model.buffers.at(0).data;
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = data.size();
  view.byteLength = sizeof one;
  data.insert(data.end(), reinterpret_cast<const unsigned char*>(one), reinterpret_cast<const unsigned char*>(one) + sizeof one);
  model.bufferViews.push_back(view);
  tinygltf::Accessor scale;
  scale.bufferView = int(model.bufferViews.size() - 1);
  scale.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  scale.count = 1;
  scale.type = TINYGLTF_TYPE_VEC3;
  model.accessors.push_back(scale);
  attributes["SCALE"] = tinygltf::Value(int(model.accessors.size() - 1));
  tinygltf::Value::Object ext;
  ext["attributes"] = tinygltf::Value(std::move(attributes));
  model.nodes.at(0).extensions["EXT_mesh_gpu_instancing"] = tinygltf::Value(std::move(ext));
  model.extensionsRequired.push_back("EXT_mesh_gpu_instancing");  // (required: still read)
  tinygltf::TinyGLTF gltf;
  REQUIRE(gltf.WriteGltfSceneToFile(&model, (dir / "broken.glb").string(), true, true, false, true));
  uvp::LoadedScene broken;
  REQUIRE(uvp::loadScene((dir / "broken.glb").string(), expand, broken).ok());
  CHECK(broken.primitives.size() == 1);
  CHECK(std::count(broken.warnings.begin(), broken.warnings.end(),
                   (dir / "broken.glb").string() +
                       ": node 0: EXT_mesh_gpu_instancing: its attributes have different counts; read at the node's own "
                       "transform only") == 1);
}

TEST_CASE("convert: six influences per vertex (JOINTS_1 / WEIGHTS_1) come through, from the remesh or the original") {
  // Characters exported with up to 8 influences per vertex: the second set is read, blended with
  // the first (the eight largest kept), and written where some vertex has more than four. Linear
  // weights come out exact; the files validate (the validator checks that both sets sum to 1).
  const fs::path dir = tempDir("convert-six-bones");
  writeScene(twoChartPlane(), (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"figure_lod1", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_lod1", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  addSixBoneSkin(dir / "remesh.glb");
  uvp::LoadedScene read;
  REQUIRE(uvp::loadScene((dir / "remesh.glb").string(), {}, read).ok());
  REQUIRE(read.primitives.size() == 1);
  checkSixBones(read.primitives[0], 0.0);
  uvp::ConvertResult result = convertPair(dir);
  for (const std::string& w : result.report.warnings) CHECK_MESSAGE(w.find("not carried") == std::string::npos, w);
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(!p.skinFromOriginal);
    checkSixBones(p, 0.0);
  }
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    for (const uvp::MeshPrimitive& p : back.primitives) checkSixBones(p, positionSlack(run));
  });
  {
    // A third set (JOINTS_2 / WEIGHTS_2: a fifth of every vertex on bone 0, the two sets read
    // scaled to 0.8): it is left out with a warning, and what is read sums to 1 again, which
    // gives back the six linear weights.
    tinygltf::Model model;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / "remesh.glb").string(), model, err), err);
    tinygltf::Primitive& prim = model.meshes.at(0).primitives.at(0);
    std::vector<unsigned char>& data = model.buffers.at(0).data;
    const size_t count = model.accessors.at(size_t(prim.attributes.at("WEIGHTS_0"))).count;
    for (const char* name : {"WEIGHTS_0", "WEIGHTS_1"}) {
      const tinygltf::Accessor a = model.accessors.at(size_t(prim.attributes.at(name)));
      const tinygltf::BufferView v = model.bufferViews.at(size_t(a.bufferView));
      float* w = reinterpret_cast<float*>(data.data() + v.byteOffset + a.byteOffset);
      for (size_t i = 0; i < 4 * a.count; ++i) w[i] *= 0.8f;
    }
    std::vector<unsigned char> j2(count * 4, 0);
    std::vector<float> w2(count * 4, 0.0f);
    for (size_t v = 0; v < count; ++v) w2[4 * v] = 0.2f;
    for (int k = 0; k < 2; ++k) {
      while (data.size() % 4) data.push_back(0);
      tinygltf::BufferView view;
      view.buffer = 0;
      view.byteOffset = data.size();
      const unsigned char* bytes = k == 0 ? j2.data() : reinterpret_cast<const unsigned char*>(w2.data());
      view.byteLength = k == 0 ? j2.size() : w2.size() * 4;
      data.insert(data.end(), bytes, bytes + view.byteLength);
      model.bufferViews.push_back(view);
      tinygltf::Accessor accessor;
      accessor.bufferView = int(model.bufferViews.size() - 1);
      accessor.componentType = k == 0 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE : TINYGLTF_COMPONENT_TYPE_FLOAT;
      accessor.count = count;
      accessor.type = TINYGLTF_TYPE_VEC4;
      model.accessors.push_back(accessor);
      prim.attributes[k == 0 ? "JOINTS_2" : "WEIGHTS_2"] = int(model.accessors.size() - 1);
    }
    tinygltf::TinyGLTF gltf;
    REQUIRE(gltf.WriteGltfSceneToFile(&model, (dir / "third.glb").string(), true, true, false, true));
    uvp::LoadedScene third;
    REQUIRE(uvp::loadScene((dir / "third.glb").string(), {}, third).ok());
    REQUIRE(third.primitives.size() == 1);
    checkSixBones(third.primitives[0], 0.0);
    std::vector<uvp::OutputPrimitive> none;
    const std::vector<std::string> warned = uvp::notCarried(uvp::LoadedScene{}, third, none);
    CHECK(std::count(warned.begin(), warned.end(),
                     (dir / "third.glb").string() + ": JOINTS_2 / WEIGHTS_2 and on (influences beyond 8) of 1 primitive not carried") == 1);
  }

  // The same skin on the original, a static remesh: the original's six influences.
  writeScene(rem, (dir / "remesh.glb").string());
  addSixBoneSkin(dir / "scene.glb");
  uvp::ConvertResult fromOriginal = convertPair(dir);
  for (const uvp::OutputPrimitive& p : fromOriginal.primitives) {
    CHECK(p.skinFromOriginal);
    checkSixBones(p, 0.0);
  }
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    for (const uvp::MeshPrimitive& p : back.primitives) checkSixBones(p, positionSlack(run));
  });
}

// The file at `from` with its scene's roots under a new root node at `translation` (a scan
// geo-referenced by its root node), written to `to`.
void placeFarAway(const fs::path& from, const fs::path& to, const glm::dvec3& translation) {
  tinygltf::Model model;
  std::string err;
  REQUIRE_MESSAGE(loadModel(from.string(), model, err), err);
  tinygltf::Node root;
  root.name = "geo_reference";
  root.translation = {translation.x, translation.y, translation.z};
  tinygltf::Scene& scene = model.scenes.at(size_t(std::max(model.defaultScene, 0)));
  root.children = scene.nodes;
  model.nodes.push_back(root);
  scene.nodes = {int(model.nodes.size() - 1)};
  tinygltf::TinyGLTF gltf;
  REQUIRE(gltf.WriteGltfSceneToFile(&model, to.string(), true, true, false, true));
}

// Every POSITION and TEXCOORD_0 value of a float (-noq) output, as stored, in file order.
std::vector<double> storedPositionsAndUVs(const fs::path& file) {
  tinygltf::Model model;
  std::string err;
  REQUIRE_MESSAGE(loadModel(file.string(), model, err), err);
  std::vector<double> out;
  for (const tinygltf::Mesh& mesh : model.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives)
      for (const char* name : {"POSITION", "TEXCOORD_0"}) {
        int comps = 0;
        const std::vector<double> values = readAccessor(model, p.attributes.at(name), comps);
        out.insert(out.end(), values.begin(), values.end());
      }
  return out;
}

TEST_CASE("load: a scene far from the origin is read near itself, at one origin for both files") {
  const fs::path dir = tempDir("load-far-origin");
  writePlaneAndGrid(dir, 6, 9, 7, "plane", "grid", "grid");
  const glm::dvec3 far(5000000.25, -3000000.0, 200.0);
  placeFarAway(dir / "scene.glb", dir / "far_scene.glb", far);
  uvp::LoadedScene near, asIs, nearItself;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), {}, near).ok());
  REQUIRE(uvp::loadScene((dir / "far_scene.glb").string(), {}, asIs).ok());
  uvp::LoadOptions nearScene;
  nearScene.originNearScene = true;
  REQUIRE(uvp::loadScene((dir / "far_scene.glb").string(), nearScene, nearItself).ok());
  CHECK(near.origin == glm::dvec3(0.0));
  CHECK(asIs.origin == glm::dvec3(0.0));
  // The bounds' centre (far + (0.5, 0.5, 0)) on the grid of 2, the power of two at or above
  // their diagonal (1.41).
  CHECK(nearItself.origin == glm::dvec3(5000000.0, -3000000.0, 200.0));
  REQUIRE(nearItself.primitives.size() == 1);
  const uvp::MeshPrimitive &a = near.primitives[0], &b = nearItself.primitives[0], &c = asIs.primitives[0];
  double worstNear = 0, worstAsIs = 0;
  for (size_t v = 0; v < a.positions.size(); ++v) {
    // b's positions are the file's less the origin: the plane moved by (0.25, 0, 0).
    worstNear = std::max(worstNear, glm::length(glm::dvec3(b.positions[v]) - glm::dvec3(a.positions[v]) -
                                                glm::dvec3(0.25, 0, 0)));
    worstAsIs = std::max(worstAsIs, glm::length(glm::dvec3(c.positions[v]) - far - glm::dvec3(a.positions[v])));
  }
  CHECK(worstNear < 1e-7);
  CHECK(worstAsIs > 0.01);  // read as is, on a float grid of 0.5 at 5,000,000
  const glm::dvec3 back = glm::dvec3(b.worldFromLocal * glm::dvec4(0.0, 0.0, 0.0, 1.0)) + nearItself.origin;
  CHECK(glm::length(back - far) < 1e-9);
  // A scene near the origin is read as before.
  uvp::LoadedScene again;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), nearScene, again).ok());
  CHECK(again.origin == glm::dvec3(0.0));
  CHECK(again.primitives[0].positions == a.positions);
  // A given origin is used as it is.
  uvp::LoadOptions given;
  given.origin = glm::dvec3(5000000.0, -3000000.0, 0.0);
  REQUIRE(uvp::loadScene((dir / "far_scene.glb").string(), given, again).ok());
  CHECK(again.origin == given.origin);
  CHECK(std::abs(again.primitives[0].positions[0].z - 200.0f) < 1e-4);
}

TEST_CASE("convert: a pair placed far from the origin (geo-referenced) converts as it does at the origin") {
  // Both files under a root node at (5,000,000, -3,000,000, 200): read in world space as floats,
  // the positions fell on a 0.5 grid there, and the output's geometry and UVs with them (the
  // skinned original below: 70 vertices -> 26, positions off by 0.76, UVs by 0.57). Now the
  // output stores the same numbers as the pair at the origin: plain, with the original's
  // skin, and with its morph targets.
  const glm::dvec3 far(5000000.0, -3000000.0, 200.0);
  auto compareFar = [&](const fs::path& dir) {
    placeFarAway(dir / "scene.glb", dir / "far_scene.glb", far);
    placeFarAway(dir / "remesh.glb", dir / "far_remesh.glb", far);
    CliRun run = convertInDir(dir, "-noq", "scene.glb", "near.glb");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    fs::copy_file(dir / "remesh.glb", dir / "near_remesh.glb", fs::copy_options::overwrite_existing);
    fs::copy_file(dir / "far_remesh.glb", dir / "remesh.glb", fs::copy_options::overwrite_existing);
    run = convertInDir(dir, "-noq", "far_scene.glb", "far.glb");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    const std::vector<double> nearValues = storedPositionsAndUVs(dir / "near.glb"),
                              farValues = storedPositionsAndUVs(dir / "far.glb");
    REQUIRE(nearValues.size() == farValues.size());
    double worst = 0;
    for (size_t i = 0; i < nearValues.size(); ++i) worst = std::max(worst, std::abs(nearValues[i] - farValues[i]));
    CHECK(worst < 1e-6);
    // The far pair's files, every way, pass the validator.
    fs::copy_file(dir / "far_scene.glb", dir / "scene.glb", fs::copy_options::overwrite_existing);
    convertEachWayAndValidate(dir, [](const CliRun&, const uvp::LoadedScene&) {});
  };
  SUBCASE("plain") {
    const fs::path dir = tempDir("convert-far-plain");
    writePlaneAndGrid(dir, 6, 9, 7, "plane", "grid", "grid");
    compareFar(dir);
  }
  SUBCASE("the original's skin") {
    const fs::path dir = tempDir("convert-far-skinned");
    TScene orig = twoChartPlane();
    orig.skinned = orig.animated = true;
    writeScene(orig, (dir / "scene.glb").string());
    TScene rem;
    rem.meshes = {{"figure_voxel", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
    rem.nodes = {{"figure_voxel", 0}};
    writeScene(rem, (dir / "remesh.glb").string());
    compareFar(dir);
  }
  SUBCASE("the original's morph targets") {
    const fs::path dir = tempDir("convert-far-morphed");
    TScene orig = twoChartPlane();
    orig.morphed = true;
    writeScene(orig, (dir / "scene.glb").string());
    TScene rem;
    rem.meshes = {{"figure_voxel", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
    rem.nodes = {{"figure_voxel", 0}};
    writeScene(rem, (dir / "remesh.glb").string());
    compareFar(dir);
  }
}

TEST_CASE("convert: a static remesh of a morphed original gets the original's morph targets, weights and their animation") {
  // A voxel remesh drops blend shapes; the original (one node, two primitives, one target each:
  // a lift of 0.01 x, linear across the surface; mesh default weight 0.25; an animation of the
  // weight and of the node's translation) gives them back: every output vertex blends the
  // original's displacements at its closest point (exact for a linear lift), the mesh keeps the
  // default weight, and the weights channel moves to the output mesh's node. The translation
  // channel moves a node the output does not have: said not carried.
  const fs::path dir = tempDir("convert-morphed-original");
  TScene orig = twoChartPlane();
  orig.morphed = orig.animated = true;
  writeScene(orig, (dir / "scene.glb").string());
  {
    tinygltf::Model model;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / "scene.glb").string(), model, err), err);
    model.meshes.at(0).weights = {0.25};
    tinygltf::TinyGLTF gltf;
    REQUIRE(gltf.WriteGltfSceneToFile(&model, (dir / "scene.glb").string(), true, true, false, true));
  }
  TScene rem;
  rem.meshes = {{"figure_voxel", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_voxel", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result = convertPair(dir);
  const std::string scene = (dir / "scene.glb").string();
  const std::vector<std::string> expected = {
      scene + ": 1 animation channel not carried (only those that move the skeleton the output is bound to, or the "
              "morph weights it carries, are)"};
  CHECK(result.report.warnings == expected);
  REQUIRE(!result.primitives.empty());
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(p.morphFromOriginalNode == 0);
    REQUIRE(p.morphPositions.size() == 1);
    REQUIRE(p.morphPositions[0].size() == p.positions.size());
    for (size_t v = 0; v < p.positions.size(); ++v) {
      CHECK(p.morphPositions[0][v].x == 0.0f);
      CHECK(p.morphPositions[0][v].y == 0.0f);
      CHECK(p.morphPositions[0][v].z == doctest::Approx(0.01 * p.positions[v].x).epsilon(1e-5));
    }
  }
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    CHECK(run.stderrText.find("warning: " + expected[0]) != std::string::npos);
    REQUIRE(back.animations.size() == 1);
    REQUIRE(back.animations[0].channels.size() == 1);
    CHECK(back.animations[0].channels[0].path == "weights");
    CHECK(back.animations[0].samplers[0].output == std::vector<float>{0, 1});
    for (const uvp::MeshPrimitive& p : back.primitives) {
      REQUIRE(p.morphPositions.size() == 1);
      for (size_t v = 0; v < p.positions.size(); ++v)
        CHECK(std::abs(p.morphPositions[0][v].z - 0.01f * p.positions[v].x) < 2e-6f);
    }
  });
  for (const char* name : {"out.glb", "outnoq.glb"}) {
    CAPTURE(name);
    tinygltf::Model file;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / name).string(), file, err), err);
    REQUIRE(file.meshes.size() == 1);
    CHECK(file.meshes[0].weights == std::vector<double>{0.25});
    REQUIRE(file.animations.size() == 1);
    REQUIRE(file.animations[0].channels.size() == 1);
    CHECK(file.nodes.at(size_t(file.animations[0].channels[0].target_node)).mesh == 0);
  }

  // Skinned as well, under a remesh node with a transform: the skinned mesh moves to a root node
  // of its own (see the skinned original's test), and its morph weights and their channel go with it.
  TScene rigged = orig;
  rigged.skinned = true;
  rigged.animated = false;
  writeScene(rigged, (dir / "rigged.glb").string());
  TScene placed = rem;
  placed.nodes[0].trs = true;
  writeScene(placed, (dir / "remesh.glb").string());
  {
    tinygltf::Model model;
    std::string err;
    REQUIRE_MESSAGE(loadModel((dir / "scene.glb").string(), model, err), err);
    tinygltf::Model skinnedModel;
    REQUIRE_MESSAGE(loadModel((dir / "rigged.glb").string(), skinnedModel, err), err);
    skinnedModel.meshes.at(0).weights = {0.25};
    // The weight animation of the first file, on the skinned copy's mesh node.
    const tinygltf::Animation& a = model.animations.at(0);
    tinygltf::Animation weights;
    for (const tinygltf::AnimationChannel& c : a.channels)
      if (c.target_path == "weights") {
        const tinygltf::AnimationSampler& sampler = a.samplers.at(size_t(c.sampler));
        tinygltf::AnimationSampler copy = sampler;
        for (int* accessor : {&copy.input, &copy.output}) {
          const tinygltf::Accessor& from = model.accessors.at(size_t(*accessor));
          const tinygltf::BufferView& view = model.bufferViews.at(size_t(from.bufferView));
          std::vector<unsigned char>& data = skinnedModel.buffers.at(0).data;
          while (data.size() % 4) data.push_back(0);
          tinygltf::BufferView to = view;
          to.byteOffset = data.size();
          const unsigned char* bytes = model.buffers.at(0).data.data() + view.byteOffset;
          data.insert(data.end(), bytes, bytes + view.byteLength);
          skinnedModel.bufferViews.push_back(to);
          tinygltf::Accessor acc = from;
          acc.bufferView = int(skinnedModel.bufferViews.size() - 1);
          skinnedModel.accessors.push_back(acc);
          *accessor = int(skinnedModel.accessors.size() - 1);
        }
        weights.samplers.push_back(copy);
        tinygltf::AnimationChannel channel = c;
        channel.sampler = 0;
        weights.channels.push_back(channel);
      }
    REQUIRE(weights.channels.size() == 1);
    skinnedModel.animations.push_back(weights);
    tinygltf::TinyGLTF gltf;
    REQUIRE(gltf.WriteGltfSceneToFile(&skinnedModel, (dir / "rigged.glb").string(), true, true, false, true));
  }
  convertEachWayAndValidate(dir, [&](const CliRun&, const uvp::LoadedScene& back) {
    REQUIRE(back.primitives.size() >= 1);
    for (const uvp::MeshPrimitive& p : back.primitives) {
      CHECK(p.node == 1);  // the holder, after the remesh's node
      CHECK(p.skin == 0);
      CHECK(p.morphPositions.size() == 1);
    }
    REQUIRE(back.animations.size() == 1);
    REQUIRE(back.animations[0].channels.size() == 1);
    CHECK(back.animations[0].channels[0].node == 1);
    CHECK(back.animations[0].channels[0].path == "weights");
  }, "rigged.glb");

  // With targets of its own, the remesh keeps them, and the original's are said not to come through.
  rem.morphed = true;
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult own = convertPair(dir);
  for (const uvp::OutputPrimitive& p : own.primitives) CHECK(p.morphFromOriginalNode == -1);
  CHECK(std::count(own.report.warnings.begin(), own.report.warnings.end(),
                   scene + ": morph targets of 2 primitives not carried") == 1);

  // One mesh has one set of targets: two output primitives of one node carrying different ones
  // keep the first's.
  std::vector<uvp::OutputPrimitive> outputs(2);
  for (size_t i = 0; i < 2; ++i) {
    outputs[i].remeshNode = 0;
    outputs[i].positions = {glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)};
    outputs[i].morphPositions.assign(1, std::vector<glm::vec3>(3, glm::vec3(0.0f)));
    outputs[i].morphFromOriginalNode = int(i) - 1;  // the remesh's, then an original node's
  }
  std::vector<std::string> warnings;
  uvp::detail::agreeOnMorphTargets(outputs, "r.glb", warnings);
  CHECK(outputs[0].morphPositions.size() == 1);
  CHECK(outputs[1].morphPositions.empty());
  CHECK(outputs[1].morphFromOriginalNode == -1);
  CHECK(warnings == std::vector<std::string>{"r.glb: node 0: its primitives have, or lie on parts with, different morph "
                                             "targets; only the first's are carried (one mesh has one set)"});
}

TEST_CASE("convert: a skinned mesh is placed where its skin draws it at rest, not by its node's transform") {
  // glTF: a renderer ignores the transform of a node holding a skinned mesh; at rest it draws
  // each vertex at joint world transform x inverse bind matrix x position. A skinned original
  // whose node says "5 units along x" is drawn on the unit plane, where the remesh lies: the
  // reader places it there, and the UVs come across. Before, the node transform placed it 5 units
  // off the remesh, and no UV could be transferred.
  const fs::path dir = tempDir("convert-skin-rest");
  TScene orig = twoChartPlane();
  orig.skinned = true;
  orig.nodes[0].trs = true;
  orig.nodes[0].t = glm::dvec3(5, 0, 0);
  writeScene(orig, (dir / "scene.glb").string());
  uvp::LoadedScene read;
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), {}, read).ok());
  REQUIRE(read.skins.size() == 1);
  CHECK(read.skins[0].restUniform);
  CHECK(read.skins[0].worldFromBind == glm::dmat4(1.0));
  CHECK(read.warnings.empty());
  for (const uvp::MeshPrimitive& p : read.primitives) {
    CHECK(p.worldFromLocal == glm::dmat4(1.0));
    for (const glm::vec3& v : p.positions) CHECK(v.x <= 1.0f);
  }
  TScene rem;
  rem.meshes = {{"figure_voxel", {toPrim(grid(7, 5, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"figure_voxel", 0}};
  writeScene(rem, (dir / "remesh.glb").string());
  uvp::ConvertResult result = convertPair(dir);
  REQUIRE(result.report.qualityMeasured);
  CHECK(result.report.quality.shareOver1 == 0.0);
  for (const uvp::OutputPrimitive& p : result.primitives) {
    CHECK(p.skinFromOriginal);
    checkLinearWeights(p.positions, p.joints, p.weights);
  }
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    checkRestPlacement(run, back);
    for (const uvp::MeshPrimitive& p : back.primitives)
      checkLinearWeights(p.positions, p.joints, p.weights, positionSlack(run));
  });

  // Our quantized output with the dequantization also on the skinned node, as gltfpack writes
  // it (for viewers that do not skin): read back in the same place (the node's transform is
  // still ignored; the inverse bind matrices hold the dequantization).
  tinygltf::Model packed;
  std::string err;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), packed, err), err);
  const double step = 1.0 / 16383;
  packed.nodes.at(0).scale = {step, step, step};
  tinygltf::TinyGLTF gltf;
  REQUIRE(gltf.WriteGltfSceneToFile(&packed, (dir / "packed.glb").string(), true, true, false, true));
  uvp::LoadedScene asOut, asPacked;
  REQUIRE(uvp::loadScene((dir / "out.glb").string(), {}, asOut).ok());
  REQUIRE(uvp::loadScene((dir / "packed.glb").string(), {}, asPacked).ok());
  REQUIRE(asOut.primitives.size() == asPacked.primitives.size());
  for (size_t i = 0; i < asOut.primitives.size(); ++i) CHECK(asOut.primitives[i].positions == asPacked.primitives[i].positions);

  // A helper joint no vertex follows (at x = 3, its inverse bind matrix the identity) does not
  // make the file posed: only the joints the mesh weights place it.
  orig.nodes[0].trs = false;
  writeScene(orig, (dir / "scene.glb").string());
  tinygltf::Model helped;
  REQUIRE_MESSAGE(loadModel((dir / "scene.glb").string(), helped, err), err);
  REQUIRE(helped.skins.size() == 1);
  {
    tinygltf::Node helper;
    helper.name = "helper";
    helper.translation = {3, 0, 0};
    helped.nodes.push_back(helper);
    helped.scenes.at(0).nodes.push_back(int(helped.nodes.size() - 1));
    helped.skins[0].joints.push_back(int(helped.nodes.size() - 1));
    const float ibm[48] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1, 0, 0, 1,
                           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    std::vector<unsigned char>& data = helped.buffers.at(0).data;
    while (data.size() % 4) data.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = sizeof ibm;
    data.insert(data.end(), reinterpret_cast<const unsigned char*>(ibm), reinterpret_cast<const unsigned char*>(ibm) + sizeof ibm);
    helped.bufferViews.push_back(view);
    tinygltf::Accessor matrices;
    matrices.bufferView = int(helped.bufferViews.size() - 1);
    matrices.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    matrices.count = 3;
    matrices.type = TINYGLTF_TYPE_MAT4;
    helped.accessors.push_back(matrices);
    helped.skins[0].inverseBindMatrices = int(helped.accessors.size() - 1);
  }
  REQUIRE(gltf.WriteGltfSceneToFile(&helped, (dir / "helped.glb").string(), true, true, false, true));
  REQUIRE(uvp::loadScene((dir / "helped.glb").string(), {}, read).ok());
  REQUIRE(read.skins.size() == 1);
  CHECK(read.skins[0].joints.size() == 3);
  CHECK(read.skins[0].restUniform);
  CHECK(read.skins[0].worldFromBind == glm::dmat4(1.0));
  CHECK(read.warnings.empty());

  // A posed file (bone 1 moved to x = 2, its inverse bind matrix still undoing x = 1): the joints
  // disagree on where the mesh is, so it is placed by its node transform, with a warning; the
  // output keeps that skin's positions as floats (their dequantization could not go into its
  // matrices), and stays valid.
  tinygltf::Model posed;
  REQUIRE_MESSAGE(loadModel((dir / "scene.glb").string(), posed, err), err);
  REQUIRE(posed.nodes.size() == 3);
  REQUIRE(posed.nodes[2].name == "bone1");
  posed.nodes[2].translation = {2, 0, 0};
  REQUIRE(gltf.WriteGltfSceneToFile(&posed, (dir / "scene.glb").string(), true, true, false, true));
  REQUIRE(uvp::loadScene((dir / "scene.glb").string(), {}, read).ok());
  REQUIRE(read.skins.size() == 1);
  CHECK(!read.skins[0].restUniform);
  const std::string scene = (dir / "scene.glb").string();
  CHECK(std::count(read.warnings.begin(), read.warnings.end(),
                   scene + ": skin 0: its joints at rest do not all undo their inverse bind matrices the same way (a posed "
                           "file); its meshes are placed by their node transforms") == 1);
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    REQUIRE(back.skins.size() == 1);
    CHECK(!back.skins[0].restUniform);
    // (Draco's quantization needs no matrix: its decoder restores float positions.)
    for (const uvp::MeshPrimitive& p : back.primitives)
      checkLinearWeights(p.positions, p.joints, p.weights, run.setting == "--draco" ? kHalfStep : 0.0);
  });
  tinygltf::Model posedOut;
  REQUIRE_MESSAGE(loadModel((dir / "out.glb").string(), posedOut, err), err);
  for (const tinygltf::Primitive& p : posedOut.meshes.at(0).primitives)
    CHECK(posedOut.accessors.at(size_t(p.attributes.at("POSITION"))).componentType == TINYGLTF_COMPONENT_TYPE_FLOAT);
}

TEST_CASE("convert: an original primitive without TEXCOORD_0 whose material has no texture gets its material without UVs") {
  // A textured left half and a plain-colour right half (no TEXCOORD_0, a material with no
  // texture); the remesher merged them.
  const fs::path dir = tempDir("convert-plain-part");
  TScene orig;
  orig.materials = 1;
  orig.plainMaterials = 1;
  orig.meshes = {{"Mesh_0", {toPrim(uvPlane(4, 8, 0, 0, 0.5, 1), true, 0), toPrim(uvPlane(4, 8, 0.5, 0, 0.5, 1), false, 1)}}};
  orig.nodes = {{"<MS3DRoot>", 0}};
  writeScene(orig, (dir / "scene.glb").string());
  TScene rem;
  rem.meshes = {{"src.008", {toPrim(grid(11, 7, 0, 0, 1, 1), false)}}};
  rem.nodes = {{"remesh", 0}};
  writeScene(rem, (dir / "remesh.glb").string());

  uvp::ConvertResult result;
  const uvp::Status s = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, result);
  REQUIRE_MESSAGE(s.ok(), s.message);
  size_t warned = 0;
  for (const std::string& w : result.report.warnings)
    warned += w.find("primitive 1 has no TEXCOORD_0 (its material 'plain0' samples no texture with it): the remesh "
                     "triangles over it get that material and no UVs") != std::string::npos;
  CHECK(warned == 1);
  REQUIRE(result.primitives.size() == 2);
  REQUIRE(result.report.primitives.size() == 1);
  REQUIRE(result.report.primitives[0].outputs.size() == 2);
  REQUIRE(result.sampleErrors.size() == 2);
  for (size_t k = 0; k < 2; ++k) {
    const uvp::OutputPrimitive& p = result.primitives[k];
    CAPTURE(p.material);
    const uvp::OutputReport& o = result.report.primitives[0].outputs[k];
    for (size_t t = 0; t < p.indices.size(); t += 3) {
      const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]], c = p.positions[p.indices[t + 2]];
      if (glm::length(glm::cross(b - a, c - a)) < 1e-9) continue;  // slivers have no side
      CHECK(((a.x + b.x + c.x) / 3 < 0.5) == (p.material == 0));
    }
    if (p.material == 0) {  // the textured half: exact UVs, measured
      REQUIRE(p.uvs.size() == p.positions.size());
      for (size_t i = 0; i < p.positions.size(); ++i) {
        const glm::dvec2 want = planeUV(glm::dvec3(p.positions[i]));
        CHECK(std::abs(p.uvs[i].x - want.x) < 1e-4);
        CHECK(std::abs(p.uvs[i].y - want.y) < 1e-4);
      }
      CHECK(o.measuredTriangles == p.indices.size() / 3);
      CHECK(result.sampleErrors[k].size() == 4 * o.measuredTriangles);
    } else {  // the plain half: its material, no UVs, nothing to measure against
      CHECK(p.material == 1);
      CHECK(p.uvs.empty());
      CHECK(p.uvSets.empty());
      CHECK(o.triangles > 0);
      CHECK(o.measuredTriangles == 0);
      CHECK(result.sampleErrors[k].empty());
    }
  }
  CHECK(result.report.quality.samples == result.sampleErrors[0].size() + result.sampleErrors[1].size());
  CHECK(result.report.quality.max < 0.01);

  // Through the CLI: exit 0, the warning, and a file the validator passes (the plain part's
  // primitive has no TEXCOORD_0 and needs none).
  convertEachWayAndValidate(dir, [&](const CliRun& run, const uvp::LoadedScene& back) {
    CHECK(run.stderrText.find("has no TEXCOORD_0") != std::string::npos);
    REQUIRE(back.primitives.size() == 2);
    for (const uvp::MeshPrimitive& b : back.primitives) CHECK(b.uvs.empty() == (b.material == 1));
  });
  // With a report and a preview too (the preview draws the textured half; the plain half has
  // no samples).
  {
    CliRun run = convertInDir(dir, "--report " + uvp_test::shellQuote((dir / "rep.json").string()) + " --preview " +
                                       uvp_test::shellQuote((dir / "prev.png").string()),
                              "scene.glb", "out_rp.glb");
    REQUIRE_MESSAGE(run.exitCode == 0, run.stderrText);
    CHECK(fs::file_size(dir / "prev.png") > 0);
    std::ifstream in(dir / "rep.json");
    const std::string report((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(report.find("\"measured_triangles\": 0") != std::string::npos);
  }

  // The same plain half with a textured material (one that samples TEXCOORD_0) is broken input.
  orig.meshes[0].prims[1].material = 0;
  writeScene(orig, (dir / "scene.glb").string());
  uvp::ConvertResult broken;
  const uvp::Status b = uvp::convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, broken);
  CHECK(b.kind == uvp::ErrorKind::InvalidInput);
  CHECK(b.message.find("primitive 1 has no TEXCOORD_0, which its material 'material0' samples a texture with") != std::string::npos);
  CliRun run = convertInDir(dir, "", "scene.glb", "broken.glb");
  CHECK(run.exitCode == 2);
  CHECK(!fs::exists(dir / "broken.glb"));
}

// =============================================================================================
// The CLI: options and exit codes.

TEST_CASE("cli: exit codes and one-line errors and no output left behind on failure") {
  const fs::path dir = tempDir("cli-exit-codes");
  writePlaneAndGrid(dir, 4, 5, 5, "<MS3DRoot>", "src", "remesh");
  { std::ofstream(dir / "garbage.glb") << "this is not a glTF file at all"; }
  const std::string scene = uvp_test::shellQuote((dir / "scene.glb").string()), remesh = uvp_test::shellQuote((dir / "remesh.glb").string());
  const std::string out = uvp_test::shellQuote((dir / "out.glb").string());
  const std::vector<std::string> before = filesIn(dir);

  struct Case { const char* what; std::string args; int code; };
  const std::vector<Case> cases = {
      {"missing input file", uvp_test::shellQuote((dir / "missing.glb").string()) + " " + remesh + " -o " + out, 2},
      {"missing remesh file", scene + " " + uvp_test::shellQuote((dir / "missing.glb").string()) + " -o " + out, 2},
      {"garbage input", uvp_test::shellQuote((dir / "garbage.glb").string()) + " " + remesh + " -o " + out, 2},
      {"garbage remesh", scene + " " + uvp_test::shellQuote((dir / "garbage.glb").string()) + " -o " + out, 2},
      {"unknown option", scene + " " + remesh + " -o " + out + " --frobnicate", 1},
      {"missing -o", scene + " " + remesh, 1},
      {"-o without a value", scene + " " + remesh + " -o", 1},
      {"one input only", scene + " -o " + out, 1},
      {"three inputs", scene + " " + remesh + " " + remesh + " -o " + out, 1},
      {"bad method", scene + " " + remesh + " -o " + out + " --method fast", 1},
      {"bad seams", scene + " " + remesh + " -o " + out + " --seams maybe", 1},
      {"bad fit", scene + " " + remesh + " -o " + out + " --fit l3", 1},
      {"negative threads", scene + " " + remesh + " -o " + out + " --threads -1", 1},
      {"fractional threads", scene + " " + remesh + " -o " + out + " --threads 2.5", 1},
      {"threads not a number", scene + " " + remesh + " -o " + out + " --threads many", 1},
      {"negative max distance", scene + " " + remesh + " -o " + out + " --max-distance -0.1", 1},
      {"nan max distance", scene + " " + remesh + " -o " + out + " --max-distance nan", 1},
      {"inf max distance", scene + " " + remesh + " -o " + out + " --max-distance inf", 1},
      {"bad pair", scene + " " + remesh + " -o " + out + " --pair nothing", 1},
      {"pair naming nothing", scene + " " + remesh + " -o " + out + " --pair src=NoSuchMesh", 1},
      {"-v with -q", scene + " " + remesh + " -o " + out + " -v -q", 1},
      {"-vp out of range", scene + " " + remesh + " -o " + out + " -vp 0", 1},
      {"-vt out of range", scene + " " + remesh + " -o " + out + " -vt 40", 1},
      {"-vn not a number", scene + " " + remesh + " -o " + out + " -vn eight", 1},
      {"--overdraw between 0 and 1", scene + " " + remesh + " -o " + out + " --overdraw 0.5", 1},
      {"--overdraw too large", scene + " " + remesh + " -o " + out + " --overdraw 4", 1},
      {"output overwrites an input", scene + " " + remesh + " -o " + remesh, 1},
      {"output into a missing folder", scene + " " + remesh + " -o " + uvp_test::shellQuote((dir / "no/such/dir/out.glb").string()), 4},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    CliRun run = runCli(c.args, dir);
    CHECK(run.exitCode == c.code);
    CHECK(countLines(run.stderrText) == 1);
    CHECK(run.stderrText.rfind("gltf-uvpreserve: ", 0) == 0);
    CHECK(run.stderrText.find("warning") == std::string::npos);
    CHECK(filesIn(dir) == before);  // no output, no temporary file left
  }
  CHECK(fs::file_size(dir / "remesh.glb") > 0);

  // Options that are fine.
  CliRun run = runCli(scene + " " + remesh + " -o " + out +
                          " --method=paper --threads 2 --max-distance 0.5 --fit point --seams off --no-optimize",
                      dir);
  CHECK_MESSAGE(run.exitCode == 0, run.stderrText);
  CHECK(fs::exists(dir / "out.glb"));
  run = runCli(scene + " " + remesh + " -o " + out + " --pair src=Mesh_0 -v", dir);
  CHECK_MESSAGE(run.exitCode == 0, run.stderrText);
  CHECK(run.stderrText.find("(explicit)") != std::string::npos);
  CHECK(run.stderrText.find("times:") != std::string::npos);
  run = runCli(scene + " " + remesh + " -o " + out, dir);
  CHECK(run.exitCode == 0);
  CHECK(countLines(run.stderrText) == 1);  // the summary
  CHECK(run.stderrText.find("-> ") != std::string::npos);
  CHECK(run.stderrText.find(" vertices, ") != std::string::npos);
}

TEST_CASE("cli: --help documents every option with its default and the exit codes and --version works") {
  const fs::path dir = tempDir("cli-help");
  const std::string helpFile = (dir / "help.txt").string();
  int rc = std::system((uvp_test::shellQuote(UVP_CLI) + " --help >" + uvp_test::shellQuote(helpFile) + " 2>&1").c_str());
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 0);
  std::ifstream in(helpFile);
  const std::string help((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* opt : {"-o", "--method", "exact", "paper-scan", "--seams", "cut", "split", "--fit", "l2", "point",
                          "--max-distance", "--threads", "--pair", "--allow-external-uris", "--no-optimize", "-v",
                          "-q", "--help", "--version", "default", "Exit codes"})
    CHECK_MESSAGE(help.find(opt) != std::string::npos, opt);
  for (const char* code : {"0 ", "1 ", "2 ", "3 ", "4 "}) CHECK(help.find(std::string("  ") + code) != std::string::npos);
  rc = std::system((uvp_test::shellQuote(UVP_CLI) + " --version >" + uvp_test::shellQuote(helpFile) + " 2>&1").c_str());
  CHECK(WEXITSTATUS(rc) == 0);
  rc = std::system((uvp_test::shellQuote(UVP_CLI) + " >" + uvp_test::shellQuote(helpFile) + " 2>&1").c_str());
  CHECK(WEXITSTATUS(rc) == 1);
}

// =============================================================================================
// The real remesh pairs.

TEST_CASE("cli: the shared real remesh cases convert and keep materials and image bytes") {
  const std::vector<fs::path> cases = sharedCases();
  if (cases.empty()) {
    MESSAGE("no shared cases in " UVP_SHARED_DIR "/cases: skipped");
    return;
  }
  CHECK(cases.size() == 15);
  const fs::path dir = tempDir("cli-shared-cases");
  for (const fs::path& c : cases) {
    const std::string name = c.filename().string();
    INFO("case " << name);
    const fs::path out = dir / (name + ".glb");
    CliRun run = runCli(uvp_test::shellQuote((c / "scene.glb").string()) + " " + uvp_test::shellQuote((c / "remesh.glb").string()) + " -o " +
                            uvp_test::shellQuote(out.string()),
                        dir);
    CHECK_MESSAGE(run.exitCode == 0, run.stderrText);
    if (run.exitCode != 0) continue;
    CHECK(run.stderrText.find("warning") == std::string::npos);

    tinygltf::Model result, original;
    std::string err;
    REQUIRE_MESSAGE(loadModel(out.string(), result, err), err);
    REQUIRE_MESSAGE(loadModel((c / "scene.glb").string(), original, err), err);
    const auto prims = worldPrims(result);
    REQUIRE(!prims.empty());
    std::set<int> used;
    for (const auto& p : prims) {
      CHECK(p.uvs.size() == p.positions.size());
      CHECK(p.uvCount == p.positions.size());
      for (const auto& uv : p.uvs) {
        if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) { CHECK(std::isfinite(uv.x + uv.y)); break; }
      }
      CHECK(p.material >= 0);
      CHECK(p.material < int(result.materials.size()));
      used.insert(p.material);
    }
    // Every material the original's primitives use comes out (mrfixit: body and head).
    std::set<int> originalUsed;
    for (const auto& p : worldPrims(original)) originalUsed.insert(p.material);
    CHECK(used.size() == originalUsed.size());
    CHECK(result.materials.size() == original.materials.size());
    // Image bytes pass through unchanged.
    REQUIRE(result.images.size() == original.images.size());
    std::multiset<std::vector<unsigned char>> a, b;
    for (const auto& img : original.images) a.insert(imageBytes(original, img));
    for (const auto& img : result.images) b.insert(imageBytes(result, img));
    CHECK(a == b);
    for (const auto& img : original.images) CHECK(!imageBytes(original, img).empty());
  }
}

TEST_CASE("pairing: hands over the index built over each original it measured, and the meter reuses a matching one") {
  std::vector<uvp::MeshPrimitive> originals = {grid(6, 6, 0, 0, 1, 1), grid(6, 6, 5, 0, 1, 1, 0.2)};
  std::vector<uvp::MeshPrimitive> remeshed = {grid(5, 7, 0, 0, 1, 1), grid(7, 5, 5, 0, 1, 1, 0.2)};
  std::vector<std::shared_ptr<const uvp::SurfaceIndex>> indices;
  const auto pairs = uvp::pairPrimitives(originals, remeshed, {}, indices);
  const auto plain = uvp::pairPrimitives(originals, remeshed, {});
  REQUIRE(pairs.size() == plain.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    CHECK(pairs[i].originals == plain[i].originals);
    CHECK(pairs[i].meanDistance == plain[i].meanDistance);
  }
  REQUIRE(indices.size() == 2);
  for (size_t i = 0; i < 2; ++i) {
    REQUIRE(indices[i]);
    CHECK(indices[i]->sameTriangles(originals[i].positions, originals[i].indices));
    CHECK_FALSE(indices[i]->sameTriangles(originals[1 - i].positions, originals[1 - i].indices));
  }
  // A pairing that measured nothing (a remesh primitive without triangles, named explicitly)
  // built nothing.
  uvp::MeshPrimitive empty;
  empty.nodeName = "e";
  uvp::PairingOptions named;
  named.explicitPairs = {{"e", "o"}};
  originals[0].nodeName = "o";
  std::vector<std::shared_ptr<const uvp::SurfaceIndex>> none;
  uvp::pairPrimitives(originals, {empty}, named, none);
  REQUIRE(none.size() == 2);
  CHECK_FALSE(none[0]);
  CHECK_FALSE(none[1]);

  // The meter over a scene of one original primitive takes its index when handed it, and
  // measures exactly what it measures with its own; handed only another surface's, it builds its own.
  uvp::LoadedScene scene;
  scene.primitives = {originals[1]};
  uvp::OutputPrimitive out;
  out.positions = remeshed[1].positions;
  for (auto& p : out.positions) p.z += 0.01f;
  for (const auto& p : out.positions) out.uvs.push_back(glm::vec2((p.x - 5.0f) * 1.01f, p.y * 0.99f));
  out.indices = remeshed[1].indices;
  const std::vector<double> own = uvp::TexelErrorMeter(scene, 1).sampleErrors(out, 1);
  REQUIRE(own.size() == 4 * out.indices.size() / 3);
  CHECK(*std::max_element(own.begin(), own.end()) > 1.0);  // the UVs are off: the errors say something
  CHECK(uvp::TexelErrorMeter(scene, 1, indices).sampleErrors(out, 1) == own);
  CHECK(uvp::TexelErrorMeter(scene, 1, {indices[0]}).sampleErrors(out, 1) == own);
  CHECK(uvp::TexelErrorMeter(scene, 1, {nullptr}).sampleErrors(out, 1) == own);
}
