// The BVH's closest point against a brute-force scan on random meshes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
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

// The closest triangle by a scan in ascending order (ties keep the lowest index): what the
// index must answer. triangle UINT32_MAX when there is none.
SurfaceHit scanClosest(const std::vector<glm::vec3>& pos, const std::vector<uint32_t>& idx, const glm::dvec3& p) {
  SurfaceHit best;
  best.distanceSquared = std::numeric_limits<double>::infinity();
  for (size_t t = 0; t < idx.size() / 3; ++t) {
    const TrianglePoint cp = closestPointOnTriangle(p, glm::dvec3(pos[idx[3 * t]]), glm::dvec3(pos[idx[3 * t + 1]]),
                                                    glm::dvec3(pos[idx[3 * t + 2]]));
    if (cp.distanceSquared < best.distanceSquared) best.distanceSquared = cp.distanceSquared, best.triangle = uint32_t(t);
  }
  return best;
}
// Two answers bit for bit the same.
bool same(const SurfaceHit& a, const SurfaceHit& b) {
  return a.triangle == b.triangle && a.distanceSquared == b.distanceSquared && a.barycentric == b.barycentric &&
         a.point == b.point;
}

using Mesh = std::pair<std::vector<glm::vec3>, std::vector<uint32_t>>;

// `triangles` triangles of up to 0.1 across, placed at random in the unit cube: they overlap.
Mesh randomSoup(Lcg& rng, int triangles) {
  Mesh m;
  for (int t = 0; t < triangles; ++t) {
    glm::vec3 c(rng.next(), rng.next(), rng.next());
    for (int k = 0; k < 3; ++k) {
      m.first.push_back(c + 0.1f * glm::vec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
      m.second.push_back(uint32_t(m.first.size() - 1));
    }
  }
  return m;
}

// A height field of n x n square cells, two triangles each: vertex (i, j) at origin +
// (cell i, cell j, height(i, j)), row after row.
template <class Height>
Mesh heightGrid(int n, const glm::dvec3& origin, double cell, Height height) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.first.push_back(glm::vec3(origin + glm::dvec3(cell * i, cell * j, height(i, j))));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      m.second.insert(m.second.end(), {a, b, d, a, d, c});
    }
  return m;
}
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
      const SurfaceHit scan = scanClosest(pos, idx, p);
      const double best = scan.distanceSquared;
      const uint32_t bestTri = scan.triangle;
      SurfaceHit hit = index.closest(p);
      REQUIRE(hit.valid());
      CHECK(hit.distanceSquared == doctest::Approx(best).epsilon(1e-12));
      if (hit.triangle != bestTri) CHECK(hit.distanceSquared == doctest::Approx(best).epsilon(1e-12));  // a tie
    }
  }
}

