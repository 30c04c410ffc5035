// Invariants of the procedural test surfaces in test_surfaces.h.
#include "test_surfaces.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <set>
#include <utility>

using namespace uvp::testsurf;

namespace {

bool indicesValid(size_t vertexCount, const std::vector<uint32_t> &idx) {
  if (idx.empty() || idx.size() % 3 != 0) return false;
  for (uint32_t i : idx)
    if (i >= vertexCount) return false;
  return true;
}

glm::dvec3 faceNormal(const std::vector<glm::vec3> &p, const std::vector<uint32_t> &idx, size_t t) {
  const glm::dvec3 a(p[idx[3 * t]]), b(p[idx[3 * t + 1]]), c(p[idx[3 * t + 2]]);
  return glm::cross(b - a, c - a);
}

double minTriangleArea(const std::vector<glm::vec3> &p, const std::vector<uint32_t> &idx) {
  double m = 1e300;
  for (size_t t = 0; t < idx.size() / 3; ++t) m = std::min(m, 0.5 * glm::length(faceNormal(p, idx, t)));
  return m;
}

double signedUvArea(const Surface &s, size_t t) {
  const glm::dvec2 a(s.uvs[s.indices[3 * t]]), b(s.uvs[s.indices[3 * t + 1]]), c(s.uvs[s.indices[3 * t + 2]]);
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

// Connected components through shared vertex indices (= UV charts for an
// original, since seams are split). Returns the component of each vertex.
std::vector<int> components(size_t vertexCount, const std::vector<uint32_t> &idx, int &count) {
  std::vector<uint32_t> parent(vertexCount);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (size_t t = 0; t < idx.size() / 3; ++t)
    for (int k = 1; k < 3; ++k) parent[find(idx[3 * t + k])] = find(idx[3 * t]);
  std::map<uint32_t, int> label;
  std::vector<int> comp(vertexCount);
  for (size_t v = 0; v < vertexCount; ++v) {
    const uint32_t r = find(uint32_t(v));
    auto it = label.emplace(r, int(label.size())).first;
    comp[v] = it->second;
  }
  count = int(label.size());
  return comp;
}

struct Box {
  glm::vec2 lo{1e30f}, hi{-1e30f};
};
std::vector<Box> chartBoxes(const Surface &s, int &count) {
  const std::vector<int> comp = components(s.positions.size(), s.indices, count);
  std::vector<Box> boxes(static_cast<size_t>(count));
  for (size_t v = 0; v < s.uvs.size(); ++v) {
    boxes[size_t(comp[v])].lo = glm::min(boxes[size_t(comp[v])].lo, s.uvs[v]);
    boxes[size_t(comp[v])].hi = glm::max(boxes[size_t(comp[v])].hi, s.uvs[v]);
  }
  return boxes;
}
bool boxesDisjoint(const std::vector<Box> &b) {
  for (size_t i = 0; i < b.size(); ++i)
    for (size_t j = i + 1; j < b.size(); ++j)
      if (b[i].lo.x < b[j].hi.x && b[j].lo.x < b[i].hi.x && b[i].lo.y < b[j].hi.y && b[j].lo.y < b[i].hi.y)
        return false;
  return true;
}

// Smallest distance between two distinct vertices (O(n log n) sweep on x).
double minVertexSpacing(std::vector<glm::vec3> p) {
  std::sort(p.begin(), p.end(), [](const glm::vec3 &a, const glm::vec3 &b) { return a.x < b.x; });
  double best = 1e300;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size() && double(p[j].x - p[i].x) < best; ++j)
      best = std::min(best, double(glm::length(p[j] - p[i])));
  return best;
}

// Undirected edge -> number of uses; also checks that no directed edge repeats
// (consistent orientation).
struct EdgeStats {
  size_t boundary = 0, interior = 0, nonManifold = 0, orientationClashes = 0;
};
EdgeStats edgeStats(const std::vector<uint32_t> &idx) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (size_t t = 0; t < idx.size() / 3; ++t)
    for (int k = 0; k < 3; ++k) ++directed[{idx[3 * t + k], idx[3 * t + (k + 1) % 3]}];
  EdgeStats s;
  std::set<std::pair<uint32_t, uint32_t>> seen;
  for (const auto &e : directed) {
    if (e.second > 1) ++s.orientationClashes;
    const auto key = std::minmax(e.first.first, e.first.second);
    if (!seen.insert(key).second) continue;
    const auto rev = directed.find({e.first.second, e.first.first});
    const int uses = e.second + (rev == directed.end() ? 0 : rev->second);
    if (uses == 1) ++s.boundary;
    else if (uses == 2) ++s.interior;
    else ++s.nonManifold;
  }
  return s;
}

}  // namespace

