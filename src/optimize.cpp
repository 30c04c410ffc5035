// meshoptimizer on each output primitive: weld, vertex cache, overdraw, vertex fetch.
// One remap table at a time reorders every vertex stream, so the streams stay in step (the
// pattern gltfpack uses).
#include "optimize.h"

#include <meshoptimizer.h>

#include <cstdio>
#include <cstring>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "transfer_internal.h"  // weldPositions

namespace uvp {
namespace detail {

namespace {

static_assert(sizeof(unsigned int) == sizeof(uint32_t), "index type");
static_assert(sizeof(glm::vec3) == 12 && sizeof(glm::vec2) == 8, "packed glm vectors");

template <typename T>
void remapStream(std::vector<T>& stream, size_t vertexCount, size_t newCount, const std::vector<unsigned int>& remap) {
  if (stream.size() != vertexCount) return;  // absent (empty) stream
  std::vector<T> out(newCount);
  meshopt_remapVertexBuffer(out.data(), stream.data(), vertexCount, sizeof(T), remap.data());
  stream.swap(out);
}

void remapStreamsOnly(OutputPrimitive& p, size_t vertexCount, size_t newCount, const std::vector<unsigned int>& remap) {
  remapStream(p.positions, vertexCount, newCount, remap);
  remapStream(p.normals, vertexCount, newCount, remap);
  remapStream(p.uvs, vertexCount, newCount, remap);
  for (auto& set : p.uvSets) remapStream(set, vertexCount, newCount, remap);
  remapStream(p.colors, vertexCount, newCount, remap);
  remapStream(p.tangents, vertexCount, newCount, remap);
  remapStream(p.joints, vertexCount, newCount, remap);
  remapStream(p.weights, vertexCount, newCount, remap);
  remapStream(p.joints1, vertexCount, newCount, remap);
  remapStream(p.weights1, vertexCount, newCount, remap);
  for (auto& target : p.morphPositions) remapStream(target, vertexCount, newCount, remap);
  for (auto& target : p.morphNormals) remapStream(target, vertexCount, newCount, remap);
}

void remapAll(OutputPrimitive& p, size_t vertexCount, size_t newCount, const std::vector<unsigned int>& remap) {
  meshopt_remapIndexBuffer(p.indices.data(), p.indices.data(), p.indices.size(), remap.data());
  remapStreamsOnly(p, vertexCount, newCount, remap);
}

}  // namespace

void computeSmoothNormals(OutputPrimitive& p) {
  const size_t n = p.positions.size();
  // Vertices at one position (seam splits) share a normal; -0 is folded onto +0 first so the
  // two weld (weldPositions compares bits).
  std::vector<glm::vec3> folded(p.positions);
  for (glm::vec3& v : folded)
    for (int i = 0; i < 3; ++i)
      if (v[i] == 0.0f) v[i] = 0.0f;
  size_t groupCount = 0;
  const std::vector<uint32_t> group = weldPositions(folded, groupCount);
  std::vector<glm::dvec3> sum(groupCount, glm::dvec3(0.0));
  for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
    const uint32_t a = p.indices[t], b = p.indices[t + 1], c = p.indices[t + 2];
    if (a >= n || b >= n || c >= n) continue;
    const glm::dvec3 pa(p.positions[a]), pb(p.positions[b]), pc(p.positions[c]);
    const glm::dvec3 face = glm::cross(pb - pa, pc - pa);  // |face| = 2 * area: area-weighted
    sum[group[a]] += face;
    sum[group[b]] += face;
    sum[group[c]] += face;
  }
  p.normals.resize(n);
  for (size_t v = 0; v < n; ++v) {
    const glm::dvec3 s = sum[group[v]];
    const double len = glm::length(s);
    p.normals[v] = len > 0.0 ? glm::vec3(s / len) : glm::vec3(0.0f, 0.0f, 1.0f);
  }
}

void orthonormalizeTangents(OutputPrimitive& p) {
  if (p.tangents.size() != p.positions.size() || p.normals.size() != p.positions.size()) return;
  for (size_t v = 0; v < p.tangents.size(); ++v) {
    const glm::dvec3 n = glm::dvec3(p.normals[v]);
    glm::dvec3 t = glm::dvec3(p.tangents[v]);
    t -= n * glm::dot(n, t);
    double len = glm::length(t);
    if (!(len > 1e-6)) {  // along the normal (or zero): any direction orthogonal to it
      t = glm::cross(n, std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0));
      len = glm::length(t);
    }
    if (len > 0.0) t /= len;
    p.tangents[v] = glm::vec4(glm::vec3(t), p.tangents[v].w < 0.0f ? -1.0f : 1.0f);
  }
}

