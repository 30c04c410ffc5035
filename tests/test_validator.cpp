// The CLI's outputs checked by an independent judge: the Khronos glTF validator
// (tools/validate.js, npm package gltf-validator pinned in tools/package-lock.json).
#include <doctest/doctest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace fs = std::filesystem;

namespace {

// Runs a shell command, returns its exit code and stdout+stderr.
int runCommand(const std::string& cmd, std::string& output) {
  output.clear();
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) output.append(buf, n);
  const int rc = pclose(pipe);
  return (rc != -1 && WIFEXITED(rc)) ? WEXITSTATUS(rc) : -1;
}

struct Pair {
  std::string name;
  fs::path scene, remesh;
};

std::vector<Pair> inputs() {
  std::vector<Pair> out;
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  if (fs::exists(assets / "sample_scene.glb") && fs::exists(assets / "sample_remesh.glb"))
    out.push_back({"sample", assets / "sample_scene.glb", assets / "sample_remesh.glb"});
  else
    MESSAGE("assets/sample_scene.glb / sample_remesh.glb absent: the sample is skipped");
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases";
  std::vector<Pair> shared;
  std::error_code ec;
  if (fs::is_directory(cases, ec)) {
    for (const auto& e : fs::directory_iterator(cases))
      if (fs::exists(e.path() / "scene.glb") && fs::exists(e.path() / "remesh.glb"))
        shared.push_back({e.path().filename().string(), e.path() / "scene.glb", e.path() / "remesh.glb"});
  } else {
    MESSAGE("no shared cases in " UVP_SHARED_DIR "/cases: skipped");
  }
  std::sort(shared.begin(), shared.end(), [](const Pair& a, const Pair& b) { return a.name < b.name; });
  out.insert(out.end(), shared.begin(), shared.end());
  return out;
}

}  // namespace

TEST_CASE("validator: every CLI output passes the Khronos glTF validator with 0 errors and 0 warnings") {
  const fs::path tools = fs::path(UVP_SOURCE_DIR) / "tools";
  REQUIRE_MESSAGE(fs::exists(tools / "validate.js"), "tools/validate.js is missing");
  REQUIRE_MESSAGE(fs::exists(tools / "node_modules" / "gltf-validator" / "package.json"),
                  "the glTF validator is not installed: run `npm ci --prefix tools` in " UVP_SOURCE_DIR);
  std::string out;
  REQUIRE_MESSAGE(runCommand("node --version", out) == 0, "node is not on PATH: " << out);

  const std::vector<Pair> pairs = inputs();
  if (pairs.empty()) {
    MESSAGE("no inputs to convert: skipped");
    return;
  }
  const fs::path dir = fs::path(UVP_CLI).parent_path() / "test-tmp" / "validator";
  fs::remove_all(dir);
  fs::create_directories(dir);

  std::vector<std::string> outputs;
  // Default (quantized) and -noq on every pair; -c (EXT_meshopt_compression) on the first.
  for (const char* setting : {"", "-noq", "-c"}) {
    for (const Pair& p : pairs) {
      if (std::string(setting) == "-c" && &p != &pairs.front()) break;
      INFO("case " << p.name << " " << setting);
      const fs::path result = dir / (p.name + (*setting ? std::string("_") + (setting + 1) : std::string()) + ".glb");
      const int rc = runCommand(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(p.scene.string()) + " " +
                                    uvp_test::shellQuote(p.remesh.string()) + " -o " + uvp_test::shellQuote(result.string()) + " -q " +
                                    setting,
                                out);
      CHECK_MESSAGE(rc == 0, out);
      if (rc == 0) outputs.push_back(result.string());
    }
  }
  // One .gltf output too: external .bin and image files beside it, resolved by validate.js.
  if (!pairs.empty()) {
    const fs::path result = dir / "gltf-output" / (pairs.front().name + ".gltf");
    fs::create_directories(result.parent_path());
    const int rc = runCommand(uvp_test::shellQuote(UVP_CLI) + " " + uvp_test::shellQuote(pairs.front().scene.string()) + " " +
                                  uvp_test::shellQuote(pairs.front().remesh.string()) + " -o " + uvp_test::shellQuote(result.string()) +
                                  " -q",
                              out);
    CHECK_MESSAGE(rc == 0, out);
    if (rc == 0) outputs.push_back(result.string());
  }
  REQUIRE(!outputs.empty());

  std::string cmd = "node " + uvp_test::shellQuote((tools / "validate.js").string());
  for (const auto& o : outputs) cmd += " " + uvp_test::shellQuote(o);
  const int rc = runCommand(cmd, out);
  INFO("validator output:\n" << out);
  CHECK(rc == 0);
  std::istringstream lines(out);
  std::string line;
  size_t reported = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("  ", 0) == 0) continue;  // an error message under its file
    ++reported;
    CHECK_MESSAGE(line.find(": 0 errors, 0 warnings") != std::string::npos, line);
  }
  CHECK(reported == outputs.size());
}
