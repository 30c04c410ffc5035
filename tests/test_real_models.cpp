// Real glTF files from a Debian package (assimp-testmodels, installed by scripts/setup.sh): every
// glTF2 model with TEXCOORD_0, decimated by meshoptimizer's simplifier (an edge-collapse
// decimator, as a remesher would hand it over: positions and triangles only), converted back,
// and judged by the Khronos validator against its own original.
#include <doctest/doctest.h>
#include <meshoptimizer.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "test_surfaces.h"
#include "test_util.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/gltf.h"
#include "uvpreserve/surface_index.h"

namespace fs = std::filesystem;
using namespace uvp;

namespace {

// An output primitive in the place of `p` (its node, mesh, primitive and transform), empty.
OutputPrimitive shellOf(const MeshPrimitive& p) {
  OutputPrimitive o;
  o.remeshNode = p.node;
  o.remeshMesh = p.mesh;
  o.remeshPrimitive = p.primitive;
  o.worldFromLocal = p.worldFromLocal;
  return o;
}

// A textured original made of a model: its primitives in their places, with planar UVs (x and y
// over each one's bounds).
std::vector<OutputPrimitive> planarTextured(const LoadedScene& scene) {
  std::vector<OutputPrimitive> copy;
  for (const MeshPrimitive& p : scene.primitives) {
    OutputPrimitive o = shellOf(p);
    o.positions = p.positions;
    o.indices = p.indices;
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const glm::vec3& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
    for (const glm::vec3& v : p.positions)
      o.uvs.push_back(glm::vec2((v.x - lo.x) / std::max(1e-6f, hi.x - lo.x), (v.y - lo.y) / std::max(1e-6f, hi.y - lo.y)));
    copy.push_back(std::move(o));
  }
  return copy;
}

// Each primitive of `original` decimated to half its triangles (meshopt_simplify, 2% error
// bound), in the original's own node and mesh structure, without UVs or materials.
std::vector<OutputPrimitive> decimated(const LoadedScene& original) {
  std::vector<OutputPrimitive> out;
  for (const MeshPrimitive& p : original.primitives) {
    OutputPrimitive o = shellOf(p);
    std::vector<uint32_t> indices(p.indices.size());
    const size_t target = std::max<size_t>(3, p.indices.size() / 6 * 3);
    indices.resize(meshopt_simplify(indices.data(), p.indices.data(), p.indices.size(), &p.positions[0].x,
                                    p.positions.size(), sizeof(glm::vec3), target, 0.02f));
    if (indices.empty()) indices = p.indices;
    std::vector<uint32_t> remap(p.positions.size());
    o.positions.resize(meshopt_optimizeVertexFetchRemap(remap.data(), indices.data(), indices.size(), p.positions.size()));
    meshopt_remapVertexBuffer(o.positions.data(), p.positions.data(), p.positions.size(), sizeof(glm::vec3), remap.data());
    o.indices.resize(indices.size());
    meshopt_remapIndexBuffer(o.indices.data(), indices.data(), indices.size(), remap.data());
    out.push_back(std::move(o));
  }
  return out;
}

// Runs the validator command line, its output into `log`; returns that output.
std::string validatorOutput(const std::string& command, const fs::path& log) {
  std::system((command + " >" + uvp_test::shellQuote(log.string()) + " 2>&1").c_str());
  std::ifstream in(log);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The validator's "FILE: N errors, M warnings" lines, by file.
std::map<std::string, std::pair<int, int>> validatorCounts(const std::string& text) {
  std::map<std::string, std::pair<int, int>> counts;
  size_t at = 0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    if (line.empty() || line[0] == ' ') continue;
    const size_t colon = line.rfind(": ");
    int errors = -1, warnings = -1;
    if (colon != std::string::npos &&
        std::sscanf(line.c_str() + colon + 2, "%d error%*[s], %d warning", &errors, &warnings) == 2)
      counts[line.substr(0, colon)] = {errors, warnings};
    else if (colon != std::string::npos && std::sscanf(line.c_str() + colon + 2, "%d error, %d warning", &errors, &warnings) == 2)
      counts[line.substr(0, colon)] = {errors, warnings};
  }
  return counts;
}

}  // namespace

