// Point-to-triangle closest point (the body is in closest_point_inline.h, shared with the spatial
// index's walks) and plane barycentrics.
#include "uvpreserve/closest_point.h"

#include "closest_point_inline.h"

namespace uvp {

TrianglePoint closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                     const glm::dvec3& c) {
  return detail::closestPointOnTriangleInline(p, a, b, c);
}

glm::dvec3 planeBarycentric(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                            const glm::dvec3& c) {
  // Solve p' = a + v (b - a) + w (c - a) in the least-squares sense (the projection onto the plane).
  const glm::dvec3 e0 = b - a, e1 = c - a, e2 = p - a;
  const double d00 = glm::dot(e0, e0), d01 = glm::dot(e0, e1), d11 = glm::dot(e1, e1);
  const double d20 = glm::dot(e2, e0), d21 = glm::dot(e2, e1);
  const double den = d00 * d11 - d01 * d01;
  if (!(den > 1e-300) || !(den > 1e-14 * d00 * d11)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const double v = (d11 * d20 - d01 * d21) / den;
  const double w = (d00 * d21 - d01 * d20) / den;
  return {1 - v - w, v, w};
}

}  // namespace uvp
