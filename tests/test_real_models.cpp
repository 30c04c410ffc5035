// Real glTF files from a Debian package (assimp-testmodels, installed by scripts/setup.sh): every
// glTF2 model with TEXCOORD_0, decimated by meshoptimizer's simplifier (an edge-collapse
// decimator, as a remesher would hand it over: positions and triangles only), converted back,
// and judged by the Khronos validator against its own original.
#include <doctest/doctest.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "test_util.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/gltf.h"

namespace fs = std::filesystem;
using namespace uvp;

namespace {

// Each primitive of `original` decimated to half its triangles (meshopt_simplify, 2% error
// bound), in the original's own node and mesh structure, without UVs or materials.
std::vector<OutputPrimitive> decimated(const LoadedScene& original) {
  std::vector<OutputPrimitive> out;
  for (const MeshPrimitive& p : original.primitives) {
    OutputPrimitive o;
    o.remeshNode = p.node;
    o.remeshMesh = p.mesh;
    o.remeshPrimitive = p.primitive;
    o.worldFromLocal = p.worldFromLocal;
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
  std::system((validate + " >" + uvp_test::shellQuote(log.string()) + " 2>&1").c_str());
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  INFO(text);
  const auto counts = validatorCounts(text);
  for (const auto& [originalFile, outputFile] : judged) {
    CAPTURE(outputFile);
    REQUIRE(counts.count(originalFile) == 1);
    REQUIRE(counts.count(outputFile) == 1);
    // No error or warning the original does not have already (ClearCoatTest's own: a clearcoat
    // normal texture without TANGENT, which neither file provides).
    CHECK(counts.at(outputFile).first <= counts.at(originalFile).first);
    CHECK(counts.at(outputFile).second <= counts.at(originalFile).second);
  }
}
