// Build systems and caches depend on it: the output bytes are the same for any thread count and
// across repeated runs.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace {
std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

TEST_CASE("determinism: identical output bytes for 1 and 2 threads and repeated runs") {
  const fs::path assets = fs::path(UVP_SOURCE_DIR) / "assets";
  const fs::path dir = fs::current_path() / "test-tmp" / "determinism";
  fs::create_directories(dir);
  std::vector<std::pair<std::string, std::string>> inputs = {
      {(assets / "sample_scene.glb").string(), (assets / "sample_remesh.glb").string()}};
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases";
  if (fs::is_directory(cases / "mrfixit_qflow"))
    inputs.push_back({(cases / "mrfixit_qflow" / "scene.glb").string(), (cases / "mrfixit_qflow" / "remesh.glb").string()});
  for (const auto& input : inputs) {
    const auto& scene = input.first;  // (not a structured binding: CAPTURE's lambda cannot take one)
    const auto& remesh = input.second;
    CAPTURE(remesh);
    std::vector<std::string> outputs;
    for (const char* threads : {"1", "2", "2", "0"}) {
      const fs::path out = dir / ("out_" + std::to_string(outputs.size()) + ".glb");
      std::string cmd = std::string("\"") + UVP_CLI + "\" \"" + scene + "\" \"" + remesh + "\" -o \"" + out.string() +
                        "\" -q --threads " + threads;
      REQUIRE(std::system(cmd.c_str()) == 0);
      outputs.push_back(readAll(out));
      REQUIRE(!outputs.back().empty());
    }
    for (size_t i = 1; i < outputs.size(); ++i) CHECK(outputs[i] == outputs[0]);
    // The Draco writer and the watertight pass too.
    std::vector<std::string> packed;
    for (const char* threads : {"1", "2"}) {
      const fs::path out = dir / ("draco_" + std::string(threads) + ".glb");
      std::string cmd = std::string("\"") + UVP_CLI + "\" \"" + scene + "\" \"" + remesh + "\" -o \"" + out.string() +
                        "\" -q --draco --watertight --threads " + threads;
      REQUIRE(std::system(cmd.c_str()) == 0);
      packed.push_back(readAll(out));
      REQUIRE(!packed.back().empty());
    }
    CHECK(packed[1] == packed[0]);
    CHECK(packed[0] != outputs[0]);
  }
}
