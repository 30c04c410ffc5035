#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (compiler, CMake and git present) and builds the project:
# installs the Debian packages we depend on, the npm validator used by the tests, then builds.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(libtinygltf-dev nlohmann-json3-dev libmeshoptimizer-dev libnanoflann-dev libglm-dev
          doctest-dev libstb-dev libdraco-dev assimp-testmodels pkgconf nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# node and npm may come from elsewhere than Debian: only install them when absent.
if command -v node >/dev/null && command -v npm >/dev/null; then
  missing=("${missing[@]/nodejs/}"); missing=("${missing[@]/npm/}")
fi
missing=($(printf '%s\n' "${missing[@]}" | grep -v '^$' || true))
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The Khronos glTF-Validator, gltfpack and gltf-transform with Google's Draco encoder (npm
# packages, pinned by tools/package-lock.json; a checkout that had only some gets all).
if [ -f tools/package-lock.json ] && { [ ! -d tools/node_modules/gltf-validator ] || [ ! -d tools/node_modules/gltfpack ] ||
                                       [ ! -d tools/node_modules/@gltf-transform/core ] || [ ! -d tools/node_modules/draco3dgltf ]; }; then
  npm ci --prefix tools --no-audit --no-fund --loglevel=error
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"

# The AddressSanitizer + UndefinedBehaviorSanitizer build of the tests and the CLI. The main
# build's CTest test sanitizers-asan-ubsan-full-suite (CMakeLists.txt) runs the whole suite with it.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DUVP_SANITIZE=ON >/dev/null
cmake --build build-asan -j"$(nproc)" --target uvpreserve_tests gltf-uvpreserve