TEST_CASE("real models: Debian's assimp glTF2 models, decimated, convert to outputs as valid as their originals") {
  const fs::path root = "/usr/share/assimp/models/glTF2";
  if (!fs::is_directory(root)) {
    MESSAGE("skipped: " << root.string() << " is absent (scripts/setup.sh installs assimp-testmodels)");
    return;
  }
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "real-models";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().extension() == ".gltf" || e.path().extension() == ".glb") files.push_back(e.path());
  std::sort(files.begin(), files.end());

  std::string validate = "node " + uvp_test::shellQuote((fs::path(UVP_SOURCE_DIR) / "tools" / "validate.js").string());
  std::vector<std::pair<std::string, std::string>> judged;  // (original, output)
  size_t converted = 0, refused = 0;
  for (const fs::path& file : files) {
    LoadedScene original;
    if (!loadScene(file.string(), {}, original).ok()) continue;  // (test_gltf_read checks those fail cleanly)
    bool textured = false, broken = false;
    for (const MeshPrimitive& p : original.primitives) {
      const bool uvs = !p.uvs.empty();
      textured = textured || uvs;
      // A primitive without TEXCOORD_0 whose material samples a texture with it: invalid glTF.
      broken = broken || (!uvs && p.material >= 0 && original.materials[size_t(p.material)].samplesTexCoord0);
    }
    if (!textured) continue;
    std::string name = fs::relative(file, root).string();
    std::replace(name.begin(), name.end(), '/', '_');
    CAPTURE(name);
    const fs::path remesh = dir / (name + ".remesh.glb"), output = dir / (name + ".out.glb");
    REQUIRE(writeScene(remesh.string(), original, original, decimated(original), WriteOptions{}).ok());
    ConvertReport report;
    const Status s = convertFiles(file.string(), remesh.string(), output.string(), ConvertOptions{}, report);
    if (broken) {
      // Refused, naming the file and the primitive, and nothing written.
      CHECK(s.kind == ErrorKind::InvalidInput);
      CHECK(s.message.rfind(file.string() + ": ", 0) == 0);
      CHECK(s.message.find("has no TEXCOORD_0, which its material") != std::string::npos);
      CHECK(!fs::exists(output));
      ++refused;
      continue;
    }
    REQUIRE_MESSAGE(s.ok(), s.message);
    ++converted;
    // The decimated vertices lie on the original: the UVs come back within a texel nearly everywhere.
    CHECK(report.qualityMeasured);
    CHECK(report.quality.shareOver1 < 0.01);
    CHECK(report.quality.p99 < 1.0);
    LoadedScene back;
    REQUIRE(loadScene(output.string(), {}, back).ok());
    REQUIRE(back.primitives.size() >= 1);
    for (const MeshPrimitive& p : back.primitives) CHECK(p.uvs.size() == p.positions.size());
    CHECK(back.materials.size() == original.materials.size());
    validate += " " + uvp_test::shellQuote(file.string()) + " " + uvp_test::shellQuote(output.string());
    judged.push_back({file.string(), output.string()});
  }
  MESSAGE("assimp glTF2 models with TEXCOORD_0: " << converted << " converted, " << refused << " refused");
  CHECK(converted >= 10);
  CHECK(refused >= 1);  // issue_3269/texcoord_crash.gltf: a quad whose textured material has no TEXCOORD_0

  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  if (!fs::exists(tools / "node_modules" / "gltf-validator" / "package.json")) {
    FAIL("the glTF validator is not installed: run `npm ci --prefix tools`");
    return;
  }
  const fs::path log = dir / "validator.txt";
  const std::string text = validatorOutput(validate, log);
  INFO(text);
  const auto counts = validatorCounts(text);
  for (const auto& entry : judged) {
    const auto& originalFile = entry.first;  // (not a structured binding: CAPTURE's lambda cannot take one)
    const auto& outputFile = entry.second;
    CAPTURE(outputFile);
    REQUIRE(counts.count(originalFile) == 1);
    REQUIRE(counts.count(outputFile) == 1);
    // No error or warning the original does not have already (ClearCoatTest's own: a clearcoat
    // normal texture without TANGENT, which neither file provides).
    CHECK(counts.at(outputFile).first <= counts.at(originalFile).first);
    CHECK(counts.at(outputFile).second <= counts.at(originalFile).second);
  }
}

