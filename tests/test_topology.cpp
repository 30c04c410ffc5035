// Known answers for the hash-free topology helpers (src/topology.cpp).
#include <doctest/doctest.h>

#include <cstring>
#include <limits>

#include "transfer_internal.h"

using namespace uvp;

TEST_CASE("topology: weldPositions gives bit-identical positions one id, numbered by first appearance") {
  const std::vector<glm::vec3> positions = {
      {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {1, 0, 1e-7f}, {-0.0f, 1, 0}};
  size_t count = 0;
  const std::vector<uint32_t> id = detail::weldPositions(positions, count);
  // -0 is not bit-identical to +0, and 1e-7 is not 0: both stay apart.
  CHECK(id == std::vector<uint32_t>{0, 1, 0, 2, 1, 0, 3, 4});
  CHECK(count == 5);
  size_t none = 7;
  CHECK(detail::weldPositions({}, none).empty());
  CHECK(none == 0);
}

TEST_CASE("topology: weldPositions agrees with a brute-force weld on many duplicates") {
  // Positions drawn from a small pool (most are repeats, so the table's probing runs long
  // chains), with -0 against +0, NaNs of two bit patterns, infinities and denormals in the pool.
  std::vector<glm::vec3> pool;
  const float specials[] = {0.0f, -0.0f, 1.0f, std::numeric_limits<float>::quiet_NaN(),
                            -std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                            std::numeric_limits<float>::denorm_min(), 3.0e38f};
  for (float a : specials)
    for (float b : specials) pool.push_back({a, b, 1.0f});
  uint32_t state = 12345;
  auto next = [&] { return state = state * 1664525u + 1013904223u; };
  for (int i = 0; i < 300; ++i) pool.push_back({float(next() % 7), float(next() % 5) * 0.25f, float(next() % 3)});
  for (size_t n : {size_t(1), size_t(2), size_t(17), size_t(1000), size_t(20000)}) {
    std::vector<glm::vec3> positions(n);
    for (auto& p : positions) p = pool[next() % pool.size()];
    size_t count = 0;
    const std::vector<uint32_t> id = detail::weldPositions(positions, count);
    // Reference: the first earlier vertex with the same bits, else the next new id.
    std::vector<uint32_t> want(n);
    size_t wantCount = 0;
    std::vector<size_t> firsts;
    for (size_t v = 0; v < n; ++v) {
      size_t k = 0;
      while (k < firsts.size() && std::memcmp(&positions[firsts[k]], &positions[v], sizeof(glm::vec3)) != 0) ++k;
      if (k == firsts.size()) firsts.push_back(v), want[v] = uint32_t(wantCount++);
      else want[v] = want[firsts[k]];
    }
    CHECK(count == wantCount);
    CHECK(id == want);
  }
}

TEST_CASE("topology: groupCornerEdges lists each undirected edge once with the corners using it") {
  // Two triangles sharing edge 1-2, plus a degenerate one (3, 3, 0).
  const std::vector<uint32_t> indices = {0, 1, 2, 2, 1, 3, 3, 3, 0};
  const detail::CornerEdges all = detail::groupCornerEdges(indices, {}, 4, false);
  // Edges in (lo, hi) order: 0-1, 0-2, 0-3, 1-2, 1-3, 2-3, 3-3.
  CHECK(all.lo == std::vector<uint32_t>{0, 0, 0, 1, 1, 2, 3});
  CHECK(all.hi == std::vector<uint32_t>{1, 2, 3, 2, 3, 3, 3});
  CHECK(all.edgeStart == std::vector<uint32_t>{0, 1, 2, 4, 6, 7, 8, 9});
  // Corner c = 3t + k is the edge from indices[c] to the next corner of its triangle: corners 7
  // (3 -> 0) and 8 (0 -> 3) share edge 0-3, corners 1 and 3 edge 1-2.
  CHECK(all.corners == std::vector<uint32_t>{0, 2, 7, 8, 1, 3, 4, 5, 6});
  CHECK(all.edgeOfCorner == std::vector<uint32_t>{0, 3, 1, 3, 4, 5, 6, 2, 2});
  const detail::CornerEdges skip = detail::groupCornerEdges(indices, {}, 4, true);
  CHECK(skip.edgeCount() == 6);
  CHECK(skip.edgeOfCorner[6] == UINT32_MAX);  // 3 -> 3
  // Through ids: vertices 0 and 3 welded make edge 1-3 the same as 0-1.
  const detail::CornerEdges welded = detail::groupCornerEdges(indices, {0, 1, 2, 0}, 3, true);
  CHECK(welded.lo == std::vector<uint32_t>{0, 0, 1});
  CHECK(welded.hi == std::vector<uint32_t>{1, 2, 2});
}

TEST_CASE("topology: forEachCornerEdge visits groupCornerEdges' edges in its order, with the same corners") {
  // A fan of four triangles around vertex 0, one repeated with the other winding (an edge with
  // four corners), a degenerate one, and ids welding 5 onto 1.
  const std::vector<uint32_t> indices = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 2, 1, 0, 3, 3, 1};
  const std::vector<uint32_t> ids = {0, 1, 2, 3, 4, 1};
  for (const bool weld : {false, true})
    for (const bool skip : {false, true}) {
      CAPTURE(weld);
      CAPTURE(skip);
      const std::vector<uint32_t> none;
      const std::vector<uint32_t>& use = weld ? ids : none;
      const size_t idCount = weld ? 5 : 6;
      const detail::CornerEdges edges = detail::groupCornerEdges(indices, use, idCount, skip);
      std::vector<uint32_t> lo, hi, edgeStart, corners;
      std::vector<std::vector<uint32_t>> perEdge;
      detail::forEachCornerEdge(indices, use, idCount, skip, corners, [&](uint32_t l, uint32_t h, uint32_t first, uint32_t last) {
        lo.push_back(l);
        hi.push_back(h);
        edgeStart.push_back(first);
        perEdge.emplace_back(corners.begin() + first, corners.begin() + last);
      });
      edgeStart.push_back(uint32_t(corners.size()));
      CHECK(lo == edges.lo);
      CHECK(hi == edges.hi);
      CHECK(edgeStart == edges.edgeStart);
      CHECK(corners == edges.corners);
      // Each edge's corners as the visit saw them (the array was final by then).
      for (size_t e = 0; e < perEdge.size(); ++e)
        CHECK(perEdge[e] == std::vector<uint32_t>(edges.corners.begin() + edges.edgeStart[e],
                                                  edges.corners.begin() + edges.edgeStart[e + 1]));
    }
  // Known answers, welded: edge 0-1 first, with corners 0 (0 -> 1), 11 (5 -> 0, 5 being 1) and
  // 13 (1 -> 0); edge 0-2 with corners 2, 3 and 14 (both windings of triangle 0 1 2).
  std::vector<uint32_t> corners;
  std::vector<std::vector<uint32_t>> firstTwo;
  detail::forEachCornerEdge(indices, ids, 5, true, corners, [&](uint32_t l, uint32_t h, uint32_t first, uint32_t last) {
    if (firstTwo.size() < 2) {
      firstTwo.push_back({l, h});
      firstTwo.back().insert(firstTwo.back().end(), corners.begin() + first, corners.begin() + last);
    }
  });
  CHECK(firstTwo == std::vector<std::vector<uint32_t>>{{0, 1, 0, 11, 13}, {0, 2, 2, 3, 14}});
}
