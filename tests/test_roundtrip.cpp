// Nothing lost (issue 6): everything the converter promises to carry over survives a CLI run:
// the original's materials (with extensions and extras), textures, samplers and images (byte for
// byte) and asset copyright; the remesh's node hierarchy, names, extras, cameras and
// KHR_lights_punctual lights, and an unrelated primitive (written without UVs). And a run that
// fails midway leaves neither the output nor a temporary file.
#include <doctest/doctest.h>
#include <stb/stb_image_write.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<unsigned char>;

uint32_t rd32(const Bytes& b, size_t at) {
  return uint32_t(b[at]) | uint32_t(b[at + 1]) << 8 | uint32_t(b[at + 2]) << 16 | uint32_t(b[at + 3]) << 24;
}

// A GLB document under construction: JSON plus one BIN buffer.
struct Doc {
  json j = json::object();
  Bytes bin;

  int view(const void* data, size_t n) {
    while (bin.size() % 4) bin.push_back(0);
    const size_t at = bin.size();
    bin.insert(bin.end(), static_cast<const unsigned char*>(data), static_cast<const unsigned char*>(data) + n);
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", n}});
    return int(j["bufferViews"].size()) - 1;
  }
  int accessor(const std::vector<float>& v, int comps, const char* type) {
    const int bv = view(v.data(), v.size() * 4);
    json a = {{"bufferView", bv}, {"componentType", 5126}, {"count", v.size() / size_t(comps)}, {"type", type}};
    if (comps == 3) {
      std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
      for (size_t i = 0; i < v.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], v[i]);
        hi[i % 3] = std::max(hi[i % 3], v[i]);
      }
      a["min"] = lo;
      a["max"] = hi;
    }
    j["accessors"].push_back(a);
    return int(j["accessors"].size()) - 1;
  }
  int indices(const std::vector<uint32_t>& v) {
    const int bv = view(v.data(), v.size() * 4);
    j["accessors"].push_back({{"bufferView", bv}, {"componentType", 5125}, {"count", v.size()}, {"type", "SCALAR"}});
    return int(j["accessors"].size()) - 1;
  }
  Bytes glb() {
    while (bin.size() % 4) bin.push_back(0);
    j["buffers"] = json::array({{{"byteLength", bin.size()}}});
    std::string text = j.dump();
    while (text.size() % 4) text += ' ';
    Bytes out;
    auto u32 = [&out](uint32_t v) {
      for (int k = 0; k < 4; ++k) out.push_back((v >> (8 * k)) & 0xFF);
    };
    out.insert(out.end(), {'g', 'l', 'T', 'F'});
    u32(2);
    u32(uint32_t(28 + text.size() + bin.size()));
    u32(uint32_t(text.size()));
    u32(0x4E4F534Au);
    out.insert(out.end(), text.begin(), text.end());
    u32(uint32_t(bin.size()));
    u32(0x004E4942u);
    out.insert(out.end(), bin.begin(), bin.end());
    return out;
  }
};

// A plane grid of n x n quads over [x0, x0 + 1] x [0, 1] at z = 0; UVs = (x - x0, y).
void plane(int n, float x0, std::vector<float>& pos, std::vector<float>& uv, std::vector<uint32_t>& idx) {
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      pos.insert(pos.end(), {x0 + float(x) / n, float(y) / n, 0.0f});
      uv.insert(uv.end(), {float(x) / n, float(y) / n});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      uint32_t a = uint32_t(y * (n + 1) + x), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      idx.insert(idx.end(), {a, b, d, a, d, c});
    }
}

Bytes pngBytes(int w, int h, int seed) {
  std::vector<unsigned char> pixels(size_t(w * h * 3));
  for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<unsigned char>(i * 37 + size_t(seed) * 11);
  Bytes out;
  stbi_write_png_to_func(
      [](void* context, void* data, int size) {
        auto* bytes = static_cast<Bytes*>(context);
        bytes->insert(bytes->end(), static_cast<unsigned char*>(data), static_cast<unsigned char*>(data) + size);
      },
      &out, w, h, 3, pixels.data(), w * 3);
  return out;
}

Bytes imageBytes(const json& doc, const Bytes& bin, size_t image) {
  const json& img = doc["images"][image];
  const json& v = doc["bufferViews"][img["bufferView"].get<size_t>()];
  const size_t at = v.value("byteOffset", size_t(0)), n = v["byteLength"].get<size_t>();
  return Bytes(bin.begin() + long(at), bin.begin() + long(at + n));
}

