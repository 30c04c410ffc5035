// Issue 4: per-primitive optimisation (weld, cache, overdraw, fetch, normals), quantization
// (KHR_mesh_quantization) and compression (EXT_meshopt_compression), on small meshes and on the
// shared cases, measured by loading the written outputs back.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include "optimize.h"
#include "pack.h"
#include "uvpreserve/convert.h"
#include "uvpreserve/quality.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace uvp;

namespace {

// A unit cube with 24 vertices (4 per face, split by UV), 12 triangles, each face listed twice
// over so that welding has identical vertices to merge.
OutputPrimitive splitCube() {
  OutputPrimitive p;
  const glm::vec3 n[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int f = 0; f < 6; ++f) {
    const glm::vec3 a = n[f], u = glm::vec3(a.y != 0 || a.z != 0 ? 1 : 0, a.x != 0 ? 1 : 0, 0) ,
                    v = glm::cross(a, u);
    const uint32_t base = uint32_t(p.positions.size());
    const glm::vec2 uv0(float(f) / 6, 0);
    for (int k = 0; k < 4; ++k) {
      const float su = (k == 1 || k == 2) ? 1.f : -1.f, sv = k >= 2 ? 1.f : -1.f;
      p.positions.push_back(0.5f * (a + su * u + sv * v));
      p.uvs.push_back(uv0 + glm::vec2((su + 1) / 14, (sv + 1) / 2));  // charts apart
    }
    for (int copy = 0; copy < 2; ++copy)  // a duplicate of every vertex, to be welded
      for (uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) p.indices.push_back(base + k);
  }
  // Duplicate the vertex data: second copies referenced by the second half of each face's list.
  const size_t n0 = p.positions.size();
  for (size_t i = 0; i < n0; ++i) {
    p.positions.push_back(p.positions[i]);
    p.uvs.push_back(p.uvs[i]);
  }
  for (size_t t = 0; t < p.indices.size(); t += 12)
    for (size_t k = 6; k < 12; ++k) p.indices[t + k] += uint32_t(n0);
  // Orient every triangle outward (counter-clockwise seen from outside).
  for (size_t t = 0; t < p.indices.size(); t += 3) {
    const glm::vec3 a = p.positions[p.indices[t]], b = p.positions[p.indices[t + 1]], c = p.positions[p.indices[t + 2]];
    if (glm::dot(glm::cross(b - a, c - a), a + b + c) < 0) std::swap(p.indices[t + 1], p.indices[t + 2]);
  }
  return p;
}

using Corner = std::tuple<float, float, float, float, float>;
std::multiset<std::vector<Corner>> triangleSet(const OutputPrimitive& p) {
  std::multiset<std::vector<Corner>> out;
  for (size_t t = 0; t < p.indices.size(); t += 3) {
    std::vector<Corner> tri;
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = p.indices[t + size_t(k)];
      tri.emplace_back(p.positions[i].x, p.positions[i].y, p.positions[i].z, p.uvs[i].x, p.uvs[i].y);
    }
    std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());  // keeps winding
    out.insert(tri);
  }
  return out;
}

}  // namespace

TEST_CASE("optimize: generateVertexRemap past meshoptimizer's 16 streams numbers vertices as meshoptimizer does") {
  // 6 vertices, 4 triangles; vertices 1 and 4 equal in every stream, 2 and 5 equal in all but the
  // last stream, vertex 3 unused. 20 streams of one float (more than meshopt_generateVertexRemapMulti
  // takes), and the same bytes as one 80-byte stream, which it takes.
  const size_t n = 6;
  std::vector<std::vector<float>> streams(20, std::vector<float>(n));
  for (size_t k = 0; k < streams.size(); ++k)
    for (size_t v = 0; v < n; ++v) streams[k][v] = float(k * 10 + (v == 4 ? 1 : v == 5 ? 2 : v));
  streams.back()[5] = 99.0f;
  const std::vector<uint32_t> indices = {0, 1, 2, 4, 5, 0, 2, 1, 5, 0, 4, 2};
  std::vector<uvp::detail::VertexStream> many;
  for (const auto& st : streams) many.push_back({st.data(), sizeof(float), sizeof(float)});
  std::vector<float> packed;
  for (size_t v = 0; v < n; ++v)
    for (const auto& st : streams) packed.push_back(st[v]);
  const std::vector<uvp::detail::VertexStream> one = {{packed.data(), 20 * sizeof(float), 20 * sizeof(float)}};
  std::vector<unsigned int> a(n), b(n);
  const size_t ua = uvp::detail::generateVertexRemap(a.data(), indices.data(), indices.size(), n, many);
  const size_t ub = uvp::detail::generateVertexRemap(b.data(), indices.data(), indices.size(), n, one);
  CHECK(ua == 4);  // 0, 1 = 4, 2, 5 (3 unused)
  CHECK(ua == ub);
  CHECK(a == b);
  CHECK(a == std::vector<unsigned int>{0, 1, 2, ~0u, 1, 3});
}

