// The texel-error measurement (definition in include/uvpreserve/quality.h). It uses the plain
// closest point, with no fold or region preference: it is the ruler, not the method.
#include "uvpreserve/quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "transfer_internal.h"

namespace uvp {

namespace {

const glm::dvec3 kSamples[4] = {{1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2}, {0.2, 0.2, 0.6}};

// The interior zone's lattice: barycentrics i/15 with every one >= 3/15 = 0.2 (the zone the
// definition's points lie in), the definition's own four left out: 24 points.
std::vector<glm::dvec3> interiorLattice() {
  std::vector<glm::dvec3> points;
  for (int i = 3; i <= 9; ++i)
    for (int j = 3; i + j <= 12; ++j) {
      const glm::dvec3 b = glm::dvec3(i, j, 15 - i - j) / 15.0;
      bool standard = false;
      for (const glm::dvec3& s : kSamples) standard = standard || glm::length(b - s) < 1e-9;
      if (!standard) points.push_back(b);
    }
  return points;
}

// The standard points of each of the triangle's four midpoint sub-triangles: 16.
std::vector<glm::dvec3> subTriangleSamples() {
  const glm::dvec3 corner[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  glm::dvec3 mid[3];
  for (int k = 0; k < 3; ++k) mid[k] = 0.5 * (corner[k] + corner[(k + 1) % 3]);
  const glm::dvec3 sub[4][3] = {{corner[0], mid[0], mid[2]}, {mid[0], corner[1], mid[1]},
                                {mid[2], mid[1], corner[2]}, {mid[0], mid[1], mid[2]}};
  std::vector<glm::dvec3> points;
  for (const auto& t : sub)
    for (const glm::dvec3& s : kSamples) points.push_back(t[0] * s.x + t[1] * s.y + t[2] * s.z);
  return points;
}

double wrapDelta(double d, bool repeat) {
  return repeat ? d - std::round(d) : d;
}

glm::dvec2 applyTransform(const TextureSpace& ts, const glm::dvec2& uv) {
  if (!ts.hasTransform) return uv;
  glm::dvec3 r = ts.transform * glm::dvec3(uv, 1.0);
  return {r.x, r.y};
}

}  // namespace

namespace {
std::vector<double> sampleWithIndex(const SourceSurface& source, const SurfaceIndex& index,
                                    const std::vector<TextureSpace>& groupSpaces,
                                    const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                                    const std::vector<uint32_t>& indices, int threads,
                                    const glm::dvec3* samples = kSamples, size_t perTriangle = 4) {
  const size_t nt = indices.size() / 3, total = nt * perTriangle;
  std::vector<double> errors(total, std::numeric_limits<double>::infinity());
  if (uvs.size() != positions.size() || source.indices.empty()) return errors;
  const TextureSpace fallback;
  // Eight samples per walk of the index (SurfaceIndex::closestWithinBatch), in order: two
  // triangles' four, or half a triangle's check points. Neighbours in the output's order
  // (vertex-cache order) lie side by side and share most of their walks.
  constexpr size_t kPerWalk = 8;
  static_assert(kPerWalk <= SurfaceIndex::kBatch, "one walk per batch");
  detail::parallelFor((total + kPerWalk - 1) / kPerWalk, threads, [&](size_t batch) {
    const size_t first = kPerWalk * batch, count = std::min(kPerWalk, total - first);
    glm::dvec3 points[kPerWalk] = {};
    glm::dvec2 uvAt[kPerWalk];
    for (size_t k = 0; k < count; ++k) {
      const uint32_t* v = &indices[3 * ((first + k) / perTriangle)];
      const glm::dvec3& b = samples[(first + k) % perTriangle];
      points[k] = glm::dvec3(positions[v[0]]) * b.x + glm::dvec3(positions[v[1]]) * b.y + glm::dvec3(positions[v[2]]) * b.z;
      uvAt[k] = glm::dvec2(uvs[v[0]]) * b.x + glm::dvec2(uvs[v[1]]) * b.y + glm::dvec2(uvs[v[2]]) * b.z;
    }
    SurfaceHit hits[kPerWalk];
    index.closestWithinBatch(points, count, std::numeric_limits<double>::infinity(), hits);
    for (size_t i = 0; i < count; ++i) {
      const SurfaceHit& hit = hits[i];
      if (!hit.valid()) continue;
      glm::dvec2 truth = detail::interpolateUV(source, hit.triangle, hit.barycentric);
      int g = source.group.empty() ? 0 : source.group[hit.triangle];
      const TextureSpace& ts = (g >= 0 && size_t(g) < groupSpaces.size()) ? groupSpaces[g] : fallback;
      glm::dvec2 a = applyTransform(ts, uvAt[i]), e = applyTransform(ts, truth);
      double du = wrapDelta(a.x - e.x, ts.repeatU) * ts.width;
      double dv = wrapDelta(a.y - e.y, ts.repeatV) * ts.height;
      errors[first + i] = std::sqrt(du * du + dv * dv);
    }
  });
  return errors;
}
}  // namespace

std::vector<double> sampleTexelErrors(const SourceSurface& source, const std::vector<TextureSpace>& groupSpaces,
                                      const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                                      const std::vector<uint32_t>& indices, int threads) {
  const SurfaceIndex index(source.positions, source.indices);
  return sampleWithIndex(source, index, groupSpaces, positions, uvs, indices, threads);
}

TexelErrorStats summarizeTexelErrors(std::vector<double> errors) {
  TexelErrorStats st;
  st.samples = errors.size();
  if (errors.empty()) return st;
  // Nearest-rank order statistics, each selected from what lies above the previous one: linear
  // time, the same values a full sort gives (a sort of the millions of samples of a large output
  // took a quarter of the whole CLI job).
  auto rankIndex = [&](double q) {
    const size_t k = size_t(std::ceil(q * double(errors.size())));
    return std::min(errors.size() - 1, k == 0 ? 0 : k - 1);
  };
  size_t from = 0;
  auto select = [&](size_t k) {
    std::nth_element(errors.begin() + long(from), errors.begin() + long(k), errors.end());
    from = k;
    return errors[k];
  };
  st.median = select(rankIndex(0.5));
  st.p90 = select(rankIndex(0.9));
  st.p99 = select(rankIndex(0.99));
  st.max = *std::max_element(errors.begin() + long(from), errors.end());
  size_t over1 = 0, over10 = 0;
  for (double e : errors) {
    over1 += e > 1.0;
    over10 += e > 10.0;
  }
  st.shareOver1 = double(over1) / double(errors.size());
  st.shareOver10 = double(over10) / double(errors.size());
  return st;
}

struct TexelErrorMeter::Impl {
  SourceSurface source;
  std::vector<TextureSpace> spaces;
  std::shared_ptr<const SurfaceIndex> index;
};

TextureSpace textureSpaceOf(const MaterialInfo& m) {
  TextureSpace ts;
  if (m.baseColorWidth > 0 && m.baseColorHeight > 0) {
    ts.width = m.baseColorWidth;
    ts.height = m.baseColorHeight;
  }
  ts.repeatU = m.repeatU;
  ts.repeatV = m.repeatV;
  ts.hasTransform = m.hasTextureTransform;
  ts.transform = m.textureTransform;
  return ts;
}

glm::dvec2 texelsPerUV(const TextureSpace& ts) {
  if (!ts.hasTransform) return {ts.width, ts.height};
  // glm is column-major: transform[c] is the image of UV axis c (its x and y, then 0).
  const glm::dvec2 u(ts.width * ts.transform[0][0], ts.height * ts.transform[0][1]);
  const glm::dvec2 v(ts.width * ts.transform[1][0], ts.height * ts.transform[1][1]);
  return {glm::length(u), glm::length(v)};
}

TexelErrorMeter::TexelErrorMeter(const LoadedScene& original, int threads) : TexelErrorMeter(original, threads, {}) {}

TexelErrorMeter::TexelErrorMeter(const LoadedScene& original, int threads,
                                 const std::vector<std::shared_ptr<const SurfaceIndex>>& reusable)
    : impl_(new Impl) {
  SourceSurface& source = impl_->source;
  std::vector<TextureSpace>& spaces = impl_->spaces;
  std::vector<int> groupOfMaterial(original.materials.size() + 1, -1);
  for (const MeshPrimitive& p : original.primitives) {
    if (p.uvs.size() != p.positions.size()) continue;
    size_t slot = (p.material >= 0 && size_t(p.material) < original.materials.size()) ? size_t(p.material)
                                                                                       : original.materials.size();
    if (groupOfMaterial[slot] < 0) {
      groupOfMaterial[slot] = int(spaces.size());
      spaces.push_back(slot < original.materials.size() ? textureSpaceOf(original.materials[slot]) : TextureSpace{});
    }
    uint32_t base = uint32_t(source.positions.size());
    source.positions.insert(source.positions.end(), p.positions.begin(), p.positions.end());
    source.uvs.insert(source.uvs.end(), p.uvs.begin(), p.uvs.end());
    for (uint32_t i : p.indices) source.indices.push_back(base + i);
    source.group.insert(source.group.end(), p.indices.size() / 3, groupOfMaterial[slot]);
  }
  for (const auto& index : reusable)
    if (index && index->sameTriangles(source.positions, source.indices)) {
      impl_->index = index;
      return;
    }
  impl_->index = std::make_shared<const SurfaceIndex>(source.positions, source.indices, threads);
}

TexelErrorMeter::~TexelErrorMeter() { delete impl_; }

std::vector<double> TexelErrorMeter::sampleErrors(const OutputPrimitive& o, int threads) const {
  return sampleWithIndex(impl_->source, *impl_->index, impl_->spaces, o.positions, o.uvs, o.indices, threads);
}

std::vector<double> TexelErrorMeter::errorsAt(const OutputPrimitive& o, const std::vector<glm::dvec3>& barycentric,
                                              int threads) const {
  if (barycentric.empty()) return {};
  return sampleWithIndex(impl_->source, *impl_->index, impl_->spaces, o.positions, o.uvs, o.indices, threads,
                         barycentric.data(), barycentric.size());
}

const std::vector<glm::dvec3>& interiorCheckPoints() {
  static const std::vector<glm::dvec3> points = interiorLattice();
  return points;
}

const std::vector<glm::dvec3>& subTriangleCheckPoints() {
  static const std::vector<glm::dvec3> points = subTriangleSamples();
  return points;
}

TexelErrorStats measureTexelError(const LoadedScene& original, const std::vector<OutputPrimitive>& output,
                                  int threads) {
  TexelErrorMeter meter(original, threads);
  std::vector<double> all;
  for (const OutputPrimitive& o : output) {
    std::vector<double> e = meter.sampleErrors(o, threads);
    all.insert(all.end(), e.begin(), e.end());
  }
  return summarizeTexelErrors(std::move(all));
}

double straddlingShare(const SourceSurface& source, const std::vector<glm::vec3>& positions,
                       const std::vector<uint32_t>& indices) {
  if (indices.empty() || source.indices.empty()) return 0.0;
  const SurfaceIndex index(source.positions, source.indices);
  const detail::Regions regions = detail::computeRegions(source);
  std::vector<uint32_t> vreg(positions.size());
  detail::parallelFor(positions.size(), 0, [&](size_t v) {
    SurfaceHit h = index.closest(glm::dvec3(positions[v]));
    vreg[v] = h.valid() ? regions.ofTriangle[h.triangle] : UINT32_MAX;
  });
  size_t straddling = 0;
  for (size_t t = 0; t + 2 < indices.size(); t += 3)
    straddling += vreg[indices[t]] != vreg[indices[t + 1]] || vreg[indices[t + 1]] != vreg[indices[t + 2]];
  return double(straddling) / double(indices.size() / 3);
}

}  // namespace uvp
