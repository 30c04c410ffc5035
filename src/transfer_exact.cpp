// The exact method: for each point, the true closest point on the original surface over all its
// triangles (through the SurfaceIndex), then barycentric interpolation of the original's UVs.
// Fold awareness (the paper's second failure): a nearest-point search alone can land on the
// wrong sheet where the surface folds or two sheets lie close; we compare face normals.
#include <algorithm>
#include <cmath>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

glm::dvec2 interpolateUV(const SourceSurface& s, uint32_t triangle, const glm::dvec3& bary) {
  const uint32_t* t = &s.indices[3 * size_t(triangle)];
  return glm::dvec2(s.uvs[t[0]]) * bary.x + glm::dvec2(s.uvs[t[1]]) * bary.y +
         glm::dvec2(s.uvs[t[2]]) * bary.z;
}

glm::dvec3 triangleNormal(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  glm::dvec3 n = glm::cross(b - a, c - a);
  double len = glm::length(n);
  return len > 0 ? n / len : glm::dvec3(0.0);
}

std::vector<glm::dvec3> vertexNormals(const std::vector<glm::vec3>& positions,
                                      const std::vector<uint32_t>& indices) {
  std::vector<glm::dvec3> normals(positions.size(), glm::dvec3(0.0));
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    glm::dvec3 a(positions[indices[t]]), b(positions[indices[t + 1]]), c(positions[indices[t + 2]]);
    glm::dvec3 areaNormal = glm::cross(b - a, c - a);  // length = 2 * area: area weighting
    for (int k = 0; k < 3; ++k) normals[indices[t + k]] += areaNormal;
  }
  for (auto& n : normals) {
    double len = glm::length(n);
    n = len > 0 ? n / len : glm::dvec3(0.0);
  }
  return normals;
}

namespace {

// Candidates within this much of the nearest distance compete on normal agreement. The slack
// has an absolute part so that points lying exactly on a sheet (distance 0) still see a sheet
// just behind them, and a relative part for remeshes that float above the original.
struct FoldRule {
  double absoluteSlack;
  double relativeSlack = 0.5;
  double opposingDot = 0.0;  // a face whose normal has dot < this with the point's is rejected
};

Match toMatch(const SurfaceHit& h) {
  Match m;
  m.triangle = h.triangle;
  m.barycentric = h.barycentric;
  m.distance = std::sqrt(h.distanceSquared);
  return m;
}

}  // namespace

void matchExact(const SourceSurface& s, const SurfaceIndex& index,
                const std::vector<glm::dvec3>& points, const std::vector<glm::dvec3>& pointNormals,
                double maxDistance, int threads, std::vector<Match>& matches) {
  matches.assign(points.size(), Match{});
  const size_t triCount = s.indices.size() / 3;
  std::vector<glm::dvec3> faceNormals(triCount);
  for (size_t t = 0; t < triCount; ++t)
    faceNormals[t] = triangleNormal(index.corner(uint32_t(t), 0), index.corner(uint32_t(t), 1),
                                    index.corner(uint32_t(t), 2));
  const double diag = glm::length(index.boundsMax() - index.boundsMin());
  FoldRule rule{1e-3 * diag};
  const bool foldAware = pointNormals.size() == points.size();

  parallelFor(points.size(), threads, [&](size_t i) {
    const glm::dvec3& p = points[i];
    SurfaceHit nearest = index.closest(p);
    if (!nearest.valid()) return;
    double d = std::sqrt(nearest.distanceSquared);
    if (d > maxDistance) return;
    if (!foldAware || glm::dot(pointNormals[i], pointNormals[i]) == 0.0) {
      matches[i] = toMatch(nearest);
      return;
    }
    const glm::dvec3& n = pointNormals[i];
    auto agrees = [&](uint32_t tri) {
      const glm::dvec3& fn = faceNormals[tri];
      return glm::dot(fn, fn) == 0.0 || glm::dot(fn, n) >= rule.opposingDot;
    };
    if (agrees(nearest.triangle)) {
      matches[i] = toMatch(nearest);
      return;
    }
    // The nearest face opposes the point's normal: look for an agreeing face nearby (the other
    // sheet of a thin shell or fold). Only when none is close enough keep the nearest.
    double radius = d * (1 + rule.relativeSlack) + rule.absoluteSlack;
    SurfaceHit alt = index.closestIf(p, agrees);
    if (alt.valid() && std::sqrt(alt.distanceSquared) <= std::min(radius, maxDistance))
      matches[i] = toMatch(alt);
    else
      matches[i] = toMatch(nearest);
  });
}

}  // namespace detail
}  // namespace uvp