TEST_CASE("testsurf: parametric patch") {
  const Surface s = parametricPatch(16);
  CHECK(s.positions.size() == 17u * 17u);
  CHECK(s.uvs.size() == s.positions.size());
  CHECK(s.triangleCount() == 2u * 16u * 16u);
  CHECK(indicesValid(s.positions.size(), s.indices));
  CHECK(minTriangleArea(s.positions, s.indices) > 1e-5);
  int charts = 0;
  components(s.positions.size(), s.indices, charts);
  CHECK(charts == 1);
  double uvErr = 0.0, zErr = 0.0;
  for (size_t v = 0; v < s.positions.size(); ++v) {
    const glm::vec3 &p = s.positions[v];
    uvErr = std::max(uvErr, double(glm::length(s.uvs[v] - glm::vec2(p.x, p.y))));
    uvErr = std::max(uvErr, double(glm::length(patchUV(p) - s.uvs[v])));
    zErr = std::max(zErr, std::fabs(double(p.z) - patchHeight(p.x, p.y)));
  }
  CHECK(uvErr == 0.0);
  CHECK(zErr < 1e-6);
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    REQUIRE(faceNormal(s.positions, s.indices, t).z > 0.0);
    REQUIRE(signedUvArea(s, t) > 0.0);
  }

  const Target r = patchRemesh(11);
  CHECK(r.triangleCount() == 2u * 11u * 11u);
  CHECK(indicesValid(r.positions.size(), r.indices));
  CHECK(minTriangleArea(r.positions, r.indices) > 1e-5);
  CHECK(minVertexSpacing(r.positions) > 1e-3);  // welded
  double onSurface = 0.0;
  for (const glm::vec3 &p : r.positions) onSurface = std::max(onSurface, std::fabs(double(p.z) - patchHeight(p.x, p.y)));
  CHECK(onSurface < 1e-6);
  for (size_t t = 0; t < r.triangleCount(); ++t) REQUIRE(faceNormal(r.positions, r.indices, t).z > 0.0);
  CHECK(edgeStats(r.indices).orientationClashes == 0);
  CHECK(edgeStats(r.indices).boundary == 4u * 11u);
}

