// The BVH's closest point against a brute-force scan on random meshes.
#include <doctest/doctest.h>

#include <limits>

#include "uvpreserve/closest_point.h"
#include "uvpreserve/surface_index.h"

using namespace uvp;

namespace {
struct Lcg {
  uint64_t s;
  double next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / double(1ull << 53);
  }
};
}  // namespace

TEST_CASE("surface index finds the same closest triangle as a brute-force scan") {
  Lcg rng{12345};
  for (int mesh = 0; mesh < 5; ++mesh) {
    std::vector<glm::vec3> pos;
    std::vector<uint32_t> idx;
    const int tris = 200 + mesh * 300;
    for (int t = 0; t < tris; ++t) {
      glm::vec3 c(rng.next(), rng.next(), rng.next());
      for (int k = 0; k < 3; ++k) {
        pos.push_back(c + 0.1f * glm::vec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
        idx.push_back(uint32_t(pos.size() - 1));
      }
    }
    SurfaceIndex index(pos, idx);
    for (int q = 0; q < 300; ++q) {
      glm::dvec3 p(rng.next() * 1.4 - 0.2, rng.next() * 1.4 - 0.2, rng.next() * 1.4 - 0.2);
      double best = std::numeric_limits<double>::infinity();
      uint32_t bestTri = 0;
      for (int t = 0; t < tris; ++t) {
        TrianglePoint cp = closestPointOnTriangle(p, glm::dvec3(pos[idx[3 * t]]), glm::dvec3(pos[idx[3 * t + 1]]),
                                                  glm::dvec3(pos[idx[3 * t + 2]]));
        if (cp.distanceSquared < best) { best = cp.distanceSquared; bestTri = uint32_t(t); }
      }
      SurfaceHit hit = index.closest(p);
      REQUIRE(hit.valid());
      CHECK(hit.distanceSquared == doctest::Approx(best).epsilon(1e-12));
      if (hit.triangle != bestTri) CHECK(hit.distanceSquared == doctest::Approx(best).epsilon(1e-12));  // a tie
    }
  }
}

TEST_CASE("surface index: filtered queries and radius visits") {
  std::vector<glm::vec3> pos = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  std::vector<uint32_t> idx = {0, 1, 2, 3, 4, 5};
  SurfaceIndex index(pos, idx);
  SurfaceHit h = index.closest({0.2, 0.2, 0.1});
  CHECK(h.triangle == 0);
  SurfaceHit f = index.closestIf({0.2, 0.2, 0.1}, [](uint32_t t) { return t == 1; });
  CHECK(f.triangle == 1);
  CHECK(f.distanceSquared == doctest::Approx(0.81));
  int visited = 0;
  index.forEachWithin({0.2, 0.2, 0.5}, 0.6, [&](const SurfaceHit&) { ++visited; });
  CHECK(visited == 2);
  visited = 0;
  index.forEachWithin({0.2, 0.2, 0.05}, 0.1, [&](const SurfaceHit&) { ++visited; });
  CHECK(visited == 1);
  SurfaceIndex empty;
  CHECK_FALSE(empty.closest({0, 0, 0}).valid());
}
