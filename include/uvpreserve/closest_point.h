// Point-to-triangle closest point with barycentric coordinates (no dependencies).
#pragma once
#include <glm/glm.hpp>

namespace uvp {

// Which feature of the triangle the closest point lies on.
enum class TriangleRegion { Face, EdgeAB, EdgeBC, EdgeCA, VertexA, VertexB, VertexC };

struct TrianglePoint {
  glm::dvec3 point;        // closest point on the triangle
  glm::dvec3 barycentric;  // weights of a, b, c (sum to 1, all >= 0)
  double distanceSquared;  // |p - point|^2
  TriangleRegion region;
};

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
// Degenerate triangles are handled: the result lies on the triangle's segments.
TrianglePoint closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                     const glm::dvec3& c);

// Unclamped barycentric coordinates of p projected onto the plane of (a, b, c).
// Returns (1/3,1/3,1/3) for a degenerate triangle.
glm::dvec3 planeBarycentric(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                            const glm::dvec3& c);

}  // namespace uvp
