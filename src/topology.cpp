// Mesh topology without node-based hash maps (transfer_internal.h): vertices welded by position
// (one flat open-addressing table), and the edges of a triangle list with the corners using
// each. They replace unordered_maps keyed by positions or vertex pairs: a node allocation per
// entry and scattered writes are what such maps cost, and fresh memory is expensive on the
// virtual machines we run on.
#include <algorithm>
#include <array>
#include <cstring>

#include "transfer_internal.h"

namespace uvp {
namespace detail {

std::vector<uint32_t> weldPositions(const std::vector<glm::vec3>& positions, size_t& count) {
  const size_t n = positions.size();
  std::vector<uint32_t> id(n);
  count = 0;
  if (n == 0) return id;
  // One open-addressing table of first vertices, keyed by the position's bits: ids follow first
  // appearance. (A sort of the vertices by position did the same in 6.7 ms on 50,000 vertices,
  // a third of the original's region build; this is one pass.)
  auto bitsOf = [&](size_t v) {
    std::array<uint32_t, 3> b;
    std::memcpy(b.data(), &positions[v], sizeof(glm::vec3));
    return b;
  };
  size_t capacity = 16;
  while (capacity < 2 * n) capacity *= 2;
  const size_t mask = capacity - 1;
  std::vector<uint32_t> slot(capacity, UINT32_MAX);
  for (size_t v = 0; v < n; ++v) {
    const std::array<uint32_t, 3> b = bitsOf(v);
    uint64_t h = (uint64_t(b[0]) * 0x9E3779B97F4A7C15ull) ^ (uint64_t(b[1]) * 0xC2B2AE3D27D4EB4Full) ^
                 (uint64_t(b[2]) * 0x165667B19E3779F9ull);
    h ^= h >> 29;
    for (size_t i = size_t(h) & mask;; i = (i + 1) & mask) {
      if (slot[i] == UINT32_MAX) {
        slot[i] = uint32_t(v);
        id[v] = uint32_t(count++);
        break;
      }
      if (bitsOf(slot[i]) == b) {
        id[v] = id[slot[i]];
        break;
      }
    }
  }
  return id;
}

CornerEdges groupCornerEdges(const std::vector<uint32_t>& indices, const std::vector<uint32_t>& ids, size_t idCount,
                             bool skipDegenerate) {
  CornerEdges out;
  out.edgeOfCorner.assign(indices.size() / 3 * 3, UINT32_MAX);
  // Reserved for the worst case (an edge per corner; at most the indices' count): pages are only
  // touched as they fill, and growing by doubling copied the arrays and touched fresh pages twice.
  const size_t most = indices.size() / 3 * 3;
  out.edgeStart.reserve(most + 1);
  out.lo.reserve(most);
  out.hi.reserve(most);
  forEachCornerEdge(indices, ids, idCount, skipDegenerate, out.corners,
                    [&](uint32_t lo, uint32_t hi, uint32_t first, uint32_t last) {
                      const uint32_t e = uint32_t(out.lo.size());
                      out.edgeStart.push_back(first);
                      out.lo.push_back(lo);
                      out.hi.push_back(hi);
                      for (uint32_t i = first; i < last; ++i) out.edgeOfCorner[out.corners[i]] = e;
                    });
  out.edgeStart.push_back(uint32_t(out.corners.size()));
  return out;
}

}  // namespace detail
}  // namespace uvp