TEST_CASE("optimize: welds identical vertices and keeps every triangle with its winding") {
  OutputPrimitive p = splitCube();
  const auto before = triangleSet(p);
  REQUIRE(p.positions.size() == 48);
  detail::optimizePrimitive(p);
  CHECK(p.positions.size() == 24);  // the duplicates merged, the UV split kept
  CHECK(p.uvs.size() == 24);
  CHECK(triangleSet(p) == before);
  const detail::MeshEfficiency e = detail::analyzeEfficiency(p.positions, p.indices);
  CHECK(e.acmr <= 1.0);  // 24 vertices for 24 triangles
}

TEST_CASE("optimize: beside the ordering, the welded triangles, which the order's origins map") {
  // A grid (many triangles, so the passes do reorder them) with duplicated vertices to weld.
  OutputPrimitive p = splitCube();
  const int n = 24;
  const uint32_t base = uint32_t(p.positions.size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      p.positions.push_back(glm::vec3(float(i), float(j), 3.0f + 0.01f * float((i * 7 + j * 3) % 5)));
      p.uvs.push_back(glm::vec2(float(i) / n, float(j) / n));
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      for (uint32_t k : {a, b, d, a, d, c}) p.indices.push_back(k);
    }
  OutputPrimitive plain = p;
  detail::optimizePrimitive(plain);
  OutputPrimitive welded;
  const std::vector<uint32_t> origin =
      detail::optimizePrimitiveBeside(p, 1.05, [&](const OutputPrimitive& w) { welded = w; });
  // The same result as optimizePrimitive, bit for bit.
  CHECK(p.indices == plain.indices);
  CHECK(p.positions == plain.positions);
  CHECK(p.uvs == plain.uvs);
  // beside saw the weld (the cube's duplicates merged) before the reordering.
  CHECK(welded.positions.size() == p.positions.size());
  REQUIRE(origin.size() == p.indices.size() / 3);
  CHECK(welded.indices != p.indices);
  std::vector<char> seen(origin.size(), 0);
  for (size_t k = 0; k < origin.size(); ++k) {
    REQUIRE(origin[k] < origin.size());
    CHECK(!seen[origin[k]]);
    seen[origin[k]] = 1;
    for (size_t c = 0; c < 3; ++c) {
      CHECK(p.positions[p.indices[3 * k + c]] == welded.positions[welded.indices[3 * size_t(origin[k]) + c]]);
      CHECK(p.uvs[p.indices[3 * k + c]] == welded.uvs[welded.indices[3 * size_t(origin[k]) + c]]);
    }
  }
  // A primitive the optimization leaves alone: beside sees it as it is, and no origins.
  OutputPrimitive broken;
  broken.positions = {{0, 0, 0}, {1, 0, 0}};
  broken.indices = {0, 1, 5};
  bool ran = false;
  CHECK(detail::optimizePrimitiveBeside(broken, 1.05, [&](const OutputPrimitive& w) { ran = w.indices.size() == 3; }).empty());
  CHECK(ran);
}

TEST_CASE("optimize: smooth normals are area-weighted and shared across UV seams") {
  OutputPrimitive p = splitCube();
  detail::computeSmoothNormals(p);
  REQUIRE(p.normals.size() == p.positions.size());
  std::map<std::tuple<float, float, float>, glm::vec3> byPosition;
  for (size_t v = 0; v < p.positions.size(); ++v) {
    CHECK(std::abs(glm::length(p.normals[v]) - 1.0f) < 1e-5f);
    // A cube corner: the normal points out between its three faces.
    CHECK(glm::dot(p.normals[v], glm::normalize(p.positions[v])) > 0.9f);
    auto [it, fresh] = byPosition.emplace(std::make_tuple(p.positions[v].x, p.positions[v].y, p.positions[v].z), p.normals[v]);
    if (!fresh) CHECK(it->second == p.normals[v]);  // bit-identical across the split
  }
  // Area weighting: a big and a small triangle sharing a vertex.
  OutputPrimitive q;
  q.positions = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 0}, {0, 0, 1}, {0, -1, 0}};
  q.indices = {0, 1, 2, 3, 4, 5};
  detail::computeSmoothNormals(q);
  const glm::vec3 expected = glm::normalize(glm::vec3(0, 0, 100) + glm::vec3(1, 0, 0));
  CHECK(glm::dot(q.normals[0], expected) > 0.99999f);
  CHECK(q.normals[0] == q.normals[3]);
}

