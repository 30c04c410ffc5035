#!/usr/bin/env bash
# Builds and runs the libFuzzer target fuzz_convert for a given time (seconds, default 600).
#   fuzz/run.sh [SECONDS] [extra libFuzzer flags...]
# Needs Debian's clang and libclang-rt-14-dev (apt-get install clang libclang-rt-14-dev); not
# part of CI. Build dir: build-fuzz/. Corpus: build-fuzz/corpus (grows across runs), seeded from
# the bundled samples and fuzz_make_seeds. Crashes, hangs and OOMs go to build-fuzz/artifacts/;
# fork mode keeps going after a crash, hang or OOM. Add each one to tests/regressions/ (tests/test_regressions.cpp runs them all).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
shift || true

if [ ! -x build-fuzz/fuzz_convert ] || [ -n "${UVP_FUZZ_REBUILD:-}" ]; then
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -DUVP_FUZZ=ON -DUVP_BUILD_TESTS=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build build-fuzz -j"$(nproc)" --target fuzz_convert fuzz_make_seeds
fi

mkdir -p build-fuzz/seeds build-fuzz/corpus build-fuzz/artifacts
build-fuzz/fuzz_make_seeds build-fuzz/seeds >/dev/null
# The samples, with the control byte (fuzz_convert.cpp): 0x03 = the fuzzed file is the scene
# (.glb), 0x02 = it is the remesh (.glb); 0xC3/0x96 vary method, seams, fit and refinement;
# 0x0B/0x0A close the output's cracks (watertight) and write it with Draco; fuzz_make_seeds adds
# grids under 0x06/0x07, the paper setting, which also searches an --align placement.
for c in 03 C3 0B; do
  { printf "\\x$c"; cat assets/sample_scene.glb; } > "build-fuzz/seeds/sample_scene_$c"
done
for c in 02 96 0A; do
  { printf "\\x$c"; cat assets/sample_remesh.glb; } > "build-fuzz/seeds/sample_remesh_$c"
done
for f in tests/regressions/*; do
  [ -f "$f" ] && [ "${f##*.}" != "md" ] && cp "$f" build-fuzz/seeds/ || true
done

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}"
exec build-fuzz/fuzz_convert build-fuzz/corpus build-fuzz/seeds \
  -max_total_time="$seconds" -max_len=300000 -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix=build-fuzz/artifacts/ -print_final_stats=1 \
  -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 "$@"