size_t generateVertexRemap(unsigned int* remap, const uint32_t* indices, size_t indexCount, size_t vertexCount,
                           const std::vector<VertexStream>& streams) {
  bool small = !streams.empty() && streams.size() <= 16;
  for (const VertexStream& s : streams) small = small && s.size > 0 && s.size <= 256;
  if (small) {
    std::vector<meshopt_Stream> ms;
    for (const VertexStream& s : streams) ms.push_back({s.data, s.size, s.stride});
    return meshopt_generateVertexRemapMulti(remap, indices, indexCount, vertexCount, ms.data(), ms.size());
  }
  size_t record = 0;
  for (const VertexStream& s : streams) record += s.size;
  std::vector<unsigned char> packed(vertexCount * record);
  for (size_t v = 0; v < vertexCount; ++v) {
    size_t at = v * record;
    for (const VertexStream& s : streams) {
      std::memcpy(&packed[at], static_cast<const unsigned char*>(s.data) + v * s.stride, s.size);
      at += s.size;
    }
  }
  auto bytesOf = [&](size_t v) { return std::string_view(reinterpret_cast<const char*>(&packed[v * record]), record); };
  std::unordered_map<std::string_view, unsigned int> first;
  first.reserve(vertexCount);
  for (size_t v = 0; v < vertexCount; ++v) remap[v] = ~0u;
  unsigned int next = 0;
  for (size_t i = 0; i < indexCount; ++i) {
    const uint32_t v = indices[i];
    if (remap[v] != ~0u) continue;
    auto [it, fresh] = first.emplace(bytesOf(v), next);
    remap[v] = it->second;
    if (fresh) ++next;
  }
  return next;
}

namespace {
// Whether the primitive is one the optimization may touch (the writer reports anything else).
bool optimizable(const OutputPrimitive& p) {
  const size_t vertexCount = p.positions.size();
  if (p.indices.empty() || vertexCount == 0 || p.indices.size() % 3 != 0) return false;
  for (uint32_t i : p.indices)
    if (i >= vertexCount) return false;
  return true;
}

// The weld, on a primitive that passed optimizable().
void weldChecked(OutputPrimitive& p) {
  const size_t vertexCount = p.positions.size();
  const bool normals = p.normals.size() == vertexCount, uvs = p.uvs.size() == vertexCount;
  std::vector<VertexStream> streams = {{p.positions.data(), sizeof(glm::vec3), sizeof(glm::vec3)}};
  if (normals) streams.push_back({p.normals.data(), sizeof(glm::vec3), sizeof(glm::vec3)});
  if (uvs) streams.push_back({p.uvs.data(), sizeof(glm::vec2), sizeof(glm::vec2)});
  for (const auto& set : p.uvSets)
    if (set.size() == vertexCount) streams.push_back({set.data(), sizeof(glm::vec2), sizeof(glm::vec2)});
  if (p.colors.size() == vertexCount) streams.push_back({p.colors.data(), sizeof(glm::vec4), sizeof(glm::vec4)});
  if (p.tangents.size() == vertexCount) streams.push_back({p.tangents.data(), sizeof(glm::vec4), sizeof(glm::vec4)});
  if (p.joints.size() == vertexCount && p.weights.size() == vertexCount) {
    streams.push_back({p.joints.data(), sizeof(glm::u16vec4), sizeof(glm::u16vec4)});
    streams.push_back({p.weights.data(), sizeof(glm::vec4), sizeof(glm::vec4)});
  }
  if (p.joints1.size() == vertexCount && p.weights1.size() == vertexCount) {
    streams.push_back({p.joints1.data(), sizeof(glm::u16vec4), sizeof(glm::u16vec4)});
    streams.push_back({p.weights1.data(), sizeof(glm::vec4), sizeof(glm::vec4)});
  }
  for (const auto* targets : {&p.morphPositions, &p.morphNormals})
    for (const auto& target : *targets)
      if (target.size() == vertexCount) streams.push_back({target.data(), sizeof(glm::vec3), sizeof(glm::vec3)});
  std::vector<unsigned int> remap(vertexCount);
  const size_t welded = generateVertexRemap(remap.data(), p.indices.data(), p.indices.size(), vertexCount, streams);
  remapAll(p, vertexCount, welded, remap);
}
}  // namespace