TEST_CASE("pack: compressed streams use the versions EXT_meshopt_compression specifies") {
  // Attributes: header byte 0xa0 (version 0); triangles: 0xe1 (version 1, the only one the
  // extension allows).
  const std::vector<uint32_t> indices = {0, 1, 2, 2, 1, 3};
  const std::vector<unsigned char> tri = detail::encodeTriangles(indices, 4);
  REQUIRE(!tri.empty());
  CHECK(int(tri[0]) == 0xe1);
  const std::vector<uint16_t> values = {1, 2, 3, 0, 4, 5, 6, 0, 7, 8, 9, 0, 10, 11, 12, 0};
  const std::vector<unsigned char> att =
      detail::encodeAttributes(reinterpret_cast<const unsigned char*>(values.data()), 4, 8);
  REQUIRE(!att.empty());
  CHECK(int(att[0]) == 0xa0);
  std::vector<uint32_t> decoded(6);
  CHECK(detail::decodeMeshopt(tri.data(), tri.size(), 6, 4, "TRIANGLES", "NONE",
                              reinterpret_cast<unsigned char*>(decoded.data())) == "");
}

TEST_CASE("pack: quantized normals stay unit length and close in direction") {
  for (int bits : {8, 10, 16}) {
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      const double z = -1.0 + 2.0 * (i + 0.5) / 2000.0, phi = i * 2.399963;
      const glm::dvec3 n(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
      int16_t q[3];
      detail::quantizeNormal(n, bits, q);
      const double s = bits <= 8 ? 127.0 : 32767.0;
      const glm::dvec3 d(q[0] / s, q[1] / s, q[2] / s);
      CHECK(std::abs(glm::length(d) - 1.0) <= 0.004);
      worst = std::max(worst, std::acos(std::min(1.0, glm::dot(glm::normalize(d), n))));
    }
    CAPTURE(bits);
    CHECK(worst < (bits == 8 ? 0.02 : 0.002));  // radians
  }
}

