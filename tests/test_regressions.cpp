// Every input that ever crashed or hung the fuzzer (tests/regressions/, see its README), replayed
// through the fuzz target's pipeline (fuzz/fuzz_pipeline.h): it must behave and finish quickly.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "../fuzz/fuzz_pipeline.h"

TEST_CASE("regressions: fuzzer inputs that once crashed or hung") {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(UVP_SOURCE_DIR) / "tests" / "regressions"))
    if (e.is_regular_file() && e.path().extension() != ".md") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  REQUIRE(!files.empty());
  for (const fs::path& f : files) {
    const std::vector<unsigned char> bytes = uvp_fuzz::readFile(f.string());
    const auto start = std::chrono::steady_clock::now();
    const std::string failure = runFuzzPipeline(bytes.data(), bytes.size());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string what = f.filename().string() + ": " + failure;
    CHECK_MESSAGE(failure.empty(), what);
    // A hang guard, not a speed test: these inputs once ran past the fuzzer's 10 s timeout (under
    // ASan) or never finished; in a release build each now takes 0.004-1.2 s on this machine (README.md), and a
    // regression would be unbounded again. Sanitized builds are several times slower: no bound.
#if !defined(__SANITIZE_ADDRESS__)
    const std::string took = f.filename().string() + " took " + std::to_string(seconds) + " s";
    CHECK_MESSAGE(seconds < 30.0, took);
#endif
  }
  MESSAGE(files.size(), " regression inputs replayed");
}