TEST_CASE("testsurf: cube") {
  const int n = 4;
  const Surface s = cube(n);
  CHECK(s.triangleCount() == 6u * 2u * n * n);
  CHECK(s.positions.size() == 6u * (n + 1) * (n + 1));
  CHECK(indicesValid(s.positions.size(), s.indices));
  CHECK(minTriangleArea(s.positions, s.indices) > 1e-3);
  int charts = 0;
  const std::vector<Box> boxes = chartBoxes(s, charts);
  CHECK(charts == 6);
  CHECK(boxesDisjoint(boxes));
  for (const Box &b : boxes) {
    CHECK(b.lo.x >= 0.0f);
    CHECK(b.lo.y >= 0.0f);
    CHECK(b.hi.x <= 1.0f);
    CHECK(b.hi.y <= 1.0f);
    CHECK(b.hi.x - b.lo.x == doctest::Approx(b.hi.y - b.lo.y));  // square cells: isometric up to scale
  }
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const glm::dvec3 c = (glm::dvec3(s.positions[s.indices[3 * t]]) + glm::dvec3(s.positions[s.indices[3 * t + 1]]) +
                          glm::dvec3(s.positions[s.indices[3 * t + 2]])) / 3.0;
    REQUIRE(glm::dot(faceNormal(s.positions, s.indices, t), c) > 0.0);  // outward
    REQUIRE(signedUvArea(s, t) > 0.0);
  }
  // Analytic UV agrees away from the edges; on the edges, the positions are seams.
  double uvErr = 0.0;
  std::map<std::tuple<float, float, float>, std::set<std::pair<float, float>>> uvsAt;
  for (size_t v = 0; v < s.positions.size(); ++v) {
    const glm::vec3 &p = s.positions[v];
    const int atHalf = (std::fabs(p.x) == 0.5f) + (std::fabs(p.y) == 0.5f) + (std::fabs(p.z) == 0.5f);
    if (atHalf == 1) uvErr = std::max(uvErr, double(glm::length(cubeUV(p) - s.uvs[v])));
    uvsAt[{p.x, p.y, p.z}].insert({s.uvs[v].x, s.uvs[v].y});
  }
  CHECK(uvErr < 1e-6);
  size_t seamPositions = 0;
  for (const auto &e : uvsAt) seamPositions += e.second.size() > 1;
  CHECK(seamPositions == 12u * (n - 1) + 8u);  // edge interiors + corners
  CHECK(uvsAt.size() == 6u * n * n + 2u);

  const int m = 5;
  const Target r = cubeRemesh(m);
  CHECK(r.positions.size() == 6u * m * m + 2u);  // closed, welded: V - E + F = 2
  CHECK(r.triangleCount() == 12u * m * m);
  CHECK(indicesValid(r.positions.size(), r.indices));
  CHECK(minVertexSpacing(r.positions) > 0.1);
  const EdgeStats es = edgeStats(r.indices);
  CHECK(es.boundary == 0);
  CHECK(es.nonManifold == 0);
  CHECK(es.orientationClashes == 0);
  double onSurface = 0.0;
  for (const glm::vec3 &p : r.positions)
    onSurface = std::max(onSurface, std::fabs(std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) - 0.5));
  CHECK(onSurface < 1e-6);
  for (size_t t = 0; t < r.triangleCount(); ++t) {
    const glm::dvec3 c = (glm::dvec3(r.positions[r.indices[3 * t]]) + glm::dvec3(r.positions[r.indices[3 * t + 1]]) +
                          glm::dvec3(r.positions[r.indices[3 * t + 2]])) / 3.0;
    REQUIRE(glm::dot(faceNormal(r.positions, r.indices, t), c) > 0.0);
  }
}

TEST_CASE("testsurf: cylinder") {
  const int na = 24, nh = 6;
  const Surface s = cylinder(na, nh);
  CHECK(s.positions.size() == size_t(na + 1) * (nh + 1));
  CHECK(s.triangleCount() == 2u * na * nh);
  CHECK(indicesValid(s.positions.size(), s.indices));
  CHECK(minTriangleArea(s.positions, s.indices) > 1e-4);
  int charts = 0;
  components(s.positions.size(), s.indices, charts);
  CHECK(charts == 1);
  // The cut: u = 0 and u = 1 vertices share bit-identical positions.
  size_t cutPairs = 0;
  for (size_t a = 0; a < s.positions.size(); ++a)
    for (size_t b = a + 1; b < s.positions.size(); ++b)
      if (s.positions[a] == s.positions[b]) {
        ++cutPairs;
        CHECK(std::fabs(s.uvs[a].x - s.uvs[b].x) == 1.0f);
        CHECK(s.uvs[a].y == s.uvs[b].y);
      }
  CHECK(cutPairs == size_t(nh + 1));
  double radiusErr = 0.0, uvErr = 0.0;
  for (size_t v = 0; v < s.positions.size(); ++v) {
    const glm::vec3 &p = s.positions[v];
    radiusErr = std::max(radiusErr, std::fabs(std::hypot(double(p.x), double(p.y)) - kCylinderRadius));
    if (s.uvs[v].x < 1.0f) uvErr = std::max(uvErr, double(glm::length(cylinderUV(p) - s.uvs[v])));
  }
  CHECK(radiusErr < 1e-6);
  CHECK(uvErr < 1e-6);
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const glm::vec3 &p = s.positions[s.indices[3 * t]];
    REQUIRE(glm::dot(faceNormal(s.positions, s.indices, t), glm::dvec3(p.x, p.y, 0.0)) > 0.0);  // outward
    REQUIRE(signedUvArea(s, t) > 0.0);
  }

  const int ra = 17, rh = 5;
  const Target r = cylinderRemesh(ra, rh);
  CHECK(r.positions.size() == size_t(ra) * (rh + 1));  // welded: no cut
  CHECK(r.triangleCount() == 2u * ra * rh);
  CHECK(indicesValid(r.positions.size(), r.indices));
  CHECK(minVertexSpacing(r.positions) > 1e-3);
  CHECK(minTriangleArea(r.positions, r.indices) > 1e-4);
  const EdgeStats es = edgeStats(r.indices);
  CHECK(es.boundary == 2u * ra);
  CHECK(es.nonManifold == 0);
  CHECK(es.orientationClashes == 0);
  double onSurface = 0.0;
  for (const glm::vec3 &p : r.positions)
    onSurface = std::max(onSurface, std::fabs(std::hypot(double(p.x), double(p.y)) - kCylinderRadius));
  CHECK(onSurface < 1e-6);
  for (size_t t = 0; t < r.triangleCount(); ++t) {
    const glm::vec3 &p = r.positions[r.indices[3 * t]];
    REQUIRE(glm::dot(faceNormal(r.positions, r.indices, t), glm::dvec3(p.x, p.y, 0.0)) > 0.0);
  }
}

