// The pipeline fuzz_convert runs on one input, shared with tests/test_regressions.cpp (which
// replays every input that ever crashed or hung through it): loadSceneFromMemory ->
// pairPrimitives -> transferUVs -> writeSceneGlbToMemory -> read the output back. The fuzzed
// bytes are one input; the bundled sample is the other. Byte 0 picks the role (bit 0: the fuzzed
// file is the scene; bit 1: it is named .glb, or .ply / .obj when it lacks the GLB magic) and the transfer options (bits 2-7); the rest is
// the file.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "align.h"  // --align's placement search (src/, internal)
#include "uvpreserve/gltf.h"
#include "uvpreserve/pairing.h"
#include "uvpreserve/transfer.h"

#ifndef UVP_SOURCE_DIR
#define UVP_SOURCE_DIR "."
#endif

namespace uvp_fuzz {

inline std::vector<unsigned char> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

inline const uvp::LoadedScene& fixedScene(bool scene) {
  static uvp::LoadedScene original, remesh;
  static bool loaded = false;
  if (!loaded) {
    const std::string assets = std::string(UVP_SOURCE_DIR) + "/assets/";
    for (int k = 0; k < 2; ++k) {
      const std::string name = assets + (k == 0 ? "sample_scene.glb" : "sample_remesh.glb");
      const std::vector<unsigned char> bytes = readFile(name);
      uvp::Status s = uvp::loadSceneFromMemory(bytes.data(), bytes.size(), "", name, {}, k == 0 ? original : remesh);
      if (!s) {
        std::fprintf(stderr, "fuzz_convert: cannot load %s: %s\n", name.c_str(), s.message.c_str());
        std::abort();
      }
    }
    loaded = true;
  }
  return scene ? original : remesh;
}

// The guard the CLI would trip anyway: keep each execution short.
inline size_t workOf(const uvp::LoadedScene& s) {
  size_t n = 0;
  for (const auto& p : s.primitives) n += p.positions.size() + p.indices.size();
  return n;
}

}  // namespace uvp_fuzz

