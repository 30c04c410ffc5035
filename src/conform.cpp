// Conforming: the output of the seam cut and the refinement made watertight where the remesh was.
//
// Both stages split remesh triangles and give the split points to the neighbours across the
// edges they lie on, but not always: a seam that ends inside a triangle, a piece dropped as a
// zero-area sliver, a point computed on each side of an edge with a rounding of its own. What is
// left is a T-junction (a vertex on one side of an edge the other side's triangle does not have)
// or two copies of one point a few float steps apart: a crack in the surface, which a rasterizer
// shows as pixels of the background along the edge, and which tools that need a closed mesh
// (boolean operations, 3D printing, Draco's edgebreaker) see as a hole.
//
// Found in the positions alone (the output splits vertices along UV seams, so the surface's
// connectivity is that of the welded positions): edges with one triangle are open. Open-edge
// ends within a few float steps of each other become one position, and an open edge with another
// open-edge end lying on it (within the same rounding) has its triangle split there. The split
// keeps the triangle's UVs, normals and match distances exactly as they were interpolated, so
// nothing drawn changes but the crack; the new vertex reuses the one already at that point when
// their attributes agree.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

namespace {

struct Bits3 {
  uint32_t b[3];
  bool operator==(const Bits3& o) const { return b[0] == o.b[0] && b[1] == o.b[1] && b[2] == o.b[2]; }
};
struct Bits3Hash {
  size_t operator()(const Bits3& k) const {
    uint64_t h = (uint64_t(k.b[0]) * 0x9E3779B97F4A7C15ull) ^ (uint64_t(k.b[1]) * 0xC2B2AE3D27D4EB4Full) ^
                 (uint64_t(k.b[2]) * 0x165667B19E3779F9ull);
    return size_t(h ^ (h >> 29));
  }
};
Bits3 bitsOf(const glm::vec3& p) {
  Bits3 k;
  std::memcpy(k.b, &p, sizeof k.b);
  return k;
}

struct CellHash {
  size_t operator()(const std::array<int64_t, 3>& c) const {
    return size_t(uint64_t(c[0]) * 73856093ull ^ uint64_t(c[1]) * 19349663ull ^ uint64_t(c[2]) * 83492791ull);
  }
};

// The positions' connectivity: each vertex's welded id (the first vertex at its exact position),
// and each undirected welded edge's triangle count.
struct Welded {
  std::vector<uint32_t> id;           // per vertex
  std::vector<uint32_t> first;        // per welded id: its first vertex
  std::vector<uint32_t> next;         // per vertex: the next at its position, UINT32_MAX after the last
  std::unordered_map<uint64_t, uint32_t> edgeUses;

  static uint64_t edgeKey(uint32_t a, uint32_t b) { return a < b ? (uint64_t(a) << 32) | b : (uint64_t(b) << 32) | a; }

  void build(const TransferResult& r) {
    id.assign(r.positions.size(), 0);
    next.assign(r.positions.size(), UINT32_MAX);
    first.clear();
    std::vector<uint32_t> last;
    std::unordered_map<Bits3, uint32_t, Bits3Hash> at;
    at.reserve(r.positions.size());
    for (uint32_t v = 0; v < r.positions.size(); ++v) {
      auto [it, fresh] = at.emplace(bitsOf(r.positions[v]), uint32_t(first.size()));
      if (fresh) {
        first.push_back(v);
        last.push_back(v);
      } else {
        next[last[it->second]] = v;
        last[it->second] = v;
      }
      id[v] = it->second;
    }
    edgeUses.clear();
    edgeUses.reserve(r.indices.size());
    for (size_t t = 0; t + 2 < r.indices.size(); t += 3)
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = id[r.indices[t + size_t(k)]], b = id[r.indices[t + size_t(k + 1) % 3]];
        if (a != b) ++edgeUses[edgeKey(a, b)];
      }
  }
  bool open(uint32_t a, uint32_t b) const {
    if (a == b) return false;
    auto it = edgeUses.find(edgeKey(a, b));
    return it != edgeUses.end() && it->second == 1;
  }
};