int runQuiet(const std::string& args, std::string& err, const fs::path& errFile) {
  const int rc = std::system((uvp_test::shellQuote(UVP_CLI) + " " + args + " 2>" + uvp_test::shellQuote(errFile.string()) + " >/dev/null").c_str());
  const Bytes e = uvp_test::readFileBytes(errFile);
  err.assign(e.begin(), e.end());
  fs::remove(errFile);
  return rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::set<std::string> listDir(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

}  // namespace

TEST_CASE("roundtrip: materials, textures, samplers, images, nodes, cameras, lights and extras survive") {
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "roundtrip";
  fs::remove_all(dir);
  fs::create_directories(dir);

  // The original: a textured plane; two images (base colour and emissive), two samplers.
  Doc o;
  o.j["asset"] = {{"version", "2.0"}, {"generator", "roundtrip-original-generator"},
                  {"copyright", "(c) 2024 gltf-uvpreserve tests"}};
  o.j["extensionsUsed"] = {"KHR_texture_transform", "KHR_materials_emissive_strength"};
  std::vector<float> pos, uv;
  std::vector<uint32_t> idx;
  plane(8, 0.0f, pos, uv, idx);
  const int op = o.accessor(pos, 3, "VEC3"), ou = o.accessor(uv, 2, "VEC2"), oi = o.indices(idx);
  const Bytes png0 = pngBytes(16, 8, 1), png1 = pngBytes(4, 4, 2);
  const int iv0 = o.view(png0.data(), png0.size()), iv1 = o.view(png1.data(), png1.size());
  o.j["images"] = json::array({{{"bufferView", iv0}, {"mimeType", "image/png"}, {"name", "base"}},
                               {{"bufferView", iv1}, {"mimeType", "image/png"}, {"name", "glow"}}});
  o.j["samplers"] = json::array({{{"magFilter", 9728}, {"minFilter", 9984}, {"wrapS", 33648}, {"wrapT", 33071},
                                  {"name", "mirror-clamp"}},
                                 {{"wrapS", 10497}, {"wrapT", 10497}}});
  o.j["textures"] = json::array({{{"source", 0}, {"sampler", 0}, {"name", "base-tex"}},
                                 {{"source", 1}, {"sampler", 1}, {"name", "glow-tex"}}});
  const json material = {
      {"name", "painted"},
      {"pbrMetallicRoughness",
       {{"baseColorFactor", {0.9, 0.8, 0.7, 1.0}},
        {"baseColorTexture",
         {{"index", 0},
          {"extensions", {{"KHR_texture_transform", {{"offset", {0.25, 0.5}}, {"scale", {2.0, 3.0}}, {"rotation", 0.5}}}}}}},
        {"metallicFactor", 0.25},
        {"roughnessFactor", 0.75}}},
      {"emissiveTexture", {{"index", 1}}},
      {"emissiveFactor", {1.0, 0.5, 0.25}},
      {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 3.5}}}}},
      {"extras", {{"studio", "kept"}, {"layers", {1, 2, 3}}}},
      {"doubleSided", true},
      {"alphaMode", "MASK"},
      {"alphaCutoff", 0.25}};
  o.j["materials"] = json::array({material});
  o.j["meshes"] = json::array(
      {{{"name", "plane"},
        {"primitives", json::array({{{"attributes", {{"POSITION", op}, {"TEXCOORD_0", ou}}}, {"indices", oi}, {"material", 0}}})}}});
  o.j["nodes"] = json::array({{{"name", "plane"}, {"mesh", 0}}});
  o.j["scenes"] = json::array({{{"nodes", {0}}}});
  o.j["scene"] = 0;

  // The remesh: a coarser plane inside a node hierarchy, a camera, a light, and an unrelated
  // primitive far away.
  Doc r;
  r.j["asset"] = {{"version", "2.0"}, {"generator", "roundtrip-remesher"}};
  r.j["extensionsUsed"] = {"KHR_lights_punctual"};
  std::vector<float> rpos, ruv, fpos, fuv;
  std::vector<uint32_t> ridx, fidx;
  plane(5, 0.0f, rpos, ruv, ridx);
  plane(2, 100.0f, fpos, fuv, fidx);
  const int rp = r.accessor(rpos, 3, "VEC3"), ri = r.indices(ridx);
  const int fp = r.accessor(fpos, 3, "VEC3"), fi = r.indices(fidx);
  r.j["meshes"] = json::array({{{"name", "part_mesh"},
                                {"extras", {{"lod", 0}}},
                                {"primitives", json::array({{{"attributes", {{"POSITION", rp}}}, {"indices", ri}}})}},
                               {{"name", "unrelated_mesh"},
                                {"primitives", json::array({{{"attributes", {{"POSITION", fp}}}, {"indices", fi}}})}}});
  const json camera = {{"name", "view"},
                       {"type", "perspective"},
                       {"perspective", {{"yfov", 0.8}, {"znear", 0.05}, {"zfar", 500.0}, {"aspectRatio", 1.5}}}};
  r.j["cameras"] = json::array({camera});
  const json light = {{"name", "lamp"}, {"type", "point"}, {"color", {1.0, 0.9, 0.8}}, {"intensity", 12.5}, {"range", 40.0}};
  r.j["extensions"] = {{"KHR_lights_punctual", {{"lights", json::array({light})}}}};
  r.j["nodes"] = json::array({
      {{"name", "assembly"}, {"children", {1, 2, 3, 4}}, {"translation", {0.0, 0.0, 0.0}}, {"extras", {{"id", 7}}}},
      {{"name", "part"}, {"mesh", 0}, {"extras", {{"tag", "remeshed"}}}},
      {{"name", "cam_node"}, {"camera", 0}, {"translation", {0.5, 0.5, 3.0}}},
      {{"name", "light_node"}, {"translation", {0.0, 2.0, 1.0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}},
      {{"name", "unrelated"}, {"mesh", 1}},
  });
  r.j["scenes"] = json::array({{{"name", "remeshed-scene"}, {"nodes", {0}}, {"extras", {{"scene_extra", true}}}}});
  r.j["scene"] = 0;

  const Bytes og = o.glb(), rg = r.glb();
  {
    std::ofstream(dir / "scene.glb", std::ios::binary).write(reinterpret_cast<const char*>(og.data()), long(og.size()));
    std::ofstream(dir / "remesh.glb", std::ios::binary).write(reinterpret_cast<const char*>(rg.data()), long(rg.size()));
  }
  // -noq: floats, so the materials come out exactly equal; by default UVs are quantized
  // (KHR_mesh_quantization) and each textureInfo's KHR_texture_transform takes the dequantization
  // scale, everything else equal.
  for (bool quantized : {false, true}) {
    CAPTURE(quantized);
    const fs::path outPath = dir / (quantized ? "out-q.glb" : "out.glb");
    std::string err;
    const int code = runQuiet(uvp_test::shellQuote((dir / "scene.glb").string()) + " " + uvp_test::shellQuote((dir / "remesh.glb").string()) + " -o " +
                                  uvp_test::shellQuote(outPath.string()) + (quantized ? "" : " -noq"),
                              err, dir / "stderr.txt");
    REQUIRE_MESSAGE(code == 0, err);
    CHECK_MESSAGE(err.find("written without UVs") != std::string::npos, err);  // the unrelated primitive

    const Bytes out = uvp_test::readFileBytes(outPath);
    REQUIRE(out.size() > 28);
    const uint32_t jl = rd32(out, 12);
    const json j = json::parse(out.begin() + 20, out.begin() + 20 + jl);
    const Bytes bin(out.begin() + long(28 + jl), out.begin() + long(28 + jl + rd32(out, 20 + jl)));

    // Asset: the original's copyright (the remesh has none); the generator is ours.
    CHECK(j["asset"]["copyright"] == "(c) 2024 gltf-uvpreserve tests");
    CHECK(j["asset"].value("generator", "").find("gltf-uvpreserve") != std::string::npos);

    // Materials, textures, samplers: equal as JSON.
    REQUIRE(j["materials"].size() == 1);
    if (!quantized) {
      CHECK(j["materials"][0] == material);
    } else {
      json got = j["materials"][0], want = material;
      const json& t = got["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"];
      CHECK(t["offset"] == json({0.25, 0.5}));
      CHECK(t["rotation"] == 0.5);
      for (json* m : {&got, &want}) {
        (*m)["pbrMetallicRoughness"]["baseColorTexture"].erase("extensions");
        (*m)["emissiveTexture"].erase("extensions");
      }
      CHECK(got == want);
    }
    CHECK(j["textures"] == o.j["textures"]);
    CHECK(j["samplers"] == o.j["samplers"]);
    REQUIRE(j["images"].size() == 2);
    for (size_t i = 0; i < 2; ++i) {
      CHECK(j["images"][i]["name"] == o.j["images"][i]["name"]);
      CHECK(j["images"][i]["mimeType"] == "image/png");
      CHECK(imageBytes(j, bin, i) == (i == 0 ? png0 : png1));
    }
    const std::set<std::string> used(j["extensionsUsed"].begin(), j["extensionsUsed"].end());
    for (const char* e : {"KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_lights_punctual"})
      CHECK_MESSAGE(used.count(e) == 1, e);

    // The remesh's scene: hierarchy, names, extras, camera, light.
    REQUIRE(j["nodes"].size() == 5);
    for (size_t n = 0; n < 5; ++n) {
      CHECK(j["nodes"][n]["name"] == r.j["nodes"][n]["name"]);
      CHECK(j["nodes"][n].value("children", json::array()) == r.j["nodes"][n].value("children", json::array()));
      CHECK(j["nodes"][n].value("extras", json()) == r.j["nodes"][n].value("extras", json()));
    }
    CHECK(j["nodes"][2]["camera"] == 0);
    CHECK(j["nodes"][2]["translation"] == r.j["nodes"][2]["translation"]);
    CHECK(j["nodes"][3]["extensions"] == r.j["nodes"][3]["extensions"]);
    CHECK(j["cameras"] == json::array({camera}));
    CHECK(j["extensions"]["KHR_lights_punctual"]["lights"] == json::array({light}));
    CHECK(j["scenes"] == r.j["scenes"]);
    CHECK(j["scene"] == 0);

    // Meshes: the part with UVs and the original's material, the unrelated one without either.
    REQUIRE(j["meshes"].size() == 2);
    CHECK(j["meshes"][0]["name"] == "part_mesh");
    CHECK(j["meshes"][0]["extras"] == json({{"lod", 0}}));
    CHECK(j["meshes"][1]["name"] == "unrelated_mesh");
    for (const json& p : j["meshes"][0]["primitives"]) {
      CHECK(p["attributes"].contains("TEXCOORD_0"));
      CHECK(p["material"] == 0);
    }
    for (const json& p : j["meshes"][1]["primitives"]) {
      CHECK(!p["attributes"].contains("TEXCOORD_0"));
      CHECK(!p.contains("material"));
    }
  }
  // Inputs untouched.
  CHECK(uvp_test::readFileBytes(dir / "scene.glb") == og);
  CHECK(uvp_test::readFileBytes(dir / "remesh.glb") == rg);
}

