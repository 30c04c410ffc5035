// Bounding-volume hierarchy over triangles for exact closest-point queries.
// Median split on the longest centroid axis; queries descend the nearer child first and prune
// boxes farther than the best hit so far. Small leaves keep the per-query cost logarithmic.
#include "uvpreserve/surface_index.h"

#include <algorithm>
#include <limits>

#include "uvpreserve/closest_point.h"

namespace uvp {

namespace {
constexpr uint32_t kLeafSize = 4;

double boxDistanceSquared(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
  glm::dvec3 d = glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0));
  return glm::dot(d, d);
}

// Better = closer, and on an exact tie the lower triangle index, so results never depend on
// traversal order.
bool better(double d2, uint32_t tri, const SurfaceHit& best) {
  return d2 < best.distanceSquared || (d2 == best.distanceSquared && tri < best.triangle);
}
}  // namespace

SurfaceIndex::SurfaceIndex(const std::vector<glm::vec3>& positions,
                           const std::vector<uint32_t>& indices) {
  const size_t n = indices.size() / 3;
  triangles_.resize(n);
  std::vector<glm::dvec3> centroids(n);
  for (size_t t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) triangles_[t].v[k] = glm::dvec3(positions[indices[3 * t + k]]);
    centroids[t] = (triangles_[t].v[0] + triangles_[t].v[1] + triangles_[t].v[2]) / 3.0;
  }
  order_.resize(n);
  for (size_t t = 0; t < n; ++t) order_[t] = uint32_t(t);
  if (n == 0) return;
  nodes_.reserve(2 * n / kLeafSize + 2);
  build(0, uint32_t(n), centroids);
  boundsMin_ = nodes_[0].lo;
  boundsMax_ = nodes_[0].hi;
}

uint32_t SurfaceIndex::build(uint32_t first, uint32_t count, std::vector<glm::dvec3>& centroids) {
  const uint32_t id = uint32_t(nodes_.size());
  nodes_.emplace_back();
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  glm::dvec3 clo = lo, chi = hi;
  for (uint32_t i = first; i < first + count; ++i) {
    const Tri& t = triangles_[order_[i]];
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, t.v[k]);
      hi = glm::max(hi, t.v[k]);
    }
    clo = glm::min(clo, centroids[order_[i]]);
    chi = glm::max(chi, centroids[order_[i]]);
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  if (count <= kLeafSize) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return id;
  }
  glm::dvec3 ext = chi - clo;
  int axis = (ext.x >= ext.y && ext.x >= ext.z) ? 0 : (ext.y >= ext.z ? 1 : 2);
  uint32_t half = count / 2;
  auto begin = order_.begin() + first;
  std::nth_element(begin, begin + half, begin + count, [&](uint32_t a, uint32_t b) {
    double ca = centroids[a][axis], cb = centroids[b][axis];
    return ca < cb || (ca == cb && a < b);
  });
  uint32_t left = build(first, half, centroids);
  uint32_t right = build(first + half, count - half, centroids);
  nodes_[id].left = left;
  nodes_[id].right = right;
  nodes_[id].count = 0;
  return id;
}

SurfaceHit SurfaceIndex::closest(const glm::dvec3& p) const {
  return closestIf(p, nullptr);
}

SurfaceHit SurfaceIndex::closestIf(const glm::dvec3& p,
                                   const std::function<bool(uint32_t)>& accept) const {
  return closestWithin(p, std::numeric_limits<double>::infinity(), accept);
}

SurfaceHit SurfaceIndex::closestWithin(const glm::dvec3& p, double radius,
                                       const std::function<bool(uint32_t)>& accept) const {
  SurfaceHit best;
  // Starting from radius^2 prunes every box beyond the radius; a hit at exactly the radius still
  // counts (best.triangle is UINT32_MAX, so `better` takes it).
  best.distanceSquared = radius >= 0 ? radius * radius : -1.0;
  if (nodes_.empty()) return best;
  // Explicit stack of (node, box distance); depth is O(log n) for a median-split tree.
  struct Entry { uint32_t node; double d2; };
  Entry stack[128];
  int top = 0;
  stack[top++] = {0, boxDistanceSquared(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    Entry e = stack[--top];
    if (e.d2 > best.distanceSquared) continue;
    const Node& node = nodes_[e.node];
    if (node.count > 0) {
      for (uint32_t i = node.first; i < node.first + node.count; ++i) {
        uint32_t tri = order_[i];
        if (accept && !accept(tri)) continue;
        const Tri& t = triangles_[tri];
        TrianglePoint cp = closestPointOnTriangle(p, t.v[0], t.v[1], t.v[2]);
        if (better(cp.distanceSquared, tri, best)) {
          best.triangle = tri;
          best.distanceSquared = cp.distanceSquared;
          best.barycentric = cp.barycentric;
          best.point = cp.point;
        }
      }
      continue;
    }
    double dl = boxDistanceSquared(p, nodes_[node.left].lo, nodes_[node.left].hi);
    double dr = boxDistanceSquared(p, nodes_[node.right].lo, nodes_[node.right].hi);
    // Push the farther child first so the nearer one is visited next.
    if (dl <= dr) {
      stack[top++] = {node.right, dr};
      stack[top++] = {node.left, dl};
    } else {
      stack[top++] = {node.left, dl};
      stack[top++] = {node.right, dr};
    }
  }
  return best;
}

void SurfaceIndex::forEachWithin(const glm::dvec3& p, double radius,
                                 const std::function<void(const SurfaceHit&)>& visit) const {
  if (nodes_.empty()) return;
  const double r2 = radius * radius;
  uint32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (boxDistanceSquared(p, node.lo, node.hi) > r2) continue;
    if (node.count > 0) {
      for (uint32_t i = node.first; i < node.first + node.count; ++i) {
        uint32_t tri = order_[i];
        const Tri& t = triangles_[tri];
        TrianglePoint cp = closestPointOnTriangle(p, t.v[0], t.v[1], t.v[2]);
        if (cp.distanceSquared <= r2) {
          SurfaceHit h;
          h.triangle = tri;
          h.distanceSquared = cp.distanceSquared;
          h.barycentric = cp.barycentric;
          h.point = cp.point;
          visit(h);
        }
      }
      continue;
    }
    stack[top++] = node.right;
    stack[top++] = node.left;
  }
}

}  // namespace uvp