TEST_CASE("real models: assimp's morph-target cube and skinned mesh, as remeshes, keep their targets, skin and animations") {
  // AnimatedMorphCube (two morph targets, a weights animation, node scale 100) and simple_skin
  // (a skin of two joints, a rotation animation, joints used with zero weight) as the remesh of a
  // textured copy of themselves (planar UVs, no deformation): the outputs hold the remesh's
  // targets, skin and animations, and validate clean, quantized, not, and compressed.
  const fs::path root = "/usr/share/assimp/models/glTF2";
  const std::vector<fs::path> files = {root / "glTF-Sample-Models" / "AnimatedMorphCube-glTF" / "AnimatedMorphCube.gltf",
                                       root / "simple_skin" / "simple_skin.gltf"};
  if (!fs::exists(files[0]) || !fs::exists(files[1])) {
    MESSAGE("skipped: assimp-testmodels is absent (scripts/setup.sh installs it)");
    return;
  }
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "real-deforming";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string validate = "node " + uvp_test::shellQuote((fs::path(UVP_SOURCE_DIR) / "tools" / "validate.js").string());
  size_t outputs = 0;
  for (const fs::path& file : files) {
    CAPTURE(file.string());
    LoadedScene deforming;
    REQUIRE(loadScene(file.string(), {}, deforming).ok());
    const std::string stem = file.stem().string();
    const fs::path original = dir / (stem + ".original.glb");
    REQUIRE(writeScene(original.string(), deforming, deforming, planarTextured(deforming), WriteOptions{}).ok());
    for (int variant = 0; variant < 3; ++variant) {
      CAPTURE(variant);
      ConvertOptions options;
      options.write.quantize = variant != 1;
      options.write.compress = variant == 2;
      const fs::path output = dir / (stem + ".out" + std::to_string(variant) + ".glb");
      ConvertReport report;
      const Status s = convertFiles(original.string(), file.string(), output.string(), options, report);
      REQUIRE_MESSAGE(s.ok(), s.message);
      LoadedScene back;
      REQUIRE(loadScene(output.string(), {}, back).ok());
      CHECK(back.animations.size() == deforming.animations.size());
      // AnimatedMorphCube's animation moves only the morph weights, so its node's own transform
      // takes the position dequantization: no child node is added for it.
      if (stem == "AnimatedMorphCube" && !options.write.compress) {  // (tinygltf cannot read -c files)
        tinygltf::Model source, written;
        std::string err, warn;
        tinygltf::TinyGLTF gltf;
        REQUIRE_MESSAGE(gltf.LoadASCIIFromFile(&source, &err, &warn, file.string()), err);
        REQUIRE_MESSAGE(gltf.LoadBinaryFromFile(&written, &err, &warn, output.string()), err);
        CHECK(written.nodes.size() == source.nodes.size());
        if (options.write.quantize) CHECK(written.nodes.at(0).scale.size() == 3);
      }
      CHECK(back.skins.size() == deforming.skins.size());
      REQUIRE(back.primitives.size() == deforming.primitives.size());
      for (size_t k = 0; k < back.primitives.size(); ++k) {
        const MeshPrimitive &o = back.primitives[k], &r = deforming.primitives[k];
        CHECK(o.uvs.size() == o.positions.size());
        CHECK(o.morphPositions.size() == r.morphPositions.size());
        CHECK(o.joints.empty() == r.joints.empty());
        // Each output vertex at a remesh vertex (its position and its face's normal: the cube's
        // corners have a copy per face, whose normal displacements differ) has its
        // displacements; the corners once took a neighbouring face's, which lost all of
        // AnimatedMorphCube's second target's normal displacements.
        if (o.morphNormals.size() != r.morphNormals.size() || r.normals.empty() || o.normals.empty()) continue;
        glm::vec3 lo(1e30f), hi(-1e30f);
        for (const glm::vec3& v : r.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
        const float size = glm::length(hi - lo);
        size_t matched = 0, moving = 0;
        for (size_t v = 0; v < o.positions.size(); ++v)
          for (size_t w = 0; w < r.positions.size(); ++w) {
            if (glm::length(o.positions[v] - r.positions[w]) > 1e-3f * size || glm::dot(o.normals[v], r.normals[w]) < 0.99f) continue;
            ++matched;
            for (size_t t = 0; t < r.morphNormals.size(); ++t) {
              // (as stored in the files: the reader's world-space normal displacements carry the
              // node's scale, which quantization's dequantization changes)
              const glm::dvec3 stored = glm::transpose(glm::dmat3(o.worldFromLocal)) * glm::dvec3(o.morphNormals[t][v]),
                               given = glm::transpose(glm::dmat3(r.worldFromLocal)) * glm::dvec3(r.morphNormals[t][w]);
              CHECK(glm::length(stored - given) < 1e-4);
              CHECK(glm::length(o.morphPositions[t][v] - r.morphPositions[t][w]) < 1e-3f * size);
              moving += glm::length(given) > 0.1;
            }
            break;
          }
        CHECK(matched == o.positions.size());
        if (stem == "AnimatedMorphCube") CHECK(moving == 4);
      }
      validate += " " + uvp_test::shellQuote(output.string());
      ++outputs;
    }
  }
  CHECK(outputs == 6);

  // gltfpack's own skinned output (its dequantization in the inverse bind matrices and on the
  // node, which a renderer ignores for a skinned mesh) reads back where the source file's mesh
  // is drawn: simple_skin's inverse bind matrices move it 0.5 along -x at rest.
  const fs::path gltfpack = fs::path(UVP_SOURCE_DIR) / "tools" / "node_modules" / "gltfpack" / "cli.js";
  if (!fs::exists(gltfpack)) {
    FAIL("gltfpack is not installed: run `npm ci --prefix tools`");
  } else {
    LoadedScene source;
    REQUIRE(loadScene(files[1].string(), {}, source).ok());
    REQUIRE(source.primitives.size() == 1);
    REQUIRE(source.skins.size() == 1);
    CHECK(source.skins[0].restUniform);
    CHECK(source.skins[0].worldFromBind[3][0] == doctest::Approx(-0.5));
    for (const char* flags : {"", "-c"}) {
      CAPTURE(flags);
      const fs::path packed = dir / (std::string("simple_skin.gltfpack") + flags + ".glb");
      const std::string command = "node " + uvp_test::shellQuote(gltfpack.string()) + " -i " +
                                  uvp_test::shellQuote(files[1].string()) + " -o " + uvp_test::shellQuote(packed.string()) +
                                  " " + flags + " >/dev/null 2>&1";
      REQUIRE(std::system(command.c_str()) == 0);
      LoadedScene back;
      REQUIRE(loadScene(packed.string(), {}, back).ok());
      REQUIRE(back.primitives.size() == 1);
      REQUIRE(back.skins.size() == 1);
      CHECK(back.skins[0].restUniform);
      // gltfpack welds and reorders vertices: every source vertex has a packed one within a
      // quantization step (14 bits over the mesh's 2-unit extent), and the other way round.
      const double tolerance = 2.0 / 16383 + 1e-6;
      auto near = [&](const std::vector<glm::vec3>& from, const std::vector<glm::vec3>& to) {
        size_t far = 0;
        for (const glm::vec3& a : from) {
          double best = 1e30;
          for (const glm::vec3& b : to) best = std::min(best, double(glm::length(a - b)));
          far += best > tolerance;
        }
        return far;
      };
      CHECK(near(source.primitives[0].positions, back.primitives[0].positions) == 0);
      CHECK(near(back.primitives[0].positions, source.primitives[0].positions) == 0);
    }
  }

  const fs::path log = dir / "validator.txt";
  const std::string text = validatorOutput(validate, log);
  INFO(text);
  const auto counts = validatorCounts(text);
  CHECK(counts.size() == outputs);
  for (const auto& entry : counts) {
    const auto& file = entry.first;  // (not a structured binding: CAPTURE's lambda cannot take one)
    const auto& c = entry.second;
    CAPTURE(file);
    CHECK(c.first == 0);
    CHECK(c.second == 0);
  }
}

TEST_CASE("real models: assimp's BoxTexcoords (its metallic-roughness map on TEXCOORD_1) gets both UV sets back on either side of every seam") {
  // The box's two UV sets have their seams on its edges, where the cut makes a copy of each
  // remesh vertex for each side. Every copy used to take TEXCOORD_1 at its closest point, on
  // whichever side's face came first: TEXCOORD_1's p99 error was 0.61-0.67 of the UV square
  // on the box as its own remesh (most samples off by more than 1/1024), 0.55 on a 7 x 7 lattice.
  const fs::path file = "/usr/share/assimp/models/glTF2/BoxTexcoords-glTF/boxTexcoords.gltf";
  if (!fs::exists(file)) {
    MESSAGE("skipped: assimp-testmodels is absent (scripts/setup.sh installs it)");
    return;
  }
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "real-texcoords";
  fs::remove_all(dir);
  fs::create_directories(dir);
  LoadedScene box;
  REQUIRE(loadScene(file.string(), {}, box).ok());
  REQUIRE(box.primitives.size() == 1);
  const MeshPrimitive& original = box.primitives[0];
  REQUIRE(original.uvSets.size() == 1);
  // A welded 7 x 7 lattice on each face of the box's bounds (the unit cube's, test_surfaces.h,
  // diagonals alternating), positions and triangles only.
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const glm::vec3& v : original.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  const uvp::testsurf::Target cube = uvp::testsurf::cubeRemesh(7);
  OutputPrimitive lattice = shellOf(original);
  for (const glm::vec3& p : cube.positions) lattice.positions.push_back(lo + (p + glm::vec3(0.5f)) * (hi - lo));
  lattice.indices = cube.indices;
  const fs::path latticeFile = dir / "lattice.glb";
  REQUIRE(writeScene(latticeFile.string(), box, box, {lattice}, WriteOptions{}).ok());

  // Each set at the measure's four points of every output triangle, against the original's value
  // at the closest point, in 1/1024 of the UV square.
  SurfaceIndex index(original.positions, original.indices);
  auto errors = [&](const ConvertResult& r, int set) {
    std::vector<double> e;
    const glm::dvec3 kSample[4] = {{1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2}, {0.2, 0.2, 0.6}};
    const std::vector<glm::vec2>& want = set == 0 ? original.uvs : original.uvSets[0];
    for (const OutputPrimitive& p : r.primitives) {
      REQUIRE(p.uvSets.size() == 1);
      const std::vector<glm::vec2>& got = set == 0 ? p.uvs : p.uvSets[0];
      REQUIRE(got.size() == p.positions.size());
      for (size_t t = 0; t + 2 < p.indices.size(); t += 3)
        for (const glm::dvec3& w : kSample) {
          glm::dvec3 x(0.0);
          glm::dvec2 uv(0.0);
          for (int k = 0; k < 3; ++k) {
            x += w[k] * glm::dvec3(p.positions[p.indices[t + size_t(k)]]);
            uv += w[k] * glm::dvec2(got[p.indices[t + size_t(k)]]);
          }
          const SurfaceHit h = index.closest(x);
          glm::dvec2 truth(0.0);
          for (int k = 0; k < 3; ++k) truth += h.barycentric[k] * glm::dvec2(want[original.indices[3 * size_t(h.triangle) + size_t(k)]]);
          e.push_back(1024.0 * glm::length(uv - truth));
        }
    }
    std::sort(e.begin(), e.end());
    return e;
  };
  std::vector<std::string> outputs;
  for (const fs::path& remesh : {file, latticeFile}) {
    CAPTURE(remesh.string());
    ConvertOptions options;
    ConvertResult r;
    REQUIRE(convertScenes(file.string(), remesh.string(), options, r).ok());
    for (int set = 0; set < 2; ++set) {
      CAPTURE(set);
      const std::vector<double> e = errors(r, set);
      REQUIRE(!e.empty());
      const double p99 = e[size_t(0.99 * double(e.size() - 1))];
      MESSAGE(remesh.filename().string() << " TEXCOORD_" << set << ": p99 " << p99 << ", max " << e.back()
                                         << " (1/1024 of the UV square), " << e.size() << " samples");
      if (remesh == file) {
        CHECK(e.back() < 0.01);  // the box itself: exact
      } else {
        CHECK(p99 < 1.0);  // within a texel of a 1024 texture nearly everywhere
        CHECK(e.back() < 2.0);
      }
    }
    const fs::path out = dir / (remesh.stem().string() + ".out.glb");
    REQUIRE(writeScene(out.string(), r.original, r.remesh, r.primitives, WriteOptions{}).ok());
    outputs.push_back(out.string());
  }
  // Both outputs are valid glTF (TEXCOORD_1 there for the material that samples it).
  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  if (!fs::exists(tools / "node_modules" / "gltf-validator" / "package.json")) {
    FAIL("the glTF validator is not installed: run `npm ci --prefix tools`");
    return;
  }
  std::string validate = "node " + uvp_test::shellQuote((tools / "validate.js").string());
  for (const std::string& out : outputs) validate += " " + uvp_test::shellQuote(out);
  const std::string text = validatorOutput(validate, dir / "validator.txt");
  INFO(text);
  const auto counts = validatorCounts(text);
  for (const std::string& out : outputs) {
    CAPTURE(out);
    REQUIRE(counts.count(out) == 1);
    CHECK(counts.at(out) == std::make_pair(0, 0));
  }
}

TEST_CASE("real models: --align: a rigged remesh and one with morph targets, mirrored and at 1/100, keep their skin and displacements") {
  // Assimp's AnimatedMorphCube (two targets with POSITION, NORMAL and TANGENT displacements)
  // and simple_skin (two joints) as remeshes of textured copies of themselves, hung under a root
  // node that mirrors them (x negated), turns them 30 degrees about y and scales them by 1/100:
  // laid on the originals, written where they lay, every output vertex at a remesh vertex (same
  // position and normal) has that vertex's displacements, in the file as drawn (a placement
  // with a scale once multiplied the normal displacements by it; and the cube's corners once
  // took a neighbouring face's, which lost all of its second target's normal displacements),
  // and the skinned output lies on the moved remesh at rest.
  const fs::path root = "/usr/share/assimp/models/glTF2";
  const fs::path cube = root / "glTF-Sample-Models" / "AnimatedMorphCube-glTF" / "AnimatedMorphCube.gltf",
                 skin = root / "simple_skin" / "simple_skin.gltf";
  if (!fs::exists(cube) || !fs::exists(skin)) {
    MESSAGE("skipped: assimp-testmodels is absent (scripts/setup.sh installs it)");
    return;
  }
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "real-deforming-aligned";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const glm::dmat4 matrix = glm::translate(glm::dmat4(1.0), glm::dvec3(0.2, 0.1, -0.3)) *
                            glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 1, 0)) *
                            glm::scale(glm::dmat4(1.0), glm::dvec3(-0.01, 0.01, 0.01));
  for (const fs::path& file : {cube, skin}) {
    CAPTURE(file.string());
    const std::string stem = file.stem().string();
    // The original: the model itself with planar UVs.
    LoadedScene model;
    REQUIRE(loadScene(file.string(), {}, model).ok());
    const fs::path original = dir / (stem + ".original.glb");
    REQUIRE(writeScene(original.string(), model, model, planarTextured(model), WriteOptions{}).ok());
    // The remesh: the file itself under the moving root node (its buffer copied beside it).
    std::ifstream in(file);
    nlohmann::json doc = nlohmann::json::parse(in);
    for (const nlohmann::json& buffer : doc["buffers"]) {
      const std::string uri = buffer.value("uri", "");
      if (!uri.empty() && uri.rfind("data:", 0) != 0) fs::copy_file(file.parent_path() / uri, dir / uri, fs::copy_options::overwrite_existing);
    }
    // (A skinned mesh's node stays a root, as glTF asks, its joints (simple_skin's are its
    // children, under an identity transform) moved under the new node, which moves the mesh.)
    nlohmann::json& sceneNodes = doc["scenes"][doc.value("scene", 0)]["nodes"];
    nlohmann::json node = {{"name", "moved_root"}, {"children", nlohmann::json::array()}}, roots = nlohmann::json::array();
    for (const nlohmann::json& n : sceneNodes) {
      nlohmann::json& rootNode = doc["nodes"][n.get<size_t>()];
      if (!rootNode.contains("skin")) {
        node["children"].push_back(n);
        continue;
      }
      REQUIRE_FALSE((rootNode.contains("matrix") || rootNode.contains("translation") || rootNode.contains("rotation") ||
                     rootNode.contains("scale")));
      roots.push_back(n);
      for (const nlohmann::json& child : rootNode.value("children", nlohmann::json::array())) node["children"].push_back(child);
      rootNode.erase("children");
    }
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) node["matrix"].push_back(matrix[c][r]);
    doc["nodes"].push_back(node);
    roots.push_back(doc["nodes"].size() - 1);
    sceneNodes = roots;
    const fs::path moved = dir / (stem + ".moved.gltf");
    std::ofstream(moved) << doc.dump();

    const fs::path output = dir / (stem + ".out.glb");
    ConvertOptions options;
    options.align = true;
    ConvertReport report;
    const Status s = convertFiles(original.string(), moved.string(), output.string(), options, report);
    REQUIRE_MESSAGE(s.ok(), s.message);
    REQUIRE(report.alignment.applied);
    CHECK(std::abs(report.alignment.scale - 100.0) < 1e-9);
    LoadedScene remesh, back;
    REQUIRE(loadScene(moved.string(), {}, remesh).ok());
    REQUIRE(loadScene(output.string(), {}, back).ok());
    CHECK(back.skins.size() == remesh.skins.size());
    CHECK(back.animations.size() == remesh.animations.size());
    REQUIRE(back.primitives.size() == remesh.primitives.size());
    for (size_t k = 0; k < back.primitives.size(); ++k) {
      const MeshPrimitive &r = remesh.primitives[k], &o = back.primitives[k];
      CHECK(o.joints.empty() == r.joints.empty());
      REQUIRE(o.morphPositions.size() == r.morphPositions.size());
      REQUIRE(o.morphNormals.size() == r.morphNormals.size());
      const SurfaceIndex surface(r.positions, r.indices);
      const double size = glm::length(surface.boundsMax() - surface.boundsMin());
      size_t atVertices = 0;
      for (size_t v = 0; v < o.positions.size(); ++v) {
        CHECK(std::sqrt(surface.closest(glm::dvec3(o.positions[v])).distanceSquared) < 1e-3 * size);
        for (size_t w = 0; w < r.positions.size(); ++w) {
          if (glm::length(glm::dvec3(o.positions[v] - r.positions[w])) > 1e-4 * size ||
              (!o.normals.empty() && !r.normals.empty() && glm::dot(o.normals[v], r.normals[w]) < 0.99f))
            continue;
          ++atVertices;
          for (size_t t = 0; t < r.morphPositions.size(); ++t) {
            CHECK(glm::length(glm::dvec3(o.morphPositions[t][v] - r.morphPositions[t][w])) < 1e-3 * size);
            // Normal displacements (differences of unit normals, stored as floats): the vertex's
            // own, also at the cube's hard edges, where each face's copy of a corner has its own.
            if (!r.morphNormals.empty()) CHECK(glm::length(glm::dvec3(o.morphNormals[t][v] - r.morphNormals[t][w])) < 1e-3);
          }
          break;
        }
      }
      CHECK(atVertices > 0);
    }
    uvp_test::checkOutputsValid({output.string()}, dir);
  }
}
