// Hostile and broken input, through the CLI binary (issue 6). For every bad input: no crash (no
// signal), no hang, exit code 2 (invalid) or 3 (unsupported), exactly one line on stderr that
// starts with "gltf-uvpreserve: " and names the file, no output file left, inputs untouched.
// Inputs: every glTF/GLB file of Debian's assimp-testmodels, and mutants of the bundled sample
// (truncations, bit flips, lying chunk lengths, JSON edits made with nlohmann::json).
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<unsigned char>;

void writeBytes(const fs::path& p, const Bytes& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

void writeText(const fs::path& p, const std::string& s) { writeBytes(p, Bytes(s.begin(), s.end())); }

fs::path assetsDir() { return fs::path(UVP_SOURCE_DIR) / "assets"; }
fs::path sampleScene() { return assetsDir() / "sample_scene.glb"; }
fs::path sampleRemesh() { return assetsDir() / "sample_remesh.glb"; }

fs::path freshDir(const std::string& name) {
  fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "bad-input" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Fast options for the many runs whose input loads: the checks here are about input handling.
const char* const kFast = "--refine 0 --fit point";

// ------------------------------------------------------------------------------------------------
// GLB bytes

using uvp_test::Glb;
using uvp_test::makeGlb;
using uvp_test::parseGlb;
using uvp_test::setU32;
using uvp_test::u32At;

// Appends bytes to the BIN chunk (4-byte aligned), adds a bufferView for them, fixes byteLength.
int appendView(Glb& g, const Bytes& data) {
  while (g.bin.size() % 4) g.bin.push_back(0);
  const size_t at = g.bin.size();
  g.bin.insert(g.bin.end(), data.begin(), data.end());
  while (g.bin.size() % 4) g.bin.push_back(0);
  g.doc["buffers"][0]["byteLength"] = g.bin.size();
  g.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", data.size()}});
  return int(g.doc["bufferViews"].size()) - 1;
}

// Byte offset in BIN of element `element`, component `component` of accessor `accessor`.
size_t elementOffset(const Glb& g, int accessor, size_t element, size_t componentBytes, size_t component = 0) {
  const json& a = g.doc["accessors"][size_t(accessor)];
  const json& v = g.doc["bufferViews"][a["bufferView"].get<size_t>()];
  const size_t viewOffset = v.value("byteOffset", size_t(0));
  const size_t accessorOffset = a.value("byteOffset", size_t(0));
  const int type = a["type"] == "SCALAR" ? 1 : a["type"] == "VEC2" ? 2 : a["type"] == "VEC3" ? 3 : 4;
  const size_t stride = v.value("byteStride", size_t(type) * componentBytes);
  return viewOffset + accessorOffset + element * stride + component * componentBytes;
}

void setFloat(Glb& g, int accessor, size_t element, size_t component, float value) {
  std::memcpy(g.bin.data() + elementOffset(g, accessor, element, 4, component), &value, 4);
}
float getFloat(const Glb& g, int accessor, size_t element, size_t component) {
  float v;
  std::memcpy(&v, g.bin.data() + elementOffset(g, accessor, element, 4, component), 4);
  return v;
}

uint32_t getIndex(const Glb& g, int accessor, size_t element) {
  const int ct = g.doc["accessors"][size_t(accessor)]["componentType"].get<int>();
  const size_t n = ct == 5125 ? 4 : ct == 5123 ? 2 : 1;
  const size_t at = elementOffset(g, accessor, element, n);
  uint32_t v = 0;
  for (size_t k = 0; k < n; ++k) v |= uint32_t(g.bin[at + k]) << (8 * k);
  return v;
}
void setIndex(Glb& g, int accessor, size_t element, uint32_t value) {
  const int ct = g.doc["accessors"][size_t(accessor)]["componentType"].get<int>();
  const size_t n = ct == 5125 ? 4 : ct == 5123 ? 2 : 1;
  const size_t at = elementOffset(g, accessor, element, n);
  for (size_t k = 0; k < n; ++k) g.bin[at + k] = (value >> (8 * k)) & 0xFF;
}

int attribute(const Glb& g, const char* name) {
  return g.doc["meshes"][0]["primitives"][0]["attributes"][name].get<int>();
}
int indicesOf(const Glb& g) { return g.doc["meshes"][0]["primitives"][0]["indices"].get<int>(); }

// ------------------------------------------------------------------------------------------------
// Running the CLI

struct Outcome {
  bool signaled = false;
  int signal = 0;
  int code = -1;
  std::string err;
  std::vector<std::string> left;  // files in the output folder afterwards
  bool inputsChanged = false;
};

// Runs `SCENE REMESH -o OUTDIR/out.glb EXTRA` with a fresh output folder. memLimitKb > 0 runs it
// under `ulimit -v` (not with AddressSanitizer, which reserves terabytes of address space).
// A run that takes more than 120 s is killed (a hang shows as SIGKILL).
Outcome runCli(const fs::path& scene, const fs::path& remesh, const fs::path& outDir, const std::string& extra = "",
               long memLimitKb = 0) {
  const Bytes sceneBefore = uvp_test::readFileBytes(scene), remeshBefore = uvp_test::readFileBytes(remesh);
  fs::remove_all(outDir);
  fs::create_directories(outDir);
  const fs::path errFile = outDir.string() + ".stderr";
  std::string cmd;
#if !defined(__SANITIZE_ADDRESS__)
  if (memLimitKb > 0) cmd += "ulimit -v " + std::to_string(memLimitKb) + " && ";
#else
  (void)memLimitKb;
#endif
  cmd += "exec timeout -s KILL 120 " + uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(scene.string()) + " " + uvp_test::shellQuote(remesh.string()) + " -o " +
         uvp_test::shellQuote((outDir / "out.glb").string()) + " " + extra + " 2>" + uvp_test::shellQuote(errFile.string()) + " >/dev/null";
  const int rc = std::system(cmd.c_str());
  Outcome o;
  if (rc != -1 && WIFSIGNALED(rc)) {
    o.signaled = true;
    o.signal = WTERMSIG(rc);
  } else if (rc != -1 && WIFEXITED(rc)) {
    o.code = WEXITSTATUS(rc);
    if (o.code > 128) {  // the shell reports a signalled child as 128 + signal
      o.signaled = true;
      o.signal = o.code - 128;
    }
  }
  const Bytes err = uvp_test::readFileBytes(errFile);
  o.err.assign(err.begin(), err.end());
  fs::remove(errFile);
  for (const auto& e : fs::directory_iterator(outDir)) o.left.push_back(e.path().filename().string());
  o.inputsChanged = uvp_test::readFileBytes(scene) != sceneBefore || uvp_test::readFileBytes(remesh) != remeshBefore;
  return o;
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

std::string describe(const std::string& what, const Outcome& o) {
  return what + ": exit " + std::to_string(o.code) + (o.signaled ? " signal " + std::to_string(o.signal) : "") +
         ", stderr: " + o.err;
}

// The contract for any input: exit 0, 2 or 3; on failure exactly one line naming `file`
// (and containing `needle`), no output left; always inputs untouched. Returns the exit code.
int checkContract(const std::string& what, const Outcome& o, const std::string& file,
                  const std::set<int>& allowed = {0, 2, 3}, const std::string& needle = "") {
  const std::string d = describe(what, o);
  CHECK_MESSAGE(!o.signaled, d);
  CHECK_MESSAGE(allowed.count(o.code) == 1, d);
  CHECK_MESSAGE(!o.inputsChanged, d);
  if (o.code == 0) {
    CHECK_MESSAGE(o.left == std::vector<std::string>{"out.glb"}, d);
  } else {
    CHECK_MESSAGE(lines(o.err) == 1, d);
    CHECK_MESSAGE(o.err.rfind("gltf-uvpreserve: ", 0) == 0, d);
    CHECK_MESSAGE(o.err.find("gltf-uvpreserve: warning") == std::string::npos, d);
    const std::string shouldName = d + " (should name " + file + ")";
    CHECK_MESSAGE(o.err.find(file) != std::string::npos, shouldName);
    const std::string shouldSay = d + " (should say '" + needle + "')";
    if (!needle.empty()) CHECK_MESSAGE(o.err.find(needle) != std::string::npos, shouldSay);
    CHECK_MESSAGE(o.left.empty(), d);
  }
  return o.code;
}

// A mutant: bytes written to IN/<name>.glb and run as SCENE (with the sample remesh) or REMESH
// (with the sample scene).
struct Mutant {
  std::string name;
  Bytes bytes;
  bool asScene = true;
  std::set<int> allowed{2};
  std::string needle;
  std::string extension = ".glb";
};

struct Tally {
  size_t runs = 0, ok = 0, invalid = 0, unsupported = 0;
  void add(int code) {
    ++runs;
    ok += code == 0;
    invalid += code == 2;
    unsupported += code == 3;
  }
  std::string text() const {
    return std::to_string(runs) + " runs: " + std::to_string(ok) + " exit 0, " + std::to_string(invalid) +
           " exit 2, " + std::to_string(unsupported) + " exit 3";
  }
};

int runMutant(const fs::path& dir, const Mutant& m, Tally& tally, const std::string& extra = "", long memLimitKb = 0) {
  const fs::path input = dir / (m.name + m.extension);
  writeBytes(input, m.bytes);
  const Outcome o = m.asScene ? runCli(input, sampleRemesh(), dir / "out", extra, memLimitKb)
                              : runCli(sampleScene(), input, dir / "out", extra, memLimitKb);
  const int code = checkContract(m.name, o, input.string(), m.allowed, m.needle);
  tally.add(code);
  fs::remove(input);
  return code;
}

// Fixed-seed LCG (Numerical Recipes constants): the same mutants on every run.
struct Lcg {
  uint64_t state;
  explicit Lcg(uint64_t seed) : state(seed) {}
  uint32_t next() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return uint32_t(state >> 33);
  }
  size_t below(size_t n) { return size_t(next()) % n; }
};

Bytes edited(const Bytes& glb, const std::function<void(Glb&)>& edit) {
  Glb g = parseGlb(glb);
  edit(g);
  return makeGlb(g.doc, g.bin);
}

}  // namespace

// ------------------------------------------------------------------------------------------------

TEST_CASE("bad input: every glTF, GLB, OBJ and PLY file of Debian's assimp-testmodels") {
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator("/usr/share/assimp", ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".gltf" || ext == ".glb" || ext == ".obj" || ext == ".ply") files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  REQUIRE_MESSAGE(!files.empty(), "assimp-testmodels is not installed (scripts/setup.sh installs it)");
  const fs::path dir = freshDir("assimp");
  Tally asScene, asRemesh;
  for (const fs::path& f : files) {
    asScene.add(checkContract("SCENE " + f.string(), runCli(f, sampleRemesh(), dir / "out", kFast), f.string()));
    asRemesh.add(checkContract("REMESH " + f.string(), runCli(sampleScene(), f, dir / "out", kFast), f.string()));
  }
  MESSAGE(files.size(), " assimp-testmodels glTF/GLB/OBJ/PLY files; as SCENE: ", asScene.text(), "; as REMESH: ",
          asRemesh.text());
}

TEST_CASE("bad input: truncated GLB files") {
  const fs::path dir = freshDir("truncated");
  Tally tally;
  for (bool scene : {true, false}) {
    const Bytes full = uvp_test::readFileBytes(scene ? sampleScene() : sampleRemesh());
    const size_t jsonEnd = 20 + u32At(full, 12);
    // Every chunk boundary (header fields, chunk headers, chunk ends) and one byte either side.
    std::set<size_t> cuts;
    for (size_t b : {size_t(0), size_t(4), size_t(8), size_t(12), size_t(16), size_t(20), jsonEnd, jsonEnd + 4,
                     jsonEnd + 8, full.size()})
      for (long d : {-1L, 0L, 1L})
        if (long(b) + d >= 0 && size_t(long(b) + d) < full.size()) cuts.insert(size_t(long(b) + d));
    Lcg lcg(scene ? 6 : 66);
    for (int k = 0; k < 50; ++k) cuts.insert(lcg.below(full.size()));
    for (size_t cut : cuts) {
      Mutant m;
      m.name = std::string(scene ? "scene" : "remesh") + "-cut-" + std::to_string(cut);
      m.bytes.assign(full.begin(), full.begin() + long(cut));
      m.asScene = scene;
      runMutant(dir, m, tally);
    }
  }
  MESSAGE("truncated mutants: ", tally.text());
}

TEST_CASE("bad input: bit flips") {
  const fs::path dir = freshDir("bitflips");
  Tally tally;
  for (bool scene : {true, false}) {
    const Bytes full = uvp_test::readFileBytes(scene ? sampleScene() : sampleRemesh());
    const size_t jsonEnd = 20 + u32At(full, 12);
    Lcg lcg(scene ? 1234 : 4321);
    for (int k = 0; k < 100; ++k) {
      // Half in the header and JSON (the structure), half anywhere.
      const size_t at = k % 2 == 0 ? lcg.below(jsonEnd) : lcg.below(full.size());
      const int bit = int(lcg.below(8));
      Mutant m;
      m.name = std::string(scene ? "scene" : "remesh") + "-flip-" + std::to_string(at) + "-" + std::to_string(bit);
      m.bytes = full;
      m.bytes[at] ^= uint8_t(1u << bit);
      m.asScene = scene;
      m.allowed = {0, 2, 3};
      runMutant(dir, m, tally, kFast);
    }
  }
  MESSAGE("bit-flip mutants: ", tally.text());
}

TEST_CASE("bad input: GLB headers and chunk lengths that lie") {
  const fs::path dir = freshDir("chunks");
  const Bytes full = uvp_test::readFileBytes(sampleScene());
  const size_t jsonLength = u32At(full, 12), jsonEnd = 20 + jsonLength;
  const size_t binLength = u32At(full, jsonEnd);
  std::vector<Mutant> ms;
  auto add = [&](const std::string& name, size_t at, uint32_t value, std::set<int> allowed = {2},
                 const std::string& needle = "") {
    Mutant m;
    m.name = name;
    m.bytes = full;
    setU32(m.bytes, at, value);
    m.allowed = allowed;
    m.needle = needle;
    ms.push_back(m);
  };
  add("magic-GLTF", 0, 0x46544C47u, {2}, "magic");
  add("version-1", 4, 1, {2, 3}, "version");
  add("version-3", 4, 3, {2, 3}, "version");
  add("version-0", 4, 0, {2, 3}, "version");
  add("length-plus-1", 8, uint32_t(full.size() + 1));
  add("length-minus-1", 8, uint32_t(full.size() - 1));
  add("length-0", 8, 0);
  add("length-huge", 8, 0xFFFFFFFFu);
  add("json-length-plus-4", 12, uint32_t(jsonLength + 4));
  add("json-length-minus-4", 12, uint32_t(jsonLength - 4));
  add("json-length-0", 12, 0);
  add("json-length-huge", 12, 0xFFFFFFFFu);
  add("json-type-bin", 16, 0x004E4942u);
  add("bin-length-plus-4", jsonEnd, uint32_t(binLength + 4));
  add("bin-length-minus-4", jsonEnd, uint32_t(binLength - 4));
  add("bin-length-0", jsonEnd, 0);
  add("bin-length-huge", jsonEnd, 0xFFFFFFFFu);
  add("bin-type-json", jsonEnd + 4, 0x4E4F534Au);
  {
    Mutant m;  // bytes after the declared length: ignored
    m.name = "trailing-garbage";
    m.bytes = full;
    m.bytes.insert(m.bytes.end(), 64, 0xEE);
    m.allowed = {0, 2};
    ms.push_back(m);
    m.name = "empty-file";
    m.bytes.clear();
    m.allowed = {2};
    ms.push_back(m);
    m.name = "header-only";
    m.bytes.assign(full.begin(), full.begin() + 12);
    ms.push_back(m);
  }
  {
    Mutant m;  // an unknown third chunk: the spec says to skip it
    m.name = "third-chunk";
    m.bytes = full;
    Bytes extra(16, 0x11);
    setU32(extra, 0, 8);
    setU32(extra, 4, 0x12345678u);
    m.bytes.insert(m.bytes.end(), extra.begin(), extra.end());
    setU32(m.bytes, 8, uint32_t(m.bytes.size()));
    m.allowed = {0, 2};
    ms.push_back(m);
  }
  {
    Mutant m;  // a .gltf that is GLB bytes, and a .glb that is JSON text
    m.name = "json-as-glb";
    const std::string text = parseGlb(full).doc.dump();
    m.bytes.assign(text.begin(), text.end());
    m.needle = "magic";
    ms.push_back(m);
  }
  Tally tally;
  for (const Mutant& m : ms) runMutant(dir, m, tally, kFast, 400000);
  MESSAGE("header/chunk mutants: ", tally.text());
}

TEST_CASE("bad input: JSON mutants of the sample") {
  const fs::path dir = freshDir("json");
  const Bytes scene = uvp_test::readFileBytes(sampleScene()), remesh = uvp_test::readFileBytes(sampleRemesh());
  std::vector<Mutant> ms;
  auto add = [&](const std::string& name, bool asScene, std::set<int> allowed, const std::string& needle,
                 const std::function<void(Glb&)>& edit) {
    Mutant m;
    m.name = name;
    m.asScene = asScene;
    m.bytes = edited(asScene ? scene : remesh, edit);
    m.allowed = allowed;
    m.needle = needle;
    ms.push_back(m);
  };
  const std::set<int> two{2}, three{3}, zero{0}, any{0, 2, 3};

  // Accessors and views pointing past the buffer.
  add("accessor-count-past-view", true, two, "accessor 0", [](Glb& g) { g.doc["accessors"][0]["count"] = 48930; });
  add("accessor-count-huge", true, two, "accessor 0", [](Glb& g) { g.doc["accessors"][0]["count"] = 4000000000u; });
  add("accessor-offset-past-view", true, two, "accessor 0",
      [](Glb& g) { g.doc["accessors"][0]["byteOffset"] = 1 << 30; });
  add("accessor-offset-negative", true, two, "", [](Glb& g) { g.doc["accessors"][0]["byteOffset"] = -4; });
  add("accessor-count-negative", true, two, "", [](Glb& g) { g.doc["accessors"][0]["count"] = -1; });
  add("accessor-count-fraction", true, two, "", [](Glb& g) { g.doc["accessors"][0]["count"] = 10.5; });
  add("accessor-count-string", true, two, "", [](Glb& g) { g.doc["accessors"][0]["count"] = "many"; });
  add("accessor-no-view-huge-count", true, two, "accessor 2", [](Glb& g) {
    g.doc["accessors"][2].erase("bufferView");
    g.doc["accessors"][2]["count"] = 2000000000u;
  });
  add("accessor-sparse-huge", true, two, "accessor 2", [](Glb& g) {
    g.doc["accessors"][2]["sparse"] = {{"count", 1000000000},
                                       {"indices", {{"bufferView", 3}, {"componentType", 5125}}},
                                       {"values", {{"bufferView", 2}}}};
  });
  add("accessor-type-mismatch", true, two, "POSITION", [](Glb& g) { g.doc["accessors"][0]["type"] = "VEC2"; });
  add("accessor-component-type-invalid", true, two, "", [](Glb& g) { g.doc["accessors"][0]["componentType"] = 5130; });
  add("indices-float", true, two, "indices", [](Glb& g) { g.doc["accessors"][3]["componentType"] = 5126; });
  add("accessor-missing", true, two, "", [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9; });
  add("view-past-buffer", true, two, "bufferView 0", [](Glb& g) { g.doc["bufferViews"][0]["byteLength"] = 1000000000; });
  add("view-offset-huge", true, two, "bufferView 0",
      [](Glb& g) { g.doc["bufferViews"][0]["byteOffset"] = uint64_t(1) << 62; });
  add("view-stride-too-small", true, two, "byteStride", [](Glb& g) { g.doc["bufferViews"][0]["byteStride"] = 4; });
  add("view-stride-too-large", true, two, "accessor 0", [](Glb& g) { g.doc["bufferViews"][0]["byteStride"] = 252; });
  add("view-buffer-missing", true, two, "bufferView 0", [](Glb& g) { g.doc["bufferViews"][0]["buffer"] = 3; });
  add("buffer-bytelength-huge", true, two, "buffer 0", [](Glb& g) { g.doc["buffers"][0]["byteLength"] = 4000000000u; });
  add("buffer-bytelength-zero", true, two, "buffer 0", [](Glb& g) { g.doc["buffers"][0]["byteLength"] = 0; });
  add("buffer-second-without-uri", true, two, "buffer 1",
      [](Glb& g) { g.doc["buffers"].push_back({{"byteLength", 3000000000u}}); });
  add("buffer-data-uri-huge-length", true, two, "buffer 1", [](Glb& g) {
    g.doc["buffers"].push_back({{"byteLength", 3000000000u}, {"uri", "data:application/octet-stream;base64,AAAA"}});
  });
  add("image-view-missing", true, two, "image 0", [](Glb& g) { g.doc["images"][0]["bufferView"] = 77; });

  // Indices, positions and UVs.
  add("index-past-vertices", true, two, "out of range",
      [](Glb& g) { setIndex(g, indicesOf(g), 5, 60000); });
  add("index-past-vertices-remesh", false, two, "out of range",
      [](Glb& g) { setIndex(g, indicesOf(g), 100, 0xFFFFFFFFu); });
  add("index-equal-vertex-count", false, two, "out of range", [](Glb& g) {
    setIndex(g, indicesOf(g), 7, g.doc["accessors"][size_t(attribute(g, "POSITION"))]["count"].get<uint32_t>());
  });
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  add("position-nan", true, two, "not finite", [&](Glb& g) { setFloat(g, attribute(g, "POSITION"), 7, 0, nan); });
  add("position-inf-remesh", false, two, "not finite",
      [&](Glb& g) { setFloat(g, attribute(g, "POSITION"), 11, 2, -inf); });
  add("position-huge-translation", false, two, "not finite",
      [](Glb& g) { g.doc["nodes"][0]["scale"] = {3e38, 3e38, 3e38}; });
  add("uv-nan", true, two, "TEXCOORD_0", [&](Glb& g) { setFloat(g, attribute(g, "TEXCOORD_0"), 3, 1, nan); });
  add("uv-inf", true, two, "TEXCOORD_0", [&](Glb& g) { setFloat(g, attribute(g, "TEXCOORD_0"), 30, 0, inf); });
  add("normal-nan-remesh", false, any, "", [&](Glb& g) { setFloat(g, attribute(g, "NORMAL"), 5, 0, nan); });

  // Degenerate triangles are valid input: they must convert.
  auto degenerate = [](Glb& g) {
    const int ia = indicesOf(g), ip = attribute(g, "POSITION");
    const uint32_t a = getIndex(g, ia, 0), b = getIndex(g, ia, 1);
    setIndex(g, ia, 2, a);  // (a, b, a): a repeated index
    for (int k = 3; k < 6; ++k) setIndex(g, ia, size_t(k), getIndex(g, ia, 3));  // (c, c, c)
    const uint32_t p = getIndex(g, ia, 6), q = getIndex(g, ia, 7), r = getIndex(g, ia, 8);
    for (size_t c = 0; c < 3; ++c)  // r on the segment pq: zero area, three distinct indices
      setFloat(g, ip, r, c, 0.5f * (getFloat(g, ip, p, c) + getFloat(g, ip, q, c)));
    (void)b;
  };
  add("degenerate-triangles-remesh", false, zero, "", degenerate);
  add("degenerate-triangles-scene", true, zero, "", degenerate);

  // Primitives with fewer than 3 vertices, empty meshes, modes.
  add("extra-primitive-two-vertices", false, zero, "", [](Glb& g) {
    g.doc["accessors"].push_back({{"bufferView", 0}, {"componentType", 5126}, {"count", 2}, {"type", "VEC3"}});
    const size_t a = g.doc["accessors"].size() - 1;
    g.doc["meshes"][0]["primitives"].push_back({{"attributes", {{"POSITION", a}}}});
  });
  auto onlyVertices = [](int n) {
    return [n](Glb& g) {
      g.doc["accessors"][0]["count"] = n;
      g.doc["meshes"][0]["primitives"][0].erase("indices");
      g.doc["meshes"][0]["primitives"][0]["attributes"].erase("NORMAL");
    };
  };
  add("only-primitive-two-vertices", false, two, "no triangle primitives", onlyVertices(2));
  add("only-primitive-one-vertex", false, two, "no triangle primitives", onlyVertices(1));
  add("only-primitive-zero-vertices", false, two, "", onlyVertices(0));
  add("two-indices", false, two, "no triangle primitives", [](Glb& g) {
    g.doc["accessors"][size_t(indicesOf(g))]["count"] = 2;
  });
  add("mesh-without-primitives", false, two, "", [](Glb& g) { g.doc["meshes"][0]["primitives"] = json::array(); });
  add("no-meshes", false, two, "", [](Glb& g) {
    g.doc.erase("meshes");
    g.doc["nodes"][1].erase("mesh");
  });
  add("scene-without-nodes", false, two, "no triangle primitives", [](Glb& g) { g.doc["scenes"][0]["nodes"] = json::array(); });
  add("mode-points", false, two, "no triangle primitives", [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["mode"] = 0; });
  add("mode-unknown", false, two, "", [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["mode"] = 99; });
  add("no-position", false, two, "", [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["attributes"].erase("POSITION"); });

  // Node graphs.
  add("node-own-child", false, two, "node 1", [](Glb& g) { g.doc["nodes"][1]["children"] = {1}; });
  add("node-cycle-of-two", false, two, "cycle", [](Glb& g) {
    g.doc["nodes"][1]["children"] = {0};
    g.doc["scenes"][0]["nodes"] = json::array();
    g.doc.erase("scene");
    g.doc.erase("scenes");
  });
  add("node-cycle-under-root", false, two, "", [](Glb& g) {
    g.doc["nodes"].push_back({{"name", "a"}, {"children", {3}}});
    g.doc["nodes"].push_back({{"name", "b"}, {"children", {2}}});
    g.doc["nodes"][1]["children"] = {2};
  });
  add("node-two-parents", false, two, "two parents", [](Glb& g) {
    g.doc["nodes"].push_back({{"name", "p2"}, {"children", {1}}});
  });
  add("node-child-missing", false, two, "node", [](Glb& g) { g.doc["nodes"][1]["children"] = {99}; });
  add("scene-node-missing", false, two, "", [](Glb& g) { g.doc["scenes"][0]["nodes"] = {5}; });
  add("default-scene-missing", false, two, "scene", [](Glb& g) { g.doc["scene"] = 4; });
  add("deep-extras", false, two, "nested", [](Glb& g) {
    json deep = json::object();
    for (int k = 0; k < 300; ++k) deep = json{{"x", deep}};  // the reader allows 128
    g.doc["extras"] = deep;
  });
  add("rotation-zero", false, two, "node 1", [](Glb& g) { g.doc["nodes"][1]["rotation"] = {0, 0, 0, 0}; });
  add("matrix-singular", false, any, "", [](Glb& g) {
    g.doc["nodes"][1].erase("rotation");
    g.doc["nodes"][1].erase("translation");
    g.doc["nodes"][1]["matrix"] = json::array({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1});
  });
  add("matrix-short", false, two, "matrix", [](Glb& g) { g.doc["nodes"][1]["matrix"] = {1, 0, 0}; });

  // References.
  add("material-missing", true, two, "material", [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["material"] = 8; });
  add("texture-missing", true, two, "texture", [](Glb& g) {
    g.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 8;
  });
  add("texture-source-missing", true, two, "image", [](Glb& g) { g.doc["textures"][0]["source"] = 8; });
  add("sampler-missing", true, two, "sampler", [](Glb& g) { g.doc["textures"][0]["sampler"] = 8; });

  // Document level.
  add("no-asset", true, two, "asset", [](Glb& g) { g.doc.erase("asset"); });
  add("version-3", true, three, "version", [](Glb& g) { g.doc["asset"]["version"] = "3.0"; });
  // Draco data that is not Draco (the primitive's own index bytes).
  for (const bool asScene : {true, false})
    add(asScene ? "draco-garbage" : "draco-garbage-remesh", asScene, two, "KHR_draco_mesh_compression", [](Glb& g) {
      g.doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
      g.doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
      json& prim = g.doc["meshes"][0]["primitives"][0];
      prim["extensions"]["KHR_draco_mesh_compression"] = {
          {"bufferView", g.doc["accessors"][prim["indices"].get<size_t>()]["bufferView"]}, {"attributes", {{"POSITION", 0}}}};
    });
  add("requires-unknown", true, three, "EXT_made_up", [](Glb& g) { g.doc["extensionsRequired"] = {"EXT_made_up"}; });
  add("extensions-required-not-array", true, two, "", [](Glb& g) { g.doc["extensionsRequired"] = 7; });
  add("root-array", true, two, "", [](Glb& g) { g.doc = json::array({1, 2}); });
  add("meshes-not-array", true, two, "", [](Glb& g) { g.doc["meshes"] = 1; });
  add("accessors-contain-string", true, two, "", [](Glb& g) { g.doc["accessors"][1] = "x"; });
  {
    Mutant m;  // JSON that does not parse
    m.name = "json-invalid";
    Glb g = parseGlb(scene);
    std::string text = g.doc.dump();
    text.resize(text.size() / 2);
    while (text.size() % 4) text += ' ';
    m.bytes = makeGlb(json::object(), g.bin);
    Bytes out(20, 0);
    std::memcpy(out.data(), "glTF", 4);
    setU32(out, 4, 2);
    setU32(out, 12, uint32_t(text.size()));
    setU32(out, 16, 0x4E4F534Au);
    out.insert(out.end(), text.begin(), text.end());
    setU32(out, 8, uint32_t(out.size()));
    m.bytes = out;
    m.needle = "JSON";
    ms.push_back(m);
  }

  Tally tally;
  for (const Mutant& m : ms) runMutant(dir, m, tally, kFast, 400000);
  MESSAGE("JSON mutants: ", tally.text());
}

TEST_CASE("bad input: declared sizes far beyond the file are refused before allocating") {
  // Under `ulimit -v 400000` (400 MB of address space; a normal run needs < 200 MB): an
  // allocation of the declared size would fail and be reported as "out of memory".
  const fs::path dir = freshDir("sizes");
  const Bytes scene = uvp_test::readFileBytes(sampleScene());
  std::vector<Mutant> ms;
  auto add = [&](const std::string& name, const std::function<void(Glb&)>& edit) {
    Mutant m;
    m.name = name;
    m.bytes = edited(scene, edit);
    ms.push_back(m);
  };
  add("buffer-4g", [](Glb& g) { g.doc["buffers"][0]["byteLength"] = 4294967295u; });
  add("buffer-1e18", [](Glb& g) { g.doc["buffers"][0]["byteLength"] = uint64_t(1e18); });
  add("accessor-count-4g", [](Glb& g) { g.doc["accessors"][0]["count"] = 4294967295u; });
  add("accessor-count-1e15-no-view", [](Glb& g) {
    g.doc["accessors"][1].erase("bufferView");
    g.doc["accessors"][1]["count"] = uint64_t(1e15);
  });
  add("indices-count-1e9", [](Glb& g) { g.doc["accessors"][3]["count"] = 1000000000; });
  add("data-uri-buffer-1e12", [](Glb& g) {
    g.doc["buffers"].push_back({{"byteLength", uint64_t(1e12)}, {"uri", "data:application/octet-stream;base64,AAAA"}});
  });
  Tally tally;
  for (const Mutant& m : ms) {
    runMutant(dir, m, tally, kFast, 400000);
  }
  // The same, checked for the message: refused by a size check, not by running out of memory.
  for (const Mutant& m : ms) {
    const fs::path input = dir / (m.name + ".glb");
    writeBytes(input, m.bytes);
    const Outcome o = runCli(input, sampleRemesh(), dir / "out", kFast, 400000);
    CHECK_MESSAGE(o.err.find("out of memory") == std::string::npos, describe(m.name, o));
    fs::remove(input);
  }
  MESSAGE("declared-size mutants under ulimit -v 400000: ", tally.text());
}

TEST_CASE("bad input: EXT_meshopt_compression streams that lie") {
  // Our own -c output of the sample, then its compressed views broken one way at a time. The
  // codec has no checksum: garbage inside an attribute stream may still decode (to other
  // numbers), so those mutants may convert; everything else must be refused naming the file.
  const fs::path dir = freshDir("meshopt");
  const Outcome made = runCli(sampleScene(), sampleRemesh(), dir / "made", std::string(kFast) + " -c");
  REQUIRE_MESSAGE(made.code == 0, describe("making the -c sample", made));
  const Bytes compressed = uvp_test::readFileBytes(dir / "made" / "out.glb");
  const Glb base = parseGlb(compressed);
  int triangles = -1, attributes = -1;
  for (size_t i = 0; i < base.doc["bufferViews"].size(); ++i) {
    const json& v = base.doc["bufferViews"][i];
    if (!v.contains("extensions") || !v["extensions"].contains("EXT_meshopt_compression")) continue;
    const std::string mode = v["extensions"]["EXT_meshopt_compression"]["mode"].get<std::string>();
    if (mode == "TRIANGLES" && triangles < 0) triangles = int(i);
    if (mode == "ATTRIBUTES" && attributes < 0) attributes = int(i);
  }
  REQUIRE(triangles >= 0);
  REQUIRE(attributes >= 0);
  auto ext = [](Glb& g, int view) -> json& { return g.doc["bufferViews"][size_t(view)]["extensions"]["EXT_meshopt_compression"]; };
  auto streamXor = [&](int view, size_t from, size_t to, unsigned char with) {
    return [=](Glb& g) {
      const json& e = ext(g, view);
      const size_t at = e.value("byteOffset", size_t(0)), length = e["byteLength"].get<size_t>();
      for (size_t k = from; k < std::min(to, length); ++k) g.bin[at + k] ^= with;
    };
  };
  struct Case { std::string name; std::function<void(Glb&)> edit; std::set<int> allowed; std::string needle; };
  const std::vector<Case> cases = {
      {"triangles-garbage", streamXor(triangles, 1, 400, 0x5a), {2}, "malformed"},
      {"triangles-garbage-ff", streamXor(triangles, 1, 400, 0xff), {2}, "malformed"},
      {"triangles-bad-header", streamXor(triangles, 0, 1, 0xe1), {2}, "malformed"},
      {"triangles-truncated", [&](Glb& g) { ext(g, triangles)["byteLength"] = ext(g, triangles)["byteLength"].get<size_t>() / 2; }, {2}, "malformed"},
      {"attributes-garbage", streamXor(attributes, 8, 200, 0x5a), {0, 2}, ""},
      {"attributes-bad-header", streamXor(attributes, 0, 1, 0xa0), {2}, "malformed"},
      {"past-the-buffer", [&](Glb& g) { ext(g, attributes)["byteLength"] = 1000000000; }, {2}, "exceed"},
      {"unknown-mode", [&](Glb& g) { ext(g, attributes)["mode"] = "BOGUS"; }, {2}, "unknown mode"},
      {"unknown-filter", [&](Glb& g) { ext(g, attributes)["filter"] = "BOGUS"; }, {2, 3}, ""},
      {"count-huge", [&](Glb& g) { ext(g, attributes)["count"] = 1000000000; }, {2}, ""},
      {"stride-zero", [&](Glb& g) { ext(g, attributes)["byteStride"] = 0; }, {2}, ""},
      {"no-buffer", [&](Glb& g) { ext(g, attributes)["buffer"] = 17; }, {2}, ""},
  };
  Tally tally;
  for (const Case& c : cases)
    for (bool asScene : {true, false}) {
      Mutant m;
      m.name = c.name + (asScene ? "-scene" : "-remesh");
      m.bytes = edited(compressed, c.edit);
      m.asScene = asScene;
      m.allowed = c.allowed;
      m.needle = c.needle;
      runMutant(dir, m, tally, kFast);
    }
  MESSAGE("EXT_meshopt_compression mutants: ", tally.text());
  CHECK(tally.runs == 2 * cases.size());
  CHECK(tally.invalid + tally.unsupported >= 2 * cases.size() - 2);  // only the attribute garbage may convert
}

TEST_CASE("bad input: an original without TEXCOORD_0 names the primitive") {
  const fs::path dir = freshDir("no-uvs");
  Mutant m;
  m.name = "scene-without-uvs";
  m.bytes = edited(uvp_test::readFileBytes(sampleScene()),
                   [](Glb& g) { g.doc["meshes"][0]["primitives"][0]["attributes"].erase("TEXCOORD_0"); });
  m.needle = "node 'last' mesh 'last' primitive 0 has no TEXCOORD_0";
  Tally tally;
  runMutant(dir, m, tally);
}

TEST_CASE("bad input: a remesh that already has UVs is converted with a warning") {
  const fs::path dir = freshDir("remesh-uvs");
  const Outcome o = runCli(sampleScene(), sampleScene(), dir / "out", kFast);
  REQUIRE_MESSAGE(o.code == 0, describe("scene as remesh", o));
  CHECK_MESSAGE(o.err.find("gltf-uvpreserve: warning: ") != std::string::npos, o.err);
  CHECK_MESSAGE(o.err.find("already has TEXCOORD_0; it is replaced") != std::string::npos, o.err);
}

TEST_CASE("bad input: a remesh with no triangles in common space with the original fails clearly") {
  const fs::path dir = freshDir("far");
  const Bytes remesh = uvp_test::readFileBytes(sampleRemesh());
  // Same names (paired by name) and renamed (paired by order), moved 1000 units away: nothing of
  // the remesh lies near the original, so the run fails (exit 2) naming both files.
  for (bool rename : {false, true}) {
    const fs::path input = dir / (rename ? "far-renamed.glb" : "far.glb");
    writeBytes(input, edited(remesh, [rename](Glb& g) {
                 g.doc["nodes"][0]["translation"] = {1000.0, 0.0, 0.0};
                 if (rename) {
                   g.doc["nodes"][1]["name"] = "elsewhere";
                   g.doc["meshes"][0]["name"] = "elsewhere_mesh";
                 }
               }));
    const Outcome o = runCli(sampleScene(), input, dir / "out", kFast);
    checkContract("far remesh " + input.string(), o, input.string(), {2}, "no triangles in common space");
    CHECK_MESSAGE(o.err.find(sampleScene().string()) != std::string::npos, o.err);
    CHECK_MESSAGE(o.err.find("--max-distance") != std::string::npos, o.err);
    // The bounding boxes say how: the same size, moved.
    CHECK_MESSAGE(o.err.find("the remesh is the original's size, moved by (1000") != std::string::npos, o.err);
  }
  // Exported in other units, or with another up axis: the message says which.
  // (each under a new root node with that transform, over the file's own)
  auto under = [](json transform) {
    return [transform](Glb& g) {
      json root = transform;
      root["children"] = {0};
      g.doc["nodes"].push_back(root);
      g.doc["scenes"][0]["nodes"] = {int(g.doc["nodes"].size()) - 1};
    };
  };
  const double h = std::sqrt(0.5);
  const std::vector<std::pair<std::function<void(Glb&)>, std::string>> misplaced = {
      {under({{"scale", {100.0, 100.0, 100.0}}}),
       "the remesh is about 100x the original's size, as if in centimetres against metres;"},
      {under({{"scale", {0.001, 0.001, 0.001}}, {"translation", {5.0, 0.0, 0.0}}}),
       "the remesh is about 1/1000 of the original's size, as if in metres against millimetres;"},
      {under({{"rotation", {h, 0.0, 0.0, h}}, {"translation", {5.0, 0.0, 0.0}}}),
       "the remesh's extents are the original's with y and z swapped, as if rotated by 90 degrees (a Z-up file "
       "against a Y-up one);"},
      {under({{"scale", {3.0, 3.0, 3.0}}, {"translation", {5.0, 0.0, 0.0}}}), "the remesh is 3x the original's size;"},
  };
  for (const auto& [edit, hint] : misplaced) {
    const fs::path input = dir / "misplaced.glb";
    writeBytes(input, edited(remesh, edit));
    const Outcome o = runCli(sampleScene(), input, dir / "out", kFast);
    checkContract("misplaced remesh " + input.string(), o, input.string(), {2}, "no triangles in common space");
    CHECK_MESSAGE(o.err.find(hint) != std::string::npos, o.err);
  }
  // One instance near the original and one far away: the run succeeds, the far copy is written
  // without UVs with a warning naming it, the near one has its UVs.
  const fs::path partial = dir / "partly-far.glb";
  writeBytes(partial, edited(remesh, [](Glb& g) {
               g.doc["nodes"].push_back({{"name", "far copy"}, {"mesh", 0}, {"translation", {1000.0, 0.0, 0.0}}});
               g.doc["scenes"][0]["nodes"].push_back(2);
             }));
  const Outcome o = runCli(sampleScene(), partial, dir / "out", kFast);
  REQUIRE_MESSAGE(o.code == 0, describe(partial.string(), o));
  CHECK_MESSAGE(o.err.find("gltf-uvpreserve: warning: ") != std::string::npos, o.err);
  CHECK_MESSAGE(o.err.find("written without UVs") != std::string::npos, o.err);
  CHECK_MESSAGE(o.err.find("--max-distance") != std::string::npos, o.err);
  CHECK_MESSAGE(o.err.find(partial.string()) != std::string::npos, o.err);
  const Glb out = parseGlb(uvp_test::readFileBytes(dir / "out" / "out.glb"));
  size_t with = 0, without = 0;
  for (const json& m : out.doc["meshes"])
    for (const json& p : m["primitives"]) (p["attributes"].contains("TEXCOORD_0") ? with : without)++;
  CHECK(with >= 1);
  CHECK(without >= 1);
}

TEST_CASE("bad input: a remesh turned or scaled against the original, still overlapping it, converts with a warning "
          "that says so") {
  const fs::path dir = freshDir("off-surface");
  const Bytes remesh = uvp_test::readFileBytes(sampleRemesh());
  // The sample as it is: no placement warning.
  {
    const Outcome o = runCli(sampleScene(), sampleRemesh(), dir / "out", kFast);
    REQUIRE_MESSAGE(o.code == 0, describe(sampleRemesh().string(), o));
    CHECK_MESSAGE(o.err.find("lies off") == std::string::npos, o.err);
    CHECK_MESSAGE(o.err.find("have no surface within") == std::string::npos, o.err);
  }
  // Under a root node turned 90 degrees about x (a Z-up export against a Y-up one) or scaled by
  // 1.1, about the origin: part of the remesh still lies within --max-distance, so the run
  // converts (exit 0, an output written), and a warning names the remesh, says its UVs are
  // unreliable and, where the bounding boxes tell, why.
  const double h = std::sqrt(0.5);
  const std::vector<std::pair<json, std::string>> misplaced = {
      {{{"rotation", {h, 0.0, 0.0, h}}},
       "so its UVs are unreliable: the remesh's extents are the original's with y and z swapped, as if rotated by 90 "
       "degrees (a Z-up file against a Y-up one)"},
      {{{"scale", {1.1, 1.1, 1.1}}}, "so its UVs are unreliable; check that both files use the same up axis, units and placement"},
  };
  for (const auto& [transform, hint] : misplaced) {
    const fs::path input = dir / "turned.glb";
    writeBytes(input, edited(remesh, [transform = transform](Glb& g) {
                 json root = transform;
                 root["children"] = {0};
                 g.doc["nodes"].push_back(root);
                 g.doc["scenes"][0]["nodes"] = {int(g.doc["nodes"].size()) - 1};
               }));
    const Outcome o = runCli(sampleScene(), input, dir / "out", kFast);
    REQUIRE_MESSAGE(o.code == 0, describe(input.string(), o));
    CHECK(fs::exists(dir / "out" / "out.glb"));
    CHECK_MESSAGE(o.err.find("gltf-uvpreserve: warning: " + input.string() + ": node 'last' mesh 'last_remesh' primitive 0 "
                             "(paired with node 'last' mesh 'last' primitive 0 in " + sampleScene().string() +
                             ") lies off the original surface: ") != std::string::npos, o.err);
    CHECK_MESSAGE(o.err.find(hint) != std::string::npos, o.err);
  }
}

TEST_CASE("bad input: an inside-out remesh (winding or normals reversed) converts as well as the outward one, with a "
          "warning") {
  const fs::path dir = freshDir("inside-out");
  const Bytes remesh = uvp_test::readFileBytes(sampleRemesh());
  auto p99Of = [](const fs::path& report) {
    return json::parse(uvp_test::readFileBytes(report))["quality"]["p99"].get<double>();
  };
  const std::string reportArg = " --report " + uvp_test::shellQuote((dir / "report.json").string());
  const Outcome plain = runCli(sampleScene(), sampleRemesh(), dir / "out", reportArg);
  REQUIRE_MESSAGE(plain.code == 0, describe(sampleRemesh().string(), plain));
  CHECK_MESSAGE(plain.err.find("inside out") == std::string::npos, plain.err);
  CHECK_MESSAGE(plain.err.find("normals reversed") == std::string::npos, plain.err);
  const double plainP99 = p99Of(dir / "report.json");
  // The primitive's accessor bytes, to turn its triangles or normals around in place.
  auto accessorBytes = [](Glb& g, const json& accessor, size_t& stride) -> uint8_t* {
    const json& view = g.doc["bufferViews"][accessor["bufferView"].get<size_t>()];
    stride = view.value("byteStride", size_t(0));
    return g.bin.data() + view.value("byteOffset", size_t(0)) + accessor.value("byteOffset", size_t(0));
  };
  for (int variant = 0; variant < 3; ++variant) {
    const bool winding = variant != 1, normals = variant != 0;
    CAPTURE(winding);
    CAPTURE(normals);
    const fs::path input = dir / "inside-out.glb";
    writeBytes(input, edited(remesh, [&](Glb& g) {
                 const json& primitive = g.doc["meshes"][0]["primitives"][0];
                 if (winding) {
                   const json& accessor = g.doc["accessors"][primitive["indices"].get<size_t>()];
                   REQUIRE(accessor["componentType"] == 5125);  // (32-bit indices in the sample)
                   size_t stride = 0;
                   uint8_t* at = accessorBytes(g, accessor, stride);
                   for (size_t t = 0; t < accessor["count"].get<size_t>() / 3; ++t)
                     std::swap_ranges(at + 12 * t + 4, at + 12 * t + 8, at + 12 * t + 8);
                 }
                 if (normals) {
                   const json& accessor = g.doc["accessors"][primitive["attributes"]["NORMAL"].get<size_t>()];
                   size_t stride = 0;
                   uint8_t* at = accessorBytes(g, accessor, stride);
                   for (size_t v = 0; v < accessor["count"].get<size_t>(); ++v)
                     for (int k = 0; k < 3; ++k) {
                       float x;
                       std::memcpy(&x, at + v * (stride ? stride : 12) + 4 * k, 4);
                       x = -x;
                       std::memcpy(at + v * (stride ? stride : 12) + 4 * k, &x, 4);
                     }
                 }
               }));
    const Outcome o = runCli(sampleScene(), input, dir / "out", reportArg);
    REQUIRE_MESSAGE(o.code == 0, describe(input.string(), o));
    CHECK_MESSAGE((o.err.find(" is inside out against the original (its triangles wound the other way, facing in): its "
                              "UVs were transferred as for the outward mesh") != std::string::npos) == winding, o.err);
    CHECK_MESSAGE((o.err.find(" has its normals reversed against the original's (pointing in)") != std::string::npos) ==
                      normals, o.err);
    // As good as the outward remesh (the same transfer, turned around: the writer's ordering of
    // the turned triangles can move the figure a little), and the report says what was turned.
    CHECK(p99Of(dir / "report.json") <= 1.05 * plainP99 + 0.01);
    const json report = json::parse(uvp_test::readFileBytes(dir / "report.json"));
    CHECK(report["primitives"][0]["winding_reversed"] == winding);
    CHECK(report["primitives"][0]["normals_reversed"] == normals);
  }
}

TEST_CASE("bad input: KTX2 and WebP images pass through as raw bytes") {
  const fs::path dir = freshDir("images");
  Bytes ktx2 = {0xAB, 'K', 'T', 'X', ' ', '2', '0', 0xBB, '\r', '\n', 0x1A, '\n'};
  for (int k = 0; k < 200; ++k) ktx2.push_back(uint8_t(k * 7 + 3));
  setU32(ktx2, 20, 64);  // pixelWidth
  setU32(ktx2, 24, 32);  // pixelHeight
  Bytes webp = {'R', 'I', 'F', 'F', 0, 0, 0, 0, 'W', 'E', 'B', 'P', 'V', 'P', '8', 'L', 40, 0, 0, 0, 0x2F};
  for (int k = 0; k < 150; ++k) webp.push_back(uint8_t(k * 13 + 1));
  setU32(webp, 4, uint32_t(webp.size() - 8));
  const fs::path input = dir / "scene-ktx2-webp.glb";
  writeBytes(input, edited(uvp_test::readFileBytes(sampleScene()), [&](Glb& g) {
               const int kv = appendView(g, ktx2), wv = appendView(g, webp);
               g.doc["images"].push_back({{"bufferView", kv}, {"mimeType", "image/ktx2"}});
               g.doc["images"].push_back({{"bufferView", wv}, {"mimeType", "image/webp"}});
               g.doc["textures"][0]["extensions"] = {{"KHR_texture_basisu", {{"source", 1}}},
                                                     {"EXT_texture_webp", {{"source", 2}}}};
               g.doc["extensionsUsed"] = {"KHR_texture_basisu", "EXT_texture_webp"};
             }));
  const Outcome o = runCli(input, sampleRemesh(), dir / "out", kFast);
  REQUIRE_MESSAGE(o.code == 0, describe("ktx2/webp", o));
  const Glb out = parseGlb(uvp_test::readFileBytes(dir / "out" / "out.glb"));
  std::set<std::string> found;
  for (const json& img : out.doc["images"]) {
    REQUIRE(img.contains("bufferView"));
    const json& v = out.doc["bufferViews"][img["bufferView"].get<size_t>()];
    const size_t at = v.value("byteOffset", size_t(0)), n = v["byteLength"].get<size_t>();
    REQUIRE(at + n <= out.bin.size());
    const Bytes bytes(out.bin.begin() + long(at), out.bin.begin() + long(at + n));
    if (bytes == ktx2) {
      found.insert("ktx2");
      CHECK(img.value("mimeType", "") == "image/ktx2");
    }
    if (bytes == webp) {
      found.insert("webp");
      CHECK(img.value("mimeType", "") == "image/webp");
    }
  }
  CHECK(found == std::set<std::string>{"ktx2", "webp"});
}

TEST_CASE("bad input: URIs outside the input's folder need --allow-external-uris") {
  const fs::path dir = freshDir("uris");
  const fs::path inside = dir / "in" / "sub";
  fs::create_directories(inside);
  const Glb g = parseGlb(uvp_test::readFileBytes(sampleScene()));
  writeBytes(dir / "in" / "outside.bin", g.bin);
  writeBytes(inside / "scene.bin", g.bin);
  fs::create_symlink("../outside.bin", inside / "link.bin");
  // A .gltf with its buffer at `uri`.
  auto gltfWith = [&](const std::string& name, const std::string& uri) {
    json doc = g.doc;
    doc["buffers"][0]["uri"] = uri;
    // The embedded image moves to a data URI-free external-less form: keep it in the buffer.
    const fs::path p = inside / name;
    writeText(p, doc.dump());
    return p;
  };
  struct Case {
    std::string name, uri, needle;
    bool okWhenAllowed;
  };
  const std::vector<Case> cases = {
      {"dotdot.gltf", "../outside.bin", "leaves the input's folder", true},
      {"dotdot-encoded.gltf", "%2E%2E/outside.bin", "leaves the input's folder", true},
      {"dotdot-inner.gltf", "x/../../outside.bin", "leaves the input's folder", true},
      {"absolute.gltf", (dir / "in" / "outside.bin").string(), "absolute URI", true},
      {"file-scheme.gltf", "file://" + (dir / "in" / "outside.bin").string(), "absolute URI", false},
      {"http.gltf", "http://example.invalid/x.bin", "absolute URI", false},
      {"symlink.gltf", "link.bin", "resolves outside", true},
      {"missing.gltf", "missing.bin", "cannot find", false},
      {"empty-uri.gltf", "", "", false},
      {"data-no-comma.gltf", "data:application/octet-stream;base64", "malformed data URI", false},
      {"data-bad-char.gltf", "data:application/octet-stream;base64,@@@@", "malformed data URI", false},
      {"data-bad-length.gltf", "data:application/octet-stream;base64,AAAAA", "malformed data URI", false},
      {"data-not-base64.gltf", "data:application/octet-stream,AAAA", "not base64", false},
      {"data-media-type.gltf", "data:foo/bar;base64,AAAA", "", false},
      {"data-empty.gltf", "data:", "", false},
      {"data-size-mismatch.gltf", "data:application/octet-stream;base64,AAAA", "data URI holds 3", false},
  };
  Tally tally;
  for (const Case& c : cases) {
    const fs::path p = gltfWith(c.name, c.uri);
    tally.add(checkContract(c.name, runCli(p, sampleRemesh(), dir / "out", kFast), p.string(), {2}, c.needle));
    const Outcome allowed = runCli(p, sampleRemesh(), dir / "out", std::string(kFast) + " --allow-external-uris");
    tally.add(checkContract(c.name + " allowed", allowed, p.string(), c.okWhenAllowed ? std::set<int>{0} : std::set<int>{2}));
  }
  // Inside the folder: fine without the option.
  const fs::path ok = gltfWith("inside.gltf", "scene.bin");
  tally.add(checkContract("inside.gltf", runCli(ok, sampleRemesh(), dir / "out", kFast), ok.string(), {0}));
  // Image URIs follow the same policy.
  for (const std::string& uri : {std::string("../tex.png"), (dir / "in" / "tex.png").string()}) {
    json doc = g.doc;
    doc["buffers"][0]["uri"] = "scene.bin";
    doc["images"][0].erase("bufferView");
    doc["images"][0]["uri"] = uri;
    const fs::path p = inside / "image-uri.gltf";
    writeText(p, doc.dump());
    writeBytes(dir / "in" / "tex.png", {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'});
    tally.add(checkContract("image " + uri, runCli(p, sampleRemesh(), dir / "out", kFast), p.string(), {2}));
  }
  // Malformed image data URI.
  {
    json doc = g.doc;
    doc["buffers"][0]["uri"] = "scene.bin";
    doc["images"][0].erase("bufferView");
    doc["images"][0]["uri"] = "data:image/png;base64,!!!!";
    const fs::path p = inside / "image-data-uri.gltf";
    writeText(p, doc.dump());
    tally.add(checkContract("image data URI", runCli(p, sampleRemesh(), dir / "out", kFast), p.string(), {2},
                            "malformed data URI"));
  }
  MESSAGE("URI cases: ", tally.text());
}