// Returns "" when the pipeline behaved (any input may be refused), else what went wrong.
inline std::string runFuzzPipeline(const uint8_t* data, size_t size) {
  if (size < 1) return "";
  const uint8_t control = data[0];
  const bool fuzzIsScene = (control & 1) != 0;
  // Bit 1: pass the name as .glb (GLB expected) or .gltf; named .glb without the GLB magic (which
  // would only be refused at once) it is named .ply when it starts as PLY does, else .obj.
  const bool named = (control & 2) != 0;
  const bool glbMagic = size >= 5 && std::memcmp(data + 1, "glTF", 4) == 0;
  const bool plyMagic = size >= 4 && std::memcmp(data + 1, "ply", 3) == 0;
  const std::string name = named ? (glbMagic ? "fuzz.glb" : plyMagic ? "fuzz.ply" : "fuzz.obj") : "fuzz.gltf";

  uvp::LoadedScene fuzzed;
  // baseDir "" refuses every external URI: the fuzzer never opens files.
  if (!uvp::loadSceneFromMemory(data + 1, size - 1, "", name, {}, fuzzed)) return "";
  if (fuzzed.primitives.empty()) return "";
  // Large inputs (mutants of the sample scene) are loaded and written but not transferred: a
  // transfer against the sample takes a second under the sanitizers, and the small generated
  // seeds cover the transfer code far faster.
  const bool transfer = uvp_fuzz::workOf(fuzzed) <= 20000;

  const uvp::LoadedScene& original = fuzzIsScene ? fuzzed : uvp_fuzz::fixedScene(true);
  const uvp::LoadedScene& remesh = fuzzIsScene ? uvp_fuzz::fixedScene(false) : fuzzed;

  // The paper's method setting also searches a placement of the remesh on the original (--align):
  // fuzzed geometry mostly lies off the fixed scene, so the search runs in full. What it applies
  // must be a similarity that can be undone: scale times an orthogonal matrix, mirroring exactly
  // when it says so.
  if (transfer && (control >> 2) % 3 == 1) {
    const uvp::RemeshAlignment a = uvp::detail::findAlignment(original, remesh, 1);
    if (a.applied) {
      const glm::dmat3 linear(a.originalFromRemesh);
      const double det = glm::determinant(linear);
      const glm::dmat3 gram = glm::transpose(linear) * linear;
      double off = 0.0;
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) off = std::max(off, std::abs(gram[c][k] - (c == k ? a.scale * a.scale : 0.0)));
      if (!std::isfinite(det) || det == 0.0 || (det < 0.0) != a.mirrored || !std::isfinite(a.meanDistanceAfter) ||
          !(a.scale > 0.0) || !(off <= 1e-9 * a.scale * a.scale))
        return "--align applied a transform that is no similarity (determinant " + std::to_string(det) + ")";
      uvp::LoadedScene moved = remesh;
      uvp::detail::applyAlignment(a.originalFromRemesh, moved);
    }
  }

  const std::vector<uvp::Pairing> pairings = uvp::pairPrimitives(original.primitives, remesh.primitives, {});
  uvp::TransferOptions options;
  options.threads = 1;
  options.method = (control >> 2) % 3 == 0 ? uvp::Method::Exact : (control >> 2) % 3 == 1 ? uvp::Method::Paper : uvp::Method::Exact;
  options.seams = (control >> 4) % 3 == 0 ? uvp::Seams::Cut : (control >> 4) % 3 == 1 ? uvp::Seams::Split : uvp::Seams::Off;
  options.fit = (control & 0x40) ? uvp::Fit::Point : uvp::Fit::L2;
  options.refineTexels = (control & 0x80) ? 0.5 : 0.0;
  // The third method setting (the exact method again) also closes the output's cracks, and
  // writes it with Draco (below).
  options.watertight = (control >> 2) % 3 == 2;

  std::vector<uvp::OutputPrimitive> outputs;
  for (const uvp::Pairing& pairing : pairings) {
    const uvp::MeshPrimitive& r = remesh.primitives[pairing.remesh];
    uvp::OutputPrimitive out;
    out.remeshNode = r.node;
    out.remeshMesh = r.mesh;
    out.remeshPrimitive = r.primitive;
    out.worldFromLocal = r.worldFromLocal;
    uvp::SourceSurface surface;
    bool haveUVs = transfer && !pairing.originals.empty();
    for (size_t oi : pairing.originals) {
      const uvp::MeshPrimitive& o = original.primitives[oi];
      if (o.uvs.size() != o.positions.size()) haveUVs = false;
    }
    if (haveUVs) {
      for (size_t oi : pairing.originals) {
        const uvp::MeshPrimitive& o = original.primitives[oi];
        const uint32_t base = uint32_t(surface.positions.size());
        surface.positions.insert(surface.positions.end(), o.positions.begin(), o.positions.end());
        surface.uvs.insert(surface.uvs.end(), o.uvs.begin(), o.uvs.end());
        for (uint32_t i : o.indices) surface.indices.push_back(base + i);
      }
      uvp::TargetMesh target;
      target.positions = r.positions;
      target.indices = r.indices;
      if (r.normals.size() == r.positions.size()) target.normals = r.normals;
      uvp::TransferResult tr;
      if (uvp::transferUVs(surface, target, options, tr)) {
        out.positions = tr.positions;
        out.normals = tr.normals;
        out.uvs = tr.uvs;
        out.indices = tr.indices;
        out.material = original.primitives[pairing.originals.front()].material;
      }
    }
    if (out.indices.empty()) {
      out.positions = r.positions;
      out.indices = r.indices;
    }
    outputs.push_back(std::move(out));
  }
  // The third method setting writes Draco (quantized, as the CLI's --draco): its encoder and the
  // decode of its own output get the fuzzed geometry too.
  uvp::WriteOptions write;
  write.draco = write.quantize = (control >> 2) % 3 == 2;
  std::vector<unsigned char> glb;
  if (!uvp::writeSceneGlbToMemory(original, remesh, outputs, write, glb)) return "";
  // What we write must read back.
  uvp::LoadedScene again;
  if (uvp::Status s = uvp::loadSceneFromMemory(glb.data(), glb.size(), "", "out.glb", {}, again); !s) {
    return "the output does not read back: " + s.message;
  }
  return "";
}
