#!/usr/bin/env bash
# The CTest test "build-with-clang-cxx17": the library and CLI compile with clang (C++17).
# Game engines build the library with clang (and Apple's clang) as often as with GCC, and the
# two differ on C++17's corners: GCC lets a lambda capture a structured binding, which C++17
# does not allow and clang refuses (it broke the clang build once, unseen by the GCC suite). A
# debug build of the library and CLI, warnings as errors, about 20 s on two cores; skipped when
# clang++ is not installed.
set -euo pipefail
src="$1"
dir="$2"
if ! command -v clang++ >/dev/null 2>&1; then
  echo "clang build: clang++ is not installed; skipped"
  exit 77
fi
rm -rf "$dir"
CC=clang CXX=clang++ cmake -S "$src" -B "$dir" -DCMAKE_BUILD_TYPE=Debug -DUVP_BUILD_TESTS=OFF \
  -DCMAKE_CXX_FLAGS=-Werror >/dev/null
cmake --build "$dir" -j2 --target gltf-uvpreserve
"$dir/gltf-uvpreserve" --version