TEST_CASE("testsurf: thin shell") {
  const double gap = 0.005;
  const int n = 8;
  const Surface s = thinShell(n, gap);
  CHECK(s.triangleCount() == 2u * 2u * n * n);
  CHECK(indicesValid(s.positions.size(), s.indices));
  int charts = 0;
  const std::vector<Box> boxes = chartBoxes(s, charts);
  CHECK(charts == 2);
  CHECK(boxesDisjoint(boxes));
  double uvErr = 0.0;
  for (size_t v = 0; v < s.positions.size(); ++v) {
    const glm::vec3 &p = s.positions[v];
    CHECK(std::fabs(std::fabs(double(p.z)) - 0.5 * gap) < 1e-9);
    const bool a = p.z > 0.0f;
    CHECK((a ? s.uvs[v].x <= 0.5f : s.uvs[v].x >= 0.5f));
    CHECK(s.uvs[v].y >= 0.0f);
    CHECK(s.uvs[v].y <= 1.0f);
    uvErr = std::max(uvErr, double(glm::length(thinShellUV(p) - s.uvs[v])));
  }
  CHECK(uvErr < 1e-7);
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    const float z = s.positions[s.indices[3 * t]].z;
    const double nz = faceNormal(s.positions, s.indices, t).z;
    REQUIRE((z > 0.0f ? nz > 0.0 : nz < 0.0));  // A faces +z, B faces -z
    REQUIRE(signedUvArea(s, t) > 0.0);
  }

  const Target r = thinShellRemesh(7, gap);
  CHECK(r.triangleCount() == 2u * 2u * 7u * 7u);
  CHECK(indicesValid(r.positions.size(), r.indices));
  CHECK(minVertexSpacing(r.positions) > 0.9 * gap);  // welded; the closest pairs face each other across the gap
  int parts = 0;
  components(r.positions.size(), r.indices, parts);
  CHECK(parts == 2);
  for (size_t t = 0; t < r.triangleCount(); ++t) {
    const float z = r.positions[r.indices[3 * t]].z;
    REQUIRE(std::fabs(std::fabs(double(z)) - 0.5 * gap) < 1e-9);
    const double nz = faceNormal(r.positions, r.indices, t).z;
    REQUIRE((z > 0.0f ? nz > 0.0 : nz < 0.0));
  }
}