// The welded ids at the ends of open edges, bucketed in a grid for "which lie near here".
struct OpenEnds {
  double cell = 1;
  std::unordered_map<std::array<int64_t, 3>, std::vector<uint32_t>, CellHash> grid;
  // (The cell is at least 32 float steps of the largest coordinate, so p / cell stays within
  // 2^18; the clamp only guards the conversion.)
  std::array<int64_t, 3> cellOf(const glm::dvec3& p) const {
    auto index = [&](double x) { return int64_t(std::clamp(std::floor(x / cell), -1e15, 1e15)); };
    return {index(p.x), index(p.y), index(p.z)};
  }
  // visit(welded id) for every end in the 27 cells around cell c.
  template <typename Visit>
  void forEachAround(const std::array<int64_t, 3>& c, const Visit& visit) const {
    for (int64_t dx = -1; dx <= 1; ++dx)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dz = -1; dz <= 1; ++dz) {
          auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
          if (it == grid.end()) continue;
          for (uint32_t id : it->second) visit(id);
        }
  }
};

}  // namespace

ConformStats closeCracks(TransferResult& r, std::vector<uint32_t>& triangleRegion) {
  ConformStats stats;
  if (r.indices.empty()) return stats;
  double scale = 0;
  for (const glm::vec3& p : r.positions) scale = std::max({scale, double(std::abs(p.x)), double(std::abs(p.y)), double(std::abs(p.z))});
  // A few float steps at the coordinates' magnitude: what two roundings of one point differ by.
  const double snap = 8.0 * double(std::numeric_limits<float>::epsilon()) * std::max(scale, 1e-30);

  Welded w;
  w.build(r);
  auto openEnds = [&](OpenEnds& ends) {
    std::vector<char> isEnd(w.first.size(), 0);
    double length = 0;
    size_t edges = 0;
    for (size_t t = 0; t + 2 < r.indices.size(); t += 3)
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = w.id[r.indices[t + size_t(k)]], b = w.id[r.indices[t + size_t(k + 1) % 3]];
        if (!w.open(a, b)) continue;
        isEnd[a] = isEnd[b] = 1;
        length += glm::distance(glm::dvec3(r.positions[w.first[a]]), glm::dvec3(r.positions[w.first[b]]));
        ++edges;
      }
    ends.grid.clear();
    if (edges == 0) return false;
    ends.cell = std::max(length / double(edges), 4 * snap);
    for (uint32_t i = 0; i < w.first.size(); ++i)
      if (isEnd[i]) ends.grid[ends.cellOf(glm::dvec3(r.positions[w.first[i]]))].push_back(i);
    return true;
  };

  // 1. Open-edge ends a few float steps apart become one position: the lowest welded id's.
  OpenEnds ends;
  if (!openEnds(ends)) return stats;
  {
    std::vector<uint32_t> target(w.first.size());
    for (uint32_t i = 0; i < target.size(); ++i) target[i] = i;
    for (const auto& [cell, members] : ends.grid)
      for (uint32_t i : members) {
        const glm::dvec3 p(r.positions[w.first[i]]);
        ends.forEachAround(cell, [&](uint32_t j) {
          if (j >= i) return;
          const glm::dvec3 d = glm::abs(glm::dvec3(r.positions[w.first[j]]) - p);
          if (std::max({d.x, d.y, d.z}) <= snap) target[i] = std::min(target[i], j);
        });
      }
    // Chains resolve to their lowest member (j < i always, so one pass in id order suffices).
    for (uint32_t i = 0; i < target.size(); ++i) target[i] = target[target[i]];
    bool moved = false;
    for (uint32_t v = 0; v < r.positions.size(); ++v) {
      const uint32_t t = target[w.id[v]];
      if (t != w.id[v]) {
        r.positions[v] = r.positions[w.first[t]];
        moved = true;
      }
    }
    for (uint32_t i = 0; i < target.size(); ++i) stats.positionsSnapped += target[i] != i;
    if (moved) {
      w.build(r);
      if (!openEnds(ends)) return stats;
    }
  }

  // 2. T-junctions: an open edge with an open-edge end lying inside it splits its triangle there.
  const size_t triangles = r.indices.size() / 3;
  std::vector<uint32_t> corners;  // the output triangles, rebuilt
  corners.reserve(r.indices.size() + 64);
  std::vector<int> group;
  std::vector<uint32_t> regions;
  const bool withRegions = triangleRegion.size() == triangles;
  const bool withNormals = r.normals.size() == r.positions.size();
  // Along edge a -> b (output vertices) of triangle t: its T points, ordered from a.
  struct Point {
    double s;
    uint32_t welded;
  };
  // (The triangle's third corner, c, is never one: a sliver's would fold the triangle onto itself.)
  auto pointsOn = [&](uint32_t a, uint32_t b, uint32_t c, std::vector<Point>& out) {
    out.clear();
    const uint32_t wa = w.id[a], wb = w.id[b], wc = w.id[c];
    if (!w.open(wa, wb)) return;
    const glm::dvec3 pa(r.positions[a]), pb(r.positions[b]);
    const glm::dvec3 ab = pb - pa;
    const double len2 = glm::dot(ab, ab);
    if (!(len2 > 0)) return;
    const double len = std::sqrt(len2);
    const double tolerance = 1e-6 * len + snap;
    auto consider = [&](uint32_t q) {
      if (q == wa || q == wb || q == wc) return;
      const glm::dvec3 p(r.positions[w.first[q]]);
      const double s = glm::dot(p - pa, ab) / len2;
      if (!(s * len > tolerance && (1 - s) * len > tolerance)) return;
      if (glm::distance(p, pa + s * ab) > tolerance) return;
      out.push_back({s, q});
    };
    // Cells along the edge, a step a cell: each query reads the 27 around its point. An edge
    // thousands of cells long (a few long edges among many short open ones) reads every end
    // instead, which bounds the work by the ends' count.
    const double cells = std::ceil(len / ends.cell);
    if (!(cells <= 4096)) {
      for (const auto& [cell, members] : ends.grid)
        for (uint32_t q : members) consider(q);
    } else {
      const int steps = int(cells) + 1;
      std::array<int64_t, 3> last = {INT64_MIN, INT64_MIN, INT64_MIN};
      for (int k = 0; k <= steps; ++k) {
        const std::array<int64_t, 3> cell = ends.cellOf(pa + ab * (double(k) / double(steps)));
        if (cell == last) continue;
        last = cell;
        ends.forEachAround(cell, consider);
      }
    }
    std::sort(out.begin(), out.end(), [](const Point& x, const Point& y) { return x.s < y.s || (x.s == y.s && x.welded < y.welded); });
    out.erase(std::unique(out.begin(), out.end(), [](const Point& x, const Point& y) { return x.welded == y.welded; }),
              out.end());
  };
  // The vertex at T point q on edge a -> b at s: one already there with the attributes the
  // triangle interpolates to (the same UV map), else a new one with them.
  auto vertexAt = [&](uint32_t a, uint32_t b, const Point& q) {
    const double s = q.s;
    const glm::vec2 uv = glm::vec2(glm::mix(glm::dvec2(r.uvs[a]), glm::dvec2(r.uvs[b]), s));
    glm::vec3 normal(0.0f);
    if (withNormals) {
      const glm::dvec3 n = glm::mix(glm::dvec3(r.normals[a]), glm::dvec3(r.normals[b]), s);
      const double l = glm::length(n);
      normal = l > 0 ? glm::vec3(n / l) : r.normals[a];
    }
    for (uint32_t existing = w.first[q.welded]; existing != UINT32_MAX; existing = w.next[existing]) {
      const glm::vec2 du = glm::abs(r.uvs[existing] - uv);
      const bool sameUV = du.x <= 1e-6f * (1 + std::abs(uv.x)) && du.y <= 1e-6f * (1 + std::abs(uv.y));
      const bool sameNormal = !withNormals || glm::dot(r.normals[existing], normal) >= 0.99999f;
      if (sameUV && sameNormal) return existing;
    }
    const uint32_t v = uint32_t(r.positions.size());
    r.positions.push_back(r.positions[w.first[q.welded]]);
    if (withNormals) r.normals.push_back(normal);
    r.uvs.push_back(uv);
    r.sourceVertex.push_back(UINT32_MAX);
    r.matchDistance.push_back(float(glm::mix(double(r.matchDistance[a]), double(r.matchDistance[b]), s)));
    ++stats.verticesAdded;
    return v;
  };

  std::vector<Point> lists[3];
  for (size_t t = 0; t < triangles; ++t) {
    const uint32_t* v = &r.indices[3 * t];
    bool any = false;
    for (int k = 0; k < 3; ++k) {
      pointsOn(v[k], v[(k + 1) % 3], v[(k + 2) % 3], lists[k]);
      any = any || !lists[k].empty();
    }
    auto emit = [&](uint32_t a, uint32_t b, uint32_t c) {
      corners.insert(corners.end(), {a, b, c});
      group.push_back(r.group[t]);
      if (withRegions) regions.push_back(triangleRegion[t]);
    };
    if (!any) {
      emit(v[0], v[1], v[2]);
      continue;
    }
    ++stats.trianglesSplit;
    // Splits triangle (a, b, c) by the points of its edges ab, bc, ca (each list ordered along
    // its edge): fan the first edge that has points from its opposite corner, then the pieces
    // that hold the other two edges, in turn.
    struct Piece {
      uint32_t a, b, c;
      const std::vector<Point>* ab;
      const std::vector<Point>* bc;
      const std::vector<Point>* ca;
      uint32_t ia, ib, ic;  // the original edge ends the lists run between (for the attributes)
    };
    static const std::vector<Point> kNone;
    std::vector<Piece> stack = {{v[0], v[1], v[2], &lists[0], &lists[1], &lists[2], v[0], v[1], v[2]}};
    while (!stack.empty()) {
      Piece p = stack.back();
      stack.pop_back();
      for (int turn = 0; turn < 3 && p.ab->empty(); ++turn)  // the edge with points first
        p = {p.b, p.c, p.a, p.bc, p.ca, p.ab, p.ib, p.ic, p.ia};
      if (p.ab->empty()) {
        emit(p.a, p.b, p.c);
        continue;
      }
      // (The points were found along the triangle's edge ia -> ib, which this piece's a -> b is.)
      std::vector<uint32_t> chain = {p.a};
      for (const Point& q : *p.ab) chain.push_back(vertexAt(p.ia, p.ib, q));
      chain.push_back(p.b);
      const size_t m = chain.size() - 1;  // fan triangles
      for (size_t i = 0; i < m; ++i) {
        const std::vector<Point>* ca = i == 0 ? p.ca : &kNone;
        const std::vector<Point>* bc = i + 1 == m ? p.bc : &kNone;
        if (ca->empty() && bc->empty()) {
          emit(chain[i], chain[i + 1], p.c);
        } else {
          // Corners (chain[i], chain[i+1], c): its edge b -> c is the original bc only for the
          // last, c -> a the original ca only for the first.
          stack.push_back({chain[i], chain[i + 1], p.c, &kNone, bc, ca, p.ia, p.ib, p.ic});
        }
      }
    }
  }
  if (stats.trianglesSplit == 0) return stats;
  stats.trianglesAdded = corners.size() / 3 - triangles;
  r.indices = std::move(corners);
  r.group = std::move(group);
  if (withRegions) triangleRegion = std::move(regions);
  return stats;
}

}  // namespace detail
}  // namespace uvp
