// The exact method: for each point, the true closest point on the original surface over all its
// triangles (through the SurfaceIndex), then barycentric interpolation of the original's UVs.
// Fold awareness (the paper's second failure): a nearest-point search alone can land on the
// wrong sheet where the surface folds or two sheets lie close; we compare face normals.
#include <algorithm>
#include <cmath>

#include "closest_point_inline.h"
#include "transfer_internal.h"

namespace uvp {
namespace detail {

const glm::dvec3 kTriangleSamples[kTriangleSampleCount] = {
    {1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.6, 0.2, 0.2}, {0.2, 0.6, 0.2}, {0.2, 0.2, 0.6},
    {0.5, 0.5, 0.0},             {0.0, 0.5, 0.5}, {0.5, 0.0, 0.5}};

glm::dvec2 interpolateUV(const SourceSurface& s, uint32_t triangle, const glm::dvec3& bary) {
  return interpolateUV(s.uvs, s.indices, triangle, bary);
}

glm::dvec2 interpolateUV(const std::vector<glm::vec2>& uvs, const std::vector<uint32_t>& indices, uint32_t triangle,
                         const glm::dvec3& bary) {
  const uint32_t* t = &indices[3 * size_t(triangle)];
  return glm::dvec2(uvs[t[0]]) * bary.x + glm::dvec2(uvs[t[1]]) * bary.y + glm::dvec2(uvs[t[2]]) * bary.z;
}

std::vector<const std::vector<glm::vec2>*> seamUVSets(const SourceSurface& s) {
  std::vector<const std::vector<glm::vec2>*> sets{&s.uvs};
  for (const auto& set : s.uvSets)
    if (set.size() == s.positions.size()) sets.push_back(&set);
  return sets;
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
Match toMatch(const SurfaceHit& h) {
  Match m;
  m.triangle = h.triangle;
  m.barycentric = h.barycentric;
  m.distance = std::sqrt(h.distanceSquared);
  return m;
}
}  // namespace

Matcher::Matcher(const SurfaceIndex& index, double maxDistance, int threads)
    : index_(index), maxDistance_(maxDistance) {
  faceNormals_.resize(index.triangleCount());
  parallelFor(faceNormals_.size(), threads, [&](size_t t) {
    faceNormals_[t] = triangleNormal(index.corner(uint32_t(t), 0), index.corner(uint32_t(t), 1),
                                     index.corner(uint32_t(t), 2));
  });
  // The fold test's reach beyond 1.5 times the nearest distance: rounding only (see fromNearest).
  roundingSlack_ = 1e-9 * glm::length(index.boundsMax() - index.boundsMin());
}

Match Matcher::matchIf(const glm::dvec3& p, const std::function<bool(uint32_t)>& accept) const {
  return matchIf(p, accept, maxDistance_);
}

Match Matcher::matchIf(const glm::dvec3& p, const std::function<bool(uint32_t)>& accept, double bound) const {
  // Bounded like match(): without the bound, a point whose accepted triangles are all far away
  // (a region that is a few scattered faces, as in a broken original) walks the whole tree, once
  // per sample; the fuzzer found an input where that took seconds.
  SurfaceHit h = index_.closestWithin(p, bound, accept);
  if (!h.valid() || std::sqrt(h.distanceSquared) > bound) return {};
  return toMatch(h);
}

Match Matcher::match(const glm::dvec3& p, const glm::dvec3& n) const {
  // Bounded by maxDistance: a point far from the original (a remesh edge spanning empty space)
  // is rejected after one box test instead of a walk over the whole tree.
  return fromNearest(p, n, index_.closestWithin(p, maxDistance_));
}

void Matcher::matchBatch(const glm::dvec3* points, size_t count, const glm::dvec3& n, Match* matches) const {
  matchBatch(points, &n, 0, count, matches);
}

void Matcher::matchBatch(const glm::dvec3* points, const glm::dvec3* normals, size_t count, Match* matches) const {
  matchBatch(points, normals, 1, count, matches);
}

void Matcher::matchBatch(const glm::dvec3* points, const glm::dvec3* normals, size_t normalStride, size_t count,
                         Match* matches) const {
  SurfaceHit nearest[SurfaceIndex::kBatch];
  for (size_t first = 0; first < count; first += SurfaceIndex::kBatch) {
    const size_t k = std::min(SurfaceIndex::kBatch, count - first);
    // The batched walk computes all eight lanes at every node it visits: for one or two points
    // the single walks are cheaper (jeep_qflow: 4.7 M fewer instructions); the answers are the
    // same either way.
    if (k <= 2) {
      for (size_t j = 0; j < k; ++j) nearest[j] = index_.closestWithin(points[first + j], maxDistance_);
    } else {
      index_.closestWithinBatch(points + first, k, maxDistance_, nearest);
    }
    for (size_t j = 0; j < k; ++j)
      matches[first + j] = fromNearest(points[first + j], normals[(first + j) * normalStride], nearest[j]);
  }
}

Match Matcher::matchWithRunnerUp(const glm::dvec3& p, const glm::dvec3& n, double margin,
                                SurfaceIndex::RunnerUp& runnerUp) const {
  const SurfaceHit nearest = index_.closestWithinRunnerUp(p, maxDistance_, margin, runnerUp);
  const Match m = fromNearest(p, n, nearest);
  if (!m.valid() || m.triangle != nearest.triangle) runnerUp = SurfaceIndex::RunnerUp{};
  return m;
}

void Matcher::matchAround(const glm::dvec3& centre, double radius, uint32_t hint, const glm::dvec3* points,
                          const glm::dvec3* normals, size_t count, Match* matches, double aloneMargin) const {
  if (count == 0) return;
  // Face f at distance d from the centre, and no other face within d + 2 radius (+ a margin far
  // above double rounding): then for a point p within radius of the centre, |p f| <= d + radius
  // < |p g| for every other face g, so closestWithin(p, maxDistance) is f, with f's own
  // distance, or nothing when that exceeds maxDistance (every other face is farther still).
  if (hint < index_.triangleCount()) {
    const glm::dvec3 a = index_.corner(hint, 0), b = index_.corner(hint, 1), c = index_.corner(hint, 2);
    const glm::dvec3 lo = index_.boundsMin(), hi = index_.boundsMax();
    const double scale = std::max({std::abs(centre.x), std::abs(centre.y), std::abs(centre.z), std::abs(lo.x), std::abs(lo.y),
                                   std::abs(lo.z), std::abs(hi.x), std::abs(hi.y), std::abs(hi.z)});
    const double d = std::sqrt(closestPointOnTriangle(centre, a, b, c).distanceSquared);
    const double otherRadius = (d + 2 * radius) * (1 + 1e-9) + 1e-9 * scale;
    // Whether another face lies within otherRadius of the centre (what the search below finds:
    // a face at a squared distance of at most otherRadius^2). The centre's own walk answered
    // "none" up to (d + aloneMargin)^2, computed there from the same d (the same triangle test):
    // enough when that reaches otherRadius^2.
    const double walked = d + aloneMargin;
    const bool walkedFarEnough = aloneMargin >= 0 && walked * walked >= otherRadius * otherRadius;
    const bool otherNear =
        !walkedFarEnough && index_.closestWithin(centre, otherRadius, [hint](uint32_t tri) { return tri != hint; }).valid();
    if (!otherNear) {
      const double limit = maxDistance_ * maxDistance_;
      for (size_t i = 0; i < count; ++i) {
        // As closestWithin(points[i], maxDistance) finds it: the same triangle test.
        const TrianglePoint cp = detail::closestPointOnTriangleInline(points[i], a, b, c);
        SurfaceHit hit;
        if (cp.distanceSquared <= limit) {
          hit.triangle = hint;
          hit.distanceSquared = cp.distanceSquared;
          hit.barycentric = cp.barycentric;
          hit.point = cp.point;
        }
        matches[i] = fromNearest(points[i], normals[i], hit);
      }
      return;
    }
  }
  matchBatch(points, normals, count, matches);
}

Match Matcher::fromNearest(const glm::dvec3& p, const glm::dvec3& n, const SurfaceHit& nearest) const {
  if (!nearest.valid()) return {};
  const double d = std::sqrt(nearest.distanceSquared);
  if (d > maxDistance_) return {};
  auto agrees = [&](uint32_t tri) {
    const glm::dvec3& fn = faceNormals_[tri];
    return glm::dot(fn, fn) == 0.0 || glm::dot(fn, n) >= -0.5;  // clearly facing the other way: another sheet
  };
  if (glm::dot(n, n) == 0.0 || agrees(nearest.triangle)) return toMatch(nearest);
  // The nearest face opposes the point's normal: the other sheet of a thin shell or a fold
  // may be just behind it. The nearest agreeing face is taken instead when it is nearly as close
  // (within 1.5 times the nearest distance, a tolerance relative to it and nothing more) and is
  // another sheet: facing away from the nearest face, touching it nowhere, and on the other side
  // of the point, which lies between the two; or the other side of a double-sided sheet, at the
  // same place (otherSide). Anything else keeps the closest point: a face of
  // flipped winding beside the nearest, the other face of a sharp edge, a part lying across.
  // (On the shared cases each of these rules lowered the share of samples over 1 texel: an
  // absolute reach of 1e-3 of the diagonal reached faces many times farther away, sydney_vox30k_dec
  // 7.9% -> 6.3% without it; taking any agreeing face, jeep_dec35 8.5% -> 5.3% with the sheet
  // test.)
  const double radius = std::min(d * 1.5 * (1 + 1e-9) + roundingSlack_, maxDistance_);
  const SurfaceHit alt = index_.closestWithin(p, radius, agrees);
  if (alt.valid() && std::sqrt(alt.distanceSquared) <= radius &&
      (anotherSheet(nearest, alt, p) || otherSide(nearest, alt)))
    return toMatch(alt);
  return toMatch(nearest);
}

bool Matcher::otherSide(const SurfaceHit& nearest, const SurfaceHit& alt) const {
  // A sheet modelled double-sided (each face twice, once each way: leaves, cloth, paper, a
  // lining on its upper) puts both sides' faces at one place: the point's closest points on
  // them coincide and the faces are antiparallel. The side facing the point is its side.
  const glm::dvec3 &fa = faceNormals_[nearest.triangle], &fb = faceNormals_[alt.triangle];
  const double lengths = std::sqrt(glm::dot(fa, fa) * glm::dot(fb, fb));
  const double tolerance = 1e-6 * std::sqrt(nearest.distanceSquared) + roundingSlack_;
  return lengths > 0 && glm::dot(fa, fb) < -0.999 * lengths && glm::length(alt.point - nearest.point) <= tolerance;
}

bool Matcher::anotherSheet(const SurfaceHit& nearest, const SurfaceHit& alt, const glm::dvec3& p) const {
  const glm::dvec3 &fa = faceNormals_[nearest.triangle], &fb = faceNormals_[alt.triangle];
  const bool facingAway = glm::dot(fa, fb) < -0.5 * std::sqrt(glm::dot(fa, fa) * glm::dot(fb, fb));
  bool touching = false;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) touching = touching || index_.corner(nearest.triangle, i) == index_.corner(alt.triangle, j);
  const bool between = glm::dot(alt.point - p, nearest.point - p) < 0;
  return facingAway && !touching && between;
}

void matchExact(const SourceSurface&, const SurfaceIndex& index,
                const std::vector<glm::dvec3>& points, const std::vector<glm::dvec3>& pointNormals,
                double maxDistance, int threads, std::vector<Match>& matches) {
  matches.assign(points.size(), Match{});
  Matcher matcher(index, maxDistance, threads);
  const bool withNormals = pointNormals.size() == points.size();
  parallelFor(points.size(), threads, [&](size_t i) {
    matches[i] = matcher.match(points[i], withNormals ? pointNormals[i] : glm::dvec3(0.0));
  });
}

}  // namespace detail
}  // namespace uvp
