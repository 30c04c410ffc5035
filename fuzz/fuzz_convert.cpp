// libFuzzer target over the whole pipeline on memory (fuzz_pipeline.h): loadSceneFromMemory ->
// pairPrimitives -> transferUVs -> writeSceneGlbToMemory, with the bundled sample as the other
// input. Build: cmake -S . -B build-fuzz -DUVP_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++; run:
// fuzz/run.sh SECONDS.
#include <cstdio>
#include <cstdlib>

#include "fuzz_pipeline.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string failure = runFuzzPipeline(data, size);
  if (!failure.empty()) {
    std::fprintf(stderr, "fuzz_convert: %s\n", failure.c_str());
    std::abort();
  }
  return 0;
}