TEST_CASE("roundtrip: a run that fails midway leaves no output and no temporary file") {
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "roundtrip-fail";
  fs::remove_all(dir);
  const fs::path outDir = dir / "out";
  fs::create_directories(outDir);
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  const std::string scene = uvp_test::shellQuote((assets / "sample_scene.glb").string()), remesh = uvp_test::shellQuote((assets / "sample_remesh.glb").string());
  std::string err;
  const fs::path errFile = dir / "stderr.txt";

  // An invalid second input: nothing is written.
  {
    std::ofstream(dir / "broken.glb") << "glTF but not really";
    const int code = runQuiet(scene + " " + uvp_test::shellQuote((dir / "broken.glb").string()) + " -o " + uvp_test::shellQuote((outDir / "a.glb").string()),
                              err, errFile);
    CHECK_MESSAGE(code == 2, err);
    CHECK(listDir(outDir).empty());
  }
  // The output name is taken by a directory: the rename at the very end fails (after the whole
  // file was written to its temporary name), which must be removed.
  {
    fs::create_directories(outDir / "b.glb");
    const int code = runQuiet(scene + " " + remesh + " -o " + uvp_test::shellQuote((outDir / "b.glb").string()) + " --refine 0", err, errFile);
    CHECK_MESSAGE(code == 4, err);
    CHECK_MESSAGE(listDir(outDir) == std::set<std::string>{"b.glb"}, err);
    CHECK(fs::is_empty(outDir / "b.glb"));
    fs::remove_all(outDir / "b.glb");
  }
  // .gltf output whose .bin name is taken by a directory: neither file is left.
  {
    fs::create_directories(outDir / "c.bin");
    const int code = runQuiet(scene + " " + remesh + " -o " + uvp_test::shellQuote((outDir / "c.gltf").string()) + " --refine 0", err, errFile);
    CHECK_MESSAGE(code == 4, err);
    CHECK_MESSAGE(listDir(outDir) == std::set<std::string>{"c.bin"}, err);
    fs::remove_all(outDir / "c.bin");
  }
  // A folder that does not exist.
  {
    const int code = runQuiet(scene + " " + remesh + " -o " + uvp_test::shellQuote((outDir / "missing" / "d.glb").string()), err, errFile);
    CHECK_MESSAGE(code == 4, err);
    CHECK(listDir(outDir).empty());
  }
  // A read-only folder (only meaningful when not running as root, which ignores permissions).
  if (geteuid() != 0) {
    const fs::path ro = dir / "readonly";
    fs::create_directories(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    const int code = runQuiet(scene + " " + remesh + " -o " + uvp_test::shellQuote((ro / "e.glb").string()) + " --refine 0", err, errFile);
    CHECK_MESSAGE(code == 4, err);
    fs::permissions(ro, fs::perms::owner_all);
    CHECK(listDir(ro).empty());
  }
  CHECK(listDir(outDir).empty());
}