TEST_CASE("surface index: every small size, the root a leaf of one or two triangles included, answers as a scan") {
  // Leaves hold one or two triangles and inner nodes their children's boxes; each tree from 1
  // to 40 triangles must give the scan's nearest distance and visit exactly the triangles
  // within a radius.
  Lcg rng{777};
  for (int tris = 1; tris <= 40; ++tris) {
    CAPTURE(tris);
    std::vector<glm::vec3> pos;
    std::vector<uint32_t> idx;
    for (int t = 0; t < tris; ++t) {
      const glm::vec3 c(rng.next(), rng.next(), rng.next());
      for (int k = 0; k < 3; ++k) {
        pos.push_back(c + 0.2f * glm::vec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
        idx.push_back(uint32_t(pos.size() - 1));
      }
    }
    const SurfaceIndex index(pos, idx);
    CHECK(index.triangleCount() == size_t(tris));
    for (int q = 0; q < 40; ++q) {
      const glm::dvec3 p(rng.next() * 1.4 - 0.2, rng.next() * 1.4 - 0.2, rng.next() * 1.4 - 0.2);
      const double radius = 0.1 + 0.4 * rng.next();
      double best = std::numeric_limits<double>::infinity();
      std::vector<uint32_t> within;
      for (int t = 0; t < tris; ++t) {
        const TrianglePoint cp = closestPointOnTriangle(p, glm::dvec3(pos[idx[3 * t]]), glm::dvec3(pos[idx[3 * t + 1]]),
                                                        glm::dvec3(pos[idx[3 * t + 2]]));
        best = std::min(best, cp.distanceSquared);
        if (cp.distanceSquared <= radius * radius) within.push_back(uint32_t(t));
      }
      const SurfaceHit hit = index.closest(p);
      REQUIRE(hit.valid());
      CHECK(hit.distanceSquared == best);
      std::vector<uint32_t> visited;
      index.forEachWithin(p, radius, [&](const SurfaceHit& h) { visited.push_back(h.triangle); });
      std::sort(visited.begin(), visited.end());
      CHECK(visited == within);
      const SurfaceHit near = index.closestWithin(p, radius);
      CHECK(near.valid() == !within.empty());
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

TEST_CASE("surface index: built on several threads it answers exactly as built on one") {
  // Big enough that the builder splits the tree between threads (>= 4096 triangles under a split).
  Lcg rng{777};
  std::vector<glm::vec3> pos;
  std::vector<uint32_t> idx;
  const int tris = 20000;
  for (int t = 0; t < tris; ++t) {
    glm::vec3 c(rng.next(), rng.next(), rng.next() * 0.2);
    for (int k = 0; k < 3; ++k) {
      pos.push_back(c + 0.02f * glm::vec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
      idx.push_back(uint32_t(pos.size() - 1));
    }
  }
  const SurfaceIndex one(pos, idx, 1), two(pos, idx, 2), four(pos, idx, 4);
  REQUIRE(one.triangleCount() == size_t(tris));
  CHECK(two.triangleCount() == one.triangleCount());
  CHECK(two.boundsMin() == one.boundsMin());
  CHECK(two.boundsMax() == one.boundsMax());
  for (uint32_t t = 0; t < uint32_t(tris); t += 97)
    for (int k = 0; k < 3; ++k) {
      CHECK(one.corner(t, k) == glm::dvec3(pos[idx[3 * t + k]]));  // corners are stored exactly
      CHECK(two.corner(t, k) == one.corner(t, k));
    }
  int compared = 0;
  for (int q = 0; q < 2000; ++q) {
    glm::dvec3 p(rng.next() * 1.2 - 0.1, rng.next() * 1.2 - 0.1, rng.next() * 0.4 - 0.1);
    const SurfaceHit a = one.closest(p), b = two.closest(p), c = four.closest(p);
    REQUIRE(a.valid());
    CHECK(b.triangle == a.triangle);
    CHECK(c.triangle == a.triangle);
    CHECK(b.distanceSquared == a.distanceSquared);
    CHECK(b.barycentric == a.barycentric);
    CHECK(c.point == a.point);
    // And against the brute force for a sample of them.
    if (q % 50 == 0) {
      double best = std::numeric_limits<double>::infinity();
      for (int t = 0; t < tris; ++t)
        best = std::min(best, closestPointOnTriangle(p, glm::dvec3(pos[idx[3 * t]]), glm::dvec3(pos[idx[3 * t + 1]]),
                                                     glm::dvec3(pos[idx[3 * t + 2]])).distanceSquared);
      CHECK(a.distanceSquared == best);
      ++compared;
    }
  }
  CHECK(compared == 40);
}

TEST_CASE("surface index: bit for bit the brute-force answer, ties on shared edges included, far from the origin") {
  // A height-field grid of 0.01 cells placed 10^3 - 10^4 units from the origin (CAD scenes in
  // millimetres): its edges are shared, so points on them tie between faces up to rounding, and
  // float rounding of the query point is a thousand times the cell's rounding noise.
  for (const glm::dvec3 offset : {glm::dvec3(0.0), glm::dvec3(1000.0, -2000.0, 500.0), glm::dvec3(-8000.0, 3000.0, 9000.0)}) {
    std::vector<glm::vec3> pos;
    std::vector<uint32_t> idx;
    const int n = 40;
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        pos.push_back(glm::vec3(offset + glm::dvec3(0.01 * i, 0.01 * j, 0.002 * std::sin(0.7 * i) * std::cos(0.5 * j))));
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
        idx.insert(idx.end(), {a, b, d, a, d, c});
      }
    // A second sheet one float step above the first, facing the other way (a double-sided
    // surface stored twice): the two compete within rounding everywhere.
    const uint32_t sheet = uint32_t(pos.size());
    for (uint32_t v = 0; v < sheet; ++v) {
      glm::vec3 q = pos[v];
      q.z = std::nextafter(q.z, std::numeric_limits<float>::infinity());
      pos.push_back(q);
    }
    for (size_t k = 0, m = idx.size(); k < m; k += 3) idx.insert(idx.end(), {sheet + idx[k], sheet + idx[k + 2], sheet + idx[k + 1]});
    SurfaceIndex index(pos, idx);
    Lcg rng{99};
    size_t onEdges = 0;
    for (int q = 0; q < 400; ++q) {
      // Points on vertices, on edges (shared by two faces) and just off the surface.
      const int i = int(rng.next() * n), j = int(rng.next() * n);
      const glm::dvec3 a(pos[size_t(j * (n + 1) + i)]), b(pos[size_t(j * (n + 1) + i + 1)]),
          d(pos[size_t((j + 1) * (n + 1) + i + 1)]);
      glm::dvec3 p;
      switch (q % 4) {
        case 0: p = a; break;
        case 1: p = a + (d - a) * rng.next(); break;  // the diagonal: shared by two faces
        case 2: p = a + (b - a) * rng.next(); break;
        default: p = a + (d - a) * rng.next() + glm::dvec3(0, 0, 1e-4 * (rng.next() - 0.5)); break;
      }
      // Between and around the two sheets, by fractions of a float step.
      if (q % 8 >= 4) p.z += (rng.next() - 0.3) * 3 * (double(std::nextafter(float(p.z), 1e30f)) - double(float(p.z)));
      onEdges += q % 4 != 3;
      const SurfaceHit brute = scanClosest(pos, idx, p);
      const SurfaceHit hit = index.closest(p);
      CHECK(hit.triangle == brute.triangle);
      CHECK(hit.distanceSquared == brute.distanceSquared);
      const SurfaceHit within = index.closestWithin(p, 0.05);
      CHECK(within.triangle == brute.triangle);
    }
    CHECK(onEdges == 300);
  }
}

TEST_CASE("surface index: a batch of points gets, bit for bit, the answers of one query at a time") {
  // Random soups (overlapping triangles) and a tie-heavy grid far from the origin; batches of 0
  // to 20 points (more than one walk's worth), clustered as a triangle's sample points are, or
  // spread; radii that keep everything, some, nothing, or are negative.
  Lcg rng{2024};
  std::vector<Mesh> meshes;
  for (int m = 0; m < 3; ++m) meshes.push_back(randomSoup(rng, 150 + 400 * m));
  meshes.push_back(heightGrid(30, glm::dvec3(1000.0, -2000.0, 0.0), 0.01, [](int i, int) { return 0.002 * std::sin(0.7 * i); }));
  size_t compared = 0, found = 0, missed = 0;
  for (const auto& [pos, idx] : meshes) {
    const SurfaceIndex index(pos, idx);
    const glm::dvec3 lo = index.boundsMin(), span = index.boundsMax() - index.boundsMin();
    for (int batch = 0; batch < 120; ++batch) {
      const size_t count = size_t(batch % 21);
      const double spread = batch % 3 == 0 ? 0.5 : 0.01;
      const glm::dvec3 centre = lo + span * glm::dvec3(rng.next(), rng.next(), rng.next());
      std::vector<glm::dvec3> points;
      for (size_t k = 0; k < count; ++k)
        points.push_back(centre + spread * glm::length(span) * glm::dvec3(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5));
      if (count > 2) points[1] = points[0];  // a repeated point
      const double radius[] = {std::numeric_limits<double>::infinity(), 0.02 * glm::length(span), 1e-9, -1.0};
      for (double r : radius) {
        std::vector<SurfaceHit> hits(count);
        index.closestWithinBatch(points.data(), count, r, hits.data());
        for (size_t k = 0; k < count; ++k) {
          const SurfaceHit one = index.closestWithin(points[k], r);
          CHECK(same(hits[k], one));
          ++compared;
          (one.valid() ? found : missed) += 1;
        }
      }
    }
  }
  CHECK(compared == 4 * 4 * (120 / 21 * 210 + (0 + 1 + 2 + 3 + 4 + 5 + 6 + 7 + 8 + 9 + 10 + 11 + 12 + 13 + 14)));
  CHECK(found > compared / 4);  // the radii kept some and not others
  CHECK(missed > compared / 4);
}

TEST_CASE("surface index: a walk's runner-up is, up to what it covers, the nearest other triangle's distance") {
  // closestWithinRunnerUp answers as closestWithin, bit for bit, and beside it the least squared
  // distance of a triangle other than the answer: equal to a scan's wherever that is within
  // coveredSquared (which reaches `margin` beyond the answer), above coveredSquared otherwise.
  // Random soups (overlapping triangles) and a grid with shared edges (ties at distance 0, where
  // the runner-up equals the nearest), margins from none to large, radii that keep everything,
  // some, nothing, or are negative.
  Lcg rng{4242};
  std::vector<Mesh> meshes;
  for (int m = 0; m < 2; ++m) meshes.push_back(randomSoup(rng, 200 + 500 * m));
  const int n = 20;
  meshes.push_back(heightGrid(n, glm::dvec3(0.0), 0.05, [](int i, int j) { return 0.01 * std::sin(0.9 * i) * std::cos(0.6 * j); }));
  size_t exact = 0, beyond = 0, ties = 0, compared = 0;
  for (size_t mesh = 0; mesh < meshes.size(); ++mesh) {
    const auto& [pos, idx] = meshes[mesh];
    const SurfaceIndex index(pos, idx);
    const glm::dvec3 lo = index.boundsMin(), span = index.boundsMax() - index.boundsMin();
    for (int q = 0; q < 400; ++q) {
      glm::dvec3 p = lo + span * glm::dvec3(rng.next(), rng.next(), rng.next());
      if (mesh == 2 && q % 2 == 0) {  // on the grid: a vertex, or a point on an edge, a little above
        const int i = int(rng.next() * n), j = int(rng.next() * n);
        const glm::dvec3 a(pos[size_t(j * (n + 1) + i)]), d(pos[size_t((j + 1) * (n + 1) + i + 1)]);
        p = q % 4 == 0 ? a : a + (d - a) * rng.next() + glm::dvec3(0, 0, 1e-4 * rng.next());
      }
      const double margins[] = {0.0, 1e-4, 0.01, 0.2, -0.05};  // (a negative margin counts as none)
      const double radii[] = {std::numeric_limits<double>::infinity(), 0.05, 1e-6, -1.0};
      for (double margin : margins)
        for (double radius : radii) {
          SurfaceIndex::RunnerUp runnerUp;
          const SurfaceHit hit = index.closestWithinRunnerUp(p, radius, margin, runnerUp);
          CHECK(same(hit, index.closestWithin(p, radius)));
          ++compared;
          if (radius < 0) {
            CHECK(runnerUp.coveredSquared < 0);
            continue;
          }
          if (hit.valid()) {
            const double reach = std::sqrt(hit.distanceSquared) + std::max(margin, 0.0);
            CHECK(runnerUp.coveredSquared >= reach * reach);
          }
          // The scan: the least squared distance of every triangle but the answer.
          double other = std::numeric_limits<double>::infinity();
          for (size_t t = 0; t < idx.size() / 3; ++t) {
            if (uint32_t(t) == hit.triangle) continue;
            other = std::min(other, closestPointOnTriangle(p, glm::dvec3(pos[idx[3 * t]]), glm::dvec3(pos[idx[3 * t + 1]]),
                                                           glm::dvec3(pos[idx[3 * t + 2]])).distanceSquared);
          }
          if (other <= runnerUp.coveredSquared) {
            CHECK(runnerUp.distanceSquared == other);
            ++exact;
            ties += hit.valid() && other == hit.distanceSquared;
          } else {
            CHECK(runnerUp.distanceSquared > runnerUp.coveredSquared);
            ++beyond;
          }
        }
    }
  }
  CHECK(compared == meshes.size() * 400 * 20);
  // An empty index: nothing found, no other triangle, and the margin beyond the radius covered.
  const SurfaceIndex none({}, {});
  SurfaceIndex::RunnerUp runnerUp;
  CHECK_FALSE(none.closestWithinRunnerUp(glm::dvec3(0.0), 1.0, 0.5, runnerUp).valid());
  CHECK(runnerUp.distanceSquared == std::numeric_limits<double>::infinity());
  CHECK(runnerUp.coveredSquared == 2.25);
  CHECK(exact > compared / 10);   // both outcomes, often
  CHECK(beyond > compared / 10);
  CHECK(ties > 50);               // points on shared edges and vertices
}

TEST_CASE("surface index: sameTriangles holds for exactly the triangles it was built over") {
  Lcg rng{777};
  std::vector<glm::vec3> pos;
  std::vector<uint32_t> idx;
  for (int i = 0; i < 60; ++i) pos.push_back(glm::vec3(rng.next(), rng.next(), rng.next()));
  for (int t = 0; t < 50; ++t)
    for (int k = 0; k < 3; ++k) idx.push_back(uint32_t(rng.next() * 60) % 60);
  const SurfaceIndex index(pos, idx, 2);
  CHECK(index.sameTriangles(pos, idx));
  // Other vertex arrays holding the same corners (a copy, a renumbering) are the same triangles.
  std::vector<glm::vec3> reversed(pos.rbegin(), pos.rend());
  std::vector<uint32_t> renumbered = idx;
  for (uint32_t& v : renumbered) v = uint32_t(pos.size() - 1 - v);
  CHECK(index.sameTriangles(reversed, renumbered));
  CHECK(SurfaceIndex().sameTriangles({}, {}));
  // Anything else is not.
  auto moved = pos;
  moved[idx[77]].y = std::nextafter(moved[idx[77]].y, 2.0f);
  CHECK_FALSE(index.sameTriangles(moved, idx));
  auto swapped = idx;
  std::swap(swapped[0], swapped[3]);  // triangles 0 and 1 share no index order
  if (pos[swapped[0]] != pos[idx[0]]) CHECK_FALSE(index.sameTriangles(pos, swapped));
  auto rotated = idx;
  std::rotate(rotated.begin(), rotated.begin() + 1, rotated.begin() + 3);  // same triangle, other corner order
  CHECK_FALSE(index.sameTriangles(pos, rotated));
  CHECK_FALSE(index.sameTriangles(pos, std::vector<uint32_t>(idx.begin(), idx.end() - 3)));
  CHECK_FALSE(index.sameTriangles(pos, std::vector<uint32_t>(idx.begin(), idx.end() - 1)));
  auto outOfRange = idx;
  outOfRange[5] = 60;
  CHECK_FALSE(index.sameTriangles(pos, outOfRange));
  // Bit for bit: a zero of the other sign is another corner.
  std::vector<glm::vec3> zeros = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, negative = {{-0.0f, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const SurfaceIndex flat(zeros, {0, 1, 2});
  CHECK(flat.sameTriangles(zeros, {0, 1, 2}));
  CHECK_FALSE(flat.sameTriangles(negative, {0, 1, 2}));
}

TEST_CASE("surface index: a lopsided tree (each split one triangle off) walks within its stack and answers as a scan") {
  // Triangles growing by half again each: the surface area heuristic splits the largest off at
  // every level, down to its depth limit, and a query that accepts nothing walks every node,
  // which fills a walk's stack the most (each level leaves three children waiting).
  std::vector<glm::vec3> pos;
  std::vector<uint32_t> idx;
  const int tris = 180;
  double s = 1.0;
  for (int t = 0; t < tris; ++t, s *= 1.5) {
    for (const glm::dvec3& c : {glm::dvec3(s, 0, 0), glm::dvec3(1.2 * s, 0.1 * s, 0), glm::dvec3(1.1 * s, 0, 0.1 * s)}) {
      pos.push_back(glm::vec3(c));
      idx.push_back(uint32_t(pos.size() - 1));
    }
  }
  for (int threads : {1, 2}) {
    SurfaceIndex index(pos, idx, threads);
    CHECK_FALSE(index.closestIf({1, 1, 1}, [](uint32_t) { return false; }).valid());
    int visited = 0;
    index.forEachWithin({0, 0, 0}, std::numeric_limits<double>::infinity(), [&](const SurfaceHit&) { ++visited; });
    CHECK(visited == tris);
    Lcg rng{4242};
    std::vector<glm::dvec3> points;
    for (int q = 0; q < 64; ++q) {
      const double scale = std::pow(1.5, rng.next() * tris);
      points.push_back(glm::dvec3(rng.next() * 1.3, rng.next() * 0.2 - 0.05, rng.next() * 0.2 - 0.05) * scale);
    }
    std::vector<SurfaceHit> batch(points.size());
    index.closestWithinBatch(points.data(), points.size(), std::numeric_limits<double>::infinity(), batch.data());
    for (size_t q = 0; q < points.size(); ++q) {
      const glm::dvec3& p = points[q];
      const SurfaceHit scan = scanClosest(pos, idx, p);
      const double best = scan.distanceSquared;
      const uint32_t bestTri = scan.triangle;
      const SurfaceHit hit = index.closest(p);
      REQUIRE(hit.valid());
      CHECK(hit.triangle == bestTri);
      CHECK(hit.distanceSquared == best);
      CHECK(batch[q].triangle == bestTri);
      CHECK(batch[q].distanceSquared == best);
      // Every triangle but the nearest: the walk goes on past the first answer's subtree.
      const SurfaceHit other = index.closestIf(p, [&](uint32_t t) { return t != bestTri; });
      CHECK((other.valid() && other.triangle != bestTri && other.distanceSquared >= best));
    }
  }
}

TEST_CASE("surface index: a stray vertex far out, or a query point far out, does not make queries test every triangle") {
  // The work of a query, counted without a clock: a closestIf / closestWithin filter is asked
  // once for every triangle the walk tests.
  std::vector<glm::vec3> pos;
  std::vector<uint32_t> idx;
  const int n = 50;  // 5,000 triangles in a 1 x 1 sheet of 0.02 cells
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) pos.push_back(glm::vec3(0.02f * float(i), 0.02f * float(j), 0.01f * std::sin(0.3f * float(i + j))));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n) + 1, d = c + 1;
      idx.insert(idx.end(), {a, b, d, a, d, c});
    }
  const size_t sheetTriangles = idx.size() / 3;
  auto brute = [&](const glm::dvec3& p) { return scanClosest(pos, idx, p); };
  SUBCASE("one triangle reaching out to 1e30 (a mangled vertex): queries on the sheet stay local") {
    // The stray triangle spans from the sheet's corner out to 1e30: only the boxes on its way grow.
    pos.push_back(glm::vec3(1e30f, 0.0f, 0.0f));
    idx.insert(idx.end(), {0u, 1u, uint32_t(pos.size() - 1)});
    const SurfaceIndex index(pos, idx);
    Lcg rng{7};
    size_t tested = 0, queries = 0;
    for (int q = 0; q < 200; ++q, ++queries) {
      const glm::dvec3 p(0.1 + 0.8 * rng.next(), 0.1 + 0.8 * rng.next(), 0.05 * (rng.next() - 0.5));
      size_t calls = 0;
      const SurfaceHit hit = index.closestIf(p, [&](uint32_t) { ++calls; return true; });
      tested += calls;
      const SurfaceHit expect = brute(p);
      CHECK(hit.triangle == expect.triangle);
      CHECK(hit.distanceSquared == expect.distanceSquared);
    }
    MESSAGE("triangles tested per query: " << double(tested) / double(queries) << " of " << idx.size() / 3);
    // Before the boxes carried their own margins, every query tested all 5,001.
    CHECK(double(tested) / double(queries) < 0.02 * double(sheetTriangles));
  }
  SUBCASE("a point far beyond the search radius tests nothing, whatever its distance") {
    const SurfaceIndex index(pos, idx);
    for (const double far : {1e3, 1e10, 1e19, 1e20, 1e30, 1e37}) {
      CAPTURE(far);
      const glm::dvec3 points[3] = {glm::dvec3(far, 0.5, 0.0), glm::dvec3(0.5, -far, far), glm::dvec3(-far, far, -far)};
      for (const glm::dvec3& p : points) {
        size_t calls = 0;
        const SurfaceHit hit = index.closestWithin(p, 0.05, [&](uint32_t) { ++calls; return true; });
        CHECK(!hit.valid());
        // Before, beyond about 1e19, float box distances overflowed, the root was not rejected, and
        // the walk tested every triangle.
        CHECK(calls == 0);
        SurfaceHit batch[3];
        index.closestWithinBatch(points, 3, 0.05, batch);
        for (const SurfaceHit& h : batch) CHECK(!h.valid());
        size_t visited = 0;
        index.forEachWithin(p, 0.05, [&](const SurfaceHit&) { ++visited; });
        CHECK(visited == 0);
      }
      // And with no radius, still the scan's answer.
      const SurfaceHit hit = index.closest(points[0]);
      CHECK(hit.triangle == brute(points[0]).triangle);
    }
    // In one batch, far points beside near ones: each lane as its own query.
    const glm::dvec3 mixed[6] = {{0.31, 0.52, 0.01}, {1e30, 0.5, 0.0}, {0.77, 0.13, -0.02},
                                 {0.5, -1e20, 1e20}, {0.05, 0.95, 0.03}, {-1e37, 1e37, -1e37}};
    SurfaceHit batch[6];
    index.closestWithinBatch(mixed, 6, 0.05, batch);
    for (int j = 0; j < 6; ++j) {
      CAPTURE(j);
      const SurfaceHit single = index.closestWithin(mixed[j], 0.05);
      CHECK(batch[j].valid() == (j % 2 == 0));
      CHECK(batch[j].triangle == single.triangle);
      CHECK(batch[j].distanceSquared == single.distanceSquared);
      if (j % 2 == 0) CHECK(batch[j].triangle == brute(mixed[j]).triangle);
    }
  }
}
