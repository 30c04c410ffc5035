// closestPointOnTriangle against dense sampling of the triangle, in all seven regions.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "uvpreserve/closest_point.h"

using namespace uvp;

namespace {
double bruteForceDistance2(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  double best = std::numeric_limits<double>::infinity();
  const int n = 400;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      double u = double(i) / n, v = double(j) / n;
      glm::dvec3 q = a + (b - a) * u + (c - a) * v;
      best = std::min(best, glm::dot(p - q, p - q));
    }
  return best;
}
}  // namespace

TEST_CASE("closest point on a triangle matches dense sampling in all seven regions") {
  const glm::dvec3 a(0, 0, 0), b(2, 0, 0), c(0.5, 1.5, 0);
  struct Probe { glm::dvec3 p; TriangleRegion region; };
  const Probe probes[] = {
      {{0.6, 0.4, 0.7}, TriangleRegion::Face},     {{1.0, -0.8, 0.3}, TriangleRegion::EdgeAB},
      {{1.6, 1.0, -0.2}, TriangleRegion::EdgeBC},  {{-0.5, 0.8, 0.5}, TriangleRegion::EdgeCA},
      {{-0.7, -0.6, 0.1}, TriangleRegion::VertexA}, {{2.8, -0.3, 0.4}, TriangleRegion::VertexB},
      {{0.4, 2.5, -0.3}, TriangleRegion::VertexC},
  };
  for (const Probe& pr : probes) {
    TrianglePoint cp = closestPointOnTriangle(pr.p, a, b, c);
    CHECK(cp.region == pr.region);
    double brute = bruteForceDistance2(pr.p, a, b, c);
    CHECK(cp.distanceSquared <= brute + 1e-9);
    CHECK(cp.distanceSquared >= brute - 1e-3);
    CHECK(cp.barycentric.x + cp.barycentric.y + cp.barycentric.z == doctest::Approx(1.0));
    CHECK(cp.barycentric.x >= 0.0);
    CHECK(cp.barycentric.y >= 0.0);
    CHECK(cp.barycentric.z >= 0.0);
    glm::dvec3 q = a * cp.barycentric.x + b * cp.barycentric.y + c * cp.barycentric.z;
    CHECK(glm::length(q - cp.point) < 1e-12);
  }
}

TEST_CASE("closest point inside the face is the orthogonal projection") {
  glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  TrianglePoint cp = closestPointOnTriangle({0.25, 0.25, 3.0}, a, b, c);
  CHECK(cp.region == TriangleRegion::Face);
  CHECK(cp.distanceSquared == doctest::Approx(9.0));
  CHECK(cp.barycentric.y == doctest::Approx(0.25));
  CHECK(cp.barycentric.z == doctest::Approx(0.25));
}

TEST_CASE("degenerate triangles give a point on their segments") {
  glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(2, 0, 0);  // collinear
  TrianglePoint cp = closestPointOnTriangle({1.5, 1.0, 0}, a, b, c);
  CHECK(cp.distanceSquared == doctest::Approx(1.0));
  TrianglePoint same = closestPointOnTriangle({0, 2, 0}, a, a, a);  // a point
  CHECK(same.distanceSquared == doctest::Approx(4.0));
}

TEST_CASE("planeBarycentric is unclamped") {
  glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  glm::dvec3 w = planeBarycentric({2.0, -1.0, 5.0}, a, b, c);
  CHECK(w.x == doctest::Approx(0.0));
  CHECK(w.y == doctest::Approx(2.0));
  CHECK(w.z == doctest::Approx(-1.0));
}