TEST_CASE("testsurf: fold") {
  const int n = 60;
  const Surface s = fold(n);
  CHECK(indicesValid(s.positions.size(), s.indices));
  CHECK(minTriangleArea(s.positions, s.indices) > 1e-5);
  int charts = 0;
  components(s.positions.size(), s.indices, charts);
  CHECK(charts == 1);
  // Two halves approach each other: min gap 1% of the ~1.1 size, at the open ends.
  double gap = 1e300;
  for (size_t a = 0; a < s.positions.size(); ++a)
    for (size_t b = 0; b < s.positions.size(); ++b)
      if (s.uvs[a].x < 0.4f && s.uvs[b].x > 0.6f)
        gap = std::min(gap, double(glm::length(s.positions[a] - s.positions[b])));
  CHECK(gap == doctest::Approx(foldMinGap()).epsilon(1e-5));
  CHECK(foldMinGap() == doctest::Approx(0.01));
  // UV continuity and (scaled) isometry along the sheet: UV edge * length ~ 3D edge.
  double worst = 0.0;
  for (size_t t = 0; t < s.triangleCount(); ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = s.indices[3 * t + k], j = s.indices[3 * t + (k + 1) % 3];
      const double d3 = glm::length(glm::dvec3(s.positions[i]) - glm::dvec3(s.positions[j]));
      const double d2 = glm::length(glm::dvec2(s.uvs[i]) - glm::dvec2(s.uvs[j])) * foldLength();
      worst = std::max(worst, std::fabs(d2 - d3) / d3);
    }
  CHECK(worst < 0.01);
  double uvErr = 0.0;
  for (size_t v = 0; v < s.positions.size(); ++v)
    uvErr = std::max(uvErr, double(glm::length(foldUV(s.positions[v]) - s.uvs[v])));
  CHECK(uvErr < 1e-5);
  for (size_t t = 0; t < s.triangleCount(); ++t) {
    REQUIRE(signedUvArea(s, t) > 0.0);
    const glm::vec3 &p = s.positions[s.indices[3 * t]];
    const glm::dvec3 nrm = faceNormal(s.positions, s.indices, t);
    if (p.x > 0.2f) REQUIRE((p.z > 0.0f ? nrm.z > 0.0 : nrm.z < 0.0));  // legs face out of the hairpin
    if (p.x < -0.09f) REQUIRE(nrm.x < 0.0);                            // so does the bend
  }

  const Target r = foldRemesh(47);
  CHECK(indicesValid(r.positions.size(), r.indices));
  CHECK(minTriangleArea(r.positions, r.indices) > 1e-5);
  CHECK(minVertexSpacing(r.positions) > 0.9 * foldMinGap());  // welded
  CHECK(edgeStats(r.indices).orientationClashes == 0);
  CHECK(r.positions.size() != s.positions.size());
  double onSurface = 0.0;
  for (const glm::vec3 &p : r.positions) {
    const glm::vec2 uv = foldUV(p);
    onSurface = std::max(onSurface, double(glm::length(foldPoint(uv.x, uv.y) - p)));
  }
  CHECK(onSurface < 1e-5);
  for (size_t t = 0; t < r.triangleCount(); ++t) {
    const glm::vec3 &p = r.positions[r.indices[3 * t]];
    const glm::dvec3 nrm = faceNormal(r.positions, r.indices, t);
    if (p.x > 0.2f) REQUIRE((p.z > 0.0f ? nrm.z > 0.0 : nrm.z < 0.0));
  }
}

TEST_CASE("testsurf: analytic UV functions invert the point functions") {
  double err = 0.0;
  for (int i = 1; i < 10; ++i)
    for (int j = 1; j < 10; ++j) {
      const double a = i / 10.0 + 0.013, b = j / 10.0 - 0.007;
      err = std::max(err, double(glm::length(patchUV(patchPoint(a, b)) - glm::vec2(float(a), float(b)))));
      err = std::max(err, double(glm::length(cylinderUV(cylinderPoint(a, b)) - glm::vec2(float(a), float(b)))));
      for (int f = 0; f < 6; ++f)
        err = std::max(err, double(glm::length(cubeUV(cubePoint(f, a, b)) - cubeFaceUV(f, a, b))));
      for (int sheet = 0; sheet < 2; ++sheet)
        err = std::max(err, double(glm::length(thinShellUV(thinShellPoint(sheet, a, b, 0.005)) -
                                               thinShellSheetUV(sheet, a, b))));
      const double v = b * kFoldWidth / foldLength();
      err = std::max(err, double(glm::length(foldUV(foldPoint(a, v)) - glm::vec2(float(a), float(v)))));
    }
  CHECK(err < 1e-5);
  // Near the fold's open end the two legs are 0.01 apart: a point slightly off
  // the lower leg must still get the lower leg's UV.
  const glm::vec3 p = foldPoint(0.01, 0.1) + glm::vec3(0.0f, 0.0f, 0.001f);
  CHECK(foldUV(p).x < 0.5f);
}