void weldPrimitive(OutputPrimitive& p) {
  if (optimizable(p)) weldChecked(p);
}

void optimizePrimitive(OutputPrimitive& p, double overdrawThreshold) {
  if (!optimizable(p)) return;
  // 1. Weld vertices whose every attribute is equal.
  weldChecked(p);
  std::vector<unsigned int> remap;

  // 2. Triangle order for the post-transform cache, then for overdraw, 3. vertex order of first use.
  const size_t count = p.positions.size();
  const size_t used = optimizeDrawOrder(p.indices, &p.positions[0].x, sizeof(glm::vec3), count, remap, overdrawThreshold);
  remapStreamsOnly(p, count, used, remap);
}

namespace {
// The triangle order of optimizeDrawOrder (vertex cache, then overdraw), written to `ordered`;
// the vertex ids are left as they are.
void orderTriangles(const std::vector<uint32_t>& indices, const float* positions, size_t stride, size_t vertexCount,
                    std::vector<uint32_t>& ordered, double overdrawThreshold) {
  std::vector<unsigned int> cached(indices.size());
  meshopt_optimizeVertexCache(cached.data(), indices.data(), indices.size(), vertexCount);
  // Within the threshold of the cache efficiency (relative to the cache-optimized order; the
  // default 1.05 allows 5%). The clusters it reorders also cost compression: vertex deltas and
  // triangle codes see less locality.
  if (overdrawThreshold > 0) {
    ordered.resize(indices.size());
    meshopt_optimizeOverdraw(ordered.data(), cached.data(), cached.size(), positions, vertexCount, stride,
                             float(overdrawThreshold));
  } else {
    ordered.swap(cached);
  }
}

// The vertex order of first use: fills `remap` (old vertex -> new, ~0u when unused), renumbers
// `indices` and returns the number of vertices used.
size_t orderVertexFetch(std::vector<uint32_t>& indices, size_t vertexCount, std::vector<unsigned int>& remap) {
  remap.assign(vertexCount, 0);
  const size_t used = meshopt_optimizeVertexFetchRemap(remap.data(), indices.data(), indices.size(), vertexCount);
  meshopt_remapIndexBuffer(indices.data(), indices.data(), indices.size(), remap.data());
  return used;
}

// Per triangle of `ordered` (a reordering of the triangles of `indices`, over vertexCount
// vertices), the triangle of `indices` with the same corners in the same order; equal triangles
// are matched first to first. Empty when some triangle has no such match.
std::vector<uint32_t> triangleOrigins(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ordered,
                                      size_t vertexCount) {
  const size_t n = indices.size() / 3;
  // The triangles by their first corner (CSR), ascending: a vertex starts a few of them.
  std::vector<uint32_t> start(vertexCount + 1, 0), byFirst(n);
  for (size_t t = 0; t < n; ++t) ++start[indices[3 * t] + 1];
  for (size_t v = 0; v < vertexCount; ++v) start[v + 1] += start[v];
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (size_t t = 0; t < n; ++t) byFirst[fill[indices[3 * t]]++] = uint32_t(t);
  }
  std::vector<uint32_t> origin(n);
  std::vector<char> taken(n, 0);
  for (size_t k = 0; k < n; ++k) {
    const uint32_t a = ordered[3 * k], b = ordered[3 * k + 1], c = ordered[3 * k + 2];
    uint32_t found = UINT32_MAX;
    for (uint32_t i = start[a]; i < start[a + 1] && found == UINT32_MAX; ++i) {
      const uint32_t t = byFirst[i];
      if (!taken[t] && indices[3 * t + 1] == b && indices[3 * t + 2] == c) found = t;
    }
    if (found == UINT32_MAX) return {};
    taken[found] = 1;
    origin[k] = found;
  }
  return origin;
}
}  // namespace

