// closestPointOnTriangle (include/uvpreserve/closest_point.h) as an inline function, for the
// spatial index's walks: there it runs millions of times a transfer (5.5 million in the batched
// walk on the shoe 100k -> 120k), and as a call returning its 72-byte result through memory it
// cost 4% of that transfer's instructions. One body for both, so the two give the same bits.
#pragma once
#include "uvpreserve/closest_point.h"

namespace uvp {
namespace detail {

// Point-to-triangle closest point, after Ericson, "Real-Time Collision Detection" (2005), 5.1.5:
// classify p against the Voronoi regions of the triangle's vertices, edges and face.
inline TrianglePoint closestPointOnTriangleInline(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                                 const glm::dvec3& c) {
  auto make = [&](double wa, double wb, double wc, TriangleRegion r) {
    TrianglePoint t;
    t.barycentric = {wa, wb, wc};
    t.point = a * wa + b * wb + c * wc;
    glm::dvec3 d = p - t.point;
    t.distanceSquared = glm::dot(d, d);
    t.region = r;
    return t;
  };
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return make(1, 0, 0, TriangleRegion::VertexA);

  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return make(0, 1, 0, TriangleRegion::VertexB);

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return make(1 - v, v, 0, TriangleRegion::EdgeAB);
  }

  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return make(0, 0, 1, TriangleRegion::VertexC);

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return make(1 - w, 0, w, TriangleRegion::EdgeCA);
  }

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return make(0, 1 - w, w, TriangleRegion::EdgeBC);
  }

  const double sum = va + vb + vc;
  if (!(sum > 0)) {
    // Degenerate (zero-area) triangle that escaped the tests above: take the best of its edges.
    auto seg = [&](const glm::dvec3& s, const glm::dvec3& e, double& t) {
      glm::dvec3 se = e - s;
      double len2 = glm::dot(se, se);
      t = len2 > 0 ? glm::clamp(glm::dot(p - s, se) / len2, 0.0, 1.0) : 0.0;
      glm::dvec3 d = p - (s + se * t);
      return glm::dot(d, d);
    };
    double tab, tbc, tca;
    double dab = seg(a, b, tab), dbc = seg(b, c, tbc), dca = seg(c, a, tca);
    if (dab <= dbc && dab <= dca) return make(1 - tab, tab, 0, TriangleRegion::EdgeAB);
    if (dbc <= dca) return make(0, 1 - tbc, tbc, TriangleRegion::EdgeBC);
    return make(tca, 0, 1 - tca, TriangleRegion::EdgeCA);
  }
  const double denom = 1.0 / sum;
  const double v = vb * denom, w = vc * denom;
  return make(1 - v - w, v, w, TriangleRegion::Face);
}

}  // namespace detail
}  // namespace uvp
