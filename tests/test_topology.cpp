// Known answers for the hash-free topology helpers (src/topology.cpp).
#include <doctest/doctest.h>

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