std::vector<uint32_t> optimizePrimitiveBeside(OutputPrimitive& p, double overdrawThreshold,
                                              const std::function<void(const OutputPrimitive&)>& beside) {
  if (!optimizable(p)) {
    beside(p);
    return {};
  }
  weldChecked(p);
  const OutputPrimitive& welded = p;
  // Both only read p until runBeside returns.
  std::vector<uint32_t> ordered;
  const size_t count = p.positions.size();
  runBeside([&] { beside(welded); },
            [&] { orderTriangles(p.indices, &p.positions[0].x, sizeof(glm::vec3), count, ordered, overdrawThreshold); });
  std::vector<uint32_t> origin = triangleOrigins(p.indices, ordered, count);
  p.indices.swap(ordered);
  std::vector<unsigned int> remap;
  const size_t used = orderVertexFetch(p.indices, count, remap);
  remapStreamsOnly(p, count, used, remap);
  return origin;
}

size_t optimizeDrawOrder(std::vector<uint32_t>& indices, const float* positions, size_t stride, size_t vertexCount,
                         std::vector<unsigned int>& remap, double overdrawThreshold) {
  std::vector<uint32_t> ordered;
  orderTriangles(indices, positions, stride, vertexCount, ordered, overdrawThreshold);
  indices.swap(ordered);
  return orderVertexFetch(indices, vertexCount, remap);
}

MeshEfficiency analyzeEfficiency(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices) {
  MeshEfficiency e;
  e.vertices = positions.size();
  e.triangles = indices.size() / 3;
  if (positions.empty() || indices.size() < 3) return e;
  const meshopt_VertexCacheStatistics vc =
      meshopt_analyzeVertexCache(indices.data(), indices.size(), positions.size(), 16, 0, 0);
  const meshopt_OverdrawStatistics od =
      meshopt_analyzeOverdraw(indices.data(), indices.size(), &positions[0].x, positions.size(), sizeof(glm::vec3));
  e.transformed = vc.vertices_transformed;
  e.acmr = vc.acmr;
  e.atvr = vc.atvr;
  e.overdraw = od.overdraw;
  return e;
}

std::string uvRangeWarning(const OutputPrimitive& p, const glm::dvec2& periodsPerUV) {
  if (p.uvs.empty()) return "";
  glm::vec2 lo = p.uvs[0], hi = p.uvs[0];
  for (const glm::vec2& uv : p.uvs) {
    lo = glm::min(lo, uv);
    hi = glm::max(hi, uv);
  }
  const glm::vec2 span = (hi - lo) * glm::vec2(periodsPerUV);
  if (!(span.x > 16.0f || span.y > 16.0f)) return "";
  char buf[200];
  std::snprintf(buf, sizeof buf, "%.1f x %.1f texture periods", double(span.x), double(span.y));
  return "output primitive of node " + std::to_string(p.remeshNode) + ", material " + std::to_string(p.material) +
         ": TEXCOORD_0 spans " + buf + "; quantized UVs need many bits there (-noq keeps floats)";
}

}  // namespace detail
}  // namespace uvp
