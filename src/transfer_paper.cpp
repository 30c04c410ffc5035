// The paper's method, faithfully: Algorithm 1 of
//   "New Method for the Preservation of UV Coordinates in the Remeshing Process: Application to
//    Footwear Design" (see ../shared/reference/uv-preservation-paper.txt).
// For each vertex V_i of the remesh S: find the nearest vertex V_j of the original M
// (FindNeighbours), take the faces of its 1-ring (GetFaces), pick the closest of them
// (GetClosestFace), project V_i onto that face's plane (ProjectVertex), compute the two
// "percentages" by the parallel-line construction, and find the UV where the matching parallels
// meet in UV space. The 1-ring is taken on welded positions: glTF duplicates vertices along UV
// seams, whereas the paper's mesh M shares one vertex between the faces around it.
// Its known failure (the closest face need not be in the 1-ring) is kept on purpose: this is the
// baseline we measure against.
#include <nanoflann.hpp>

#include <algorithm>
#include <limits>
#include <map>
#include <memory>

#include "uvpreserve/closest_point.h"
#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

struct PointCloud {
  std::vector<glm::dvec3> pts;
  size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return pts[i][int(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud>,
                                                   PointCloud, 3, uint32_t>;

// Intersection of the lines p + s*d and q + t*e in 2D; returns s. False when parallel.
bool intersect2D(const glm::dvec2& p, const glm::dvec2& d, const glm::dvec2& q, const glm::dvec2& e,
                 double& s) {
  double den = d.x * e.y - d.y * e.x;
  if (std::abs(den) <= 1e-300) return false;
  glm::dvec2 w = q - p;
  s = (w.x * e.y - w.y * e.x) / den;
  return true;
}

}  // namespace

glm::dvec2 paperPercentages(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                            const glm::dvec3& c) {
  // Work in a 2D frame of the face's plane: ProjectVertex drops the normal component.
  glm::dvec3 ab = b - a, ac = c - a;
  glm::dvec3 n = glm::cross(ab, ac);
  double abLen = glm::length(ab);
  if (abLen <= 0 || glm::dot(n, n) <= 0) return {1.0 / 3, 1.0 / 3};
  glm::dvec3 e1 = ab / abLen;
  glm::dvec3 e2 = glm::normalize(glm::cross(glm::normalize(n), e1));
  auto flat = [&](const glm::dvec3& v) { return glm::dvec2(glm::dot(v - a, e1), glm::dot(v - a, e2)); };
  glm::dvec2 A(0.0), B = flat(b), C = flat(c), P = flat(p);
  // Line 9: the parallel to edge ac through P meets edge ab at P_ab = A + Pct1 (B - A).
  // Line 10: the parallel to edge ab through P meets edge ac at P_ac = A + Pct2 (C - A).
  double pct1 = 0, pct2 = 0;
  intersect2D(A, B - A, P, C - A, pct1);
  intersect2D(A, C - A, P, B - A, pct2);
  return {pct1, pct2};  // lines 12-13: (a - P_ab)/(a - b) and (a - P_ac)/(a - c), signed
}

glm::dvec2 paperUV(const glm::dvec2& pct, const glm::dvec2& ua, const glm::dvec2& ub,
                   const glm::dvec2& uc) {
  // Line 15: through ua + Pct1 (ub - ua), parallel to edge a'c'.
  // Line 16: through ua + Pct2 (uc - ua), parallel to edge a'b'.  Line 18: their intersection.
  glm::dvec2 p1 = ua + pct.x * (ub - ua), p2 = ua + pct.y * (uc - ua);
  double s;
  if (intersect2D(p1, uc - ua, p2, ub - ua, s)) return p1 + s * (uc - ua);
  // Degenerate UV triangle: the parallels coincide; the affine combination is the limit.
  return ua + pct.x * (ub - ua) + pct.y * (uc - ua);
}

void transferPaper(const SourceSurface& s, const std::vector<glm::dvec3>& points, bool linearScan,
                   int threads, std::vector<glm::dvec2>& uvs, std::vector<Match>& matches) {
  uvs.assign(points.size(), glm::dvec2(0.0));
  matches.assign(points.size(), Match{});
  // Weld by exact position so the 1-ring crosses UV seams as in the paper's mesh M.
  PointCloud cloud;
  std::vector<uint32_t> weld(s.positions.size());
  {
    std::map<std::tuple<float, float, float>, uint32_t> ids;
    for (size_t v = 0; v < s.positions.size(); ++v) {
      auto key = std::make_tuple(s.positions[v].x, s.positions[v].y, s.positions[v].z);
      auto it = ids.emplace(key, uint32_t(cloud.pts.size()));
      if (it.second) cloud.pts.push_back(glm::dvec3(s.positions[v]));
      weld[v] = it.first->second;
    }
  }
  // Faces around each welded vertex (its 1-ring), in triangle order.
  const size_t triCount = s.indices.size() / 3;
  std::vector<uint32_t> ringStart(cloud.pts.size() + 1, 0), ring;
  for (size_t t = 0; t < triCount; ++t)
    for (int k = 0; k < 3; ++k) ringStart[weld[s.indices[3 * t + k]] + 1]++;
  for (size_t v = 0; v < cloud.pts.size(); ++v) ringStart[v + 1] += ringStart[v];
  ring.resize(ringStart.back());
  {
    std::vector<uint32_t> fill(ringStart.begin(), ringStart.end() - 1);
    for (size_t t = 0; t < triCount; ++t)
      for (int k = 0; k < 3; ++k) ring[fill[weld[s.indices[3 * t + k]]]++] = uint32_t(t);
  }
  if (cloud.pts.empty()) return;

  std::unique_ptr<KdTree> tree;
  if (!linearScan) {
    tree.reset(new KdTree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10)));
    tree->buildIndex();
  }
  parallelFor(points.size(), threads, [&](size_t i) {
    const glm::dvec3& p = points[i];
    // Line 2, FindNeighbours: the nearest original vertex.
    uint32_t nearest = 0;
    if (tree) {
      double q[3] = {p.x, p.y, p.z}, d2;
      tree->knnSearch(q, 1, &nearest, &d2);
    } else {
      double best = std::numeric_limits<double>::infinity();
      for (uint32_t v = 0; v < cloud.pts.size(); ++v) {
        glm::dvec3 d = cloud.pts[v] - p;
        double d2 = glm::dot(d, d);
        if (d2 < best) { best = d2; nearest = v; }
      }
    }
    // Lines 3-4, GetFaces + GetClosestFace.
    uint32_t face = UINT32_MAX;
    double bestD2 = std::numeric_limits<double>::infinity();
    for (uint32_t r = ringStart[nearest]; r < ringStart[nearest + 1]; ++r) {
      uint32_t t = ring[r];
      const uint32_t* tri = &s.indices[3 * size_t(t)];
      TrianglePoint cp = closestPointOnTriangle(p, glm::dvec3(s.positions[tri[0]]),
                                                glm::dvec3(s.positions[tri[1]]),
                                                glm::dvec3(s.positions[tri[2]]));
      if (cp.distanceSquared < bestD2) { bestD2 = cp.distanceSquared; face = t; }
    }
    if (face == UINT32_MAX) return;
    // Lines 6-18.
    const uint32_t* tri = &s.indices[3 * size_t(face)];
    glm::dvec2 pct = paperPercentages(p, glm::dvec3(s.positions[tri[0]]), glm::dvec3(s.positions[tri[1]]),
                                      glm::dvec3(s.positions[tri[2]]));
    uvs[i] = paperUV(pct, glm::dvec2(s.uvs[tri[0]]), glm::dvec2(s.uvs[tri[1]]), glm::dvec2(s.uvs[tri[2]]));
    matches[i].triangle = face;
    matches[i].barycentric = {1 - pct.x - pct.y, pct.x, pct.y};
    matches[i].distance = std::sqrt(bestD2);
  });
}

}  // namespace detail
}  // namespace uvp