TEST_CASE("pack: quantized normals are the full lattice search's choice, for every bit count") {
  // The search as first written (every one of the 64 candidates scored in full), against the
  // pruned one: the same codes, on a dense spiral, the axes, and near-axis and unnormalized inputs.
  auto reference = [](glm::dvec3 n, int bits, int16_t out[3]) {
    const double len = glm::length(n);
    n = (std::isfinite(len) && len > 1e-300) ? n / len : glm::dvec3(0.0, 0.0, 1.0);
    const int levels = (1 << (bits - 1)) - 1;
    const int storage = bits <= 8 ? 127 : 32767;
    const glm::dvec3 base = glm::floor(n * double(levels));
    double best = std::numeric_limits<double>::max();
    int bestC[3] = {0, 0, storage};
    for (int dx = 0; dx < 4; ++dx)
      for (int dy = 0; dy < 4; ++dy)
        for (int dz = 0; dz < 4; ++dz) {
          const int d[3] = {dx, dy, dz};
          int c[3];
          glm::dvec3 decoded;
          bool ok = true;
          for (int k = 0; k < 3; ++k) {
            const double q = base[k] + double(d[k] - 1);
            ok = ok && !(std::abs(q) > double(levels));
            c[k] = int(std::lround(q * storage / levels));
            decoded[k] = std::max(double(c[k]) / storage, -1.0);
          }
          if (!ok) continue;
          const double dl = glm::length(decoded);
          if (dl <= 0.0) continue;
          const double angle = 1.0 - glm::dot(decoded / dl, n);
          const double lenErr = std::abs(dl - 1.0);
          const double score = angle + (lenErr > 0.004 ? 1.0 + lenErr : 0.0);
          if (score < best) {
            best = score;
            std::copy(c, c + 3, bestC);
          }
        }
    for (int k = 0; k < 3; ++k) out[k] = int16_t(bestC[k]);
  };
  std::vector<glm::dvec3> inputs = {{1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {1e-9, 1, -1e-9}, {3, 4, 0}, {0, 0, 0},
                                    {1, 1, 1}, {-0.5, 0.5, -0.7071}};
  for (int i = 0; i < 3000; ++i) {
    const double z = -1.0 + 2.0 * (i + 0.5) / 3000.0, phi = i * 2.399963229728653;
    inputs.emplace_back(std::sqrt(1 - z * z) * std::cos(phi) * 2.5, std::sqrt(1 - z * z) * std::sin(phi) * 2.5, z * 2.5);
  }
  size_t compared = 0;
  for (int bits = 1; bits <= 16; ++bits)
    for (const glm::dvec3& n : inputs) {
      int16_t got[3], want[3];
      detail::quantizeNormal(n, bits, got);
      reference(n, bits, want);
      CAPTURE(bits);
      CAPTURE(n);
      CHECK(std::equal(got, got + 3, want));
      ++compared;
    }
  CHECK(compared == 16 * inputs.size());
}

TEST_CASE("pack: octahedral normals are as precise as x/y/z ones at the same -vn, and decode as the reader decodes") {
  // The largest angle to the true direction over a dense spiral of directions, for the x/y/z
  // quantization at N bits and the octahedral filter at octahedralBitsFor(N).
  CHECK(detail::octahedralBitsFor(8) == 9);
  CHECK(detail::octahedralBitsFor(15) == 0);
  CHECK(detail::octahedralBitsFor(16) == 0);
  std::vector<glm::dvec3> directions;
  const int count = 40000;
  for (int i = 0; i < count; ++i) {
    const double z = -1.0 + 2.0 * (i + 0.5) / count, phi = i * 2.399963229728653;
    directions.emplace_back(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
  }
  directions.push_back({0, 0, -1});  // the octahedron's folded corner
  directions.push_back({1, 0, 0});
  auto angle = [](const glm::dvec3& a, const glm::dvec3& b) {
    return std::acos(std::min(1.0, glm::dot(glm::normalize(a), b))) * 180.0 / M_PI;
  };
  for (int bits = 1; bits <= 16; ++bits) {
    CAPTURE(bits);
    const int octahedral = detail::octahedralBitsFor(bits);
    if (octahedral == 0) continue;
    double worstXyz = 0, worstOctahedral = 0;
    for (const glm::dvec3& n : directions) {
      int16_t q[3];
      detail::quantizeNormal(n, bits, q);
      const double s = bits <= 8 ? 127.0 : 32767.0;
      worstXyz = std::max(worstXyz, angle(glm::dvec3(q[0] / s, q[1] / s, q[2] / s), n));
    }
    std::vector<unsigned char> filtered, decoded;
    const size_t stride = detail::encodeOctahedralNormals(directions, octahedral, filtered, decoded);
    CHECK(stride == (octahedral <= 8 ? 4u : 8u));
    REQUIRE(decoded.size() == directions.size() * stride);
    // What a reader gets: our loader's decoding of the stored stream.
    const std::vector<unsigned char> encoded = detail::encodeAttributes(filtered.data(), directions.size(), stride);
    std::vector<unsigned char> read(decoded.size());
    REQUIRE(detail::decodeMeshopt(encoded.data(), encoded.size(), directions.size(), stride, "ATTRIBUTES", "OCTAHEDRAL",
                                  read.data()) == "");
    CHECK(read == decoded);
    for (size_t v = 0; v < directions.size(); ++v) {
      glm::dvec3 d;
      for (int k = 0; k < 3; ++k) {
        if (stride == 4) {
          d[k] = double(int8_t(decoded[v * 4 + size_t(k)])) / 127.0;
        } else {
          int16_t c;
          std::memcpy(&c, decoded.data() + v * 8 + size_t(k) * 2, 2);
          d[k] = double(c) / 32767.0;
        }
      }
      worstOctahedral = std::max(worstOctahedral, angle(d, directions[v]));
    }
    MESSAGE("normals at " << bits << " bits: x/y/z worst " << worstXyz << " degrees, octahedral at " << octahedral
                          << " bits worst " << worstOctahedral);
    CHECK(worstOctahedral <= worstXyz);
  }
}

TEST_CASE("pack: UV bits follow the texture and the dequantization composes with a texture transform") {
  // levels = 2^bits - 1 >= 8 * texels * range
  CHECK(detail::uvBitsFor({1, 1}, {512, 512}) == 13);  // 4096 steps need 8191 levels
  CHECK(detail::uvBitsFor({0.99, 0.5}, {512, 512}) == 12);
  CHECK(detail::uvBitsFor({1, 1}, {4096, 4096}) == 16);
  CHECK(detail::uvBitsFor({1, 0.25}, {256, 4096}) == 14);
  CHECK(detail::uvBitsFor({4, 4}, {4096, 4096}) == 18);  // > 16: floats are kept
  const detail::UvQuantization q = detail::uvQuantization({-0.5, 0.25}, {2.5, 1.25}, 13);
  const nlohmann::json existing = {{"offset", {0.1, 0.2}}, {"rotation", 0.7}, {"scale", {2.0, 0.5}}, {"texCoord", 0}};
  const nlohmann::json c = detail::composeTextureTransform(&existing, q);
  CHECK(c["rotation"].get<double>() == 0.7);
  CHECK(c["texCoord"].get<int>() == 0);
  auto apply = [](const nlohmann::json& t, glm::dvec2 uv) {  // T * R * S (reader's rotation)
    const double r = t.value("rotation", 0.0), c = std::cos(r), s = std::sin(r);
    uv *= glm::dvec2(t["scale"][0].get<double>(), t["scale"][1].get<double>());
    uv = glm::dvec2(c * uv.x + s * uv.y, -s * uv.x + c * uv.y);
    return uv + glm::dvec2(t["offset"][0].get<double>(), t["offset"][1].get<double>());
  };
  for (const glm::dvec2 uv : {glm::dvec2(-0.5, 0.25), glm::dvec2(0.3, 1.0), glm::dvec2(2.5, 1.25)}) {
    const double stored[2] = {double(detail::quantizeUv(uv.x, 0, q)), double(detail::quantizeUv(uv.y, 1, q))};
    const glm::dvec2 decoded(stored[0] / 65535.0, stored[1] / 65535.0);
    const glm::dvec2 viaComposed = apply(c, decoded);
    const glm::dvec2 direct = apply(existing, q.offset + q.scale * decoded);
    CHECK(glm::length(viaComposed - direct) < 1e-12);
    CHECK(glm::length(q.offset + q.scale * decoded - uv) <= 0.5 * 3.0 / 8191 * 1.0001);  // half a step
  }
}

namespace {

// The world-space geometry of a loaded output as OutputPrimitives, its UVs mapped back into the
// original's raw UV space (the output's material transform, then the original's inverse).
std::vector<OutputPrimitive> asOutputs(const LoadedScene& loaded, const LoadedScene& original) {
  std::vector<OutputPrimitive> out;
  for (const MeshPrimitive& m : loaded.primitives) {
    OutputPrimitive p;
    p.positions = m.positions;
    p.indices = m.indices;
    p.material = m.material;
    p.uvs = m.uvs;
    if (m.material >= 0 && size_t(m.material) < loaded.materials.size() && size_t(m.material) < original.materials.size()) {
      const glm::dmat3 toOriginal =
          glm::inverse(original.materials[size_t(m.material)].textureTransform) * loaded.materials[size_t(m.material)].textureTransform;
      for (glm::vec2& uv : p.uvs) uv = glm::vec2(toOriginal * glm::dvec3(uv, 1.0));
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

TEST_CASE("pack: on the shared cases compressed outputs decode to the uncompressed ones and quantized UVs stay within 0.1 texel p99") {
  const fs::path cases = fs::path(UVP_SHARED_DIR) / "cases";
  if (!fs::is_directory(cases)) {
    MESSAGE("no shared cases at " << cases.string() << ": skipped");
    return;
  }
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(cases))
    if (fs::exists(e.path() / "scene.glb") && fs::exists(e.path() / "remesh.glb")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  CHECK(names.size() == 15);
  for (const std::string& name : names) {
    CAPTURE(name);
    ConvertOptions options;
    options.measureQuality = false;
    ConvertResult r;
    REQUIRE(convertScenes((cases / name / "scene.glb").string(), (cases / name / "remesh.glb").string(), options, r).ok());
    // -noq, quantized, -noq -c, -c on the same vertices (weldStored off, to compare them one by
    // one), then the default: quantized with the vertices quantization made equal merged.
    LoadedScene loaded[5];
    size_t bytes[5];
    for (int k = 0; k < 5; ++k) {
      WriteOptions w;
      w.quantize = k % 2 == 1 || k == 4;
      w.compress = k == 2 || k == 3;
      w.weldStored = k == 4;
      std::vector<unsigned char> glb;
      REQUIRE(writeSceneGlbToMemory(r.original, r.remesh, r.primitives, w, glb).ok());
      bytes[k] = glb.size();
      const Status s = loadSceneFromMemory(glb.data(), glb.size(), "", name + ".glb", {}, loaded[k]);
      REQUIRE_MESSAGE(s.ok(), s.message);
    }
    CHECK(bytes[1] < bytes[0]);
    CHECK(bytes[3] < bytes[1]);
    // The weld of equal stored vertices: fewer or as many vertices, and exactly the triangles the
    // unwelded quantized file draws (those whose corners are not all distinct draw nothing).
    CHECK(bytes[4] <= bytes[1]);
    REQUIRE(loaded[4].primitives.size() == loaded[1].primitives.size());
    for (size_t i = 0; i < loaded[1].primitives.size(); ++i) {
      const MeshPrimitive &a = loaded[1].primitives[i], &b = loaded[4].primitives[i];
      CHECK(b.positions.size() <= a.positions.size());
      using StoredCorner = std::tuple<float, float, float, float, float, float, float, float>;
      auto drawn = [](const MeshPrimitive& m) {
        std::multiset<std::vector<StoredCorner>> out;
        for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
          std::vector<StoredCorner> tri;
          for (int k = 0; k < 3; ++k) {
            const uint32_t v = m.indices[t + size_t(k)];
            tri.emplace_back(m.positions[v].x, m.positions[v].y, m.positions[v].z, m.normals[v].x, m.normals[v].y,
                             m.normals[v].z, m.uvs[v].x, m.uvs[v].y);
          }
          if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) continue;
          std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());  // keeps winding
          out.insert(tri);
        }
        return out;
      };
      REQUIRE(a.normals.size() == a.positions.size());
      REQUIRE(b.normals.size() == b.positions.size());
      CHECK(drawn(a) == drawn(b));
      CHECK(drawn(b).size() == b.indices.size() / 3);  // no degenerate triangle left
      MESSAGE(name << " primitive " << i << ": " << a.positions.size() << " -> " << b.positions.size()
                   << " vertices after the stored weld");
    }
    // Compression is lossless: -c decodes to exactly what the uncompressed file holds, but for
    // the quantized normals, which -c stores through the octahedral filter (at 9 bits, for 8-bit
    // x/y/z): no farther from the float normals than the x/y/z ones can be.
    double worstXyz = 0, worstOctahedral = 0;
    auto angle = [](const glm::vec3& a, const glm::vec3& b) {
      return std::acos(std::min(1.0, double(glm::dot(glm::normalize(glm::dvec3(a)), glm::normalize(glm::dvec3(b)))))) * 180.0 / M_PI;
    };
    for (int k = 0; k < 2; ++k) {
      REQUIRE(loaded[k + 2].primitives.size() == loaded[k].primitives.size());
      for (size_t i = 0; i < loaded[k].primitives.size(); ++i) {
        const MeshPrimitive &a = loaded[k].primitives[i], &b = loaded[k + 2].primitives[i];
        // The index codec may rotate a triangle's corners (the winding stays).
        REQUIRE(a.indices.size() == b.indices.size());
        size_t rotatedWrong = 0;
        for (size_t t = 0; t < a.indices.size(); t += 3) {
          bool same = false;
          for (int rot = 0; rot < 3 && !same; ++rot)
            same = a.indices[t] == b.indices[t + size_t(rot)] && a.indices[t + 1] == b.indices[t + size_t(rot + 1) % 3] &&
                   a.indices[t + 2] == b.indices[t + size_t(rot + 2) % 3];
          rotatedWrong += same ? 0 : 1;
        }
        CHECK(rotatedWrong == 0);
        CHECK(a.positions == b.positions);
        if (k == 0) {
          CHECK(a.normals == b.normals);
        } else {
          const MeshPrimitive& f = loaded[0].primitives[i];
          REQUIRE(f.normals.size() == a.normals.size());
          REQUIRE(b.normals.size() == a.normals.size());
          for (size_t v = 0; v < f.normals.size(); ++v) {
            worstXyz = std::max(worstXyz, angle(a.normals[v], f.normals[v]));
            worstOctahedral = std::max(worstOctahedral, angle(b.normals[v], f.normals[v]));
          }
        }
        CHECK(a.uvs == b.uvs);
        CHECK(a.material == b.material);
      }
    }
    MESSAGE(name << ": worst normal angle, 8-bit x/y/z " << worstXyz << " degrees, -c (9-bit octahedral) " << worstOctahedral);
    CHECK(worstOctahedral > 0.0);      // the filter is in use
    CHECK(worstOctahedral <= 0.3851);  // the most 8-bit x/y/z can be off (see the octahedral test)
    // Quantized vs float geometry: positions within the 14-bit grid.
    // The grid is per mesh (one per node), so the bound is the node's extent.
    REQUIRE(loaded[1].primitives.size() == loaded[0].primitives.size());
    std::map<std::string, std::pair<glm::vec3, glm::vec3>> nodeBounds;
    for (const MeshPrimitive& a : loaded[0].primitives)
      for (const glm::vec3& v : a.positions) {
        auto [it, fresh] = nodeBounds.emplace(a.nodeName, std::make_pair(v, v));
        it->second.first = glm::min(it->second.first, v);
        it->second.second = glm::max(it->second.second, v);
      }
    for (size_t i = 0; i < loaded[0].primitives.size(); ++i) {
      const MeshPrimitive &a = loaded[0].primitives[i], &b = loaded[1].primitives[i];
      REQUIRE(a.positions.size() == b.positions.size());
      const glm::vec3 size = nodeBounds[a.nodeName].second - nodeBounds[a.nodeName].first;
      const float extent = std::max({size.x, size.y, size.z});
      float worst = 0;
      for (size_t v = 0; v < a.positions.size(); ++v) worst = std::max(worst, glm::length(a.positions[v] - b.positions[v]));
      CHECK(worst <= extent / 16383.0f * 1.5f);
    }
    // UVs survive quantization: the quantized UVs on the -noq positions (same vertices, same
    // order) are within 0.1 texel (p99) of the float UVs.
    const TexelErrorStats noq = measureTexelError(r.original, asOutputs(loaded[0], r.original));
    const std::vector<OutputPrimitive> quantized = asOutputs(loaded[1], r.original);
    std::vector<OutputPrimitive> uvOnly = asOutputs(loaded[0], r.original);
    for (size_t i = 0; i < uvOnly.size(); ++i) uvOnly[i].uvs = quantized[i].uvs;
    const TexelErrorStats qUv = measureTexelError(r.original, uvOnly);
    CHECK(qUv.p99 <= noq.p99 + 0.1);
    // The whole quantized output (positions on the 14-bit grid too) is reported, not asserted:
    // samples that the position grid moves across a seam of the original change its p99.
    const TexelErrorStats q = measureTexelError(r.original, quantized);
    MESSAGE(name << ": p99 -noq " << noq.p99 << "; quantized UVs on float positions " << qUv.p99
                 << "; whole quantized output " << q.p99 << "; bytes -noq " << bytes[0] << " default " << bytes[1]
                 << " -noq -c " << bytes[2] << " -c " << bytes[3]);
  }
}

TEST_CASE("pack: an original whose UVs are stored 16 times smaller under a texture transform (as gltfpack leaves them) transfers and quantizes as the plain one") {
  // gltfpack stores 12-bit UVs in 16-bit integers and scales them back by about 16 with
  // KHR_texture_transform: a unit of stored UV is then 16 times as many texels. Made here from a
  // shared original (its UVs divided by 16, a transform scaling them by 16 on its materials).
  const fs::path dir = fs::path(UVP_SHARED_DIR) / "cases" / "mrfixit_vox2500";
  if (!fs::exists(dir / "scene.glb")) {
    MESSAGE("no shared case at " << dir.string() << ": skipped");
    return;
  }
  uvp_test::Glb g = uvp_test::parseGlb(uvp_test::readFileBytes(dir / "scene.glb"));
  std::set<int> scaled;
  for (const auto& mesh : g.doc["meshes"])
    for (const auto& prim : mesh["primitives"]) {
      const int a = prim["attributes"]["TEXCOORD_0"].get<int>();
      if (!scaled.insert(a).second) continue;
      auto& accessor = g.doc["accessors"][size_t(a)];
      REQUIRE(accessor["componentType"].get<int>() == 5126);
      const auto& view = g.doc["bufferViews"][accessor["bufferView"].get<size_t>()];
      const size_t stride = view.value("byteStride", size_t(8));
      const size_t at = view.value("byteOffset", size_t(0)) + accessor.value("byteOffset", size_t(0));
      for (size_t v = 0; v < accessor["count"].get<size_t>(); ++v)
        for (size_t c = 0; c < 2; ++c) {
          float x;
          std::memcpy(&x, &g.bin[at + v * stride + 4 * c], 4);
          x /= 16.0f;  // exact: a power of two
          std::memcpy(&g.bin[at + v * stride + 4 * c], &x, 4);
        }
      accessor.erase("min");
      accessor.erase("max");
    }
  REQUIRE(!scaled.empty());
  for (auto& material : g.doc["materials"])
    material["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"] = {{"scale", {16.0, 16.0}}};
  g.doc["extensionsUsed"].push_back("KHR_texture_transform");
  const fs::path tmp = fs::path(UVP_CLI).parent_path() / "test-tmp" / "pack-transformed";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  {
    const std::vector<unsigned char> bytes = uvp_test::makeGlb(g.doc, g.bin);
    std::ofstream out(tmp / "scene.glb", std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  ConvertResult plain, transformed;
  REQUIRE(convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), {}, plain).ok());
  REQUIRE(convertScenes((tmp / "scene.glb").string(), (dir / "remesh.glb").string(), {}, transformed).ok());
  // The refinement and the fit weigh texels through the transform, as the measure does: the same
  // share over 1 texel (before: 21.5% against 3.1%, the refinement 16 times too lenient).
  MESSAGE("over 1 texel: plain " << 100 * plain.report.quality.shareOver1 << "%, transformed "
                                 << 100 * transformed.report.quality.shareOver1 << "%");
  CHECK(std::abs(transformed.report.quality.shareOver1 - plain.report.quality.shareOver1) < 0.002);
  CHECK(std::abs(transformed.report.quality.p99 - plain.report.quality.p99) < 0.5);
  // Quantized UVs keep 1/8 texel through the transform (before: 4 bits fewer, up to 2 texels off).
  for (const ConvertResult* r : {&plain, &transformed}) {
    LoadedScene loaded[2];
    for (int k = 0; k < 2; ++k) {
      WriteOptions w;
      w.quantize = k == 1;
      w.weldStored = false;
      std::vector<unsigned char> glb;
      REQUIRE(writeSceneGlbToMemory(r->original, r->remesh, r->primitives, w, glb).ok());
      REQUIRE(loadSceneFromMemory(glb.data(), glb.size(), "", "out.glb", {}, loaded[k]).ok());
    }
    const TexelErrorStats noq = measureTexelError(r->original, asOutputs(loaded[0], r->original));
    std::vector<OutputPrimitive> uvOnly = asOutputs(loaded[0], r->original);
    const std::vector<OutputPrimitive> quantized = asOutputs(loaded[1], r->original);
    REQUIRE(uvOnly.size() == quantized.size());
    for (size_t i = 0; i < uvOnly.size(); ++i) uvOnly[i].uvs = quantized[i].uvs;
    const TexelErrorStats q = measureTexelError(r->original, uvOnly);
    CHECK(q.p99 <= noq.p99 + 0.1);
    // Each quantized UV within half a step (1/16 texel) on each axis of its float, through the
    // transform: sqrt(2) / 16 texel at most.
    const std::vector<OutputPrimitive> floats = asOutputs(loaded[0], r->original);
    double worst = 0;
    for (size_t i = 0; i < floats.size(); ++i) {
      REQUIRE(floats[i].uvs.size() == quantized[i].uvs.size());
      const int m = floats[i].material;
      REQUIRE(m >= 0);
      const glm::dvec2 texels = texelsPerUV(textureSpaceOf(r->original.materials[size_t(m)]));
      for (size_t v = 0; v < floats[i].uvs.size(); ++v)
        worst = std::max(worst, glm::length((glm::dvec2(quantized[i].uvs[v]) - glm::dvec2(floats[i].uvs[v])) * texels));
    }
    MESSAGE(std::string(r == &plain ? "plain" : "transformed") << ": p99 -noq " << noq.p99 << ", quantized UVs "
                                                               << q.p99 << "; worst quantized UV " << worst << " texel");
    CHECK(worst <= 1.0 / 16 * 1.5);
  }
  fs::remove_all(tmp);
}

TEST_CASE("optimize: --overdraw 0 keeps the vertex-cache order, 1.05 trades ACMR for less overdraw") {
  const fs::path dir = fs::path(UVP_SHARED_DIR) / "cases" / "jeep_dec35";
  if (!fs::exists(dir / "scene.glb")) {
    MESSAGE("no shared case at " << dir.string() << ": skipped");
    return;
  }
  ConvertOptions options;
  options.measureQuality = false;
  options.optimize = false;
  ConvertResult r;
  REQUIRE(convertScenes((dir / "scene.glb").string(), (dir / "remesh.glb").string(), options, r).ok());
  REQUIRE(!r.primitives.empty());
  OutputPrimitive off = r.primitives[0], on = r.primitives[0];
  const auto before = triangleSet(off);
  detail::optimizePrimitive(off, 0.0);
  detail::optimizePrimitive(on, 1.05);
  CHECK(triangleSet(off) == before);
  CHECK(triangleSet(on) == before);
  const detail::MeshEfficiency eOff = detail::analyzeEfficiency(off.positions, off.indices);
  const detail::MeshEfficiency eOn = detail::analyzeEfficiency(on.positions, on.indices);
  MESSAGE("ACMR " << eOff.acmr << " -> " << eOn.acmr << ", overdraw " << eOff.overdraw << " -> " << eOn.overdraw);
  CHECK(eOff.acmr <= eOn.acmr);
  CHECK(eOn.acmr <= eOff.acmr * 1.05 + 1e-9);
  CHECK(eOn.overdraw < eOff.overdraw);
}
